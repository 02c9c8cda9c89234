"""A closed loop (reference, derived blocks, strategy) saved as a model file, loaded, and run the same."""
from __future__ import annotations

import json

import numpy as np
import pytest
from pydantic import Field

import emr
from emr import EFFORT, ELECTRICAL, OUT, Graph, Params, Port, Source, Var
from emr.cli import main
from emr.examples import ev_demo
from emr.modelfile import ModelFileError
from emr.registry import RegistryError, derivation, register_derivation
from inversion import FixedRatio, RuleBasedStrategy, derive_control
from inversion.examples import ev_two_source
from inversion.derive import rebuild
from inversion.modelfile import DERIVATION


def _run(graph, inputs, t_end=0.2):
    return graph.compile(dt=1e-4, method="euler").run(t_end, inputs, progress=False)


@pytest.mark.slow
def test_two_source_closed_loop_saves_loads_and_runs_the_same(tmp_path):
    control = derive_control(ev_two_source(), strategy=FixedRatio({"chop_fc.i_O": 0.6, "chop_bat.i_O": 0.4}))
    closed = control.graph
    path = closed.save(tmp_path / "loop.json")
    data = json.loads(path.read_text())
    # the file holds the plant and what was asked, not the generated blocks
    assert [e["name"] for e in data["elements"]] == list(control.plant.elements)
    assert data["derived"]["by"] == DERIVATION and data["derived"]["name"] == "ev-two-source-closed"
    back = Graph.load(path)
    assert back.name == closed.name
    assert list(back.elements) == list(closed.elements)
    assert {"ems", "ref", "ctl_chassis", "dist_bus"} <= set(back.elements)
    assert back.feeds == closed.feeds and list(map(str, back.links)) == list(map(str, closed.links))
    assert back.meta == closed.meta
    inputs = {**control.inputs, "ref.v": 11.0}
    a, b = _run(closed, inputs), _run(back, inputs)
    np.testing.assert_array_equal(b.data, a.data)
    assert b.final("chassis.v") == a.final("chassis.v") and a.final("chassis.v") > 0.5
    # the loaded loop saves again to the same file
    assert back.to_json() == closed.to_json()


def test_ev_demo_closed_loop_loads_to_the_same_run(tmp_path):
    from emr.errors import EMRError

    control = derive_control(ev_demo(), {"chassis.v": 15.0}, ["chop.m"])
    back = Graph.load(control.graph.save(tmp_path / "ev-loop.json"))
    assert list(back.elements) == list(control.graph.elements) and back.feeds == control.graph.feeds
    # without limits this loop leaves the finite numbers within a millisecond (a matter of the
    # derivation, not of the file): the loaded loop stops at the same step with the same rows
    runs = []
    for g in (control.graph, back):
        with pytest.raises(EMRError, match="became non-finite") as err:
            _run(g, dict(control.inputs), t_end=0.3)
        runs.append(err.value.result)
    assert len(runs[0].t) == len(runs[1].t) > 2
    np.testing.assert_array_equal(runs[1].data, runs[0].data)


def test_ev_demo_closed_loop_through_the_command_line(tmp_path, capsys):
    control = derive_control(ev_demo(), {"chassis.v": 15.0}, ["chop.m"],
                             limits={"chop.m": (0.0, 1.0), "L.i": (-400.0, 400.0)})
    path = control.apply().save(tmp_path / "ev-loop.json")
    csv = tmp_path / "ev.csv"
    assert main(["check", str(path)]) == 0
    assert "graph 'ev-demo-closed' is causal" in capsys.readouterr().out
    assert main(["simulate", str(path), "--method", "euler", "--dt", "1e-4", "--t-end", "0.3", "--quiet",
                 "--out", str(csv)]) == 0
    capsys.readouterr()
    rows = np.genfromtxt(csv, delimiter=",", names=True)
    ref = _run(control.graph, dict(control.inputs), t_end=0.3)
    v = next(k for k in rows.dtype.names if k.startswith("chassisv"))
    np.testing.assert_array_equal(rows[v], ref["chassis.v"])
    assert rows[v][-1] == ref.final("chassis.v") > 10.0


def test_changed_closed_loop_is_refused_with_the_fix():
    closed = derive_control(ev_demo(), {"chassis.v": 15.0}, ["chop.m"]).graph
    changed = closed.copy()
    changed.replace("chassis", changed["chassis"].with_params(mass=2000.0))
    with pytest.raises(ModelFileError, match=r"graph 'ev-demo-closed' was derived from 'ev-demo' by "
                                             r"'inversion\.derive_control' and changed since \(element 'chassis' "
                                             r"replaced\).*change the plant and derive again"):
        changed.to_json()
    # a change of the plant after the derivation is not the closed loop's
    plant = ev_demo()
    closed = derive_control(plant, {"chassis.v": 15.0}, ["chop.m"]).graph
    plant.replace("chassis", plant["chassis"].with_params(mass=2000.0))
    assert json.loads(closed.to_json())["elements"][6]["params"]["mass"] == 1500.0


class UnregisteredBattery(Source):
    """A user's battery nobody registered: u = E - R i."""

    class Params(Params):
        voltage: float = Field(description="open-circuit voltage [V]")
        resistance: float = Field(description="internal resistance [Ω]")

    ports = {"out": Port(ELECTRICAL, OUT, EFFORT, effort="u", flow="i")}

    @staticmethod
    def u(p, i):
        return p.voltage - p.resistance * i


