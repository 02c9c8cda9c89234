"""The energy audit's powers as variables (``bat.loss``, ``.supplied``, ``.stored``): in the
variable graph, the results, the metrics and the feeds; a loss fed to a heat source is
counted once by the audit."""
import math

import numpy as np
import pytest

import emr
from emr import metrics
from emr.errors import CausalityError
from emr.examples import ev_demo
from emr.library import (Ambient, Battery, HeatSource, Inductor, ResistiveLoad, ThermalCapacity,
                         ThermalConductance)
from emr.variables import AUDIT
from inversion.paths import augmented


def _warm(r_bat=0.1, r_load=2.0, ind=0.1, e=48.0, c_th=500.0, g_th=2.0, t_a=293.15):
    # a battery (constant E and R) into a resistor through a wire's inductance; its Joule
    # heat feeds a heat capacity cooled through a conductance to the ambient
    g = emr.Graph("warm")
    g.chain(Battery("bat", capacity_ah=100.0, nominal_voltage=e, resistance=r_bat, initial_soc=0.9),
            Inductor("wire", inductance=ind), ResistiveLoad("load", resistance=r_load))
    g.chain(HeatSource("heat"), ThermalCapacity("cell", capacity=c_th, initial_temperature=t_a),
            ThermalConductance("fin", conductance=g_th), Ambient("air", temperature=t_a))
    g.feed("heat.P", "bat.loss")
    return g


def test_audit_relations_are_variables_of_the_variable_graph():
    vg = ev_demo().variables()
    for q, unit in (("bat.loss", "W"), ("bat.supplied", "W"), ("L.stored", "J"), ("chop.loss", "W")):
        info = vg.vars[q]
        assert (info.role, info.unit, info.relation) == (AUDIT, unit, q.split(".")[1])
        assert q.split(".")[0] in info.description
    assert vg.vars["L.loss"].args == ["L.i"]
    assert set(vg.dag.predecessors("L.loss")) == {"L.i"}
    # no successors: nothing reads them but feeds, and no inversion walks through them
    assert all(vg.dag.out_degree(q) == 0 for q in vg.audit())
    assert not set(vg.audit()) & set(vg.algebraic())
    assert "bat.stored" not in vg.vars  # a voltage source stores nothing


def test_audit_variables_in_results_pandas_and_metrics():
    g = ev_demo()
    res = g.compile(dt=1e-3, method="rk4").run(0.5, {"chop.m": 0.6})
    i = res["L.i"]
    np.testing.assert_array_equal(res["L.loss"], 0.01 * i * i)
    np.testing.assert_array_equal(res["L.stored"], 0.5 * 2e-3 * i * i)
    np.testing.assert_array_equal(res["bat.supplied"], 400.0 * i)
    assert res.unit("bat.loss") == "W" and res.unit("L.stored") == "J"
    assert res.description("bat.loss") == "power dissipated by 'bat' (its loss relation)"
    df = res.to_pandas()
    assert {"bat.loss", "L.stored", "chop.loss"} <= set(df.columns)
    assert df.attrs["units"]["chop.loss"] == "W"
    # the loss integrated by the audit is the logged loss variable
    e_loss = res.energy_audit().row("L").lost
    assert np.trapezoid(res["L.loss"], res.t) == pytest.approx(e_loss, rel=1e-5)
    m = metrics.resolve("mean:L.loss", g)
    assert m.unit == "W"
    assert m(res) == pytest.approx(e_loss / 0.5, rel=1e-5)


def test_compiled_without_audit_keeps_only_the_fed_audit_variables():
    sim = _warm().check().compile(dt=1e-3, method="rk4", audit=False)
    assert "bat.loss" in sim.layout.values
    assert "load.loss" not in sim.layout.values and "cell.stored" not in sim.layout.values


def test_tuning_paths_never_run_through_audit_variables():
    vg = _warm().check().variables()
    assert set(vg.dag.successors("bat.loss")) == {"heat.S"}
    h = augmented(vg)
    assert not set(vg.audit()) & set(h)


