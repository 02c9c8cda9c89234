"""Resolution of a derivation request against the graph: each step a pure function.

`resolve` checks the graph, then resolves the request step by step — objectives,
tuning inputs, controllers, limits, strategy and what it supplies, measured and
compensated variables, the variables read through a hold, the tuning paths — each
step a function of the request and the variable graph returning its value, and
returns them together as one frozen `inversion.resolve.Derivation`.  A wrong name
is refused with a message naming it and, where it helps, what the graph offers.

Examples
--------
>>> from emr.examples import ev_demo
>>> d = resolve(ev_demo(), objectives={"chassis.v": 15.0}, tuning=["chop.m"])
>>> d.tunings, str(d.paths[0])
(('chop.m',), 'chop.m → chop.u_h → L.i → chop.i_O → mot.T → gear.T_out → wheel.F → chassis.v')

The value, `Derivation`, is frozen and its mappings are read-only views: every inversion
rule (`inversion.rules`) reads it and nothing else of the request, and what the rules
build goes to an `inversion.assembly.Assembly`, so that a rule cannot change what the
next one sees:

>>> d = Derivation(ev_demo(), limits={"chop.m": (0.0, 1.0)})
>>> d.limit("chop.m"), d.limit("L.i")
((0.0, 1.0), (-inf, inf))
>>> d.limits["chop.m"] = (0.0, 2.0)
Traceback (most recent call last):
...
TypeError: 'mappingproxy' object does not support item assignment
"""
from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from types import MappingProxyType
from typing import Any

import networkx as nx

from emr import Graph
from emr.elements import ACCUMULATION
from emr.variables import VariableGraph

from .errors import InversionError
from .laws import Controller
from .paths import TuningPath, algebraic_descendants, assign_paths, path_order
from .strategy import RATIO, REFERENCE, WEIGHT, Strategy, coupling_branches, describe_branches, resolve_strategy
from .timing import DEFAULT_RESPONSE, objective_times

#: Inner loops are this many times faster than the loop around them, unless told otherwise.
SEPARATION = 10.0
INF = math.inf
#: Inner loops are this many times faster than the loop around them, unless told otherwise.
SEPARATION = 10.0
INF = math.inf


