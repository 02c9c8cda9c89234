"""Reproduction of section 4 of the FCHEV paper: WLTC class 3b with both speed controllers.

`run_study` derives the control of `models.fchev.plant` twice (backstepping sliding mode and
PID speed controllers, the rest identical), runs the closed loops at the paper's step
through the compiled loop, and returns the results with a summary (`models.fchev.metrics`);
`write_outputs` draws the equivalents of Fig. 10–13 (PNG and SVG) and writes
``summary.json``; `claims_table` sets the paper's claims beside this model's figures.
``emr reproduce fchev`` is `models.fchev.cli`.
"""
from __future__ import annotations

import warnings
from collections.abc import Mapping
from concurrent.futures import ThreadPoolExecutor
from typing import Any

import numpy as np

from emr import ParameterError, SimulationError
from emr.export import provenance
from emr.simulation import DEFAULT_ROWS

from diagrams.view import Run

from ..cycles import DrivingCycle, wltc_class3b
from ..study_io import Steps, format_table, output_dir, pyplot, save_figure, write_json, write_view
from .control import STEPS, closed_loop
from .metrics import BRANCHES, TrackingLostWarning, check_run, summarize_run
from .plant import plant
from .strategy import FCHEVStrategy, ems_settings


def parse_settings(items) -> tuple[dict, dict]:
    """``["sc.C_0=100", "ems.k_v_sc=0"]`` → plant overrides and strategy settings (`split_settings`).

    Values are numbers, or ``true``/``false``.

    Raises
    ------
    ParameterError
        A malformed item, or a key or value the plant or the strategy refuses (the
        message names it).

    Examples
    --------
    >>> parse_settings(["vehicle.mass=1400", "ems.k_v_sc=0"])
    ({'vehicle.mass': 1400.0}, {'k_v_sc': 0.0})
    """
    given = {}
    for item in items or ():
        key, sep, text = str(item).partition("=")
        key, text = key.strip(), text.strip()
        if not sep or "." not in key or not text:
            raise ParameterError(f"--set {item!r}: give KEY=VALUE with KEY 'element.parameter' or "
                                 "'ems.parameter'")
        low = text.lower()
        if low in ("true", "false"):
            given[key] = low == "true"
        else:
            try:
                given[key] = float(text)
            except ValueError:
                raise ParameterError(f"--set {item!r}: value {text!r} is not a number (or true/false)") from None
    return split_settings(given)


def split_settings(settings: Mapping[str, Any]) -> tuple[dict, dict]:
    """``{"sc.C_0": 100.0, "ems.k_v_sc": 0.0}`` → plant overrides and strategy settings.

    Keys ``ems.<name>`` go to the strategy (`models.fchev.strategy.FCHEVStrategy`), every
    other key to the plant (`models.fchev.plant.design`: ``element.parameter`` or
    ``vehicle.mass``).  The settings are checked here, before anything runs.

    Raises
    ------
    ParameterError
        A key without ``element.``, a value that is not a number or a boolean, or a key
        or value the plant or the strategy refuses (the message names it).
    """
    overrides, ems = {}, {}
    for key, value in settings.items():
        if "." not in key:
            raise ParameterError(f"setting {key!r}: give 'element.parameter' or 'ems.parameter'")
        if not isinstance(value, (bool, int, float)):
            raise ParameterError(f"setting {key!r}: value {value!r} is not a number (or true/false)")
        el, _, name = key.partition(".")
        if el == "ems":
            ems[name] = value
        else:
            overrides[key] = value
    g = plant(overrides)
    FCHEVStrategy("ems", **ems_settings(g, ems))
    return overrides, ems


