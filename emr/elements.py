"""The EMR element types as base classes whose rules are enforced at definition.

An element declares, as class attributes,

* ``Params`` — its frozen pydantic parameter model;
* ``ports`` — ``{name: Port}``, the power links it takes part in;
* ``states`` — ``{name: Var}``, continuous states (accumulations, internal states of sources);
* ``inputs`` — ``{name: Var}``, tuning inputs of conversions and signal inputs of control blocks;
* ``internals`` — ``{name: Var}``, algebraic variables worth logging (losses, an EMF);
* ``discrete`` — ``{name: Var}``, states updated every ``sample_time`` (strategies);

and its equations as *relations*: static functions whose first argument is the
parameter tuple ``p`` and whose other arguments are local variable names.

* a function named after an imposed port variable or an internal computes it;
* ``d_<state>`` returns the time derivative of a continuous state;
* ``next_<z>`` returns the value of discrete state ``z`` after a sample;
* ``loss`` (power dissipated [W]), ``stored`` (energy stored [J]) and, for sources,
  ``supplied`` (power drawn from the internal reservoir [W]) feed the energy audit;
* ``inv__<output>__<arg>`` is the closed-form inverse of relation ``output`` for
  argument ``arg``; it takes ``p``, ``output`` and the relation's other arguments.  An
  inverse whose names match no relation and argument is refused when the class is
  defined.

Relations whose outputs share one computation are one function under a name of its own,
decorated ``@emr.computes("a", "b", ...)``: it returns a tuple bound in that order to
those variables (imposed port variables or internals), or to ``next_<z>`` updates of
discrete states (`emr.relations`).  The variable graph has an edge from each argument
to each output, and the compiled loop calls it once a step, its results unpacked.  A
variable has one producer: a second relation claiming it is refused when the class is
defined.  Derivatives and the audit's relations keep a relation each; an inverse of one
output ``a`` of such a relation for argument ``x`` is declared ``inv__a__x(p, a, ...)``
(the other arguments of the relation), and without one the inversion refuses the
relation by name (it solves numerically only relations of one output).  A relation of
several outputs takes no part in a reversed causal form (`emr.forms`).

A conversion has no causality of its own: its *causal forms* (`emr.forms`) are the
declared one, the one its inverses give (every port imposing what it received), and,
with ``mirror = True``, the one whose ports swapped sides.  The graph gives each
element the form its neighbours allow (`orient`), before its variable graph is built.

Relations must be pure and numba-compilable (scalar arithmetic, ``math``, ``numpy``
scalar functions, ``np.interp`` on tables held in ``p``).  The argument names are the
edges of the variable graph, so checking, compiling, inverting and drawing all read them.

Example
-------
>>> from pydantic import Field
>>> from emr import Accumulation, Params, Port, Var, ELECTRICAL, IN, OUT, FLOW
>>> class MyInductor(Accumulation):
...     class Params(Params):
...         L: float = Field(gt=0, description="inductance [H]")
...     ports = {"in": Port(ELECTRICAL, IN, FLOW, effort="u1", flow="i"),
...              "out": Port(ELECTRICAL, OUT, FLOW, effort="u2", flow="i")}
...     states = {"i": Var("A", "current")}
...     @staticmethod
...     def d_i(p, u1, u2):
...         return (u1 - u2) / p.L
>>> MyInductor("L1", L=1e-3).variables()["i"].unit
'A'
"""
from __future__ import annotations

import inspect
from collections.abc import Callable
from typing import Any, ClassVar

from .cache import LRU, fingerprint
from .errors import DefinitionError
from .kinds import GENERIC, check_kind_name
from .forms import DEFAULT, Form, class_inverses, derive_forms, inverse_problems
from .params import NoParams, Params, build_params
from .ports import EFFORT, FLOW, IN, OUT, Port, PortRef, Var
from .relations import is_multi, outputs_of, producers

RESERVED = ("p", "t")
AUDIT_RELATIONS = ("loss", "stored", "supplied")

SOURCE = "source"
ACCUMULATION = "accumulation"
CONVERSION_MONO = "conversion-mono"
CONVERSION_MULTI = "conversion-multi"
COUPLING_MONO = "coupling-mono"
COUPLING_MULTI = "coupling-multi"
#: The kinds of the power level, fixed by the formalism; a control block's kind is declared
#: by the layer defining it (`emr.kinds`).
MODEL_KINDS = (SOURCE, ACCUMULATION, CONVERSION_MONO, CONVERSION_MULTI, COUPLING_MONO, COUPLING_MULTI)


