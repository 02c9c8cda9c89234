"""The inversion rules of EMR, one per kind of element met on a tuning path.

Each rule is a function ``apply(d, asm, x, preds, el)`` of the resolved inputs ``d``
(a frozen `inversion.resolve.Derivation`), the control being assembled ``asm``
(an `inversion.assembly.Assembly`), the path variable ``x`` whose reference is known
(``asm.references[x]``), the path variables ``preds`` entering the relation giving ``x``,
and the element ``el`` owning it.  It adds its block to ``asm`` and offers a reference
to every variable of ``preds`` (``shared/EMR.md``, "Inversion"):

* an accumulation gets a closed-loop controller (`controller`): the relation solved
  for the path variable, the disturbances compensated, the gains tuned from the
  element's own parameters unless given;
* a coupling relation linear in its branches, :math:`y = \\sum_k a_k y_k` (a node's
  sum, a differential's mean speed, Willis' relation), entered by several paths gets a
  distribution (`distribution`, criteria from the strategy);
* any other relation entered by one path variable gets a direct inversion (`direct`):
  the element's declared inverse, else an exact secant step on an affine relation,
  else a warm-started Newton iteration (`inversion.rules.solve`), with a
  `NumericInversionWarning`.

Where several references meet on one variable they are merged by a weighting
(`weighting`); a tuning input read by an inversion is read through an estimator
(`inversion.rules.reading.estimate`); the objectives' references come from one block
(`reference_block`).

`RULES` lists the rules in the order they are tried: the first whose ``applies``
accepts the relation is applied.  A new kind of element gets its rule by a `Rule`
given to ``derive_control(..., rules=[Rule("gear-pair", is_gear_pair, gear_pair)])``,
tried before the library's; registered by name (`register_rule`), it saves with the
control and loads again (docs/inversion.md, "Adding a rule").

Examples
--------
>>> from emr.examples import ev_demo
>>> from inversion.resolve import Derivation
>>> g = ev_demo()
>>> d = Derivation(g)
>>> rule_for(d, "chassis.v", ["wheel.F"], g.elements["chassis"]).name
'controller'
>>> rule_for(d, "wheel.F", ["gear.T_out"], g.elements["wheel"]).name
'direct'
"""
from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

from ..errors import InversionError
from .accumulation import FILTER_RATIO, controller, is_accumulation
from .coupling import distribution, is_distribution, weighting
from .direct import direct, is_single_path
from .reading import estimate, sensor, wire
from .reference import reference_block, reference_rate
from .solve import NEWTON_ITERS


@dataclass(frozen=True)
class Rule:
    """An inversion rule: where it applies, and the function building its block.

    Attributes
    ----------
    name : str
        Name of the rule (for messages).
    applies : callable
        ``applies(d, x, preds, el) -> bool``: whether the rule inverts the relation of
        ``el`` giving ``x``, entered by the path variables ``preds``.
    apply : callable
        ``apply(d, asm, x, preds, el) -> None``: adds the block to ``asm`` and offers a
        reference to every variable of ``preds``.
    """

    name: str
    applies: Callable
    apply: Callable


#: The rules, in the order tried.
RULES: tuple[Rule, ...] = (
    Rule("controller", is_accumulation, controller),
    Rule("distribution", is_distribution, distribution),
    Rule("direct", is_single_path, direct),
)

_REGISTRY: dict[str, Rule] = {}


def register_rule(rule: Rule) -> Rule:
    """Register ``rule`` under its name, so that a control derived with it saves and loads.

    A control's JSON (`inversion.Control.to_json`) names the rules it was derived with;
    `inversion.control_from_json` finds them here by name (a file never names code to
    import).  Registering the same rule again is no conflict; returns ``rule``.

    Raises
    ------
    InversionError
        ``rule`` is no `Rule`, or another rule is registered under its name.
    """
    if not isinstance(rule, Rule):
        raise InversionError(f"register_rule() takes an inversion.rules.Rule, got {type(rule).__name__}")
    old = _REGISTRY.get(rule.name)
    if old is not None and old != rule:
        raise InversionError(f"an inversion rule named '{rule.name}' is already registered ({old}); give the new "
                             "one another name")
    return _REGISTRY.setdefault(rule.name, rule)


def registered_rule(name: str) -> Rule:
    """The rule registered under ``name``.

    Raises
    ------
    InversionError
        No rule is registered under that name (the message lists those that are).
    """
    if name not in _REGISTRY:
        raise InversionError(f"no inversion rule is registered as {name!r} (registered: {', '.join(_REGISTRY)}); "
                             "import the package that registers it (inversion.rules.register_rule)")
    return _REGISTRY[name]


def rule_name(rule: Rule) -> str:
    """The name ``rule`` is registered under, to write it in a file.

    Raises
    ------
    InversionError
        ``rule`` is not registered (or another rule is, under its name).
    """
    if _REGISTRY.get(rule.name) != rule:
        raise InversionError(f"inversion rule '{rule.name}' is not registered, so a control derived with it cannot "
                             "be saved: register it with inversion.rules.register_rule(rule)")
    return rule.name


def resolve_rules(given) -> tuple[Rule, ...]:
    """The rules ``derive_control(rules=given)`` tries: those given (rules or registered names), then `RULES`.

    Raises
    ------
    InversionError
        An entry that is neither a `Rule` nor a registered name.
    """
    if given is None:
        return RULES
    if isinstance(given, (str, Rule)):
        given = [given]
    out = []
    for r in given:
        if isinstance(r, str):
            out.append(registered_rule(r))
        elif isinstance(r, Rule):
            out.append(r)
        else:
            raise InversionError(f"derive_control(rules=...): expected inversion.rules.Rule objects or registered "
                                 f"rule names, got {type(r).__name__} {r!r}")
    return (*out, *RULES)


for _rule in RULES:
    register_rule(_rule)


def rule_for(d, x, preds, el, rules=RULES) -> Rule:
    """The first rule of ``rules`` applying to the relation of ``el`` giving ``x``.

    Raises
    ------
    InversionError
        No rule applies (several path variables enter a relation no rule distributes).
    """
    for rule in rules:
        if rule.applies(d, x, preds, el):
            return rule
    info = d.variables.vars[x]
    raise InversionError(f"element '{el.name}' ({el.kind}): relation '{info.relation}' has several "
                         f"upstream path variables ({', '.join(preds)}); only a coupling can distribute")


__all__ = [
    "FILTER_RATIO",
    "NEWTON_ITERS",
    "RULES",
    "Rule",
    "register_rule",
    "registered_rule",
    "resolve_rules",
    "rule_name",
    "controller",
    "direct",
    "distribution",
    "estimate",
    "reference_block",
    "reference_rate",
    "rule_for",
    "sensor",
    "weighting",
    "wire",
]
