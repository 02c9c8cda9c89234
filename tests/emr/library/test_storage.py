"""The library's storages (`Supercapacitor`, `Battery`) against analytic discharges, their
energy audit, and as the source of a chopper chain and on a DC bus."""
import math

import numpy as np
import pytest

import emr
from emr.errors import ParameterError
from emr.library import (Battery, Capacitor, Chassis, Chopper, CurrentSink, DCBus, DCMachine, Gearbox, Inductor,
                         ResistiveLoad, RoadLoad, Supercapacitor, Wheel)


def _run(g, t_end, dt, inputs=None, method="rk4"):
    return g.check().compile(dt=dt, method=method).run(t_end=t_end, inputs=inputs or {})


def _sc(**kw):
    args = dict(capacitance=10.0, resistance=0.1, initial_voltage=50.0, voltage_min=25.0, voltage_max=50.0)
    args.update(kw)
    return Supercapacitor("sc", **args)


def _bat(**kw):
    args = dict(capacity_ah=2.0, nominal_voltage=36.0, ocv=(30.0, 42.0), resistance=(0.2, 0.1), initial_soc=0.9)
    args.update(kw)
    return Battery("bat", **args)


def test_supercapacitor_at_constant_current_discharges_linearly():
    g = emr.Graph("sc-constant")
    g.connect(_sc().port("out"), CurrentSink("load").port("in"))
    res = _run(g, 2.0, 1e-3, {"load.current": 20.0})
    t = res.t
    # C du_C/dt = -I: u_C = u_0 - I t / C, u = u_C - R I
    np.testing.assert_allclose(res["sc.u_C"], 50.0 - 20.0 * t / 10.0, rtol=1e-12)
    np.testing.assert_allclose(res["sc.u"], 50.0 - 20.0 * t / 10.0 - 0.1 * 20.0, rtol=1e-12)
    row = res.energy_audit().row("sc")
    # stored falls by ½ C (u_1² - u_0²), the Joule loss is R I² t
    assert row.stored == pytest.approx(0.5 * 10.0 * (46.0 ** 2 - 50.0 ** 2), rel=1e-9)
    assert row.lost == pytest.approx(0.1 * 20.0 ** 2 * 2.0, rel=1e-9)
    assert row.supplied == 0.0
    assert res.energy_audit().max_relative_error < 1e-6


def test_supercapacitor_into_a_resistor_decays_with_tau_r_esr_plus_r_times_c():
    # the resistor takes the current the ESR leaves it: a load imposing i = u / R on a
    # source imposing u = u_C - R_esr i would be an algebraic loop, so the wire has its
    # (small) inductance; the exact solution is that of the series RLC circuit
    c, r_esr, r, ind, u0 = 10.0, 0.1, 0.9, 1e-3, 50.0
    g = emr.Graph("sc-resistor")
    g.chain(_sc(capacitance=c, resistance=r_esr, initial_voltage=u0), Inductor("w", inductance=ind),
            ResistiveLoad("load", resistance=r))
    res = _run(g, 10.0, 1e-4)
    t = res.t
    # L C s² + (R_esr + R) C s + 1 = 0, u_C(0) = u0, i(0) = 0
    rt = r_esr + r
    s1, s2 = np.roots([ind * c, rt * c, 1.0])
    a1 = u0 * s2 / (s2 - s1)
    a2 = u0 - a1
    exact = a1 * np.exp(s1 * t) + a2 * np.exp(s2 * t)
    np.testing.assert_allclose(res["sc.u_C"], exact, rtol=1e-9)
    # with L -> 0 it is the first-order exponential of τ = (R_esr + R) C
    tau = rt * c
    assert res.final("sc.u_C") == pytest.approx(u0 * math.exp(-10.0 / tau), rel=1e-4)
    assert res.final("sc.u") == pytest.approx(r / rt * u0 * math.exp(-10.0 / tau), rel=1e-3)
    audit = res.energy_audit()
    assert audit.max_relative_error < 1e-6
    # what the capacitor lost went to the two resistances in the ratio R_esr : R
    sc_row, load_row = audit.row("sc"), audit.row("load")
    assert sc_row.lost / load_row.lost == pytest.approx(r_esr / r, rel=1e-6)
    assert -sc_row.stored == pytest.approx(sc_row.lost + load_row.lost + audit.row("w").stored, rel=1e-9)


