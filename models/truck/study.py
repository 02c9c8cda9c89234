"""The energy-management study of seed 001, section 4: both trucks over a cycle, their metrics.

`run_vehicle` simulates one configuration of `models.truck.plant` (closed loop:
inversion-based speed and bus-voltage control under the rule-based strategy) and
evaluates eq. (15)–(19) on the run (`models.truck.metrics.metrics_of`).  `reproduce` runs the three-source truck
and its two-source counterpart, writes Fig. 10–11-like plots and ``summary.json``, and
prints the figures beside the paper's with the arithmetic that explains the differences.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from emr.errors import EMRError
from emr.export import provenance

from ..study_io import Steps, output_dir, pyplot, save_figure, write_json, write_view
from . import metrics as tm
from .components import FARADAY, M_H2, LithiumPack
from .control import STEPS, coarse as coarse_loop, controlled
from .plant import Configuration, TruckSpec, cycle_demand

#: Steps of `reproduce` (``emr reproduce truck``): Euler gives RK4's figures at 0.5 ms over
#: C-WTVC at 5.8 times less loop time (docs/long_horizons.md); `run_vehicle` keeps `STEPS`.
REPRODUCE_STEPS = Steps(dt=5e-4, method="euler", log_dt=0.1)

#: The paper's results, section 4.2.
PAPER = {"three_source": {"hydrogen_g": 4443.6, "fc_degradation_pct": 0.0074, "battery_aheff_ah": 0.6401},
         "two_source": {"hydrogen_g": 4436.2, "fc_degradation_pct": 0.0074, "battery_aheff_ah": 1.7891},
         "aheff_reduction_pct": 64.0}


@dataclass
class VehicleRun:
    """A simulated run of one truck configuration and its metrics."""

    name: str
    config: Configuration
    result: object
    metrics: dict = field(default_factory=dict)


def run_vehicle(cycle, cfg: Configuration, spec: TruckSpec | None = None, *, t_end: float | None = None,
                steps: Steps = STEPS, name: str | None = None, coarse: bool = False) -> VehicleRun:
    """Simulate ``cfg`` over ``cycle`` (from its start to ``t_end``) and evaluate the metrics.

    The strategy's averages are computed from the demand of the whole cycle (the paper's
    "average demand power of the working conditions").  ``coarse`` runs the graph with its
    fast states and loops static (`models.truck.control.coarse`), for coarse steps.
    """
    spec = spec or TruckSpec()
    graph, inputs = controlled(cfg, spec, cycle)
    if coarse:
        # long horizons (docs/long_horizons.md)
        graph = coarse_loop(graph)
    sim = graph.compile(dt=steps.dt, method=steps.method)
    t0 = float(cycle.time_s[0])
    t1 = float(cycle.time_s[-1]) if t_end is None else float(t_end)
    if not t0 < t1 <= float(cycle.time_s[-1]):
        raise EMRError(f"t_end = {t1} s lies outside the cycle [{t0}, {float(cycle.time_s[-1])}] s")
    res = sim.run(t1, inputs, t_start=t0, log_dt=steps.log_dt)
    run = VehicleRun(name or graph.name, cfg, res)
    run.metrics = tm.metrics_of(res, cfg, spec)
    if cfg.battery and not cfg.ultracap:
        run.metrics["split_estimate_ah"] = split_estimate_ah(cycle, spec, t1)
    return run


#: The two readings of the stack compared side by side.
READINGS = {"table1": "Table 1 stack", "scaled": "stack scaled to 130 kW"}

#: The modes of `compare_modes`: the paper's rules alone, the default (every addition), and the
#: default without the governor, under which both trucks follow the whole cycle.
COMPARE_MODES = {"paper": {"strategy": "paper"}, "limits": {}, "limits -governor": {"governor": False}}


def reading_specs(spec: TruckSpec | None = None) -> dict[str, TruckSpec]:
    """``{"table1": spec, "scaled": spec with the stack scaled to Table 5's peak}`` (`READINGS`)."""
    spec = spec or TruckSpec()
    return {"table1": spec, "scaled": spec.scaled_stack()}


def split_estimate_ah(cycle, spec: TruckSpec, t_end: float | None = None) -> dict:
    """Quasi-static battery Ah of the two-source truck, from the demand alone, with and without the stack's cap.

    The fuel cell follows rule 1 (start latch, Butterworth filter, floor) on the backward
    demand of the cycle, capped at the stack's bus maximum or not; the battery takes the
    rest, :math:`Ah = \\int |P_{req} - P_{fc}|\\,dt / (3600\\,U_{nom})` with the pack's
    nominal 406.8 V.  No SOC limit, no loss: it isolates what the low-pass split and the cap
    each leave to the battery.
    """
    from .strategy import SAMPLE_TIME, design_averages, fc_bus_power_max, offline_fc_power

    t, p = cycle_demand(cycle, spec)
    if t_end is not None:
        keep = t <= t_end
        t, p = t[keep], p[keep]
    u_nom = 3.6 * LithiumPack("bat").params.n_series
    p_min = spec.fc_floor * spec.fc_p_max_table2
    out = {}
    for key, cap in (("capped", fc_bus_power_max(spec)), ("uncapped", 1e12)):
        avg = design_averages(t, p, spec.cutoff_hz, p_min, cap)
        ts, p_fc = offline_fc_power(t, p, avg["p_avg"], p_min, cap, spec.cutoff_hz)
        out[key] = float(np.sum(np.abs(np.interp(ts, t, p) - p_fc)) * SAMPLE_TIME / 3600.0 / u_nom)
    return out


def _explain(three: dict, two: dict, scaled: tuple[dict, dict] | None = None) -> list[str]:
    """Arithmetic behind the differences to the paper's figures, from the figures of the runs."""
    T = three["duration_s"]
    n = three["fc_cells"]
    lines = []
    for key, label in (("three_source", "three sources"), ("two_source", "two sources")):
        m = PAPER[key]["hydrogen_g"]
        i_mean = m * 2.0 * FARADAY / (n * M_H2 * T)
        lines.append(f"- hydrogen ({label}): {m} g over {T:.0f} s is {m / T:.3f} g/s, i.e. "
                     f"{m / T * tm.LHV_H2 / 1e3:.0f} kW of hydrogen (LHV); by eq. (15) with N = {n} the stack would "
                     f"carry {i_mean:.1f} A on average ({i_mean / 225.0 * 100:.0f} % of J_max·A = 225 A) for the whole "
                     "cycle")
    eta = three["hydrogen_terms"]["eta_fc"]
    p_paper = PAPER["three_source"]["hydrogen_g"] / T * tm.LHV_H2 * eta / 1e3
    lines.append(f"  at this stack's mean efficiency ({eta:.3f}) that hydrogen is {p_paper:.0f} kW of electricity for "
                 f"{T:.0f} s, {p_paper / three['mean_demand_kw']:.1f} times the cycle's mean bus demand of "
                 f"{three['mean_demand_kw']:.1f} kW, and above the {three['fc_stack_max_kw']:.1f} kW that Table 1's "
                 f"stack can deliver at all; here the stack delivers {three['mean_fc_power_kw']:.1f} kW on average: "
                 f"{three['c1_g']:.0f} g (eq. 15), {three['hydrogen_g']:.0f} g with the storages' equivalent (eq. 16)")
    lines += degradation_lines(three, two, *(scaled or ()))
    for key, run in (("three_source", three), ("two_source", two)):
        ah = PAPER[key]["battery_aheff_ah"]
        lines.append(f"- Aheff ({key.replace('_', '-')}): {ah} Ah over {T:.0f} s means a mean |i_b| of at most "
                     f"{ah * 3600 / T:.2f} A ({ah * 3600 / T * 406.8 / 1e3:.2f} kW at 406.8 V); this model's battery "
                     f"carries {run['mean_abs_battery_current_a']:.1f} A on average, {run['battery_aheff_ah']:.1f} Ah "
                     f"by eq. (18) (BSOC {run['bsoc_start']:.2f} → {run['bsoc_end']:.3f}, lowest "
                     f"{run['bsoc_range'][0]:.3f})")
    lines.append("  the paper's Aheff values are not reproduced: no reading of eq. (18) on this pack gives them; "
                 f"the reduction with the ultracapacitor is {aheff_reduction(three, two):.0f} % here, "
                 f"{PAPER['aheff_reduction_pct']:.0f} % in the paper (the cut-off sweep, "
                 "benchmarks/truck_cutoff_sweep.py, gives the reduction at each cut-off)")
    est = two.get("split_estimate_ah")
    if est:
        share = est["uncapped"] / est["capped"] * 100.0 if est["capped"] > 0 else 0.0
        verdict = "the low-pass split dominates, not the stack's cap" if share >= 50.0 else \
            "the stack's cap dominates, not the low-pass split"
        lines.append(f"  {verdict}: from the demand alone (rule 1 at "
                     f"{two['cutoff_hz']:g} Hz, the battery taking the rest) the two-source battery carries "
                     f"{est['capped']:.1f} Ah with the stack's cap and {est['uncapped']:.1f} Ah without it "
                     f"({share:.0f} % of it is the filter's split)")
    for label, pair in (("Table 1 stack", (three, two)),) + ((("scaled stack", scaled),) if scaled else ()):
        for key, run in zip(("three-source", "two-source"), pair):
            if run.get("time_limited_s", 0.0) > 0.0:
                lines.append(f"- behind the cycle ({key}, {label}, {run['fc_stack_max_kw']:.1f} kW stack): the "
                             f"sources' limits held the speed for {run['time_limited_s']:.0f} s, "
                             f"{run['distance_behind_m']:.0f} m behind at the end "
                             f"({run['time_behind_s']:.0f} s at the cycle's mean speed)")
    return lines


_KEYS = ("mode", "distance_km", "distance_deficit_m", "hydrogen_g", "h2_g_per_km", "fc_degradation_pct",
         "battery_aheff_ah", "aheff_ah_per_km")


def aheff_reduction(three: dict, two: dict) -> float:
    """Reduction of the battery's Aheff with the ultracapacitor [%]: :math:`1 - Ah_3 / Ah_2`."""
    a3, a2 = three["battery_aheff_ah"], two["battery_aheff_ah"]
    return (1.0 - a3 / a2) * 100.0 if a2 > 0 else 0.0


def degradation_lines(*runs: dict) -> list[str]:
    """Eq. (19) term by term for each run, and why it reduces to :math:`K_p \\beta T` when it does.

    For Table 1's stack under the default mode every term but the natural one is zero or
    negligible by construction: the stack never stops once on (``n1``), the floor of
    ``idle_floor`` keeps it above 5 % of 130 kW (``t1``), its 101.8 kW maximum is below 90 %
    of 130 kW (``t3``), and the filter keeps its load changes below 10 % of 130 kW per second
    but where the cascade moves it (``t2``, weighted by Table 2's small :math:`k_3`).  The
    run "reduces" when the other terms give less than 1 % of the total.
    """
    c = tm.TABLE2
    lines = []
    for run in runs:
        d = run["degradation_terms"]
        natural = c["Kp"] * c["beta"] * d["duration_h"]
        parts = {"t1": c["Kp"] * c["k1"] * d["t1_h"], "n1": c["Kp"] * c["k2"] * d["n1"],
                 "t2": c["Kp"] * c["k3"] * d["t2_h"], "t3": c["Kp"] * c["k4"] * d["t3_h"]}
        why = []
        if d["n1"] == 0:
            why.append("the stack never stops once on (n1 = 0)")
        if d["t1_h"] == 0.0:
            why.append("it stays above 5 % of 130 kW (t1 = 0" + (", the idle floor)" if run["additions"]["idle_floor"]
                                                                   else ")"))
        if d["t3_h"] == 0.0 and run["fc_stack_max_kw"] < 0.9 * 130.0:
            why.append(f"its {run['fc_stack_max_kw']:.1f} kW maximum is below 90 % of 130 kW (t3 = 0)")
        elif d["t3_h"] == 0.0:
            why.append("it never runs above 90 % of 130 kW (t3 = 0)")
        if d["t2_h"] == 0.0:
            why.append("the filter keeps its load changes below 10 % of 130 kW per second (t2 = 0)")
        else:
            why.append(f"its {d['t2_h'] * 3600:.0f} s of load changes above 10 % of 130 kW per second add only "
                       f"Kp·k3·t2 = {parts['t2']:.1e} % (k3 = {c['k3']} per h)")
        extra = sum(parts.values())
        reduces = extra < 0.01 * (natural + extra)
        truck = "three-source" if "usoc_range" in run else "two-source"
        lines.append(f"- degradation ({truck}, {run['mode']}, {run['fc_stack_max_kw']:.1f} kW stack): eq. (19) = "
                     f"{run['fc_degradation_pct']:.5f} %, Kp·β·T = {natural:.5f} %; t1, n1, t2, t3 = "
                     f"{d['t1_h']:.4f} h, {d['n1']}, {d['t2_h']:.4f} h, {d['t3_h']:.4f} h"
                     + (f" — it reduces to Kp·β·T: {'; '.join(why)}; the agreement with the paper's 0.0074 % "
                        "checks nothing but the run's duration" if reduces else
                        f" — the other terms add {extra:.5f} %: "
                        + ", ".join(f"{k} {v:.5f} %" for k, v in parts.items() if v > 0.0)))
    return lines


def summary(three: VehicleRun, two: VehicleRun, scaled: tuple[VehicleRun, VehicleRun] | None = None) -> dict:
    """The ``summary.json`` content; ``scaled`` adds the runs with the stack scaled to 130 kW."""
    out = {"three_source": {k: three.metrics.get(k) for k in _KEYS},
           "two_source": {k: two.metrics.get(k) for k in _KEYS},
           "aheff_reduction_pct": aheff_reduction(three.metrics, two.metrics),
           "paper": PAPER,
           "details": {"three_source": three.metrics, "two_source": two.metrics}}
    if scaled is not None:
        s3, s2 = scaled
        out["scaled_stack"] = {"three_source": {k: s3.metrics.get(k) for k in _KEYS},
                               "two_source": {k: s2.metrics.get(k) for k in _KEYS},
                               "aheff_reduction_pct": aheff_reduction(s3.metrics, s2.metrics),
                               "fc_cells": s3.metrics["fc_cells"],
                               "details": {"three_source": s3.metrics, "two_source": s2.metrics}}
    return out


_ROWS = (("hydrogen_g", "hydrogen", "g", ".5g"), ("fc_degradation_pct", "FC degradation, eq. (19)", "%", ".3g"),
         ("battery_aheff_ah", "battery Aheff, eq. (18)", "Ah", ".4g"))


def table(s: dict) -> str:
    """The figures of both stack readings beside the paper's, with the explanation."""
    d3, d2 = s["details"]["three_source"], s["details"]["two_source"]
    cols = [("3-src T1", d3), ("2-src T1", d2)]
    sc = s.get("scaled_stack")
    if sc:
        cols = [("3-src T1", d3), ("3-src 130", sc["details"]["three_source"]),
                ("2-src T1", d2), ("2-src 130", sc["details"]["two_source"])]
    w = 12
    rows = [f"{'quantity':<30}" + "".join(f"{c:>{w}}" for c, _ in cols) + f"{'paper 3/2-src':>18}"]

    def row(label, unit, values, paper="", fmt=".4g"):
        # a rounding of -0.3 m is no distance ahead of the cycle: print 0
        cells = "".join(f"{'–' if v is None else format(v if format(v, fmt).strip('-0.') else 0.0, fmt):>{w}}"
                        for v in values)
        rows.append(f"{label + ' [' + unit + ']':<30}{cells}{paper:>18}")

    rows.append(f"{'mode':<30}" + "".join(f"{d['mode']:>{w}}" for _, d in cols) + f"{'paper':>18}")
    row("stack peak", "kW", [d["fc_stack_max_kw"] for _, d in cols], "130 (Table 5)", ".4g")
    row("distance driven", "km", [d["distance_km"] for _, d in cols], "", ".3f")
    row("distance deficit", "m", [d["distance_deficit_m"] for _, d in cols], "", ".0f")
    for k, label, unit, fmt in _ROWS:
        row(label, unit, [d.get(k) for _, d in cols],
            f"{PAPER['three_source'][k]:g} / {PAPER['two_source'][k]:g}", fmt)
    row("hydrogen per km", "g/km", [d["h2_g_per_km"] for _, d in cols], "", ".4g")
    row("Aheff per km", "Ah/km", [d.get("aheff_ah_per_km") for _, d in cols], "", ".4g")
    row("pack full cycles (Aheff/74 Ah)", "-", [d.get("aheff_pack_cycles") for _, d in cols], "", ".3f")
    row("lowest BSOC", "-", [d["bsoc_range"][0] for _, d in cols], "0.4 (BSOCmin)", ".3f")
    row("USOC lowest", "-", [d["usoc_range"][0] if "usoc_range" in d else None for _, d in cols], "0.25", ".3f")
    row("USOC highest", "-", [d["usoc_range"][1] if "usoc_range" in d else None for _, d in cols], "0.9", ".3f")
    row("time held back", "s", [d["time_limited_s"] for _, d in cols], "", ".0f")
    row("distance behind", "m", [d["distance_behind_m"] for _, d in cols], "", ".0f")
    row("time behind", "s", [d["time_behind_s"] for _, d in cols], "", ".0f")
    row("beyond limits, demand", "kJ", [d["e_short_pos_kj"] for _, d in cols], "", ".0f")
    row("beyond limits, braking", "kJ", [d["e_short_neg_kj"] for _, d in cols], "", ".0f")
    row("friction brakes", "kJ", [d.get("e_friction_kj", 0.0) for _, d in cols], "", ".0f")
    red = [s["aheff_reduction_pct"]] + ([sc["aheff_reduction_pct"]] if sc else [])
    rows.append(f"{'Aheff reduction with the UC [%]':<30}" + "".join(f"{r:>{w}.3g}" for r in red)
                + f"{PAPER['aheff_reduction_pct']:>18.3g}")
    rows.append("why they differ:")
    rows += _explain(d3, d2, (sc["details"]["three_source"], sc["details"]["two_source"]) if sc else None)
    return "\n".join(rows)


def plot(run: VehicleRun, out, stem: str, title: str) -> list:
    """Demand and the power of each source over the cycle (like the paper's Fig. 10–11), as
    ``out/stem.png``; returns the files written."""
    plt = pyplot()
    res = run.result
    fig, ax = plt.subplots(figsize=(10, 4.5))
    ax.plot(res.t, res["ems.p_req"] / 1e3, color="0.4", lw=0.8, label="P_req (bus demand)")
    ax.plot(res.t, res["fc.p_fc"] / 1e3, lw=1.2, label="P_fc (stack)")
    if run.config.battery:
        ax.plot(res.t, res["bat.p_bat"] / 1e3, lw=0.9, label="P_bat")
    if run.config.ultracap:
        ax.plot(res.t, res["uc.p_cap"] / 1e3, lw=0.9, label="P_cap")
    ax.set_xlabel("time [s]")
    ax.set_ylabel("power [kW]")
    ax.set_title(title)
    ax.grid(alpha=0.3)
    ax.legend(loc="upper left", ncol=4, fontsize=8)
    fig.tight_layout()
    return save_figure(fig, out, stem, formats=("png",), dpi=120)


def run_readings(cycle, spec: TruckSpec | None = None, *, t_end: float | None = None,
                 steps: Steps = REPRODUCE_STEPS, workers: int = 2) -> dict[str, tuple[VehicleRun, VehicleRun]]:
    """Both trucks under both stack readings (`reading_specs`), run on a thread pool.

    The compiled loops release the GIL, so the four runs share the machine's cores.
    Returns ``{reading: (three_source, two_source)}``.
    """
    from concurrent.futures import ThreadPoolExecutor

    jobs = [(r, cfg, sp) for r, sp in reading_specs(spec).items()
            for cfg in (Configuration(), Configuration(ultracap=False))]

    def one(job):
        r, cfg, sp = job
        name = ("three_source" if cfg.ultracap else "two_source") + ("" if r == "table1" else f"_{r}")
        return run_vehicle(cycle, cfg, sp, t_end=t_end, steps=steps, name=name)

    with ThreadPoolExecutor(max_workers=max(1, workers)) as pool:
        done = list(pool.map(one, jobs))
    return {r: (done[2 * k], done[2 * k + 1]) for k, r in enumerate(READINGS)}


def run_modes(cycle, modes: dict[str, dict] | None = None, spec: TruckSpec | None = None, *,
              t_end: float | None = None, steps: Steps = REPRODUCE_STEPS,
              workers: int = 2) -> dict[str, tuple[VehicleRun, VehicleRun]]:
    """Both trucks (Table 1's stack) under each mode, run on a thread pool: the like-for-like comparison.

    ``modes`` maps a label to `TruckSpec` fields over ``spec`` (`COMPARE_MODES` by default:
    the paper's rules, the default mode, the default mode without the governor).  Returns
    ``{label: (three_source, two_source)}``.
    """
    from concurrent.futures import ThreadPoolExecutor

    base = (spec or TruckSpec()).model_dump()
    modes = COMPARE_MODES if modes is None else modes
    jobs = [(label, cfg, TruckSpec(**{**base, **upd})) for label, upd in modes.items()
            for cfg in (Configuration(), Configuration(ultracap=False))]

    def one(job):
        label, cfg, sp = job
        return run_vehicle(cycle, cfg, sp, t_end=t_end, steps=steps,
                           name=("three_source" if cfg.ultracap else "two_source") + f" [{label}]")

    with ThreadPoolExecutor(max_workers=max(1, workers)) as pool:
        done = list(pool.map(one, jobs))
    return {label: (done[2 * k], done[2 * k + 1]) for k, label in enumerate(modes)}


def compare_table(runs: dict[str, tuple[VehicleRun, VehicleRun]]) -> str:
    """Per-km figures of both trucks under each mode, with each run's distance deficit, beside the paper's.

    The paper's per-km figures divide its totals by the cycle's distance (both of its trucks
    follow the whole cycle).
    """
    head = (f"{'mode':<18}{'truck':<7}{'cycle km':>9}{'driven km':>10}{'deficit m':>10}{'H2 g':>8}{'g/km':>8}"
            f"{'Aheff Ah':>9}{'Ah/km':>8}{'deg. %':>9}{'BSOC min':>9}{'beyond kJ':>10}")
    lines = [head]
    km = None
    for label, pair in runs.items():
        for run in pair:
            m = run.metrics
            km = m["cycle_distance_km"]
            lines.append(f"{label:<18}{'3-src' if run.config.ultracap else '2-src':<7}{km:>9.3f}"
                         f"{m['distance_km']:>10.3f}{int(round(m['distance_deficit_m'])):>10d}{m['hydrogen_g']:>8.1f}"
                         f"{m['h2_g_per_km']:>8.2f}{m['battery_aheff_ah']:>9.2f}{m['aheff_ah_per_km']:>8.3f}"
                         f"{m['fc_degradation_pct']:>9.5f}{m['bsoc_range'][0]:>9.3f}"
                         f"{m['e_short_pos_kj'] + m['e_short_neg_kj']:>10.0f}")
        three, two = (r.metrics for r in pair)
        lines.append(f"{'':<18}{'':<7}Aheff per km lower with the ultracapacitor by "
                     f"{(1 - three['aheff_ah_per_km'] / two['aheff_ah_per_km']) * 100:.1f} %, H2 per km "
                     f"{(three['h2_g_per_km'] / two['h2_g_per_km'] - 1) * 100:+.1f} % (3-src against 2-src)")
    if km:
        for key, tag in (("three_source", "3-src"), ("two_source", "2-src")):
            p = PAPER[key]
            lines.append(f"{'paper':<18}{tag:<7}{km:>9.3f}{km:>10.3f}{0:>10.0f}{p['hydrogen_g']:>8.1f}"
                         f"{p['hydrogen_g'] / km:>8.2f}{p['battery_aheff_ah']:>9.4f}"
                         f"{p['battery_aheff_ah'] / km:>8.4f}{p['fc_degradation_pct']:>9.4f}")
        lines.append(f"{'':<25}paper: Aheff {PAPER['aheff_reduction_pct']:.0f} % lower with the ultracapacitor "
                     "(its Aheff values are not reproduced here)")
    lines += degradation_lines(*(r.metrics for pair in runs.values() for r in pair))
    return "\n".join(lines)


def reproduce(cycle, out_dir, *, t_end: float | None = None, steps: Steps = REPRODUCE_STEPS,
              spec: TruckSpec | None = None, workers: int = 2) -> dict:
    """Run both trucks under both stack readings, write the plots and ``summary.json``; returns the summary."""
    runs = run_readings(cycle, spec, t_end=t_end, steps=steps, workers=workers)
    three, two = runs["table1"]
    return write_outputs(three, two, out_dir, scaled=runs["scaled"])


def write_outputs(three: VehicleRun, two: VehicleRun, out_dir,
                  scaled: tuple[VehicleRun, VehicleRun] | None = None) -> dict:
    """Write the plots, the time series of both runs (``timeseries_<name>.nc``), their views
    (``view_<name>.html``: `diagrams.view`) and ``summary.json``
    (with the versions and the command line) of a pair of runs, and the scaled stack's plots; returns
    the summary."""
    out = output_dir(out_dir)
    s = summary(three, two, scaled)
    plot(three, out, "fig10_three_sources", "Fuel cell + ultracapacitor + battery (cf. Fig. 10)")
    plot(two, out, "fig11_two_sources", "Fuel cell + battery (cf. Fig. 11)")
    for run in (three, two):
        run.result.save(out / f"timeseries_{run.name}.nc", compress=True)
        write_view(run.result, out / f"view_{run.name}.html", title=f"{run.name} truck")  # diagrams.view
    s["provenance"] = provenance()
    if scaled is not None:
        plot(scaled[0], out, "fig10_three_sources_130kW", "Three sources, stack scaled to 130 kW")
        plot(scaled[1], out, "fig11_two_sources_130kW", "Two sources, stack scaled to 130 kW")
    write_json(out / "summary.json", s)
    return s


__all__ = ["STEPS", "REPRODUCE_STEPS", "PAPER", "READINGS", "COMPARE_MODES", "VehicleRun",
           "run_vehicle", "run_readings", "run_modes", "compare_table", "aheff_reduction", "degradation_lines",
           "split_estimate_ah", "reading_specs", "summary", "table",
           "plot", "reproduce", "write_outputs"]
