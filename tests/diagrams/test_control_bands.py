"""A derived control's diagram: the reference and strategy bands told apart, and a legend."""
from __future__ import annotations

import re

import pytest

import diagrams
from diagrams import style
from emr.examples import ev_demo
from inversion import derive_control
from inversion.examples import ev_two_source
from inversion.kinds import ESTIMATOR_FILL

SVG = "{http://www.w3.org/2000/svg}"


@pytest.fixture(scope="module")
def two_source_root():
    import xml.etree.ElementTree as ET

    return ET.fromstring(diagrams.render_svg(derive_control(ev_two_source()).graph))


def _groups(root, cls):
    return [g for g in root.iter(f"{SVG}g") if g.get("class") == cls]


def _rect(g):
    r = g.find(f"{SVG}rect")
    x, y, w, h = (float(r.get(k)) for k in ("x", "y", "width", "height"))
    return x, y, x + w, y + h


def _polyline(path_d: str):
    nums = [float(v) for v in re.findall(r"-?\d+(?:\.\d+)?", path_d)]
    return list(zip(nums[0::2], nums[1::2]))


def _crosses(p, q, box) -> bool:
    """Whether the segment p–q enters the open rectangle ``box`` (Liang–Barsky clipping)."""
    x0, y0, x1, y1 = box
    t0, t1 = 0.0, 1.0
    dx, dy = q[0] - p[0], q[1] - p[1]
    for d, lo, hi, s in ((dx, x0, x1, p[0]), (dy, y0, y1, p[1])):
        if d == 0.0:
            if not lo < s < hi:
                return False
            continue
        a, b = (lo - s) / d, (hi - s) / d
        t0, t1 = max(t0, min(a, b)), min(t1, max(a, b))
    return t1 - t0 > 1e-9


def test_reference_and_strategy_bands_differ(two_source_root):
    (ref,) = _groups(two_source_root, "emr-reference")
    (ems,) = _groups(two_source_root, "emr-strategy")
    assert ref.get("data-element") == "ref" and ems.get("data-element") == "ems"
    ref_fill, ems_fill = (g.find(f"{SVG}rect").get("fill") for g in (ref, ems))
    assert (ref_fill, ems_fill) == (style.REFERENCE_FILL, style.STRATEGY_FILL) and ref_fill != ems_fill
    ref_text, ems_text = (g.find(f"{SVG}text") for g in (ref, ems))
    assert (ref_text.text, ems_text.text) == ("ref: references", "ems")
    assert ref_text.get("fill") == style.REFERENCE_TEXT != ems_text.get("fill")
    # the reference band is the upper one, nearest the control blocks
    assert _rect(ref)[3] < _rect(ems)[1]


def test_no_reference_wire_runs_through_the_strategy_band(two_source_root):
    (ems,) = _groups(two_source_root, "emr-strategy")
    (ref,) = _groups(two_source_root, "emr-reference")
    band = _rect(ems)
    wires = [s for s in _groups(two_source_root, "emr-signal") if s.get("data-source", "").startswith("ref.")]
    assert {s.get("data-target") for s in wires} >= {"ctl_chassis.ref"}
    for s in wires:
        pts = _polyline(s.find(f"{SVG}path").get("d"))
        assert pts[0][1] == _rect(ref)[1]  # leaves the reference band's top edge
        assert not any(_crosses(p, q, band) for p, q in zip(pts, pts[1:])), s.get("data-target")
    # the strategy's own signals do reach its band, over the reference band (drawn under the signals)
    out = [s for s in _groups(two_source_root, "emr-signal") if s.get("data-source", "").startswith("ems.")]
    assert out and all(_polyline(s.find(f"{SVG}path").get("d"))[0][1] == band[1] for s in out)
    order = [g.get("class") for g in two_source_root.iter(f"{SVG}g")]
    assert order.index("emr-reference-bands") < order.index("emr-signals") < order.index("emr-strategy")


def test_legend_names_every_control_kind_drawn(two_source_root):
    (legend,) = _groups(two_source_root, "emr-legend")
    entries = {g.get("data-kind"): g for g in _groups(legend, "emr-legend-entry")}
    assert list(entries) == ["inversion-direct", "inversion-controller", "inversion-distribution", "estimator",
                             "reference", "strategy"]
    texts = {k: g.find(f"{SVG}text").text for k, g in entries.items()}
    assert texts["estimator"] == "estimator" and texts["reference"] == "references (objectives)"
    assert texts["strategy"] == "strategy"
    est = entries["estimator"].find(f".//{SVG}polygon")
    assert est.get("fill") == ESTIMATOR_FILL
    assert entries["reference"].find(f"{SVG}rect").get("fill") == style.REFERENCE_FILL
    assert entries["strategy"].find(f"{SVG}rect").get("fill") == style.STRATEGY_FILL
    # under the bands, inside the drawing
    (ems,) = _groups(two_source_root, "emr-strategy")
    ys = [float(g.find(f"{SVG}text").get("y")) for g in entries.values()]
    assert min(ys) > _rect(ems)[3]
    assert max(ys) + 16.0 < float(two_source_root.get("height"))


def test_legend_only_where_there_is_control(parse, groups):
    assert not groups(parse(diagrams.render_svg(ev_demo())), "emr-legend")
    root = parse(diagrams.render_svg(derive_control(ev_demo(), {"chassis.v": 15.0}, ["chop.m"]).graph))
    (legend,) = groups(root, "emr-legend")
    kinds = [g.get("data-kind") for g in groups(legend, "emr-legend-entry")]
    assert "reference" in kinds and "strategy" not in kinds and "estimator" in kinds
    assert len(groups(root, "emr-reference")) == 1 and not groups(root, "emr-strategy")
