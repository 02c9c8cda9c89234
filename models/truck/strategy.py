"""Rule-based energy management of the articulated truck, section 4.1 of seed 001.

One strategy block (dark-blue EMR strategy, `emr.ControlBlock` of kind ``strategy``),
`TruckStrategy`, whose parameters choose its parts:

* ``sources=3`` — fuel cell + ultracapacitor + battery (the proposed vehicle), ``sources=2``
  — fuel cell + battery (its counterpart);
* ``governed`` — the speed governor (the addition ``governor`` below);
* ``force_split`` — the constant force split of the two drive lines;
* ``braked`` — the friction brakes' force reference (the addition ``friction_brakes``).

Every form reads the measured bus demand :math:`P_{req} = u_{bus}\\,i_{load}` and the states
of charge, and returns the bus-side power references of the sources.  `make_strategy` sets one
up for a configuration of the truck and a mode (`models.truck.plant.TruckSpec.strategy`), its
cycle averages designed from the demand (`design_averages`); `with_force_split` adds the
constant force split of the two drive lines, so that one block feeds both couplings of the
control.

Modes.  ``TruckSpec(strategy="paper")`` (``--set strategy=paper``): rules 1–3 below and
nothing else.  ``strategy="limits"`` (the default): the same rules with every addition below
on.  Each addition is a field of `TruckSpec` (on, off, or None for the mode's default), so
any mix can be run; `models.truck.plant.ADDITIONS` lists them with their reasons.

Rules as written in section 4.1 (Figures 8–9 are not in the text); the numbering is this
project's (the paper numbers the fuel cell's rule 1 and bullets the rest):

1. The fuel cell starts when :math:`P_{req}` exceeds the cycle's average demand
   :math:`\\bar P_{req}`; from then on it delivers the Butterworth low-pass-filtered
   demand, :math:`P_{fc} = P_{low\\text{-}pass\\_req}`, within the stack's range
   (0 … its largest bus power).
2. :math:`P_{bat\\_cap} = P_{req} - P_{fc}`.  When it is positive: USOC below 0.4 → the
   battery delivers all of it; otherwise, above the average hybrid demand
   :math:`\\bar P_{bat\\_cap}` the battery takes 2/5 and the ultracapacitor 3/5, below it the
   ultracapacitor takes all.  When it is negative (braking, or the fuel cell above the
   demand): USOC above 0.8 → all of it charges the battery, otherwise the ultracapacitor.
3. Two sources (section 4.2's counterpart): the battery delivers or absorbs all of
   :math:`P_{bat\\_cap}`.

Readings made where the text is silent (also in `models.truck.plant`):

* :math:`\\bar P_{req}` is the time average of the signed bus demand over the cycle (the net
  energy the fuel cell has to supply per second); :math:`\\bar P_{bat\\_cap}` is the mean of
  the positive part of :math:`P_{bat\\_cap}` over the instants where it is positive,
  computed beforehand from the cycle's demand with the same fuel-cell rule (`design`).
* Once started the fuel cell is not stopped within a run (no start–stop cycle, Table 2).
* What lies beyond a storage's SOC window or power limit is reported as ``p_short``
  (positive: demand beyond the limits; negative: braking power beyond them) and integrated
  in ``e_short_pos`` / ``e_short_neg``.  It is still delivered — by the battery when there
  is one (it is the branch that takes the rest of the bus current, the fuel cell and the
  ultracapacitor following their references), otherwise (no battery trailer) by the
  ultracapacitor — so no energy is lost silently: the report says how much was taken
  beyond the limits.

Additions (each a `TruckSpec` field, all on in the mode ``limits``, all off in ``paper``):

* ``idle_floor``: once on, the stack is held at or above 5 % of 130 kW, below which
  Table 2 counts it as idling (``p_fc_min``; 0 without it).
* ``saturation``: a storage outside its SOC window or power limit passes the rest to the
  other storage, then to the fuel cell's margin (`split_three`, `split_two`); only what
  none can take is ``p_short``.  Why: under the rules alone (the paper mode) the
  storages take about 13 MJ beyond their limits over C-WTVC and the battery falls to BSOC
  0.33 (docs/truck_ems.md, ``benchmarks/truck_compare.py``).
* ``soc_envelopes``: a storage's discharge limit falls linearly to zero over the last
  ``soc_band`` (0.02) above its lower SOC limit and is zero over the last quarter of that
  band; its charge limit likewise below the upper limit (`envelope`).  Why: as switches
  the limits chatter at the strategy's 0.1 s sample, and the battery, which takes the rest
  of the bus current, overshoots them by what the speed loop's transients ask within one
  sample; the quarter band left (0.005 of SOC) absorbs that overshoot.  The paper's
  thresholds 0.4 / 0.8 on USOC (rule 2) are unchanged; the envelope acts on USOCmin /
  USOCmax (Table 7) and BSOCmin / BSOCmax (Table 6).  Off: switches at the limits.
* ``governor``: the strategy supplies the vehicle's speed reference: the profile (C-WTVC)
  where the sources can give the power it needs within their limits, and otherwise the
  speed the available power reaches (`govern`), with the available power the fuel cell's
  maximum plus the storages' envelopes, times a planning margin (0.95) left to the speed
  loop.  Why: the paper's strategy has no answer when the demand exceeds what the sources
  can give within their limits (on C-WTVC's motorway part the stack of Table 1 gives
  92.8 kW at the bus and the demand is higher for minutes); a vehicle that does not take
  energy it does not have falls behind its cycle.  The governor integrates how far
  (``x_behind``, m) and how long (``t_limited``, s).  What the speed loop's transients
  still ask beyond the envelopes is ``p_short``, delivered by the battery as above.
* ``fcuc_rule``, *the fuel cell + ultracapacitor form* (an ordinary trailer, or none:
  ``has_battery`` False).  The paper's rules give the battery a part (2/5 above the
  average hybrid demand, all of it below USOC 0.4, all the negative part above USOC 0.8);
  without a battery that part goes to the running fuel cell within its window (floor …
  maximum), not to the ultracapacitor; the ultracapacitor discharges down to the rule's
  0.4 (its envelope's floor), not to Table 7's 0.25, and the governor counts its power
  down to there; the stack also starts (rule 1's latch) when the demand exceeds what the
  ultracapacitor alone can give within its limits.  Why: the ultracapacitor is then the
  branch that takes the rest of the bus current (every transient of the speed loop and of
  the stack), and its converter's inductor current is the bus current over its ratio
  :math:`m = u_c / u_{bus}`.  Under the paper's rules the battery's part spilled to it:
  with a loaded trailer it carried all the motorway demand the low-pass stack did not,
  fell below USOC 0.35 (u_c 70 V, m 0.16, 800 A) within 35 s, a current step then drove
  its converter's ratio to zero (the current loop's voltage at its lower limit: the
  headroom is u_c itself) and the bus collapsed (to −10⁸ V), at 0.5 ms as at 2.5 ms.  Held
  at USOC ≥ 0.4 (m ≥ 0.2) with the stack carrying the demand, the bus holds (407.8–409.5 V
  on a 4 km motorway piece at 80 km/h) and the vehicle falls behind to the speed the stack
  holds (66.8 km/h with an 18 t combination).
* ``friction_brakes`` (``with_brakes``; the plant has them with this addition): the
  braking force the storages cannot take within their charge envelopes goes to the
  brakes, :math:`F_{fb} = \\min(F_{dem} + F_{regen}, 0)` with :math:`F_{regen}` the force
  whose power at the bus is ``regen_margin`` (0.9) of what the storages can take
  (`friction_force`).  ``F_dem`` is the force reference of the wheels and brakes together
  (the braking distribution at ``brakes``, as in ``models.gallery.bev_pmsm``); the traction
  path takes the rest.  The brakes' energy is ``e_friction`` (and the audit's loss of
  ``fb``).  Why: without friction brakes the battery, which takes the rest of the bus
  current, absorbed the braking power beyond its charge limit (590 kJ over C-WTVC for the
  two-source truck), beyond its limits.

Filter: second-order Butterworth (`scipy.signal.butter`), transposed direct form II in
the discrete states ``z1, z2``, sampled every ``sample_time``:

.. math::
    y_n = b_0 x_n + z_{1}, \\quad z_{1} \\leftarrow b_1 x_n - a_1 y_n + z_{2}, \\quad
    z_{2} \\leftarrow b_2 x_n - a_2 y_n

Second order because it is the lowest order whose response to a demand step has a
continuous slope (the fuel cell's load variation, Table 2's :math:`t_2`, starts from zero)
while adding little delay; the cut-off is chosen in `models.truck.plant`.
"""
from __future__ import annotations

