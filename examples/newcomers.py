"""First systems a newcomer builds, written as the README and the docstrings show.

An e-bike (with the library's battery, or with a user's battery whose resistance rises
with its temperature), a 12 t city bus with a battery and a supercapacitor on one DC
bus, a fan drive and a supercapacitor charger.  None of their numbers is tuned for the
control: it is derived with the tuning inputs' limits only (`tests/first_systems/`
checks they track and close their energy audit; `python benchmarks/first_systems.py`
prints their figures).  Their parameters are plausible catalogue-like values chosen
for the examples, not data of a product.
"""
from __future__ import annotations

from pydantic import Field

import emr
from emr import EFFORT, ELECTRICAL, IN, OUT, ROTATION, Params, Port, Source, Var
from emr.library import (Battery, Capacitor, Chassis, Chopper, DCBus, DCMachine, Gearbox, Inductor, RoadLoad,
                         ShaftCoupling, ShaftInertia, Supercapacitor, TorqueSource, VoltageSink, VoltageSource,
                         Wheel)
from inversion import RuleBasedStrategy

#: 25 km/h [m/s]
V_BIKE = 25.0 / 3.6


class ThermalBattery(Source):
    """A user's battery whose resistance rises with its temperature (a source with a state).

    .. math::
        u = E - R(T)\\,i, \\qquad R(T) = R_0 (1 + \\alpha (T - T_0)), \\qquad
        C_{th}\\,\\frac{dT}{dt} = R(T)\\,i^2 - \\frac{T - T_a}{R_{th}}
    """

    class Params(Params):
        voltage: float = Field(description="open-circuit voltage E [V]")
        r0: float = Field(gt=0, description="resistance at T_0 [Ω]")
        alpha: float = Field(0.004, description="temperature coefficient of the resistance [1/K]")
        t0: float = Field(25.0, description="reference temperature T_0 [°C]")
        c_th: float = Field(gt=0, description="heat capacity [J/K]")
        r_th: float = Field(gt=0, description="thermal resistance to the ambient [K/W]")
        ambient: float = Field(25.0, description="ambient temperature T_a [°C]")

    ports = {"out": Port(ELECTRICAL, OUT, EFFORT, effort="u", flow="i")}
    states = {"T": Var("°C", "cell temperature")}
    internals = {"R": Var("Ω", "internal resistance"), "P_heat": Var("W", "Joule heat")}

    @staticmethod
    def R(p, T):
        return p.r0 * (1.0 + p.alpha * (T - p.t0))

    @staticmethod
    def P_heat(p, R, i):
        return R * i * i

    @staticmethod
    def u(p, R, i):
        return p.voltage - R * i

    @staticmethod
    def d_T(p, P_heat, T):
        return (P_heat - (T - p.ambient) / p.r_th) / p.c_th

    @staticmethod
    def supplied(p, i):
        return p.voltage * i

    @staticmethod
    def loss(p, T):
        # the heat given to the air; the rest of the Joule heat is stored in the cells
        return (T - p.ambient) / p.r_th

    @staticmethod
    def stored(p, T):
        # the heat held above ambient: what the Joule heat has not yet given to the air
        return p.c_th * (T - p.ambient)

    def initial_state(self):
        return {"T": self.params.ambient}


def ebike(battery=None) -> emr.Graph:
    """Electric bicycle: 36 V battery, chopper, armature, DC machine, the rider's torque on the
    motor shaft, gearbox, wheel, chassis and road load (issue 19's figures)."""
    g = emr.Graph("ebike")
    bat = battery if battery is not None else VoltageSource("bat", voltage=36.0, resistance=0.15)
    mot = DCMachine("mot", k=0.1)
    shaft = ShaftCoupling("shaft")
    rider = TorqueSource("rider", torque=8.0)
    g.chain(bat, Chopper("chop"), Inductor("arm", inductance=0.5e-3, resistance=0.2), mot)
    g.add(shaft, rider)
    g.connect("mot.out", "shaft.in1")
    g.connect(rider.port("out"), shaft.port("in2"))
    g.chain(shaft, Gearbox("gear", ratio=10.0, efficiency=0.95), Wheel("wheel", radius=0.35),
            Chassis("chassis", mass=100.0),
            RoadLoad("road", mass=100.0, rolling=0.008, drag_coefficient=0.9, frontal_area=0.6))
    return g


def thermal_battery() -> ThermalBattery:
    """The e-bike's battery with its temperature (0.15 Ω at 25 °C)."""
    return ThermalBattery("bat", voltage=36.0, r0=0.15, c_th=2000.0, r_th=2.0)


def bike_reference():
    """0 for 2 s, then a ramp to 25 km/h in 10 s, held."""
    return ([0.0, 2.0, 12.0, 1000.0], [0.0, 0.0, V_BIKE, V_BIKE])


