"""``emr cache info`` and ``emr cache clear``: the persistent compile cache (`emr.cache`).

``emr cache clear`` removes the compiled loops from the folder and empties this
process's in-memory caches; ``emr cache clear --memory`` only the latter (for a caller
that runs the command in its own process, `emr.clear_caches`).

Registered as the ``cache`` command of the ``emr.commands`` entry-point group.

Examples
--------
>>> import argparse
>>> parser = argparse.ArgumentParser(prog="emr cache")
>>> configure(parser)
>>> parser.parse_args(["info"]).action
'info'
"""
from __future__ import annotations

import argparse
import json

from . import cache


def configure(parser: argparse.ArgumentParser) -> None:
    """Add the ``info`` and ``clear`` actions to ``parser``."""
    sub = parser.add_subparsers(dest="action", required=True, metavar="{info,clear}",
                                help="info: what the cache holds; clear: empty it")
    info = sub.add_parser("info", help="the cache folder, its entries and its size")
    info.add_argument("--json", action="store_true", help="print one JSON object")
    clear = sub.add_parser("clear", help="remove every compiled loop")
    clear.add_argument("--memory", action="store_true",
                       help="only empty the in-memory caches of this process (emr.clear_caches), not the folder")


def run(args: argparse.Namespace) -> int:
    """Run the action; returns the exit status."""
    if args.action == "clear":
        held = sum(cache.clear_memory().values())
        if not getattr(args, "memory", False):
            n = cache.clear()
            print(f"removed {n} compiled loop(s) from {cache.folder()}")
        print(f"emptied the in-memory caches ({held} entries)")
        return 0
    info = cache.info()
    if getattr(args, "json", False):
        print(json.dumps(info))
        return 0
    state = "on" if info["enabled"] else f"off ({cache.ENV_SWITCH}=0)"
    print(f"folder   {info['folder']}  (set {cache.ENV_DIR} to move it)\n"
          f"entries  {info['entries']} compiled loop(s)\n"
          f"size     {info['bytes'] / 1e6:.1f} MB\n"
          f"cache    {state}")
    return 0


__all__ = ["configure", "run"]
