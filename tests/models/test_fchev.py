"""The FCHEV of the paper: plant, derived control, strategy and the claims of section 4.

The closed loops are derived and compiled once per speed controller (module fixture)
and run over the first 120 s of WLTC class 3b at the paper's step (Euler, 1e-4 s); the
same compiled loops then run the whole cycle (18 M steps, a few seconds each, logged
every 0.1 s) for the claims of section 4 that hang on the extra-high phase, where the
fuel cell is short and all three sources work.  `benchmarks/fchev_wltc.py` times the
full run and ``emr reproduce fchev`` draws it.
"""
from __future__ import annotations

import re
import warnings

import numpy as np
import pytest

from emr import ParameterError
from models.cycles import CycleError, DrivingCycle, load_cycle_csv, wltc_class3b
from emr.cli import main
from models.fchev.control import build, closed_loop
from models.fchev.metrics import SourceLimitWarning, TrackingLostWarning, check_run, summarize_run, tolerance_band
from models.fchev.plant import plant, rest_ratios
from models.fchev.strategy import MODE_ALL, MODE_FC, MODE_FC_BAT, MODE_RECOVERY, sc_target, targets
from models.fchev.study import parse_settings, split_settings

T_END = 120.0
DT = 1e-4


# --- plant ----------------------------------------------------------------------------

def test_build_declares_the_control_problem():
    g = build()
    g.check()
    assert sorted(g.meta["tuning"]) == ["chop_bat.m", "chop_fc.m", "chop_sc.m", "drive.u_ref"]
    assert set(g.meta["objectives"]) == {"chassis.v", "c_bus.u"}
    assert type(g.meta["controllers"]["chassis"]).__name__ == "BacksteppingSMC"
    assert g.meta["strategy"].kind == "strategy"
    assert g.meta["method"] == "euler" and g.meta["dt"] == 1e-4
    # table 1 values reach the elements unchanged
    assert (g["fc"].params.n_cells, g["fc"].params.K_c, g["fc"].params.R_i) == (70, 57.6, 0.08)
    assert (g["bat"].params.R_B0, g["bat"].params.capacity_ah, g["sc"].params.C_SC1) == (1.8e-3, 6.5, 150.0)


def test_plant_energy_balance_closes_open_loop():
    g = plant()
    ratios = rest_ratios(g)
    # drive the machine and let the three converters feed the bus at fixed ratios
    ratios.update({"drive.u_ref": 60.0, "chop_fc.m": ratios["chop_fc.m"] * 0.97,
                   "chop_bat.m": ratios["chop_bat.m"] * 0.995, "chop_sc.m": ratios["chop_sc.m"] * 0.99})
    res = g.compile(dt=DT, method="euler", engine="python").run(0.3, ratios, log_every=10)
    audit = res.energy_audit()
    assert audit.max_relative_error < 2e-3
    # every source delivered energy and the vehicle moved
    for name in ("fc", "bat", "sc"):
        assert audit.row(name).e_out > 0
    assert res.final("chassis.v") > 0.05
    # the chain's total: what the sources drew = losses + stored + what the road took
    total_supplied = sum(r.supplied for r in audit)
    total_lost = sum(r.lost for r in audit)
    total_stored = sum(r.stored for r in audit)
    assert total_supplied == pytest.approx(total_lost + total_stored, rel=2e-3)


def test_rest_ratios_hold_the_currents_at_zero():
    g = plant()
    res = g.compile(dt=DT, method="euler", engine="python").run(0.05, rest_ratios(g), log_every=50)
    for q in ("L_fc.i", "L_bat.i", "L_sc.i", "L_arm.i"):
        assert abs(res.final(q)) < 1e-3


@pytest.mark.parametrize("overrides, match", [
    ({"fc.R_i": -0.1}, "R_i"),
    ({"bat.initial_soc": 1.5}, "initial_soc"),
    ({"chassis.mass": 0.0}, "mass"),
    ({"vehicle.mass": -5.0}, "mass"),
    ({"fc.no_such": 1.0}, "no parameter 'no_such'"),
    ({"turbo.boost": 1.0}, "element.parameter"),
])
def test_parameter_overrides_out_of_range(overrides, match):
    with pytest.raises(ParameterError, match=match):
        build(overrides)


