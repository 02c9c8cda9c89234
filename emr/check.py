"""Causality check: every problem of a graph, each naming elements, ports and variables.

The rules (``shared/EMR.md``): every port linked; on every link each variable imposed
by exactly one side; no algebraic loop (every dependency cycle passes through an
integration); no conflict of association (two accumulations imposing the same
variable, or variables rigidly tied through conversions and couplings).  An element
may also report parameters that disagree with a neighbour's (`Element.graph_problems`:
a PMSM and its windings' inductances).
"""
from __future__ import annotations

from dataclasses import dataclass, field

from .elements import (
    ACCUMULATION,
    CONVERSION_MONO,
    CONVERSION_MULTI,
    COUPLING_MONO,
    COUPLING_MULTI,
)
from .forms import describe, resolve
from .ports import EFFORT, FLOW, IN, PortRef

UNCONNECTED = "unconnected port"
DOUBLE = "imposed by both sides"
NONE = "imposed by no side"
LOOP = "algebraic loop"
CONFLICT = "conflict of association"
FEED = "bad signal feed"
MISMATCH = "domain mismatch"
PARAMS = "inconsistent parameters"


@dataclass
class Problem:
    """One causality problem."""

    kind: str
    message: str
    elements: list[str] = field(default_factory=list)
    ports: list[str] = field(default_factory=list)
    variables: list[str] = field(default_factory=list)

    def __str__(self) -> str:
        return f"{self.kind}: {self.message}"


@dataclass
class Tie:
    """An accumulation reached from a link through rigid conversions.

    ``gain`` is the ratio of the link's variable to the accumulation's state.
    """

    element: str
    chain: list[str]
    gain: float | None
    port: PortRef  # the accumulation's own port that faces the chain


def find_problems(graph) -> list[Problem]:
    """Collect every causality problem of ``graph`` (nothing is raised here).

    The conversions first take the causal forms their neighbours allow (`emr.forms.resolve`).
    """
    resolve(graph)
    problems: list[Problem] = []
    for el in graph.elements.values():
        for pname in el.ports:
            if graph.link_of(PortRef(el, pname)) is None:
                port = el.ports[pname]
                problems.append(Problem(UNCONNECTED, f"port '{el.name}.{pname}' ({port.domain}, {port.side}) "
                                        "is not linked", [el.name], [f"{el.name}.{pname}"]))
    for ln in graph.links:
        a, b = ln.up, ln.down
        if a.spec.domain != b.spec.domain or a.spec.side == b.spec.side:
            # connect() refuses these; a link list edited by hand can still hold one
            problems.append(Problem(MISMATCH, f"link {ln} joins port '{a}' ({a.spec.domain}, {a.spec.side}) and "
                                    f"port '{b}' ({b.spec.domain}, {b.spec.side})",
                                    [a.element.name, b.element.name], [str(a), str(b)]))
            continue
        if a.spec.imposes != b.spec.imposes:
            continue
        kind = a.spec.imposes
        other = FLOW if kind == EFFORT else EFFORT
        q = a.spec.domain.effort if kind == EFFORT else a.spec.domain.flow
        qo = a.spec.domain.flow if kind == EFFORT else a.spec.domain.effort
        va, vb = f"{a.element.name}.{a.spec.imposed}", f"{b.element.name}.{b.spec.imposed}"
        conflict = association_conflict(graph, ln)
        if conflict is not None:
            up, down = conflict
            chain = " – ".join(list(reversed(up.chain)) + down.chain)
            problems.append(Problem(
                CONFLICT,
                f"accumulations '{up.element}' and '{down.element}' both impose {q.symbol} [{q.unit}] "
                f"through the chain {chain} (link {ln}); resolve by permutation/merging "
                "(Graph.resolve_conflicts)",
                [up.element, down.element], [str(a), str(b)], [va, vb]))
            continue
        problems.append(Problem(DOUBLE, f"{kind} {q.symbol} [{q.unit}] of link {ln} is imposed by both "
                                f"'{va}' and '{vb}'", [a.element.name, b.element.name], [str(a), str(b)], [va, vb]))
        ra, rb = f"{a.element.name}.{a.spec.received}", f"{b.element.name}.{b.spec.received}"
        problems.append(Problem(NONE, f"{other} {qo.symbol} [{qo.unit}] of link {ln} is imposed by no side "
                                f"('{ra}' and '{rb}' both expect it)", [a.element.name, b.element.name],
                                [str(a), str(b)], [ra, rb]))
    for el in graph.elements.values():
        for message, names in el.graph_problems(graph):
            problems.append(Problem(PARAMS, message, list(names)))
    vg = graph.variables()
    for target, source in graph.feeds.items():
        if source not in vg.alias:
            problems.append(Problem(FEED, f"input '{target}' reads '{source}', which is no variable of the graph"
                                    + _feed_hint(graph, vg, source), [target.split(".")[0]], [], [target, source]))
    # a doubly imposed link leaves its received variables unaliased, so they form no false cycle:
    # loops elsewhere are still reported in the same error
    for loop in vg.algebraic_loops():
        els = sorted({v.split(".")[0] for v in loop})
        problems.append(Problem(LOOP, " → ".join(loop) + " (no integration breaks it; elements "
                                + ", ".join(els) + ")", els, [], loop))
    return problems


