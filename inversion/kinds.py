"""The control kinds `inversion` declares, and how a diagram draws them.

A derived block's ``kind`` (an `emr.ControlBlock` attribute) says which rule made it;
`inversion` declares those kinds here and registers their drawing with
`emr.kinds.register_control_kind` (data only: `inversion` does not import `diagrams`).
A user's package declares its own kinds the same way.

Example
-------
>>> from emr.kinds import control_kind
>>> control_kind(CONTROLLER_KIND).shape, control_kind(WEIGHTING_KIND).label
('barred-parallelogram', 'weighting')
"""
from __future__ import annotations

from emr.kinds import register_control_kind

#: A direct inversion of a conversion or of any relation entered by one path variable.
DIRECT_KIND = "inversion-direct"
#: A closed-loop controller of an accumulation.
CONTROLLER_KIND = "inversion-controller"
#: The distribution of one reference into a coupling's branches.
DISTRIBUTION_KIND = "inversion-distribution"
#: The weighting of several references met on one variable.
WEIGHTING_KIND = "inversion-weighting"
#: The steady-state estimate of a tuning input read by an inversion.
ESTIMATOR_KIND = "estimator"
#: A strategy (and the block of the objectives' references).
STRATEGY_KIND = "strategy"

#: the palette of ``shared/EMR.md`` ("Reference palette"): light blue, the estimator purple
ESTIMATOR_FILL, ESTIMATOR_STROKE = "#F165FF", "#2B3C90"

register_control_kind(DIRECT_KIND, "direct inversion", size=(70, 34))
register_control_kind(CONTROLLER_KIND, "controller", shape="barred-parallelogram", size=(70, 34))
register_control_kind(DISTRIBUTION_KIND, "distribution", shape="pair", size=(80, 40))
register_control_kind(WEIGHTING_KIND, "weighting", shape="mirrored-pair", size=(80, 40))
register_control_kind(ESTIMATOR_KIND, "estimator", fill=ESTIMATOR_FILL, stroke=ESTIMATOR_STROKE, size=(70, 34))
register_control_kind(STRATEGY_KIND, "strategy", shape="band")

__all__ = ["CONTROLLER_KIND", "DIRECT_KIND", "DISTRIBUTION_KIND", "ESTIMATOR_KIND", "STRATEGY_KIND",
           "WEIGHTING_KIND"]