def run_study(cycle: DrivingCycle | None = None, *, t_end: float | None = None, steps: Steps = STEPS,
              controllers=("smc", "pid"), overrides=None, ems=None):
    """Run the closed loop once per speed controller.

    ``overrides`` are plant parameters (`models.fchev.plant.design`), ``ems`` strategy settings
    (`models.fchev.strategy.ems_settings`); both are recorded in the summary (``settings``).
    ``steps`` are the fixed-step method, step and logging period (the paper's by default).

    Returns
    -------
    results : dict
        ``{controller: Result}``.
    summary : dict
        ``controllers.<name>.…`` per run, and the SMC run's figures at the top level.
    refs : dict
        Names of the current references in the closed graph.
    """
    cycle = cycle if cycle is not None else wltc_class3b()
    if t_end is not None:
        cycle = cycle.truncated(t_end)
    _, t_stop = steps.steps_to(float(cycle.time_s[-1]))

    def one(name):
        control, refs = closed_loop(name, cycle, overrides=overrides, ems=ems)
        sim = control.graph.compile(dt=steps.dt, method=steps.method)
        stopped = None
        try:
            res = sim.run(t_stop, control.inputs, log_dt=steps.log_dt)
        except SimulationError as exc:
            # keep what was computed: the figures and the summary show where it failed
            res, stopped = exc.result, str(exc)
            res.data = res.data[np.all(np.isfinite(res.data), axis=1)]
            warnings.warn(f"{name}: {stopped}", TrackingLostWarning, stacklevel=2)
        run = summarize_run(res, cycle, refs)
        if stopped is not None:
            run.update(tracking_lost=True, run_stopped=stopped,
                       tracking_lost_at_s=run["tracking_lost_at_s"] or float(res.t[-1]))
        run["warnings"] = check_run(name, run)
        return res, run, refs

    # the controllers run concurrently: the compiled loop releases the GIL (one
    # compiles while the other runs); each run is the same as alone, bit for bit
    with ThreadPoolExecutor(max_workers=len(controllers), thread_name_prefix="reproduce") as pool:
        done = dict(zip(controllers, pool.map(one, controllers)))
    results = {name: done[name][0] for name in controllers}
    runs = {name: done[name][1] for name in controllers}
    refs = done[controllers[-1]][2]
    first = runs[controllers[0]]
    summary = {"cycle": cycle.name, "t_end_s": t_stop, "solver": first["solver"],
               "settings": {"plant": dict(overrides or {}), "ems": dict(ems or {})},
               "controllers": runs,
               **{k: first[k] for k in ("soc", "hydrogen_g", "energy_balance_error", "steps", "current_rmse_a",
                                        "tracking_lost")},
               "wall_s": float(sum(r["wall_s"] for r in runs.values())),
               "steps_total": int(sum(r["steps"] for r in runs.values()))}
    return results, summary, refs


def claims_table(summary: dict) -> str:
    """The paper's claims of section 4 beside this model's figures."""
    c = summary["controllers"]
    smc, pid = c.get("smc"), c.get("pid")
    rows = [("claim (paper, section 4)", "paper", f"this model ({summary['solver']})")]
    if smc and pid:
        better = smc["speed_rmse_kmh"] < pid["speed_rmse_kmh"] and \
            smc["speed_max_error_kmh"] < pid["speed_max_error_kmh"]
        rows.append(("SMC tracks the WLTC speed better than PID (Fig. 10)", "yes, qualitative",
                     f"{'yes' if better else 'NO'}: RMS {smc['speed_rmse_kmh']:.3f} vs {pid['speed_rmse_kmh']:.3f} "
                     f"km/h, max {smc['speed_max_error_kmh']:.3f} vs {pid['speed_max_error_kmh']:.3f} km/h"))
    for name, r in c.items():
        rows.append((f"three converter currents follow their references (Fig. 11-12), {name}",
                     "yes, qualitative", "RMS error " + ", ".join(f"{x:.3f}" for x in r["current_rmse_a"]) +
                     " A (fc, battery, sc)"))
    ref = smc or next(iter(c.values()))
    db = ref["soc"]["battery"][1] - ref["soc"]["battery"][0]
    ds = ref["soc"]["supercapacitor"][1] - ref["soc"]["supercapacitor"][0]
    gap = ref["soc_gap_min"]
    rows.append(("battery SOC 'significantly lower' than the SC's (Fig. 13), at every instant", "yes, qualitative",
                 f"{'yes' if gap > 0 else 'NO'}: SC - battery >= {gap:.3f}; battery "
                 f"{ref['soc']['battery'][0]:.3f}-{ref['soc']['battery'][1]:.3f}, "
                 f"SC {ref['soc']['supercapacitor'][0]:.3f}-{ref['soc']['supercapacitor'][1]:.3f}"))
    rows.append(("... read as: battery SOC swings less than the SC's", "yes, qualitative",
                 f"{'yes' if db < ds else 'NO'}: swing {db:.4f} vs {ds:.4f}"))
    phases = ref.get("soc_swing_by_phase") or {}
    if phases:
        rows.append(("... per WLTC phase (swing battery / SC; battery output)", "-", "; ".join(
            f"{k} {'yes' if v['battery'] < v['supercapacitor'] else 'NO'} {v['battery']:.3f}/"
            f"{v['supercapacitor']:.3f}, {v['battery_kwh']:+.2f} kWh" for k, v in phases.items())))
    rows.append(("sampling time Ts (section 4)", "1e-4 s", f"{summary['solver']}, {summary['steps']} steps"))
    settings = summary.get("settings") or {}
    changed = {**settings.get("plant", {}), **{f"ems.{k}": v for k, v in settings.get("ems", {}).items()}}
    if changed:
        rows.append(("settings changed from the defaults (--set)", "-",
                     ", ".join(f"{k}={v:g}" if isinstance(v, float) else f"{k}={v}" for k, v in changed.items())))
    rows.append(("hydrogen consumed", "not given", f"{summary['hydrogen_g']:.1f} g"))
    rows.append(("energy balance (not in the paper)", "-", f"max relative error {summary['energy_balance_error']:.2e}"))
    for name, r in c.items():
        rows.append((f"tracking within ±2 km/h, ±1 s, {name}", "-",
                     "LOST at %.1f s" % r["tracking_lost_at_s"] if r["tracking_lost"] else "kept"))
    return format_table(rows)


