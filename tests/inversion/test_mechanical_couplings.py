"""Distribution and weighting at the mechanical couplings: a differential, a planetary gear.

Two systems the rules were not written for: a small two-wheel vehicle whose axle shares
the force reference between both wheels, both references going back through the
differential (weighting of its input torque); a bench where one machine on a planetary
gear's sun serves the carrier's and the ring's speeds (weighting of the sun torque).
The coefficients of a linear coupling relation are checked by hand on the differential's
mean speed and Willis' relation.
"""
import inspect

import numpy as np
import pytest

from emr import Graph, Var
from emr.library import (Chassis, Chopper, DCMachine, Differential, Inductor, PlanetaryGear, RoadLoad, ShaftInertia,
                         TorqueLoad, TorqueSource, VoltageSource, Wheel, WheelCoupling)
from inversion import InversionError, derive_control
from inversion.assembly import Assembly
from inversion.resolve import Derivation
from inversion.rules import distribution, rule_for
from inversion.rules.coupling import linear_coefficients
from inversion.strategy import RuleBasedStrategy

RATIO, ALPHA, RADIUS, K_PSD = 6.0, 0.95, 0.28, 2.6


def call(block, relation, **values):
    fn = getattr(type(block), relation)
    names = list(inspect.signature(fn).parameters)[1:]
    return fn(block.params, *(values[n] for n in names))


def two_wheel_vehicle() -> Graph:
    """Buck chopper → inductor → DC machine → differential (k = 6, η = 0.95) → two wheels → axle → chassis."""
    g = Graph("two-wheel")
    g.chain(VoltageSource("bat", voltage=300.0, resistance=0.05), Chopper("chop", efficiency=0.96),
            Inductor("L", inductance=2e-3, resistance=0.05), DCMachine("mot", k=0.8),
            Differential("diff", ratio=RATIO, efficiency=ALPHA))
    axle = WheelCoupling("axle", n_inputs=2)
    for k, side in enumerate(("left", "right"), 1):
        w = Wheel(f"wheel_{side[0]}", radius=RADIUS)
        g.connect(g["diff"].port(side), w.port("in"))
        g.connect(w.port("out"), axle.port(f"in{k}"))
    g.chain(axle, Chassis("chassis", mass=900.0),
            RoadLoad("road", mass=900.0, rolling=0.012, drag_coefficient=0.3, frontal_area=1.9))
    g.check()
    return g


def planetary_bench() -> Graph:
    """DC machine on the sun; carrier and ring each on a shaft with viscous friction."""
    g = Graph("planetary-bench")
    psd = PlanetaryGear("psd", ratio=K_PSD)
    g.chain(VoltageSource("bat", voltage=400.0, resistance=0.05), Chopper("chop", efficiency=0.97),
            Inductor("L", inductance=1e-3, resistance=0.1), DCMachine("mot", k=0.5))
    g.connect(g["mot"].port("out"), psd.port("sun"))
    g.chain(TorqueSource("src"), ShaftInertia("J_c", inertia=0.05, friction=0.05))
    g.connect(g["J_c"].port("out"), psd.port("carrier"))
    jr = ShaftInertia("J_r", inertia=0.05, friction=0.04)
    g.connect(psd.port("ring"), jr.port("in"))
    g.connect(jr.port("out"), TorqueLoad("load").port("in"))
    g.check()
    return g


def _constant(v):
    def rule(p):
        return v
    return rule


def constant_strategy(supplies: dict[str, tuple[str, float]]):
    """A strategy block with one constant output per ``{output: (supply, value)}``."""
    attrs = {"discrete": {k: Var("-", f"criterion {s}", v) for k, (s, v) in supplies.items()},
             "supplies": {k: s for k, (s, _) in supplies.items()}, "sample_time": 0.0}
    for k, (_, v) in supplies.items():
        attrs[f"next_{k}"] = staticmethod(_constant(float(v)))
    return type("Criteria", (RuleBasedStrategy,), attrs)("ems")


# ---------------------------------------------------------------------------- coefficients
def test_linear_coefficients_of_the_mechanical_couplings():
    g = two_wheel_vehicle()
    assert linear_coefficients(g["diff"], "omega_in", None) == pytest.approx([RATIO / 2, RATIO / 2])
    psd = planetary_bench()["psd"]
    assert linear_coefficients(psd, "omega_s", None) == pytest.approx([1 + K_PSD, -K_PSD])
    assert linear_coefficients(g["axle"], "F", "parts") == [1.0, 1.0]


