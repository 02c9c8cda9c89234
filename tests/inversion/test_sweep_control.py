"""``emr sweep --control``: the closed loop's strategy and control-block parameters are study keys."""
from __future__ import annotations

import textwrap

import pandas as pd
import pytest

from emr.cli import main

#: A model file: the two-source EV whose fuel cell takes the low-pass-filtered bus demand.
LOW_PASS_MODEL = '''
import emr
from pydantic import Field
from inversion import RuleBasedStrategy
from inversion.examples import ev_two_source


class LowPass(RuleBasedStrategy):
    class Params(emr.Params):
        tau: float = Field(0.5, gt=0, description="time constant of the fuel cell's share [s]")

    inputs = {"i_dem": emr.Var("A", "bus current demanded")}
    discrete = {"i_fc": emr.Var("A", "fuel-cell branch reference")}
    measures = {"i_dem": "ref:bus.i"}
    supplies = {"i_fc": "reference:chop_fc.i_O"}
    sample_time = 0.01

    @staticmethod
    def next_i_fc(p, i_dem, i_fc):
        return i_fc + p.dt / (p.tau + p.dt) * (i_dem - i_fc)


def build():
    g = ev_two_source()
    g.meta["strategy"] = LowPass("ems")
    g.meta["inputs"] = {"ref.v": 12.0}
    return g
'''


def sweep(tmp_path, model, *args):
    out = tmp_path / "out"
    assert main(["sweep", model, "--control", *args, "--quiet", "--out", str(out)]) == 0
    table = pd.read_csv(out / "metrics.csv", index_col="case", keep_default_na=False)
    assert (table["error"] == "").all(), table["error"].tolist()
    return table


def test_a_fixed_ratio_is_swept_by_name(tmp_path):
    table = sweep(tmp_path, "inversion.examples:ev_two_source", "--param", "ems.k_1=0.7,0.3",
                  "--param", "input:ref.v=12", "--metric", "final:chop_fc.i_O", "--metric", "final:chop_bat.i_O",
                  "--t-end", "2")
    share = table["final:chop_fc.i_O"] / table["final:chop_bat.i_O"]
    # k_2 = 0.3 stays: the fuel cell's current over the battery's is k_1 / k_2
    assert share.tolist() == pytest.approx([0.7 / 0.3, 1.0], rel=2e-3)


def test_a_rule_based_strategy_time_constant_and_a_controller_gain_are_swept(tmp_path):
    path = tmp_path / "lowpass.py"
    path.write_text(textwrap.dedent(LOW_PASS_MODEL))
    table = sweep(tmp_path, f"{path}:build", "--param", "ems.tau=0.05,1.0", "--metric", "max:chop_fc.i_O",
                  "--metric", "max:chop_bat.i_O", "--t-end", "1")
    fc, bat = table["max:chop_fc.i_O"].to_numpy(), table["max:chop_bat.i_O"].to_numpy()
    # the slower the filter, the less of the acceleration's peak the fuel cell takes, the more the battery
    assert fc[1] < 0.5 * fc[0] and bat[1] > bat[0]
    table = sweep(tmp_path, f"{path}:build", "--param", "ctl_chassis.kp=2000,8000", "--metric", "max:chassis.v",
                  "--t-end", "2")
    v = table["max:chassis.v"].to_numpy()
    # the speed PI on the 1500 kg chassis: m s² + kp s + ki, damping kp / (2 sqrt(ki m)) = 0.25 at kp = 2000
    # and 1 at the tuned kp ≈ 8080: from 10 to 12 m/s the PI's zero overshoots both, the weaker damping
    # more than three times as much (1.03 against 0.28 m/s)
    assert v[0] - 12.0 > 3.0 * (v[1] - 12.0) > 0.0


def test_a_control_key_without_control_says_add_control(tmp_path, capsys):
    code = main(["sweep", "inversion.examples:ev_two_source", "--param", "ems.k_1=0.7,0.3", "--metric",
                 "final:chassis.v", "--quiet", "--out", str(tmp_path / "o")])
    assert code == 1
    err = capsys.readouterr().err
    assert "--param 'ems.k_1': model 'ev-two-source' has no element 'ems'" in err and "add --control" in err
