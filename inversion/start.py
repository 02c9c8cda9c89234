r"""The start of a closed loop: objectives far from their references ramp up to them.

An accumulation that starts far from its reference (a bus capacitor at 0 V under a
700 V reference, a vehicle at rest asked 15 m/s) is asked, at t = 0, a rate the chain
below cannot give: its controller's output sits at the range the chain reaches
(`inversion.rules.ranges`) and the state overshoots when the reference is reached.  So
the closed loop is evaluated at t = 0; where an objective loop's output is already
limited there, its reference is replaced by a ramp from the initial state to the
reference, over the time the limited chain needs at the rate it reaches at t = 0
(twice that, since the reachable rate changes along the way, and no shorter than the
loop's settling time); the rate is the one the limited output achieves,
:math:`q_{sat}/c`, from the range the chain below reaches (`inversion.rules.ranges`).

A loop that another loop loads (`inversion.timing.loads`: a bus capacitor under the
traction chopper) is not ramped: what it holds is drawn on from the start, and a boost
converter onto a bus at 0 V cannot even charge it, :math:`u_h = m\cdot 0 = 0` whatever
the ratio.  Such a loop, and one whose chain cannot move it towards its reference at
all, starts from a consistent state: its accumulation's initial state is set to its
reference in the closed loop's copy (the plant is unchanged), as a bus is precharged
before its converters start.  An `InitialStateWarning` says which was done, and why.

Only references known at derivation time (a number or a table) can be ramped; a
reference given at run time is left as it is.
"""
from __future__ import annotations

import math

import numpy as np

from emr.errors import EMRError

from .errors import InitialStateWarning
from .rules.reference import reference_rate
from .timing import loads
from .rules.relations import initial_value, is_number, is_table
from .warn import warn

#: An objective is far from its reference when they differ by more than this fraction of the larger.
FAR = 0.02
#: The ramp lasts this many times the time the chain needs at the rate it reaches at t = 0.
RAMP_MARGIN = 2.0


def ramp_plan(d, blocks, values: dict[str, float]) -> dict[str, tuple[float, float, float, str]]:
    """``{objective: (x0, reference at 0, ramp time [s], why)}`` for the objectives to ramp.

    ``values`` are the closed loop's variables at t = 0 (`emr.Simulation.evaluate`).
    """
    out = {}
    loaded = loads(d.variables, d.paths)
    for b in blocks:
        if b.kind != "controller" or b.outer is not None:
            continue
        el = b.element
        x = el.loop["state"] if getattr(el, "loop", None) else None
        x = x or next((q for q in d.objectives if d.variables.vars[q].element == b.inverts), None)
        if x not in d.objectives:
            continue
        ref = d.objectives[x]
        if not (is_number(ref) or is_table(ref)):
            continue
        lim = next(iter((el.limited or {}).items()), None)
        if lim is None:
            continue
        out_local, (raw_local, settling, _) = lim
        y, r = values.get(f"{el.name}.{out_local}"), values.get(f"{el.name}.{raw_local}")
        if y is None or r is None:
            continue
        limited = abs(y - r) > 1e-9 * (1.0 + abs(r))
        x0 = initial_value(d.graph, x)
        r0 = float(ref) if is_number(ref) else float(np.interp(0.0, ref[0], ref[1]))
        c = float(el.params.c)
        rate = values.get(f"{el.name}.q_sat", 0.0) / c if c > 0 else 0.0
        delta = r0 - x0
        if not abs(delta) > FAR * max(abs(r0), abs(x0)):
            # limited at the start for another reason (a disturbance the chain cannot meet): not far
            continue
        unit = d.variables.vars[x].unit
        loaders = loaded.get(x)
        if not loaders and not limited:
            # the chain below follows the step within its range: the loop's own response
            continue
        if loaders:
            t_ramp = None
            why = (f"it holds what the loop of '{next(iter(loaders))}' draws on (through "
                   f"'{next(iter(loaders.values()))}'), as a bus is precharged before its load starts")
        elif rate * delta > 0 and math.isfinite(rate):
            t_ramp = max(settling, RAMP_MARGIN * abs(delta / rate))
            why = (f"with its output limited ('{out_local}' at {y:.4g}) the chain below moves it at {abs(rate):.4g} "
                   f"{unit}/s at most at t = 0")
        else:
            t_ramp = None
            why = (f"with its output limited ('{out_local}' at {y:.4g}) the chain below cannot move it towards its "
                   "reference at t = 0")
        out[x] = (x0, r0, t_ramp, why)
    return out


def consistent_element(el, local: str, value: float):
    """A copy of accumulation ``el`` starting with state ``local`` at ``value``, or None when no parameter sets it."""
    for field in type(el.params).model_fields:
        if not field.startswith("initial"):
            continue
        try:
            new = el.with_params(**{field: value})
        except (EMRError, ValueError, TypeError):  # a field that does not take the value is not the one
            continue
        if abs(float(new.initial_state().get(local, math.nan)) - value) <= 1e-12 * (1.0 + abs(value)):
            return new
    return None


def ramp_reference(ref, x0: float, t_ramp: float):
    """The reference ``ref`` (a number or a table) reached by a ramp from ``x0`` at t = 0 to ``t_ramp``."""
    if is_number(ref):
        return (np.array([0.0, t_ramp]), np.array([x0, float(ref)]))
    t, v = np.asarray(ref[0], dtype=float), np.asarray(ref[1], dtype=float)
    at = float(np.interp(t_ramp, t, v))
    keep = t > t_ramp
    return (np.concatenate(([0.0, t_ramp], t[keep])), np.concatenate(([x0, at], v[keep])))


def apply_ramps(d, plan, sources: dict[str, str], run_inputs: dict, closed) -> None:
    """Ramp each planned objective's reference (and its rate), or start it consistent; warn for each."""
    for x, (x0, r0, t_ramp, why) in plan.items():
        src = sources[x]
        info = d.variables.vars[x]
        el, unit = info.element, info.unit
        head = f"objective '{d.objective_names[x]}' starts at {x0:.4g} {unit}, {abs(r0 - x0):.4g} {unit} from its reference"
        if t_ramp is None:
            new = consistent_element(closed.elements[el], info.local, r0)
            if new is None:
                warn(f"{head}: {why}, and no parameter of '{el}' sets its initial state: give it a consistent "
                     "initial state", InitialStateWarning)
                continue
            closed.replace(el, new)
            warn(f"{head}: {why}; the closed loop starts from a consistent state instead, '{x}' = {r0:.4g} {unit} "
                 f"at t = 0 (the plant is unchanged: give '{el}' that initial state to start it so yourself)",
                 InitialStateWarning)
            continue
        table = ramp_reference(d.objectives[x], x0, t_ramp)
        run_inputs[src] = table
        if is_number(d.objectives[x]):
            # the ramp's slope, then 0: a step at a repeated time stamp
            slope = (float(d.objectives[x]) - x0) / t_ramp
            run_inputs[f"{src}_rate"] = (np.array([0.0, t_ramp, t_ramp]), np.array([slope, slope, 0.0]))
        elif f"{src}_rate" in run_inputs:
            run_inputs[f"{src}_rate"] = reference_rate(table)[0]
        warn(f"{head}: {why}; its reference ramps from {x0:.4g} to {r0:.4g} {unit} over {t_ramp:.3g} s. "
             f"To start from a consistent state instead, give '{el}' its reference as initial state",
             InitialStateWarning)




__all__ = ["FAR", "RAMP_MARGIN", "apply_ramps", "consistent_element", "ramp_plan", "ramp_reference"]