@dataclass(frozen=True)
class Derivation:
    """What a derivation was asked for, resolved against the graph (canonical names).

    Only ``graph`` is needed to make one by hand; every other field defaults to the
    maximal structure with nothing asked for.

    Attributes
    ----------
    graph : Graph
        The plant (checked).
    variables : VariableGraph
        Its variable graph (``graph.variables()`` when not given).
    objectives : Mapping of str to Any
        Canonical objective → its reference as given (None, a number, ``(times,
        values)``, a callable or ``"strategy"``).
    objective_names : Mapping of str to str
        Canonical objective → the name the caller used (the canonical name when not given).
    tunings : tuple of str
        Canonical tuning inputs, in the order given (inputs of ``meta`` acting on no
        objective left out).
    paths : tuple of TuningPath
        The tuning paths, objective by objective.
    order : networkx.DiGraph
        Union of the paths' variable edges (``argument → output``), frozen; built from
        ``paths`` when not given.
    controllers : Mapping of str to Controller
        Canonical state → the controller asked for (PI, auto-tuned, otherwise).
    limits : Mapping of str to (float, float)
        Canonical variable → saturation of the reference computed for it.
    strategy : Strategy or None
        The strategy block (``resolve_strategy`` applied).
    strategy_from_meta : bool
        The strategy is ``meta``'s default: attached only when an inversion reads it.
    supplies : Mapping of tuple to str
        ``(mode, variable[, from])`` → qualified strategy output supplying it.
    measured : Mapping of str to Any
        Canonical variable → True, False or a nominal value; empty for the maximal
        structure (every variable measured).
    compensated : Mapping of str to bool
        Canonical disturbance → whether it is compensated, where told.
    compensate_all : bool
        Whether a disturbance not in ``compensated`` is compensated.
    held : frozenset of str
        Variables depending algebraically on a tuning input: read through a one-step hold.
    response_time : float, Mapping of str to float, or None
        2 % settling time of the objective loops [s], or element → seconds.
    separation : float
        Loop separation factor aimed at (> 1).
    objective_times : Mapping of str to (float, str)
        Canonical objective → the settling time its loop aims at [s] when no gains are
        given, and why (`inversion.timing.objective_times`: a loop loaded by another
        settles faster than it).
    avoid : frozenset of str
        Variables kept off the tuning paths (``derive_control(avoid=…)``).
    """

    graph: Graph
    variables: VariableGraph | None = None
    objectives: Mapping[str, Any] = field(default_factory=dict)
    objective_names: Mapping[str, str] = field(default_factory=dict)
    tunings: tuple[str, ...] = ()
    paths: tuple[TuningPath, ...] = ()
    order: nx.DiGraph | None = None
    controllers: Mapping[str, Controller] = field(default_factory=dict)
    limits: Mapping[str, tuple[float, float]] = field(default_factory=dict)
    strategy: Strategy | None = None
    strategy_from_meta: bool = False
    supplies: Mapping[tuple, str] = field(default_factory=dict)
    measured: Mapping[str, Any] = field(default_factory=dict)
    compensated: Mapping[str, bool] = field(default_factory=dict)
    compensate_all: bool = True
    held: frozenset[str] = frozenset()
    response_time: float | Mapping[str, float] | None = None
    separation: float = SEPARATION
    objective_times: Mapping[str, tuple[float, str]] = field(default_factory=dict)
    avoid: frozenset[str] = frozenset()

    def __post_init__(self):
        # frozen all the way down: read-only views of copies, tuples, a frozen graph
        put = object.__setattr__
        if self.variables is None:
            put(self, "variables", self.graph.variables())
        put(self, "avoid", frozenset(self.avoid))
        for name in ("objectives", "controllers", "limits", "supplies", "measured", "compensated",
                     "objective_times"):
            put(self, name, MappingProxyType(dict(getattr(self, name))))
        names = {q: q for q in self.objectives}
        names.update(self.objective_names)
        put(self, "objective_names", MappingProxyType(names))
        if isinstance(self.response_time, Mapping):
            put(self, "response_time", MappingProxyType(dict(self.response_time)))
        put(self, "tunings", tuple(self.tunings))
        put(self, "paths", tuple(self.paths))
        put(self, "held", frozenset(self.held))
        put(self, "order", nx.freeze(path_order(self.paths) if self.order is None else self.order.copy()))

    @property
    def name(self) -> str:
        """Name of the graph (for messages)."""
        return self.graph.name

    def limit(self, q: str, extra: tuple[float, float] | None = None) -> tuple[float, float]:
        """Saturation ``(low, high)`` of the reference of ``q``, intersected with ``extra``.

        Raises
        ------
        InversionError
            The two ranges do not overlap.
        """
        lo, hi = self.limits.get(q, (-INF, INF))
        if extra is not None:
            lo, hi = max(lo, extra[0]), min(hi, extra[1])
            if not lo < hi:
                raise InversionError(f"limits on '{q}' from the controller and from limits= do not overlap")
        return lo, hi

    def response_for(self, element: str, is_objective: bool) -> float | None:
        """Settling time asked for the loop of ``element`` [s], or None when not given.

        A single number applies to the objective loops only; a mapping to the elements
        it names.

        Raises
        ------
        InversionError
            The value given is not a positive number.
        """
        rt = self.response_time
        if rt is None:
            return None
        v = rt.get(element) if isinstance(rt, Mapping) else (rt if is_objective else None)
        if v is None:
            return None
        if not isinstance(v, (int, float)) or not v > 0:
            raise InversionError(f"response_time of '{element}' must be > 0 s, got {v!r}")
        return float(v)

    def path_of(self, tuning: str) -> TuningPath:
        """The tuning path starting at tuning input ``tuning``."""
        return next(p for p in self.paths if p.tuning == tuning)


