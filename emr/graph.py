"""The EMR graph: elements, power links between their ports, and signal feeds.

Build → check → compile → run are separate steps::

    g = Graph("ev")
    g.chain(source, inductor, chopper, ...)   # or g.add(...); g.connect(a.port("out"), b.port("in"))
    g.check()                                 # raises CausalityError listing every problem
    sim = g.compile(dt=1e-4, method="rk4")
    res = sim.run(t_end=30.0, inputs={"chop.m": 0.6})
"""
from __future__ import annotations

import copy
import itertools
from collections.abc import Iterable
from dataclasses import dataclass
from typing import Any

from . import modelfile
from .elements import Element
from .errors import CausalityError, EMRError, LinkError
from .forms import fit_link
from .ports import IN, OUT, PortRef


@dataclass(frozen=True)
class Link:
    """A power link from an ``OUT`` port (upstream) to an ``IN`` port (downstream)."""

    up: PortRef
    down: PortRef

    @property
    def domain(self):
        """Physical domain of the link."""
        return self.up.spec.domain

    def __str__(self) -> str:
        return f"{self.up} → {self.down}"


class Graph:
    """An EMR graph.

    Parameters
    ----------
    name : str
        Name of the graph (used in messages and file names).

    Attributes
    ----------
    elements : dict of str to Element
        Elements by name, in insertion order.
    links : list of Link
        Power links.
    feeds : dict of str to str
        Signal connections ``{"element.input": "element.variable"}``: the input reads the
        variable (a measurement, a reference, a controller's output).
    meta : dict
        Free information models attach (default objectives, tuning inputs, ...).
    derivation : emr.modelfile.Derived or None
        For a graph derived from a plant (a closed loop made by ``inversion.derive_control``):
        the plant and what the derivation was asked, which is what its model file holds
        (`emr.modelfile`); None for a graph built element by element.
    """

    def __init__(self, name: str):
        self.name = name
        self.elements: dict[str, Element] = {}
        self.links: list[Link] = []
        self.feeds: dict[str, str] = {}
        self.meta: dict[str, Any] = {}
        self.derivation: modelfile.Derived | None = None

    def __getstate__(self) -> dict[str, Any]:
        # a graph shipped to another process (a study's workers) runs there; how it was
        # derived only matters to write it, and would ship the whole derivation along
        state = dict(self.__dict__)
        state["derivation"] = None
        return state

    # --- building -------------------------------------------------------------------
    def add(self, *elements: Element) -> Element:
        """Add elements; returns the last one."""
        for el in elements:
            if not isinstance(el, Element):
                raise EMRError(f"graph '{self.name}': {el!r} is not an EMR element")
            known = self.elements.get(el.name)
            if known is not None and known is not el:
                raise EMRError(f"graph '{self.name}' already has an element named '{el.name}'")
            self.elements[el.name] = el
        return elements[-1] if elements else None

    def connect(self, a: PortRef | str, b: PortRef | str) -> Link:
        """Link an ``out`` port to an ``in`` port (either order).

        A port is ``element.port("out")`` or the text ``"element.port"`` naming an element
        of the graph, as model files write links: ``g.connect("gear.out", "shaft.in1")``.

        Raises
        ------
        LinkError
            Unknown element or port (the message lists the elements, or the element's
            ports), domain mismatch, two ports of the same side, a port already linked.
        """
        a, b = self._port_ref(a), self._port_ref(b)
        for ref in (a, b):
            if not isinstance(ref, PortRef):
                raise LinkError(f"graph '{self.name}': connect() takes ports (element.port('name') or "
                                f"'element.port'), got {ref!r}")
            known = self.elements.get(ref.element.name)
            if known is not None and known is not ref.element:
                raise LinkError(f"graph '{self.name}' already has another element named '{ref.element.name}'")
        fit_link(self, a, b)  # a machine linked by its shaft takes its generator form (emr.forms)
        if a.spec.side == IN and b.spec.side == OUT:
            a, b = b, a
        if a.spec.domain != b.spec.domain:
            raise LinkError(f"cannot link port '{a}' ({a.spec.domain}) to port '{b}' ({b.spec.domain}): "
                            "the domains differ")
        if a.spec.side == b.spec.side:
            raise LinkError(f"cannot link port '{a}' to port '{b}': both are '{a.spec.side}' ports "
                            "(a link goes from an 'out' port to an 'in' port)")
        if a.element is b.element:
            raise LinkError(f"cannot link element '{a.element.name}' to itself ('{a}' → '{b}')")
        for ref in (a, b):
            other = self.link_of(ref)
            if other is not None:
                raise LinkError(f"port '{ref}' is already linked ({other})")
        # elements join the graph only once the link is known to be valid
        self.add(a.element, b.element)
        link = Link(a, b)
        self.links.append(link)
        return link

    def _port_ref(self, ref):
        # "gear.out": the port 'out' of the graph's element 'gear'
        if not isinstance(ref, str):
            return ref
        name, dot, port = ref.rpartition(".")
        if not dot or not name or not port:
            raise LinkError(f"graph '{self.name}': port '{ref}': write 'element.port' (e.g. 'gear.out')")
        el = self.elements.get(name)
        if el is None:
            raise LinkError(f"graph '{self.name}': port '{ref}': no element '{name}' in the graph "
                            f"(elements: {', '.join(self.elements) or 'none'}; add it first)")
        if port not in el.ports:
            raise LinkError(f"graph '{self.name}': element '{name}' ({type(el).__name__}) has no port '{port}' "
                            f"(ports: {', '.join(f'{n} ({p.domain}, {p.side})' for n, p in el.ports.items()) or 'none'})")
        return PortRef(el, port)

    def chain(self, *elements: Element) -> Graph:
        """Add elements and link each one's free ``out`` port to the next one's free ``in`` port."""
        self.add(*elements)
        for up, down in itertools.pairwise(elements):
            self.connect(self._free_port(up, OUT), self._free_port(down, IN))
        return self

    def _free_port(self, el: Element, side: str) -> PortRef:
        free = [n for n, p in el.ports.items() if p.side == side and self.link_of(PortRef(el, n)) is None]
        if not free:
            raise LinkError(f"chain(): element '{el.name}' has no free '{side}' port")
        return PortRef(el, free[0])

    def feed(self, target: str, source: str) -> None:
        """Let input ``target`` (``"chop.m"``) read variable ``source`` (``"ctl.m_ref"``)."""
        el, _, local = target.partition(".")
        if el not in self.elements or local not in self.elements[el].inputs:
            raise EMRError(f"graph '{self.name}': '{target}' is no input of any element")
        self.feeds[target] = source

    def remove(self, name: str) -> Element:
        """Remove an element with its links and the feeds that touch it."""
        el = self.element(name)
        del self.elements[name]
        self.links = [ln for ln in self.links if ln.up.element is not el and ln.down.element is not el]
        self.feeds = {k: v for k, v in self.feeds.items()
                      if k.split(".")[0] != name and v.split(".")[0] != name}
        return el

    def replace(self, old: str, new: Element) -> None:
        """Put ``new`` in place of element ``old``, keeping its links on ports of the same name.

        Raises
        ------
        LinkError
            ``new`` lacks a linked port of ``old``, or has it with another domain or side.
        """
        el = self.element(old)
        if not isinstance(new, Element):
            raise EMRError(f"graph '{self.name}': {new!r} is not an EMR element")
        for pname, ln in self.neighbours(old):
            mine = new.ports.get(pname)
            if mine is None:
                raise LinkError(f"cannot replace '{old}' by '{new.name}' ({type(new).__name__}): it has no port "
                                f"'{pname}' for link {ln} (ports: {', '.join(new.ports) or 'none'})")
            was = el.ports[pname]
            if (mine.domain, mine.side) != (was.domain, was.side):
                raise LinkError(f"cannot replace '{old}' by '{new.name}': its port '{pname}' is "
                                f"{mine.domain} {mine.side}, link {ln} needs {was.domain} {was.side}")
        links = []
        for ln in self.links:
            up = PortRef(new, ln.up.name) if ln.up.element is el else ln.up
            down = PortRef(new, ln.down.name) if ln.down.element is el else ln.down
            links.append(Link(up, down))
        # keep the element's place: state order (and so result columns) stays the same
        if new.name != old and new.name in self.elements:
            raise EMRError(f"graph '{self.name}' already has an element named '{new.name}'")
        self.elements = {(new.name if k == old else k): (new if k == old else v) for k, v in self.elements.items()}
        self.links = links
        if new.name != old:
            self.feeds = {_rename(k, old, new.name): _rename(v, old, new.name) for k, v in self.feeds.items()}

    def copy(self, name: str | None = None) -> Graph:
        """A copy sharing the (immutable) elements."""
        g = Graph(name or self.name)
        g.elements = dict(self.elements)
        g.links = list(self.links)
        g.feeds = dict(self.feeds)
        g.meta = copy.deepcopy(self.meta)
        # the copy is the same derived graph until it is changed (`emr.modelfile.Derived.changes`)
        g.derivation = getattr(self, "derivation", None)
        return g

    # --- queries --------------------------------------------------------------------
    def element(self, name: str) -> Element:
        """Element by name."""
        try:
            return self.elements[name]
        except KeyError:
            known = ", ".join(self.elements) or "none"
            raise EMRError(f"graph '{self.name}' has no element '{name}' (elements: {known})") from None

    __getitem__ = element

    def link_of(self, ref: PortRef) -> Link | None:
        """The link at a port, or None."""
        for ln in self.links:
            if (ln.up.element is ref.element and ln.up.name == ref.name) or \
               (ln.down.element is ref.element and ln.down.name == ref.name):
                return ln
        return None

    def neighbours(self, name: str) -> Iterable[tuple[str, Link]]:
        """(port name, link) pairs of element ``name``."""
        el = self.element(name)
        for ln in self.links:
            if ln.up.element is el:
                yield ln.up.name, ln
            elif ln.down.element is el:
                yield ln.down.name, ln

    def variables(self):
        """The variable graph (see `emr.variables.VariableGraph`)."""
        from .variables import VariableGraph
        return VariableGraph(self)

    # --- check / resolve / compile ---------------------------------------------------
    def problems(self) -> list:
        """Every causality problem of the graph, as `emr.check.Problem` objects."""
        from .check import find_problems
        return find_problems(self)

    def check(self) -> Graph:
        """Raise one `CausalityError` listing every problem; return the graph when valid."""
        problems = self.problems()
        if problems:
            raise CausalityError(self.name, problems)
        return self

    def resolve_conflicts(self):
        """Apply the permutation and merging rules; returns ``(graph, report)``.

        See `emr.conflicts.resolve_conflicts`.
        """
        from .conflicts import resolve_conflicts
        return resolve_conflicts(self)

    def compile(self, dt: float | None = None, method: str = "rk4", **options):
        """Check the graph, generate its loop and compile it into a `Simulation` (see `emr.simulation`).

        The loop is compiled here, not at the first run (a relation numba cannot type is a
        `CompileError` naming it), or loaded from the persistent compile cache
        (`emr.cache`; ``cache=False`` turns it off for this graph).

        Raises
        ------
        CompileError
            An option `Simulation` does not know (a typo is not silently ignored).
        """
        import inspect

        from .errors import CompileError
        from .simulation import Simulation

        known = [n for n in inspect.signature(Simulation).parameters if n not in ("graph", "dt", "method")]
        unknown = sorted(set(options) - set(known))
        if unknown:
            raise CompileError(f"graph '{self.name}': compile() has no option {', '.join(map(repr, unknown))} "
                               f"(options: dt, method, {', '.join(known)})")
        return Simulation(self, dt=dt, method=method, **options)

    # --- files ------------------------------------------------------------------------
    def to_dict(self) -> dict[str, Any]:
        """The graph as the content of a model file (see `emr.modelfile`)."""
        return modelfile.to_dict(self)

    def to_json(self, path=None, indent: int | None = 2) -> str:
        """The graph as JSON text (registered types, parameters, links, feeds, meta); written to ``path`` if given.

        Raises
        ------
        emr.modelfile.ModelFileError
            An element or a ``meta`` value of a type that is not registered.
        """
        text = modelfile.dumps(self, indent=indent)
        if path is not None:
            modelfile.save(self, path, text)
        return text

    def save(self, path):
        """Write the graph to a JSON model file, creating its folder; returns the path."""
        return modelfile.save(self, path)

    @classmethod
    def from_dict(cls, data: dict, *, source: str = "<dict>") -> "Graph":
        """A graph from the content of a model file; every problem raised at once (`ModelFileError`)."""
        return modelfile.from_dict(data, cls, source=source)

    @classmethod
    def from_json(cls, text: str, *, source: str = "<string>") -> "Graph":
        """A graph from JSON text; a bad file names its line, element and key (`ModelFileError`).

        Only registered types are built: loading runs no code the text names.
        """
        return modelfile.from_dict(modelfile.parse(text, source=source), cls, source=source, text=text)

    @classmethod
    def load(cls, path) -> "Graph":
        """A graph from a model file (``.json`` or ``.toml``); see `from_json`."""
        data, text = modelfile.read(path)
        return modelfile.from_dict(data, cls, source=str(path), text=text)

    def _repr_svg_(self):
        """The EMR diagram, for notebooks: drawn by the renderer registered as entry point
        ``svg`` of group ``emr.display`` (`diagrams.render_svg`).

        Without a renderer installed, or without the program it needs (Graphviz's ``dot``),
        a warning says so and the notebook shows the text representation; any other
        failure is raised.
        """
        import warnings
        from importlib.metadata import entry_points

        from .errors import ToolNotFoundError

        eps = [ep for ep in entry_points(group="emr.display") if ep.name == "svg"]
        try:
            if not eps:
                raise ImportError("no renderer registered as entry point 'svg' of group 'emr.display'")
            render = eps[0].load()
        except ImportError as exc:
            warnings.warn(f"graph '{self.name}': no diagram ({exc}); install emr with its diagrams package",
                          stacklevel=2)
            return None
        try:
            return render(self)
        except ToolNotFoundError as exc:
            warnings.warn(f"graph '{self.name}': no diagram: {exc}", stacklevel=2)
            return None

    def __repr__(self) -> str:
        return f"Graph({self.name!r}, {len(self.elements)} elements, {len(self.links)} links)"


def _rename(qual: str, old: str, new: str) -> str:
    el, _, rest = qual.partition(".")
    return f"{new}.{rest}" if el == old else qual