class Element:
    """Base class of every EMR element; use one of its typed subclasses.

    Parameters
    ----------
    name : str
        Unique name of the element in its graph (``"L_fc"``).
    **params
        Values of the fields of the class's ``Params`` model.
    """

    kind: ClassVar[str] = ""
    Params: ClassVar[type[Params]] = NoParams
    ports: ClassVar[dict[str, Port]] = {}
    states: ClassVar[dict[str, Var]] = {}
    inputs: ClassVar[dict[str, Var]] = {}
    internals: ClassVar[dict[str, Var]] = {}
    discrete: ClassVar[dict[str, Var]] = {}
    #: ``False`` when a relation is discontinuous (``sign``, a switch on power direction):
    #: adaptive scipy solvers stall on such models, so compile refuses them.
    smooth: ClassVar[bool] = True
    #: Name of the parameter that is the energy-storage coefficient (C, L, m, J), used by
    #: the merging rule of conflicts of association; ``damping`` likewise (R, friction).
    coefficient: ClassVar[str | None] = None
    damping: ClassVar[str | None] = None
    _abstract: ClassVar[bool] = True
    #: ``True`` on classes whose ports depend on parameters (a bus with N inputs): they
    #: build them in `make_ports`, list their output relations in ``relation_names``,
    #: and are checked when an instance is created.
    dynamic_ports: ClassVar[bool] = False
    relation_names: ClassVar[tuple[str, ...]] = ()
    #: ``True`` where the two ports may swap sides, each keeping its variables and what it
    #: imposes (a chopper's low side faces the inductor upstream or downstream; a machine
    #: fed from its shaft is a generator): the ``mirrored`` form of `emr.forms`.
    mirror: ClassVar[bool] = False

    def __init_subclass__(cls, abstract: bool = False, **kw):
        super().__init_subclass__(**kw)
        cls._abstract = abstract
        if abstract or cls.dynamic_ports:
            return  # checked per instance, once its ports are known
        problems = _spec_problems(cls.__name__, cls.kind, cls.ports, cls.states, cls.inputs,
                                  cls.internals, cls.discrete, _class_relations(cls), {},
                                  control=issubclass(cls, ControlBlock))
        problems += _stray_relations(cls)
        problems += inverse_problems(_class_relations(cls), class_inverses(cls))
        if problems:
            raise DefinitionError(f"element class '{cls.__name__}' ({cls.kind}): " + "; ".join(problems))

    def __init__(self, name: str, **params: Any):
        if type(self)._abstract:
            raise DefinitionError(f"'{type(self).__name__}' is an abstract EMR type: subclass it")
        if not isinstance(name, str) or not name.isidentifier():
            raise DefinitionError(f"element name {name!r} must be an identifier (letters, digits, _)")
        self.name = name
        self.params = build_params(self.Params, name, params)
        self.ports = dict(self.make_ports())
        self.states = dict(self.states)
        self.inputs = dict(self.inputs)
        self.internals = dict(self.internals)
        self.discrete = dict(self.discrete)
        self.groups: dict[str, tuple[str, ...]] = dict(self.make_groups())
        self.relations: dict[str, Callable] = dict(_class_relations(type(self)))
        self.relations.update(self.make_relations())
        self.form = DEFAULT
        self._inverses = class_inverses(type(self))
        self._forms: dict[str, Form] | None = None
        if type(self).dynamic_ports:
            problems = _spec_problems(type(self).__name__, self.kind, self.ports, self.states,
                                      self.inputs, self.internals, self.discrete,
                                      self.relations, self.groups, control=isinstance(self, ControlBlock))
            problems += inverse_problems(self.relations, self._inverses)
            if problems:
                raise DefinitionError(f"element '{name}' ({self.kind}): " + "; ".join(problems))

    def graph_problems(self, graph) -> list[tuple[str, list[str]]]:
        """What this element finds wrong with its neighbours in ``graph``: ``(message, elements)``.

        `Graph.check` reports each one.  None by default; an element whose parameters
        must agree with a neighbour's (a machine and its windings) says so here.
        """
        return []

    # --- hooks for elements whose shape depends on their parameters -----------------
    def make_ports(self) -> dict[str, Port]:
        """Ports of this instance; the class attribute unless overridden."""
        return type(self).ports

    def make_groups(self) -> dict[str, tuple[str, ...]]:
        """Named tuples of local variables, passed as one tuple argument to relations."""
        return {}

    def make_relations(self) -> dict[str, Callable]:
        """Relations added per instance (rarely needed)."""
        return {}

    def initial_state(self) -> dict[str, float]:
        """Initial values of the continuous and discrete states (local names)."""
        out = {k: v.initial for k, v in self.states.items()}
        out.update({k: v.initial for k, v in self.discrete.items()})
        return out

    def input_defaults(self) -> dict[str, float]:
        """Default values of inputs left unconnected at run time (their ``Var.initial``).

        Inputs declared ``required`` have none: a run must give them.
        """
        return {k: v.initial for k, v in self.inputs.items() if not v.required}

    def is_smooth(self) -> bool:
        """Whether every relation is continuous for these parameters (see ``smooth``)."""
        return type(self).smooth

    # --- introspection ----------------------------------------------------------------
    def port(self, name: str) -> PortRef:
        """Reference to port ``name``, for `Graph.connect`."""
        if name not in self.ports:
            known = ", ".join(self.ports) or "none"
            raise KeyError(f"element '{self.name}' has no port '{name}' (ports: {known})")
        return PortRef(self, name)

    def variables(self) -> dict[str, Var]:
        """Every local variable with its declaration (port variables get their domain's unit)."""
        out: dict[str, Var] = {}
        for pname, port in self.ports.items():
            for local, q in ((port.effort, port.domain.effort), (port.flow, port.domain.flow)):
                out.setdefault(local, Var(q.unit, f"{q.symbol} on port '{pname}'"))
        for table in (self.inputs, self.internals, self.discrete, self.states):
            out.update(table)
        return out

    def relation_args(self, rel: str) -> list[str]:
        """Local argument names of relation ``rel`` (without ``p``)."""
        return _args(self.relations[rel])

    def relation_outputs(self, rel: str) -> tuple[str, ...]:
        """The keys relation ``rel`` computes: its `emr.computes` outputs, else ``(rel,)``."""
        return outputs_of(rel, self.relations[rel])

    def producer(self, key: str) -> tuple[str, int | None] | None:
        """``(relation, position)`` computing ``key`` (a variable, ``next_<z>``, ``d_<x>``), or None.

        The position is the index in the tuple of a relation of several outputs, None
        for a relation of one.
        """
        return producers(self.relations)[0].get(key)

    def inverse(self, output: str, arg: str) -> Callable | None:
        """Closed-form inverse of relation ``output`` for argument ``arg`` in the current form."""
        return self._inverses.get((output, arg))

    def tie(self) -> Callable | None:
        """``tie_gain`` of the current form (ratio of the tied ``in`` and ``out`` variables)."""
        return self.causal_forms()[self.form].tie_gain

    # --- causal forms -----------------------------------------------------------------
    def causal_forms(self) -> dict[str, Form]:
        """Every causal form of the element, the declared one first (see `emr.forms`)."""
        if self._forms is None:
            if self.form != DEFAULT:  # pragma: no cover - orient() builds them first
                raise DefinitionError(f"element '{self.name}': forms asked after a change of form")
            key = (type(self), tuple(self.ports.items()),
                   tuple((k, v, fingerprint(v)) for k, v in self.relations.items()))
            cached = _FORMS.get(key)
            if cached is None:
                tie = getattr(type(self), "tie_gain", None)
                default = Form(DEFAULT, dict(self.ports), dict(self.relations), dict(self._inverses), tie,
                               "as the class declares it")
                cached = derive_forms(default, type(self).mirror)
                _FORMS[key] = cached
            self._forms = cached
        return self._forms

    def orient(self, form: str) -> Element:
        """Put the element in causal form ``form`` (its ports, relations and inverses).

        Graphs call it when they choose the forms (`emr.forms.resolve`); a user does not
        need to.
        """
        forms = self.causal_forms()
        if form not in forms:
            raise DefinitionError(f"element '{self.name}' ({type(self).__name__}) has no causal form '{form}' "
                                  f"(forms: {', '.join(forms)})")
        if form != self.form:
            chosen = forms[form]
            self.ports = dict(chosen.ports)
            self.relations = dict(chosen.relations)
            self._inverses = dict(chosen.inverses)
            self.form = form
        return self

    @property
    def parameters(self) -> Params:
        """The validated parameter model."""
        return self.params

    def with_params(self, name: str | None = None, **changes: Any) -> Element:
        """A new element of the same class with some parameters changed."""
        values = self.params.model_dump()
        values.update(changes)
        new = type(self)(name or self.name, **values)
        return new.orient(self.form) if self.form in new.causal_forms() else new

    def __repr__(self) -> str:
        return f"{type(self).__name__}({self.name!r})"


