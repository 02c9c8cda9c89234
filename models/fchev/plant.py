"""The fuel-cell hybrid electric vehicle of the paper, as an EMR graph (its Fig. 7).

Source: "Modeling and Energy Management Strategy in Energetic Macroscopic
Representation for a Fuel Cell Hybrid Electric Vehicle" (``shared/seeds/000_…``).
Three sources feed a DC link through an inductor and an averaged DC-DC converter
each — boost for the PEM fuel cell, bidirectional for the battery and the
supercapacitor — and the link drives a DC machine, a gearbox, the wheel and the
chassis against the road::

    fc  ─ L_fc  ─ chop_fc  ─┐
    bat ─ L_bat ─ chop_bat ─┼─ bus ─ c_bus ─ drive ─ L_arm ─ machine ─ gear ─ wheel ─ chassis ─ road
    sc  ─ L_sc  ─ chop_sc  ─┘

Equations: fuel cell (1)–(11) in `models.fchev.components.fuel_cell` (with the misprints
of eq. 4 and 10 corrected and said so there), battery (12)–(14) in
`models.fchev.components.battery`, supercapacitor (15)–(20) in
`models.fchev.components.supercapacitor`, converters (21)–(23) = `emr.library.Inductor` +
`emr.library.Chopper`, bus (24) = `emr.library.DCBus`, machine (25) =
`emr.library.DCMachine`, transmission (26) = `emr.library.Gearbox` +
`emr.library.Wheel`, chassis and road (27)–(28) = `emr.library.Chassis` +
`emr.library.RoadLoad`.

**The DC link.**  In the paper the machine imposes the bus voltage,
:math:`u_{bus} = e_M = k_M \\omega_M` (eq. 25), and the converter currents add up into
the machine (eq. 24).  That voltage is zero at standstill — the WLTC starts, and
stops several times, at rest — where the ratios :math:`\\kappa_j = u_{hj}/u_{bus}` of eq. (22)
and (37)–(39) are singular and a boost converter cannot pass current at all.  Here
the bus voltage is held by a DC-link capacitor ``c_bus`` (the usual EMR choice: the
capacitor's state is the bus voltage, so it is defined at every speed), and the
machine is fed through a traction converter ``drive`` (`emr.library.ModulatedChopper`, an
ideal modulator asked for the armature voltage, high side upstream) and its
armature inductance ``L_arm``.  Eq. (24) is the sum into the capacitor; eq. (25)
holds on the armature side (:math:`T_M = k_M i_a`, :math:`e_M = k_M \\omega_M`).
The control keeps the paper's structure: the speed loop gives the traction force,
the inversions of wheel, gear and machine give the machine current; a bus-voltage
loop on ``c_bus`` gives the DC-link current, which the strategy distributes among
the three converters, whose current loops are eq. (37)–(39).  There are therefore
two objectives (vehicle speed, bus voltage) and four tuning inputs (κ1, κ2, κ3 and
the drive's armature-voltage reference ``drive.u_ref``); the control is derived by
`models.fchev.control.closed_loop` (the graph with its control defaults in
``meta`` is `models.fchev.control.build`).

Sign conventions: every source current is positive when the source discharges
(battery and supercapacitor models state how this maps onto eq. 12–20).

.. rubric:: Parameters

Where each number comes from ("paper" = Table 1 or the equations of the paper):

=========================  ==============  =========  ===========================================
quantity                   value           source     reasoning
=========================  ==============  =========  ===========================================
N_c, K_c, R_i, α           70, 57.6,       paper      Table 1
                           0.08 Ω, 0.6
R, F, z                    8.3145, 96485,  paper      Table 1
                           2
r_H2, r_O2                 0.99, 0.21      paper      Table 1
R_B (= R_B0), C_B          1.8 mΩ, 6.5 Ah  paper      Table 1
C_SC1                      150 F           paper      Table 1
λ, k1, k2 (SMC)            0.1, 2.5, 1.6   paper      section 4
Kp, Kd, Ki (PID)           5.5, 0.5, 16    paper      section 4; gains on the speed error in m/s
                                                      giving an acceleration (m/s²), multiplied
                                                      by m_EV into a force (see below)
Ts                         1e-4 s          paper      section 4
stack temperature T        338.15 K        assumed    65 °C, usual PEMFC operating point
P_f, P_a                   1.5, 1.0 atm    assumed    usual low-pressure stack supply
r_w                        0.01            assumed    humidity of the supply air
q_f, q_a                   135, 860 L/min  assumed    fixed flows sized for U_fH2 = 0.9 and
                                                      U_fO2 = 0.5 at 300 A
ΔG (eq. 7)                 98 kJ/mol       assumed    gives i_0 ≈ 0.5 A, a polarisation curve
                                                      of 70 V open circuit, 47 V at 150 A,
                                                      9 kW near 250 A
T_d (eq. 1)                1 s             assumed    activation response time at 95 %
battery cells              84 s NMC        assumed    302 V nominal (252–353 V), 2.0 kWh with
                                                      the paper's 6.5 Ah
R_B1, C_B1 / R_B2, C_B2    12 mΩ, 400 F /  assumed    DP time constants 4.8 s and 63 s
                           18 mΩ, 3500 F              (typical fitted values)
OCV(SOC)                   NMC table       assumed    `components.battery.NMC_OCV` × 84
SC main capacitance C_0    50 F, 162 V     assumed    60 cells of 3000 F / 2.7 V in series;
                                                      C_SC = 2.25 Ah, 182 Wh
R_SC0                      17.4 mΩ         assumed    60 × 0.29 mΩ cell ESR
λ1, λ2 (R_SC1)             0.25, -0.5      assumed    R_SC1 ≈ 20 mΩ at 150 V, τ ≈ 3 s
λ3 (R_SC2)                 192 Ω/V         assumed    leakage 1/λ3 = 5.2 mA (cell datasheet)
L_fc, L_bat, L_sc          0.1, 1, 0.1 mH  assumed    averaged-model inductors; small on the
                                                      low-voltage sources so that the derived
                                                      current loops keep k_p < u_h / i_L (see
                                                      `models.fchev.control`)
R_L (each)                 5, 10, 5 mΩ     assumed    inductor resistance
η1, η2, η3                 0.95, 0.96,     assumed    converter efficiencies (eq. 23)
                           0.97
DC link C_bus, u_bus*      10 mF, 400 V    assumed    rides through the 8 ms lag of the SC
                                                      current loop on drive-current steps
                                                      (the bus stayed within ±0.2 V over the
                                                      WLTC, Euler 1e-4 s)
drive η, m_max             0.97, 0.95      assumed    traction converter (`emr.library.ModulatedChopper`)
L_arm, R_arm               0.5 mH, 20 mΩ   assumed    armature circuit of the DC machine
k_M                        0.32 N·m/A      assumed    e_M = 311 V at 131 km/h (973 rad/s)
r_G, α (gear)              8, 0.95         assumed    single reduction; eq. (26) efficiency
R_w                        0.30 m          assumed    wheel radius of a compact car
m_EV                       1200 kg         assumed    compact car; WLTC class 3b needs
                                                      33 kW peak, 3.9 kW on average
C_r, C_d·A, ρ_a            0.009, 0.29 ×   assumed    eq. (28); ρ_a at 20 °C
                           2.2 m², 1.204
v_wind, C_l, Δ             0, 0, 0         assumed    still air, flat road, no disturbance
i_O1max, i_O2max           20 A, 60 A      assumed    bus-side limits: 8.4 kW from the stack
                                                      (≈ 215 A, below its 9 kW maximum),
                                                      24 kW battery (12 C, HEV power cells):
                                                      with 8.4 kW of fuel cell the 130 km/h
                                                      stretch of the extra-high phase needs
                                                      it, or it empties the supercapacitor
u_SCmax                    160 V           assumed    just below the rated 162 V
SOC* battery               0.60            assumed    charge-sustaining target
battery protection         SOC 0.1         assumed    below it the battery gives no current
SOC* SC at standstill      0.95            assumed    u = 154 V, room to 160 V for braking
SOC* SC at speed v         √(0.95² − k_v   assumed    lowered by the kinetic energy braking
                           v²), ≥ 0.55                would bring back (`strategy.ems_settings`):
                                                      k_v = η_rec m_EV / (C_0 u_rated²); at
                                                      the floor (89 V, 30 % of its energy)
                                                      the SC still gives 27 kW at the 300 A
                                                      limit of its current loop, above the
                                                      25 kW the cycle's peak asks beyond
                                                      the fuel cell
η_rec (SC_RECOVERY_SHARE)  0.5             assumed    the target matters at high speed:
                                                      there, 0.53 of the kinetic energy
                                                      released in recovery mode reached the
                                                      storages (extra-high phase of WLTC 3b,
                                                      SMC, Euler; 0.69 over the whole
                                                      cycle, less road loss at low speed);
                                                      the floor is reached at 130 km/h
initial SOC battery / SC   0.60 / 0.95     assumed    start at the targets (at rest)
EMS slopes, SOC gains      4 A/s (FC),     assumed    FC reference slow (its dynamics),
                           40 A/s (bat),              battery slope limited (its lifetime);
                           200 A per SOC              recharge ≤ 5 A (bat), ≤ 10 A (SC)
SMC boundary layer φ       0.05 m/s        assumed    replaces sign(s) (see `control`)
PID derivative filter      0.05 s          assumed    derivative on the measured speed
largest torque T_max       140 N·m         assumed    force limit ±3.5 kN, armature ±437 A
loop settling times        10 ms (L_arm),  assumed    automatic tuning of the inversion;
                           200 ms (c_bus)             inner loops of the bus chain ≥ 10×
                           20/5/8 ms                  faster than the bus loop, FC slowest
                           (L_fc/L_bat/
                           L_sc)
=========================  ==============  =========  ===========================================

The gains of the paper's speed controllers only make sense on a speed error in m/s
producing an acceleration: with the PID, the loop :math:`\\dot v = K_p e + K_i\\int e +
K_d \\dot e` has :math:`(1 + K_d) s^2 + K_p s + K_i`, i.e. ω_n = 3.3 rad/s and ζ = 0.56
— a sensible speed loop — whereas the same numbers as newtons per m/s would give a
1200 kg car a time constant of 220 s.  Both controllers' outputs are therefore
multiplied by m_EV (as eq. 33 does explicitly) and the measured resistive force is
added.

Examples
--------
>>> g = plant()
>>> g.check() is g
True
"""
from __future__ import annotations

