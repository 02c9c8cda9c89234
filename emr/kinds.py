"""Control-block kinds, declared by the layer that defines the blocks, with how to draw them.

The EMR formalism fixes the kinds of the power level (source, accumulation, conversion,
coupling: `emr.elements`), but not those of the control level: `inversion` declares its
own (a direct inversion, a controller, a distribution…), a user's package declares its
own (an observer).  A `emr.ControlBlock`'s ``kind`` is any name of the form
`KIND_PATTERN`; this module holds no list of them, only a registry that each layer fills
with the kinds it defines and what a diagram needs to draw them: data only (a legend
label, a shape name, colours, a size), so that the layer defining a kind does not
import the layer that draws it.  `diagrams` reads it; a kind not registered is drawn
with the generic control pictogram, with a warning naming it.

Examples
--------
>>> kind = register_control_kind("doc-observer", "observer", fill="#C8F0C8")
>>> control_kind("doc-observer").shape, control_kind("no-such-kind") is None
('parallelogram', True)
>>> register_control_kind("doc-observer", "observer", fill="#C8F0C8") is kind   # the same again: no conflict
True
"""
from __future__ import annotations

import re
from dataclasses import dataclass

from .errors import DefinitionError

#: What a control kind's name looks like: lower-case words joined by ``-`` or ``_``.
KIND_PATTERN = re.compile(r"[a-z][a-z0-9]*(?:[-_][a-z0-9]+)*")
#: The kind of a `emr.ControlBlock` that declares none: drawn as the generic control block.
GENERIC = "control"
#: The shapes of the control level a diagram draws (``shared/EMR.md``, "Control"): a
#: parallelogram, one crossed by an oblique bar (a controller), two overlapped ones (a
#: distribution; mirrored: a weighting), and a band (a strategy).
SHAPES = ("parallelogram", "barred-parallelogram", "pair", "mirrored-pair", "band")


@dataclass(frozen=True)
class ControlKind:
    """How a diagram draws the blocks of one control kind.

    Attributes
    ----------
    name : str
        The kind (a block's ``kind``).
    label : str
        What the legend calls it.
    shape : str
        One of `SHAPES`.
    fill, stroke : str or None
        Colours (``"#RRGGBB"``); None for the control level's palette.
    size : (float, float) or None
        Width and height of the pictogram before it grows for its name; None for the
        generic size.
    """

    name: str
    label: str
    shape: str = "parallelogram"
    fill: str | None = None
    stroke: str | None = None
    size: tuple[float, float] | None = None


_REGISTRY: dict[str, ControlKind] = {}


def check_kind_name(kind, owner: str) -> str | None:
    """What is wrong with ``kind`` as the name of a control kind (None: nothing); ``owner`` names its user."""
    if not isinstance(kind, str) or not KIND_PATTERN.fullmatch(kind):
        return (f"{owner}: control kind {kind!r} must be lower-case words joined by '-' or '_' "
                f"(e.g. 'observer', 'inversion-direct')")
    return None


def register_control_kind(name: str, label: str, *, shape: str = "parallelogram", fill: str | None = None,
                          stroke: str | None = None, size: tuple[float, float] | None = None) -> ControlKind:
    """Declare control kind ``name`` and how to draw it; return its `ControlKind`.

    Registering the same kind again with the same attributes is no conflict (a module
    imported twice).

    Raises
    ------
    DefinitionError
        A name that is no kind name, a shape not in `SHAPES`, a colour that is no
        ``#RRGGBB``, or a kind already registered with other attributes.
    """
    problem = check_kind_name(name, "register_control_kind")
    if problem:
        raise DefinitionError(problem)
    if shape not in SHAPES:
        raise DefinitionError(f"control kind '{name}': shape {shape!r} is none of {', '.join(SHAPES)}")
    for what, colour in (("fill", fill), ("stroke", stroke)):
        if colour is not None and not re.fullmatch(r"#[0-9A-Fa-f]{6}", str(colour)):
            raise DefinitionError(f"control kind '{name}': {what} {colour!r} is no '#RRGGBB' colour")
    if size is not None:
        size = (float(size[0]), float(size[1]))
    kind = ControlKind(name, str(label), shape, fill, stroke, size)
    old = _REGISTRY.get(name)
    if old is not None and old != kind:
        raise DefinitionError(f"control kind '{name}' is already registered as {old}; not as {kind}")
    return _REGISTRY.setdefault(name, kind)


def control_kind(name: str) -> ControlKind | None:
    """The registered `ControlKind` of ``name``, or None."""
    return _REGISTRY.get(name)


def control_kinds() -> tuple[ControlKind, ...]:
    """Every registered control kind, in the order registered."""
    return tuple(_REGISTRY.values())


__all__ = ["GENERIC", "KIND_PATTERN", "SHAPES", "ControlKind", "check_kind_name", "control_kind", "control_kinds",
           "register_control_kind"]
