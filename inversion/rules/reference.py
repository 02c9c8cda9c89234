"""Rule of the objectives: the block whose inputs are their references (and their rates).

Each objective's reference is an input of one block ``ref`` (a number is its default,
``(times, values)`` or a callable a run input kept in `Control.inputs`), or the strategy
output supplying ``reference:<objective>``.  A law using the rate of its reference reads
the input ``<ref>_rate``, derived here where the reference is known (`reference_rate`).
"""
from __future__ import annotations

import math

import numpy as np

from emr import Var

from ..blocks import make_block
from ..errors import CriterionError, InversionError
from ..kinds import STRATEGY_KIND
from ..strategy import REFERENCE
from .relations import is_number


def reference_block(d, asm) -> None:
    """Add the reference block and offer each objective its reference.

    Sets ``asm.objective_sources`` (and the rates' inputs, ``asm.objective_rates`` and
    ``asm.rate_how``), and the run inputs of references given as samples or functions.

    Raises
    ------
    CriterionError
        A reference to come from a strategy that does not supply it.
    InversionError
        A reference that is none of the forms accepted, or not finite.
    """
    inputs = {}
    ref_name = asm.unique("ref")
    taken = set()
    for q, ref in d.objectives.items():
        info = d.variables.vars[q]
        if (REFERENCE, q) in d.supplies:
            asm.used_supplies.add((REFERENCE, q))
            asm.objective_sources[q] = d.supplies[(REFERENCE, q)]
            continue
        if isinstance(ref, str):
            if ref == "strategy":
                raise CriterionError(f"objective '{d.objective_names[q]}': its reference is to come from "
                                     f"the strategy, but no strategy supplies 'reference:{q}'")
            raise InversionError(f"reference of objective '{d.objective_names[q]}': {ref!r} is neither "
                                 "'strategy' nor a number, a (times, values) pair or a callable")
        local = info.local if info.local not in taken else f"{info.element}_{info.local}"
        taken.add(local)
        desc = f"reference of {q} [{info.unit}]"
        if is_number(ref):
            if not math.isfinite(ref):
                raise InversionError(f"reference of objective '{q}' is {ref}: give a finite value")
            inputs[local] = Var(info.unit, desc, float(ref))
        else:
            inputs[local] = Var(info.unit, desc, required=True)
            if ref is not None:
                asm.run_inputs[f"{ref_name}.{local}"] = ref
        asm.objective_sources[q] = f"{ref_name}.{local}"
        rate, how = reference_rate(ref)
        asm.objective_rates[q] = f"{ref_name}.{local}_rate"
        if how is None:
            # given at run time (or as an array on the step grid): no rate is known here; the rate input
            # is an optional feedforward, corrected by the controllers' differentiator of the reference
            inputs[f"{local}_rate"] = Var(f"{info.unit}/s", f"rate of the reference of {q} (optional "
                                          "feedforward of the sliding modes, corrected by their filter)", 0.0)
            continue
        inputs[f"{local}_rate"] = Var(f"{info.unit}/s", f"rate of the reference of {q} (feedforward of "
                                      "the sliding modes)", 0.0)
        asm.rate_how[q] = f"{ref_name}.{local}_rate, {how}"
        if rate is not None:
            asm.run_inputs[f"{ref_name}.{local}_rate"] = rate
    if inputs:
        asm.elements.append(make_block(ref_name, STRATEGY_KIND, inverts=None, inputs=inputs, internals={},
                                       relations={}, doc="References of the objectives (run-time inputs)."))
    for q, src in asm.objective_sources.items():
        asm.offer(q, src)


def reference_rate(ref):
    """The rate of an objective's reference, as a run input, and how it is obtained.

    Returns ``(value, how)``: for ``(times, values)`` the derivative of the samples by
    `numpy.gradient` (centred differences inside, one-sided at the ends); for a callable
    a centred difference of it (step 1e-4 s); for a number 0 (a constant; the input
    ``<ref>_rate`` may be given at run time with a trajectory); ``(None, None)`` when the
    reference is given at run time or as an array on the step grid (no rate known here).

    Examples
    --------
    >>> reference_rate(([0.0, 1.0, 2.0], [0.0, 2.0, 4.0]))
    ((array([0., 1., 2.]), array([2., 2., 2.])), 'numpy.gradient of the reference samples')
    >>> reference_rate(None)
    (None, None)
    """
    if is_number(ref):
        return None, "0 for a constant reference (feed it at run time with a trajectory)"
    if callable(ref):
        h = 1e-4

        def rate(t, f=ref, h=h):
            return (np.asarray(f(t + h), dtype=float) - np.asarray(f(t - h), dtype=float)) / (2.0 * h)
        return rate, "centred difference of the reference function (h = 1e-4 s)"
    if isinstance(ref, (tuple, list)) and len(ref) == 2:
        t, v = (np.asarray(ref[0], dtype=float), np.asarray(ref[1], dtype=float))
        if t.ndim == 1 and v.shape == t.shape and t.size >= 2:
            return (t.copy(), np.gradient(v, t)), "numpy.gradient of the reference samples"
        if t.ndim == 1 and v.shape == t.shape:
            return (t.copy(), np.zeros_like(v)), "0 (a reference of one sample)"
    return None, None


__all__ = ["reference_block", "reference_rate"]
