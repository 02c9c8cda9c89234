"""``emr params`` gives a parameter's source only where the model declares one."""
from __future__ import annotations

import json
import textwrap

from emr.cli import main
from emr.settings import parameter_table

USER_MODEL = '''
from pydantic import Field

import emr
from emr import EFFORT, ELECTRICAL, OUT, Params, Port, Source
from emr.library import Chassis, Chopper, DCMachine, Gearbox, Inductor, RoadLoad, Wheel


class BikeBattery(Source):
    """A user's battery: u = E - R i."""

    class Params(Params):
        voltage: float = Field(description="open-circuit voltage [V] (datasheet; Table 3)")
        resistance: float = Field(description="internal resistance [Ω]")

    ports = {"out": Port(ELECTRICAL, OUT, EFFORT, effort="u", flow="i")}

    @staticmethod
    def u(p, i):
        return p.voltage - p.resistance * i


def build():
    g = emr.Graph("e-bike")
    g.chain(BikeBattery("bat", voltage=36.0, resistance=0.15), Inductor("arm", inductance=5e-4, resistance=0.2),
            Chopper("chop", efficiency=0.95), DCMachine("mot", k=0.1), Gearbox("gear", ratio=10.0, efficiency=0.95),
            Wheel("wheel", radius=0.35), Chassis("chassis", mass=100.0),
            RoadLoad("road", mass=100.0, rolling=0.01, drag_coefficient=0.9, frontal_area=0.6))
    g.meta["parameter_sources"] = {"chassis.mass": "rider + bike, weighed"}
    return g
'''


def test_user_graph_sources(tmp_path, capsys):
    path = tmp_path / "bike.py"
    path.write_text(textwrap.dedent(USER_MODEL), encoding="utf-8")
    assert main(["params", f"{path}:build", "--json"]) == 0
    rows = {(r["element"], r["parameter"]): r["source"] for r in json.loads(capsys.readouterr().out)}
    # the library's chopper cites the equation it implements (eq. 23), not a source of the user's value
    assert rows[("chop", "bidirectional")] == "given"
    assert rows[("chop", "efficiency")] == "given"
    assert not any(s.startswith("paper") and k[0] != "bat" for k, s in rows.items())
    # what the model declares: in its meta, and in its own class's description
    assert rows[("chassis", "mass")] == "rider + bike, weighed"
    assert rows[("bat", "voltage")] == "paper: Table 3"
    assert rows[("bat", "resistance")] == "assumption"


def test_reference_model_keeps_its_paper_sources():
    from models.fchev.plant import plant

    rows = {(r["element"], r["parameter"]): r["source"] for r in parameter_table(plant())}
    assert rows[("chop_fc", "bidirectional")] == "paper: eq. 23"
    assert rows[("fc", "n_cells")] == "paper: Table 1"
    assert rows[("L_fc", "inductance")] == "given"
