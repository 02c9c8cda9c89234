"""Conflicts of association resolved by permutation and merging (emr/conflicts.py)."""
from __future__ import annotations

import math

import numpy as np
import pytest

import emr
from emr import FLOW, IN, OUT, ROTATION, CausalityError, MonoConversion, Port
from emr.library import (Capacitor, Chassis, CurrentSource, DCBus, DCMachine, Gearbox, Inductor,
                         ResistiveLoad, RoadLoad, ShaftInertia, VoltageSource, Wheel)

J, F_J, RATIO, RADIUS, MASS, B = 0.05, 0.01, 8.0, 0.3, 1000.0, 2.0
K = RATIO / RADIUS  # Ω_J = K v


def parallel_capacitors(c1=1e-3, c2=2e-3, leak1=0.0, leak2=0.0):
    g = emr.Graph("parallel-C")
    bus = DCBus("bus", n_inputs=2)
    g.chain(CurrentSource("I1", current=2.0), Capacitor("C1", capacitance=c1, leakage=leak1), bus)
    g.chain(CurrentSource("I2", current=1.0), bus)
    g.chain(bus, Capacitor("C2", capacitance=c2, leakage=leak2), ResistiveLoad("R", resistance=10.0))
    return g


def shaft_chain(inertia=J, mass=MASS, damping=B, shaft=True):
    g = emr.Graph("shaft")
    parts = [VoltageSource("bat", voltage=200.0, resistance=0.1),
             Inductor("L", inductance=1e-3, resistance=0.01), DCMachine("mot", k=0.5)]
    if shaft:
        parts.append(ShaftInertia("J", inertia=inertia, friction=F_J))
    parts += [Gearbox("gear", ratio=RATIO), Wheel("wheel", radius=RADIUS),
              Chassis("ch", mass=mass, damping=damping),
              RoadLoad("road", mass=1000.0, rolling=0.01, drag_coefficient=0.3, frontal_area=2.0)]
    g.chain(*parts)
    return g


def assert_same_run(a, b, atol):
    """Every variable of ``b`` equal in ``a`` (compared by name: link order may differ)."""
    assert b.names and set(b.names) <= set(a.names)
    np.testing.assert_array_equal(a.t, b.t)
    for name in b.names:
        np.testing.assert_allclose(a[name], b[name], rtol=1e-13, atol=atol, err_msg=name)


def run(g, t_end, dt):
    return g.compile(dt=dt, method="rk4", engine="python").run(t_end, log_every=10)


def test_parallel_capacitors_merge_into_c1_plus_c2():
    g = parallel_capacitors(leak1=1e-3, leak2=2e-3)
    resolved, merges = g.resolve_conflicts()
    assert len(merges) == 1
    m = merges[0]
    assert (m.kept, m.removed, m.chain, m.gain, m.coefficient) == ("C2", "C1", ("C1", "bus", "C2"), 1.0,
                                                                   "capacitance")
    assert m.after == pytest.approx(3e-3, rel=1e-15)
    assert m.damping_added == pytest.approx(1e-3, rel=1e-15)
    assert str(m) == "merged 'C1' into 'C2' through C1 – bus – C2: capacitance = 0.002 + 0.001·1² = 0.003"
    assert resolved["C2"].params.capacitance == pytest.approx(3e-3, rel=1e-15)
    assert resolved["C2"].params.leakage == pytest.approx(3e-3, rel=1e-15)
    assert "C1" not in resolved.elements
    assert sorted(str(ln) for ln in resolved.links) == ["C2.out → R.in", "I1.out → bus.in1", "I2.out → bus.in2",
                                                       "bus.out → C2.in"]
    assert resolved.problems() == []
    # the given graph is left as it was
    assert "C1" in g.elements and len(g.problems()) == 1