def write_outputs(results: dict, summary: dict, refs: dict, cycle: DrivingCycle, out) -> list:
    """Fig. 10–13 equivalents as PNG and SVG, the time series of each run
    (``timeseries_<controller>.nc``, every logged column, compressed, one row in as many
    as keep about `emr.simulation.DEFAULT_ROWS`) and ``summary.json`` (with the versions
    and the command line, ``provenance``) and ``view.html`` (both runs on the EMR, switchable:
    `diagrams.view`), in ``out``."""
    plt = pyplot()
    out = output_dir(out)
    solver = summary["solver"]
    written = []
    colors = {"smc": "tab:blue", "pid": "tab:orange"}
    labels = {"smc": "backstepping SMC", "pid": "PID"}

    def save(fig, stem):
        written.extend(save_figure(fig, out, stem, formats=("png", "svg")))

    # Fig. 10: speed tracking and its error
    fig, (ax1, ax2) = plt.subplots(2, 1, figsize=(10, 6.5), sharex=True)
    ax1.plot(cycle.time_s, cycle.speed_kmh, "k-", lw=1.0, label=f"reference ({cycle.name})")
    for name, res in results.items():
        ax1.plot(res.t, res["chassis.v"] * 3.6, color=colors.get(name), lw=0.8, label=labels.get(name, name))
        ax2.plot(res.t, res["chassis.v"] * 3.6 - np.interp(res.t, cycle.time_s, cycle.speed_kmh),
                 color=colors.get(name), lw=0.6, label=labels.get(name, name))
    ax1.set_ylabel("speed [km/h]")
    ax1.legend(loc="upper left")
    ax1.set_title(f"Velocity tracking (Fig. 10) — {solver}")
    ax2.set_ylabel("speed error [km/h]")
    ax2.set_xlabel("time [s]")
    ax2.legend(loc="upper left")
    save(fig, "fig10_speed_tracking")

    # Fig. 11: converter output currents and their references (SMC run)
    name0 = "smc" if "smc" in results else next(iter(results))
    res = results[name0]
    fig, axes = plt.subplots(3, 1, figsize=(10, 7.5), sharex=True)
    for ax, (key, var) in zip(axes, BRANCHES):
        ax.plot(res.t, res[refs[var]], "k-", lw=0.8, label="reference")
        ax.plot(res.t, res[var], color="tab:red", lw=0.6, label="measured")
        ax.set_ylabel(f"i_O {key} [A]")
        ax.legend(loc="upper left")
    axes[0].set_title(f"Converter output currents, {labels.get(name0, name0)} (Fig. 11) — {solver}")
    axes[-1].set_xlabel("time [s]")
    save(fig, "fig11_currents")

    # Fig. 12: current tracking errors
    fig, axes = plt.subplots(3, 1, figsize=(10, 7.5), sharex=True)
    for ax, (key, var) in zip(axes, BRANCHES):
        for name, r in results.items():
            ax.plot(r.t, r[var] - r[refs[var]], color=colors.get(name), lw=0.6, label=labels.get(name, name))
        ax.set_ylabel(f"e_O {key} [A]")
        ax.legend(loc="upper left")
    axes[0].set_title(f"Current tracking errors (Fig. 12) — {solver}")
    axes[-1].set_xlabel("time [s]")
    save(fig, "fig12_current_errors")

    # Fig. 13: states of charge
    fig, ax = plt.subplots(figsize=(10, 4))
    for name, r in results.items():
        ax.plot(r.t, r["bat.soc"] * 100, color=colors.get(name), lw=1.0, label=f"battery, {labels.get(name, name)}")
        ax.plot(r.t, r["sc.soc"] * 100, color=colors.get(name), lw=1.0, ls="--",
                label=f"supercapacitor, {labels.get(name, name)}")
    first = next(iter(results.values()))
    # the strategy's SC target, lowered with speed (the reason the SC swings more)
    ax.plot(first.t, first["ems.soc_sc_ref"] * 100, color="0.55", lw=0.6, ls=":",
            label="supercapacitor target (strategy)")
    ax.set_ylabel("SOC [%]")
    ax.set_xlabel("time [s]")
    ax.set_title(f"States of charge (Fig. 13) — {solver}")
    ax.legend(loc="lower left")
    save(fig, "fig13_soc")

    for name, r in results.items():
        # at most about DEFAULT_ROWS rows, as a run logs by default (0.1 s over the WLTC)
        every = max(1, -(-r.t.size // DEFAULT_ROWS))
        written.append(r.thinned(every).save(out / f"timeseries_{name}.nc", compress=True))
    summary["provenance"] = provenance()
    written.append(write_json(out / "summary.json", summary))
    # both controllers on the EMR, switchable (diagrams.view)
    view = write_view([Run(r, labels.get(name, name)) for name, r in results.items()], out / "view.html",
                      title=f"FCHEV on {cycle.name} — {solver}")
    if view is not None:
        written.append(view)
    return written


__all__ = ["run_study", "parse_settings", "split_settings", "claims_table", "write_outputs", "STEPS"]
