"""The fuel-cell articulated truck over the whole C-WTVC: both vehicles, metrics, timing.

Runs the three-source truck and its two-source counterpart in closed loop (derived
inversion-based control, rule-based strategy) over the 1800 s of C-WTVC, prints the
paper's comparison (`models.truck.study.table`), the wall and compile times, and checks
the claims that follow from the physics:

* similar equivalent hydrogen for both vehicles;
* lower battery effective Ah throughput with the ultracapacitor;
* every element's energy balance closes.

Usage::

    python benchmarks/truck_cwtvc.py [--cycle FILE] [--dt S] [--out DIR]

The C-WTVC table is read from ``../shared/cycles/c_wtvc.csv`` beside the repository unless
``--cycle`` is given; it is not distributed with the project.  The last line printed is one
JSON object: per vehicle the steps, loop, compile and total times and the hydrogen, and
whether the checks passed.
"""
from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

from models.cycles import CycleError, cycle_from
from models.study_io import steps_from_args
from models.truck.plant import Configuration
from models.truck.study import STEPS, run_vehicle, table, write_outputs

DEFAULT_CYCLE = Path(__file__).resolve().parents[1].parent / "shared" / "cycles" / "c_wtvc.csv"


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--cycle", default=str(DEFAULT_CYCLE), help="cycle CSV (C-WTVC by default) or a standard cycle's name")
    ap.add_argument("--dt", type=float, default=STEPS.dt, help="fixed step [s]")
    ap.add_argument("--out", default="results/truck", help="directory for plots and summary.json")
    args = ap.parse_args(argv)
    try:
        cycle = cycle_from(args.cycle)
    except CycleError as exc:
        print(f"{exc} (give --cycle FILE or NAME)", file=sys.stderr)
        return 2
    steps = steps_from_args(args, STEPS)
    runs, figures = [], {}
    for name, cfg in (("three_source", Configuration()), ("two_source", Configuration(ultracap=False))):
        t0 = time.perf_counter()
        run = run_vehicle(cycle, cfg, steps=steps, name=name)
        info = run.result.info
        total = time.perf_counter() - t0
        print(f"{name}: {info['steps']} steps of {steps.dt} s, loop {info['wall_s']:.1f} s, "
              f"compile {info['compile_s']:.1f} s, total {total:.1f} s")
        figures[name] = {"steps": int(info["steps"]), "wall_s": float(info["wall_s"]),
                         "compile_s": float(info["compile_s"]), "total_s": total,
                         "hydrogen_g": float(run.metrics["hydrogen_g"])}
        runs.append(run)
    s = write_outputs(*runs, args.out)
    print(table(s))
    three, two = (r.metrics for r in runs)
    checks = {
        "similar equivalent hydrogen (within 10 %)": abs(three["hydrogen_g"] / two["hydrogen_g"] - 1) < 0.10,
        "lower battery Aheff with the ultracapacitor": three["battery_aheff_ah"] < two["battery_aheff_ah"],
        "energy balance closes (< 1e-3)": max(three["energy_balance_max_rel_error"],
                                              two["energy_balance_max_rel_error"]) < 1e-3,
    }
    for what, ok in checks.items():
        print(f"{'ok  ' if ok else 'FAIL'} {what}")
    print(json.dumps({"model": "truck", "cycle": cycle.name, "dt": steps.dt, "method": steps.method, **figures,
                      "checks_passed": all(checks.values())}))
    return 0 if all(checks.values()) else 1


if __name__ == "__main__":
    sys.exit(main())
