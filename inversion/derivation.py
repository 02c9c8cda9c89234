"""The resolved inputs of one derivation, as one frozen value.

`derive_control` takes a request (objectives, tuning inputs, controllers, strategy,
structure, limits, response times) and the graph's ``meta`` defaults; `inversion.resolve`
checks them against the variable graph and returns a `Derivation`.  Every inversion
rule (`inversion.rules`) reads this value and nothing else of the request; what the
rules build goes to an `inversion.builder.Assembly`.  The value is frozen, and its
mappings are read-only views, so that a rule cannot change what the next one sees.

Example
-------
>>> from emr.examples import ev_demo
>>> g = ev_demo()
>>> d = Derivation(g, limits={"chop.m": (0.0, 1.0)})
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
from emr.variables import VariableGraph

from .controllers import Controller
from .errors import InversionError
from .paths import TuningPath, path_order
from .strategy import Strategy

#: Settling time of an objective loop when neither the call nor the graph's meta gives one [s].
DEFAULT_RESPONSE = 1.0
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


__all__ = ["DEFAULT_RESPONSE", "INF", "SEPARATION", "Derivation"]