import math
from collections.abc import Callable
from typing import Literal

import numba
import numpy as np
from pydantic import Field, model_validator
from scipy import signal

from emr import DefinitionError, Params, Var, computes
from emr.params import build_params
from inversion.strategy import RuleBasedStrategy

from .components import LithiumPack, UltracapacitorPack
from .plant import GRAVITY, Configuration, TruckSpec, fc_stack

#: Strategy sample time [s]: the filter's cut-off is in mHz, 10 Hz is ample.
SAMPLE_TIME = 0.1


def butterworth(cutoff_hz: float, sample_time: float = SAMPLE_TIME, order: int = 2):
    """Coefficients ``(b, a)`` of a digital low-pass Butterworth filter (`scipy.signal.butter`).

    Parameters
    ----------
    cutoff_hz : float
        -3 dB frequency [Hz].
    sample_time : float
        Sampling period [s].
    order : int
        Filter order (the strategy blocks use 2).
    """
    fs = 1.0 / sample_time
    if not 0.0 < cutoff_hz < 0.5 * fs:
        raise ValueError(f"cut-off {cutoff_hz} Hz must lie in (0, {0.5 * fs}) Hz for a sample time of "
                         f"{sample_time} s")
    b, a = signal.butter(order, cutoff_hz, btype="low", fs=fs)
    return np.asarray(b, float), np.asarray(a, float)


@numba.njit(cache=False)
def _headroom(p, lo, hi):
    """Part of ``p`` inside ``[lo, hi]`` and the rest."""
    q = min(max(p, lo), hi)
    return q, p - q


@numba.njit(cache=False)
def envelope(soc, soc_min, soc_max, band, p_dis, p_ch):
    """Power envelope ``(discharge limit, -charge limit)`` of a storage at ``soc`` [W].

    ``band = 0``: the limits of section 4.1 as switches, full power on the allowed side of
    each SOC limit and none past it.  ``band > 0`` (the addition ``soc_envelopes``, module docstring):
    the limit falls linearly to zero over the last ``band`` before each SOC limit and is
    zero over its last quarter,

    .. math:: P_{dis} = P_{dis,max}\\,\\operatorname{clip}\\left(\\frac{4}{3}\\left(
              \\frac{SOC - SOC_{min}}{b} - \\frac14\\right), 0, 1\\right)

    and likewise for charging towards :math:`SOC_{max}`.
    """
    if band <= 0.0:
        dis = p_dis if soc > soc_min else 0.0
        ch = p_ch if soc < soc_max else 0.0
    else:
        dis = p_dis * min(max(((soc - soc_min) / band - 0.25) / 0.75, 0.0), 1.0)
        ch = p_ch * min(max(((soc_max - soc) / band - 0.25) / 0.75, 0.0), 1.0)
    return dis, -ch


