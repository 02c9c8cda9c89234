"""The fuel cell + ultracapacitor form pulling a loaded trailer, and the friction brakes (added rules 4–5)."""
from __future__ import annotations

import numpy as np
import pytest

from models.cycles import DrivingCycle
from models.truck.control import controlled
from models.truck.metrics import metrics_of
from models.truck.plant import GRAVITY, Configuration, TruckSpec, build_plant, cycle_demand
from models.truck.route import Profile, validate_route
from models.truck.strategy import fc_bus_power_max, friction_force, split_three
from models.truck.transport import TractorState, TrailerState, motorway_leg, run_day, run_leg
from emr.quasistatic import quasi_static

FCUC = Configuration(trailer=True, battery=False, ultracap=True)


def rules(p_req, p_fc, usoc, fc_on=1.0, band=0.02, avg=50e3, p_cap_max=120e3, fcuc=1.0):
    # the block without a battery: its limits are zero
    return split_three(p_req, p_fc, usoc, 0.6, fc_on, avg, 0.4, 0.4, 0.8, 0.25, 0.9, 0.4, 0.8, p_cap_max,
                       0.0, 0.0, 92e3, 0.0, band, 6.5e3, 1.0, fcuc)


# --- the rules, without simulation -------------------------------------------------------------------
def test_without_battery_the_fuel_cell_takes_the_battery_part():
    # above the average hybrid demand the rules give the battery 2/5: the fuel cell takes it
    fc, bat, cap, short = rules(140e3, 40e3, 0.7)
    assert bat == 0.0 and short == 0.0
    assert fc == pytest.approx(40e3 + 0.4 * 100e3) and cap == pytest.approx(0.6 * 100e3)
    # below USOC 0.4 the battery would serve all: the fuel cell does, up to its maximum, and the
    # ultracapacitor (its discharge limit zero at the 0.4 floor) none: the rest is reported
    fc, bat, cap, short = rules(140e3, 40e3, 0.39)
    assert fc == 92e3 and cap == 0.0 and short == pytest.approx(48e3)
    # braking above USOC 0.8: the fuel cell goes down to its floor, the ultracapacitor takes the rest
    fc, bat, cap, short = rules(-30e3, 40e3, 0.85)
    assert fc == pytest.approx(6.5e3) and cap == pytest.approx(-36.5e3) and short == 0.0
    # without the addition fcuc_rule: the battery's part spills to the ultracapacitor, down to USOCmin
    fc, bat, cap, short = rules(140e3, 40e3, 0.39, band=0.0, fcuc=0.0)
    assert fc == 40e3 and cap == pytest.approx(100e3)


def test_friction_force_takes_what_the_storages_cannot():
    # 90 kW absorbable at the bus, 0.9 planned, η = 0.92, at 20 m/s: 4402 N regenerative
    f_regen = 0.9 * 90e3 / (0.92 * 20.0)
    assert friction_force(-10e3, 20.0, 90e3, 0.92, 0.9, 1.0, 1.5e5) == pytest.approx(-10e3 + f_regen)
    assert friction_force(-3e3, 20.0, 90e3, 0.92, 0.9, 1.0, 1.5e5) == 0.0       # all regenerated
    assert friction_force(5e3, 20.0, 0.0, 0.92, 0.9, 1.0, 1.5e5) == 0.0          # traction: no brake
    assert friction_force(-1e6, 20.0, 0.0, 0.92, 0.9, 1.0, 1.5e5) == -1.5e5      # the brakes' largest force


def test_the_brakes_are_on_the_plant_only_with_the_addition_friction_brakes():
    for cfg in (Configuration(), Configuration(ultracap=False), FCUC, Configuration(trailer=False, battery=False)):
        kept, paper = build_plant(cfg, TruckSpec()), build_plant(cfg, TruckSpec(strategy="paper"))
        assert set(build_plant(cfg, TruckSpec(friction_brakes=False)).elements) == set(paper.elements)
        assert {"fb", "brakes"} <= set(kept.elements)
        assert set(kept.elements) - set(paper.elements) == {"fb", "brakes"}
        assert kept.problems() == []


