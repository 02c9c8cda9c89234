"""The result view's data and commands (diagrams/view.py, diagrams/view_cli.py): decimation, the
model file a saved result carries, ``emr view``, ``emr simulate --view``, ``Result.view``.
The page itself is tested in Chromium (test_view_browser.py)."""
from __future__ import annotations

import base64
import json
import re

import numpy as np
import pytest

import emr
from diagrams.view import COLUMNS, Run, frame_rows, graph_of, minmax_decimate, run_data, view_html
from emr.cli import main


@pytest.fixture
def ev_run(rlc_run):
    return rlc_run


def _page_data(text: str) -> dict:
    blob = re.search(r'<script type="application/json" id="emr-data">(.*?)</script>', text, re.S).group(1)
    return json.loads(blob.replace("<\\/", "</"))


def _f32(b64: str) -> np.ndarray:
    return np.frombuffer(base64.b64decode(b64), dtype=np.float32)


def test_minmax_decimation_keeps_every_peak():
    rng = np.random.default_rng(3)
    t = np.linspace(0.0, 10.0, 100_003)
    y = np.sin(t) + 0.01 * rng.standard_normal(t.size)
    spikes = rng.choice(t.size, 25, replace=False)
    y[spikes] += rng.choice([-5.0, 5.0], spikes.size)
    tx, yx = minmax_decimate(t, y, columns=500)
    assert tx.shape == yx.shape == (1000,)
    assert np.all(np.diff(tx) >= 0)  # in time order
    assert yx.max() == y.max() and yx.min() == y.min()
    # each spike is the extreme of its pixel column, kept at that column
    edges = np.linspace(0, t.size, 501).round().astype(int)
    for s in spikes:
        col = np.searchsorted(edges, s, side="right") - 1
        assert y[s] in (yx[2 * col], yx[2 * col + 1])
    # each column's pair holds its minimum and maximum, the one met first first
    c = 123
    seg = y[edges[c]:edges[c + 1]]
    first, second = (seg.min(), seg.max()) if seg.argmin() <= seg.argmax() else (seg.max(), seg.min())
    assert (yx[2 * c], yx[2 * c + 1]) == (first, second)
    # short series pass through; several columns at once
    assert minmax_decimate(t[:50], y[:50], columns=500)[1].tolist() == y[:50].tolist()
    two = minmax_decimate(t, np.column_stack([y, -y]), columns=500)[1]
    assert np.array_equal(two[:, 0], yx) and two[:, 1].max() == -y.min()


def test_frame_rows_spread_and_end_on_the_last_row():
    rows = frame_rows(10_001, 300)
    assert rows[0] == 0 and rows[-1] == 10_000 and rows.size == 300
    assert np.all(np.diff(rows) > 0)
    assert frame_rows(7, 300).tolist() == list(range(7))


def test_page_data_are_the_results(ev_run):
    res = ev_run
    data = run_data(Run(res, "ev"))
    rows = frame_rows(res.data.shape[0])
    t = np.frombuffer(base64.b64decode(data["t_frame"]), dtype=np.float64)
    assert np.array_equal(t, res.t[rows])
    assert np.allclose(_f32(data["variables"]["L.i"]["frame"]), res["L.i"][rows], rtol=1e-6)
    # the slider's frames hold what it shows (the links' variables), the plots everything
    assert "frame" not in data["variables"]["E_loss[L]"] and "plot" in data["variables"]["E_loss[L]"]
    p = res.power("L", "C")
    assert np.allclose(_f32(data["variables"]["P[L.out->C.in]"]["frame"]), p[rows], rtol=1e-5, atol=1e-3)
    assert data["pmax"] == pytest.approx(max(np.max(np.abs(x)) for x in res.link_powers().values()))
    assert p.min() < 0 < p.max()  # the ringing current does turn the link round
    # the audit at the end of the run is the result's energy audit
    audit = res.energy_audit()
    for name in ("src", "L", "C", "load"):
        row = audit.row(name)
        a = {k: _f32(v)[-1] for k, v in data["audit"][name].items()}
        scale = row.scale
        assert a["in"] == pytest.approx(row.e_in, abs=1e-5 * scale)
        assert a["out"] == pytest.approx(row.e_out, abs=1e-5 * scale)
        assert a["lost"] == pytest.approx(row.lost, abs=1e-5 * scale)
        assert a["stored"] == pytest.approx(row.stored, abs=1e-5 * scale)
        assert a["supplied"] == pytest.approx(row.supplied, abs=1e-5 * scale)
    # the energy flows: every link's net energy, turned round where it flowed upstream
    flows = {(f["source"], f["target"]): f["value"] for f in data["sankey"]["links"]}
    e = float(res["E[L.out → C.in]"][-1] - res["E[L.out → C.in]"][0])
    key = ("L", "C") if e >= 0 else ("C", "L")
    assert flows[key] == pytest.approx(abs(e), rel=1e-12)
    assert flows[("src", "losses")] == pytest.approx(audit.row("src").lost)
    assert flows[("C", "+C")] == pytest.approx(audit.row("C").stored)
    assert flows[("^src", "src")] == pytest.approx(audit.row("src").supplied)
    # the plots: one point pair per pixel column, the peaks kept
    assert _f32(data["variables"]["L.i"]["plot"]).size == 2 * COLUMNS
    assert _f32(data["variables"]["L.i"]["plot"]).max() == pytest.approx(res["L.i"].max(), rel=1e-6)
    # clicking the inductor plots its current and the powers of its two links
    assert {"L.i", "P[src.out->L.in]", "P[L.out->C.in]"} <= set(data["plots"]["L"])


