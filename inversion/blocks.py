"""Control blocks built per instance from small source templates.

A derived block (a controller under an inductor, the inverse of a chopper, the
distribution of a bus current) is an ordinary `emr.ControlBlock`: declared inputs,
states, discrete states and outputs, and relations that are plain scalar Python.
Because its number of inputs and the plant relation it inverts change from one
graph to the next, its class is made here: the relations are written as source text
and executed once, the plant relations they call are bound as numba dispatchers,
and the gains become fields of a frozen `emr.Params` model.  The block then compiles
with the plant through the same generated loop (`emr.codegen`).
"""
from __future__ import annotations

import math
from collections.abc import Callable

from pydantic import Field, create_model

from emr import ControlBlock, Params, Var
from emr.cache import register_memory
from emr.errors import CompileError
from emr.jit import define_functions, jitted

from .errors import InversionError

#: Helpers every template may call: saturation and the sign/boundary-layer switch.
HELPERS = '''
def _clip(x, lo, hi):
    if x < lo:
        return lo
    if x > hi:
        return hi
    return x

def _reach_lo(lo, hi, r0, r1):
    a = min(r0, r1)
    b = max(r0, r1)
    if not b - a > 1e-9 * (1.0 + abs(a) + abs(b)):
        return lo
    return min(max(lo, a), hi)

def _reach_hi(lo, hi, r0, r1):
    a = min(r0, r1)
    b = max(r0, r1)
    if not b - a > 1e-9 * (1.0 + abs(a) + abs(b)):
        return hi
    return max(min(hi, b), lo)

def _switch(s, phi):
    if phi > 0.0:
        r = s / phi
        if r > 1.0:
            return 1.0
        if r < -1.0:
            return -1.0
        return r
    if s > 0.0:
        return 1.0
    if s < 0.0:
        return -1.0
    return 0.0
'''

#: The helpers of `HELPERS`.  ``_reach_lo``/``_reach_hi`` are the bounds of a reference: its
#: limits within the range the chain below reaches (`inversion.rules.ranges`), the limits
#: alone where that range is degenerate (the tuning input has no authority there, a ratio
#: times a voltage of 0) or lies beyond them.
HELPER_NAMES = ("_clip", "_switch", "_reach_lo", "_reach_hi")

# One namespace (math and the helpers as dispatchers), filled once: bounded by
# construction.  Registered with emr's caches so that `emr.clear_caches` empties it too.
_HELPER_NS: dict = {}
register_memory("inversion.blocks.helpers", _HELPER_NS.clear, lambda: len(_HELPER_NS))


def helper_namespace() -> dict:
    """Namespace with `_clip` and `_switch` as numba dispatchers (shared by every block)."""
    if not _HELPER_NS:
        raw = define_functions(HELPERS, HELPER_NAMES, {"math": math}, "inversion-helpers")
        _HELPER_NS["math"] = math
        for name in HELPER_NAMES:
            _HELPER_NS[name] = jitted(raw[name])
    return _HELPER_NS


def define_all(source: str, names, env: dict, block: str) -> dict[str, Callable]:
    """Execute ``source`` (``def`` statements) on the helpers and ``env``; return ``names``.

    The source is registered for tracebacks as ``<inversion-block NAME hash>`` (see
    `emr.jit.define_functions`).

    Raises
    ------
    InversionError
        The source does not parse (a name from the graph that is no identifier).
    """
    try:
        return define_functions(source, names, {**helper_namespace(), **env}, f"inversion-block {block}")
    except CompileError as exc:
        raise InversionError(f"block '{block}': {exc}") from None


def define(source: str, name: str, env: dict) -> Callable:
    """Execute ``source`` (one or more ``def``) in a namespace built on ``env``; return ``name``."""
    return define_all(source, [name], env, name)[name]


def make_block(name: str, kind: str, *, inverts: str | None, inputs: dict[str, Var],
               internals: dict[str, Var], relations: dict[str, Callable],
               states: dict[str, Var] | None = None, discrete: dict[str, Var] | None = None,
               params: dict[str, tuple[float, str]] | None = None, sample_time: float = 0.0,
               doc: str = "", base: type = ControlBlock, attrs: dict | None = None) -> ControlBlock:
    """Create the class of one derived block and return its instance.

    Parameters
    ----------
    name : str
        Element name of the block in the closed graph.
    kind : str
        One of the control kinds of `emr.ControlBlock`.
    inverts : str or None
        Model element the block inverts (drawn under it).
    inputs, internals, states, discrete : dict of str to Var
        Declarations; ``internals`` are the block's outputs.
    relations : dict of str to callable
        Relations by name (an output, ``d_<state>``, ``next_<z>``).
    params : dict of str to (value, description)
        Gains and constants; they become a frozen `emr.Params` model.
    sample_time : float
        Period of the discrete updates [s] (0: every step).
    doc : str
        Docstring of the generated class (the equation it implements).
    base : type
        Base class (`emr.ControlBlock` or a strategy base).
    attrs : dict
        Extra class attributes.
    """
    # derived limits are often unbounded: the derived parameters may be infinite (never NaN)
    fields = {k: (float, Field(float(v), description=d, json_schema_extra={"allow_inf": True}))
              for k, (v, d) in (params or {}).items()}
    model = create_model(f"{_camel(name)}Params", __base__=Params, **fields)
    body = {"Params": model, "inputs": dict(inputs), "internals": dict(internals),
            "states": dict(states or {}), "discrete": dict(discrete or {}), "kind": kind,
            "__doc__": doc or f"Derived control block '{name}'.", "__module__": __name__}
    body.update({k: staticmethod(v) for k, v in relations.items()})
    body.update(attrs or {})
    cls = type(_camel(name), (base,), body)
    return cls(name, inverts=inverts, sample_time=sample_time)


def _camel(name: str) -> str:
    return "".join(part.capitalize() or "_" for part in name.split("_")) or "Block"


__all__ = ["define", "define_all", "helper_namespace", "make_block"]