def _feed_hint(graph, vg, source: str) -> str:
    # name the element read from and what it has: a loss asked of an element without a
    # loss relation says which audit variables (and other variables) it does have
    name, _, local = source.partition(".")
    el = graph.elements.get(name)
    if el is None:
        return f" (no element '{name}')"
    own = [q.split(".", 1)[1] for q, info in vg.vars.items() if info.element == name and info.role != "fed"]
    audit = [x for x in ("loss", "supplied", "stored") if x in own]
    if local in ("loss", "supplied", "stored"):
        has = (f"its audit variables are {', '.join(audit)}" if audit else "it has no audit relation")
        return (f": element '{name}' ({type(el).__name__}) has no '{local}' relation, {has} "
                f"(its variables: {', '.join(own) or 'none'})")
    return f": element '{name}' ({type(el).__name__}) has the variables {', '.join(own) or 'none'}"


def report(graph) -> str:
    """The check as text: every problem, or ``ok``, then the causal form of each re-oriented element.

    Examples
    --------
    >>> from emr import Graph
    >>> from emr.library import VoltageSource, Chopper, Inductor, TorqueLoad, DCMachine, ShaftInertia
    >>> g = Graph("drive").chain(VoltageSource("bat", voltage=48.0), Chopper("chop"),
    ...                          Inductor("L", inductance=1e-3), DCMachine("mot", k=0.1),
    ...                          ShaftInertia("J", inertia=0.01), TorqueLoad("load"))
    >>> print(report(g))
    graph 'drive': ok
    form of 'chop' (Chopper): mirrored form — in imposes i_O, out imposes u_h
    """
    problems = find_problems(graph)
    lines = [f"graph '{graph.name}': " + ("ok" if not problems else f"{len(problems)} problem(s)")]
    lines += [f"  {p}" for p in problems]
    lines += [f"form of {line}" for line in describe(graph)]
    return "\n".join(lines)


def association_conflict(graph, link) -> tuple[Tie, Tie] | None:
    """The accumulations tied on both sides of a doubly imposed link, if any."""
    ups = tied_accumulations(graph, link.up, link)
    downs = tied_accumulations(graph, link.down, link)
    if ups and downs:
        return ups[0], downs[0]
    return None


def tied_accumulations(graph, entry: PortRef, link, _depth: int = 0) -> list[Tie]:
    """Accumulations whose state rigidly sets the variable imposed at port ``entry``.

    Walks through conversions (``tie_gain``: variable on the ``in`` port over the one on
    the ``out`` port) and parallel couplings (gain 1) that pass the variable on.
    """
    el = entry.element
    if el.kind == ACCUMULATION:
        return [Tie(el.name, [el.name], 1.0, entry)]
    if _depth > 50 or el.kind not in (CONVERSION_MONO, CONVERSION_MULTI, COUPLING_MONO, COUPLING_MULTI):
        return []
    imposed = entry.spec.imposed
    rel = el.relations.get(imposed)
    if rel is None:
        return []
    received_by_port = {p.received: n for n, p in el.ports.items() if n != entry.name}
    args = [a for a in el.relation_args(imposed) if a in received_by_port]
    if len(args) != 1:
        return []  # a sum or a function of several links is no rigid tie
    far_name = received_by_port[args[0]]
    far = PortRef(el, far_name)
    far_link = graph.link_of(far)
    if far_link is None:
        return []
    nxt = far_link.down if far_link.up.element is el else far_link.up
    gain_fn = el.tie()
    if gain_fn is None:
        g = None
    else:
        g_in_out = float(gain_fn(el.params.as_tuple()))
        g = g_in_out if entry.spec.side == IN else (1.0 / g_in_out if g_in_out else None)
    out = []
    for tie in tied_accumulations(graph, nxt, far_link, _depth + 1):
        gain = None if g is None or tie.gain is None else g * tie.gain
        out.append(Tie(tie.element, [el.name] + tie.chain, gain, tie.port))
    return out
