"""A run drawn on its EMR, in the browser: one self-contained HTML file per view.

`view_html` lays the EMR out as `diagrams.render_svg` does (same scene, same Graphviz
placement, same pictograms) and adds, over each power link, a *power band*: its width
and colour follow the link's power :math:`p = e\\,f` (positive downstream) at the time
of a slider, a chevron at its middle points the way the power goes.  The page holds

* play/pause, a playback speed, the slider and a legend of the power scale (W or kW);
* on hovering a link, its effort, flow and power at that time, with units;
* a table of each element's energy audit up to that time, in, out, stored, lost and
  supplied (the integrals the run logs: ``E[link]``, ``E_loss[el]``, ``E_supplied[el]``
  and the ``stored`` relation, from the first logged row);
* on clicking an element or a link, its time series (efforts, flows, powers, states,
  the columns of the control blocks that stand under it) drawn by uPlot, with a cursor at
  the slider's time;
* an energy-flow (Sankey) view of the whole run's audit, laid out by d3-sankey;
* with several runs (two controllers, the legs of a day), a switch or a time line.

Every script, style and datum is inline: the file opens from disk with no network.  The
libraries are vendored in ``diagrams/vendor`` by ``scripts/fetch_viewer_libs.sh``, their
licences inlined beside them.

Data are thinned twice.  The slider steps over at most `FRAMES` logged rows, each value
shown being the row's own (exact to float32); the plots get, per pixel column of
`COLUMNS`, the minimum and the maximum of each variable in the order they occur, so
that every peak survives (`minmax_decimate`).
"""
from __future__ import annotations

import base64
import html
import json
import math
import os
import re
from dataclasses import dataclass, field
from importlib import resources
from pathlib import Path

import numpy as np

from emr.errors import EMRError
from emr.graph import Graph
from emr.modelfile import from_dict

from . import pictograms as pg
from .errors import OutputPathError
from .layout import place
from .render import _end, compose
from .scene import build_scene

#: at most this many slider positions (logged rows, evenly spread) per run
FRAMES = 2000
#: pixel columns of the plots: min/max decimation keeps two points per column
COLUMNS = 1000

#: the vendored libraries inlined into each page, in load order: (script or style, licence)
_SCRIPTS = (("uPlot.iife.min.js", "uPlot.LICENSE"), ("d3-array.min.js", "d3-array.LICENSE"),
            ("d3-path.min.js", "d3-path.LICENSE"), ("d3-shape.min.js", "d3-shape.LICENSE"),
            ("d3-sankey.min.js", "d3-sankey.LICENSE"))
_STYLES = ("uPlot.min.css",)


@dataclass
class Run:
    """One run shown by a view.

    Attributes
    ----------
    result : emr.Result
        The run (live, or read back with `emr.Result.load`).
    label : str
        What the switch calls it (``"smc"``, ``"leg 3: depot → port"``).
    graph : emr.Graph, optional
        The graph to draw; the result's own (`graph_of`) by default.
    start : float
        Where the run starts on a day's time line [s] (`view_html` with ``timeline``).
    """

    result: object
    label: str = ""
    graph: object = None
    start: float = 0.0
    extra: dict = field(default_factory=dict)


def minmax_decimate(t: np.ndarray, y: np.ndarray, columns: int = COLUMNS) -> tuple[np.ndarray, np.ndarray]:
    """Thin ``(t, y)`` to two points per pixel column: the column's extremes, in the order they occur.

    The rows are cut into ``columns`` runs of equal length; each gives its first and last
    time as x and its minimum and maximum as y (the one met first first).  Fewer than
    ``2 * columns`` rows are returned as they are.

    Parameters
    ----------
    t : ndarray, shape (n,)
        Times.
    y : ndarray, shape (n,) or (n, m)
        Values (one column per variable).
    columns : int
        Pixel columns.

    Returns
    -------
    tx : ndarray, shape (2 * columns,)
    yx : ndarray, shape (2 * columns,) or (2 * columns, m)

    Examples
    --------
    >>> t = np.arange(10.0); y = np.array([0, 5, 1, 1, -3, 2, 2, 2, 9, 0.0])
    >>> tx, yx = minmax_decimate(t, y, columns=2)
    >>> tx.tolist(), yx.tolist()
    ([0.0, 4.0, 5.0, 9.0], [5.0, -3.0, 9.0, 0.0])
    """
    t = np.asarray(t, dtype=float)
    y = np.asarray(y, dtype=float)
    n = t.size
    if n <= 2 * columns:
        return t.copy(), y.copy()
    flat = y.ndim == 1
    ys = y[:, None] if flat else y
    edges = np.linspace(0, n, columns + 1).round().astype(int)
    size = int(np.max(np.diff(edges)))
    # each column's rows, padded by repeating its last row (which changes neither extreme)
    rows = np.minimum(edges[:-1, None] + np.arange(size)[None, :], (edges[1:] - 1)[:, None])
    tx = np.empty(2 * columns)
    tx[0::2], tx[1::2] = t[edges[:-1]], t[edges[1:] - 1]
    out = np.empty((2 * columns, ys.shape[1]))
    for j in range(ys.shape[1]):
        block = ys[rows, j]
        lo, hi = np.argmin(block, axis=1), np.argmax(block, axis=1)
        vlo, vhi = block[np.arange(columns), lo], block[np.arange(columns), hi]
        first = lo <= hi
        out[0::2, j] = np.where(first, vlo, vhi)
        out[1::2, j] = np.where(first, vhi, vlo)
    return tx, (out[:, 0] if flat else out)


