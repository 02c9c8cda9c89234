"""Outputs held at their limits: the run says which, when, and for how long.

A control that cannot follow must say so.  A derived block declares the outputs it
limits (`emr.ControlBlock.limited`: the output, the same value before its limits, and
the settling time of the loop it lies inside).  After a run, every stretch of time
where an output differs from its unlimited value is a saturation; one longer than the
loop's settling time means the loop did not follow its reference during it, and a
`SaturationWarning` names the block, the output, the limit and the times (once per
block and run).  `Result.saturations` lists every such stretch.

The check reads the logged rows, so its resolution is the log's (about
`emr.simulation.DEFAULT_ROWS` rows a run).
"""
from __future__ import annotations

import warnings

import numpy as np

from .elements import ControlBlock


class SaturationWarning(UserWarning):
    """A control block's output stayed at its limit longer than its loop's settling time."""


#: Relative difference between an output and its unlimited value counted as a saturation.
TOLERANCE = 1e-9


def saturations(graph, result) -> list[dict]:
    """Every stretch where a declared limited output sat at its limit longer than its loop's settling time.

    Returns
    -------
    list of dict
        ``{"block", "output", "loop", "settling_s", "start_s", "end_s", "limit", "wanted"}``
        (the value held and the one the block computed before its limits, at the start).
    """
    out = []
    t = result.t
    for el in graph.elements.values():
        if not isinstance(el, ControlBlock) or not el.limited:
            continue
        for local, (raw_local, settling, loop) in el.limited.items():
            name, raw_name = f"{el.name}.{local}", f"{el.name}.{raw_local}"
            if name not in result or raw_name not in result:
                continue
            y, r = np.asarray(result[name]), np.asarray(result[raw_name])
            with np.errstate(invalid="ignore"):
                sat = np.abs(y - r) > TOLERANCE * (1.0 + np.abs(r))
            for i0, i1 in _stretches(sat):
                start, end = float(t[i0]), float(t[min(i1, len(t) - 1)])
                if end - start > settling:
                    out.append({"block": el.name, "output": local, "loop": loop, "settling_s": settling,
                                "start_s": start, "end_s": end, "limit": float(y[i0]), "wanted": float(r[i0])})
    return out


def warn_saturations(graph, result) -> list[dict]:
    """`saturations`, with one `SaturationWarning` per block naming its longest stretch."""
    found = saturations(graph, result)
    longest: dict[str, dict] = {}
    for s in found:
        b = longest.get(s["block"])
        if b is None or s["end_s"] - s["start_s"] > b["end_s"] - b["start_s"]:
            longest[s["block"]] = s
    for s in longest.values():
        n = sum(1 for f in found if f["block"] == s["block"])
        more = f" ({n} such stretches)" if n > 1 else ""
        ends = "the end of the run" if s["end_s"] >= float(result.t[-1]) else f"{s['end_s']:.4g} s"
        warnings.warn(f"block '{s['block']}': output '{s['output']}' held at its limit {s['limit']:.4g} (wanted "
                      f"{s['wanted']:.4g}) from {s['start_s']:.4g} s to {ends}, longer than the settling time "
                      f"{s['settling_s']:.3g} s of its loop ('{s['loop']}'){more}: the control did not follow its "
                      "reference meanwhile (a reference beyond what the chain can give, or limits too narrow)",
                      SaturationWarning, stacklevel=4)
    return found


def _stretches(mask):
    """(first, last + 1) index pairs of the runs of True in ``mask``."""
    if not mask.any():
        return []
    d = np.diff(np.concatenate(([0], mask.astype(np.int8), [0])))
    return list(zip(np.flatnonzero(d == 1), np.flatnonzero(d == -1), strict=True))


__all__ = ["SaturationWarning", "TOLERANCE", "saturations", "warn_saturations"]
