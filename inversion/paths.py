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

**The power chain.**  Inversion walks the chain from the objective back to the tuning
input, element by element, through the links that carry the power: conversions,
accumulations and couplings.  A source is an end of the chain.  A path that enters a
source by the variable it receives and leaves it by the one it imposes (``chop.i_O →
bat.u → chop.u_h``) goes out of the chain and back in through the source's reaction;
with a source whose state sets its voltage (a temperature, a state of charge) the
"most accumulations" rule would even prefer that detour, and the control would try to
heat the battery to drive the motor.  So the nodes of a source are off the power chain
(`off_chain`) except at the ends of a path; a path through them is taken only when no
other reaches the objective, with an `inversion.errors.OffChainPathWarning` naming it.
``avoid=`` keeps any variable off the paths, without fallback.  Each path says why it
was chosen (`TuningPath.why`).
"""
from __future__ import annotations

from dataclasses import dataclass
from itertools import pairwise

import networkx as nx

from emr import ControlBlock
from emr.elements import COUPLING_MONO, COUPLING_MULTI, SOURCE

from .errors import InversionError, OffChainPathWarning, UnreachableObjectiveError
from .warn import warn

#: Simple paths examined per (tuning input, objective) pair before the search stops.
MAX_PATHS = 20000
#: Simple paths examined to say which were refused as off the power chain.
MAX_REFUSED = 2000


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
    why : str
        Why this path was chosen over the others (`find_path`).
    off_chain : tuple of str
        The variables of the path that are off the power chain (empty unless no path on
        the chain reaches the objective).
    """

    tuning: str
    objective: str
    nodes: list[str]
    why: str = ""
    off_chain: tuple[str, ...] = ()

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


def off_chain(vg, h: nx.DiGraph | None = None) -> dict[str, str]:
    """The variables off the power chain, each with the reason: ``{node: reason}``.

    Every variable computed by a source element (its imposed voltage, force or torque,
    its internal states and their derivatives, its internal variables) is off the
    chain: a source ends a chain and a tuning path may start or end there (a source's
    own input, an objective in a source), never cross it.  ``h`` is the `augmented` graph when already built.
    """
    h = augmented(vg) if h is None else h
    out: dict[str, str] = {}
    for n in h:
        info = vg.vars.get(n.split(":", 1)[-1])
        if info is None or info.element is None:
            continue
        el = vg.graph.elements.get(info.element)
        if el is not None and el.kind == SOURCE:
            what = "state" if info.role == "state" else "variable"
            out[n] = f"{what} of source '{el.name}' (its reaction, off the power chain)"
    return out


def _owner(vg, node: str) -> str | None:
    info = vg.vars.get(node.split(":", 1)[-1])
    return info.element if info is not None else None


