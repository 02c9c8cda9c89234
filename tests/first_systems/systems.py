"""First systems a newcomer builds, written as the README and the docstrings show.

None of their numbers is tuned for the control: the control is derived with the tuning
inputs' limits only.
"""
from __future__ import annotations

from pydantic import Field

import emr
from emr import ELECTRICAL, EFFORT, OUT, Params, Port, Source, Var
from emr.library import (Chassis, Chopper, DCMachine, Gearbox, Inductor, RoadLoad, ShaftCoupling, TorqueSource,
                         VoltageSource, Wheel)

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
    g.connect(mot.port("out"), shaft.port("in1"))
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
