"""Source of the numeric inversion of a relation, for a plant relation without declared inverse.

A relation affine in the argument to invert is solved exactly by one secant step; any
other by a Newton iteration on the relation itself, written as source lines of the
block (so that it runs in the compiled loop), started from the previous output or from
the solution scipy finds at a nominal point (`inversion.numeric`).  Either way a
`NumericInversionWarning` says that the element declares no ``inv__<out>__<arg>``.

Example
-------
>>> import warnings
>>> from emr.examples import ev_demo
>>> from inversion.blockspec import BlockSpec
>>> from inversion.rules.relations import rel_args
>>> g = ev_demo(); wheel = g.elements["wheel"]
>>> args = rel_args(wheel, "F", g.variables())
>>> with warnings.catch_warnings():
...     warnings.simplefilter("ignore")
...     method, lines = solver_source(wheel, "F", args, "T", {"T": "a", "v": "w_v"}, "y_ref", "test",
...                                   BlockSpec("inv"), "N*m", "T_ref")
>>> method, lines[0]
('affine', 'f0 = _f(PP, 0.0, w_v)')
"""
from __future__ import annotations

from emr import Var
from emr.elements import CONVERSION_MONO, CONVERSION_MULTI, SOURCE

from ..errors import InversionError, NumericInversionWarning
from ..numeric import is_affine, scipy_check
from ..warn import warn
from .relations import call_expr, one_output

#: Newton iterations of a numeric inversion per evaluation.
NEWTON_ITERS = 30


def solver_source(el, rel, args, la, exprs, target, owner, spec, unit, out_local, *, fname="_f", pname="PP",
                  res="a", bounds=("p.lo", "p.hi"), warm=True, tag=""):
    """Source lines setting ``res`` so that ``fname(pname, …) == target``, and the method used.

    Parameters
    ----------
    el : Element
        The plant element; ``rel`` its relation, ``args`` its `rel_args`, ``la`` the local
        name of the argument solved for.
    exprs : dict of str to str
        Expression of every other argument in the block's source.
    target : str
        Expression of the value wanted for the relation.
    owner : str
        The block, for messages.
    spec : BlockSpec
        The block being made: gets the Newton start (``guess``) and, when ``warm``, the
        discrete state ``prev`` holding the previous output ``out_local`` (unit ``unit``).
    fname, pname, res, bounds, tag : str
        Names in the generated source: the relation's dispatcher, its parameters, the
        result, the clip bounds of the iterate, a suffix keeping several solves apart.
    warm : bool
        Start the iteration from the previous output rather than the scipy solution.

    Returns
    -------
    method : {"affine", "newton"}
    lines : list of str
    """
    if la is None:
        raise InversionError(f"{owner}: path variable not found among the arguments of '{rel}'")  # pragma: no cover
    if any(local in el.groups for local, _ in args):
        raise InversionError(f"{owner}: relation '{rel}' takes a group of variables; it can only be distributed")
    one_output(el, rel, owner)
    fn = el.relations[rel]
    p_el = el.params.as_tuple()
    affine = is_affine(fn, p_el, [loc for loc, _ in args], la)
    at0 = call_expr(args, {**exprs, la: "0.0"})
    at1 = call_expr(args, {**exprs, la: "1.0"})
    f0, slope = f"f0{tag}", f"slope{tag}"
    if affine:
        if el.kind in (CONVERSION_MONO, CONVERSION_MULTI, SOURCE):
            warn(f"element '{el.name}' ({type(el).__name__}) declares no inverse "
                 f"inv__{rel}__{la}: relation '{rel}' is affine in '{la}' and is solved by one exact "
                 "secant step", NumericInversionWarning)
        # f(a) = f0 + slope a: exact; a vanishing slope (a singular inverse) keeps a = 0
        return "affine", [f"{f0} = {fname}({pname}, {at0})",
                          f"{slope} = {fname}({pname}, {at1}) - {f0}",
                          f"{res} = 0.0",
                          f"if abs({slope}) > 1e-12:",
                          f"    {res} = ({target} - {f0}) / {slope}"]
    guess = scipy_check(fn, p_el, [loc for loc, _ in args], la, el.name, rel)
    warn(f"element '{el.name}' ({type(el).__name__}) declares no inverse inv__{rel}__{la}: relation "
         f"'{rel}' is solved for '{la}' by a Newton iteration (checked with scipy at a nominal point)",
         NumericInversionWarning)
    spec.params[f"guess{tag}"] = (guess, "start of the Newton iteration before the first sample")
    x, h = f"x{tag}", f"h{tag}"
    at_x = call_expr(args, {**exprs, la: x})
    at_xh = call_expr(args, {**exprs, la: f"{x} + {h}"})
    if warm:
        spec.discrete["prev"] = Var(unit, "previous output (start of the Newton iteration)")
        spec.add("next_prev", [out_local], f"return {out_local}")
        start = [f"{x} = prev", f"if not ({x} - {x} == 0.0):", f"    {x} = p.guess{tag}"]
    else:
        start = [f"{x} = p.guess{tag}"]
    return "newton", start + [
        f"for _k in range({NEWTON_ITERS}):",
        f"    r = {fname}({pname}, {at_x}) - {target}",
        f"    {h} = 1e-7 * (1.0 + abs({x}))",
        f"    d = ({fname}({pname}, {at_xh}) - {target} - r) / {h}",
        "    if abs(d) < 1e-12:",
        "        break",  # singular: keep the last iterate, the clip below bounds it
        "    step = r / d",
        f"    {x} = _clip({x} - step, {bounds[0]}, {bounds[1]})",
        f"    if abs(step) <= 1e-10 * (1.0 + abs({x})):",
        "        break",
        f"{res} = {x}"]


__all__ = ["NEWTON_ITERS", "solver_source"]
