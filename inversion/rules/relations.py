"""How the rules read a plant relation: its arguments as graph variables, its inverse, its groups.

Small functions shared by every rule: the arguments of a relation as ``(local, canonical
variable)`` pairs, the group of a coupling that several path variables belong to, the
source text of a call, the arguments of a declared inverse, and a state's initial value.

Example
-------
>>> from emr.examples import ev_demo
>>> g = ev_demo()
>>> vg = g.variables()
>>> rel_args(g.elements["L"], "d_i", vg)
[('i', 'L.i'), ('u_in', 'bat.u'), ('u_out', 'chop.u_h')]
>>> call_expr(rel_args(g.elements["L"], "d_i", vg), {"i": "meas", "u_in": "w_u_in", "u_out": "a"})
'meas, w_u_in, a'
"""
from __future__ import annotations

import inspect

import numpy as np
from emr.relations import is_multi, outputs_of

from ..errors import InversionError


def rel_args(el, rel, vg) -> list[tuple[str, str | None]]:
    """The arguments of relation ``rel`` of ``el``: ``(local, canonical variable)``; a group gives None."""
    out = []
    for local in el.relation_args(rel):
        if local == "t":
            out.append(("t", "t"))
        elif local in el.groups:
            out.append((local, None))
        else:
            out.append((local, vg.alias.get(f"{el.name}.{local}", f"{el.name}.{local}")))
    return out


def one_output(el, rel, owner: str) -> None:
    """Refuse relation ``rel`` of ``el`` where a rule reads it as a function of one output.

    Raises
    ------
    InversionError
        ``rel`` computes several outputs (`emr.computes`), naming them.
    """
    fn = el.relations[rel]
    if is_multi(fn):
        raise InversionError(f"{owner}: relation '{rel}' of element '{el.name}' ({type(el).__name__}) computes "
                             f"several outputs ({', '.join(outputs_of(rel, fn))}); this rule reads relations of "
                             "one output only")


def picked(el, rel, position) -> str:
    """The suffix picking the output of ``rel`` at ``position`` from its call: ``"[1]"``, or ``""``."""
    return "" if position is None or not is_multi(el.relations[rel]) else f"[{int(position)}]"


def group_of(el, rel, vg, preds) -> str | None:
    """The group argument of relation ``rel`` holding every variable of ``preds``, or None."""
    if rel is None:
        return None
    for local in el.relation_args(rel):
        if local in el.groups:
            members = {vg.alias.get(f"{el.name}.{m}", f"{el.name}.{m}") for m in el.groups[local]}
            if set(preds) <= members:
                return local
    return None


def call_expr(args, exprs) -> str:
    """Source of the argument list of a call: the expression of each argument, in order."""
    return ", ".join(exprs[local] for local, _ in args)


def var_local(q: str) -> str:
    """The local part of a qualified variable name (``"L.i"`` → ``"i"``)."""
    return q.split(".", 1)[1] if "." in q else q


def inverse_args(inv) -> list[str]:
    """Argument names of a declared inverse ``inv__<out>__<arg>(p, <out>, …)`` after ``p``."""
    return list(inspect.signature(inv).parameters)[1:]


def initial_value(graph, q: str) -> float:
    """Initial value of state ``q`` of ``graph`` (0 for a variable that is no state)."""
    el, _, local = q.partition(".")
    return float(graph.elements[el].initial_state().get(local, 0.0))


def is_number(v) -> bool:
    """An int or float, not a bool."""
    return isinstance(v, (int, float)) and not isinstance(v, bool)


def is_table(v) -> bool:
    """A ``(times, values)`` reference: a pair whose first item is one-dimensional."""
    return isinstance(v, (tuple, list)) and len(v) == 2 and np.ndim(v[0]) == 1


__all__ = ["call_expr", "group_of", "initial_value", "inverse_args", "is_number", "is_table", "one_output", "picked",
           "rel_args", "var_local"]
