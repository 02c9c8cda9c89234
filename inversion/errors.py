"""Errors and warnings of the inversion-based control derivation.

Every error names the object at fault: the objective, the tuning input, the element
inverted, the coupling without criteria, the controller with a bad gain.
"""
from __future__ import annotations

from emr.errors import EMRError


class InversionError(EMRError):
    """The control cannot be derived from the graph and the options given."""


class UnreachableObjectiveError(InversionError):
    """No tuning input acts on an objective through the variable graph.

    Parameters
    ----------
    message : str
        What went wrong.
    objective : str
        Canonical name of the objective.
    inputs : list of str
        The tuning inputs that were tried.
    """

    def __init__(self, message: str, *, objective: str, inputs: list[str]):
        super().__init__(message)
        self.objective = objective
        self.inputs = list(inputs)


class CriterionError(InversionError):
    """A distribution or weighting needs a criterion that no strategy supplies."""


class GainError(InversionError, ValueError):
    """A controller gain or limit is of the wrong sign, not finite or inconsistent."""


class NumericInversionWarning(UserWarning):
    """An element declares no closed-form inverse: it is inverted by a Newton iteration."""


class HeldTuningInputWarning(UserWarning):
    """An inversion reads a tuning input's own held output: stable only below a bound.

    ``i_L,ref = i_O,ref / m`` with ``m`` the held control output closes, through the
    one-step hold and the current controller, a discrete loop of gain
    :math:`k_p i_L / u_h` (``u_h`` the converter's inductor-side voltage); it is stable
    only while that gain is below 1, i.e. :math:`i_L < u_h / k_p`.
    """


class OffChainPathWarning(UserWarning):
    """A tuning path crosses a variable off the power chain (a source's reaction or state)."""


class InitialStateWarning(UserWarning):
    """An objective starts far from its reference: the control ramps the reference up."""


class LoopSeparationWarning(UserWarning):
    """An inner loop is not faster than its outer loop by the stated separation factor."""


__all__ = ["InversionError", "UnreachableObjectiveError", "CriterionError", "GainError",
           "NumericInversionWarning", "LoopSeparationWarning", "HeldTuningInputWarning", "OffChainPathWarning",
           "InitialStateWarning"]
