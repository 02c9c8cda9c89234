"""The derived control alone as C (`inversion.embedded`, ``emr export c``): compiled with the
strict flags of a target, fed the measurements and references a closed-loop run of emr
logged, it gives back the tuning inputs that run logged.

A small C driver (the API as a target uses it) reads the structs as rows of doubles on its
standard input and writes the tuning inputs on its standard output.
"""
from __future__ import annotations

import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest



from inversion import derive_control  # noqa: E402
from inversion.embedded import EmbeddedError, control_part, export_control  # noqa: E402

STRICT = ["-std=c99", "-Wall", "-Wextra", "-Werror", "-pedantic"]
DT = 1e-4
EXAMPLES = Path(__file__).resolve().parents[2] / "examples"

DRIVER = """#include <stdio.h>
#include "{n}_control.h"
int main(void) {{
  {n}_state s; {n}_measurements m; {n}_references r; {n}_tuning_inputs u;
  {n}_init(&s, &{n}_default_params);
  while (fread(&m, sizeof m, 1, stdin) == 1 && fread(&r, sizeof r, 1, stdin) == 1) {{
    {n}_step(&s, &m, &r, &u);
    fwrite(&u, sizeof u, 1, stdout);
  }}
  return 0;
}}
"""

needs_cc = pytest.mark.skipif(shutil.which("cc") is None, reason="no C compiler 'cc'")


def build_driver(ex, directory: Path) -> Path:
    """The driver of export ``ex``, compiled with the strict flags."""
    drv = directory / "driver.c"
    drv.write_text(DRIVER.format(n=ex.name), encoding="utf-8")
    exe = directory / "driver"
    subprocess.run(["cc", *STRICT, "-O2", "-ffp-contract=off", str(ex.source), str(drv), "-o", str(exe), "-lm"],
                   check=True, capture_output=True, text=True)
    return exe


def replay(ex, exe: Path, res) -> np.ndarray:
    """The tuning inputs the driver gives for the logged measurements and references of ``res``."""
    n = len(res.t)
    cols = [res[q] for _, q in ex.measurements] or [np.zeros(n)]
    cols += [res[q] for _, q in ex.references] or [np.zeros(n)]
    feed = np.column_stack(cols).astype("<f8")
    out = subprocess.run([str(exe)], input=feed.tobytes(), capture_output=True, check=True).stdout
    return np.frombuffer(out, dtype="<f8").reshape(n, -1)


def max_rel_dev(ex, got, res) -> float:
    # the last row is left out: a run's final row is evaluated without the update of the
    # sampled blocks due at that step, which the control (going on) makes
    devs = [np.max(np.abs(got[:-1, k] - res[q][:-1]) / np.maximum(1.0, np.abs(res[q][:-1])))
            for k, (_, _, q) in enumerate(ex.tuning)]
    return float(max(devs))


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
    assert max_rel_dev(ex, got, res) <= 1e-9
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
    assert max_rel_dev(ex, replay(ex, exe, res), res) <= 1e-9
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
    assert max_rel_dev(ex, got, res) <= 1e-9
    assert res["chassis.v"].max() > 3.0
