"""The FCHEV of the paper on the standard cycles (``emr reproduce fchev --cycle NAME``).

The default tests run a short window of US06 and of the NEDC; the slow ones run the
command itself and every cycle of the library whole (about 134 million steps, a few minutes),
as ``benchmarks/cycles.py`` does for the table of docs/cycles.md.
"""
from __future__ import annotations

import json
import warnings

import pytest

from emr.cli import main
from models.cycles import STANDARD_CYCLES, standard
from models.fchev.study import run_study


@pytest.mark.slow
def test_reproduce_takes_a_standard_cycle_by_name(tmp_path, capsys):
    # slow: the command compiles both controllers' loops (10 s to minutes, cache state)
    out = tmp_path / "us06"
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        assert main(["reproduce", "fchev", "--cycle", "us06", "--t-end", "16", "--out", str(out)]) == 0
    summary = json.loads((out / "summary.json").read_text())
    assert summary["cycle"] == "US06[:16]" and summary["t_end_s"] == pytest.approx(16.0)
    smc = summary["controllers"]["smc"]
    # US06's first acceleration (22 to 33 km/h in a second, ~3 m/s²) is more than the drive gives:
    # the traction force is held at its limit and the car falls out of the band at 13.9 s
    assert smc["tracking_lost"] and smc["tracking_lost_at_s"] == pytest.approx(13.9, abs=0.2)
    assert smc["speed_max_error_kmh"] == pytest.approx(2.7, abs=0.3)
    assert smc["tracking_margin_kmh"] < 0.0
    assert "tracking lost at t = 13.9" in capsys.readouterr().err


@pytest.mark.slow  # compiles the closed FCHEV loop (10-30 s): the default suite has no other such test
def test_short_windows_us06_lost_nedc_followed():
    # the default test: one compile of the SMC loop (about 10 s on an idle machine), two short runs.
    # US06 goes from 22 to 33 km/h in one second (~3 m/s²): the traction force saturates at 3547 N
    _, summary, _ = run_study(standard("us06").truncated(16.0), controllers=("smc",))
    smc = summary["controllers"]["smc"]
    assert smc["tracking_lost"] and smc["tracking_lost_at_s"] == pytest.approx(13.9, abs=0.2)
    assert smc["tracking_margin_kmh"] < 0.0 and smc["time_outside_tolerance_s"] < 0.5
    # the NEDC's first minute (1.04 m/s² at most) is followed well inside the band
    _, summary, _ = run_study(standard("nedc").truncated(60.0), controllers=("smc",))
    smc = summary["controllers"]["smc"]
    assert not smc["tracking_lost"] and smc["speed_rmse_kmh"] < 0.05
    assert 1.9 < smc["tracking_margin_kmh"] <= 2.0


@pytest.fixture(scope="module")
def whole_cycles():
    runs = {}
    for name in STANDARD_CYCLES:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            _, summary, _ = run_study(standard(name), controllers=("smc",))
        runs[name] = summary["controllers"]["smc"]
    return runs


@pytest.mark.slow
def test_every_cycle_but_us06_is_followed_within_the_wltp_band(whole_cycles):
    for name, run in whole_cycles.items():
        assert run.get("run_stopped") is None, name
        if name == "us06":
            assert run["tracking_lost"] and run["tracking_lost_at_s"] == pytest.approx(13.9, abs=0.2)
            assert run["time_outside_tolerance_s"] < 1.0
            continue
        assert not run["tracking_lost"], name
        assert run["speed_rmse_kmh"] < 0.02 and run["tracking_margin_kmh"] > 1.9, name


@pytest.mark.slow
def test_hydrogen_and_swings_per_cycle(whole_cycles):
    km = {name: standard(name).distance_km for name in whole_cycles}
    h2 = {name: run["hydrogen_g"] / km[name] * 100.0 for name, run in whole_cycles.items()}
    swing = {name: run["soc"]["battery"][1] - run["soc"]["battery"][0] for name, run in whole_cycles.items()}
    # the figures of docs/cycles.md (benchmarks/cycles.py), to 2 %
    for name, value in {"wltc3b": 479.8, "udds": 440.7, "hwfet": 573.2, "us06": 489.0, "nedc": 417.0}.items():
        assert h2[name] == pytest.approx(value, rel=0.02), name
    # the battery only joins on demanding cycles: idle on WLTC class 1, most used on US06
    assert swing["wltc1"] < 1e-3 and swing["us06"] == max(swing.values())
    for run in whole_cycles.values():
        assert run["soc"]["battery"][0] > 0.1 and run["soc"]["supercapacitor"][0] > 0.25
