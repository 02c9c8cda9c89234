"""Studies: grids, cases, failures, schedulers, what comes back (emr/study.py, emr/metrics.py)."""
from __future__ import annotations

import pickle

import numpy as np
import pytest

from emr import Study, StudyError
from emr.examples import ev_demo
from emr.export import load_dataset
from emr.metrics import MetricError, resolve
from emr.study import Case, grid, pareto_front, run_case

METRICS = ["final:chassis.v", "max:L.i", "swing:L.i", "mean:chassis.v", "rms:L.i", "rmse:chassis.v,wheel.F",
           "lost:L", "supplied:bat", "balance"]


@pytest.fixture(scope="module")
def sim():
    """The compiled ev-demo loop, shared by the tests that run cases."""
    return ev_demo().compile(dt=1e-3, method="euler")


def test_grid_is_the_cartesian_product_first_axis_slowest():
    cases = grid({"chassis.mass": [1000.0, 2000.0], "chop.efficiency": [0.9, 0.95, 0.99]})
    assert [tuple(c.params.values()) for c in cases] == [
        (1000.0, 0.9), (1000.0, 0.95), (1000.0, 0.99), (2000.0, 0.9), (2000.0, 0.95), (2000.0, 0.99)]
    assert Study.grid is grid
    mixed = grid({"initial:chassis.v": [0.0, 5.0], "input:chop.m": [0.5], "t_end": [0.1],
                  "inputs": {"a": {"chop.m": 0.2}, "b": {"chop.m": 0.3}}})
    assert [(c.initial, c.t_end, c.label, dict(c.inputs)) for c in mixed] == [
        ({"chassis.v": 0.0}, 0.1, "a", {"chop.m": 0.2}), ({"chassis.v": 0.0}, 0.1, "b", {"chop.m": 0.3}),
        ({"chassis.v": 5.0}, 0.1, "a", {"chop.m": 0.2}), ({"chassis.v": 5.0}, 0.1, "b", {"chop.m": 0.3})]
    with pytest.raises(StudyError, match="empty grid: give at least one axis"):
        grid({})
    with pytest.raises(StudyError, match="empty grid: axis 'chassis.mass' has no values"):
        grid({"chassis.mass": [], "chop.efficiency": [0.9]})


def test_bad_keys_metrics_and_columns_fail_before_anything_runs():
    g = ev_demo()
    with pytest.raises(StudyError, match="no case to run"):
        Study(g, [])
    with pytest.raises(StudyError) as err:
        Study(g, [{"chasis.mass": 1.0, "chassis.mas": 1.0, "initial:chassis.F": 0.0, "input:L.i": 1.0}],
              columns=["chassis.w"])
    text = str(err.value)
    # every problem named at once
    assert "'chasis.mass': no element 'chasis'" in text
    assert "'chassis.mas': element 'chassis' (Chassis) has no parameter 'mas' (parameters: mass," in text
    assert "'initial:chassis.F': not a state of graph 'ev-demo'" in text
    assert "'input:L.i': not an input of graph 'ev-demo' (inputs: chassis.delta, chop.m)" in text
    assert "column 'chassis.w': graph 'ev-demo' has no variable 'chassis.w'" in text
    with pytest.raises(MetricError, match="unknown metric 'swung:L.i' for graph 'ev-demo'"):
        Study(g, [{}], metrics=["swung:L.i"])
    with pytest.raises(MetricError, match="metric 'final:L.q': graph 'ev-demo' has no variable 'L.q'"):
        Study(g, [{}], metrics=["final:L.q"])
    with pytest.raises(MetricError, match="metric 'lost:LL': graph 'ev-demo' has no element 'LL'"):
        Study(g, [{}], metrics=["lost:LL"])
    with pytest.raises(StudyError, match="metric\\(s\\) balance given twice"):
        Study(g, [{}], metrics=["balance", "balance"])


def test_named_metrics_compute_what_they_say(sim):
    res = sim.run(0.5, {"chop.m": 0.6})
    g = sim.graph
    v, i = res["chassis.v"], res["L.i"]
    assert resolve("final:chassis.v", g)(res) == v[-1]
    assert resolve("swing:L.i", g)(res) == i.max() - i.min()
    assert resolve("mean:chassis.v", g)(res) == pytest.approx(np.trapezoid(v, res.t) / 0.5, rel=1e-12)
    e = v - res["wheel.F"]
    assert resolve("rmse:chassis.v,wheel.F", g)(res) == pytest.approx(np.sqrt(np.trapezoid(e * e, res.t) / 0.5))
    assert resolve("lost:L", g)(res) == res.energy_audit().row("L").lost
    assert resolve("lost:L", g).unit == "J" and resolve("swing:L.i", g).unit == "A"
    own = ev_demo()
    own.meta["metrics"] = {"top_speed": lambda r: float(r["chassis.v"].max())}
    assert resolve("top_speed", own)(res) == v.max()


