"""Figures of the first systems a newcomer builds, with the control derived from their ratios' limits only.

For the e-bike of ``examples/newcomers.py`` (the rider pushing from t = 0, then a ramp to
25 km/h): the speed error after 20 s, the peak armature current and the armature's
losses; for the city bus: the range of the bus voltage against 700 V ± 5 %, the peak
motor current and the RMS currents of the battery and the supercapacitor.  Each is
compared, in the same process, with the same derivation without the limits carried up
the chain (``inversion.derive.carried_set`` emptied: every block limited only by what
was given, as before issue 19), the reference the figures improve on.

The last line printed is one JSON object.

Usage::

    python benchmarks/first_systems.py [--t-end-bike 25] [--t-end-bus 120]
"""
from __future__ import annotations

import argparse
import json
import sys
import warnings
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "examples"))

import inversion.derive as derive  # noqa: E402
from inversion import derive_control  # noqa: E402
from newcomers import U_BUS, V_BIKE, LowPassSplit, bike_reference, bus_cycle, city_bus, ebike  # noqa: E402

DT = 1e-4


def run(control, t_end):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return control.graph.compile(dt=DT, method="euler").run(t_end, inputs=control.inputs)


def bike(t_end):
    control = derive_control(ebike(), objectives={"chassis.v": bike_reference()}, tuning=["chop.m"],
                             limits={"chop.m": (0.0, 1.0)})
    res = run(control, t_end)
    audit = res.energy_audit().row("arm")
    return {"speed_kmh_at_20s": float(np.interp(20.0, res.t, res["chassis.v"]) * 3.6),
            "error_kmh_at_20s": float(abs(np.interp(20.0, res.t, res["chassis.v"]) - V_BIKE) * 3.6),
            "peak_current_a": float(np.abs(res["arm.i"]).max()), "armature_loss_kj": audit.lost / 1e3,
            "rider_kj": res.energy_audit().row("rider").supplied / 1e3}


def bus(t_end):
    control = derive_control(city_bus(), objectives={"chassis.v": bus_cycle(), "c_bus.u": U_BUS},
                             tuning=["chop_bat.m", "chop_sc.m", "chop_trac.m"], strategy=LowPassSplit("ems"),
                             limits={"chop_bat.m": (0.0, 1.0), "chop_sc.m": (0.0, 1.0), "chop_trac.m": (0.0, 1.0)})
    res = run(control, t_end)
    u = res["c_bus.u"]
    return {"bus_min_v": float(u.min()), "bus_max_v": float(u.max()),
            "speed_error_max_ms": float(np.abs(res["chassis.v"] - np.interp(res.t, *bus_cycle())).max()),
            "peak_motor_current_a": float(np.abs(res["arm.i"]).max()),
            "rms_battery_a": float(np.sqrt(np.mean(res["L_bat.i"] ** 2))),
            "rms_supercapacitor_a": float(np.sqrt(np.mean(res["L_sc.i"] ** 2)))}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--t-end-bike", type=float, default=25.0)
    ap.add_argument("--t-end-bus", type=float, default=120.0)
    args = ap.parse_args(argv)
    out = {"ebike": bike(args.t_end_bike), "city_bus": bus(args.t_end_bus)}
    carried = derive.carried_set
    derive.carried_set = lambda d, rules: frozenset()
    try:
        out["ebike_without_carried_limits"] = bike(args.t_end_bike)
        try:
            out["city_bus_without_carried_limits"] = bus(args.t_end_bus)
        except Exception as exc:  # noqa: BLE001 - the reference may not survive the cycle: say how it ended
            out["city_bus_without_carried_limits"] = {"error": f"{type(exc).__name__}: {str(exc)[:200]}"}
    finally:
        derive.carried_set = carried
    b, r = out["ebike"], out["ebike_without_carried_limits"]
    print(f"e-bike: {b['speed_kmh_at_20s']:.2f} km/h at 20 s (error {b['error_kmh_at_20s']:.3f} km/h), peak "
          f"{b['peak_current_a']:.1f} A, armature loss {b['armature_loss_kj']:.1f} kJ of the rider's "
          f"{b['rider_kj']:.1f} kJ; without the carried limits {r['speed_kmh_at_20s']:.2f} km/h, "
          f"peak {r['peak_current_a']:.1f} A")
    c = out["city_bus"]
    print(f"city bus: bus {c['bus_min_v']:.1f}–{c['bus_max_v']:.1f} V (700 V ± 5 %: 665–735 V), speed error "
          f"≤ {c['speed_error_max_ms']:.3f} m/s, peak motor current {c['peak_motor_current_a']:.0f} A, RMS battery "
          f"{c['rms_battery_a']:.1f} A vs supercapacitor {c['rms_supercapacitor_a']:.1f} A")
    ref = out["city_bus_without_carried_limits"]
    if "error" in ref:
        print(f"city bus without the carried limits: {ref['error']}")
    else:
        print(f"city bus without the carried limits: bus {ref['bus_min_v']:.1f}–{ref['bus_max_v']:.1f} V, peak motor "
              f"current {ref['peak_motor_current_a']:.0f} A")
    print(json.dumps(out))
    return 0


if __name__ == "__main__":
    sys.exit(main())
