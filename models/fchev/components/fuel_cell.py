"""PEM fuel-cell stack, eq. (1)–(11) of the FCHEV paper, as an EMR source.

The stack is the green source of Fig. 7: it imposes its voltage :math:`u_f` on the
link to the boost converter's inductor and receives the current :math:`i_f`.

.. rubric:: Electrochemical sub-model (eq. 1, 5–8)

.. math::

    E = E_{oc} - \\frac{N_c E_T \\ln(i_f / i_0)}{s T_d/3 + 1}, \\qquad
    E_{oc} = K_c E_n, \\qquad E_T = \\frac{R T}{\\alpha z F}

    E_n = 1.229 + (T - 298.15)\\frac{-44.43}{z F}
          + \\frac{R T}{z F}\\ln\\left(P_{H_2} P_{O_2}^{0.5}\\right) \\quad (T \\le 373.15\\,K)

    i_0 = \\frac{z F k (P_{H_2} + P_{O_2})}{R h} e^{-\\Delta G / (R T)}

with :math:`k` and :math:`h` the Boltzmann and Planck constants and the pressures in atm
(the convention under which eq. 5 and 7 are written).  The first-order lag of eq. (1)
is the internal state ``eta`` (activation overvoltage):

.. math:: \\frac{T_d}{3}\\,\\dot\\eta = N_c E_T\\,\\operatorname{asinh}\\!\\left(\\frac{i_f}{2 i_0}\\right) - \\eta

``asinh(i/(2 i0))`` is the symmetric Butler–Volmer form of the Tafel law: it equals
:math:`\\ln(i_f/i_0)` to within :math:`(i_0/i_f)^2` for :math:`i_f \\gg i_0` (the range
where eq. 1 holds) and, unlike the logarithm, is finite at :math:`i_f = 0`, so the
stack can start from rest.

.. rubric:: Fluidic sub-model (eq. 9–10)

.. math::

    P_{H_2} = (1 - U_{fH_2}) r_{H_2} P_f, \\quad P_{O_2} = (1 - U_{fO_2}) r_{O_2} P_a,
    \\quad P_{H_2O} = (r_w + 2 r_{O_2} U_{fO_2}) P_a

    U_{fH_2} = \\frac{N_c R T i_f}{z F P_f q_f r_{H_2}}, \\qquad
    U_{fO_2} = \\frac{N_c R T i_f}{2 z F P_a q_a r_{O_2}}

with :math:`P` in Pa and the flows :math:`q` in m³/s (parameters are given in atm and
L/min and converted).  **Misprints corrected.** The paper's eq. (10) prints the
second line as a duplicate :math:`U_{fH_2}` with ":math:`P_q q_q`": it is the oxygen
utilisation, with the air pressure :math:`P_a` and the air flow :math:`q_a` (the
factor :math:`2z` = 4 electrons per O₂).  Its factor 60 converts flows given per
minute; here the flows are per second.  It also omits the number of cells
:math:`N_c`, without which the utilisation of a 70-cell stack would be 70 times too
small (the stack consumes :math:`N_c i_f / (zF)` mol/s of H₂).  Utilisations are
held in :math:`[0, U_{max}]` so that a current beyond what the supply can feed does
not take a logarithm of a negative pressure.

Eq. (4), the saturation pressure of water, is printed with wrong powers of ten
(:math:`-9.18\\times10^{5}`, :math:`1.45\\times10^{7}`); the usual correlation, with
:math:`T_c` in °C and :math:`P_{sat}` in atm, is

.. math:: \\log_{10} P_{sat} = -2.1794 + 0.02953\\,T_c - 9.1837\\times10^{-5}\\,T_c^2
          + 1.4454\\times10^{-7}\\,T_c^3

(it gives 0.9995 atm at 100 °C).  Eq. (5) does not use it below 100 °C; it serves
assumption 2 of the paper (water only as vapour): the cathode relative humidity
``rh`` :math:`= P_{H_2O}/P_{sat}` is logged so that a run can show it stays below 1.

.. rubric:: Electric sub-model (eq. 11)

.. math:: u_f = E - R_i\\,i_f

Hydrogen consumption follows Faraday's law, :math:`\\dot m_{H_2} = N_c M_{H_2}
\\max(i_f, 0) / (z F)` (the hydrogen is totally used, assumption 1).  For the energy
audit the stack draws the reversible power :math:`E_{oc} i_f` from its reservoir and
dissipates the activation and ohmic losses :math:`(\\eta + R_i i_f) i_f`.
"""
from __future__ import annotations

import math

