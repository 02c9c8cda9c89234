"""The truck's strategy is one block class whose parameters choose its parts (issue 20, item 3).

Every combination of parts (three or two sources, with or without the battery, the governor,
the force split, the brakes) is a `TruckStrategy`: it round-trips through a model file under
that one name, its rules give the values computed by hand below, and the closed loops the
studies build give, through a model file, the numbers the former per-combination classes gave.
"""
from __future__ import annotations

import inspect
import itertools
import math
from pathlib import Path

import numpy as np
import pytest

from emr import DefinitionError, Graph, ParameterError
from emr.modelfile import decode_value, encode_value
from emr.registry import lookup, name_of
from inversion import derive_control
from inversion.strategy import Strategy
from models.cycles import load_cycle_csv
from models.truck import strategy as ts
from models.truck.control import control_options, controlled, profile_inputs
from models.truck.plant import Configuration, TruckSpec, build_plant
from models.truck.strategy import TruckStrategy, with_brakes, with_force_split

C_WTVC_CSV = Path(__file__).resolve().parents[2].parent / "shared" / "cycles" / "c_wtvc.csv"

LIMITS = dict(p_avg=57e3, p_fc_max=92e3, p_bat_dis=170e3, p_bat_ch=90e3, **TruckStrategy.filter_params(0.01))
THREE = dict(p_avg_hyb=50e3, i_cap_max=1500.0, u_cap_max=205.2)
GOVERNOR = dict(mass=18e3, f_roll=18e3 * 9.81 * 0.006, k_aero=3.4, eta_drive=0.92)
SPLIT = dict(k_tr=0.4, k_tl=0.6)
BRAKES = dict(eta_regen=0.9, regen_margin=0.9, f_fb_max=150e3)
#: (sources, has_battery): the fuel cell + ultracapacitor + battery, the same without the
#: battery (the tractor alone, an ordinary trailer), the fuel cell + battery
FORMS = [(3, True), (3, False), (2, True)]
COMBINATIONS = [(s, b, g, f, k) for (s, b), g, f, k in itertools.product(FORMS, *[(False, True)] * 3)]


def _id(c):
    s, b, g, f, k = c
    return "-".join([f"{s}src" + ("" if b else "-nobat")] + [n for n, on in zip(("gov", "split", "brake"), (g, f, k))
                                                              if on])


def block(sources=3, has_battery=True, governed=False, force_split=False, braked=False, **kw):
    # the SOC band of the limits kept whenever a part of the kept limits is there, as the studies do
    args = dict(LIMITS, sources=sources, soc_band=0.02 if governed or braked else 0.0)
    if sources == 3:
        args.update(THREE, has_battery=has_battery, fcuc_rule=governed or braked)
    if governed:
        args.update(GOVERNOR, governed=True)
    if force_split:
        args.update(SPLIT, force_split=True)
    if braked:
        args.update(BRAKES, braked=True)
    args.update(kw)
    return TruckStrategy("ems", **args)


def rule(b, name, **point):
    """What block ``b`` computes for ``name`` at ``point`` (the arguments its relation reads, by name)."""
    rel, k = b.producer(name)
    out = b.relations[rel](b.params.as_tuple(), **{a: point[a] for a in b.relation_args(rel)})
    return out if k is None else out[k]


# --- one class, one registered name -------------------------------------------------------------
def test_one_strategy_class_and_no_class_made_at_import():
    made = [c for c in _subclasses(Strategy) if c.__module__ == ts.__name__]
    assert made == [TruckStrategy]
    assert name_of(TruckStrategy) == "TruckStrategy" and lookup("TruckStrategy") is TruckStrategy
    assert TruckStrategy.__qualname__ == "TruckStrategy"
    assert not any(hasattr(ts, old) for old in ("ThreeSourceStrategy", "TwoSourceStrategy",
                                                 "GovernedThreeSourceStrategy", "ThreeSourceSplitStrategy"))


def _subclasses(cls):
    out = []
    for sub in cls.__subclasses__():
        out += [sub, *_subclasses(sub)]
    return out


