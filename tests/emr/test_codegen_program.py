"""The three parts of the code generation (emr/codegen/): layout, program, Python emitter.

The program is run three ways on the same graphs and must give the same bits in every
logged column: the emitted Python compiled by numba, the emitted Python as plain Python,
and an interpreter of the program's nodes written here, which knows nothing of the
emitter (a second back end over the same program, as a C emitter will be).
"""
from __future__ import annotations

import ast
import inspect
import keyword
import re

import numpy as np
import pytest
from pydantic import Field

import emr
import emr.simulation
from emr import ControlBlock, Params, Var, codegen
from emr.codegen import nodes, python
from emr.codegen.program import LOOP_PARAMS
from emr.codegen.writer import SourceWriter
from emr.inputs import segment
from emr.library import Capacitor, Chassis, Inductor, ResistiveLoad, RoadLoad, VoltageSource
from emr.library import ForceSource as Force


class SampledTracker(ControlBlock):
    """Sampled proportional speed control towards a reference input: z_k = g (v*(t_k) - v(t_k))."""

    kind = "inversion-controller"
    sample_time = 0.004

    class Params(Params):
        gain: float = Field(gt=0, description="gain g [1/s]")

    inputs = {"v": Var("m/s", "measured speed"), "v_ref": Var("m/s", "speed reference")}
    discrete = {"a": Var("m/s²", "acceleration command", 0.0)}

    @staticmethod
    def next_a(p, v, v_ref):
        return p.gain * (v_ref - v)


def sampled_graph() -> emr.Graph:
    """A chassis driven by a sampled block tracking a table input: inputs, samples, audit."""
    g = emr.Graph("sampled-tracker")
    g.chain(Force("free"), Chassis("ch", mass=2.0), RoadLoad("road", mass=2.0, rolling=0.01))
    g.add(SampledTracker("ctl", gain=8.0))
    g.feed("ctl.v", "ch.v")
    g.feed("ch.delta", "ctl.a")
    return g


class TwoOutputTracker(ControlBlock):
    """The tracker with relations of several outputs: its error and its square, its command and a count."""

    kind = "inversion-controller"
    sample_time = 0.004

    class Params(Params):
        gain: float = Field(gt=0, description="gain g [1/s]")

    inputs = {"v": Var("m/s", "measured speed"), "v_ref": Var("m/s", "speed reference")}
    internals = {"e": Var("m/s", "speed error"), "e2": Var("m²/s²", "its square")}
    discrete = {"a": Var("m/s²", "acceleration command", 0.0), "n": Var("-", "samples taken", 0.0)}

    @staticmethod
    @emr.computes("e", "e2")
    def error(p, v, v_ref):
        e = v_ref - v
        return e, e * e

    @staticmethod
    @emr.computes("next_a", "next_n")
    def sample(p, e, n):
        return p.gain * e, n + 1.0


def multi_output_graph() -> emr.Graph:
    """The sampled tracker's chassis driven by relations of several outputs (one call each)."""
    g = emr.Graph("two-output-tracker")
    g.chain(Force("free"), Chassis("ch", mass=2.0), RoadLoad("road", mass=2.0, rolling=0.01))
    g.add(TwoOutputTracker("ctl", gain=8.0))
    g.feed("ctl.v", "ch.v")
    g.feed("ch.delta", "ctl.a")
    return g


def rlc() -> emr.Graph:
    """A stiff RLC chain (time constants of 1-2 ms, an oscillation of 0.45 ms)."""
    g = emr.Graph("stiff-rlc")
    g.chain(VoltageSource("src", voltage=48.0, resistance=0.05), Inductor("L", inductance=1e-4),
            Capacitor("C", capacitance=2e-3), ResistiveLoad("load", resistance=0.5))
    return g


REF = {"ctl.v_ref": (np.array([0.0, 0.1, 0.3]), np.array([0.0, 3.0, 1.0]))}
CASES = [("sampled", sampled_graph, REF, 1e-3, 0.4), ("rlc", rlc, {}, 2e-4, 0.02),
         ("two-output", multi_output_graph, REF, 1e-3, 0.4)]


# --- an interpreter of the program's nodes ----------------------------------------------

class Returned(Exception):
    """A `Return` leaving the function being interpreted."""

    def __init__(self, value):
        self.value = value


