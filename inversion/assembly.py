"""Assembly of derived blocks from source fragments, and the start of their sample-and-holds.

`BlockSpec` collects what one derived block is made of while `inversion.derive` walks
the tuning paths — inputs and the graph variables they read, held measurements,
states, gains, relation bodies — and `BlockSpec.build` turns it into an
`emr.ControlBlock` (through `inversion.blocks.make_block`).  `settle_holds` starts
every hold at the value its variable takes at t = 0.
"""
from __future__ import annotations

import math

import numpy as np

from emr import Var
from emr.errors import EMRError

from .blocks import define, helper_namespace, make_block
from .errors import InversionError

_HOLDS: dict = {}


class BlockSpec:
    """What one block is being made of: declarations, feeds and relation sources.

    Parameters
    ----------
    name : str
        Element name of the block.
    """

    def __init__(self, name):
        self.name = name
        self.inputs: dict[str, Var] = {}
        self.internals: dict[str, Var] = {}
        self.states: dict[str, Var] = {}
        self.discrete: dict[str, Var] = {}
        self.params: dict[str, tuple[float, str]] = {}
        self.feeds: dict[str, str] = {}
        self.env: dict = {}
        self.rels: list[tuple[str, list[str] | None, str]] = []
        self.measured: list[str] = []
        self.held: list[str] = []
        self.dropped: list[str] = []
        self.shared: dict = {}
        self.estimated: list[str] = []

    def arg_list(self) -> list[str]:
        # every relation of a block reads the same variables: inputs, held values, states
        out = [k for k in self.inputs if not k.startswith("raw_")]
        out += [k for k in self.discrete if k != "prev"]
        out += list(self.states)
        if "prev" in self.discrete:
            out.append("prev")
        return out

    def add(self, rel, args, body):
        self.rels.append((rel, args, body))

    def add_shared(self, rel, arg):
        """An identity update ``next_<z>(p, <arg>)``, one function per argument name for all blocks."""
        key = (rel, arg)
        if key not in _HOLDS:
            _HOLDS[key] = define(f"def {rel}(p, {arg}):\n    return {arg}\n", rel, {})
        self.shared[rel] = _HOLDS[key]

    def build(self, kind, inverts, doc):
        args = ", ".join(["p"] + self.arg_list())
        src = []
        for rel, rargs, body in self.rels:
            sig = args if rargs is None else ", ".join(["p"] + rargs)
            src.append(f"def {rel}({sig}):\n    " + body.replace("{args}", args))
        source = "\n\n".join(src) + "\n"
        relations = _define_all(source, [r for r, *_ in self.rels], self.env, self.name)
        relations.update(self.shared)
        blk = make_block(self.name, kind, inverts=inverts, inputs=self.inputs, internals=self.internals,
                         relations=relations, states=self.states, discrete=self.discrete, params=self.params,
                         doc=doc + "\n\nGenerated relations::\n\n" + _indent(source))
        blk.source = source
        return blk


def _define_all(source, names, env, block):
    ns = dict(helper_namespace())
    ns.update(env)
    try:
        exec(compile(source, f"<inversion block {block}>", "exec"), ns)
    except SyntaxError as exc:
        raise InversionError(f"block '{block}': generated source does not parse: {exc}\n{source}") from None
    return {n: ns[n] for n in names}


def _indent(s):
    return "\n".join("    " + ln for ln in s.splitlines())


def settle_holds(closed, obj_source, start, initial):
    """Start every sample-and-hold at the value its variable has at t = 0 (a fixed point).

    Without it a held value starts at 0 and the first sample divides by it.  The
    closed loop's generated code is evaluated as plain Python at t = 0, the held
    values are set to what it computes, and again until they stop changing.
    """
    from emr import codegen
    from emr.inputs import pack, to_table

    vg = closed.variables()
    held = [(el, z) for el in closed.elements.values() for z in el.discrete
            if el.kind.startswith("inversion-")]
    if not held:
        return
    src, layout, rels, params = codegen.generate(closed, vg, "euler", audit=False)
    ns = codegen.build(src, rels, compiled=False)
    tables = []
    for q in layout.inputs:
        info = vg.vars[q]
        el = closed.elements[info.element]
        defaults = el.input_defaults()
        given = closed.meta.get("inputs", {}).get(q)
        if given is not None and not callable(given):
            try:
                t, v = to_table(q, given, 0.0, 1.0, None)
                tables.append((np.array([0.0]), np.array([float(np.interp(0.0, t, v))])))
                continue
            except EMRError:
                pass
        if info.local in defaults:
            tables.append((np.array([0.0]), np.array([float(defaults[info.local])])))
        else:
            # a reference given only at run time: assume the loop starts at rest on its objective
            obj = next((o for o, s in obj_source.items() if vg.alias.get(s) == q), None)
            tables.append((np.array([0.0]), np.array([initial(closed, obj) if obj else 0.0])))
    TT, VV, OFF, CNT, CUR = pack(tables)
    x = np.zeros(layout.n_total)
    v = np.zeros(len(layout.values))
    dx = np.zeros(layout.n_total)
    init = {}
    for el in closed.elements.values():
        for local, val in el.initial_state().items():
            init[f"{el.name}.{local}"] = float(val)
    for i, q in enumerate(layout.states):
        x[i] = init.get(q, 0.0)
    idx = {q: j for j, q in enumerate(layout.values)}
    for q, j in idx.items():
        if q in init:
            v[j] = init[q]
    hold_src = {}
    for el, z in held:
        arg = el.relation_args(f"next_{z}")[0]
        src_q = vg.alias.get(f"{el.name}.{arg}", f"{el.name}.{arg}")
        hold_src[f"{el.name}.{z}"] = src_q
        plant_q = next((t for t in start if vg.alias.get(t) == src_q or t == src_q), None)
        if plant_q is not None:
            v[idx[f"{el.name}.{z}"]] = start[plant_q]
    with np.errstate(all="ignore"):
        for _ in range(50):
            ns["_eval"](0.0, x, v, dx, params, TT, VV, OFF, CNT, CUR)
            change = 0.0
            for zq, src_q in hold_src.items():
                new = _value(layout, idx, x, v, src_q)
                if not math.isfinite(new):
                    continue
                change = max(change, abs(new - v[idx[zq]]) / (1.0 + abs(new)))
                v[idx[zq]] = new
            if change < 1e-12:
                break
    for el, z in held:
        val = float(v[idx[f"{el.name}.{z}"]])
        if math.isfinite(val):
            old = el.discrete[z]
            el.discrete[z] = Var(old.unit, old.description, val, old.required)


def _value(layout, idx, x, v, q):
    if q in layout._sidx:
        return float(x[layout._sidx[q]])
    return float(v[idx[q]])



__all__ = ["BlockSpec", "settle_holds"]
