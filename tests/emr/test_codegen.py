"""The generated loop (emr/codegen/): its shape, the compiled-code cache, chunked runs,
the RK4 stage loop, relations calling shared jitable helpers."""
from __future__ import annotations

import math

import numpy as np
import pytest
from pydantic import Field

import emr
from emr import EFFORT, ELECTRICAL, IN, Params, Port, Source, jit
from emr.library import Inductor, VoltageSource
from emr.library.guard import safe_div


class Short(Source):
    """End of an electrical chain held at 0 V."""

    ports = {"in": Port(ELECTRICAL, IN, EFFORT, effort="u", flow="i")}

    @staticmethod
    def u(p):
        return 0.0


class GuardedSink(Source):
    """Chain end whose voltage divides by a parameter through the shared ``safe_div`` guard."""

    class Params(Params):
        gain: float = Field(description="voltage per ampere numerator [V]")
        scale: float = Field(description="divisor, may be 0 [-]")

    ports = {"in": Port(ELECTRICAL, IN, EFFORT, effort="u", flow="i")}

    @staticmethod
    def u(p, i):
        return safe_div(p.gain * i, p.scale)


def rl(e=10.0, r=1.0, ind=0.1, name="rl"):
    g = emr.Graph(name)
    g.chain(VoltageSource("src", voltage=e, resistance=0.0), Inductor("L", inductance=ind, resistance=r),
            Short("short"))
    return g


def test_generated_loop_evaluates_the_graph_at_one_call_site():
    sim = rl().compile(dt=1e-3, method="rk4", engine="python")
    loop = sim.source[sim.source.index("def _loop"):]
    # the evaluation is pasted once into the loop (RK4 loops over its stages), not called:
    # numba's IR inlining of calls made the compile time grow with the size of the graph
    assert "_eval(" not in loop
    assert loop.count("dx[0] = R_L__d_i(") == 1
    # the parameters are unpacked at each evaluation: hoisted out of the time loop, they
    # kept registers busy across the whole of it
    assert loop.index("while True:") < loop.index("p1 = params[1]")
    assert "% log_every" not in loop.replace("k_start % log_every", "")
    ev = sim.source[sim.source.index("def _eval"):sim.source.index("def _update")]
    # states and values are local scalars inside _eval, written back once at its end
    assert "x_0 = x[0]" in ev and "dx[0] = R_L__d_i(p1, x_0, v_" in ev


def test_recompiling_with_other_parameters_reuses_the_code_not_the_values():
    sim_a = rl(e=10.0, r=1.0).compile(dt=1e-3, method="euler")
    res_a = sim_a.run(1.0, log_every=100)
    n_cached = len(jit._BUILD_CACHE)
    sim_b = rl(e=30.0, r=2.0).compile(dt=1e-3, method="euler")
    res_b = sim_b.run(1.0, log_every=100)
    assert len(jit._BUILD_CACHE) == n_cached  # same source, same relations: no new entry
    assert sim_b._ns["_loop"] is sim_a._ns["_loop"]
    # i(1 s) = E / R (1 - e^{-R t / L}): each run keeps its own parameters
    assert res_a.final("L.i") == pytest.approx(10.0 * (1 - math.exp(-10.0)), rel=2e-3)
    assert res_b.final("L.i") == pytest.approx(15.0 * (1 - math.exp(-20.0)), rel=2e-3)
    # a different method is a different source
    sim_c = rl().compile(dt=1e-3, method="rk4")
    assert sim_c._ns["_loop"] is not sim_a._ns["_loop"]


def test_rk4_stage_loop_is_the_classical_formula():
    # L di/dt = E - R i: one RK4 step of h from i0 is the degree-4 Taylor polynomial of the exact flow
    e, r, ind, h = 10.0, 1.0, 0.1, 1e-2
    res = rl(e, r, ind).compile(dt=h, method="rk4", engine="python").run(h, log_every=1)
    lam = -r / ind
    i_inf = e / r
    z = lam * h
    expected = i_inf + (0.0 - i_inf) * (1 + z + z * z / 2 + z ** 3 / 6 + z ** 4 / 24)
    assert res.t.tolist() == [0.0, h]
    assert res["L.i"][1] == pytest.approx(expected, rel=1e-13)


@pytest.mark.parametrize("engine", ["numba", "python"])
def test_chunked_runs_equal_one_call(engine, monkeypatch):
    sim = rl().compile(dt=1e-3, method="rk4", engine=engine)
    whole = sim.run(2.0, log_every=7)
    monkeypatch.setattr(emr.simulation, "CHUNK", 333)
    chunked = sim.run(2.0, log_every=7, progress=True)
    np.testing.assert_array_equal(whole.data, chunked.data)
    # rows: every 7th step of 2000, plus the final row at t_end
    assert whole.data.shape[0] == len(range(0, 2000, 7)) + 1
    assert whole.t[-1] == 2.0 and whole.t[-2] == 1.995