def find_path(vg, tuning: str, objective: str, others: set[str] = frozenset(), h: nx.DiGraph | None = None,
              stops: set[str] = frozenset(), avoid: set[str] = frozenset(), graph: str = "graph"):
    """The tuning path from ``tuning`` to ``objective``, or None when there is none.

    Among the simple paths on the power chain (no node of `off_chain` but at the ends,
    none of ``avoid``), the one crossing the most accumulations is kept, then the
    shortest; relations reading another tuning input are avoided where a path exists
    without them.  Only when no path on the chain reaches the objective is a path
    through a source taken, with an `OffChainPathWarning`.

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
    avoid : set of str
        Canonical variables no path may cross (states are left out with their
        derivative node).
    graph : str
        Name of the graph (for the warning).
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
    blocked |= {n for q in avoid for n in (q, f"d:{q}")}
    keep -= blocked
    # a path may start in a source (its input) or end at its state (the derivative node included)
    ends = {tuning, objective, f"d:{objective}"}
    # a source owning the tuning input (an engine's throttle) or the objective is an end of this chain
    own = {_owner(vg, tuning), _owner(vg, objective)}
    off = {n: why for n, why in off_chain(vg, h).items() if n in keep and n not in ends and _owner(vg, n) not in own}
    banned = {n for o in others if o in h for n in h.successors(o)} - {objective}
    refused: dict[str, int] = {}
    for tier, avoid_now in enumerate((banned | set(off), set(off), banned, set())):
        sub = h.subgraph(keep - avoid_now)
        if tuning not in sub or objective not in sub or not nx.has_path(sub, tuning, objective):
            continue
        best, count = None, 0
        for k, path in enumerate(nx.all_simple_paths(sub, tuning, objective)):
            count += 1
            score = (-sum(1 for n in path if n.startswith("d:")), len(path))
            if best is None or score < best[0]:
                best = (score, path)
            if k >= MAX_PATHS:
                break
        if best is None:
            continue
        nodes = best[1]
        if tier < 2 and off:
            refused = _refused(h.subgraph(keep), tuning, objective, off)
        crossed = tuple(n for n in nodes if n in off and not n.startswith("d:"))
        p = TuningPath(tuning, objective, nodes, _why(nodes, count, refused, crossed, off, avoid), crossed)
        if crossed:
            warn(f"graph '{graph}': the only tuning path from '{tuning}' to '{objective}' crosses "
                 f"{', '.join(f'{n} ({off[n]})' for n in crossed)}: {p}. The control acts through that "
                 "feedback; check the chain (a source between the tuning input and the objective?) or give "
                 "another tuning input", OffChainPathWarning)
        return p
    return None


def _refused(sub: nx.DiGraph, tuning: str, objective: str, off: dict[str, str]) -> dict[str, int]:
    """``{reason: number of simple paths}`` of the paths through ``off`` nodes (at most `MAX_PATHS` examined)."""
    out: dict[str, int] = {}
    for k, path in enumerate(nx.all_simple_paths(sub, tuning, objective)):
        first = next((n for n in path if n in off), None)
        if first is not None:
            why = off[first].split(" (")[0]
            out[why] = out.get(why, 0) + 1
        if k >= MAX_REFUSED:
            break
    return out


def _why(nodes, count, refused, crossed, off, avoid) -> str:
    """The reason a path was chosen, for `inversion.control.Control.describe`."""
    acc = [n[2:] for n in nodes if n.startswith("d:")]
    crossing = f"{len(acc)} accumulation(s): {', '.join(acc)}" if acc else "no accumulation"
    if count == 1:
        text = f"the only path on the power chain ({crossing})"
    else:
        text = f"crosses the most accumulations, then shortest, of {count} paths on the power chain ({crossing})"
    if crossed:
        text = f"no path on the power chain; this one crosses {', '.join(crossed)} ({crossing})"
    if refused:
        text += "; refused: " + ", ".join(f"{n} path(s) through a {why}" for why, n in sorted(refused.items()))
    if avoid:
        text += f"; avoided as asked: {', '.join(sorted(avoid))}"
    return text


def assign_paths(vg, objectives, tunings, tuning_map=None, *, from_meta=False, names=None, graph="graph",
                 branches=frozenset(), avoid=frozenset()):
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
    avoid : set of str
        Canonical variables no path may cross (``derive_control(avoid=…)``).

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
        return find_path(vg, t, o, set(tunings) - {t}, h, stops, avoid, graph)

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
                kept = f" or through {', '.join(sorted(avoid))} (avoid=)" if avoid else ""
                raise InversionError(f"tuning input '{t}' of graph '{graph}' acts on no objective "
                                     f"({listed}) without passing through another objective{kept}")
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
    extra = branch_paths(vg, paths, branches, tunings, h, stops, avoid)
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


def branch_paths(vg, paths, branches, tunings, h=None, stops=frozenset(), avoid=frozenset()) -> list[TuningPath]:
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
                q = find_path(vg, p.tuning, b, set(tunings) - {p.tuning}, h, set(stops) | set(tail), avoid)
                if q is None:
                    continue
                new = TuningPath(p.tuning, p.objective, q.nodes + tail,
                                 f"parallel branch through '{b}', which the strategy gives a criterion", q.off_chain)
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


def algebraic_descendants(vg, roots) -> set[str]:
    """``roots`` and the link variables depending on them through algebraic relations only."""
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


def path_order(paths) -> nx.DiGraph:
    """Union of the paths' variable edges ``argument → output`` (the order the rules are applied in)."""
    r = nx.DiGraph()
    for p in paths:
        v = p.variables
        for a, b in pairwise(v):
            r.add_edge(a, b)
    return r


__all__ = ["MAX_PATHS", "algebraic_descendants", "MAX_REFUSED", "TuningPath", "assign_paths", "augmented", "branch_paths", "find_path",
           "off_chain", "path_order"]