def frame_rows(n: int, frames: int = FRAMES) -> np.ndarray:
    """Indices of the logged rows the slider steps over: at most ``frames``, evenly spread,
    the first and the last included."""
    if n <= frames:
        return np.arange(n)
    return np.unique(np.linspace(0, n - 1, frames).round().astype(int))


def _b64(a, dtype=np.float32) -> str:
    return base64.b64encode(np.ascontiguousarray(a, dtype=dtype).tobytes()).decode("ascii")


def _link_id(name: str) -> str:
    # the audit and Result.links name a link 'a.out → b.in', the SVG 'a.out->b.in'
    return name.replace(" → ", "->")


def _overlay(scene, pl) -> tuple[str, dict]:
    """The SVG group of the power bands (one path and one chevron per link) and each
    link's middle point and tangent."""
    parts = ['<g class="emr-power-links">']
    geo = {}
    for ln in scene.links:
        route = list(pl.edges.get(ln.eid, []))
        if len(route) < 2:
            continue
        pu = scene.pictograms[ln.link.up.element.name]
        pd = scene.pictograms[ln.link.down.element.name]
        route = ([_end(pu, pl.boxes[pu.name], "e", route[0])] + route[1:-1]
                 + [_end(pd, pl.boxes[pd.name], "w", route[-1])])
        (mx, my), (tx, ty) = pg.midpoint(route)
        lid = html.escape(f"{ln.link.up}->{ln.link.down}", quote=True)
        d = "M" + " L".join(f"{x:.1f} {y:.1f}" for x, y in route)
        angle = math.degrees(math.atan2(ty, tx))
        parts.append(f'<path class="emr-power" data-link="{lid}" d="{d}" fill="none" stroke="#f4a261" '
                     'stroke-width="1" stroke-opacity="0.55" stroke-linecap="butt"/>')
        parts.append(f'<g class="emr-power-dir" data-link="{lid}" transform="translate({mx:.1f},{my:.1f}) '
                     f'rotate({angle:.1f})"><polygon points="5,0 -4,-5 -4,5" fill="#9c2c00"/></g>')
        geo[f"{ln.link.up}->{ln.link.down}"] = [round(mx, 1), round(my, 1), round(angle, 1)]
    parts.append("</g>")
    return "\n".join(parts), geo


def diagram_svg(graph) -> tuple[str, str, object, dict]:
    """The EMR of ``graph`` as `diagrams.render_svg` draws it; the power bands of its links
    (`_overlay`) as a second SVG of the same frame, laid over it (the page redraws that
    layer alone as the slider moves); the scene; each link's middle point."""
    key = _structure(graph)
    if key in _DRAWN:
        return _DRAWN[key]
    scene = build_scene(graph)
    pl = place(scene)
    svg = compose(scene, pl)
    bands, geo = _overlay(scene, pl)
    root = re.search(r'<svg [^>]*viewBox="([^"]+)"', svg).group(1)
    shift = re.search(r'<g class="emr-content" transform="([^"]+)"', svg).group(1)
    overlay = (f'<svg xmlns="http://www.w3.org/2000/svg" class="emr-overlay" viewBox="{root}">'
               f'<g transform="{shift}">{bands}</g></svg>')
    _DRAWN[key] = svg, overlay, scene, geo
    if len(_DRAWN) > 32:
        _DRAWN.pop(next(iter(_DRAWN)))
    return _DRAWN[key]


