r"""The stable step of the explicit methods, from the Jacobian of the states.

An explicit method advances a linear(ised) mode :math:`\dot x = \lambda x` by
:math:`x_{k+1} = R(\lambda\,\Delta t)\,x_k`, with

.. math:: R_{Euler}(z) = 1 + z, \qquad R_{RK4}(z) = 1 + z + \frac{z^2}{2} + \frac{z^3}{6} + \frac{z^4}{24},

and stays bounded while :math:`|R(\lambda\,\Delta t)| \le 1`.  On the negative real
axis that is :math:`|\lambda|\,\Delta t \le 2` for Euler and :math:`\le 2.785` for
RK4; for a damped oscillation :math:`\lambda = -a \pm i b` Euler needs
:math:`\Delta t \le 2a/|\lambda|^2`.  The stable step of a graph is the smallest such
bound over the eigenvalues :math:`\lambda_i` of the Jacobian
:math:`J_{ij} = \partial f_i/\partial x_j` of its state derivatives.  Eigenvalues with
:math:`\mathrm{Re}\,\lambda \ge 0` (a mode that grows or oscillates undamped in the
model itself) set no bound.

:math:`J` is taken as ``method="linear-implicit-euler"`` takes it in the generated loop
(`emr.codegen.program.jacobian_function`): forward differences of the generated evaluation
``_eval`` with the increment :math:`h_j = \sqrt{\epsilon}\,\max(|x_j|, 1)`
(`emr.codegen.JAC_REL_STEP`), the discrete states as they are.  A second set of
differences, over :math:`10^{-4}\,\max(|x_j|, 1)` (`WIDE_REL`), keeps out the entries
that depend on the increment: across a switch (``sign``, a power-direction test) the
difference quotient grows as :math:`1/h`, and a slope that holds only within a tiny
neighbourhood of the state (a fuel cell's activation loss at zero current, a
logarithm) is left as soon as the run moves: neither is a mode that sets the step.

`Simulation` uses it twice: a run that turns non-finite with ``euler`` or ``rk4``
estimates the stable step at its last finite logged state and says it in its
`SimulationError`; and the first run (or ``compile()``, when every input has a default)
warns with a `StepWarning` when the step already exceeds it at the initial state.
"""
from __future__ import annotations

import math
import warnings
from dataclasses import dataclass

import numpy as np

from .codegen import JAC_REL_STEP
from .inputs import pack

#: Stability bound of the explicit methods on the negative real axis: :math:`|\lambda\,\Delta t| \le` it.
REAL_AXIS = {"euler": 2.0, "rk4": 2.785293563405282}
#: Name of each method in the messages.
NAMES = {"euler": "Euler", "rk4": "RK4"}
#: Relative increment of the second set of differences, :math:`h'_j = ` it :math:`\max(|x_j|, 1)`.
WIDE_REL = 1e-4


class StepWarning(UserWarning):
    """The fixed step of an explicit method exceeds its stable step at the initial state."""


def amplification(method: str, z):
    """The stability function :math:`R(z)` of ``"euler"`` or ``"rk4"`` (module docstring)."""
    if method == "euler":
        return 1.0 + z
    return 1.0 + z + z * z / 2.0 + z ** 3 / 6.0 + z ** 4 / 24.0


def _ray_limit(method: str, lam: complex) -> float:
    # the first step along the ray s·λ (s > 0) where |R| leaves the unit disc: a scan of
    # |z| up to 4 (both regions lie inside it), then bisection
    if method == "euler":
        return -2.0 * lam.real / abs(lam) ** 2
    unit = lam / abs(lam)
    r = np.linspace(0.0, 4.0, 4001)[1:]
    out = np.abs(amplification(method, r * unit)) > 1.0 + 1e-12
    if not out.any():
        return math.inf
    k = int(np.argmax(out))
    lo, hi = (r[k - 1] if k else 0.0), r[k]
    for _ in range(60):
        mid = 0.5 * (lo + hi)
        if abs(amplification(method, mid * unit)) > 1.0 + 1e-12:
            hi = mid
        else:
            lo = mid
    return lo / abs(lam)


def stable_step(eigenvalues, method: str) -> tuple[float, complex] | None:
    """The largest step keeping every damped mode of ``eigenvalues`` bounded.

    Parameters
    ----------
    eigenvalues : array of complex
        Eigenvalues :math:`\\lambda_i` of the Jacobian [1/s].
    method : {"euler", "rk4"}

    Returns
    -------
    (float, complex) or None
        The step [s] and the eigenvalue that sets it; None when no eigenvalue has
        :math:`\\mathrm{Re}\\,\\lambda < 0`.

    Examples
    --------
    >>> stable_step([-1e4, -10.0], "euler")
    (0.0002, (-10000+0j))
    >>> round(stable_step([-1e4], "rk4")[0] * 1e4, 4)
    2.7853
    """
    best = None
    for lam in np.asarray(eigenvalues, dtype=complex):
        if not (np.isfinite(lam) and lam.real < 0.0):
            continue
        h = _ray_limit(method, complex(lam))
        if best is None or h < best[0]:
            best = (float(h), complex(lam))
    return best