def test_cases_change_parameters_initial_states_inputs(sim):
    study = Study(sim, [{}, {"chassis.mass": 3000.0}, {"initial:chassis.v": 5.0}, {"input:chop.m": 0.3},
                        {"inputs": {"chop.m": 0.3}, "label": "slow"}, {"t_end": 0.2}],
                  inputs={"chop.m": 0.6}, t_end=0.5, metrics=["final:chassis.v", "min:chassis.v"])
    table = study.run("serial", progress=False).metrics
    v = table["final:chassis.v"].to_numpy()
    ref = sim.run(0.5, {"chop.m": 0.6}).final("chassis.v")
    assert v[0] == ref
    assert v[1] < ref                      # heavier: slower
    assert v[2] == sim.run(0.5, {"chop.m": 0.6}, initial={"chassis.v": 5.0}).final("chassis.v")
    assert table["min:chassis.v"][2] > 4.99 > table["min:chassis.v"][0]   # started at 5 m/s
    assert v[3] == v[4] == sim.run(0.5, {"chop.m": 0.3}).final("chassis.v")
    assert v[5] == sim.run(0.2, {"chop.m": 0.6}).final("chassis.v")
    # coordinates: the value each case ran with, the graph's where it set none
    assert table["chassis.mass"].tolist() == [1500.0, 3000.0, 1500.0, 1500.0, 1500.0, 1500.0]
    assert table["inputs"].tolist() == ["", "", "", "", "slow", ""]
    assert table["t_end"].tolist() == [0.5] * 5 + [0.2]


def test_failing_cases_are_recorded_and_the_others_run(sim):
    def boom(res):
        raise ZeroDivisionError("metric failed")

    cases = [{"chassis.mass": 1500.0}, {"chassis.mass": -1.0}, {"L.inductance": 1e-9}, {"chassis.mass": 2000.0}]
    out = Study(sim, cases, inputs={"chop.m": 0.6}, t_end=0.2, metrics=["final:chassis.v"]).run(progress=False)
    err = out.errors
    assert sorted(err) == [1, 2]
    assert err[1].startswith("ParameterError") and "mass" in err[1] and "greater than 0" in err[1]
    assert err[2].startswith("SimulationError") and "became non-finite" in err[2]
    table = out.metrics
    assert np.isnan(table["final:chassis.v"][1]) and np.isnan(table["final:chassis.v"][2])
    assert np.isfinite(table["final:chassis.v"][[0, 3]]).all()
    assert table["error"][0] == "" and table["error"][1] == err[1]
    failed_metric = Study(sim, [{}], inputs={"chop.m": 0.6}, t_end=0.1, metrics=[("boom", boom)]).run("serial")
    assert failed_metric.errors == {0: "ZeroDivisionError: metric failed"}


def test_payload_per_case_is_small_and_does_not_grow_with_the_run(sim):
    sizes = []
    for t_end in (0.1, 2.0):
        study = Study(sim, [{"chassis.mass": 1500.0}], inputs={"chop.m": 0.6}, t_end=t_end, metrics=METRICS)
        out = run_case(study.plan, 0, study.cases[0])
        assert out.error is None and out.t is None and out.columns == {}
        sizes.append(len(pickle.dumps(out)))
    # twenty times the steps (and 2000 logged rows against 100), the same few hundred bytes
    assert sizes[0] == sizes[1] < 1000
    with_column = Study(sim, [{}], inputs={"chop.m": 0.6}, t_end=2.0, metrics=METRICS, columns=["chassis.v"],
                        log_every=1)
    out = run_case(with_column.plan, 0, with_column.cases[0])
    assert out.columns["chassis.v"].size == 2001 and len(pickle.dumps(out)) > 2 * 2001 * 8


