"""A user conversion that declares no inverse is inverted numerically, inside the compiled loop."""
import numpy as np
import pytest
from scipy.optimize import brentq

import emr
from emr.library import DCMachine, Inductor, ShaftInertia, TorqueLoad, VoltageSource
from inversion import NumericInversionWarning, derive_control


class SoftChopper(emr.MonoConversion):
    """A converter whose voltage ratio is a cubic of its duty cycle (no inverse declared).

    .. math:: g(m) = m + 0.2 m^3, \\qquad u_h = g(m)\\,u_{bus}, \\qquad i_O = g(m)\\,i_L
    """

    ports = {"in": emr.Port(emr.ELECTRICAL, emr.IN, emr.EFFORT, effort="u_h", flow="i_L"),
             "out": emr.Port(emr.ELECTRICAL, emr.OUT, emr.FLOW, effort="u_bus", flow="i_O")}
    inputs = {"m": emr.Var("-", "duty cycle", required=True)}

    @staticmethod
    def u_h(p, m, u_bus):
        return (m + 0.2 * m * m * m) * u_bus

    @staticmethod
    def i_O(p, m, i_L):
        return (m + 0.2 * m * m * m) * i_L


def soft_drive():
    g = emr.Graph("soft-drive")
    g.chain(VoltageSource("src", voltage=30.0, resistance=0.01), Inductor("L", inductance=5e-3, resistance=0.05),
            SoftChopper("chop"), DCMachine("mot", k=0.5),
            ShaftInertia("shaft", inertia=0.05, friction=0.01, initial_speed=100.0),
            TorqueLoad("load", torque=2.0, viscous=0.02))
    return g


def derive():
    return derive_control(soft_drive(), {"shaft.omega": None}, ["chop.m"],
                          limits={"chop.m": (0.0, 1.0), "L.i": (-50.0, 50.0)}, response_time=0.5)


def test_missing_inverses_warn_and_name_the_element():
    with pytest.warns(NumericInversionWarning) as caught:
        control = derive()
    messages = [str(w.message) for w in caught]
    assert any("'chop' (SoftChopper) declares no inverse inv__u_h__m" in m and "Newton" in m for m in messages)
    assert any("inv__i_O__i_L" in m and "affine" in m for m in messages)
    assert control.block("inv_chop_u_h").method == "newton"
    assert control.block("inv_chop_i_O").method == "affine"


@pytest.mark.parametrize("u_h, u_bus", [(10.0, 50.0), (40.0, 50.0), (59.9, 50.0), (1.0, 80.0)])
def test_newton_inverse_composed_with_the_model_is_the_identity(u_h, u_bus):
    with pytest.warns(NumericInversionWarning):
        control = derive()
    blk = control.block("inv_chop_u_h").element
    rel = blk.relations["m_raw"]   # the inverse before the limits (m_ref clips it)
    p = blk.params.as_tuple()
    m = rel(p, u_h, u_bus, 0.5)          # (p, y_ref, held u_bus, previous output)
    assert SoftChopper.u_h(None, m, u_bus) == pytest.approx(u_h, rel=1e-9)
    # the same root scipy finds
    assert m == pytest.approx(brentq(lambda x: SoftChopper.u_h(None, x, u_bus) - u_h, 0.0, 1.0), rel=1e-9)


def test_newton_inverse_saturates_an_unreachable_reference():
    with pytest.warns(NumericInversionWarning):
        control = derive()
    blk = control.block("inv_chop_u_h").element
    p = blk.params.as_tuple()
    assert blk.relations["m_raw"](p, 500.0, 50.0, 0.5) == 1.0   # g(1) u_bus = 60 V < 500 V: held at the limit
    assert blk.relations["m_raw"](p, 20.0, 0.0, 0.5) == pytest.approx(0.5)  # singular (u_bus = 0): kept


@pytest.mark.slow
def test_closed_loop_with_a_numeric_inverse_tracks_a_step():
    with pytest.warns(NumericInversionWarning):
        control = derive()
    sim = control.graph.compile(dt=1e-4, method="euler")
    t = np.array([0.0, 0.2, 0.2001, 1.5])
    res = sim.run(1.5, inputs={"ref.omega": (t, np.array([100.0, 100.0, 105.0, 105.0]))})
    assert abs(res.final("shaft.omega") - 105.0) < 1e-3
    out = res.t[(res.t > 0.2) & (np.abs(res["shaft.omega"] - 105.0) > 0.1)]
    assert out[-1] - 0.2 == pytest.approx(0.5, rel=0.1)
    m = res.final("chop.m")
    assert SoftChopper.u_h(None, m, res.final("mot.u")) == pytest.approx(res.final("chop.u_h"))
