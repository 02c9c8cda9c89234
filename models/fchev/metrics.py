"""Figures of one FCHEV closed-loop run: speed and current tracking, states of charge, hydrogen.

Tracking is judged against the WLTP driver tolerance: the speed must stay within
2 km/h of the highest (lowest) reference speed found within ±1 s.  Leaving that band
is reported as lost tracking (a `TrackingLostWarning` and ``tracking_lost`` in the
summary), with the first time it happens; a storage leaving its usable range of state
of charge is a `SourceLimitWarning`.
"""
from __future__ import annotations

import warnings

import numpy as np
from scipy.integrate import trapezoid

from ..cycles import WLTC_3B_NAME, WLTC_3B_PHASES, DrivingCycle

#: WLTP speed tolerance: ±2 km/h around the trace, ±1 s in time.
TOLERANCE_KMH = 2.0
TOLERANCE_S = 1.0


class TrackingLostWarning(UserWarning):
    """The vehicle left the speed tolerance band of the driving cycle."""


class SourceLimitWarning(UserWarning):
    """A storage left its usable state-of-charge range during the run."""


#: usable SOC ranges checked after a run
SOC_RANGES = {"bat.soc": (0.1, 0.95), "sc.soc": (0.25, 1.0)}

#: converter output currents and the names of their references in the closed graph
BRANCHES = (("fc", "chop_fc.i_O"), ("battery", "chop_bat.i_O"), ("supercapacitor", "chop_sc.i_O"))


