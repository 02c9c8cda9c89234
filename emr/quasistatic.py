"""Time-scale separation: fast states replaced by their quasi-static values.

An accumulation far faster than the horizon of a study (the double layer of a fuel-cell
stack settles in about a millisecond, a driving day lasts hours) limits the step of an
explicit integrator without changing what the study measures.  The EMR's own answer is
to treat it as static: its state :math:`x` takes the value where its derivative vanishes,

.. math:: \\dot x = f(x, u) = 0 \\quad\\Longrightarrow\\quad x = g(u),

so the state becomes an internal variable computed by :math:`g`.  An element declares
the closed form where it has one, in the class attribute ``quasi_static``:
``{state: name of a static relation computing g}``, for instance
``quasi_static = {"v_act": "v_act_steady"}`` with ``v_act_steady(p, i)``.  The relation
reads variables of the element as any other relation does; `quasi_static` checks that it
does not read the state itself (the value would not be explicit).

`quasi_static` returns a copy of a graph in which the chosen states of the elements that
declare them are replaced; the element keeps its name, parameters, ports and every other
relation, so results keep their columns (the state is logged as the internal it has
become).  Energy: the replaced element stores nothing (its storage relation is dropped),
which is what a static element does; the audit of the original keeps the difference,
at most the energy the fast state stored.

A controlled accumulation has no static value of its own: with its loop it sits at its
reference.  `static_loops` treats the pair (accumulation, controller) as static together
— the accumulation at its reference, the controller at its static inverse — for the
controllers that declare their loop (`emr.ControlBlock.loop`); `fast_loops` picks those
settling faster than a given time.
"""
from __future__ import annotations

import dataclasses
import inspect
import math
from collections.abc import Iterable

from .cache import LRU
from .elements import ACCUMULATION, ControlBlock, Element, MonoConversion
from .errors import EMRError
from .graph import Graph
from .ports import Var


def declared(graph: Graph) -> dict[str, tuple[str, ...]]:
    """``{element: states}`` of the elements of ``graph`` that declare quasi-static values."""
    out = {}
    for name, el in graph.elements.items():
        qs = getattr(type(el), "quasi_static", None) or {}
        states = tuple(s for s in qs if s in el.states)
        if states:
            out[name] = states
    return out


def _select(graph: Graph, states) -> dict[str, tuple[str, ...]]:
    avail = declared(graph)
    if states is None:
        return avail
    chosen: dict[str, list[str]] = {}
    problems = []
    for q in states:
        el, _, local = str(q).partition(".")
        if el not in graph.elements:
            problems.append(f"'{q}': graph '{graph.name}' has no element '{el}'")
        elif local not in graph.elements[el].states:
            problems.append(f"'{q}': '{local}' is no state of element '{el}' "
                            f"(states: {', '.join(graph.elements[el].states) or 'none'})")
        elif local not in avail.get(el, ()):
            problems.append(f"'{q}': element '{el}' ({type(graph.elements[el]).__name__}) declares no "
                            "quasi-static value for it (class attribute 'quasi_static')")
        else:
            chosen.setdefault(el, []).append(local)
    if problems:
        raise EMRError("quasi_static: " + "; ".join(problems))
    return {k: tuple(v) for k, v in chosen.items()}


#: The classes made for a request, the least recently used dropped beyond the bound (one
#: made again has the same relations, so compiled loops are still reused).
_CLASSES = LRU("emr.quasistatic.classes", 256)


def _kind_base(cls) -> type:
    # the framework's class of the element's kind (Accumulation, ControlBlock, ...)
    for klass in cls.__mro__:
        if klass.__module__ == Element.__module__ and issubclass(klass, Element):
            return klass
    raise EMRError(f"{cls.__name__} derives from no EMR element class")  # pragma: no cover


def _own_namespace(cls) -> dict:
    # the class attributes of cls and its bases below the framework's kind class (library
    # classes included: the new class gathers its relations anew from this namespace)
    base = _kind_base(cls)
    ns: dict = {}
    for klass in reversed(cls.__mro__):
        if klass in base.__mro__:
            continue
        for attr, value in vars(klass).items():
            if attr not in ("__dict__", "__weakref__"):
                ns[attr] = value
    return ns


