"""The articulated truck's EMR, its closed loop on a stretch of C-WTVC, drop-and-pull, bad input."""
from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from emr.cli import main
from emr.errors import EMRError
from models.cycles import load_cycle_csv
from models.study_io import Steps
from models.truck.control import build, build_two_source
from models.truck.drop import TrailerEvent, drop_and_pull, parse_event
from models.truck.plant import Configuration, TruckSpec, build_plant

C_WTVC_CSV = Path(__file__).resolve().parents[2].parent / "shared" / "cycles" / "c_wtvc.csv"
needs_cycle = pytest.mark.skipif(not C_WTVC_CSV.is_file(),
                                 reason="C-WTVC table not found at ../shared/cycles/c_wtvc.csv (not redistributable)")
#: coarser than the study's 0.5 ms, still inside the stability of the 20 ms current loops
STEPS_TEST = Steps(dt=1e-3, method="rk4", log_dt=0.1)


# --- the EMR ---------------------------------------------------------------------------------------
def test_the_two_masses_are_a_conflict_that_merging_resolves():
    raw = build_plant(resolve=False)
    conflicts = [p for p in raw.problems() if p.kind == "conflict of association"]
    assert len(conflicts) == 1
    assert set(conflicts[0].elements) == {"m_trailer", "chassis"}
    g = build()
    assert "m_trailer" not in g.elements
    assert g["chassis"].params.mass == pytest.approx(18000.0)     # 5900 + 12100, Table 3's 18 t
    assert g.meta["merges"] == ["merged 'm_trailer' into 'chassis' through m_trailer – chassis: "
                                "mass = 5900 + 12100·1² = 18000"]
    assert g.problems() == []


def test_configurations_hold_the_right_parts():
    three, two = build(), build_two_source()
    assert {"fc", "uc", "bat", "split", "wheels"} <= set(three.elements)
    assert "uc" not in two.elements and "bat" in two.elements
    tractor = build_plant(Configuration(trailer=False, battery=False))
    assert "bat" not in tractor.elements and "drive_tl" not in tractor.elements
    assert tractor["chassis"].params.mass == 5900.0 and tractor.meta["merges"] == []
    assert set(tractor.variables().states()) == {"fc.v_act", "fc.m_h2", "L_fc.i", "uc.usoc", "L_uc.i", "C_bus.u",
                                                 "chassis.v"}
    with pytest.raises(ValueError, match="battery rides on the trailer"):
        Configuration(trailer=False, battery=True)
    with pytest.raises(ValueError, match="gross mass"):
        TruckSpec(gross_mass=9000.0)


# --- closed loop on a stretch of the cycle ----------------------------------------------------------------
@pytest.fixture(scope="module")
def cycle():
    if not C_WTVC_CSV.is_file():
        pytest.skip("C-WTVC table not found at ../shared/cycles/c_wtvc.csv (not redistributable)")
    return load_cycle_csv(C_WTVC_CSV)


@pytest.fixture(scope="module")
def runs(cycle):
    from models.truck.study import run_vehicle

    # first 240 s: urban start, the fuel cell starting, accelerations and braking
    three = run_vehicle(cycle, Configuration(), steps=STEPS_TEST, t_end=240.0)
    two = run_vehicle(cycle, Configuration(ultracap=False), steps=STEPS_TEST, t_end=240.0)
    return three, two


@pytest.mark.slow
@needs_cycle
def test_closed_loop_follows_the_cycle_and_closes_the_energy_balance(runs):
    for run in runs:
        m = run.metrics
        assert m["max_speed_error_kmh"] < 1.0
        assert 395.0 < m["bus_voltage_range_v"][0] and m["bus_voltage_range_v"][1] < 425.0
        assert m["energy_balance_max_rel_error"] < 1e-3
        # power beyond the sources' limits is reported, and small on this stretch (braking peaks)
        assert m["e_short_pos_kj"] + m["e_short_neg_kj"] < 100.0


@pytest.mark.slow
@needs_cycle
def test_similar_hydrogen_and_lower_battery_throughput_with_the_ultracapacitor(runs):
    three, two = (r.metrics for r in runs)
    # the same fuel-cell rule: the stack hydrogen of both trucks within a few percent
    assert three["c1_g"] == pytest.approx(two["c1_g"], rel=0.15)
    assert three["hydrogen_g"] == pytest.approx(two["hydrogen_g"], rel=0.1)
    # the ultracapacitor takes the transients: the battery's Aheff is clearly lower
    assert three["battery_aheff_ah"] < 0.6 * two["battery_aheff_ah"]
    assert three["fc_degradation_pct"] == pytest.approx(two["fc_degradation_pct"], rel=0.05)