def test_battery_at_constant_current_soc_linear_and_u_e_minus_r_i():
    bat = _bat()
    g = emr.Graph("bat-constant")
    g.connect(bat.port("out"), CurrentSink("load").port("in"))
    res = _run(g, 1800.0, 1e-2, {"load.current": 2.4})
    t = res.t
    soc = 0.9 - 2.4 * t / (3600.0 * 2.0)
    np.testing.assert_allclose(res["bat.soc"], soc, rtol=1e-10)
    e = 30.0 + 12.0 * soc
    r = 0.2 - 0.1 * soc
    np.testing.assert_allclose(res["bat.E"], e, rtol=1e-10)
    np.testing.assert_allclose(res["bat.R"], r, rtol=1e-10)
    np.testing.assert_allclose(res["bat.u"], e - r * 2.4, rtol=1e-10)
    row = res.energy_audit().row("bat")
    # the chemical energy ∫ E dQ between SOC 0.9 and 0.3
    q = 3600.0 * 2.0
    assert row.stored == pytest.approx(-q * (30.0 * 0.6 + 6.0 * (0.9 ** 2 - 0.3 ** 2)), rel=1e-9)
    assert row.stored == pytest.approx(-bat.energy_wh(0.3, 0.9) * 3600.0, rel=1e-9)
    # ∫ R i² dt with R linear in t: its mean value at mid-run
    assert row.lost == pytest.approx((0.2 - 0.1 * 0.6) * 2.4 ** 2 * 1800.0, rel=1e-9)
    assert row.supplied == 0.0
    assert res.energy_audit().max_relative_error < 1e-6


def test_battery_tables_and_defaults():
    b = Battery("b", capacity_ah=2.0, nominal_voltage=36.0, soc_points=(0.1, 0.5, 0.8), ocv=(30.0, 36.0, 40.0),
                resistance=0.1)
    assert b.params.resistance == (0.1, 0.1, 0.1)
    assert [b.ocv(x) for x in (0.0, 0.3, 0.65, 1.0)] == pytest.approx([30.0, 33.0, 38.0, 40.0])
    # ∫_0^x E, exact on the pieces, the ends held constant (compared with a fine quadrature)
    for x in (-0.2, 0.05, 0.3, 0.7, 0.95):
        s = np.linspace(0.0, x, 200001)
        e = np.array([b.ocv(v) for v in s])
        assert b.energy_wh(0.0, x) == pytest.approx(2.0 * np.trapezoid(e, s), rel=1e-9, abs=1e-9)
    plain = Battery("p", capacity_ah=1.0, nominal_voltage=12.0)
    assert plain.params.ocv == (12.0, 12.0) and plain.resistance(0.5) == 0.0
    assert plain.limits() == {"soc": (0.0, 1.0), "i": (-math.inf, math.inf)}
    assert _bat(soc_min=0.2, soc_max=0.8, current_max=50.0, current_min=-20.0).limits() == \
        {"soc": (0.2, 0.8), "i": (-20.0, 50.0)}
    assert _sc().limits() == {"u_C": (25.0, 50.0), "i": (-math.inf, math.inf)}


@pytest.mark.parametrize("bad, words", [
    (dict(ocv=(30.0, 36.0, 42.0)), "ocv needs one value per soc_point"),
    (dict(soc_points=(0.5, 0.2)), "soc_points must hold 2 or more increasing"),
    (dict(soc_min=0.9, soc_max=0.2), "soc_min"),
    (dict(capacity_ah=0.0), "capacity_ah"),
])
def test_battery_refuses_bad_parameters_naming_the_element(bad, words):
    with pytest.raises(ParameterError, match="element 'bat'") as info:
        _bat(**bad)
    assert words in str(info.value)


def test_supercapacitor_refuses_an_empty_window():
    with pytest.raises(ParameterError, match="element 'sc'.*voltage_max"):
        _sc(voltage_min=50.0, voltage_max=40.0)