def test_final_row_is_evaluated_at_t_end():
    res = rl().compile(dt=1e-3, method="euler").run(0.5, log_every=1000)
    assert res.t.tolist() == [0.0, 0.5]
    # the link variables of the last row belong to the last state, not to the step before
    i_end = res["L.i"][-1]
    assert res["src.i"][-1] == i_end and res["short.i"][-1] == i_end
    assert res.power("src", "L")[-1] == pytest.approx(10.0 * i_end, rel=1e-15)


def test_relations_may_call_the_jitable_guards():
    g = emr.Graph("guarded")
    g.chain(VoltageSource("src", voltage=1.0), Inductor("L", inductance=1.0), GuardedSink("sink", gain=1.0, scale=0.0))
    res = g.compile(dt=1e-3, method="euler").run(1e-2, log_every=1)
    # safe_div holds the divisor at 1e-6: u = 1e6 i, compiled as in Python
    i = res["L.i"]
    np.testing.assert_allclose(res["sink.u"], 1e6 * i, rtol=1e-15)
    ref = g.compile(dt=1e-3, method="euler", engine="python").run(1e-2, log_every=1)
    np.testing.assert_array_equal(res.data, ref.data)


def test_a_run_continuing_a_result_starts_where_it_ended():
    sim = rl().compile(dt=1e-3, method="rk4")
    first = sim.run(0.3, log_every=10)
    second = sim.run(0.6, initial=first, log_every=10)
    assert second.t[0] == pytest.approx(0.3) and second.t[-1] == pytest.approx(0.6)
    assert second["L.i"][0] == first.final("L.i")
    whole = sim.run(0.6, log_every=10)
    assert second.final("L.i") == pytest.approx(whole.final("L.i"), rel=1e-12)


# --- readable, debuggable generated code ------------------------------------------------
class Brittle(Source):
    """Chain end whose voltage is the root of ``i - 1``: a ValueError in plain Python at i = 0."""

    ports = {"in": Port(ELECTRICAL, IN, EFFORT, effort="u", flow="i")}

    @staticmethod
    def u(p, i):
        return math.sqrt(i - 1.0)


_NOT_NUMBA = object()


class Untypable(Source):
    """Chain end whose relation reads a Python object numba cannot type."""

    ports = {"in": Port(ELECTRICAL, IN, EFFORT, effort="u", flow="i")}

    @staticmethod
    def u(p, i):
        return i if _NOT_NUMBA else 0.0


def test_generated_statements_name_their_variable_and_unit():
    sim = rl().compile(dt=1e-3, method="euler", engine="python")
    ev = sim.source[sim.source.index("def _eval"):sim.source.index("def _update")]
    assert "x_0 = x[0]  # L.i [A]" in ev
    line = next(ln for ln in ev.splitlines() if "= R_src__u(" in ln)
    assert line.strip().startswith("v_") and line.endswith("# src.u [V] u on port 'out'")
    assert "# d/dt of L.i [A/s]" in ev and "# power of link src.out → L.in [W]" in ev


def test_a_traceback_of_the_python_engine_shows_the_generated_line(tmp_path):
    import inspect
    import traceback

    g = emr.Graph("brittle")
    g.chain(VoltageSource("src", voltage=1.0, resistance=0.0), Inductor("L", inductance=0.1), Brittle("end"))
    sim = g.compile(dt=1e-3, method="euler", engine="python")
    with pytest.raises(ValueError, match="math domain error") as info:
        sim.run(0.01)
    frames = traceback.extract_tb(info.value.__traceback__)
    mine = [f for f in frames if f.filename.startswith("<emr-loop brittle ")]
    assert mine and "R_end__u(" in mine[-1].line and "# end.u [V]" in mine[-1].line
    assert inspect.getsource(sim._ns["_loop"]).startswith("def _loop(k_start, k_end, last_call")
    out = sim.write_source(tmp_path / "loop" / "brittle.py")
    text = out.read_text()
    assert text.startswith("# generated loop of graph 'brittle'") and text.endswith(sim.source)
    compile(text, str(out), "exec")  # a file a person can open and run through a debugger


def test_compile_compiles_and_names_the_relation_numba_cannot_type():
    g = emr.Graph("untypable")
    g.chain(VoltageSource("src", voltage=1.0, resistance=0.0), Inductor("L", inductance=0.1), Untypable("end"))
    with pytest.raises(emr.CompileError, match=r"(?s)graph 'untypable': relation 'u' of element 'end' \(Untypable\) "
                                               r"cannot be compiled by numba:.*_NOT_NUMBA"):
        g.compile(dt=1e-3, method="euler", cache=False)
    # the plain-Python engine compiles nothing
    assert g.compile(dt=1e-3, method="euler", engine="python").run(0.01).final("L.i") > 0


def test_compile_time_is_measured_in_compile():
    sim = rl(name="rl_timed").compile(dt=1e-3, method="euler")
    assert sim.compile_s > 0.0
    assert sim._ns["_loop"].signatures  # compiled before any run
    res = sim.run(0.01)
    assert res.info["compile_s"] == sim.compile_s
    assert len(sim._ns["_loop"].signatures) == 1  # the run used the signature compiled