def resolve(graph: Graph, objectives=None, tuning=None, *, controllers=None, strategy=None, measured=None,
            compensate=None, limits=None, response_time=None, separation: float = SEPARATION,
            avoid=None) -> Derivation:
    """The resolved inputs of a derivation (arguments as for `inversion.derive_control`).

    An argument left None takes its default from ``graph.meta``.

    Raises
    ------
    InversionError
        A name that is no variable, an objective that is an input, a tuning input that
        is not, a bad controller, limit or separation, an objective no input reaches.
    """
    if not isinstance(graph, Graph):
        raise InversionError(f"derive_control() takes an emr.Graph, got {type(graph).__name__}")
    meta = graph.meta
    if not isinstance(separation, (int, float)) or not separation > 1.0:
        raise InversionError(f"graph '{graph.name}': separation must be a number > 1, got {separation!r}")
    graph.check()
    vg = graph.variables()
    objs, names = resolve_objectives(graph, vg, objectives if objectives is not None else meta.get("objectives"))
    tunings, tuning_map = resolve_tuning(graph, vg, tuning if tuning is not None else meta.get("tuning"),
                                         objs, names)
    ctls = resolve_controllers(graph, vg, controllers if controllers is not None else meta.get("controllers", {}))
    lims = resolve_limits(graph, vg, limits if limits is not None else meta.get("limits", {}))
    st = resolve_strategy(strategy if strategy is not None else meta.get("strategy"), graph)
    supplies = resolve_supplies(graph, vg, st, names.values())
    measure, comp, comp_all = resolve_structure(graph, vg, measured, compensate)
    held = algebraic_descendants(vg, tunings)
    # a branch the strategy distributes to is on the chain of the input reaching it
    branches = {key[1] for key in supplies if key[0] in (RATIO, REFERENCE)}
    avoided = resolve_avoid(graph, vg, avoid if avoid is not None else meta.get("avoid", ()))
    tunings, paths = assign_paths(vg, objs, tunings, tuning_map, from_meta=tuning is None, names=names,
                                  graph=graph.name, branches=branches, avoid=avoided)
    rt = response_time if response_time is not None else meta.get("response_time")
    given = {}
    for o in objs:
        info = vg.vars[o]
        v = rt if isinstance(rt, (int, float)) else (rt or {}).get(info.element)
        if isinstance(v, (int, float)) and v > 0:
            given[o] = float(v)
    times = objective_times(vg, paths, given, float(separation))
    return Derivation(graph, vg, objs, names, tuple(tunings), tuple(paths), None, ctls, lims, st,
                      strategy is None, supplies, measure, comp, comp_all, held, rt, float(separation),
                      times, avoided)


def resolve_avoid(graph, vg, given) -> frozenset[str]:
    """Canonical variables kept off the tuning paths (``avoid=["bat.T"]``)."""
    if isinstance(given, str):
        given = [given]
    return frozenset(canonical(graph, vg, q, "avoid") for q in given)


def canonical(graph: Graph, vg, name, what: str) -> str:
    """The canonical name of variable ``name`` (``what`` it is, for the message).

    Raises
    ------
    InversionError
        ``name`` is no variable of the graph (the variables of its element listed).
    """
    if not isinstance(name, str):
        raise InversionError(f"graph '{graph.name}': {what} {name!r} must be a variable name 'element.local'")
    if name not in vg.alias:
        el = name.split(".")[0]
        hint = ""
        if el in graph.elements:
            hint = f" (variables of '{el}': {', '.join(graph.elements[el].variables())})"
        raise InversionError(f"{what} '{name}' is no variable of graph '{graph.name}'{hint}")
    return vg.alias[name]


