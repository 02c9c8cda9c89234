"""Runs: inputs, errors during a run, logging, CSV, sampled blocks, chained runs (emr/simulation.py)."""
from __future__ import annotations

import math

import numpy as np
import pytest
from pydantic import Field

import emr
import emr.simulation
from emr import (
    EFFORT,
    ELECTRICAL,
    OUT,
    CompileError,
    ControlBlock,
    EMRError,
    InputError,
    Params,
    Port,
    SimulationError,
    Source,
    Var,
)
from emr.library import (
    Capacitor,
    Chassis,
    Chopper,
    Gearbox,
    Inductor,
    ResistiveLoad,
    RoadLoad,
    VoltageSource,
)
from emr.library import ForceSource as Force


class Runaway(Source):
    """A source whose internal state blows up in finite time: dx/dt = x², x(0) = 1."""

    ports = {"out": Port(ELECTRICAL, OUT, EFFORT, effort="u", flow="i")}
    states = {"x": Var("V", "runaway voltage", 1.0)}

    @staticmethod
    def u(p, x):
        return x

    @staticmethod
    def d_x(p, x):
        return x * x


class SampledSpeedControl(ControlBlock):
    """Sampled proportional speed control: z_k = g (v* - v(t_k)), held between samples."""

    kind = "inversion-controller"
    sample_time = 0.01

    class Params(Params):
        gain: float = Field(gt=0, description="gain g [1/s]")
        v_ref: float = Field(description="speed reference v* [m/s]")

    inputs = {"v": Var("m/s", "measured speed")}
    discrete = {"a": Var("m/s²", "acceleration command", 0.0)}

    @staticmethod
    def next_a(p, v):
        return p.gain * (p.v_ref - v)


def accel_graph(mass=1.0):
    """v' = Δ: the chassis speed integrates its input ``ch.delta``."""
    g = emr.Graph("accel")
    g.chain(Force("free"), Chassis("ch", mass=mass), RoadLoad("road", mass=1.0))
    return g


@pytest.fixture(scope="module")
def accel():
    return accel_graph().compile(dt=1e-3, method="rk4", engine="python")


def test_constant_input(accel):
    res = accel.run(0.5, inputs={"ch.delta": 2.0}, log_every=50)
    np.testing.assert_allclose(res["ch.v"], 2.0 * res.t, rtol=1e-12, atol=1e-15)
    assert np.all(res["ch.delta"] == 2.0)


def test_table_input_is_interpolated_and_held(accel):
    times, values = [0.0, 0.2, 0.3], [0.0, 4.0, -1.0]
    res = accel.run(0.5, inputs={"ch.delta": (times, values)}, log_every=10)
    np.testing.assert_allclose(res["ch.delta"], np.interp(res.t, times, values), rtol=0, atol=1e-12)
    # ∫ of the piecewise-linear table: 0.4 + 0.15 - 0.2 (held at -1 after t = 0.3 s)
    assert res.final("ch.v") == pytest.approx(0.4 + 0.15 - 0.2, rel=1e-12)


def test_array_on_the_step_grid(accel):
    t = np.linspace(0.0, 0.5, 501)
    vals = np.sin(7.0 * t)
    res = accel.run(0.5, inputs={"ch.delta": vals}, log_every=1)
    np.testing.assert_allclose(res["ch.delta"], vals, rtol=0, atol=1e-15)
    # RK4 integrates piecewise-linear pieces exactly: the trapezoid rule of the samples
    assert res.final("ch.v") == pytest.approx(np.trapezoid(vals, t), rel=1e-12)
    with pytest.raises(InputError, match=r"input 'ch.delta': array has 500 values, the step grid 501"):
        accel.run(0.5, inputs={"ch.delta": vals[:-1]})


def test_callables_vectorised_or_scalar(accel):
    res_v = accel.run(0.5, inputs={"ch.delta": lambda t: np.cos(t)}, log_every=100)
    res_s = accel.run(0.5, inputs={"ch.delta": math.cos}, log_every=100)
    np.testing.assert_array_equal(res_v.data, res_s.data)
    assert res_v.final("ch.v") == pytest.approx(math.sin(0.5), rel=1e-6)

    def broken(t):
        raise RuntimeError("sensor offline")

    with pytest.raises(InputError, match=r"input 'ch.delta': calling it at t = 0.0 s failed: sensor offline"):
        accel.run(0.5, inputs={"ch.delta": broken})


