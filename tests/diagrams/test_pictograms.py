"""Every EMR pictogram, its palette and count; link groups and labels; the EMR layout."""
from __future__ import annotations

from collections import Counter

import pytest

import diagrams
from diagrams import style
from emr import ControlBlock
from emr.examples import ev_demo

SVG = "{http://www.w3.org/2000/svg}"

#: kind → (shape tag, number of such shapes, fill, stroke)
SHAPES = {
    "source": ("ellipse", 1, "#66FF99", "#009900"),
    "accumulation": ("rect", 1, "#FFCC66", "#FF0000"),
    "conversion-mono": ("rect", 1, "#FFCC66", "#FF0000"),
    "conversion-multi": ("circle", 1, "#FFCC66", "#FF0000"),
    "coupling-mono": ("rect", 2, "#FFCC66", "#FF0000"),
    "coupling-multi": ("ellipse", 2, "#FFCC66", "#FF0000"),
    "inversion-direct": ("polygon", 1, "#BFEFFF", "#2B3C90"),
    "inversion-controller": ("polygon", 1, "#BFEFFF", "#2B3C90"),
    "inversion-distribution": ("polygon", 2, "#BFEFFF", "#2B3C90"),
    "inversion-weighting": ("polygon", 2, "#BFEFFF", "#2B3C90"),
    "estimator": ("polygon", 1, "#F165FF", "#2B3C90"),
}
#: kinds crossed by the oblique bar
BARRED = {"accumulation", "inversion-controller"}


def _tag(el):
    return el.tag.replace(SVG, "")


@pytest.fixture
def kinds_root(kinds, parse):
    return parse(diagrams.render_svg(kinds))


def test_every_kind_is_drawn_once_per_element(kinds, kinds_root, kinds_count, groups):
    drawn = Counter()
    for g in kinds_root.iter(f"{SVG}g"):
        cls = g.get("class", "")
        if cls.startswith("emr-") and cls[4:] in style.known_kinds():
            drawn[cls[4:]] += 1
    assert dict(drawn) == kinds_count
    assert set(drawn) <= set(diagrams.known_kinds())   # every kind of the fixture has its own pictogram
    names = {g.get("data-element") for k in diagrams.known_kinds() for g in groups(kinds_root, f"emr-{k}")}
    assert names == set(kinds.elements)


@pytest.mark.parametrize("kind", sorted(SHAPES))
def test_pictogram_shapes_and_palette(kind, kinds_root, groups):
    tag, count, fill, stroke = SHAPES[kind]
    found = groups(kinds_root, f"emr-{kind}")
    assert found
    for g in found:
        shapes = [c for c in g if _tag(c) == tag]
        assert len(shapes) == count, g.get("data-element")
        assert {s.get("fill") for s in shapes} == {fill}
        assert {s.get("stroke") for s in shapes} == {stroke}
        bars = [c for c in g if _tag(c) == "line"]
        assert len(bars) == (1 if kind in BARRED else 0)
        texts = [c for c in g if _tag(c) == "text"]
        assert [t.text for t in texts] == [g.get("data-element")]


def test_conversion_mono_is_a_square(kinds_root, groups):
    for g in groups(kinds_root, "emr-conversion-mono"):
        rect = next(c for c in g if _tag(c) == "rect")
        assert rect.get("width") == rect.get("height")


def test_strategy_is_a_dark_blue_band_under_everything(kinds, kinds_root, groups, centre):
    (band,) = groups(kinds_root, "emr-strategy")
    assert band.get("data-element") == "ems"
    rect = next(c for c in band if _tag(c) == "rect")
    text = next(c for c in band if _tag(c) == "text")
    assert rect.get("fill") == "#006AFF" and text.get("fill") == "#FFFFFF" and text.text == "ems"
    band_top = float(rect.get("y"))
    lowest = max(centre(g)[1] for k in diagrams.known_kinds() if k != "strategy" for g in groups(kinds_root, f"emr-{k}"))
    assert band_top > lowest
    widths = [2 * float(r.get("rx")) for g in groups(kinds_root, "emr-source") for r in g if _tag(r) == "ellipse"]
    assert float(rect.get("width")) > 10 * max(widths)


