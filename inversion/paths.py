"""Tuning paths: chains of variables from a tuning input to an objective.

The variable graph of `emr.variables` has an edge ``argument → output`` for every
relation, and a state's derivative is the node ``d:element.state``.  Adding the edge
``d:X → X`` (integration) makes every tuning path a path of that directed graph.  An
element met twice (a chopper: ``u_h = m u_bus`` and ``i_O = m i_L``) gives two edges
leaving ``m``; the short one, ``m → i_O``, skips the inductor.  EMR's rule is that
every accumulation between a tuning input and its objective is inverted by a closed
loop, otherwise its state drifts uncontrolled; so among the simple paths from one
tuning input to one objective, the one crossing the most integrations is kept, then
the shortest (which objective each input serves is decided by `assign_paths`).  Paths through a relation
that reads *another* tuning input are avoided (they belong to that input's branch).
An objective ends its own chain: a path never passes through another objective (with
the bus voltage an objective, the speed is not reached through it: the bus voltage is
held by its own loop, and the speed's chain reads it as a measured disturbance).
Variables of control blocks are never on a tuning path: a graph that already holds a
derived control (a second derivation on ``control.graph``) keeps its loops out of the
search, otherwise a path through a controller's integrator would count as one more
accumulation.
"""
from __future__ import annotations

from dataclasses import dataclass
from itertools import pairwise

import networkx as nx

from emr import ControlBlock
from emr.elements import COUPLING_MONO, COUPLING_MULTI

from .errors import InversionError, UnreachableObjectiveError

#: Simple paths examined per (tuning input, objective) pair before the search stops.
MAX_PATHS = 20000


@dataclass
class TuningPath:
    """A tuning path, as canonical nodes of the augmented variable graph.

    Attributes
    ----------
    tuning : str
        Canonical tuning input.
    objective : str
        Canonical objective.
    nodes : list of str
        From the tuning input to the objective, ``d:`` nodes included.
    """

    tuning: str
    objective: str
    nodes: list[str]

    @property
    def variables(self) -> list[str]:
        """The path without the derivative nodes (``m → u_h → i → i_O → … → v``)."""
        return [n for n in self.nodes if not n.startswith("d:")]

    @property
    def integrations(self) -> int:
        """Number of accumulations crossed."""
        return sum(1 for n in self.nodes if n.startswith("d:"))

    def __str__(self) -> str:
        return " → ".join(self.variables)


def augmented(vg) -> nx.DiGraph:
    """The variable dag of the model elements plus an integration edge ``d:X → X`` per state.

    Nodes owned by control blocks (``emr.ControlBlock``) are left out, and so are the
    energy audit's variables (``bat.loss``: role ``audit``), fed or not: a loss feeding a
    heat source is no step of a power chain.
    """
    control = {name for name, el in vg.graph.elements.items() if isinstance(el, ControlBlock)}

    def owner(node):
        return node.split(":", 1)[-1].split(".", 1)[0]

    h = nx.DiGraph(vg.dag)
    for q in vg.states():
        h.add_edge(f"d:{q}", q, integration=True)
    h.remove_nodes_from([n for n in list(h) if owner(n) in control])
    h.remove_nodes_from([q for q, info in vg.vars.items() if info.role == "audit" and q in h])
    return h


def find_path(vg, tuning: str, objective: str, others: set[str] = frozenset(), h: nx.DiGraph | None = None,
              stops: set[str] = frozenset()):
    """The tuning path from ``tuning`` to ``objective``, or None when there is none.

    Parameters
    ----------
    vg : VariableGraph
        Variables of the plant.
    tuning, objective : str
        Canonical names.
    others : set of str
        The other tuning inputs: relations reading them are avoided when possible.
    h : networkx.DiGraph, optional
        `augmented` graph, when already built.
    stops : set of str
        Other objectives: the path may not pass through them (nor through their
        derivative nodes ``d:…``).
    """
    h = augmented(vg) if h is None else h
    if tuning not in h or objective not in h:
        return None
    if tuning == objective:
        return None
    down = nx.descendants(h, tuning) | {tuning}
    if objective not in down:
        return None
    up = nx.ancestors(h, objective) | {objective}
    keep = down & up
    blocked = {n for o in stops if o != objective for n in (o, f"d:{o}")}
    keep -= blocked
    banned = {n for o in others if o in h for n in h.successors(o)} - {objective}
    for avoid in (banned, set()):
        sub = h.subgraph(keep - avoid)
        if tuning not in sub or objective not in sub or not nx.has_path(sub, tuning, objective):
            continue
        best = None
        for k, path in enumerate(nx.all_simple_paths(sub, tuning, objective)):
            score = (-sum(1 for n in path if n.startswith("d:")), len(path))
            if best is None or score < best[0]:
                best = (score, path)
            if k >= MAX_PATHS:
                break
        if best is not None:
            return TuningPath(tuning, objective, best[1])
    return None