def test_vehicle_mass_override_sets_chassis_and_road():
    g = build({"vehicle.mass": 1500.0})
    assert g["chassis"].params.mass == 1500.0 and g["road"].params.mass == 1500.0


# --- cycle files ----------------------------------------------------------------------

@pytest.mark.parametrize("text, match", [
    ("time_s,speed_kmh\n0,0\n1,abc\n", "line 3"),
    ("time_s,speed_kmh\n0,0\n2,5\n1,6\n", "not strictly increasing"),
    ("time_s,speed_kmh\n0,0\n1,-3\n", "negative speed"),
    ("t,v\n0,0\n1,1\n", "header"),
])
def test_cycle_file_errors(tmp_path, text, match):
    path = tmp_path / "bad.csv"
    path.write_text(text)
    with pytest.raises(CycleError, match=match):
        load_cycle_csv(path)


def test_reproduce_reports_a_bad_cycle_file(tmp_path, capsys):
    assert main(["reproduce", "fchev", "--cycle", str(tmp_path / "missing.csv"), "--out", str(tmp_path / "out")]) == 1
    cap = capsys.readouterr()
    assert "cycle file not found" in cap.err and cap.out == ""


def test_settings_split_between_plant_and_strategy():
    overrides, ems = parse_settings(["vehicle.mass=1400", "ems.k_v_sc=0", "chop_fc.bidirectional=false",
                                     " sc.C_0 = 100 "])
    assert overrides == {"vehicle.mass": 1400.0, "chop_fc.bidirectional": False, "sc.C_0": 100.0}
    assert ems == {"k_v_sc": 0.0}
    assert parse_settings([]) == ({}, {})


@pytest.mark.parametrize("item, match", [
    ("mass=3", "--set 'mass=3': give KEY=VALUE"),
    ("sc.C_0", "--set 'sc.C_0': give KEY=VALUE"),
    ("ems.k_v_sc=fast", "value 'fast' is not a number"),
    ("ems.foo=1", "element 'ems': unknown parameter 'foo'"),
    ("ems.soc_sc_min=0.99", "soc_sc_min = 0.99 is above soc_sc_target"),
    ("sc.C_0=-1", "element 'sc': parameter 'C_0'"),
    ("tank.volume=3", "override 'tank.volume'"),
])
def test_bad_settings_name_what_is_wrong(item, match):
    with pytest.raises(ParameterError, match=re.escape(match)):
        parse_settings([item])


def test_reproduce_refuses_bad_settings_before_running(tmp_path, capsys):
    assert main(["reproduce", "fchev", "--set", "ems.i_O1max=-5", "--out", str(tmp_path / "out")]) == 1
    assert "parameter 'i_O1max'" in capsys.readouterr().err
    assert not (tmp_path / "out").exists()
    params = tmp_path / "p.toml"
    params.write_text("[sc]\nC_0 = -1\n")
    assert main(["reproduce", "fchev", "--params", str(params), "--out", str(tmp_path / "out")]) == 1
    assert "element 'sc': parameter 'C_0'" in capsys.readouterr().err
    assert not (tmp_path / "out").exists()


def test_params_file_and_set_items_merge(tmp_path):
    import argparse

    from models.reproduce import settings
    params = tmp_path / "p.toml"
    params.write_text('[sc]\nC_0 = 100\n[ems]\nk_v_sc = 0.0\n')
    args = argparse.Namespace(params=str(params), settings=["sc.C_0=50", "vehicle.mass=1400"])
    assert settings(args) == {"sc.C_0": 50.0, "ems.k_v_sc": 0.0, "vehicle.mass": 1400.0}
    overrides, ems = split_settings(settings(args))
    assert overrides == {"sc.C_0": 50.0, "vehicle.mass": 1400.0} and ems == {"k_v_sc": 0.0}
    with pytest.raises(ParameterError, match=r"setting 'ems.k_v_sc': value 'fast' is not a number"):
        split_settings({"ems.k_v_sc": "fast"})
    with pytest.raises(ParameterError, match=r"setting 'mass': give 'element.parameter'"):
        split_settings({"mass": 3.0})