from collections.abc import Mapping
from typing import Any

from emr import Graph, ParameterError
from emr.library import (Capacitor, Chassis, Chopper, DCBus, DCMachine, Gearbox, Inductor, ModulatedChopper, RoadLoad,
                         Wheel)

from .components import DualPolarizationBattery, PEMFuelCell, Supercapacitor

#: Speed-controller gains of the paper (section 4).
SMC_GAINS = {"lam": 0.1, "k1": 2.5, "k2": 1.6}
PID_GAINS = {"kp": 5.5, "kd": 0.5, "ki": 16.0}

#: Default design values: element name → parameters (see the module docstring).
DEFAULTS: dict[str, dict[str, Any]] = {
    "fc": {},
    "L_fc": {"inductance": 0.1e-3, "resistance": 5e-3},
    "chop_fc": {"efficiency": 0.95, "bidirectional": False},
    "bat": {"initial_soc": 0.60},
    "L_bat": {"inductance": 1.0e-3, "resistance": 10e-3},
    "chop_bat": {"efficiency": 0.96, "bidirectional": True},
    "sc": {"initial_soc": 0.95},
    "L_sc": {"inductance": 0.1e-3, "resistance": 5e-3},
    "chop_sc": {"efficiency": 0.97, "bidirectional": True},
    "bus": {"n_inputs": 3},
    "c_bus": {"capacitance": 10e-3, "initial_voltage": 400.0},
    "drive": {"efficiency": 0.97, "m_max": 0.95},
    "L_arm": {"inductance": 0.5e-3, "resistance": 20e-3},
    "machine": {"k": 0.32},
    "gear": {"ratio": 8.0, "efficiency": 0.95},
    "wheel": {"radius": 0.30},
    "chassis": {"mass": 1200.0},
    "road": {"mass": 1200.0, "rolling": 0.009, "drag_coefficient": 0.29, "frontal_area": 2.2,
             "air_density": 1.204},
}

