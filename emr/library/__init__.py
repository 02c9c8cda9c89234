"""Ready-made EMR elements: sources and loads, storage (`Battery`, `Supercapacitor`), power electronics, machines,
transmissions, engine, thermal.

``emr.library`` exports the element classes; the helpers and published machine data live
in their modules: `emr.library.machines` (``pmsm``, ``link_pmsm``, ``mtpa_i_d``,
``PRIUS_2004_MACHINE``), `emr.library.transmission` (``PRIUS_2004_PSD``,
``PRIUS_2004_FINAL_DRIVE``), `emr.library.engine` (``PRIUS_2004_ENGINE``).

Each element states its equation; the numbers in brackets refer to
``shared/seeds/000_8e4cb51a6e335599.txt`` ("Modeling and Energy Management Strategy
in EMR for a Fuel Cell Hybrid Electric Vehicle").
"""
from .couplings import DCBus, DCSplit, ParallelCoupling, ShaftCoupling, SplitCoupling, WheelCoupling
from .electrical import Capacitor, Chopper, CurrentSink, CurrentSource, Inductor, ResistiveLoad, VoltageSink, VoltageSource
from .engine import Engine
from .machines import PMSM
from .power_electronics import Inverter, ModulatedChopper
from .storage import Battery, Supercapacitor
from .thermal import Ambient, HeatSource, ThermalCapacity, ThermalConductance
from .transmission import Differential, FrictionBrake, PlanetaryGear
from .mechanical import (Chassis, DCMachine, ForceSource, Gearbox, RoadLoad, ShaftInertia, SpeedSink, SpeedSource,
                         TorqueLoad, TorqueSource, Wheel)

__all__ = ["VoltageSource", "CurrentSource", "ResistiveLoad", "VoltageSink", "CurrentSink", "Inductor", "Capacitor", "Chopper",
           "DCBus", "ParallelCoupling", "WheelCoupling", "DCMachine", "Gearbox", "Wheel", "ShaftInertia", "Chassis",
           "RoadLoad", "TorqueLoad", "ForceSource", "TorqueSource", "SpeedSource", "SpeedSink",
           "ModulatedChopper", "Inverter", "PMSM", "Differential", "PlanetaryGear", "FrictionBrake",
           "Engine", "ThermalCapacity", "ThermalConductance",
           "HeatSource", "Ambient", "DCSplit", "ShaftCoupling", "SplitCoupling", "Battery", "Supercapacitor"]
