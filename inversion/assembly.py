"""Assembly of derived blocks from source fragments, and the start of their sample-and-holds.

`BlockSpec` collects what one derived block is made of while `inversion.derive` walks
the tuning paths — inputs and the graph variables they read, held measurements,
states, gains, relation bodies — and `BlockSpec.build` turns it into an
`emr.ControlBlock` (through `inversion.blocks.make_block`).  `settle_holds` starts
every hold at the value its variable takes at t = 0.
"""
from __future__ import annotations

import math
import warnings

import numpy as np

from emr import StepWarning, Var
from emr.cache import LRU
from emr.errors import EMRError
from emr.inputs import to_table

from .blocks import define, define_all, make_block

#: Identity updates by (relation, argument) name, shared by every block, the least
#: recently used dropped beyond the bound (one made again has the same fingerprint, so
#: compiled loops are still reused); emptied by `emr.clear_caches`.
_HOLDS = LRU("inversion.assembly.holds", 1024)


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
        fn = _HOLDS.get(key)
        if fn is None:
            fn = _HOLDS[key] = define(f"def {rel}(p, {arg}):\n    return {arg}\n", rel, {})
        self.shared[rel] = fn

    def build(self, kind, inverts, doc):
        args = ", ".join(["p"] + self.arg_list())
        src = []
        for rel, rargs, body in self.rels:
            sig = args if rargs is None else ", ".join(["p"] + rargs)
            src.append(f"def {rel}({sig}):\n    " + body.replace("{args}", args))
        source = "\n\n".join(src) + "\n"
        relations = define_all(source, [r for r, *_ in self.rels], self.env, self.name)
        relations.update(self.shared)
        blk = make_block(self.name, kind, inverts=inverts, inputs=self.inputs, internals=self.internals,
                         relations=relations, states=self.states, discrete=self.discrete, params=self.params,
                         doc=doc + "\n\nGenerated relations::\n\n" + _indent(source))
        blk.source = source
        return blk


def _indent(s):
    return "\n".join("    " + ln for ln in s.splitlines())


def settle_holds(closed, obj_source, start, initial):
    """Start every sample-and-hold at the value its variable has at t = 0 (a fixed point).

    Without it a held value starts at 0 and the first sample divides by it.  The
    closed loop is evaluated at t = 0 (`emr.Simulation.evaluate`, plain Python), the held
    values are set to what it computes, and again until they stop changing.  Returns
    every variable of the closed loop at t = 0 (a reference given only at run time taken
    at its objective's initial value, the loop at rest).
    """
    held = [(el, z) for el in closed.elements.values() for z in el.discrete
            if el.kind.startswith("inversion-")]
    # the sample times do not matter for one evaluation: a step that divides them all
    with warnings.catch_warnings():
        # one evaluation at t = 0, no run: the step's stability is no concern here
        warnings.simplefilter("ignore", StepWarning)
        sim = closed.compile(dt=_common_step(closed), method="euler", engine="python", audit=False)
    vg = sim.vg
    inputs = {}
    for q in sim.inputs:
        info = vg.vars[q]
        given = closed.meta.get("inputs", {}).get(q)
        if given is not None and not callable(given):
            try:
                t, v = to_table(q, given, 0.0, 1.0, None)
                inputs[q] = float(np.interp(0.0, t, v))
                continue
            except EMRError:
                pass
        if info.local not in closed.elements[info.element].input_defaults():
            # a reference given only at run time: assume the loop starts at rest on its objective
            obj = next((o for o, s in obj_source.items() if vg.alias.get(s) == q), None)
            inputs[q] = initial(closed, obj) if obj else 0.0
    hold_src, values = {}, {}
    for el, z in held:
        arg = el.relation_args(f"next_{z}")[0]
        src_q = vg.alias.get(f"{el.name}.{arg}", f"{el.name}.{arg}")
        hold_src[f"{el.name}.{z}"] = src_q
        plant_q = next((t for t in start if vg.alias.get(t) == src_q or t == src_q), None)
        if plant_q is not None:
            values[f"{el.name}.{z}"] = start[plant_q]
    now = None
    with np.errstate(all="ignore"):
        if not held:
            return sim.evaluate(0.0, inputs)
        for _ in range(50):
            now = sim.evaluate(0.0, inputs, initial=values)
            change = 0.0
            for zq, src_q in hold_src.items():
                new = now[src_q]
                if not math.isfinite(new):
                    continue
                change = max(change, abs(new - now[zq]) / (1.0 + abs(new)))
                values[zq] = new
            if change < 1e-12:
                break
    for el, z in held:
        val = float(values.get(f"{el.name}.{z}", now[f"{el.name}.{z}"]))
        if math.isfinite(val):
            old = el.discrete[z]
            el.discrete[z] = Var(old.unit, old.description, val, old.required)
    return now


def _common_step(graph) -> float:
    # the largest step of at most 1 s that every positive sample time is a whole multiple of
    from fractions import Fraction
    from math import gcd
    times = [Fraction(float(getattr(el, "sample_time", 0.0))).limit_denominator(10**9)
             for el in graph.elements.values() if el.discrete and getattr(el, "sample_time", 0.0) > 0]
    step = Fraction(1)
    for ts in times:
        num = gcd(step.numerator * ts.denominator, ts.numerator * step.denominator)
        step = Fraction(num, step.denominator * ts.denominator)
    return float(step)


__all__ = ["BlockSpec", "settle_holds"]