#: diagrams already laid out, by the structure of their graph (`_structure`): the legs of a
#: day share a few configurations, each laid out by Graphviz once
_DRAWN: dict = {}


def _structure(graph) -> tuple:
    """What the drawing of ``graph`` depends on: its elements (name, class, kind, form, the
    element it inverts), links, feeds and problems."""
    els = tuple((n, type(e).__qualname__, e.kind, getattr(e, "form", None), getattr(e, "inverts", None))
                for n, e in graph.elements.items())
    return (graph.name, els, tuple(map(str, graph.links)), tuple(sorted(graph.feeds.items())),
            tuple(map(str, graph.problems())))


def _audit_series(res, graph, rows: np.ndarray) -> tuple[list, dict]:
    """Each element's energy audit at the slider's rows, from the first logged row [J]:
    ``{element: {"in", "out", "stored", "lost", "supplied"}}`` (float arrays)."""
    def col(name):
        v = res[name][rows].astype(float)
        return v - v[0]

    links = res.links()
    out = {}
    names = []
    for el in graph.elements.values():
        if not el.ports:
            continue
        z = np.zeros(rows.size)
        e_in, e_out = z.copy(), z.copy()
        for name, up, _, _, down in links:
            key = f"E[{name}]"
            if not res.has(key):
                continue
            if down == el.name:
                e_in += col(key)
            if up == el.name:
                e_out += col(key)
        lost = col(f"E_loss[{el.name}]") if res.has(f"E_loss[{el.name}]") else z
        supplied = col(f"E_supplied[{el.name}]") if res.has(f"E_supplied[{el.name}]") else z
        stored = col(f"{el.name}.stored") if res.has(f"{el.name}.stored") else z
        out[el.name] = {"in": e_in, "out": e_out, "stored": stored, "lost": lost, "supplied": supplied}
        names.append(el.name)
    return names, out


def _sankey(audit: dict, links: list, res) -> dict:
    """Nodes and links of the whole run's energy flows [J]: each link's net energy (turned
    round when it flowed upstream), the losses, the changes of storage, the reservoirs."""
    nodes, flows = [], []

    def node(nid, label, kind):
        if nid not in {n["id"] for n in nodes}:
            nodes.append({"id": nid, "label": label, "kind": kind})
        return nid

    for name, up, _, _, down in links:
        key = f"E[{name}]"
        if not res.has(key):
            continue
        e = float(res[key][-1] - res[key][0])
        a, b = (up, down) if e >= 0 else (down, up)
        flows.append({"source": node(a, a, "element"), "target": node(b, b, "element"), "value": abs(e),
                      "link": _link_id(name)})
    for el, a in audit.items():
        lost, stored, supplied = (float(a[k][-1]) for k in ("lost", "stored", "supplied"))
        if lost > 0:
            flows.append({"source": node(el, el, "element"), "target": node("losses", "losses", "loss"),
                          "value": lost})
        if stored > 0:
            flows.append({"source": node(el, el, "element"), "target": node(f"+{el}", f"stored in {el}", "store"),
                          "value": stored})
        elif stored < 0:
            flows.append({"source": node(f"-{el}", f"taken from {el}'s store", "store"),
                          "target": node(el, el, "element"), "value": -stored})
        if supplied > 0:
            flows.append({"source": node(f"^{el}", f"reservoir of {el}", "reservoir"),
                          "target": node(el, el, "element"), "value": supplied})
        elif supplied < 0:
            flows.append({"source": node(el, el, "element"),
                          "target": node(f"v{el}", f"back to {el}'s reservoir", "reservoir"), "value": -supplied})
    biggest = max([f["value"] for f in flows] + [0.0])
    flows = [f for f in flows if f["value"] > 1e-6 * biggest]
    used = {f["source"] for f in flows} | {f["target"] for f in flows}
    return {"nodes": [n for n in nodes if n["id"] in used], "links": flows}


def _plots(res, scene, link_rows) -> dict:
    """What clicking an element plots: its own variables, the powers of its links and, for a
    model element, the variables of the control blocks standing under it (their references)."""
    every = list(res.names) + list(res.aliases)
    own = {}
    for name in every:
        el, dot, _ = name.partition(".")
        if dot and name != "t":
            own.setdefault(el, []).append(name)
    out = {}
    for name, p in scene.pictograms.items():
        names = list(own.get(name, []))
        names += [f"P[{ln['id']}]" for ln in link_rows if name in (ln["up"], ln["down"])]
        if p.level == "model":
            for block, q in scene.pictograms.items():
                if q.level == "control" and q.anchor == name:
                    names += own.get(block, [])
        out[name] = list(dict.fromkeys(names))
    for name in scene.strategies:
        out[name] = list(own.get(name, []))
    return out


