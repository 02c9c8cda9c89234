"""Benchmark: the FCHEV of the paper on every standard driving cycle, one table.

Each cycle of the library (`models.cycles.STANDARD_CYCLES`, ``emr cycles``) is run by the
closed loop of `models.fchev` -- the paper's plant, its SMC speed controller and its
strategy -- at the paper's step (Euler, ``dt = 1e-4 s``), as ``emr reproduce fchev
--cycle NAME`` runs it.  Printed per cycle: hydrogen per 100 km, the SOC swing (max - min)
of battery and supercapacitor, the speed RMS error, the tracking margin (the smallest
distance to the WLTP tolerance band, ±2 km/h, ±1 s: negative once the car left it), the
time spent outside the band, and the final SOCs.  The wall time of the loop is the last
column.

Usage::

    python benchmarks/cycles.py [--cycles udds,us06,...] [--controller smc|pid] [--t-end S] [--json]

``--t-end`` cuts every cycle (a short window, for a quick look); the whole cycles take
about 40 million steps altogether.  The last line printed is one JSON list, one object
per cycle.
"""
from __future__ import annotations

import argparse
import json
import time
import warnings

from models.cycles import STANDARD_CYCLES, standard
from models.fchev.study import STEPS, run_study
from models.study_io import format_table


def run_cycle(name: str, controller: str = "smc", t_end: float | None = None) -> dict:
    """The figures of one closed-loop run over the standard cycle ``name``."""
    cycle = standard(name)
    if t_end is not None:
        cycle = cycle.truncated(t_end)
    t0 = time.perf_counter()
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        _, summary, _ = run_study(cycle, steps=STEPS, controllers=(controller,))
    run = summary["controllers"][controller]
    km = cycle.distance_km
    return {"cycle": name, "title": cycle.name, "duration_s": cycle.duration, "distance_km": round(km, 3),
            "h2_g_per_100km": run["hydrogen_g"] / km * 100.0,
            "soc_swing_battery": run["soc"]["battery"][1] - run["soc"]["battery"][0],
            "soc_swing_sc": run["soc"]["supercapacitor"][1] - run["soc"]["supercapacitor"][0],
            "soc_final_battery": run["soc_final"]["battery"], "soc_final_sc": run["soc_final"]["supercapacitor"],
            "speed_rmse_kmh": run["speed_rmse_kmh"], "speed_max_error_kmh": run["speed_max_error_kmh"],
            "tracking_margin_kmh": run["tracking_margin_kmh"], "tracking_lost": run["tracking_lost"],
            "tracking_lost_at_s": run["tracking_lost_at_s"], "time_outside_s": run["time_outside_tolerance_s"],
            "run_stopped": run.get("run_stopped"), "steps": run["steps"], "wall_s": run["wall_s"],
            "total_s": time.perf_counter() - t0, "warnings": [str(w.message) for w in caught]}


def table(rows: list[dict]) -> str:
    """The per-cycle table, as printed (and copied into docs/cycles.md)."""
    cells = [("cycle", "km", "H2 [g/100 km]", "battery swing", "SC swing", "speed RMS [km/h]",
              "margin [km/h]", "outside [s]", "SOC end bat/SC", "loop [s]")]
    for r in rows:
        cells.append((r["cycle"], f"{r['distance_km']:.2f}", f"{r['h2_g_per_100km']:.1f}",
                      f"{r['soc_swing_battery']:.4f}", f"{r['soc_swing_sc']:.3f}", f"{r['speed_rmse_kmh']:.3f}",
                      f"{r['tracking_margin_kmh']:+.2f}", f"{r['time_outside_s']:.1f}",
                      f"{r['soc_final_battery']:.3f}/{r['soc_final_sc']:.3f}", f"{r['wall_s']:.1f}"))
    return format_table(cells, align="lrrrrrrrrr")


def main(argv=None) -> list[dict]:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--cycles", default=",".join(STANDARD_CYCLES), help="comma-separated names (all by default)")
    ap.add_argument("--controller", default="smc", choices=("smc", "pid"))
    ap.add_argument("--t-end", type=float, default=None, help="cut every cycle at this time [s]")
    args = ap.parse_args(argv)
    rows = []
    for name in [c.strip() for c in args.cycles.split(",") if c.strip()]:
        rows.append(run_cycle(name, args.controller, args.t_end))
        r = rows[-1]
        lost = (f"left the band at {r['tracking_lost_at_s']:.1f} s" if r["tracking_lost"] else "tracked")
        print(f"{name}: {r['steps']} steps, loop {r['wall_s']:.1f} s, {lost}", flush=True)
    print()
    print(f"FCHEV ({args.controller}, {STEPS.method}, dt = {STEPS.dt:g} s) on the standard cycles"
          + (f", cut at {args.t_end:g} s" if args.t_end else ""))
    print(table(rows))
    for r in rows:
        if r["tracking_lost"] or r["run_stopped"]:
            print(f"{r['cycle']}: cannot follow the cycle: {r['time_outside_s']:.1f} s outside the band, first at "
                  f"{r['tracking_lost_at_s']:.1f} s, largest error {r['speed_max_error_kmh']:.2f} km/h"
                  + (f"; run stopped: {r['run_stopped']}" if r["run_stopped"] else ""))
    print(json.dumps(rows, default=float))
    return rows


if __name__ == "__main__":
    main()