def test_bad_inputs_give_clear_errors(accel):
    with pytest.raises(InputError, match=r"graph 'accel' has no input 'ch.dleta' \(inputs: ch.delta\)"):
        accel.run(0.1, inputs={"ch.dleta": 1.0})
    with pytest.raises(InputError, match=r"'ch.v' is a variable of graph 'accel' computed by the graph, not an input"):
        accel.run(0.1, inputs={"ch.v": 1.0})
    with pytest.raises(InputError, match=r"input 'ch.delta': times must not decrease \(sample 2: 0.1 after 0.2"):
        accel.run(0.1, inputs={"ch.delta": ([0.0, 0.2, 0.1], [1.0, 2.0, 3.0])})
    with pytest.raises(InputError, match=r"input 'ch.delta': values \[1\] is nan"):
        accel.run(0.1, inputs={"ch.delta": ([0.0, 0.2], [1.0, float("nan")])})
    with pytest.raises(InputError, match=r"input 'ch.delta' is inf: give a finite value"):
        accel.run(0.1, inputs={"ch.delta": float("inf")})
    with pytest.raises(InputError, match=r"input 'ch.delta': times and values must be 1-D arrays of one length"):
        accel.run(0.1, inputs={"ch.delta": ([0.0, 0.2], [1.0])})
    with pytest.raises(InputError, match=r"input 'ch.delta': str is not a number"):
        accel.run(0.1, inputs={"ch.delta": "fast"})
    with pytest.raises(InputError, match=r"t_end \(0.0 s\) must be after t_start \(0.0 s\)"):
        accel.run(0.0)
    with pytest.raises(InputError, match=r"is not a whole number of steps"):
        accel.run(0.10005)
    with pytest.raises(InputError, match=r"log_every must be >= 1"):
        accel.run(0.1, log_every=0)
    with pytest.raises(InputError, match=r"initial value for 'ch.F_T': not a state of graph 'accel' \(states: ch.v\)"):
        accel.run(0.1, initial={"ch.F_T": 1.0})
    with pytest.raises(InputError, match=r"initial value of 'ch.v' is not finite"):
        accel.run(0.1, initial={"ch.v": float("nan")})


def test_missing_required_input_names_it():
    g = emr.Graph("buck")
    g.chain(VoltageSource("bat", voltage=100.0), Inductor("L", inductance=1e-3, resistance=0.1),
            Chopper("chop", efficiency=1.0), Capacitor("C", capacitance=1e-3), ResistiveLoad("R", resistance=5.0))
    sim = g.compile(dt=2e-5, method="rk4", engine="python")
    assert sim.inputs == ["chop.m"]
    with pytest.raises(InputError, match=r"graph 'buck': run needs a value for input\(s\) 'chop.m' "
                                         r"\(conversion ratio κ = u_h / u_bus \(eq. 22\)\)"):
        sim.run(1e-3)
    # with m = 0.5 the ideal buck settles at the load voltage where u_h = m u_C balances 100 V
    res = sim.run(0.1, inputs={"chop.m": 0.5}, log_every=1000)
    assert res.final("C.u") == pytest.approx(100.0 / 0.5 * 5.0 / (5.0 + 0.1 / 0.25), rel=1e-6)


@pytest.fixture(scope="module")
def runaway():
    g = emr.Graph("runaway")
    g.chain(Runaway("run"), ResistiveLoad("load", resistance=1.0))
    return g


@pytest.mark.filterwarnings("ignore:overflow encountered:RuntimeWarning",
                            "ignore:invalid value encountered:RuntimeWarning")
@pytest.mark.parametrize("engine", ["numba", "python"])
def test_non_finite_run_stops_naming_time_state_and_element(runaway, engine):
    sim = runaway.compile(dt=1e-3, method="euler", engine=engine)
    with pytest.raises(SimulationError, match=r"graph 'runaway': run stopped at t = 1\.0\d* s: state 'run.x' of "
                                              r"element 'run' became non-finite; first non-finite variable 'run.u'") \
            as info:
        sim.run(2.0, log_every=1)
    err = info.value
    assert (err.variable, err.element) == ("run.x", "run")
    # x' = x² from x(0) = 1 blows up at t = 1 s; Euler lags behind the exact solution
    assert 1.0 < err.t < 2.0
    res = err.result
    assert res.t[-1] == pytest.approx(err.t)
    assert np.all(np.isfinite(res["run.x"][:-1]))
    assert res.t.size == round(err.t / 1e-3) + 1
    assert res["run.x"][100] == pytest.approx(1.0 / (1.0 - 0.1), rel=1e-2)