def _args(fn: Callable) -> list[str]:
    names = list(inspect.signature(fn).parameters)
    return names[1:]


def _class_relations(cls) -> dict[str, Callable]:
    outputs = set()
    for port in cls.ports.values() if isinstance(cls.ports, dict) else ():
        outputs.add(port.imposed)
    outputs |= set(cls.internals)
    rels: dict[str, Callable] = {}
    for klass in reversed(cls.__mro__):
        for attr, value in vars(klass).items():
            fn = value.__func__ if isinstance(value, staticmethod) else None
            if fn is None:
                continue
            if (attr in outputs or attr.startswith("d_") or attr.startswith("next_")
                    or attr in AUDIT_RELATIONS or _is_declared_output(cls, attr) or is_multi(fn)):
                rels[attr] = fn
    return rels


#: The causal forms of a class and relations, the least recently used dropped beyond the
#: bound.  Keyed by the relations' fingerprints as well as their identities: a relation
#: whose code was replaced in place gets forms (and mirrored wrappers) of its new code.
_FORMS = LRU("emr.elements.forms", 1024)


def _stray_relations(cls) -> list[str]:
    # a static function named after a variable the element receives would silently never
    # run: the other side of the link computes that variable
    if not isinstance(cls.ports, dict):
        return []
    received = {port.received: name for name, port in cls.ports.items() if isinstance(port, Port)}
    imposed = {port.imposed for port in cls.ports.values() if isinstance(port, Port)}
    out = []
    for attr, value in vars(cls).items():
        if isinstance(value, staticmethod) and attr in received and attr not in imposed:
            out.append(f"'{attr}' is received on port '{received[attr]}' (the other side imposes it): "
                       "it cannot have a relation here")
    return out


