"""Compose the SVG: pictograms, power links, signals, strategy bands, problem caption."""
from __future__ import annotations

import os
import textwrap
from pathlib import Path

from emr.kinds import control_kinds

from . import pictograms as pg
from . import style
from .errors import OutputPathError
from .layout import Box, Placement, _split, place
from .scene import MEASURE, STRATEGY_IN, STRATEGY_OUT, Scene, build_scene, resolve_graph
from .svg import Node, num

TITLE_H = 22.0
CAPTION_LINE = 13.0
STUB_LABEL_GAP = 3.0


def render_svg(graph, control=None) -> str:
    """Draw an EMR graph (and its control blocks and strategy) as one self-contained SVG.

    Parameters
    ----------
    graph : emr.Graph
        The graph; it need not be valid: faulty elements and links are marked red and
        the causality problems listed in a caption.
    control : object with a ``graph`` attribute, optional
        A derived control (``inversion.derive_control(graph)``): its ``graph`` — plant and
        control blocks — is drawn instead of ``graph``.

    Returns
    -------
    str
        SVG markup: no external reference, generic fonts, deterministic output.

    Raises
    ------
    diagrams.DiagramError
        ``graph`` is not a Graph, an element has no pictogram, Graphviz failed.
    diagrams.GraphvizNotFoundError
        Graphviz's ``dot`` program is missing.

    Examples
    --------
    >>> import diagrams, emr.examples
    >>> svg = diagrams.render_svg(emr.examples.ev_demo())
    >>> svg.startswith("<svg") and 'class="emr-source"' in svg
    True
    """
    g = resolve_graph(graph, control)
    scene = build_scene(g)
    placement = place(scene)
    return compose(scene, placement)


def write_svg(graph, path, control=None) -> Path:
    """Render (see `render_svg`) and write the SVG to ``path``, creating its folder; return the path.

    Raises
    ------
    diagrams.OutputPathError
        The file cannot be written (no permission, a directory, a file where a folder should be).
    """
    svg = render_svg(graph, control=control)
    target = Path(os.fspath(path))
    if target.is_dir():
        raise OutputPathError(str(target), "it is a directory")
    try:
        target.parent.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise OutputPathError(str(target), f"cannot create directory '{target.parent}': "
                                           f"{exc.strerror or exc}") from None
    try:
        target.write_text(svg, encoding="utf-8")
    except OSError as exc:
        raise OutputPathError(str(target), exc.strerror or str(exc)) from None
    return target