class Interpreter:
    """Runs a `Program` node by node with Python floats (IEEE doubles, as compiled code).

    ``_eval_step`` (the evaluation as the loop calls it) is ``_eval``; relations, the
    table look-up and the program's tables come from the program itself.
    """

    BINARY = {"+": lambda a, b: a + b, "-": lambda a, b: a - b, "*": lambda a, b: a * b,
              "/": lambda a, b: a / b, "%": lambda a, b: a % b}
    COMPARE = {"<": lambda a, b: a < b, "<=": lambda a, b: a <= b, ">": lambda a, b: a > b,
               ">=": lambda a, b: a >= b, "==": lambda a, b: a == b, "!=": lambda a, b: a != b}

    def __init__(self, program):
        self.functions = {fn.name: fn for fn in program.functions}
        self.functions["_eval_step"] = self.functions["_eval"]
        self.globals = {**program.tables, **program.relations, "_segment": segment, "max": max, "abs": abs}

    def call(self, name, args):
        fn = self.functions.get(name)
        if fn is None:
            return self.globals[name](*args)
        frame = dict(zip((p.name for p in fn.params), args))
        try:
            self.block(fn.body, frame)
        except Returned as r:
            return r.value
        return None

    def value(self, e, f):
        if isinstance(e, nodes.Name):
            return f[e.id] if e.id in f else self.globals[e.id]
        if isinstance(e, nodes.Const):
            return e.value
        if isinstance(e, nodes.Item):
            arr, idx = self.value(nodes.Name(e.array), f), tuple(self.value(i, f) for i in e.indices)
            return arr[idx if len(idx) > 1 else idx[0]]
        if isinstance(e, nodes.Row):
            return f[e.array][self.value(e.index, f)]
        if isinstance(e, nodes.Tuple):
            return tuple(self.value(i, f) for i in e.items)
        if isinstance(e, nodes.Call):
            return self.call(e.function, [self.value(a, f) for a in e.args])
        if isinstance(e, nodes.BinOp):
            return self.BINARY[e.op](self.value(e.left, f), self.value(e.right, f))
        if isinstance(e, nodes.Neg):
            return -self.value(e.operand, f)
        if isinstance(e, nodes.Compare):
            left = self.value(e.left, f)
            for op, r in e.ops:
                right = self.value(r, f)
                if not self.COMPARE[op](left, right):
                    return False
                left = right
            return True
        if isinstance(e, nodes.BoolOp):
            out = None
            for v in e.values:
                out = self.value(v, f)
                if (e.op == "and") != bool(out):
                    return out
            return out
        if isinstance(e, nodes.Not):
            return not self.value(e.operand, f)
        raise TypeError(e)

    def store(self, target, value, f):
        if isinstance(target, nodes.Name):
            f[target.id] = value
        else:
            idx = tuple(self.value(i, f) for i in target.indices)
            f[target.array][idx if len(idx) > 1 else idx[0]] = value

    def block(self, body, f):
        for s in body:
            if isinstance(s, nodes.Assign):
                v = self.value(s.value, f)
                if len(s.targets) == 1:
                    self.store(s.targets[0], v, f)
                else:
                    for t, vi in zip(s.targets, v, strict=True):
                        self.store(t, vi, f)
            elif isinstance(s, nodes.Update):
                self.store(s.target, self.BINARY[s.op](self.value(s.target, f), self.value(s.value, f)), f)
            elif isinstance(s, nodes.Do):
                self.value(s.call, f)
            elif isinstance(s, nodes.If):
                self.block(s.body if self.value(s.condition, f) else s.orelse, f)
            elif isinstance(s, nodes.For):
                for i in range(self.value(s.start, f), self.value(s.stop, f)):
                    f[s.var] = i
                    self.block(s.body, f)
            elif isinstance(s, nodes.Loop):
                while True:
                    self.block(s.body, f)
            elif isinstance(s, nodes.Return):
                vals = tuple(self.value(v, f) for v in s.values)
                raise Returned(vals[0] if len(vals) == 1 else vals)
            elif isinstance(s, nodes.NewMatrix):
                f[s.name] = np.empty((s.rows, s.cols))
            elif isinstance(s, nodes.InvertMatrix):
                f[s.name][:, :] = np.linalg.inv(f[s.name])
            elif not isinstance(s, nodes.Comment):
                raise TypeError(s)


