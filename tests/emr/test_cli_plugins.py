"""A user's own elements at the command line: ``--plugin``, ``EMR_PLUGINS`` and the folder of ``file.py``."""
from __future__ import annotations

import json
import os
import subprocess
import sys
import textwrap
from pathlib import Path

import numpy as np
import pytest

from emr import Graph
from emr.cli import import_plugins, main, plugin_modules
from emr.cli import PluginError
from emr.modelfile import ModelFileError

#: The user's module: a battery whose resistance rises with its temperature (a source with a state).
PLUGIN = "user_thermal_pack_plugin"
PLUGIN_SOURCE = '''
"""A user's battery: R = R0 (1 + alpha (T - T_amb)), heated by its Joule loss."""
from pydantic import Field

import emr
from emr import EFFORT, ELECTRICAL, OUT, Params, Port, Source, Var


@emr.register
class ThermalPackBattery(Source):
    """Battery with a temperature state: u = E - R(T) i, C_th dT/dt = R(T) i^2 - (T - T_amb) / R_th."""

    class Params(Params):
        voltage: float = Field(description="open-circuit voltage E [V]")
        r0: float = Field(gt=0, description="resistance at ambient temperature [Ω]")
        alpha: float = Field(0.004, description="temperature coefficient of the resistance [1/K]")
        c_th: float = Field(gt=0, description="heat capacity [J/K]")
        r_th: float = Field(gt=0, description="thermal resistance to ambient [K/W]")
        t_amb: float = Field(25.0, description="ambient temperature [°C]")

    ports = {"out": Port(ELECTRICAL, OUT, EFFORT, effort="u", flow="i")}
    states = {"T": Var("°C", "pack temperature")}

    def initial_state(self):
        return {"T": self.params.t_amb}

    @staticmethod
    def u(p, T, i):
        return p.voltage - p.r0 * (1.0 + p.alpha * (T - p.t_amb)) * i

    @staticmethod
    def d_T(p, T, i):
        return (p.r0 * (1.0 + p.alpha * (T - p.t_amb)) * i * i - (T - p.t_amb) / p.r_th) / p.c_th
'''

MODEL = {
    "format": "emr-model", "version": 1, "name": "thermal-pack",
    "elements": [
        {"name": "bat", "type": "ThermalPackBattery",
         "params": {"voltage": 12.0, "r0": 0.1, "alpha": 0.004, "c_th": 2.0, "r_th": 5.0}},
        {"name": "L", "type": "Inductor", "params": {"inductance": 1e-3, "resistance": 0.1}},
        {"name": "load", "type": "ResistiveLoad", "params": {"resistance": 1.0}},
    ],
    "links": [["bat.out", "L.in"], ["L.out", "load.in"]],
    "meta": {"method": "rk4", "dt": 1e-3, "t_end": 2.0},
}


@pytest.fixture(scope="module")
def plugin_dir(tmp_path_factory):
    folder = tmp_path_factory.mktemp("plugin")
    (folder / f"{PLUGIN}.py").write_text(PLUGIN_SOURCE, encoding="utf-8")
    return folder


@pytest.fixture()
def model_file(tmp_path):
    path = tmp_path / "pack.json"
    path.write_text(json.dumps(MODEL, indent=2), encoding="utf-8")
    return path


def _final_row(csv_path: Path) -> dict:
    rows = np.genfromtxt(csv_path, delimiter=",", names=True)
    return {k: float(rows[k][-1]) for k in rows.dtype.names}


def test_own_element_loads_through_plugin_option(plugin_dir, model_file, tmp_path, monkeypatch, capsys):
    monkeypatch.syspath_prepend(str(plugin_dir))
    if PLUGIN not in sys.modules:
        # before the module is imported the file's type is unknown, and the error says how to make it known
        assert main(["check", str(model_file)]) == 1
        err = capsys.readouterr().err
        assert "unknown type 'ThermalPackBattery'" in err
        assert "@emr.register" in err and "--plugin MODULE" in err and "EMR_PLUGINS" in err
        assert "'emr.elements' entry point" in err
    assert main(["check", str(model_file), "--plugin", PLUGIN]) == 0
    out = capsys.readouterr().out
    assert "is causal: 3 elements, 2 links, 2 states" in out
    csv = tmp_path / "run.csv"
    assert main(["simulate", str(model_file), "--plugin", PLUGIN, "--quiet", "--out", str(csv)]) == 0
    capsys.readouterr()
    # the command ran the user's equations: the same as running the loaded graph in Python
    ref = Graph.load(model_file).compile(dt=1e-3, method="rk4").run(2.0, progress=False)
    final = _final_row(csv)
    temp = next(v for k, v in final.items() if k.startswith("batT"))
    assert temp == pytest.approx(ref.final("bat.T"), rel=1e-12)
    # the Joule heat warms the pack: at 2 s it is above ambient, below its steady rise R i² R_th
    i = ref.final("L.i")
    assert 25.0 < temp < 25.0 + 0.1 * (1 + 0.004 * (temp - 25.0)) * i * i * 5.0


