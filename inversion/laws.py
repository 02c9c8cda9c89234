"""Closed-loop controllers that invert an accumulation (indirect inversion).

An accumulation with state :math:`x` and derivative relation :math:`\\dot x = f(a, w, x)`
(:math:`a` the upstream variable on the tuning path, :math:`w` the other inputs) is
inverted in two steps: a control law computes the *correction* :math:`q = c\\,\\dot x^*`
(the storage coefficient :math:`c` — an inductance, a mass, a capacitance — times the
rate wanted for :math:`x`), then the relation is solved for :math:`a`:

.. math:: f(a_{ref}, w_{meas}, x_{meas}) = q / c

which, for the library's affine relations, is the textbook form with disturbance
compensation, e.g. for a chassis :math:`F_{ref} = C_v(v_{ref} - v) + F_{R,meas} + b v`
and for an inductor :math:`u_{out,ref} = u_{in,meas} - R i - C_i(i_{ref} - i)`.
With the relation inverted exactly, the nominal loop is :math:`c\\,\\dot x = q`: the
gains below are placed on that integrator, which is how the automatic tuning turns
the element's own coefficient and a response time into gains.

Every law sees the error :math:`e = x_{ref} - x` (the paper writes :math:`e_1 = v - v_d
= -e`), output limits on :math:`a_{ref}`, and — when it integrates — anti-windup by
back-calculation: the integral state is driven back by :math:`(q_{sat} - q)/T_t`, where
:math:`q_{sat}` is the correction that the saturated :math:`a_{ref}` really produces.

Examples
--------
>>> pi = PI().tune(c=2e-3, t_settle=0.1)     # an inductor of 2 mH, 0.1 s
>>> round(pi.settling_time(2e-3), 3)
0.1
>>> pi.describe()
'PI(kp=0.2154, ki=5.8)'

The base class `Controller` declares a law's gains, the source of its output
:math:`q = c\\,\\dot x^*` and of its states' derivatives; it checks the gains, tunes
them on the nominal loop :math:`c\\,\\dot x = q` (the relation inverted exactly) for a
settling time, and measures that settling time by simulating the law's own source:

>>> import math
>>> ts = P(kp=4.0).settling_time(1.0)     # dx/dt = 4 (1 - x): within 2 % after ln(50)/4 s
>>> round(ts, 3), round(math.log(50) / 4, 3)     # forward Euler, 400 steps per time scale
(0.976, 0.978)
"""
from __future__ import annotations

import math
from dataclasses import dataclass, replace
from typing import ClassVar

from emr import register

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


#: Settling time of each law's nominal loop at ω = 1, by law class (bounded: emptied by `emr.clear_caches`).
_UNIT_SETTLING = LRU("inversion.law.unit_settling", 256)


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

@register
@dataclass(frozen=True)
class P(Controller):
    """Proportional controller.

    .. math:: q = k_p\\,e

    Nominal loop :math:`c\\dot x = k_p e`: first order, time constant :math:`c/k_p`;
    tuning :math:`k_p = c\\,\\omega`.  It has no integral, hence no windup; a disturbance
    that is not compensated leaves a static error.

    Parameters
    ----------
    kp : float
        Proportional gain [unit of q per unit of x, e.g. V/A, N/(m/s)].
    """

    kp: float | None = None
    law: ClassVar[str] = "P"
    gain_rules: ClassVar = (("kp", "proportional gain [q unit / x unit]", "pos"),)

    def gains_for(self, omega, c):
        return {"kp": c * omega}

    def time_scale(self, c):
        return c / self.kp

    def q_source(self):
        return ["q = p.kp * e"]