def resolve_objectives(graph, vg, obj) -> tuple[dict[str, Any], dict[str, str]]:
    """``({canonical objective: reference}, {canonical objective: name given})``."""
    if not obj:
        raise InversionError(f"graph '{graph.name}': give objectives={{variable: reference}} "
                             "(or declare meta['objectives'])")
    if isinstance(obj, (list, tuple)):
        obj = {o: None for o in obj}
    objectives: dict[str, Any] = {}
    names: dict[str, str] = {}
    for name, ref in obj.items():
        q = canonical(graph, vg, name, "objective")
        info = vg.vars.get(q)
        if info is None or info.role not in ("state", "algebraic"):
            raise InversionError(f"objective '{name}' of graph '{graph.name}' is {info.role if info else 'time'}: "
                                 "an objective is a state or a link variable, not an input")
        objectives[q] = ref
        names[q] = name
    return objectives, names


def resolve_tuning(graph, vg, tun, objectives, names) -> tuple[list[str], dict[str, list[str]] | None]:
    """``(canonical tuning inputs, {objective: [inputs]} or None)`` from a list or a mapping."""
    if not tun:
        raise InversionError(f"graph '{graph.name}': give tuning=[tuning inputs] or "
                             "tuning={objective: [tuning inputs]} (or declare meta['tuning'])")
    tuning_map: dict[str, list[str]] | None = None
    if isinstance(tun, dict):
        tuning_map = {}
        listed = []
        for obj, ins in tun.items():
            o = canonical(graph, vg, obj, "objective of tuning=")
            if o not in objectives:
                raise InversionError(f"tuning={{'{obj}': …}}: '{obj}' is no objective of this derivation "
                                     f"(objectives: {', '.join(names.values())})")
            ins = [ins] if isinstance(ins, str) else list(ins)
            if not ins:
                raise InversionError(f"tuning={{'{obj}': []}}: give at least one tuning input for '{obj}'")
            tuning_map[o] = ins
            listed += ins
        tun = listed
        missing = [names[o] for o in objectives if o not in tuning_map]
        if missing:
            raise InversionError(f"tuning={{objective: [inputs]}} gives no tuning input for objective(s) "
                                 f"{', '.join(missing)} of graph '{graph.name}'")
    elif isinstance(tun, str):
        tun = [tun]
    tunings: list[str] = []
    for name in tun:
        q = canonical(graph, vg, name, "tuning input")
        info = vg.vars.get(q)
        if info is None or info.role != "input":
            role = "time" if info is None else ("an input already fed by a signal" if info.role == "fed"
                                                else f"a {info.role} variable")
            ins = ", ".join(vg.inputs()) or "none"
            raise InversionError(f"tuning input '{name}' of graph '{graph.name}' is not an input: it is "
                                 f"{role} (inputs: {ins})")
        if q in tunings:
            raise InversionError(f"tuning input '{name}' is listed twice")
        tunings.append(q)
    if tuning_map is not None:
        tuning_map = {o: [vg.alias[n] for n in ins] for o, ins in tuning_map.items()}
    return tunings, tuning_map


def resolve_controllers(graph, vg, given) -> dict[str, Controller]:
    """``{canonical state: Controller}`` from keys naming an accumulation or its state."""
    out: dict[str, Controller] = {}
    for key, ctl in dict(given or {}).items():
        if not isinstance(ctl, Controller):
            raise InversionError(f"controller for '{key}' must be a Controller (P, PI, PID, IP, SlidingMode, "
                                 f"BacksteppingSMC), got {type(ctl).__name__}")
        state = _state_of(graph, vg, key)
        ctl.validate(key)
        out[state] = ctl
    return out


def _state_of(graph, vg, key):
    if key in graph.elements:
        el = graph.elements[key]
        if el.kind != ACCUMULATION or len(el.states) != 1:
            raise InversionError(f"controller given for '{key}', which is no accumulation of graph "
                                 f"'{graph.name}' (controllers invert accumulations)")
        return f"{key}.{next(iter(el.states))}"
    q = canonical(graph, vg, key, "controller key")
    if vg.vars[q].role != "state":
        raise InversionError(f"controller given for '{key}', which is no state of graph '{graph.name}'")
    return q


