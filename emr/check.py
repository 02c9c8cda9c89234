"""Causality check: every problem of a graph, each naming elements, ports and variables.

The rules (``shared/EMR.md``): every port linked; on every link each variable imposed
by exactly one side; no algebraic loop (every dependency cycle passes through an
integration); one relation computing each variable; no conflict of association (two accumulations imposing the same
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
from .relations import producers

UNCONNECTED = "unconnected port"
DOUBLE = "imposed by both sides"
NONE = "imposed by no side"
LOOP = "algebraic loop"
CONFLICT = "conflict of association"
FEED = "bad signal feed"
MISMATCH = "domain mismatch"
PARAMS = "inconsistent parameters"
TWICE = "computed twice"

#: Library accumulations named in the fixes, by (domain, what the accumulation imposes).
STORES = {("electrical", FLOW): "an Inductor", ("electrical", EFFORT): "a Capacitor",
          ("rotation", FLOW): "a ShaftInertia", ("translation", FLOW): "a Chassis",
          ("thermal", EFFORT): "a ThermalCapacity"}
#: Library sources named in the fixes, by (domain, what the source imposes).
SOURCES = {("electrical", EFFORT): "VoltageSource", ("electrical", FLOW): "CurrentSource",
           ("rotation", EFFORT): "TorqueSource", ("rotation", FLOW): "SpeedSource",
           ("translation", EFFORT): "ForceSource", ("thermal", FLOW): "HeatSource"}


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
                                        f"is not linked; fix: link it (g.connect('{el.name}.{pname}', "
                                        f"'other.{'in' if port.side == 'out' else 'out'}')), end the chain there "
                                        "with a source, or remove the element", [el.name], [f"{el.name}.{pname}"]))
    for ln in graph.links:
        a, b = ln.up, ln.down
        if a.spec.domain != b.spec.domain or a.spec.side == b.spec.side:
            # connect() refuses these; a link list edited by hand can still hold one
            problems.append(Problem(MISMATCH, f"link {ln} joins port '{a}' ({a.spec.domain}, {a.spec.side}) and "
                                    f"port '{b}' ({b.spec.domain}, {b.spec.side}); fix: link ports of one domain "
                                    "and an 'out' to an 'in', through a conversion between domains",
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
                f"through the chain {chain} (link {ln}); fix: {conflict_fix(graph, up, down, kind, a.spec.domain)}",
                [up.element, down.element], [str(a), str(b)], [va, vb]))
            continue
        problems.append(Problem(DOUBLE, f"{kind} {q.symbol} [{q.unit}] of link {ln} is imposed by both "
                                f"'{va}' and '{vb}'; fix: {double_fix(ln)}",
                                [a.element.name, b.element.name], [str(a), str(b)], [va, vb]))
        ra, rb = f"{a.element.name}.{a.spec.received}", f"{b.element.name}.{b.spec.received}"
        problems.append(Problem(NONE, f"{other} {qo.symbol} [{qo.unit}] of link {ln} is imposed by no side "
                                f"('{ra}' and '{rb}' both expect it): the same fix as for its {kind} imposed twice",
                                [a.element.name, b.element.name], [str(a), str(b)], [ra, rb]))
    for el in graph.elements.values():
        for message, names in el.graph_problems(graph):
            problems.append(Problem(PARAMS, message, list(names)))
        # one producer a variable, relations added per instance (make_relations) included
        for message in producers(el.relations)[1]:
            var = message.split("'")[1]
            problems.append(Problem(TWICE, f"element '{el.name}' ({type(el).__name__}): {message}; fix: keep one "
                                    "of them (a relation of several outputs, emr.computes, or one per variable)",
                                    [el.name], [], [f"{el.name}.{var}"]))
    vg = graph.variables()
    for target, source in graph.feeds.items():
        if source not in vg.alias:
            problems.append(Problem(FEED, f"input '{target}' reads '{source}', which is no variable of the graph"
                                    + _feed_hint(graph, vg, source) + f"; fix: feed it a variable of the graph "
                                    f"(g.feed('{target}', 'element.variable')) or add the element that computes it",
                                    [target.split(".")[0]], [], [target, source]))
    # a doubly imposed link leaves its received variables unaliased, so they form no false cycle:
    # loops elsewhere are still reported in the same error
    for loop in vg.algebraic_loops():
        els = sorted({v.split(".")[0] for v in loop})
        problems.append(Problem(LOOP, " → ".join(loop) + " (no integration breaks it; elements "
                                + ", ".join(els) + "); fix: put an accumulation on the loop (an inductor or "
                                "a capacitor between two of its elements: its state breaks the cycle)", els, [], loop))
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


def _store(domain, imposes: str) -> str:
    # an accumulation that imposes ``imposes``: the library's, or said in words
    q = domain.effort if imposes == EFFORT else domain.flow
    return STORES.get((domain.name, imposes), f"an accumulation that imposes {q.symbol} [{q.unit}]")


def _source(domain, imposes: str) -> str:
    q = domain.effort if imposes == EFFORT else domain.flow
    name = SOURCES.get((domain.name, imposes))
    return f"a source that imposes {q.symbol}" + (f" ({name})" if name else "")


def double_fix(link) -> str:
    """What to change where both sides of ``link`` impose the same variable (no conflict of
    association: at most one side is an accumulation).

    One side must receive what the other imposes.  An accumulation that imposes the other
    variable of the pair, put between the two, receives the variable from both (a voltage
    source and a capacitor both impose :math:`u`: an inductor between them receives both
    voltages and imposes the current, :math:`L\\,di/dt = u_{src} - u_C - R\\,i`); or one of
    the two becomes an element of the other causality.

    Examples
    --------
    >>> import emr
    >>> from emr.library import Capacitor, ResistiveLoad, VoltageSource
    >>> g = emr.Graph("vc").chain(VoltageSource("bat", voltage=10.0, resistance=0.1),
    ...                           Capacitor("C", capacitance=1e-3), ResistiveLoad("R", resistance=2.0))
    >>> print(double_fix(g.links[0]))
    put an Inductor between 'bat' and 'C' (it receives u from both and imposes i; its series resistance can take the source's 0.1 Ω), or make 'bat' a source that imposes i (CurrentSource)
    """
    a, b = link.up, link.down
    d = a.spec.domain
    kind = a.spec.imposes
    other = FLOW if kind == EFFORT else EFFORT
    q, qo = (d.effort, d.flow) if kind == EFFORT else (d.flow, d.effort)
    ea, eb = a.element, b.element
    between = f"put {_store(d, other)} between '{ea.name}' and '{eb.name}' (it receives {q.symbol} from both " \
              f"and imposes {qo.symbol}"
    kinds = {ea.kind, eb.kind}
    if kinds == {"source", ACCUMULATION}:
        src = ea if ea.kind == "source" else eb
        r = getattr(src.params, "resistance", 0.0) if "resistance" in type(src.params).model_fields else 0.0
        # a resistance inside the source does not change what it imposes (u = E - R i is
        # still a voltage): it can move into the inductor put between, as its series resistance
        carry = f"; its series resistance can take the source's {r:g} Ω" if r and other == FLOW \
            and d.name == "electrical" else ""
        return f"{between}{carry}), or make '{src.name}' {_source(d, other)}"
    if kinds == {"source"}:
        return f"{between}), or replace one of them by {_source(d, other)}"
    rigid = [e for e in (ea, eb) if e.kind in (CONVERSION_MONO, CONVERSION_MULTI, COUPLING_MONO, COUPLING_MULTI)]
    if rigid:
        names = " and ".join(f"'{e.name}' ({type(e).__name__})" for e in rigid)
        return (f"{names} has no causal form that receives {q.symbol} here (its other links decide its "
                f"causality): {between}), or change what the elements beyond it impose")
    return f"{between}), or give one side an element that imposes {qo.symbol}"


def conflict_fix(graph, up: Tie, down: Tie, imposes: str, domain) -> str:
    """What to change for a conflict of association between the accumulations ``up`` and
    ``down`` that both impose ``imposes`` (`emr.conflicts`).

    Either they are merged into one equivalent accumulation (``Graph.resolve_conflicts()``:
    :math:`c_{eq} = c_B + c_A k^2`, when both declare a coefficient and the tie a constant
    ratio), or an accumulation imposing the other variable of the pair goes between them
    (two inductors in series: a capacitor between them), so that each keeps its own state.
    """
    other = FLOW if imposes == EFFORT else EFFORT
    q = domain.effort if imposes == EFFORT else domain.flow
    between = (f"put {_store(domain, other)} between '{up.element}' and '{down.element}' so that each imposes "
               f"its own {q.symbol}")
    obstacle = merge_obstacle(graph, up, down)
    if obstacle is None:
        return (f"merge them into one equivalent accumulation (Graph.resolve_conflicts() does it, keeping their "
                f"stored energy), or {between}")
    return f"Graph.resolve_conflicts() cannot merge them ({obstacle}): merge them by hand, or {between}"


def merge_roles(up, down):
    """``(removed, kept)``: which of the tied accumulations ``up``, ``down`` the merging removes, or None."""
    # the accumulation removed is the one at the doubly imposed link: its neighbour then
    # joins the element across that link, whose causality fits (it imposes what the removed
    # accumulation imposed).  One behind a conversion would leave that conversion facing
    # a neighbour that imposes the same variable as itself.
    if len(up.chain) == 1:
        return up, down
    if len(down.chain) == 1:
        return down, up
    return None


def merge_obstacle(g, up, down) -> str | None:
    """Why the merging rule cannot merge the tied accumulations ``up`` and ``down``, or None.

    The rule needs one of them at the doubly imposed link, a storage coefficient on both,
    a constant ratio along the tie, and a damping parameter on the kept one to carry the
    removed one's damping.
    """
    chain = tuple(list(reversed(up.chain)) + down.chain)
    roles = merge_roles(up, down)
    if roles is None:
        return (f"'{up.element}' and '{down.element}' both sit behind conversions ({' – '.join(chain)}): "
                "merging one would need the causality of a conversion reversed")
    rem, keep = roles
    a, b = g.element(rem.element), g.element(keep.element)
    for el in (a, b):
        if el.coefficient is None:
            return f"'{el.name}' ({type(el).__name__}) declares no storage coefficient"
    if rem.gain is None or keep.gain is None or rem.gain == 0 or keep.gain == 0:
        return (f"the tie between '{up.element}' and '{down.element}' has no constant ratio (a conversion "
                "declares no tie_gain)")
    da = getattr(a.params, a.damping) if a.damping else 0.0
    if da and not b.damping:
        return (f"'{a.name}' has damping {a.damping} = {da:g} but '{b.name}' ({type(b).__name__}) declares "
                "no damping parameter to carry it")
    return None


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