def test_heat_source_fed_from_the_battery_loss_first_order_rise_and_audit_counts_it_once():
    r_bat, r_load, ind, e, c_th, g_th, t_a = 0.1, 2.0, 0.1, 48.0, 500.0, 2.0, 293.15
    g = _warm(r_bat, r_load, ind, e, c_th, g_th, t_a)
    res = g.check().compile(dt=2e-3, method="rk4").run(500.0)
    t = res.t
    # i = I (1 - e^{-t/τ_L}), P = R_bat i²; C dT/dt = P - G (T - T_a), solved exactly
    cur = e / (r_bat + r_load)
    p = r_bat * cur * cur
    a1 = (r_bat + r_load) / ind
    a2 = 2 * a1
    b = g_th / c_th
    rise = p / c_th * ((1 - np.exp(-b * t)) / b - 2 * (np.exp(-a1 * t) - np.exp(-b * t)) / (b - a1)
                       + (np.exp(-a2 * t) - np.exp(-b * t)) / (b - a2))
    np.testing.assert_allclose(res["cell.T"] - t_a, rise, rtol=1e-6, atol=1e-9)
    np.testing.assert_allclose(res["heat.P"], r_bat * res["wire.i"] ** 2, rtol=1e-12)
    # after the electrical transient, the first-order solution T_a + P/G (1 - e^{-t G/C})
    first = p / g_th * (1 - math.exp(-500.0 * g_th / c_th))
    assert res.final("cell.T") - t_a == pytest.approx(first, rel=1e-3)

    audit = res.energy_audit()
    assert audit.max_relative_error < 1e-6
    bat, heat, cell, air, load = (audit.row(n) for n in ("bat", "heat", "cell", "air", "load"))
    assert bat.transferred == pytest.approx(bat.lost, rel=1e-15) and bat.transferred_to == ("heat",)
    assert heat.received == bat.lost and heat.received_from == ("bat",)
    assert heat.supplied == pytest.approx(bat.lost, rel=1e-9)
    tot = audit.totals()
    # the Joule heat counted once: not lost by the battery and supplied again by the heat
    # source, but lost where it leaves the graph (the ambient) or stored in the cell
    assert tot["transferred"] == bat.lost
    assert tot["lost"] == pytest.approx(load.lost + air.lost + audit.row("wire").lost, rel=1e-12)
    assert tot["supplied"] == pytest.approx(0.0, abs=1e-9 * bat.lost)
    assert sum(r.lost for r in audit) - tot["lost"] == pytest.approx(bat.lost, rel=1e-12)
    assert air.lost + cell.stored == pytest.approx(bat.lost, rel=1e-6)
    scale = max(abs(tot["lost"]), abs(tot["stored"]))
    assert abs(tot["error"]) / scale < 1e-6
    assert "lost by bat transferred to heat" in str(audit)


def test_feeding_an_audit_variable_the_element_lacks_names_the_element():
    g = _warm()
    g.feed("heat.P", "cell.loss")
    with pytest.raises(CausalityError) as info:
        g.check()
    msg = str(info.value)
    assert "'cell.loss'" in msg
    assert "element 'cell' (ThermalCapacity) has no 'loss' relation, its audit variables are stored" in msg
    g.feed("heat.P", "fin.loss")
    with pytest.raises(CausalityError, match="element 'fin' .ThermalConductance. has no 'loss' relation, "
                                             "it has no audit relation"):
        g.check()


def test_a_study_reads_audit_variables_as_metrics_and_columns():
    from emr.study import Study

    g = _warm()
    sim = g.check().compile(dt=2e-3, method="rk4")
    study = Study(sim, [{}, {"bat.resistance": 0.2}], t_end=5.0, metrics=["mean:bat.loss", "final:cell.stored"])
    table = study.run("serial", progress=False).metrics
    loss = table["mean:bat.loss"].to_numpy()
    cur1, cur2 = 48.0 / 2.1, 48.0 / 2.2
    # after the 50 ms electrical transient, the loss is R I²
    assert loss[0] == pytest.approx(0.1 * cur1 ** 2, rel=2e-2)
    assert loss[1] == pytest.approx(0.2 * cur2 ** 2, rel=2e-2)
    assert table["final:cell.stored"][1] > table["final:cell.stored"][0] > 0


def test_the_audit_table_says_what_was_transferred():
    res = _warm().check().compile(dt=2e-3, method="rk4").run(1.0)
    html = res.energy_audit()._repr_html_()
    assert "J lost by bat transferred to heat (counted once in the totals)" in html
    plain = ev_demo().compile(dt=1e-3, method="euler").run(0.01, {"chop.m": 0.6}).energy_audit()
    assert "transferred" not in plain._repr_html_() and "transferred" not in str(plain)