def test_dataset_and_metrics_table(sim, tmp_path):
    cases = grid({"chassis.mass": [1200.0, 1800.0], "chop.efficiency": [0.9, 0.95]})
    out = Study(sim, cases, inputs={"chop.m": 0.6}, t_end=0.3, metrics=["final:chassis.v", "lost:L"],
                columns=["chassis.v"], log_dt=0.1).run("threads", workers=2, progress=False)
    ds = out.dataset
    assert ds.sizes == {"case": 4, "t": 4}
    assert ds["chassis.mass"].dims == ("case",) and ds["chassis.mass"].values.tolist() == [1200, 1200, 1800, 1800]
    assert ds["chassis.v"].dims == ("case", "t") and ds["chassis.v"].attrs["units"] == "m/s"
    assert ds["lost:L"].attrs["units"] == "J"
    np.testing.assert_array_equal(ds["final:chassis.v"].values, ds["chassis.v"].values[:, -1])
    # a two-axis grid reshapes in C order
    grid2 = ds["final:chassis.v"].values.reshape(2, 2)
    assert (grid2[0] > grid2[1]).all() and (grid2[:, 1] > grid2[:, 0]).all()
    table = out.metrics
    assert list(table.columns) == ["chassis.mass", "chop.efficiency", "final:chassis.v", "lost:L", "error",
                                   "wall_s"]
    paths = out.save(tmp_path / "study")
    back = load_dataset(paths[1])
    np.testing.assert_array_equal(back["final:chassis.v"].values, ds["final:chassis.v"].values)
    assert back["chassis.v"].attrs["units"] == "m/s"
    assert back["chop.efficiency"].values.tolist() == [0.9, 0.95, 0.9, 0.95]
    assert paths[0].read_text().splitlines()[0].startswith("case,chassis.mass,chop.efficiency,final:chassis.v")


def _equal(a, b):
    ta, tb = a.metrics.drop(columns="wall_s"), b.metrics.drop(columns="wall_s")
    assert ta.equals(tb)  # NaN in the same places, every float bit for bit
    np.testing.assert_array_equal(a.dataset["chassis.v"].values, b.dataset["chassis.v"].values)


CASES = [{"chassis.mass": m, "L.inductance": li} for m in (1000.0, 1700.0) for li in (2e-3, 3e-3)] + \
        [{"chassis.mass": -5.0}]


def test_threads_serial_and_dask_in_process_are_equal_bit_for_bit():
    study = Study(ev_demo(), CASES, t_end=0.3, dt=1e-3, metrics=METRICS, columns=["chassis.v"])
    serial = study.run("serial", progress=False)
    threads = study.run("threads", workers=2, progress=False)
    dask = study.run("dask", workers=2, progress=False, cluster_options={"processes": False})
    for other in (threads, dask):
        _equal(serial, other)
    assert sorted(serial.errors) == [4] and threads.errors == dask.errors == serial.errors


def test_dask_worker_processes_rebuild_the_graph_and_agree_bit_for_bit():
    # two worker processes: the graph travels pickled, each worker compiles it once
    study = Study(ev_demo(), CASES, t_end=0.3, dt=1e-3, metrics=METRICS, columns=["chassis.v"])
    serial = study.run("serial", progress=False)
    dask = study.run("dask", workers=2, progress=False)
    _equal(serial, dask)


def test_an_unreachable_scheduler_is_an_error_before_any_case(monkeypatch):
    import emr.study

    ran = []
    monkeypatch.setattr(emr.study, "run_case", lambda *a: ran.append(a))
    study = Study(ev_demo(), [{}], t_end=0.1, metrics=["final:chassis.v"])
    with pytest.raises(StudyError, match="cannot reach the Dask scheduler at '127.0.0.1:9'"):
        study.run("127.0.0.1:9", progress=False, cluster_options={"timeout": 1})
    assert ran == []
    with pytest.raises(StudyError, match="workers must be >= 1"):
        study.run("threads", workers=-1)


def test_case_of_a_mapping_and_a_bad_case():
    c = Case.of({"a.x": 1.0, "initial:a.s": 2.0, "input:a.u": 3.0, "t_end": 4, "label": "z"})
    assert (dict(c.params), dict(c.initial), dict(c.inputs), c.t_end, c.label) == (
        {"a.x": 1.0}, {"a.s": 2.0}, {"a.u": 3.0}, 4.0, "z")
    with pytest.raises(StudyError, match="give a Case or a mapping"):
        Case.of(3)


def test_pareto_front():
    assert pareto_front([1, 2, 3, 2, np.nan], [3, 1, 2, 2, 0]).tolist() == [0, 1]
    assert pareto_front([1.0, 1.0], [1.0, 1.0]).tolist() == [0, 1]


def test_a_plan_with_derived_control_unpickles_in_a_fresh_process(tmp_path):
    # the inversion's relations hold parameter tuples, whose classes a fresh process
    # (a Dask worker) has not made yet
    import subprocess
    import sys

    import cloudpickle

    from models.fchev.sweep import METRICS, closed_loop_graph

    g = closed_loop_graph(t_end=1.0)
    study = Study(g, [{"sc.C_0": 60.0}], metrics=list(METRICS))
    g.compile(dt=1e-4, method="euler", engine="python")
    path = tmp_path / "plan.pkl"
    path.write_bytes(cloudpickle.dumps(study.plan))
    code = f"import pickle; p = pickle.loads(open({str(path)!r}, 'rb').read()); print(len(p.graph.elements))"
    out = subprocess.run([sys.executable, "-c", code], check=False, capture_output=True, text=True)
    assert out.returncode == 0, out.stderr[-2000:]
    assert out.stdout.strip() == str(len(g.elements))