def test_a_relation_not_linear_in_its_branches_is_refused_by_name():
    from models.gallery import bev_pmsm
    g = bev_pmsm.build()
    vg = g.variables()
    preds = [vg.alias["inv.i_d"], vg.alias["inv.i_q"]]
    d = Derivation(g)
    assert rule_for(d, "inv.i_dc", preds, g["inv"]).name == "distribution"
    asm = Assembly.for_graph(g)
    asm.references["inv.i_dc"] = "x.i_ref"
    with pytest.raises(InversionError, match="coupling 'inv': relation 'i_dc' is not linear in its branches"):
        distribution(d, asm, "inv.i_dc", preds, g["inv"])
    assert asm.blocks == []


def test_distribution_of_the_differential_speed_divides_each_share_by_its_coefficient():
    g = two_wheel_vehicle()
    d = Derivation(g, supplies={("ratio", "wheel_l.omega"): "ems.k_l", ("ratio", "wheel_r.omega"): "ems.k_r"})
    asm = Assembly.for_graph(g)
    asm.references["diff.omega_in"] = "ctl.w_ref"
    preds = ["wheel_l.omega", "wheel_r.omega"]
    assert rule_for(d, "diff.omega_in", preds, g["diff"]).name == "distribution"
    distribution(d, asm, "diff.omega_in", preds, g["diff"])
    el = asm.blocks[0].element
    wl = call(el, "wheel_l_omega_ref", y_ref=600.0, k_omega_l=0.3, k_omega_r=0.7)
    wr = call(el, "wheel_r_omega_ref", y_ref=600.0, k_omega_l=0.3, k_omega_r=0.7)
    assert (wl, wr) == (pytest.approx(60.0), pytest.approx(140.0))
    assert g["diff"].omega_in(g["diff"].params, wl, wr) == pytest.approx(600.0)     # the relation met


def test_distribution_of_willis_relation_with_the_other_branch_measured_or_given():
    g = planetary_bench()
    psd = g["psd"]
    # carrier on the path, ring measured: ω_c = (ω_s + k ω_r) / (1 + k)
    asm = Assembly.for_graph(g)
    asm.references["psd.omega_s"] = "ctl.w_ref"
    distribution(Derivation(g), asm, "psd.omega_s", ["J_c.omega"], psd)
    b = asm.blocks[0]
    assert b.measured == ["J_r.omega"]
    wc = call(b.element, "J_c_omega_ref", y_ref=500.0, w_omega_r=-50.0)
    assert wc == pytest.approx((500.0 - K_PSD * 50.0) / (1 + K_PSD))
    assert psd.omega_s(psd.params, wc, -50.0) == pytest.approx(500.0)
    # both on paths, the carrier given by the strategy, the ring takes the rest
    asm = Assembly.for_graph(g)
    asm.references["psd.omega_s"] = "ctl.w_ref"
    distribution(Derivation(g, supplies={("reference", "J_c.omega"): "ems.w_c"}), asm, "psd.omega_s",
                 ["J_c.omega", "J_r.omega"], psd)
    el = asm.blocks[0].element
    wr = call(el, "J_r_omega_ref", y_ref=500.0, r_omega_c=120.0)
    assert call(el, "J_c_omega_ref", y_ref=500.0, r_omega_c=120.0) == 120.0
    assert psd.omega_s(psd.params, 120.0, wr) == pytest.approx(500.0)


# ---------------------------------------------------------------------------- differential
PROFILE = ([0.0, 2.0, 12.0, 16.0], [0.0, 0.0, 12.0, 12.0])


def vehicle_run(k_l, k_r, w_l, w_r):
    g = two_wheel_vehicle()
    st = constant_strategy({"k_l": ("ratio:wheel_l.F", k_l), "k_r": ("ratio:wheel_r.F", k_r),
                            "w_l": ("weight:diff.T_in:diff.T_l", w_l), "w_r": ("weight:diff.T_in:diff.T_r", w_r)})
    c = derive_control(g, {"chassis.v": PROFILE}, ["chop.m"], strategy=st, limits={"chop.m": (0.0, 1.0)},
                       response_time={"chassis": 1.0})
    res = c.graph.compile(dt=1e-4, method="euler").run(PROFILE[0][-1], c.inputs, log_dt=0.01)
    return c, res


@pytest.fixture(scope="module")
def vehicle():
    return vehicle_run(0.4, 0.6, 0.5, 0.5)


