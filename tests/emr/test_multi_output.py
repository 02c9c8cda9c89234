"""Relations with several outputs (`emr.computes`), on elements the library does not have.

* a continuously variable transmission (``Variator``): its ratio, an exponential law of
  its tuning input, is computed once for the torque it imposes downstream and the speed
  it imposes upstream;
* a sampled rotating phasor (``Phasor``): one relation turns its two discrete states,
  another gives its cartesian parts x and y at once.

Each is checked, compiled with numba and run against the analytic answer, audited,
drawn, and inverted through (an inverse declared) or refused (none declared); the plain
Python engine counts the calls of a relation of two outputs.
"""
from __future__ import annotations

import math

import numpy as np
import pytest
from pydantic import Field

import emr
import diagrams
from diagrams import UnknownKindWarning
from diagrams.scene import build_scene
from emr import EFFORT, FLOW, IN, OUT, ROTATION, ControlBlock, DefinitionError, MonoConversion, Params, Port, Var
from emr.library import Chopper, DCMachine, Inductor, ShaftInertia, VoltageSource
from inversion import InversionError, derive_control

K_LO, K_HI = 0.5, 4.0


class Variator(MonoConversion):
    """A continuously variable transmission, lossy one way (motoring).

    .. math:: k = k_{lo} (k_{hi}/k_{lo})^m, \\qquad T_{out} = k\\,\\eta\\,T_{in}, \\qquad
              \\Omega_{in} = k\\,\\Omega_{out}
    """

    class Params(Params):
        k_lo: float = Field(gt=0, description="ratio at m = 0 [-]")
        k_hi: float = Field(gt=0, description="ratio at m = 1 [-]")
        efficiency: float = Field(1.0, gt=0, le=1, description="efficiency η [-]")

    ports = {"in": Port(ROTATION, IN, FLOW, effort="T_in", flow="omega_in"),
             "out": Port(ROTATION, OUT, EFFORT, effort="T_out", flow="omega_out")}
    inputs = {"m": Var("-", "ratio setting (0: k_lo, 1: k_hi)", 0.5)}

    @staticmethod
    @emr.computes("T_out", "omega_in")
    def transmit(p, m, T_in, omega_out):
        k = p.k_lo * (p.k_hi / p.k_lo) ** m
        return k * p.efficiency * T_in, k * omega_out

    @staticmethod
    def loss(p, m, T_in, omega_out):
        k = p.k_lo * (p.k_hi / p.k_lo) ** m
        return (1.0 - p.efficiency) * k * T_in * omega_out

    @staticmethod
    def inv__T_out__T_in(p, T_out, m, omega_out):
        return T_out / (p.k_lo * (p.k_hi / p.k_lo) ** m * p.efficiency)


class BareVariator(MonoConversion):
    """The same transmission, declaring no inverse."""

    Params = Variator.Params
    ports = Variator.ports
    inputs = Variator.inputs
    transmit = Variator.__dict__["transmit"]


def drive(variator=Variator) -> emr.Graph:
    """24 V source, chopper, armature, DC machine, variator, rotor with viscous friction."""
    g = emr.Graph("cvt-drive")
    g.chain(VoltageSource("src", voltage=24.0), Chopper("chop"), Inductor("arm", inductance=1e-3, resistance=0.3),
            DCMachine("mot", k=0.05), variator("cvt", k_lo=K_LO, k_hi=K_HI, efficiency=0.9),
            ShaftInertia("rotor", inertia=2e-3, friction=1e-3), _Brake("brake"))
    return g


class _Brake(emr.Source):
    """A shaft end at zero torque (the rotor's friction is the load)."""

    ports = {"in": Port(ROTATION, IN, EFFORT, effort="T", flow="omega")}

    @staticmethod
    def T(p):
        return 0.0


def steady_speed(m, duty=0.5):
    # at rest of the armature current and the rotor: k_M i = T_in, k eta T_in = f w, u = k_M k w + R i
    k, eta, km, r, f, u = K_LO * (K_HI / K_LO) ** m, 0.9, 0.05, 0.3, 1e-3, 24.0 * duty
    w = u / (km * k + r * f / (k * eta * km))
    return w, f * w / (k * eta * km)


# --- the definition check --------------------------------------------------------------------

