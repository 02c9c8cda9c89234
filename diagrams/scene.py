"""What a diagram shows, read from a graph: pictograms, power links, signals, problems.

The scene is independent of the layout: `diagrams.layout` places it with Graphviz and
`diagrams.render` draws it.  Signals are the graph's feeds, classified by what they
join:

* ``measure`` — a model variable read by a control block (drawn dashed);
* ``tuning`` — a control output driving an input of a model element (a tuning input);
* ``reference`` — a control output read by another control block;
* ``strategy-in`` / ``strategy-out`` — signals into or out of a strategy band.

A block whose kind is drawn as a band (``strategy``) that computes nothing (no internals, states or discrete
states: it passes on the references given at run time, as the reference block of a
derived control does) is a *reference* band, drawn apart from the strategy bands
(`is_reference`).
"""
from __future__ import annotations

import warnings
from dataclasses import dataclass, field

from emr.check import FEED, UNCONNECTED
from emr.elements import MODEL_KINDS, ControlBlock, Element
from emr.kinds import GENERIC, control_kind
from emr.graph import Graph, Link
from emr.ports import IN, OUT

from . import style
from .errors import DiagramError, UnknownKindWarning

MEASURE = "measure"
TUNING = "tuning"
REFERENCE = "reference"
STRATEGY_IN = "strategy-in"
STRATEGY_OUT = "strategy-out"


@dataclass
class Pictogram:
    """One element drawn as a pictogram (any kind but ``strategy``).

    Attributes
    ----------
    name, kind : str
        Element name and EMR kind.
    gid : str
        Graphviz node id.
    width, height : int
        Size of the pictogram's box.
    left, right : list of str
        Port names on each side, top to bottom (power ports of model elements).
    bottom_h : int
        Height of the room under the pictogram (for input arrows no signal feeds); the
        same room is kept above it, so that the pictogram is centred on its node.
    anchor : str or None
        For control blocks: the model element it stands under.
    faulty : bool
        Named by a causality problem.
    """

    name: str
    kind: str
    element: Element
    gid: str
    width: int
    height: int
    left: list[str]
    right: list[str]
    bottom_h: int = 1
    anchor: str | None = None
    faulty: bool = False

    @property
    def level(self) -> str:
        """``"model"`` or ``"control"``."""
        return "control" if isinstance(self.element, ControlBlock) else "model"


@dataclass
class PowerLink:
    """A power link with its action (imposed upstream) and reaction (imposed downstream)."""

    eid: str
    link: Link
    action: str
    reaction: str
    action_var: str
    reaction_var: str
    faulty: bool = False


@dataclass
class Signal:
    """A feed drawn as an arrow from ``src`` to ``dst`` (element names or strategy names)."""

    eid: str
    kind: str
    src: str
    dst: str
    label: str
    target: str
    source: str
    strategy: str | None = None
    faulty: bool = False


@dataclass
class Stub:
    """An input arrow entering ``node`` from below: an input no signal feeds (or a bad feed)."""

    node: str
    input: str
    label: str
    faulty: bool = False


@dataclass
class UnlinkedPort:
    """A power port left without a link (drawn as a red dangling arrow pair)."""

    node: str
    port: str


@dataclass
class Scene:
    """Everything a diagram shows."""

    name: str
    pictograms: dict[str, Pictogram]
    strategies: list[str]
    links: list[PowerLink]
    signals: list[Signal]
    stubs: list[Stub]
    unlinked: list[UnlinkedPort]
    problems: list[str] = field(default_factory=list)
    strategy_faulty: dict[str, bool] = field(default_factory=dict)
    #: the bands of `strategies` that are reference bands (`is_reference`)
    references: set[str] = field(default_factory=set)

    def has_control(self) -> bool:
        """Whether any control block or strategy is drawn."""
        return bool(self.strategies) or any(p.level == "control" for p in self.pictograms.values())


