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
traction inductor's current).  A loaded loop settles `inversion.derivation.SEPARATION`
times faster than the fastest loop loading it, as an inner loop does in a cascade; an
objective no loop loads settles in `inversion.derivation.DEFAULT_RESPONSE`.  A time
given in ``response_time`` is kept, with a `LoopSeparationWarning` when it breaks that
order.

Example
-------
>>> from emr.examples import ev_demo
>>> from inversion.resolve import resolve
>>> d = resolve(ev_demo(), objectives={"chassis.v": 15.0}, tuning=["chop.m"])
>>> objective_times(d.variables, d.paths, {}, 10.0)
{'chassis.v': (1.0, 'no other loop loads it: the default 1 s')}
"""
from __future__ import annotations

import networkx as nx

from .derivation import DEFAULT_RESPONSE
from .errors import LoopSeparationWarning
from .warn import warn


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
            dep = _algebraic_descendants(vg, on_a - {a})
            hit = next((q for q in dist if q in dep), None)
            if hit is not None:
                out.setdefault(b, {})[a] = hit
    return out


def _algebraic_descendants(vg, roots) -> set[str]:
    seen = set(roots)
    stack = list(roots)
    while stack:
        n = stack.pop()
        for s in vg.dag.successors(n):
            info = vg.vars.get(s)
            if info is not None and info.role == "algebraic" and s not in seen:
                seen.add(s)
                stack.append(s)
    return seen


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


__all__ = ["loads", "objective_times"]
