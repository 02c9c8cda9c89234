"""Results for pandas and xarray, and saved to netCDF, Parquet and CSV (emr/export.py, emr/results.py)."""
from __future__ import annotations

import numpy as np
import pandas as pd
import pytest

import emr
from emr import EMRError
from emr.examples import ev_demo
from emr.export import csv_sidecar, load
from emr.results import Result


@pytest.fixture(scope="module")
def res():
    # the plain-Python loop: no compile, the same numbers as the compiled one
    return ev_demo().compile(dt=1e-3, method="euler", engine="python").run(0.05, {"chop.m": 0.6})


def test_names_match_every_column_audit_included(res):
    assert len(res.names) == res.data.shape[1]
    df = pd.DataFrame(res.data, columns=res.names)
    assert df.shape == res.data.shape
    assert res.names[:3] == ["t", "L.i", "chassis.v"]
    # the audit's integrals are named after their link or element, in J
    assert "E[bat.out → L.in]" in res.names and "E_loss[L]" in res.names and "E_supplied[bat]" in res.names
    assert res.unit("E_loss[L]") == "J"
    assert "energy lost by element L" == res.description("E_loss[L]")
    for n in res.names:
        np.testing.assert_array_equal(res[n], df[n].to_numpy())
    audit = res.energy_audit()
    assert res["E_loss[L]"][-1] - res["E_loss[L]"][0] == pytest.approx(audit.row("L").lost, rel=1e-12)
    assert res["E[L.out → chop.in]"][-1] == pytest.approx(audit.row("L").e_out, rel=1e-12)


def test_contains_keys_and_iteration(res):
    assert "chassis.v" in res and "E_loss[chop]" in res and "t" in res
    assert "chassis.w" not in res and 0 not in res and None not in res
    assert res.keys() == res.names == list(res)
    with pytest.raises(EMRError, match="result of graph 'ev-demo' has no variable 'nope'"):
        res["nope"]


def test_to_pandas_time_index_units_descriptions(res):
    df = res.to_pandas()
    assert df.index.name == "t"
    np.testing.assert_array_equal(df.index.to_numpy(), res.t)
    assert list(df.columns) == res.names[1:] + list(res.aliases)
    assert df.attrs["units"]["chassis.v"] == "m/s" and df.attrs["units"]["t"] == "s"
    assert df.attrs["units"]["E[chop.out → mot.in]"] == "J"
    assert df.attrs["descriptions"]["chassis.v"] == res.description("chassis.v") != ""
    assert df.attrs["graph"] == "ev-demo" and df.attrs["info"]["method"] == "euler"
    part = res.to_pandas(["chassis.v", "L.i"])
    assert list(part.columns) == ["chassis.v", "L.i"]
    with pytest.raises(EMRError, match="no variable 'chassis.w'"):
        res.to_pandas(["chassis.w"])


def test_to_xarray_units_as_variable_attributes(res):
    ds = res.to_xarray()
    assert ds["chassis.v"].dims == ("t",)
    assert ds["chassis.v"].attrs["units"] == "m/s"
    assert ds["t"].attrs["units"] == "s"
    assert ds["E_loss[L]"].attrs["units"] == "J"
    assert ds["L.i"].attrs["description"] == res.description("L.i")
    np.testing.assert_array_equal(ds["L.i"].to_numpy(), res["L.i"])
    assert set(ds.data_vars) == set(res.names[1:]) | set(res.aliases)
    assert ds.attrs["graph"] == "ev-demo"


@pytest.mark.parametrize("ext", [".nc", ".parquet", ".csv"])
def test_save_and_load_round_trip(res, tmp_path, ext):
    path = res.save(tmp_path / "sub" / f"run{ext}")
    assert path.is_file()
    back = load(path)
    ref = res.to_pandas()
    assert list(back.columns) == list(ref.columns)
    np.testing.assert_array_equal(back.index.to_numpy(), ref.index.to_numpy())
    # bit for bit: CSV writes repr(float), the binary formats keep the doubles
    np.testing.assert_array_equal(back.to_numpy(), ref.to_numpy())
    assert back.attrs["units"] == ref.attrs["units"]
    assert back.attrs["descriptions"] == ref.attrs["descriptions"]
    assert back.attrs["graph"] == "ev-demo"


