"""Lumped thermal elements: a heat capacity, a conductance, a heat source and an ambient.

The thermal domain of `emr.domains` pairs the temperature :math:`T` [K] with the entropy
flow :math:`S` [W/K], whose product is the heat flow :math:`Q = T\\,S` [W].  A battery's or
a machine's temperature is followed by feeding its losses to a `HeatSource` upstream of
a `ThermalCapacity`, cooled through a `ThermalConductance` to an `Ambient`:

.. math::
    C\\,\\frac{dT}{dt} = Q_{in} - Q_{out}, \\qquad Q = G\\,(T_1 - T_2),

so that :math:`T(t) = T_a + \\frac{P}{G}(1 - e^{-t G / C})` from :math:`T_a`.
"""
from __future__ import annotations

from pydantic import Field

from ..domains import THERMAL
from ..elements import Accumulation, MonoConversion, Source
from ..params import Params
from ..ports import EFFORT, FLOW, IN, OUT, Port, Var


class ThermalCapacity(Accumulation):
    """Lumped heat capacity: its temperature is the state, imposed on both links.

    .. math:: C\\,\\frac{dT}{dt} = T\\,(S_{in} - S_{out}) = Q_{in} - Q_{out}

    ``stored`` is the heat :math:`C\\,(T - T_{ref})` above the reference temperature.
    """

    class Params(Params):
        capacity: float = Field(gt=0, description="heat capacity C [J/K]")
        initial_temperature: float = Field(293.15, gt=0, description="temperature at t = 0 [K]")
        reference: float = Field(293.15, gt=0, description="reference temperature of the stored heat [K]")

    ports = {"in": Port(THERMAL, IN, EFFORT, effort="T", flow="S_in"),
             "out": Port(THERMAL, OUT, EFFORT, effort="T", flow="S_out")}
    states = {"T": Var("K", "temperature", 293.15)}
    coefficient = "capacity"

    @staticmethod
    def d_T(p, T, S_in, S_out):
        return T * (S_in - S_out) / p.capacity

    @staticmethod
    def stored(p, T):
        return p.capacity * (T - p.reference)

    def initial_state(self):
        return {"T": self.params.initial_temperature}


class ThermalConductance(MonoConversion):
    """Heat conduction between two temperatures (a wall, a heat sink to the coolant).

    .. math:: Q = G\\,(T_1 - T_2), \\qquad S_1 = Q / T_1, \\qquad S_2 = Q / T_2

    Energy is conserved (:math:`T_1 S_1 = T_2 S_2 = Q`); the entropy it creates is not
    an energy loss.
    """

    class Params(Params):
        conductance: float = Field(gt=0, description="thermal conductance G [W/K]")

    ports = {"in": Port(THERMAL, IN, FLOW, effort="T1", flow="S1"),
             "out": Port(THERMAL, OUT, FLOW, effort="T2", flow="S2")}
    internals = {"Q": Var("W", "heat flow from in to out")}

    @staticmethod
    def Q(p, T1, T2):
        return p.conductance * (T1 - T2)

    @staticmethod
    def S1(p, Q, T1):
        return Q / T1

    @staticmethod
    def S2(p, Q, T2):
        return Q / T2


class HeatSource(Source):
    """Heat injected upstream of a thermal capacity (the losses of a battery or a machine).

    .. math:: S = (P_0 + P) / T

    :math:`P_0` is the constant ``power``; ``P`` is an input: feed it an element's loss,
    ``g.feed("heat.P", "bat.loss")`` (every element with a ``loss`` relation has the
    variable ``<element>.loss`` [W]), or give it a profile.  Fed from a loss, the energy
    audit counts that heat once: lost by the element and received here, it is
    *transferred* (``power_inputs``; `emr.results.EnergyAudit.totals`).

    Examples
    --------
    >>> from emr import Graph
    >>> from emr.library import Battery, ResistiveLoad, Inductor, ThermalCapacity, ThermalConductance, Ambient
    >>> g = Graph("warm").chain(Battery("bat", capacity_ah=10.0, nominal_voltage=48.0, resistance=0.1),
    ...                         Inductor("wire", inductance=1e-3), ResistiveLoad("load", resistance=2.0))
    >>> g = g.chain(HeatSource("heat"), ThermalCapacity("cell", capacity=500.0), ThermalConductance("fin",
    ...             conductance=2.0), Ambient("air"))
    >>> g.feed("heat.P", "bat.loss")
    >>> g.check().variables().vars["bat.loss"].unit
    'W'
    """

    #: inputs carrying a power another element loses (fed from its ``loss``): the audit
    #: counts it as transferred from that element, not as supplied anew
    power_inputs = ("P",)

    class Params(Params):
        power: float = Field(0.0, description="constant heat flow [W]")

    ports = {"out": Port(THERMAL, OUT, FLOW, effort="T", flow="S")}
    inputs = {"P": Var("W", "heat flow added at run time", 0.0)}

    @staticmethod
    def S(p, P, T):
        return (p.power + P) / T

    @staticmethod
    def supplied(p, T, S):
        return T * S


class Ambient(Source):
    """The surroundings at a fixed temperature, at the downstream end of a thermal chain.

    .. math:: T = T_a

    The heat it receives leaves the graph: it is counted as ``loss``.
    """

    class Params(Params):
        temperature: float = Field(293.15, gt=0, description="ambient temperature T_a [K]")

    ports = {"in": Port(THERMAL, IN, EFFORT, effort="T", flow="S")}

    @staticmethod
    def T(p):
        return p.temperature

    @staticmethod
    def loss(p, S):
        return p.temperature * S


__all__ = ["ThermalCapacity", "ThermalConductance", "HeatSource", "Ambient"]
