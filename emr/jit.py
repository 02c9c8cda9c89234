"""Executing and compiling a generated loop: plain Python, or numba dispatchers.

`build` runs the source of `emr.codegen.generate` as plain Python or binds it to numba
dispatchers (relations inlined at numba IR level, the table look-up and the helpers
called); `compile_loop` compiles them for the types of a run, from or into the
persistent cache of `emr.cache`.  The source is executed by `emr.generated.define_functions`
(kept here by name too), which registers it with `linecache`, so that tracebacks and
`inspect.getsource` show it.
"""
from __future__ import annotations

import warnings

import numpy as np

from .cache import LRU
from .generated import define_functions, register_source
from .inputs import segment


#: The functions of a loop module (``_eval_step`` is ``_eval`` under its own name).
FUNCTIONS = ("_eval", "_eval_step", "_update", "_loop")
#: Functions only some loops define (the Jacobian of the linearly implicit Euler step).
OPTIONAL = ("_jacobian",)


def functions_of(text: str) -> tuple[str, ...]:
    """The names of `FUNCTIONS` and of the `OPTIONAL` functions ``text`` defines."""
    return FUNCTIONS + tuple(f for f in OPTIONAL if f"\ndef {f}(" in text)
#: numba options of the entry points and of the functions only compiled code calls; the
#: latter go without the CPython and C wrappers (a third of the compile time of a relation)
OUTER = {"nogil": True}
INNER = {"nogil": True, "no_cpython_wrapper": True, "no_cfunc_wrapper": True}
RELATION = {"nogil": True, "inline": "always", "no_cpython_wrapper": True, "no_cfunc_wrapper": True}


def module_source(source: str) -> str:
    """The generated source with ``_eval_step``, a copy of ``_eval`` under its own name.

    numba's on-disk cache names its files after the Python function: two dispatchers of
    one function with other options would share one entry.
    """
    start = source.index("def _eval(")
    end = source.index("\ndef ", start)
    return source + "\n" + source[start:end].replace("def _eval(", "def _eval_step(", 1) + "\n"


def build(source: str, relations: dict, compiled: bool, *, name: str = "graph", cache: bool | None = None,
          types: str = ""):
    """Execute the generated source; with ``compiled`` every function is numba-jitted.

    Parameters
    ----------
    source : str
        The source `generate` returned.
    relations : dict of str to callable
        The relations it calls.
    compiled : bool
        numba dispatchers (compiled by `compile_loop` or at their first call), or plain
        Python.
    name : str
        Name of the graph, for the file name of the source in tracebacks.
    cache : bool or None
        Keep the compiled code on disk (`emr.cache`); None: ``$EMR_CACHE`` decides.
    types : str
        Names of the argument types the loop is compiled for (the parameter tuples): part
        of the cache key, so that an entry's index only names types a process that
        compiles the same key has made.

    Returns
    -------
    dict
        The namespace holding ``_eval`` (``_eval_call`` is the same function, for the
        adaptive solvers), ``_eval_step`` (``_eval`` as the loop calls it on a sampled
        step, compiled without the Python wrapper), ``_update`` and ``_loop``.

    Notes
    -----
    Parameters are arguments of the loop, not constants of the source: a graph compiled
    again with other parameter values (a sweep, a merged element) has the same source and
    relations, and reuses the compiled functions.
    """
    text = module_source(source)
    label = f"emr-loop {name}"
    # the program's constant tables (the RK4 tableau); imported here, emr.codegen imports this module
    from .codegen.program import RK_TABLES

    base: dict = {**RK_TABLES, "np": np}
    if not compiled:
        ns = define_functions(text, functions_of(text), {**base, "_segment": segment, **relations}, label)
        ns["_eval_call"] = ns["_eval"]
        ns["_cache"] = None
        return ns
    from . import cache as disk

    on_disk = disk.enabled(cache)
    # keyed by what the loop computes, not by the relation objects: a relation whose code
    # was replaced in place (IPython's autoreload), or a helper it reaches edited, is a new
    # key; the same relations made again (a graph built anew) are the same key.  Objects
    # the key only names (`emr.cache.key`'s ``opaque``) add their identities
    opaque: list = []
    loop_key = disk.key(text, {"_segment": segment, **relations}, _options(types), opaque)
    key = (loop_key, on_disk, tuple(id(o) for o in opaque))
    hit = _BUILD_CACHE.get(key)
    if hit is not None:
        return dict(hit[0])
    ns = _jit(text, relations, label, base, on_disk, types, loop_key)
    # the named objects are kept with the entry so that their ids stay theirs
    _BUILD_CACHE[key] = (dict(ns), tuple(relations.values()), tuple(opaque))
    return ns