def interpreted(sim, method):
    """A copy of ``sim`` whose loop is the interpreter of its program."""
    program = codegen.generate_program(sim.graph, sim.vg, method, jacobian_every=sim.jacobian_every)
    assert program.params == sim.params
    run = Interpreter(program)
    ref = sim.graph.compile(dt=sim.dt, method=method, engine="python")
    ref._ns = {"_loop": lambda *args: run.call("_loop", args), "_cache": None}
    return ref


# the relations of several outputs change no step method: their linearly implicit Euler
# run (the longest compile) goes with the slow tests
RUNS = [pytest.param(case, method, id=f"{case[0]}-{method}",
                     marks=[pytest.mark.slow] if (case[0], method) == ("two-output", "linear-implicit-euler") else [])
        for case in CASES for method in ("euler", "rk4", "linear-implicit-euler")]


@pytest.mark.parametrize("case, method", RUNS)
def test_compiled_python_and_interpreted_program_agree_bit_for_bit(case, method, monkeypatch):
    _, make, inputs, dt, t_end = case
    g = make()
    compiled = g.compile(dt=dt, method=method, cache=False)
    whole = compiled.run(t_end, inputs, log_every=1)
    plain = g.compile(dt=dt, method=method, engine="python").run(t_end, inputs, log_every=1)
    inter = interpreted(compiled, method).run(t_end, inputs, log_every=1)
    assert whole.names == plain.names == inter.names
    for name in whole.names:  # every logged column: states, audit integrals, values
        assert np.array_equal(whole[name], plain[name]), name
        assert np.array_equal(whole[name], inter[name]), name
    # a run in several calls of the loop (the chunks of a progress bar) gives the bits of
    # one; not the linearly implicit Euler step, whose Jacobian is taken again at the first
    # step of every call
    if method != "linear-implicit-euler":
        monkeypatch.setattr(emr.simulation, "CHUNK", 33)
        chunked = compiled.run(t_end, inputs, log_every=1, progress=True)
        assert np.array_equal(chunked.data, whole.data)
    if make in (sampled_graph, multi_output_graph):  # the block is sampled, the input read and held between samples
        a = whole["ctl.a"]
        assert len(np.unique(a[1:])) > 10 and np.all(a[1:4] == a[1])
    if make is multi_output_graph:  # both results of each call, in order
        assert np.array_equal(whole["ctl.e2"], whole["ctl.e"] * whole["ctl.e"])
        assert np.array_equal(whole["ch.delta"], whole["ctl.a"])
        assert whole["ctl.n"][-1] == 100.0  # one sample every 4 ms over 0.4 s


# --- the program is language-neutral ---------------------------------------------------

IDENTIFIER = re.compile(r"^[A-Za-z_][A-Za-z0-9_]*$")
NODE_TYPES = tuple(getattr(nodes, n) for n in nodes.__all__ if n[0].isupper() and n not in ("Expr", "Stmt"))


def walk(node):
    """Every node reachable from ``node`` (lists, tuples and the fields of dataclasses)."""
    if isinstance(node, (list, tuple)):
        for n in node:
            yield from walk(n)
    elif hasattr(node, "__dataclass_fields__"):
        yield node
        for name in node.__dataclass_fields__:
            yield from walk(getattr(node, name))


@pytest.mark.parametrize("method", ["euler", "rk4", "linear-implicit-euler"])
def test_the_program_holds_nodes_identifiers_and_numbers_only(method):
    g = sampled_graph()
    program = codegen.generate_program(g, g.variables(), method)
    assert [fn.name for fn in program.functions] == (
        ["_eval", "_update", "_jacobian", "_loop"] if method == "linear-implicit-euler" else ["_eval", "_update", "_loop"])
    callable_names = ({fn.name for fn in program.functions} | {"_eval_step", "_segment"} | set(program.relations)
                      | set(python.INTRINSICS))
    for fn in program.functions:
        for node in walk(fn.body):
            assert isinstance(node, NODE_TYPES), node
            for text in (getattr(node, a, None) for a in ("id", "array", "function", "var", "name")):
                if isinstance(text, str):  # a name a C emitter can write as it is
                    assert IDENTIFIER.match(text) and not keyword.iskeyword(text), text
            if isinstance(node, nodes.Const):
                assert isinstance(node.value, (bool, int, float))
            if isinstance(node, nodes.Call):
                assert node.function in callable_names, node.function
            if isinstance(node, nodes.BinOp):
                assert node.op in "+-*/%"
    assert set(program.tables) == {"RK_C", "RK_A", "RK_B"}


