"""The strategy level: a rule-based energy management feeding the distribution of the bus current."""
import numpy as np
import pytest

import emr
from emr.library import Capacitor, Chassis, Chopper, DCBus, DCMachine, Gearbox, Inductor, RoadLoad, VoltageSource, Wheel
from inversion import CriterionError, FixedRatio, InversionError, RuleBasedStrategy, derive_control
from inversion.examples import ev_two_source


class FuelCellFirst(RuleBasedStrategy):
    """The fuel cell supplies the demand up to 40 A; the battery takes the rest."""

    inputs = {"i_dem": emr.Var("A", "bus current demanded by the speed loop")}
    discrete = {"i_fc": emr.Var("A", "reference of the fuel-cell chopper current")}
    measures = {"i_dem": "ref:bus.i"}
    supplies = {"i_fc": "reference:chop_fc.i_O"}
    sample_time = 0.01

    @staticmethod
    def next_i_fc(p, i_dem):
        if i_dem < 0.0:
            return 0.0
        if i_dem > 40.0:
            return 40.0
        return i_dem


LIMITS = {"chop_fc.m": (0.0, 1.0), "chop_bat.m": (0.0, 1.0), "L_fc.i": (0.0, 300.0),
          "L_bat.i": (-300.0, 300.0), "wheel.F": (-5000.0, 5000.0)}


def test_strategy_declares_what_it_measures_and_supplies():
    control = derive_control(ev_two_source(), strategy=FuelCellFirst("ems"), limits=LIMITS)
    dist = control.block("dist_bus")
    assert dist.gains == {"chop_fc.i_O": "reference ← ems.i_fc"}
    assert control.graph.feeds["ems.i_dem"] == "inv_mot_T.i_ref"
    assert control.graph.feeds["dist_bus.r_i1"] == "ems.i_fc"
    assert control.strategy.sample_time == 0.01


def test_strategy_reading_a_reference_no_path_computes():
    class Bad(FuelCellFirst):
        measures = {"i_dem": "ref:fc.u"}

    with pytest.raises(InversionError, match=r"strategy 'ems' measures 'ref:fc\.u', but no tuning path computes"):
        derive_control(ev_two_source(), strategy=Bad("ems"))


def test_strategy_fixing_every_branch_is_refused():
    class Both(RuleBasedStrategy):
        internals = {"a": emr.Var(), "b": emr.Var()}
        supplies = {"a": "reference:chop_fc.i_O", "b": "reference:chop_bat.i_O"}

        @staticmethod
        def a(p):
            return 1.0

        @staticmethod
        def b(p):
            return 1.0

    with pytest.raises(CriterionError, match=r"the strategy fixes every branch of 'bus\.i'"):
        derive_control(ev_two_source(), strategy=Both("ems"))


def test_a_factory_is_accepted():
    control = derive_control(ev_two_source(), strategy=lambda g: FixedRatio({"bus.i1": 1.0, "bus.i2": 3.0}).build(g))
    assert control.block("dist_bus").gains == {"chop_fc.i_O": "ratio ← ems.k_1", "chop_bat.i_O": "ratio ← ems.k_2"}