@numba.njit(cache=False)
def split_three(p_req, p_fc0, usoc, bsoc, fc_on, p_avg_hyb, bat_share, usoc_low, usoc_high,
                usoc_min, usoc_max, bsoc_min, bsoc_max, p_cap_max, p_bat_dis, p_bat_ch, p_fc_max, has_bat,
                band=0.0, p_fc_min=0.0, saturate=1.0, fcuc=0.0):
    # p_cap_max is the power limit at the present USOC (a current limit times u_c)
    """The three-source rules with saturation; returns ``(p_fc, p_bat, p_cap, p_short)`` [W].

    See the module docstring for the rules; each storage's envelope is
    ``[-charge limit, discharge limit]``, zeroed on the side its SOC window forbids.  What
    neither storage nor the fuel cell's margin can take is put on the battery when there is
    one (it holds the energy; the ultracapacitor, the bus slack, would collapse) and
    returned as ``p_short``.

    Without the battery and with ``fcuc`` (the addition ``fcuc_rule`` of the module
    docstring) the part the rules give the battery goes to the running fuel cell, within
    ``[p_fc_min, p_fc_max]``, and the ultracapacitor discharges down to ``usoc_low``, not
    ``usoc_min``.

    ``saturate = 0`` (the paper mode): no cascade, each source gets what rules 1–2 give it
    (the battery's part to nobody without a battery: the ultracapacitor, the bus's slack,
    takes it); ``p_short`` is then what lies beyond the storages' limits in those parts.
    """
    hyb = p_req - p_fc0
    if hyb > 0.0:
        if usoc < usoc_low:
            bat, cap = hyb, 0.0
        elif hyb > p_avg_hyb:
            bat, cap = bat_share * hyb, (1.0 - bat_share) * hyb
        else:
            bat, cap = 0.0, hyb
    else:
        if usoc > usoc_high:
            bat, cap = hyb, 0.0
        else:
            bat, cap = 0.0, hyb
    fc = p_fc0
    cap_floor = usoc_min
    if has_bat < 0.5 and fcuc > 0.5:
        cap_floor = usoc_low
        if fc_on > 0.5:
            fc, bat = _headroom(fc + bat, p_fc_min, p_fc_max)
    cap_hi, cap_lo = envelope(usoc, cap_floor, usoc_max, band, p_cap_max, p_cap_max)
    bat_hi, bat_lo = envelope(bsoc, bsoc_min, bsoc_max, band, p_bat_dis, p_bat_ch)
    if saturate < 0.5:
        short = bat - _headroom(bat, bat_lo, bat_hi)[0] + cap - _headroom(cap, cap_lo, cap_hi)[0]
        if has_bat < 0.5:
            bat = 0.0
        return fc, bat, cap, short
    bat, rest = _headroom(bat, bat_lo, bat_hi)
    cap, rest = _headroom(cap + rest, cap_lo, cap_hi)
    bat, rest = _headroom(bat + rest, bat_lo, bat_hi)
    if fc_on > 0.5:
        fc, rest = _headroom(fc + rest, 0.0, p_fc_max)
    if has_bat > 0.5:
        bat += rest
    return fc, bat, cap, rest


@numba.njit(cache=False)
def split_two(p_req, p_fc0, bsoc, fc_on, bsoc_min, bsoc_max, p_bat_dis, p_bat_ch, p_fc_max, band=0.0,
              saturate=1.0):
    """The two-source rule with saturation; returns ``(p_fc, p_bat, p_short)`` [W].

    ``saturate = 0`` (the paper mode): the battery gets all of :math:`P_{req} - P_{fc}` and
    ``p_short`` is the part of it beyond the battery's limits.
    """
    bat_hi, bat_lo = envelope(bsoc, bsoc_min, bsoc_max, band, p_bat_dis, p_bat_ch)
    bat, rest = _headroom(p_req - p_fc0, bat_lo, bat_hi)
    fc = p_fc0
    if saturate < 0.5:
        return fc, bat + rest, rest
    if fc_on > 0.5:
        fc, rest = _headroom(fc + rest, 0.0, p_fc_max)
    return fc, bat, rest


# --- the addition governor: the speed governor -------------------------------------------------------
@numba.njit(cache=False)
def govern(v_gov, v_ahead, sample_time, p_avail, mass, f_roll, k_aero, eta, v_eps):
    """Next speed reference and whether the sources limit it: ``(v_next, limited)``.

    The reference follows the profile where the power the sources can give within their
    limits allows, and otherwise accelerates with what that power gives:

    .. math::
        a_{max} = \\frac{\\eta\\,P_{avail}/\\max(v, v_\\epsilon) - m g C_r - \\tfrac12\\rho C_d A v^2}{m},
        \\qquad v_{n+1} = \\min\\left(v_{prof}(t + T_s),\\; \\max(v_n + a_{max} T_s, 0)\\right)
    """
    v = max(v_gov, 0.0)
    f_res = f_roll * math.tanh(v / 0.01) + k_aero * v * v
    a_max = (eta * p_avail / max(v, v_eps) - f_res) / mass
    v_free = max(v_gov + a_max * sample_time, 0.0)
    if v_ahead <= v_free:
        return v_ahead, 0.0
    return v_free, 1.0


# --- the addition friction_brakes: the braking distribution ----------------------------------------------------
@numba.njit(cache=False)
def friction_force(f_dem, v, p_absorb, eta, margin, v_eps, f_max):
    """Friction-brake force reference [N] (<= 0): the braking force the storages cannot take.

    The storages can take :math:`P_{abs}` at the bus within their charge limits (the fuel
    cell's own power goes to zero first, as in the split's saturation); braking at
    the wheels gives the bus :math:`\\eta |F| v`, so the regenerative path takes at most
    :math:`F_{regen} = m_r P_{abs} / (\\eta \\max(v, v_\\epsilon))` and the brakes the rest,
    up to their largest force (beyond it the regenerative path takes the remainder, and the
    strategy reports it as braking beyond the limits):

    .. math:: F_{fb} = \\max(\\min(F_{dem} + F_{regen}, 0), -F_{fb,max})
    """
    f_regen = margin * max(p_absorb, 0.0) / (eta * max(abs(v), v_eps))
    return max(min(f_dem + f_regen, 0.0), -f_max)


# --- the splits and limits read from the block's parameters ---------------------------------
@numba.njit(cache=False)
def _cap_discharge(p, usoc):
    """Discharge limit of the ultracapacitor at ``usoc`` [W]: down to USOCmin, or down to the
    0.4 rule without the battery under the addition ``fcuc_rule``."""
    p_cap_max = p.i_cap_max * p.u_cap_max * max(usoc, 0.0)
    floor = p.usoc_low if p.has_battery < 0.5 and p.fcuc_rule != 0 else p.usoc_min
    return envelope(usoc, floor, p.usoc_max, p.soc_band, p_cap_max, p_cap_max)[0]


@numba.njit(cache=False)
def _three(p, p_req, p_fc_rule, usoc, bsoc, fc_on):
    p_cap_max = p.i_cap_max * p.u_cap_max * max(usoc, 0.0)
    bat_dis = p.p_bat_dis if p.has_battery > 0.5 else 0.0
    bat_ch = p.p_bat_ch if p.has_battery > 0.5 else 0.0
    return split_three(p_req, p_fc_rule, usoc, bsoc, fc_on, p.p_avg_hyb, p.bat_share, p.usoc_low,
                       p.usoc_high, p.usoc_min, p.usoc_max, p.bsoc_min, p.bsoc_max, p_cap_max,
                       bat_dis, bat_ch, p.p_fc_max, p.has_battery, p.soc_band, p.p_fc_min, p.saturate,
                       p.fcuc_rule)


@numba.njit(cache=False)
def _two(p, p_req, p_fc_rule, bsoc, fc_on):
    return split_two(p_req, p_fc_rule, bsoc, fc_on, p.bsoc_min, p.bsoc_max, p.p_bat_dis, p.p_bat_ch,
                     p.p_fc_max, p.soc_band, p.saturate)


