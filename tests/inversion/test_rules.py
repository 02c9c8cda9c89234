"""Each inversion rule on its own: a resolved-inputs value and an empty assembly made by hand.

No test here goes through `derive_control`: a rule is called on one relation, and the
blocks, feeds, references and gains it adds to the assembly are asserted, with the
generated relations evaluated as plain Python.
"""
import dataclasses
import inspect

import pytest

from emr.examples import ev_demo
from inversion import PI, InversionError
from inversion.assembly import Assembly
from inversion.resolve import Derivation
from inversion.derive import build
from inversion.examples import ev_two_source
from inversion.paths import TuningPath
from inversion.resolve import resolve, resolve_limits, resolve_structure
from inversion.rules import (
    RULES,
    Rule,
    controller,
    direct,
    distribution,
    estimate,
    reference_block,
    rule_for,
    weighting,
)
from inversion.rules.relations import rel_args


def call(block, relation, **values):
    """Evaluate a generated relation of a derived element by argument name."""
    fn = getattr(type(block), relation)
    names = list(inspect.signature(fn).parameters)[1:]
    return fn(block.params, *(values[n] for n in names))


def test_direct_inversion_of_a_conversion_uses_its_declared_inverse():
    g = ev_demo()
    d = Derivation(g, limits={"gear.T_out": (-200.0, 200.0)})
    asm = Assembly.for_graph(g)
    asm.references["wheel.F"] = "ref.F"
    direct(d, asm, "wheel.F", ["gear.T_out"], g.elements["wheel"])
    (b,) = asm.blocks
    assert (b.name, b.kind, b.inverts, b.relation, b.method) == ("inv_wheel_F", "direct", "wheel", "F", "closed-form")
    assert b.reference_of == ["gear.T_out"] and b.reads == "ref.F" and b.measured == ["chassis.v"]
    assert asm.feeds == {"inv_wheel_F.y_ref": "ref.F", "inv_wheel_F.w_v": "chassis.v"}
    assert asm.candidates == {"gear.T_out": [("inv_wheel_F.T_out_ref", "wheel.F")]}
    assert asm.elements == [b.element] and "inv_wheel_F" in asm.names
    assert (b.element.params.lo, b.element.params.hi) == (-200.0, 200.0)
    # F = T / r on a 0.3 m wheel: 300 N wants 90 N·m, clipped at the limit for 3 kN
    assert call(b.element, "T_out_raw", y_ref=300.0, w_v=5.0) == pytest.approx(90.0, rel=1e-12)
    assert call(b.element, "T_out_ref", T_out_raw=90.0) == 90.0
    assert call(b.element, "T_out_ref", T_out_raw=call(b.element, "T_out_raw", y_ref=3000.0, w_v=5.0)) == 200.0
    # the range of the force the limits of the torque leave (inversion.rules.ranges), had it been asked for
    assert "wheel.F" not in asm.ranges


def test_direct_inversion_encloses_its_output_in_the_loop_around_it():
    g = ev_demo()
    asm = Assembly.for_graph(g)
    asm.references["wheel.F"] = "ctl_chassis.F_ref"
    asm.loop_time["wheel.F"] = (0.4, "ctl_chassis")
    direct(Derivation(g), asm, "wheel.F", ["gear.T_out"], g.elements["wheel"])
    assert asm.loop_time["gear.T_out"] == (0.4, "ctl_chassis")


