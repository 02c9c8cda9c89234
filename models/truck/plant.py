"""The fuel-cell articulated truck of seed 001 as an EMR graph: its numbers and its plant.

"A Novel Fuel-Cell Electric Articulated Vehicle and Its Drop-and-Pull Transport System"
draws no EMR; this module builds one.  Tractor: fuel cell and ultracapacitor, each behind
its DC-DC converter; trailer: the power battery behind its converter; both units driven
by hub motors::

    fc ─ L_fc ─ dcdc_fc ─┐                                   ┌ drive_tr ─ gear_tr ─ wheel_tr ┐
    uc ─ L_uc ─ dcdc_uc ─┼─ bus ─ C_bus ─ split ─────────────┤                               ├ wheels ─ m_trailer ─ chassis ─ road
    bat ─ L_bat ─ dcdc_bat┘  (DCBus)      (BusDistribution)  └ drive_tl ─ gear_tl ─ wheel_tl ┘ (WheelCoupling)

green sources ``fc`` (`PEMStack`), ``uc`` (`UltracapacitorPack`), ``bat`` (`LithiumPack`),
``road``; accumulations ``L_*`` (converter inductors), ``C_bus`` (DC-link capacitor),
``m_trailer`` and ``chassis``; with the addition ``TruckSpec.friction_brakes`` a coupling ``brakes``
between the wheels and the masses adds the force of the friction brakes ``fb``
(`emr.library.FrictionBrake`); conversions ``dcdc_*`` (averaged choppers), ``drive_*``
(`HubMotorDrive`), ``gear_*`` (final drive), ``wheel_*``; couplings ``bus``, ``split`` and
``wheels``.  The trailer mass and the tractor mass are linked directly: both impose the
common speed, a *conflict of association*.  `build_plant` resolves it with the framework's
merging rule (`emr.Graph.resolve_conflicts`): ``m_trailer`` is merged into ``chassis``
(:math:`m = m_{tractor} + m_{trailer}`), and the merge is kept in ``graph.meta["merges"]``.
Unhooking the trailer (`build_plant` of ``Configuration(trailer=False, battery=False)``) removes ``bat``, ``L_bat``,
``dcdc_bat``, ``split``, the trailer drive line, ``wheels`` and ``m_trailer``.

Values (paper = seed 001; every other value is an assumption, with its reason)

=================================  =================  ==========================================================
quantity                           value              source / reasoning
=================================  =================  ==========================================================
fuel cell: N, T, P_H2, P_O2        1100, 323 K,       Table 1 (the text says "room temperature"; Table 1's 323 K
                                   0.5, 0.5 atm       is used)
ξ1…ξ4, A, l, λ, B, C, J_max, R_c   Table 1            Table 1; ξ4 taken as −1.87e−4 (Mann et al. convention: eq. (4)
                                                      as printed gives a loss falling with current)
double-layer dynamics              C dv/dt = I − i_f  reading of "C = 2.5 F" per cell; exchange current e^(−a/b) = 8 mA
stack maximum power                101.8 kW (212 A)   computed from Table 1 (`PEMStack.max_power`); Table 5's 130 kW
                                                      peak is out of reach of 1100 × 150 cm² cells
second stack reading               1405 cells         `TruckSpec.scaled_stack`: Table 1's cells, their count scaled
                                                      until the peak is Table 5's 130 kW (130.0 kW)
P_max in Table 2 thresholds        130 kW             Table 5 peak power
FC DC-DC efficiency                0.94               Table 5 (the stack's 460–1310 V is above the 408 V bus: the
                                                      converter steps down, the averaged model is the same)
UC and battery DC-DC efficiency    0.94               assumption: eq. (16) uses one η_DC/DC for both storages
ultracapacitor                     3000 F, 2.7 V,     Table 7 → pack 197.4 F, 205.2 V, 4.41 mΩ, 4.16 MJ at USOC = 1
                                   0.29 mΩ, 76 s×5 p
USOC limits / rules                0.25–0.9, 0.4/0.8  Table 7 / section 4.1
UC current limit (strategy)        650 A (130 A per   assumption: the continuous rating of 3000 F cells is of the
                                   string)            order of 130 A (15 K rise); above it, and at low USOC where
                                                      the converter runs at a small ratio, the battery takes over
battery                            3.6 V, 37 Ah,      Table 6 → pack 406.8 V, 74 Ah, 30.1 kWh
                                   113 s×2 p
BSOC limits                        0.4–0.8            Table 6
cell OCV(SOC)                      2.95…4.05 V        assumption: NMC/graphite shape (its Fig. 5 is not in the text),
                                                      mean 3.6 V = Table 6's nominal voltage (`CELL_OCV`)
cell R(SOC) discharge / charge     1.27–2.6 mΩ /      assumption (Fig. 6 absent): 0.8 mΩ of a 60 Ah NCM/graphite
                                   1.3–2.3 mΩ         prismatic cell (foxBMS cell table) scaled by capacity to 37 Ah
                                                      ≈ 1.3 mΩ, rising at low SOC, charge above discharge at high SOC
battery power limits               6 C discharge,     assumption: high-power cell pulse ratings
                                   3 C charge
masses                             5900 kg tractor,   Table 3 (curb weight and trailer weight); "Total weight (kg) 18"
                                   4900 + 7200 kg     read as 18 t gross, so the payload is 7200 kg, carried by the
                                   trailer            trailer
road: C_r, C_d, A                  0.02, 0.7, 7.4 m²  Table 3
air density, g                     1.204 kg/m³, 9.81  assumption: dry air at 20 °C
wheel radius, final drive          0.512 m, 4.875     Table 3
gear and wheel efficiency          1                  assumption: Table 4's 0.92 is the whole drive's
drives                             380/190 kW,        Table 4, one drive per unit (tractor, trailer); torque and power
                                   6600/3300 N·m,     envelope of the peak values
                                   0.92, 408 V
force split tractor / trailer      by unit mass       assumption (traction follows the normal load); with equal
                                                      efficiencies it does not change any energy
rotor and wheel inertias           neglected          the paper's power-flow model has none
bus voltage reference              408 V              Table 4 rated voltage
DC-link capacitance                20 mF              assumption: a few ms of bus-voltage time constant at 500 A
converter inductors                1 mH, 5 mΩ         assumption: averaged-converter smoothing inductors
initial BSOC, USOC                 0.6, 0.7           assumption: mid-window, room to charge and discharge
filter                             2nd order 0.01 Hz  assumption (section 4.1 gives none): the largest FC load change
                                                      per second stays below Table 2's 10 % × 130 kW (measured:
                                                      6.5 kW/s, the start; 0.02 Hz gives 13.4 kW/s), and a lower
                                                      cut-off does not reduce the storage swing (21 MJ on C-WTVC)
FC power window once on            6.5 kW … 92.8 kW   5 % of 130 kW (Table 2's idling; the addition idle_floor, 0 in
                                                      the paper mode) … 97 % of the stack maximum behind the 0.94
                                                      converter
strategy sample time               0.1 s              assumption
strategy mode                      ``limits``         assumption: section 4.1's rules with every addition of
                                                      `ADDITIONS` on (BSOC and USOC stay in Tables 6–7's windows,
                                                      the vehicle falls behind its cycle where the sources cannot
                                                      give the power); ``strategy="paper"``: the rules alone
SOC band before each limit         0.02               assumption: the storage's power limit falls to zero over it
                                                      (zero over its last quarter, the speed loop's overshoot)
governor planning margin           0.95               assumption: share of the available power the speed governor
                                                      plans with, the rest left to the speed loop's transients
friction brakes                    150 kN, with       assumption: ~0.85 g on the 18 t combination; a force on the
                                   friction_brakes    chassis beside the wheels' (``brakes`` coupling, ``fb``), so
                                                      that braking the storages cannot take is not put on them
regenerative planning margin       0.9                assumption: share of the storages' charge limits the braking
                                                      distribution plans with, the rest to the speed loop
bus-current slack                  battery            reading: the strategy sets the FC and UC branches, the battery
                                                      converter (ratio ≈ 1) takes the rest; the UC when unhooked
loop settling times                2 s speed, 0.2 s   assumption: the derived current loops (20 ms) must not kick
                                   bus voltage        the converter voltage past the UC's (kp·Δi < u_c)
H2 calorific value J_H2            120 MJ/kg          lower heating value
=================================  =================  ==========================================================
"""
from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any, Literal