#: Bus-voltage reference [V].
U_BUS_REF = 400.0

_CLASSES = {
    "fc": PEMFuelCell, "L_fc": Inductor, "chop_fc": Chopper,
    "bat": DualPolarizationBattery, "L_bat": Inductor, "chop_bat": Chopper,
    "sc": Supercapacitor, "L_sc": Inductor, "chop_sc": Chopper,
    "bus": DCBus, "c_bus": Capacitor, "drive": ModulatedChopper, "L_arm": Inductor,
    "machine": DCMachine, "gear": Gearbox, "wheel": Wheel, "chassis": Chassis, "road": RoadLoad,
}


def design(overrides: Mapping[str, Any] | None = None) -> dict[str, dict[str, Any]]:
    """Parameters of every element, the defaults updated by ``overrides``.

    The same role as `models.truck.plant.design`: the plant parameters of the vehicle,
    checked before anything is built.

    Parameters
    ----------
    overrides : mapping
        ``{"element.parameter": value}`` (``"fc.R_i": 0.1``); ``"vehicle.mass"`` sets the
        mass of both the chassis and the road load.

    Raises
    ------
    ParameterError
        An override naming no element or no parameter of it.
    """
    values = {k: dict(v) for k, v in DEFAULTS.items()}
    for key, val in dict(overrides or {}).items():
        el, _, name = str(key).partition(".")
        if el == "vehicle" and name == "mass":
            values["chassis"]["mass"] = val
            values["road"]["mass"] = val
            continue
        if el not in values or not name:
            raise ParameterError(f"override '{key}': give 'element.parameter' with element one of "
                                 f"{', '.join(values)} (or 'vehicle.mass')")
        fields = _CLASSES[el].Params.model_fields
        if name not in fields:
            raise ParameterError(f"override '{key}': element '{el}' ({_CLASSES[el].__name__}) has no "
                                 f"parameter '{name}' (known: {', '.join(fields)})")
        values[el][name] = val
    return values