def graph_of(res):
    """The graph that ran ``res``: its ``graph``, or for a result read from a file the graph
    of the model file saved with it (`emr.Result.model_data`; a derived closed loop is
    derived again).

    Raises
    ------
    emr.EMRError
        A result saved without its model (a graph whose element types are not registered,
        or a file written by other means).
    """
    if res.graph is not None:
        return res.graph
    model = res.model_data
    if model is None:
        raise EMRError(f"result of graph '{res.graph_name}' carries no model file: it was saved from a graph "
                       "whose element types are not registered, or by other means; save the run again with "
                       "Result.save")
    return from_dict(model, Graph, source=f"the model saved with the result of graph '{res.graph_name}'")


def run_data(run: Run, frames: int = FRAMES, columns: int = COLUMNS) -> dict:
    """What the page holds of one run: its diagram, thinned data, audit and energy flows.

    Plain JSON-able data: a run made elsewhere (a worker process) sends this back, and
    `view_html` takes it in place of a `Run`.
    """
    res = run.result
    graph = run.graph if run.graph is not None else graph_of(res)
    svg, overlay, scene, geo = diagram_svg(graph)
    n = res.data.shape[0]
    rows = frame_rows(n, frames)
    t = res.t
    names = list(res.names[1:])  # every column but the time, in the order of ``data`` (a view, no copy)
    cols = list(range(1, len(res.names)))
    tx, dec = minmax_decimate(t, res.data[:, 1:], columns)
    link_rows = []
    powers = {}
    for name, up, effort, flow, down in res.links():
        lid = _link_id(name)
        p = res[effort] * res[flow]
        powers[lid] = p
        link_rows.append({"id": lid, "name": name, "up": up, "down": down, "effort": effort, "flow": flow,
                          "effort_unit": res.unit(effort), "flow_unit": res.unit(flow)})
    ptx, pdec = minmax_decimate(t, np.column_stack([powers[k["id"]] for k in link_rows]) if link_rows
                                else np.zeros((n, 0)), columns)
    pmax = max([float(np.max(np.abs(p))) for p in powers.values()] + [0.0])
    order, audit = _audit_series(res, graph, rows)
    elements = []
    for name, p in scene.pictograms.items():
        elements.append({"name": name, "kind": p.kind, "level": p.level, "anchor": p.anchor,
                         "type": type(p.element).__name__})
    for name in scene.strategies:
        elements.append({"name": name, "kind": "strategy", "level": "control", "anchor": None,
                         "type": type(graph.elements[name]).__name__})
    plots = _plots(res, scene, link_rows)
    # what the slider shows at each frame: the links' efforts, flows and powers (and the audit)
    shown = {res.aliases.get(q, q) for ln in link_rows for q in (ln["effort"], ln["flow"])}
    variables = {}
    for j, name in enumerate(names):
        variables[name] = {"unit": res.unit(name), "desc": res.description(name), "plot": _b64(dec[:, j])}
        if name in shown:
            variables[name]["frame"] = _b64(res.data[rows, cols[j]])
    for k, ln in enumerate(link_rows):
        variables[f"P[{ln['id']}]"] = {"unit": "W", "desc": f"power of link {ln['name']}, positive downstream",
                                       "frame": _b64(powers[ln["id"]][rows]), "plot": _b64(pdec[:, k])}
    return {
        "label": run.label or res.graph_name, "graph": res.graph_name, "start": float(run.start),
        "svg": svg, "overlay": overlay, "geo": geo, "rows": int(n),
        "t_frame": _b64(t[rows], np.float64), "t_plot": _b64(tx, np.float64),
        "variables": variables, "aliases": res.aliases, "links": link_rows, "elements": elements,
        "audit_order": order, "plots": plots,
        "audit": {el: {k: _b64(v) for k, v in a.items()} for el, a in audit.items()},
        "pmax": pmax, "sankey": _sankey(audit, res.links(), res),
        "info": {k: v for k, v in res.info.items() if isinstance(v, (int, float, str, bool)) or v is None},
        **run.extra,
    }


def _asset(name: str) -> str:
    return resources.files("diagrams").joinpath(name).read_text(encoding="utf-8")


def _script(text: str) -> str:
    # inline JavaScript must not close its own <script> element
    return text.replace("</script", "<\\/script")


