"""``emr reproduce``: rerun the studies of the reference papers.

* ``emr reproduce fchev [--out DIR] [--cycle NAME|FILE] [--t-end S] [--dt S] [--method M]
  [--set KEY=VALUE ...]`` — the fuel-cell hybrid car, both speed controllers
  (`models.fchev.cli`); ``--set`` changes a plant parameter (``sc.C_0=100``,
  ``vehicle.mass=1400``) or a strategy setting (``ems.k_v_sc=0``);
* ``emr reproduce truck --cycle NAME|FILE [--set gross_mass=16000 ...]`` — the fuel-cell
  articulated truck (`models.truck.cli`); ``--set`` changes a field of its `TruckSpec`.

``--params FILE`` (TOML or JSON) gives the same settings from a file, checked the same way;
``--set`` items apply after it.  A study whose run stops early exits with status 1.

Each study lives in its own module, imported only when its subcommand runs.
"""
from __future__ import annotations

import argparse
import importlib

#: one-line help of the subcommand (``emr --help``)
HELP = "rerun the study of a reference paper: fchev (WLTC 3b, SMC vs PID) or truck (three vs two sources)"
#: study name → (module, function taking the parsed arguments and returning an exit code)
STUDIES = {
    "fchev": ("models.fchev.cli", "reproduce"),
    "truck": ("models.truck.cli", "reproduce"),
}


def configure(parser: argparse.ArgumentParser) -> None:
    """Arguments of ``emr reproduce``."""
    parser.description = "Reproduce the simulations of a reference paper."
    parser.add_argument("study", choices=sorted(STUDIES), help="which paper's study to run")
    parser.add_argument("--out", default=None, help="directory for figures and summary.json")
    parser.add_argument("--cycle", default=None, metavar="NAME|FILE",
                        help="a standard cycle (emr cycles lists them: udds, us06, nedc, ...) or a driving "
                             "cycle CSV (time_s,speed_kmh); fchev: WLTC 3b by default")
    parser.add_argument("--t-end", type=float, default=None, help="stop after this many seconds")
    parser.add_argument("--dt", type=float, default=None, help="fixed step [s]")
    parser.add_argument("--method", default=None, help="fixed-step method: euler or rk4")
    parser.add_argument("--set", action="append", default=[], metavar="KEY=VALUE", dest="settings",
                        help="fchev: a plant parameter (element.parameter=value, vehicle.mass=value) or a "
                             "strategy setting (ems.parameter=value); truck: a field of TruckSpec "
                             "(gross_mass=16000); repeatable, applied after --params")
    parser.add_argument("--params", metavar="FILE", default=None,
                        help="the same settings from a TOML or JSON file, nested ([sc] C_0 = 100) or flat "
                             "(\"sc.C_0\" = 100); checked like --set before anything runs")


def settings(args: argparse.Namespace) -> dict:
    """``--params FILE`` then ``--set`` items, as one ``{key: value}`` (``--set`` wins).

    Raises
    ------
    emr.settings.SettingsError
        A malformed file or item (the message names the file, key and line).
    """
    from emr.settings import parse_assignments, read_settings_file

    out = read_settings_file(args.params) if getattr(args, "params", None) else {}
    out.update(parse_assignments(getattr(args, "settings", None) or []))
    return out


def run(args: argparse.Namespace) -> int:
    """Dispatch to the study's module; its function returns the exit code."""
    module_name, func = STUDIES[args.study]
    module = importlib.import_module(module_name)
    return int(getattr(module, func)(args) or 0)


__all__ = ["HELP", "STUDIES", "configure", "run", "settings"]
