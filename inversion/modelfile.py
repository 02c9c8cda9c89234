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

#: The name the model files give the derivation of a control (`emr.registry.register_derivation`;
#: `inversion.derive` registers it, with the function deriving the loop again).
DERIVATION = "inversion.derive_control"


def mark(control) -> None:
    """Mark the closed loop of ``control`` as derived, so that it saves as a model file."""
    mark_derived(control.graph, DERIVATION, control.plant, control.to_json)


__all__ = ["DERIVATION", "mark"]