def _is_declared_output(cls, attr: str) -> bool:
    # dynamic-port classes declare output relations whose names match instance ports
    return attr in getattr(cls, "relation_names", ())


def _spec_problems(cname, kind, ports, states, inputs, internals, discrete, relations, groups, control=False):
    problems: list[str] = []
    if not isinstance(ports, dict):
        return ["'ports' must be a dict {name: Port}"]
    imposed: dict[str, str] = {}
    received: dict[str, str] = {}
    for pname, port in ports.items():
        if not isinstance(port, Port):
            problems.append(f"port '{pname}' is not a Port")
            continue
        imp, rec = port.imposed, port.received
        if rec in received or rec in imposed:
            problems.append(f"variable '{rec}' received on port '{pname}' is already used by another port")
        received[rec] = pname
        if imp in received:
            problems.append(f"variable '{imp}' imposed on port '{pname}' is received on port '{received[imp]}'")
        if imp in imposed and imp not in states:
            problems.append(f"variable '{imp}' is imposed on ports '{imposed[imp]}' and '{pname}': only a state may be")
        imposed.setdefault(imp, pname)
    names = set(imposed) | set(received) | set(states) | set(inputs) | set(internals) | set(discrete) | set(groups)
    for reserved in RESERVED:
        if reserved in names:
            problems.append(f"'{reserved}' is reserved and cannot name a variable")
    for table_name, table in (("states", states), ("inputs", inputs), ("internals", internals), ("discrete", discrete)):
        for local in table:
            if local in received:
                problems.append(f"{table_name[:-1]} '{local}' clashes with a variable received on port '{received[local]}'")
    # every computed variable has its relation, and one only
    produced, twice = producers(relations)
    problems += twice
    for rel, fn in relations.items():
        if is_multi(fn):
            problems += _output_problems(rel, outputs_of(rel, fn), imposed, states, internals, discrete)
            if rel in names or rel.startswith(("d_", "next_", "inv__")) or rel in AUDIT_RELATIONS:
                problems.append(f"relation '{rel}' of several outputs needs a name of its own: '{rel}' names a "
                                "variable, a derivative, an update, an inverse or an audit relation")
    for local, pname in imposed.items():
        if local not in states and local not in produced:
            problems.append(f"variable '{local}' imposed on port '{pname}' has no relation (define a static "
                            f"function '{local}(p, ...)')")
    for local in internals:
        if local not in produced:
            problems.append(f"internal '{local}' has no relation '{local}(p, ...)'")
    for st in states:
        if f"d_{st}" not in relations:
            problems.append(f"state '{st}' has no derivative 'd_{st}(p, ...)'")
    for z in discrete:
        if f"next_{z}" not in produced:
            problems.append(f"discrete state '{z}' has no update 'next_{z}(p, ...)'")
    for rel, fn in relations.items():
        try:
            params = list(inspect.signature(fn).parameters.values())
        except (TypeError, ValueError):
            problems.append(f"relation '{rel}' has no inspectable signature")
            continue
        if not params or params[0].name != "p":
            problems.append(f"relation '{rel}' must take the parameters 'p' as first argument")
            continue
        for prm in params[1:]:
            if prm.kind not in (prm.POSITIONAL_ONLY, prm.POSITIONAL_OR_KEYWORD):
                problems.append(f"relation '{rel}' argument '{prm.name}' must be a plain positional argument")
            elif prm.name not in names and prm.name != "t":
                problems.append(f"relation '{rel}' reads '{prm.name}', which is no variable of the element")
        if rel.startswith("d_") and rel[2:] not in states:
            problems.append(f"derivative '{rel}' names no declared state '{rel[2:]}'")
        if rel.startswith("next_") and rel[5:] not in discrete:
            problems.append(f"update '{rel}' names no declared discrete state '{rel[5:]}'")
    problems += _kind_problems(kind, ports, states, discrete, imposed, control)
    return problems


