"""``emr reproduce fchev``: the FCHEV study of section 4 on the command line.

``emr reproduce fchev [--out DIR] [--cycle NAME|FILE] [--t-end S] [--dt S] [--method M]
[--set KEY=VALUE ...]`` runs both speed controllers (`models.fchev.study.run_study`),
prints the table of the paper's claims, and writes the figures and ``summary.json``
into ``--out`` (``results/fchev`` by default).  ``--set`` changes a plant parameter
(``sc.C_0=100``, ``vehicle.mass=1400``) or a strategy setting (``ems.k_v_sc=0``),
``--params FILE`` the same from a TOML or JSON file; the settings are checked before
anything runs.  Errors and warnings go to stderr; a run that stops early (tracking lost
to a non-finite state) makes the command exit with status 1, after its outputs are written.
"""
from __future__ import annotations

import sys
import time
import warnings

from ..cycles import wltc_class3b
from ..study_io import load_cycle_option, steps_from_args
from .study import STEPS, claims_table, run_study, split_settings, write_outputs


def reproduce(args) -> int:
    """Run the study, print the claims table, write figures and summary; returns the exit code.

    Parameters
    ----------
    args : argparse.Namespace
        ``out``, ``cycle``, ``t_end``, ``dt``, ``method``, ``settings`` (each may be absent).

    Returns
    -------
    int
        0; 1 when a run stopped before the end of the cycle.

    Raises
    ------
    EMRError
        A bad cycle file or a bad setting (reported by ``emr`` on stderr, exit status 1).
    """
    from ..reproduce import settings

    cycle = load_cycle_option(getattr(args, "cycle", None), default=wltc_class3b)
    given = settings(args)
    overrides, ems = split_settings(given)
    steps = steps_from_args(args, STEPS)
    t0 = time.perf_counter()
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        results, summary, refs = run_study(cycle, t_end=getattr(args, "t_end", None), steps=steps,
                                           overrides=overrides, ems=ems)
    for w in caught:
        print(f"warning: {w.message}", file=sys.stderr)
    cycle = cycle.truncated(summary["t_end_s"]) if summary["t_end_s"] < cycle.time_s[-1] else cycle
    print(claims_table(summary))
    print("\nwall time per run: " + ", ".join(f"{k} {v['wall_s']:.2f} s ({v['steps']} steps, compile "
                                                f"{v['compile_s']:.1f} s)" for k, v in summary["controllers"].items()))
    out = getattr(args, "out", None) or "results/fchev"
    files = write_outputs(results, summary, refs, cycle, out)
    print(f"wrote {len(files)} files to {out} in {time.perf_counter() - t0:.1f} s")
    stopped = [k for k, v in summary["controllers"].items() if v.get("run_stopped")]
    if stopped:
        print(f"error: the {', '.join(stopped)} run(s) stopped before the end of the cycle (see summary.json)",
              file=sys.stderr)
        return 1
    return 0


__all__ = ["reproduce"]
