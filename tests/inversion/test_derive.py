"""Tuning paths, the blocks derived, and every bad input with its error."""
import json
import warnings

import pytest

import emr
from emr.examples import ev_demo
from emr.library import Capacitor, Chopper, Inductor, VoltageSource
from inversion import (PI, BacksteppingSMC, CriterionError, FixedRatio, GainError, HeldTuningInputWarning,
                       InversionError, LoopSeparationWarning, NumericInversionWarning, RuleBasedStrategy,
                       UnreachableObjectiveError, derive_control)
from inversion.examples import dc_drive, ev_two_source


def test_tuning_path_of_one_branch_of_the_car():
    control = derive_control(ev_two_source())
    assert control.paths == [
        ["chop_fc.m", "chop_fc.u_h", "L_fc.i", "chop_fc.i_O", "bus.i", "mot.T", "gear.T_out", "wheel.F",
         "chassis.v"],
        ["chop_bat.m", "chop_bat.u_h", "L_bat.i", "chop_bat.i_O", "bus.i", "mot.T", "gear.T_out", "wheel.F",
         "chassis.v"]]
    assert [p.integrations for p in control.tuning_paths] == [2, 2]


def test_each_element_becomes_the_block_of_its_rule():
    control = derive_control(ev_two_source())
    kinds = {(b.inverts, b.relation): b.kind for b in control.blocks}
    assert kinds[("chassis", "d_v")] == "controller"
    assert kinds[("wheel", "F")] == "direct"
    assert kinds[("gear", "T_out")] == "direct"
    assert kinds[("mot", "T")] == "direct"
    assert kinds[("bus", "i")] == "distribution"
    assert kinds[("L_fc", "d_i")] == kinds[("L_bat", "d_i")] == "controller"
    # the chopper is crossed twice: once per relation, two direct inversions
    assert kinds[("chop_fc", "i_O")] == kinds[("chop_fc", "u_h")] == "direct"
    # the ratio m read by i_L,ref = i_O,ref / m comes from an estimator, one per chopper
    assert kinds[("chop_fc", "L_fc.d_i = 0")] == "estimator"
    assert len(control.blocks) == 13
    # outer loops first; every block is an emr ControlBlock under the element it inverts
    assert control.blocks[0].inverts == "chassis"
    assert all(isinstance(b.element, emr.ControlBlock) and b.element.inverts == b.inverts for b in control.blocks)
    assert control.block("ctl_L_fc").element.kind == "inversion-controller"


def test_maximal_structure_measures_and_compensates_every_disturbance():
    control = derive_control(ev_two_source())
    chassis = control.block("ctl_chassis")
    assert set(chassis.measured) == {"chassis.v", "road.F", "chassis.delta"}
    assert chassis.dropped == []
    # measurements that depend on a tuning input algebraically go through a one-step hold
    assert control.block("inv_chop_fc_u_h").held == ["bus.u1"]
    assert control.block("ctl_L_fc").held == []
    # the tuning input itself is estimated at the inductor's equilibrium, m = (u_fc - R i) / u_bus
    assert control.block("inv_chop_fc_i_O").estimated == ["chop_fc.m"]
    est = control.block("est_chop_fc_m")
    assert set(est.measured) == {"L_fc.i", "fc.u", "bus.u1"}
    # asking for the measured ratio instead holds the control output one step
    with pytest.warns(HeldTuningInputWarning, match=r"'chop_fc\.m'"):
        held = derive_control(ev_two_source(), measured={"chop_fc.m": True})
    assert held.block("inv_chop_fc_i_O").held == ["chop_fc.m"]


def test_practical_structure_drops_compensations_and_sensors():
    control = derive_control(ev_two_source(), compensate={"road.F": False},
                             measured={"chassis.delta": False})
    chassis = control.block("ctl_chassis")
    assert set(chassis.dropped) == {"road.F", "chassis.delta"}
    assert chassis.measured == ["chassis.v"]
    none = derive_control(ev_two_source(), compensate=False)
    assert set(none.block("ctl_L_fc").dropped) == {"fc.u"}