# --- a city bus with a battery and a supercapacitor on one DC bus ---------------------------
#: DC bus voltage reference [V]
U_BUS = 700.0


class LowPassSplit(RuleBasedStrategy):
    """The battery takes the bus current demand filtered at ``tau``; the supercapacitor the rest.

    .. math:: i_{bat}[k+1] = i_{bat}[k] + \\frac{T_s}{\\tau + T_s}\\,(i_{dem}[k] - i_{bat}[k])
    """

    class Params(Params):
        tau: float = Field(20.0, gt=0, description="time constant of the battery's share [s]")

    inputs = {"i_dem": Var("A", "bus current demanded of the storages")}
    discrete = {"i_bat": Var("A", "battery branch current reference")}
    measures = {"i_dem": "ref:bus.i"}
    supplies = {"i_bat": "reference:chop_bat.i_O"}
    sample_time = 0.01

    @staticmethod
    def next_i_bat(p, i_dem, i_bat):
        a = 0.01 / (p.tau + 0.01)
        return i_bat + a * (i_dem - i_bat)


def city_bus(initial_bus_voltage: float = U_BUS) -> emr.Graph:
    """A 12 t city bus: a battery and a supercapacitor, each through an inductor and a boost
    chopper, on a 700 V DC bus; the traction chopper, armature and DC machine drive the wheels."""
    g = emr.Graph("city-bus")
    bat = Battery("bat", capacity_ah=200.0, nominal_voltage=500.0, ocv=(450.0, 550.0), resistance=0.08,
                  initial_soc=0.7)
    sc = Supercapacitor("sc", capacitance=20.0, resistance=0.02, initial_voltage=400.0, voltage_min=200.0,
                        voltage_max=480.0)
    bus = DCBus("bus", n_inputs=2)
    g.chain(bat, Inductor("L_bat", inductance=2e-3, resistance=0.01), Chopper("chop_bat", efficiency=0.97))
    g.chain(sc, Inductor("L_sc", inductance=1e-3, resistance=0.005), Chopper("chop_sc", efficiency=0.97))
    g.connect(g.elements["chop_bat"].port("out"), bus.port("in1"))
    g.connect(g.elements["chop_sc"].port("out"), bus.port("in2"))
    g.chain(bus, Capacitor("c_bus", capacitance=0.01, initial_voltage=initial_bus_voltage),
            Chopper("chop_trac", efficiency=0.97), Inductor("arm", inductance=2e-3, resistance=0.02),
            DCMachine("mot", k=3.0), Gearbox("gear", ratio=8.0, efficiency=0.96), Wheel("wheel", radius=0.48),
            Chassis("chassis", mass=12000.0),
            RoadLoad("road", mass=12000.0, rolling=0.008, drag_coefficient=0.65, frontal_area=8.0))
    return g


def bus_cycle():
    """Two stop-and-go runs: 0 → 40 km/h in 15 s, 20 s cruise, stop in 12 s, 10 s standstill."""
    v = 40.0 / 3.6
    t = [0.0, 2.0, 17.0, 37.0, 49.0, 59.0, 74.0, 94.0, 106.0, 120.0]
    s = [0.0, 0.0, v, v, 0.0, 0.0, v, v, 0.0, 0.0]
    return (t, s)


# --- a fan drive and a supercapacitor charger -------------------------------------------------
class FanLoad(Source):
    """A user's fan: torque growing with the square of the speed.

    .. math:: T = k_f\\,\\Omega\\,|\\Omega|
    """

    class Params(Params):
        k_fan: float = Field(gt=0, description="fan coefficient k_f [N·m·s²/rad²]")

    ports = {"in": Port(ROTATION, IN, EFFORT, effort="T", flow="omega")}

    @staticmethod
    def T(p, omega):
        return p.k_fan * omega * abs(omega)

    @staticmethod
    def loss(p, T, omega):
        return T * omega


def fan_drive(inductance: float = 1e-3) -> emr.Graph:
    """A 24 V fan: source, chopper, armature, DC machine, rotor inertia, fan load."""
    g = emr.Graph("fan")
    g.chain(VoltageSource("src", voltage=24.0, resistance=0.05), Chopper("chop"),
            Inductor("arm", inductance=inductance, resistance=0.3), DCMachine("mot", k=0.05),
            ShaftInertia("rotor", inertia=2e-3, friction=1e-5), FanLoad("fan", k_fan=2e-6))
    return g


def supercap_charger() -> emr.Graph:
    """A supercapacitor charged from a 48 V supply through an inductor and a chopper."""
    g = emr.Graph("sc-charger")
    g.chain(Supercapacitor("sc", capacitance=50.0, resistance=0.01, initial_voltage=20.0, voltage_min=10.0,
                           voltage_max=45.0),
            Inductor("L", inductance=1e-3, resistance=0.02), Chopper("chop", efficiency=0.96),
            VoltageSink("supply", voltage=48.0))
    return g
