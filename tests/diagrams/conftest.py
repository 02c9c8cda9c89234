"""Graphs for the diagram tests: a three-branch hybrid vehicle with a hand-made control
level (every control pictogram kind) and small invalid graphs."""
from __future__ import annotations

import xml.etree.ElementTree as ET

import pytest
from pydantic import Field

import emr
import inversion.kinds  # noqa: F401 - the hand-made blocks below use the control kinds inversion declares
from emr import ELECTRICAL, EFFORT, FLOW, IN, OUT, ROTATION, ControlBlock, MultiCoupling, Params, Port, Source, Var
from emr.library import (Capacitor, Chassis, Chopper, DCBus, DCMachine, Gearbox, Inductor, RoadLoad,
                         ShaftInertia, TorqueLoad, VoltageSource, Wheel, WheelCoupling)

SVG = "{http://www.w3.org/2000/svg}"


class SpeedController(ControlBlock):
    """F_ref = C(v_ref - v) + F_res (indirect inversion of the chassis)."""

    kind = "inversion-controller"
    inputs = {"v_ref": Var("m/s"), "v_meas": Var("m/s"), "F_res": Var("N")}
    internals = {"F_ref": Var("N")}

    @staticmethod
    def F_ref(p, v_ref, v_meas, F_res):
        return 800.0 * (v_ref - v_meas) + F_res


class WheelInverse(ControlBlock):
    kind = "inversion-direct"
    inputs = {"F_ref": Var("N")}
    internals = {"T_ref": Var("N·m")}

    @staticmethod
    def T_ref(p, F_ref):
        return 0.3 * F_ref


class GearInverse(ControlBlock):
    kind = "inversion-direct"
    inputs = {"T_ref": Var("N·m")}
    internals = {"T_m_ref": Var("N·m")}

    @staticmethod
    def T_m_ref(p, T_ref):
        return T_ref / 10.0


class MachineInverse(ControlBlock):
    kind = "inversion-direct"
    inputs = {"T_ref": Var("N·m")}
    internals = {"i_bus_ref": Var("A")}

    @staticmethod
    def i_bus_ref(p, T_ref):
        return T_ref


class BusDistribution(ControlBlock):
    """i_k_ref = k_k i_bus_ref."""

    kind = "inversion-distribution"
    inputs = {"i_bus_ref": Var("A"), "k1": Var("-"), "k2": Var("-"), "k3": Var("-")}
    internals = {"i1_ref": Var("A"), "i2_ref": Var("A"), "i3_ref": Var("A")}

    @staticmethod
    def i1_ref(p, i_bus_ref, k1):
        return k1 * i_bus_ref

    @staticmethod
    def i2_ref(p, i_bus_ref, k2):
        return k2 * i_bus_ref

    @staticmethod
    def i3_ref(p, i_bus_ref, k3):
        return k3 * i_bus_ref


class ChopperCurrentInverse(ControlBlock):
    kind = "inversion-direct"
    inputs = {"i_O_ref": Var("A")}
    internals = {"i_L_ref": Var("A")}

    @staticmethod
    def i_L_ref(p, i_O_ref):
        return i_O_ref / 0.8


class CurrentController(ControlBlock):
    kind = "inversion-controller"
    inputs = {"i_L_ref": Var("A"), "i_L": Var("A"), "u_src": Var("V")}
    internals = {"u_h_ref": Var("V")}

    @staticmethod
    def u_h_ref(p, i_L_ref, i_L, u_src):
        return u_src - 5.0 * (i_L_ref - i_L)


class ChopperVoltageInverse(ControlBlock):
    kind = "inversion-direct"
    inputs = {"u_h_ref": Var("V"), "u_src": Var("V")}
    internals = {"m_ref": Var("-")}

    @staticmethod
    def m_ref(p, u_h_ref, u_src):
        return u_h_ref / max(u_src, 1.0)


class Strategy(ControlBlock):
    kind = "strategy"
    inputs = {"u_sc": Var("V")}
    internals = {"k1": Var("-"), "k2": Var("-"), "k3": Var("-")}

    @staticmethod
    def k1(p, u_sc):
        return 0.6

    @staticmethod
    def k2(p, u_sc):
        return 0.3

    @staticmethod
    def k3(p, u_sc):
        return 0.1


class ResistanceEstimator(ControlBlock):
    kind = "estimator"
    inputs = {"v": Var("m/s")}
    internals = {"F_est": Var("N")}

    @staticmethod
    def F_est(p, v):
        return 150.0 + 0.4 * v * v