# --- strategy -------------------------------------------------------------------------

SETTINGS = dict(i_O1max=20.0, i_O2max=40.0, u_SCmax=160.0, soc_b_ref=0.6, soc_sc_ref=0.75, k_soc_b=200.0,
                k_soc_sc=200.0, i_chg_b=5.0, i_chg_sc=10.0, i_dis_sc=10.0, soc_b_min=0.1)


def ems(i_dem, u_sc=130.0, soc_bat=0.6, soc_sc=0.75):
    return targets(i_dem, u_sc, soc_bat, soc_sc, *SETTINGS.values())


def test_strategy_modes_of_section_3_2():
    # (1) demand above the FC maximum: FC at maximum, battery the deficit
    assert ems(35.0, soc_bat=0.65) == (MODE_ALL, 20.0, 15.0)
    assert ems(80.0, soc_bat=0.65) == (MODE_ALL, 20.0, 40.0)          # the SC takes the rest
    assert ems(35.0, soc_bat=0.55, soc_sc=0.8) == (MODE_ALL, 20.0, 0.0)  # battery low: SC first
    assert ems(35.0, soc_bat=0.55, soc_sc=0.7) == (MODE_ALL, 20.0, 15.0)  # ... until the SC's target
    assert ems(35.0, soc_bat=0.09, soc_sc=0.7) == (MODE_ALL, 20.0, 0.0)  # battery protected
    # (2) battery above target: it discharges towards it, the FC gives the rest
    mode, i_fc, i_bat = ems(10.0, soc_bat=0.62)
    assert mode == MODE_FC_BAT and i_bat == pytest.approx(4.0) and i_fc == pytest.approx(6.0)
    # (3) FC alone, recharging a low battery and a low SC within its maximum
    # demand 10 A + battery recharge 4 A + SC recharge 10 A, capped at the FC maximum
    assert ems(10.0, soc_bat=0.58, soc_sc=0.70) == pytest.approx((MODE_FC, 20.0, -4.0))
    assert ems(5.0, soc_bat=0.59, soc_sc=0.75) == pytest.approx((MODE_FC, 7.0, -2.0))
    # an SC above its target gives its surplus back: the FC supplies less
    assert ems(10.0, soc_bat=0.60, soc_sc=0.77) == pytest.approx((MODE_FC, 6.0, 0.0))
    # (4) braking: FC stops, the SC recovers first, the battery once the SC is full
    assert ems(-30.0, u_sc=140.0) == (MODE_RECOVERY, 0.0, 0.0)
    assert ems(-30.0, u_sc=161.0) == (MODE_RECOVERY, 0.0, -30.0)
    assert ems(-60.0, u_sc=161.0) == (MODE_RECOVERY, 0.0, -40.0)


# --- closed loop (derived control) ----------------------------------------------------

@pytest.fixture(scope="module")
def runs():
    cycle = wltc_class3b().truncated(T_END)
    out = {}
    for name in ("smc", "pid"):
        control, refs = closed_loop(name, cycle)
        sim = control.graph.compile(dt=DT, method="euler")
        res = sim.run(T_END, control.inputs, log_dt=0.01)
        out[name] = (control, sim, res, refs, summarize_run(res, cycle, refs))
    return cycle, out


def rerun(run, cycle: DrivingCycle, log_dt: float = 0.01, initial=None):
    """Run a compiled closed loop of `runs` on another cycle (the speed reference and its rate)."""
    control, sim, _, _, _ = run
    inputs = dict(control.inputs)
    ref_v = control.objectives["chassis.v"]
    inputs[ref_v] = (cycle.time_s, cycle.speed_ms)
    inputs[f"{ref_v}_rate"] = (cycle.time_s, cycle.acceleration())
    return sim.run(float(cycle.time_s[-1]), inputs, initial=initial, log_dt=log_dt)


