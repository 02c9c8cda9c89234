"""inversion — inversion-based control derived automatically from an EMR graph.

>>> from emr.examples import ev_demo
>>> from inversion import derive_control
>>> control = derive_control(ev_demo(), objectives={"chassis.v": 15.0}, tuning=["chop.m"])
>>> " → ".join(control.paths[0])
'chop.m → chop.u_h → L.i → chop.i_O → mot.T → gear.T_out → wheel.F → chassis.v'
"""
from . import kinds  # noqa: F401 - registers the control kinds inversion declares (emr.kinds)
from .laws import IP, P, PI, PID, BacksteppingSMC, Controller, SlidingMode
from .control import Block, Control
from .derive import control_from_json, derive_control
from .errors import (CriterionError, GainError, HeldTuningInputWarning, InitialStateWarning, InversionError,
                     LoopSeparationWarning, NumericInversionWarning, OffChainPathWarning, UnreachableObjectiveError)
from .paths import TuningPath, find_path
from .strategy import FixedRatio, RuleBasedStrategy, Strategy

__all__ = ["derive_control", "control_from_json", "Control", "Block", "Controller", "P", "PI", "PID", "IP", "SlidingMode",
           "BacksteppingSMC", "FixedRatio", "RuleBasedStrategy", "Strategy", "TuningPath", "find_path",
           "InversionError", "UnreachableObjectiveError", "CriterionError", "GainError",
           "NumericInversionWarning", "LoopSeparationWarning", "HeldTuningInputWarning", "InitialStateWarning",
           "OffChainPathWarning"]