class WeightingBlock(ControlBlock):
    kind = "inversion-weighting"
    inputs = {"a": Var("-"), "b": Var("-")}
    internals = {"w": Var("-")}

    @staticmethod
    def w(p, a, b):
        return 0.5 * (a + b)


class TorqueSource(Source):
    """An engine shaft imposing a constant torque."""

    class Params(Params):
        torque: float = Field(description="torque [N·m]")

    ports = {"out": Port(ROTATION, OUT, EFFORT, effort="T", flow="omega")}

    @staticmethod
    def T(p):
        return p.torque


class ElectricTorqueNode(MultiCoupling):
    """A machine adding an electrical torque to a shaft's: a multi-physical coupling.

    .. math:: u_1 = k\\,\\Omega, \\qquad \\Omega_2 = \\Omega, \\qquad T = k\\,i_1 + T_2
    """

    class Params(Params):
        k: float = Field(1.0, gt=0, description="torque constant [N·m/A]")

    ports = {"e": Port(ELECTRICAL, IN, EFFORT, effort="u1", flow="i1"),
             "shaft": Port(ROTATION, IN, FLOW, effort="T2", flow="omega2"),
             "out": Port(ROTATION, OUT, EFFORT, effort="T", flow="omega")}

    @staticmethod
    def u1(p, omega):
        return p.k * omega

    @staticmethod
    def omega2(p, omega):
        return omega

    @staticmethod
    def T(p, i1, T2):
        return p.k * i1 + T2


def hybrid_model() -> emr.Graph:
    """Three voltage sources with inductor and chopper on one DC bus, driving a vehicle."""
    g = emr.Graph("hybrid")
    bus = DCBus("bus", n_inputs=3)
    for k, volts in ((1, 300.0), (2, 350.0), (3, 250.0)):
        g.chain(VoltageSource(f"src{k}", voltage=volts, resistance=0.05),
                Inductor(f"L{k}", inductance=1e-3, resistance=0.01), Chopper(f"chop{k}", efficiency=1.0))
        g.connect(g[f"chop{k}"].port("out"), bus.port(f"in{k}"))
    g.chain(bus, DCMachine("mot", k=1.0), Gearbox("gear", ratio=10.0, efficiency=0.97), Wheel("wheel", radius=0.3),
            Chassis("chassis", mass=1500.0),
            RoadLoad("road", mass=1500.0, rolling=0.01, drag_coefficient=0.3, frontal_area=2.2))
    return g


def hybrid_with_control() -> emr.Graph:
    """`hybrid_model` with its inversion-based control, a strategy and an estimator."""
    g = hybrid_model()
    g.add(SpeedController("ctl_v", inverts="chassis"), WheelInverse("inv_wheel", inverts="wheel"),
          GearInverse("inv_gear", inverts="gear"), MachineInverse("inv_mot", inverts="mot"),
          BusDistribution("dist", inverts="bus"), Strategy("ems"), ResistanceEstimator("est_F"))
    g.feed("ctl_v.v_meas", "chassis.v")
    g.feed("ctl_v.F_res", "est_F.F_est")
    g.feed("est_F.v", "chassis.v")
    g.feed("inv_wheel.F_ref", "ctl_v.F_ref")
    g.feed("inv_gear.T_ref", "inv_wheel.T_ref")
    g.feed("inv_mot.T_ref", "inv_gear.T_m_ref")
    g.feed("dist.i_bus_ref", "inv_mot.i_bus_ref")
    g.feed("ems.u_sc", "src3.u")
    for k in (1, 2, 3):
        g.add(ChopperCurrentInverse(f"inv_i{k}", inverts=f"chop{k}"), CurrentController(f"ctl_i{k}", inverts=f"L{k}"),
              ChopperVoltageInverse(f"inv_u{k}", inverts=f"chop{k}"))
        g.feed(f"dist.k{k}", f"ems.k{k}")
        g.feed(f"inv_i{k}.i_O_ref", f"dist.i{k}_ref")
        g.feed(f"ctl_i{k}.i_L_ref", f"inv_i{k}.i_L_ref")
        g.feed(f"ctl_i{k}.i_L", f"L{k}.i")
        g.feed(f"ctl_i{k}.u_src", f"src{k}.u")
        g.feed(f"inv_u{k}.u_h_ref", f"ctl_i{k}.u_h_ref")
        g.feed(f"inv_u{k}.u_src", f"src{k}.u")
        g.feed(f"chop{k}.m", f"inv_u{k}.m_ref")
    return g


