"""Frozen, validated parameter models of elements.

Every element class carries a nested ``Params`` model (pydantic 2, ``frozen=True``,
``extra="forbid"``): a typo in a parameter name is an error, a change is made with
``model_copy(update=...)``.  Every value must be finite (an infinite voltage is a typo
that would only show as NaN in a run) unless its field allows infinities with
``Field(..., json_schema_extra={"allow_inf": True})`` (a limit that may be unbounded).
At compile time a parameter set becomes a named tuple of floats (and tuples of floats
for tables) that the generated numba code reads.

Examples
--------
>>> from pydantic import Field
>>> class Limits(Params):
...     gain: float = Field(1.0, description="gain [-]")
...     hi: float = Field(float("inf"), description="upper limit [A]", json_schema_extra={"allow_inf": True})
>>> build_params(Limits, "ctl", {"gain": float("inf")})
Traceback (most recent call last):
...
emr.errors.ParameterError: element 'ctl': parameter 'gain' [gain [-]]: Value error, is inf: parameters must be finite (a field that may be infinite declares json_schema_extra={'allow_inf': True}) (got inf)
>>> build_params(Limits, "ctl", {}).hi
inf
"""
from __future__ import annotations

import difflib
import hashlib
import re
import sys
from collections import namedtuple
from typing import Any

import numpy as np
from pydantic import (
    BaseModel,
    ConfigDict,
    ValidationError,
    ValidationInfo,
    field_validator,
)

from .cache import LRU
from .errors import ParameterError

#: The named-tuple class of each Params class (one per class: derived blocks make new
#: ones), the least recently used dropped beyond the bound; `_tuple_type` finds the
#: registered class again.
_TUPLE_TYPES = LRU("emr.params.tuple_types", 1024)


class Params(BaseModel):
    """Base class of element parameters: frozen, no unknown keyword, every field documented."""

    model_config = ConfigDict(frozen=True, extra="forbid", arbitrary_types_allowed=True)

    @field_validator("*", mode="after")
    @classmethod
    def _finite(cls, value: Any, info: ValidationInfo):
        field = cls.model_fields.get(info.field_name) if info.field_name else None
        extra = field.json_schema_extra if field is not None else None
        _check_finite(value, isinstance(extra, dict) and bool(extra.get("allow_inf")))
        return value

    def as_tuple(self):
        """The parameters as a named tuple for the compiled loop.

        Floats stay floats, sequences become tuples of floats (tables: numba indexes
        them like arrays, but they are values, where an array would be reference
        counted at every unpacking inside the loop), booleans and integers become
        floats so that numba sees one numeric type.
        """
        cls = type(self)
        names = tuple(cls.model_fields)
        tuple_type = _TUPLE_TYPES.get(cls)
        if tuple_type is None:
            tuple_type = _TUPLE_TYPES[cls] = _tuple_type(cls, names)
        values = [_numeric(getattr(self, n)) for n in names] or [0.0]
        return tuple_type(*values)


def _tuple_type(cls, names):
    # One named tuple class per (class name, fields), registered as an attribute of this
    # module: numba keys its compiled code by the argument types, a named tuple type by its
    # class, and its on-disk cache pickles that class.  Pickled by reference (module and
    # name), the class is found again in a new process, where a class made afresh for
    # each Params class would never match, and the persistent cache never hit.  Params
    # classes of the same name and fields (a control block derived again) share the class.
    # A class defined inside a function has '<locals>' in its qualified name; numba needs
    # a non-empty tuple; namedtuple refuses a leading underscore.
    fields = names or ("no_parameters",)
    base = re.sub(r"\W", "_", f"{cls.__module__}.{cls.__qualname__}").strip("_") or "params"
    digest = hashlib.sha256(",".join(fields).encode()).hexdigest()[:8]
    tname = f"P_{base}_{digest}"
    known = _REGISTERED.get(tname)
    if known is not None and known._fields == fields:
        return known
    tuple_type = namedtuple(tname, fields)
    tuple_type.__module__ = __name__
    _REGISTERED[tname] = tuple_type
    setattr(sys.modules[__name__], tname, tuple_type)
    return tuple_type


# Not a cache: the named-tuple classes by name, which numba's disk cache pickles by
# reference (an attribute of this module).  Forgetting one would give its name to a new
# class; one per (Params class name, fields), so bounded by the models of the code.
_REGISTERED: dict[str, type] = {}


def _check_finite(value: Any, allow_inf: bool) -> None:
    if isinstance(value, (str, bytes)):
        return
    try:
        arr = np.asarray(value, dtype=np.float64)
    except (TypeError, ValueError):
        return  # not numeric: as_tuple says so at compile time
    if np.isnan(arr).any():
        raise ValueError("is NaN: parameters must be numbers")
    if not allow_inf and np.isinf(arr).any():
        raise ValueError("is inf: parameters must be finite (a field that may be infinite declares "
                         "json_schema_extra={'allow_inf': True})")


class NoParams(Params):
    """An element without parameters."""


def _numeric(value: Any):
    if isinstance(value, (list, tuple, np.ndarray)):
        return tuple(float(x) for x in np.asarray(value, dtype=np.float64).ravel())
    if isinstance(value, (bool, int, float, np.floating, np.integer)):
        return float(value)
    raise ParameterError(f"parameter value {value!r} is neither a number nor a table of numbers")


def build_params(model: type[Params], owner: str, values: dict[str, Any]) -> Params:
    """Validate ``values`` against ``model`` and raise one `ParameterError` naming ``owner``.

    Parameters
    ----------
    model : type of Params
        The element's parameter model.
    owner : str
        Element name, quoted in the message.
    values : dict
        Keyword arguments given by the user.
    """
    try:
        return model(**values)
    except ValidationError as exc:
        lines = []
        for err in exc.errors():
            loc = ".".join(str(x) for x in err["loc"]) or "(all)"
            field = model.model_fields.get(str(err["loc"][0])) if err["loc"] else None
            desc = f" [{field.description}]" if field is not None and field.description else ""
            if err["type"] == "extra_forbidden":
                known = ", ".join(model.model_fields) or "none"
                close = difflib.get_close_matches(loc, list(model.model_fields), n=1)
                hint = f"; did you mean '{close[0]}'?" if close else ""
                lines.append(f"unknown parameter '{loc}' (known: {known}{hint})")
            elif err["type"] == "missing":
                # the 'input' of a missing field is the whole keyword dict: not worth quoting
                lines.append(f"parameter '{loc}'{desc} is required")
            else:
                lines.append(f"parameter '{loc}'{desc}: {err['msg']} (got {err.get('input')!r})")
        raise ParameterError(f"element '{owner}': " + "; ".join(lines)) from None
