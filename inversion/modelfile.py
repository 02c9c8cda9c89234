"""A closed loop in a model file: the plant and the control's request, derived again on load.

The blocks of a derived control are classes generated for one plant (`inversion.blocks`):
a model file cannot name them, and code is never read from a file.  The closed loop
made by `inversion.derive_control` is therefore marked as derived
(`emr.modelfile.mark_derived`): its model file holds the plant, the data of
`inversion.Control.to_json` (whose ``request`` holds registered types only) and the
closed loop's own ``meta``, and reading the file derives the control again on the
plant (`inversion.control_from_json`, which checks that the blocks are those saved).

>>> from emr import Graph
>>> from emr.examples import ev_demo
>>> from inversion import derive_control
>>> closed = derive_control(ev_demo(), {"chassis.v": 15.0}, ["chop.m"]).graph
>>> again = Graph.from_json(closed.to_json())
>>> again.name, sorted(again.elements) == sorted(closed.elements)
('ev-demo-closed', True)
"""
from __future__ import annotations

from emr.modelfile import mark_derived
from emr.registry import register_derivation

#: The name the model files give the derivation of a control (`emr.registry.register_derivation`).
DERIVATION = "inversion.derive_control"


def rebuild(plant, data: dict):
    """The closed loop derived again on ``plant`` from the data `inversion.Control.to_json` wrote.

    Raises
    ------
    InversionError
        The data is no control's, was derived on another graph, or the blocks derived now
        differ from those saved.
    """
    from .derive import control_from_json

    return control_from_json(data, plant).graph


def mark(control) -> None:
    """Mark the closed loop of ``control`` as derived, so that it saves as a model file."""
    mark_derived(control.graph, DERIVATION, control.plant, control.to_json)


register_derivation(DERIVATION, rebuild)

__all__ = ["DERIVATION", "rebuild", "mark"]
