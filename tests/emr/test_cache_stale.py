"""A cache that cannot go stale (emr/cache.py, emr/jit.py): each way an edit could leave
old code in use — a helper reached as ``mod.f``, one reached as ``Cls.f``, a partial's
argument, a ``__code__`` replaced in place — followed by a compile of the new code and
its new result; the bounds of the in-memory caches, and the call that empties them.

Where the disk cache is concerned, the second compile runs in another process (the
same Python), on a private cache folder.
"""
from __future__ import annotations

import functools
import importlib
import json
import math
import os
import subprocess
import sys
import types

import pytest
from pydantic import Field

import emr
from emr import cache, jit
from emr.library import Inductor, VoltageSource

ELEMENT = '''
from emr import ELECTRICAL, EFFORT, IN, Port, Source
{imports}

{helpers}


class Sink(Source):
    """Chain end: u computed by a helper."""

    ports = {{"in": Port(ELECTRICAL, IN, EFFORT, effort="u", flow="i")}}

    @staticmethod
    def u(p, i):
        return {call}
'''

HELPER_MODULE = '''
import numba


@numba.njit
def f(i):
    return {gain} * i
'''

SCRIPT = '''
import json, sys
sys.path.insert(0, sys.argv[1])
import emr
import emr.cache
from emr.library import Inductor, VoltageSource
from relmod import Sink

g = emr.Graph("stale")
g.chain(VoltageSource("src", voltage=10.0, resistance=0.0), Inductor("L", inductance=0.1, resistance=1.0),
        Sink("end"))
sim = g.compile(dt=1e-3, method="euler", engine=sys.argv[2])
res = sim.run(0.5, log_every=100)
print(json.dumps({"hit": sim.cache_hit, "final": res.final("L.i"),
                  "fingerprint": emr.cache.fingerprint(Sink.u)}))
'''


def settled(gain: float, offset: float = 0.0) -> float:
    """L.i at the end of the run of SCRIPT for u = gain i + offset: (E - offset) / (R + gain)."""
    return (10.0 - offset) / (1.0 + gain)


@pytest.fixture
def project(tmp_path):
    """A source folder, a script compiling a graph of its ``relmod.Sink``, a private cache folder."""
    src = tmp_path / "src"
    src.mkdir()
    (tmp_path / "run.py").write_text(SCRIPT)
    env = dict(os.environ, EMR_CACHE_DIR=str(tmp_path / "cache"), PYTHONDONTWRITEBYTECODE="1")
    env.pop("EMR_CACHE", None)

    def write(name, text):
        (src / f"{name}.py").write_text(text)

    def run(engine="numba"):
        proc = subprocess.run([sys.executable, str(tmp_path / "run.py"), str(src), engine], env=env,
                              capture_output=True, text=True, timeout=600)
        assert proc.returncode == 0, proc.stderr
        return json.loads(proc.stdout.strip().splitlines()[-1])

    return types.SimpleNamespace(src=src, write=write, run=run, cache=tmp_path / "cache")


def test_a_helper_reached_as_module_attribute_is_followed(project):
    # before: the key named the module 'helpers' only; the edited helper hit the old machine code
    project.write("relmod", ELEMENT.format(imports="import helpers", helpers="", call="helpers.f(i)"))
    project.write("helpers", HELPER_MODULE.format(gain=0.5))
    first, second = project.run(), project.run()
    assert not first["hit"] and second["hit"]
    assert first["final"] == second["final"] == pytest.approx(settled(0.5), rel=1e-3)
    project.write("helpers", HELPER_MODULE.format(gain=2.0))  # only the helper's module changes
    third = project.run()
    assert not third["hit"] and third["final"] == pytest.approx(settled(2.0), rel=1e-3)


def test_a_helper_reached_as_class_attribute_is_followed(project):
    # numba compiles no attribute of a plain class (``Cls.f`` is an untyped global to it,
    # numba 0.68), so such a relation runs on the Python engine; its fingerprint (what
    # Simulation.with_params compares, and the key of the caches) must follow ``Cls.f``
    helpers = "class Helpers:\n    @staticmethod\n    def f(i):\n        return {gain} * i\n"
    project.write("relmod", ELEMENT.format(imports="", helpers=helpers.format(gain=0.5), call="Helpers.f(i)"))
    first, second = project.run("python"), project.run("python")
    assert first["fingerprint"] == second["fingerprint"]  # the same in every process
    assert first["final"] == pytest.approx(settled(0.5), rel=1e-3)
    project.write("relmod", ELEMENT.format(imports="", helpers=helpers.format(gain=2.0), call="Helpers.f(i)"))
    third = project.run("python")
    assert third["fingerprint"] != first["fingerprint"]
    assert third["final"] == pytest.approx(settled(2.0), rel=1e-3)