def test_adaptive_method_refused_on_non_smooth_graph():
    g = emr.Graph("rough")
    g.chain(VoltageSource("bat", voltage=100.0), Inductor("L", inductance=1e-3),
            Chopper("chop", efficiency=0.95), Capacitor("C", capacitance=1e-3), ResistiveLoad("R", resistance=5.0))
    with pytest.raises(CompileError, match=r"graph 'rough': adaptive method 'LSODA' stalls on discontinuous "
                                           r"relations of chop \(Chopper\).*use method='euler' or 'rk4'"):
        g.compile(method="LSODA")
    g2 = emr.Graph("rough2")
    from emr.library import DCMachine, ShaftInertia, TorqueLoad
    g2.chain(VoltageSource("bat", voltage=10.0), Inductor("L", inductance=1e-3), DCMachine("mot", k=0.1),
             Gearbox("gear", ratio=3.0, efficiency=0.9), ShaftInertia("J", inertia=1e-3), TorqueLoad("load"))
    with pytest.raises(CompileError, match=r"discontinuous relations of gear \(Gearbox\)"):
        g2.compile(method="RK45")


def test_compile_option_errors():
    g = accel_graph()
    with pytest.raises(CompileError, match=r"unknown method 'rk5': use one of euler, rk4, linear-implicit-euler, RK45"):
        g.compile(dt=1e-3, method="rk5")
    with pytest.raises(CompileError, match=r"method 'euler' needs a fixed step dt > 0 s \(got None\)"):
        g.compile(method="euler")
    with pytest.raises(CompileError, match=r"method 'rk4' needs a fixed step dt > 0 s \(got -0.1\)"):
        g.compile(dt=-0.1)
    with pytest.raises(CompileError, match=r"unknown engine 'c': use 'numba' or 'python'"):
        g.compile(dt=1e-3, engine="c")
    with pytest.raises(CompileError, match=r"graph 'accel': compile\(\) has no option 'methd' \(options: dt, method, "
                                           r"engine, audit, rtol, atol"):
        g.compile(dt=1e-3, methd="euler")


def test_log_decimation(accel):
    res = accel.run(0.1, inputs={"ch.delta": 1.0}, log_every=7)
    # steps 0, 7, ..., 98 and the final point at 100
    np.testing.assert_allclose(res.t, np.r_[np.arange(0, 100, 7), 100] * 1e-3, rtol=0, atol=1e-15)
    res = accel.run(0.1, inputs={"ch.delta": 1.0}, log_dt=0.02)
    np.testing.assert_allclose(res.t, np.linspace(0.0, 0.1, 6), rtol=0, atol=1e-15)
    assert res.info["log_every"] == 20
    old = emr.simulation.DEFAULT_ROWS
    try:
        emr.simulation.DEFAULT_ROWS = 10
        res = accel.run(1.0, inputs={"ch.delta": 1.0})
    finally:
        emr.simulation.DEFAULT_ROWS = old
    assert res.info["log_every"] == 100 and res.t.size == 11
    assert res.final("ch.v") == pytest.approx(1.0, rel=1e-12)


def test_csv_round_trip(accel, tmp_path):
    res = accel.run(0.1, inputs={"ch.delta": (np.array([0.0, 0.1]), np.array([1.0, 3.0]))}, log_every=10)
    path = res.to_csv(tmp_path / "sub" / "run.csv")
    header = path.read_text().splitlines()[0].split(",")
    # every column of res.data, in its order: the audit's integrals after the states; then
    # the aliases (received variables), so that every name res[...] takes is a column
    assert header[:3] == ["t [s]", "ch.v [m/s]", "E[free.out → ch.in] [J]"] and "ch.delta [m/s²]" in header
    back = np.loadtxt(path, delimiter=",", skiprows=1)
    names = res.names + list(res.aliases)
    np.testing.assert_array_equal(back, np.column_stack([res[n] for n in names]))
    assert [h.rpartition(" [")[0] for h in header] == names
    part = res.to_csv(tmp_path / "part.csv", names=["t", "ch.v"])
    np.testing.assert_array_equal(np.loadtxt(part, delimiter=",", skiprows=1)[:, 1], res["ch.v"])
    with pytest.raises(EMRError, match=r"cannot write results to"):
        res.to_csv(tmp_path)
    with pytest.raises(EMRError, match=r"result of graph 'accel' has no variable 'ch.w'"):
        res["ch.w"]


