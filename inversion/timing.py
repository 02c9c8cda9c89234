"""Default settling times of the objective loops, read off the graph.

One constant for every objective is wrong as soon as one loop loads another: on a DC
bus the storages' loop holds the bus voltage while the traction loop draws its current
from it.  If both settle in 1 s, the storages' current loops are no faster than the
traction loop, and the bus swings at every change of the traction current.  The bus
loop must settle faster than the loop that loads it.

Loop B is *loaded* by loop A when a disturbance of B's accumulation, an argument of
its derivative relation that is neither B's own path variable nor its state (the
traction chopper's bus current in :math:`C\\,du/dt = i_{in} - i_{out}`), depends
algebraically on a variable of A's tuning path (the traction chopper's ratio, the
traction inductor's current).  A loaded loop settles `inversion.resolve.SEPARATION`
times faster than the fastest loop loading it, as an inner loop does in a cascade; an
objective no loop loads settles in `DEFAULT_RESPONSE`.  A time
given in ``response_time`` is kept, with a `LoopSeparationWarning` when it breaks that
order.

Examples
--------
>>> from emr.examples import ev_demo
>>> from inversion.resolve import resolve
>>> d = resolve(ev_demo(), objectives={"chassis.v": 15.0}, tuning=["chop.m"])
>>> objective_times(d.variables, d.paths, {}, 10.0)
{'chassis.v': (1.0, 'no other loop loads it: the default 1 s')}
"""
from __future__ import annotations

import math

import networkx as nx

from .errors import LoopSeparationWarning
from .paths import algebraic_descendants
from .warn import warn

#: Settling time of an objective loop when neither the call nor the graph's meta gives one [s].
DEFAULT_RESPONSE = 1.0


def loads(vg, paths) -> dict[str, dict[str, str]]:
    """``{loaded objective: {loading objective: the disturbance through which it loads}}``."""
    from .rules.relations import rel_args

    out: dict[str, dict[str, str]] = {}
    by_obj: dict[str, set[str]] = {}
    for p in paths:
        by_obj.setdefault(p.objective, set()).update(p.variables)
    for b, on_b in by_obj.items():
        info = vg.vars.get(b)
        if info is None or info.role != "state":
            continue
        el = vg.graph.elements[info.element]
        args = rel_args(el, f"d_{info.local}", vg)
        dist = [q for _, q in args if q is not None and q not in on_b and q != b and q != "t"]
        for a, on_a in by_obj.items():
            if a == b:
                continue
            dep = algebraic_descendants(vg, on_a - {a})
            hit = next((q for q in dist if q in dep), None)
            if hit is not None:
                out.setdefault(b, {})[a] = hit
    return out


def objective_times(vg, paths, given: dict[str, float], separation: float) -> dict[str, tuple[float, str]]:
    """``{objective: (settling time [s], why)}`` for every objective that is a state.

    Parameters
    ----------
    vg : VariableGraph
    paths : sequence of TuningPath
    given : dict of str to float
        Objective → the settling time the caller gave (kept).
    separation : float
        How much faster a loaded loop settles than the loop loading it.
    """
    ld = loads(vg, paths)
    order = nx.DiGraph()
    objs = list(dict.fromkeys(p.objective for p in paths))
    order.add_nodes_from(objs)
    for b, by in ld.items():
        for a in by:
            order.add_edge(a, b)
    if not nx.is_directed_acyclic_graph(order):
        # loops loading each other: no order to read off
        order = nx.DiGraph()
        order.add_nodes_from(objs)
    out: dict[str, tuple[float, str]] = {}
    for o in nx.topological_sort(order):
        info = vg.vars.get(o)
        if info is None or info.role != "state":
            continue
        loaders = [a for a in order.predecessors(o) if a in out]
        if o in given:
            t = given[o]
            for a in loaders:
                if not t < out[a][0]:
                    warn(f"response_time of the loop of '{o}' ({t:g} s) is not shorter than that of '{a}' "
                         f"({out[a][0]:g} s), which loads it through '{ld[o][a]}': the loaded loop should settle "
                         f"×{separation:g} faster ({out[a][0] / separation:.3g} s), or it swings at every change "
                         "of the load", LoopSeparationWarning)
            out[o] = (t, "as given")
        elif loaders:
            a = min(loaders, key=lambda q: out[q][0])
            t = out[a][0] / separation
            out[o] = (t, f"loaded by the loop of '{a}' (through '{ld[o][a]}'): ×{separation:g} faster than its "
                         f"{out[a][0]:.3g} s")
        else:
            out[o] = (DEFAULT_RESPONSE, f"no other loop loads it: the default {DEFAULT_RESPONSE:g} s")
    return out




