"""The base of the control laws that invert an accumulation: gains, tuning, nominal loop.

A law (`inversion.controllers`) declares its gains, the source of its output
:math:`q = c\\,\\dot x^*` and of its states' derivatives; `Controller` checks the
gains, tunes them on the nominal loop :math:`c\\,\\dot x = q` (the relation inverted
exactly) for a settling time, and measures that settling time by simulating the
law's own source.

Example
-------
>>> import math
>>> from inversion.controllers import P
>>> ts = P(kp=4.0).settling_time(1.0)     # dx/dt = 4 (1 - x): within 2 % after ln(50)/4 s
>>> round(ts, 3), round(math.log(50) / 4, 3)     # forward Euler, 400 steps per time scale
(0.976, 0.978)
"""
from __future__ import annotations

import math
from dataclasses import dataclass, replace
from typing import ClassVar

from emr.cache import LRU

from .errors import GainError

#: Band of the settling time used by tuning and by `Controller.settling_time` (2 %).
SETTLING_BAND = 0.02


@dataclass(frozen=True)
class Controller:
    """Base class of the control laws; use one of its subclasses.

    Parameters
    ----------
    limits : (float, float), optional
        Bounds of the controller's output (the reference of the upstream path variable),
        in that variable's unit; ``None`` for none.
    tt : float, optional
        Anti-windup tracking time :math:`T_t` [s]; by default the law's integral time.
    """

    limits: tuple[float, float] | None = None
    tt: float | None = None

    law: ClassVar[str] = ""
    #: (gain name, description with unit pattern, rule) with rule "pos" (> 0) or "nonneg" (>= 0).
    gain_rules: ClassVar[tuple[tuple[str, str, str], ...]] = ()
    #: whether the law uses the rate of its reference (a feedforward input)
    uses_rate: ClassVar[bool] = False

    # --- gains ---------------------------------------------------------------------
    def gains(self) -> dict[str, float | None]:
        """The gains by name (None where the automatic tuning fills them in)."""
        return {g: getattr(self, g) for g, _, _ in self.gain_rules}

    @property
    def tuned(self) -> bool:
        """True when every gain is given."""
        return all(v is not None for v in self.gains().values())

    def validate(self, owner: str) -> None:
        """Raise `GainError` naming ``owner`` on a gain of the wrong sign or not finite."""
        for g, desc, rule in self.gain_rules:
            v = getattr(self, g)
            if v is None:
                continue
            if not isinstance(v, (int, float)) or not math.isfinite(v):
                raise GainError(f"{self.law} controller of '{owner}': gain {g} ({desc}) must be a finite number, "
                                f"got {v!r}")
            if rule == "pos" and not v > 0:
                raise GainError(f"{self.law} controller of '{owner}': gain {g} ({desc}) must be > 0, got {v}")
            if rule == "nonneg" and v < 0:
                raise GainError(f"{self.law} controller of '{owner}': gain {g} ({desc}) must be >= 0, got {v}")
        if self.limits is not None:
            lo, hi = self.limits
            if not lo < hi:
                raise GainError(f"{self.law} controller of '{owner}': limits must satisfy low < high, "
                                f"got {self.limits}")
        if self.tt is not None and not self.tt > 0:
            raise GainError(f"{self.law} controller of '{owner}': anti-windup time tt must be > 0 s, got {self.tt}")

    def with_gains(self, **gains) -> Controller:
        """A copy with some gains changed."""
        return replace(self, **gains)

    def tune(self, c: float, t_settle: float) -> Controller:
        """Gains placing the nominal loop :math:`c\\,\\dot x = q` at a 2 % settling time ``t_settle``.

        Gains already given are kept.  The nominal loop is shaped by a pulsation
        :math:`\\omega`; its settling time at :math:`\\omega = 1` is measured once on
        the law itself (`settling_time`), then :math:`\\omega` is scaled to the target.
        """
        unit = type(self)._unit_settling()
        omega = unit / t_settle
        filled = self.gains_for(omega, c)
        given = {k: v for k, v in self.gains().items() if v is not None}
        filled.update(given)
        return replace(self, **filled)

    @classmethod
    def _unit_settling(cls) -> float:
        # by the class, not its name: a user's law named like a library one, or a class
        # defined again (a reload), is measured on its own
        unit = _UNIT_SETTLING.get(cls)
        if unit is None:
            probe = cls().with_gains(**cls().gains_for(1.0, 1.0))
            unit = _UNIT_SETTLING[cls] = probe.settling_time(1.0)
        return unit

    def gains_for(self, omega: float, c: float) -> dict[str, float]:  # pragma: no cover - abstract
        """Gains of the law for pulsation ``omega`` [rad/s] and storage coefficient ``c``."""
        raise GainError(f"{type(self).__name__} defines no tuning rule")

    def time_scale(self, c: float) -> float:
        """A rough time constant of the nominal loop [s], to size the settling-time simulation."""
        raise GainError(f"{type(self).__name__} defines no time scale")  # pragma: no cover

    # --- source of the law -----------------------------------------------------------
    def state_names(self) -> tuple[str, ...]:
        """Continuous states of the law (an integral, a filter)."""
        return ()

    def zero_at_equilibrium(self) -> tuple[str, ...] | None:
        """The states of the law that vanish where its loop is static, or None.

        A law whose inverse compensates every disturbance with the element's own model
        outputs the static inverse at zero error with these states at zero
        (`emr.quasistatic.static_loops`); None: the law has no such static form.
        """
        return None

    def initial_states(self, c: float, x0: float) -> dict[str, float]:
        """Initial values of the law's states for a loop starting at rest at ``x0``."""
        return {s: 0.0 for s in self.state_names()}

    def q_source(self) -> list[str]:
        """Lines computing ``q`` from ``e``, ``ref``, ``meas``, ``rate``, the states and ``p``."""
        raise GainError(f"{type(self).__name__} defines no law")  # pragma: no cover

    def deriv_source(self) -> dict[str, str]:
        """Expressions of each state's derivative, given ``e``, ``q``, ``q_sat`` and ``p``."""
        return {}

    def params(self, c: float) -> dict[str, tuple[float, str]]:
        """Block parameters: the gains, the storage coefficient and the anti-windup time."""
        out = {"c": (c, "storage coefficient of the accumulation (L, C, m, J; 1 when undeclared)")}
        for g, desc, _ in self.gain_rules:
            out[g] = (float(getattr(self, g)), desc)
        out["tt"] = (float(self.tt if self.tt is not None else self.default_tt(c)),
                     "anti-windup tracking time T_t [s]")
        return out

    def default_tt(self, c: float) -> float:
        """Default anti-windup tracking time [s]: the law's integral time."""
        return self.time_scale(c)

    # --- nominal loop ------------------------------------------------------------------
    def settling_time(self, c: float, step: float = 1.0) -> float:
        """2 % settling time [s] of the nominal loop :math:`c\\,\\dot x = q` for a reference step.

        Simulated with the law's own source (forward Euler, 400 steps per time scale);
        ``inf`` when the loop has not settled after 60 time scales.
        """
        if not self.tuned:
            raise GainError(f"{self.law}: settling time needs every gain (missing: "
                            f"{', '.join(k for k, v in self.gains().items() if v is None)})")
        scale = self.time_scale(c)
        dt = scale / 400.0
        n = 24000
        fn = _nominal_function(self)
        p = _P({k: v for k, (v, _) in self.params(c).items()})
        states = list(self.initial_states(c, 0.0).values())
        x, ref, last_out = 0.0, step, 0.0
        band = SETTLING_BAND * abs(step)
        for k in range(n):
            q, ds = fn(p, ref, x, 0.0, *states)
            x += dt * q / c
            states = [s + dt * d for s, d in zip(states, ds)]
            if not math.isfinite(x):
                return math.inf
            if abs(x - ref) > band:
                last_out = (k + 1) * dt
        if last_out >= (n - 1) * dt:
            return math.inf
        return last_out

    def describe(self) -> str:
        """``PI(kp=…, ki=…)``."""
        g = ", ".join(f"{k}={_fmt(v)}" for k, v in self.gains().items())
        return f"{self.law}({g})"


