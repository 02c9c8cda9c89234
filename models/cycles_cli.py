"""``emr cycles``: the library of standard driving cycles (`models.cycles.STANDARD_CYCLES`).

Prints one row per cycle: the name that ``--cycle NAME`` and `models.cycles.standard`
take, its title, duration, distance, top speed, where its samples come from and under
which terms.  ``--json`` prints the same as one JSON list.  Registered as the ``cycles``
command of the ``emr.commands`` entry-point group.

Example
-------
>>> import argparse
>>> parser = argparse.ArgumentParser(prog="emr cycles")
>>> configure(parser)
>>> parser.parse_args(["--json"]).json
True
"""
from __future__ import annotations

import argparse
import json

from .cycles import STANDARD_CYCLES, standard
from .study_io import format_table

#: one-line help of the command (``emr --help``)
HELP = "list the standard driving cycles (name, duration, distance, source, licence) that --cycle NAME takes"


def configure(parser: argparse.ArgumentParser) -> None:
    """Arguments of ``emr cycles``."""
    parser.description = ("The standard driving cycles shipped with emr; give their name to --cycle. "
                          "Any other cycle is read from a CSV file (time_s,speed_kmh).")
    parser.add_argument("--json", action="store_true", help="print one JSON list")


def rows() -> list[dict]:
    """Every cycle of the library, with its figures (built once each)."""
    out = []
    for name, entry in STANDARD_CYCLES.items():
        c = standard(name)
        out.append({"name": name, "title": entry.title, "duration_s": c.duration,
                    "distance_km": round(c.distance_km, 3), "max_speed_kmh": round(c.max_speed_kmh, 1),
                    "source": entry.source, "licence": entry.licence})
    return out


def run(args: argparse.Namespace) -> int:
    """Print the table (or the JSON list); returns 0."""
    table = rows()
    if getattr(args, "json", False):
        print(json.dumps(table, indent=1))
        return 0
    cells = [("name", "title", "duration [s]", "distance [km]", "max [km/h]", "source", "licence")]
    cells += [(r["name"], r["title"], f"{r['duration_s']:g}", f"{r['distance_km']:.3f}",
               f"{r['max_speed_kmh']:.1f}", r["source"], r["licence"]) for r in table]
    print(format_table(cells, align="llrrrll"))
    print("\nC-WTVC and any other cycle: --cycle FILE, a CSV with a time [s] and a speed column.")
    return 0


__all__ = ["HELP", "configure", "rows", "run"]
