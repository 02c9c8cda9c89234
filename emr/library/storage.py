"""Storages a chain starts from: a supercapacitor and a battery with its state of charge.

Both are EMR *sources* (green ovals) that hold an internal state, not accumulations.
An accumulation has two links and imposes its state on both (``shared/EMR.md``,
"Elements"); a storage at the end of a chain has one link, and what it imposes there is
not its state but its terminal voltage, the state minus the drop in its series
resistance (:math:`u = u_C - R\\,i`, :math:`u = E(SOC) - R\\,i`).  The primer's table
says it in as many words: a source "may hold internal states (a battery's SOC)".  So
either connects straight to a chopper (its mirrored form, which imposes the inductor
voltage and draws its current from the source, as from a `VoltageSource`) or to an
inductor in front of a chopper on a DC bus, and needs no dummy current source.

Energy audit.  The energy a storage holds is a function of its state, so the audit counts
it as ``stored`` (its change over the run) and nothing as ``supplied``: discharging, the
stored energy falls by what leaves through the link plus the Joule loss,

.. math:: -\\Delta E_{stored} = \\int u\\,i\\,dt + \\int R\\,i^2\\,dt.

Limits (voltage or SOC window, currents) are parameters, declared for the control to
read (`limits`); the model itself does not clip its state: a storage driven past its
window keeps integrating, as a real one would be damaged.
"""
from __future__ import annotations

import numpy as np
from numba.extending import register_jitable
from pydantic import Field, model_validator

from ..domains import ELECTRICAL
from ..elements import Source
from ..params import Params
from ..ports import EFFORT, OUT, Port, Var

#: json_schema_extra of a current limit that may be left infinite (no limit)
_MAY_BE_INF = {"allow_inf": True}


class Supercapacitor(Source):
    """Supercapacitor: a capacitance behind its series resistance (ESR), a source with its state.

    .. math::
        C\\,\\frac{du_C}{dt} = -i, \\qquad u = u_C - R\\,i

    ``i`` is positive when the supercapacitor discharges into its link.  ``stored`` is
    :math:`\\tfrac12 C u_C^2`, ``loss`` :math:`R\\,i^2`; nothing is ``supplied``.  The
    voltage and current limits are declared (`limits`), not enforced.

    Examples
    --------
    >>> sc = Supercapacitor("sc", capacitance=100.0, resistance=0.01, initial_voltage=48.0,
    ...                     voltage_min=24.0, voltage_max=48.0)
    >>> sc.limits()["u_C"], round(sc.energy_j(), 1)
    ((24.0, 48.0), 115200.0)
    """

    class Params(Params):
        capacitance: float = Field(gt=0, description="capacitance C [F]")
        resistance: float = Field(0.0, ge=0, description="equivalent series resistance R (ESR) [Ω]")
        initial_voltage: float = Field(description="capacitor voltage u_C at t = 0 [V]")
        voltage_min: float = Field(0.0, ge=0, description="lowest allowed capacitor voltage u_C,min [V] "
                                   "(declared for the control, not enforced)")
        voltage_max: float = Field(gt=0, description="highest allowed capacitor voltage u_C,max, "
                                   "its rated voltage [V] (declared for the control, not enforced)")
        current_max: float = Field(float("inf"), gt=0, json_schema_extra=_MAY_BE_INF,
                                   description="largest discharge current [A] (declared)")
        current_min: float = Field(float("-inf"), lt=0, json_schema_extra=_MAY_BE_INF,
                                   description="largest charge current, negative [A] (declared)")

        @model_validator(mode="after")
        def _window(self):
            if self.voltage_max <= self.voltage_min:
                raise ValueError(f"voltage_max ({self.voltage_max} V) must exceed voltage_min "
                                 f"({self.voltage_min} V)")
            return self

    ports = {"out": Port(ELECTRICAL, OUT, EFFORT, effort="u", flow="i")}
    states = {"u_C": Var("V", "capacitor voltage behind the series resistance")}

    @staticmethod
    def u(p, u_C, i):
        return u_C - p.resistance * i

    @staticmethod
    def d_u_C(p, i):
        return -i / p.capacitance

    @staticmethod
    def loss(p, i):
        return p.resistance * i * i

    @staticmethod
    def stored(p, u_C):
        return 0.5 * p.capacitance * u_C * u_C

    def initial_state(self):
        return {"u_C": self.params.initial_voltage}

    def limits(self) -> dict[str, tuple[float, float]]:
        """Declared ranges by local variable: ``u_C`` [V] and ``i`` [A] (for the control)."""
        pr = self.params
        return {"u_C": (pr.voltage_min, pr.voltage_max), "i": (pr.current_min, pr.current_max)}

    def energy_j(self, u_C: float | None = None) -> float:
        """Energy held at capacitor voltage ``u_C`` (the initial one by default), :math:`\\tfrac12 C u_C^2` [J]."""
        u = self.params.initial_voltage if u_C is None else u_C
        return 0.5 * self.params.capacitance * u * u