def test_parallel_capacitors_simulate_like_the_hand_merged_graph_and_the_circuit():
    resolved, _ = parallel_capacitors().resolve_conflicts()
    hand = emr.Graph("hand")
    bus = DCBus("bus", n_inputs=2)
    hand.chain(CurrentSource("I1", current=2.0), bus)
    hand.chain(CurrentSource("I2", current=1.0), bus)
    hand.chain(bus, Capacitor("C2", capacitance=3e-3), ResistiveLoad("R", resistance=10.0))
    a, b = run(resolved, 0.1, 1e-4), run(hand, 0.1, 1e-4)
    np.testing.assert_allclose(a["C2.u"], b["C2.u"], rtol=1e-13, atol=0.0)
    # (C1 + C2) du/dt = I1 + I2 - u / R
    exact = 30.0 * (1.0 - np.exp(-a.t / (10.0 * 3e-3)))
    np.testing.assert_allclose(a["C2.u"], exact, rtol=1e-9, atol=1e-9)
    assert a.energy_audit().max_relative_error < 1e-9


def test_series_inductors_merge_into_l1_plus_l2_and_r1_plus_r2():
    g = emr.Graph("series-L")
    g.chain(VoltageSource("bat", voltage=10.0, resistance=0.2), Inductor("L1", inductance=1e-3, resistance=0.5),
            Inductor("L2", inductance=2e-3, resistance=1.5), Capacitor("C", capacitance=1e-2),
            ResistiveLoad("R", resistance=4.0))
    resolved, (m,) = g.resolve_conflicts()
    assert (m.kept, m.removed, m.chain) == ("L2", "L1", ("L1", "L2"))
    L2 = resolved["L2"].params
    assert (L2.inductance, L2.resistance) == (pytest.approx(3e-3, rel=1e-15), pytest.approx(2.0, rel=1e-15))
    assert list(resolved.elements) == ["bat", "L2", "C", "R"]
    assert [str(ln) for ln in resolved.links][-1] == "bat.out → L2.in"
    hand = emr.Graph("hand")
    hand.chain(VoltageSource("bat", voltage=10.0, resistance=0.2), Inductor("L2", inductance=3e-3, resistance=2.0),
               Capacitor("C", capacitance=1e-2), ResistiveLoad("R", resistance=4.0))
    a, b = run(resolved, 0.2, 1e-4), run(hand, 0.2, 1e-4)
    assert_same_run(a, b, atol=1e-13)
    assert a.final("L2.i") == pytest.approx(10.0 / 6.2, rel=1e-3)


def test_shaft_inertia_through_gearbox_and_wheel_becomes_m_plus_j_k2():
    resolved, (m,) = shaft_chain().resolve_conflicts()
    assert (m.kept, m.removed, m.chain, m.coefficient) == ("ch", "J", ("J", "gear", "wheel", "ch"), "mass")
    assert m.gain == pytest.approx(K, rel=1e-15)
    ch = resolved["ch"].params
    assert ch.mass == pytest.approx(MASS + J * K ** 2, rel=1e-15)
    assert ch.damping == pytest.approx(B + F_J * K ** 2, rel=1e-15)
    assert f"mass = 1000 + 0.05·{K:g}² = {MASS + J * K ** 2:g}" in str(m)
    assert "mot.out → gear.in" in [str(ln) for ln in resolved.links]
    assert resolved.problems() == []
    hand = shaft_chain(mass=MASS + J * K ** 2, damping=B + F_J * K ** 2, shaft=False)
    a, b = run(resolved, 0.3, 2e-4), run(hand, 0.3, 2e-4)
    assert_same_run(a, b, atol=1e-12)
    assert a.final("ch.v") > 1.0  # the vehicle moved: the comparison is not between two zeros
    # the shaft speed the merged model implies is the wheel's through the gear
    np.testing.assert_allclose(a["gear.omega_in"], K * a["ch.v"], rtol=1e-13)


def test_two_capacitors_on_the_branches_merge_one_after_the_other():
    g = emr.Graph("three-C")
    bus = DCBus("bus", n_inputs=2)
    g.chain(CurrentSource("I1", current=1.0), Capacitor("Ca", capacitance=1.0), bus)
    g.chain(CurrentSource("I2", current=1.0), Capacitor("Cb", capacitance=2.0), bus)
    g.chain(bus, Capacitor("Cc", capacitance=4.0), ResistiveLoad("R", resistance=1.0))
    resolved, merges = g.resolve_conflicts()
    assert [(m.removed, m.kept) for m in merges] == [("Ca", "Cc"), ("Cb", "Cc")]
    assert resolved["Cc"].params.capacitance == 7.0
    assert resolved.problems() == []