def assign_paths(vg, objectives, tunings, tuning_map=None, *, from_meta=False, names=None, graph="graph",
                 branches=frozenset()):
    """Assign the tuning inputs to the objectives and find their paths.

    A path ends at the first objective it meets: it never passes through another
    objective.  With ``tuning_map`` (``{objective: [inputs]}``) the assignment is the
    caller's.  Otherwise the objectives each input reaches are listed; an input
    reaching one objective only is assigned to it; the others first cover the
    objectives left without an input (a maximum-cardinality matching, so that every
    objective gets one when it can, weighted towards the paths crossing the most
    accumulations), then each goes to the objective it reaches through the most
    accumulations.  An objective still without an input shares the inputs reaching
    it (their references meet on common variables and are weighted).

    Parameters
    ----------
    vg : VariableGraph
        Variables of the plant.
    objectives : sequence of str
        Canonical objectives, in the order given.
    tunings : sequence of str
        Canonical tuning inputs.
    tuning_map : dict of str to list of str, optional
        The caller's assignment, canonical names.
    from_meta : bool
        The tuning inputs are ``meta``'s defaults: those acting on no objective are left out.
    names : dict of str to str, optional
        Canonical objective → the caller's name (for messages).
    graph : str
        Name of the graph (for messages).
    branches : set of str
        Coupling branches the strategy gives a criterion for (``ratio:`` or
        ``reference:``): each one that the tuning input of a path reaches is added as a
        parallel branch of that path (`branch_paths`).

    Returns
    -------
    tunings : list of str
        The tuning inputs kept.
    paths : list of TuningPath
        Objective by objective.

    Raises
    ------
    UnreachableObjectiveError
        An objective no tuning input reaches, or an assigned input that does not reach it.
    InversionError
        A tuning input acting on no objective, paths crossing in opposite directions, an
        objective on the path of another.
    """
    names = dict(names or {})
    h = augmented(vg)
    objs = list(objectives)
    tunings = list(tunings)
    stops = set(objs)
    found: dict[str, list[TuningPath]] = {o: [] for o in objs}

    def name(o):
        return names.get(o, o)

    def path(t, o):
        return find_path(vg, t, o, set(tunings) - {t}, h, stops)

    if tuning_map is not None:
        for o, ins in tuning_map.items():
            for t in ins:
                p = path(t, o)
                if p is None:
                    raise UnreachableObjectiveError(
                        f"tuning input '{t}' of graph '{graph}' does not reach objective '{name(o)}' without "
                        f"passing through another objective (tuning={{'{name(o)}': …}})", objective=o, inputs=list(ins))
                found[o].append(p)
    else:
        reach = {t: {o: p for o in objs if (p := path(t, o)) is not None} for t in tunings}
        if from_meta:
            # default tuning inputs of meta that act on none of the objectives given are left alone
            tunings = [t for t in tunings if reach[t]] or tunings
        for t in tunings:
            if not reach[t]:
                listed = ", ".join(name(o) for o in objs)
                raise InversionError(f"tuning input '{t}' of graph '{graph}' acts on no objective "
                                     f"({listed}) without passing through another objective")
        for t, o in _assignment(tunings, reach, objs).items():
            found[o].append(reach[t][o])
    for o, ps in found.items():
        if ps:
            continue
        ps.extend(p for t in tunings if (p := path(t, o)) is not None)
        if not ps:
            raise UnreachableObjectiveError(
                f"objective '{name(o)}' of graph '{graph}' is reached by no tuning input "
                f"(unreachable from {', '.join(tunings)})", objective=o, inputs=list(tunings))
    paths = [p for o in objs for p in found[o]]
    extra = branch_paths(vg, paths, branches, tunings, h, stops)
    # each parallel branch listed after the path it forks from
    paths = [q for p in paths for q in [p, *(b for b in extra if (b.tuning, b.objective) == (p.tuning, p.objective))]]
    r = path_order(paths)
    if not nx.is_directed_acyclic_graph(r):
        cyc = " → ".join(u for u, _ in nx.find_cycle(r))
        raise InversionError(f"graph '{graph}': the tuning paths cross each other in opposite "
                             f"directions ({cyc}); give fewer tuning inputs per objective")
    for o in objs:
        if r.out_degree(o) if o in r else 0:
            raise InversionError(f"objective '{name(o)}' lies on the tuning path of another "
                                 "objective: control one of them only")
    return tunings, paths


