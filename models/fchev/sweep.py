"""A study of the FCHEV: supercapacitor size × the strategy's speed-dependent target.

The closed loop of `models.fchev.control` (backstepping SMC speed controller, the
strategy of `models.fchev.strategy`) runs once per pair of

* ``sc.C_0`` — the main capacitance of the supercapacitor [F] (50 F in the model:
  60 cells of 3000 F in series, an assumption, see `models.fchev.plant`);
* ``ems.k_v_sc`` — how much the supercapacitor's SOC target falls with the speed,
  :math:`SOC^*_{SC}(v) = SOC^*_{SC,0} - k_v v^2` [s²/m²] (0: the fixed target of the
  paper's reading; the default, 4.6e-4 for 50 F, leaves room for half of the kinetic
  energy braking brings back).

and reports three metrics (`METRICS`): the hydrogen consumed, the battery's SOC swing
(its cycling, which ages it) and the RMS speed error against the cycle.  The parameters
change on the closed loop as compiled: the control blocks keep the gains they were
derived with for the default plant (a larger supercapacitor under the same controller).

``emr sweep models.fchev.sweep:closed_loop_graph --param sc.C_0=35,50,75,100 --param
ems.k_v_sc=0,2e-4,4e-4,6e-4 --limit speed_rmse_kmh=1 --out DIR`` runs it (the README shows
the figure and what it found); `GRID` is that grid.
"""
from __future__ import annotations

import numpy as np

from emr import Graph

from ..cycles import cycle_from, wltc_class3b
from .control import closed_loop

#: Step, method and log interval of the study (the paper's step, as `models.fchev.study`).
DT = 1e-4
METHOD = "euler"
LOG_DT = 0.1
#: The grid of the README's study: supercapacitor capacitance [F] × speed coefficient [s²/m²].
GRID = {"sc.C_0": [35.0, 50.0, 75.0, 100.0], "ems.k_v_sc": [0.0, 2e-4, 4e-4, 6e-4]}


def hydrogen_g(res) -> float:
    """Hydrogen consumed over the run [g] (the fuel cell's integral ``fc.m_H2``)."""
    return res.final("fc.m_H2") - float(res["fc.m_H2"][0])


def soc_swing_bat(res) -> float:
    """Swing of the battery's state of charge over the run, ``max - min`` [-]."""
    soc = res["bat.soc"]
    return float(np.max(soc) - np.min(soc))


def speed_rmse_kmh(res) -> float:
    """RMS error of the vehicle speed against the cycle [km/h]."""
    e = (res["chassis.v"] - res["ref.v"]) * 3.6
    return float(np.sqrt(np.mean(e * e)))


hydrogen_g.unit = "g"
soc_swing_bat.unit = "-"
speed_rmse_kmh.unit = "km/h"
#: Metrics of this model by name (``emr sweep --metric NAME``).
METRICS = {"hydrogen_g": hydrogen_g, "soc_swing_bat": soc_swing_bat, "speed_rmse_kmh": speed_rmse_kmh}


def cycle_inputs(cycle) -> dict:
    """Inputs and end time of the closed loop for a driving cycle (a `DrivingCycle`, a CSV path or
    the name of a standard cycle, `models.cycles.standard`).

    The speed reference and its rate are what the inversion derived from the cycle
    (`inversion.Control.inputs`); nothing else of the loop depends on the cycle.
    """
    if not hasattr(cycle, "speed_ms"):
        cycle = cycle_from(cycle)
    control, _ = closed_loop("smc", cycle)
    return {"inputs": dict(control.inputs), "t_end": _end(cycle)}


def _end(cycle) -> float:
    return round(float(cycle.time_s[-1]) / DT) * DT


def closed_loop_graph(controller: str = "smc", t_end: float | None = None) -> Graph:
    """The closed FCHEV loop over WLTC 3b, with what a study needs in ``meta``.

    ``meta`` holds ``inputs`` (the speed reference and its rate), ``t_end``, ``dt``,
    ``method``, ``log_dt``, ``metrics`` (`METRICS`) and ``load_cycle`` (`cycle_inputs`,
    read by ``emr sweep --cycle NAME|FILE``).

    Parameters
    ----------
    controller : {"smc", "pid"}
        Speed controller.
    t_end : float, optional
        Cut the cycle at this time [s].
    """
    cycle = wltc_class3b()
    if t_end is not None:
        cycle = cycle.truncated(t_end)
    control, _ = closed_loop(controller, cycle)
    g = control.graph
    g.meta.update(inputs=dict(control.inputs), t_end=_end(cycle), dt=DT, method=METHOD, log_dt=LOG_DT,
                  metrics=dict(METRICS), load_cycle=cycle_inputs)
    return g


__all__ = ["GRID", "METRICS", "closed_loop_graph", "cycle_inputs", "hydrogen_g", "soc_swing_bat", "speed_rmse_kmh"]