import numpy as np
from pydantic import BaseModel, ConfigDict, Field, ValidationError, model_validator

from emr import Graph, ParameterError, register
from emr.library import (Capacitor, Chassis, Chopper, DCBus, FrictionBrake, Gearbox, Inductor, Wheel,
                         WheelCoupling)

from .components import BusDistribution, GradedRoad, HubMotorDrive, LithiumPack, PEMStack, UltracapacitorPack

GRAVITY = 9.81

#: The additions to section 4.1's rules, each a field of `TruckSpec` (on or off; None: the
#: mode's default), with why it is there (the rules are in `models.truck.strategy`).
ADDITIONS = {
    "idle_floor": "the stack once on is held at 5 % of 130 kW: below it Table 2 counts it as idling",
    "saturation": "a storage outside its SOC window or power limit passes the rest on (the other storage, then "
                  "the stack's margin): the rules alone put it on the storage beyond its limits",
    "soc_envelopes": "the power limits fall to zero over soc_band before each SOC limit: as switches they chatter "
                     "at the strategy's sample and the battery overshoots them",
    "governor": "the vehicle falls behind the profile where the sources cannot give its power within their "
                "limits: the rules have no answer there (C-WTVC's motorway asks more than Table 1's stack gives)",
    "fcuc_rule": "without the battery its part goes to the stack and the ultracapacitor stops at USOC 0.4: the "
                 "ultracapacitor alone as the bus's slack collapses the bus",
    "friction_brakes": "braking the storages cannot take within their charge limits goes to friction brakes, "
                       "not onto the battery beyond its limits",
}