def test_bus_capacitor_makes_the_bus_voltage_a_state_and_still_distributes():
    g = emr.Graph("ev-cap")
    g.chain(VoltageSource("fc", voltage=200.0), Inductor("L_fc", inductance=2e-3), Chopper("chop_fc"))
    g.chain(VoltageSource("bat", voltage=150.0), Inductor("L_bat", inductance=1e-3), Chopper("chop_bat"))
    bus = DCBus("bus", n_inputs=2)
    g.connect(g["chop_fc"].port("out"), bus.port("in1"))
    g.connect(g["chop_bat"].port("out"), bus.port("in2"))
    g.chain(bus, Capacitor("C_bus", capacitance=5e-3, initial_voltage=400.0),
            Inductor("L_arm", inductance=1e-3, resistance=0.05), DCMachine("mot", k=1.0),
            Gearbox("gear", ratio=10.0), Wheel("wheel", radius=0.3), Chassis("chassis", mass=1500.0),
            RoadLoad("road", mass=1500.0, rolling=0.01))
    control = derive_control(g, {"chassis.v": None}, ["chop_fc.m", "chop_bat.m"],
                             strategy=FixedRatio({"chop_fc.i_O": 0.5, "chop_bat.i_O": 0.5}), response_time=2.0,
                             separation=5.0)
    assert control.paths[0] == ["chop_fc.m", "chop_fc.u_h", "L_fc.i", "chop_fc.i_O", "bus.i", "C_bus.u", "L_arm.i",
                                "mot.T", "gear.T_out", "wheel.F", "chassis.v"]
    loops = [b.inverts for b in control.blocks if b.kind == "controller"]
    assert loops[:3] == ["chassis", "L_arm", "C_bus"]
    times = [control.block(f"ctl_{n}").settling_time for n in ("chassis", "L_arm", "C_bus", "L_fc")]
    assert times == pytest.approx([2.0, 0.4, 0.08, 0.016], rel=1e-2)
    assert control.block("dist_bus").kind == "distribution"


@pytest.mark.slow
def test_rule_based_strategy_in_the_closed_loop():
    control = derive_control(ev_two_source(), strategy=FuelCellFirst("ems"), limits=LIMITS)
    sim = control.graph.compile(dt=1e-4, method="euler")
    t = np.array([0.0, 1.0, 5.0, 7.0])
    res = sim.run(7.0, inputs={"ref.v": (t, np.array([10.0, 10.0, 14.0, 14.0]))})
    k_ramp = (res.t > 3.0) & (res.t < 5.0)
    demand = res["inv_mot_T.i_ref"][k_ramp]
    assert demand.min() > 40.0                        # accelerating: more than the fuel cell's share
    assert np.abs(res["chop_fc.i_O"][k_ramp] - 40.0).max() < 0.5
    assert np.abs(res["chop_bat.i_O"][k_ramp] - (demand - 40.0)).max() < 1.0
    k_cruise = res.t > 6.5
    assert np.abs(res["chop_bat.i_O"][k_cruise]).max() < 0.05   # cruising: the fuel cell alone
    assert abs(res.final("chassis.v") - 14.0) < 0.01
    # the strategy's output moves only at its samples
    changes = res.t[1:][np.diff(res["ems.i_fc"]) != 0.0]
    assert np.allclose(np.round(changes / 0.01) * 0.01, changes, atol=2e-4)


class Splitter(emr.MonoCoupling):
    """One DC node feeding two loads: the node voltage is shared, the load currents add up."""

    ports = {"in": emr.Port(emr.ELECTRICAL, emr.IN, emr.FLOW, effort="u", flow="i"),
             "out1": emr.Port(emr.ELECTRICAL, emr.OUT, emr.EFFORT, effort="u1", flow="i1"),
             "out2": emr.Port(emr.ELECTRICAL, emr.OUT, emr.EFFORT, effort="u2", flow="i2")}

    @staticmethod
    def i(p, i1, i2):
        return i1 + i2

    @staticmethod
    def u1(p, u):
        return u

    @staticmethod
    def u2(p, u):
        return u


class Resistor(emr.Source):
    ports = {"in": emr.Port(emr.ELECTRICAL, emr.IN, emr.EFFORT, effort="u", flow="i")}

    @staticmethod
    def u(p, i):
        return 2.0 * i


def two_loads():
    g = emr.Graph("two-loads")
    g.chain(VoltageSource("s1", voltage=100.0), Inductor("L1", inductance=1e-3), Chopper("c1"))
    g.chain(VoltageSource("s2", voltage=100.0), Inductor("L2", inductance=1e-3), Chopper("c2"))
    node = DCBus("bus", n_inputs=2)
    g.connect(g["c1"].port("out"), node.port("in1"))
    g.connect(g["c2"].port("out"), node.port("in2"))
    split = Splitter("split")
    g.chain(node, Capacitor("C", capacitance=1e-2, initial_voltage=200.0), split)
    for k in (1, 2):
        load = Inductor(f"La{k}", inductance=1e-2, resistance=0.1)
        g.connect(split.port(f"out{k}"), load.port("in"))
        g.connect(load.port("out"), Resistor(f"R{k}").port("in"))
    return g


