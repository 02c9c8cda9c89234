"""The truck's energy management keeps its SOC limits; both stack readings; Aheff normalisation."""
from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from models.cycles import load_cycle_csv
from models.study_io import Steps
from models.truck import study
from models.truck.control import COARSE_DT, controlled
from models.truck.plant import Configuration, TruckSpec, cycle_demand, fc_stack
from models.truck.strategy import TruckStrategy, envelope, govern, make_strategy

C_WTVC_CSV = Path(__file__).resolve().parents[2].parent / "shared" / "cycles" / "c_wtvc.csv"
needs_cycle = pytest.mark.skipif(not C_WTVC_CSV.is_file(),
                                 reason="C-WTVC table not found at ../shared/cycles/c_wtvc.csv (not redistributable)")
#: Euler at the study's step (RK4's figures, see docs/long_horizons.md)
DT = 5e-4
EULER = study.REPRODUCE_STEPS


def test_envelope_tapers_to_zero_before_each_limit():
    # band 0: the switches of section 4.1
    assert envelope(0.41, 0.4, 0.8, 0.0, 100.0, 50.0) == (100.0, -50.0)
    assert envelope(0.39, 0.4, 0.8, 0.0, 100.0, 50.0) == (0.0, -50.0)
    # band 0.02: zero over the last 0.005, full from 0.02 on, linear between
    assert envelope(0.404, 0.4, 0.8, 0.02, 100.0, 50.0)[0] == 0.0
    assert envelope(0.4125, 0.4, 0.8, 0.02, 100.0, 50.0)[0] == pytest.approx(50.0)
    assert envelope(0.5, 0.4, 0.8, 0.02, 100.0, 50.0) == (100.0, -50.0)
    assert envelope(0.7875, 0.4, 0.8, 0.02, 100.0, 50.0)[1] == pytest.approx(-25.0)


def test_governor_follows_the_profile_or_what_the_power_gives():
    # 100 kW at 20 m/s on 18 t: η P / v = 4600 N against 3532 N rolling + 1248 N air → decelerates
    m, f_roll, k_aero = 18000.0, 18000.0 * 9.81 * 0.02, 0.5 * 1.204 * 0.7 * 7.4
    v, lim = govern(20.0, 25.0, 0.1, 100e3, m, f_roll, k_aero, 0.92, 1.0)
    a = (0.92 * 100e3 / 20.0 - f_roll * np.tanh(2000.0) - k_aero * 400.0) / m
    assert lim == 1.0 and v == pytest.approx(20.0 + 0.1 * a)
    # plenty of power: the profile
    assert govern(20.0, 20.05, 0.1, 400e3, m, f_roll, k_aero, 0.92, 1.0) == (20.05, 0.0)


def test_the_paper_rules_stay_reachable():
    cyc = load_cycle_csv(C_WTVC_CSV) if C_WTVC_CSV.is_file() else None
    from models.cycles import wltc_class3b

    c = cyc or wltc_class3b()
    t, p = cycle_demand(c)
    profile = (c.time_s, c.speed_ms)
    old = make_strategy(Configuration(), TruckSpec(strategy="paper"), t, p, speed=profile)
    plain = {"sources": 3, "has_battery": True, "governed": False, "force_split": False, "braked": False}
    assert type(old) is TruckStrategy and old.parts == plain and old.params.soc_band == 0.0
    # rules 1-3 and nothing else: no cascade, no floor, no rule of the fuel cell + ultracapacitor form
    assert not old.params.saturate and old.params.p_fc_min == 0.0 and not old.params.fcuc_rule
    new = make_strategy(Configuration(), TruckSpec(), t, p, speed=profile)
    assert new.parts == {**plain, "governed": True} and new.params.soc_band == 0.02
    assert new.supplies["v_ref"] == "reference:chassis.v"
    two = make_strategy(Configuration(ultracap=False), TruckSpec(strategy="paper"), t, p)
    assert type(two) is TruckStrategy and two.parts == {**plain, "sources": 2}


def test_the_scaled_stack_reaches_table_5s_peak():
    spec = TruckSpec().scaled_stack()
    assert spec.fc_cells == 1405
    assert fc_stack(spec).max_power()[0] == pytest.approx(130e3, rel=1e-3)
    assert fc_stack(TruckSpec()).max_power()[0] == pytest.approx(101.8e3, rel=1e-3)
    # identical cells: the current of the maximum does not move
    assert fc_stack(spec).max_power()[1] == pytest.approx(fc_stack(TruckSpec()).max_power()[1])


# --- closed loop where the limits bind: the end of the rural part and the motorway of C-WTVC ------------
@pytest.fixture(scope="module")
def motorway():
    if not C_WTVC_CSV.is_file():
        pytest.skip("C-WTVC table not found at ../shared/cycles/c_wtvc.csv (not redistributable)")
    # from the last standstill before the motorway (1167 s) to the end: 633 s, 12 km
    return load_cycle_csv(C_WTVC_CSV).segment(1167.0, 1800.0)