def test_a_graph_without_conflict_is_returned_unchanged():
    g = emr.Graph("plain")
    g.chain(VoltageSource("bat", voltage=1.0), Inductor("L", inductance=1.0), Capacitor("C", capacitance=1.0),
            ResistiveLoad("R", resistance=1.0))
    resolved, merges = g.resolve_conflicts()
    assert merges == [] and resolved is not g
    assert list(resolved.elements) == list(g.elements)


class Coupler(MonoConversion):
    """A speed-passing conversion without a constant ratio declared (no tie_gain)."""

    ports = {"in": Port(ROTATION, IN, FLOW, effort="T1", flow="w1"),
             "out": Port(ROTATION, OUT, "effort", effort="T2", flow="w2")}

    @staticmethod
    def w1(p, w2):
        return w2

    @staticmethod
    def T2(p, T1):
        return T1


class BareInertia(ShaftInertia):
    """An inertia that does not name its storage coefficient."""

    coefficient = None


def test_a_tie_without_constant_ratio_cannot_be_merged():
    g = emr.Graph("no-ratio")
    g.chain(VoltageSource("bat", voltage=1.0), Inductor("L", inductance=1.0), DCMachine("mot", k=1.0),
            ShaftInertia("J1", inertia=1.0), Coupler("c"), ShaftInertia("J2", inertia=1.0),
            emr.library.TorqueLoad("load"))
    assert [p.elements for p in g.problems()] == [["J1", "J2"]]
    with pytest.raises(CausalityError, match=r"the tie between 'J1' and 'J2' has no constant ratio "
                                             r"\(a conversion declares no tie_gain\)"):
        g.resolve_conflicts()


def test_an_accumulation_without_coefficient_cannot_be_merged():
    g = emr.Graph("no-coef")
    g.chain(VoltageSource("bat", voltage=1.0), Inductor("L", inductance=1.0), DCMachine("mot", k=1.0),
            BareInertia("J1", inertia=1.0), ShaftInertia("J2", inertia=1.0), emr.library.TorqueLoad("load"))
    with pytest.raises(CausalityError, match=r"'J1' \(BareInertia\) declares no storage coefficient"):
        g.resolve_conflicts()


def test_merge_keeps_the_stored_energy_of_the_permuted_inertia():
    # ½ J Ω² with Ω = K v is ½ (J K²) v²: the merged mass stores the inertia's energy
    v = 3.7
    resolved, _ = shaft_chain().resolve_conflicts()
    e_merged = resolved["ch"].relations["stored"](resolved["ch"].params.as_tuple(), v)
    e_parts = 0.5 * MASS * v ** 2 + 0.5 * J * (K * v) ** 2
    assert math.isclose(e_merged, e_parts, rel_tol=1e-14)


class FixedRatio(MonoConversion):
    """An ideal DC transformer of fixed ratio: u_1 = n u_2, i_2 = n i_1."""

    ports = {"in": Port(emr.ELECTRICAL, IN, "effort", effort="u1", flow="i1"),
             "out": Port(emr.ELECTRICAL, OUT, FLOW, effort="u2", flow="i2")}

    @staticmethod
    def tie_gain(p):
        return 0.5  # i_1 / i_2

    @staticmethod
    def u1(p, u2):
        return 2.0 * u2

    @staticmethod
    def i2(p, i1):
        return 2.0 * i1


class FixedRatioReversed(MonoConversion):
    """The same ratio with the other causality: i_1 = n i_2, u_2 = n u_1."""

    ports = {"in": Port(emr.ELECTRICAL, IN, FLOW, effort="u1", flow="i1"),
             "out": Port(emr.ELECTRICAL, OUT, "effort", effort="u2", flow="i2")}

    @staticmethod
    def tie_gain(p):
        return 2.0

    @staticmethod
    def i1(p, i2):
        return 2.0 * i2

    @staticmethod
    def u2(p, u1):
        return 2.0 * u1


