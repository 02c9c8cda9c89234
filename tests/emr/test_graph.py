"""Building graphs: links, chains, removal and replacement (emr/graph.py)."""
from __future__ import annotations

import pytest

import emr
from emr import EMRError, LinkError
from emr.library import (Capacitor, Chassis, DCBus, DCMachine, Inductor, ResistiveLoad, ShaftInertia,
                         VoltageSource)


def test_domain_mismatch_names_both_ports_and_domains():
    g = emr.Graph("g")
    with pytest.raises(LinkError, match=r"cannot link port 'L.out' \(electrical\) to port 'J.in' \(rotation\): "
                                        r"the domains differ"):
        g.connect(Inductor("L", inductance=1.0).port("out"), ShaftInertia("J", inertia=1.0).port("in"))
    assert g.links == [] and g.elements == {}  # a refused link adds nothing


def test_out_to_out_is_refused():
    g = emr.Graph("g")
    with pytest.raises(LinkError, match=r"cannot link port 'L1.out' to port 'L2.out': both are 'out' ports"):
        g.connect(Inductor("L1", inductance=1.0).port("out"), Inductor("L2", inductance=1.0).port("out"))


def test_already_linked_port_names_the_existing_link():
    g = emr.Graph("g")
    bat, L = VoltageSource("bat", voltage=1.0), Inductor("L", inductance=1.0)
    g.connect(bat.port("out"), L.port("in"))
    with pytest.raises(LinkError, match=r"port 'L.in' is already linked \(bat.out → L.in\)"):
        g.connect(VoltageSource("bat2", voltage=1.0).port("out"), L.port("in"))


def test_self_link_and_bad_arguments():
    g = emr.Graph("g")
    L = Inductor("L", inductance=1.0)
    with pytest.raises(LinkError, match=r"cannot link element 'L' to itself"):
        g.connect(L.port("out"), L.port("in"))
    with pytest.raises(LinkError, match=r"connect\(\) takes ports"):
        g.connect(L, L.port("in"))
    assert g.elements == {}
    g.add(L)
    with pytest.raises(EMRError, match=r"graph 'g' already has an element named 'L'"):
        g.add(Inductor("L", inductance=2.0))
    with pytest.raises(LinkError, match=r"graph 'g' already has another element named 'L'"):
        g.connect(VoltageSource("bat", voltage=1.0).port("out"), Inductor("L", inductance=2.0).port("in"))
    with pytest.raises(EMRError, match=r"is not an EMR element"):
        g.add("L")


def test_connect_accepts_either_order():
    g = emr.Graph("g")
    bat, L = VoltageSource("bat", voltage=1.0), Inductor("L", inductance=1.0)
    link = g.connect(L.port("in"), bat.port("out"))
    assert str(link) == "bat.out → L.in"
    assert link.domain is emr.ELECTRICAL


def test_chain_links_free_ports_in_order():
    g = emr.Graph("g")
    g.chain(VoltageSource("bat", voltage=1.0), Inductor("L", inductance=1.0), Capacitor("C", capacitance=1.0),
            ResistiveLoad("R", resistance=1.0))
    assert [str(ln) for ln in g.links] == ["bat.out → L.in", "L.out → C.in", "C.out → R.in"]
    assert list(g.elements) == ["bat", "L", "C", "R"]
    assert g.problems() == []
    with pytest.raises(LinkError, match=r"chain\(\): element 'R' has no free 'out' port"):
        g.chain(g["R"], Inductor("L9", inductance=1.0))


def test_chain_uses_the_next_free_branch_of_a_bus():
    g = emr.Graph("g")
    bus = DCBus("bus", n_inputs=2)
    g.chain(Inductor("L1", inductance=1.0), bus)
    g.chain(Inductor("L2", inductance=1.0), bus)
    assert [str(ln) for ln in g.links] == ["L1.out → bus.in1", "L2.out → bus.in2"]