def compose(scene: Scene, pl: Placement) -> str:
    """The SVG markup of a placed scene."""
    content = Node("g", {"class": "emr-content"})
    boxes = pl.boxes
    pictos = scene.pictograms

    # strategy bands under everything placed
    bottom = max([b.y1 + pictos[n].bottom_h for n, b in boxes.items()] + [0.0])
    for eid, pts in pl.edges.items():
        if eid.startswith("S") and pts:
            bottom = max(bottom, max(y for _, y in pts))
    x_left = min([b.x0 for b in boxes.values()] + [0.0])
    x_right = max([b.x1 for b in boxes.values()] + [pl.width, 160.0])
    for u in scene.unlinked:  # dangling arrows stick out of the layout
        side, _ = _port_y(pictos[u.node], boxes[u.node], u.port)
        if side == "w":
            x_left = min(x_left, boxes[u.node].x0 - 36.0)
        else:
            x_right = max(x_right, boxes[u.node].x1 + 36.0)
    bands: dict[str, Box] = {}
    y = bottom + 18.0
    for name in scene.strategies:  # the reference bands first (`diagrams.scene.build_scene`)
        bands[name] = Box(x_left, y, x_right, y + style.STRATEGY_HEIGHT)
        y += style.STRATEGY_HEIGHT + 10.0
    content_bottom = y - 10.0 if scene.strategies else bottom
    legend = _legend(scene, x_left, content_bottom + 14.0, max(x_right - x_left, 360.0))
    if legend is not None:
        content_bottom = float(legend.attrs.pop("data-bottom"))

    links_g = content.add("g", {"class": "emr-links"})
    arrows: dict[tuple[str, str], list[tuple[float, float]]] = {}
    for ln in scene.links:
        links_g.add(_power_link(scene, pl, ln, arrows))
    for u in scene.unlinked:
        links_g.add(_unlinked(pictos[u.node], boxes[u.node], u.port))
    # a reference band lies under the signals: a strategy's signal that crosses it on its
    # way up stays in sight, and is not taken for one of the band's own
    if scene.references:
        refs_g = content.add("g", {"class": "emr-reference-bands"})
        for name in scene.strategies:
            if name in scene.references:
                refs_g.add(_band(name, bands[name], scene.strategy_faulty.get(name, False), reference=True))
    signals_g = content.add("g", {"class": "emr-signals"})
    taken = [Box(b.x0 - 2.0, b.y0 - 2.0, b.x1 + 2.0, b.y1 + 2.0) for b in boxes.values()]
    taken += _link_label_boxes(links_g)
    for sig in scene.signals:
        node = _signal(scene, pl, sig, bands, taken, arrows)
        if node is not None:
            signals_g.add(node)
    for st in scene.stubs:
        if st.node in boxes and (st.node, st.input) in pl.stubs:
            signals_g.add(_stub(pictos[st.node], boxes[st.node], pl.stubs[(st.node, st.input)], st))
    elements_g = content.add("g", {"class": "emr-elements"})
    for name, p in pictos.items():
        elements_g.add(pg.draw(p, boxes[name]))
    for name in scene.strategies:
        if name not in scene.references:
            elements_g.add(_band(name, bands[name], scene.strategy_faulty.get(name, False)))
    if legend is not None:
        content.add(legend)

    # frame: title on top, caption under the drawing
    width = max(x_right - x_left, 360.0) + 2 * style.MARGIN
    caption_lines = _caption_lines(scene.problems, width - 2 * style.MARGIN)
    height = style.MARGIN + TITLE_H + content_bottom + style.MARGIN + len(caption_lines) * CAPTION_LINE
    if caption_lines:
        height += 6.0
    root = Node("svg", {"xmlns": "http://www.w3.org/2000/svg", "version": "1.1", "class": "emr-diagram",
                        "data-graph": scene.name, "data-layout": f"graphviz {pl.engine}",
                        "width": num(width), "height": num(height),
                        "viewBox": f"0 0 {num(width)} {num(height)}", "font-family": style.FONT})
    root.add("title", text=f"EMR of {scene.name}")
    root.add("desc", text="Energetic Macroscopic Representation drawn by emr's diagrams package "
                          f"(layout: Graphviz dot {pl.engine}).")
    root.add("rect", {"class": "emr-background", "x": 0.0, "y": 0.0, "width": num(width), "height": num(height),
                      "fill": style.BACKGROUND})
    root.add("text", {"class": "emr-title", "x": style.MARGIN, "y": style.MARGIN + 10.0, "font-size": 12.0,
                      "font-weight": "bold", "fill": style.TEXT}, text=scene.name)
    content.attrs["transform"] = f"translate({num(style.MARGIN - x_left)},{num(style.MARGIN + TITLE_H)})"
    root.add(content)
    if caption_lines:
        cap = root.add("g", {"class": "emr-caption", "data-problems": str(len(scene.problems))})
        y0 = style.MARGIN + TITLE_H + content_bottom + 18.0
        for i, line in enumerate(caption_lines):
            cap.add("text", {"x": style.MARGIN, "y": y0 + i * CAPTION_LINE, "font-size": 10.0, "fill": style.FAULT,
                             "font-weight": "bold" if i == 0 else None}, text=line)
    return root.to_string()


def _caption_lines(problems: list[str], width: float) -> list[str]:
    if not problems:
        return []
    chars = max(40, int(width / (0.55 * 10.0)))
    lines = [f"{len(problems)} causality problem(s) — faulty elements and links are marked red:"]
    for p in problems:
        wrapped = textwrap.wrap(p, chars - 2) or [""]
        lines.append("• " + wrapped[0])
        lines += ["  " + w for w in wrapped[1:]]
    return lines


def _end(p, box: Box, side: str, pt: tuple[float, float]) -> tuple[float, float]:
    """Move an arrow end, across its port side, onto the pictogram's outline."""
    return pg.boundary(p.kind, box, side, pt[0] if side in "ns" else pt[1])


