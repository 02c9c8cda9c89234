"""The command line as a newcomer meets it: model files, help, defaults, streams and exit codes."""
from __future__ import annotations

import argparse
import json

import numpy as np
import pytest

import emr
from emr.cli import COMMANDS_GROUP, build_parser, load_command, main, read_input_table, registered
from emr.examples import ev_demo
from emr.errors import EMRError


@pytest.fixture()
def model_file(tmp_path):
    g = ev_demo()
    g.meta.update(method="euler", dt=1e-3, t_end=0.05)
    return g.save(tmp_path / "models" / "ev.json")


def test_version_and_models_list(capsys):
    with pytest.raises(SystemExit) as ex:
        main(["--version"])
    assert ex.value.code == 0 and capsys.readouterr().out.strip() == f"emr {emr.__version__}"
    assert main(["models"]) == 0
    lines = capsys.readouterr().out.splitlines()
    ev = next(line for line in lines if line.startswith("ev-demo"))
    assert "A battery electric vehicle driven at a fixed chopper ratio." in ev and "[emr.examples:ev_demo]" in ev
    assert {"fchev", "truck"} <= {line.split()[0] for line in lines}


def test_model_files_work_in_every_command(model_file, tmp_path, capsys):
    assert main(["check", str(model_file)]) == 0
    assert "is causal" in capsys.readouterr().out
    # the model's own method and step are honoured
    assert main(["simulate", str(model_file), "--quiet"]) == 0
    out = capsys.readouterr().out
    assert "euler (numba), dt = 0.001 s, 50 steps" in out
    assert main(["diagram", str(model_file), "-o", str(tmp_path / "new" / "ev.svg")]) == 0
    assert (tmp_path / "new" / "ev.svg").read_text().startswith("<svg")
    capsys.readouterr()
    assert main(["params", str(model_file)]) == 0
    assert "inductance" in capsys.readouterr().out
    assert main(["save", "ev-demo", str(tmp_path / "again.json")]) == 0
    assert json.loads((tmp_path / "again.json").read_text())["name"] == "ev-demo"


@pytest.mark.slow
def test_simulate_with_control_and_a_table_input(tmp_path, capsys):
    table = tmp_path / "m.csv"
    table.write_text("time_s,chop.m\n0,0.5\n0.02,0.5\n0.02,0.7\n0.05,0.7\n")
    t, v = read_input_table("chop.m", str(table))
    np.testing.assert_array_equal(t, [0, 0.02, 0.02, 0.05])
    out_csv = tmp_path / "r.csv"
    assert main(["simulate", "ev-demo", "--method", "euler", "--dt", "1e-3", "--t-end", "0.05", "--quiet",
                 "--input", f"chop.m=@{table}", "--out", str(out_csv)]) == 0
    rows = np.genfromtxt(out_csv, delimiter=",", names=True)
    assert rows["chopm_"][-1] == pytest.approx(0.7)
    capsys.readouterr()
    from inversion.examples import ev_two_source
    path = ev_two_source().save(tmp_path / "two.json")
    assert main(["simulate", str(path), "--control", "--method", "euler", "--t-end", "0.01", "--quiet",
                 "--input", "ref.v=10"]) == 0
    assert "ctl_chassis" in capsys.readouterr().out


@pytest.mark.parametrize("argv, message", [
    (["check", "missing.json"], "model file 'missing.json'"),
    (["simulate", "ev-demo", "--input", "chop.m=fast"], "--input 'chop.m=fast': give NAME=VALUE"),
    (["simulate", "ev-demo", "--input", "chop.m=@nowhere.csv"], "cannot read the file"),
    (["simulate", "ev-demo", "--input", "nothing=1", "--t-end", "0.01"], "has no input 'nothing'"),
    (["params", "no-such-model"], "model 'no-such-model'"),
])
def test_errors_go_to_stderr_with_status_1(capsys, argv, message):
    assert main(argv) == 1
    cap = capsys.readouterr()
    assert message in cap.err and cap.out == ""


