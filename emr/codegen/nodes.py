"""The statements and expressions of a generated program, independent of any language.

A program (`emr.codegen.program`) is a list of `Function`; a function's body is a list of
statements (`Assign`, `Update`, `Do`, `If`, `For`, `Loop`, `Return`, `Comment`, and the
two matrix statements `NewMatrix` and `InvertMatrix`) over expressions (`Name`, `Const`,
`Item`, `Row`, `Tuple`, `Call`, `BinOp`, `Neg`, `Compare`, `BoolOp`, `Not`).  Nothing
here is Python: an emitter (`emr.codegen.python`, and a C emitter alike) decides how each
node is written.  The nodes say only what is computed, in which order, and on which
array element, so that two emitters of one program compute the same numbers.

Arrays are indexed from 0, row-major; an `Item` with two indices reads a 2-D array, a
`Row` is one row of a 2-D array passed where a 1-D array is expected.  Names starting
with a letter are local variables or arguments; a `Call` names a function of the program,
a relation of the graph (its global name) or one of the intrinsics ``"max"`` and
``"abs"`` of floats.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import Union


# --- expressions ----------------------------------------------------------------------

@dataclass(frozen=True)
class Name:
    """A local variable, an argument or a constant table of the module (``RK_C``)."""

    id: str


@dataclass(frozen=True)
class Const:
    """A literal: a float, an int or a bool (written as the emitter's literal of it)."""

    value: float | int | bool


@dataclass(frozen=True)
class Item:
    """One element ``array[indices]`` of an array (one index per dimension)."""

    array: str
    indices: tuple


@dataclass(frozen=True)
class Row:
    """Row ``index`` of the 2-D array ``array``, as a 1-D array (a view, not a copy)."""

    array: str
    index: "Expr"


@dataclass(frozen=True)
class Tuple:
    """A tuple of values: a grouped argument of a relation."""

    items: tuple


@dataclass(frozen=True)
class Call:
    """A call of ``function`` with positional ``args``."""

    function: str
    args: tuple = ()


@dataclass(frozen=True)
class BinOp:
    """``left op right`` for ``op`` one of ``+ - * /`` (floats or ints) or ``%`` (non-negative ints)."""

    op: str
    left: "Expr"
    right: "Expr"


@dataclass(frozen=True)
class Neg:
    """``-operand``."""

    operand: "Expr"


@dataclass(frozen=True)
class Compare:
    """A chain of comparisons ``left op1 right1 op2 right2 ...`` (each operand evaluated once).

    ``ops`` are ``(op, right)`` pairs, op one of ``< <= > >= == !=``; a chain means the
    conjunction of its links, ``lo <= t < hi`` is ``lo <= t and t < hi``.
    """

    left: "Expr"
    ops: tuple


@dataclass(frozen=True)
class BoolOp:
    """``values[0] op values[1] op ...``, op ``"and"`` or ``"or"``, short-circuited."""

    op: str
    values: tuple


@dataclass(frozen=True)
class Not:
    """Logical negation."""

    operand: "Expr"


Expr = Union[Name, Const, Item, Row, Tuple, Call, BinOp, Neg, Compare, BoolOp, Not]


# --- statements -----------------------------------------------------------------------

@dataclass(frozen=True)
class Assign:
    """``targets = value``: one target, or several bound in order to a call's results.

    ``note`` is a comment the emitter writes beside the statement (the variable, its unit).
    """

    targets: tuple
    value: Expr
    note: str = ""


@dataclass(frozen=True)
class Update:
    """``target op= value`` (``op`` one of ``+ - * /``): an accumulation in place."""

    target: Expr
    op: str
    value: Expr


@dataclass(frozen=True)
class Do:
    """A call for its effect (its result, if any, dropped)."""

    call: Call


@dataclass(frozen=True)
class If:
    """``if condition: body else: orelse``."""

    condition: Expr
    body: list
    orelse: list = field(default_factory=list)


@dataclass(frozen=True)
class For:
    """``for var in start, start + 1, ..., stop - 1: body`` (integers)."""

    var: str
    start: Expr
    stop: Expr
    body: list


@dataclass(frozen=True)
class Loop:
    """An endless loop, left only by a `Return` of its body."""

    body: list


@dataclass(frozen=True)
class Return:
    """Return ``values`` (one value, or a tuple of several)."""

    values: tuple


@dataclass(frozen=True)
class Comment:
    """A comment line: why the next statements are there."""

    text: str


@dataclass(frozen=True)
class NewMatrix:
    """``name`` becomes a new float matrix of ``rows`` × ``cols``, contents undefined."""

    name: str
    rows: int
    cols: int


@dataclass(frozen=True)
class InvertMatrix:
    """The square float matrix ``name`` is replaced by its inverse."""

    name: str


Stmt = Union[Assign, Update, Do, If, For, Loop, Return, Comment, NewMatrix, InvertMatrix]


@dataclass(frozen=True)
class Param:
    """An argument of a generated function: its name and what it holds (for its reader)."""

    name: str
    doc: str


@dataclass
class Function:
    """A generated function: its name, its arguments in call order and its statements."""

    name: str
    params: list
    body: list
    doc: str = ""


# --- shorthands used to build programs ------------------------------------------------

def name(id: str) -> Name:
    """`Name` of ``id``."""
    return Name(id)


def const(value) -> Const:
    """`Const` of ``value``."""
    return Const(value)


def item(array: str, *indices) -> Item:
    """`Item` of ``array``; int indices become `Const`, str indices `Name`."""
    return Item(array, tuple(wrap(i) for i in indices))


def wrap(value) -> Expr:
    """An expression from a node, an int/float/bool (`Const`) or a str (`Name`)."""
    if isinstance(value, str):
        return Name(value)
    if isinstance(value, (bool, int, float)):
        return Const(value)
    return value


def add(a, b) -> BinOp:
    """``a + b``."""
    return BinOp("+", wrap(a), wrap(b))


def sub(a, b) -> BinOp:
    """``a - b``."""
    return BinOp("-", wrap(a), wrap(b))


def mul(a, b) -> BinOp:
    """``a * b``."""
    return BinOp("*", wrap(a), wrap(b))


def div(a, b) -> BinOp:
    """``a / b``."""
    return BinOp("/", wrap(a), wrap(b))


def mod(a, b) -> BinOp:
    """``a % b`` of non-negative integers."""
    return BinOp("%", wrap(a), wrap(b))


def cmp(left, op: str, right) -> Compare:
    """``left op right``."""
    return Compare(wrap(left), ((op, wrap(right)),))


def call(function: str, *args) -> Call:
    """`Call` of ``function`` on ``args`` (wrapped)."""
    return Call(function, tuple(wrap(a) for a in args))


def assign(target, value, note: str = "") -> Assign:
    """`Assign` of one target (a str is a `Name`)."""
    return Assign((wrap(target),), wrap(value), note)


__all__ = ["Assign", "BinOp", "BoolOp", "Call", "Comment", "Compare", "Const", "Do", "Expr", "For", "Function",
           "If", "InvertMatrix", "Item", "Loop", "Name", "Neg", "NewMatrix", "Not", "Param", "Return", "Row", "Stmt",
           "Tuple", "Update", "add", "assign", "call", "cmp", "const", "div", "item", "mod", "mul", "name", "sub", "wrap"]
