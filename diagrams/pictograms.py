"""The EMR pictograms, drawn exactly in SVG inside the box Graphviz reserved for them.

=======================  ==================================================
kind                     pictogram
=======================  ==================================================
source                   green oval
accumulation             orange rectangle crossed by an oblique bar
conversion-mono          orange square
conversion-multi         orange circle
coupling-mono            two overlapped orange squares
coupling-multi           two overlapped orange circles
=======================  ==================================================

A control block is drawn as its kind's layer registered it (`emr.kinds`: shape,
colours, legend label), e.g. the kinds `inversion` declares (`inversion.kinds`):

=======================  ==================================================
shape                    pictogram
=======================  ==================================================
parallelogram            light-blue parallelogram (a direct inversion; the
                         estimator purple)
barred-parallelogram     light-blue parallelogram crossed by an oblique bar
                         (a controller)
pair                     two overlapped light-blue parallelograms (a distribution)
mirrored-pair            the same, mirrored (a weighting)
band                     dark-blue band (a strategy, drawn by `diagrams.render`);
                         a block that only passes on run-time references is a
                         pale blue *reference* band, nearest the control blocks
=======================  ==================================================

A kind no layer registered is drawn as the generic light-blue parallelogram, and
`diagrams.scene.kind_of` warns (`diagrams.errors.UnknownKindWarning`).

A diagram with control ends with a legend: one sample per control kind and band drawn.

Each pictogram is one ``<g class="emr-KIND" data-element="NAME">``.
"""
from __future__ import annotations

import math

from . import style
from .layout import Box
from .svg import Node, path_d, points

_GREEK = {"alpha": "α", "beta": "β", "gamma": "γ", "delta": "δ", "eta": "η", "theta": "θ", "kappa": "κ",
          "lambda": "λ", "mu": "μ", "rho": "ρ", "sigma": "σ", "tau": "τ", "phi": "φ", "omega": "ω",
          "Omega": "Ω", "Delta": "Δ"}


def outlines(kind: str, b: Box) -> list[list[tuple[float, float]]]:
    """Outline polygons of a pictogram (ellipses approximated), used to end arrows on it."""
    x0, y0, x1, y1, w, h = b.x0, b.y0, b.x1, b.y1, b.w, b.h
    if kind == "source":
        return [_ellipse(b.cx, b.cy, w / 2, h / 2)]
    if kind == "conversion-multi":
        r = min(w, h) / 2
        return [_ellipse(b.cx, b.cy, r, r)]
    if kind in ("accumulation", "conversion-mono"):
        return [_rect(x0, y0, x1, y1)]
    if kind == "coupling-mono":
        (a, c) = _pair(b)
        return [_rect(*a), _rect(*c)]
    if kind == "coupling-multi":
        (a, c) = _pair(b)
        return [_ellipse((a[0] + a[2]) / 2, (a[1] + a[3]) / 2, (a[2] - a[0]) / 2, (a[3] - a[1]) / 2),
                _ellipse((c[0] + c[2]) / 2, (c[1] + c[3]) / 2, (c[2] - c[0]) / 2, (c[3] - c[1]) / 2)]
    shape = _shape(kind)
    if shape in ("pair", "mirrored-pair"):
        back, front = _pair(b, mirrored=shape == "mirrored-pair", fx=0.86, fy=0.78)
        return [_parallelogram(*back), _parallelogram(*front)]
    return [_parallelogram(x0, y0, x1, y1)]


def boundary(kind: str, b: Box, side: str, at: float) -> tuple[float, float]:
    """Point of the pictogram's outline met coming from ``side`` (n, s, w, e) along the
    vertical (n, s) or horizontal (w, e) line at coordinate ``at``; the box side if none."""
    hits: list[float] = []
    vertical = side in "ns"
    for poly in outlines(kind, b):
        for (xa, ya), (xb, yb) in zip(poly, poly[1:] + poly[:1]):
            u0, v0, u1, v1 = (xa, ya, xb, yb) if vertical else (ya, xa, yb, xb)
            if (u0 - at) * (u1 - at) <= 0 and u0 != u1:
                hits.append(v0 + (at - u0) / (u1 - u0) * (v1 - v0))
    if vertical:
        if not hits:
            return at, (b.y0 if side == "n" else b.y1)
        return at, (min(hits) if side == "n" else max(hits))
    if not hits:
        return (b.x0 if side == "w" else b.x1), at
    return (min(hits) if side == "w" else max(hits)), at