@pytest.mark.parametrize("combination", COMBINATIONS, ids=_id)
def test_every_combination_round_trips_under_one_name(combination):
    sources, has_battery, governed, force_split, braked = combination
    b = block(*combination)
    assert type(b) is TruckStrategy
    assert b.parts == dict(zip(("sources", "has_battery", "governed", "force_split", "braked"), combination))
    data = encode_value(b)
    assert data["$element"]["type"] == "TruckStrategy"
    back = decode_value(data)
    assert type(back) is TruckStrategy and back.params == b.params and back.sample_time == ts.SAMPLE_TIME
    for table in ("inputs", "discrete", "states", "internals", "measures", "supplies"):
        assert getattr(back, table) == getattr(b, table), table
    assert list(back.relations) == list(b.relations)
    assert all(back.relations[r] is fn for r, fn in b.relations.items())
    # what it supplies: the parts it holds
    expected = {"i_fc_ref"} | ({"i_cap_ref"} if sources == 3 and has_battery else set())
    expected |= {"v_ref"} if governed else set()
    expected |= {"k_tr", "k_tl"} if force_split else set()
    expected |= {"F_fb"} if braked else set()
    assert set(b.supplies) == expected
    assert ("bsoc" in b.measures) == has_battery and ("usoc" in b.inputs) == (sources == 3)
    assert ("p_cap_ref" in b.internals) == (sources == 3)


def test_the_added_parts_build_the_same_block_as_its_parameters():
    spec = TruckSpec()
    base = block(governed=True)
    built = with_brakes(with_force_split(base, SPLIT), spec)
    direct = block(governed=True, force_split=True, braked=True, eta_regen=spec.drive_efficiency,
                   regen_margin=spec.regen_margin, f_fb_max=spec.brake_force_max)
    assert built.params == direct.params and list(built.relations) == list(direct.relations)
    assert with_brakes(built, spec) is built and with_force_split(built, SPLIT) is built
    assert with_force_split(base, None) is base


# --- the rules of each part, by hand ------------------------------------------------------------
POINT = dict(u_bus=400.0, i_load=250.0, p_req=100e3, p_fc_rule=40e3, usoc=0.6, bsoc=0.6, fc_on=1.0, z1=0.0,
             z2=0.0, p_lp=40e3, t=10.05, v_gov=20.0, v_last=10.0, t_gov=10.0, v_ahead=20.05, v_profile=20.0,
             v=18.0, F_dem=-50e3, v_meas=10.0, p_absorb=100e3, F_fb=-40e3, p_short=-3e3, limited=1.0)
P_CAP = 1500.0 * 205.2 * 0.6          # the ultracapacitor's power limit at USOC 0.6 [W]


@pytest.mark.parametrize("combination", COMBINATIONS, ids=_id)
def test_rule_outputs_by_hand(combination):
    sources, has_battery, governed, force_split, braked = combination
    b = block(*combination)
    assert rule(b, "p_req", **POINT) == 400.0 * 250.0
    assert rule(b, "p_fc_rule", **POINT) == 40e3 and rule(b, "p_fc_rule", **{**POINT, "fc_on": 0.0}) == 0.0
    assert rule(b, "next_fc_on", **{**POINT, "fc_on": 0.0, "p_req": 58e3}) == 1.0      # above p_avg = 57 kW
    assert rule(b, "d_e_short_pos", **POINT) == 0.0 and rule(b, "d_e_short_neg", **POINT) == 3e3
    # the split of 100 kW with the stack at 40 kW: hybrid demand 60 kW above the 50 kW average
    split = tuple(rule(b, f"p_{x}_ref", **POINT) for x in ("fc", "bat", "cap") if b.producer(f"p_{x}_ref"))
    if sources == 2:
        expected = (40e3, 60e3)                         # the battery takes all of it
    elif has_battery:
        expected = (40e3, 0.4 * 60e3, 0.6 * 60e3)       # 2/5 battery, 3/5 ultracapacitor
    elif b.params.fcuc_rule:
        expected = (40e3 + 0.4 * 60e3, 0.0, 0.6 * 60e3)   # the addition fcuc_rule: the battery's part to the stack
    else:
        expected = (40e3, 0.0, 60e3)                    # the paper's rules: the ultracapacitor takes it
    assert split == pytest.approx(expected, rel=1e-15, abs=1e-9)
    assert rule(b, "p_short", **POINT) == 0.0
    assert rule(b, "i_fc_ref", **{**POINT, "p_fc_ref": 40e3}) == 100.0
    if sources == 3:
        assert rule(b, "i_cap_ref", **{**POINT, "p_cap_ref": 36e3}) == 90.0
    if governed:
        # the stack's maximum and the storages' discharge limits, far from their SOC limits
        p_avail = 92e3 + P_CAP * (sources == 3) + 170e3 * has_battery
        assert rule(b, "p_avail", **POINT) == pytest.approx(p_avail, rel=1e-15)
        assert rule(b, "next_v_gov", **{**POINT, "p_avail": 1e6}) == 20.05             # the profile
        assert rule(b, "next_limited", **{**POINT, "p_avail": 1e6}) == 0.0
        g = GOVERNOR
        a = (0.92 * 0.95 * 100e3 / 20.0 - g["f_roll"] * math.tanh(2000.0) - g["k_aero"] * 400.0) / g["mass"]
        assert rule(b, "next_v_gov", **{**POINT, "p_avail": 100e3}) == pytest.approx(20.0 + 0.1 * a, rel=1e-14)
        assert rule(b, "next_limited", **{**POINT, "p_avail": 100e3}) == 1.0
        assert rule(b, "v_ref", **POINT) == pytest.approx(15.0, rel=1e-14)                # halfway
        assert rule(b, "d_x_behind", **POINT) == 2.0 and rule(b, "d_t_limited", **POINT) == 1.0
        assert rule(b, "next_v_last", **POINT) == 20.0 and rule(b, "next_t_gov", **POINT) == 10.05
    if force_split:
        assert (rule(b, "k_tr", **POINT), rule(b, "k_tl", **POINT)) == (0.4, 0.6)
    if braked:
        # the storages' charge limits, far from their SOC limits
        p_abs = P_CAP * (sources == 3) + 90e3 * has_battery
        assert rule(b, "p_absorb", **POINT) == pytest.approx(p_abs, rel=1e-15)
        # 50 kN asked at 10 m/s, the storages taking 0.9 × 100 kW / (0.9 × 10 m/s) = 10 kN
        assert rule(b, "F_fb", **POINT) == pytest.approx(-40e3, rel=1e-15)
        assert rule(b, "d_e_friction", **POINT) == 4e5