def test_the_relation_is_read_with_its_outputs_and_the_graph_has_one_producer_each():
    g = drive()
    cvt = g.elements["cvt"]
    assert cvt.relation_outputs("transmit") == ("T_out", "omega_in")
    assert cvt.producer("omega_in") == ("transmit", 1) and cvt.producer("loss") == ("loss", None)
    vg = g.variables()
    for q, k in (("cvt.T_out", 0), ("cvt.omega_in", 1)):
        assert (vg.vars[q].relation, vg.vars[q].position) == ("transmit", k)
        assert sorted(vg.vars[q].args) == ["cvt.m", "mot.T", "rotor.omega"]
    assert vg.dag.has_edge("rotor.omega", "cvt.omega_in") and vg.dag.has_edge("mot.T", "cvt.T_out")
    g.check()  # raises on a problem


def test_two_relations_claiming_a_variable_are_refused_naming_element_relation_and_variable():
    with pytest.raises(DefinitionError) as err:
        class Twice(Variator):
            @staticmethod
            def omega_in(p, m, omega_out):
                return omega_out
    msg = str(err.value)
    assert "'Twice'" in msg and "'omega_in'" in msg and "'transmit'" in msg and "two relations" in msg


@pytest.mark.parametrize("outputs, words", [
    (("T_out", "T_in"), "'T_in', which is neither a variable the element imposes"),
    (("T_out", "k"), "'k', which is neither"),
])
def test_outputs_that_are_no_variable_the_element_computes_are_refused(outputs, words):
    with pytest.raises(DefinitionError, match=words):
        class Wrong(MonoConversion):
            ports = Variator.ports
            inputs = Variator.inputs

            @staticmethod
            @emr.computes(*outputs)
            def transmit(p, m, T_in, omega_out):
                return T_in, omega_out


@pytest.mark.parametrize("name, outputs, words", [
    ("turn", ("next_c", "next_q"), "'next_q', which updates no declared discrete state 'q'"),
    ("turn", ("w", "x"), "'w', a state: a state is integrated from its derivative 'd_w'"),
    ("x", ("x", "y"), "relation 'x' of several outputs needs a name of its own"),
])
def test_a_block_s_relation_of_several_outputs_names_what_it_may_compute(name, outputs, words):
    # a block with an input r, internals x and y, discrete states c and s, a state w; each
    # variable the relation of several outputs does not compute gets a relation of its own
    ns = {"inputs": {"r": Var("-", "magnitude")}, "internals": {"x": Var("-", "x"), "y": Var("-", "y")},
          "discrete": {"c": Var("-", "c"), "s": Var("-", "s")}, "states": {"w": Var("-", "w")},
          "d_w": staticmethod(lambda p, w: -w)}
    for key in ("x", "y", "next_c", "next_s"):
        if key not in outputs:
            ns[key] = staticmethod(lambda p, r: r)
    ns[name] = staticmethod(emr.computes(*outputs)(lambda p, r: (r, r)))
    with pytest.raises(DefinitionError, match=words):
        type("Wrong", (ControlBlock,), ns)


@pytest.mark.parametrize("outputs, words", [(("x",), "two or more"), (("d_x", "y"), "derivative"),
                                            (("loss", "y"), "energy audit"), (("x", "x"), "named twice"),
                                            (("x", "next_z"), "mixes")])
def test_the_decorator_refuses_what_no_relation_of_several_outputs_computes(outputs, words):
    with pytest.raises(DefinitionError, match=words):
        emr.computes(*outputs)


# --- compiled, run, audited ------------------------------------------------------------------

def test_the_compiled_drive_reaches_the_analytic_steady_state_and_its_audit_closes():
    sim = drive().compile(dt=1e-4, method="rk4")
    # one call a pass, both results unpacked (the loop holds the evaluation once, _eval once)
    calls = [line.strip() for line in sim.source.splitlines() if "R_cvt__transmit(" in line]
    assert len(calls) == 2 and all(c.startswith("v_") and ", v_" in c.split("=")[0] for c in calls)
    res = sim.run(6.0, {"chop.m": 0.5, "cvt.m": 0.25})
    w, i = steady_speed(0.25)
    k = K_LO * (K_HI / K_LO) ** 0.25
    assert res["rotor.omega"][-1] == pytest.approx(w, rel=1e-6)
    assert res["arm.i"][-1] == pytest.approx(i, rel=1e-5)
    assert res["cvt.omega_in"][-1] == pytest.approx(k * res["rotor.omega"][-1], rel=1e-12)
    assert res["cvt.T_out"][-1] == pytest.approx(k * 0.9 * 0.05 * res["arm.i"][-1], rel=1e-12)
    audit = res.energy_audit()
    row = audit.row("cvt")
    assert row.lost == pytest.approx(0.1 * row.e_in, rel=1e-9) and row.lost > 1.0
    assert audit.max_relative_error < 1e-9


COUNT = {"phasor": 0, "magnitude": 0}


