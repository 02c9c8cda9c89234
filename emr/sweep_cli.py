"""``emr sweep``: a parameter study of a model from the command line.

::

    emr sweep MODEL --param KEY=V1,V2,... [--param ...] [--control] [--cycle FILE|NAME] [--metric NAME ...]
              [--limit METRIC=MAX ...] [--t-end T] [--workers N] [--scheduler ADDRESS] --out DIR

Every ``--param`` is an axis of a grid (`emr.study.grid`: the cartesian product, the first
axis slowest); a key is ``element.parameter``, ``initial:element.state`` or
``input:element.input``.  ``--control`` derives the model's control from its meta
(`inversion.derive_control`) and sweeps the closed loop: the strategy's and the derived
blocks' parameters are then keys like any other (``ems.k_1`` a fixed ratio, ``ems.tau``
a rule-based strategy's time constant, ``ems.dt`` its sample time, ``ctl_chassis.kp`` a
controller's gain; ``emr params MODEL`` of the closed loop, or ``emr control MODEL``,
lists them).  ``--metric`` takes the names of `emr.metrics` (``final:VAR``,
``swing:VAR``, ``rmse:A,B``, ``lost:ELEMENT``, ...) and those the model provides
(``graph.meta["metrics"]``, every one of them when no ``--metric`` is given).
``--cycle FILE`` replaces the inputs: through the model's own reader
(``graph.meta["load_cycle"]``, e.g. a ``time_s,speed_kmh`` driving cycle, which may also
take a name that is not a file: the FCHEV's reads ``--cycle us06``) or, without one, a CSV whose first column is the time [s] and whose other columns are named after
inputs.  ``--scheduler`` is ``threads`` (the default), ``serial``, ``dask`` (a local
cluster of ``--workers`` processes) or the address of a Dask scheduler.

DIR receives ``metrics.csv`` (one row per case), ``study.nc`` (the dataset over ``case``)
and ``sweep.png``: each metric against the first swept parameter (a line per value of the
others), and, with two metrics or more, the trade-off between the first two with its
Pareto front (both minimised) marked; ``--limit METRIC=MAX`` marks the cases beyond
it infeasible, off the front.  A bad key or metric, an empty grid or an
unreachable scheduler is an error (on stderr, exit status 1) before anything runs.
"""
from __future__ import annotations

import argparse
import math
from pathlib import Path

import numpy as np

from .errors import EMRError
from .study import StudyError

HELP = "run a parameter study (a grid of cases) and write its metrics, dataset and figure"


def configure(parser: argparse.ArgumentParser) -> None:
    """Arguments of ``emr sweep``."""
    parser.description = HELP
    parser.add_argument("model", help="file.py:function, package.module:function or a registered name")
    parser.add_argument("--param", action="append", default=[], metavar="KEY=V1,V2,...",
                        help="an axis of the grid (element.parameter, initial:element.state, input:element.input); "
                             "repeatable")
    parser.add_argument("--control", action="store_true",
                        help="derive the control from the model's meta and sweep the closed loop (its strategy's "
                             "and control blocks' parameters are keys: ems.tau, ctl_chassis.kp, ...)")
    parser.add_argument("--cycle", default=None, help="inputs from a file (the model's cycle, or a CSV t,input,...), or a name the "
                             "model's reader knows (a standard driving cycle: emr cycles)")
    parser.add_argument("--metric", action="append", default=[], metavar="NAME",
                        help="a metric of each case (repeatable; default: the model's own)")
    parser.add_argument("--limit", action="append", default=[], metavar="METRIC=MAX",
                        help="a case whose metric exceeds MAX is infeasible: shown apart, never on the Pareto "
                             "front (repeatable)")
    parser.add_argument("--t-end", type=float, default=None, help="end time of each case [s]")
    parser.add_argument("--workers", type=int, default=None, help="threads or Dask workers (one per core)")
    parser.add_argument("--scheduler", default="threads",
                        help="threads (default), serial, dask (a local cluster) or a Dask scheduler address")
    parser.add_argument("--out", required=True, help="directory for metrics.csv, study.nc and sweep.png")
    parser.add_argument("--quiet", action="store_true", help="no progress bar")