@numba.njit(cache=False)
def _absorb_three(p, usoc, bsoc):
    p_cap_max = p.i_cap_max * p.u_cap_max * max(usoc, 0.0)
    cap_lo = envelope(usoc, p.usoc_min, p.usoc_max, p.soc_band, p_cap_max, p_cap_max)[1]
    bat_lo = 0.0
    if p.has_battery > 0.5:
        bat_lo = envelope(bsoc, p.bsoc_min, p.bsoc_max, p.soc_band, p.p_bat_dis, p.p_bat_ch)[1]
    # the fuel cell's own power goes to zero first (the saturation of the split): the storages
    # take all the braking power at the bus
    return -cap_lo - bat_lo


@numba.njit(cache=False)
def _absorb_two(p, bsoc):
    return -envelope(bsoc, p.bsoc_min, p.bsoc_max, p.soc_band, p.p_bat_dis, p.p_bat_ch)[1]


# --- the rules of the block, part by part ----------------------------------------------------
# Each is a relation of `TruckStrategy` (its name there is the key of the tables below): plain
# functions, so that the parameters choose which of them the block holds.  Rule 1: the fuel
# cell's start latch and low-pass filter (both splits).
def _p_req(p, u_bus, i_load):
    return u_bus * i_load


def _next_p_lp(p, p_req, z1):
    return p.b0 * p_req + z1


def _next_z1(p, p_req, z1, z2):
    y = p.b0 * p_req + z1
    return p.b1 * p_req - p.a1 * y + z2


def _next_z2(p, p_req, z1):
    y = p.b0 * p_req + z1
    return p.b2 * p_req - p.a2 * y


def _next_fc_on(p, fc_on, p_req):
    if fc_on > 0.5 or p_req > p.p_avg:
        return 1.0
    return 0.0


def _next_fc_on_three(p, fc_on, p_req, usoc=1.0):
    if fc_on > 0.5 or p_req > p.p_avg:
        return 1.0
    # the addition fcuc_rule: without the battery the stack also starts when the demand
    # exceeds what the ultracapacitor alone can give within its limits
    if p.has_battery < 0.5 and p.fcuc_rule != 0 and p_req > _cap_discharge(p, usoc):
        return 1.0
    return 0.0


def _p_fc_rule(p, fc_on, p_lp):
    if fc_on < 0.5:
        return 0.0
    return min(max(p_lp, p.p_fc_min), p.p_fc_max)


def _d_e_short_pos(p, p_short):
    return max(p_short, 0.0)


def _d_e_short_neg(p, p_short):
    return max(-p_short, 0.0)


def _i_fc_ref(p, p_fc_ref, u_bus):
    return p_fc_ref / max(u_bus, 1.0)


def _i_cap_ref(p, p_cap_ref, u_bus):
    return p_cap_ref / max(u_bus, 1.0)


# rules 2 and 3: the split of the hybrid demand between three or two sources, each one
# relation of several outputs (emr.computes): the split runs once a step
@computes("p_fc_ref", "p_bat_ref", "p_cap_ref", "p_short")
def _split_three(p, p_req, p_fc_rule, usoc, bsoc, fc_on):
    return _three(p, p_req, p_fc_rule, usoc, bsoc, fc_on)


@computes("p_fc_ref", "p_bat_ref", "p_short")
def _split_two(p, p_req, p_fc_rule, bsoc, fc_on):
    return _two(p, p_req, p_fc_rule, bsoc, fc_on)


# the addition governor
def _p_avail_three(p, usoc, bsoc):
    cap = _cap_discharge(p, usoc)
    bat = 0.0
    if p.has_battery > 0.5:
        bat, _ = envelope(bsoc, p.bsoc_min, p.bsoc_max, p.soc_band, p.p_bat_dis, p.p_bat_ch)
    return p.p_fc_max + cap + bat


def _p_avail_two(p, bsoc):
    bat, _ = envelope(bsoc, p.bsoc_min, p.bsoc_max, p.soc_band, p.p_bat_dis, p.p_bat_ch)
    return p.p_fc_max + bat


# the governor's two updates from one call, once a sample
@computes("next_v_gov", "next_limited")
def _governor(p, v_gov, v_ahead, p_avail):
    return govern(v_gov, v_ahead, SAMPLE_TIME, p.margin * p_avail, p.mass, p.f_roll, p.k_aero,
                  p.eta_drive, p.v_eps)


def _next_v_last(p, v_gov):
    return v_gov


def _next_t_gov(p, t):
    return t


def _v_ref(p, t, v_gov, v_last, t_gov):
    # the decided speeds joined linearly: where the profile is followed, its 1 s
    # samples fall on the governor's samples and this is the profile itself
    w = min(max((t - t_gov) / SAMPLE_TIME, 0.0), 1.0)
    return v_last + (v_gov - v_last) * w


def _d_x_behind(p, v_profile, v):
    return v_profile - v


def _d_t_limited(p, limited):
    return limited


# the wheel coupling's force split
def _k_tr(p):
    return p.k_tr


def _k_tl(p):
    return p.k_tl


# the addition friction_brakes
def _p_absorb_three(p, usoc, bsoc):
    return _absorb_three(p, usoc, bsoc)


def _p_absorb_two(p, bsoc):
    return _absorb_two(p, bsoc)


def _f_fb(p, F_dem, v_meas, p_absorb):
    return friction_force(F_dem, v_meas, p_absorb, p.eta_regen, p.regen_margin, p.v_regen_eps, p.f_fb_max)


def _d_e_friction(p, F_fb, v_meas):
    return -F_fb * v_meas


# --- the block ------------------------------------------------------------------------------
THREE, TWO = 3, 2

#: Fields of each optional part of `TruckStrategy.Params`: a part that is off keeps them at
#: their defaults, a part that is on needs those in ``_REQUIRED`` given.
_PART_FIELDS = {
    "sources": ("p_avg_hyb", "bat_share", "usoc_low", "usoc_high", "usoc_min", "usoc_max", "i_cap_max",
                "u_cap_max", "has_battery", "fcuc_rule"),
    "governed": ("mass", "f_roll", "k_aero", "eta_drive", "margin", "v_eps"),
    "force_split": ("k_tr", "k_tl"),
    "braked": ("eta_regen", "regen_margin", "v_regen_eps", "f_fb_max"),
}
#: Each part's name in messages, and the parameter that leaves it out.
_PART_LABELS = {"sources": ("the three-source split", "sources=2"), "governed": ("the speed governor", "governed=False"),
                "force_split": ("the force split", "force_split=False"), "braked": ("the friction brakes", "braked=False")}
