"""The linearly implicit Euler step (``method="linear-implicit-euler"``) of the generated loop.

Its former name ``"rosenbrock"`` is refused, from `Graph.compile` and from the command line,
with a message giving the new one.

On a linear graph its finite-difference Jacobian is exact but for rounding, so the step is
the implicit Euler recursion :math:`x_{k+1} = (I - \\Delta t A)^{-1}(x_k + \\Delta t b)`,
computed here independently from the element equations.
"""
from __future__ import annotations

import numpy as np
import pytest

import emr
from emr.cli import main
from emr.errors import CompileError, SimulationError
from emr.library import Capacitor, Inductor, ResistiveLoad, VoltageSource

E, RS, L, C, RL = 48.0, 0.05, 1e-4, 2e-3, 0.5


def rlc() -> emr.Graph:
    """Source with resistance → inductor → capacitor → resistive load: time constants
    L / R_s = 2 ms, R_L C = 1 ms and an oscillation of √(L C) = 0.45 ms."""
    g = emr.Graph("stiff-rlc")
    g.chain(VoltageSource("src", voltage=E, resistance=RS), Inductor("L", inductance=L),
            Capacitor("C", capacitance=C), ResistiveLoad("load", resistance=RL))
    return g


def implicit_euler(dt: float, n: int) -> np.ndarray:
    """States (i, u) after each of ``n`` implicit Euler steps from rest.

    .. math:: L\\,\\dot i = E - R_s i - u, \\qquad C\\,\\dot u = i - u / R_L
    """
    A = np.array([[-RS / L, -1.0 / L], [1.0 / C, -1.0 / (RL * C)]])
    b = np.array([E / L, 0.0])
    M = np.linalg.inv(np.eye(2) - dt * A)
    x = np.zeros(2)
    out = [x]
    for _ in range(n):
        x = M @ (x + dt * b)
        out.append(x)
    return np.array(out)


@pytest.mark.parametrize("every", [1, 7])
def test_the_step_is_implicit_euler_on_a_linear_graph(every):
    # dt = 5 ms is 10 times the oscillation period's scale: explicit Euler diverges
    dt, n = 5e-3, 40
    sim = rlc().compile(dt=dt, method="linear-implicit-euler", engine="python", jacobian_every=every)
    res = sim.run(n * dt, log_every=1)
    ref = implicit_euler(dt, n)
    # forward differences of h = 1.5e-8 on derivatives of 5e5 A/s: J to about 1e-6
    assert np.allclose(res["L.i"], ref[:, 0], rtol=1e-5, atol=1e-9)
    assert np.allclose(res["C.u"], ref[:, 1], rtol=1e-5, atol=1e-9)
    # and the steady state of the circuit: u = E R_L / (R_s + R_L)
    assert res.final("C.u") == pytest.approx(E * RL / (RS + RL), rel=1e-9)


def test_explicit_euler_diverges_at_that_step():
    with pytest.raises(SimulationError, match="non-finite"):
        rlc().compile(dt=5e-3, method="euler", engine="python").run(2.0)


def test_compiled_and_plain_python_agree():
    # not bit for bit: numba's np.linalg.inv and NumPy's call different LAPACK builds
    g = rlc()
    a = g.compile(dt=5e-3, method="linear-implicit-euler").run(0.2, log_every=1)
    b = g.compile(dt=5e-3, method="linear-implicit-euler", engine="python").run(0.2, log_every=1)
    assert np.allclose(a.data, b.data, rtol=1e-12, atol=1e-12)


def test_it_converges_to_the_euler_solution_at_small_steps():
    g = rlc()
    fine = g.compile(dt=1e-8, method="euler").run(0.01, log_dt=1e-3)
    errs = []
    for dt in (1e-5, 5e-6):
        res = g.compile(dt=dt, method="linear-implicit-euler").run(0.01, log_dt=1e-3)
        errs.append(np.max(np.abs(res["L.i"] - fine["L.i"])))
    # first order: halving the step halves the error
    assert errs[1] == pytest.approx(errs[0] / 2, rel=0.1)
    assert errs[0] < 0.02 * np.max(np.abs(fine["L.i"]))


def test_the_energy_audit_closes_at_the_steady_state():
    # the audit integrates its powers explicitly; once the states settle it closes
    res = rlc().compile(dt=1e-3, method="linear-implicit-euler", engine="python").run(0.5)
    audit = res.energy_audit()
    print(audit)
    assert audit.max_relative_error < 2e-3


def test_jacobian_every_is_checked():
    with pytest.raises(CompileError, match="jacobian_every must be an integer >= 1"):
        rlc().compile(dt=1e-3, method="linear-implicit-euler", jacobian_every=0)


RENAMED = (r"method 'rosenbrock' is now called 'linear-implicit-euler' \(a linearly implicit Euler step, "
           r"x_\{k\+1\} = x_k \+ dt \(I - dt J\)\^-1 f\(t_k, x_k\)\)")


def test_the_former_name_is_refused_with_the_new_one():
    with pytest.raises(CompileError, match=RENAMED):
        rlc().compile(dt=1e-3, method="rosenbrock")
    # the plain-Python engine and any jacobian_every: refused before anything else is read
    with pytest.raises(CompileError, match=RENAMED):
        rlc().compile(dt=1e-3, method="rosenbrock", engine="python", jacobian_every=3)


def test_the_command_line_refuses_the_former_name_and_takes_the_new(capsys):
    assert main(["simulate", "ev-demo", "--t-end", "0.01", "--dt", "1e-3", "--method", "rosenbrock",
                 "--quiet"]) == 1
    err = capsys.readouterr().err
    assert err.startswith("error: method 'rosenbrock' is now called 'linear-implicit-euler'")
    assert main(["simulate", "ev-demo", "--t-end", "0.01", "--dt", "1e-3", "--method", "linear-implicit-euler",
                 "--quiet"]) == 0
    assert "graph 'ev-demo': linear-implicit-euler (numba), dt = 0.001 s, 10 steps" in capsys.readouterr().out


def test_the_help_names_the_new_method(capsys):
    with pytest.raises(SystemExit):
        main(["simulate", "--help"])
    help_text = " ".join(capsys.readouterr().out.split())
    assert "euler, rk4, linear-implicit-euler or a scipy solve_ivp method" in help_text
    assert "rosenbrock" not in help_text