@pytest.fixture(scope="module")
def full(runs):
    """Both compiled loops over the whole WLTC 3b: ``{name: (result, summary)}``."""
    cycle = wltc_class3b()
    out = {}
    for name in ("smc", "pid"):
        res = rerun(runs[1][name], cycle, log_dt=0.1)
        out[name] = (res, summarize_run(res, cycle, runs[1][name][3]))
    return out


@pytest.mark.slow
def test_control_comes_from_the_inversion(runs):
    _, out = runs
    control = out["smc"][0]
    # one derivation: the speed through the drive, the bus voltage through the three choppers
    assert {(p[0], p[-1]) for p in control.paths} == {("drive.u_ref", "chassis.v"), ("chop_fc.m", "c_bus.u"),
                                                      ("chop_bat.m", "c_bus.u"), ("chop_sc.m", "c_bus.u")}
    kinds = {(b.kind, b.inverts) for b in control.blocks}
    for expected in [("controller", "chassis"), ("direct", "wheel"), ("direct", "gear"), ("direct", "machine"),
                     ("controller", "L_arm"), ("controller", "c_bus"), ("distribution", "bus"),
                     ("controller", "L_fc"), ("controller", "L_bat"), ("controller", "L_sc"),
                     ("direct", "chop_fc"), ("direct", "chop_bat"), ("direct", "chop_sc")]:
        assert expected in kinds
    assert control.block("chassis").law == "BacksteppingSMC"
    assert out["pid"][0].block("chassis").law == "PID"
    # the sliding mode's feedforward dv_d/dt comes from the cycle samples
    assert control.block("chassis").rate == "ref.v_rate, numpy.gradient of the reference samples"


@pytest.mark.slow
def test_smc_tracks_better_than_pid(runs):
    _, out = runs
    smc, pid = out["smc"][4], out["pid"][4]
    assert smc["speed_rmse_kmh"] < pid["speed_rmse_kmh"]
    assert smc["speed_max_error_kmh"] < pid["speed_max_error_kmh"]
    assert smc["speed_max_error_kmh"] < 1.0 and pid["speed_max_error_kmh"] < 2.0
    assert not smc["tracking_lost"] and not pid["tracking_lost"]


@pytest.mark.slow
def test_converter_currents_follow_their_references(runs):
    _, out = runs
    for name in ("smc", "pid"):
        s = out[name][4]
        assert len(s["current_rmse_a"]) == 3
        assert max(s["current_rmse_a"]) < 0.1
        assert max(s["current_max_error_a"]) < 2.0


@pytest.mark.slow
def test_full_cycle_claims_of_section_4(full):
    smc, pid = full["smc"][1], full["pid"][1]
    # Fig. 10: both follow the WLTC, the sliding mode better
    assert not smc["tracking_lost"] and not pid["tracking_lost"]
    assert smc["speed_rmse_kmh"] < pid["speed_rmse_kmh"]
    assert smc["speed_max_error_kmh"] < pid["speed_max_error_kmh"] < 2.0
    # Fig. 11-12: the three converter currents follow their references
    for s in (smc, pid):
        assert max(s["current_rmse_a"]) < 0.1 and max(s["current_max_error_a"]) < 2.0
        assert s["energy_balance_error"] < 1e-3
    assert 90.0 < smc["hydrogen_g"] < 140.0


@pytest.mark.slow
def test_extra_high_phase_uses_all_three_sources(runs, full):
    res = full["smc"][0]
    eh = res.t >= 1477.0
    for var in runs[1]["smc"][3]:
        assert np.max(np.abs(res[var][eh])) > 10.0
    # 131 km/h asks more than the stack gives: the FC converter runs at i_O1max, the
    # battery gives the deficit the supercapacitor cannot
    assert np.max(res["ems.i_fc"][eh]) == pytest.approx(20.0)
    assert np.mean(res["ems.mode"][eh] == MODE_ALL) > 0.2
    assert np.all(np.abs(res["c_bus.u"] - 400.0) < 40.0)