@register
@dataclass(frozen=True)
class PI(Controller):
    """Proportional-integral controller with back-calculation anti-windup.

    .. math:: q = k_p e + I, \\qquad \\dot I = k_i e + (q_{sat} - q)/T_t

    Nominal loop :math:`c s^2 + k_p s + k_i`; tuning places a double pole at
    :math:`-\\omega`: :math:`k_p = 2 c\\omega`, :math:`k_i = c\\omega^2` (the zero of the
    PI gives a 13.5 % overshoot on a step, none on a ramp).

    Parameters
    ----------
    kp : float
        Proportional gain [q unit / x unit].
    ki : float
        Integral gain [q unit / (x unit · s)].
    """

    kp: float | None = None
    ki: float | None = None
    law: ClassVar[str] = "PI"
    gain_rules: ClassVar = (("kp", "proportional gain [q unit / x unit]", "pos"),
                            ("ki", "integral gain [q unit / (x unit s)]", "nonneg"))

    def gains_for(self, omega, c):
        return {"kp": 2.0 * c * omega, "ki": c * omega * omega}

    def time_scale(self, c):
        return 2.0 * c / self.kp

    def default_tt(self, c):
        return self.kp / self.ki if self.ki else self.time_scale(c)

    def state_names(self):
        return ("I",)

    def zero_at_equilibrium(self):
        # at zero error the output is the static inverse when I = 0
        return ("I",)

    def q_source(self):
        return ["q = p.kp * e + I"]

    def deriv_source(self):
        return {"I": "p.ki * e + (q_sat - q) / p.tt"}


@register
@dataclass(frozen=True)
class PID(Controller):
    """PID controller, derivative on the measurement through a first-order filter.

    .. math::
        q = k_p e + I - k_d\\,\\frac{x - x_f}{T_f}, \\qquad \\dot x_f = \\frac{x - x_f}{T_f},
        \\qquad \\dot I = k_i e + (q_{sat} - q)/T_t

    Taking the derivative of the measurement rather than of the error avoids the kick
    on a reference step.  On the integrator :math:`c\\dot x = q` the derivative term acts
    as added storage (:math:`c + k_d`); the tuning takes :math:`k_d = c/2`,
    :math:`T_f = 1/(10\\omega)` and places :math:`k_p = 2(c + k_d)\\omega`,
    :math:`k_i = (c + k_d)\\omega^2`.

    Parameters
    ----------
    kp, ki, kd : float
        Proportional [q/x], integral [q/(x s)] and derivative [q s/x] gains.
    tf : float
        Time constant of the derivative filter [s].
    """

    kp: float | None = None
    ki: float | None = None
    kd: float | None = None
    tf: float | None = None
    law: ClassVar[str] = "PID"
    gain_rules: ClassVar = (("kp", "proportional gain [q unit / x unit]", "pos"),
                            ("ki", "integral gain [q unit / (x unit s)]", "nonneg"),
                            ("kd", "derivative gain [q unit s / x unit]", "nonneg"),
                            ("tf", "derivative filter time constant [s]", "pos"))

    def gains_for(self, omega, c):
        kd = 0.5 * c
        ce = c + kd
        return {"kp": 2.0 * ce * omega, "ki": ce * omega * omega, "kd": kd, "tf": 0.1 / omega}

    def time_scale(self, c):
        return 2.0 * (c + self.kd) / self.kp

    def default_tt(self, c):
        return self.kp / self.ki if self.ki else self.time_scale(c)

    def state_names(self):
        return ("I", "xf")

    def initial_states(self, c, x0):
        return {"I": 0.0, "xf": x0}

    def q_source(self):
        return ["q = p.kp * e + I - p.kd * (meas - xf) / p.tf"]

    def deriv_source(self):
        return {"I": "p.ki * e + (q_sat - q) / p.tt", "xf": "(meas - xf) / p.tf"}