def state_jacobian(sim, t: float, x: np.ndarray, v: np.ndarray, tables) -> np.ndarray:
    """:math:`J_{ij} = \\partial f_i/\\partial x_j` of the states of ``sim`` at ``(t, x, v)``.

    Forward differences of the plain-Python ``_eval`` (bit for bit the compiled one),
    increments as the Rosenbrock step's (module docstring); an entry whose quotient
    differs by more than half between that increment and the wider one of `WIDE_REL` is
    left out (set to 0): it crosses a switch, or holds only very near the state.  ``x``
    and ``v`` are not modified.
    """
    from . import jit

    lay = sim.layout
    nx, n = lay.nx, lay.n_total
    if sim._py_ns is None:
        sim._py_ns = jit.build(sim.source, sim._relations, compiled=False, name=sim.graph.name)
    ev = sim._py_ns["_eval"]

    def f(xx):
        dx = np.zeros(n)
        TT, VV, OFF, CNT, CUR = pack(tables)  # a cursor of its own for every evaluation
        with np.errstate(all="ignore"):
            ev(float(t), xx, np.array(v, dtype=float), dx, sim.params, TT, VV, OFF, CNT, CUR)
        return dx[:nx]

    x = np.array(x, dtype=float)
    f0 = f(x.copy())
    J = np.zeros((nx, nx))
    for j in range(nx):
        scale = max(abs(x[j]), 1.0)
        cols = []
        for step in (JAC_REL_STEP * scale, WIDE_REL * scale):
            xp = x.copy()
            xp[j] += step
            cols.append((f(xp) - f0) / step)
        near, wide = cols
        smooth = np.abs(near - wide) <= 0.5 * np.maximum(np.abs(near), np.abs(wide)) + 1e-300
        J[:, j] = np.where(smooth, near, 0.0)
    return J


@dataclass(frozen=True)
class StepEstimate:
    """The stable step of an explicit method at one state of a run."""

    method: str
    dt: float
    stable_dt: float
    eigenvalue: complex
    t: float
    #: The state with the largest share of the limiting mode's eigenvector.
    state: str = ""
    #: For Euler, RK4's stable step on the same eigenvalues [s] (RK4 is offered only where
    #: the step is within it).
    rk4_dt: float | None = None

    @property
    def exceeds(self) -> bool:
        """Whether the step is beyond the stable step."""
        return self.dt > self.stable_dt

    @property
    def advice(self) -> float:
        """A step 10 % below the stable one, rounded down to two significant digits [s]
        (at the stable step itself the fastest mode neither grows nor decays)."""
        h = 0.9 * self.stable_dt
        e = math.floor(math.log10(h))
        return math.floor(h / 10 ** (e - 1) + 1e-9) * 10 ** (e - 1)

    def text(self) -> str:
        """``dt = … exceeds Euler's stable step ≈ … s: use dt ≤ … or method=…``."""
        lam = self.eigenvalue
        lam_text = f"{lam.real:.4g}" if abs(lam.imag) <= 1e-12 * abs(lam) else f"{lam.real:.4g} ± {abs(lam.imag):.4g}i"
        where = f"eigenvalue λ = {lam_text} 1/s of the states' Jacobian at t = {self.t:.6g} s" + (
            f", mostly state '{self.state}'" if self.state else "")
        name = NAMES[self.method]
        other = "method='linear-implicit-euler'"
        if self.method == "euler" and self.rk4_dt is not None and self.dt <= self.rk4_dt:
            other = f"method='rk4' (stable to ≈ {self.rk4_dt:.3g} s) or 'linear-implicit-euler'"
        if self.exceeds:
            return (f"dt = {self.dt:g} s exceeds {name}'s stable step ≈ {self.stable_dt:.3g} s ({where}): use "
                    f"dt ≤ {self.advice:.2g} s or {other} (linearly implicit, stable on stiff modes)")
        return (f"dt = {self.dt:g} s is within {name}'s stable step ≈ {self.stable_dt:.3g} s ({where}): the "
                "blow-up is not the step's; look at the element named")


def estimate(sim, t: float, x: np.ndarray, v: np.ndarray, tables) -> StepEstimate | None:
    """The `StepEstimate` of ``sim`` at ``(t, x, v)``; None for an implicit or adaptive
    method, a graph without states, a Jacobian that is not finite or has no damped mode."""
    if sim.method not in REAL_AXIS or sim.layout.nx == 0:
        return None
    if not (np.all(np.isfinite(x[:sim.layout.nx]))):
        return None
    J = state_jacobian(sim, t, x, v, tables)
    if not np.all(np.isfinite(J)):
        return None
    lams, vecs = np.linalg.eig(J)
    found = stable_step(lams, sim.method)
    if found is None:
        return None
    # the state the mode lives on names where the stiffness is (an inductor, a capacitor)
    k = int(np.argmin(np.abs(lams - found[1])))
    state = sim.layout.states[int(np.argmax(np.abs(vecs[:, k])))]
    rk4 = stable_step(lams, "rk4") if sim.method == "euler" else None
    return StepEstimate(sim.method, float(sim.dt), found[0], found[1], float(t), state,
                        rk4[0] if rk4 is not None else None)


def warn_if_unstable(sim, t: float, x, v, tables, when: str, stacklevel: int = 3) -> StepEstimate | None:
    """Warn (`StepWarning`) when the step of ``sim`` exceeds its stable step at ``(t, x, v)``."""
    try:
        est = estimate(sim, t, x, v, tables)
    except Exception:  # noqa: BLE001 - an estimate that fails must not stop a run that may work
        return None
    if est is not None and est.exceeds:
        warnings.warn(f"graph '{sim.graph.name}' {when}: {est.text()}; the run will likely turn non-finite",
                      StepWarning, stacklevel=stacklevel)
    return est


__all__ = ["REAL_AXIS", "StepEstimate", "StepWarning", "amplification", "estimate", "stable_step",
           "state_jacobian", "warn_if_unstable"]
