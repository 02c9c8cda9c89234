"""What the two studies share (models/study_io.py), and the names both models give the same meaning."""
from __future__ import annotations

import inspect
import json

import numpy as np
import pytest

from emr import ParameterError
from emr.errors import EMRError
from inversion import derive_control
from models.cycles import DrivingCycle, wltc_class3b
from models.study_io import (Steps, format_table, json_default, load_cycle_option, output_dir, pyplot, save_figure,
                             steps_from_args, write_json)


# --- steps ------------------------------------------------------------------------------------

def test_steps_reach_a_whole_number_of_steps():
    steps = Steps(dt=5e-4, method="rk4", log_dt=0.1)
    assert steps.steps_to(100.0) == (200000, 100.0)
    assert steps.steps_to(0.00126)[0] == 3


@pytest.mark.parametrize("dt, log_dt", [(0.0, 0.1), (-1e-4, 0.1), (0.1, 0.01)])
def test_steps_refuse_a_step_that_is_not_positive_or_above_the_log_period(dt, log_dt):
    with pytest.raises(EMRError, match="need 0 < dt <= log_dt"):
        Steps(dt=dt, method="euler", log_dt=log_dt)


def test_steps_from_the_command_line():
    class Args:
        dt, method = None, "rk4"
    base = Steps(1e-4, "euler", 0.01)
    assert steps_from_args(Args(), base) == Steps(1e-4, "rk4", 0.01)
    Args.dt = 0.05                                    # above the log period: it follows the step
    assert steps_from_args(Args(), base) == Steps(0.05, "rk4", 0.05)
    assert steps_from_args(object(), base) == base    # options absent (another command's namespace)


# --- cycles named on the command line ------------------------------------------------------------

def test_cycle_option(tmp_path):
    assert load_cycle_option(None, default=wltc_class3b) is wltc_class3b()
    with pytest.raises(EMRError, match="no driving cycle given: pass --cycle FILE"):
        load_cycle_option("")
    with pytest.raises(EMRError, match=r"--route .*missing\.csv: cycle file not found"):
        load_cycle_option(str(tmp_path / "missing.csv"), option="--route")
    path = tmp_path / "c.csv"
    path.write_text("time_s,speed_kmh\n0,0\n10,36\n")
    c = load_cycle_option(str(path))
    assert isinstance(c, DrivingCycle) and c.speed_ms[-1] == pytest.approx(10.0)


# --- files ------------------------------------------------------------------------------------------

def test_json_of_numpy_values(tmp_path):
    data = {"n": np.int64(7), "x": np.float64(0.25), "flag": np.bool_(True), "v": np.arange(3.0), "s": "text"}
    path = write_json(output_dir(tmp_path / "a" / "b") / "summary.json", data)
    assert json.loads(path.read_text()) == {"n": 7, "x": 0.25, "flag": True, "v": [0.0, 1.0, 2.0], "s": "text"}
    assert path.read_text().endswith("}\n")
    with pytest.raises(TypeError, match="set is not JSON serialisable"):
        json_default({1, 2})


def test_unwritable_places_are_named(tmp_path):
    blocker = tmp_path / "file"
    blocker.write_text("")
    with pytest.raises(EMRError, match=r"cannot write the results to '.*file/out'"):
        output_dir(blocker / "out")
    with pytest.raises(EMRError, match=r"cannot write '.*file/x\.json'"):
        write_json(blocker / "x.json", {})


def test_figures_in_each_format_and_closed(tmp_path):
    plt = pyplot()
    fig, ax = plt.subplots()
    ax.plot([0, 1], [0, 1])
    files = save_figure(fig, tmp_path / "figs", "line", formats=("png", "svg"))
    assert [f.name for f in files] == ["line.png", "line.svg"]
    assert files[0].read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and b"<svg" in files[1].read_bytes()
    assert not plt.fignum_exists(fig.number)


# --- tables --------------------------------------------------------------------------------------------

def test_table_columns_aligned():
    text = format_table([("what", "value"), ("hydrogen", "91.8"), ("Aheff", "0.685")], align="lr")
    assert text.splitlines() == ["what     | value", "---------+------", "hydrogen |  91.8", "Aheff    | 0.685"]


@pytest.mark.parametrize("rows, align, match", [
    ([("a", "b"), ("c",)], None, r"table rows \[1\] do not have the header's 2 cells"),
    ([("a", "b")], "l", "give one 'l' or 'r' for each of the 2 columns"),
    ([("a", "b")], "lc", "give one 'l' or 'r'"),
])
def test_bad_tables_are_refused(rows, align, match):
    with pytest.raises(ValueError, match=match):
        format_table(rows, align=align)


# --- design and control_options: one meaning in both models ------------------------------------------

def test_design_gives_the_plant_parameters_in_both_models():
    from models.fchev.plant import design as fchev_design
    from models.truck.plant import TruckSpec
    from models.truck.plant import design as truck_design

    assert fchev_design({"vehicle.mass": 1400.0})["road"]["mass"] == 1400.0
    spec = truck_design({"gross_mass": 16000.0, "u_bus": 400.0})
    assert isinstance(spec, TruckSpec) and (spec.m_trailer_loaded, spec.u_bus) == (10100.0, 400.0)
    assert truck_design() == TruckSpec()
    with pytest.raises(ParameterError, match="truck design: no parameter 'bus_voltage' .*known: m_tractor"):
        truck_design({"bus_voltage": 400.0})
    with pytest.raises(ParameterError, match="truck design: rolling: Input should be greater than or equal to 0"):
        truck_design({"rolling": -0.1})
    with pytest.raises(ParameterError, match="gross mass 9000.0 kg is not above tractor"):
        truck_design({"gross_mass": 9000.0})


def test_control_options_are_derive_control_arguments_in_both_models():
    from models.fchev.control import control_options as fchev_options
    from models.fchev.plant import plant as fchev_plant
    from models.truck.control import control_options as truck_options
    from models.truck.plant import Configuration, TruckSpec, build_plant

    accepted = set(inspect.signature(derive_control).parameters) - {"graph"}
    cycle = wltc_class3b().truncated(20.0)
    # the truck under section 4.1's rules alone takes the cycle as its reference table
    paper_rules = build_plant(Configuration(), TruckSpec(strategy="paper"))
    for options, plant in ((fchev_options, fchev_plant()), (truck_options, paper_rules)):
        assert list(inspect.signature(options).parameters)[:2] == ["plant", "cycle"]
        at_run_time = options(plant)
        assert set(at_run_time) <= accepted
        assert at_run_time["objectives"]["chassis.v"] is None          # the reference is an input
        _, speeds = options(plant, cycle)["objectives"]["chassis.v"]
        np.testing.assert_array_equal(speeds, cycle.speed_ms)
    # keeping its SOC limits (the default), the truck's strategy supplies the speed reference
    governed = truck_options(build_plant(Configuration()), cycle)
    assert governed["objectives"]["chassis.v"] == "strategy"
    assert governed["strategy"].supplies["v_ref"] == "reference:chassis.v"
    # the truck's strategy is designed from the demand of the cycle it follows
    plant = build_plant(Configuration())
    slow = truck_options(plant, cycle)["strategy"].params.p_avg
    assert slow < truck_options(plant)["strategy"].params.p_avg      # 20 s of WLTC start vs the whole WLTC
