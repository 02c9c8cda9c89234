"""The start of a closed loop: objectives far from their references ramp up to them.

An accumulation that starts far from its reference (a bus capacitor at 0 V under a
700 V reference, a vehicle at rest asked 15 m/s) is asked, at t = 0, a rate the chain
below cannot give: its controller's output sits at the range the chain reaches
(`inversion.rules.ranges`) and the state overshoots when the reference is reached.  So
the closed loop is evaluated at t = 0; where an objective loop's output is already
limited there, its reference is replaced by a ramp from the initial state to the
reference, over the time the limited chain needs at the rate it reaches at t = 0
(twice that, since the reachable rate changes along the way, and no shorter than the
loop's settling time).  An `InitialStateWarning` says so, and how to start from a
consistent state instead (the accumulation's initial state set to its reference).

Only references known at derivation time (a number or a table) can be ramped; a
reference given at run time is left as it is.
"""
from __future__ import annotations

import math

import numpy as np

from .errors import InitialStateWarning
from .rules.reference import reference_rate
from .rules.relations import initial_value, is_number
from .warn import warn

#: The ramp lasts this many times the time the chain needs at the rate it reaches at t = 0.
RAMP_MARGIN = 2.0


def ramp_plan(d, blocks, values: dict[str, float]) -> dict[str, tuple[float, float, float, str]]:
    """``{objective: (x0, reference at 0, ramp time [s], why)}`` for the objectives to ramp.

    ``values`` are the closed loop's variables at t = 0 (`emr.Simulation.evaluate`).
    """
    out = {}
    for b in blocks:
        if b.kind != "controller" or b.outer is not None:
            continue
        el = b.element
        x = el.loop["state"] if getattr(el, "loop", None) else None
        x = x or next((q for q in d.objectives if d.variables.vars[q].element == b.inverts), None)
        if x not in d.objectives:
            continue
        ref = d.objectives[x]
        if not (is_number(ref) or _is_table(ref)):
            continue
        lim = next(iter((el.limited or {}).items()), None)
        if lim is None:
            continue
        out_local, (raw_local, settling, _) = lim
        y, r = values.get(f"{el.name}.{out_local}"), values.get(f"{el.name}.{raw_local}")
        if y is None or r is None or not abs(y - r) > 1e-9 * (1.0 + abs(r)):
            continue
        x0 = initial_value(d.graph, x)
        r0 = float(ref) if is_number(ref) else float(np.interp(0.0, ref[0], ref[1]))
        c = float(el.params.c)
        q_sat = values.get(f"{el.name}.q_sat", 0.0)
        rate = q_sat / c if c > 0 else 0.0
        delta = r0 - x0
        if rate * delta > 0 and math.isfinite(rate):
            t_ramp = max(settling, RAMP_MARGIN * abs(delta / rate))
            why = (f"the chain below reaches {abs(rate):.4g} {d.variables.vars[x].unit}/s at t = 0 "
                   f"(output '{out_local}' limited to {y:.4g})")
        else:
            t_ramp = 10.0 * settling
            why = f"the chain below cannot move it towards its reference at t = 0 ('{out_local}' limited to {y:.4g})"
        out[x] = (x0, r0, t_ramp, why)
    return out


def ramp_reference(ref, x0: float, t_ramp: float):
    """The reference ``ref`` (a number or a table) reached by a ramp from ``x0`` at t = 0 to ``t_ramp``."""
    if is_number(ref):
        return (np.array([0.0, t_ramp]), np.array([x0, float(ref)]))
    t, v = np.asarray(ref[0], dtype=float), np.asarray(ref[1], dtype=float)
    at = float(np.interp(t_ramp, t, v))
    keep = t > t_ramp
    return (np.concatenate(([0.0, t_ramp], t[keep])), np.concatenate(([x0, at], v[keep])))


def apply_ramps(d, plan, sources: dict[str, str], run_inputs: dict) -> None:
    """Replace each planned objective's reference input (and its rate) by the ramp; warn for each."""
    for x, (x0, r0, t_ramp, why) in plan.items():
        src = sources[x]
        table = ramp_reference(d.objectives[x], x0, t_ramp)
        run_inputs[src] = table
        rate, _ = reference_rate(table)
        if f"{src}_rate" in run_inputs or is_number(d.objectives[x]):
            # the ramp's slope, then the rate of the reference as before
            tr, vr = rate
            run_inputs[f"{src}_rate"] = (tr, vr)
        el = d.variables.vars[x].element
        unit = d.variables.vars[x].unit
        warn(f"objective '{d.objective_names[x]}' starts at {x0:.4g} {unit}, {abs(r0 - x0):.4g} {unit} from its "
             f"reference: {why}; the reference ramps from {x0:.4g} to {r0:.4g} {unit} over {t_ramp:.3g} s. "
             f"To start from a consistent state instead, give '{el}' its reference as initial state",
             InitialStateWarning)


def _is_table(ref) -> bool:
    return isinstance(ref, (tuple, list)) and len(ref) == 2 and np.ndim(ref[0]) == 1


__all__ = ["RAMP_MARGIN", "apply_ramps", "ramp_plan", "ramp_reference"]
