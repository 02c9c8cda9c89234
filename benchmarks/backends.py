"""Benchmark: the numba and the C backends on the closed FCHEV loop, in one process.

The closed loop (plant, derived speed and DC-link chains, strategy; `models.fchev.control`)
is compiled by each backend with empty caches (a fresh compile-cache folder, the
in-memory caches cleared), then run over the first ``--t-end`` seconds of WLTC class 3b
at the paper's step, the two backends alternated ``--repeat`` times (best run kept).
The compile times are wall times of ``Graph.compile`` (generation included; the C
compiler is a child process).  The deviation is the largest over every logged column of
``|c - numba| / max(|numba|, 1)``.

Usage::

    python benchmarks/backends.py [--t-end 100] [--method euler|rk4] [--repeat 3]

The last line printed is one JSON object: ``numba_compile_s``, ``c_compile_s``,
``compile_ratio`` (numba / C), ``numba_ns_per_step``, ``c_ns_per_step``, ``step_ratio``
(C / numba), ``max_rel_dev``, with the steps and the method.
"""
from __future__ import annotations

import argparse
import json
import os
import tempfile
import time

import numpy as np


def main(argv=None) -> dict:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--t-end", type=float, default=100.0)
    ap.add_argument("--method", default="euler", choices=("euler", "rk4"))
    ap.add_argument("--repeat", type=int, default=3)
    args = ap.parse_args(argv)

    with tempfile.TemporaryDirectory(prefix="emr_bench_backends_") as folder:
        # empty caches: a compile-cache folder of its own, nothing in memory
        os.environ["EMR_CACHE_DIR"] = folder
        import emr
        from models.cycles import wltc_class3b
        from models.fchev.control import closed_loop
        from models.fchev.study import STEPS

        emr.clear_caches()
        cycle = wltc_class3b().truncated(args.t_end)
        t_end = float(cycle.time_s[-1])
        control, _ = closed_loop("smc", cycle)
        sims, compile_s = {}, {}
        for backend in ("c", "numba"):
            t0 = time.perf_counter()
            sims[backend] = control.graph.compile(dt=STEPS.dt, method=args.method, backend=backend)
            compile_s[backend] = time.perf_counter() - t0
        best = {"c": np.inf, "numba": np.inf}
        results = {}
        steps = 0
        for _ in range(max(1, args.repeat)):
            for backend in ("numba", "c"):
                res = sims[backend].run(t_end, control.inputs, log_dt=0.1)
                steps = int(res.info["steps"])
                best[backend] = min(best[backend], float(res.info["wall_s"]))
                results[backend] = res.data
    a, b = results["c"], results["numba"]
    dev = float(np.max(np.abs(a - b) / np.maximum(np.abs(b), 1.0)))
    ns = {k: v / steps * 1e9 for k, v in best.items()}
    out = {"model": "fchev closed loop", "cycle": cycle.name, "method": args.method, "dt": STEPS.dt, "steps": steps,
           "numba_compile_s": round(compile_s["numba"], 2), "c_compile_s": round(compile_s["c"], 2),
           "compile_ratio": round(compile_s["numba"] / compile_s["c"], 1),
           "numba_ns_per_step": round(ns["numba"], 1), "c_ns_per_step": round(ns["c"], 1),
           "step_ratio": round(ns["c"] / ns["numba"], 3), "max_rel_dev": dev}
    print(f"closed FCHEV loop, {cycle.name}, {args.method} dt = {STEPS.dt:g} s, {steps} steps: compile numba "
          f"{compile_s['numba']:.1f} s, C {compile_s['c']:.1f} s (x{out['compile_ratio']}); "
          f"{ns['numba']:.0f} vs {ns['c']:.0f} ns/step; max relative deviation {dev:.3g}")
    print(json.dumps(out))
    return out


if __name__ == "__main__":
    main()
