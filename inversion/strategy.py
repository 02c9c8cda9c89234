"""The strategy level: energy management that sets the criteria the inversion cannot decide.

A strategy is an `emr.ControlBlock` of kind ``"strategy"`` (dark blue in EMR) with a
``sample_time``.  It declares

* ``measures`` — ``{input: variable}``: which graph variable each of its inputs reads;
  ``"ref:<variable>"`` reads the *reference* the derived control computes for that
  variable (the bus current demanded by the speed loop, for instance);
* ``supplies`` — ``{output: "ratio:<branch>" | "reference:<variable>" | "weight:<var>:<from>"}``:
  what each of its outputs is.  A *ratio* is a distribution criterion :math:`k_D` of a
  coupling branch (normalised so that :math:`\\sum k_D = 1`); a *reference* is either
  the absolute reference of a coupling branch (one branch then takes the rest) or the
  reference of an objective; a *weight* is a weighting criterion :math:`k_W`.

Its outputs are discrete states (``next_<z>`` rules run every ``sample_time``, which
they read as ``p.dt``) or internals.  `RuleBasedStrategy` is the base users subclass;
`FixedRatio` is ready-made.  Instead of a block, `derive_control` also accepts a factory:
an object with a ``build(graph)`` method, or a callable ``f(graph)``, returning such a
block (a class is refused: it is an instance that is wanted).  A supply whose target is
no branch is refused with the branches that exist (`coupling_branches`).  The guide,
with a worked example, is ``docs/strategy.md``.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

from pydantic import Field, create_model

from emr import ControlBlock, Var, register
from emr.elements import COUPLING_MONO, COUPLING_MULTI
from emr.errors import DefinitionError

from .blocks import define, make_block
from .errors import InversionError
from .kinds import STRATEGY_KIND

RATIO = "ratio"
REFERENCE = "reference"
WEIGHT = "weight"
MODES = (RATIO, REFERENCE, WEIGHT)


class Strategy(ControlBlock, abstract=True):
    """Base of strategy blocks: declares what it measures and what it supplies.

    Subclass `RuleBasedStrategy` (sampled rules) or use `FixedRatio`.
    """

    kind = STRATEGY_KIND
    measures: dict[str, str] = {}
    supplies: dict[str, str] = {}

    def __init_subclass__(cls, abstract: bool = False, **kw):
        super().__init_subclass__(abstract=abstract, **kw)
        if abstract:
            return
        problems = _strategy_problems(cls.__name__, cls.inputs, cls.internals, cls.discrete,
                                      cls.measures, cls.supplies)
        if problems:
            raise DefinitionError(f"strategy class '{cls.__name__}': " + "; ".join(problems))

    def supplied(self) -> dict[str, tuple[str, str]]:
        """``{output: (mode, variable)}`` parsed from `supplies`."""
        out = {}
        for local, spec in self.supplies.items():
            mode, _, var = spec.partition(":")
            out[local] = (mode, var)
        return out


def _strategy_problems(cname, inputs, internals, discrete, measures, supplies) -> list[str]:
    problems = []
    if not isinstance(measures, dict) or not isinstance(supplies, dict):
        return ["'measures' and 'supplies' must be dicts"]
    for local, var in measures.items():
        if local not in inputs:
            problems.append(f"measures '{local}', which is no input (inputs: {', '.join(inputs) or 'none'})")
        if not isinstance(var, str) or not var:
            problems.append(f"measure '{local}' must name a variable, got {var!r}")
    for local, var in inputs.items():
        if local not in measures and var.required:
            problems.append(f"required input '{local}' is not in 'measures'")
    outputs = set(internals) | set(discrete)
    for local, spec in supplies.items():
        if local not in outputs:
            problems.append(f"supplies '{local}', which is no output (discrete states or internals: "
                            f"{', '.join(sorted(outputs)) or 'none'})")
        mode, _, var = str(spec).partition(":")
        if mode not in MODES or not var:
            problems.append(f"supply '{local}': {spec!r} must be 'ratio:<branch>', 'reference:<variable>' "
                            "or 'weight:<variable>:<from>'")
    if not supplies:
        problems.append("supplies nothing (declare 'supplies')")
    return problems


#: Name of the sample-time parameter every rule-based strategy has: its rules read ``p.dt``.
SAMPLE_TIME = "dt"
#: The parameter models made here with the sample-time field (a subclass inherits one).
_TIMED: set[type] = set()


class RuleBasedStrategy(Strategy, abstract=True):
    """Base class of rule-based energy management, sampled every ``sample_time``.

    Declare the measured inputs, the outputs as discrete states, one njit-compilable
    ``next_<output>`` rule each, and what they measure and supply.  The parameters are
    a nested ``Params`` model, as for any element; to it the class adds ``dt``, the
    block's sample time [s], so that a rule reads its own period as ``p.dt`` (a discrete
    filter's :math:`\\alpha = \\Delta t / (\\tau + \\Delta t)`).  ``dt`` and
    ``sample_time`` are one value: give either to the constructor, or change ``dt``
    with `with_params` (a study sweeps ``ems.dt``).

    Raises
    ------
    DefinitionError
        The class declares a parameter ``dt`` of its own, or a rule reads ``p.dt``
        while the sample time is 0 (the rules would then run every solver step with
        ``p.dt = 0``).

    Examples
    --------
    >>> from emr import Var
    >>> class HalfHalf(RuleBasedStrategy):
    ...     inputs = {"i_dem": Var("A", "bus current demanded")}
    ...     discrete = {"i_fc": Var("A", "fuel-cell branch current reference")}
    ...     measures = {"i_dem": "ref:bus.i"}
    ...     supplies = {"i_fc": "reference:chop_fc.i_O"}
    ...     sample_time = 0.01
    ...     @staticmethod
    ...     def next_i_fc(p, i_dem):
    ...         return 0.5 * i_dem if i_dem > 0.0 else 0.0
    >>> HalfHalf("ems").sample_time, HalfHalf("ems").params.dt, HalfHalf("ems", sample_time=0.1).params.dt
    (0.01, 0.01, 0.1)
    """

    def __init_subclass__(cls, abstract: bool = False, **kw):
        super().__init_subclass__(abstract=abstract, **kw)
        if abstract or any(m in _TIMED for m in cls.Params.__mro__):
            return  # inherited from a strategy class (its Params subclassed or not)
        if SAMPLE_TIME in cls.Params.model_fields:
            raise DefinitionError(f"strategy class '{cls.__name__}': parameter '{SAMPLE_TIME}' is the sample "
                                  "time every rule-based strategy has (set sample_time); name yours otherwise")
        # the default is a placeholder: __init__ sets dt to the block's sample time
        field = Field(0.0, ge=0.0, description="sample time of the rules [s] (the block's sample_time)")
        cls.Params = create_model(f"{cls.__name__}Params", __base__=cls.Params, **{SAMPLE_TIME: (float, field)})
        _TIMED.add(cls.Params)

    def __init__(self, name: str, *, inverts: str | None = None, sample_time: float | None = None, **params):
        dt = params.pop(SAMPLE_TIME, None)
        if dt is not None and sample_time is not None and float(dt) != float(sample_time):
            raise DefinitionError(f"strategy '{name}': sample_time={sample_time} and {SAMPLE_TIME}={dt} differ "
                                  "(they are one value: give one)")
        ts = sample_time if sample_time is not None else dt if dt is not None else type(self).sample_time
        super().__init__(name, inverts=inverts, sample_time=ts, **params, **{SAMPLE_TIME: ts})
        if self.sample_time == 0.0:
            readers = sorted(r for r, fn in self.relations.items()
                             if SAMPLE_TIME in getattr(getattr(fn, "__code__", None), "co_names", ()))
            if readers:
                raise DefinitionError(f"strategy '{name}': rule(s) {', '.join(readers)} read p.{SAMPLE_TIME}, "
                                      "but the sample time is 0 (every solver step, of no fixed length): "
                                      "give sample_time > 0")

    def __setattr__(self, attr, value):
        # a subclass may set its sample time after __init__ (from a parameter of its own):
        # p.dt follows, so that the rules never read a stale period
        super().__setattr__(attr, value)
        if attr == "sample_time" and "params" in self.__dict__ and self.params.dt != value:
            super().__setattr__("params", self.params.model_copy(update={SAMPLE_TIME: float(value)}))

    def with_params(self, name: str | None = None, **changes) -> RuleBasedStrategy:
        """A new block of the same class with some parameters changed; ``dt`` changes the sample time."""
        values = self.params.model_dump()
        values.update(changes)
        ts = values.pop(SAMPLE_TIME)
        return type(self)(name or self.name, inverts=self.inverts, sample_time=ts, **values)


@register
@dataclass
class FixedRatio:
    """Ready-made distribution: constant ratios :math:`k_{D,j}` for the branches of a coupling.

    .. math:: y_{j,ref} = \\frac{k_{D,j}}{\\sum_l k_{D,l}}\\, y_{ref}

    Parameters
    ----------
    ratios : dict of str to float
        ``{branch variable: k_D}``, e.g. ``{"chop_fc.i_O": 0.7, "chop_bat.i_O": 0.3}``
        (any alias of the branch variable, ``"bus.i1"``, works).
    name : str
        Element name of the strategy block.
    """

    ratios: dict[str, float]
    name: str = "ems"

    def __post_init__(self):
        ratios, name = self.ratios, self.name
        if not isinstance(ratios, dict) or not ratios:
            raise InversionError(f"FixedRatio '{name}': give ratios as {{branch variable: k_D}}")
        for var, k in ratios.items():
            if not isinstance(k, (int, float)) or not math.isfinite(k):
                raise InversionError(f"FixedRatio '{name}': ratio of '{var}' must be a finite number, got {k!r}")
        if abs(sum(ratios.values())) < 1e-12:
            raise InversionError(f"FixedRatio '{name}': the ratios sum to 0 (they are normalised to sum 1)")
        self.ratios = dict(ratios)

    def build(self, graph) -> Strategy:
        """The strategy block: one constant output ``k_<j>`` per branch."""
        internals, rels, params, supplies = {}, {}, {}, {}
        for j, (var, k) in enumerate(self.ratios.items(), start=1):
            out = f"k_{j}"
            internals[out] = Var("-", f"distribution criterion k_D of '{var}'")
            params[out] = (float(k), f"ratio k_D of branch '{var}' [-]")
            rels[out] = define(f"def {out}(p):\n    return p.{out}\n", out, {})
            supplies[out] = f"{RATIO}:{var}"
        return make_block(self.name, STRATEGY_KIND, inverts=None, inputs={}, internals=internals,
                          relations=rels, params=params, base=Strategy,
                          attrs={"supplies": supplies, "measures": {}},
                          doc="Fixed-ratio distribution k_D (constant criteria).")

    def __repr__(self) -> str:
        return f"FixedRatio({self.ratios!r})"


def resolve_strategy(strategy, graph) -> Strategy | None:
    """The strategy block from a block, a factory with ``build(graph)`` or a callable.

    Raises
    ------
    InversionError
        A class given where an instance is wanted (``strategy=MyStrategy``), an object
        that is neither a strategy block nor a factory of one, or a block whose name an
        element of the graph already has.
    """
    if strategy is None:
        return None
    if isinstance(strategy, type):
        # a class is callable: called with the graph, it would take the graph for its name
        cname = strategy.__name__
        example = (f"{cname}({{branch: k_D, ...}})" if issubclass(strategy, FixedRatio)
                   else f"{cname}('ems')" if issubclass(strategy, ControlBlock) else f"{cname}(...)")
        raise InversionError(f"strategy={cname} is a class: pass an instance: {example}")
    st = strategy
    if not isinstance(st, ControlBlock):
        if hasattr(st, "build"):
            st = st.build(graph)
        elif callable(st):
            st = st(graph)
    if not isinstance(st, Strategy):
        raise InversionError(f"strategy {strategy!r} is neither a Strategy block (RuleBasedStrategy, "
                             f"FixedRatio) nor a factory returning one (got {type(st).__name__})")
    if st.name in graph.elements:
        raise InversionError(f"strategy '{st.name}': the graph already has an element of that name")
    return st


def coupling_branches(vg) -> dict[str, list[str]]:
    """The branches a strategy can give criteria to: ``{coupling output: [branch variables]}``.

    A coupling's relation that reads two variables or more (a bus current, the sum of
    its input currents) is a candidate for distribution; its arguments are its branches.
    Which ones a derivation distributes depends on its tuning paths: these are the
    branches that exist, for the message of a supply naming none of them.

    Parameters
    ----------
    vg : VariableGraph
        The graph's variables (``graph.variables()``).

    Examples
    --------
    >>> from inversion.examples import ev_two_source
    >>> coupling_branches(ev_two_source().variables())
    {'bus.i': ['chop_fc.i_O', 'chop_bat.i_O']}
    """
    out: dict[str, list[str]] = {}
    for q, info in vg.vars.items():
        el = vg.graph.elements.get(info.element)
        coupling = el is not None and el.kind in (COUPLING_MONO, COUPLING_MULTI)
        if coupling and info.relation and len(info.args or ()) >= 2:
            out[q] = list(info.args)
    return out


def describe_branches(vg, branches: dict[str, list[str]]) -> str:
    """``"bus.i of chop_fc.i_O (bus.i1), chop_bat.i_O (bus.i2)"`` for each coupling output, or ``"none"``."""
    return "; ".join(f"{y} of {named_branches(vg, bs)}" for y, bs in branches.items()) or "none"


def named_branches(vg, branches) -> str:
    """The branch variables with their other names: ``"chop_fc.i_O (bus.i1), chop_bat.i_O (bus.i2)"``."""
    aliases: dict[str, list[str]] = {}
    for alias, q in vg.alias.items():
        if alias != q:
            aliases.setdefault(q, []).append(alias)
    return ", ".join(f"{q} ({', '.join(sorted(aliases[q]))})" if aliases.get(q) else q for q in branches)


def unmatched_supplies(supplies, known) -> list[str]:
    """The ratio and reference supplies (``"ratio:<variable>"``) whose variable is not in ``known``."""
    return [f"{k[0]}:{k[1]}" for k in supplies if k[0] in (RATIO, REFERENCE) and k[1] not in known]


def stray_note(d, y: str, branches) -> str:
    """What a coupling's criterion error adds when the strategy supplies targets off its branches.

    Parameters
    ----------
    d : Derivation
        Its strategy and supplies.
    y : str
        The coupling's output whose reference is distributed (``"bus.i"``).
    branches : list of str
        The branches on a tuning path (canonical).

    Returns
    -------
    str
        ``"; strategy 'ems' supplies reference:L_bat.i, which is no branch of 'bus.i'
        (its branches: chop_fc.i_O (bus.i1), ...)"``, or ``""`` when every supply
        names one of them, an objective or a branch of another coupling (or there is
        no strategy).
    """
    if d.strategy is None:
        return ""
    # a supply for a branch of another coupling is no stray: that coupling reads it
    elsewhere = {b for bs in coupling_branches(d.variables).values() for b in bs}
    stray = unmatched_supplies(d.supplies, set(branches) | set(d.objectives) | elsewhere)
    if not stray:
        return ""
    return (f"; strategy '{d.strategy.name}' supplies {', '.join(stray)}, which is no branch of '{y}' "
            f"(its branches: {named_branches(d.variables, branches)})")


__all__ = ["Strategy", "RuleBasedStrategy", "FixedRatio", "coupling_branches", "describe_branches", "named_branches", "resolve_strategy",
           "stray_note", "unmatched_supplies", "RATIO", "SAMPLE_TIME", "REFERENCE", "WEIGHT"]
