"""EMR diagrams rendered to SVG straight from the graph.

Graphviz (``dot``) lays the graph out — the energy chain left to right, stacked
branches, each control block under the element it inverts, the strategy band under
the control — and this package draws the exact EMR pictograms on that layout.
Each pictogram is a ``<g class="emr-KIND" data-element="NAME">`` and each power link a
``<g class="emr-link">``, so that diagrams can be styled and scripted.

>>> import diagrams, emr.examples
>>> svg = diagrams.render_svg(emr.examples.ev_demo())
>>> svg.count('class="emr-link"')
7
"""
from .errors import DiagramError, GraphvizNotFoundError, OutputPathError, UnknownKindWarning
from .render import render_svg, write_svg
from .style import known_kinds

__all__ = ["render_svg", "write_svg", "DiagramError", "GraphvizNotFoundError", "OutputPathError", "UnknownKindWarning",
           "known_kinds"]