def resolve_graph(graph, control=None) -> Graph:
    """The graph to draw: ``control.graph`` when a control object is given, else ``graph``.

    Raises
    ------
    DiagramError
        ``graph`` is no `emr.Graph`, or ``control`` has no ``graph`` attribute holding one.
    """
    if control is not None:
        inner = getattr(control, "graph", None)
        if not isinstance(inner, Graph):
            raise DiagramError(f"control {type(control).__name__!s} object has no 'graph' attribute holding an "
                               "emr.Graph (pass the result of inversion.derive_control)")
        return inner
    if not isinstance(graph, Graph):
        raise DiagramError(f"render_svg() draws an emr.Graph, got {type(graph).__name__}")
    return graph


def kind_of(el: Element) -> str:
    """The EMR kind of an element, checked against the pictograms this package draws.

    A power-level element has one of the formalism's kinds; a control block any kind its
    layer declares, drawn as that layer registered it (`emr.kinds`): a kind no layer
    registered is drawn as the generic control block, with an `UnknownKindWarning`
    naming it.
    """
    kind = el.kind
    if not isinstance(el, ControlBlock):
        if kind not in MODEL_KINDS:
            raise DiagramError(f"element '{el.name}' has kind {kind!r}, which has no EMR pictogram "
                               f"(known: {', '.join(MODEL_KINDS)}; a control kind belongs to a ControlBlock "
                               "subclass)")
        return kind
    if kind in MODEL_KINDS:
        raise DiagramError(f"element '{el.name}' ({type(el).__name__}) has kind {kind!r}, which does not match "
                           "its class (a ControlBlock is drawn at the control level)")
    if kind != GENERIC and control_kind(kind) is None:
        warnings.warn(f"element '{el.name}' ({type(el).__name__}): control kind '{kind}' is registered by no "
                      f"layer, drawn as a generic control block (declare it with "
                      f"emr.kinds.register_control_kind('{kind}', label, shape=...))", UnknownKindWarning,
                      stacklevel=3)
    return kind


def is_band(el: Element) -> bool:
    """Whether an element is drawn as a band (a strategy), not as a pictogram."""
    return isinstance(el, ControlBlock) and style.control_style(el.kind).shape == "band"


def is_reference(el: Element) -> bool:
    """Whether a strategy-kind block only passes on references (run-time inputs) and decides nothing."""
    return is_band(el) and not (el.internals or el.states or el.discrete)