def view_html(runs, title: str | None = None, *, timeline: bool = False, frames: int = FRAMES,
              columns: int = COLUMNS) -> str:
    """The HTML page of one or several runs drawn on their EMR (see the module docstring).

    Parameters
    ----------
    runs : emr.Result, Run, the `run_data` of one, or a sequence of them
        The runs; each needs its graph (a live result's, or the model file a saved one
        carries).  Several runs get a switch (or, with ``timeline``, a time line).
    title : str, optional
        Heading of the page (the first run's graph name by default).
    timeline : bool
        Draw the runs as legs on a time line, each at its ``Run.start``.
    frames, columns : int
        Slider positions and plot columns (`FRAMES`, `COLUMNS`).

    Returns
    -------
    str
        A self-contained HTML document.

    Raises
    ------
    emr.EMRError
        A run whose graph cannot be had (a saved result without its model file).
    """
    if not isinstance(runs, (list, tuple)):
        runs = [runs]
    if not runs:
        raise ValueError("view_html() needs at least one run")
    made = [r if isinstance(r, dict) else run_data(r if isinstance(r, Run) else Run(r), frames, columns)
            for r in runs]
    data = {"title": title or made[0]["graph"], "timeline": bool(timeline), "runs": made}
    blob = json.dumps(data, separators=(",", ":"), allow_nan=False, default=_json_default).replace("</", "<\\/")
    vendor = "vendor/"
    licences = "\n".join(f"/* {lic} (bundled {js}):\n{_asset(vendor + lic).replace('*/', '* /')}\n*/"
                         for js, lic in _SCRIPTS)
    scripts = "\n".join(f"<script>/* {js}: see the licence above */\n{_script(_asset(vendor + js))}\n</script>"
                        for js, _ in _SCRIPTS)
    styles = "\n".join(_asset(vendor + s) for s in _STYLES) + "\n" + _asset("view.css")
    return (f"<!DOCTYPE html>\n<html lang=\"en\"><head><meta charset=\"utf-8\">\n"
            f"<title>{html.escape(data['title'])} — EMR view</title>\n"
            f"<style>\n{styles}\n</style>\n<script>\n{licences}\n</script>\n{scripts}\n"
            f"<script type=\"application/json\" id=\"emr-data\">{blob}</script>\n</head>\n"
            f"<body>\n{_asset('view.html')}\n<script>\n{_script(_asset('view.js'))}\n</script>\n</body></html>\n")


def _json_default(x):
    if isinstance(x, (np.floating, np.integer, np.bool_)):
        return x.item()
    if isinstance(x, float) and not math.isfinite(x):
        return None
    return str(x)


def write_view(runs, path, title: str | None = None, **options) -> Path:
    """Write `view_html` of ``runs`` to ``path`` (creating its folder); return the path.

    Raises
    ------
    diagrams.OutputPathError
        The file cannot be written.
    """
    text = view_html(runs, title, **options)
    target = Path(os.fspath(path))
    if target.is_dir():
        raise OutputPathError(str(target), "it is a directory")
    try:
        target.parent.mkdir(parents=True, exist_ok=True)
        target.write_text(text, encoding="utf-8")
    except OSError as exc:
        raise OutputPathError(str(target), exc.strerror or str(exc)) from None
    return target


class View:
    """A view of runs as HTML: ``_repr_html_`` shows it in Jupyter (in an iframe, so that
    its scripts and styles stay its own), `save` writes the file."""

    def __init__(self, text: str, height: int = 900):
        self.html = text
        self.height = height

    def save(self, path) -> Path:
        """Write the page to ``path``; return the path."""
        target = Path(os.fspath(path))
        try:
            target.parent.mkdir(parents=True, exist_ok=True)
            target.write_text(self.html, encoding="utf-8")
        except OSError as exc:
            raise OutputPathError(str(target), exc.strerror or str(exc)) from None
        return target

    def _repr_html_(self) -> str:
        return (f'<iframe srcdoc="{html.escape(self.html, quote=True)}" style="width:100%;height:{self.height}px;'
                'border:1px solid #ccc" sandbox="allow-scripts"></iframe>')


def view_result(res, path=None, **options) -> View:
    """`Result.view`: the view of one run (entry point ``view`` of group ``emr.display``).

    With ``path`` the page is also written there.
    """
    v = View(view_html(res, **options))
    if path is not None:
        v.save(path)
    return v


__all__ = ["Run", "View", "run_data", "graph_of", "view_html", "write_view", "view_result", "minmax_decimate", "frame_rows",
           "diagram_svg", "FRAMES", "COLUMNS"]