def _options(types: str) -> str:
    # the numba options of the loop and its relations, and the argument types it is
    # compiled for: part of its key
    return repr((OUTER, INNER, RELATION, types))


def _jit(text, relations, label, base, on_disk, types="", loop_key=None):
    import numba

    from . import cache as disk

    # the relations are inlined at numba IR level into the one pasted evaluation of _loop
    # (and into _eval); the table look-up is called, not inlined: the loop looks a piece
    # up once per sample of its table (docs/codegen.md)
    env = {**base, "_segment": jitted(segment)}
    env.update({name: _called(fn) for name, fn in relations.items()})
    entry = None
    if on_disk:
        if loop_key is None:
            loop_key = disk.key(text, {"_segment": segment, **relations}, _options(types))
        entry = disk.load_module(text, loop_key, env)
    if entry is not None:
        py, path = entry
        opts = {"cache": True}
    else:
        py, path = define_functions(text, functions_of(text), env, label), None
        opts = {}
    ns = {"_eval": numba.njit(**OUTER, **opts)(py["_eval"]),
          # on a sampled step: a call, not a second pasted copy (see emr.codegen.program.loop_function)
          "_eval_step": numba.njit(**INNER, **opts)(py["_eval_step"]),
          "_update": numba.njit(**INNER, **opts)(py["_update"]),
          **{f: numba.njit(**INNER, **opts)(py[f]) for f in OPTIONAL if f in py},
          "_loop": numba.njit(**OUTER, **opts)(py["_loop"])}
    # the loop calls _eval_step and _update by their global names: the dispatchers
    py["_loop"].__globals__.update(ns)
    ns["_eval_call"] = ns["_eval"]
    ns["_cache"] = None if path is None else {"path": path, "text": text, "relations": relations,
                                              "label": label, "base": base, "types": types}
    return ns


def compile_loop(ns: dict, calls: dict[str, tuple]) -> bool:
    """Compile dispatchers of a namespace of `build` for the types of sample arguments.

    Parameters
    ----------
    ns : dict
        Namespace returned by ``build(..., compiled=True)``; updated in place when a damaged
        cache entry had to be compiled again.
    calls : dict of str to tuple
        ``{function name: arguments}``: each function is compiled for the numba types of
        its arguments, without being called.

    Returns
    -------
    bool
        Whether every function came from the persistent cache.  A damaged entry (files
        that do not load) is removed and compiled again, with a `emr.cache.CacheWarning`;
        numba's own errors (a relation it cannot type) propagate.
    """
    import numba
    from numba.core.errors import NumbaError

    from . import cache as disk

    sigs = {fn: tuple(numba.typeof(a) for a in args) for fn, args in calls.items()}
    try:
        for fn, sig in sigs.items():
            ns[fn].compile(sig)
    except NumbaError:
        raise
    except Exception as exc:  # a damaged entry: pickles or object code that do not load
        entry = ns.get("_cache")
        if entry is None:
            raise
        warnings.warn(f"damaged compile cache entry '{entry['path']}' ({type(exc).__name__}: {exc}): "
                      "compiling it again", disk.CacheWarning, stacklevel=2)
        disk.purge(entry["path"])
        fresh = _jit(entry["text"], entry["relations"], entry["label"], entry["base"], True, entry["types"])
        broken = ns["_loop"]
        # the loop kept in memory for reuse is the broken one too
        for kept in [ns] + [hit[0] for hit in _BUILD_CACHE.values() if hit[0].get("_loop") is broken]:
            kept.update({k: v for k, v in fresh.items() if k in kept})
        for fn, sig in sigs.items():
            ns[fn].compile(sig)
        return False
    return all(sum(ns[fn].stats.cache_hits.values()) > 0 for fn in sigs)


