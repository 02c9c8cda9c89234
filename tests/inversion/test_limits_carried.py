"""Limits carried up the chain, anti-windup on them, loop order and units (issue 19, item 2)."""
from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import pytest

from emr.examples import ev_demo
from inversion import IP, PI, PID, BacksteppingSMC, LoopSeparationWarning, derive_control

sys.path.insert(0, str(Path(__file__).resolve().parents[2] / "examples"))
from newcomers import U_BUS, LowPassSplit, bus_cycle, city_bus, fan_drive  # noqa: E402


def _bus(**kw):
    return derive_control(city_bus(), objectives={"chassis.v": bus_cycle(), "c_bus.u": U_BUS},
                          tuning=["chop_bat.m", "chop_sc.m", "chop_trac.m"], strategy=LowPassSplit("ems"),
                          limits={"chop_bat.m": (0.0, 1.0), "chop_sc.m": (0.0, 1.0), "chop_trac.m": (0.0, 1.0)}, **kw)


def test_a_given_response_time_breaking_the_loop_order_is_warned():
    with pytest.warns(LoopSeparationWarning, match=r"loop of 'c_bus.u' \(1 s\) is not shorter than that of "
                                                   r"'chassis.v' \(1 s\), which loads it through 'chop_trac.i_O'"):
        control = _bus(response_time={"chassis": 1.0, "c_bus": 1.0})
    assert control.block("ctl_c_bus").target_time == 1.0


def test_integral_states_carry_the_unit_of_what_they_integrate():
    control = derive_control(ev_demo(), {"chassis.v": 15.0}, ["chop.m"])
    assert control.block("ctl_chassis").element.states["I"].unit == "N"
    assert control.block("ctl_L").element.states["I"].unit == "V"
    smc = derive_control(ev_demo(), {"chassis.v": 15.0}, ["chop.m"],
                         controllers={"chassis": BacksteppingSMC(lam=1.0, k1=2.0, k2=0.1)})
    assert smc.block("ctl_chassis").element.states["E"].unit == "m/s·s"


def test_the_reachable_range_is_the_relations_evaluated_at_the_limits():
    # the armature current the fan drive's chopper reaches at rest: u_h ∈ [0, u_src] on 0.3 Ω, no EMF
    control = derive_control(fan_drive(), objectives={"rotor.omega": 0.0}, tuning=["chop.m"],
                             limits={"chop.m": (0.0, 1.0)})
    v = control.start_values
    u_src = v["src.u"]
    ends = sorted(v[f"ctl_arm.i_reach{k}"] for k in (0, 1))
    assert ends[0] == pytest.approx(0.0, abs=1e-9) and ends[1] == pytest.approx(u_src / 0.3, rel=1e-9)
    torque = sorted(v[f"inv_mot_T.T_reach{k}"] for k in (0, 1))
    assert torque[1] == pytest.approx(0.05 * u_src / 0.3, rel=1e-9)


@pytest.mark.slow
@pytest.mark.parametrize("law", [PI(), PID(), IP(), BacksteppingSMC(phi=0.5)], ids=lambda c: c.law)
def test_every_integrating_law_recovers_from_a_reference_beyond_reach(law):
    # 2000 rad/s is beyond what 24 V gives the fan: the loop saturates for 3 s, then is asked 200 rad/s.
    # Ramps, not steps: the sliding mode's feedforward is the rate of the reference, numpy.gradient of
    # its samples, and a step between two samples would spread a huge rate over the segments around it
    ref = ([0.0, 1.0, 3.0, 4.0, 100.0], [0.0, 2000.0, 2000.0, 200.0, 200.0])
    control = derive_control(fan_drive(), objectives={"rotor.omega": ref}, tuning=["chop.m"],
                             limits={"chop.m": (0.0, 1.0)}, controllers={"rotor": law})
    with pytest.warns(Warning):
        res = control.graph.compile(dt=1e-4, method="euler").run(8.0, inputs=control.inputs)
    w = res["rotor.omega"]
    assert w[res.t < 3.0].max() < 1000.0            # it never reached 2000 rad/s
    assert abs(w[-1] - 200.0) < 2.0                  # and was back on its reference within 4 s
    late = res.t > 6.0
    assert np.abs(w[late] - 200.0).max() < 4.0