#: Fields without a meaningful default: a part that is on needs them given, those of
#: ``_POSITIVE`` above zero (their default 0 only stands for a part that is off).
_REQUIRED = {"p_avg_hyb", "i_cap_max", "u_cap_max", "mass", "f_roll", "k_aero", "eta_drive", "k_tr", "k_tl",
             "eta_regen", "f_fb_max"}
_POSITIVE = {"i_cap_max", "u_cap_max", "mass", "eta_drive", "eta_regen", "f_fb_max"}


def _tables(sources: int, has_battery: bool, governed: bool, force_split: bool, braked: bool) -> dict:
    """Variables, measures, supplies and relations of the block for one choice of its parts.

    Each part adds its own after those of the parts before it (rules 1–3, the governor, the
    force split, the brakes), so that a block's tables are in one order whatever its parts.
    """
    three = sources == THREE
    inputs = {"u_bus": Var("V", "measured bus voltage", 0.0),
              "i_load": Var("A", "measured current drawn by the drives", 0.0),
              "bsoc": Var("-", "measured battery SOC", 0.6)}
    discrete = {"p_lp": Var("W", "low-pass-filtered demand P_low-pass_req", 0.0),
                "z1": Var("W", "filter state 1 (transposed direct form II)", 0.0),
                "z2": Var("W", "filter state 2", 0.0),
                "fc_on": Var("-", "1 once the fuel cell has started", 0.0)}
    states = {"e_short_pos": Var("J", "demand energy no source could serve within its limits", 0.0),
              "e_short_neg": Var("J", "braking energy no source could absorb within its limits", 0.0)}
    internals = {"p_req": Var("W", "measured bus demand P_req"),
                 "p_fc_rule": Var("W", "fuel-cell power of rule 1 before saturation"),
                 "p_fc_ref": Var("W", "fuel-cell power reference at the bus"),
                 "p_bat_ref": Var("W", "battery power reference at the bus")}
    measures = {"u_bus": "C_bus.u", "i_load": "C_bus.i_out"}
    #: the battery branch takes the rest of the bus-current reference: its converter works
    #: near a ratio of 1 whatever its SOC, whereas the ultracapacitor's ratio falls with USOC
    #: (0.12 at USOC = 0.25), where it could not hold the bus against a power step; without
    #: the battery (the tractor alone, an ordinary trailer) the ultracapacitor takes the rest
    supplies = {"i_fc_ref": "reference:dcdc_fc.i_O"}
    rules = {"p_req": _p_req, "next_p_lp": _next_p_lp, "next_z1": _next_z1, "next_z2": _next_z2,
             "next_fc_on": _next_fc_on_three if three else _next_fc_on, "p_fc_rule": _p_fc_rule,
             "d_e_short_pos": _d_e_short_pos, "d_e_short_neg": _d_e_short_neg, "i_fc_ref": _i_fc_ref}
    if three:
        inputs["usoc"] = Var("-", "measured ultracapacitor SOC", 0.7)
        internals["p_cap_ref"] = Var("W", "ultracapacitor power reference at the bus")
        measures["usoc"] = "uc.usoc"
        if has_battery:
            supplies["i_cap_ref"] = "reference:dcdc_uc.i_O"
        rules.update(i_cap_ref=_i_cap_ref, split=_split_three)
    else:
        rules.update(split=_split_two)
    if has_battery:
        measures["bsoc"] = "bat.soc"
    internals["p_short"] = Var("W", "power no source can take within its limits")
    internals["i_fc_ref"] = Var("A", "fuel-cell converter bus-current reference")
    if three:
        internals["i_cap_ref"] = Var("A", "ultracapacitor converter bus-current reference")
    if governed:
        inputs.update(v=Var("m/s", "measured vehicle speed", 0.0),
                      v_profile=Var("m/s", "speed of the profile to follow (run input)", 0.0),
                      v_ahead=Var("m/s", "speed of the profile one sample ahead (run input)", 0.0))
        discrete.update(v_gov=Var("m/s", "speed reference of the vehicle (governed profile)", 0.0),
                        limited=Var("-", "1 while the sources' limits hold the vehicle behind the profile", 0.0),
                        v_last=Var("m/s", "speed reference decided at the previous sample", 0.0),
                        t_gov=Var("s", "time of the last sample of the governor", 0.0))
        states.update(x_behind=Var("m", "distance the vehicle is behind the profile", 0.0),
                      t_limited=Var("s", "time the sources' limits held the vehicle back", 0.0))
        internals.update(p_avail=Var("W", "largest bus power the sources can give within their limits"),
                         v_ref=Var("m/s", "speed reference of the vehicle, linear between the governor's samples"))
        measures["v"] = "chassis.v"
        supplies["v_ref"] = "reference:chassis.v"
        rules.update(p_avail=_p_avail_three if three else _p_avail_two, governor=_governor,
                     next_v_last=_next_v_last, next_t_gov=_next_t_gov, v_ref=_v_ref,
                     d_x_behind=_d_x_behind, d_t_limited=_d_t_limited)
    if force_split:
        internals.update(k_tr=Var("-", "distribution criterion k_D of 'wheel_tr.F'"),
                         k_tl=Var("-", "distribution criterion k_D of 'wheel_tl.F'"))
        supplies.update(k_tr="ratio:wheel_tr.F", k_tl="ratio:wheel_tl.F")
        rules.update(k_tr=_k_tr, k_tl=_k_tl)
    if braked:
        inputs.update(F_dem=Var("N", "force reference of the wheels and brakes together", 0.0),
                      v_meas=Var("m/s", "measured vehicle speed", 0.0))
        internals.update(p_absorb=Var("W", "braking power at the bus the storages can take within their limits"),
                         F_fb=Var("N", "friction-brake force reference (<= 0)"))
        states["e_friction"] = Var("J", "energy the friction brakes took", 0.0)
        measures.update(F_dem="ref:brakes.F", v_meas="chassis.v")
        supplies["F_fb"] = "reference:fb.F"
        rules.update(p_absorb=_p_absorb_three if three else _p_absorb_two, F_fb=_f_fb, d_e_friction=_d_e_friction)
    return {"inputs": inputs, "discrete": discrete, "states": states, "internals": internals,
            "measures": measures, "supplies": supplies, "relations": rules}


def _parts_of(p) -> tuple:
    return p.sources, bool(p.has_battery), bool(p.governed), bool(p.force_split), bool(p.braked)


