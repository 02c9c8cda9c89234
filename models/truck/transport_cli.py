"""``emr transport``: tractors on a drop-and-pull route for a day (seed 001, section 2).

::

    emr transport --route fig3|FILE [--cycle FILE] [--out DIR] [--tractors N] [--headway-min M] [--fine]

``--route`` is a built-in route (``fig3``, Figure 3's day) or a TOML / JSON route file
(`models.truck.route`); ``--cycle`` the C-WTVC table, needed by legs that follow it.
Prints the per-leg table (distance asked and driven, hydrogen, battery Ah and Aheff, fuel-cell
degradation, time behind the profile) and the events, and writes into ``--out``
(``results/transport`` by default) ``timeline.png`` (speed, hydrogen in the tank, each
towed battery's SOC, USOC, events marked; the first tractor), ``legs.csv``,
``summary.json`` and ``day_view.html`` (the legs on a time line, each opening the truck's EMR
for that leg: `diagrams.view`).  Whatever the route leaves uncovered is listed; the exit code is then 3.
"""
from __future__ import annotations

import argparse


def configure(parser: argparse.ArgumentParser) -> None:
    """Arguments of ``emr transport``."""
    parser.description = "Drive fuel-cell articulated tractors along a drop-and-pull route for a day."
    parser.add_argument("--route", required=True, help="built-in route (fig3) or a .toml / .json route file")
    parser.add_argument("--cycle", default=None, metavar="NAME|FILE",
                        help="C-WTVC CSV (time_s,speed_kmh), or a standard cycle (emr cycles), for the legs "
                             "that follow it")
    parser.add_argument("--out", default="results/transport", help="output directory")
    parser.add_argument("--tractors", type=int, default=1, help="fleet size sharing the trailer pools")
    parser.add_argument("--headway-min", type=float, default=20.0, help="minutes between departures (assumption: 20 min, the paper gives no headway)")
    parser.add_argument("--fine", action="store_true", help="the study's fine step instead of the coarse mode")
    parser.add_argument("--workers", type=int, default=2,
                        help="legs of different tractors run at once (threads, or local Dask processes)")
    parser.add_argument("--scheduler", default="threads",
                        help="threads, serial, dask (a local cluster of --workers processes) or a Dask scheduler "
                             "address")


def run(args: argparse.Namespace) -> int:
    """Run the day and write its outputs; returns the exit code."""
    import csv
    import json
    import time
    from dataclasses import asdict
    from pathlib import Path

    from emr.errors import EMRError

    from ..study_io import load_cycle_option, write_view
    from .route import route_arg
    from .transport import plot_timeline, run_day

    route = route_arg(args.route)
    cycle = load_cycle_option(args.cycle) if (args.cycle or route.needs_cycle) else None
    t0 = time.perf_counter()
    day = run_day(route, cycle, tractors=args.tractors, headway_min=args.headway_min, coarse=not args.fine,
                  workers=args.workers, scheduler=args.scheduler)
    wall = time.perf_counter() - t0
    print(day.table())
    for e in day.events:
        print(f"{e.time_s / 3600.0:6.2f} h  {e.tractor:<4} {e.node:<10} {'UNCOVERED: ' if e.uncovered else ''}{e.what}")
    out = Path(args.out)
    try:
        out.mkdir(parents=True, exist_ok=True)
        plot_timeline(day, out / "timeline.png")
        rows = [{k: v for k, v in asdict(g).items() if k != "trace"} for g in day.legs]
        with open(out / "legs.csv", "w", newline="") as fh:
            w = csv.DictWriter(fh, fieldnames=list(rows[0]))
            w.writeheader()
            w.writerows(rows)
        s = day.summary()
        s["wall_s"] = wall
        (out / "summary.json").write_text(json.dumps(s, indent=2, default=float))
    except OSError as exc:
        raise EMRError(f"cannot write the results to '{out}': {exc.strerror or exc}") from None
    # the legs on a time line, each opening its truck's EMR (diagrams.view)
    views = [g.trace["view"] for g in day.legs if "view" in g.trace]
    if views and write_view(views, out / "day_view.html", title=f"{route.name}: a day", timeline=True):
        print(f"wrote {out}/day_view.html")
    print(f"wrote {out}/timeline.png, {out}/legs.csv, {out}/summary.json ({wall:.1f} s)")
    return 3 if day.uncovered else 0


__all__ = ["configure", "run"]