def test_unregistered_user_class_in_a_closed_loop_names_the_fix():
    g = ev_demo()
    g.replace("bat", UnregisteredBattery("bat", voltage=400.0, resistance=0.05))
    closed = derive_control(g, {"chassis.v": 15.0}, ["chop.m"]).graph
    with pytest.raises(ModelFileError, match=r"element 'bat': .*UnregisteredBattery is not a registered type: "
                                             r"decorate the class with @emr\.register.*--plugin MODULE.*"
                                             r"'emr\.elements' entry point"):
        closed.to_json()


def test_bad_derived_tables_are_named(tmp_path):
    closed = derive_control(ev_demo(), {"chassis.v": 15.0}, ["chop.m"]).graph
    data = json.loads(closed.to_json())
    data["derived"]["by"] = "no.such.derivation"
    with pytest.raises(ModelFileError, match=r"derived by 'no\.such\.derivation', which is not registered: import "
                                             r"the package that registers it.*--plugin inversion"):
        Graph.from_dict(data)
    data = json.loads(closed.to_json())
    data["derived"]["data"]["blocks"][0]["law"] = "PID"
    with pytest.raises(ModelFileError, match=r"deriving the graph again from its plant 'ev-demo' by "
                                             r"'inversion\.derive_control' failed: .*differs from the one saved"):
        Graph.from_dict(data)


def test_derivation_registry():
    assert derivation(DERIVATION) is rebuild
    register_derivation(DERIVATION, rebuild)  # the same function again is no conflict
    with pytest.raises(RegistryError, match=r"derivation name 'inversion\.derive_control' is already registered"):
        register_derivation(DERIVATION, lambda plant, data: plant)
    assert derivation("no.such.derivation") is None


def test_a_pickled_closed_loop_leaves_its_derivation_behind():
    import pickle

    closed = derive_control(ev_demo(), {"chassis.v": 15.0}, ["chop.m"]).graph
    assert closed.derivation is not None and closed.copy().derivation is closed.derivation
    state = closed.__getstate__()
    assert state["derivation"] is None and state["elements"] is closed.elements
    plant = pickle.loads(pickle.dumps(ev_demo()))
    assert plant.derivation is None and list(plant.elements) == list(ev_demo().elements)


def test_emr_save_control_writes_the_closed_loop(tmp_path, capsys):
    path = tmp_path / "two-loop.json"
    assert main(["save", "inversion.examples:ev_two_source", str(path), "--control"]) == 0
    assert "27 elements" in capsys.readouterr().out
    back = Graph.load(path)
    closed = derive_control(ev_two_source()).graph
    assert list(back.elements) == list(closed.elements) and back.feeds == closed.feeds
    inputs = {"ref.v": 11.0}
    np.testing.assert_array_equal(_run(back, inputs, 0.05).data, _run(closed, inputs, 0.05).data)


def test_control_help_names_model_files(capsys):
    with pytest.raises(SystemExit):
        main(["control", "--help"])
    assert "a model file (.json, .toml)" in " ".join(capsys.readouterr().out.split())


class FuelCellUpTo40(RuleBasedStrategy):
    """A user's strategy, not registered: the fuel cell supplies the demand up to 40 A."""

    inputs = {"i_dem": Var("A", "bus current demanded by the speed loop")}
    discrete = {"i_fc": Var("A", "reference of the fuel-cell chopper current")}
    measures = {"i_dem": "ref:bus.i"}
    supplies = {"i_fc": "reference:chop_fc.i_O"}
    sample_time = 0.01

    @staticmethod
    def next_i_fc(p, i_dem):
        return min(max(i_dem, 0.0), 40.0)


@emr.register(name="ClosedLoopFileFuelCellUpTo40")
class RegisteredFuelCellUpTo40(FuelCellUpTo40):
    """The same strategy, registered by its user."""


STRATEGY_LIMITS = {"chop_fc.m": (0.0, 1.0), "chop_bat.m": (0.0, 1.0), "L_fc.i": (0.0, 300.0),
                   "L_bat.i": (-300.0, 300.0), "wheel.F": (-5000.0, 5000.0)}


@pytest.mark.slow
def test_a_users_strategy_in_a_closed_loop(tmp_path):
    closed = derive_control(ev_two_source(), strategy=FuelCellUpTo40("ems"), limits=STRATEGY_LIMITS).graph
    with pytest.raises(ModelFileError, match=r"element 'ems': .*FuelCellUpTo40 is not a registered type: "
                                             r"decorate the class with @emr\.register"):
        closed.to_json()
    control = derive_control(ev_two_source(), strategy=RegisteredFuelCellUpTo40("ems"), limits=STRATEGY_LIMITS)
    back = Graph.load(control.graph.save(tmp_path / "user-strategy.json"))
    assert type(back["ems"]) is RegisteredFuelCellUpTo40
    inputs = {"ref.v": 11.0}
    a, b = _run(control.graph, inputs, 0.1), _run(back, inputs, 0.1)
    np.testing.assert_array_equal(b.data, a.data)
    assert b.final("chassis.v") == a.final("chassis.v") > 0.0