def test_the_accumulation_at_the_link_is_the_one_merged_when_the_other_sits_behind_a_conversion():
    # L1 – n – L2: the doubly imposed link is n.out → L2.in; L2 goes, L1 carries L2 seen through n
    g = emr.Graph("xfo")
    g.chain(VoltageSource("bat", voltage=10.0, resistance=0.1), Inductor("L1", inductance=1e-3, resistance=0.2),
            FixedRatio("n"), Inductor("L2", inductance=2e-3, resistance=0.4), Capacitor("C", capacitance=1e-3),
            ResistiveLoad("R", resistance=2.0))
    resolved, (m,) = g.resolve_conflicts()
    assert (m.kept, m.removed, m.chain, m.gain) == ("L1", "L2", ("L1", "n", "L2"), 2.0)
    # i_L2 = 2 i_L1: ½ L1 i1² + ½ L2 (2 i1)² = ½ (L1 + 4 L2) i1²
    assert resolved["L1"].params.inductance == pytest.approx(1e-3 + 4 * 2e-3, rel=1e-15)
    assert resolved["L1"].params.resistance == pytest.approx(0.2 + 4 * 0.4, rel=1e-15)
    assert resolved.problems() == []
    assert "n.out → C.in" in [str(ln) for ln in resolved.links]
    hand = emr.Graph("hand")
    hand.chain(VoltageSource("bat", voltage=10.0, resistance=0.1), Inductor("L1", inductance=9e-3, resistance=1.8),
               FixedRatio("n"), Capacitor("C", capacitance=1e-3), ResistiveLoad("R", resistance=2.0))
    a, b = run(resolved, 0.03, 2e-5), run(hand, 0.03, 2e-5)
    assert_same_run(a, b, atol=1e-13)
    assert a.energy_audit().max_relative_error < 1e-9


def test_two_accumulations_both_behind_conversions_are_refused():
    g = emr.Graph("behind")
    g.chain(VoltageSource("bat", voltage=10.0), Inductor("L1", inductance=1e-3), FixedRatio("n1"),
            FixedRatioReversed("n2"), Inductor("L2", inductance=1e-3), Capacitor("C", capacitance=1e-3),
            ResistiveLoad("R", resistance=2.0))
    (p,) = g.problems()
    assert p.elements == ["L1", "L2"] and "L1 – n1 – n2 – L2" in p.message
    with pytest.raises(CausalityError, match=r"'L1' and 'L2' both sit behind conversions \(L1 – n1 – n2 – L2\): "
                                             r"merging one would need the causality of a conversion reversed"):
        g.resolve_conflicts()


class StiffChassis(Chassis):
    """A chassis whose class names no damping parameter for the merging rule."""

    damping = None


def test_damping_that_cannot_be_carried_is_refused_not_dropped():
    g = shaft_chain()
    g.replace("ch", StiffChassis("ch", mass=MASS))
    with pytest.raises(CausalityError, match=r"'J' has damping friction = 0.01 but 'ch' \(StiffChassis\) declares "
                                             r"no damping parameter to carry it"):
        g.resolve_conflicts()
    g.replace("J", ShaftInertia("J", inertia=J))  # no friction: nothing is lost
    resolved, (m,) = g.resolve_conflicts()
    assert resolved["ch"].params.mass == pytest.approx(MASS + J * K ** 2, rel=1e-15)