def test_controller_of_an_accumulation_is_tuned_from_the_loop_around_it():
    g = ev_demo()
    d = Derivation(g, limits={"chop.u_h": (0.0, 400.0)}, separation=8.0)
    asm = Assembly.for_graph(g)
    asm.references["L.i"] = "inv_chop_i_O.i_ref"
    asm.loop_time["L.i"] = (0.4, "ctl_chassis")
    controller(d, asm, "L.i", ["chop.u_h"], g.elements["L"])
    (b,) = asm.blocks
    assert (b.name, b.kind, b.inverts, b.relation, b.law) == ("ctl_L", "controller", "L", "d_i", "PI")
    assert b.target_time == pytest.approx(0.4 / 8.0) and b.outer == "ctl_chassis"
    expected = PI().tune(2e-3, 0.05)
    assert {k: b.gains[k] for k in ("kp", "ki")} == pytest.approx({"kp": expected.kp, "ki": expected.ki}, rel=1e-12)
    assert b.separation == pytest.approx(0.4 / b.settling_time)
    assert asm.feeds == {"ctl_L.ref": "inv_chop_i_O.i_ref", "ctl_L.meas": "L.i", "ctl_L.w_u_in": "bat.u"}
    assert asm.candidates == {"chop.u_h": [("ctl_L.u_h_ref", "L.i")]}
    # the controller starts the loop of its output: inner loops are timed against it
    assert asm.loop_time["chop.u_h"] == (b.settling_time, "ctl_L")
    # the inverse solves the inductor's relation for u_h: L di/dt = u_in - R i - u_h = q
    el = b.element
    q = call(el, "q", ref=10.0, meas=8.0, w_u_in=400.0, **{s: 0.0 for s in el.states})
    u_h = call(el, "u_h_raw", ref=10.0, meas=8.0, w_u_in=400.0, q=q, **{s: 0.0 for s in el.states})
    assert q == pytest.approx(expected.kp * 2.0, rel=1e-12)
    assert g.elements["L"].relations["d_i"](g.elements["L"].params.as_tuple(), 8.0, 400.0, u_h) == \
        pytest.approx(q / 2e-3, rel=1e-9)


def test_controller_drops_a_compensation_given_a_nominal_value():
    g = ev_demo()
    d = Derivation(g, measured={"bat.u": 380.0}, controllers={"L.i": PI(kp=1.0, ki=10.0)})
    asm = Assembly.for_graph(g)
    asm.references["L.i"] = "x.i_ref"
    controller(d, asm, "L.i", ["chop.u_h"], g.elements["L"])
    (b,) = asm.blocks
    assert b.dropped == ["bat.u"] and b.target_time is None and b.outer is None
    assert b.element.params.nom_w_u_in == 380.0
    assert (b.gains["kp"], b.gains["ki"]) == (1.0, 10.0)
    assert "ctl_L.w_u_in" not in asm.feeds


def test_controller_refuses_two_paths_into_one_state():
    g = ev_demo()
    asm = Assembly.for_graph(g)
    asm.references["L.i"] = "x.i_ref"
    with pytest.raises(InversionError, match="several tuning paths enter its state 'L.i'"):
        controller(Derivation(g), asm, "L.i", ["chop.u_h", "bat.u"], g.elements["L"])
    assert asm.blocks == []


def test_distribution_of_a_coupling_by_ratios():
    g = ev_two_source()
    branches = ["chop_fc.i_O", "chop_bat.i_O"]
    d = Derivation(g, supplies={("ratio", "chop_fc.i_O"): "ems.k_1", ("ratio", "chop_bat.i_O"): "ems.k_2"},
                   limits={"chop_bat.i_O": (-20.0, 20.0)})
    asm = Assembly.for_graph(g)
    asm.references["bus.i"] = "ctl_c.i_ref"
    asm.loop_time["bus.i"] = (0.2, "ctl_c")
    distribution(d, asm, "bus.i", branches, g.elements["bus"])
    (b,) = asm.blocks
    assert (b.name, b.kind, b.inverts, b.relation) == ("dist_bus", "distribution", "bus", "i")
    assert b.reference_of == branches
    assert b.gains == {"chop_fc.i_O": "ratio ← ems.k_1", "chop_bat.i_O": "ratio ← ems.k_2"}
    assert asm.feeds == {"dist_bus.y_ref": "ctl_c.i_ref", "dist_bus.k_i1": "ems.k_1", "dist_bus.k_i2": "ems.k_2"}
    assert asm.used_supplies == {("ratio", "chop_fc.i_O"), ("ratio", "chop_bat.i_O")}
    assert asm.candidates == {"chop_fc.i_O": [("dist_bus.chop_fc_i_O_ref", "bus.i")],
                              "chop_bat.i_O": [("dist_bus.chop_bat_i_O_ref", "bus.i")]}
    assert asm.loop_time["chop_fc.i_O"] == asm.loop_time["chop_bat.i_O"] == (0.2, "ctl_c")
    el = b.element
    assert call(el, "chop_fc_i_O_ref", y_ref=100.0, k_i1=0.7, k_i2=0.3) == pytest.approx(70.0)
    assert call(el, "chop_bat_i_O_ref", y_ref=100.0, k_i1=0.7, k_i2=0.3) == 20.0     # its limit
    assert call(el, "chop_fc_i_O_ref", y_ref=100.0, k_i1=0.0, k_i2=0.0) == pytest.approx(50.0)   # no preference