@pytest.mark.parametrize("ext", [".nc", ".parquet", ".csv"])
def test_result_load_gives_back_the_result_saved(res, tmp_path, ext):
    back = emr.Result.load(res.save(tmp_path / f"run{ext}"))
    assert isinstance(back, emr.Result) and back.graph is None and back.graph_name == "ev-demo"
    assert back.names == res.names and back.aliases == res.aliases
    np.testing.assert_array_equal(back.data, res.data)  # bit for bit, the audit's integrals included
    for n in res.names + list(res.aliases):
        np.testing.assert_array_equal(back[n], res[n])
        assert back.unit(n) == res.unit(n) and back.description(n) == res.description(n)
    assert back.info == res.info
    assert back.final("bat.i") == res.final("L.i") == res.final("bat.i")
    assert back.final_state() == res.final_state() == {"L.i": res.final("L.i"), "chassis.v": res.final("chassis.v")}
    assert back.energy_audit() == res.energy_audit()
    assert back.energy_audit().max_relative_error == res.energy_audit().max_relative_error
    np.testing.assert_array_equal(back.power("L", "chop"), res.power("L", "chop"))
    np.testing.assert_array_equal(back.power("chop", "L"), -res.power("L", "chop"))
    assert back.link_powers().keys() == res.link_powers().keys()
    pd.testing.assert_frame_equal(back.to_pandas(), res.to_pandas(), check_like=False)
    assert back.to_pandas().attrs == res.to_pandas().attrs
    assert back.summary().splitlines()[1:] == res.summary().splitlines()[1:]
    # saved again, it is still the same result
    again = emr.Result.load(back.save(tmp_path / f"again{ext}"))
    np.testing.assert_array_equal(again.data, res.data)
    assert again.energy_audit() == res.energy_audit() and again.aliases == res.aliases
    # a loaded result starts a run as the result itself does
    sim = ev_demo().compile(dt=1e-3, method="euler", engine="python")
    np.testing.assert_array_equal(sim.run(0.06, {"chop.m": 0.6}, initial=back).data,
                                  sim.run(0.06, {"chop.m": 0.6}, initial=res).data)


def test_every_name_of_the_result_is_a_column(res, tmp_path):
    df = res.to_pandas()
    # a received variable (the battery's current is the inductor's) and a fed input
    assert res.aliases["bat.i"] == "L.i"
    np.testing.assert_array_equal(df["bat.i"].to_numpy(), res["L.i"])
    assert df.attrs["units"]["bat.i"] == "A"
    for name in list(res.layout.alias):
        if name != "t":
            np.testing.assert_array_equal(df[name].to_numpy(), res[name])
    # a fed input: the chopper's ratio reads a control block's output
    fed = ev_demo()
    fed.add(Ratio("cmd"))
    fed.feed("chop.m", "cmd.m")
    out = fed.compile(dt=1e-3, method="euler", engine="python").run(0.01)
    assert out.aliases["chop.m"] == "cmd.m"
    np.testing.assert_array_equal(out.to_pandas()["chop.m"].to_numpy(), np.full(out.t.size, 0.6))
    assert out.description("chop.m").endswith("(input of 'chop'), fed by 'cmd.m' (ratio commanded)")
    back = emr.Result.load(out.save(tmp_path / "fed.parquet"))
    np.testing.assert_array_equal(back["chop.m"], out["cmd.m"])
    assert back.description("chop.m") == out.description("chop.m")


class Ratio(emr.ControlBlock):
    """A constant chopper ratio, as a block's output."""

    internals = {"m": emr.Var("-", "ratio commanded")}

    @staticmethod
    def m(p):
        return 0.6