def test_two_driven_wheels_on_one_chassis_merge_both_inertias():
    from emr.library import WheelCoupling

    g = emr.Graph("2wd")
    wc = WheelCoupling("wc", n_inputs=2)
    for k in (1, 2):
        g.chain(VoltageSource(f"bat{k}", voltage=100.0, resistance=0.1),
                Inductor(f"L{k}", inductance=1e-3, resistance=0.01), DCMachine(f"mot{k}", k=0.5),
                ShaftInertia(f"J{k}", inertia=J * k, friction=F_J), Gearbox(f"gear{k}", ratio=RATIO),
                Wheel(f"wheel{k}", radius=RADIUS), wc)
    g.chain(wc, Chassis("ch", mass=MASS), RoadLoad("road", mass=MASS, rolling=0.01))
    assert [p.elements for p in g.problems()] == [["J1", "ch"], ["J2", "ch"]]
    resolved, merges = g.resolve_conflicts()
    assert [m.chain for m in merges] == [("J1", "gear1", "wheel1", "wc", "ch"), ("J2", "gear2", "wheel2", "wc", "ch")]
    assert resolved["ch"].params.mass == pytest.approx(MASS + 3 * J * K ** 2, rel=1e-14)
    assert resolved["ch"].params.damping == pytest.approx(2 * F_J * K ** 2, rel=1e-14)
    res = run(resolved, 0.1, 2e-4)
    assert res.final("ch.v") > 0.1 and res.final("L1.i") == pytest.approx(res.final("L2.i"), rel=1e-12)
    assert res.energy_audit().max_relative_error < 1e-8  # RK4 at dt = 2e-4 s (measured 1.2e-9)


# --- every causality problem says what to change -------------------------------------------
def _message(g, kind):
    (p,) = [p for p in g.problems() if p.kind == kind]
    return p.message


def test_a_conflict_of_association_says_merge_or_put_the_other_storage_between():
    from emr.check import CONFLICT

    series = emr.Graph("series-L").chain(VoltageSource("bat", voltage=10.0), Inductor("L1", inductance=1e-3),
                                         Inductor("L2", inductance=1e-3), ResistiveLoad("R", resistance=2.0))
    assert _message(series, CONFLICT).endswith(
        "fix: merge them into one equivalent accumulation (Graph.resolve_conflicts() does it, keeping their stored "
        "energy), or put a Capacitor between 'L1' and 'L2' so that each imposes its own i")
    # two capacitors on a bus: an inductor between one of them and the bus
    assert "or put an Inductor between 'C1' and 'C2' so that each imposes its own u" in _message(
        parallel_capacitors(), CONFLICT)
    # an inertia tied to the chassis through gearbox and wheel: merged, or a Chassis/ShaftInertia
    # cannot go between (both impose a speed): an accumulation imposing the torque does
    assert "or put an accumulation that imposes T [N·m] between 'J' and 'ch'" in _message(shaft_chain(), CONFLICT)


def test_a_conflict_the_rule_cannot_merge_says_why_and_the_other_fix():
    from emr.check import CONFLICT

    g = emr.Graph("no-ratio")
    g.chain(VoltageSource("bat", voltage=1.0), Inductor("L", inductance=1.0), DCMachine("mot", k=1.0),
            ShaftInertia("J1", inertia=1.0), Coupler("c"), ShaftInertia("J2", inertia=1.0),
            emr.library.TorqueLoad("load"))
    assert _message(g, CONFLICT).endswith(
        "fix: Graph.resolve_conflicts() cannot merge them (the tie between 'J1' and 'J2' has no constant ratio (a "
        "conversion declares no tie_gain)): merge them by hand, or put an accumulation that imposes T [N·m] between "
        "'J1' and 'J2' so that each imposes its own Ω")
    with pytest.raises(CausalityError, match=r"no constant ratio \(a conversion declares no tie_gain\): merge them "
                                             r"by hand, or put an accumulation that imposes T \[N·m\] between 'J1' "
                                             r"and 'J2'"):
        g.resolve_conflicts()


def test_a_source_straight_onto_a_capacitor_says_put_an_inductor_between():
    from emr.check import DOUBLE, NONE

    g = emr.Graph("vc").chain(VoltageSource("bat", voltage=10.0, resistance=0.1), Capacitor("C", capacitance=1e-3),
                              ResistiveLoad("R", resistance=2.0))
    assert _message(g, DOUBLE) == (
        "effort u [V] of link bat.out → C.in is imposed by both 'bat.u' and 'C.u'; fix: put an Inductor between "
        "'bat' and 'C' (it receives u from both and imposes i; its series resistance can take the source's 0.1 Ω), "
        "or make 'bat' a source that imposes i (CurrentSource)")
    assert _message(g, NONE).endswith("both expect it): the same fix as for its effort imposed twice")
    # the fix works: the inductor between them, carrying the source's resistance
    fixed = emr.Graph("vLc").chain(VoltageSource("bat", voltage=10.0), Inductor("L", inductance=1e-3, resistance=0.1),
                                   Capacitor("C", capacitance=1e-3), ResistiveLoad("R", resistance=2.0))
    assert fixed.problems() == []
    # the dual: a current source onto an inductor
    g = emr.Graph("iL").chain(CurrentSource("s", current=1.0), Inductor("L", inductance=1e-3),
                              ResistiveLoad("R", resistance=2.0))
    assert _message(g, DOUBLE).endswith("fix: put a Capacitor between 's' and 'L' (it receives i from both and "
                                        "imposes u), or make 's' a source that imposes u (VoltageSource)")