class Battery(Source):
    """Battery with a state of charge that sets its open-circuit voltage and its resistance.

    .. math::
        \\frac{dSOC}{dt} = -\\frac{i}{3600\\,Q}, \\qquad u = E(SOC) - R(SOC)\\,i

    :math:`Q` is the capacity [Ah], ``i`` positive when discharging.  :math:`E` and
    :math:`R` are piecewise linear in SOC through the points ``soc_points`` (by default
    SOC 0 and 1: ``ocv=(E_0, E_1)`` makes :math:`E` linear); a single number makes
    either constant, and no ``ocv`` at all makes :math:`E` the nominal voltage.  Beyond
    the first and last points they are held constant.

    ``stored`` is the chemical energy above an empty battery,

    .. math:: E_{stored} = 3600\\,Q \\int_0^{SOC} E(s)\\,ds,

    integrated exactly on the piecewise linear :math:`E`; its rate is
    :math:`-E\\,i`, so the audit balances ``stored`` against the link power and the
    loss :math:`R\\,i^2`; nothing is ``supplied``.  The SOC and current limits are
    declared (`limits`), not enforced.

    Examples
    --------
    >>> b = Battery("bat", capacity_ah=10.0, nominal_voltage=36.0, ocv=(30.0, 42.0), resistance=0.15)
    >>> round(b.ocv(0.5), 6), round(b.energy_wh(0.0, 1.0), 6)
    (36.0, 360.0)
    """

    class Params(Params):
        capacity_ah: float = Field(gt=0, description="capacity Q [Ah]")
        nominal_voltage: float = Field(gt=0, description="nominal voltage [V]; the open-circuit voltage E "
                                       "when no ocv is given")
        soc_points: tuple[float, ...] = Field((0.0, 1.0), description="SOC breakpoints of the ocv and "
                                              "resistance tables, increasing [-]")
        ocv: tuple[float, ...] = Field((), description="open-circuit voltage E at soc_points [V] "
                                       "(one number: constant; none: the nominal voltage)")
        resistance: tuple[float, ...] = Field((0.0,), description="internal resistance R at soc_points [Ω] "
                                              "(one number: constant)")
        initial_soc: float = Field(1.0, ge=0, le=1, description="state of charge at t = 0 [-]")
        soc_min: float = Field(0.0, ge=0, le=1, description="lowest allowed SOC [-] (declared for the control)")
        soc_max: float = Field(1.0, ge=0, le=1, description="highest allowed SOC [-] (declared)")
        current_max: float = Field(float("inf"), gt=0, json_schema_extra=_MAY_BE_INF,
                                   description="largest discharge current [A] (declared)")
        current_min: float = Field(float("-inf"), lt=0, json_schema_extra=_MAY_BE_INF,
                                   description="largest charge current, negative [A] (declared)")

        @model_validator(mode="before")
        @classmethod
        def _broadcast(cls, data):
            # one number for a table means a constant: spread it over the breakpoints, so
            # that the relations read tables of one length whatever the user gave
            if not isinstance(data, dict):
                return data
            data = dict(data)
            points = data.get("soc_points", (0.0, 1.0))
            if np.ndim(points) != 1:
                return data  # the field's own validation names the problem
            n = len(points)
            ocv = data.get("ocv", ())
            if np.ndim(ocv) == 0:
                data["ocv"] = (ocv,) * n
            elif len(ocv) == 0 and "nominal_voltage" in data:
                data["ocv"] = (data["nominal_voltage"],) * n
            res = data.get("resistance", 0.0)
            if np.ndim(res) == 0:
                data["resistance"] = (res,) * n
            return data

        @model_validator(mode="after")
        def _tables(self):
            s = np.asarray(self.soc_points, dtype=float)
            if s.size < 2 or np.any(np.diff(s) <= 0):
                raise ValueError(f"soc_points must hold 2 or more increasing values (got {self.soc_points})")
            for name in ("ocv", "resistance"):
                if len(getattr(self, name)) != s.size:
                    raise ValueError(f"{name} needs one value per soc_point ({s.size}), "
                                     f"got {len(getattr(self, name))}")
            if min(self.ocv) <= 0 or min(self.resistance) < 0:
                raise ValueError("ocv must be positive and resistance non-negative")
            if self.soc_min >= self.soc_max:
                raise ValueError(f"soc_min ({self.soc_min}) must be below soc_max ({self.soc_max})")
            return self

    ports = {"out": Port(ELECTRICAL, OUT, EFFORT, effort="u", flow="i")}
    states = {"soc": Var("-", "state of charge")}
    internals = {"E": Var("V", "open-circuit voltage E(SOC)"),
                 "R": Var("Ω", "internal resistance R(SOC)")}

    @staticmethod
    def E(p, soc):
        return _table(p.soc_points, p.ocv, soc)

    @staticmethod
    def R(p, soc):
        return _table(p.soc_points, p.resistance, soc)

    @staticmethod
    def u(p, E, R, i):
        return E - R * i

    @staticmethod
    def d_soc(p, i):
        return -i / (3600.0 * p.capacity_ah)

    @staticmethod
    def loss(p, R, i):
        return R * i * i

    @staticmethod
    def stored(p, soc):
        return 3600.0 * p.capacity_ah * _table_integral(p.soc_points, p.ocv, soc)

    def initial_state(self):
        return {"soc": self.params.initial_soc}

    def limits(self) -> dict[str, tuple[float, float]]:
        """Declared ranges by local variable: ``soc`` [-] and ``i`` [A] (for the control)."""
        pr = self.params
        return {"soc": (pr.soc_min, pr.soc_max), "i": (pr.current_min, pr.current_max)}

    def ocv(self, soc: float) -> float:
        """Open-circuit voltage :math:`E` [V] at a state of charge [-]."""
        pr = self.params
        return float(_table(pr.soc_points, pr.ocv, float(soc)))

    def resistance(self, soc: float) -> float:
        """Internal resistance :math:`R` [Ω] at a state of charge [-]."""
        pr = self.params
        return float(_table(pr.soc_points, pr.resistance, float(soc)))

    def energy_wh(self, soc_from: float = 0.0, soc_to: float = 1.0) -> float:
        """Chemical energy between two states of charge, :math:`Q \\int E\\,dSOC` [Wh]."""
        pr = self.params
        return float(pr.capacity_ah * (_table_integral(pr.soc_points, pr.ocv, float(soc_to))
                                       - _table_integral(pr.soc_points, pr.ocv, float(soc_from))))