def test_sampled_control_block_updates_at_its_sample_time():
    g = accel_graph()
    g.add(SampledSpeedControl("ctl", gain=5.0, v_ref=2.0))
    g.feed("ctl.v", "ch.v")
    g.feed("ch.delta", "ctl.a")
    sim = g.compile(dt=1e-3, method="rk4", engine="python")
    res = sim.run(0.2, log_every=1)
    a, v = res["ctl.a"], res["ch.v"]
    # held between samples: one value per 10 steps, set from the speed at the sample
    for k in range(0, 200, 10):
        assert np.all(a[k:k + 10] == a[k])
        assert a[k] == pytest.approx(5.0 * (2.0 - v[k]), rel=1e-14)
    # the discrete loop is the recursion v_{n+1} = v_n + T g (v* - v_n)
    vn = 0.0
    for _ in range(20):
        vn += 0.01 * 5.0 * (2.0 - vn)
    assert res.final("ch.v") == pytest.approx(vn, rel=1e-12)
    assert res["ch.delta"][5] == a[5]  # the fed input reads the block's output
    with pytest.raises(CompileError, match=r"block 'ctl': sample time 0.01 s is not a multiple of dt = 0.003 s"):
        g.compile(dt=3e-3, engine="python").run(0.3)
    with pytest.raises(CompileError, match=r"sampled blocks \(ctl\) need a fixed-step method"):
        g.compile(method="RK45").run(0.1)


def test_chained_runs_on_a_changed_graph():
    # graph A: the vehicle with its trailer (more mass) and a trailer battery feeding a load
    a = accel_graph(mass=2.0)
    a.chain(VoltageSource("tbat", voltage=10.0, resistance=0.5), Inductor("tL", inductance=1e-3),
            Capacitor("tC", capacitance=1e-3), ResistiveLoad("tload", resistance=2.0))
    res_a = a.compile(dt=1e-3, method="rk4", engine="python").run(0.5, inputs={"ch.delta": 1.0}, log_every=50)
    assert set(res_a.final_state()) == {"ch.v", "tL.i", "tC.u"}
    # graph B: the trailer has left, the chassis is lighter; states are matched by name
    b = a.copy("no-trailer")
    for name in ("tbat", "tL", "tC", "tload"):
        b.remove(name)
    b.replace("ch", Chassis("ch", mass=1.0))
    sim_b = b.compile(dt=1e-3, method="rk4", engine="python")
    res_b = sim_b.run(1.0, inputs={"ch.delta": 3.0}, t_start=0.5, initial=res_a, log_every=50)
    assert res_b.t[0] == 0.5 and res_b["ch.v"][0] == res_a.final("ch.v")
    assert res_b.final("ch.v") == pytest.approx(0.5 + 3.0 * 0.5, rel=1e-12)
    # and back: a graph with more states than the result starts the new ones from their initial values
    res_c = a.compile(dt=1e-3, method="rk4", engine="python").run(1.5, t_start=1.0, initial=res_b, log_every=50)
    assert res_c["ch.v"][0] == res_b.final("ch.v") and res_c["tL.i"][0] == 0.0


def test_progress_bar_in_chunks_gives_the_same_run(accel, capsys, monkeypatch):
    plain = accel.run(2.0, inputs={"ch.delta": math.sin}, log_every=100)
    monkeypatch.setattr(emr.simulation, "CHUNK", 300)
    shown = accel.run(2.0, inputs={"ch.delta": math.sin}, log_every=100, progress=True)
    np.testing.assert_array_equal(plain.data, shown.data)
    err = capsys.readouterr().err
    assert "accel" in err and "2.00k/2.00k" in err


def test_result_queries(accel):
    res = accel.run(0.1, inputs={"ch.delta": 1.0}, log_every=10)
    assert res.unit("ch.v") == "m/s" and res.unit("t") == "s" and res.unit("road.v") == "m/s"
    np.testing.assert_array_equal(res["road.v"], res["ch.v"])  # a received variable is an alias
    np.testing.assert_allclose(res.power("ch", "road"), -res.power("road", "ch"), rtol=0)
    assert set(res.link_powers()) == {"free.out → ch.in", "ch.out → road.in"}
    with pytest.raises(EMRError, match=r"graph 'accel' has no link between 'free' and 'road'"):
        res.power("free", "road")
    assert "ch.v" in res.summary() and repr(res).startswith("Result('accel', 11 rows")
    no_audit = accel_graph().compile(dt=1e-3, engine="python", audit=False).run(0.01)
    with pytest.raises(EMRError, match=r"compiled with audit=False: no energy audit"):
        no_audit.energy_audit()