def test_automatic_tuning_places_inner_loops_faster_by_the_separation():
    control = derive_control(ev_two_source(), response_time=3.0, separation=8.0)
    outer, inner = control.block("ctl_chassis"), control.block("ctl_L_fc")
    assert outer.settling_time == pytest.approx(3.0, rel=1e-2)
    assert inner.settling_time == pytest.approx(3.0 / 8.0, rel=1e-2)
    assert inner.outer == "ctl_chassis" and inner.separation == pytest.approx(8.0, rel=1e-2)
    # gains follow the element's own parameters: kp = 2 c ω, ki = c ω² with c the mass / inductance
    assert outer.gains["c"] == 1500.0 and inner.gains["c"] == 2e-3
    assert outer.gains["kp"] / outer.gains["c"] == pytest.approx(inner.gains["kp"] / inner.gains["c"] / 8.0, rel=1e-6)
    text = control.describe()
    assert "separation ×8" in text and "PI(kp=" in text and "chop_fc.m → chop_fc.u_h → L_fc.i" in text


def test_user_gains_breaking_the_separation_warn():
    with pytest.warns(LoopSeparationWarning, match="loop of 'L_fc'.*faster than the loop around it"):
        derive_control(ev_two_source(), controllers={"L_fc": PI(kp=0.002, ki=0.001)})


def test_to_json_format():
    control = derive_control(ev_two_source())
    data = json.loads(json.dumps(control.to_json()))
    assert data["paths"][0][0] == "chop_fc.m" and data["paths"][0][-1] == "chassis.v"
    kinds = {b["kind"] for b in data["blocks"]}
    assert kinds == {"controller", "direct", "distribution", "estimator"}
    ctl = next(b for b in data["blocks"] if b["inverts"] == "chassis")
    assert ctl["law"] == "PI" and ctl["gains"]["kp"] > 0


# --- bad input ---------------------------------------------------------------------------------
def test_objective_that_is_no_variable():
    with pytest.raises(InversionError, match=r"objective 'chassis\.speed' is no variable of graph 'ev-demo'.*"
                                             r"variables of 'chassis'"):
        derive_control(ev_demo(), {"chassis.speed": 1.0}, ["chop.m"])


def test_objective_that_is_an_input():
    with pytest.raises(InversionError, match=r"objective 'chassis\.delta'.*not an input"):
        derive_control(ev_demo(), {"chassis.delta": 1.0}, ["chop.m"])


def test_tuning_input_that_is_not_an_input():
    with pytest.raises(InversionError, match=r"tuning input 'L\.i' of graph 'ev-demo' is not an input: it is a state"):
        derive_control(ev_demo(), {"chassis.v": 1.0}, ["L.i"])
    with pytest.raises(InversionError, match=r"tuning input 'chop\.k' is no variable"):
        derive_control(ev_demo(), {"chassis.v": 1.0}, ["chop.k"])


def test_unreachable_objective_names_objective_and_inputs():
    g = emr.Graph("two-loads")
    g.chain(VoltageSource("s1", voltage=100.0), Inductor("L1", inductance=1e-3), Chopper("c1"),
            Capacitor("C1", capacitance=1e-3))
    g.chain(VoltageSource("s2", voltage=100.0), Inductor("L2", inductance=1e-3), Chopper("c2"))
    cap = Capacitor("C2", capacitance=1e-3)
    g.connect(g["c2"].port("out"), cap.port("in"))
    class Sink(emr.Source):
        ports = {"in": emr.Port(emr.ELECTRICAL, emr.IN, emr.FLOW, effort="u", flow="i")}

        @staticmethod
        def i(p, u):
            return 0.01 * u

    g.connect(g["C1"].port("out"), Sink("load1").port("in"))
    g.connect(cap.port("out"), Sink("load2").port("in"))
    with pytest.raises(UnreachableObjectiveError, match=r"objective 'C2\.u' of graph 'two-loads' is reached by no "
                                                        r"tuning input \(unreachable from c1\.m\)") as info:
        derive_control(g, {"C1.u": 50.0, "C2.u": 50.0}, ["c1.m"])
    assert info.value.objective == "C2.u" and info.value.inputs == ["c1.m"]


def test_underdetermined_coupling_without_criteria():
    with pytest.raises(CriterionError, match=r"coupling 'bus' distributes the reference of 'bus\.i' between "
                                             r"chop_fc\.i_O, chop_bat\.i_O: no strategy supplies their criteria"):
        derive_control(_without_strategy(ev_two_source()))


