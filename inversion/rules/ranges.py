"""Limits carried up the chain: the range a tuning input's limits leave to every reference above it.

A tuning input limited to ``[m_lo, m_hi]`` (a chopper's ratio in ``[0, 1]``) bounds
everything the chain above it can reach.  Each derived block that inverts a relation
``y = f(a, w)`` also evaluates the relation *forward* at the two ends of the range of
``a``, with the same measurements ``w`` its inverse reads:

.. math:: y \\in [\\min(f(a_{lo}, w), f(a_{hi}, w)),\\ \\max(f(a_{lo}, w), f(a_{hi}, w))]

(the relations of a chain are monotonic in their path variable over a range).  An
accumulation's controller gives the range of its state at equilibrium,
:math:`f_X(a_{lo|hi}, w, x) = 0` solved for ``x`` by one secant step through ``x = 0``
and ``x = 1`` (exact for the library's affine relations; it reads no measurement of
``x``, which a static loop feeds from the reference); an undamped accumulation (an inductor without
resistance, a chassis) can reach any state, and its range is unbounded.  A coupling
adds its branches' ranges, :math:`y \\in \\sum_k a_k [y_{k,lo}, y_{k,hi}] + \\sum_{off}
a_j y_j`.

The block above clips the reference it computes to that range, intersected with the
limits given for the variable.  So a controller two blocks above a limited tuning input
knows when the chain below cannot follow, and its anti-windup (`inversion.laws`:
back-calculation through the saturated output) acts on that: a speed loop whose chopper
sits at ``m = 0`` stops integrating instead of winding up.

The ranges are computed at run time from measurements only, never from references, so
they add no algebraic loop.  Which variables carry a range is decided before the blocks
are built (`carried_set`): a variable carries one when the block inverting its relation
is a controller, a direct inversion or a distribution, and every path variable entering
the relation is bounded (limits given on both sides, or a range carried).
"""
from __future__ import annotations

import math

import networkx as nx

from emr import Var

from .relations import var_local

#: The rules whose blocks compute the range of the variable they invert.
CARRYING = ("controller", "direct", "distribution")


def carried_set(d, rules) -> frozenset[str]:
    """The path variables whose inverting block computes the range reachable from below.

    Parameters
    ----------
    d : Derivation
        Resolved inputs (paths, limits).
    rules : sequence of Rule
        The rules the derivation applies (`inversion.rules.RULES`).
    """
    from . import rule_for

    out: set[str] = set()
    vg = d.variables
    for x in nx.topological_sort(d.order):
        if x in d.tunings or x in d.objectives:
            continue
        preds = list(d.order.predecessors(x))
        el = d.graph.elements[vg.vars[x].element]
        if rule_for(d, x, preds, el, rules).name not in CARRYING:
            continue
        if all(a in out or all(math.isfinite(v) for v in d.limit(a)) for a in preds):
            out.add(x)
    return frozenset(out)


def take_range(asm, spec, a: str, unit: str, tag: str = "") -> bool:
    """Declare in ``spec`` the inputs receiving the range carried for ``a``; False when it has none.

    The inputs ``rng0<tag>``, ``rng1<tag>`` (the two ends, in either order) are fed once
    the block computing them is built (`feed_ranges`).
    """
    if a not in asm.carried:
        return False
    for end in (0, 1):
        local = f"rng{end}{tag}"
        spec.inputs[local] = Var(unit, f"end {end} of the range of '{a}' the chain below reaches")
        asm.range_feeds.append((f"{spec.name}.{local}", a, end))
    return True


def bounds(carried: bool, lo: str, hi: str, tag: str = "") -> tuple[str, str]:
    """Expressions of the effective bounds: the limits ``lo``, ``hi`` within the carried range, if any.

    Where the carried range lies beyond the limits, the limits win (a boost converter's
    current under a sagging bus); where it is degenerate, a single value (a ratio times a
    voltage of 0: the tuning input has no authority there), the limits alone apply
    (``_reach_lo``/``_reach_hi`` of `inversion.blocks.HELPERS`).
    """
    if not carried:
        return lo, hi
    r0, r1 = f"rng0{tag}", f"rng1{tag}"
    return f"_reach_lo({lo}, {hi}, {r0}, {r1})", f"_reach_hi({lo}, {hi}, {r0}, {r1})"


def clip(expr: str, carried: bool, lo: str, hi: str, tag: str = "") -> str:
    """Source clipping ``expr`` to its effective bounds (`bounds`)."""
    a, b = bounds(carried, lo, hi, tag)
    return f"_clip({expr}, {a}, {b})"


def offer_range(asm, spec, y: str, unit: str, args: list[str], lines: tuple[list[str], list[str]]) -> None:
    """Add to ``spec`` the two relations giving the range of ``y``, and record where it comes from.

    ``lines`` holds the source of each end (its last line returns it); ``args`` are the
    block variables they read (never a reference: a range depends on measurements only).
    """
    if y not in asm.carried:
        return
    local = var_local(y)
    names = []
    for end, body in enumerate(lines):
        name = f"{local}_reach{end}"
        spec.internals[name] = Var(unit, f"'{y}' with the path variable below at end {end} of its range")
        spec.add(name, list(args), "\n    ".join(body))
        names.append(f"{spec.name}.{name}")
    asm.ranges[y] = (names[0], names[1])


def finite_guard(a0: str, a1: str, end: int) -> list[str]:
    """Lines returning the unbounded end (``-inf`` for end 0, ``inf`` for end 1) unless both bounds are finite."""
    inf = "-math.inf" if end == 0 else "math.inf"
    return [f"A0 = {a0}", f"A1 = {a1}",
            "if not (A0 > -math.inf and A1 < math.inf):",
            f"    return {inf}"]


def limit_note(d, asm, a: str, carried: bool) -> str:
    """How the reference computed for ``a`` is limited, for `inversion.control.Control.describe`."""
    lo, hi = d.limit(a)
    parts = []
    if math.isfinite(lo) or math.isfinite(hi):
        parts.append(f"[{lo:.4g}, {hi:.4g}] as given")
    if carried:
        parts.append("the range the chain below reaches (carried up from the tuning input's limits)")
    return " and ".join(parts) if parts else "unlimited"


def declare_limited(blk, out: str, raw: str, loop) -> None:
    """Declare on the block's class which output is limited, for the run's saturation check.

    ``loop`` is (settling time [s], block) of the loop the output lies inside, or None:
    `emr.saturation` warns when the output stays at its limit longer than that.
    """
    if loop is None or not math.isfinite(loop[0]):
        return
    # the class is this block's own (made per instance by inversion.blocks.make_block)
    type(blk).limited = {**(type(blk).limited or {}), out: (raw, float(loop[0]), str(loop[1]))}


def feed_ranges(asm) -> None:
    """Feed every block's range inputs from the block that computes them."""
    for target, a, end in asm.range_feeds:
        asm.feeds[target] = asm.ranges[a][end]


__all__ = ["CARRYING", "bounds", "carried_set", "clip", "declare_limited", "feed_ranges", "finite_guard", "limit_note", "offer_range", "take_range"]
