"""The error hierarchy of `emr`: one base class and a few subclasses.

Every message names the object at fault (element, port, variable, file, line).
"""
from __future__ import annotations


class EMRError(Exception):
    """Base class of every error raised by `emr`."""


class DefinitionError(EMRError, TypeError):
    """An element class breaks a rule of its EMR type (raised when the class is defined)."""


class ParameterError(EMRError, ValueError):
    """A parameter is missing, unknown, out of bounds or of the wrong type."""


class LinkError(EMRError, ValueError):
    """Two ports cannot be linked (unknown port, domain mismatch, port already linked)."""


class CausalityError(EMRError):
    """The graph breaks the causality rules; ``problems`` lists every one found.

    Parameters
    ----------
    graph : str
        Name of the graph checked.
    problems : list of Problem
        Every problem found, each naming the elements, ports and variables involved.
    """

    def __init__(self, graph: str, problems: list):
        self.graph = graph
        self.problems = list(problems)
        lines = [f"graph '{graph}' has {len(self.problems)} causality problem(s):"]
        lines += [f"  - {p}" for p in self.problems]
        super().__init__("\n".join(lines))


class SharedElementError(EMRError):
    """One element object sits in two graphs that need it in two different causal forms.

    Parameters
    ----------
    element : str
        The element.
    graphs : tuple of str
        The graph holding it in its current form, then the graph needing another.
    forms : tuple of str
        The two forms, in the same order.
    """

    def __init__(self, element: str, graphs: tuple[str, str], forms: tuple[str, str]):
        self.element, self.graphs, self.forms = element, tuple(graphs), tuple(forms)
        super().__init__(
            f"element '{element}' is in graph '{graphs[0]}' in its '{forms[0]}' form, and graph '{graphs[1]}' "
            f"needs its '{forms[1]}' form: an element has one causal form at a time (its ports and relations "
            f"are the form's); give graph '{graphs[1]}' an element of its own (copy.copy(element) or "
            "element.with_params())")


class CompileError(EMRError):
    """The graph cannot be compiled (missing inputs, bad solver options)."""


class InputError(EMRError, ValueError):
    """A run input (tuning input, reference, cycle) is unknown or malformed."""


class SimulationError(EMRError):
    """A run stopped before its end; the rows computed so far are kept in ``result``.

    Parameters
    ----------
    message : str
        What went wrong, naming time, variable and element.
    t : float
        Simulation time at which the run stopped [s].
    variable : str or None
        Qualified name of the first non-finite variable, if any.
    element : str or None
        Element owning that variable.
    result : Result or None
        Everything logged up to the stop.
    stable_dt : float or None
        For an explicit fixed-step method, its stable step estimated at the last finite
        logged state (`emr.stability`) [s]; None where it was not estimated.
    """

    def __init__(self, message: str, *, t: float, variable: str | None = None,
                 element: str | None = None, result=None, stable_dt: float | None = None):
        super().__init__(message)
        self.t = t
        self.variable = variable
        self.element = element
        self.result = result
        self.stable_dt = stable_dt


class ToolNotFoundError(EMRError):
    """A program a feature needs is not installed (Graphviz's ``dot`` for the diagrams)."""


class ModelLoadError(EMRError):
    """A model reference (``file.py:function`` or a registered name) cannot be loaded."""
