"""``emr save MODEL FILE.json [--control]``: write a model as a model file (registered types, parameters, links, meta).

With ``--control`` the closed loop is written: the control derived from the model's
``meta`` (``inversion.derive_control``), saved as the plant and the control's request and
derived again when the file is read (`emr.modelfile`).
"""
from __future__ import annotations

import argparse

HELP = "write a model to a JSON model file that 'emr check|simulate|control|diagram FILE.json' read"


def configure(parser: argparse.ArgumentParser) -> None:
    """Arguments of ``emr save``."""
    from .cli import MODEL_HELP

    parser.add_argument("model", help=MODEL_HELP)
    parser.add_argument("output", metavar="FILE.json", help="the model file to write (its folder is created)")
    parser.add_argument("--control", action="store_true",
                        help="write the closed loop: the control derived from the model's meta, with its plant")


def run(args: argparse.Namespace) -> int:
    """Load the model and write it; errors (an unregistered type) name the element or meta key."""
    from .cli import load_model

    graph = load_model(args.model)
    if getattr(args, "control", False):
        from inversion import derive_control  # the command line may use the upper layers, inside a command

        graph = derive_control(graph).graph
    path = graph.save(args.output)
    print(f"wrote {path} ({len(graph.elements)} elements, {len(graph.links)} links)")
    return 0