def build_scene(graph: Graph) -> Scene:
    """Read elements, links, feeds and causality problems of ``graph`` into a `Scene`."""
    problems, problem_lines = _problems(graph)
    bad_elements = {e for p in problems for e in p.elements}
    bad_ports = {q for p in problems for q in p.ports}
    bad_feeds = {p.variables[0] for p in problems if p.kind == FEED and p.variables}

    pictos: dict[str, Pictogram] = {}
    strategies: list[str] = []
    strategy_faulty: dict[str, bool] = {}
    for i, el in enumerate(graph.elements.values()):
        kind = kind_of(el)
        if is_band(el):
            strategies.append(el.name)
            strategy_faulty[el.name] = el.name in bad_elements
            continue
        w, h = _size(kind, el.name)
        left = [n for n, p in el.ports.items() if p.side == IN]
        right = [n for n, p in el.ports.items() if p.side == OUT]
        if kind.startswith("coupling"):
            h = max(h, style.PORT_PITCH * max(len(left), len(right)) + 6)
        pictos[el.name] = Pictogram(el.name, kind, el, f"n{i}", w, h, left, right,
                                    faulty=el.name in bad_elements)
    for p in pictos.values():
        if p.level == "control":
            p.anchor = _anchor(graph, p.element, pictos)

    links = []
    for i, ln in enumerate(graph.links):
        up, down = ln.up, ln.down
        links.append(PowerLink(f"L{i:03d}", ln, up.spec.imposed, down.spec.imposed,
                               f"{up.element.name}.{up.spec.imposed}", f"{down.element.name}.{down.spec.imposed}",
                               faulty=str(up) in bad_ports or str(down) in bad_ports))

    signals, stubs = [], []
    strategy_set = set(strategies)
    for i, (target, source) in enumerate(graph.feeds.items()):
        tel, _, tlocal = target.partition(".")
        sel, _, slocal = source.partition(".")
        if tel not in graph.elements or tlocal not in graph.elements[tel].inputs:
            problem_lines.append(f"bad signal feed: '{target}' (reading '{source}') is no input of any element")
            continue
        if target in bad_feeds or sel not in graph.elements:
            stubs.append(Stub(tel, tlocal, source, faulty=True))
            continue
        t_control = isinstance(graph.elements[tel], ControlBlock)
        s_control = isinstance(graph.elements[sel], ControlBlock)
        strategy = None
        if sel in strategy_set:
            kind, strategy = STRATEGY_OUT, sel
        elif tel in strategy_set:
            kind, strategy = STRATEGY_IN, tel
        elif not t_control:
            kind = TUNING
        elif s_control:
            kind = REFERENCE
        else:
            kind = MEASURE
        if sel == tel and strategy is None:
            stubs.append(Stub(tel, tlocal, slocal))  # a block reading itself: no arrow to route
            continue
        signals.append(Signal(f"S{i:03d}", kind, sel, tel, slocal, target, source, strategy,
                              faulty=sel in bad_elements and tel in bad_elements))
    for el in graph.elements.values():
        if el.name in strategy_set:
            continue
        for k in el.inputs:
            q = f"{el.name}.{k}"
            if q not in graph.feeds:
                stubs.append(Stub(el.name, k, k))
    for stub in stubs:
        if stub.node in pictos:
            pictos[stub.node].bottom_h = style.STUB
    references = {n for n in strategies if is_reference(graph.elements[n])}
    # the reference bands first, nearest the control blocks: their signals then reach the
    # control without running through a strategy band
    strategies.sort(key=lambda n: n not in references)
    unlinked = []
    for p in problems:
        if p.kind == UNCONNECTED:
            for q in p.ports:
                el, _, port = q.partition(".")
                if el in pictos:
                    unlinked.append(UnlinkedPort(el, port))
    return Scene(graph.name, pictos, strategies, links, signals, stubs, unlinked, problem_lines,
                 strategy_faulty, references)


def _size(kind: str, name: str) -> tuple[int, int]:
    """Box of a pictogram, grown so that its name stays legible inside it."""
    w, h = style.SIZES[kind] if kind in style.SIZES else (style.control_style(kind).size or style.CONTROL_SIZE)
    w, h = int(w), int(h)
    need = style.NAME_WIDTH * len(name)
    if kind in ("conversion-mono", "conversion-multi"):
        s = int(min(max(w, need + 10), 60))
        return s, s
    if kind == "source":
        return int(min(max(w, need + 22), 110)), h
    if kind in ("accumulation", "coupling-mono", "coupling-multi"):
        return int(min(max(w, need + 14), 100)), h
    return int(min(max(w, need + 2 * style.SKEW + 12), 130)), h


def _problems(graph):
    try:
        problems = graph.problems()
    except Exception as exc:  # an unchecked graph may break the checker itself: show why, draw anyway
        return [], [f"causality check failed: {type(exc).__name__}: {exc}"]
    return problems, [str(p) for p in problems]


def _anchor(graph: Graph, block: Element, pictos: dict[str, Pictogram]) -> str | None:
    """The model element a control block stands under: the one it inverts, else the first
    model element it reads, else the first it drives."""
    def model(name):
        p = pictos.get(name)
        return p is not None and p.level == "model"

    inv = getattr(block, "inverts", None)
    if inv and model(inv):
        return inv
    for target, source in graph.feeds.items():
        if target.split(".")[0] == block.name and model(source.split(".")[0]):
            return source.split(".")[0]
    for target, source in graph.feeds.items():
        if source.split(".")[0] == block.name and model(target.split(".")[0]):
            return target.split(".")[0]
    return None
