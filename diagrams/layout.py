"""Graphviz places the scene: the energy chain left to right, control under the model.

Two runs of ``dot -Tjson``:

1. the model level alone (``rankdir=LR``): Graphviz gives the columns (ranks) and the
   order of stacked branches in each column;
2. everything: each control block joins the column (``rank=same``) of the model
   element it stands under, right after it in an order fixed by invisible flat edges
   (in ``LR`` a flat edge puts its head below its tail), the strategy's connection
   points last.  Signals do not constrain ranks (``constraint=false``); Graphviz routes
   every link and signal between the port cells of HTML-like node labels.

Every node is an empty HTML table of the pictogram's exact size whose cells are the
ports: power ports on the left (``in``) and right (``out``) sides, signal ports on the
top and bottom (and on the sides of control blocks), so that each arrow ends where
`diagrams.render` draws it.
"""
from __future__ import annotations

import functools
import json
import shutil
from dataclasses import dataclass, field

import graphviz

from . import style
from .errors import DiagramError, GraphvizNotFoundError
from .scene import STRATEGY_IN, STRATEGY_OUT, TUNING, Scene

#: name or path of Graphviz's ``dot`` program
DOT = "dot"
#: width of the port cell of each signal reaching a strategy band
_ANCHOR_PITCH = 14


@dataclass
class Box:
    """An axis-aligned box in SVG coordinates (y down)."""

    x0: float
    y0: float
    x1: float
    y1: float

    @property
    def cx(self) -> float:
        """Centre x."""
        return 0.5 * (self.x0 + self.x1)

    @property
    def cy(self) -> float:
        """Centre y."""
        return 0.5 * (self.y0 + self.y1)

    @property
    def w(self) -> float:
        """Width."""
        return self.x1 - self.x0

    @property
    def h(self) -> float:
        """Height."""
        return self.y1 - self.y0


@dataclass
class Placement:
    """Where everything went, in SVG coordinates of the layout (origin top left).

    Attributes
    ----------
    boxes : dict of str to Box
        Pictogram box of each element.
    edges : dict of str to list of (x, y)
        Route of each link (``L*``) and signal (``S*``), tail first.
    sides : dict of (str, str) to str
        Side (``n``, ``s``, ``w``, ``e``) of each signal end: key ``(eid, "src"|"dst")``.
    stubs : dict of (str, str) to float
        x of the arrow of each unfed input, key ``(element, input)``.
    width, height : float
        Size of the layout.
    engine : str
        Version of Graphviz that computed it.
    """

    boxes: dict[str, Box] = field(default_factory=dict)
    edges: dict[str, list[tuple[float, float]]] = field(default_factory=dict)
    sides: dict[tuple[str, str], str] = field(default_factory=dict)
    stubs: dict[tuple[str, str], float] = field(default_factory=dict)
    width: float = 0.0
    height: float = 0.0
    engine: str = ""


def _dot_exe() -> str:
    exe = shutil.which(DOT)
    if exe is None:
        raise GraphvizNotFoundError(
            f"Graphviz's '{DOT}' program is not installed (it lays out the EMR diagrams): install the system "
            "graphviz package (apt-get install graphviz, dnf install graphviz, brew install graphviz or "
            "conda install -c conda-forge graphviz)")
    return exe


def dot_version() -> str:
    """Version of the Graphviz ``dot`` used for layouts (``"2.43.0"``); layouts, hence the
    SVG text, may differ between versions.

    Raises
    ------
    GraphvizNotFoundError
        ``dot`` is not installed.
    """
    return _version_of(_dot_exe())


@functools.lru_cache(maxsize=8)
def _version_of(exe: str) -> str:
    try:
        return ".".join(map(str, graphviz.version()))
    except graphviz.ExecutableNotFound as exc:
        raise GraphvizNotFoundError(f"Graphviz's '{DOT}' program cannot be run ({exc})") from None
    except (graphviz.CalledProcessError, RuntimeError, OSError) as exc:
        raise DiagramError(f"running Graphviz '{DOT} -V' failed: {exc}") from None