def test_two_sources_and_a_conversion_without_a_fitting_form_say_what_to_change():
    from emr.check import DOUBLE
    from emr.library import Chopper, VoltageSink

    g = emr.Graph("vv").chain(VoltageSource("s", voltage=1.0), VoltageSink("k", voltage=1.0))
    assert _message(g, DOUBLE).endswith("fix: put an Inductor between 's' and 'k' (it receives u from both and "
                                        "imposes i), or replace one of them by a source that imposes i "
                                        "(CurrentSource)")
    g = emr.Graph("vcv").chain(VoltageSource("s", voltage=1.0), Chopper("ch"), VoltageSink("k", voltage=1.0))
    assert _message(g, DOUBLE).endswith("fix: 'ch' (Chopper) has no causal form that receives u here (its other "
                                        "links decide its causality): put an Inductor between 's' and 'ch' (it "
                                        "receives u from both and imposes i), or change what the elements beyond "
                                        "it impose")


def test_resolve_conflicts_raises_on_what_merging_cannot_resolve():
    g = emr.Graph("vc").chain(VoltageSource("bat", voltage=10.0, resistance=0.1), Capacitor("C", capacitance=1e-3),
                              ResistiveLoad("R", resistance=2.0))
    with pytest.raises(CausalityError) as err:
        g.resolve_conflicts()
    (p,) = err.value.problems
    assert p.elements == ["bat", "C"]
    assert str(p).startswith("imposed by both sides: Graph.resolve_conflicts() merges tied accumulations only and "
                             "cannot resolve this: effort u [V] of link bat.out → C.in is imposed by both")
    assert "fix: put an Inductor between 'bat' and 'C'" in str(p)
    # merges done first are named: two capacitors merged, then the source straight onto the bus
    both = emr.Graph("vCC")
    bus = DCBus("bus", n_inputs=2)
    both.chain(VoltageSource("bat", voltage=10.0), bus)
    both.chain(CurrentSource("I", current=1.0), Capacitor("C1", capacitance=1e-3), bus)
    both.chain(bus, Capacitor("C2", capacitance=1e-3), ResistiveLoad("R", resistance=2.0))
    with pytest.raises(CausalityError, match=r"cannot resolve this \(after merged 'C1' into 'C2'"):
        both.resolve_conflicts()
    # a valid graph still resolves to itself, with nothing merged
    ok, merges = shaft_chain(shaft=False).resolve_conflicts()
    assert merges == [] and ok.problems() == []


def test_the_other_problems_say_their_fix_too():
    from emr.check import FEED, LOOP, UNCONNECTED

    g = emr.Graph("open").chain(VoltageSource("bat", voltage=1.0), Inductor("L", inductance=1.0))
    assert _message(g, UNCONNECTED).endswith("is not linked; fix: link it (g.connect('L.out', 'other.in')), end "
                                             "the chain there with a source, or remove the element")
    loop = emr.Graph("loop").chain(VoltageSource("bat", voltage=10.0, resistance=0.5),
                                   ResistiveLoad("load", resistance=2.0))
    assert _message(loop, LOOP).endswith("fix: put an accumulation on the loop (an inductor or a capacitor between "
                                         "two of its elements: its state breaks the cycle)")
    fed = shaft_chain()
    fed.feeds["road.slope"] = "nowhere.x"
    assert "fix: feed it a variable of the graph (g.feed('road.slope', 'element.variable'))" in _message(fed, FEED)
