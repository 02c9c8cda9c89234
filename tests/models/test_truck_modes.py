"""The truck's strategy modes (issue 23): the paper's rules alone against the default, eq. (19) term by term,
and the full-cycle figures documented in docs/truck_ems.md."""
from __future__ import annotations

import re
from pathlib import Path

import numpy as np
import pytest

from emr import ParameterError
from emr.settings import parse_assignments
from models.cycles import load_cycle_csv
from models.truck import metrics as tm
from models.truck import study
from models.truck.control import controlled
from models.truck.plant import ADDITIONS, Configuration, TruckSpec, design
from models.truck.strategy import split_three, split_two

REPO = Path(__file__).resolve().parents[2]
C_WTVC_CSV = REPO.parent / "shared" / "cycles" / "c_wtvc.csv"
needs_cycle = pytest.mark.skipif(not C_WTVC_CSV.is_file(),
                                 reason="C-WTVC table not found at ../shared/cycles/c_wtvc.csv (not redistributable)")


# --- the modes ------------------------------------------------------------------------------------
def test_the_modes_name_their_additions():
    assert TruckSpec().strategy == "limits" and TruckSpec().mode == "limits"
    assert TruckSpec().additions() == dict.fromkeys(ADDITIONS, True)
    paper = design(parse_assignments(["strategy=paper"]))       # what --set strategy=paper gives
    assert paper.additions() == dict.fromkeys(ADDITIONS, False) and paper.mode == "paper"
    assert design(parse_assignments(["governor=false"])).mode == "limits -governor"
    assert TruckSpec(strategy="paper", saturation=True).mode == "paper +saturation"
    assert set(ADDITIONS) == {"idle_floor", "saturation", "soc_envelopes", "governor", "fcuc_rule",
                              "friction_brakes"}
    with pytest.raises(ParameterError, match="strategy"):
        design({"strategy": "papers"})


def test_without_the_cascade_each_source_gets_what_the_rules_give():
    # battery at 0.39 (below BSOCmin), ultracapacitor at 0.6: the rules give the battery 2/5 of
    # the 60 kW above the 50 kW average, the ultracapacitor 3/5
    args = (100e3, 40e3, 0.6, 0.39, 1.0, 50e3, 0.4, 0.4, 0.8, 0.25, 0.9, 0.4, 0.8, 300e3, 170e3, 90e3, 92e3, 1.0)
    fc, bat, cap, short = split_three(*args, 0.0, 0.0, 0.0)
    assert (fc, bat, cap) == pytest.approx((40e3, 24e3, 36e3)) and short == pytest.approx(24e3)
    # with the cascade the battery's part, beyond its window, goes to the ultracapacitor
    fc, bat, cap, short = split_three(*args, 0.0, 0.0, 1.0)
    assert (fc, bat, cap, short) == pytest.approx((40e3, 0.0, 60e3, 0.0))
    # two sources: all of it to the battery, what is beyond its discharge limit reported
    assert split_two(300e3, 40e3, 0.6, 1.0, 0.4, 0.8, 170e3, 90e3, 92e3, 0.0, 0.0) == pytest.approx(
        (40e3, 260e3, 90e3))
    assert split_two(300e3, 40e3, 0.6, 1.0, 0.4, 0.8, 170e3, 90e3, 92e3, 0.0, 1.0) == pytest.approx(
        (92e3, 170e3, 38e3))


# --- eq. (19) responds to its other terms ------------------------------------------------------------
def test_degradation_responds_to_stops_idling_load_changes_and_high_power():
    k = np.arange(0, 3601)                               # one hour on Table 2's 1 s grid
    p = np.full(k.shape, 50e3)
    p[(k >= 600) & (k < 900)] = 3e3                      # idling: below 5 % of 130 kW for 300 s
    p[(k >= 900) & (k < 1200)] = 0.0                     # stopped for 300 s, then restarted
    ramp = (k >= 1800) & (k < 1805)
    p[ramp] = 50e3 + 14e3 * (k[ramp] - 1800)            # 14 kW/s: above 10 % of 130 kW per second
    p[(k >= 1805) & (k < 2400)] = 120e3                  # above 90 % of 130 kW for 595 s
    on = np.where((k >= 900) & (k < 1200), 0.0, 1.0)
    d = tm.fc_degradation(k.astype(float), p, on, 130e3)
    assert d.t1_h == pytest.approx(300 / 3600) and d.n1 == 1
    # load changes: 50 → 3 kW, 0 → 50 kW at the restart, five ramp steps, 120 → 50 kW
    assert d.t2_h == pytest.approx(8 / 3600) and d.t3_h == pytest.approx(595 / 3600)
    c = tm.TABLE2
    natural = c["Kp"] * c["beta"] * 1.0
    expected = c["Kp"] * (c["k1"] * 300 / 3600 + c["k2"] + c["k3"] * 8 / 3600 + c["k4"] * 595 / 3600) + natural
    assert d.percent == pytest.approx(expected, rel=1e-12)
    assert d.percent > 1.2 * natural
    # a steady stack that never stops: Kp·β·T alone, the figure every default run gives
    steady = tm.fc_degradation(k.astype(float), np.full(k.shape, 50e3), np.ones(k.shape), 130e3)
    assert (steady.t1_h, steady.n1, steady.t2_h, steady.t3_h) == (0.0, 0, 0.0, 0.0)
    assert steady.percent == pytest.approx(natural, rel=1e-12)