def test_distribution_with_one_absolute_reference_leaves_the_rest_to_the_free_branch():
    g = ev_two_source()
    d = Derivation(g, supplies={("reference", "chop_fc.i_O"): "ems.i_fc"})
    asm = Assembly.for_graph(g)
    asm.references["bus.i"] = "ctl_c.i_ref"
    distribution(d, asm, "bus.i", ["chop_fc.i_O", "chop_bat.i_O"], g.elements["bus"])
    el = asm.blocks[0].element
    assert asm.blocks[0].gains == {"chop_fc.i_O": "reference ← ems.i_fc"}
    assert call(el, "chop_bat_i_O_ref", y_ref=100.0, r_i1=30.0) == pytest.approx(70.0)
    assert call(el, "chop_fc_i_O_ref", y_ref=100.0, r_i1=30.0) == pytest.approx(30.0)


def test_distribution_without_criteria_names_the_coupling():
    g = ev_two_source()
    asm = Assembly.for_graph(g)
    asm.references["bus.i"] = "ctl_c.i_ref"
    with pytest.raises(InversionError, match="coupling 'bus' distributes the reference of 'bus.i'"):
        distribution(Derivation(g), asm, "bus.i", ["chop_fc.i_O", "chop_bat.i_O"], g.elements["bus"])


def test_weighting_of_two_references():
    g = ev_demo()
    d = Derivation(g, supplies={("weight", "mot.T", "wheel.F"): "ems.w_1", ("weight", "mot.T", "chassis.v"): "ems.w_2"})
    asm = Assembly.for_graph(g)
    asm.offer("mot.T", "inv_a.T_ref", "wheel.F")
    asm.offer("mot.T", "inv_b.T_ref", "chassis.v")
    out = asm.merge("mot.T", lambda q, cands: weighting(d, asm, q, cands))
    (b,) = asm.blocks
    assert out == "wgt_mot_T.T_ref" and asm.references["mot.T"] == out
    assert (b.kind, b.inverts, b.reference_of, b.reads) == ("weighting", "mot", ["mot.T"], ["inv_a.T_ref", "inv_b.T_ref"])
    assert b.gains == {"wheel.F": "weight ← ems.w_1", "chassis.v": "weight ← ems.w_2"}
    assert asm.feeds == {"wgt_mot_T.y1": "inv_a.T_ref", "wgt_mot_T.k1": "ems.w_1",
                         "wgt_mot_T.y2": "inv_b.T_ref", "wgt_mot_T.k2": "ems.w_2"}
    assert asm.used_supplies == {("weight", "mot.T", "wheel.F"), ("weight", "mot.T", "chassis.v")}
    assert call(b.element, "T_ref", y1=10.0, k1=1.0, y2=20.0, k2=3.0) == pytest.approx(17.5)
    assert call(b.element, "T_ref", y1=10.0, k1=0.0, y2=20.0, k2=0.0) == pytest.approx(15.0)


def test_weighting_without_criteria_is_refused_before_any_block():
    g = ev_demo()
    asm = Assembly.for_graph(g)
    with pytest.raises(InversionError, match="'weight:mot.T:wheel.F', 'weight:mot.T:chassis.v'"):
        weighting(Derivation(g), asm, "mot.T", [("a.T_ref", "wheel.F"), ("b.T_ref", "chassis.v")])
    assert asm.blocks == [] and asm.elements == []


def test_estimator_of_a_tuning_input_at_the_equilibrium_of_its_inductor():
    g = ev_demo()
    path = TuningPath("chop.m", "chassis.v", ["chop.m", "chop.u_h", "d:L.i", "L.i", "chop.i_O", "mot.T"])
    d = Derivation(g, tunings=["chop.m"], paths=[path], limits={"chop.m": (0.0, 1.0)})
    asm = Assembly.for_graph(g)
    assert estimate(d, asm, "chop.m") == "est_chop_m.m_est"
    assert estimate(d, asm, "chop.m") == "est_chop_m.m_est" and len(asm.blocks) == 1   # built once
    (b,) = asm.blocks
    assert (b.kind, b.relation, b.reference_of, b.measured) == ("estimator", "L.d_i = 0", ["chop.m"],
                                                                ["L.i", "bat.u", "mot.u"])
    assert asm.feeds == {"est_chop_m.x0": "L.i", "est_chop_m.w0_u_in": "bat.u", "est_chop_m.w1_u_bus": "mot.u"}
    # m = (u_in - R i) / u_bus at di/dt = 0, within the limits of m
    assert call(b.element, "m_est", x0=10.0, w0_u_in=200.0, w1_u_bus=400.0) == pytest.approx(199.9 / 400.0)
    assert call(b.element, "m_est", x0=10.0, w0_u_in=400.0, w1_u_bus=200.0) == 1.0


