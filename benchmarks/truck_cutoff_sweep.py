"""Filter cut-off sweep of the truck's strategy (0.002–0.2 Hz), both trucks over one C-WTVC.

Usage: python benchmarks/truck_cutoff_sweep.py [--cycle FILE] [--out DIR] [--workers N]

Prints one line per run (hydrogen, stack hydrogen, battery Aheff, final BSOC, Table 2's
t2, time held back), writes ``cutoff_sweep.png`` (hydrogen against Aheff) and
``cutoff_sweep.json`` into ``--out`` and ends with one JSON line.  The runs of one truck
share its compiled loop (the compile cache) and run on a thread pool.
"""
from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

from models.cycles import cycle_from
from models.truck.sweep import CUTOFFS, cutoff_sweep, plot_sweep, table

HERE = Path(__file__).resolve().parent


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--cycle", default=str(HERE.parents[1] / "shared" / "cycles" / "c_wtvc.csv"))
    ap.add_argument("--out", default="results/truck_sweep")
    ap.add_argument("--workers", type=int, default=2)
    args = ap.parse_args()
    cycle = cycle_from(args.cycle)
    t0 = time.perf_counter()
    rows = cutoff_sweep(cycle, CUTOFFS, workers=args.workers)
    wall = time.perf_counter() - t0
    print(table(rows))
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    plot_sweep(rows, out / "cutoff_sweep.png")
    (out / "cutoff_sweep.json").write_text(json.dumps(rows, indent=2))
    print(f"wrote {out}/cutoff_sweep.png, {out}/cutoff_sweep.json")
    two = {r["cutoff_hz"]: r["battery_aheff_ah"] for r in rows if r["vehicle"] == "two_source"}
    three = {r["cutoff_hz"]: r["battery_aheff_ah"] for r in rows if r["vehicle"] == "three_source"}
    print(json.dumps({"runs": len(rows), "wall_s": round(wall, 1), "engine": "thread pool, compile cache",
                      "aheff_two_source": two, "aheff_three_source": three}))


if __name__ == "__main__":
    main()
