"""Palette, fonts and sizes of the EMR pictograms (``shared/EMR.md``, "Reference palette").

Sizes are SVG user units (1 unit = 1 px = 1 Graphviz point).  The power level's kinds
are the formalism's and drawn here; a control kind is drawn as the layer that declares
it registered it (`emr.kinds.register_control_kind`), read by `control_style`, and a
kind no layer registered with the generic control pictogram, with a
`diagrams.errors.UnknownKindWarning` naming it.
"""
from __future__ import annotations

from emr.kinds import GENERIC, ControlKind, control_kind, control_kinds


SOURCE_FILL, SOURCE_STROKE = "#66FF99", "#009900"
MODEL_FILL, MODEL_STROKE = "#FFCC66", "#FF0000"
CONTROL_FILL, CONTROL_STROKE = "#BFEFFF", "#2B3C90"
STRATEGY_FILL, STRATEGY_TEXT = "#006AFF", "#FFFFFF"
#: the band of the objectives' references (run-time inputs): a pale strategy blue, dark text,
#: so that it is not taken for the strategy
REFERENCE_FILL, REFERENCE_TEXT = "#CFE2FF", "#2B3C90"
LINK = "#2B3C90"
#: colour of faulty elements, links and of the problem caption
FAULT = "#E00000"
TEXT = "#000000"
BACKGROUND = "#FFFFFF"

FONT = "Arial, Helvetica, sans-serif"
FONT_SIZE = 10.0
LABEL_SIZE = 9.0
MIN_FONT_SIZE = 6.0

MODEL_KINDS = ("source", "accumulation", "conversion-mono", "conversion-multi",
               "coupling-mono", "coupling-multi")

#: (width, height) of each pictogram's box, before growing for many ports
SIZES = {
    "source": (64, 40),
    "accumulation": (56, 40),
    "conversion-mono": (40, 40),
    "conversion-multi": (42, 42),
    "coupling-mono": (56, 48),
    "coupling-multi": (56, 48),
}
#: (width, height) of a control pictogram whose kind gives no size
CONTROL_SIZE = (70, 34)
#: width of one character of an element name at `FONT_SIZE`, to size pictograms
NAME_WIDTH = 5.8
#: vertical room per power port on one side of a coupling
PORT_PITCH = 18
#: horizontal slant of the parallelograms (control blocks)
SKEW = 10
#: half distance between the action and the reaction arrow of a power link
LINK_GAP = 5.0
ARROW_LENGTH = 7.0
ARROW_HALF_WIDTH = 3.2
#: length of the arrow drawn for an input that no signal feeds
STUB = 26
STRATEGY_HEIGHT = 30
#: what the legend calls the band of the objectives' references (after the control kinds drawn)
REFERENCE_LABEL = "references (objectives)"
#: height of one row of the legend
LEGEND_ROW = 16
MARGIN = 16
STROKE_WIDTH = 1.5


def control_style(kind: str) -> ControlKind:
    """How to draw control kind ``kind``: as its layer registered it, else the generic control block.

    The generic block is a light-blue parallelogram labelled with the kind's name
    (``"control block"`` for `emr.kinds.GENERIC`, the kind of a block that declares none);
    `diagrams.scene.kind_of` warns of a kind no layer registered.
    """
    found = control_kind(kind)
    if found is not None:
        return found
    return ControlKind(kind, "control block" if kind == GENERIC else kind)


def known_kinds() -> tuple[str, ...]:
    """The kinds drawn with their own pictogram now: the power level's, then every control kind registered."""
    return MODEL_KINDS + tuple(k.name for k in control_kinds())