def run_dot(source: str) -> dict:
    """Lay out a DOT graph with ``dot -Tjson`` (through the `graphviz` package) and return the parsed JSON.

    Raises
    ------
    GraphvizNotFoundError
        ``dot`` is not installed.
    DiagramError
        ``dot`` failed (its message is included).
    """
    exe = _dot_exe()
    try:
        out = graphviz.pipe_string("dot", "json", source, encoding="utf-8", quiet=True)
    except graphviz.ExecutableNotFound as exc:
        raise GraphvizNotFoundError(f"Graphviz's '{DOT}' program cannot be run ({exc})") from None
    except graphviz.CalledProcessError as exc:
        err = exc.stderr.decode(errors="replace") if isinstance(exc.stderr, bytes) else str(exc.stderr or exc)
        raise DiagramError(f"Graphviz '{exe}' failed (exit {exc.returncode}): {err.strip()}") from None
    except OSError as exc:
        raise DiagramError(f"running Graphviz '{exe}' failed: {exc}") from None
    try:
        return json.loads(out)
    except json.JSONDecodeError as exc:
        raise DiagramError(f"Graphviz '{exe}' returned no JSON layout ({exc})") from None


def _split(total: float, k: int) -> list[int]:
    total = int(round(total))
    base, extra = divmod(total, k)
    return [base + (1 if i < extra else 0) for i in range(k)]


def _cell(width: float, height: float, port: str | None = None) -> str:
    p = f' PORT="{port}"' if port else ""
    return f'<TD{p} FIXEDSIZE="TRUE" WIDTH="{int(width)}" HEIGHT="{int(height)}"></TD>'


def _table(rows: list[str]) -> str:
    return ('<TABLE BORDER="0" CELLBORDER="0" CELLSPACING="0" CELLPADDING="0">'
            + "".join(f"<TR>{r}</TR>" for r in rows) + "</TABLE>")


def _row_of_ports(width: int, height: int, ports: list[str], inset: int) -> str:
    """One table row: padding, the port cells side by side, padding."""
    if not ports:
        return _table([_cell(width, height)])
    inner = width - 2 * inset
    cells = [_cell(inset, height)] if inset else []
    cells += [_cell(w, height, p) for w, p in zip(_split(inner, len(ports)), ports)]
    if inset:
        cells.append(_cell(width - inset - inner, height))
    return _table(["".join(cells)])


def _column_of_ports(width: int, height: int, ports: list[str]) -> str:
    if not ports:
        return _table([_cell(width, height)])
    return _table([_cell(width, h, p) for h, p in zip(_split(height, len(ports)), ports)])


def _inset(kind: str, width: int) -> int:
    if kind not in style.MODEL_KINDS:
        return style.SKEW + 4
    if kind in ("conversion-multi", "coupling-multi", "source"):
        return int(width * 0.22)
    return 4


def node_label(p, top: list[str], bottom: list[str], left: list[str], right: list[str]) -> str:
    """HTML-like label of one pictogram: a table of its exact size whose cells are its ports."""
    w, h = p.width, p.height
    half = w // 2
    middle = _table([f"<TD>{_column_of_ports(half, h, left)}</TD><TD>{_column_of_ports(w - half, h, right)}</TD>"])
    inset = _inset(p.kind, w)
    rows = [f"<TD>{_row_of_ports(w, p.bottom_h, top, inset)}</TD>", f"<TD>{middle}</TD>",
            f"<TD>{_row_of_ports(w, p.bottom_h, bottom, inset)}</TD>"]
    return "<" + _table(rows) + ">"


def _q(s: str) -> str:
    return '"' + s.replace("\\", "\\\\").replace('"', '\\"') + '"'


class _Dot:
    """DOT source of one layout, written line by line in a fixed order."""

    def __init__(self, name: str):
        self.lines = [f"digraph {_q(name)} {{",
                      "  rankdir=LR; splines=spline; nodesep=0.42; ranksep=0.8; margin=0; pad=0;",
                      '  node [shape=plain, label=""]; edge [dir=none];']

    def add(self, line: str) -> None:
        self.lines.append("  " + line)

    def source(self) -> str:
        return "\n".join(self.lines + ["}"]) + "\n"


def _model_pass(scene: Scene) -> dict[str, tuple[int, float]]:
    """Column and vertical position of every model element, from a layout of the model alone."""
    model = {n: p for n, p in scene.pictograms.items() if p.level == "model"}
    if not model:
        return {}
    dot = _Dot(scene.name)
    for p in model.values():
        dot.add(f"{p.gid} [label={node_label(p, [], [], _power_slots(p, p.left), _power_slots(p, p.right))}];")
    for ln in scene.links:
        a, b = scene.pictograms[ln.link.up.element.name], scene.pictograms[ln.link.down.element.name]
        dot.add(f'{a.gid}:{_power_slot(a, ln.link.up.name)}:e -> {b.gid}:{_power_slot(b, ln.link.down.name)}:w '
                '[weight=8];')
    data = run_dot(dot.source())
    pos = {o["name"]: o["pos"] for o in data.get("objects", []) if "pos" in o and "nodes" not in o}
    xs = sorted({round(float(pos[p.gid].split(",")[0]), 1) for p in model.values()})
    col_of_x = {x: i for i, x in enumerate(xs)}
    out = {}
    for name, p in model.items():
        x, y = (float(v) for v in pos[p.gid].split(","))
        out[name] = (col_of_x[round(x, 1)], -y)
    return out