def resolve_limits(graph, vg, given) -> dict[str, tuple[float, float]]:
    """``{canonical variable: (low, high)}`` with low < high."""
    out: dict[str, tuple[float, float]] = {}
    for name, lim in dict(given or {}).items():
        q = canonical(graph, vg, name, "limit on")
        try:
            lo, hi = (float(lim[0]), float(lim[1]))
        except (TypeError, ValueError, IndexError):
            raise InversionError(f"limits of '{name}' must be (low, high), got {lim!r}") from None
        if not lo < hi:
            raise InversionError(f"limits of '{name}' must satisfy low < high, got {lim!r}")
        out[q] = (lo, hi)
    return out


def resolve_supplies(graph, vg, st, objectives=()) -> dict[tuple, str]:
    """``{(mode, canonical variable[, from]): qualified strategy output}`` of strategy ``st``.

    Parameters
    ----------
    graph : Graph
        The plant.
    vg : VariableGraph
        Its variables.
    st : Strategy or None
        The strategy block (`resolve_strategy` applied).
    objectives : iterable of str
        The objectives of the derivation: a ``reference:`` supply may name one.

    Raises
    ------
    InversionError
        A ratio or reference whose target is no variable of the graph (the message lists
        the coupling branches, and the objectives a reference may name), a weight naming
        no variable, a criterion supplied twice.
    """
    supplies: dict[tuple, str] = {}
    if st is None:
        return supplies
    for local, (mode, var) in st.supplied().items():
        if mode == WEIGHT:
            a, _, b = var.partition(":")
            key = (WEIGHT, canonical(graph, vg, a, f"strategy '{st.name}' weight"),
                   canonical(graph, vg, b, f"strategy '{st.name}' weight source"))
        else:
            if var not in vg.alias:
                # the branch names are the fix: say which exist (a typo is then visible)
                objs = f"; objectives: {', '.join(objectives)}" if mode == REFERENCE and objectives else ""
                raise InversionError(
                    f"strategy '{st.name}' output '{local}' supplies '{mode}:{var}': '{var}' is no variable of "
                    f"graph '{graph.name}' (branches of its couplings: {describe_branches(vg, coupling_branches(vg))}"
                    f"{objs})")
            key = (mode, vg.alias[var])
        if key in supplies:
            raise InversionError(f"strategy '{st.name}' supplies {mode} of '{var}' twice")
        supplies[key] = f"{st.name}.{local}"
    return supplies


def resolve_structure(graph, vg, measured, compensate) -> tuple[dict[str, Any], dict[str, bool], bool]:
    """``(measured rule, compensated rule, compensate all)`` from the two structure arguments.

    ``measured=None`` is the maximal structure (an empty rule); a collection lists the
    variables measured (every other is not); a mapping gives True, False or a
    nominal value per variable.  ``compensate=None/True`` compensates every
    disturbance, False none, a collection those listed only.
    """
    rule: dict[str, Any] = {}
    if measured is not None:
        if isinstance(measured, dict):
            for k, v in measured.items():
                rule[canonical(graph, vg, k, "measured")] = v
        else:
            listed = {canonical(graph, vg, k, "measured") for k in measured}
            for q in vg.vars:
                rule[q] = q in listed
    comp: dict[str, bool] = {}
    comp_all = True
    if compensate is False:
        comp_all = False
    elif compensate is None or compensate is True:
        pass
    elif isinstance(compensate, dict):
        for k, v in compensate.items():
            comp[canonical(graph, vg, k, "compensated")] = bool(v)
    else:
        comp_all = False
        for q in {canonical(graph, vg, k, "compensated") for k in compensate}:
            comp[q] = True
    return rule, comp, comp_all


__all__ = [
    "DEFAULT_RESPONSE",
    "INF",
    "SEPARATION",
    "Derivation",
    "algebraic_descendants",
    "canonical",
    "resolve",
    "resolve_controllers",
    "resolve_limits",
    "resolve_objectives",
    "resolve_structure",
    "resolve_supplies",
    "resolve_tuning",
]