#: Settling time of each law class at unit pulsation, the least recently used dropped
#: beyond the bound; emptied by `emr.clear_caches`.
_UNIT_SETTLING = LRU("inversion.law.unit_settling", 64)


class _P:
    def __init__(self, values):
        self.__dict__.update(values)


def _nominal_function(ctl: Controller):
    states = ctl.state_names()
    args = ", ".join(["p", "ref", "meas", "rate"] + list(states))
    derivs = ctl.deriv_source()
    lines = [f"def _nominal({args}):", "    e = ref - meas"]
    lines += ["    " + ln for ln in ctl.q_source()]
    lines.append("    q_sat = q")
    ds = ", ".join(derivs[s] for s in states)
    lines.append(f"    return q, ({ds}{',' if len(states) == 1 else ''})")
    ns = {"math": math, "_switch": _py_switch, "_clip": _py_clip}
    # the settling time is measured on the very source the derived block runs (the law's own
    # text, never user input), so that tuning and block cannot drift apart
    exec("\n".join(lines), ns)  # noqa: S102
    return ns["_nominal"]


def _py_switch(s, phi):
    if phi > 0:
        return max(-1.0, min(1.0, s / phi))
    return (s > 0) - (s < 0)


def _py_clip(x, lo, hi):
    return min(max(x, lo), hi)


def _fmt(v) -> str:
    return "auto" if v is None else f"{v:.4g}"


__all__ = ["SETTLING_BAND", "Controller"]