def parse_axes(items) -> dict[str, list]:
    """``["sc.C_0=40,60", "ems.k_v_sc=0"]`` → ``{"sc.C_0": [40.0, 60.0], "ems.k_v_sc": [0.0]}``.

    Raises
    ------
    StudyError
        No item, a malformed one, a value that is not a number, a key given twice.

    Examples
    --------
    >>> parse_axes(["sc.C_0=40,60", "ems.k_v_sc=0"])
    {'sc.C_0': [40.0, 60.0], 'ems.k_v_sc': [0.0]}
    """
    axes: dict[str, list] = {}
    for item in items or ():
        key, sep, text = str(item).partition("=")
        key = key.strip()
        if not sep or not key:
            raise StudyError(f"--param {item!r}: give KEY=V1,V2,... (KEY 'element.parameter')")
        vals = []
        for part in text.split(","):
            part = part.strip()
            if not part:
                raise StudyError(f"--param {item!r}: an empty value (the grid would have no case)")
            low = part.lower()
            if low in ("true", "false"):
                vals.append(low == "true")
                continue
            try:
                vals.append(float(part))
            except ValueError:
                raise StudyError(f"--param {item!r}: value {part!r} is not a number") from None
        if key in axes:
            raise StudyError(f"--param: key '{key}' given twice (give its values once, comma-separated)")
        axes[key] = vals
    if not axes:
        raise StudyError("empty grid: give at least one --param KEY=V1,V2,...")
    return axes


def parse_limits(items, metrics: list[str]) -> dict[str, float]:
    """``["speed_rmse_kmh=1"]`` → ``{"speed_rmse_kmh": 1.0}``; the metric must be one of the study's."""
    out = {}
    for item in items or ():
        name, sep, text = str(item).partition("=")
        if not sep or name not in metrics:
            raise StudyError(f"--limit {item!r}: give METRIC=MAX with METRIC one of {', '.join(metrics)}")
        try:
            out[name] = float(text)
        except ValueError:
            raise StudyError(f"--limit {item!r}: {text!r} is not a number") from None
    return out


def read_inputs(graph, path: str) -> dict:
    """Inputs (and end time) from ``path``: the model's reader, or a CSV of input tables."""
    p = Path(path)
    reader = graph.meta.get("load_cycle")
    if not p.is_file() and reader is None:
        raise EMRError(f"--cycle '{path}': no such file")
    if reader is not None:
        try:
            # a name that is not a file goes to the model's reader as given (a standard cycle's name)
            return dict(reader(p if p.is_file() else str(path)))
        except EMRError:
            raise
        except Exception as exc:  # noqa: BLE001 - the model's code: any failure is named
            raise EMRError(f"--cycle '{path}': the model's reader failed: {type(exc).__name__}: {exc}") from None
    import pandas as pd

    try:
        df = pd.read_csv(p)
    except (OSError, ValueError) as exc:
        raise EMRError(f"--cycle '{path}': not a CSV table: {exc}") from None
    if df.shape[1] < 2:
        raise EMRError(f"--cycle '{path}': give a time column then one column per input")
    t = df.iloc[:, 0].to_numpy(float)
    return {"inputs": {str(c): (t, df[c].to_numpy(float)) for c in df.columns[1:]}, "t_end": float(t[-1])}


def run(args: argparse.Namespace) -> int:
    """Load the model, check everything, run the grid, write the outputs."""
    from .cli import load_model
    from .study import Study, check_scheduler, grid

    axes = parse_axes(args.param)
    if args.workers is not None and args.workers < 1:
        raise StudyError(f"--workers must be >= 1 (got {args.workers})")
    if args.scheduler not in ("threads", "serial", "dask"):
        check_scheduler(args.scheduler)
    graph = load_model(args.model)
    inputs, t_end = None, args.t_end
    if getattr(args, "control", False):
        graph, inputs = closed_loop(graph)
    else:
        _no_control_keys(graph, axes)
    if args.cycle:
        got = read_inputs(graph, args.cycle)
        inputs = {**(inputs or {}), **got["inputs"]}
        t_end = t_end if t_end is not None else got.get("t_end")
    metrics = list(args.metric) or list(graph.meta.get("metrics") or {})
    if not metrics:
        raise StudyError(f"model '{args.model}' provides no metric: give --metric NAME (e.g. final:VAR)")
    study = Study(graph, grid(axes), inputs=inputs, t_end=t_end, metrics=metrics)
    limits = parse_limits(args.limit, [m.name for m in study.metrics])
    out = study.run(args.scheduler, workers=args.workers, progress=not args.quiet)
    folder = Path(args.out)
    files = out.save(folder)
    files.append(plot(out, list(axes), folder / "sweep.png", limits))
    table = out.metrics
    with_errors = table[table["error"] != ""]
    print(table.drop(columns=["wall_s"]).to_string(max_colwidth=40))
    if len(with_errors):
        print(f"{len(with_errors)} of {len(table)} cases failed (their error is in metrics.csv)")
    print(f"{len(table)} cases in {out.wall_s:.1f} s; wrote {', '.join(str(f) for f in files)}")
    return 0