@pytest.fixture(scope="module")
def accel_adaptive():
    return accel_graph().compile(method="RK45", rtol=1e-10, atol=1e-12)


def test_adaptive_run_with_a_table_input(accel_adaptive):
    times, values = [0.0, 0.2, 0.3], [0.0, 4.0, -1.0]
    res = accel_adaptive.run(0.5, inputs={"ch.delta": (times, values)}, log_dt=0.05)
    np.testing.assert_allclose(res.t, np.linspace(0.0, 0.5, 11), rtol=0, atol=1e-15)
    assert res.final("ch.v") == pytest.approx(0.35, rel=1e-6)
    assert res.info["engine"] == "scipy+numba" and res.info["rows"] == 11 and 10 < res.info["steps"] < 1000
    with pytest.raises(InputError, match=r"input 'ch.delta': an array on the step grid needs a fixed step"):
        accel_adaptive.run(0.5, inputs={"ch.delta": np.zeros(11)})


def test_adaptive_run_stops_at_its_wall_clock_limit(accel_adaptive):
    accel_adaptive.max_wall_s = 0.0
    try:
        with pytest.raises(SimulationError, match=r"graph 'accel': solver 'RK45' stopped: wall-clock limit of 0.0 s "
                                                  r"reached at t = 0 s") as info:
            accel_adaptive.run(0.5, inputs={"ch.delta": 1.0})
    finally:
        accel_adaptive.max_wall_s = 600.0
    err = info.value
    assert err.t == 0.0 and err.result.t.tolist() == [0.0] and err.result.final("ch.v") == 0.0


class LogDrive(Source):
    """A source whose internal state stops having a derivative at t = 1.5 s: dx/dt = ln(1.5 - t)."""

    ports = {"out": Port(ELECTRICAL, OUT, EFFORT, effort="u", flow="i")}
    states = {"x": Var("V", "drive state")}

    @staticmethod
    def u(p, x):
        return x

    @staticmethod
    def d_x(p, t):
        return math.log(1.5 - t) if t < 1.5 else math.nan


@pytest.mark.filterwarnings("ignore:invalid value encountered:RuntimeWarning")
def test_adaptive_run_reports_a_non_finite_derivative_and_keeps_its_rows():
    g = emr.Graph("log-drive")
    g.chain(LogDrive("drv"), ResistiveLoad("load", resistance=1.0))
    sim = g.compile(method="RK45")
    with pytest.raises(SimulationError, match=r"graph 'log-drive': solver 'RK45' stopped at t = 1\.5\d* s: the "
                                              r"derivative of state 'drv.x' \(non-finite first at t = \S+ s\) of "
                                              r"element 'drv' is not finite") as info:
        sim.run(3.0, log_dt=0.1)
    err = info.value
    assert (err.variable, err.element) == ("drv.x", "drv") and err.t == pytest.approx(1.5, abs=1e-3)
    res = err.result
    np.testing.assert_allclose(res.t[:-1], np.arange(15) * 0.1, atol=1e-12)
    assert res.t[-1] == err.t
    # x(t) = ∫ ln(1.5 - s) ds = (1.5 - t)(1 - ln(1.5 - t)) - 1.5 (1 - ln 1.5)
    t = res.t
    exact = (1.5 - t) * (1.0 - np.log(np.where(t < 1.5, 1.5 - t, 1.0))) - 1.5 * (1.0 - math.log(1.5))
    np.testing.assert_allclose(res["drv.x"][:-1], exact[:-1], atol=1e-5)


def test_a_result_keeps_the_graph_it_ran_and_audits_by_link_name():
    # a battery feeding a load through an inductor, beside the mechanical chain: removing
    # the battery after the run used to shift an old result's audit by one link
    g = accel_graph()
    g.chain(VoltageSource("bat", voltage=10.0, resistance=0.5), Inductor("L", inductance=1e-3),
            Capacitor("C", capacitance=1e-3), ResistiveLoad("load", resistance=2.0))
    sim = g.compile(dt=1e-3, method="rk4", engine="python")
    res = sim.run(0.2, inputs={"ch.delta": 1.0}, log_every=50)
    before = {r.element: (r.e_in, r.e_out, r.lost, r.stored) for r in res.energy_audit()}
    assert before["L"][0] > 1e-3  # the battery delivered energy into the inductor
    assert ("link", "bat.out → L.in", "power") in sim.layout.audit
    g.remove("bat")
    g.replace("ch", Chassis("ch", mass=5.0))
    assert "bat" in sim.graph.elements and "bat" in res.graph.elements
    assert sim.graph.elements["ch"].params.mass == 1.0
    after = {r.element: (r.e_in, r.e_out, r.lost, r.stored) for r in res.energy_audit()}
    assert after == before