def _power_link(scene: Scene, pl: Placement, ln, arrows: dict) -> Node:
    """The two arrows of a power link and their labels; the arrows' polylines are kept in
    ``arrows[(eid, "action" | "reaction")]`` for measurements that start on them."""
    up, down = ln.link.up, ln.link.down
    pu, pd = scene.pictograms[up.element.name], scene.pictograms[down.element.name]
    bu, bd = pl.boxes[pu.name], pl.boxes[pd.name]
    colour = style.FAULT if ln.faulty else style.LINK
    g = Node("g", {"class": "emr-link", "data-link": f"{up}->{down}", "data-domain": str(ln.link.domain),
                   "data-action": ln.action_var, "data-reaction": ln.reaction_var,
                   "data-faulty": "true" if ln.faulty else None})
    g.add("title", text=f"{up} → {down}: action {ln.action_var}, reaction {ln.reaction_var}")
    route = list(pl.edges.get(ln.eid, []))
    if len(route) < 2:
        return g
    route = [_end(pu, bu, "e", route[0])] + route[1:-1] + [_end(pd, bd, "w", route[-1])]
    gap = style.LINK_GAP
    action = pg.offset(route, gap)
    reaction = list(reversed(pg.offset(route, -gap)))
    action = [_end(pu, bu, "e", action[0])] + action[1:-1] + [_end(pd, bd, "w", action[-1])]
    reaction = [_end(pd, bd, "w", reaction[0])] + reaction[1:-1] + [_end(pu, bu, "e", reaction[-1])]
    arrows[(ln.eid, "action")], arrows[(ln.eid, "reaction")] = action, reaction
    a = g.add("g", {"class": "emr-action", "data-variable": ln.action_var})
    for n in pg.arrow(action, colour):
        a.add(n)
    r = g.add("g", {"class": "emr-reaction", "data-variable": ln.reaction_var})
    for n in pg.arrow(reaction, colour):
        r.add(n)
    (mx, my), (tx, ty) = pg.midpoint(route)
    nx, ny = ty, -tx  # left of travel (up for a left-to-right link)
    d = gap + 7.0
    size = style.LABEL_SIZE
    g.add(pg.label(mx + nx * d, my + ny * d + size * 0.35, ln.action, colour=colour, cls="emr-label emr-action-label",
                   variable=ln.action_var))
    g.add(pg.label(mx - nx * d, my - ny * d + size * 0.35, ln.reaction, colour=colour,
                   cls="emr-label emr-reaction-label", variable=ln.reaction_var))
    return g


def _link_label_boxes(links_g: Node) -> list[Box]:
    """Boxes of the labels of the power links (text is centred on its x)."""
    out = []
    for link in links_g.children:
        for t in link.children:
            if t.tag == "text" and "data-variable" in t.attrs:
                size = float(t.attrs["font-size"])
                name = t.attrs["data-variable"].split(".", 1)[-1]
                w = pg.text_width(name, size)
                x, y = float(t.attrs["x"]), float(t.attrs["y"])
                out.append(Box(x - w / 2, y - size, x + w / 2, y + 3.0))
    return out


def _port_y(p, box: Box, port: str) -> tuple[str, float]:
    side_ports = p.left if port in p.left else p.right
    side = "w" if port in p.left else "e"
    hs = _split(p.height, len(side_ports))
    k = side_ports.index(port)
    return side, box.y0 + sum(hs[:k]) + hs[k] / 2


def _unlinked(p, box: Box, port: str) -> Node:
    side, y = _port_y(p, box, port)
    x, _ = pg.boundary(p.kind, box, side, y)
    sign = -1.0 if side == "w" else 1.0
    g = Node("g", {"class": "emr-unlinked", "data-port": f"{p.name}.{port}", "data-faulty": "true"})
    g.add("title", text=f"port '{p.name}.{port}' is not linked")
    for dy in (-style.LINK_GAP, style.LINK_GAP):
        g.add("line", {"x1": x, "y1": y + dy, "x2": x + sign * 22.0, "y2": y + dy, "stroke": style.FAULT,
                       "stroke-width": style.STROKE_WIDTH, "stroke-dasharray": "3 2"})
    g.add("text", {"x": x + sign * 28.0, "y": y + 4.0, "text-anchor": "end" if side == "w" else "start",
                   "font-size": 11.0, "font-weight": "bold", "fill": style.FAULT}, text="?")
    return g