# --- the paper's mode in closed loop -------------------------------------------------------------------
@pytest.mark.slow
@needs_cycle
def test_in_the_paper_mode_the_stack_delivers_the_filtered_demand():
    # the motorway of C-WTVC with both storages near their lower limits: where the default
    # mode's cascade moves the stack off the filtered demand
    cycle = load_cycle_csv(C_WTVC_CSV).segment(1167.0, 1407.0)
    spec = TruckSpec(strategy="paper", initial_bsoc=0.43, initial_usoc=0.3)
    graph, inputs = controlled(Configuration(), spec, cycle)
    res = graph.compile(dt=5e-4, method="euler").run(240.0, inputs, log_dt=0.1)
    ems = [el for el in graph.elements.values() if type(el).__name__ == "TruckStrategy"][0]
    p_max = ems.params.p_fc_max
    assert ems.params.p_fc_min == 0.0 and not ems.params.saturate and ems.params.soc_band == 0.0
    on = res["ems.fc_on"] > 0.5
    lp = res["ems.p_lp"]
    inside = on & (lp >= 0.0) & (lp <= p_max)
    assert inside.sum() > 1000 and (on & (lp > p_max)).any()    # the demand leaves the range too
    np.testing.assert_array_equal(res["ems.p_fc_ref"][inside], lp[inside])
    # the stack's power at the bus follows its reference (the current loop settles in 20 ms; the
    # reference ramps with the filter, measured 0.35 % median lag)
    p_bus = res["C_bus.u"] * res["dcdc_fc.i_O"]
    err = np.abs(p_bus - res["ems.p_fc_ref"])[inside]
    assert np.median(err) < 1e-2 * np.mean(lp[inside]) and np.mean(err) < 2e-2 * np.mean(lp[inside])
    # without the cascade the battery is taken below BSOCmin: reported, not hidden
    assert np.min(res["bat.soc"]) < 0.4 and res.final("ems.e_short_pos") > 0.0


# --- the full-cycle figures of docs/truck_ems.md ---------------------------------------------------------
#: Both trucks over the whole C-WTVC (Table 1's stack, Euler 0.5 ms), as docs/truck_ems.md gives
#: them (`python benchmarks/truck_compare.py`): H2 per km [g/km], Aheff [Ah], degradation [%].
DOCUMENTED = {
    "paper": {"three_source": (120.83, 27.18, 0.00751), "two_source": (121.05, 65.77, 0.00751)},
    "limits": {"three_source": (116.67, 26.35, 0.00735), "two_source": (114.29, 53.52, 0.00735)},
}


@pytest.fixture(scope="module")
def full_cycle():
    if not C_WTVC_CSV.is_file():
        pytest.skip("C-WTVC table not found at ../shared/cycles/c_wtvc.csv (not redistributable)")
    modes = {m: study.COMPARE_MODES[m] for m in DOCUMENTED}
    return study.run_modes(load_cycle_csv(C_WTVC_CSV), modes)


@pytest.mark.slow
@pytest.mark.parametrize("mode", list(DOCUMENTED))
def test_the_full_cycle_figures_are_those_documented(full_cycle, mode):
    docs = (REPO / "docs" / "truck_ems.md").read_text(encoding="utf-8")
    for run in full_cycle[mode]:
        key = "three_source" if run.config.ultracap else "two_source"
        m = run.metrics
        got = (m["h2_g_per_km"], m["battery_aheff_ah"], m["fc_degradation_pct"])
        paper = study.PAPER[key]
        print(f"{mode} {key}: H2 {got[0]:.2f} g/km (paper {paper['hydrogen_g'] / m['cycle_distance_km']:.2f}), "
              f"Aheff {got[1]:.2f} Ah (paper {paper['battery_aheff_ah']}), degradation {got[2]:.5f} % "
              f"(paper {paper['fc_degradation_pct']})")
        want = DOCUMENTED[mode][key]
        assert got == pytest.approx(want, rel=2e-3), (mode, key)
        # the documented table holds the same figures
        tag = "3-src" if run.config.ultracap else "2-src"
        row = next((ln for ln in docs.splitlines() if ln.startswith(f"| {mode} | {tag} |")), "")
        assert row, f"docs/truck_ems.md has no row '| {mode} | {tag} |'"
        for text in (f"{want[0]:.2f}", f"{want[1]:.2f}", f"{want[2]:.5f}"):
            assert re.search(rf"\|\s*{re.escape(text)}\s*\|", row), (mode, key, text, row)
        # both trucks did all of the cycle's work where there is no governor
        if mode == "paper":
            assert abs(m["distance_deficit_m"]) < 10.0