def draw(p, b: Box) -> Node:
    """The ``<g>`` of one pictogram (``p`` is a `diagrams.scene.Pictogram`)."""
    kind = p.kind
    form = getattr(p.element, "form", "default")
    g = Node("g", {"class": f"emr-{kind}", "data-element": p.name,
                   "data-faulty": "true" if p.faulty else None,
                   "data-form": form if form != "default" else None})
    # a conversion turned round by its neighbours says so: its arrows follow that form
    g.add("title", text=f"{p.name} ({type(p.element).__name__}, {kind}"
          + (f", {form} form: {p.element.causal_forms()[form].summary()}" if form != "default" else "") + ")")
    fill, stroke = _colours(kind)
    sw = style.STROKE_WIDTH
    paint = {"fill": fill, "stroke": stroke, "stroke-width": sw}
    x0, y0, x1, y1, w, h = b.x0, b.y0, b.x1, b.y1, b.w, b.h
    text_at = (b.cx, b.cy)
    if kind == "source":
        g.add("ellipse", {"cx": b.cx, "cy": b.cy, "rx": w / 2, "ry": h / 2, **paint})
    elif kind == "accumulation":
        g.add("rect", {"x": x0, "y": y0, "width": w, "height": h, **paint})
        g.add("line", {"x1": x0, "y1": y1, "x2": x1, "y2": y0, "stroke": stroke, "stroke-width": sw})
    elif kind == "conversion-mono":
        g.add("rect", {"x": x0, "y": y0, "width": w, "height": h, **paint})
    elif kind == "conversion-multi":
        g.add("circle", {"cx": b.cx, "cy": b.cy, "r": min(w, h) / 2, **paint})
    elif kind == "coupling-mono":
        for (a0, b0, a1, b1) in _pair(b):
            g.add("rect", {"x": a0, "y": b0, "width": a1 - a0, "height": b1 - b0, **paint})
        text_at = _front_centre(b)
    elif kind == "coupling-multi":
        for (a0, b0, a1, b1) in _pair(b):
            g.add("ellipse", {"cx": (a0 + a1) / 2, "cy": (b0 + b1) / 2, "rx": (a1 - a0) / 2, "ry": (b1 - b0) / 2,
                              **paint})
        text_at = _front_centre(b)
    elif _shape(kind) in ("pair", "mirrored-pair"):
        pair = _pair(b, mirrored=_shape(kind) == "mirrored-pair", fx=0.86, fy=0.78)
        for box in pair:
            g.add("polygon", {"points": points(_parallelogram(*box)), **paint})
        f = pair[1]
        text_at = ((f[0] + f[2]) / 2, (f[1] + f[3]) / 2)
    else:  # a control kind drawn as a parallelogram, barred for a controller
        g.add("polygon", {"points": points(_parallelogram(x0, y0, x1, y1)), **paint})
        if _shape(kind) == "barred-parallelogram":
            g.add("line", {"x1": x0, "y1": y1, "x2": x1, "y2": y0, "stroke": stroke, "stroke-width": sw})
    room = (min(w, h) * 0.8 if kind in ("conversion-multi", "conversion-mono") else
            w * 0.62 if kind != "accumulation" else w * 0.8)
    size = fit_font(p.name, room)
    # a halo of the fill colour keeps the name legible over the oblique bar
    g.add("text", {"x": text_at[0], "y": text_at[1] + size * 0.35, "text-anchor": "middle",
                   "font-size": size, "fill": style.FAULT if p.faulty else style.TEXT, "stroke": fill,
                   "stroke-width": 3.0, "paint-order": "stroke", "stroke-linejoin": "round"}, text=p.name)
    if p.faulty:
        g.add("rect", {"class": "emr-fault", "x": x0 - 4, "y": y0 - 4, "width": w + 8, "height": h + 8,
                       "fill": "none", "stroke": style.FAULT, "stroke-width": 2.0, "stroke-dasharray": "5 3"})
    return g