@register
class TruckSpec(BaseModel):
    """Every number of the truck model (see the module table for sources)."""

    model_config = ConfigDict(frozen=True, extra="forbid")

    m_tractor: float = Field(5900.0, gt=0, description="tractor curb mass (Table 3) [kg]")
    m_trailer_empty: float = Field(4900.0, gt=0, description="trailer mass with its battery (Table 3) [kg]")
    gross_mass: float = Field(18000.0, gt=0, description="gross combination mass, Table 3's '18' in t [kg]")
    rolling: float = Field(0.02, ge=0, description="rolling resistance coefficient (Table 3) [-]")
    drag: float = Field(0.7, ge=0, description="air resistance coefficient (Table 3) [-]")
    frontal_area: float = Field(7.4, gt=0, description="frontal area (Table 3) [m²]")
    air_density: float = Field(1.204, gt=0, description="air density [kg/m³]")
    wheel_radius: float = Field(0.512, gt=0, description="rolling radius (Table 3) [m]")
    final_drive: float = Field(4.875, gt=0, description="final drive ratio (Table 3) [-]")
    drive_efficiency: float = Field(0.92, gt=0, le=1, description="drive efficiency (Table 4) [-]")
    peak_torque: float = Field(6600.0, gt=0, description="peak motor torque per drive (Table 4) [N·m]")
    peak_power: float = Field(380e3, gt=0, description="peak motor power per drive (Table 4) [W]")
    u_bus: float = Field(408.0, gt=0, description="bus voltage reference (Table 4 rated voltage) [V]")
    c_bus: float = Field(20e-3, gt=0, description="DC-link capacitance [F]")
    inductance: float = Field(1e-3, gt=0, description="converter inductance [H]")
    inductor_resistance: float = Field(5e-3, ge=0, description="converter inductor resistance [Ω]")
    dcdc_efficiency: float = Field(0.94, gt=0, le=1, description="DC-DC efficiency (Table 5) [-]")
    fc_p_max_table2: float = Field(130e3, gt=0, description="fuel-cell peak power (Table 5), Table 2 thresholds [W]")
    fc_floor: float = Field(0.05, ge=0, lt=1, description="FC power floor once on, fraction of 130 kW [-]")
    fc_margin: float = Field(0.97, gt=0, le=1, description="fraction of the stack maximum the strategy uses [-]")
    initial_bsoc: float = Field(0.6, ge=0, le=1, description="battery SOC at the start [-]")
    initial_usoc: float = Field(0.7, ge=0, le=1, description="ultracapacitor SOC at the start [-]")
    bsoc_min: float = Field(0.4, ge=0, le=1, description="BSOCmin (Table 6) [-]")
    bsoc_max: float = Field(0.8, ge=0, le=1, description="BSOCmax (Table 6) [-]")
    usoc_min: float = Field(0.25, ge=0, le=1, description="USOCmin (Table 7) [-]")
    usoc_max: float = Field(0.9, ge=0, le=1, description="USOCmax (Table 7) [-]")
    bat_c_dis: float = Field(6.0, gt=0, description="battery discharge limit [C]")
    bat_c_ch: float = Field(3.0, gt=0, description="battery charge limit [C]")
    uc_i_max: float = Field(650.0, gt=0, description="ultracapacitor pack current limit of the strategy [A]")
    cutoff_hz: float = Field(0.01, gt=0, description="Butterworth cut-off [Hz]")
    fc_cells: int = Field(1100, ge=1, description="cells of the stack N: Table 1's 1100; `scaled_stack` gives "
                          "the count whose peak is Table 5's 130 kW [-]")
    strategy: Literal["limits", "paper"] = Field("limits", description="mode of the energy management: "
                                                 "'paper', rules 1-3 of section 4.1 and nothing else; 'limits', "
                                                 "the same rules with every addition of `ADDITIONS` (the default)")
    idle_floor: bool | None = Field(None, description="addition: the stack, once on, held at fc_floor of 130 kW "
                                    "(Table 2's idling threshold); None: the mode's default")
    saturation: bool | None = Field(None, description="addition: a storage outside its SOC window or power limit "
                                    "passes the rest to the other and to the stack's margin; None: the mode's default")
    soc_envelopes: bool | None = Field(None, description="addition: the storages' power limits fall to zero over "
                                       "soc_band before each SOC limit (off: switches at the limits); None: the "
                                       "mode's default")
    governor: bool | None = Field(None, description="addition: the speed governor, the vehicle falls behind the "
                                  "profile where the sources cannot give its power within their limits; None: the "
                                  "mode's default")
    fcuc_rule: bool | None = Field(None, description="addition: without the battery the rules' battery part goes to "
                                   "the stack and the ultracapacitor stops at USOC 0.4; None: the mode's default")
    friction_brakes: bool | None = Field(None, description="addition: friction brakes take the braking the "
                                         "storages cannot within their charge limits; None: the mode's default")
    soc_band: float = Field(0.02, gt=0, lt=0.2, description="SOC band before each limit over which a storage's "
                            "power limit falls to zero, with soc_envelopes [-]")
    governor_margin: float = Field(0.95, gt=0, le=1, description="share of the available source power the speed "
                                   "governor plans with, with the governor [-]")
    brake_force_max: float = Field(1.5e5, gt=0, description="largest friction-brake force of the combination, "
                                   "with friction_brakes [N]")
    regen_margin: float = Field(0.9, gt=0, le=1, description="share of the storages' charge limits the braking "
                                "distribution plans with before the friction brakes take the rest, with "
                                "friction_brakes [-]")

    @model_validator(mode="after")
    def _consistent(self):
        if self.gross_mass <= self.m_tractor + self.m_trailer_empty:
            raise ValueError(f"gross mass {self.gross_mass} kg is not above tractor + trailer "
                             f"{self.m_tractor + self.m_trailer_empty} kg")
        if not self.bsoc_min < self.bsoc_max:
            raise ValueError(f"battery SOC limits contradict each other: BSOCmin = {self.bsoc_min} is not below "
                             f"BSOCmax = {self.bsoc_max}")
        if not self.usoc_min < self.usoc_max:
            raise ValueError(f"ultracapacitor SOC limits contradict each other: USOCmin = {self.usoc_min} is not "
                             f"below USOCmax = {self.usoc_max}")
        return self

    def additions(self) -> dict[str, bool]:
        """Which additions to section 4.1's rules are on: ``{name: on}`` over `ADDITIONS`.

        A field left at None takes the mode's default: all on in ``"limits"``, all off in
        ``"paper"``.
        """
        on = self.strategy == "limits"
        return {k: (on if getattr(self, k) is None else bool(getattr(self, k))) for k in ADDITIONS}

    @property
    def mode(self) -> str:
        """The mode's name, with the additions that differ from its defaults (``"limits -governor"``)."""
        on = self.strategy == "limits"
        diff = [("+" if v else "-") + k for k, v in self.additions().items() if v != on]
        return " ".join([self.strategy, *diff])

    def scaled_stack(self) -> "TruckSpec":
        """The same truck with the stack's cell count scaled to Table 5's peak power.

        The cells are identical (Table 1), so the stack power at any current scales with
        their number: :math:`N = \\operatorname{round}(130\\,kW / P_{max,1})`, :math:`P_{max,1}`
        the peak of one cell.
        """
        p_one = PEMStack("fc", n_cells=1).max_power()[0]
        return self.model_copy(update={"fc_cells": int(round(self.fc_p_max_table2 / p_one))})

    @property
    def m_trailer_loaded(self) -> float:
        """Trailer with the payload: gross mass minus tractor [kg]."""
        return self.gross_mass - self.m_tractor