def _power_slot(p, port: str) -> str:
    return f"p{list(p.element.ports).index(port)}"


def _power_slots(p, ports: list[str]) -> list[str]:
    return [_power_slot(p, n) for n in ports]


def place(scene: Scene) -> Placement:
    """Lay the scene out with Graphviz; see the module docstring."""
    first = _model_pass(scene)
    under = _blocks_under(scene, first)
    est = _estimates(scene, first, under)
    slots, strategy_cols = _ports(scene, est)
    slot_id = {f"{node}|{owner}": (f"{side}{k}", side)
               for node, by_side in slots.items() for side, owners in by_side.items()
               for k, owner in enumerate(owners)}
    dot = _Dot(scene.name)
    pictos = scene.pictograms
    for name, p in pictos.items():
        by_side = {side: [slot_id[f"{name}|{o}"][0] for o in owners] for side, owners in slots[name].items()}
        if p.level == "model":
            by_side["w"], by_side["e"] = _power_slots(p, p.left), _power_slots(p, p.right)
        dot.add(f"{p.gid} [label={node_label(p, by_side['n'], by_side['s'], by_side['w'], by_side['e'])}];")
    anchors = _strategy_anchors(scene, dot, strategy_cols, slot_id)
    if scene.has_control():
        _columns(scene, dot, first, under, anchors)
    tails: dict[str, str | None] = {}
    heads: dict[str, str | None] = {}
    for ln in scene.links:
        a, b = pictos[ln.link.up.element.name], pictos[ln.link.down.element.name]
        dot.add(f'{a.gid}:{_power_slot(a, ln.link.up.name)}:e -> {b.gid}:{_power_slot(b, ln.link.down.name)}:w '
                f'[id={ln.eid}, weight=8];')
        tails[ln.eid], heads[ln.eid] = a.name, b.name
    for sig in scene.signals:
        ends = []
        for end, node in (("src", sig.src), ("dst", sig.dst)):
            if node in pictos:
                slot, side = slot_id[f"{node}|{sig.eid}:{end}"]
                ends.append(f"{pictos[node].gid}:{slot}:{side}")
            elif sig.eid in anchors.ports:
                ends.append(anchors.ports[sig.eid])
        if len(ends) != 2:
            continue  # strategy to strategy: both ends are bands
        tails[sig.eid] = sig.src if sig.src in pictos else None
        heads[sig.eid] = sig.dst if sig.dst in pictos else None
        # an edge between columns is written from the left column to the right one: Graphviz
        # then routes it through the columns in between and it agrees with the ranks (the
        # route is oriented back from its tail on reading)
        ca = est[sig.src][0] if sig.src in pictos else est[sig.dst][0]
        cb = est[sig.dst][0] if sig.dst in pictos else est[sig.src][0]
        if ca is not None and cb is not None and ca != cb and scene.has_control():
            a, b = (ends[0], ends[1]) if ca < cb else (ends[1], ends[0])
            dot.add(f"{a} -> {b} [id={sig.eid}, weight=0];")
        else:
            dot.add(f"{ends[0]} -> {ends[1]} [id={sig.eid}, constraint=false];")
    data = run_dot(dot.source())
    placement = _read(scene, data, slot_id, tails, heads)
    placement.engine = dot_version()
    return placement


def _blocks_under(scene: Scene, first: dict) -> dict[str, list[str]]:
    """Control blocks standing under each model element, top to bottom: the block driving
    the element's tuning input first, then the graph's order."""
    pictos = scene.pictograms
    order = {name: i for i, name in enumerate(pictos)}
    under: dict[str, list[str]] = {}
    for name, p in pictos.items():
        if p.level == "control" and p.anchor in first:
            under.setdefault(p.anchor, []).append(name)
    drives = {(s.src, s.dst) for s in scene.signals if s.kind == TUNING}
    for anchor, blocks in under.items():
        blocks.sort(key=lambda b: (0 if (b, anchor) in drives else 1, order[b]))
    return under


def _estimates(scene: Scene, first: dict, under: dict) -> dict[str, tuple[int | None, float]]:
    """Column and rough height of every pictogram before the final layout (None: no column)."""
    est: dict[str, tuple[int | None, float]] = dict(first)
    for anchor, blocks in under.items():
        col, y = first[anchor]
        for k, b in enumerate(blocks):
            est[b] = (col, y + 1.0 + k)
    for name in scene.pictograms:
        est.setdefault(name, (None, 0.0))
    return est