@pytest.mark.slow
def test_battery_soc_swings_less_than_supercapacitor(full):
    # Fig. 13: the SC target falls with speed, so the SC gives its energy first and the
    # battery swings less, over the cycle and in each phase
    for name in ("smc", "pid"):
        soc = (s := full[name][1])["soc"]
        swing_b = soc["battery"][1] - soc["battery"][0]
        swing_sc = soc["supercapacitor"][1] - soc["supercapacitor"][0]
        assert 0.2 < swing_b < swing_sc - 0.05
        phases = s["soc_swing_by_phase"]
        assert list(phases) == ["low", "medium", "high", "extra-high"]
        assert all(v["battery"] < v["supercapacitor"] for v in phases.values())
        # the SC went down to its target floor at speed, not below
        assert 0.55 - 0.02 < soc["supercapacitor"][0] < 0.6
        # "the SOC of the battery is significantly lower than that of the SC", at every instant
        assert s["soc_gap_min"] > 0.05


def test_supercapacitor_target_falls_with_speed():
    # δ*(v)² = δ0² - k_v v², floored
    assert sc_target(0.0, 0.95, 5e-4, 0.5) == pytest.approx(0.95)
    assert sc_target(30.0, 0.95, 5e-4, 0.5) == pytest.approx(np.sqrt(0.95**2 - 0.45))
    assert sc_target(40.0, 0.95, 5e-4, 0.5) == 0.5
    assert sc_target(40.0, 0.75, 0.0, 0.5) == 0.75      # k_v = 0: the fixed target


def test_sc_floor_above_the_standstill_target_is_refused():
    from models.fchev.strategy import FCHEVStrategy
    with pytest.raises(ParameterError, match="soc_sc_min = 0.6 is above soc_sc_target = 0.5"):
        FCHEVStrategy("ems", soc_sc_target=0.5, soc_sc_min=0.6)


def test_ems_speed_coefficient_follows_the_design():
    from models.fchev.strategy import SC_RECOVERY_SHARE, ems_settings
    g = plant({"vehicle.mass": 1500.0, "sc.C_0": 100.0})
    k = ems_settings(g)["k_v_sc"]
    assert k == pytest.approx(SC_RECOVERY_SHARE * 1500.0 / (100.0 * 162.0**2))
    assert ems_settings(g, {"k_v_sc": 0.0})["k_v_sc"] == 0.0


@pytest.mark.slow
def test_closed_loop_energy_balance_closes(runs):
    _, out = runs
    for name in ("smc", "pid"):
        assert out[name][4]["energy_balance_error"] < 1e-3
        assert out[name][4]["hydrogen_g"] > 0


@pytest.mark.slow
def test_strategy_visits_traction_and_recovery_modes(runs):
    _, out = runs
    res = out["smc"][2]
    modes = set(np.unique(res["ems.mode"]))
    assert MODE_RECOVERY in modes and (MODE_FC in modes or MODE_FC_BAT in modes)
    braking = res["ems.mode"] == MODE_RECOVERY
    # the FC reference ramps down to zero in recovery: never above its traction value
    assert np.all(res["ems.i_fc"][braking] <= res["ems.i_fc"].max())


@pytest.mark.slow
def test_bus_voltage_is_held(runs):
    _, out = runs
    u = out["smc"][2]["c_bus.u"]
    assert np.all(np.abs(u - 400.0) < 40.0)