def _output_problems(rel, outputs, imposed, states, internals, discrete) -> list[str]:
    # what a relation of several outputs may compute: the element's algebraic variables
    # or the updates of its discrete states (emr.relations)
    out = []
    for key in outputs:
        if key.startswith("next_"):
            if key[5:] not in discrete:
                out.append(f"relation '{rel}' computes '{key}', which updates no declared discrete state "
                           f"'{key[5:]}'")
        elif key in states:
            out.append(f"relation '{rel}' computes '{key}', a state: a state is integrated from its derivative "
                       f"'d_{key}'")
        elif key not in imposed and key not in internals:
            out.append(f"relation '{rel}' computes '{key}', which is neither a variable the element imposes on a "
                       "port nor an internal")
    return out


def _kind_problems(kind, ports, states, discrete, imposed, control=False) -> list[str]:
    n = len(ports)
    domains = {p.domain for p in ports.values()}
    out = []
    if control:
        # any kind its layer declares (emr.kinds), but none of the power level's
        problem = check_kind_name(kind, "a control block")
        if problem:
            out.append(problem)
        elif kind in MODEL_KINDS:
            out.append(f"a control block's kind may not be a power-level kind ({kind!r})")
        if n:
            out.append("a control block exchanges information, not power: it has no power port")
    elif kind == SOURCE:
        if n != 1:
            out.append(f"a source has exactly one power port, not {n}")
        if discrete:
            out.append("a source holds no discrete state")
    elif kind == ACCUMULATION:
        if n != 2:
            out.append(f"an accumulation has exactly two power ports, not {n}")
        if not states:
            out.append("an accumulation stores energy: it needs a state and its derivative 'd_<state>'")
        for local, pname in imposed.items():
            if local not in states:
                out.append(f"an accumulation imposes its state on both links (integral causality): "
                           f"'{local}' on port '{pname}' is not a state")
    elif kind in (CONVERSION_MONO, CONVERSION_MULTI):
        if n != 2:
            out.append(f"a conversion has exactly two power ports, not {n}")
        if states or discrete:
            out.append(f"a conversion is algebraic and holds no state (found {', '.join([*states, *discrete])})")
        if kind == CONVERSION_MONO and len(domains) > 1:
            out.append("a mono-physical conversion links one domain on both sides (use MultiConversion)")
        if kind == CONVERSION_MULTI and n == 2 and len(domains) == 1:
            out.append("a multi-physical conversion links two different domains (use MonoConversion)")
    elif kind in (COUPLING_MONO, COUPLING_MULTI):
        if n < 3:
            out.append(f"a coupling distributes energy between 3 or more links, not {n}")
        if states or discrete:
            out.append("a coupling is algebraic and holds no state")
        if kind == COUPLING_MONO and len(domains) > 1:
            out.append("a mono-physical coupling links one domain (use MultiCoupling)")
        if kind == COUPLING_MULTI and n >= 3 and len(domains) == 1:
            out.append("a multi-physical coupling links several domains (use MonoCoupling)")
    else:
        out.append(f"unknown element kind {kind!r} (a power-level element is one of {', '.join(MODEL_KINDS)})")
    return out