# --- the fuel cell + ultracapacitor form on a motorway piece ------------------------------------------
def _road(spec, m):
    return m * GRAVITY * spec.rolling, 0.5 * spec.air_density * spec.drag * spec.frontal_area


def steady_speed(p_bus, spec, m):
    """Speed at which the road load takes ``p_bus`` through the drive: η P = (m g C_r + k v²) v."""
    f_roll, k = _road(spec, m)
    lo, hi = 0.0, 60.0
    for _ in range(80):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if (f_roll + k * mid * mid) * mid < spec.drive_efficiency * p_bus else (lo, mid)
    return lo


@pytest.fixture(scope="module")
def motorway_fcuc():
    # 4 km at 80 km/h from standstill to standstill: 245 s, the stack alone cannot hold 80 km/h;
    # the loops dynamic at the fine step, so that holding the bus means something
    prof = motorway_leg(4.0, Profile(kind="motorway", speed_kmh=80.0))
    tractor = TractorState("T", 10.0, 0.7, TrailerState("O-1", False, None))
    res, cfg, spec, _ = run_leg(prof, tractor, TruckSpec(), coarse=False)
    return prof, res, cfg, spec


@pytest.mark.slow
def test_the_fuel_cell_ultracapacitor_form_holds_its_bus_with_a_loaded_trailer(motorway_fcuc):
    prof, res, cfg, spec = motorway_fcuc
    assert res["chassis.v"].size and res.t[-1] == pytest.approx(prof.time_s[-1], abs=0.01)
    u = res["C_bus.u"]
    assert 400.0 < np.min(u) and np.max(u) < 415.0
    usoc = res["uc.usoc"]
    # Table 7's window, and the 0.4 floor of rule 4 (within the envelope's last quarter band)
    assert 0.25 <= np.min(usoc) and np.max(usoc) <= 0.9
    assert np.min(usoc) >= 0.4
    m = metrics_of(res, cfg, spec)
    assert m["energy_balance_max_rel_error"] < 1e-3
    # the sources gave what the governor planned: (almost) nothing taken beyond the limits
    assert m["e_short_pos_kj"] < 5.0 and m["e_short_neg_kj"] < 5.0


@pytest.mark.slow
def test_the_truck_falls_behind_as_the_stacks_power_allows(motorway_fcuc):
    prof, res, cfg, spec = motorway_fcuc
    m_total = spec.gross_mass
    p_fc = fc_bus_power_max(spec)
    v_hi, v_lo = steady_speed(p_fc, spec, m_total), steady_speed(spec.governor_margin * p_fc, spec, m_total)
    assert 3.6 * v_hi == pytest.approx(66.8, abs=0.1)
    # at the end of the cruise (the profile at 80 km/h), the truck at the speed the stack holds
    t_cruise_end = prof.time_s[np.nonzero(prof.speed_kmh > 79.9)[0][-1]]
    v_end = float(np.interp(t_cruise_end, res.t, res["chassis.v"]))
    assert v_lo - 0.1 < v_end < v_hi + 0.05
    mm = metrics_of(res, cfg, spec)
    x = mm["distance_behind_m"]
    # lower bound: behind by the profile's excess over the stack's steady speed; upper bound: the
    # governor's kinematics on the stack alone (no ultracapacitor) at its planning margin
    t = np.arange(0.0, prof.time_s[-1], 0.1)
    vp = np.interp(t, prof.time_s, prof.speed_ms)
    x_lo = float(np.sum(np.maximum(vp - v_hi, 0.0)) * 0.1)
    f_roll, k = _road(spec, m_total)
    v, x_hi = 0.0, 0.0
    for i in range(t.size - 1):
        a = (spec.drive_efficiency * spec.governor_margin * p_fc / max(v, 1.0) - f_roll * np.tanh(v / 0.01)
             - k * v * v) / m_total
        v = min(vp[i + 1], max(v + a * 0.1, 0.0))
        x_hi += (vp[i + 1] - v) * 0.1
    assert x_lo > 400.0
    assert x_lo < x < x_hi + 20.0
    assert mm["time_limited_s"] > 100.0 and mm["time_behind_s"] > 20.0


