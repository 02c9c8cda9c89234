"""What the studies of the reference models share: run settings, output folder, files, tables.

Each study (`models.fchev.study`, `models.truck.study`) runs its closed loops at a fixed
step, writes figures and a ``summary.json`` into one output folder, and prints its figures
beside the paper's as a table.  The pieces they have in common live here, once:

* `Steps` — the fixed-step method, the step and the logging period of a study;
* `output_dir`, `write_json`, `save_figure` — the output folder and the files in it, each
  failure an `emr.EMRError` naming the path (a study's results are computed by then, and
  the message says where they could not go);
* `pyplot` — matplotlib on its file-only backend (a study never opens a window);
* `format_table` — rows of cells as aligned columns (the claims / comparison tables);
* `load_cycle_option`, `steps_from_args` — the ``--cycle``, ``--dt`` and ``--method`` options
  of ``emr reproduce``.

Examples
--------
>>> print(format_table([("quantity", "model", "paper"), ("hydrogen", "110 g", "4443.6 g")], align="lrr"))
quantity | model |    paper
---------+-------+---------
hydrogen | 110 g | 4443.6 g
"""
from __future__ import annotations

import json
import os
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from emr.errors import EMRError

from .cycles import STANDARD_CYCLES, CycleError, DrivingCycle, cycle_from


@dataclass(frozen=True)
class Steps:
    """Fixed-step settings of a study run.

    Parameters
    ----------
    dt : float
        Integration step [s].
    method : str
        Fixed-step method of `emr.Graph.compile` (``"euler"``, ``"rk4"`` or ``"linear-implicit-euler"``).
    log_dt : float
        Logging period of the results [s].
    """

    dt: float
    method: str
    log_dt: float

    def __post_init__(self):
        if not (self.dt > 0 and self.log_dt >= self.dt):
            raise EMRError(f"study steps: need 0 < dt <= log_dt, got dt = {self.dt}, log_dt = {self.log_dt}")

    def steps_to(self, t_end: float) -> tuple[int, float]:
        """Whole number of steps to ``t_end`` [s] and the time they reach.

        >>> Steps(1e-4, "euler", 0.01).steps_to(30.00004)
        (300000, 30.0)
        """
        n = round(t_end / self.dt)
        return n, n * self.dt


def output_dir(path: str | os.PathLike[str]) -> Path:
    """``path`` as a folder, created with its parents.

    Raises
    ------
    EMRError
        The folder cannot be made (the message names it and why).
    """
    out = Path(path)
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise EMRError(f"cannot write the results to '{out}': {exc.strerror or exc}") from None
    return out


def json_default(x: Any):
    """JSON form of the numpy values a summary holds (scalars and arrays).

    >>> json.dumps({"n": np.int64(3), "v": np.array([0.5, 1.0])}, default=json_default)
    '{"n": 3, "v": [0.5, 1.0]}'
    """
    if isinstance(x, np.generic):
        return x.item()
    if isinstance(x, np.ndarray):
        return x.tolist()
    raise TypeError(f"{type(x).__name__} is not JSON serialisable")


def write_json(path: str | os.PathLike[str], data: Any) -> Path:
    """Write ``data`` as indented JSON (numpy values converted, `json_default`) to ``path``.

    Raises
    ------
    EMRError
        The file cannot be written.
    """
    path = Path(path)
    text = json.dumps(data, indent=2, default=json_default) + "\n"
    try:
        path.write_text(text, encoding="utf-8")
    except OSError as exc:
        raise EMRError(f"cannot write '{path}': {exc.strerror or exc}") from None
    return path


def pyplot():
    """``matplotlib.pyplot`` on the non-interactive ``Agg`` backend (files only)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def save_figure(fig, out: str | os.PathLike[str], stem: str, formats: Sequence[str] = ("png",),
                dpi: float = 130) -> list[Path]:
    """Save ``fig`` as ``out/stem.<format>`` for each format, close it, return the files.

    PNG is written at ``dpi``; vector formats (SVG) keep their own resolution.

    Raises
    ------
    EMRError
        A file cannot be written.
    """
    plt = pyplot()
    out = output_dir(out)
    written = []
    try:
        for ext in formats:
            path = out / f"{stem}.{ext}"
            try:
                fig.savefig(path, dpi=dpi if ext == "png" else None, bbox_inches="tight")
            except OSError as exc:
                raise EMRError(f"cannot write '{path}': {exc.strerror or exc}") from None
            written.append(path)
    finally:
        plt.close(fig)
    return written


def format_table(rows: Sequence[Sequence[str]], align: str | None = None) -> str:
    """Rows of cells as columns separated by ``" | "``, the first row a header underlined.

    Parameters
    ----------
    rows : sequence of sequences of str
        The header row, then the data rows; every row has as many cells.
    align : str, optional
        One letter a column, ``"l"`` (left, the default) or ``"r"`` (right, for numbers).

    Raises
    ------
    ValueError
        Rows of different lengths, or ``align`` not one ``l``/``r`` per column.
    """
    if not rows:
        return ""
    n = len(rows[0])
    bad = [k for k, r in enumerate(rows) if len(r) != n]
    if bad:
        raise ValueError(f"table rows {bad} do not have the header's {n} cells")
    align = align or "l" * n
    if len(align) != n or set(align) - {"l", "r"}:
        raise ValueError(f"align {align!r}: give one 'l' or 'r' for each of the {n} columns")
    width = [max(len(str(r[k])) for r in rows) for k in range(n)]

    def line(r):
        cells = [str(c).rjust(w) if a == "r" else str(c).ljust(w) for c, w, a in zip(r, width, align)]
        return " | ".join(cells).rstrip()

    return "\n".join([line(rows[0]), "-+-".join("-" * w for w in width)] + [line(r) for r in rows[1:]])


def steps_from_args(args, default: Steps) -> Steps:
    """``default`` with the ``dt`` and ``method`` of the parsed command line where given.

    The logging period is kept, and never below the step.

    >>> class Args:
    ...     dt, method = 1e-3, None
    >>> steps_from_args(Args(), Steps(1e-4, "euler", 0.01))
    Steps(dt=0.001, method='euler', log_dt=0.01)
    """
    dt = getattr(args, "dt", None) or default.dt
    method = getattr(args, "method", None) or default.method
    return Steps(dt=dt, method=method, log_dt=max(default.log_dt, dt))


def load_cycle_option(path, default: Callable[[], DrivingCycle] | None = None,
                      option: str = "--cycle") -> DrivingCycle:
    """The driving cycle named on the command line, else ``default()``.

    ``path`` is a CSV file or the name of a standard cycle (``udds``, ``wltc3b``, ...:
    `models.cycles.standard`); an existing file wins over a name.

    Raises
    ------
    EMRError
        No cycle given and no default, or neither a file nor a standard cycle, or the file
        cannot be read (the message names the option and the file).
    """
    if not path:
        if default is not None:
            return default()
        raise EMRError(f"no driving cycle given: pass {option} FILE, a 'time_s,speed_kmh' CSV (the C-WTVC table "
                       f"is not distributed with the project), or {option} NAME, one of "
                       f"{', '.join(STANDARD_CYCLES)}")
    try:
        return cycle_from(path)
    except CycleError as exc:
        raise EMRError(f"{option} {path}: {exc}") from None


__all__ = ["Steps", "format_table", "json_default", "load_cycle_option", "output_dir", "pyplot",
           "save_figure", "steps_from_args", "write_json"]