def tolerance_band(cycle: DrivingCycle, t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Lower and upper speed bounds [km/h] of the WLTP tolerance at times ``t``."""
    grid_dt = 0.05
    grid = np.arange(cycle.time_s[0], cycle.time_s[-1] + grid_dt / 2, grid_dt)
    v = np.interp(grid, cycle.time_s, cycle.speed_kmh)
    w = round(TOLERANCE_S / grid_dt)
    pad_lo = np.concatenate([np.full(w, v[0]), v, np.full(w, v[-1])])
    win = np.lib.stride_tricks.sliding_window_view(pad_lo, 2 * w + 1)
    lo = win.min(axis=1) - TOLERANCE_KMH
    hi = win.max(axis=1) + TOLERANCE_KMH
    return np.interp(t, grid, lo), np.interp(t, grid, hi)


def speed_metrics(res, cycle: DrivingCycle) -> dict:
    """Speed tracking figures of one run: RMS and largest error, tolerance violations.

    ``tracking_margin_kmh`` is the smallest distance of the speed to the edge of the
    tolerance band, :math:`\\min_t \\min(v - v_{lo}, v_{hi} - v)`: 2 km/h at most (a perfect
    follower on a steady stretch), negative when the speed left the band.
    """
    t = res.t
    v = res["chassis.v"] * 3.6
    v_ref = np.interp(t, cycle.time_s, cycle.speed_kmh)
    err = v - v_ref
    lo, hi = tolerance_band(cycle, t)
    out = (v < lo - 1e-9) | (v > hi + 1e-9)
    first = float(t[np.argmax(out)]) if out.any() else None
    # how close the speed came to the band's edge: negative once it left the band
    margin = float(np.min(np.minimum(v - lo, hi - v)))
    return {"speed_rmse_kmh": float(np.sqrt(np.mean(err ** 2))),
            "tracking_margin_kmh": margin,
            "speed_max_error_kmh": float(np.max(np.abs(err))),
            "tracking_lost": bool(out.any()),
            "tracking_lost_at_s": first,
            "time_outside_tolerance_s": float(np.sum(out) * (t[1] - t[0])) if t.size > 1 else 0.0}


def current_metrics(res, refs: dict[str, str]) -> dict:
    """RMS and largest tracking error of the three converter output currents [A]."""
    rms, mx = [], []
    for _key, var in BRANCHES:
        e = res[var] - res[refs[var]]
        rms.append(float(np.sqrt(np.mean(e ** 2))))
        mx.append(float(np.max(np.abs(e))))
    return {"current_rmse_a": rms, "current_max_error_a": mx,
            "current_branches": [k for k, _ in BRANCHES]}


def soc_swing_by_phase(res) -> dict:
    """SOC swing (max - min) of both storages, and the battery's net output [kWh], per WLTC phase.

    Phases the run does not reach are left out; a cycle longer than the WLTC is cut
    at 1800 s.  The battery energy is :math:`\\int u_B i_B\\,dt` at its terminals.
    """
    t = res.t
    p_bat = res["bat.u"] * res["bat.i"]
    out = {}
    for name, lo, hi in WLTC_3B_PHASES:
        sel = (t >= lo) & (t <= hi)
        if np.count_nonzero(sel) < 2 or t[-1] < hi - 1.0:
            continue
        sb, ss = res["bat.soc"][sel], res["sc.soc"][sel]
        out[name] = {"battery": float(sb.max() - sb.min()), "supercapacitor": float(ss.max() - ss.min()),
                     "battery_kwh": float(trapezoid(p_bat[sel], t[sel])) / 3.6e6}
    return out


def summarize_run(res, cycle: DrivingCycle, refs: dict[str, str]) -> dict:
    """Every figure of one closed-loop run (see the module docstring)."""
    audit = res.energy_audit()
    s = {**speed_metrics(res, cycle), **current_metrics(res, refs)}
    s["soc"] = {"battery": [float(res["bat.soc"].min()), float(res["bat.soc"].max())],
                "supercapacitor": [float(res["sc.soc"].min()), float(res["sc.soc"].max())]}
    s["soc_final"] = {"battery": res.final("bat.soc"), "supercapacitor": res.final("sc.soc")}
    # Fig. 13 read point by point: how far the battery's SOC stays below the SC's
    s["soc_gap_min"] = float(np.min(res["sc.soc"] - res["bat.soc"]))
    # the phases are those of the WLTC: another cycle has none
    if cycle.name == WLTC_3B_NAME:
        s["soc_swing_by_phase"] = soc_swing_by_phase(res)
    s["hydrogen_g"] = res.final("fc.m_H2")
    s["energy_balance_error"] = float(audit.max_relative_error)
    s["steps"] = int(res.info["steps"])
    s["wall_s"] = float(res.info["wall_s"])
    s["compile_s"] = float(res.info["compile_s"])
    s["solver"] = f"{res.info['method']}, dt = {res.info['dt']:g} s"
    return s


def check_run(name: str, summary: dict) -> list[str]:
    """Warn (and return the messages) when tracking was lost or a storage left its range."""
    msgs = []
    if summary["tracking_lost"]:
        msgs.append(f"{name}: tracking lost at t = {summary['tracking_lost_at_s']:.2f} s (speed outside "
                    f"±{TOLERANCE_KMH:g} km/h, ±{TOLERANCE_S:g} s of the cycle for "
                    f"{summary['time_outside_tolerance_s']:.1f} s; largest error "
                    f"{summary['speed_max_error_kmh']:.2f} km/h): the sources or the drive saturate")
        warnings.warn(msgs[-1], TrackingLostWarning, stacklevel=2)
    for key, (lo, hi) in SOC_RANGES.items():
        which = "battery" if key.startswith("bat") else "supercapacitor"
        smin, smax = summary["soc"][which]
        if smin < lo or smax > hi:
            msgs.append(f"{name}: {which} SOC went to [{smin:.3f}, {smax:.3f}], outside its usable "
                        f"range [{lo:g}, {hi:g}]")
            warnings.warn(msgs[-1], SourceLimitWarning, stacklevel=2)
    return msgs


__all__ = ["BRANCHES", "SOC_RANGES", "TOLERANCE_KMH", "TOLERANCE_S", "SourceLimitWarning",
           "TrackingLostWarning", "check_run", "current_metrics", "soc_swing_by_phase", "speed_metrics",
           "summarize_run", "tolerance_band"]