def test_an_invalid_combination_names_the_block_and_the_parameter():
    with pytest.raises(ParameterError, match=r"element 'ems'.*'has_battery' = False is a parameter of the "
                                             r"three-source split.*\(sources=2\)"):
        TruckStrategy("ems", **LIMITS, sources=2, has_battery=False)
    with pytest.raises(ParameterError, match=r"element 'ems'.*'mass' = 18000.0 is a parameter of the speed "
                                             r"governor.*\(governed=False\)"):
        block(mass=18e3)
    with pytest.raises(ParameterError, match=r"the speed governor needs 'mass'"):
        TruckStrategy("ems", **LIMITS, **THREE, governed=True)
    with pytest.raises(ParameterError, match=r"the friction brakes needs 'f_fb_max' > 0"):
        block(braked=True, f_fb_max=0.0)
    with pytest.raises(ParameterError, match=r"the three-source split needs 'i_cap_max'"):
        TruckStrategy("ems", **LIMITS, p_avg_hyb=50e3, u_cap_max=205.2)
    with pytest.raises(ParameterError, match=r"the force split needs ratios that do not sum to 0"):
        block(force_split=True, k_tr=0.0, k_tl=0.0)

    class Other(Strategy):
        internals = {"k": ts.Var("-", "ratio")}
        supplies = {"k": "ratio:wheel_tr.F"}

        @staticmethod
        def k(p):
            return 1.0
    with pytest.raises(DefinitionError, match=r"with_brakes: strategy 'mine' is a Other, not a TruckStrategy"):
        with_brakes(Other("mine"), TruckSpec())


def test_the_rules_are_documented_functions_of_the_module():
    # each relation is a function of models.truck.strategy: none is made per block
    b = block(governed=True, force_split=True, braked=True)
    assert all(inspect.getmodule(fn) is ts for fn in b.relations.values())


