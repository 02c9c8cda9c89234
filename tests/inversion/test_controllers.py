"""Control laws: tuning to a settling time, gain checks, the nominal loop."""
import math

import pytest

from inversion import IP, PI, PID, BacksteppingSMC, GainError, P, SlidingMode
from inversion.laws import CONTROLLERS
from inversion.laws import _P, _nominal_function


@pytest.mark.parametrize("law", CONTROLLERS)
@pytest.mark.parametrize("c, t_s", [(1500.0, 2.0), (2e-3, 0.01), (0.05, 0.5)])
def test_tuning_meets_the_settling_time(law, c, t_s):
    ctl = law().tune(c, t_s)
    assert ctl.tuned
    assert ctl.settling_time(c) == pytest.approx(t_s, rel=0.02)


def test_pi_gains_follow_the_storage_coefficient():
    ctl = PI().tune(2e-3, 0.1)
    omega = 5.385 / 0.1
    assert ctl.kp == pytest.approx(2 * 2e-3 * omega, rel=1e-3)
    assert ctl.ki == pytest.approx(2e-3 * omega ** 2, rel=2e-3)


def test_given_gains_are_kept_by_the_tuning():
    ctl = PI(kp=3.0).tune(1.0, 1.0)
    assert ctl.kp == 3.0 and ctl.ki > 0


def nominal_peak(ctl, c=1.0, t_end=10.0, dt=1e-4):
    """Peak of the nominal loop c dx/dt = q for a unit step (forward Euler)."""
    fn = _nominal_function(ctl)
    p = _P({k: v for k, (v, _) in ctl.params(c).items()})
    states = list(ctl.initial_states(c, 0.0).values())
    x, peak = 0.0, 0.0
    for _ in range(int(t_end / dt)):
        q, ds = fn(p, 1.0, x, 0.0, *states)
        x += dt * q / c
        states = [s + dt * d for s, d in zip(states, ds)]
        peak = max(peak, x)
    return peak


def test_ip_has_no_overshoot_and_pi_has_its_zero():
    # same double pole; the PI's zero gives 1 + e^-2 = 13.5 % overshoot, the IP none
    assert nominal_peak(PI().tune(1.0, 1.0)) == pytest.approx(1.0 + math.exp(-2.0), rel=2e-3)
    assert nominal_peak(IP().tune(1.0, 1.0)) < 1.0 + 1e-6
    assert IP._unit_settling() > PI._unit_settling()


def test_backstepping_reads_the_integral_surface():
    # λ = k1 = ω: with the exact inversion the nominal loop is the double pole of (s + ω)^2
    ctl = BacksteppingSMC(k2=0.0).tune(1.0, 1.0)
    assert ctl.lam == ctl.k1
    assert "sigma = e + p.lam * E" in ctl.q_source()[0]


def test_settling_time_needs_every_gain():
    with pytest.raises(GainError, match=r"PI: settling time needs every gain \(missing: ki\)"):
        PI(kp=1.0).settling_time(1.0)


@pytest.mark.parametrize("ctl, match", [
    (P(kp=0.0), r"P controller of 'L': gain kp .* must be > 0, got 0\.0"),
    (PID(kp=1.0, ki=1.0, kd=-1.0, tf=0.1), r"gain kd .* must be >= 0"),
    (PID(kp=1.0, ki=1.0, kd=1.0, tf=0.0), r"gain tf .* must be > 0"),
    (IP(kp=1.0, ki=0.0), r"IP controller of 'L': gain ki .* must be > 0"),
    (SlidingMode(k1=0.0, k2=0.0), r"k1 and k2 cannot both be 0"),
    (SlidingMode(k1=1.0, k2=1.0, phi=-0.1), r"gain phi .* must be >= 0"),
    (PI(kp=math.inf, ki=1.0), r"gain kp .* must be a finite number"),
    (PI(kp=1.0, ki=1.0, tt=-1.0), r"anti-windup time tt must be > 0"),
])
def test_bad_gains(ctl, match):
    with pytest.raises(GainError, match=match):
        ctl.validate("L")


def test_describe():
    assert PI(kp=2.0, ki=3.0).describe() == "PI(kp=2, ki=3)"
    assert PI().describe() == "PI(kp=auto, ki=auto)"