def test_links_are_grouped_with_action_and_reaction(parse, groups):
    g = ev_demo()
    root = parse(diagrams.render_svg(g))
    links = groups(root, "emr-link")
    assert len(links) == len(g.links) == 7
    for grp, ln in zip(links, g.links):
        assert grp.get("data-link") == f"{ln.up}->{ln.down}"
        for part in ("emr-action", "emr-reaction"):
            (arrow,) = [c for c in grp if c.get("class") == part]
            assert [_tag(c) for c in arrow] == ["path", "polygon"]
            assert {c.get("stroke") or c.get("fill") for c in arrow} == {"#2B3C90"}


def test_action_points_downstream_and_reaction_back(parse, groups):
    root = parse(diagrams.render_svg(ev_demo()))
    for grp in groups(root, "emr-link"):
        for part, sign in (("emr-action", 1), ("emr-reaction", -1)):
            arrow = next(c for c in grp if c.get("class") == part)
            tip = [tuple(map(float, p.split(","))) for p in arrow[1].get("points").split()]
            start = arrow[0].get("d").split()[0]
            x_start = float(start[1:])
            assert sign * (tip[0][0] - x_start) > 0, grp.get("data-link")


def test_link_labels_are_the_variable_names(parse, groups):
    root = parse(diagrams.render_svg(ev_demo()))
    labels = {}
    for grp in groups(root, "emr-link"):
        for t in grp.iter(f"{SVG}text"):
            labels[(grp.get("data-link"), t.get("class"))] = ("".join(t.itertext()), t.get("data-variable"))
    assert labels[("bat.out->L.in", "emr-label emr-action-label")] == ("u", "bat.u")
    assert labels[("bat.out->L.in", "emr-label emr-reaction-label")] == ("i", "L.i")
    assert labels[("L.out->chop.in", "emr-label emr-reaction-label")] == ("uh", "chop.u_h")
    assert labels[("mot.out->gear.in", "emr-label emr-reaction-label")] == ("ωin", "gear.omega_in")
    assert labels[("chassis.out->road.in", "emr-label emr-action-label")] == ("v", "chassis.v")
    assert len(labels) == 14


def test_unfed_tuning_input_is_a_vertical_arrow_into_the_conversion(parse, groups, centre):
    root = parse(diagrams.render_svg(ev_demo()))
    (stub,) = [g for g in groups(root, "emr-input") if g.get("data-input") == "chop.m"]
    d = stub.find(f"{SVG}path").get("d").split()
    (x0, y0), (x1, y1) = [tuple(map(float, (a[1:], b))) for a, b in zip(d[0::2], d[1::2])]
    assert x0 == x1 and y1 < y0  # vertical, pointing up
    chop = next(g for g in groups(root, "emr-conversion-mono") if g.get("data-element") == "chop")
    cx, cy = centre(chop)
    assert abs(x0 - cx) < 1.0
    assert "".join(stub.find(f"{SVG}text").itertext()) == "m"


def test_energy_chain_runs_left_to_right_with_stacked_branches(hybrid, parse, groups, centre):
    root = parse(diagrams.render_svg(hybrid))
    at = {g.get("data-element"): centre(g) for k in diagrams.known_kinds() for g in groups(root, f"emr-{k}")
          if k != "strategy"}
    chain = ["src2", "L2", "chop2", "bus", "mot", "gear", "wheel", "chassis", "road"]
    xs = [at[n][0] for n in chain]
    assert xs == sorted(xs) and len(set(xs)) == len(xs)
    for stage in ("src", "L", "chop"):
        col = [at[f"{stage}{k}"] for k in (1, 2, 3)]
        assert max(x for x, _ in col) - min(x for x, _ in col) < 1.0  # same column
        assert col[0][1] < col[1][1] < col[2][1]  # stacked in port order


