"""The causality check: every problem in one CausalityError (emr/check.py)."""
from __future__ import annotations

import pytest

import emr
from emr import CausalityError
from emr.check import CONFLICT, DOUBLE, FEED, LOOP, NONE, UNCONNECTED
from emr.library import (Capacitor, Chassis, CurrentSource, DCBus, DCMachine, Gearbox, Inductor,
                         ResistiveLoad, RoadLoad, ShaftInertia, VoltageSource, Wheel)


def broken_graph() -> emr.Graph:
    g = emr.Graph("broken")
    # a voltage source straight on a capacitor: u imposed twice, i by nobody; C.out left free
    g.chain(VoltageSource("src", voltage=1.0), Capacitor("C", capacitance=1.0))
    # u = E - R i and i = u / R_load: an algebraic loop
    g.chain(VoltageSource("bat", voltage=10.0, resistance=0.5), ResistiveLoad("load", resistance=2.0))
    # two inductors in series
    g.chain(VoltageSource("bat2", voltage=10.0), Inductor("L1", inductance=1e-3), Inductor("L2", inductance=2e-3),
            Capacitor("C2", capacitance=1e-3), ResistiveLoad("R2", resistance=1.0))
    g.add(Chassis("ch", mass=1.0))
    g.feeds["ch.delta"] = "nowhere.x"
    return g


def test_every_problem_kind_is_listed_in_one_error():
    g = broken_graph()
    with pytest.raises(CausalityError) as info:
        g.check()
    err = info.value
    kinds = [p.kind for p in err.problems]
    assert sorted(set(kinds)) == sorted({UNCONNECTED, DOUBLE, NONE, LOOP, CONFLICT, FEED})
    assert kinds.count(UNCONNECTED) == 3  # C.out, ch.in, ch.out
    msg = str(err)
    assert msg.startswith(f"graph 'broken' has {len(kinds)} causality problem(s):")
    assert "port 'C.out' (electrical, out) is not linked" in msg
    assert "port 'ch.in' (translation, in) is not linked" in msg
    assert "effort u [V] of link src.out → C.in is imposed by both 'src.u' and 'C.u'" in msg
    assert "flow i [A] of link src.out → C.in is imposed by no side ('src.i' and 'C.i_in' both expect it)" in msg
    assert "input 'ch.delta' reads 'nowhere.x', which is no variable of the graph" in msg
    assert "accumulations 'L1' and 'L2' both impose i [A] through the chain L1 – L2" in msg
    assert g.problems() == err.problems


def test_algebraic_loop_prints_the_cycle():
    g = emr.Graph("loop")
    g.chain(VoltageSource("bat", voltage=10.0, resistance=0.5), ResistiveLoad("load", resistance=2.0))
    with pytest.raises(CausalityError, match=r"algebraic loop: (bat\.u → load\.i → bat\.u|load\.i → bat\.u → load\.i)"
                                             r" \(no integration breaks it; elements bat, load\)"):
        g.check()
    (loop,) = g.problems()
    assert loop.elements == ["bat", "load"]
    assert loop.variables[0] == loop.variables[-1] and len(loop.variables) == 3


def test_an_accumulation_breaks_the_loop():
    g = emr.Graph("ok")
    g.chain(VoltageSource("bat", voltage=10.0, resistance=0.5), Inductor("L", inductance=1e-3),
            Capacitor("C", capacitance=1e-3), ResistiveLoad("load", resistance=2.0))
    assert g.check() is g


def parallel_capacitors(c1=1e-3, c2=2e-3) -> emr.Graph:
    """Two current sources on a DC bus, a capacitor on one branch and one after the bus."""
    g = emr.Graph("parallel-C")
    bus = DCBus("bus", n_inputs=2)
    g.chain(CurrentSource("I1", current=2.0), Capacitor("C1", capacitance=c1), bus)
    g.chain(CurrentSource("I2", current=1.0), bus)
    g.chain(bus, Capacitor("C2", capacitance=c2), ResistiveLoad("R", resistance=10.0))
    return g


def series_inductors() -> emr.Graph:
    g = emr.Graph("series-L")
    g.chain(VoltageSource("bat", voltage=10.0, resistance=0.2), Inductor("L1", inductance=1e-3, resistance=0.5),
            Inductor("L2", inductance=2e-3, resistance=1.5), Capacitor("C", capacitance=1e-2),
            ResistiveLoad("R", resistance=4.0))
    return g