def swatch(kind: str, b: Box) -> Node:
    """The shape of a control pictogram (``kind``) or band (``"strategy"``, ``"reference"``) without
    its name, in ``b``: a legend's sample."""
    if kind in ("strategy", "reference"):
        fill = style.STRATEGY_FILL if kind == "strategy" else style.REFERENCE_FILL
        return Node("rect", {"x": b.x0, "y": b.y0, "width": b.w, "height": b.h, "fill": fill,
                             "stroke": style.CONTROL_STROKE, "stroke-width": 1.0})
    fill, stroke = _colours(kind)
    g = Node("g")
    paint = {"fill": fill, "stroke": stroke, "stroke-width": 1.0}
    shape = _shape(kind)
    if shape in ("pair", "mirrored-pair"):
        for box in _pair(b, mirrored=shape == "mirrored-pair", fx=0.86, fy=0.78):
            g.add("polygon", {"points": points(_parallelogram(*box)), **paint})
    else:
        g.add("polygon", {"points": points(_parallelogram(b.x0, b.y0, b.x1, b.y1)), **paint})
        if shape == "barred-parallelogram":
            g.add("line", {"x1": b.x0, "y1": b.y1, "x2": b.x1, "y2": b.y0, "stroke": stroke, "stroke-width": 1.0})
    return g


def fit_font(text: str, room: float) -> float:
    """Font size at which ``text`` fits in ``room`` user units (at most `style.FONT_SIZE`)."""
    need = 0.58 * max(len(text), 1)
    return round(max(style.MIN_FONT_SIZE, min(style.FONT_SIZE, room / need)), 1)


def label(x: float, y: float, name: str, *, anchor: str = "middle", size: float = style.LABEL_SIZE,
          colour: str = style.LINK, cls: str = "emr-label", variable: str | None = None) -> Node:
    """A variable name as ``<text>``, its first ``_`` part as main symbol and the rest as subscript.

    Greek names (``omega``) become letters; qualified names (with a dot) are written as
    they are; ``data-variable`` keeps the raw name.
    """
    t = Node("text", {"class": cls, "x": x, "y": y, "text-anchor": anchor, "font-size": size, "fill": colour,
                      "data-variable": variable or name})
    if "." in name or " " in name:  # a qualified name or a message: written as it is
        t.text = name
        return t
    main, _, sub = name.partition("_")
    t.text = _GREEK.get(main, main)
    if sub:
        t.add("tspan", {"dy": size * 0.3, "font-size": round(size * 0.75, 1)},
              text=",".join(_GREEK.get(s, s) for s in sub.split("_")))
    return t


def arrow(pts: list[tuple[float, float]], colour: str, *, dashed: bool = False, head: bool = True,
          width: float = style.STROKE_WIDTH) -> list[Node]:
    """A polyline ending in a filled triangular head at its last point."""
    pts = _dedupe(pts)
    if len(pts) < 2:
        return []
    nodes = []
    body = _trim_end(pts, style.ARROW_LENGTH * 0.8) if head else pts
    nodes.append(Node("path", {"d": path_d(body), "fill": "none", "stroke": colour, "stroke-width": width,
                               "stroke-dasharray": "4 3" if dashed else None}))
    if head:
        (xa, ya), (xb, yb) = _last_direction(pts)
        dx, dy = xb - xa, yb - ya
        n = math.hypot(dx, dy) or 1.0
        ux, uy = dx / n, dy / n
        L, W = style.ARROW_LENGTH, style.ARROW_HALF_WIDTH
        bx, by = xb - ux * L, yb - uy * L
        tri = [(xb, yb), (bx - uy * W, by + ux * W), (bx + uy * W, by - ux * W)]
        nodes.append(Node("polygon", {"points": points(tri), "fill": colour}))
    return nodes


def offset(pts: list[tuple[float, float]], d: float) -> list[tuple[float, float]]:
    """The polyline moved ``d`` to the left of its direction of travel (y down: left is up
    for a left-to-right line)."""
    pts = _dedupe(pts)
    out = []
    for i, (x, y) in enumerate(pts):
        xa, ya = pts[max(i - 1, 0)]
        xb, yb = pts[min(i + 1, len(pts) - 1)]
        tx, ty = xb - xa, yb - ya
        n = math.hypot(tx, ty) or 1.0
        out.append((x + ty / n * d, y - tx / n * d))
    return out


