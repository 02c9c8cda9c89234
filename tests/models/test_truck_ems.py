"""Energy management of section 4.1 and the metrics of section 3.2, without simulation."""
from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy import signal

from emr.errors import ParameterError
from models.truck import metrics as tm
from models.truck.plant import TruckSpec
from models.truck.strategy import (TruckStrategy, butterworth, design_averages, offline_fc_power, split_three,
                                   split_two)

LIMITS = dict(p_avg=57e3, p_fc_max=92e3, p_bat_dis=170e3, p_bat_ch=90e3)


def three(**kw):
    args = dict(LIMITS, p_avg_hyb=50e3, i_cap_max=1500.0, u_cap_max=205.2)
    args.update(kw)
    return TruckStrategy("ems", **args, **TruckStrategy.filter_params(0.01))


def rules(p_req, p_fc, usoc, bsoc=0.6, fc_on=1.0, avg=50e3, has_bat=1.0):
    # as the block does: without a battery its limits are zero
    return split_three(p_req, p_fc, usoc, bsoc, fc_on, avg, 0.4, 0.4, 0.8, 0.25, 0.9, 0.4, 0.8, 300e3,
                       170e3 * has_bat, 90e3 * has_bat, 92e3, has_bat)


# --- the filter -------------------------------------------------------------------------------
def test_butterworth_is_scipy_second_order_with_unit_dc_gain_and_3db_at_cutoff():
    b, a = butterworth(0.01, 0.1)
    b_ref, a_ref = signal.butter(2, 0.01, fs=10.0)
    np.testing.assert_allclose(b, b_ref)
    np.testing.assert_allclose(a, a_ref)
    assert b.sum() / a.sum() == pytest.approx(1.0, rel=1e-9)
    _, h = signal.freqz(b, a, worN=[0.01], fs=10.0)
    assert abs(h[0]) == pytest.approx(2 ** -0.5, rel=1e-6)


def test_butterworth_rejects_a_cutoff_above_nyquist():
    with pytest.raises(ValueError, match="cut-off"):
        butterworth(6.0, 0.1)


def test_block_filter_states_reproduce_lfilter():
    s = three()
    p = s.params.as_tuple()
    rng = np.random.default_rng(1)
    x = rng.normal(60e3, 30e3, 500)
    z1 = z2 = 0.0
    y = []
    for xn in x:
        y.append(s.relations["next_p_lp"](p, xn, z1))
        z1, z2 = s.relations["next_z1"](p, xn, z1, z2), s.relations["next_z2"](p, xn, z1)
    b, a = butterworth(0.01)
    np.testing.assert_allclose(y, signal.lfilter(b, a, x), rtol=1e-10, atol=1e-6)


def test_fuel_cell_starts_above_the_average_demand_and_stays_on():
    s = three()
    p = s.params.as_tuple()
    next_fc_on, p_fc_rule = s.relations["next_fc_on"], s.relations["p_fc_rule"]
    assert next_fc_on(p, 0.0, 56e3) == 0.0
    assert next_fc_on(p, 0.0, 58e3) == 1.0
    assert next_fc_on(p, 1.0, -100e3) == 1.0
    # once on, the filtered demand within [5 % of 130 kW, the stack's bus maximum]
    assert p_fc_rule(p, 1.0, 40e3) == 40e3
    assert p_fc_rule(p, 1.0, -10e3) == 6.5e3
    assert p_fc_rule(p, 1.0, 200e3) == 92e3
    assert p_fc_rule(p, 0.0, 40e3) == 0.0


# --- the rules of section 4.1 ----------------------------------------------------------------------
def test_rules_of_section_4_1():
    # hybrid demand 60 kW above the 50 kW average, USOC fine: battery 2/5, ultracapacitor 3/5
    fc, bat, cap, short = rules(100e3, 40e3, 0.6)
    assert (fc, bat, cap, short) == pytest.approx((40e3, 24e3, 36e3, 0.0))
    # below the average: the ultracapacitor alone
    assert rules(70e3, 40e3, 0.6)[1:3] == pytest.approx((0.0, 30e3))
    # USOC below 0.4: the battery alone
    assert rules(70e3, 40e3, 0.35)[1:3] == pytest.approx((30e3, 0.0))
    # braking with USOC below 0.8: the ultracapacitor absorbs it all
    assert rules(-80e3, 10e3, 0.7)[1:3] == pytest.approx((0.0, -90e3))
    # braking with USOC above 0.8: the battery
    assert rules(-80e3, 10e3, 0.85)[1:3] == pytest.approx((-90e3, 0.0))


def test_two_source_rule_gives_the_battery_everything():
    fc, bat, short = split_two(100e3, 40e3, 0.6, 1.0, 0.4, 0.8, 170e3, 90e3, 92e3)
    assert (fc, bat, short) == pytest.approx((40e3, 60e3, 0.0))


def test_saturation_moves_power_and_reports_the_rest():
    # battery at BSOCmin cannot discharge: its 2/5 go to the ultracapacitor
    fc, bat, cap, short = rules(100e3, 40e3, 0.6, bsoc=0.4)
    assert (bat, cap, short) == pytest.approx((0.0, 60e3, 0.0))
    # both storages empty: the fuel cell's margin first, the rest is reported and put on the battery
    fc, bat, cap, short = rules(150e3, 40e3, 0.2, bsoc=0.39)
    assert fc == pytest.approx(92e3)
    assert short == pytest.approx(58e3)
    assert bat == pytest.approx(58e3)
    # tractor alone: no battery, the remainder stays with the bus slack (the ultracapacitor)
    fc, bat, cap, short = rules(150e3, 40e3, 0.2, has_bat=0.0)
    assert bat == 0.0 and short == pytest.approx(58e3)


