"""Closing the loop: the plant, the strategy, the derived blocks and their feeds, started at t = 0.

`close` makes the closed-loop graph of a derivation from the `inversion.assembly.Assembly`
the rules filled, and returns the `inversion.control.Control`.  Its sample-and-holds
(the one-step holds through which a block reads a variable that depends on a tuning
input) are started at the value their variables take at t = 0, a fixed point of the
closed loop evaluated at t = 0 (`settle_holds`); without it a held value starts at 0 and
the first sample divides by it.
"""
from __future__ import annotations

import math
import warnings
from fractions import Fraction
from math import gcd

import numpy as np

from emr import ControlBlock, StepWarning, Var
from emr.errors import EMRError
from emr.inputs import to_table

from .assembly import Assembly
from .control import DISTRIBUTION, Control
from .errors import CriterionError, InversionError
from .resolve import INF, Derivation, canonical
from .rules.relations import initial_value
from .start import apply_ramps, ramp_plan
from .strategy import describe_branches


def attached_strategy(d: Derivation, asm: Assembly):
    """The strategy block of the closed loop, or None.

    ``meta``'s strategy is a default: it is left out when no inversion reads it, and
    the criteria it supplies for branches this derivation does not distribute are no
    error.  A strategy given in the call must have every supply read.

    Raises
    ------
    CriterionError
        A strategy given in the call supplies what no inversion needs.
    """
    if d.strategy is None:
        return None
    if d.strategy_from_meta:
        return d.strategy if asm.used_supplies else None
    unused = [k for k in d.supplies if k not in asm.used_supplies]
    if unused:
        what = ", ".join(f"{k[0]}:{':'.join(k[1:])}" for k in unused)
        # the branches the derivation distributes are the names that would have been read
        dist = {f"{b.inverts}.{b.relation}": b.reference_of for b in asm.blocks if b.kind == DISTRIBUTION}
        raise CriterionError(f"strategy '{d.strategy.name}' supplies {what}, which no inversion of graph "
                             f"'{d.name}' needs (check the branch or objective names; branches distributed: "
                             f"{describe_branches(d.variables, dist)}; objectives: {', '.join(d.objectives)})")
    return d.strategy


def close(d: Derivation, asm: Assembly) -> Control:
    """The closed loop: the plant, the strategy, the assembled blocks and their feeds.

    Raises
    ------
    InversionError
        A strategy measuring a reference no path computes, a closed loop that is not causal.
    """
    g = d.graph
    st = attached_strategy(d, asm)
    closed = g.copy(f"{g.name}-closed")
    feeds = dict(asm.feeds)
    if st is not None:
        closed.add(st)
        for local, var in st.measures.items():
            if var.startswith("ref:"):
                q = canonical(g, d.variables, var[4:], f"strategy '{st.name}' measure '{local}'")
                if q not in asm.references:
                    raise InversionError(f"strategy '{st.name}' measures 'ref:{var[4:]}', but no tuning path "
                                         f"computes a reference for '{q}'")
                feeds[f"{st.name}.{local}"] = asm.references[q]
            else:
                feeds[f"{st.name}.{local}"] = canonical(g, d.variables, var, f"strategy '{st.name}' measure '{local}'")
    for el in asm.elements:
        closed.add(el)
    for target, source in feeds.items():
        closed.feed(target, source)
    closed.meta = dict(g.meta)
    for k in ("objectives", "tuning", "controllers", "strategy"):
        closed.meta.pop(k, None)
    run_inputs = dict(asm.run_inputs)
    closed.meta["inputs"] = {k: v for k, v in dict(g.meta.get("inputs", {})).items()
                             if d.variables.alias.get(k) not in d.tunings}
    closed.meta["inputs"].update(run_inputs)
    try:
        closed.check()
    except EMRError as exc:
        raise InversionError(f"the closed loop of '{g.name}' is not causal:\n{exc}") from None
    start = {}
    for t in d.tunings:
        lo, hi = d.limits.get(t, (-INF, INF))
        # a ratio starts at 1 (a divisor of the inverses): the fixed point at 0 is singular
        start[t] = min(max(1.0, lo), hi)
    at_start = settle_holds(closed, asm.objective_sources, start, initial_value)
    plan = ramp_plan(d, asm.blocks, at_start)
    if plan:
        apply_ramps(d, plan, asm.objective_sources, run_inputs, closed)
        closed.meta["inputs"].update(run_inputs)
        settle_holds(closed, asm.objective_sources, start, initial_value)
    objectives = {d.objective_names[q]: src for q, src in asm.objective_sources.items()}
    control = Control(g, closed, list(d.paths), asm.blocks, objectives, run_inputs, st, d.separation)
    control.start_values = at_start or {}
    return control


