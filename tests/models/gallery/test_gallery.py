"""The gallery: each system checked, controlled by one derivation, tracking, its balance closed."""
import numpy as np
import pytest

from emr.library import PMSM, Chopper, Inverter
from models.gallery import bev_pmsm, dc_drive, hev_power_split, wind_generator


def _at(res, name, t):
    return float(np.interp(t, res.t, res[name]))


@pytest.fixture(scope="module")
def dc():
    return dc_drive.simulate()


@pytest.fixture(scope="module")
def wind():
    return wind_generator.simulate()


def test_gallery_uses_library_elements_only():
    for g in (dc_drive.build(), wind_generator.build(), bev_pmsm.build(), hev_power_split.build()):
        assert all(type(el).__module__.startswith("emr.library") for el in g.elements.values())


def test_dc_drive_tracks_its_profile_and_rejects_the_load_step(dc):
    control, res = dc
    assert isinstance(dc_drive.build()["chop"], Chopper) and dc_drive.build()["mot"].form == "default"
    assert list(control.paths[0]) == ["chop.m", "chop.u_h", "L_a.i", "mot.T", "J.omega"]
    assert abs(_at(res, "J.omega", 0.45) - 400.0) < 0.05
    # the step of 0.1 N·m at 0.5 s: a dip of 1.3 %, rejected by the integral action
    after = (res.t > 0.5) & (res.t < 0.7)
    assert 394.0 < res["J.omega"][after].min() < 396.0
    assert abs(res.final("J.omega") - 400.0) < 1e-3
    assert res.final("L_a.i") == pytest.approx((0.15 + 2e-6 * 400.0) / 60.3e-3, rel=1e-4)
    assert 0.0 <= res["chop.m"].min() and res["chop.m"].max() < 1.0     # within its limits
    assert res.energy_audit().max_relative_error < 1e-4


def test_wind_generator_holds_the_bus_voltage(wind):
    control, res = wind
    g = wind_generator.build()
    assert g["gen"].form == "mirrored" and g["rect"].form == "mirrored"
    assert isinstance(g["gen"], PMSM) and isinstance(g["rect"], Inverter)
    late = res.t > 0.1
    assert np.max(np.abs(res["C_bus.u"][late] - wind_generator.U_BUS)) < 0.01
    assert np.max(np.abs(res["gen_Ld.i"][late])) < 1e-6          # the i_d = 0 criterion
    # the generator feeds the load: 5 kW at 500 V through the rectifier
    assert res.final("rect.i_dc") * res.final("C_bus.u") == pytest.approx(500.0 ** 2 / 50.0, rel=1e-4)
    assert res.final("J.omega") > _at(res, "J.omega", 0.5)        # the gust speeds the turbine up
    assert res.energy_audit().max_relative_error < 1e-4


def test_gallery_models_are_registered():
    from importlib.metadata import entry_points
    names = {ep.name: ep.value for ep in entry_points(group="emr.models")}
    assert names["dc-drive"] == "models.gallery.dc_drive:build"
    assert names["wind-generator"] == "models.gallery.wind_generator:build"
    assert names["bev-pmsm"] == "models.gallery.bev_pmsm:build"
    assert names["hev-power-split"] == "models.gallery.hev_power_split:build"


def _tracking_error(g, res):
    t, v = (np.asarray(a) for a in g.meta["objectives"]["chassis.v"])
    return np.abs(res["chassis.v"] - np.interp(res.t, t, v))


@pytest.fixture(scope="module")
def bev():
    return bev_pmsm.simulate(t_end=60.0)


@pytest.mark.slow
def test_bev_follows_wltc_with_braking_distribution(bev):
    control, res = bev
    g = bev_pmsm.build()
    assert _tracking_error(g, res).max() < 0.3                   # m/s, first minute of WLTC 3b
    assert any(b.kind == "distribution" and b.inverts == "brakes" for b in control.blocks)
    assert "ems" in control.graph.elements                       # the braking strategy
    # both wheels on the chain: the axle distributes, the differential weights T_in
    assert control.block("dist_axle").gains == {"wheel_l.F": "ratio ← ems.k_l", "wheel_r.F": "ratio ← ems.k_r"}
    wgt = control.block("wgt_diff_T_in")
    assert (wgt.kind, wgt.inverts) == ("weighting", "diff")
    traction = res["ctl_chassis.F_ref"] > 100.0
    f_axle = res["dist_brakes.axle_F_ref"][traction]
    assert np.allclose(res["dist_axle.wheel_l_F_ref"][traction], 0.5 * f_axle)
    # T_in = 2 T_x / k per wheel (k = 1, α = 1), weighted 1/2 each: the axle force times the radius
    assert np.allclose(res["wgt_diff_T_in.T_in_ref"][traction], 0.30 * f_axle)
    assert np.allclose(res["wheel_l.F"], res["wheel_r.F"])
    # regeneration first, friction brakes for what exceeds the regenerative limit only
    assert res["mg.T"].min() < 0.0 and res["fb.F"].max() <= 0.0
    demand = res["fb.F"] + res["axle.F"]
    assert np.all(res["fb.F"][demand > -bev_pmsm.F_REGEN + 1.0] > -1.0)
    # the MTPA criterion: where the q current is largest the d current sits on the MTPA curve
    from emr.library.machines import PMSM, PRIUS_2004_MACHINE, mtpa_i_d
    p = PMSM("m", **PRIUS_2004_MACHINE).params.as_tuple()
    k = int(np.argmax(np.abs(res["mg_Lq.i"])))
    assert res["mg_Lq.i"][k] > 50.0
    assert res["mg_Ld.i"][k] == pytest.approx(mtpa_i_d(p, res["mg_Lq.i"][k]), abs=1.0)
    assert res.energy_audit().max_relative_error < 1e-4


@pytest.fixture(scope="module")
def hev():
    return hev_power_split.simulate(t_end=40.0)


@pytest.mark.slow
def test_hev_power_split_holds_engine_speed_and_follows_the_cycle(hev):
    control, res = hev
    g = hev_power_split.build()
    assert _tracking_error(g, res).max() < 0.3
    # the engine follows the strategy's set point, at least 120 rad/s, higher as the ring speeds up
    k = g["psd"].params.ratio
    w_ref = np.maximum(hev_power_split.ENGINE_SPEED, k / (1 + k) * res["final.omega_in"])
    assert np.max(np.abs(res["J_e.omega"] - w_ref)) < 0.5
    assert np.max(np.abs(res["ems.w_e"] - w_ref)) < 0.5
    # Willis: the sun turns at (1 + k) ω_c - k ω_r, the engine's fuel is integrated
    assert res.final("psd.omega_s") == pytest.approx(
        (1 + k) * res.final("J_e.omega") - k * res.final("final.omega_in"), rel=1e-9)
    assert res.final("engine.fuel") > 0.0
    assert res.final("bat.i") < 0.0                              # the engine's surplus charges the battery
    assert res.energy_audit().max_relative_error < 1e-4


@pytest.mark.slow
def test_bev_with_the_zero_d_current_criterion():
    control, res = bev_pmsm.simulate(t_end=20.0, id_criterion="zero")
    assert _tracking_error(bev_pmsm.build(id_criterion="zero"), res).max() < 0.3
    assert np.max(np.abs(res["mg_Ld.i"][res.t > 1.0])) < 1.0
    assert res.energy_audit().max_relative_error < 1e-4
    with pytest.raises(ValueError, match="id_criterion"):
        bev_pmsm.build(id_criterion="max")
