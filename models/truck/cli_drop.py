"""``emr drop-and-pull``: the articulated truck over a cycle with trailer hook/unhook events.

::

    emr drop-and-pull --cycle FILE [--event unhook@740 --event hook@1170:soc=0.8:mass=12100]
                      [--t-end S] [--dt S] [--out DIR]

Without ``--event`` the scenario of `models.truck.drop.default_events` runs (unhook at a
stop near a third of the cycle, hook a new loaded trailer with a charged battery near two
thirds).  Prints one row per segment (energy through each source, hydrogen, SOCs, energy
balance) and, with ``--out``, writes ``segments.json``.
"""
from __future__ import annotations

import argparse

#: one-line help of the subcommand (``emr --help``)
HELP = "run the articulated truck over a cycle with trailer hook/unhook events"


def configure(parser: argparse.ArgumentParser) -> None:
    """Arguments of ``emr drop-and-pull``."""
    parser.description = "Run the fuel-cell articulated truck with trailer hook/unhook events."
    parser.add_argument("--cycle", default=None, metavar="NAME|FILE",
                        help="driving cycle: a CSV (time_s,speed_kmh) or a standard cycle (emr cycles), required")
    parser.add_argument("--event", action="append", default=None, metavar="ACTION@TIME[:mass=KG][:soc=X][:battery=no]",
                        help="trailer event, repeatable, in time order (e.g. unhook@740, hook@1170:soc=0.8)")
    parser.add_argument("--t-end", type=float, default=None, help="end of the run [s] (end of the cycle)")
    parser.add_argument("--dt", type=float, default=None, help="fixed step [s]")
    parser.add_argument("--out", default=None, help="directory for segments.json")


def run(args: argparse.Namespace) -> int:
    """Run the scenario and print the segment table; returns the exit code."""
    from ..study_io import load_cycle_option, steps_from_args
    from .drop import drop_and_pull, parse_event, write
    from .study import STEPS

    cycle = load_cycle_option(args.cycle)
    events = None if not args.event else [parse_event(e) for e in args.event]
    result = drop_and_pull(cycle, events, t_end=args.t_end, steps=steps_from_args(args, STEPS))
    print(result.table())
    print(f"hydrogen over the run: {result.as_dict()['hydrogen_g']:.1f} g")
    if args.out:
        print(f"wrote {write(result, args.out)}")
    return 0


__all__ = ["HELP", "configure", "run"]
