"""How results, energy audits and derived controls show in a notebook, and the result plot.

`html_table` writes a small self-contained HTML table (escaped, numbers formatted),
which `Result._repr_html_`, `EnergyAudit._repr_html_` and the control's
``_repr_html_`` of `inversion` return, so that Jupyter shows them as tables.
`plot_result` draws logged variables against time with their units on the axes.

>>> print(html_table(["a", "b [J]"], [["x<y", 1.5e-7]], caption="demo"))
<table class="emr-table"><caption>demo</caption><thead><tr><th>a</th><th>b [J]</th></tr></thead><tbody><tr><td>x&lt;y</td><td style="text-align:right">1.5e-07</td></tr></tbody></table>
"""
from __future__ import annotations

import html
import numbers
from typing import Any, Sequence


def _cell(value: Any) -> str:
    if isinstance(value, bool) or value is None:
        return f"<td>{html.escape(str(value) if value is not None else '—')}</td>"
    if isinstance(value, numbers.Real):
        return f'<td style="text-align:right">{float(value):.5g}</td>'
    return f"<td>{html.escape(str(value))}</td>"


def html_table(header: Sequence[str], rows: Sequence[Sequence[Any]], caption: str | None = None) -> str:
    """An HTML table of ``rows`` under ``header``; numbers right-aligned to 5 significant digits."""
    cap = f"<caption>{html.escape(caption)}</caption>" if caption else ""
    head = "".join(f"<th>{html.escape(h)}</th>" for h in header)
    body = "".join("<tr>" + "".join(_cell(v) for v in row) + "</tr>" for row in rows)
    return f'<table class="emr-table">{cap}<thead><tr>{head}</tr></thead><tbody>{body}</tbody></table>'


def audit_html(audit) -> str:
    """The energy audit as a table: energies of each element [J] and its balance error."""
    rows = [[r.element, r.kind, r.e_in, r.supplied, r.e_out, r.stored, r.lost,
             r.relative_error if r.checked else None] for r in audit]
    cap = f"energy audit — largest relative balance error {audit.max_relative_error:.2e}"
    moved = [f"{r.transferred:.5g} J lost by {r.element} transferred to {', '.join(r.transferred_to)}"
             for r in audit if r.transferred]
    if moved:
        cap += " — " + "; ".join(moved) + " (counted once in the totals)"
    return html_table(["element", "kind", "in [J]", "supplied [J]", "out [J]", "stored [J]", "lost [J]",
                       "relative error"], rows, caption=cap)


def result_html(res) -> str:
    """A result as a table of its final states, under a line saying how it ran."""
    i = res.info
    cap = (f"graph '{res.graph_name}': {i.get('method')}, dt = {i.get('dt')} s, {i.get('steps')} steps, "
           f"t = {res.t[0]:g} … {res.t[-1]:g} s, {i.get('wall_s', 0):.3g} s of loop")
    rows = [[q, val, res.unit(q)] for q, val in res.final_state().items()]
    return html_table(["state", "final value", "unit"], rows, caption=cap)


def plot_result(res, *names: str, ax=None):
    """Plot logged variables against time, one axis per unit, each labelled with its unit.

    Parameters
    ----------
    res : Result
        The run.
    *names : str
        Variables to draw (``"chassis.v"``); variables sharing a unit share an axis.
    ax : matplotlib Axes, optional
        Draw on this axis (all variables on it) instead of a new figure.

    Returns
    -------
    matplotlib.figure.Figure
    """
    import matplotlib.pyplot as plt

    if not names:
        names = tuple(res.final_state())
    by_unit: dict[str, list[str]] = {}
    for n in names:
        by_unit.setdefault(res.unit(n), []).append(n)
    if ax is not None:
        axes = [ax] * len(by_unit)
        fig = ax.figure
    else:
        fig, axes = plt.subplots(len(by_unit), 1, sharex=True, squeeze=False,
                                 figsize=(7.0, 2.2 + 1.6 * len(by_unit)))
        axes = list(axes[:, 0])
    for a, (unit, group) in zip(axes, by_unit.items()):
        for n in group:
            a.plot(res.t, res[n], label=n)
        a.set_ylabel(f"[{unit}]")
        a.legend(loc="best", fontsize="small")
        a.grid(True, alpha=0.3)
    axes[-1].set_xlabel("time [s]")
    fig.suptitle(res.graph_name)
    return fig


__all__ = ["html_table", "audit_html", "result_html", "plot_result"]