def test_descriptions_name_the_port_of_the_element_that_receives():
    res = ev_demo().compile(dt=1e-3, method="euler", engine="python").run(0.002, {"chop.m": 0.6})
    # the battery has one port, 'out': its current is received there, imposed by the inductor
    assert res.description("bat.i") == "i received by 'bat' on its port 'out', imposed by 'L.i' (inductor current)"
    assert res.description("mot.i") == "i received by 'mot' on its port 'in', imposed by 'chop.i_O' " \
                                       "(i on port 'out' of 'chop')"
    assert res.description("chop.i_O") == "i on port 'out' of 'chop'"
    assert res.description("L.i") == "inductor current"


def test_a_csv_file_alone_still_loads(res, tmp_path):
    path = res.save(tmp_path / "run.csv")
    assert csv_sidecar(path) == tmp_path / "run.csv.json" and csv_sidecar(path).is_file()
    csv_sidecar(path).unlink()
    back = emr.Result.load(path)
    # without the file beside it: every column its own, units only, no audit
    assert back.names == ["t"] + res.names[1:] + list(res.aliases) and back.aliases == {}
    np.testing.assert_array_equal(back["bat.i"], res["bat.i"])
    assert back.unit("chassis.v") == "m/s"
    with pytest.raises(EMRError, match="holds no energy audit"):
        back.energy_audit()


def test_save_some_columns_and_errors(res, tmp_path):
    back = Result.load(res.save(tmp_path / "two.parquet", ["chassis.v", "E_loss[L]"]))
    assert back.names == ["t", "chassis.v", "E_loss[L]"]
    with pytest.raises(EMRError, match=r"unknown extension '\.xlsx' \(use \.nc, \.parquet, \.csv\)"):
        res.save(tmp_path / "run.xlsx")
    with pytest.raises(EMRError, match="no such file"):
        Result.load(tmp_path / "missing.nc")
    bad = tmp_path / "bad.csv"
    bad.write_text("a,b\n1,2\n")
    with pytest.raises(EMRError, match="column 'a' is not 'name \\[unit\\]'"):
        Result.load(bad)
    with pytest.raises(EMRError, match="cannot write results to"):
        res.save(tmp_path / "two.parquet" / "run.nc")  # under a file


def test_thinned_keeps_every_kth_row_and_the_last(res):
    thin = res.thinned(7)
    np.testing.assert_array_equal(thin.t, np.append(res.t[::7], res.t[-1]))
    np.testing.assert_array_equal(thin["chassis.v"], np.append(res["chassis.v"][::7], res["chassis.v"][-1]))
    assert res.thinned(1).data.shape == res.data.shape


def test_compressed_netcdf_and_provenance(res, tmp_path):
    from emr.export import provenance

    back = load(res.save(tmp_path / "run.nc", compress=True))
    np.testing.assert_array_equal(back.to_numpy(), res.to_pandas().to_numpy())
    p = provenance(["/usr/bin/emr", "reproduce", "fchev", "--out", "my dir"])
    assert p["command"] == "emr reproduce fchev --out 'my dir'"
    import platform

    import numba
    assert (p["numba"], p["numpy"], p["python"]) == (numba.__version__, np.__version__, platform.python_version())


def test_a_battery_straight_onto_a_chopper_is_described_on_its_own_port():
    # the case of issue 19: the battery's current is imposed by the chopper (mirrored, its
    # port 'in' faces the battery); the battery has no port 'in', and the text says whose it is
    from emr.library import Chopper, DCMachine, Inductor, ShaftInertia, TorqueLoad, VoltageSource

    g = emr.Graph("drive").chain(VoltageSource("bat", voltage=48.0), Chopper("chop"), Inductor("L", inductance=1e-3),
                                 DCMachine("mot", k=0.1), ShaftInertia("J", inertia=0.01), TorqueLoad("load"))
    res = g.compile(dt=1e-4, method="euler", engine="python").run(0.001, {"chop.m": 0.5})
    assert res.description("bat.i") == "i received by 'bat' on its port 'out', imposed by 'chop.i_O' " \
                                       "(i on port 'in' of 'chop')"
    assert list(g["bat"].ports) == ["out"]