def all_kinds() -> emr.Graph:
    """`hybrid_with_control` plus a multi-physical coupling and a weighting block: every
    pictogram kind at least once."""
    g = hybrid_with_control()
    node = ElectricTorqueNode("node")
    g.chain(VoltageSource("bat", voltage=48.0), Inductor("L_bat", inductance=1e-3))
    g.connect(g["L_bat"].port("out"), node.port("e"))
    g.connect(TorqueSource("engine", torque=10.0).port("out"), node.port("shaft"))
    g.chain(node, ShaftInertia("shaft", inertia=0.1), TorqueLoad("load", torque=5.0))
    g.add(WeightingBlock("wgt", inverts="node"))
    g.feed("wgt.a", "ems.k1")
    g.feed("wgt.b", "ems.k2")
    return g


#: pictograms of `all_kinds` by kind
ALL_KINDS_COUNT = {"source": 7, "accumulation": 6, "conversion-mono": 4, "conversion-multi": 2,
                   "coupling-mono": 1, "coupling-multi": 1, "inversion-direct": 9,
                   "inversion-controller": 4, "inversion-distribution": 1, "inversion-weighting": 1,
                   "strategy": 1, "estimator": 1}


def wheels_model() -> emr.Graph:
    """Two driven wheels on one chassis (multi-physical conversions, a mechanical coupling)."""
    g = emr.Graph("two-wheels")
    wc = WheelCoupling("wc", n_inputs=2)
    for k in (1, 2):
        g.chain(VoltageSource(f"bat{k}", voltage=400.0), Inductor(f"L{k}", inductance=2e-3),
                Chopper(f"chop{k}"), DCMachine(f"mot{k}", k=1.0), Gearbox(f"gear{k}", ratio=10.0),
                Wheel(f"wheel{k}", radius=0.3))
        g.connect(g[f"wheel{k}"].port("out"), wc.port(f"in{k}"))
    g.chain(wc, Chassis("chassis", mass=1500.0), RoadLoad("road", mass=1500.0))
    return g


def invalid_model() -> emr.Graph:
    """Two capacitors in parallel (a conflict of association) and an unlinked port."""
    g = emr.Graph("bad")
    g.chain(VoltageSource("src", voltage=100.0, resistance=1.0), Inductor("L", inductance=1e-3),
            Capacitor("C1", capacitance=1e-3), Capacitor("C2", capacitance=2e-3))
    return g


@pytest.fixture
def hybrid():
    return hybrid_with_control()


@pytest.fixture
def wheels():
    return wheels_model()


@pytest.fixture
def invalid():
    return invalid_model()


@pytest.fixture
def kinds():
    return all_kinds()


@pytest.fixture
def kinds_count():
    return dict(ALL_KINDS_COUNT)


def _parse(svg: str) -> ET.Element:
    return ET.fromstring(svg)


@pytest.fixture
def parse():
    """Parse SVG markup into an ElementTree root."""
    return _parse


def _groups(root: ET.Element, cls: str) -> list[ET.Element]:
    return [g for g in root.iter(f"{SVG}g") if g.get("class") == cls]


@pytest.fixture
def groups():
    """``groups(root, "emr-source")``: every ``<g>`` of exactly that class."""
    return _groups


def _centre(g: ET.Element) -> tuple[float, float]:
    """Centre of a pictogram's first shape."""
    for child in g:
        tag = child.tag.replace(SVG, "")
        if tag in ("ellipse", "circle"):
            return float(child.get("cx")), float(child.get("cy"))
        if tag == "rect":
            return (float(child.get("x")) + float(child.get("width")) / 2,
                    float(child.get("y")) + float(child.get("height")) / 2)
        if tag == "polygon":
            pts = [tuple(map(float, p.split(","))) for p in child.get("points").split()]
            xs, ys = [p[0] for p in pts], [p[1] for p in pts]
            return (min(xs) + max(xs)) / 2, (min(ys) + max(ys)) / 2
    raise AssertionError(f"pictogram {g.get('data-element')} has no shape")


@pytest.fixture
def centre():
    """``centre(group)``: centre of a pictogram group's first shape."""
    return _centre


def rlc_model() -> emr.Graph:
    """A source charging a capacitor through an inductor, a resistor across it: the current
    rings, so the power of two links turns round several times."""
    from emr.library import ResistiveLoad

    g = emr.Graph("rlc")
    g.chain(VoltageSource("src", voltage=100.0, resistance=0.1), Inductor("L", inductance=1e-3, resistance=0.01),
            Capacitor("C", capacitance=1e-3), ResistiveLoad("load", resistance=100.0))
    return g


@pytest.fixture(scope="session")
def rlc_run():
    """50 ms of `rlc_model` (5001 logged rows)."""
    return rlc_model().compile(dt=1e-5, method="rk4").run(0.05, {})
