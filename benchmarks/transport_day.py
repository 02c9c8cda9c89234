"""A 1000 km day of one tractor (the C-WTVC repeated to 1000 km) at a coarse step, validated.

Usage: python benchmarks/transport_day.py [--cycle FILE] [--dt S] [--method M] [--km KM] [--rk4]

1. The three-source truck (governed strategy, `models.truck`) over one whole C-WTVC at
   the fine step (Euler, 0.5 ms) and in the coarse mode (`models.truck.control.coarse`:
   the stack's double layer quasi-static, the current and bus loops static),
   Euler (or ``--method linear-implicit-euler``) at ``--dt`` (50 ms by
   default).  Printed: H2, battery Ah and the
   final SOCs of both, and their differences (targets: H2 within 1 %, Ah within 3 %,
   SOCs within 0.005).  ``--rk4`` also runs RK4 at 0.5 ms (the former default of
   ``reproduce truck``) beside Euler.
2. The day in the coarse mode: the C-WTVC repeated to ``--km`` (1000 km), driven to its
   end (`models.truck.transport.run_leg`: where the governor held the truck back, the run
   goes on past the profile's time until the km are covered), Euler at ``--dt``.
3. Figure 3's day on the transport system (`models.truck.transport.run_day` of the
   built-in route ``fig3``), unless ``--no-fig3``.

The last line is JSON: ``km_asked``, ``km`` (driven), ``hours``, ``wall_s`` (loop time of the day), ``steps``, ``h2_g``,
``fine_vs_coarse``, ``fine_day_estimate_s`` and ``ratio_vs_fine`` (the day at the fine step,
estimated as the cycles of the day times the fine cycle's loop time in the same process), and
``fig3`` (km asked and driven, hydrogen, hours, time behind, uncovered events).
"""
from __future__ import annotations

import argparse
import json
import math
import time
from pathlib import Path

from scipy.integrate import trapezoid

from models.cycles import cycle_from
from models.truck.control import COARSE_DT, coarse as coarse_loop, controlled
from models.truck.plant import Configuration, TruckSpec, cycle_demand
from models.truck.transport import TractorState, TrailerState, run_leg, to_node

HERE = Path(__file__).resolve().parent
FINE_DT = 5e-4