def design(overrides: Mapping[str, Any] | None = None) -> TruckSpec:
    """The truck's numbers: the paper's (`TruckSpec`) updated by ``overrides``.

    The same role as `models.fchev.plant.design`: the plant parameters of the vehicle,
    checked before anything is built.

    Parameters
    ----------
    overrides : mapping
        ``{"field": value}`` of `TruckSpec` (``"gross_mass": 16000.0``).

    Raises
    ------
    ParameterError
        An override naming no field of `TruckSpec`, or a value it refuses.

    Examples
    --------
    >>> design({"gross_mass": 16000.0}).m_trailer_loaded
    10100.0
    """
    overrides = dict(overrides or {})
    unknown = [k for k in overrides if k not in TruckSpec.model_fields]
    if unknown:
        raise ParameterError(f"truck design: no parameter {', '.join(map(repr, unknown))} (known: "
                             f"{', '.join(TruckSpec.model_fields)})")
    try:
        return TruckSpec(**overrides)
    except ValidationError as exc:
        problems = "; ".join(f"{'.'.join(map(str, e['loc'])) or 'spec'}: {e['msg']}" for e in exc.errors())
        raise ParameterError(f"truck design: {problems}") from None


@register
@dataclass(frozen=True)
class Configuration:
    """Which parts are on the vehicle.

    Parameters
    ----------
    trailer : bool
        A trailer is hooked (its mass and its drive line).
    battery : bool
        That trailer carries the power battery (a trailer with power system).
    ultracap : bool
        The tractor's ultracapacitor is used (False: the two-source counterpart).
    trailer_mass : float or None
        Mass of the hooked trailer [kg]; the loaded trailer of Table 3 by default.
    """

    trailer: bool = True
    battery: bool = True
    ultracap: bool = True
    trailer_mass: float | None = None

    def __post_init__(self):
        if self.battery and not self.trailer:
            raise ValueError("the power battery rides on the trailer: battery=True needs trailer=True")
        if not self.battery and not self.ultracap:
            raise ValueError("the fuel cell needs a storage beside it (battery or ultracapacitor)")