# --- the closed loops, through a model file -------------------------------------------------------
#: Numbers of the former classes (ThreeSourceStrategy & co., made by the class factories),
#: from a run of the commit before this change (03c9dfc): sums over the 0.1 s log of 20 s of C-WTVC
#: (RK4 at 1 ms) and the values at 20 s.
OLD = {
    "three_kept": {
        "chassis.v": (429.76332705244283, 5.109757800665242),
        "C_bus.u": (82007.50467276707, 407.9988399615349),
        "ems.p_req": (4249062.842995796, 76490.79502129806),
        "ems.p_fc_ref": (123500.0, 6500.0),
        "ems.p_bat_ref": (503466.8015265837, 27996.31800851923),
        "ems.p_cap_ref": (3622096.041469213, 41994.477012778836),
        "ems.p_lp": (313431.62689163303, 5947.056263626312),
        "bat.soc": (120.59525213614107, 0.599517429022141),
        "uc.usoc": (136.2815464071274, 0.6294121948213603),
        "ems.x_behind": (6.515987803052957, 0.07684603710477572),
    },
    "two_paper": {
        "chassis.v": (429.76332705244283, 5.109757800665242),
        "C_bus.u": (82007.95861744534, 407.99964048312046),
        "ems.p_req": (4249062.842995817, 76490.79502129827),
        "ems.p_fc_ref": (123500.0, 6500.0),
        "ems.p_bat_ref": (4125562.842995817, 69990.79502129827),
        "ems.p_lp": (313431.6268916316, 5947.05626362622),
        "bat.soc": (120.3664035682552, 0.5959249520895197),
    },
    "tractor_kept": {
        "chassis.v": (429.76332705244283, 5.109757800665243),
        "C_bus.u": (82007.99442913536, 407.9997219716467),
        "ems.p_req": (1404125.6287138583, 25375.96786909374),
        "ems.p_fc_ref": (0.0, 0.0),
        "ems.p_bat_ref": (0.0, 0.0),
        "ems.p_cap_ref": (1404125.6287138583, 25375.96786909374),
        "ems.p_lp": (103242.83823189675, 1962.2506559940123),
        "uc.usoc": (139.24877033798435, 0.6738892536886723),
        "ems.x_behind": (6.515987803052914, 0.07684603710477604),
    },
}
CASES = {"three_kept": (Configuration(), TruckSpec()),
         # the former paper-rules setting: the cascade with switches, the stack's floor
         "two_paper": (Configuration(ultracap=False), TruckSpec(soc_envelopes=False, governor=False, fcuc_rule=False,
                                                                friction_brakes=False)),
         "tractor_kept": (Configuration(trailer=False, battery=False), TruckSpec())}
COLUMNS = ("chassis.v", "C_bus.u", "ems.p_req", "ems.p_fc_ref", "ems.p_bat_ref", "ems.p_cap_ref", "ems.p_lp", "bat.soc",
           "uc.usoc", "ems.x_behind")


@pytest.fixture(scope="module")
def cwtvc():
    if not C_WTVC_CSV.is_file():
        pytest.skip("C-WTVC table not found at ../shared/cycles/c_wtvc.csv (not redistributable)")
    return load_cycle_csv(C_WTVC_CSV)


# every case with the slow tests (about 25 s each)
@pytest.mark.parametrize("case", [pytest.param("three_kept", marks=pytest.mark.slow),
                                  pytest.param("two_paper", marks=pytest.mark.slow),
                                  pytest.param("tractor_kept", marks=pytest.mark.slow)])
def test_the_closed_loops_through_a_model_file_give_the_former_results(case, cwtvc):
    cfg, spec = CASES[case]
    graph, inputs = controlled(cfg, spec, cwtvc)
    direct = graph.compile(dt=1e-3, method="rk4").run(20.0, inputs, log_dt=0.1)
    plant = build_plant(cfg, spec)
    plant.meta.update(control_options(plant, cwtvc))
    text = plant.to_json()
    assert '"type": "TruckStrategy"' in text
    back = Graph.from_json(text, source=f"{case}.json")
    assert back.to_json() == text
    control = derive_control(back)
    ins = dict(control.inputs)
    if back.meta["objectives"]["chassis.v"] == "strategy":
        ins.update(profile_inputs(back.meta["strategy"].name, cwtvc.time_s, cwtvc.speed_ms))
    res = control.graph.compile(dt=1e-3, method="rk4").run(20.0, ins, log_dt=0.1)
    np.testing.assert_array_equal(res.data, direct.data)
    got = {c: (float(np.sum(res[c])), float(res[c][-1])) for c in COLUMNS if c in res}
    assert got.keys() == OLD[case].keys()
    for c, (total, last) in OLD[case].items():
        assert got[c][0] == pytest.approx(total, rel=1e-12, abs=1e-12), c
        assert got[c][1] == pytest.approx(last, rel=1e-12, abs=1e-12), c