def limited_times(d, control, values: dict[str, float]) -> dict[str, tuple[float, str]]:
    """``{element: (settling time [s], why)}`` for the outer loops asking faster than the limited chain below follows.

    An inner loop limited by the range its tuning input leaves (`inversion.rules.ranges`)
    cannot follow any reference at its nominal speed: to bring its state from
    :math:`x_0` to the reference :math:`x_{ref}(0)` the loop around it asks at t = 0 it
    needs at least

    .. math:: T = \\frac{|x_{ref}(0) - x_0|}{\\max(|f_X(a_{lo}, w, x_0)|, |f_X(a_{hi}, w, x_0)|)}

    at the largest rate the ends of its output's range give (evaluated at t = 0, on
    ``values``).  An automatically tuned loop around it aiming faster than
    ``separation`` times that asks what the chain cannot give; its settling time is
    lengthened to it.  A settling time given in ``response_time`` is kept, and so is one
    whose objective's reference is given only at run time (what the loop asks at t = 0 is
    then unknown).
    """
    from .rules.relations import rel_args

    from .rules.relations import is_number, is_table

    blocks = {b.name: b for b in control.blocks}
    feeds = control.graph.feeds
    out: dict[str, tuple[float, str]] = {}
    for b in control.blocks:
        outer = blocks.get(b.outer) if b.kind == "controller" and b.outer else None
        # only a settling time the tuning chose (none given), and only where what the loop asks
        # at t = 0 is known: its objective's reference given now (a number or a table), not at
        # run time (the loop is then assumed at rest, and what it asks at t = 0 says nothing)
        if outer is None or outer.target_time is None or (outer.tuning_note or "").endswith("as given"):
            continue
        state = (b.element.loop or {}).get("state") or f"{b.inverts}.{b.relation[2:]}"
        objective = next((p.objective for p in d.paths if state in p.variables), None)
        ref = d.objectives.get(objective) if objective is not None else None
        if not (is_number(ref) or is_table(ref)):
            continue
        blk, el = b.element, d.graph.elements[b.inverts]
        x = (blk.loop or {}).get("state") or f"{b.inverts}.{b.relation[2:]}"
        a = b.reference_of[0]
        asked = values.get(feeds.get(f"{b.name}.ref", ""))
        x0 = values.get(x)
        if asked is None or x0 is None or not math.isfinite(asked - x0):
            continue
        lo, hi = float(blk.params.lo), float(blk.params.hi)
        if f"{b.name}.rng0" in feeds:
            ends = [values.get(feeds[f"{b.name}.rng{k}"], math.nan) for k in (0, 1)]
            lo, hi = max(lo, min(ends)), min(hi, max(ends))
        if not (math.isfinite(lo) and math.isfinite(hi)):
            continue
        args = rel_args(el, b.relation, d.variables)
        rates = []
        for end in (lo, hi):
            vals = [end if q == a else (0.0 if local == "t" else values.get(q, 0.0)) for local, q in args]
            try:
                rates.append(abs(float(el.relations[b.relation](el.params.as_tuple(), *vals))))
            except (ArithmeticError, TypeError, ValueError):
                rates.append(0.0)
        best = max(rates)
        span = abs(asked - x0)
        if not best > 0 or not span > 0:
            continue
        cross = span / best
        need = d.separation * cross
        if need > outer.target_time * (1.0 + 1e-9):
            unit = d.variables.vars[x].unit
            out[outer.inverts] = (need, f"lengthened from {outer.target_time:.3g} s: the limited chain below "
                                  f"('{b.name}') needs {cross:.3g} s to bring '{x}' the {span:.4g} {unit} the loop "
                                  f"around it asks at t = 0, at the {best:.4g} {unit}/s it reaches, and the loop "
                                  f"around it settles ×{d.separation:g} slower than that")
    return out


__all__ = ["limited_times", "loads", "objective_times"]