def branch_paths(vg, paths, branches, tunings, h=None, stops=frozenset()) -> list[TuningPath]:
    """The parallel branches of ``paths`` through the coupling branches ``branches``.

    A tuning chain may fork and join again: one machine drives both wheels through a
    differential, and the wheel forces meet on the axle.  A path crosses the axle by
    one wheel only; when the strategy gives the axle's other wheel a criterion, that
    wheel is on the chain too.  For every path variable ``y`` given by a coupling
    relation that a variable ``b`` of ``branches`` enters (``b`` on no path, no
    objective), the tuning path from the path's tuning input to ``b`` (found as
    `find_path` finds any, never through ``y`` or beyond) continued by the path from
    ``y`` on is a path of the same input and objective.  The rules then distribute at
    the coupling joining the branches and weight the references meeting where they
    fork (a differential's ``T_in`` from both wheels).
    """
    h = augmented(vg) if h is None else h
    out: list[TuningPath] = []
    on = {n for p in paths for n in p.nodes}
    todo = list(paths)
    while todo:
        p = todo.pop(0)
        for i, y in enumerate(p.nodes):
            info = vg.vars.get(y)
            if i == 0 or info is None or info.element is None or y.startswith("d:"):
                continue
            if vg.graph.elements[info.element].kind not in (COUPLING_MONO, COUPLING_MULTI):
                continue
            for b in sorted(q for q in h.predecessors(y) if q in branches and q not in on and q not in stops):
                tail = p.nodes[i:]
                q = find_path(vg, p.tuning, b, set(tunings) - {p.tuning}, h, set(stops) | set(tail))
                if q is None:
                    continue
                new = TuningPath(p.tuning, p.objective, q.nodes + tail)
                on.update(new.nodes)
                out.append(new)
                todo.append(new)
    return out


def _assignment(tunings, reach, objs):
    """``{tuning input: objective}``: single reaches, then a matching, then the most accumulations."""
    assign: dict[str, str] = {}
    for t in tunings:
        if len(reach[t]) == 1:
            assign[t] = next(iter(reach[t]))
    covered = set(assign.values())
    free = [t for t in tunings if t not in assign]
    bip = nx.Graph()
    for t in free:
        for o in reach[t]:
            if o not in covered:
                p = reach[t][o]
                # most objectives covered first, then most accumulations inverted, then shortest
                bip.add_edge(("t", t), ("o", o), weight=1000 * p.integrations - len(p.nodes))
    for u, v in nx.max_weight_matching(bip, maxcardinality=True):
        t, o = (u, v) if u[0] == "t" else (v, u)
        assign[t[1]] = o[1]
    for t in free:
        if t not in assign:
            assign[t] = min(reach[t], key=lambda o: (-reach[t][o].integrations, len(reach[t][o].nodes),
                                                     objs.index(o)))
    return {t: assign[t] for t in tunings}


def path_order(paths) -> nx.DiGraph:
    """Union of the paths' variable edges ``argument → output`` (the order the rules are applied in)."""
    r = nx.DiGraph()
    for p in paths:
        v = p.variables
        for a, b in pairwise(v):
            r.add_edge(a, b)
    return r


__all__ = ["MAX_PATHS", "TuningPath", "assign_paths", "augmented", "branch_paths", "find_path", "path_order"]
