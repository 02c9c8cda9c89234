"""First systems a newcomer builds (issue 19): derived with their tuning inputs' limits only.

Each system is built as the README shows, its control derived with nothing but the
limits of its tuning inputs, and asserted to track its reference and to close its
energy audit.  No number here is tuned for the control.
"""
from __future__ import annotations

import warnings

import numpy as np
import pytest

import emr
from inversion import InitialStateWarning, InversionError, derive_control

from . import EXAMPLES  # noqa: F401 - puts examples/ on the import path (newcomers.py)
from newcomers import (U_BUS, V_BIKE, LowPassSplit, bike_reference, bus_cycle, city_bus, ebike,  # noqa: E402
                           fan_drive, supercap_charger, thermal_battery)

DT = 1e-4


def _run(control, t_end):
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        res = control.graph.compile(dt=DT, method="euler").run(t_end, inputs=control.inputs)
    return res, [w for w in caught if issubclass(w.category, emr.SaturationWarning)]


def _audit_closes(res, tol=1e-4):
    assert res.energy_audit().max_relative_error < tol


def _at(res, name, t):
    return float(np.interp(t, res.t, res[name]))


@pytest.fixture(scope="module")
def bike():
    control = derive_control(ebike(), objectives={"chassis.v": bike_reference()}, tuning=["chop.m"],
                             limits={"chop.m": (0.0, 1.0)})
    return control, *_run(control, 25.0)


def test_ebike_reaches_25_kmh_with_its_ratio_limited_only(bike):
    control, res, _ = bike
    # the rider pushes from t = 0: the speed loop holds its force at what the chain reaches, no windup
    assert abs(_at(res, "chassis.v", 20.0) - V_BIKE) * 3.6 < 0.1
    assert np.abs(res["arm.i"]).max() < 100.0
    _audit_closes(res)


def test_ebike_says_when_it_cannot_follow(bike):
    control, res, sat = bike
    # while the reference holds 0, the rider's 8 N·m moves the bike and the motor cannot brake at rest
    assert any("ctl_chassis" in str(w.message) and "held at its limit" in str(w.message) for w in sat)
    s = next(s for s in res.saturations if s["block"] == "ctl_chassis")
    assert s["start_s"] == 0.0 and 5.0 < s["end_s"] < 12.0
    # the speed loop's output is limited by the range carried up from chop.m ∈ [0, 1]
    blk = control.block("ctl_chassis")
    assert "chain below" in blk.limits["wheel.F"] and blk.anti_windup.startswith("back-calculation")
    assert "anti-windup" in control.describe() and "limited to" in control.describe()


def test_ebike_with_a_thermal_battery_drives_the_motor_not_the_heat():
    control = derive_control(ebike(thermal_battery()), objectives={"chassis.v": bike_reference()},
                             tuning=["chop.m"], limits={"chop.m": (0.0, 1.0)})
    path = control.paths[0]
    assert path[:3] == ["chop.m", "chop.u_h", "arm.i"] and "bat.T" not in path
    assert "refused: 2 path(s) through a variable of source 'bat'" in control.tuning_paths[0].why
    res, _ = _run(control, 25.0)
    assert abs(_at(res, "chassis.v", 20.0) - V_BIKE) * 3.6 < 0.1
    assert 25.0 < res["bat.T"][-1] < 30.0
    _audit_closes(res)


def test_avoid_keeps_a_variable_off_every_path():
    # without chop.u_h no path reaches the speed (the detour through the battery needs it too)
    with pytest.raises(InversionError, match=r"acts on no objective \(chassis.v\) .* or through chop.u_h \(avoid=\)"):
        derive_control(ebike(thermal_battery()), objectives={"chassis.v": 5.0}, tuning=["chop.m"],
                       limits={"chop.m": (0.0, 1.0)}, avoid=["chop.u_h"])


@pytest.fixture(scope="module")
def bus():
    control = derive_control(city_bus(), objectives={"chassis.v": bus_cycle(), "c_bus.u": U_BUS},
                             tuning=["chop_bat.m", "chop_sc.m", "chop_trac.m"], strategy=LowPassSplit("ems"),
                             limits={"chop_bat.m": (0.0, 1.0), "chop_sc.m": (0.0, 1.0), "chop_trac.m": (0.0, 1.0)})
    return control, *_run(control, 120.0)