def _ports(scene: Scene, est: dict):
    """Signal ports of every pictogram: ``{node: {side: [owner, ...]}}`` in drawing order,
    and the signals reaching each strategy band by column.

    A signal between control blocks of different columns leaves and enters by the sides
    (the control chain runs right to left); any other leaves downwards and enters from
    above, or the reverse when its target stands higher.  Ports on a side are ordered by
    the position of the other end, so that arrows do not cross needlessly.
    """
    pictos = scene.pictograms
    entries: dict[str, dict[str, list]] = {n: {"n": [], "s": [], "w": [], "e": []} for n in pictos}
    strategy_cols: dict[str, dict[int | None, list[str]]] = {s: {} for s in scene.strategies}

    def col_key(c):
        return -1 if c is None else c

    for sig in scene.signals:
        if sig.kind in (STRATEGY_IN, STRATEGY_OUT):
            node, end = (sig.src, "src") if sig.kind == STRATEGY_IN else (sig.dst, "dst")
            if node in pictos:
                col, _ = est[node]
                entries[node]["s"].append(((col_key(col), 1e9), sig.eid, f"{sig.eid}:{end}"))
                strategy_cols[sig.strategy].setdefault(col, []).append(sig.eid)
            continue
        (ca, ya), (cb, yb) = est[sig.src], est[sig.dst]
        both_control = pictos[sig.src].level == pictos[sig.dst].level == "control"
        if both_control and ca is not None and cb is not None and ca != cb:
            sa, sb = ("w", "e") if cb < ca else ("e", "w")
        elif ya <= yb:
            sa, sb = "s", "n"
        else:
            sa, sb = "n", "s"
        for node, side, (co, yo), end in ((sig.src, sa, (cb, yb), "src"), (sig.dst, sb, (ca, ya), "dst")):
            key = (yo,) if side in "we" else (col_key(co), yo)
            entries[node][side].append((key, sig.eid, f"{sig.eid}:{end}"))
    for st in scene.stubs:
        if st.node in pictos:
            col, y = est[st.node]
            entries[st.node]["s"].append(((col_key(col), y), "", f"stub:{st.input}"))
    slots = {node: {side: [owner for _, _, owner in sorted(items)] for side, items in by_side.items()}
             for node, by_side in entries.items()}
    return slots, strategy_cols


@dataclass
class _Anchors:
    """Connection points of the strategy bands: a row of port cells per band and column."""

    gids: dict[tuple[str, int | None], str] = field(default_factory=dict)
    ports: dict[str, str] = field(default_factory=dict)  # signal → "node:cell:n"


def _strategy_anchors(scene: Scene, dot: _Dot, strategy_cols: dict, slot_id: dict) -> _Anchors:
    out = _Anchors()
    for i, strat in enumerate(scene.strategies):
        for col in sorted(strategy_cols[strat], key=lambda c: -1 if c is None else c):
            gid = f"a{i}_{'x' if col is None else col}"
            out.gids[(strat, col)] = gid
            # one cell per signal, side by side, in the order of the signals' ports on the
            # elements they join
            eids = sorted(strategy_cols[strat][col], key=lambda e: _slot_rank(slot_id, e))
            for k, eid in enumerate(eids):
                out.ports[eid] = f"{gid}:c{k}:n"
            cells = "".join(_cell(_ANCHOR_PITCH, 1, f"c{k}") for k in range(len(eids)))
            dot.add(f"{gid} [label=<{_table([cells])}>];")
    return out


def _columns(scene: Scene, dot: _Dot, first: dict, under: dict, anchors: _Anchors) -> None:
    """Fix each column: its model elements in the order of the first pass, each followed by
    the blocks under it, the strategy's connection points last (invisible flat edges)."""
    pictos = scene.pictograms
    columns: dict[int, list[str]] = {}
    for name, (col, _) in sorted(first.items(), key=lambda kv: (kv[1][0], kv[1][1])):
        columns.setdefault(col, []).append(pictos[name].gid)
        columns[col] += [pictos[b].gid for b in under.get(name, [])]
    for (_, col), gid in anchors.gids.items():
        if col is not None:
            columns.setdefault(col, []).append(gid)
    for col in sorted(columns):
        gids = columns[col]
        dot.add("{rank=same; " + " ".join(gids) + ";}")
        if len(gids) > 1:
            dot.add(" -> ".join(gids) + " [style=invis];")