def fc_stack(spec: TruckSpec | None = None) -> PEMStack:
    """The stack of ``spec`` (Table 1's cells, ``spec.fc_cells`` of them)."""
    return PEMStack("fc", n_cells=(spec or TruckSpec()).fc_cells)


def _sources(cfg: Configuration, spec: TruckSpec):
    out = [("fc", fc_stack(spec), False)]
    if cfg.ultracap:
        out.append(("uc", UltracapacitorPack("uc", initial_usoc=spec.initial_usoc), True))
    if cfg.battery:
        out.append(("bat", LithiumPack("bat", initial_soc=spec.initial_bsoc), True))
    return out


def build_plant(cfg: Configuration = Configuration(), spec: TruckSpec | None = None, *, resolve: bool = True,
                name: str | None = None) -> Graph:
    """The truck's EMR plant (no control).

    Parameters
    ----------
    cfg : Configuration
        Parts on the vehicle.
    spec : TruckSpec
        Numbers (`design`); the paper's by default.
    resolve : bool
        Apply the merging rule to the two masses (True) or return the graph with its
        conflict of association (False, to show it).

    Returns
    -------
    Graph
        ``meta["merges"]`` lists the merges applied; ``meta["config"]`` the configuration.
    """
    spec = spec or TruckSpec()
    m_trailer = (cfg.trailer_mass if cfg.trailer_mass is not None else spec.m_trailer_loaded) if cfg.trailer else 0.0
    g = Graph(name or ("truck" if cfg.ultracap else "truck-two-source") + ("" if cfg.trailer else "-tractor"))
    sources = _sources(cfg, spec)
    bus = DCBus("bus", n_inputs=len(sources)) if len(sources) > 1 else None
    c_bus = Capacitor("C_bus", capacitance=spec.c_bus, initial_voltage=spec.u_bus)
    for k, (src, el, bidirectional) in enumerate(sources, start=1):
        ind = Inductor(f"L_{src}", inductance=spec.inductance, resistance=spec.inductor_resistance)
        conv = Chopper(f"dcdc_{src}", efficiency=spec.dcdc_efficiency, bidirectional=bidirectional)
        g.chain(el, ind, conv)
        if bus is not None:
            g.connect(conv.port("out"), bus.port(f"in{k}"))
        else:
            g.connect(conv.port("out"), c_bus.port("in"))
    if bus is not None:
        g.connect(bus.port("out"), c_bus.port("in"))
    total = spec.m_tractor + m_trailer
    chassis = Chassis("chassis", mass=spec.m_tractor)
    # the road: eq. (28) with the grade under the vehicle as the input road.grade (0: flat)
    road = GradedRoad("road", mass=total, rolling=spec.rolling, drag_coefficient=spec.drag,
                    frontal_area=spec.frontal_area, air_density=spec.air_density, gravity=GRAVITY)

    def line(unit):
        drive = HubMotorDrive(f"drive_{unit}", efficiency=spec.drive_efficiency, peak_torque=spec.peak_torque,
                              peak_power=spec.peak_power)
        gear = Gearbox(f"gear_{unit}", ratio=spec.final_drive)
        wheel = Wheel(f"wheel_{unit}", radius=spec.wheel_radius)
        g.chain(drive, gear, wheel)
        return drive, wheel

    def braked(traction):
        # the friction brakes add their force to the traction force (braking distribution)
        if not spec.additions()["friction_brakes"]:
            return traction
        brakes = WheelCoupling("brakes", n_inputs=2)
        g.connect(traction.port("out"), brakes.port("in1"))
        g.connect(FrictionBrake("fb", f_max=spec.brake_force_max).port("out"), brakes.port("in2"))
        return brakes

    if cfg.trailer:
        split = BusDistribution("split", n_outputs=2)
        g.connect(c_bus.port("out"), split.port("in"))
        wheels = WheelCoupling("wheels", n_inputs=2)
        for k, unit in enumerate(("tr", "tl"), start=1):
            drive, wheel = line(unit)
            g.connect(split.port(f"out{k}"), drive.port("in"))
            g.connect(wheel.port("out"), wheels.port(f"in{k}"))
        m_tl = Chassis("m_trailer", mass=m_trailer)
        g.chain(braked(wheels), m_tl, chassis, road)
    else:
        drive, wheel = line("tr")
        g.connect(c_bus.port("out"), drive.port("in"))
        g.chain(braked(wheel), chassis, road)
    g.meta["config"] = cfg
    g.meta["spec"] = spec
    g.meta["masses"] = {"tractor": spec.m_tractor, "trailer": m_trailer}
    if not resolve:
        return g
    resolved, merges = g.resolve_conflicts()
    resolved.meta["merges"] = [str(m) for m in merges]
    resolved.meta["merge_records"] = merges
    return resolved