def figures(res) -> dict:
    return {"h2_g": res.final("fc.m_h2") - float(res["fc.m_h2"][0]),
            "ah": res.final("bat.aheff") - float(res["bat.aheff"][0]),
            "bsoc": res.final("bat.soc"), "usoc": res.final("uc.usoc"),
            "wall_s": res.info["wall_s"], "steps": res.info["steps"]}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--cycle", default=str(HERE.parents[1] / "shared" / "cycles" / "c_wtvc.csv"))
    ap.add_argument("--dt", type=float, default=COARSE_DT, help="coarse step [s]")
    ap.add_argument("--method", default="euler", choices=("euler", "linear-implicit-euler"),
                    help="method of the coarse mode (docs/long_horizons.md)")
    ap.add_argument("--km", type=float, default=1000.0)
    ap.add_argument("--rk4", action="store_true")
    ap.add_argument("--no-fig3", action="store_true", help="skip Figure 3's day on the transport system")
    args = ap.parse_args()
    cyc = cycle_from(args.cycle)
    spec, cfg = TruckSpec(), Configuration()
    t, p = cycle_demand(cyc, spec)
    g, inputs = controlled(cfg, spec, cyc, t=t, p_req=p)
    T = float(cyc.time_s[-1])
    runs = {}
    plans = [("euler fine", g, "euler", FINE_DT)]
    if args.rk4:
        plans.append(("rk4 fine", g, "rk4", FINE_DT))
    plans.append(("coarse", coarse_loop(g), args.method, args.dt))
    for label, graph, method, dt in plans:
        res = graph.compile(dt=dt, method=method).run(T, inputs, log_dt=0.1 if dt < 0.1 else dt)
        runs[label] = figures(res)
        f = runs[label]
        print(f"{label:<11} {method} dt={dt:g}: loop {f['wall_s']:.2f} s, {f['steps']} steps, H2 {f['h2_g']:.2f} g, "
              f"Ah {f['ah']:.3f}, BSOC {f['bsoc']:.4f}, USOC {f['usoc']:.4f}", flush=True)
    fine, coarse = runs["euler fine"], runs["coarse"]
    cmp = {"h2_rel": abs(coarse["h2_g"] / fine["h2_g"] - 1.0), "ah_rel": abs(coarse["ah"] / fine["ah"] - 1.0),
           "bsoc_abs": abs(coarse["bsoc"] - fine["bsoc"]), "usoc_abs": abs(coarse["usoc"] - fine["usoc"]),
           "coarse_dt_s": args.dt}
    cmp["holds"] = cmp["h2_rel"] <= 0.01 and cmp["ah_rel"] <= 0.03 and cmp["bsoc_abs"] <= 0.005 \
        and cmp["usoc_abs"] <= 0.005
    if args.rk4:
        r = runs["rk4 fine"]
        cmp["euler_vs_rk4"] = {"h2_rel": abs(fine["h2_g"] / r["h2_g"] - 1.0), "ah_rel": abs(fine["ah"] / r["ah"] - 1.0),
                               "bsoc_abs": abs(fine["bsoc"] - r["bsoc"]), "loop_ratio": r["wall_s"] / fine["wall_s"]}
    print("fine vs coarse:", {k: (round(v, 6) if isinstance(v, float) else v) for k, v in cmp.items()
                              if k != "euler_vs_rk4"})
    # the day: the cycle repeated to --km, driven to its end (`models.truck.transport.run_leg`:
    # past the profile's time where the governor held the truck back), Euler at --dt
    n = math.ceil(args.km / cyc.distance_km)
    day = to_node(cyc, args.km, 0.4)
    res, *_, top_ups = run_leg(day, TractorState("T1", 1e9, spec.initial_usoc, TrailerState("A-1", True,
                                                                                           spec.initial_bsoc)),
                               spec, dt=args.dt, distance_km=args.km, top_up=lambda km: to_node(cyc, km, 0.4))
    km = float(trapezoid(res["chassis.v"], res.t)) / 1e3
    h2 = res.final("fc.m_h2")
    print(f"day: the C-WTVC repeated to {args.km:.1f} km (about {n} cycles), {km:.1f} km driven in "
          f"{res.t[-1] / 3600.0:.2f} h ({top_ups} runs past the profile's {res.info['profile_end_s'] / 3600.0:.2f} h), "
          f"loop {res.info['wall_s']:.2f} s ({res.info['steps']} steps), stack H2 {h2 / 1e3:.2f} kg, "
          f"BSOC {res.final('bat.soc'):.3f}")
    # the reference run of this process: the fine step over one cycle, times the cycles of the day
    ratio = n * fine["wall_s"] / res.info["wall_s"]
    print(f"day at the fine step, estimated from the fine cycle above: {n * fine['wall_s']:.1f} s of loop "
          f"(×{ratio:.0f} the coarse day)")
    out = {"km_asked": args.km, "km": round(km, 1), "hours": round(res.t[-1] / 3600.0, 2), "wall_s": round(res.info["wall_s"], 2), "steps": res.info["steps"],
           "h2_g": round(h2, 1), "fine_vs_coarse": cmp, "fine_day_estimate_s": round(n * fine["wall_s"], 1),
           "ratio_vs_fine": round(ratio, 1)}
    if not args.no_fig3:
        # Figure 3's day on the transport system (coarse mode), one tractor
        from models.truck.route import fig3
        from models.truck.transport import run_day

        t0 = time.perf_counter()
        d = run_day(fig3(), cyc)
        wall = time.perf_counter() - t0
        print(d.table())
        for e in d.events:
            print(f"{e.time_s / 3600.0:6.2f} h {e.node:<8} {'UNCOVERED: ' if e.uncovered else ''}{e.what}")
        s = d.summary()["tractors"]["T1"]
        out["fig3"] = {"km_asked": d.route.distance_km, "km": round(s["km"], 1), "h2_kg": round(s["h2_kg"], 2), "hours": round(s["hours"], 2),
                       "time_behind_s": round(s["time_behind_s"], 1), "uncovered": len(d.uncovered),
                       "wall_s": round(wall, 1)}
    print(json.dumps(out))


if __name__ == "__main__":
    main()