def _without_strategy(g):
    g.meta.pop("strategy")
    return g


def test_criterion_for_an_unknown_branch_fails():
    with pytest.raises(CriterionError, match=r"strategy 'ems' supplies ratio:bat\.u, which no inversion"):
        derive_control(ev_two_source(), strategy=FixedRatio({"chop_fc.i_O": 0.5, "chop_bat.i_O": 0.3,
                                                             "bat.u": 0.2}))


def test_partial_criteria_name_the_branch_left_without_one():
    class FcOnlyRatio(RuleBasedStrategy):
        inputs = {}
        internals = {"k": emr.Var("-", "ratio")}
        supplies = {"k": "ratio:chop_fc.i_O"}

        @staticmethod
        def k(p):
            return 1.0

    with pytest.raises(CriterionError, match=r"no criterion for branch\(es\) chop_bat\.i_O of 'bus\.i'"):
        derive_control(ev_two_source(), strategy=FcOnlyRatio("ems"))


@pytest.mark.parametrize("ctl, match", [
    (PI(kp=-1.0, ki=1.0), r"PI controller of 'chassis': gain kp .* must be > 0, got -1\.0"),
    (PI(kp=1.0, ki=-2.0), r"PI controller of 'chassis': gain ki .* must be >= 0, got -2\.0"),
    (BacksteppingSMC(lam=0.1, k1=-2.5, k2=1.6), r"BacksteppingSMC controller of 'chassis': gain k1 .* > 0"),
    (BacksteppingSMC(lam=0.1, k1=2.5, k2=-1.6), r"gain k2 .* must be >= 0, got -1\.6"),
    (PI(kp=1.0, ki=1.0, limits=(5.0, -5.0)), r"limits must satisfy low < high"),
])
def test_gains_of_the_wrong_sign(ctl, match):
    with pytest.raises(GainError, match=match):
        derive_control(ev_two_source(), controllers={"chassis": ctl})


def test_controller_for_an_element_that_is_no_accumulation():
    with pytest.raises(InversionError, match=r"controller given for 'wheel', which is no accumulation"):
        derive_control(ev_two_source(), controllers={"wheel": PI()})
    with pytest.raises(InversionError, match=r"controller for 'chassis' must be a Controller"):
        derive_control(ev_two_source(), controllers={"chassis": "PI"})


def test_bad_limits_and_separation():
    with pytest.raises(InversionError, match=r"limits of 'chop_fc\.m' must satisfy low < high"):
        derive_control(ev_two_source(), limits={"chop_fc.m": (1.0, 0.0)})
    with pytest.raises(InversionError, match=r"separation must be a number > 1"):
        derive_control(ev_two_source(), separation=0.5)


def test_missing_objectives_and_tuning():
    g = ev_demo()
    with pytest.raises(InversionError, match=r"graph 'ev-demo': give objectives"):
        derive_control(g, None, ["chop.m"])
    with pytest.raises(InversionError, match=r"graph 'ev-demo': give tuning"):
        derive_control(g, {"chassis.v": 1.0}, None)


def test_strategy_class_declaration_errors():
    with pytest.raises(emr.DefinitionError, match=r"strategy class 'Bad': supplies 'k', which is no output"):
        class Bad(RuleBasedStrategy):
            supplies = {"k": "ratio:chop_fc.i_O"}
    with pytest.raises(emr.DefinitionError, match=r"supply 'k': 'share:x' must be"):
        class Bad2(RuleBasedStrategy):
            internals = {"k": emr.Var()}
            supplies = {"k": "share:x"}

            @staticmethod
            def k(p):
                return 1.0


def test_strategy_that_is_no_strategy():
    with pytest.raises(InversionError, match=r"strategy 12 is neither a Strategy block"):
        derive_control(ev_two_source(), strategy=12)


def _block_values(blk, p, given):
    """Every variable of a block's relations from its inputs and states, in causal order."""
    vals = dict(given)
    pending = dict(blk.relations)
    while pending:
        ready = [r for r in pending if all(a in vals for a in blk.relation_args(r))]
        assert ready, f"relations {sorted(pending)} wait for each other"
        for r in ready:
            vals[r] = pending.pop(r)(p, *[vals[a] for a in blk.relation_args(r)])
    return vals