def settle_holds(closed, obj_source, start, initial):
    """Start every sample-and-hold at the value its variable has at t = 0 (a fixed point).

    Without it a held value starts at 0 and the first sample divides by it.  The
    closed loop is evaluated at t = 0 (`emr.Simulation.evaluate`, plain Python), the held
    values are set to what it computes, and again until they stop changing.  Returns
    every variable of the closed loop at t = 0 (a reference given only at run time taken
    at its objective's initial value, the loop at rest).
    """
    # a hold returns what it reads: a relation of one output (one of several is no hold)
    held = [(el, z) for el in closed.elements.values() for z in el.discrete
            if isinstance(el, ControlBlock) and el.settled_holds and f"next_{z}" in el.relations]
    # the sample times do not matter for one evaluation: a step that divides them all
    with warnings.catch_warnings():
        # one evaluation at t = 0, no run: the step's stability is no concern here
        warnings.simplefilter("ignore", StepWarning)
        sim = closed.compile(dt=common_step(closed), method="euler", engine="python", audit=False)
    vg = sim.vg
    inputs = {}
    for q in sim.inputs:
        info = vg.vars[q]
        given = closed.meta.get("inputs", {}).get(q)
        if given is not None and not callable(given):
            try:
                t, v = to_table(q, given, 0.0, 1.0, None)
                inputs[q] = float(np.interp(0.0, t, v))
                continue
            except EMRError:
                pass
        if info.local not in closed.elements[info.element].input_defaults():
            # a reference given only at run time: assume the loop starts at rest on its objective
            obj = next((o for o, s in obj_source.items() if vg.alias.get(s) == q), None)
            inputs[q] = initial(closed, obj) if obj else 0.0
    hold_src, values = {}, {}
    for el, z in held:
        arg = el.relation_args(f"next_{z}")[0]
        src_q = vg.alias.get(f"{el.name}.{arg}", f"{el.name}.{arg}")
        hold_src[f"{el.name}.{z}"] = src_q
        plant_q = next((t for t in start if vg.alias.get(t) == src_q or t == src_q), None)
        if plant_q is not None:
            values[f"{el.name}.{z}"] = start[plant_q]
    now = None
    with np.errstate(all="ignore"):
        if not held:
            return sim.evaluate(0.0, inputs)
        for _ in range(50):
            now = sim.evaluate(0.0, inputs, initial=values)
            change = 0.0
            for zq, src_q in hold_src.items():
                new = now[src_q]
                if not math.isfinite(new):
                    continue
                change = max(change, abs(new - now[zq]) / (1.0 + abs(new)))
                values[zq] = new
            if change < 1e-12:
                break
    for el, z in held:
        val = float(values.get(f"{el.name}.{z}", now[f"{el.name}.{z}"]))
        if math.isfinite(val):
            old = el.discrete[z]
            el.discrete[z] = Var(old.unit, old.description, val, old.required)
    return now


def common_step(graph) -> float:
    """The largest step of at most 1 s that every positive sample time of ``graph`` is a whole multiple of."""
    times = [Fraction(float(getattr(el, "sample_time", 0.0))).limit_denominator(10**9)
             for el in graph.elements.values() if el.discrete and getattr(el, "sample_time", 0.0) > 0]
    step = Fraction(1)
    for ts in times:
        num = gcd(step.numerator * ts.denominator, ts.numerator * step.denominator)
        step = Fraction(num, step.denominator * ts.denominator)
    return float(step)


__all__ = ["attached_strategy", "close", "common_step", "settle_holds"]
