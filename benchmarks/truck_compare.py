"""Like for like: both trucks over one C-WTVC under each strategy mode, per-km figures.

Usage: python benchmarks/truck_compare.py [--cycle FILE] [--out DIR] [--workers N] [--t-end S]

Runs the three-source truck and its two-source counterpart (Table 1's stack, Euler 0.5 ms)
under the paper's rules alone (``strategy=paper``), the default mode (every addition) and the
default without the governor (`models.truck.study.COMPARE_MODES`), prints per run the
distance the cycle asks and the distance driven, the deficit, hydrogen (eq. 17) in g and
g/km, Aheff (eq. 18) in Ah and Ah/km, degradation (eq. 19), the lowest BSOC and the energy
taken beyond the limits, beside the paper's figures over the same distance
(`models.truck.study.compare_table`); writes ``compare.json`` into ``--out`` and ends with
one JSON line (wall time).  The C-WTVC table is read from ``../shared/cycles/c_wtvc.csv``
beside the repository unless ``--cycle`` is given; it is not distributed with the project.
"""
from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

from models.cycles import load_cycle_csv
from models.truck.study import compare_table, run_modes

DEFAULT_CYCLE = Path(__file__).resolve().parents[1].parent / "shared" / "cycles" / "c_wtvc.csv"
_FIELDS = ("mode", "cycle_distance_km", "distance_km", "distance_deficit_m", "hydrogen_g", "h2_g_per_km",
           "battery_aheff_ah", "aheff_ah_per_km", "fc_degradation_pct", "bsoc_range", "e_short_pos_kj",
           "e_short_neg_kj", "time_limited_s", "energy_balance_max_rel_error")


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--cycle", default=str(DEFAULT_CYCLE), help="cycle CSV (C-WTVC by default)")
    ap.add_argument("--out", default="results/truck_compare", help="directory for compare.json")
    ap.add_argument("--workers", type=int, default=2, help="runs at once (thread pool)")
    ap.add_argument("--t-end", type=float, default=None, help="stop after this many seconds")
    args = ap.parse_args(argv)
    if not Path(args.cycle).is_file():
        print(f"cycle file not found: {args.cycle} (give --cycle FILE)", file=sys.stderr)
        return 2
    cycle = load_cycle_csv(args.cycle)
    t0 = time.perf_counter()
    runs = run_modes(cycle, t_end=args.t_end, workers=args.workers)
    wall = time.perf_counter() - t0
    print(compare_table(runs))
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    data = {label: {run.name: {k: run.metrics.get(k) for k in _FIELDS} for run in pair}
            for label, pair in runs.items()}
    (out / "compare.json").write_text(json.dumps(data, indent=2))
    print(f"wrote {out}/compare.json")
    print(json.dumps({"runs": 2 * len(runs), "wall_s": round(wall, 1), "cycle": cycle.name}))
    return 0


if __name__ == "__main__":
    sys.exit(main())