def closed_loop(graph):
    """``(closed graph, its inputs)``: the model's control derived from its meta, as ``emr simulate --control``.

    The tuning inputs are then computed by the control's blocks; the inputs of the
    closed loop are the model's others and the control's own (its references).
    """
    try:
        from inversion import derive_control  # the CLI may use the upper layers, inside its commands
    except ImportError:
        raise EMRError("--control needs the 'inversion' package (install emr with its inversion layer)") from None
    control = derive_control(graph)
    closed = control.graph
    return closed, {**closed.meta.get("inputs", {}), **control.inputs}


def _no_control_keys(graph, axes) -> None:
    # a strategy or a controller exists only in the closed loop: say where the key is found
    if not graph.meta.get("objectives"):
        return
    for key in axes:
        el = key.partition(".")[0]
        if ":" not in key and el not in graph.elements:
            raise StudyError(f"--param '{key}': model '{graph.name}' has no element '{el}'; the strategy and the "
                             "control blocks derived from the model's meta are in the closed loop: add --control")


def plot(out, keys: list[str], path: Path, limits: dict[str, float] | None = None) -> Path:
    """The figure of a study: each metric against ``keys[0]``, and the trade-off of two metrics.

    A case over one of ``limits`` (metric → largest value) is drawn as a cross in the
    trade-off and kept off its Pareto front.
    """
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from .study import pareto_front

    table = out.metrics
    metrics = [m.name for m in out.study.metrics]
    units = table.attrs.get("units", {})
    x, rest = keys[0], keys[1:]
    n = len(metrics) + (1 if len(metrics) >= 2 else 0)
    cols = n if n <= 3 else math.ceil(n / 2)
    rows = math.ceil(n / cols)
    fig, grid_axes = plt.subplots(rows, cols, figsize=(4.6 * cols, 3.6 * rows), squeeze=False)
    flat = list(grid_axes.ravel())
    for ax in flat[n:]:
        ax.set_visible(False)
    axes = [flat[:n]]
    groups = table.groupby(rest, sort=False) if rest else [((), table)]
    for ax, name in zip(axes[0], metrics):
        for label, sub in groups:
            label = label if isinstance(label, tuple) else (label,)
            text = ", ".join(f"{k} = {v:g}" for k, v in zip(rest, label)) or None
            ax.plot(sub[x], sub[name], "o-", ms=4, lw=1.2, label=text)
        ax.set_xlabel(x)
        ax.set_ylabel(f"{name} [{units.get(name) or '-'}]")
        ax.grid(alpha=0.3)
    if rest:
        axes[0][0].legend(fontsize=7)
    if len(metrics) >= 2:
        ax = axes[0][-1]
        a, b = metrics[0], metrics[1]
        ok = np.ones(len(table), dtype=bool)
        for name, top in (limits or {}).items():
            ok &= table[name].to_numpy() <= top
        ax.scatter(table[a][ok], table[b][ok], s=18, c="0.6", label="cases")
        if not ok.all():
            text = ", ".join(f"{k} > {v:g}" for k, v in limits.items())
            ax.scatter(table[a][~ok], table[b][~ok], s=30, c="k", marker="x",
                       label=f"infeasible ({text}): {int((~ok).sum())}")
            if ok.sum() >= 2:
                # the axes frame the feasible cases: an infeasible one far away would squash them
                for lim, col in ((ax.set_xlim, a), (ax.set_ylim, b)):
                    lo, hi = float(table[col][ok].min()), float(table[col][ok].max())
                    pad = 0.08 * (hi - lo) or 0.05 * abs(hi) or 1.0
                    lim(lo - pad, hi + pad)
        front = pareto_front(table[a].where(ok), table[b].where(ok))
        if front.size:
            order = front[np.argsort(table[a].to_numpy()[front])]
            ax.plot(table[a].to_numpy()[order], table[b].to_numpy()[order], "o-", color="tab:red", ms=6,
                    lw=1.5, label="Pareto front")
            for i in order:
                ax.annotate(", ".join(_short(table.iloc[i][k]) for k in keys), (table[a].iloc[i], table[b].iloc[i]),
                            fontsize=6, xytext=(3, 3), textcoords="offset points")
        ax.set_xlabel(f"{a} [{units.get(a) or '-'}]")
        ax.set_ylabel(f"{b} [{units.get(b) or '-'}]")
        ax.set_title(f"trade-off ({', '.join(keys)})", fontsize=8)
        ax.grid(alpha=0.3)
        ax.legend(fontsize=7)
    fig.suptitle(f"study of '{out.study.graph.name}': {len(table)} cases", fontsize=9)
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def _short(v) -> str:
    try:
        v = float(v)
    except (TypeError, ValueError):
        return str(v)
    return f"{v:g}" if math.isfinite(v) else "nan"


__all__ = ["HELP", "closed_loop", "configure", "parse_axes", "parse_limits", "plot", "read_inputs", "run"]