def test_every_command_and_argument_has_help():
    parser = build_parser(describe=True)
    sub = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction))
    helps = {c.dest: c.help for c in sub._choices_actions}
    assert all(helps.values()), helps
    assert not any("(from " in h for h in helps.values())
    for name, p in sub.choices.items():
        if name in registered(COMMANDS_GROUP):
            p = argparse.ArgumentParser()
            load_command(name).configure(p)
        for action in p._actions:
            if not isinstance(action, argparse._HelpAction):
                assert action.help, f"emr {name}: argument {action.dest} has no help"


def test_defaults_are_shown_in_help(capsys):
    with pytest.raises(SystemExit):
        main(["simulate", "--help"])
    text = " ".join(capsys.readouterr().out.split())
    assert "model's meta, else rk4" in text and "model's meta, else 0.0001" in text


def test_a_run_that_stops_early_fails_and_keeps_its_rows(tmp_path, capsys):
    from emr.library import Capacitor, CurrentSink, CurrentSource
    g = emr.Graph("blow")
    # a current source charging a capacitor with a current that grows without bound
    g.chain(CurrentSource("src", current=1e308), Capacitor("C", capacitance=1e-300), CurrentSink("load"))
    path = g.save(tmp_path / "blow.json")
    out = tmp_path / "partial.csv"
    assert main(["simulate", str(path), "--method", "euler", "--dt", "1e-3", "--t-end", "1", "--quiet",
                 "--input", "load.current=0", "--out", str(out)]) == 1
    cap = capsys.readouterr()
    assert "non-finite" in cap.err and out.is_file()


def test_load_model_refuses_files_it_cannot_read(tmp_path):
    bad = tmp_path / "bad.json"
    bad.write_text("{")
    with pytest.raises(EMRError, match="not valid JSON"):
        emr.cli.load_model(str(bad))


def test_one_version_string():
    import importlib.metadata
    assert importlib.metadata.version("emr") == emr.__version__


def test_notebook_views_and_plot(tmp_path):
    import matplotlib
    matplotlib.use("Agg")
    g = ev_demo()
    res = g.compile(dt=1e-3, method="euler").run(0.5, g.meta["inputs"])
    html = res._repr_html_()
    assert html.startswith('<table class="emr-table">') and "chassis.v" in html and "m/s" in html
    audit = res.energy_audit()
    assert "relative error" in audit._repr_html_() and "<td>chassis</td>" in audit._repr_html_()
    fig = res.plot("chassis.v", "L.i")
    labels = sorted(a.get_ylabel() for a in fig.axes)
    assert labels == ["[A]", "[m/s]"] and fig.axes[-1].get_xlabel() == "time [s]"
    from inversion import derive_control
    control = derive_control(g, {"chassis.v": 5.0}, ["chop.m"])
    assert "<td>controller</td>" in control._repr_html_()


def test_check_prints_the_forms_the_neighbours_chose(capsys):
    assert main(["check", "dc-drive"]) == 0
    out = capsys.readouterr().out
    assert "is causal" in out and "form of 'chop'" in out and "mirrored" in out


def test_simulate_control_drops_the_plants_tuning_inputs(capsys):
    # a plant whose meta sets its tuning input for the open loop: the closed loop computes it
    from inversion.examples import dc_drive
    g = dc_drive()
    g.meta["inputs"] = {**g.meta.get("inputs", {}), "chop.m": 0.5}
    import tempfile
    from pathlib import Path
    with tempfile.TemporaryDirectory() as d:
        path = g.save(Path(d) / "dc.json")
        assert main(["simulate", str(path), "--control", "--method", "euler", "--dt", "1e-4", "--t-end", "0.01",
                     "--quiet", "--input", "ref.omega=50"]) == 0, capsys.readouterr().err