@pytest.mark.parametrize("storage", ["bat", "sc"])
def test_storage_feeds_a_buck_chopper_to_a_dc_machine(storage):
    # storage → chopper (mirrored: it imposes the armature voltage, draws i_O from the
    # storage) → armature → machine → gear → wheel → chassis → road, as emr.examples.ev_demo
    src = (Battery("src", capacity_ah=20.0, nominal_voltage=400.0, ocv=(380.0, 420.0), resistance=0.05,
                   initial_soc=0.8) if storage == "bat" else
           Supercapacitor("src", capacitance=200.0, resistance=0.02, initial_voltage=400.0, voltage_min=200.0,
                          voltage_max=400.0))
    g = emr.Graph(f"{storage}-drive")
    g.chain(src, Chopper("chop", efficiency=0.95), Inductor("L", inductance=2e-3, resistance=0.01),
            DCMachine("mot", k=1.0), Gearbox("gear", ratio=10.0, efficiency=0.97), Wheel("wheel", radius=0.3),
            Chassis("chassis", mass=1500.0),
            RoadLoad("road", mass=1500.0, rolling=0.01, drag_coefficient=0.3, frontal_area=2.2))
    g.check()
    assert g["chop"].form == "mirrored"
    res = _run(g, 5.0, 1e-4, {"chop.m": 0.5})
    # the chopper draws from the storage what the armature takes, over its efficiency
    i_src = res["src.i"][-1]
    assert i_src > 0
    assert res.final("chop.u_h") == pytest.approx(0.5 * res.final("src.u"), rel=1e-12)
    assert res.final("chassis.v") > 5.0
    if storage == "bat":
        assert res.final("src.soc") < 0.8
    else:
        assert res.final("src.u_C") < 400.0
    assert res.energy_audit().max_relative_error < 1e-6


def test_battery_and_supercapacitor_behind_choppers_on_a_dc_bus():
    # the FCHEV's arrangement (models/fchev/plant.py): storage → inductor → chopper → bus
    g = emr.Graph("two-storages")
    bat = Battery("bat", capacity_ah=50.0, nominal_voltage=300.0, ocv=(280.0, 330.0), resistance=0.05,
                  initial_soc=0.7)
    sc = Supercapacitor("sc", capacitance=60.0, resistance=0.01, initial_voltage=250.0, voltage_min=125.0,
                        voltage_max=270.0)
    g.chain(bat, Inductor("L_bat", inductance=1e-3, resistance=0.01), Chopper("chop_bat"))
    g.chain(sc, Inductor("L_sc", inductance=1e-3, resistance=0.01), Chopper("chop_sc"))
    bus = DCBus("bus", n_inputs=2)
    g.connect(g["chop_bat"].port("out"), bus.port("in1"))
    g.connect(g["chop_sc"].port("out"), bus.port("in2"))
    g.chain(bus, Capacitor("c_bus", capacitance=5e-3, initial_voltage=600.0), ResistiveLoad("load", resistance=20.0))
    g.check()
    # ratios set so that each inductor's voltage balance holds at its storage's OCV
    m_bat = bat.ocv(0.7) / 600.0
    m_sc = 250.0 / 600.0
    res = _run(g, 0.5, 1e-5, {"chop_bat.m": m_bat, "chop_sc.m": m_sc})
    # both storages discharge into the bus, which holds the load's power
    assert res.final("bat.i") > 0 and res.final("sc.i") > 0
    assert res.final("bat.soc") < 0.7 and res.final("sc.u_C") < 250.0
    p_bus = res.final("c_bus.u") ** 2 / 20.0
    p_src = res.final("bat.u") * res.final("bat.i") + res.final("sc.u") * res.final("sc.i")
    assert p_src > p_bus
    assert res.energy_audit().max_relative_error < 1e-6


@pytest.mark.parametrize("storage", ["bat", "sc"])
def test_derived_control_holds_a_bus_fed_by_the_storage_through_a_boost_chopper(storage):
    from inversion import derive_control

    src = (Battery("src", capacity_ah=50.0, nominal_voltage=300.0, ocv=(280.0, 330.0), resistance=0.05,
                   initial_soc=0.7) if storage == "bat" else
           Supercapacitor("src", capacitance=60.0, resistance=0.01, initial_voltage=250.0, voltage_max=270.0))
    g = emr.Graph(f"boost-{storage}")
    g.chain(src, Inductor("L", inductance=1e-3, resistance=0.01), Chopper("chop"),
            Capacitor("c_bus", capacitance=5e-3, initial_voltage=600.0), ResistiveLoad("load", resistance=20.0))
    ctl = derive_control(g, objectives={"c_bus.u": 600.0}, tuning=["chop.m"], limits={"chop.m": (0.0, 1.0)})
    # the direct path on the power chain: the storage's state is no step of it
    assert [list(getattr(p, "nodes", p)) for p in ctl.paths] == [["chop.m", "chop.u_h", "L.i", "chop.i_O", "c_bus.u"]]
    res = ctl.graph.compile(dt=1e-5, method="euler").run(0.5, ctl.inputs)
    assert res.final("c_bus.u") == pytest.approx(600.0, rel=2e-3)
    # the storage delivers the load's 18 kW and its losses
    assert res.final("src.u") * res.final("src.i") > 600.0 ** 2 / 20.0
    assert res.energy_audit().max_relative_error < 1e-6
