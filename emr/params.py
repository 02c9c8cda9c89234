"""Frozen, validated parameter models of elements.

Every element class carries a nested ``Params`` model (pydantic 2, ``frozen=True``,
``extra="forbid"``): a typo in a parameter name is an error, a change is made with
``model_copy(update=...)``.  At compile time a parameter set becomes a named tuple
of floats (and float arrays for tables) that the generated numba code reads.
"""
from __future__ import annotations

import difflib
import re
from collections import namedtuple
from typing import Any

import numpy as np
from pydantic import BaseModel, ConfigDict, ValidationError

from .errors import ParameterError

_TUPLE_TYPES: dict[type, type] = {}


class Params(BaseModel):
    """Base class of element parameters: frozen, no unknown keyword, every field documented."""

    model_config = ConfigDict(frozen=True, extra="forbid", arbitrary_types_allowed=True)

    def as_tuple(self):
        """The parameters as a named tuple for the compiled loop.

        Floats stay floats, sequences become tuples of floats (tables: numba indexes
        them like arrays, but they are values, where an array would be reference
        counted at every unpacking inside the loop), booleans and integers become
        floats so that numba sees one numeric type.
        """
        cls = type(self)
        names = tuple(cls.model_fields)
        if cls not in _TUPLE_TYPES:
            # a class defined inside a function has '<locals>' in its qualified name
            tname = re.sub(r"\W", "_", cls.__qualname__) + "_t"
            # numba needs a non-empty tuple; namedtuple refuses a leading underscore
            _TUPLE_TYPES[cls] = namedtuple(tname, names or ("no_parameters",))
        values = [_numeric(getattr(self, n)) for n in names] or [0.0]
        return _TUPLE_TYPES[cls](*values)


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