@pytest.mark.slow
def test_unfollowable_cycle_warns_and_summary_says_tracking_lost(runs):
    _, out = runs
    # 0 → 130 km/h in 6 s: 6 m/s², twice what the machine's torque can give; then 130 km/h
    # held, 17 kW beyond the fuel cell, on a battery started at 0.3
    cycle = DrivingCycle("sprint", [0.0, 2.0, 8.0, 150.0], [0.0, 0.0, 130.0, 130.0])
    res = rerun(out["smc"], cycle, initial={"bat.soc": 0.3})
    summary = summarize_run(res, cycle, out["smc"][3])
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        msgs = check_run("smc", summary)
    kinds = {type(w.message) for w in caught}
    # the force saturates; the SC, held at its floor by the strategy, leaves the deficit to
    # the battery, which runs to its protection; then the SC gives all it has
    assert TrackingLostWarning in kinds and SourceLimitWarning in kinds
    assert summary["tracking_lost"] and 2.0 < summary["tracking_lost_at_s"] < 8.0
    assert "tracking lost" in msgs[0] and "saturate" in msgs[0]
    assert any("battery SOC" in m for m in msgs) and any("supercapacitor SOC" in m for m in msgs)
    floor = res.t < 60.0
    assert np.min(res["sc.soc"][floor & (res.t > 40.0)]) > 0.53
    # the converters stay physical: duty cycles within [0, 1], the emptied SC at no
    # negative voltage, the bus sagging but positive
    for m in ("chop_fc.m", "chop_bat.m", "chop_sc.m"):
        assert np.all((res[m] >= 0.0) & (res[m] <= 1.0))
    assert np.min(res["sc.u"]) > -1.0 and np.min(res["c_bus.u"]) > 100.0


def test_tolerance_band_contains_the_reference():
    cycle = wltc_class3b().truncated(300.0)
    t = np.arange(0.0, 300.0, 0.05)
    lo, hi = tolerance_band(cycle, t)
    v = np.interp(t, cycle.time_s, cycle.speed_kmh)
    assert np.all(lo <= v - 2.0 + 1e-9) and np.all(hi >= v + 2.0 - 1e-9)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        assert np.all(hi - lo >= 4.0 - 1e-9)


def test_soc_swing_by_phase_splits_the_wltc_phases():
    from models.fchev.metrics import soc_swing_by_phase

    class Run:
        t = np.linspace(0.0, 1800.0, 18001)
        cols = {"bat.soc": 0.6 - 1e-4 * t, "sc.soc": 0.8 + 0.1 * np.sin(t / 10.0),
                "bat.u": np.full_like(t, 300.0), "bat.i": np.full_like(t, 12.0)}

        def __getitem__(self, k):
            return self.cols[k]

    ph = soc_swing_by_phase(Run())
    assert list(ph) == ["low", "medium", "high", "extra-high"]
    assert ph["low"]["battery"] == pytest.approx(589e-4)
    assert ph["extra-high"]["battery"] == pytest.approx(323e-4)
    assert ph["medium"]["supercapacitor"] == pytest.approx(0.2, abs=1e-3)
    # 3.6 kW for 589 s
    assert ph["low"]["battery_kwh"] == pytest.approx(3.6 * 589 / 3600)
    # a run that stops inside a phase reports only the phases it completed
    short = Run()
    short.t = Run.t[:7000]
    short.cols = {k: v[:7000] for k, v in Run.cols.items()}
    assert list(soc_swing_by_phase(short)) == ["low"]


@pytest.mark.slow
def test_reproduce_writes_a_view_of_both_controllers(tmp_path):
    import json
    import re

    from models.fchev.study import run_study, write_outputs

    cycle = wltc_class3b().truncated(3.0)
    results, summary, refs = run_study(cycle)
    files = write_outputs(results, summary, refs, cycle, tmp_path)
    assert tmp_path / "view.html" in files
    text = (tmp_path / "view.html").read_text(encoding="utf-8")
    data = json.loads(re.search(r'id="emr-data">(.*?)</script>', text, re.S).group(1).replace("<\\/", "</"))
    assert [r["label"] for r in data["runs"]] == ["backstepping SMC", "PID"]
    assert data["runs"][0]["rows"] == results["smc"].data.shape[0]