class Weights(RuleBasedStrategy):
    internals = {"w1": emr.Var(), "w2": emr.Var(), "k1": emr.Var(), "k2": emr.Var()}
    supplies = {"w1": "weight:C.u:split.u1", "w2": "weight:C.u:split.u2",
                "k1": "ratio:c1.i_O", "k2": "ratio:c2.i_O"}

    @staticmethod
    def w1(p):
        return 0.75

    @staticmethod
    def w2(p):
        return 0.25

    @staticmethod
    def k1(p):
        return 0.5

    @staticmethod
    def k2(p):
        return 0.5


def test_two_references_on_one_variable_are_weighted():
    control = derive_control(two_loads(), {"La1.i": 10.0, "La2.i": 20.0}, ["c1.m", "c2.m"], strategy=Weights("ems"))
    wgt = [b for b in control.blocks if b.kind == "weighting"]
    assert len(wgt) == 1 and wgt[0].reference_of == ["C.u"]
    assert wgt[0].gains == {"split.u1": "weight ← ems.w1", "split.u2": "weight ← ems.w2"}
    assert control.block("dist_bus").kind == "distribution"
    # the weighted reference: k_W-weighted mean of the two wanted node voltages
    blk = wgt[0].element
    assert blk.relations["u_ref"](blk.params.as_tuple(), 210.0, 0.75, 250.0, 0.25) == pytest.approx(220.0)
    with pytest.raises(CriterionError, match=r"variable 'C\.u' receives 2 references .* needs the criteria "
                                             r"'weight:C\.u:split\.u[12]', 'weight:C\.u:split\.u[12]', which no "
                                             r"strategy supplies"):
        derive_control(two_loads(), {"La1.i": 10.0, "La2.i": 20.0}, ["c1.m", "c2.m"],
                       strategy=FixedRatio({"c1.i_O": 0.5, "c2.i_O": 0.5}))


def test_distribution_shares_add_up_to_the_total_reference():
    from hypothesis import given, settings, strategies as st

    control = derive_control(ev_two_source(), strategy=FixedRatio({"chop_fc.i_O": 0.7, "chop_bat.i_O": 0.3}))
    blk = control.block("dist_bus").element
    p = blk.params.as_tuple()
    # the two shares, and the range of the bus current the branches reach (inversion.rules.ranges)
    assert list(blk.internals) == ["chop_fc_i_O_ref", "chop_bat_i_O_ref", "i_reach0", "i_reach1"]
    shares = ["chop_fc_i_O_ref", "chop_bat_i_O_ref"]
    order = blk.relation_args("chop_fc_i_O_ref")

    @settings(max_examples=100, deadline=None)
    @given(y=st.floats(-500.0, 500.0), k1=st.floats(0.0, 5.0), k2=st.floats(0.0, 5.0))
    def check(y, k1, k2):
        # branches able to take any share: the ranges do not bind
        vals = {"y_ref": y, "k_i1": k1, "k_i2": k2, "rng0_i1": -1e9, "rng1_i1": 1e9, "rng0_i2": -1e9, "rng1_i2": 1e9}
        fc, bat = (blk.relations[o](p, *[vals[a] for a in order]) for o in shares)
        assert fc + bat == pytest.approx(y, rel=1e-12, abs=1e-9)
        if k1 + k2 > 1e-12:
            assert fc == pytest.approx(k1 / (k1 + k2) * y, rel=1e-12, abs=1e-9)
        else:   # no preference stated: equal split
            assert fc == pytest.approx(y / 2.0)

    check()