#: The tables of the default parameters (three sources, no optional part): what the class declares.
_DEFAULT = _tables(THREE, True, False, False, False)


class TruckStrategy(RuleBasedStrategy):
    """Energy management of the truck (section 4.1), its parts chosen by its parameters.

    One block class for every truck: its parameters choose the parts it holds, each part
    adding its variables, measures, supplies and rules to those of rules 1–3 (the module
    docstring gives the rules):

    * ``sources`` — the split of the hybrid demand: ``3``, fuel cell + ultracapacitor +
      battery (the proposed truck; ``has_battery=False``: the tractor alone or an ordinary
      trailer, the addition fcuc_rule), outputs ``p_fc_ref``, ``p_bat_ref``, ``p_cap_ref``,
      ``p_short``; ``2``, fuel cell + battery (section 4.2's counterpart), without
      ``p_cap_ref``.  Both satisfy :math:`P_{fc} + P_{bat} + P_{cap} + P_{short} = P_{req}`;
    * ``governed`` — the speed governor (the addition governor): the block supplies the reference of
      ``chassis.v``;
    * ``force_split`` — the block supplies the wheel coupling's constant force split
      (``k_tr``, ``k_tl``), so that one block feeds both couplings of the control;
    * ``braked`` — the block supplies the friction brakes' force reference (the addition friction_brakes).

    Model files name it ``TruckStrategy`` whatever its parts: the parts are parameters, and
    the block read back holds the same ones.  `make_strategy`, `with_force_split` and
    `with_brakes` set it up for a configuration of the truck.

    Which numbers are the paper's: the rules' thresholds and shares (USOC 0.4 / 0.8, 2/5 of
    the battery), BSOCmin / BSOCmax (Table 6), USOCmin / USOCmax (Table 7), the fuel cell's
    floor of 5 % (Table 2).  Assumptions (module docstring): the filter (second order, its
    cut-off chosen in `models.truck.plant`), the SOC band of the envelopes (0.02), the
    governor's margin (0.95), the brakes' regenerative margin (0.9) and the speeds below
    which the limits are read at 1 m/s.

    Examples
    --------
    >>> ems = TruckStrategy("ems", sources=2, p_avg=50e3, p_fc_max=92e3, p_bat_dis=100e3, p_bat_ch=60e3,
    ...                     **TruckStrategy.filter_params(0.01))
    >>> sorted(ems.supplies)
    ['i_fc_ref']
    """

    class Params(Params):
        # which parts the block holds
        sources: Literal[2, 3] = Field(THREE, description="sources the hybrid demand is split between: 3, fuel cell "
                                       "+ ultracapacitor + battery (section 4.1); 2, fuel cell + battery (section 4.2) "
                                       "[-]")
        governed: bool = Field(False, description="the speed governor (the addition governor): the block supplies the speed "
                               "reference of chassis.v")
        force_split: bool = Field(False, description="the block supplies the wheel coupling's force split k_tr, k_tl "
                                  "(a trailer hooked)")
        braked: bool = Field(False, description="the block supplies the friction brakes' force reference (the "
                             "addition friction_brakes)")
        saturate: bool = Field(True, description="the addition 'saturation': a storage outside its SOC window or "
                               "power limit passes the rest to the other and to the stack's margin (False: the paper "
                               "mode, each source gets what rules 1-3 give it)")
        # rule 1 and the limits of both splits
        p_avg: float = Field(description="average bus demand of the cycle, start threshold of the fuel cell [W]")
        p_fc_min: float = Field(6.5e3, ge=0, description="fuel-cell power floor once started (5 % of 130 kW) [W]")
        p_fc_max: float = Field(gt=0, description="largest fuel-cell power at the bus [W]")
        b0: float = Field(description="Butterworth numerator b0 [-]")
        b1: float = Field(description="Butterworth numerator b1 [-]")
        b2: float = Field(description="Butterworth numerator b2 [-]")
        a1: float = Field(description="Butterworth denominator a1 [-]")
        a2: float = Field(description="Butterworth denominator a2 [-]")
        cutoff_hz: float = Field(gt=0, description="cut-off of the filter (for reports) [Hz]")
        bsoc_min: float = Field(0.4, ge=0, le=1, description="battery SOC lower limit BSOCmin (Table 6) [-]")
        bsoc_max: float = Field(0.8, ge=0, le=1, description="battery SOC upper limit BSOCmax (Table 6) [-]")
        p_bat_dis: float = Field(gt=0, description="battery discharge power limit at the bus [W]")
        p_bat_ch: float = Field(gt=0, description="battery charge power limit at the bus [W]")
        soc_band: float = Field(0.0, ge=0, lt=0.2, description="SOC band over which a storage's power limit falls to "
                                "zero before its SOC limit; 0: the switches of section 4.1 [-]")
        # the three-source split (sources=3)
        p_avg_hyb: float = Field(0.0, ge=0, description="average positive hybrid demand P_avg_bat_cap; needed with "
                                 "sources=3 [W]")
        bat_share: float = Field(0.4, ge=0, le=1, description="battery share above the average hybrid demand (2/5) [-]")
        usoc_low: float = Field(0.4, ge=0, le=1, description="USOC below which the battery serves all [-]")
        usoc_high: float = Field(0.8, ge=0, le=1, description="USOC above which the battery absorbs all [-]")
        usoc_min: float = Field(0.25, ge=0, le=1, description="USOCmin (Table 7) [-]")
        usoc_max: float = Field(0.9, ge=0, le=1, description="USOCmax (Table 7) [-]")
        i_cap_max: float = Field(0.0, ge=0, description="ultracapacitor pack current limit; needed with sources=3 [A]")
        u_cap_max: float = Field(0.0, ge=0, description="ultracapacitor pack maximum voltage u_c,max; needed with "
                                 "sources=3 [V]")
        has_battery: bool = Field(True, description="False once the trailer and its battery are unhooked (sources=3)")
        fcuc_rule: bool = Field(False, description="the addition 'fcuc_rule' (sources=3, acting without the battery): "
                                "the battery's part to the stack, the ultracapacitor down to usoc_low")
        # the speed governor (governed=True)
        mass: float = Field(0.0, ge=0, description="vehicle mass of the governor's road model; needed with "
                            "governed [kg]")
        f_roll: float = Field(0.0, ge=0, description="rolling resistance m g C_r; needed with governed [N]")
        k_aero: float = Field(0.0, ge=0, description="aerodynamic coefficient ρ C_d A / 2; needed with governed "
                              "[kg/m]")
        eta_drive: float = Field(0.0, ge=0, le=1, description="drive efficiency between bus and wheel; needed with "
                                 "governed [-]")
        margin: float = Field(0.95, gt=0, le=1, description="share of the available power the governor plans with, "
                              "leaving the rest to the speed loop's transients [-]")
        v_eps: float = Field(1.0, gt=0, description="speed below which the power limit is read at v_eps [m/s]")
        # the force split (force_split=True)
        k_tr: float = Field(0.0, ge=0, description="force-split ratio k_D of the tractor (unit mass); needed with "
                            "force_split [-]")
        k_tl: float = Field(0.0, ge=0, description="force-split ratio k_D of the trailer (unit mass); needed with "
                            "force_split [-]")
        # the friction brakes (braked=True)
        eta_regen: float = Field(0.0, ge=0, le=1, description="drive efficiency between wheel and bus in braking; "
                                 "needed with braked [-]")
        regen_margin: float = Field(0.9, gt=0, le=1, description="share of the storages' charge limits the "
                                    "regenerative path plans with [-]")
        v_regen_eps: float = Field(1.0, gt=0, description="speed below which the regenerative force limit is "
                                   "read at v_regen_eps [m/s]")
        f_fb_max: float = Field(0.0, ge=0, description="largest friction-brake force; needed with braked [N]")

        @model_validator(mode="after")
        def _limits(self):
            if not self.bsoc_min < self.bsoc_max:
                raise ValueError(f"battery SOC limits contradict each other: BSOCmin = {self.bsoc_min} is not "
                                 f"below BSOCmax = {self.bsoc_max}")
            if not self.p_fc_min < self.p_fc_max:
                raise ValueError(f"fuel-cell floor {self.p_fc_min} W is not below its maximum {self.p_fc_max} W")
            if not self.usoc_min < self.usoc_low < self.usoc_high < self.usoc_max:
                raise ValueError("ultracapacitor SOC limits contradict each other: need USOCmin < 0.4-rule "
                                 f"< 0.8-rule < USOCmax, got {self.usoc_min}, {self.usoc_low}, "
                                 f"{self.usoc_high}, {self.usoc_max}")
            return self

        @model_validator(mode="after")
        def _parts(self):
            # a part that is off has no use for its fields: one given a value is a mistake
            # (a governor's mass on a block without the governor), and a part that is on
            # needs the fields without a default
            on = {"sources": self.sources == THREE, "governed": self.governed, "force_split": self.force_split,
                  "braked": self.braked}
            fields = type(self).model_fields
            problems = []
            for part, names in _PART_FIELDS.items():
                label, off = _PART_LABELS[part]
                for f in names:
                    value = getattr(self, f)
                    if not on[part]:
                        if value != fields[f].default:
                            problems.append(f"'{f}' = {value!r} is a parameter of {label}, which the block does "
                                            f"not hold ({off}): leave it out")
                    elif f in _REQUIRED and f not in self.model_fields_set:
                        problems.append(f"{label} needs '{f}' ({fields[f].description})")
                    elif f in _POSITIVE and not value > 0.0:
                        problems.append(f"{label} needs '{f}' > 0, got {value!r}")
            if self.force_split and not self.k_tr + self.k_tl > 0.0:
                problems.append(f"the force split needs ratios that do not sum to 0, got k_tr = {self.k_tr}, "
                                f"k_tl = {self.k_tl}")
            if problems:
                raise ValueError("invalid combination of parts: " + "; ".join(problems))
            return self

    kind = "strategy"
    sample_time = SAMPLE_TIME
    # the variables, measures, supplies and relations follow the parameters (`_tables`): the
    # element checks them per instance, as for a block whose ports follow its parameters
    dynamic_ports = True
    inputs = _DEFAULT["inputs"]
    discrete = _DEFAULT["discrete"]
    states = _DEFAULT["states"]
    internals = _DEFAULT["internals"]
    measures = _DEFAULT["measures"]
    supplies = _DEFAULT["supplies"]

    def __init__(self, name: str, *, inverts: str | None = None, sample_time: float | None = None, **params):
        # the tables of the chosen parts are in place before the element is built, which
        # checks them against the relations (`make_relations`)
        tables = _tables(*_parts_of(build_params(self.Params, name, params)))
        for key in ("inputs", "discrete", "states", "internals", "measures", "supplies"):
            setattr(self, key, tables[key])
        super().__init__(name, inverts=inverts, sample_time=sample_time, **params)

    def make_relations(self) -> dict[str, Callable]:
        """The rules of the parts the parameters choose (see the class docstring)."""
        return _tables(*_parts_of(self.params))["relations"]

    @property
    def parts(self) -> dict:
        """The parts this block holds: ``{"sources", "has_battery", "governed", "force_split", "braked"}``."""
        return dict(zip(("sources", "has_battery", "governed", "force_split", "braked"), _parts_of(self.params)))

    @classmethod
    def filter_params(cls, cutoff_hz: float, sample_time: float = SAMPLE_TIME) -> dict:
        """The filter fields of the parameters, designed by `butterworth`."""
        b, a = butterworth(cutoff_hz, sample_time)
        return {"b0": b[0], "b1": b[1], "b2": b[2], "a1": a[1], "a2": a[2], "cutoff_hz": cutoff_hz}