def test_reference_block_offers_each_objective_its_reference_and_rate():
    g = ev_demo()
    d = Derivation(g, objectives={"chassis.v": ([0.0, 1.0, 2.0], [10.0, 12.0, 16.0])})
    asm = Assembly.for_graph(g)
    reference_block(d, asm)
    (ref,) = asm.elements
    assert ref.name == "ref" and set(ref.inputs) == {"v", "v_rate"} and ref.inputs["v"].required
    assert asm.candidates == {"chassis.v": [("ref.v", None)]}
    assert asm.objective_sources == {"chassis.v": "ref.v"} and asm.objective_rates == {"chassis.v": "ref.v_rate"}
    times, rates = asm.run_inputs["ref.v_rate"]
    assert list(times) == [0.0, 1.0, 2.0]
    assert list(rates) == [2.0, 3.0, 4.0] and asm.run_inputs["ref.v"][1] == [10.0, 12.0, 16.0]
    assert asm.rate_how["chassis.v"] == "ref.v_rate, numpy.gradient of the reference samples"


def test_rule_for_picks_the_rule_of_each_element():
    g = ev_two_source()
    d = Derivation(g)
    els = g.elements
    assert rule_for(d, "L_fc.i", ["chop_fc.u_h"], els["L_fc"]).name == "controller"
    assert rule_for(d, "bus.i", ["chop_fc.i_O", "chop_bat.i_O"], els["bus"]).name == "distribution"
    assert rule_for(d, "chop_fc.i_O", ["L_fc.i"], els["chop_fc"]).name == "direct"
    with pytest.raises(InversionError, match="relation 'F' has several upstream path variables"):
        rule_for(d, "wheel.F", ["gear.T_out", "chassis.v"], els["wheel"])


def test_a_new_rule_goes_before_the_general_ones():
    d = resolve(ev_demo(), {"chassis.v": 15.0}, ["chop.m"])
    seen = []

    def wheel_rule(d, asm, x, preds, el):
        seen.append((x, preds))
        direct(d, asm, x, preds, el)

    rules = (Rule("wheel", lambda d, x, preds, el: el.name == "wheel", wheel_rule), *RULES)
    asm = build(d, rules)
    assert seen == [("wheel.F", ["gear.T_out"])]
    assert [b.name for b in asm.blocks] == [b.name for b in build(d).blocks]
    assert asm.feeds["chop.m"] == asm.references["chop.m"]


def test_the_resolved_inputs_are_frozen():
    d = Derivation(ev_demo(), limits={"chop.m": (0.0, 1.0)}, tunings=["chop.m"])
    with pytest.raises(dataclasses.FrozenInstanceError):
        d.separation = 2.0
    with pytest.raises(TypeError):
        d.limits["chop.m"] = (0.0, 2.0)
    assert d.tunings == ("chop.m",) and d.objective_names == {}


def test_resolution_steps_are_functions_of_the_request():
    g = ev_demo()
    vg = g.variables()
    assert resolve_limits(g, vg, {"chop.m": [0, 1]}) == {"chop.m": (0.0, 1.0)}
    rule, comp, comp_all = resolve_structure(g, vg, ["chassis.v"], ["road.F"])
    assert rule["chassis.v"] is True and rule["road.F"] is False and comp == {"road.F": True} and not comp_all
    first, second = resolve(g, {"chassis.v": 15.0}, ["chop.m"]), resolve(g, {"chassis.v": 15.0}, ["chop.m"])
    assert [p.nodes for p in first.paths] == [p.nodes for p in second.paths]
    assert (first.objectives, first.tunings, first.held) == (second.objectives, second.tunings, second.held)
    assert rel_args(g.elements["wheel"], "F", vg) == [("T", "gear.T_out"), ("v", "chassis.v")]