def test_the_generated_functions_name_and_explain_their_arguments():
    sim = sampled_graph().compile(dt=1e-3, method="linear-implicit-euler", engine="python")
    ns = sim._py_ns
    assert list(inspect.signature(ns["_loop"]).parameters) == [p.name for p in LOOP_PARAMS]
    assert list(inspect.signature(ns["_eval"]).parameters) == [
        "t", "x", "v", "dx", "params", "input_times", "input_values", "input_offsets", "input_counts",
        "input_cursors"]
    assert list(inspect.signature(ns["_update"]).parameters) == ["t", "x", "v", "params", "due"]
    assert list(inspect.signature(ns["_jacobian"]).parameters)[-3:] == ["dt", "work", "step_matrix"]
    tree = ast.parse(sim.source)
    for fn in (n for n in tree.body if isinstance(n, ast.FunctionDef)):
        names = [a.arg for a in fn.args.args]
        # no capital abbreviations (the former PS, TT, VV, OFF, CNT, CUR, DUE, W, LOG)
        assert all(n == n.lower() for n in names), (fn.name, names)
        text = ast.get_source_segment(sim.source, fn)
        for n in names:  # each argument is explained in a comment at the top of its function
            assert re.search(rf"^    # {n} +\S", text, re.M), (fn.name, n)


# --- the emitter and its writer ---------------------------------------------------------

@pytest.mark.parametrize("expr, text", [
    (nodes.mul(nodes.add("a", "b"), "c"), "(a + b) * c"),
    (nodes.add("a", nodes.mul("b", "c")), "a + b * c"),
    (nodes.sub("a", nodes.sub("b", "c")), "a - (b - c)"),
    (nodes.sub(nodes.sub("a", "b"), "c"), "a - b - c"),
    (nodes.div(nodes.mul(nodes.Neg(nodes.Name("dt")), nodes.sub("u", "w")), "h"), "-dt * (u - w) / h"),
    (nodes.Not(nodes.cmp(nodes.sub("s", "s"), "==", 0.0)), "not (s - s == 0.0)"),
    (nodes.Compare(nodes.Name("lo"), (("<=", nodes.Name("t")), ("<", nodes.Name("hi")))), "lo <= t < hi"),
    (nodes.BoolOp("or", (nodes.Name("a"), nodes.BoolOp("and", (nodes.Name("b"), nodes.Name("c"))))), "a or b and c"),
    (nodes.BoolOp("and", (nodes.Name("a"), nodes.BoolOp("or", (nodes.Name("b"), nodes.Name("c"))))), "a and (b or c)"),
    (nodes.call("f", nodes.Tuple((nodes.Name("x_0"),)), nodes.item("w", 5, "i")), "f((x_0,), w[5, i])"),
    (nodes.Row("work", nodes.Const(3)), "work[3]"),
    (nodes.Const(1.5e-8), "1.5e-08"),
])
def test_python_expressions_have_the_parentheses_their_meaning_needs(expr, text):
    assert python.expression(expr) == text
    # and Python reads back the tree the program holds
    assert ast.dump(ast.parse(text, mode="eval")) == ast.dump(ast.parse(python.expression(expr), mode="eval"))


def test_statements_are_written_through_the_block_builder():
    fn = nodes.Function("f", [nodes.Param("n", "a count")], [
        nodes.assign("acc", 0.0, "the sum"),
        nodes.For("i", nodes.Const(0), nodes.Name("n"), [nodes.Update(nodes.Name("acc"), "+", nodes.Name("i"))]),
        nodes.If(nodes.cmp("acc", ">", 1.0), []),
        nodes.Return((nodes.Name("acc"),))], "a sum")
    w = SourceWriter()
    python.function(w, fn)
    assert w.text() == ("def f(n):\n    # a sum\n    # n  a count\n    acc = 0.0  # the sum\n"
                        "    for i in range(n):\n        acc += i\n    if acc > 1.0:\n        pass\n"
                        "    return acc\n\n")
    # a language with braces closes its blocks
    c = SourceWriter(indent="  ")
    with c.block("for (i = 0; i < n; i++) {", close="}"):
        c.line("acc += i;")
    assert c.text() == "for (i = 0; i < n; i++) {\n  acc += i;\n}\n"
