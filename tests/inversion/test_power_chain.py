"""Tuning paths stay on the power chain: a source is an end, never a link (docs/inversion.md)."""
from __future__ import annotations

import pytest

import emr
from emr import EFFORT, ELECTRICAL, FLOW, IN, OUT, MonoConversion, Port, Var
from emr.library import Chassis, Chopper, DCMachine, Gearbox, Inductor, RoadLoad, VoltageSource, Wheel
from inversion import OffChainPathWarning, derive_control
from inversion.paths import find_path, off_chain


class CurrentRatio(MonoConversion):
    """A user's converter whose ratio sets the current only: :math:`u_h = u_{bus}`, :math:`i_O = m\\,i_L`."""

    ports = {"in": Port(ELECTRICAL, IN, EFFORT, effort="u_h", flow="i_L"),
             "out": Port(ELECTRICAL, OUT, FLOW, effort="u_bus", flow="i_O")}
    inputs = {"m": Var("-", "current ratio", required=True)}
    mirror = True

    @staticmethod
    def u_h(p, u_bus):
        return u_bus

    @staticmethod
    def i_O(p, m, i_L):
        return m * i_L


def _drive(converter):
    g = emr.Graph("drive")
    g.chain(VoltageSource("bat", voltage=48.0, resistance=0.1), converter, Inductor("L", inductance=1e-3,
                                                                                   resistance=0.05),
            DCMachine("mot", k=0.2), Gearbox("gear", ratio=8.0), Wheel("wheel", radius=0.3),
            Chassis("chassis", mass=200.0), RoadLoad("road", mass=200.0))
    return g


def test_sources_are_off_the_chain_but_at_its_ends():
    vg = _drive(Chopper("chop")).variables()
    off = off_chain(vg)
    assert "bat.u" in off and "source 'bat'" in off["bat.u"]
    assert not any(n.startswith("chop.") or n.startswith("L.") for n in off)


def test_the_only_path_through_a_source_is_taken_with_a_warning():
    g = _drive(CurrentRatio("conv"))
    # the ratio reaches the inductor only through the battery's resistance: i_O → bat.u → u_h
    with pytest.warns(OffChainPathWarning, match=r"crosses bat\.u"):
        p = find_path(g.variables(), "conv.m", "chassis.v", graph="drive")
    assert p.variables[:4] == ["conv.m", "conv.i_O", "bat.u", "conv.u_h"]
    assert p.off_chain == ("bat.u",) and p.why.startswith("no path on the power chain")


def test_describe_says_why_each_path_was_chosen():
    control = derive_control(_drive(Chopper("chop")), objectives={"chassis.v": 5.0}, tuning=["chop.m"],
                             limits={"chop.m": (0.0, 1.0)})
    text = control.describe()
    assert "why: the only path on the power chain (2 accumulation(s): L.i, chassis.v)" in text
    assert "refused: 1 path(s) through a variable of source 'bat'" in text


def test_emr_control_shows_paths_limits_and_anti_windup(capsys):
    from emr.cli import main

    assert main(["control", "inversion.examples:dc_drive"]) == 0
    out = capsys.readouterr().out
    assert "why: " in out and "anti-windup: back-calculation" in out
    assert "chop.m_ref limited to [0, 1] as given" in out


def test_an_objective_far_from_its_reference_ramps_up_to_it():
    from inversion import InitialStateWarning

    with pytest.warns(InitialStateWarning, match=r"its reference ramps from 0 to 5 m/s over ([0-9.]+) s"):
        control = derive_control(_drive(Chopper("chop")), objectives={"chassis.v": 5.0}, tuning=["chop.m"],
                                 limits={"chop.m": (0.0, 1.0)})
    times, values = control.inputs["ref.v"]
    settling = control.block("ctl_chassis").settling_time
    assert list(values) == [0.0, 5.0] and times[0] == 0.0 and times[1] >= settling
    # the ramp's rate is fed to the laws that use it, then nothing
    rate_t, rate_v = control.inputs["ref.v_rate"]
    assert list(rate_t) == [0.0, times[1], times[1]] and rate_v[0] == pytest.approx(5.0 / times[1])
    assert rate_v[-1] == 0.0
