"""Every registered model round-trips through its model file: same variable graph, same results.

A model whose ``meta`` declares objectives is run in closed loop (control derived from the
meta defaults) on the graph read back; the others run as they are, with their ``meta`` inputs.
"""
from __future__ import annotations

import numpy as np
import pytest

from emr import Graph
from emr.cli import MODELS_GROUP, load_model, registered

MODELS = sorted(registered(MODELS_GROUP))
#: Models whose closed loop takes long to compile: their round trip runs with the slow tests.
LONG = {"fchev", "hev-power-split", "truck", "truck-two-source", "bev-pmsm"}


def _short_run(g):
    if g.meta.get("objectives"):
        from inversion import derive_control
        control = derive_control(g)
        g = control.graph
        inputs = {**g.meta.get("inputs", {}), **control.inputs}
    else:
        inputs = dict(g.meta.get("inputs", {}))
    dt = float(g.meta.get("dt", 1e-4))
    sim = g.compile(dt=dt, method=g.meta.get("method", "euler"))
    # a reference left to the run (an objective declared without one) holds at 0
    inputs.update({q: 0.0 for q in sim.inputs if q.startswith("ref.") and q not in inputs})
    t0 = float(g.meta.get("t_start", 0.0))
    return sim.run(t0 + 200 * dt, inputs, t_start=t0, log_every=10)


def test_every_registered_model_is_listed():
    assert {"ev-demo", "fchev", "truck", "truck-two-source"} <= set(MODELS)


@pytest.mark.parametrize("name", [pytest.param(n, marks=pytest.mark.slow) if n in LONG else n for n in MODELS])
def test_model_file_round_trip(name):
    g = load_model(name)
    text = g.to_json()
    back = Graph.from_json(text, source=f"{name}.json")
    assert back.to_json() == text
    va, vb = g.variables(), back.variables()
    assert set(va.dag.nodes) == set(vb.dag.nodes) and set(va.dag.edges) == set(vb.dag.edges)
    assert va.order() == vb.order()
    np.testing.assert_array_equal(_short_run(back).data, _short_run(g).data)