def _signal(scene: Scene, pl: Placement, sig, bands: dict[str, Box], taken: list[Box],
            arrows: dict) -> Node | None:
    route = list(pl.edges.get(sig.eid, []))
    if len(route) < 2:
        return None
    pictos, boxes = scene.pictograms, pl.boxes
    if sig.src in pictos:
        side = pl.sides.get((sig.eid, "src"), "s")
        start = _end(pictos[sig.src], boxes[sig.src], side, route[0])
        route = [start] + route
        if side == "s" and pictos[sig.src].level == "model":
            route = _from_link(scene, pl, sig, route, arrows)
    if sig.dst in pictos:
        side = pl.sides.get((sig.eid, "dst"), "n")
        end = _end(pictos[sig.dst], boxes[sig.dst], side, route[-1])
        route = route + [end]
    if sig.kind == STRATEGY_IN and sig.strategy in bands:
        route.append((route[-1][0], bands[sig.strategy].y0))
    elif sig.kind == STRATEGY_OUT and sig.strategy in bands:
        route.insert(0, (route[0][0], bands[sig.strategy].y0))
    colour = style.FAULT if sig.faulty else style.LINK
    dashed = sig.kind == MEASURE or (sig.kind == STRATEGY_IN and sig.src in pictos
                                     and pictos[sig.src].level == "model")
    g = Node("g", {"class": "emr-signal", "data-kind": sig.kind, "data-source": sig.source,
                   "data-target": sig.target, "data-faulty": "true" if sig.faulty else None})
    g.add("title", text=f"{sig.target} ← {sig.source}")
    for n in pg.arrow(route, colour, dashed=dashed, width=1.1):
        g.add(n)
    g.add(_signal_label(route, sig.label, colour, sig.source, taken))
    return g


def _from_link(scene: Scene, pl: Placement, sig, route, arrows: dict):
    """Start a measurement of a link variable on the arrow that carries it, as EMR draws
    it: straight down from the arrow's middle to where the routed signal passes under the
    elements.  A state measured on its own accumulation stays on the element."""
    el = scene.pictograms[sig.src].element
    local = sig.source.split(".", 1)[1]
    if el.kind == "accumulation" and local in el.states:
        return route
    for ln in scene.links:
        ends = [(ref, ref is ln.link.up) for ref in (ln.link.up, ln.link.down) if ref.element is el]
        for ref, is_up in ends:
            port = ref.spec
            if local not in (port.effort, port.flow):
                continue
            imposed_here = port.imposed == local
            part = "action" if imposed_here == is_up else "reaction"
            carrier = arrows.get((ln.eid, part))
            if not carrier:
                return route
            (mx, my), _ = pg.midpoint(carrier)
            other = ln.link.down if is_up else ln.link.up
            below = max(pl.boxes[el.name].y1, pl.boxes[other.element.name].y1) + 8.0
            # join the routed signal where it passes closest under the arrow's middle,
            # preferring a point straight under it (a vertical drop) to a sideways step back
            under = [(abs(x - mx) + 0.5 * (y - below), k) for k, (x, y) in enumerate(route) if y >= below]
            if not under:
                return route
            cost, k = min(under)
            if cost > 120.0:
                return route
            return [(mx, my), (mx, below)] + route[k:]
    return route


#: where along a signal its label is tried, in order (fractions of its length)
_LABEL_AT = (0.5, 0.4, 0.6, 0.3, 0.7, 0.2, 0.8, 0.12, 0.88)


