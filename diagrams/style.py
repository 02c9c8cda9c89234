"""Palette, fonts and sizes of the EMR pictograms (``shared/EMR.md``, "Reference palette").

Sizes are SVG user units (1 unit = 1 px = 1 Graphviz point).
"""
from __future__ import annotations

SOURCE_FILL, SOURCE_STROKE = "#66FF99", "#009900"
MODEL_FILL, MODEL_STROKE = "#FFCC66", "#FF0000"
CONTROL_FILL, CONTROL_STROKE = "#BFEFFF", "#2B3C90"
STRATEGY_FILL, STRATEGY_TEXT = "#006AFF", "#FFFFFF"
#: the band of the objectives' references (run-time inputs): a pale strategy blue, dark text,
#: so that it is not taken for the strategy
REFERENCE_FILL, REFERENCE_TEXT = "#CFE2FF", "#2B3C90"
ESTIMATOR_FILL, ESTIMATOR_STROKE = "#F165FF", "#2B3C90"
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
CONTROL_KINDS = ("inversion-direct", "inversion-controller", "inversion-distribution",
                 "inversion-weighting", "strategy", "estimator")
KINDS = MODEL_KINDS + CONTROL_KINDS

#: (width, height) of each pictogram's box, before growing for many ports
SIZES = {
    "source": (64, 40),
    "accumulation": (56, 40),
    "conversion-mono": (40, 40),
    "conversion-multi": (42, 42),
    "coupling-mono": (56, 48),
    "coupling-multi": (56, 48),
    "inversion-direct": (70, 34),
    "inversion-controller": (70, 34),
    "inversion-distribution": (80, 40),
    "inversion-weighting": (80, 40),
    "estimator": (70, 34),
}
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
#: what the legend calls each control kind and band, in its order
LEGEND = {
    "inversion-direct": "direct inversion",
    "inversion-controller": "controller",
    "inversion-distribution": "distribution",
    "inversion-weighting": "weighting",
    "estimator": "estimator",
    "reference": "references (objectives)",
    "strategy": "strategy",
}
#: height of one row of the legend
LEGEND_ROW = 16
MARGIN = 16
STROKE_WIDTH = 1.5
