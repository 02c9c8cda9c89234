"""The strategy API as a student meets it: what a wrong supply or a class is told, the sample time."""
import numpy as np
import pytest
from pydantic import Field

import emr
from inversion import CriterionError, FixedRatio, InversionError, RuleBasedStrategy, derive_control
from inversion.examples import ev_two_source


def supplying(target):
    """A strategy giving the fuel cell half the demanded bus current, as ``target``."""

    class Half(RuleBasedStrategy):
        inputs = {"i_dem": emr.Var("A", "bus current demanded")}
        discrete = {"i_fc": emr.Var("A", "fuel-cell branch reference")}
        measures = {"i_dem": "ref:bus.i"}
        supplies = {"i_fc": target}
        sample_time = 0.01

        @staticmethod
        def next_i_fc(p, i_dem):
            return 0.5 * i_dem

    return Half


BRANCHES = r"chop_fc\.i_O \(bus\.i1\), chop_bat\.i_O \(bus\.i2\)"


def test_a_supply_naming_no_variable_names_it_and_the_branches():
    with pytest.raises(InversionError, match=r"strategy 'ems' output 'i_fc' supplies 'reference:chop_xx\.i_O': "
                                             r"'chop_xx\.i_O' is no variable of graph 'ev-two-source' \(branches "
                                             rf"of its couplings: bus\.i of {BRANCHES}; objectives: chassis\.v\)"):
        derive_control(ev_two_source(), strategy=supplying("reference:chop_xx.i_O")("ems"))
    # a ratio cannot be an objective's: the objectives are not offered
    with pytest.raises(InversionError, match=rf"'ratio:chop_fc\.u'.*\(branches of its couplings: bus\.i of "
                                             rf"{BRANCHES}\)$"):
        derive_control(ev_two_source(), strategy=supplying("ratio:chop_fc.u")("ems"))


def test_a_supply_naming_a_variable_off_the_branches_names_it_and_the_branches():
    # the inductor's current is a variable, but not the bus branch (the chopper's i_O is)
    with pytest.raises(CriterionError, match=r"no strategy supplies their criteria .*; strategy 'ems' supplies "
                                             r"reference:L_bat\.i, which is no branch of 'bus\.i' \(its branches: "
                                             rf"{BRANCHES}\)"):
        derive_control(ev_two_source(), strategy=supplying("reference:L_bat.i")("ems"))


def test_a_meta_strategy_missing_one_branch_names_the_stray_supply():
    g = ev_two_source()
    g.meta["strategy"] = FixedRatio({"L_fc.i": 1.0, "chop_bat.i_O": 1.0})
    with pytest.raises(CriterionError, match=r"no criterion for branch\(es\) chop_fc\.i_O .*strategy 'ems' "
                                             rf"supplies ratio:L_fc\.i, which is no branch of 'bus\.i' \(its "
                                             rf"branches: {BRANCHES}\)"):
        derive_control(g)


def test_a_supply_no_inversion_reads_lists_the_distributed_branches():
    st = FixedRatio({"chop_fc.i_O": 0.7, "chop_bat.i_O": 0.3, "L_bat.i": 1.0})
    with pytest.raises(CriterionError, match=r"strategy 'ems' supplies ratio:L_bat\.i, which no inversion of graph "
                                             r"'ev-two-source' needs \(check the branch or objective names; branches "
                                             rf"distributed: bus\.i of {BRANCHES}; objectives: chassis\.v\)"):
        derive_control(ev_two_source(), strategy=st)


def test_a_class_given_for_an_instance_is_refused_as_such():
    cls = supplying("reference:chop_fc.i_O")
    with pytest.raises(InversionError, match=r"^strategy=Half is a class: pass an instance: Half\('ems'\)$"):
        derive_control(ev_two_source(), strategy=cls)
    with pytest.raises(InversionError, match=r"pass an instance: FixedRatio\(\{branch: k_D, \.\.\.\}\)"):
        derive_control(ev_two_source(), strategy=FixedRatio)
    g = ev_two_source()
    g.meta["strategy"] = cls
    with pytest.raises(InversionError, match=r"strategy=Half is a class: pass an instance"):
        derive_control(g)


class LowPass(RuleBasedStrategy):
    """A first-order discrete low-pass filter of the demand: its gain is set by its own period."""

    class Params(emr.Params):
        tau: float = Field(0.5, gt=0, description="filter time constant [s]")

    inputs = {"u": emr.Var("A", "demand")}
    discrete = {"y": emr.Var("A", "filtered demand")}
    measures = {"u": "ref:bus.i"}
    supplies = {"y": "reference:chop_bat.i_O"}
    sample_time = 0.01

    @staticmethod
    def next_y(p, u, y):
        alpha = p.dt / (p.tau + p.dt)
        return y + alpha * (u - y)


def filtered(block, t_end, dt=1e-3):
    g = emr.Graph("filter")
    g.add(block)
    res = g.compile(dt=dt, method="euler").run(t_end, inputs={"ems.u": 1.0}, log_every=1)
    return res


@pytest.mark.parametrize(("block", "ts"), [(LowPass("ems"), 0.01), (LowPass("ems", sample_time=0.02), 0.02),
                                           (LowPass("ems").with_params(dt=0.025, tau=0.2), 0.025)])
def test_a_rule_reads_its_sample_time(block, ts):
    assert block.params.dt == block.sample_time == ts
    res = filtered(block, 0.2)
    alpha = ts / (block.params.tau + ts)
    # samples at 0, ts, 2 ts, ...: just before the sample at n ts, n samples of a unit step
    for n in range(1, round(0.2 / ts)):
        k = np.argmin(np.abs(res.t - (n * ts - 1e-3)))
        assert res["ems.y"][k] == pytest.approx(1.0 - (1.0 - alpha) ** n, rel=1e-12)
    assert res.final("ems.y") == pytest.approx(1.0 - (1.0 - alpha) ** round(0.2 / ts), rel=1e-12)


def test_the_sample_time_is_one_value():
    with pytest.raises(emr.errors.DefinitionError, match=r"strategy 'ems': sample_time=0\.01 and dt=0\.02 differ"):
        LowPass("ems", sample_time=0.01, dt=0.02)
    assert LowPass("ems", dt=0.02).sample_time == 0.02
    with pytest.raises(emr.errors.DefinitionError, match=r"strategy 'ems': rule\(s\) next_y read p\.dt, but the "
                                                         r"sample time is 0 .*give sample_time > 0"):
        LowPass("ems", sample_time=0.0)
    with pytest.raises(emr.errors.DefinitionError, match=r"strategy class 'OwnDt': parameter 'dt' is the sample time"):
        class OwnDt(LowPass):
            class Params(emr.Params):
                dt: float = Field(1.0, description="my own step [s]")