@pytest.mark.slow
def test_a_leg_with_an_ordinary_trailer_is_covered():
    route = validate_route({
        "name": "ordinary trailer",
        "tractor": {"tank_kg": 10.0, "h2_kg": 5.0, "reserve_kg": 0.5, "usoc": 0.7},
        "nodes": [{"name": "A", "hydrogen": True, "trailers": [{"id": "O-1", "battery": False}]}, {"name": "B"}],
        "legs": [{"from": "A", "to": "B", "distance_km": 3.0, "profile": {"kind": "motorway", "speed_kmh": 80.0}}],
    }, "test")
    day = run_day(route)  # the coarse mode: the current and bus loops static, Euler at 50 ms
    assert day.uncovered == []
    (leg,) = day.legs
    assert leg.valid and leg.configuration == "FC+UC" and leg.bsoc is None
    # the coarse mode's audit is first order in its step (docs/long_horizons.md); its static
    # bus passed on what the sources gave
    assert leg.energy_balance_max_rel_error < 5e-3
    assert leg.bus_balance < 1e-3
    assert leg.bus_voltage_range_v == (408.0, 408.0)
    # behind its profile when the profile's time ran out, and still driven to its node
    assert leg.distance_behind_m > 100.0 and leg.time_behind_s > 0.0 and leg.top_ups >= 1
    assert leg.driven_km == pytest.approx(3.0, abs=1e-3)
    # the hydrogen drawn from the tank is the stack's
    assert day.tractors[0].h2_kg == pytest.approx(5.0 - leg.h2_g / 1e3)


# --- braking beyond what the storages can take ---------------------------------------------------------
def _braking_run(cfg, spec):
    # cruise at 60 km/h for 10 s, brake to standstill at 1 m/s²
    prof = DrivingCycle("brake", np.array([0.0, 10.0, 26.67, 40.0]), np.array([60.0, 60.0, 0.0, 0.0]))
    t, p = cycle_demand(prof, spec, None if cfg.trailer else 0.0)
    g, inputs = controlled(cfg, spec, prof, t=t, p_req=p)
    sim = quasi_static(g).compile(dt=2.5e-3, method="euler")
    v0 = 60.0 / 3.6
    res = sim.run(40.0, inputs, log_dt=0.1, initial={"chassis.v": v0, "ems.v_gov": v0, "ems.v_last": v0})
    return res, metrics_of(res, cfg, spec)


@pytest.mark.slow
def test_braking_beyond_the_battery_goes_to_the_friction_brakes():
    spec = TruckSpec(initial_bsoc=0.799)
    cfg = Configuration(ultracap=False)
    res, m = _braking_run(cfg, spec)
    assert np.max(res["bat.soc"]) <= spec.bsoc_max
    assert m["energy_balance_max_rel_error"] < 1e-3
    assert m["e_short_neg_kj"] < 1.0
    # the kinetic energy of 18 t at 60 km/h is 2.5 MJ: most of it is beyond the battery's envelope
    ke = 0.5 * spec.gross_mass * (60.0 / 3.6) ** 2
    e_fb = m["e_friction_kj"] * 1e3
    assert 0.4 * ke < e_fb < ke
    # the brakes' loss in the audit is the strategy's own integral of its force reference
    assert res.final("ems.e_friction") == pytest.approx(e_fb, rel=0.02)
    # what the drives regenerated went into the battery, within its charge limit
    assert np.min(res["bat.i"]) > -spec.bat_c_ch * 74.0 * 1.05


@pytest.mark.slow
def test_braking_with_both_storages_full_keeps_their_limits():
    spec = TruckSpec(initial_bsoc=0.799, initial_usoc=0.895)
    res, m = _braking_run(Configuration(), spec)
    assert np.max(res["bat.soc"]) <= spec.bsoc_max
    assert np.max(res["uc.usoc"]) <= spec.usoc_max
    assert m["e_friction_kj"] > 500.0
    # the ultracapacitor discharges while cruising and recharges while braking: its net energy
    # is small against the flows, so each element's balance is held against the kinetic energy
    ke = 0.5 * spec.gross_mass * (60.0 / 3.6) ** 2
    assert max(abs(row.error) for row in res.energy_audit()) < 1e-3 * ke
    assert 400.0 < m["bus_voltage_range_v"][0] and m["bus_voltage_range_v"][1] < 415.0