@pytest.mark.slow
@needs_cycle
def test_drop_and_pull_segments_conserve_energy_and_soc(cycle):
    events = [TrailerEvent(46.0, "unhook"), TrailerEvent(137.0, "hook", bsoc=0.75)]
    out = drop_and_pull(cycle, events, t_end=180.0, steps=STEPS_TEST)
    s = out.segments
    assert [x.label for x in s] == ["loaded, with battery", "tractor alone", "new trailer, with battery"]
    assert [x.mass_kg for x in s] == [18000.0, 5900.0, 18000.0]
    for a, b in zip(out.results, out.results[1:]):
        # the tractor's states carry over the events
        for q in ("uc.usoc", "fc.m_h2", "fc.v_act", "C_bus.u", "chassis.v"):
            assert b[q][0] == pytest.approx(a.final(q), abs=1e-12)
    assert s[0].bsoc[1] < s[0].bsoc[0] and s[1].bsoc is None and s[2].bsoc[0] == 0.75
    assert any("BSOC = " in n for n in s[1].notes)
    for seg in s:
        assert seg.energy_balance_max_rel_error < 1e-3
        assert seg.hydrogen_g > 0.0
    assert out.as_dict()["hydrogen_g"] == pytest.approx(sum(x.hydrogen_g for x in s))


# --- bad input ------------------------------------------------------------------------------------------
def test_reproduce_without_a_cycle_names_the_option(capsys):
    assert main(["reproduce", "truck"]) == 1
    assert "--cycle" in capsys.readouterr().err


def test_drop_and_pull_without_a_cycle_names_the_option(capsys):
    assert main(["drop-and-pull"]) == 1
    assert "--cycle" in capsys.readouterr().err


def test_malformed_cycle_is_reported_with_its_file(tmp_path, capsys):
    bad = tmp_path / "bad.csv"
    bad.write_text("time_s,speed_kmh\n0,0\n1,abc\n")
    assert main(["reproduce", "truck", "--cycle", str(bad)]) == 1
    err = capsys.readouterr().err
    assert "bad.csv" in err and "--cycle" in err
    assert main(["drop-and-pull", "--cycle", str(tmp_path / "missing.csv")]) == 1
    assert "missing.csv" in capsys.readouterr().err


def test_trailer_events_are_validated(cycle):
    with pytest.raises(EMRError, match="outside the run"):
        drop_and_pull(cycle, [TrailerEvent(2000.0, "unhook")])
    with pytest.raises(EMRError, match="cycle speed is"):
        drop_and_pull(cycle, [TrailerEvent(100.0, "unhook")])
    with pytest.raises(EMRError, match="no trailer is hooked"):
        drop_and_pull(cycle, [TrailerEvent(46.0, "unhook"), TrailerEvent(137.0, "unhook")])
    with pytest.raises(EMRError, match="already hooked"):
        drop_and_pull(cycle, [TrailerEvent(46.0, "hook")])
    with pytest.raises(EMRError, match="ACTION@TIME"):
        parse_event("unhook740")
    with pytest.raises(EMRError, match="unknown option"):
        parse_event("hook@1170:colour=red")
    assert parse_event("hook@1170:soc=0.8:mass=9000") == TrailerEvent(1170.0, "hook", 9000.0, True, 0.8)


@pytest.mark.slow
@needs_cycle
def test_reproduce_writes_the_summary(tmp_path, runs):
    from models.truck import study as truck_study

    s = truck_study.write_outputs(*runs, tmp_path)
    data = json.loads((tmp_path / "summary.json").read_text())
    for key in ("three_source", "two_source"):
        truck = data[key]
        assert set(truck) == {"hydrogen_g", "fc_degradation_pct", "battery_aheff_ah", "mode", "distance_km",
                              "distance_deficit_m", "h2_g_per_km", "aheff_ah_per_km"}
        # the per-km figures are the totals over the distance driven
        assert truck["h2_g_per_km"] == pytest.approx(truck["hydrogen_g"] / truck["distance_km"], rel=1e-6)
        assert truck["aheff_ah_per_km"] == pytest.approx(truck["battery_aheff_ah"] / truck["distance_km"], rel=1e-6)
        assert truck["mode"] == "limits" and truck["distance_deficit_m"] >= 0.0
    assert "aheff_reduction_pct" in data
    assert (tmp_path / "fig10_three_sources.png").stat().st_size > 10_000
    assert (tmp_path / "fig11_two_sources.png").is_file()
    for run in runs:  # each truck drawn on its EMR (diagrams.view), named as its run
        assert 'id="emr-data"' in (tmp_path / f"view_{run.name}.html").read_text(encoding="utf-8")
    assert "why they differ" in truck_study.table(s)
    assert np.isfinite(data["aheff_reduction_pct"])


def test_reproduce_truck_takes_settings_of_its_spec(tmp_path, capsys):
    assert main(["reproduce", "truck", "--set", "fc.R_i=0.1", "--cycle", str(C_WTVC_CSV)]) == 1
    assert "truck design: no parameter 'fc.R_i'" in capsys.readouterr().err
    params = tmp_path / "truck.json"
    params.write_text('{"gross_mass": -3}')
    assert main(["reproduce", "truck", "--params", str(params), "--cycle", str(C_WTVC_CSV),
                 "--out", str(tmp_path / "out")]) == 1
    assert "truck design: gross_mass" in capsys.readouterr().err and not (tmp_path / "out").exists()
    from models.truck.plant import design
    assert design({"gross_mass": 16000.0}).m_trailer_loaded == 10100.0
