"""``emr control MODEL [--json]``: print the tuning paths and the derived control.

Without flags the model's ``meta`` gives the objectives, tuning inputs, controllers,
strategy, limits and response time; flags override them::

    emr control inversion.examples:ev_two_source
    emr control ev-demo --objective chassis.v=15 --tuning chop.m --json
    emr control dc_drive.py:build --controller shaft=IP --controller L=PI:kp=0.5,ki=20
"""
from __future__ import annotations

import argparse
import json
import math
import sys
import warnings

from emr.errors import EMRError

from . import laws as _ctl
from .derive import SEPARATION, derive_control
from .errors import InversionError

LAWS = {c.__name__: c for c in _ctl.CONTROLLERS}


def configure(parser: argparse.ArgumentParser) -> None:
    """Declare the arguments of ``emr control``."""
    parser.description = "Derive the inversion-based control of a model and print it."
    from emr.cli import MODEL_HELP

    parser.add_argument("model", help=MODEL_HELP)
    parser.add_argument("--objective", action="append", metavar="VAR[=REF]",
                        help="objective variable, with an optional constant reference (repeatable)")
    parser.add_argument("--tuning", action="append", metavar="INPUT", help="tuning input (repeatable)")
    parser.add_argument("--controller", action="append", metavar="ELEMENT=LAW[:g=v,...]",
                        help=f"control law of an accumulation: {', '.join(LAWS)} (repeatable)")
    parser.add_argument("--response-time", type=float, default=None, help="settling time of the objective loops [s]")
    parser.add_argument("--separation", type=float, default=SEPARATION, help="loop separation factor")
    parser.add_argument("--json", action="store_true", help="print {'paths': ..., 'blocks': ...} as JSON")


def parse_controller(item: str):
    """``"chassis=BacksteppingSMC:lam=0.1,k1=2.5"`` → ("chassis", BacksteppingSMC(lam=0.1, k1=2.5))."""
    key, sep, spec = item.partition("=")
    if not sep or not key:
        raise InversionError(f"--controller '{item}': give ELEMENT=LAW[:gain=value,...]")
    law, _, gains = spec.partition(":")
    if law not in LAWS:
        raise InversionError(f"--controller '{item}': unknown law '{law}' (laws: {', '.join(LAWS)})")
    kw = {}
    for pair in filter(None, gains.split(",")):
        g, _, val = pair.partition("=")
        try:
            kw[g.strip()] = float(val)
        except ValueError:
            raise InversionError(f"--controller '{item}': gain '{pair}' must be name=number") from None
    try:
        return key, LAWS[law](**kw)
    except TypeError as exc:
        raise InversionError(f"--controller '{item}': {exc}") from None


def _objectives(items):
    out = {}
    for item in items:
        name, sep, val = item.partition("=")
        if sep:
            try:
                out[name] = float(val)
            except ValueError:
                raise InversionError(f"--objective '{item}': the reference must be a number") from None
        else:
            out[name] = None
        if sep and not math.isfinite(out[name]):
            raise InversionError(f"--objective '{item}': the reference must be finite")
    return out


def run(args) -> int:
    """Derive and print; 0 on success."""
    from emr.cli import load_model

    graph = load_model(args.model)
    objectives = _objectives(args.objective) if args.objective else None
    ctls = dict(parse_controller(c) for c in args.controller) if args.controller else None
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        control = derive_control(graph, objectives, args.tuning, controllers=ctls,
                                 response_time=args.response_time, separation=args.separation)
    if args.json:
        out = control.to_json()
        out["warnings"] = [f"{w.category.__name__}: {w.message}" for w in caught]
        print(json.dumps(out, indent=2))
    else:
        print(control.describe())
        for w in caught:
            print(f"warning ({w.category.__name__}): {w.message}", file=sys.stderr)
    return 0


__all__ = ["configure", "run", "parse_controller", "LAWS", "EMRError"]