@register
@dataclass(frozen=True)
class IP(Controller):
    """Integral-proportional controller: integral on the error, proportional on the measurement.

    .. math:: q = I - k_p\\,x, \\qquad \\dot I = k_i e + (q_{sat} - q)/T_t

    Same poles as the PI (:math:`c s^2 + k_p s + k_i`) without its zero: no overshoot on a
    step with the double-pole tuning :math:`k_p = 2c\\omega`, :math:`k_i = c\\omega^2`.
    The integral starts at :math:`k_p x_0` so that a loop at rest starts without a bump.

    Parameters
    ----------
    kp : float
        Proportional gain on the measurement [q unit / x unit].
    ki : float
        Integral gain [q unit / (x unit · s)].
    """

    kp: float | None = None
    ki: float | None = None
    law: ClassVar[str] = "IP"
    gain_rules: ClassVar = (("kp", "proportional gain on the measurement [q unit / x unit]", "pos"),
                            ("ki", "integral gain [q unit / (x unit s)]", "pos"))

    def gains_for(self, omega, c):
        return {"kp": 2.0 * c * omega, "ki": c * omega * omega}

    def time_scale(self, c):
        return 2.0 * c / self.kp

    def default_tt(self, c):
        return self.kp / self.ki

    def state_names(self):
        return ("I",)

    def initial_states(self, c, x0):
        return {"I": self.kp * x0}

    def q_source(self):
        return ["q = I - p.kp * meas"]

    def deriv_source(self):
        return {"I": "p.ki * e + (q_sat - q) / p.tt"}


@register
@dataclass(frozen=True)
class SlidingMode(Controller):
    """First-order sliding-mode controller on the surface :math:`\\sigma = e`.

    .. math:: q = c\\,\\left(\\dot x_{ref} + k_1 \\sigma + k_2\\,\\mathrm{sat}(\\sigma/\\phi)\\right)

    With the exact inversion, :math:`\\dot\\sigma = -k_1\\sigma - k_2\\,\\mathrm{sat}(\\sigma/\\phi)
    + \\delta` for a matched disturbance :math:`\\delta`: the surface is reached and kept for
    :math:`k_2 > \\sup|\\delta|`.  :math:`\\phi > 0` is a boundary layer (a linear band of
    width :math:`\\phi` instead of the sign, against chattering); :math:`\\phi = 0` is the
    pure sign.  No integral: no windup.  Tuning: :math:`k_1 = \\omega`,
    :math:`k_2 = \\omega\\phi/2` (the switching term at most half the linear one at the
    edge of the layer).

    Parameters
    ----------
    k1 : float
        Linear gain [1/s].
    k2 : float
        Switching gain [x unit / s] (a rate bound, as :math:`k_2` of eq. 33).
    phi : float
        Boundary-layer width [x unit].
    """

    k1: float | None = None
    k2: float | None = None
    phi: float = 0.01
    law: ClassVar[str] = "SlidingMode"
    gain_rules: ClassVar = (("k1", "linear gain [1/s]", "nonneg"),
                            ("k2", "switching gain [x unit / s]", "nonneg"),
                            ("phi", "boundary-layer width [x unit]", "nonneg"))
    uses_rate: ClassVar[bool] = True

    def validate(self, owner):
        super().validate(owner)
        if self.k1 is not None and self.k2 is not None and self.k1 == 0 and self.k2 == 0:
            raise GainError(f"SlidingMode controller of '{owner}': k1 and k2 cannot both be 0")

    def gains_for(self, omega, c):
        return {"k1": omega, "k2": 0.5 * omega * self.phi}

    def time_scale(self, c):
        return 1.0 / max(self.k1, 1e-12)

    def q_source(self):
        return ["q = p.c * (rate + p.k1 * e + p.k2 * _switch(e, p.phi))"]


