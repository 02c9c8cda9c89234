"""A small builder of source text: lines and indented blocks, for every emitter.

`SourceWriter.line` appends a line at the current depth; `SourceWriter.block` writes a
header, indents what is written inside the ``with`` and, for languages with braces,
closes it.  No emitter writes indentation by hand.
"""
from __future__ import annotations

from contextlib import contextmanager


class SourceWriter:
    """Lines of source text at a current indentation depth.

    Parameters
    ----------
    indent : str
        One level of indentation.

    Examples
    --------
    >>> w = SourceWriter()
    >>> with w.block("def f(a):"):
    ...     w.line("return a")
    >>> print(w.text(), end="")
    def f(a):
        return a
    """

    def __init__(self, indent: str = "    "):
        self.indent = indent
        self.depth = 0
        self.lines: list[str] = []

    def line(self, text: str = "") -> None:
        """Append ``text`` as one line at the current depth (an empty line stays empty)."""
        self.lines.append(self.indent * self.depth + text if text else "")

    @contextmanager
    def block(self, header: str, close: str | None = None):
        """Write ``header``, indent what the ``with`` body writes, then write ``close`` if given."""
        self.line(header)
        self.depth += 1
        try:
            yield self
        finally:
            self.depth -= 1
        if close is not None:
            self.line(close)

    def text(self) -> str:
        """The source written so far, one newline after each line."""
        return "\n".join(self.lines) + "\n"


__all__ = ["SourceWriter"]