def test_city_bus_holds_its_bus_within_5_percent(bus):
    control, res, _ = bus
    u = res["c_bus.u"]
    assert 0.95 * U_BUS < u.min() and u.max() < 1.05 * U_BUS
    v_ref = np.interp(res.t, *bus_cycle())
    assert np.abs(res["chassis.v"] - v_ref).max() < 0.5
    _audit_closes(res)


def test_city_bus_battery_current_is_smoother_than_the_supercapacitor_s(bus):
    _, res, _ = bus
    dt = np.diff(res.t)
    rate_bat = np.abs(np.diff(res["L_bat.i"]) / dt).mean()
    rate_sc = np.abs(np.diff(res["L_sc.i"]) / dt).mean()
    assert rate_bat < 0.5 * rate_sc


def test_city_bus_loop_settles_faster_than_the_traction_loop_that_loads_it(bus):
    control, _, _ = bus
    bus_loop, speed_loop = control.block("ctl_c_bus"), control.block("ctl_chassis")
    assert bus_loop.target_time == pytest.approx(speed_loop.target_time / 10.0)
    assert "loaded by the loop of 'chassis.v'" in bus_loop.tuning_note


def test_city_bus_with_its_bus_at_0_V_starts_consistent_and_says_so():
    with pytest.warns(InitialStateWarning, match="consistent state"):
        control = derive_control(city_bus(initial_bus_voltage=0.0),
                                 objectives={"chassis.v": bus_cycle(), "c_bus.u": U_BUS},
                                 tuning=["chop_bat.m", "chop_sc.m", "chop_trac.m"], strategy=LowPassSplit("ems"),
                                 limits={"chop_bat.m": (0.0, 1.0), "chop_sc.m": (0.0, 1.0),
                                         "chop_trac.m": (0.0, 1.0)})
    assert control.graph.elements["c_bus"].initial_state()["u"] == U_BUS
    assert control.plant.elements["c_bus"].initial_state()["u"] == 0.0


def test_fan_drive_follows_its_speed_ramp():
    control = derive_control(fan_drive(), objectives={"rotor.omega": ([0, 1, 4, 100], [0, 0, 300, 300])},
                             tuning=["chop.m"], limits={"chop.m": (0.0, 1.0)})
    res, _ = _run(control, 8.0)
    late = res.t > 6.0
    assert np.abs(res["rotor.omega"][late] - 300.0).max() < 3.0
    _audit_closes(res)


def test_supercapacitor_charger_follows_its_voltage_ramp():
    control = derive_control(supercap_charger(), objectives={"sc.u_C": ([0, 1, 40, 1000], [20, 20, 40, 40])},
                             tuning=["chop.m"], limits={"chop.m": (0.0, 1.0)})
    res, _ = _run(control, 50.0)
    ref = np.interp(res.t, [0, 1, 40, 1000], [20, 20, 40, 40])
    assert np.abs(res["sc.u_C"] - ref).max() < 0.1
    # 0.5 C (40² - 20²) stored
    assert res["sc.u_C"][-1] == pytest.approx(40.0, abs=0.01)
    _audit_closes(res)


def test_an_outer_loop_is_not_asked_faster_than_the_limited_chain_below_follows():
    # a 0.5 H armature on 24 V: the speed step asks the most current the chain reaches, 80 A, which
    # takes 80 / 48 = 1.67 s at the 48 A/s the chopper gives
    with pytest.warns(InitialStateWarning):
        control = derive_control(fan_drive(inductance=0.5), objectives={"rotor.omega": 300.0}, tuning=["chop.m"],
                                 limits={"chop.m": (0.0, 1.0)})
    speed, current = control.block("ctl_rotor"), control.block("ctl_arm")
    assert speed.target_time == pytest.approx(10.0 * 80.0 / 48.0, rel=1e-3)
    assert current.target_time == pytest.approx(speed.target_time / 10.0)
    assert speed.tuning_note.startswith("lengthened from 1 s: the limited chain below ('ctl_arm') needs 1.67 s "
                                        "to bring 'arm.i' the 80 A")
    assert "lengthened from 1 s" in control.describe()