from pydantic import Field, model_validator

from emr import ELECTRICAL, EFFORT, OUT, Params, Port, Source, Var

#: Boltzmann constant [J/K].
K_BOLTZMANN = 1.380649e-23
#: Planck constant [J·s].
H_PLANCK = 6.62607015e-34
#: Molar mass of hydrogen [g/mol].
M_H2 = 2.01588
#: One standard atmosphere [Pa].
ATM = 101325.0
#: Litres per minute to m³/s.
LPM = 1.0 / 60000.0


def saturation_pressure_atm(T: float) -> float:
    """Saturation pressure of water, eq. (4) with its powers of ten corrected.

    Parameters
    ----------
    T : float
        Temperature [K].

    Returns
    -------
    float
        :math:`P_{sat}` [atm].

    Examples
    --------
    >>> round(saturation_pressure_atm(373.15), 2)
    1.0
    """
    tc = T - 273.15
    return 10.0 ** (-2.1794 + 0.02953 * tc - 9.1837e-5 * tc * tc + 1.4454e-7 * tc * tc * tc)


class PEMFuelCell(Source):
    """PEM fuel-cell stack (eq. 1–11), imposing its voltage on the boost inductor.

    States: ``eta`` (activation overvoltage behind the lag of eq. 1, V) and ``m_H2``
    (hydrogen consumed, g).  Internals: utilisations, partial pressures, Nernst and
    open-circuit voltages, exchange current, controlled voltage ``E`` and hydrogen
    flow ``q_H2`` (g/s).

    Examples
    --------
    >>> fc = PEMFuelCell("fc")
    >>> fc.params.n_cells, fc.params.K_c, fc.params.R_i
    (70, 57.6, 0.08)
    """

    class Params(Params):
        n_cells: int = Field(70, ge=1, le=2000, description="number of cells N_c [-] (Table 1)")
        K_c: float = Field(57.6, gt=0, description="voltage constant at nominal operation K_c [-] (Table 1)")
        R_i: float = Field(0.08, ge=0, description="internal resistance R_i [Ω] (Table 1)")
        alpha: float = Field(0.6, gt=0, le=1, description="charge transfer coefficient α [-] (Table 1)")
        z: float = Field(2.0, gt=0, description="electrons per H2 molecule z [-] (Table 1)")
        R: float = Field(8.3145, gt=0, description="universal gas constant R [J/(mol·K)] (Table 1)")
        F: float = Field(96485.0, gt=0, description="Faraday constant F [C/mol] (Table 1)")
        r_H2: float = Field(0.99, gt=0, le=1, description="hydrogen fraction in the fuel r_H2 [-] (Table 1)")
        r_O2: float = Field(0.21, gt=0, le=1, description="oxygen fraction in the air r_O2 [-] (Table 1)")
        r_w: float = Field(0.01, ge=0, lt=1, description="water-vapour fraction in the air r_w [-]")
        T: float = Field(338.15, gt=273.15, lt=473.15, description="stack temperature T [K]")
        P_fuel: float = Field(1.5, gt=0, le=10, description="absolute fuel supply pressure P_f [atm]")
        P_air: float = Field(1.0, gt=0, le=10, description="absolute air supply pressure P_a [atm]")
        q_fuel: float = Field(135.0, gt=0, description="fuel flow q_f [L/min at P_f, T]")
        q_air: float = Field(860.0, gt=0, description="air flow q_a [L/min at P_a, T]")
        dG: float = Field(98000.0, gt=0, description="activation barrier ΔG of eq. (7) [J/mol]")
        T_d: float = Field(1.0, gt=0, description="response time at 95 % of the activation lag T_d [s]")
        U_max: float = Field(0.995, gt=0, lt=1, description="largest utilisation the supply allows [-]")

        @model_validator(mode="after")
        def _water_fraction(self):
            if self.r_w + self.r_O2 > 1.0:
                raise ValueError(f"r_w + r_O2 = {self.r_w + self.r_O2:g} exceeds 1")
            return self

    ports = {"out": Port(ELECTRICAL, OUT, EFFORT, effort="u", flow="i")}
    states = {"eta": Var("V", "activation overvoltage after the lag 1/(s T_d/3 + 1) (eq. 1)"),
              "m_H2": Var("g", "hydrogen consumed")}
    internals = {
        "U_H2": Var("-", "hydrogen utilisation U_fH2 (eq. 10)"),
        "U_O2": Var("-", "oxygen utilisation U_fO2 (eq. 10, corrected)"),
        "P_H2": Var("atm", "hydrogen partial pressure (eq. 9)"),
        "P_O2": Var("atm", "oxygen partial pressure (eq. 9)"),
        "P_H2O": Var("atm", "water-vapour partial pressure (eq. 9)"),
        "P_sat": Var("atm", "saturation pressure of water (eq. 4, corrected)"),
        "rh": Var("-", "cathode relative humidity P_H2O / P_sat"),
        "E_n": Var("V", "Nernst voltage of one cell (eq. 5)"),
        "E_oc": Var("V", "open-circuit voltage K_c E_n (eq. 6)"),
        "i_0": Var("A", "exchange current (eq. 7)"),
        "E": Var("V", "controlled voltage E_oc - eta (eq. 1)"),
        "q_H2": Var("g/s", "hydrogen consumption rate"),
    }

    @staticmethod
    def U_H2(p, i):
        u = p.n_cells * p.R * p.T * i / (p.z * p.F * p.P_fuel * ATM * p.q_fuel * LPM * p.r_H2)
        return min(max(u, 0.0), p.U_max)

    @staticmethod
    def U_O2(p, i):
        u = p.n_cells * p.R * p.T * i / (2.0 * p.z * p.F * p.P_air * ATM * p.q_air * LPM * p.r_O2)
        return min(max(u, 0.0), p.U_max)

    @staticmethod
    def P_H2(p, U_H2):
        return (1.0 - U_H2) * p.r_H2 * p.P_fuel

    @staticmethod
    def P_O2(p, U_O2):
        return (1.0 - U_O2) * p.r_O2 * p.P_air

    @staticmethod
    def P_H2O(p, U_O2):
        return (p.r_w + 2.0 * p.r_O2 * U_O2) * p.P_air

    @staticmethod
    def P_sat(p):
        tc = p.T - 273.15
        return 10.0 ** (-2.1794 + 0.02953 * tc - 9.1837e-5 * tc * tc + 1.4454e-7 * tc * tc * tc)

    @staticmethod
    def rh(p, P_H2O, P_sat):
        return P_H2O / P_sat

    @staticmethod
    def E_n(p, P_H2, P_O2, P_H2O):
        zf = p.z * p.F
        base = 1.229 + (p.T - 298.15) * (-44.43 / zf)
        if p.T <= 373.15:
            return base + p.R * p.T / zf * math.log(P_H2 * math.sqrt(P_O2))
        return base + p.R * p.T / zf * math.log(P_H2 * math.sqrt(P_O2) / P_H2O)

    @staticmethod
    def E_oc(p, E_n):
        return p.K_c * E_n

    @staticmethod
    def i_0(p, P_H2, P_O2):
        return (p.z * p.F * K_BOLTZMANN * (P_H2 + P_O2) / (p.R * H_PLANCK)
                * math.exp(-p.dG / (p.R * p.T)))

    @staticmethod
    def d_eta(p, i, i_0, eta):
        target = p.n_cells * p.R * p.T / (p.alpha * p.z * p.F) * math.asinh(0.5 * i / i_0)
        return (target - eta) * 3.0 / p.T_d

    @staticmethod
    def E(p, E_oc, eta):
        return E_oc - eta

    @staticmethod
    def u(p, E, i):
        return E - p.R_i * i

    @staticmethod
    def q_H2(p, i):
        return p.n_cells * M_H2 * max(i, 0.0) / (p.z * p.F)

    @staticmethod
    def d_m_H2(p, q_H2):
        return q_H2

    @staticmethod
    def supplied(p, E_oc, i):
        return E_oc * i

    @staticmethod
    def loss(p, eta, i):
        return (eta + p.R_i * i) * i

    def polarization(self, currents):
        """Steady-state stack voltage [V] at the given currents [A] (the lag settled).

        Evaluates the same relations the simulation runs, for plots and tests.
        """
        p = self.params.as_tuple()
        cls = type(self)
        out = []
        for i in currents:
            i = float(i)
            uo = cls.U_O2(p, i)
            ph, po = cls.P_H2(p, cls.U_H2(p, i)), cls.P_O2(p, uo)
            e_oc = cls.E_oc(p, cls.E_n(p, ph, po, cls.P_H2O(p, uo)))
            i0 = cls.i_0(p, ph, po)
            eta = p.n_cells * p.R * p.T / (p.alpha * p.z * p.F) * math.asinh(0.5 * i / i0)
            out.append(cls.u(p, cls.E(p, e_oc, eta), i))
        return out


__all__ = ["PEMFuelCell", "saturation_pressure_atm", "K_BOLTZMANN", "H_PLANCK", "M_H2"]