def test_unknown_type_error_names_the_fix(tmp_path):
    data = json.loads(json.dumps(MODEL))
    data["elements"][0]["type"] = "NoSuchUserBattery"
    path = tmp_path / "bad.json"
    path.write_text(json.dumps(data, indent=2), encoding="utf-8")
    with pytest.raises(ModelFileError, match=r"unknown type 'NoSuchUserBattery' — only registered types can be "
                                             r"loaded: decorate its class with @emr\.register.*--plugin MODULE.*"
                                             r"EMR_PLUGINS.*'emr\.elements' entry point group"):
        Graph.load(path)


def test_emr_plugins_environment_variable(plugin_dir, model_file, tmp_path):
    """A fresh ``emr`` process, the module named only by ``EMR_PLUGINS`` (with another before it)."""
    csv = tmp_path / "env.csv"
    root = Path(__file__).resolve().parents[2]
    env = {**os.environ, "EMR_PLUGINS": f"json{os.pathsep} {PLUGIN}",
           "PYTHONPATH": os.pathsep.join([str(root), str(plugin_dir), os.environ.get("PYTHONPATH", "")])}
    code = "import sys; from emr.cli import main; sys.exit(main(sys.argv[1:]))"
    run = subprocess.run([sys.executable, "-c", code, "simulate", str(model_file), "--quiet", "--out", str(csv)],
                         env=env, capture_output=True, text=True, timeout=300, cwd=tmp_path)
    assert run.returncode == 0, run.stderr
    assert "energy balance" in run.stdout
    run2 = subprocess.run([sys.executable, "-c", code, "check", str(model_file)],
                          env={**env, "EMR_PLUGINS": ""}, capture_output=True, text=True, timeout=300)
    assert run2.returncode == 1 and "unknown type 'ThermalPackBattery'" in run2.stderr
    temp = next(v for k, v in _final_row(csv).items() if k.startswith("batT"))
    assert 25.0 < temp < 40.0


def test_plugin_names_from_environment_and_options():
    env = {"EMR_PLUGINS": f"a.b, c{os.pathsep}d,,"}
    assert plugin_modules(["c", "e"], environ=env) == ["a.b", "c", "d", "e"]
    assert plugin_modules(None, environ={}) == []


def test_bad_plugins_are_named(capsys):
    with pytest.raises(PluginError, match=r"plugin 'no_such_user_module_xyz': module not found"):
        import_plugins(["no_such_user_module_xyz"])
    with pytest.raises(PluginError, match=r"plugin 'my_elements\.py': module not found .*\(give the "
                                          r"module's name, without '\.py'\)"):
        import_plugins(["my_elements.py"])
    assert main(["models", "--plugin", "no_such_user_module_xyz"]) == 1
    assert "plugin 'no_such_user_module_xyz': module not found" in capsys.readouterr().err


@pytest.mark.parametrize("command", ["check", "simulate", "models", "diagram", "control", "params", "sweep"])
def test_every_command_takes_plugin(command, capsys):
    with pytest.raises(SystemExit) as ex:
        main([command, "--help"])
    assert ex.value.code == 0
    assert "--plugin MODULE" in capsys.readouterr().out


def test_model_file_imports_the_module_beside_it(tmp_path, monkeypatch, capsys):
    monkeypatch.setattr(sys, "path", list(sys.path))  # the folder put on the path is taken off after the test
    folder = tmp_path / "project"
    folder.mkdir()
    (folder / "beside_parts_h_cli.py").write_text(textwrap.dedent('''
        from emr.library import Inductor, ResistiveLoad, VoltageSource

        def parts():
            return [VoltageSource("src", voltage=24.0, resistance=0.5), Inductor("L", inductance=1e-3,
                    resistance=0.5), ResistiveLoad("load", resistance=5.0)]
    '''), encoding="utf-8")
    (folder / "model.py").write_text(textwrap.dedent('''
        import emr
        from beside_parts_h_cli import parts

        def build():
            g = emr.Graph("beside")
            g.chain(*parts())
            g.meta.update(method="rk4", dt=1e-4, t_end=0.05)
            return g
    '''), encoding="utf-8")
    monkeypatch.chdir(tmp_path)  # not the file's folder: the import must come from the file's own folder
    assert main(["check", "project/model.py:build"]) == 0
    assert "graph 'beside' is causal: 3 elements" in capsys.readouterr().out
    csv = tmp_path / "beside.csv"
    assert main(["simulate", "project/model.py:build", "--quiet", "--out", str(csv)]) == 0
    # 24 V over 0.5 + 0.5 + 5 Ω, after 50 time constants (τ = L / R = 0.17 ms)
    assert _final_row(csv)["Li_A"] == pytest.approx(24.0 / 6.0, rel=1e-9)


def test_diagram_help_names_model_files(capsys):
    from emr.cli import MODEL_HELP

    with pytest.raises(SystemExit):
        main(["diagram", "--help"])
    out = " ".join(capsys.readouterr().out.split())
    assert "a model file (.json, .toml)" in out and "path/to/file.py:function" in out
    assert " ".join(MODEL_HELP.split()) in out