def test_tied_parameters_take_the_leaders_value_in_every_case(sim):
    g = ev_demo()
    tie = {"chassis.mass": ["road.mass"]}
    study = Study(sim, grid({"chassis.mass": [1000.0, 2000.0], "chop.efficiency": [0.9, 0.95]}), t_end=0.5,
                  tie=tie, metrics=["final:chassis.v", "final:road.F"])
    assert [dict(c.params) for c in study.cases] == [
        {"chassis.mass": m, "chop.efficiency": e, "road.mass": m} for m in (1000.0, 2000.0) for e in (0.9, 0.95)]
    out = study.run("serial", progress=False)
    assert not out.errors
    table = out.metrics
    np.testing.assert_array_equal(table["road.mass"], table["chassis.mass"])
    # the road's rolling resistance follows the mass: f m g at the same speed, so the same
    # case run untied (the road keeps 1500 kg) ends at another speed and another road force
    untied = Study(sim, [{"chassis.mass": 1000.0, "chop.efficiency": 0.9}], t_end=0.5,
                   metrics=["final:chassis.v", "final:road.F"]).run("serial", progress=False).metrics
    tied = table.iloc[0]
    assert untied["final:chassis.v"][0] != tied["final:chassis.v"]
    res = ev_demo().compile(dt=1e-3, method="euler")
    direct = res.with_params({"chassis.mass": 1000.0, "chop.efficiency": 0.9, "road.mass": 1000.0}).run(
        0.5, g.meta["inputs"])
    assert tied["final:chassis.v"] == direct.final("chassis.v")
    assert tied["final:road.F"] == direct.final("road.F")
    # the rolling force, f m g plus the drag at that speed, carries the tied mass
    v = direct.final("chassis.v")
    rho = type(g["road"].params).model_fields["air_density"].default
    assert direct.final("road.F") == pytest.approx(0.01 * 1000.0 * 9.81 + 0.5 * rho * 0.3 * 2.2 * v * v, rel=1e-3)


def test_a_leader_the_cases_leave_alone_still_sets_its_followers(sim):
    study = Study(sim, [{"chop.efficiency": 0.9}], t_end=0.1, tie={"chassis.mass": "road.mass"})
    assert dict(study.cases[0].params) == {"chop.efficiency": 0.9}  # 1500 kg both already
    base = ev_demo()
    base.replace("road", base["road"].with_params(mass=900.0))
    study = Study(base, [{"chop.efficiency": 0.9}], t_end=0.1, dt=1e-3, tie={"chassis.mass": "road.mass"})
    assert dict(study.cases[0].params) == {"chop.efficiency": 0.9, "road.mass": 1500.0}


def test_zipped_axis_moves_its_keys_together(sim):
    cases = grid({("chassis.mass", "road.mass"): [(1000.0, 1000.0), (2000.0, 2000.0)], "chop.efficiency": [0.9, 0.95]})
    assert [dict(c.params) for c in cases] == [
        {"chassis.mass": m, "road.mass": m, "chop.efficiency": e} for m in (1000.0, 2000.0) for e in (0.9, 0.95)]
    with pytest.raises(StudyError, match=r"zipped grid axis \('chassis.mass', 'road.mass'\): value 1000.0 is not "
                                         r"a tuple of 2 values"):
        grid({("chassis.mass", "road.mass"): [1000.0]})
    with pytest.raises(StudyError, match="a zipped axis takes two keys or more"):
        grid({("chassis.mass",): [(1.0,)]})


def test_a_bad_tie_is_an_error_naming_it(sim):
    with pytest.raises(StudyError) as err:
        Study(sim, [{"chassis.mass": 1000.0}], t_end=0.1, tie={"chassis.mass": ["road.mas", "rod.mass"]})
    text = str(err.value)
    assert "tie 'road.mas': element 'road' (RoadLoad) has no parameter 'mas' (parameters: mass," in text
    assert "tie 'rod.mass': no element 'rod' in graph 'ev-demo'" in text
    with pytest.raises(StudyError, match="case 0 sets 'road.mass' = 900.0, but it is tied to 'chassis.mass' = 1000.0"):
        Study(sim, [{"chassis.mass": 1000.0, "road.mass": 900.0}], t_end=0.1, tie={"chassis.mass": ["road.mass"]})
    with pytest.raises(StudyError, match="tie of 'road.mass' to 'chassis.mass' already"):
        Study(sim, [{}], t_end=0.1, tie={"chassis.mass": ["road.mass"], "wheel.radius": ["road.mass"]})
