"""emr — Energetic Macroscopic Representation in Python.

Declare EMR graphs, check their causality, compile them into a fast simulation loop.

>>> import emr
>>> from emr.library import VoltageSource, Inductor, TorqueLoad
>>> isinstance(emr.Graph("demo"), emr.Graph)
True
"""
from .domains import DOMAINS, ELECTRICAL, HYDRAULIC, ROTATION, THERMAL, TRANSLATION, Domain, Quantity
from .elements import (Accumulation, ControlBlock, Element, MonoConversion, MonoCoupling, MultiConversion,
                       MultiCoupling, Source)
from .errors import (CausalityError, CompileError, DefinitionError, EMRError, InputError, LinkError,
                     ModelLoadError, ParameterError, SharedElementError, SimulationError, ToolNotFoundError)
from .graph import Graph, Link
from .params import Params
from .ports import EFFORT, FLOW, IN, OUT, Port, PortRef, Var
from . import modelfile, registry
from .cache import clear_memory as clear_caches
from .registry import register
from .relations import computes
from .results import EnergyAudit, Result
from .saturation import SaturationWarning
from .stability import StepWarning
from .study import Case, Study, StudyError

__version__ = "0.1.0"

__all__ = [
    "SaturationWarning",
    "Graph", "Link", "Element", "Source", "Accumulation", "MonoConversion", "MultiConversion",
    "MonoCoupling", "MultiCoupling", "ControlBlock", "Params", "Port", "PortRef", "Var",
    "Domain", "Quantity", "DOMAINS", "ELECTRICAL", "TRANSLATION", "ROTATION", "HYDRAULIC", "THERMAL",
    "EFFORT", "FLOW", "IN", "OUT", "EMRError", "CausalityError", "CompileError", "DefinitionError",
    "InputError", "LinkError", "ModelLoadError", "ParameterError", "SharedElementError", "SimulationError", "ToolNotFoundError",
    "modelfile", "registry", "register", "Case", "Study", "StudyError", "Result", "EnergyAudit", "StepWarning",
    "clear_caches", "computes",
]