def two_source_bus(c=1e-3, r=2.0):
    from emr.library import DCBus
    g = emr.Graph("bus2")
    bus = DCBus("bus", n_inputs=2)
    g.chain(VoltageSource("b1", voltage=10.0, resistance=0.1), Inductor("L1", inductance=1e-3), bus)
    g.chain(VoltageSource("b2", voltage=12.0, resistance=0.1), Inductor("L2", inductance=1e-3), bus)
    g.chain(bus, Capacitor("C", capacitance=c), ResistiveLoad("load", resistance=r))
    return g


def test_evaluate_gives_every_variable_at_one_instant():
    sim = two_source_bus().compile(dt=1e-4, method="euler", engine="python")
    now = sim.evaluate(0.0, initial={"C.u": 8.0, "L1.i": 1.0, "L2.i": 3.0})
    assert set(now) == set(sim.layout.states) | set(sim.layout.values)
    assert now["load.i"] == 8.0 / 2.0 and now["C.u"] == 8.0
    assert now["b1.u"] == pytest.approx(10.0 - 0.1 * 1.0)  # u = E - R i
    # the run set-up is public: tables in input order, the state vector a run starts from
    x, _v = sim.initial_state({"C.u": 8.0})
    assert x[sim.layout.states.index("C.u")] == 8.0 and x.size == sim.layout.n_total
    assert sim.input_tables({}, 0.0, 1.0) == [] and sim.inputs == []
    acc = accel_graph().compile(dt=1e-3, method="euler", engine="python")
    (_times, vals), = acc.input_tables({"ch.delta": ([0.0, 1.0], [0.0, 2.0])}, 0.0, 1.0)
    assert list(vals) == [0.0, 2.0]
    assert acc.evaluate(0.5, {"ch.delta": ([0.0, 1.0], [0.0, 2.0])})["ch.delta"] == 1.0
    with pytest.raises(InputError, match="has no input 'ch.nope'"):
        acc.evaluate(0.0, {"ch.nope": 1.0})


def test_with_params_runs_the_same_loop_with_other_values():
    sim = two_source_bus().compile(dt=1e-4, method="euler", cache=False)
    other = sim.with_params({"C.capacitance": 2e-3, "load.resistance": 4.0})
    assert other._ns["_loop"] is sim._ns["_loop"] and other.source == sim.source
    ref = two_source_bus(c=2e-3, r=4.0).compile(dt=1e-4, method="euler", cache=False)
    a = other.run(0.05, log_every=50)
    b = ref.run(0.05, log_every=50)
    np.testing.assert_array_equal(a.data, b.data)
    assert sim.run(0.05, log_every=50).final("C.u") != a.final("C.u")  # the original keeps its values
    assert a.energy_audit().row("C").stored == b.energy_audit().row("C").stored  # C u²/2 with the new C
    assert other.graph.elements["C"].params.capacitance == 2e-3
    assert sim.graph.elements["C"].params.capacitance == 1e-3


@pytest.mark.parametrize("changes, message", [
    ({"nope.capacitance": 1.0}, r"parameter 'nope.capacitance': graph 'bus2' has no element 'nope'"),
    ({"C.capacitence": 1.0}, r"element 'C': unknown parameter 'capacitence'.*did you mean 'capacitance'"),
    ({"C.capacitance": -1.0}, r"element 'C': parameter 'capacitance'"),
    ({"C.capacitance": math.inf}, r"element 'C': parameter 'capacitance'.*is inf"),
    ({"capacitance": 1.0}, r"parameter key 'capacitance': give 'element.parameter'"),
    ({"bus.n_inputs": 3}, r"element 'bus': changing 'n_inputs' changes the generated loop"),
])
def test_with_params_refuses_what_it_cannot_change(changes, message):
    sim = two_source_bus().compile(dt=1e-4, method="euler", engine="python")
    with pytest.raises(emr.ParameterError, match=message):
        sim.with_params(changes)