def test_output_limits_and_back_calculation_anti_windup():
    control = derive_control(ev_two_source(), limits={"wheel.F": (-5000.0, 5000.0)})
    blk = control.block("ctl_chassis").element
    p = blk.params.as_tuple()
    args = dict(ref=15.0, meas=10.0, w_F_R=300.0, w_delta=0.0, I=0.0)
    vals = _block_values(blk, p, args)
    # unsaturated the force would be q + F_R with q = kp e: the limit holds it at 5000 N
    assert p.kp * 5.0 + 300.0 > 5000.0
    assert vals["F_raw"] == pytest.approx(p.kp * 5.0 + 300.0)
    assert vals["F_ref"] == 5000.0
    # the integral is driven back by (q_sat - q) / T_t, q_sat = 5000 - F_R the correction really obtained
    q, q_sat = p.kp * 5.0, 5000.0 - 300.0
    assert vals["q"] == pytest.approx(q) and vals["q_sat"] == pytest.approx(q_sat)
    assert vals["d_I"] == pytest.approx(p.ki * 5.0 + (q_sat - q) / p.tt)
    # inside the limits the integral just integrates the error
    small = _block_values(blk, p, dict(args, ref=10.01))
    assert small["d_I"] == pytest.approx(p.ki * 0.01)
    assert small["F_ref"] == pytest.approx(p.kp * 0.01 + 300.0)


def test_a_second_derivation_on_a_closed_graph_keeps_the_first_loops_out_of_its_paths():
    from emr.library import Capacitor as Cap

    g = emr.Graph("link")
    g.chain(VoltageSource("fc", voltage=200.0), Inductor("L_fc", inductance=2e-3), Chopper("chop_fc"))
    g.chain(Cap("c_bus", capacitance=5e-3, initial_voltage=400.0), Inductor("L_arm", inductance=1e-3, resistance=0.1))
    g.connect(g["chop_fc"].port("out"), g["c_bus"].port("in"))

    class Drive(emr.Source):
        ports = {"in": emr.Port(emr.ELECTRICAL, emr.IN, emr.EFFORT, effort="u", flow="i")}
        inputs = {"u_ref": emr.Var("V", "drive voltage", required=True)}

        @staticmethod
        def u(p, u_ref):
            return u_ref

    g.connect(g["L_arm"].port("out"), Drive("drive").port("in"))
    with pytest.warns(NumericInversionWarning, match="'drive' .* affine"):
        first = derive_control(g, {"L_arm.i": 10.0}, ["drive.u_ref"])
    second = derive_control(first.graph, {"c_bus.u": 400.0}, ["chop_fc.m"])
    assert second.paths == [["chop_fc.m", "chop_fc.u_h", "L_fc.i", "chop_fc.i_O", "c_bus.u"]]
    # the search graph holds no variable of a control block (a controller's integrator is no accumulation)
    from inversion.paths import augmented

    h = augmented(first.graph.variables())
    control = {b.name for b in first.blocks} | {"ref"}
    assert h.number_of_nodes() > 10 and not [n for n in h if n.split(":")[-1].split(".")[0] in control]


def test_meta_strategy_is_only_a_default():
    # objectives and tuning given: meta's 70/30 strategy covers a branch this derivation does not
    # distribute (chop_bat.i_O), which is no error for a default
    control = derive_control(ev_two_source(), {"chassis.v": 12.0}, ["chop_fc.m"])
    assert control.paths == [["chop_fc.m", "chop_fc.u_h", "L_fc.i", "chop_fc.i_O", "bus.i", "mot.T", "gear.T_out",
                              "wheel.F", "chassis.v"]]
    assert control.block("dist_bus").gains == {"chop_fc.i_O": "ratio ← ems.k_1"}
    # a strategy given by the caller is checked: a criterion no inversion reads is an error
    with pytest.raises(CriterionError, match=r"strategy 'ems' supplies ratio:chop_bat\.i_O, which no inversion"):
        derive_control(ev_two_source(), {"chassis.v": 12.0}, ["chop_fc.m"],
                       strategy=FixedRatio({"chop_fc.i_O": 0.7, "chop_bat.i_O": 0.3}))