def offline_fc_power(t: np.ndarray, p_req: np.ndarray, p_avg: float, p_fc_min: float, p_fc_max: float,
                     cutoff_hz: float, sample_time: float = SAMPLE_TIME) -> tuple[np.ndarray, np.ndarray]:
    """Rule 1 applied to a demand trace sampled anywhere: ``(t_s, p_fc)`` on the strategy's grid.

    The same filter and latch as the blocks (`scipy.signal.lfilter` with the coefficients of
    `butterworth`), used to compute :math:`\\bar P_{bat\\_cap}` before a run.
    """
    b, a = butterworth(cutoff_hz, sample_time)
    ts = np.arange(t[0], t[-1] + 0.5 * sample_time, sample_time)
    x = np.interp(ts, t, p_req)
    y = signal.lfilter(b, a, x)
    on = np.maximum.accumulate(x > p_avg)
    # the block's output is the filter output of the previous sample (held), as here
    y_held = np.concatenate(([0.0], y[:-1]))
    on_held = np.concatenate(([False], on[:-1]))
    p_fc = np.where(on_held, np.clip(y_held, p_fc_min, p_fc_max), 0.0)
    return ts, p_fc


def design_averages(t: np.ndarray, p_req: np.ndarray, cutoff_hz: float, p_fc_min: float, p_fc_max: float,
           sample_time: float = SAMPLE_TIME) -> dict:
    """The cycle-dependent strategy parameters: average demand and average hybrid demand.

    Parameters
    ----------
    t, p_req : ndarray
        Bus demand of the cycle from a backward calculation [s, W].
    cutoff_hz, p_fc_min, p_fc_max : float
        Filter cut-off [Hz] and fuel-cell bounds [W].

    Returns
    -------
    dict
        ``p_avg`` (time average of the signed demand, eq. rule 1) and ``p_avg_hyb`` (mean of
        the positive hybrid demand where positive) [W].
    """
    t = np.asarray(t, float)
    p_req = np.asarray(p_req, float)
    duration = t[-1] - t[0]
    p_avg = float(np.sum(0.5 * (p_req[1:] + p_req[:-1]) * np.diff(t)) / duration)
    ts, p_fc = offline_fc_power(t, p_req, p_avg, p_fc_min, p_fc_max, cutoff_hz, sample_time)
    hyb = np.interp(ts, t, p_req) - p_fc
    pos = hyb[hyb > 0.0]
    p_avg_hyb = float(pos.mean()) if pos.size else 0.0
    return {"p_avg": p_avg, "p_avg_hyb": p_avg_hyb}