def test_code_replaced_in_place_compiles_again(project, monkeypatch):
    # what IPython's autoreload does: the function object stays, its __code__ changes
    monkeypatch.setenv("EMR_CACHE_DIR", str(project.cache))
    monkeypatch.syspath_prepend(str(project.src))
    project.write("relmod", ELEMENT.format(imports="", helpers="", call="0.5 * i"))
    monkeypatch.delitem(sys.modules, "relmod", raising=False)
    relmod = importlib.import_module("relmod")
    monkeypatch.delitem(sys.modules, "relmod")

    def graph():
        g = emr.Graph("stale")  # as SCRIPT names it: the name is in the generated source
        g.chain(VoltageSource("src", voltage=10.0, resistance=0.0),
                Inductor("L", inductance=0.1, resistance=1.0), relmod.Sink("end"))
        return g

    g = graph()
    old = g.compile(dt=1e-3, method="euler")
    assert old.run(0.5, log_every=100).final("L.i") == pytest.approx(settled(0.5), rel=1e-3)
    fn = relmod.Sink.u
    dispatcher = jit.jitted(fn)
    # as the module's own import compiles it: without this file's __future__ flags
    new_code = compile(ELEMENT.format(imports="", helpers="", call="2.0 * i + 1.0"), str(project.src / "relmod.py"),
                       "exec", dont_inherit=True)
    ns: dict = {}
    exec(new_code, ns)  # noqa: S102 - the test's own source
    fn.__code__ = ns["Sink"].u.__code__
    assert relmod.Sink.u is fn
    assert jit.jitted(fn) is not dispatcher  # a fresh dispatcher for the new code
    assert jit.jitted(fn)(0.0, 3.0) == 7.0
    for again in (g, graph()):  # the graph built before the edit, and one built after
        sim = again.compile(dt=1e-3, method="euler")
        assert sim._ns["_loop"] is not old._ns["_loop"]
        assert sim.run(0.5, log_every=100).final("L.i") == pytest.approx(settled(2.0, 1.0), rel=1e-3)
    # the entry written for the new code is the new code's: another process loads it
    project.write("relmod", ELEMENT.format(imports="", helpers="", call="2.0 * i + 1.0"))
    other = project.run()
    assert other["hit"] and other["final"] == pytest.approx(settled(2.0, 1.0), rel=1e-3)


def _gain(k, p, i):
    return k * i


class PartialSink(emr.Source):
    """Chain end u = k i, its relation a partial of its parameter (made per instance)."""

    ports = {"in": emr.Port(emr.ELECTRICAL, emr.IN, emr.EFFORT, effort="u", flow="i")}

    class Params(emr.Params):
        k: float = Field(0.5, description="gain [Ohm]")

    @staticmethod
    def u(p, i):  # replaced per instance by make_relations
        return p.k * i

    def make_relations(self):
        return {"u": functools.partial(_gain, float(self.params.k))}


def test_a_partials_argument_is_part_of_its_fingerprint():
    def rl(k):
        g = emr.Graph("partial")
        g.chain(VoltageSource("src", voltage=10.0, resistance=0.0), Inductor("L", inductance=0.1, resistance=1.0),
                PartialSink("end", k=k))
        return g

    # numba compiles no partial: such a relation runs on the Python engine
    sim = rl(0.5).compile(dt=1e-3, method="euler", engine="python")
    assert sim.run(0.5, log_every=100).final("L.i") == pytest.approx(settled(0.5), rel=1e-3)
    # before: a partial counted by its type, with_params kept the old relation and its old k
    with pytest.raises(emr.ParameterError, match="element 'end'.*changes the generated loop"):
        sim.with_params({"end.k": 2.0})
    new = rl(2.0).compile(dt=1e-3, method="euler", engine="python")
    assert new.run(0.5, log_every=100).final("L.i") == pytest.approx(settled(2.0), rel=1e-3)
    # arguments, keywords and the function, recursively
    base = cache.fingerprint(functools.partial(_gain, 0.5))
    assert cache.fingerprint(functools.partial(_gain, 0.5)) == base
    assert cache.fingerprint(functools.partial(_gain, 2.0)) != base
    assert cache.fingerprint(functools.partial(_gain, k=0.5)) != cache.fingerprint(functools.partial(_gain, k=2.0))
    nested = functools.partial(functools.partial(_gain, 0.5), None)
    assert cache.fingerprint(nested) != cache.fingerprint(functools.partial(functools.partial(_gain, 2.0), None))
    assert cache.fingerprint(functools.partial(max, 0.5)) != cache.fingerprint(functools.partial(min, 0.5))