def test_each_control_block_stands_under_what_it_inverts(hybrid, parse, groups, centre):
    root = parse(diagrams.render_svg(hybrid))
    at = {g.get("data-element"): centre(g) for k in diagrams.known_kinds() for g in groups(root, f"emr-{k}")
          if k != "strategy"}
    blocks = [el for el in hybrid.elements.values() if isinstance(el, ControlBlock) and el.inverts]
    assert len(blocks) == 14
    for b in blocks:
        (bx, by), (ex, ey) = at[b.name], at[b.inverts]
        assert abs(bx - ex) < 1.0, b.name
        assert by > ey, b.name


def test_signals_measurements_dashed_others_solid(hybrid, parse, groups):
    root = parse(diagrams.render_svg(hybrid))
    signals = groups(root, "emr-signal")
    assert len(signals) == len(hybrid.feeds)
    kinds = Counter(s.get("data-kind") for s in signals)
    assert kinds == {"measure": 11, "reference": 14, "tuning": 3, "strategy-out": 3, "strategy-in": 1}
    for s in signals:
        path = s.find(f"{SVG}path")
        dashed = path.get("stroke-dasharray") is not None
        assert dashed == (s.get("data-kind") in ("measure", "strategy-in")), s.get("data-target")
        assert s.find(f"{SVG}polygon") is not None  # arrow head
    tuning = [s for s in signals if s.get("data-kind") == "tuning"]
    assert {s.get("data-target") for s in tuning} == {"chop1.m", "chop2.m", "chop3.m"}


def test_output_is_self_contained_and_deterministic(hybrid, parse):
    svg = diagrams.render_svg(hybrid)
    assert svg == diagrams.render_svg(hybrid)
    root = parse(svg)
    for el in root.iter():
        for attr, value in el.attrib.items():
            assert "href" not in attr, (el.tag, attr)
            assert "url(" not in value and "http" not in value.replace("http://www.w3.org/2000/svg", ""), value
    assert root.get("font-family").endswith("sans-serif")
    assert not any(_tag(el) in ("image", "script", "foreignObject", "style") for el in root.iter())


def test_repr_svg_of_a_graph(parse):
    g = ev_demo()
    root = parse(g._repr_svg_())
    assert root.get("data-graph") == "ev-demo"


def test_strategy_signals_reach_the_band(hybrid, parse, groups):
    root = parse(diagrams.render_svg(hybrid))
    (band,) = groups(root, "emr-strategy")
    top = float(band.find(f"{SVG}rect").get("y"))
    signals = {s.get("data-target"): s for s in groups(root, "emr-signal")}
    for target in ("dist.k1", "dist.k2", "dist.k3"):
        d = signals[target].find(f"{SVG}path").get("d").split()
        assert float(d[1]) == top  # leaves the band's top edge
    d = signals["ems.u_sc"].find(f"{SVG}path").get("d").split()
    tip = signals["ems.u_sc"].find(f"{SVG}polygon").get("points").split()[0]
    assert float(tip.split(",")[1]) == top  # arrives on it


def test_numbers_have_a_fixed_format(hybrid, parse):
    import re

    root = parse(diagrams.render_svg(hybrid))
    number = re.compile(r"^-?\d+\.\d$")
    for el in root.iter():
        for attr in ("x", "y", "cx", "cy", "r", "rx", "ry", "width", "height", "x1", "y1", "x2", "y2"):
            if el.get(attr) is not None:
                assert number.match(el.get(attr)), (el.tag, attr, el.get(attr))


def test_empty_graph_and_control_only_graph(parse, groups):
    import emr
    from diagrams.svg import num

    root = parse(diagrams.render_svg(emr.Graph("empty")))
    assert root.get("data-graph") == "empty" and not groups(root, "emr-link")
    assert num(-0.04) == "0.0"


def test_several_strategies_are_stacked_bands(hybrid, parse, groups):
    import emr
    from emr import ControlBlock, Var

    class Second(ControlBlock):
        kind = "strategy"
        internals = {"x": Var("-")}

        @staticmethod
        def x(p):
            return 1.0

    hybrid.add(Second("ems2"))
    root = parse(diagrams.render_svg(hybrid))
    bands = [float(g.find(f"{SVG}rect").get("y")) for g in groups(root, "emr-strategy")]
    assert len(bands) == 2 and bands[1] > bands[0] + 30.0
    assert isinstance(hybrid, emr.Graph)