class Source(Element, abstract=True):
    """Terminal element (green oval): imposes one variable of its single link.

    A source may hold internal states (a battery's SOC, a fuel cell's activation lag).
    """

    kind = SOURCE


class Accumulation(Element, abstract=True):
    """Energy storage (orange rectangle with an oblique bar): its state, the integral of
    its inputs, is imposed on both links.

    .. math:: c \\, \\frac{dx}{dt} = y_1 - y_2 - d \\, x
    """

    kind = ACCUMULATION


class MonoConversion(Element, abstract=True):
    """Algebraic conversion within one domain (orange square), with tuning inputs."""

    kind = CONVERSION_MONO


class MultiConversion(Element, abstract=True):
    """Algebraic conversion between two domains (orange circle), with tuning inputs."""

    kind = CONVERSION_MULTI


class MonoCoupling(Element, abstract=True):
    """Algebraic distribution of energy between 3 or more links of one domain."""

    kind = COUPLING_MONO


class MultiCoupling(Element, abstract=True):
    """Algebraic distribution of energy between 3 or more links of several domains."""

    kind = COUPLING_MULTI


class ControlBlock(Element, abstract=True):
    """An information block (control level): inputs, outputs, optional states.

    Its ``kind`` is declared by the layer that defines it (``"controller"``-like kinds
    of `inversion`, a user's ``"observer"``): any lower-case name (`emr.kinds.KIND_PATTERN`),
    drawn as `emr.kinds.register_control_kind` says (the generic control pictogram when
    no layer registered it; ``"control"``, the default, is that generic block).
    ``outputs`` are declared in ``internals``; a ``sample_time`` [s] attribute makes its
    discrete states update at that period (0 means every step).
    """

    kind = GENERIC
    sample_time: float = 0.0
    #: Its discrete states are sample-and-holds of what it reads (``next_<z>`` returns an
    #: input): a closed loop may start them at the value that input takes at t = 0
    #: (`inversion.closing.settle_holds`) rather than at their declared default.
    settled_holds: ClassVar[bool] = False
    #: Name of the model element this block inverts (drawn under it); set per instance.
    inverts: str | None = None
    #: A closed-loop controller of an accumulation declares its loop, for the time-scale
    #: separation of `emr.quasistatic.static_loops`: ``{"state": canonical state
    #: controlled, "reference": input, "measure": input, "zero": (own states that vanish
    #: where the loop is static), "settling_s": settling time of the loop [s]}``; None
    #: for any other block.
    loop: ClassVar[dict | None] = None
    #: The outputs a block limits, for the run's saturation check (`emr.saturation`):
    #: ``{output: (the same before its limits, settling time of its loop [s], loop)}``;
    #: None for a block that limits nothing.
    limited: ClassVar[dict | None] = None

    def __init__(self, name: str, *, inverts: str | None = None, sample_time: float | None = None,
                 **params: Any):
        super().__init__(name, **params)
        if inverts is not None:
            self.inverts = inverts
        if sample_time is not None:
            if sample_time < 0:
                raise DefinitionError(f"element '{name}': sample_time must be >= 0 s, got {sample_time}")
            self.sample_time = float(sample_time)

    def with_params(self, name: str | None = None, **changes: Any) -> ControlBlock:
        """A new block of the same class with some parameters changed (same ``inverts``, sample time)."""
        values = self.params.model_dump()
        values.update(changes)
        return type(self)(name or self.name, inverts=self.inverts, sample_time=self.sample_time, **values)


__all__ = [
    "EFFORT",
    "FLOW",
    "IN",
    "OUT",
    "Accumulation",
    "ControlBlock",
    "Element",
    "MonoConversion",
    "MonoCoupling",
    "MultiConversion",
    "MultiCoupling",
    "Source",
]