def quasi_static_class(cls: type, states: tuple[str, ...]) -> type:
    """The class of ``cls`` with ``states`` computed by their declared quasi-static relations.

    Cached: the same class for the same request, so that compiled loops are reused.
    """
    key = (cls, tuple(sorted(states)))
    known = _CLASSES.get(key)
    if known is not None:
        return known
    qs = getattr(cls, "quasi_static", None) or {}
    base = _kind_base(cls)
    ns = _own_namespace(cls)
    new_states = {k: v for k, v in cls.states.items() if k not in states}
    new_internals = dict(cls.internals)
    for s in states:
        rel_name = qs[s]
        rel = getattr(cls, rel_name, None)
        if rel is None or not callable(rel):
            raise EMRError(f"quasi_static: {cls.__name__}.quasi_static names '{rel_name}' for state '{s}', "
                           "which is no static relation of the class")
        args = list(inspect.signature(rel).parameters)[1:]
        if s in args:
            raise EMRError(f"quasi_static: {cls.__name__}.{rel_name} reads '{s}' itself: the quasi-static "
                           "value must be explicit")
        new_internals[s] = cls.states[s]
        ns[s] = staticmethod(rel)
        ns.pop(f"d_{s}", None)
    # a static element stores no energy
    ns.pop("stored", None)
    ns["states"] = new_states
    ns["internals"] = new_internals
    ns["quasi_static"] = {k: v for k, v in qs.items() if k not in states}
    ns["__doc__"] = f"{cls.__name__} with {', '.join(states)} quasi-static (`emr.quasistatic`).\n\n" \
                    + (cls.__doc__ or "")
    ns["__qualname__"] = f"{cls.__name__}QuasiStatic"
    new = type(f"{cls.__name__}QuasiStatic", (base,), ns)
    _CLASSES[key] = new
    return new


def _shallow_copy(graph: Graph, name: str | None) -> Graph:
    # the elements are immutable and shared, meta is the caller's (a closed loop's meta
    # holds its derived control, which need not be deep-copied)
    g = Graph(name or graph.name)
    g.elements = dict(graph.elements)
    g.links = list(graph.links)
    g.feeds = dict(graph.feeds)
    g.meta = dict(graph.meta)
    return g


def quasi_static(graph: Graph, states: Iterable[str] | None = None, *, name: str | None = None) -> Graph:
    """A copy of ``graph`` whose fast states take their quasi-static values.

    Parameters
    ----------
    graph : Graph
        The graph (unchanged).
    states : iterable of str, optional
        ``"element.state"`` names; every state that an element declares (`declared`) by
        default.  A name no element declares is an error naming it.
    name : str, optional
        Name of the new graph (the old one by default).

    Returns
    -------
    Graph
        The copy; ``meta["quasi_static"]`` lists the replaced states.
    """
    chosen = _select(graph, states)
    g = _shallow_copy(graph, name)
    for el_name, locals_ in chosen.items():
        el = g.elements[el_name]
        cls = quasi_static_class(type(el), locals_)
        g.replace(el_name, cls(el_name, **el.params.model_dump()))
    g.meta["quasi_static"] = [f"{e}.{s}" for e, ss in chosen.items() for s in ss]
    return g


# --- controlled accumulations: the loop as a whole is static -----------------------------
def _generated(source: str, fname: str, label: str):
    from .jit import define_functions
    return staticmethod(define_functions(source, [fname], {}, label)[fname])


def _zero(p):
    return 0.0


