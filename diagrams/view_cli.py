"""The ``emr view`` command: saved runs drawn on their EMR, as one self-contained HTML page.

``emr view RESULT [RESULT ...] -o FILE.html``.

RESULT is a result saved by `emr.Result.save` (``.nc``, ``.parquet``, ``.csv`` with its
``.json``), which carries the model file of the graph that ran, or an output folder of
``emr reproduce`` (every ``timeseries_*.nc`` in it, switchable).  Several results are
switchable on the page; ``--timeline`` puts them one after the other on a time line.
"""
from __future__ import annotations

import argparse
from pathlib import Path

from emr.errors import EMRError

HELP = "draw saved results on their EMR diagram: one self-contained HTML page (slider, audit, plots, Sankey)"


def configure(parser: argparse.ArgumentParser) -> None:
    """Declare the arguments of ``emr view``."""
    parser.description = ("Draw saved results on their EMR: power links set by a time slider, the energy audit "
                          "up to that time, time series on click, the energy flows of each run. The page needs no "
                          "network and no server.")
    parser.add_argument("results", nargs="+", metavar="RESULT",
                        help="a saved result (.nc, .parquet, .csv) or an output folder of emr reproduce")
    parser.add_argument("-o", "--output", required=True, metavar="FILE.html", help="HTML file to write")
    parser.add_argument("--title", default=None, help="heading of the page (the graph's name by default)")
    parser.add_argument("--timeline", action="store_true",
                        help="show the results as consecutive legs on a time line")


def result_files(ref: str) -> list[Path]:
    """The result files ``ref`` names: itself, or the ``timeseries_*`` files of a folder.

    Raises
    ------
    EMRError
        ``ref`` does not exist, or is a folder without saved results.
    """
    path = Path(ref)
    if path.is_dir():
        found = sorted(p for p in path.glob("**/timeseries*") if p.suffix in (".nc", ".parquet", ".csv"))
        if not found:
            raise EMRError(f"emr view: folder '{ref}' holds no saved result (timeseries_*.nc, .parquet or .csv, "
                           "as emr reproduce writes)")
        return found
    if not path.is_file():
        raise EMRError(f"emr view: no such result file or folder '{ref}'")
    return [path]


def _label(path: Path, base: Path) -> str:
    stem = path.stem
    label = stem[len("timeseries_"):] if stem.startswith("timeseries_") else stem
    rel = path.parent.relative_to(base) if path.parent != base and base in path.parents else None
    return f"{rel}/{label}" if rel else label


def run(args: argparse.Namespace) -> int:
    """Load the results, rebuild their graphs from the model files they carry, write the page."""
    from emr import Result

    from .view import Run, graph_of, write_view

    runs = []
    start = 0.0
    for ref in args.results:
        base = Path(ref) if Path(ref).is_dir() else Path(ref).parent
        for path in result_files(ref):
            res = Result.load(path)
            try:
                graph = graph_of(res)
            except EMRError as exc:
                raise EMRError(f"emr view: '{path}': {exc}") from None
            runs.append(Run(res, _label(path, base), graph=graph, start=start))
            start += float(res.t[-1] - res.t[0])
    out = write_view(runs, args.output, title=args.title, timeline=args.timeline)
    size = out.stat().st_size / 1e6
    print(f"wrote {out} ({len(runs)} run(s): {', '.join(r.label for r in runs)}; {size:.1f} MB)")
    return 0