def _read(scene: Scene, data: dict, slot_id: dict, tails: dict, heads: dict) -> Placement:
    bb = [float(v) for v in data.get("bb", "0,0,0,0").split(",")]
    top = bb[3]
    by_gid = {p.gid: p for p in scene.pictograms.values()}
    out = Placement(width=bb[2] - bb[0], height=bb[3] - bb[1])
    for o in data.get("objects", []):
        p = by_gid.get(o.get("name"))
        if p is None or "pos" not in o:
            continue
        x, y = (float(v) for v in o["pos"].split(","))
        y = top - y
        y0 = y - p.height / 2  # the rows above and under the pictogram are equally high
        out.boxes[p.name] = Box(x - p.width / 2, y0, x + p.width / 2, y0 + p.height)
    for e in data.get("edges", []):
        eid = e.get("id")
        if not eid or "pos" not in e:
            continue
        pts = []
        for tok in e["pos"].split():
            if tok.startswith(("s,", "e,")):
                continue
            x, y = (float(v) for v in tok.split(","))
            pts.append((x, top - y))
        out.edges[eid] = _bezier(pts)
    # Graphviz may give a route head first (flat edges, edges written right to left):
    # orient every route from the element its signal leaves
    for eid, route in out.edges.items():
        if len(route) < 2:
            continue
        tail, head = out.boxes.get(tails.get(eid)), out.boxes.get(heads.get(eid))
        if tail is not None:
            flip = _gap(route[-1], tail) < _gap(route[0], tail)
        elif head is not None:
            flip = _gap(route[0], head) < _gap(route[-1], head)
        else:
            flip = False
        if flip:
            out.edges[eid] = route[::-1]
    for key, (slot, side) in slot_id.items():
        node, owner = key.split("|", 1)
        if owner.startswith("stub:") and node in out.boxes:
            out.stubs[(node, owner[5:])] = _slot_x(scene.pictograms[node], out.boxes[node], slot_id, node, "s", slot)
        elif ":" in owner:
            eid, end = owner.split(":")
            out.sides[(eid, end)] = side
    missing = [p.name for p in scene.pictograms.values() if p.name not in out.boxes]
    if missing:
        raise DiagramError(f"Graphviz placed no node for element(s) {', '.join(missing)}")
    return out


def _gap(pt: tuple[float, float], b: Box) -> float:
    """Distance from a point to a box (0 inside)."""
    dx = max(b.x0 - pt[0], 0.0, pt[0] - b.x1)
    dy = max(b.y0 - pt[1], 0.0, pt[1] - b.y1)
    return (dx * dx + dy * dy) ** 0.5


def _slot_rank(slot_id: dict, eid: str) -> tuple[float, str]:
    """Where a signal's port sits on the element it joins (column of ports, left to right)."""
    for key, (slot, _side) in slot_id.items():
        if key.endswith(f"|{eid}:src") or key.endswith(f"|{eid}:dst"):
            return float(slot[1:]), key
    return 0.0, eid


def _slot_x(p, box: Box, slot_id: dict, node: str, side: str, slot: str) -> float:
    """Centre x of a bottom/top port cell (as laid out by `_row_of_ports`)."""
    names = sorted((s for (s, sd) in (v for k, v in slot_id.items() if k.startswith(node + "|")) if sd == side),
                   key=lambda s: int(s[1:]))
    inset = _inset(p.kind, p.width)
    widths = _split(p.width - 2 * inset, len(names))
    k = names.index(slot)
    return box.x0 + inset + sum(widths[:k]) + widths[k] / 2


def _bezier(pts: list[tuple[float, float]], steps: int = 8) -> list[tuple[float, float]]:
    """Sample a Graphviz B-spline (cubic Bézier pieces sharing end points) into a polyline."""
    if len(pts) < 4:
        return pts
    out = [pts[0]]
    for i in range(0, len(pts) - 3, 3):
        p0, p1, p2, p3 = pts[i:i + 4]
        if _collinear(p0, p1, p2, p3):
            out.append(p3)
            continue
        for s in range(1, steps + 1):
            t = s / steps
            u = 1 - t
            out.append((u ** 3 * p0[0] + 3 * u * u * t * p1[0] + 3 * u * t * t * p2[0] + t ** 3 * p3[0],
                        u ** 3 * p0[1] + 3 * u * u * t * p1[1] + 3 * u * t * t * p2[1] + t ** 3 * p3[1]))
    return out


def _collinear(*pts, tol: float = 0.3) -> bool:
    (x0, y0), (x3, y3) = pts[0], pts[-1]
    dx, dy = x3 - x0, y3 - y0
    n = (dx * dx + dy * dy) ** 0.5
    if n == 0:
        return True
    return all(abs((x - x0) * dy - (y - y0) * dx) / n < tol for x, y in pts[1:-1])