def static_accumulation_class(cls: type, state: str) -> type:
    """The class of accumulation ``cls`` made static under its loop: a conversion imposing
    ``state = <state>_set`` on both its ports (the set value is an input).

    Its other relations (losses) are kept; it stores nothing.  Cached.
    """
    key = ("accumulation", cls, state)
    known = _CLASSES.get(key)
    if known is not None:
        return known
    ns = _own_namespace(cls)
    for attr in (f"d_{state}", "stored", "initial_state", "coefficient", "damping", "quasi_static"):
        ns.pop(attr, None)
    info = cls.states[state]
    setp = f"{state}_set"
    ns["states"] = {k: v for k, v in cls.states.items() if k != state}
    ns["inputs"] = {**cls.inputs, setp: Var(info.unit, f"{info.description}, set by its static loop")}
    # a conversion imposes one variable a port: the first port keeps the state's name, the
    # others impose a copy named after them (i_out)
    ports, names = {}, []
    for pname, port in cls.ports.items():
        if port.imposed == state and names:
            local = f"{state}_{pname}"
            field = "flow" if port.flow == state else "effort"
            ports[pname] = dataclasses.replace(port, **{field: local})
            names.append(local)
        else:
            ports[pname] = port
            if port.imposed == state:
                names.append(state)
    ns["ports"] = ports
    ns["internals"] = dict(cls.internals)
    for local in names:
        ns[local] = _generated(f"def {local}(p, {setp}):\n    return {setp}\n", local,
                               f"emr-static {cls.__name__}.{local}")
    ns["__doc__"] = (f"{cls.__name__} static under its control loop (`emr.quasistatic.static_loops`): "
                     f"{state} = {setp}.\n\n" + (cls.__doc__ or ""))
    ns["__qualname__"] = ns["__name__"] = f"{cls.__name__}Static"
    new = type(f"{cls.__name__}Static", (MonoConversion,), ns)
    _CLASSES[key] = new
    return new


def static_controller_class(cls: type) -> type:
    """The class of controller block ``cls`` (declaring `ControlBlock.loop`) at its static loop.

    Its ``zero`` states are constants 0, and it holds its reference one step in the
    discrete state ``ref_held`` (updated every step), the value its accumulation takes.
    Cached.
    """
    key = ("controller", cls)
    known = _CLASSES.get(key)
    if known is not None:
        return known
    loop = cls.loop
    ns = _own_namespace(cls)
    zero = tuple(loop["zero"])
    for z in zero:
        ns.pop(f"d_{z}", None)
        ns[z] = staticmethod(_zero)
    ref = loop["reference"]
    unit = cls.inputs[ref].unit
    ns["states"] = {k: v for k, v in cls.states.items() if k not in zero}
    ns["internals"] = {**cls.internals, **{z: Var(cls.states[z].unit, f"{cls.states[z].description}, "
                                                                     "zero at the static loop") for z in zero}}
    ns["discrete"] = {**cls.discrete, "ref_held": Var(unit, "reference held one step: the value of the "
                                                            "controlled state at the static loop")}
    ns["next_ref_held"] = _generated(f"def next_ref_held(p, {ref}):\n    return {ref}\n", "next_ref_held",
                                     f"emr-static {cls.__name__}.ref_held")
    ns["loop"] = None
    ns["sample_time"] = 0.0
    ns["__doc__"] = f"{cls.__name__} at its static loop (`emr.quasistatic.static_loops`).\n\n" + (cls.__doc__ or "")
    ns["__qualname__"] = ns["__name__"] = f"{cls.__name__}Static"
    new = type(f"{cls.__name__}Static", (_kind_base(cls),), ns)
    _CLASSES[key] = new
    return new


def fast_loops(graph: Graph, faster_than: float) -> list[str]:
    """The accumulations of ``graph`` whose controller declares a loop settling in less than
    ``faster_than`` seconds (`ControlBlock.loop`), in graph order."""
    out = []
    for el in graph.elements.values():
        loop = type(el).loop if isinstance(el, ControlBlock) else None
        if loop and loop.get("settling_s", math.inf) < faster_than:
            acc = loop["state"].partition(".")[0]
            if acc not in out:
                out.append(acc)
    return out