def _signal_label(route, name: str, colour: str, variable: str, taken: list[Box]) -> Node:
    """The label of a signal, at the first place along it that overlaps no pictogram and
    no label already placed (halfway if every place does)."""
    size = 8.0
    w = pg.text_width(name, size)
    choice = None
    for f in _LABEL_AT:
        (mx, my), (tx, ty) = pg.midpoint(route, f)
        if abs(ty) >= abs(tx):
            spot = (mx + 4.0, my + 3.0, "start", Box(mx + 3.0, my + 3.0 - size, mx + 5.0 + w, my + 5.0))
        else:
            spot = (mx, my - 4.0, "middle", Box(mx - w / 2 - 1.0, my - 4.0 - size, mx + w / 2 + 1.0, my - 2.0))
        if choice is None:
            choice = spot
        if not any(_overlap(spot[3], b) for b in taken):
            choice = spot
            break
    x, y, anchor, box = choice
    taken.append(box)
    return pg.label(x, y, name, anchor=anchor, size=size, colour=colour, variable=variable)


def _overlap(a: Box, b: Box) -> bool:
    return a.x0 < b.x1 and b.x0 < a.x1 and a.y0 < b.y1 and b.y0 < a.y1


def _stub(p, box: Box, x: float, st) -> Node:
    colour = style.FAULT if st.faulty else style.LINK
    _, y_end = pg.boundary(p.kind, box, "s", x)
    y_start = box.y1 + style.STUB - 1.0
    g = Node("g", {"class": "emr-input", "data-input": f"{p.name}.{st.input}",
                   "data-faulty": "true" if st.faulty else None})
    g.add("title", text=f"input '{p.name}.{st.input}'" + (f" reads '{st.label}', which does not exist"
                                                           if st.faulty else ""))
    for n in pg.arrow([(x, y_start), (x, y_end)], colour, width=1.2):
        g.add(n)
    text = st.label if not st.faulty else f"? {st.label}"
    g.add(pg.label(x + STUB_LABEL_GAP, y_start - 2.0, text, anchor="start", size=8.0, colour=colour,
                   variable=f"{p.name}.{st.input}"))
    return g


def _band(name: str, box: Box, faulty: bool, reference: bool = False) -> Node:
    """A strategy band (dark blue), or a reference band (pale, labelled as the objectives' references)."""
    cls, fill, ink = (("emr-reference", style.REFERENCE_FILL, style.REFERENCE_TEXT) if reference else
                      ("emr-strategy", style.STRATEGY_FILL, style.STRATEGY_TEXT))
    g = Node("g", {"class": cls, "data-element": name, "data-faulty": "true" if faulty else None})
    g.add("title", text=f"{name} (references of the objectives, given at run time)" if reference
          else f"{name} (strategy)")
    g.add("rect", {"x": box.x0, "y": box.y0, "width": box.w, "height": box.h, "fill": fill,
                   "stroke": style.FAULT if faulty else style.CONTROL_STROKE, "stroke-width": style.STROKE_WIDTH})
    g.add("text", {"x": box.cx, "y": box.cy + 4.0, "text-anchor": "middle", "font-size": 11.0,
                   "font-weight": "bold", "fill": ink}, text=f"{name}: references" if reference else name)
    return g


def _legend(scene: Scene, x0: float, y0: float, width: float) -> Node | None:
    """The legend of the control level: one sample and name per control kind and band drawn
    (None without control); rows wrap at ``width``; ``data-bottom`` is where it ends."""
    drawn = {p.kind for p in scene.pictograms.values() if p.level == "control"}
    bands = {"reference" if n in scene.references else "strategy" for n in scene.strategies}
    # the kinds in the order their layers registered them, then those no layer registered, then the bands
    order = [k.name for k in control_kinds() if k.name in drawn]
    kinds = order + sorted(drawn - set(order)) + [b for b in ("reference", "strategy") if b in bands]
    if not kinds:
        return None
    g = Node("g", {"class": "emr-legend"})
    x, y = x0, y0
    for kind in kinds:
        text = style.REFERENCE_LABEL if kind == "reference" else style.control_style(kind).label
        w = 26.0 + 6.0 + pg.text_width(text, 9.0) + 16.0
        if x > x0 and x + w > x0 + width:
            x, y = x0, y + style.LEGEND_ROW
        e = g.add("g", {"class": "emr-legend-entry", "data-kind": kind})
        e.add(pg.swatch(kind, Box(x, y, x + 26.0, y + 11.0)))
        e.add("text", {"x": x + 32.0, "y": y + 9.0, "font-size": 9.0, "fill": style.TEXT}, text=text)
        x += w
    g.attrs["data-bottom"] = num(y + 11.0)
    return g