@register
@dataclass(frozen=True)
class BacksteppingSMC(Controller):
    """Backstepping sliding-mode controller of eq. (32)–(35) of the FCHEV paper.

    The paper defines :math:`e_1 = v - v_d`, the surface :math:`s_1 = \\dot e_1 + \\lambda e_1`
    (32) and the force (33)
    :math:`F_{Td} = F_R + m(\\dot v_d - \\lambda\\dot e_1 - k_1 s - k_2\\,\\mathrm{sign}(s) - \\Delta)`,
    and proves (35) :math:`\\dot V = s\\,e_2/m - k_1 s^2 - k_2|s| - s\\Delta`.

    **Reading.**  The plant (27) is first order: :math:`\\dot e_1` is fixed by the model,
    :math:`\\dot e_1 = (F_T - F_R)/m + \\Delta - \\dot v_d`, so a surface containing
    :math:`\\dot e_1` would contain the control itself (relative degree zero) and (35)
    could not follow from (33).  (35) follows exactly when the sliding variable is the
    integral surface :math:`s = e_1 + \\lambda\\int e_1\\,dt`, whose rate is the paper's
    :math:`\\dot s = \\dot e_1 + \\lambda e_1` — expression (32) — and when the
    :math:`\\lambda\\dot e_1` of (33) is :math:`\\lambda` times the rate of the integrated
    error, :math:`\\lambda e_1`.  Then, with :math:`e_2 = F_T - F_{Td}`,
    :math:`\\dot s = e_2/m - k_1 s - k_2\\,\\mathrm{sign}(s)` and (35) holds.  That is what
    is implemented, written with :math:`e = x_{ref} - x = -e_1` and for any
    accumulation (``c`` its coefficient, the disturbance compensation :math:`F_R`,
    :math:`\\Delta` done by the exact inversion of the relation):

    .. math::
        \\sigma = e + \\lambda E, \\quad \\dot E = e, \\qquad
        q = c\\,\\left(\\dot x_{ref} + \\lambda e + k_1\\sigma + k_2\\,\\mathrm{sat}(\\sigma/\\phi)\\right)

    The backstepping second step (:math:`e_2 \\to 0`) is the inner loops: the force
    reference is met by the current loops below.  :math:`\\phi` is a boundary layer
    (``0`` for the pure sign of the paper).  Anti-windup acts on :math:`E` through the
    linear sensitivity :math:`c k_1 \\lambda`.  Tuning: :math:`\\lambda = k_1 = \\omega`
    (the surface and the reaching phase at the same speed), :math:`k_2 = \\omega\\phi/2`.
    The paper's values are ``lam=0.1, k1=2.5, k2=1.6``.

    Parameters
    ----------
    lam : float
        Surface slope λ [1/s].
    k1 : float
        Reaching gain [1/s].
    k2 : float
        Switching gain [x unit / s], > sup|Δ| (eq. 35).
    phi : float
        Boundary-layer width [x unit · s ... same unit as σ, the x unit].
    """

    lam: float | None = None
    k1: float | None = None
    k2: float | None = None
    phi: float = 0.01
    law: ClassVar[str] = "BacksteppingSMC"
    gain_rules: ClassVar = (("lam", "surface slope lambda [1/s]", "pos"),
                            ("k1", "reaching gain k1 [1/s]", "pos"),
                            ("k2", "switching gain k2 [x unit / s]", "nonneg"),
                            ("phi", "boundary-layer width [x unit]", "nonneg"))
    uses_rate: ClassVar[bool] = True

    def gains_for(self, omega, c):
        return {"lam": omega, "k1": omega, "k2": 0.5 * omega * self.phi}

    def time_scale(self, c):
        return 1.0 / min(self.lam, self.k1)

    def default_tt(self, c):
        return 1.0 / self.k1

    def state_names(self):
        return ("E",)

    def q_source(self):
        return ["sigma = e + p.lam * E",
                "q = p.c * (rate + p.lam * e + p.k1 * sigma + p.k2 * _switch(sigma, p.phi))"]

    def deriv_source(self):
        return {"E": "e + (q_sat - q) / (p.c * p.k1 * p.lam * p.tt)"}


CONTROLLERS = (P, PI, PID, IP, SlidingMode, BacksteppingSMC)

__all__ = [
    "CONTROLLERS",
    "IP",
    "PI",
    "PID",
    "SETTLING_BAND",
    "BacksteppingSMC",
    "Controller",
    "P",
    "SlidingMode",
]