def static_loops(graph: Graph, accumulations: Iterable[str] | None = None, *, faster_than: float | None = None,
                 name: str | None = None) -> Graph:
    """A copy of a closed-loop ``graph`` whose controlled accumulations are static with their loops.

    The time-scale separation of a closed loop: an accumulation whose controller settles
    far faster than the horizon (the current loop of a converter, 20 ms, in a driving
    day) is at its reference, and the controller outputs the static inverse,

    .. math:: x = x_{ref}, \\qquad a_{ref} = f^{-1}(0;\\ w, x_{ref}),

    which is what the controller computes at zero error with its integral at zero
    (`ControlBlock.loop` declares which states vanish).  The accumulation becomes a
    conversion imposing :math:`x` on both its links (`static_accumulation_class`), the
    controller reads its reference as its measurement (`static_controller_class`).  The
    reference reaches the accumulation one step late (the controller's ``ref_held``):
    other blocks read :math:`x` (an estimator of the converter ratio does), and at the
    same step the reference depends on them — an algebraic loop the hold breaks.  A
    controller whose output is at its limit cannot hold its loop static: the energy
    balance of the static elements shows the difference (a leg of the truck's transport
    system checks its bus's).

    Parameters
    ----------
    graph : Graph
        A closed loop whose controller blocks declare their loops (the PI controllers
        `inversion` derives do).
    accumulations : iterable of str, optional
        Names of the accumulations to make static.
    faster_than : float, optional
        Instead of ``accumulations``: every accumulation whose loop settles in less
        than this [s] (`fast_loops`), the separation of time scales read off the graph.
    name : str, optional
        Name of the new graph (the old one by default).

    Returns
    -------
    Graph
        The copy; ``meta["static_loops"]`` lists the accumulations.

    Raises
    ------
    EMRError
        Naming every accumulation that is none, has not exactly one state, or has no
        controller declaring its loop (with its reference and measurement fed).
    """
    if (accumulations is None) == (faster_than is None):
        raise EMRError("static_loops: give the accumulations or faster_than (one of them)")
    if accumulations is None:
        accumulations = fast_loops(graph, float(faster_than))
    controllers = {type(el).loop["state"]: el for el in graph.elements.values()
                   if isinstance(el, ControlBlock) and type(el).loop}
    problems, plan = [], []
    for acc in accumulations:
        el = graph.elements.get(acc)
        if el is None:
            problems.append(f"'{acc}': graph '{graph.name}' has no element '{acc}'")
            continue
        if el.kind != ACCUMULATION or len(el.states) != 1:
            problems.append(f"'{acc}' ({type(el).__name__}) is no accumulation of one state")
            continue
        state = next(iter(el.states))
        ctl = controllers.get(f"{acc}.{state}")
        if ctl is None:
            problems.append(f"'{acc}': no controller block declaring its loop (ControlBlock.loop) controls "
                            f"'{acc}.{state}'")
            continue
        loop = type(ctl).loop
        ref = graph.feeds.get(f"{ctl.name}.{loop['reference']}")
        meas = graph.feeds.get(f"{ctl.name}.{loop['measure']}")
        if ref is None or meas != f"{acc}.{state}":
            problems.append(f"'{acc}': controller '{ctl.name}' has no reference fed, or does not measure "
                            f"'{acc}.{state}'")
            continue
        plan.append((el, state, ctl, loop, ref))
    if problems:
        raise EMRError("static_loops: " + "; ".join(problems))
    g = _shallow_copy(graph, name)
    for el, state, ctl, loop, ref in plan:
        x0 = float(el.initial_state()[state])
        new_el = static_accumulation_class(type(el), state)(el.name, **el.params.model_dump())
        new_ctl = static_controller_class(type(ctl))(ctl.name, inverts=ctl.inverts, **ctl.params.model_dump())
        held = new_ctl.discrete["ref_held"]
        new_ctl.discrete["ref_held"] = Var(held.unit, held.description, x0)
        g.replace(el.name, new_el)
        g.replace(ctl.name, new_ctl)
        g.feeds[f"{ctl.name}.{loop['measure']}"] = ref
        g.feeds[f"{el.name}.{state}_set"] = f"{ctl.name}.ref_held"
    g.meta["static_loops"] = [el.name for el, *_ in plan]
    return g


__all__ = ["declared", "fast_loops", "quasi_static", "quasi_static_class", "static_accumulation_class", "static_controller_class",
           "static_loops"]
