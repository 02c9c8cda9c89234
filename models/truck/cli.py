"""``emr reproduce truck``: the energy-management study of the truck on the command line.

``emr reproduce truck --cycle FILE [--out DIR] [--t-end S] [--dt S] [--method M]
[--set FIELD=VALUE ...] [--params FILE]`` runs the
three-source truck and its two-source counterpart, each with Table 1's stack and with the
stack scaled to Table 5's 130 kW, over the cycle (Euler at 0.5 ms by default)
(`models.truck.study.reproduce`), writes ``fig10_three_sources.png``,
``fig11_two_sources.png`` and ``summary.json`` into ``--out`` (``results/truck`` by
default) and prints the figures beside the paper's.  The C-WTVC table is not distributed
with the project: ``--cycle`` is required.  ``--set``/``--params`` change fields of the
truck's `TruckSpec` (`models.truck.plant.design`), checked before anything runs:
``--set strategy=paper`` runs section 4.1's rules alone, ``--set governor=false`` turns one
addition of the default mode off (`models.truck.plant.ADDITIONS`); the table and
``summary.json`` give each run's mode.
"""
from __future__ import annotations

from ..study_io import load_cycle_option, steps_from_args
from . import study
from .plant import design


def reproduce(args) -> int:
    """Run the study and print its comparison table; returns the exit code.

    Parameters
    ----------
    args : argparse.Namespace
        ``cycle``, ``out``, and optionally ``t_end``, ``dt``, ``method``, ``settings``, ``params``.

    Returns
    -------
    int
        0.

    Raises
    ------
    EMRError
        No cycle given, its file cannot be read, or a setting names no field of `TruckSpec`
        or a value it refuses.
    """
    from ..reproduce import settings

    spec = design(settings(args))
    cycle = load_cycle_option(getattr(args, "cycle", None))
    out = getattr(args, "out", None) or "results/truck"
    s = study.reproduce(cycle, out, t_end=getattr(args, "t_end", None), spec=spec,
                        steps=steps_from_args(args, study.REPRODUCE_STEPS))
    print(study.table(s))
    print(f"wrote {out}/summary.json, {out}/fig10_three_sources.png, {out}/fig11_two_sources.png (and the "
          "130 kW stack's)")
    return 0


__all__ = ["reproduce"]