@settings(max_examples=300, deadline=None)
@given(p_req=st.floats(-400e3, 400e3), p_fc=st.floats(0.0, 92e3), usoc=st.floats(0.0, 1.0),
       bsoc=st.floats(0.0, 1.0), fc_on=st.sampled_from([0.0, 1.0]), has_bat=st.sampled_from([0.0, 1.0]))
def test_the_split_never_loses_power(p_req, p_fc, usoc, bsoc, fc_on, has_bat):
    fc, bat, cap, short = rules(p_req, p_fc * fc_on, usoc, bsoc, fc_on, has_bat=has_bat)
    delivered = fc + bat + cap + (0.0 if has_bat else short)
    assert delivered == pytest.approx(p_req, abs=1e-6)
    assert 0.0 <= fc <= 92e3 + 1e-9


def test_contradictory_soc_limits_are_refused():
    with pytest.raises(ParameterError, match="battery SOC limits contradict"):
        three(bsoc_min=0.8, bsoc_max=0.4)
    with pytest.raises(ParameterError, match="ultracapacitor SOC limits contradict"):
        three(usoc_low=0.85)
    with pytest.raises(ValueError, match="BSOCmin = 0.9"):
        TruckSpec(bsoc_min=0.9)
    with pytest.raises(ParameterError, match="battery SOC limits"):
        TruckStrategy("ems", sources=2, **LIMITS, bsoc_min=0.5, bsoc_max=0.5, **TruckStrategy.filter_params(0.01))


def test_design_averages():
    t = np.arange(0.0, 1001.0)
    p = np.where(t < 500, 20e3, 100e3)
    avg = design_averages(t, p, 0.01, 6.5e3, 92e3)
    assert avg["p_avg"] == pytest.approx(60e3, rel=1e-3)
    ts, p_fc = offline_fc_power(t, p, avg["p_avg"], 6.5e3, 92e3, 0.01)
    assert p_fc[ts < 499].max() == 0.0           # off until the demand exceeds its average
    assert p_fc[-1] == pytest.approx(92e3)       # then the filtered demand, capped
    assert avg["p_avg_hyb"] > 0.0


# --- metrics ------------------------------------------------------------------------------------------
def test_aheff_and_hydrogen_by_hand():
    assert tm.aheff([0.0, 3600.0], [148.0, 148.0], 74.0) == pytest.approx(148.0 * (1.6 / 625 * 4 + 1))
    assert tm.stack_hydrogen_g([0.0, 1800.0], [200.0, 200.0], 1100) == pytest.approx(
        1100 * 2.016 * 200.0 * 1800.0 / (2 * 96486.7))


def test_degradation_terms_of_table2():
    t = np.arange(0.0, 3601.0)
    # one hour on at 50 % power: natural degradation only, Kp β T
    d = tm.fc_degradation(t, np.full(t.size, 65e3), np.ones(t.size), 130e3)
    assert d.percent == pytest.approx(1.47 * 0.01 * 1.0)
    assert (d.t1_h, d.n1, d.t2_h, d.t3_h) == (0.0, 0, 0.0, 0.0)
    # half an hour idling, half at high power, one stop at the end, one 20 kW/s step
    p = np.where(t < 1800, 3e3, 125e3)
    on = np.where(t < 3600, 1.0, 0.0)
    d = tm.fc_degradation(t, p, on, 130e3)
    assert d.t1_h == pytest.approx(0.5)
    assert d.t3_h == pytest.approx(0.5)
    assert d.n1 == 1
    assert d.t2_h == pytest.approx(1 / 3600)
    expected = 1.47 * (0.00126 * 0.5 + 0.00196 + 0.0000593 / 3600 + 0.00147 * 0.5 + 0.01)
    assert d.percent == pytest.approx(expected)


def test_equivalent_hydrogen_adds_the_storages():
    h = tm.equivalent_hydrogen(c1_g=1000.0, e_fc_out_j=1000.0 * 120e3 * 0.5, e_bat_j=108e6, dsoc_bat=0.1,
                               eta_bat=0.95, e_cap_j=4e6, dsoc_cap=-0.1, eta_cap=0.98, eta_dcdc=0.94)
    assert h.eta_fc == pytest.approx(0.5)
    assert h.c2_bat_g == pytest.approx(108e6 * 0.1 / (0.5 * 0.95 * 0.94) / 120e3)
    assert h.c2_cap_g == pytest.approx(-4e6 * 0.1 / (0.5 * 0.98 * 0.94) / 120e3)
    assert h.total_g == pytest.approx(1000.0 + h.c2_bat_g + h.c2_cap_g)
    assert tm.equivalent_hydrogen(500.0, 3e7, 0.0, 0.0, 1.0).total_g == 500.0


def test_mean_charge_efficiency():
    t = np.array([0.0, 1.0, 2.0])
    i = np.array([-10.0, -10.0, 10.0])
    eta = tm.mean_charge_efficiency(t, np.array([410.0, 410.0, 390.0]), np.array([400.0, 400.0, 400.0]), i)
    assert 0.95 < eta < 1.0
    assert tm.mean_charge_efficiency(t, np.ones(3), np.ones(3), np.ones(3)) == 1.0