def shaft_to_chassis() -> emr.Graph:
    g = emr.Graph("shaft")
    g.chain(VoltageSource("bat", voltage=200.0, resistance=0.1), Inductor("L", inductance=1e-3, resistance=0.01),
            DCMachine("mot", k=0.5), ShaftInertia("J", inertia=0.05, friction=0.01), Gearbox("gear", ratio=8.0),
            Wheel("wheel", radius=0.3), Chassis("ch", mass=1000.0, damping=2.0),
            RoadLoad("road", mass=1000.0, rolling=0.01, drag_coefficient=0.3, frontal_area=2.0))
    return g


@pytest.mark.parametrize("build, a, b, chain, symbol", [
    (parallel_capacitors, "C1", "C2", "C1 – bus – C2", "u [V]"),
    (series_inductors, "L1", "L2", "L1 – L2", "i [A]"),
    (shaft_to_chassis, "J", "ch", "J – gear – wheel – ch", "Ω [rad/s]"),
])
def test_conflict_of_association_names_both_accumulations_and_the_chain(build, a, b, chain, symbol):
    g = build()
    with pytest.raises(CausalityError) as info:
        g.check()
    problems = info.value.problems
    assert [p.kind for p in problems] == [CONFLICT]
    assert problems[0].elements == [a, b]
    assert (f"accumulations '{a}' and '{b}' both impose {symbol} through the chain {chain}"
            in str(info.value))
    assert "Graph.resolve_conflicts" in str(info.value)


def test_three_capacitors_on_a_bus_give_two_conflicts():
    g = emr.Graph("three-C")
    bus = DCBus("bus", n_inputs=2)
    g.chain(CurrentSource("I1", current=1.0), Capacitor("Ca", capacitance=1.0), bus)
    g.chain(CurrentSource("I2", current=1.0), Capacitor("Cb", capacitance=1.0), bus)
    g.chain(bus, Capacitor("Cc", capacitance=1.0), ResistiveLoad("R", resistance=1.0))
    problems = g.problems()
    assert [(p.kind, p.elements) for p in problems] == [(CONFLICT, ["Ca", "Cc"]), (CONFLICT, ["Cb", "Cc"])]


def test_simulation_refuses_an_invalid_graph():
    with pytest.raises(CausalityError, match=r"graph 'series-L' has 1 causality problem"):
        series_inductors().compile(dt=1e-4)


class RatioFromVoltage(emr.ControlBlock):
    """Sets a chopper ratio from a measured voltage."""

    inputs = {"y": emr.Var("V", "measured voltage")}
    internals = {"m": emr.Var("-", "ratio")}

    @staticmethod
    def m(p, y):
        return 0.5 + 1e-3 * y


def test_a_feed_can_close_an_algebraic_loop_and_a_state_breaks_it():
    from emr.library import Chopper

    g = emr.Graph("fed")
    g.chain(VoltageSource("bat", voltage=100.0), Inductor("L", inductance=1e-3), Chopper("chop"),
            Capacitor("C", capacitance=1e-3), ResistiveLoad("R", resistance=5.0))
    g.add(RatioFromVoltage("ctl"))
    g.feed("chop.m", "ctl.m")
    g.feed("ctl.y", "chop.u_h")  # u_h = m u_C and m = f(u_h)
    (p,) = g.problems()
    assert p.kind == LOOP and p.elements == ["chop", "ctl"]
    assert "ctl.m → chop.u_h → ctl.m" in p.message or "chop.u_h → ctl.m → chop.u_h" in p.message
    g.feed("ctl.y", "C.u")  # measuring the capacitor state instead
    assert g.problems() == []
    vg = g.variables()
    assert vg.canonical("chop.m") == "ctl.m" and vg.canonical("ctl.y") == "C.u"
    assert vg.inputs() == []


def test_a_hand_edited_link_across_domains_is_reported():
    from emr.check import MISMATCH
    from emr.graph import Link

    g = emr.Graph("hand")
    g.chain(VoltageSource("bat", voltage=1.0), Inductor("L", inductance=1.0))
    J = ShaftInertia("J", inertia=1.0)
    g.add(J)
    g.links.append(Link(g["L"].port("out"), J.port("in")))
    problems = [p for p in g.problems() if p.kind == MISMATCH]
    assert [str(p) for p in problems] == ["domain mismatch: link L.out → J.in joins port 'L.out' (electrical, out) "
                                          "and port 'J.in' (rotation, in); fix: link ports of one domain and an "
                                          "'out' to an 'in', through a conversion between domains"]