def plant(overrides: Mapping[str, Any] | None = None, name: str = "fchev") -> Graph:
    """The plant graph of Fig. 7 (no control), with ``overrides`` applied (see `design`)."""
    v = design(overrides)
    el = {n: cls(n, **v[n]) for n, cls in _CLASSES.items()}
    g = Graph(name)
    g.chain(el["fc"], el["L_fc"], el["chop_fc"])
    g.chain(el["bat"], el["L_bat"], el["chop_bat"])
    g.chain(el["sc"], el["L_sc"], el["chop_sc"])
    bus = el["bus"]
    g.connect(el["chop_fc"].port("out"), bus.port("in1"))
    g.connect(el["chop_bat"].port("out"), bus.port("in2"))
    g.connect(el["chop_sc"].port("out"), bus.port("in3"))
    g.chain(bus, el["c_bus"], el["drive"], el["L_arm"], el["machine"], el["gear"], el["wheel"],
            el["chassis"], el["road"])
    # the library's chopper does not know this paper: the model says where its choice comes from
    g.meta["parameter_sources"] = {f"{c}.bidirectional": "paper: eq. 23" for c in ("chop_fc", "chop_bat", "chop_sc")}
    return g


def rest_ratios(g: Graph) -> dict[str, float]:
    """Converter ratios that hold every inductor current at zero at t = 0 (open loop).

    :math:`\\kappa_j = u_j(0) / u_{bus}(0)`: the converter's inductor-side voltage equals
    the source's open-circuit voltage, and the armature voltage is zero.
    """
    u_bus = g["c_bus"].params.initial_voltage
    fc = g["fc"]
    e_fc = fc.polarization([0.0])[0]
    e_bat = g["bat"].ocv(g["bat"].params.initial_soc)
    e_sc = g["sc"].params.initial_soc * g["sc"].params.rated_voltage
    return {"chop_fc.m": e_fc / u_bus, "chop_bat.m": e_bat / u_bus, "chop_sc.m": e_sc / u_bus,
            "drive.u_ref": 0.0}


__all__ = ["plant", "design", "rest_ratios", "DEFAULTS", "SMC_GAINS", "PID_GAINS",
           "U_BUS_REF"]