def test_meta_strategy_left_out_when_no_distribution_needs_it():
    # a DC drive without coupling: a strategy in meta is not attached, and raises nothing
    g = dc_drive()
    g.meta["strategy"] = FixedRatio({"chop.i_O": 1.0})
    control = derive_control(g)
    assert control.strategy is None and "ems" not in control.graph.elements
    assert [b.kind for b in control.blocks] == ["controller", "direct", "estimator", "direct", "controller",
                                                "direct"]


def test_explicit_tuning_mapping():
    control = derive_control(ev_two_source(), tuning={"chassis.v": ["chop_fc.m", "chop_bat.m"]})
    assert [(p[0], p[-1]) for p in control.paths] == [("chop_fc.m", "chassis.v"), ("chop_bat.m", "chassis.v")]
    with pytest.raises(InversionError, match=r"tuning=\{'L_fc\.i': …\}: 'L_fc\.i' is no objective of this "
                                             r"derivation \(objectives: chassis\.v\)"):
        derive_control(ev_two_source(), tuning={"L_fc.i": ["chop_fc.m"]})
    with pytest.raises(InversionError, match=r"gives no tuning input for objective\(s\) L_fc\.i of graph"):
        derive_control(ev_two_source(), {"chassis.v": 1.0, "L_fc.i": None}, {"chassis.v": ["chop_bat.m"]})
    with pytest.raises(InversionError, match=r"give at least one tuning input for 'chassis\.v'"):
        derive_control(ev_two_source(), tuning={"chassis.v": []})


def test_a_path_stops_at_the_first_objective():
    # with the inductor current an objective, the fuel-cell ratio's chain ends there: the speed is
    # left to the battery's ratio, whose path does not run through L_fc.i
    control = derive_control(ev_two_source(), {"chassis.v": 12.0, "L_bat.i": None}, ["chop_fc.m", "chop_bat.m"])
    ends = {p[0]: p[-1] for p in control.paths}
    assert ends == {"chop_fc.m": "chassis.v", "chop_bat.m": "L_bat.i"}
    for p in control.paths:
        assert [v for v in p[1:-1] if v in ("chassis.v", "L_bat.i")] == []


def test_reference_rate_of_sampled_and_run_time_references():
    from inversion import SlidingMode

    times, values = [0.0, 1.0, 3.0], [10.0, 12.0, 12.0]
    control = derive_control(dc_drive(), {"shaft.omega": (times, values)}, controllers={"shaft": SlidingMode()})
    assert control.block("ctl_shaft").rate == "ref.omega_rate, numpy.gradient of the reference samples"
    t, rate = control.inputs["ref.omega_rate"]
    assert list(t) == times and list(rate) == pytest.approx([2.0, 4.0 / 3.0, 0.0])   # second order on uneven steps
    control = derive_control(dc_drive(), controllers={"shaft": SlidingMode()})
    assert control.block("ctl_shaft").rate.startswith("ref.omega_rate (0 unless fed) corrected by a filtered "
                                                      "differentiator")
    assert "reference rate (feedforward): ref.omega_rate (0 unless fed)" in control.describe()
    assert "ref.omega_rate" not in control.inputs
    # a law without feedforward states none
    assert derive_control(dc_drive()).block("ctl_shaft").rate is None


def test_reading_the_held_ratio_warns_with_its_stability_bound():
    with pytest.warns(HeldTuningInputWarning, match=r"inversion 'inv_chop_i_O' reads the held output of tuning "
                                                    r"input 'chop\.m'.*stable only while it is below 1 "
                                                    r"\(k_p = 1\.077: L\.i < chop\.u_h / 1\.077\)"):
        control = derive_control(dc_drive(), measured={"chop.m": True})
    assert control.block("inv_chop_i_O").held == ["chop.m"]
    assert control.block("ctl_L").gains["kp"] == pytest.approx(1.077, rel=1e-3)
    # the default reads the estimator of m: no warning
    with warnings.catch_warnings():
        warnings.simplefilter("error", HeldTuningInputWarning)
        assert derive_control(dc_drive()).block("inv_chop_i_O").estimated == ["chop.m"]