def test_remove_replace_copy_and_lookup():
    g = emr.Graph("g")
    g.chain(VoltageSource("bat", voltage=1.0), Inductor("L", inductance=1.0), Capacitor("C", capacitance=1.0),
            ResistiveLoad("R", resistance=1.0))
    h = g.copy("h")
    g.replace("L", Inductor("L", inductance=2.0))
    assert list(g.elements) == ["bat", "L", "C", "R"]  # the place is kept
    assert g["L"].params.inductance == 2.0 and h["L"].params.inductance == 1.0
    assert g.link_of(g["C"].port("in")).up.element is g["L"]
    g.replace("L", Inductor("L_new", inductance=3.0))
    assert list(g.elements) == ["bat", "L_new", "C", "R"]
    assert [str(ln) for ln in g.links][:2] == ["bat.out → L_new.in", "L_new.out → C.in"]
    removed = g.remove("C")
    assert removed.name == "C" and "C" not in g.elements
    assert [str(ln) for ln in g.links] == ["bat.out → L_new.in"]
    assert len(h.links) == 3 and h.name == "h"
    with pytest.raises(EMRError, match=r"graph 'g' has no element 'C' \(elements: bat, L_new, R\)"):
        g["C"]


def test_feed_refuses_a_non_input_and_remove_drops_feeds():
    g = emr.Graph("g")
    g.chain(ShaftInertia("J", inertia=1.0), emr.library.Wheel("w", radius=0.3), Chassis("ch", mass=1.0))
    with pytest.raises(EMRError, match=r"graph 'g': 'ch.v' is no input of any element"):
        g.feed("ch.v", "J.omega")
    g.feed("ch.delta", "J.omega")
    assert g.feeds == {"ch.delta": "J.omega"}
    g.remove("J")
    assert g.feeds == {}


def test_variable_graph_aliases_and_causal_order():
    g = emr.Graph("g")
    g.chain(VoltageSource("bat", voltage=10.0, resistance=0.1), Inductor("L", inductance=1e-3),
            DCMachine("mot", k=0.5), ShaftInertia("J", inertia=0.1), emr.library.TorqueLoad("load"))
    vg = g.variables()
    assert vg.canonical("L.u_in") == "bat.u"       # received voltage is the source's
    assert vg.canonical("bat.i") == "L.i"          # the source receives the inductor's state
    assert vg.canonical("mot.omega") == "J.omega"
    assert vg.states() == ["L.i", "J.omega"]
    order = vg.order()
    assert set(order) == {"bat.u", "mot.u", "mot.T", "load.T"}
    with pytest.raises(KeyError, match=r"'L.flux' is no variable of graph 'g'"):
        vg.canonical("L.flux")


def test_replace_refuses_an_element_without_the_linked_ports():
    g = emr.Graph("g")
    bus = DCBus("bus", n_inputs=3)
    for k in range(3):
        g.chain(Inductor(f"L{k}", inductance=1.0), bus)
    with pytest.raises(LinkError, match=r"cannot replace 'bus' by 'bus' \(DCBus\): it has no port 'in3' for link "
                                        r"L2.out → bus.in3 \(ports: in1, in2, out\)"):
        g.replace("bus", DCBus("bus", n_inputs=2))
    with pytest.raises(LinkError, match=r"cannot replace 'L0' by 'J': its port 'out' is rotation out, link "
                                        r"L0.out → bus.in1 needs electrical out"):
        g.replace("L0", ShaftInertia("J", inertia=1.0))
    assert g["bus"] is bus and "L0" in g.elements


def test_connect_takes_element_port_strings():
    from emr.library import Gearbox, ShaftCoupling, ShaftInertia

    g = emr.Graph("strings")
    g.add(Gearbox("gear", ratio=2.0), ShaftCoupling("shaft", n_inputs=2), ShaftInertia("J", inertia=0.1))
    link = g.connect("gear.out", "shaft.in1")
    assert (str(link.up), str(link.down)) == ("gear.out", "shaft.in1")
    # either order, and mixed with a port reference, as connect() takes ports
    back = g.connect(g["J"].port("in"), "shaft.out")
    assert (str(back.up), str(back.down)) == ("shaft.out", "J.in")
    with pytest.raises(LinkError, match=r"graph 'strings': element 'shaft' \(ShaftCoupling\) has no port 'in9' "
                                        r"\(ports: in1 \(rotation, in\), in2 \(rotation, in\), out \(rotation, out\)\)"):
        g.connect("gear.in", "shaft.in9")
    with pytest.raises(LinkError, match=r"port 'gearbox.out': no element 'gearbox' in the graph "
                                        r"\(elements: gear, shaft, J; add it first\)"):
        g.connect("gearbox.out", "shaft.in2")
    with pytest.raises(LinkError, match=r"port 'gear': write 'element.port'"):
        g.connect("gear", "shaft.in2")
    with pytest.raises(LinkError, match="port 'gear.out' is already linked"):
        g.connect("gear.out", "shaft.in2")