@pytest.fixture(scope="module")
def limited_runs(motorway):
    # storages near their lower limits at the start: the limits bind within the run
    spec = TruckSpec(initial_bsoc=0.43, initial_usoc=0.3)
    three = study.run_vehicle(motorway, Configuration(), spec, steps=EULER)
    two = study.run_vehicle(motorway, Configuration(ultracap=False), spec, steps=EULER)
    # the same loops with other parameters: the compile cache serves them
    scaled = tuple(study.run_vehicle(motorway, cfg, spec.scaled_stack(), steps=EULER)
                   for cfg in (Configuration(), Configuration(ultracap=False)))
    return three, two, scaled


@pytest.mark.slow
@needs_cycle
def test_limits_hold_and_the_vehicle_falls_behind(limited_runs):
    three, two, _ = limited_runs
    for run in (three, two):
        res, m = run.result, run.metrics
        assert np.min(res["bat.soc"]) >= 0.4
        assert np.max(res["bat.soc"]) <= 0.8
        # the sources' limits held the vehicle back on the motorway: it is behind the cycle
        assert m["time_limited_s"] > 30.0
        assert m["distance_behind_m"] > 50.0 and m["time_behind_s"] > 0.0
        # what the governor planned, the sources delivered: almost nothing beyond the limits
        assert m["e_short_pos_kj"] < 50.0
        assert m["energy_balance_max_rel_error"] < 1e-3
    usoc = three.result["uc.usoc"]
    assert 0.25 <= np.min(usoc) and np.max(usoc) <= 0.9
    # the two-source truck, without the ultracapacitor's energy, falls further behind
    assert two.metrics["distance_behind_m"] > three.metrics["distance_behind_m"]


@pytest.mark.slow
@needs_cycle
def test_both_stack_readings_run_side_by_side(limited_runs, tmp_path):
    three, two, scaled = limited_runs
    assert scaled[0].metrics["fc_cells"] == 1405
    assert scaled[0].metrics["fc_stack_max_kw"] == pytest.approx(130.0, rel=1e-3)
    # the larger stack holds the vehicle back less
    assert scaled[0].metrics["distance_behind_m"] < three.metrics["distance_behind_m"]
    assert scaled[1].metrics["distance_behind_m"] < two.metrics["distance_behind_m"]
    s = study.write_outputs(three, two, tmp_path, scaled=scaled)
    assert s["scaled_stack"]["fc_cells"] == 1405
    # per truck its mode, the distance it drove and its hydrogen per km (issue 23)
    for key, run in (("three_source", three), ("two_source", two)):
        got = s[key]
        assert got["mode"] == "limits"
        assert got["distance_km"] == pytest.approx(run.metrics["cycle_distance_km"]
                                                   - run.metrics["distance_deficit_m"] / 1e3)
        assert got["h2_g_per_km"] == pytest.approx(got["hydrogen_g"] / got["distance_km"])
    text = study.table(s)
    for label in ("3-src T1", "3-src 130", "mode", "distance deficit", "hydrogen per km", "Aheff per km"):
        assert label in text
    assert "37 Ah" not in text
    assert (tmp_path / "fig10_three_sources_130kW.png").is_file()


@pytest.mark.slow
@needs_cycle
def test_where_the_limits_do_not_bind_the_governed_run_is_the_paper_rules_run(motorway):
    # first 60 s of the stretch, storages mid-window: the governed reference is the cycle itself
    cyc = motorway.segment(0.0, 60.0)
    t, p = cycle_demand(cyc)
    g, inputs = controlled(Configuration(ultracap=False), TruckSpec(), cyc, t=t, p_req=p)
    res = g.compile(dt=DT, method="euler").run(60.0, inputs, log_dt=0.1)
    # (within the rounding of the sample instants; the last row excepted: past the end of the
    # table the profile is held, its ramp is not)
    assert np.max(np.abs(res["ems.v_ref"] - res["ems.v_profile"])[:-1]) < 1e-3
    assert res.final("ems.t_limited") == 0.0


@pytest.mark.slow
@needs_cycle
def test_the_coarse_mode_matches_the_fine_run(motorway, limited_runs):
    # the coarse mode of long horizons (double layer quasi-static, current and bus loops
    # static), Euler at 50 ms, against the fine run (0.5 ms)
    fine = limited_runs[0]
    coarse = study.run_vehicle(motorway, Configuration(), TruckSpec(initial_bsoc=0.43, initial_usoc=0.3),
                               steps=Steps(dt=COARSE_DT, method="euler", log_dt=0.1), coarse=True)
    f, c = fine.metrics, coarse.metrics
    assert c["c1_g"] == pytest.approx(f["c1_g"], rel=0.01)
    assert c["battery_aheff_ah"] == pytest.approx(f["battery_aheff_ah"], rel=0.03)
    assert c["bsoc_end"] == pytest.approx(f["bsoc_end"], abs=0.005)
    assert c["usoc_end"] == pytest.approx(f["usoc_end"], abs=0.005)
    assert "v_act" in coarse.result.graph.elements["fc"].internals
    assert sorted(coarse.result.graph.meta["static_loops"]) == ["C_bus", "L_bat", "L_fc", "L_uc"]