class Phasor(ControlBlock):
    """A sampled rotating phasor: two discrete states turned by one update, read in cartesian form.

    .. math:: (c, s)_{k+1} = R(\\omega T_s)\\,(c, s)_k, \\qquad (x, y) = r\\,(c, s)
    """

    kind = "phasor"
    sample_time = 0.01

    class Params(Params):
        omega: float = Field(description="angular speed [rad/s]")

    inputs = {"r": Var("-", "magnitude", 2.0)}
    internals = {"x": Var("-", "real part"), "y": Var("-", "imaginary part")}
    discrete = {"c": Var("-", "cosine of the angle", 1.0), "s": Var("-", "sine of the angle", 0.0)}

    @staticmethod
    @emr.computes("x", "y")
    def cartesian(p, r, c, s):
        return r * c, r * s

    @staticmethod
    @emr.computes("next_c", "next_s")
    def rotate(p, c, s):
        a = p.omega * 0.01
        return c * math.cos(a) - s * math.sin(a), s * math.cos(a) + c * math.sin(a)


class CountingPhasor(Phasor):
    """The phasor counting the calls of its relations (plain Python only)."""

    internals = {**Phasor.internals, "m": Var("-", "magnitude, a relation of one output")}

    @staticmethod
    @emr.computes("x", "y")
    def cartesian(p, r, c, s):
        COUNT["phasor"] += 1
        return r * c, r * s

    @staticmethod
    def m(p, x, y):
        COUNT["magnitude"] += 1
        return math.hypot(x, y)


def phasor_graph(cls=Phasor) -> emr.Graph:
    g = emr.Graph("phasor")
    g.add(cls("ph", omega=3.0))
    return g


def test_a_sampled_update_of_two_states_runs_once_and_follows_the_rotation():
    sim = phasor_graph().compile(dt=0.01, method="euler")
    updates = [line.strip() for line in sim.source.splitlines() if "R_ph__rotate(" in line]
    assert updates and all(u.startswith("z0, z1 = R_ph__rotate(") for u in updates)
    res = sim.run(2.0, {"ph.r": 2.0})
    # a block due at step k updates at the end of step k - 1 (emr.codegen.program): the
    # value logged at t_k is the phasor turned k + 1 times (the run's last row, after its
    # last step, is not updated again)
    turns = np.round(res.t[:-1] / 0.01) + 1.0
    assert np.allclose(res["ph.x"][:-1], 2.0 * np.cos(3.0 * 0.01 * turns), rtol=0, atol=1e-12)
    assert np.allclose(res["ph.y"][:-1], 2.0 * np.sin(3.0 * 0.01 * turns), rtol=0, atol=1e-12)


def test_the_plain_python_engine_calls_the_relation_of_two_outputs_once_a_step():
    COUNT.update(phasor=0, magnitude=0)
    res = phasor_graph(CountingPhasor).compile(dt=0.01, method="euler", engine="python").run(0.5, {"ph.r": 2.0})
    assert np.allclose(res["ph.m"], 2.0, rtol=0, atol=1e-12)
    # as many calls as the relation of one output that reads both of its results
    assert COUNT["phasor"] == COUNT["magnitude"] > 50


# --- the inversion -----------------------------------------------------------------------------

def derived():
    return derive_control(drive(), objectives={"rotor.omega": 200.0}, tuning=["chop.m"],
                          limits={"chop.m": (0.0, 1.0)})


def test_the_control_is_derived_through_the_declared_inverse_of_one_output():
    control = derived()
    block = control.block("inv_cvt_T_out")
    assert block.method == "closed-form" and block.relation == "transmit" and block.inverts == "cvt"
    g = control.graph
    assert (g.feeds["inv_cvt_T_out.y_ref"], g.feeds["inv_cvt_T_out.w_m"]) == ("ctl_rotor.T_out_ref", "cvt.m")
    blk = g.elements["inv_cvt_T_out"]
    point = {"y_ref": 1.5, "w_m": 0.25, "w_omega_out": 100.0, "rng0": -2.0, "rng1": 3.0, "T_raw": 0.7}

    def out(name):
        return blk.relations[name](blk.params.as_tuple(), *(point[a] for a in blk.relation_args(name)))

    k = K_LO * (K_HI / K_LO) ** 0.25
    # the machine's torque reference: T_out_ref / (k(m) eta), m measured
    assert out("T_raw") == pytest.approx(1.5 / (k * 0.9), rel=1e-14)
    # the torque the rotor can be given, from the ends of the machine's range: the first
    # output of the relation, k eta T_in
    assert (out("T_out_reach0"), out("T_out_reach1")) == pytest.approx((-2.0 * k * 0.9, 3.0 * k * 0.9), rel=1e-14)


