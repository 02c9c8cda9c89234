"""Errors raised while drawing EMR diagrams; all derive from `emr.EMRError`."""
from __future__ import annotations

from emr.errors import EMRError, ToolNotFoundError


class DiagramError(EMRError):
    """A diagram cannot be drawn or written (bad argument, layout failure)."""


class UnknownKindWarning(UserWarning):
    """A control block's kind is registered by no layer (`emr.kinds`): it is drawn as a generic block."""


class GraphvizNotFoundError(DiagramError, ToolNotFoundError):
    """Graphviz's ``dot`` program, the layout engine of the diagrams, is not installed."""


class OutputPathError(DiagramError, OSError):
    """The SVG file cannot be written where asked.

    Parameters
    ----------
    path : str
        The path that could not be written.
    reason : str
        Why (the operating system's message).
    """

    def __init__(self, path: str, reason: str):
        self.path = path
        self.reason = reason
        super().__init__(f"cannot write diagram to '{path}': {reason}")
