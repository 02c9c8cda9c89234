"""Relations with several outputs: the ``computes`` decorator and who computes what.

A relation computes one variable and is named after it (``u_a``, ``d_i``, ``next_z``).
One whose outputs share their computation (a Park transform giving ``d`` and ``q``, a
strategy's split giving three powers) is declared once, under a name of its own, and
returns a tuple bound in order to the variables its decorator names:

.. code-block:: python

    @staticmethod
    @emr.computes("d", "q")
    def park(p, theta, alpha, beta):
        c, s = math.cos(theta), math.sin(theta)
        return c * alpha + s * beta, -s * alpha + c * beta

Its outputs are the *keys* it fills in the element's relations namespace: an algebraic
variable (an imposed port variable or an internal), or ``next_<z>`` for the update of a
discrete state.  A relation's outputs are all algebraic or all updates (they are
computed at different times of a step); a derivative (``d_<x>``) and the audit's
``loss``, ``stored`` and ``supplied`` keep a relation of their own.  A plain relation
is its own single output.  One key has one producer: `producers` reports a key two
relations claim.
"""
from __future__ import annotations

from collections.abc import Callable, Mapping

from .errors import DefinitionError

#: The attribute `computes` sets on a relation: the tuple of its outputs.
OUTPUTS = "__emr_outputs__"
#: Outputs a relation of several may not name: each has its relation of its own.
SINGLE_ONLY = ("loss", "stored", "supplied")


def computes(*outputs: str):
    """Declare a relation returning a tuple bound, in order, to ``outputs``.

    Parameters
    ----------
    *outputs : str
        Two or more distinct local names: algebraic variables of the element (imposed
        port variables, internals) or updates ``next_<z>`` of its discrete states.

    Returns
    -------
    callable
        A decorator marking the function (or the ``staticmethod``) it is given.

    Raises
    ------
    DefinitionError
        Fewer than two outputs, a name that is no identifier, a name given twice, a
        derivative or an audit relation.

    Examples
    --------
    >>> @computes("x", "y")
    ... def polar(p, r, phi):
    ...     return r * phi, r
    >>> polar.__emr_outputs__
    ('x', 'y')
    """
    where = f"computes{tuple(outputs)!r}"
    if len(outputs) < 2:
        raise DefinitionError(f"{where}: a relation of several outputs names two or more; a relation of one is "
                              "named after its variable (no decorator)")
    for name in outputs:
        if not isinstance(name, str) or not name.isidentifier():
            raise DefinitionError(f"{where}: output {name!r} is no variable name")
        if name.startswith("d_"):
            raise DefinitionError(f"{where}: '{name}' is a derivative: each state's derivative is a relation of "
                                  "its own")
        if name in SINGLE_ONLY:
            raise DefinitionError(f"{where}: '{name}' belongs to the energy audit, which reads it from a relation "
                                  f"of its own named '{name}'")
    twice = sorted({n for n in outputs if outputs.count(n) > 1})
    if twice:
        raise DefinitionError(f"{where}: {', '.join(map(repr, twice))} named twice")
    kinds = {n.startswith("next_") for n in outputs}
    if len(kinds) > 1:
        raise DefinitionError(f"{where}: mixes algebraic variables and updates of discrete states (next_...), "
                              "which are computed at different times of a step")

    def mark(fn):
        inner = fn.__func__ if isinstance(fn, staticmethod) else fn
        if not callable(inner):
            raise DefinitionError(f"{where} decorates {fn!r}, which is no function")
        setattr(inner, OUTPUTS, tuple(outputs))
        return fn
    return mark


def outputs_of(rel: str, fn: Callable) -> tuple[str, ...]:
    """The keys relation ``rel`` computes: those of its `computes`, else ``(rel,)``."""
    out = getattr(fn, OUTPUTS, None)
    return tuple(out) if out else (rel,)


def is_multi(fn: Callable) -> bool:
    """Whether ``fn`` is a relation of several outputs (declared by `computes`)."""
    return bool(getattr(fn, OUTPUTS, None))


def producers(relations: Mapping[str, Callable]) -> tuple[dict[str, tuple[str, int | None]], list[str]]:
    """Who computes each key, and the keys claimed twice.

    Returns
    -------
    owner : dict of str to (str, int or None)
        ``{key: (relation, position)}``; the position in the relation's tuple, None for a
        plain relation.
    problems : list of str
        One sentence per key two relations claim (naming both and the key).
    """
    owner: dict[str, tuple[str, int | None]] = {}
    problems = []
    # plain relations first: a multi-output relation claiming the name of one is the one reported
    for rel, fn in sorted(relations.items(), key=lambda kv: is_multi(kv[1])):
        multi = is_multi(fn)
        for k, key in enumerate(outputs_of(rel, fn)):
            if key in owner:
                other = owner[key][0]
                problems.append(f"variable '{key}' is computed by two relations, '{other}' and '{rel}': one "
                                "relation computes a variable")
                continue
            owner[key] = (rel, k if multi else None)
    return owner, problems


__all__ = ["OUTPUTS", "SINGLE_ONLY", "computes", "is_multi", "outputs_of", "producers"]