def test_the_fingerprint_follows_nested_chains_cells_and_cycles():
    inner = types.ModuleType("inner")
    outer = types.ModuleType("outer")
    outer.inner = inner

    glb = {"outer": outer}
    exec("def via_global(x):\n    return outer.inner.f(x)\n", glb)  # noqa: S102 - outer is a global of it
    via_global = glb["via_global"]
    inner.f = lambda x: 2.0 * x
    before = cache.fingerprint(via_global)
    assert cache.fingerprint(via_global) == before
    inner.f = lambda x: 3.0 * x
    assert cache.fingerprint(via_global) != before

    def with_cell(mod):
        def rel(x):
            return mod.f(x) + math.pi
        return rel

    a = types.ModuleType("a")
    a.f = lambda x: x
    first = cache.fingerprint(with_cell(a))
    a.f = lambda x: -x
    assert cache.fingerprint(with_cell(a)) != first

    # two helpers calling each other, and a list holding itself: followed once each
    ns: dict = {}
    exec("def ping(n):\n    return pong(n - 1) if n else 0\n\ndef pong(n):\n    return ping(n)\n", ns)  # noqa: S102
    loop: list = [1.0]
    loop.append(loop)
    assert cache.fingerprint(ns["ping"]) == cache.fingerprint(ns["ping"])
    assert cache.fingerprint(loop) == cache.fingerprint(loop)
    # an object the key can only name goes to ``opaque``: in-memory keys add its identity
    opaque: list = []
    holder = object()
    cache.fingerprint(types.FunctionType(via_global.__code__, {"outer": holder}), opaque)
    assert holder in opaque


def test_the_in_memory_caches_are_bounded():
    lru = cache.LRU("test", 3, register=False)
    for k in range(5):
        lru[k] = k
    assert len(lru) == 3 and 0 not in lru and 1 not in lru
    assert lru.get(2) == 2  # now the most recent: 3 goes next
    lru[5] = 5
    assert 3 not in lru and 2 in lru and lru[5] == 5
    with pytest.raises(KeyError):
        lru[0]
    with pytest.raises(ValueError, match="cache 'bad'"):
        cache.LRU("bad", 0, register=False)
    # the dispatchers of jit: one per function and fingerprint, the oldest dropped
    small = cache.LRU("emr.jit.jitted (test)", 2, register=False)
    fns = [eval(f"lambda x: x + {k}") for k in range(3)]  # noqa: S307 - three distinct functions
    for fn in fns:
        jit._dispatcher(small, fn, {"nogil": True})
    assert len(small) == 2
    assert jit._BUILD_CACHE.maxsize == jit.BUILD_CACHE_SIZE
    assert jit._JIT_CACHE.maxsize == jit._CALLED_CACHE.maxsize == jit.DISPATCHER_CACHE_SIZE


def test_one_call_empties_every_in_memory_cache(tmp_path, monkeypatch, capsys):
    import argparse

    import inversion  # noqa: F401 - registers its caches with emr
    from emr import cache_cli
    from emr.library import couplings  # noqa: F401 - registers its cache

    monkeypatch.setenv("EMR_CACHE_DIR", str(tmp_path / "cache"))
    g = emr.Graph("clear")
    g.chain(VoltageSource("src", voltage=10.0, resistance=0.0), Inductor("L", inductance=0.1, resistance=1.0),
            PartialSink("end"))
    g.compile(dt=1e-3, method="euler", engine="python")
    jit.jitted(_gain)
    names = set(cache.memory_info())
    assert {"emr.jit.build", "emr.jit.jitted", "emr.jit.relations", "emr.elements.forms", "emr.forms.wrappers",
            "emr.params.tuple_types", "emr.study.simulations", "emr.library.couplings.shared",
            "inversion.assembly.holds", "inversion.blocks.helpers", "inversion.law.unit_settling"} <= names
    held = emr.clear_caches()
    assert held["emr.jit.jitted"] >= 1 and held["emr.params.tuple_types"] >= 1
    assert not any(cache.memory_info().values())
    # the command: --memory leaves the folder alone
    jit.jitted(_gain)
    parser = argparse.ArgumentParser(prog="emr cache")
    cache_cli.configure(parser)
    (tmp_path / "cache" / "loops").mkdir(parents=True)
    (tmp_path / "cache" / "loops" / "emr_loop_0.py").write_text("# an entry\n")
    assert cache_cli.run(parser.parse_args(["clear", "--memory"])) == 0
    assert "emptied the in-memory caches" in capsys.readouterr().out
    assert not any(cache.memory_info().values()) and cache.info()["entries"] == 1
    assert cache_cli.run(parser.parse_args(["clear"])) == 0
    assert cache.info()["entries"] == 0


def test_a_mirrored_forms_wrapper_follows_code_replaced_in_place():
    # a mirrored form's relation is a wrapper calling the declared one through numba's
    # register_jitable, which keeps the machine code it first compiled for good
    from emr import forms

    ns: dict = {}
    exec("def rel(p, i):\n    return 2.0 * i\n", ns)  # noqa: S102 - the test's own source
    fn = ns["rel"]
    old = forms._wrap(fn, through=frozenset({"i"}), negate_out=True)
    assert old(0.0, 3.0) == 6.0 and jit.jitted(old)(0.0, 3.0) == 6.0  # -(2 (-i))
    exec("def rel(p, i):\n    return 5.0 * i\n", ns)  # noqa: S102
    fn.__code__ = ns["rel"].__code__
    new = forms._wrap(fn, through=frozenset({"i"}), negate_out=True)
    assert new is not old
    assert new(0.0, 3.0) == 15.0 and jit.jitted(new)(0.0, 3.0) == 15.0
