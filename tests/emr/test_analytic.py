"""Reference systems against analytic solutions, with Euler, RK4 and a scipy method."""
from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.linalg import expm
from scipy.sparse.linalg import expm_multiply

import emr
from emr.library import VoltageSink, ForceSource as Force
from emr.library import Chassis, DCMachine, Inductor, RoadLoad, ShaftInertia, TorqueLoad, VoltageSource


# --- RL circuit: E, R_s → L, R → short --------------------------------------------------
E, RS, L, R = 12.0, 0.5, 2e-3, 1.5
TAU_RL = L / (RS + R)


def rl_graph():
    g = emr.Graph("rl")
    g.chain(VoltageSource("bat", voltage=E, resistance=RS), Inductor("L", inductance=L, resistance=R),
            VoltageSink("short"))
    return g


def rl_exact(t):
    return E / (RS + R) * (1.0 - np.exp(-t / TAU_RL))


# --- DC machine: E, R_s → L_a, R_a → k → J, f → T_0 + b Ω -----------------------------
DCM = dict(E=48.0, Rs=0.05, La=1e-3, Ra=0.2, k=0.12, J=2e-3, f=1e-3, T0=0.2, b=2e-3)


def dcm_graph():
    d = DCM
    g = emr.Graph("dc-machine")
    g.chain(VoltageSource("bat", voltage=d["E"], resistance=d["Rs"]),
            Inductor("L", inductance=d["La"], resistance=d["Ra"]), DCMachine("mot", k=d["k"]),
            ShaftInertia("J", inertia=d["J"], friction=d["f"]), TorqueLoad("load", torque=d["T0"], viscous=d["b"]))
    return g


def dcm_exact(t):
    """x = [i, Ω] of the linear system x' = A x + c, from the matrix exponential of [[A, c], [0, 0]]."""
    d = DCM
    A = np.array([[-(d["Rs"] + d["Ra"]) / d["La"], -d["k"] / d["La"]],
                  [d["k"] / d["J"], -(d["f"] + d["b"]) / d["J"]]])
    c = np.array([d["E"] / d["La"], -d["T0"] / d["J"]])
    M = np.zeros((3, 3))
    M[:2, :2], M[:2, 2] = A, c
    z0 = np.array([0.0, 0.0, 1.0])
    t = np.atleast_1d(t)
    if t.size > 2 and np.allclose(np.diff(t), t[1] - t[0], rtol=1e-9, atol=0):
        # logged times are uniform: one Krylov sweep instead of an exponential per row
        return expm_multiply(M, z0, start=t[0], stop=t[-1], num=t.size, endpoint=True)[:, :2]
    return np.array([(expm(M * tk) @ z0)[:2] for tk in t])


# --- coast-down: m dv/dt = -(a + b v²) m -----------------------------------------------
M_V, CR, CDA, RHO, G, V0 = 1500.0, 0.01, 0.66, 1.204, 9.81, 30.0
A_CD, B_CD = G * CR, 0.5 * RHO * CDA / M_V
T_COAST = 170.0  # the car would stop at t ≈ 196 s; v(170 s) ≈ 3.9 m/s


def coast_graph():
    g = emr.Graph("coast-down")
    g.chain(Force("free"), Chassis("ch", mass=M_V, initial_speed=V0),
            RoadLoad("road", mass=M_V, rolling=CR, drag_coefficient=CDA, frontal_area=1.0, air_density=RHO,
                     gravity=G, v_eps=1e-3))
    return g


def coast_exact(t):
    s = math.sqrt(A_CD / B_CD)
    return s * np.tan(math.atan(V0 / s) - math.sqrt(A_CD * B_CD) * t)


CASES = {
    "rl": (rl_graph, 10 * TAU_RL, TAU_RL / 100, "L.i"),
    "dcm": (dcm_graph, 0.6, 2e-5, None),
    "coast": (coast_graph, T_COAST, 0.05, "ch.v"),
}


@pytest.fixture(scope="module", params=["euler", "rk4", "DOP853"])
def method(request):
    return request.param


@pytest.fixture(scope="module")
def runs(method):
    out = {}
    for key, (build, t_end, dt, _) in CASES.items():
        sim = build().compile(dt=dt if method in ("euler", "rk4") else None, method=method,
                              rtol=1e-10, atol=1e-12)
        out[key] = sim.run(t_end, log_every=10 if key == "rl" else 100) if method in ("euler", "rk4") else \
            sim.run(t_end, log_dt=t_end / 200)
    return out


# largest error relative to the signal's scale (measured: about a quarter to a tenth of these);
# Euler's global error is of order dt / τ, RK4's of (dt / τ)⁴
TOL = {"rl": {"euler": 5e-3, "rk4": 2e-10, "DOP853": 1e-9},
       "dcm": {"euler": 5e-3, "rk4": 2e-11, "DOP853": 5e-9},
       "coast": {"euler": 5e-4, "rk4": 1e-13, "DOP853": 5e-11}}


def test_rl_step(runs, method):
    res = runs["rl"]
    i = res["L.i"]
    exact = rl_exact(res.t)
    err = np.max(np.abs(i - exact)) / (E / (RS + R))
    assert err < TOL["rl"][method]
    assert res.final("L.i") == pytest.approx(E / (RS + R), rel=1e-3)
    # the inductor voltage seen by the short is the source's u = E - R_s i
    np.testing.assert_allclose(res["L.u_in"], E - RS * i, rtol=1e-12)
    if method == "DOP853":
        assert res.info["engine"] == "scipy+numba" and res.info["method"] == "DOP853"
        assert res.t.size == 201 and res.t[-1] == pytest.approx(10 * TAU_RL, rel=1e-12)
    else:
        assert res.info["steps"] == 1000 and res.info["log_every"] == 10 and res.t.size == 101


def test_dc_machine_second_order(runs, method):
    res = runs["dcm"]
    exact = dcm_exact(res.t)
    for col, name in enumerate(("L.i", "J.omega")):
        scale = np.max(np.abs(exact[:, col]))
        assert np.max(np.abs(res[name] - exact[:, col])) / scale < TOL["dcm"][method], name
    # steady state of the linear system: A x = -c
    d = DCM
    omega_ss = (d["k"] * d["E"] - (d["Rs"] + d["Ra"]) * d["T0"]) / (
        d["k"] ** 2 + (d["Rs"] + d["Ra"]) * (d["f"] + d["b"]))
    assert res.final("J.omega") == pytest.approx(omega_ss, rel=1e-2)
    np.testing.assert_allclose(res["mot.T"], d["k"] * res["L.i"], rtol=1e-12)


def test_coast_down(runs, method):
    res = runs["coast"]
    exact = coast_exact(res.t)
    assert exact[-1] > 0.5 and res.t[-1] == pytest.approx(T_COAST)
    assert np.max(np.abs(res["ch.v"] - exact)) / V0 < TOL["coast"][method]
    assert res.energy_audit().row("ch").stored == pytest.approx(
        0.5 * M_V * (exact[-1] ** 2 - V0 ** 2), rel=1e-4 if method == "euler" else 1e-8)