def test_page_is_self_contained(ev_run):
    text = view_html(ev_run)
    assert not re.search(r"<(script|link|img|iframe)[^>]+(src|href)=", text)
    for url in re.findall(r"https?://[^\s\"'<>)]+", text):
        # namespaces and the licences' and libraries' own mentions only: nothing is loaded
        assert url.startswith(("http://www.w3.org/", "https://github.com/", "https://d3js.org/", "http://opensource",
                               "https://opensource", "https://leeoniya")), url
    for lib in ("uPlot", "d3-sankey", "d3-array", "d3-shape", "d3-path"):
        assert f"{lib}.LICENSE" in text
    assert "Copyright (c) 2022 Leon Sorokin" in text or "Leon Sorokin" in text


def test_saved_result_carries_its_model_and_views_alike(ev_run, tmp_path):
    for ext in (".nc", ".parquet", ".csv"):
        path = ev_run.save(tmp_path / f"run{ext}")
        back = emr.Result.load(path)
        g = graph_of(back)
        assert sorted(g.elements) == sorted(ev_run.graph.elements)
        assert [str(x) for x in g.links] == [str(x) for x in ev_run.graph.links]
    a, b = run_data(Run(ev_run)), run_data(Run(emr.Result.load(tmp_path / "run.nc")))
    assert a["svg"] == b["svg"] and a["plots"] == b["plots"] and a["sankey"] == b["sankey"]


def test_a_result_without_its_model_says_so(ev_run, tmp_path, capsys):
    import pandas as pd

    path = tmp_path / "bare.parquet"
    df = pd.DataFrame({"L.i": ev_run["L.i"]}, index=pd.Index(ev_run.t, name="t"))
    df.to_parquet(path)
    back = emr.Result.load(path)
    assert back.model_data is None
    with pytest.raises(emr.EMRError, match=r"carries no model file"):
        graph_of(back)
    assert main(["view", str(path), "-o", str(tmp_path / "v.html")]) == 1
    assert "bare.parquet" in capsys.readouterr().err
    assert not (tmp_path / "v.html").exists()


def test_emr_view_of_files_and_folders(ev_run, tmp_path, capsys):
    folder = tmp_path / "study"
    ev_run.save(folder / "timeseries_a.nc")
    ev_run.thinned(4).save(folder / "timeseries_b.nc")
    out = tmp_path / "view.html"
    assert main(["view", str(folder), "-o", str(out)]) == 0
    assert "2 run(s): a, b" in capsys.readouterr().out
    data = _page_data(out.read_text(encoding="utf-8"))
    assert [r["label"] for r in data["runs"]] == ["a", "b"] and not data["timeline"]
    assert data["runs"][1]["rows"] == ev_run.thinned(4).data.shape[0]
    assert main(["view", str(folder / "timeseries_a.nc"), str(folder / "timeseries_b.nc"), "--timeline",
                 "-o", str(out)]) == 0
    data = _page_data(out.read_text(encoding="utf-8"))
    assert data["timeline"] and data["runs"][1]["start"] == pytest.approx(0.05)
    assert main(["view", str(tmp_path / "nothing.nc"), "-o", str(out)]) == 1
    assert "no such result file or folder" in capsys.readouterr().err


@pytest.mark.slow  # compiles the demo's loop (about 10 s)
def test_emr_simulate_view(tmp_path):
    sim = tmp_path / "sim.html"
    assert main(["simulate", "ev-demo", "--t-end", "0.05", "--dt", "1e-3", "--quiet", "--view", str(sim)]) == 0
    data = _page_data(sim.read_text(encoding="utf-8"))
    assert data["runs"][0]["graph"] == "ev-demo" and len(data["runs"][0]["links"]) == 7


def test_result_view_shows_inline(ev_run, tmp_path):
    v = ev_run.view()
    html = v._repr_html_()
    assert html.startswith("<iframe srcdoc=") and "&lt;svg" in html
    path = tmp_path / "r.html"
    ev_run.view(path)
    assert path.read_text(encoding="utf-8") == v.html


def test_meta_a_model_file_cannot_hold_is_left_out_and_named(rlc_run, tmp_path):
    meta = rlc_run.graph.meta
    rlc_run.graph.meta = {**meta, "study": object(), "t_end": 0.05}
    try:
        path = rlc_run.save(tmp_path / "run.nc")
    finally:
        rlc_run.graph.meta = meta
    back = emr.Result.load(path)
    assert back.model_data["meta"] == {"t_end": 0.05, "not_saved": ["study"]}
    assert sorted(graph_of(back).elements) == ["C", "L", "load", "src"]