def midpoint(pts: list[tuple[float, float]], fraction: float = 0.5
             ) -> tuple[tuple[float, float], tuple[float, float]]:
    """Point at ``fraction`` of the polyline's length (halfway by default) and the unit
    tangent there."""
    pts = _dedupe(pts)
    segs = [math.hypot(x1 - x0, y1 - y0) for (x0, y0), (x1, y1) in zip(pts, pts[1:])]
    half = sum(segs) * fraction
    for ((x0, y0), (x1, y1)), s in zip(zip(pts, pts[1:]), segs):
        if half <= s and s > 0:
            t = half / s
            return (x0 + t * (x1 - x0), y0 + t * (y1 - y0)), ((x1 - x0) / s, (y1 - y0) / s)
        half -= s
    return pts[-1], (1.0, 0.0)


def text_width(name: str, size: float) -> float:
    """Approximate width of a label drawn by `label` (subscript included)."""
    main, _, sub = name.partition("_")
    return 0.6 * size * (len(main) + 0.75 * len(sub))


def _colours(kind: str) -> tuple[str, str]:
    if kind == "source":
        return style.SOURCE_FILL, style.SOURCE_STROKE
    if kind in style.MODEL_KINDS:
        return style.MODEL_FILL, style.MODEL_STROKE
    drawn = style.control_style(kind)
    return drawn.fill or style.CONTROL_FILL, drawn.stroke or style.CONTROL_STROKE


def _shape(kind: str) -> str | None:
    """The shape of a control kind (`emr.kinds.SHAPES`); None for a power-level kind."""
    return None if kind in style.MODEL_KINDS else style.control_style(kind).shape


def _pair(b: Box, mirrored: bool = False, fx: float = 0.78, fy: float = 0.85):
    """Boxes of two overlapped shapes: the back one up left, the front one down right
    (up right when mirrored)."""
    w, h = b.w * fx, b.h * fy
    if mirrored:
        return (b.x0, b.y1 - h, b.x0 + w, b.y1), (b.x1 - w, b.y0, b.x1, b.y0 + h)
    return (b.x0, b.y0, b.x0 + w, b.y0 + h), (b.x1 - w, b.y1 - h, b.x1, b.y1)


def _front_centre(b: Box) -> tuple[float, float]:
    f = _pair(b)[1]
    return (f[0] + f[2]) / 2, (f[1] + f[3]) / 2


def _rect(x0, y0, x1, y1):
    return [(x0, y0), (x1, y0), (x1, y1), (x0, y1)]


def _parallelogram(x0, y0, x1, y1):
    k = min(style.SKEW, (x1 - x0) / 4)
    return [(x0 + k, y0), (x1, y0), (x1 - k, y1), (x0, y1)]


def _ellipse(cx, cy, rx, ry, n: int = 72):
    return [(cx + rx * math.cos(2 * math.pi * i / n), cy + ry * math.sin(2 * math.pi * i / n)) for i in range(n)]


def _dedupe(pts):
    out = []
    for p in pts:
        if not out or math.hypot(p[0] - out[-1][0], p[1] - out[-1][1]) > 1e-6:
            out.append(p)
    return out


def _last_direction(pts):
    # direction over the last few units, so that a tiny final segment does not tilt the head
    xb, yb = pts[-1]
    for xa, ya in reversed(pts[:-1]):
        if math.hypot(xb - xa, yb - ya) >= 3.0:
            return (xa, ya), (xb, yb)
    return pts[-2], pts[-1]


def _trim_end(pts, length):
    out = list(pts)
    while len(out) >= 2:
        (xa, ya), (xb, yb) = out[-2], out[-1]
        s = math.hypot(xb - xa, yb - ya)
        if s > length:
            t = (s - length) / s
            out[-1] = (xa + t * (xb - xa), ya + t * (yb - ya))
            return out
        length -= s
        out.pop()
    return out