def test_both_wheels_go_back_through_the_differential(vehicle):
    c, _ = vehicle
    assert [p[4:6] for p in c.paths] == [["diff.T_l", "wheel_l.F"], ["diff.T_r", "wheel_r.F"]]
    kinds = {b.name: (b.kind, b.inverts) for b in c.blocks}
    assert kinds["dist_axle"] == ("distribution", "axle")
    assert kinds["wgt_diff_T_in"] == ("weighting", "diff")
    assert c.block("wgt_diff_T_in").gains == {"diff.T_l": "weight ← ems.w_l", "diff.T_r": "weight ← ems.w_r"}
    assert c.block("dist_axle").measured == []                   # no wheel measured: both on the chain


def test_weighted_input_torque_tracking_and_balance(vehicle):
    _, res = vehicle
    f_ref = res["ctl_chassis.F_ref"]
    motoring = (res.t > 3.0) & (res.t < 11.0)
    # each wheel torque reference 2 k_D F r / (k α), weighted 0.5 / 0.5: F r / (k α)
    assert np.allclose(res["inv_diff_T_l.T_ref"][motoring], 2 * 0.4 * f_ref[motoring] * RADIUS / (RATIO * ALPHA))
    assert np.allclose(res["wgt_diff_T_in.T_in_ref"][motoring], f_ref[motoring] * RADIUS / (RATIO * ALPHA))
    # the differential shares the torque equally, whatever the distribution asked
    assert np.allclose(res["wheel_l.F"], res["wheel_r.F"])
    err = np.abs(res["chassis.v"] - np.interp(res.t, *PROFILE))
    assert err.max() < 0.1 and err[res.t > 14.0].max() < 1e-4
    assert res.energy_audit().max_relative_error < 1e-4


def test_inconsistent_weights_are_caught_by_the_speed_loop():
    # all the weight on the left wheel, which asks 40 %: 0.8 of the torque needed
    _, res = vehicle_run(0.4, 0.6, 1.0, 0.0)
    late = res.t > 14.0
    f_wheels = res["wheel_l.F"] + res["wheel_r.F"]
    assert np.allclose(res["wgt_diff_T_in.T_in_ref"], res["inv_diff_T_l.T_ref"])
    assert np.allclose(res["ctl_chassis.F_ref"][late], f_wheels[late] / 0.8, rtol=1e-3)
    assert np.abs(res["chassis.v"][late] - 12.0).max() < 1e-3       # the integral action makes it up
    assert res.energy_audit().max_relative_error < 1e-4


# ---------------------------------------------------------------------------- planetary gear
def test_planetary_gear_weights_the_sun_torque_of_carrier_and_ring():
    g = planetary_bench()
    fc, fr = 0.05, 0.04
    t = [0.0, 0.2, 2.0, 10.0]
    wc = np.array([0.0, 0.0, 100.0, 100.0])
    wr = -K_PSD * fc * wc / ((1 + K_PSD) * fr)       # the ring speed the carrier's torque balances
    st = constant_strategy({"w_c": ("weight:psd.T_s:psd.T_c", 0.7), "w_r": ("weight:psd.T_s:psd.T_r", 0.3)})
    c = derive_control(g, {"J_c.omega": (t, wc), "J_r.omega": (t, wr)}, ["chop.m"], strategy=st,
                       limits={"chop.m": (0.0, 1.0)}, response_time={"J_c": 0.5, "J_r": 0.5})
    b = c.block("wgt_psd_T_s")
    assert (b.kind, b.inverts) == ("weighting", "psd")
    assert b.gains == {"psd.T_c": "weight ← ems.w_c", "psd.T_r": "weight ← ems.w_r"}
    res = c.graph.compile(dt=1e-4, method="euler").run(10.0, c.inputs, log_dt=0.01)
    merged = 0.7 * res["inv_psd_T_c.T_ref"] + 0.3 * res["inv_psd_T_r.T_ref"]
    assert np.allclose(res["wgt_psd_T_s.T_s_ref"], merged)
    # one machine, two speeds: both reached where they are consistent (T_s = f_c ω_c / (1 + k))
    assert res.final("J_c.omega") == pytest.approx(100.0, abs=0.02)
    assert res.final("J_r.omega") == pytest.approx(wr[-1], abs=0.02)
    assert res.final("mot.T") == pytest.approx(fc * 100.0 / (1 + K_PSD), rel=1e-4)
    assert res.energy_audit().max_relative_error < 1e-4