def test_measured_link_variable_starts_on_its_arrow(hybrid, parse, groups):
    root = parse(diagrams.render_svg(hybrid))
    link = next(g for g in groups(root, "emr-link") if g.get("data-link") == "src1.out->L1.in")
    action = next(c for c in link if c.get("class") == "emr-action")
    ys = {float(v) for v in action.find(f"{SVG}path").get("d").replace("M", "").replace("L", "").split()[1::2]}
    (y_action,) = ys  # a straight horizontal arrow
    sig = next(s for s in groups(root, "emr-signal") if s.get("data-target") == "inv_u1.u_src")
    d = sig.find(f"{SVG}path").get("d").split()
    x0, y0 = float(d[0][1:]), float(d[1])
    assert abs(y0 - y_action) < 0.11
    assert float(d[3]) > y0 and float(d[2][1:]) == x0  # then straight down
    # a state measured on its own accumulation starts on the element
    sig = next(s for s in groups(root, "emr-signal") if s.get("data-target") == "ctl_i1.i_L")
    d = sig.find(f"{SVG}path").get("d").split()
    acc = next(g for g in groups(root, "emr-accumulation") if g.get("data-element") == "L1")
    rect = acc.find(f"{SVG}rect")
    assert float(d[1]) == float(rect.get("y")) + float(rect.get("height"))


def test_several_wheels_on_one_chassis_are_stacked(wheels, parse, groups, centre):
    root = parse(diagrams.render_svg(wheels))
    at = {g.get("data-element"): centre(g) for k in diagrams.known_kinds() for g in groups(root, f"emr-{k}")}
    (x1, y1), (x2, y2) = at["wheel1"], at["wheel2"]
    assert abs(x1 - x2) < 1.0 and y1 < y2
    assert at["wheel1"][0] < at["wc"][0] < at["chassis"][0] < at["road"][0]
    ends = []
    for g in groups(root, "emr-link"):
        if g.get("data-link").endswith(("wc.in1", "wc.in2")):
            arrow = next(c for c in g if c.get("class") == "emr-action")
            ends.append(tuple(float(v) for v in arrow.find(f"{SVG}polygon").get("points").split()[0].split(",")))
    assert len(ends) == 2 and ends[0][1] < ends[1][1]  # two ports of the coupling, one above the other
    assert abs(ends[0][0] - ends[1][0]) < 0.11  # both on its left side


def test_storages_are_sources_with_their_state(parse, groups):
    # a battery or a supercapacitor at the end of a chain is an EMR source holding a state
    # (shared/EMR.md): the green oval, as any source, its state listed in the model
    from emr import Graph
    from emr.library import Battery, Chopper, DCBus, Inductor, ResistiveLoad, Supercapacitor, Capacitor

    g = Graph("storages")
    g.chain(Battery("bat", capacity_ah=10.0, nominal_voltage=48.0, resistance=0.05), Inductor("L1", inductance=1e-3),
            Chopper("c1"))
    g.chain(Supercapacitor("sc", capacitance=50.0, initial_voltage=40.0, voltage_max=48.0),
            Inductor("L2", inductance=1e-3), Chopper("c2"))
    bus = DCBus("bus", n_inputs=2)
    g.connect(g["c1"].port("out"), bus.port("in1"))
    g.connect(g["c2"].port("out"), bus.port("in2"))
    g.chain(bus, Capacitor("cb", capacitance=1e-3, initial_voltage=100.0), ResistiveLoad("load", resistance=10.0))
    root = parse(diagrams.render_svg(g))
    sources = {gr.get("data-element"): gr for gr in groups(root, "emr-source")}
    assert set(sources) == {"bat", "sc", "load"}
    for name in ("bat", "sc"):
        (oval,) = [c for c in sources[name] if _tag(c) == "ellipse"]
        assert (oval.get("fill"), oval.get("stroke")) == ("#66FF99", "#009900")
    assert list(g["bat"].states) == ["soc"] and list(g["sc"].states) == ["u_C"]