@register_jitable
def _table(xs, ys, x):
    # linear interpolation written out, held constant outside the table: numba's
    # np.interp costs ~80 ns a call, as much as a small graph's step
    n = len(xs)
    if x <= xs[0]:
        return ys[0]
    if x >= xs[n - 1]:
        return ys[n - 1]
    k = 1
    while xs[k] < x:
        k += 1
    w = (x - xs[k - 1]) / (xs[k] - xs[k - 1])
    return ys[k - 1] + w * (ys[k] - ys[k - 1])


@register_jitable
def _table_primitive(xs, ys, x):
    # ∫_{xs[0]}^x of the interpolation of _table, exact (trapezoids of the pieces, the
    # constant ends extended): the stored energy then changes at exactly E dSOC/dt
    n = len(xs)
    if x <= xs[0]:
        return ys[0] * (x - xs[0])
    total = 0.0
    for k in range(1, n):
        a, b = xs[k - 1], xs[k]
        if x < b:
            e = ys[k - 1] + (x - a) / (b - a) * (ys[k] - ys[k - 1])
            return total + 0.5 * (ys[k - 1] + e) * (x - a)
        total += 0.5 * (ys[k - 1] + ys[k]) * (b - a)
    return total + ys[n - 1] * (x - xs[n - 1])


@register_jitable
def _table_integral(xs, ys, x):
    # ∫_0^x E(s) ds: the chemical energy above SOC 0, per unit of charge capacity
    return _table_primitive(xs, ys, x) - _table_primitive(xs, ys, 0.0)


__all__ = ["Battery", "Supercapacitor"]