# --- the cycle's demand (backward calculation, for the strategy's averages) -------------------
def cycle_demand(cycle, spec: TruckSpec | None = None, trailer_mass: float | None = None, grade=None):
    """Bus power the drives need to follow ``cycle`` exactly (backward, quasi-static).

    .. math::
        F = m\\dot v + m g (C_r \\cos\\theta + \\sin\\theta) + \\tfrac12\\rho C_d A v^2,\\quad
        \\theta = \\arctan G,\\qquad
        P_{req} = \\begin{cases} F v / \\eta & F v \\ge 0 \\\\ F v\\,\\eta & F v < 0\\end{cases}

    Parameters
    ----------
    cycle : DrivingCycle
        The speed trace.
    trailer_mass : float, optional
        Mass of the trailer [kg]; the loaded trailer by default, 0 for the tractor alone.
    grade : array_like, optional
        Road grade :math:`G = \\tan\\theta` at each sample of ``cycle`` [-]; flat by default.

    Returns
    -------
    t : ndarray
        Times of the cycle samples [s].
    p_req : ndarray
        Bus demand at those times [W].
    """
    spec = spec or TruckSpec()
    m = spec.m_tractor + (spec.m_trailer_loaded if trailer_mass is None else trailer_mass)
    v = cycle.speed_ms
    a = cycle.acceleration()
    theta = np.arctan(np.zeros_like(v) if grade is None else np.asarray(grade, float))
    f = m * a + m * GRAVITY * (spec.rolling * np.cos(theta) * np.tanh(v / 0.01) + np.sin(theta)) \
        + 0.5 * spec.air_density * spec.drag * spec.frontal_area * v * v
    pw = f * v
    eta = spec.drive_efficiency
    return np.asarray(cycle.time_s, float), np.where(pw >= 0.0, pw / eta, pw * eta)


__all__ = ["ADDITIONS", "TruckSpec", "Configuration", "design", "build_plant", "cycle_demand", "GRAVITY"]
