"""The road under the articulated truck: eq. (28) with a grade given along the way.

`GradedRoad` is `emr.library.RoadLoad` whose slope is a run-time input, the road grade
:math:`G = \\tan\\theta` under the vehicle (a route's grade profile, mapped onto time by
`models.truck.transport`).  Section 2 of seed 001 puts the trailer's battery on the
vehicle for "heavy loading and uphill driving": the grade is what reaches that demand.
"""
from __future__ import annotations

import math

from emr import Var
from emr.library import RoadLoad


class GradedRoad(RoadLoad):
    """Resistive force of the road with the grade under the vehicle as an input.

    .. math::
        F_R = m g \\left(C_r \\cos\\theta \\tanh(v / v_\\epsilon) + \\sin\\theta\\right)
              + \\tfrac12 \\rho C_d A (v + v_w)\\,|v + v_w|, \\qquad
        \\theta = \\arctan(C_l + G)

    ``G`` (input ``grade``, 0 unless given) is the road's grade (rise over run, positive
    uphill) where the vehicle is; the parameter ``slope`` :math:`C_l` adds a constant one.
    On a flat road it is `emr.library.RoadLoad` (:math:`\\cos 0 = 1`, :math:`\\sin 0 = 0`).
    """

    inputs = {"grade": Var("-", "road grade tan θ under the vehicle, positive uphill, given at run time", 0.0)}

    @staticmethod
    def F(p, v, grade):
        w = v + p.wind_speed
        theta = math.atan(p.slope + grade)
        return (p.mass * p.gravity * (p.rolling * math.cos(theta) * math.tanh(v / p.v_eps) + math.sin(theta))
                + 0.5 * p.air_density * p.drag_coefficient * p.frontal_area * w * abs(w))


__all__ = ["GradedRoad"]
