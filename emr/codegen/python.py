"""The Python emitter: a `Program` written as Python source for numba (or plain Python).

Everything Python-specific is here: ``def`` and ``while True:``, ``range``, tuple
unpacking of a call's results, a row of an array as ``a[i]``, ``np.empty`` and
``np.linalg.inv`` for the two matrix statements, and the parentheses an expression needs
under Python's precedence.  Each statement's note becomes a trailing comment and each
function starts with comments naming its arguments, so that the source a traceback shows
explains itself.  The statements, their order and each operation's operands are the
program's: the numbers are the program's, whatever emits it.
"""
from __future__ import annotations

from .nodes import (Assign, BinOp, BoolOp, Call, Comment, Compare, Const, Do, For, Function, If, InvertMatrix,
                    Item, Loop, Name, Neg, NewMatrix, Not, Return, Row, Tuple, Update)
from .writer import SourceWriter

# binding strength of each expression under Python's grammar (higher binds tighter)
_OR, _AND, _NOT, _CMP, _ADD, _MUL, _NEG, _ATOM = range(1, 9)
_BINARY = {"+": _ADD, "-": _ADD, "*": _MUL, "/": _MUL, "%": _MUL}
#: The intrinsics of the program and their Python spelling (builtins of numba too).
INTRINSICS = {"max": "max", "abs": "abs"}


def expression(e, context: int = 0) -> str:
    """Python text of expression ``e``, in parentheses if it binds looser than ``context``."""
    text, strength = _expr(e)
    return f"({text})" if strength < context else text


def _expr(e) -> tuple[str, int]:
    if isinstance(e, Name):
        return e.id, _ATOM
    if isinstance(e, Const):
        if isinstance(e.value, bool):
            return ("True" if e.value else "False"), _ATOM
        text = repr(e.value)
        return text, (_NEG if text.startswith("-") else _ATOM)
    if isinstance(e, Item):
        return f"{e.array}[{', '.join(expression(i) for i in e.indices)}]", _ATOM
    if isinstance(e, Row):
        return f"{e.array}[{expression(e.index)}]", _ATOM
    if isinstance(e, Tuple):
        parts = [expression(i) for i in e.items]
        return "(" + ", ".join(parts) + ("," if len(parts) == 1 else "") + ")", _ATOM
    if isinstance(e, Call):
        fn = INTRINSICS.get(e.function, e.function)
        return f"{fn}({', '.join(expression(a) for a in e.args)})", _ATOM
    if isinstance(e, BinOp):
        s = _BINARY[e.op]
        # left-associative: an operand of equal strength needs parentheses on the right only
        return f"{expression(e.left, s)} {e.op} {expression(e.right, s + 1)}", s
    if isinstance(e, Neg):
        return f"-{expression(e.operand, _NEG)}", _NEG
    if isinstance(e, Compare):
        parts = [expression(e.left, _CMP + 1)]
        for op, right in e.ops:
            parts += [op, expression(right, _CMP + 1)]
        return " ".join(parts), _CMP
    if isinstance(e, BoolOp):
        s = _AND if e.op == "and" else _OR
        return f" {e.op} ".join(expression(v, s + 1) for v in e.values), s
    if isinstance(e, Not):
        # a comparison or a boolean under `not` is parenthesised for its reader
        return f"not {expression(e.operand, _ATOM)}", _NOT
    raise TypeError(f"no Python for expression {e!r}")


def statement(w: SourceWriter, s) -> None:
    """Write statement ``s`` at the writer's depth."""
    if isinstance(s, Assign):
        note = f"  # {s.note}" if s.note else ""
        w.line(f"{', '.join(expression(t) for t in s.targets)} = {expression(s.value)}{note}")
    elif isinstance(s, Update):
        w.line(f"{expression(s.target)} {s.op}= {expression(s.value)}")
    elif isinstance(s, Do):
        w.line(expression(s.call))
    elif isinstance(s, If):
        with w.block(f"if {expression(s.condition)}:"):
            statements(w, s.body)
        if s.orelse:
            with w.block("else:"):
                statements(w, s.orelse)
    elif isinstance(s, For):
        bounds = (expression(s.stop) if s.start == Const(0)
                  else f"{expression(s.start)}, {expression(s.stop)}")
        with w.block(f"for {s.var} in range({bounds}):"):
            statements(w, s.body)
    elif isinstance(s, Loop):
        with w.block("while True:"):
            statements(w, s.body)
    elif isinstance(s, Return):
        w.line("return " + ", ".join(expression(v) for v in s.values))
    elif isinstance(s, Comment):
        w.line(f"# {s.text}")
    elif isinstance(s, NewMatrix):
        w.line(f"{s.name} = np.empty(({s.rows}, {s.cols}))")
    elif isinstance(s, InvertMatrix):
        w.line(f"{s.name}[:, :] = np.linalg.inv({s.name})")
    else:
        raise TypeError(f"no Python for statement {s!r}")


def statements(w: SourceWriter, body) -> None:
    """Write the statements of a block (``pass`` for an empty one)."""
    if not body:
        w.line("pass")
    for s in body:
        statement(w, s)


def function(w: SourceWriter, fn: Function) -> None:
    """Write ``def`` of ``fn``, its arguments explained in comments, and its body."""
    with w.block(f"def {fn.name}({', '.join(p.name for p in fn.params)}):"):
        if fn.doc:
            w.line(f"# {fn.doc}")
        width = max(len(p.name) for p in fn.params)
        for p in fn.params:
            w.line(f"# {p.name.ljust(width)}  {p.doc}")
        statements(w, fn.body)
    w.line()


def emit(program) -> str:
    """Python source of ``program``: one ``def`` per function, in program order.

    The source reads the names ``np`` (numpy), ``_segment`` (`emr.inputs.segment`), the
    program's tables (``RK_C``, ...) and its relations from its module's globals.
    """
    w = SourceWriter()
    for fn in program.functions:
        function(w, fn)
    return w.text()


__all__ = ["INTRINSICS", "emit", "expression", "function", "statement", "statements"]
