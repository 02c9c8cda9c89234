"""The derived control alone as C (`inversion.embedded`, ``emr export c``): compiled with the
strict flags of a target, fed the measurements and references a closed-loop run of emr
logged, it gives back the tuning inputs that run logged.

A small C driver (the API as a target uses it) reads the structs as rows of doubles on its
standard input and writes the tuning inputs on its standard output.
"""
from __future__ import annotations

import shutil
import sys
from pathlib import Path

import numpy as np
import pytest

from inversion import derive_control
from inversion.embedded import (EmbeddedError, build_driver, control_part, export_control, replay,
                                replay_deviation)

DT = 1e-4
EXAMPLES = Path(__file__).resolve().parents[2] / "examples"
needs_cc = pytest.mark.skipif(shutil.which("cc") is None, reason="no C compiler 'cc'")


def _newcomers():
    sys.path.insert(0, str(EXAMPLES))
    try:
        import newcomers
    finally:
        sys.path.remove(str(EXAMPLES))
    return newcomers


def _bike_control(reference):
    nc = _newcomers()
    return derive_control(nc.ebike(), objectives={"chassis.v": reference}, tuning=["chop.m"],
                          limits={"chop.m": (0.0, 1.0)})


@pytest.fixture(scope="module")
def bike(tmp_path_factory):
    # a ramp from rest from t = 0 (the example's reference waits 2 s): every block works at once
    control = _bike_control(([0.0, 1.0, 1000.0], [0.0, 25.0 / 3.6, 25.0 / 3.6]))
    out = tmp_path_factory.mktemp("ebike_control")
    return control, export_control(control, out, dt=DT), out


def test_the_parts_of_the_ebike_control(bike):
    control, ex, _ = bike
    part = control_part(control.graph)
    assert [p for _, p, _ in ex.tuning] == ["chop.m"]
    assert {"chassis.v", "arm.i"} <= {q for _, q in ex.measurements}
    assert [q for _, q in ex.references] == ["ref.v", "ref.v_rate"]
    assert all(not q.startswith(("ctl_", "inv_")) for q in part.measurements)
    header = ex.header.read_text()
    # every field documented with its unit
    assert "double chassis_v;  /* chassis.v [m/s] vehicle speed */" in header
    assert "double chop_m;  /* chop.m = inv_chop_u_h.m_ref [-]" in header
    assert "ctl_chassis.kp: proportional gain" in header


@needs_cc
def test_the_ebike_control_in_c_gives_back_the_logged_tuning_inputs(bike):
    control, ex, out = bike
    exe = build_driver(ex, out)
    # the plain-Python loop: the numba loop's numbers bit for bit, without its compile
    res = control.graph.compile(dt=DT, method="euler", engine="python").run(0.4, control.inputs, log_every=1)
    got = replay(ex, exe, res)
    assert replay_deviation(ex, got, res) <= 1e-9
    # a test that can fail: the ratio moves at most steps (the rider helps: it stays small)
    assert np.count_nonzero(np.diff(res["chop.m"])) > 1000 and res["chassis.v"][-1] > 0.1


@pytest.mark.slow
@needs_cc
def test_the_ebike_control_of_the_example_over_its_ramp(tmp_path):
    nc = _newcomers()
    control = _bike_control(nc.bike_reference())
    ex = export_control(control, tmp_path, dt=DT)
    exe = build_driver(ex, tmp_path)
    res = control.graph.compile(dt=DT, method="euler").run(15.0, control.inputs, log_every=1)
    assert replay_deviation(ex, replay(ex, exe, res), res) <= 1e-9
    assert abs(res["chassis.v"][-1] - nc.V_BIKE) < 0.05


def test_a_graph_without_control_is_refused():
    from emr.examples import ev_demo

    with pytest.raises(EmbeddedError, match="no control block"):
        control_part(ev_demo())


@pytest.mark.slow
@needs_cc
def test_the_fchev_control_in_c_gives_back_the_logged_tuning_inputs(tmp_path):
    from emr.cli import load_model

    control = derive_control(load_model("fchev"))
    ex = export_control(control, tmp_path, dt=DT)
    assert {p for _, p, _ in ex.tuning} == {"chop_fc.m", "chop_bat.m", "chop_sc.m", "drive.u_ref"}
    exe = build_driver(ex, tmp_path)
    # the first 30 s of WLTC 3b: the car leaves rest at 11 s, the strategy changes mode
    res = control.graph.compile(dt=DT, method="euler").run(30.0, control.inputs, log_every=1)
    got = replay(ex, exe, res)
    assert replay_deviation(ex, got, res) <= 1e-9
    assert res["chassis.v"].max() > 3.0