# --- the strategy of a configuration -------------------------------------------------------
def fc_bus_power_max(spec: TruckSpec | None = None) -> float:
    """Largest fuel-cell power the strategy asks at the bus [W] (stack maximum × margin × η)."""
    spec = spec or TruckSpec()
    p_stack, _ = fc_stack(spec).max_power()
    return p_stack * spec.fc_margin * spec.dcdc_efficiency


def make_strategy(cfg: Configuration, spec: TruckSpec, t, p_req, name: str = "ems", *, speed=None,
                  trailer_mass: float | None = None) -> TruckStrategy:
    """The strategy block of ``cfg``, its averages designed from the demand ``(t, p_req)``.

    Three sources with the ultracapacitor, two without.  The additions on in ``spec``
    (`models.truck.plant.TruckSpec.additions`) set its parameters: ``idle_floor`` the stack's
    floor ``p_fc_min`` (0 without it), ``saturation`` the cascade (``saturate``),
    ``soc_envelopes`` the ``soc_band`` (0: switches), ``fcuc_rule`` its rule without the
    battery; with ``governor`` and a speed profile ``speed = (times [s], speeds [m/s])`` the
    block holds the governor (``governed``) and supplies the vehicle's speed reference;
    ``trailer_mass`` is the trailer of its road model (the loaded trailer by
    default, 0 without one).  The force split and the brakes are added by
    `with_force_split` and `with_brakes`.
    """
    adds = spec.additions()
    p_fc_max = fc_bus_power_max(spec)
    p_fc_min = spec.fc_floor * spec.fc_p_max_table2 if adds["idle_floor"] else 0.0
    avg = design_averages(t, p_req, spec.cutoff_hz, p_fc_min, p_fc_max)
    bat = LithiumPack("bat")
    u_nom = 3.6 * bat.params.n_series
    common = dict(p_avg=avg["p_avg"], p_fc_min=p_fc_min, p_fc_max=p_fc_max, bsoc_min=spec.bsoc_min,
                  bsoc_max=spec.bsoc_max, p_bat_dis=spec.bat_c_dis * bat.capacity_ah * u_nom * spec.dcdc_efficiency,
                  p_bat_ch=spec.bat_c_ch * bat.capacity_ah * u_nom / spec.dcdc_efficiency,
                  saturate=adds["saturation"], **TruckStrategy.filter_params(spec.cutoff_hz, SAMPLE_TIME))
    if adds["soc_envelopes"]:
        common["soc_band"] = spec.soc_band
    if adds["governor"] and speed:
        if trailer_mass is None:
            trailer_mass = spec.m_trailer_loaded if cfg.trailer else 0.0
        m = spec.m_tractor + trailer_mass
        common.update(governed=True, mass=m, f_roll=m * GRAVITY * spec.rolling,
                      k_aero=0.5 * spec.air_density * spec.drag * spec.frontal_area,
                      eta_drive=spec.drive_efficiency, margin=spec.governor_margin)
    if cfg.ultracap:
        uc = UltracapacitorPack("uc")
        return TruckStrategy(name, sources=THREE, p_avg_hyb=avg["p_avg_hyb"], usoc_min=spec.usoc_min,
                             usoc_max=spec.usoc_max, i_cap_max=spec.uc_i_max, u_cap_max=uc.u_max,
                             has_battery=cfg.battery, fcuc_rule=adds["fcuc_rule"], **common)
    return TruckStrategy(name, sources=TWO, **common)


def _truck_strategy(strategy, what: str) -> TruckStrategy:
    if not isinstance(strategy, TruckStrategy):
        name = getattr(strategy, "name", repr(strategy))
        raise DefinitionError(f"{what}: strategy '{name}' is a {type(strategy).__name__}, not a TruckStrategy: "
                              "a strategy of your own declares that output itself")
    return strategy


def with_force_split(strategy: TruckStrategy, ratios: dict[str, float] | None) -> TruckStrategy:
    """``strategy`` also supplying the wheel coupling's force ``ratios`` (unchanged when None).

    One `inversion.derive_control` call takes one strategy block: the energy-management
    rules and the constant force split of the two drive lines are its outputs (the part
    ``force_split`` of `TruckStrategy`).
    """
    if ratios is None or "k_tr" in strategy.supplies:
        return strategy
    return _truck_strategy(strategy, "with_force_split").with_params(force_split=True, **ratios)


def with_brakes(strategy: TruckStrategy, spec: TruckSpec) -> TruckStrategy:
    """``strategy`` also supplying the friction brakes' force reference (the addition friction_brakes, the part ``braked``).

    For a plant with friction brakes (the addition ``TruckSpec.friction_brakes``): the braking force the
    storages and the fuel cell's margin cannot take within their limits goes to the brakes.
    """
    if "F_fb" in strategy.supplies:
        return strategy
    return _truck_strategy(strategy, "with_brakes").with_params(
        braked=True, eta_regen=spec.drive_efficiency, regen_margin=spec.regen_margin, f_fb_max=spec.brake_force_max)


__all__ = ["TruckStrategy", "THREE", "TWO", "envelope", "govern", "butterworth", "split_three", "split_two",
           "offline_fc_power", "design_averages", "fc_bus_power_max", "make_strategy", "with_force_split",
           "with_brakes", "friction_force", "SAMPLE_TIME"]
