"""``emr diagram MODEL [--control] -o FILE.svg``: draw a model's EMR as SVG.

MODEL is what ``emr check`` takes (a model file ``.json``/``.toml``, ``path/file.py:function``,
``package.module:function`` or a registered name).  ``--control`` draws the inversion-based control derived by
``inversion.derive_control`` from the defaults in the graph's ``meta``.
"""
from __future__ import annotations

import argparse

from .errors import DiagramError
from .render import write_svg


def configure(parser: argparse.ArgumentParser) -> None:
    """Declare the arguments of ``emr diagram``."""
    parser.description = "Draw the Energetic Macroscopic Representation of a model as one SVG file."
    from emr.cli import MODEL_HELP

    parser.add_argument("model", help=MODEL_HELP)
    parser.add_argument("--control", action="store_true",
                        help="also draw the derived inversion-based control and its strategy")
    parser.add_argument("-o", "--output", required=True, metavar="FILE.svg", help="SVG file to write")


def derive(graph, **options):
    """The control of ``graph`` from ``inversion.derive_control`` (imported here, lazily).

    Raises
    ------
    DiagramError
        The ``inversion`` package is not installed.
    """
    try:
        from inversion import derive_control
    except ImportError as exc:
        raise DiagramError(f"--control needs the 'inversion' package, which cannot be imported ({exc}); "
                           "install emr with its inversion package or draw the model without --control") from None
    return derive_control(graph, **options)


def run(args: argparse.Namespace) -> int:
    """Load the model, derive its control if asked, write the SVG; return the exit status."""
    from emr.cli import load_model

    graph = load_model(args.model)
    control = derive(graph) if args.control else None
    path = write_svg(graph, args.output, control=control)
    drawn = control.graph if control is not None else graph
    problems = drawn.problems()
    note = f", {len(problems)} causality problem(s) marked in red" if problems else ""
    print(f"wrote {path} ({len(drawn.elements)} elements, {len(drawn.links)} links{note})")
    return 0
