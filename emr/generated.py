"""Generated Python source, executed where a traceback and `inspect.getsource` can read it.

`define_functions` is the one place generated source is executed (the loop of
`emr.jit`, the derived control blocks of `inversion`, the relations `emr.forms` and the
couplings make per instance): it registers the source with `linecache` first
(`register_source`), so that tracebacks show its lines and its functions' source can be
read again (by `inspect`, and by the C translator `emr.codegen.ctranslate`).
"""
from __future__ import annotations

import hashlib
import linecache

from .errors import CompileError


def register_source(source: str, label: str) -> str:
    """Register generated ``source`` with `linecache`; returns its file name.

    The name is ``<label hash>`` (``<emr-loop fchev 1a2b3c4d>``), unique per source, so
    that a traceback through the generated code shows its lines and `inspect.getsource`
    finds them.
    """
    digest = hashlib.sha256(source.encode()).hexdigest()[:8]
    filename = f"<{label} {digest}>"
    # no modification time: linecache.checkcache keeps an entry without one
    linecache.cache[filename] = (len(source), None, source.splitlines(True), filename)
    return filename


def define_functions(source: str, names, env: dict, label: str) -> dict:
    """Execute generated ``source`` (``def`` statements) on top of ``env``; return ``names``.

    The source is registered with `linecache` under ``label`` (see `register_source`).

    Raises
    ------
    CompileError
        The source does not parse (a name from the graph that is no identifier), or does
        not define one of ``names``.
    """
    filename = register_source(source, label)
    try:
        code = compile(source, filename, "exec")
    except SyntaxError as exc:
        raise CompileError(f"generated source of '{label}' does not parse: {exc}\n{source}") from None
    ns = dict(env)
    exec(code, ns)  # noqa: S102 - the source is generated here from the element declarations
    missing = [n for n in names if n not in ns]
    if missing:
        raise CompileError(f"generated source of '{label}' defines no {', '.join(map(repr, missing))}")
    return {n: ns[n] for n in names}


__all__ = ["define_functions", "register_source"]