@pytest.mark.slow
def test_the_derived_control_follows_its_speed_through_the_variator():
    res = derived().graph.compile(dt=1e-4, method="rk4").run(4.0, {"cvt.m": 0.25})
    assert res["rotor.omega"][-1] == pytest.approx(200.0, abs=1e-3)
    k = K_LO * (K_HI / K_LO) ** 0.25
    # the machine's torque reference is the rotor's divided by the ratio and the efficiency
    assert res["inv_cvt_T_out.T_ref"][-1] == pytest.approx(res["cvt.T_out"][-1] / (k * 0.9), rel=1e-3)


def test_an_inversion_through_a_relation_of_several_outputs_without_inverse_is_refused_by_name():
    with pytest.raises(InversionError) as err:
        derive_control(drive(BareVariator), objectives={"rotor.omega": 200.0}, tuning=["chop.m"],
                       limits={"chop.m": (0.0, 1.0)})
    msg = str(err.value)
    assert "relation 'transmit' of element 'cvt' (BareVariator)" in msg
    assert "inv__T_out__T_in(p, T_out, m, omega_out)" in msg


def test_an_inverse_of_an_output_the_relation_has_not_is_refused_at_definition():
    with pytest.raises(DefinitionError, match="inverse 'inv__T_in__m' inverts no relation 'T_in'"):
        class Misnamed(Variator):
            @staticmethod
            def inv__T_in__m(p, T_in, omega_out):
                return 0.0


# --- the diagrams -----------------------------------------------------------------------------

def test_the_element_is_drawn_as_one_block_with_both_outputs_leaving_it():
    g = phasor_graph()

    class Reader(ControlBlock):
        inputs = {"u": Var("-", "value read")}
        internals = {"w": Var("-", "the value again")}

        @staticmethod
        def w(p, u):
            return u

    g.add(Reader("rx"), Reader("ry"))
    g.feed("rx.u", "ph.x")
    g.feed("ry.u", "ph.y")
    with pytest.warns(UnknownKindWarning, match="phasor"):
        scene = build_scene(g)
    assert list(scene.pictograms).count("ph") == 1
    assert sorted((s.src, s.label, s.dst) for s in scene.signals) == [("ph", "x", "rx"), ("ph", "y", "ry")]
    with pytest.warns(UnknownKindWarning):
        svg = diagrams.render_svg(g)
    assert svg.count('data-element="ph"') == 1
    svg = diagrams.render_svg(derived().graph)
    assert svg.count('data-element="cvt"') == 1 and svg.count('data-element="inv_cvt_T_out"') == 1


def test_a_relation_added_per_instance_claiming_an_output_is_reported_by_the_check():
    class Patched(Variator):
        def make_relations(self):
            return {"omega_in": lambda p, omega_out: omega_out}

    g = drive(Patched)
    with pytest.raises(emr.CausalityError) as err:
        g.check()
    msg = str(err.value)
    assert "computed twice" in msg and "element 'cvt' (Patched)" in msg
    assert "variable 'omega_in' is computed by two relations, 'omega_in' and 'transmit'" in msg


def test_the_mirrored_form_negates_the_outputs_that_are_through_variables_one_by_one():
    class DragVariator(Variator):
        """The variator with a constant drag torque T_d at its output: T_out = k eta T_in - T_d."""

        class Params(Variator.Params):
            drag: float = Field(0.0, description="drag torque T_d [N·m]")

        mirror = True

        @staticmethod
        @emr.computes("T_out", "omega_in")
        def transmit(p, m, T_in, omega_out):
            k = p.k_lo * (p.k_hi / p.k_lo) ** m
            return k * p.efficiency * T_in - p.drag, k * omega_out

    cvt = DragVariator("cvt", k_lo=K_LO, k_hi=K_HI, efficiency=0.9, drag=0.25)
    forms = cvt.causal_forms()
    assert "reversed" not in forms  # a relation of several outputs is not turned round
    fn = forms["mirrored"].relations["transmit"]
    assert fn.__emr_outputs__ == ("T_out", "omega_in")
    p = cvt.params.as_tuple()
    k = K_LO * (K_HI / K_LO) ** 0.3
    # the torques (rotation's through variables) are counted the other way, in and out;
    # the speed, the other output, is not negated
    assert fn(p, 0.3, 2.0, 50.0) == pytest.approx((k * 0.9 * 2.0 + 0.25, k * 50.0), rel=1e-15)
    assert DragVariator.transmit(p, 0.3, 2.0, 50.0) == pytest.approx((k * 0.9 * 2.0 - 0.25, k * 50.0), rel=1e-15)