#: Compiled loops kept for reuse (a few MB of machine code each), least recently used dropped.
BUILD_CACHE_SIZE = 32
#: numba dispatchers kept per function (`jitted`, and the relations as the loop calls them);
#: each holds the machine code compiled for it, and a graph's loop holds its own anyway.
DISPATCHER_CACHE_SIZE = 1024
_BUILD_CACHE = LRU("emr.jit.build", BUILD_CACHE_SIZE)
_JIT_CACHE = LRU("emr.jit.jitted", DISPATCHER_CACHE_SIZE)
_CALLED_CACHE = LRU("emr.jit.relations", DISPATCHER_CACHE_SIZE)



def _dispatcher(memo: LRU, fn, options: dict):
    # one dispatcher per function and what it computes: the function alone would keep
    # the machine code of its former __code__ after a reload patched it in place
    from . import cache as disk

    opaque: list = []
    key = (fn, disk.fingerprint(fn, opaque), tuple(id(o) for o in opaque))
    hit = memo.get(key)
    if hit is None:
        import numba
        # the named objects are kept with the entry so that their ids stay theirs
        hit = memo[key] = (numba.njit(**options)(fn), tuple(opaque))
    return hit[0]


def jitted(fn):
    """The numba dispatcher of ``fn``, callable from Python and compiled code alike.

    One per function and fingerprint (`emr.cache.fingerprint`), shared by every graph and
    generated block that uses it: a function whose code or helpers changed gets a new one.
    """
    return _dispatcher(_JIT_CACHE, fn, {"nogil": True})


def _called(fn):
    # the dispatcher of a relation as the generated code calls it: inlined at numba IR
    # level, without the CPython and C wrappers, which it never uses
    return _dispatcher(_CALLED_CACHE, fn, RELATION)


def locate_typing_error(graph, relations: dict, params):
    """The relation of ``graph`` numba cannot compile, found by compiling each on its own.

    Each relation the loop calls (``relations``, from `emr.codegen.generate`) is compiled
    with the types the loop gives it: the element's parameter tuple (from ``params``),
    floats, and tuples of floats for grouped arguments.  Returns ``(element, relation
    name, numba error)`` for the first that fails, or None.
    """
    import numba
    from numba.core.errors import NumbaError

    from .codegen.program import relation_name

    for k, el in enumerate(graph.elements.values()):
        for rel, fn in el.relations.items():
            if relations.get(relation_name(el.name, rel)) is not fn:
                continue
            types = [numba.typeof(params[k])]
            for a in el.relation_args(rel):
                types.append(numba.types.UniTuple(numba.float64, len(el.groups[a])) if a in el.groups
                             else numba.float64)
            try:
                numba.njit(fn).compile(tuple(types))
            except NumbaError as err:
                return el, rel, err
    return None


def first_lines(exc, n: int = 8) -> str:
    """The first ``n`` non-blank lines of an error message, without terminal colours."""
    import re
    text = re.sub(r"\x1b\[[0-9;]*m", "", str(exc)).strip()
    lines = [ln for ln in text.splitlines() if ln.strip()]
    return "\n".join(lines[:n]) + ("\n..." if len(lines) > n else "")


__all__ = ["BUILD_CACHE_SIZE", "DISPATCHER_CACHE_SIZE", "FUNCTIONS", "OPTIONAL", "build", "compile_loop", "define_functions", "first_lines", "functions_of", "jitted",
           "locate_typing_error", "module_source", "register_source"]
