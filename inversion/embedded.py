"""The derived control alone, without its plant: ``NAME_control.h`` and ``NAME_control.c``.

What goes onto a HIL target or a microcontroller is the control level of a closed loop:
its control blocks (the `emr.ControlBlock` elements: controllers, inversions,
estimators, distributions, the strategy) and nothing of the plant.  `control_part`
splits the closed loop's variable graph:

* **measurements** — what the control blocks read that the plant computes (its states
  and values);
* **references** — the inputs of the closed loop owned by control blocks (``ref.v``);
* **tuning inputs** — what the control blocks compute that a plant element reads;
* the control's own **states** (integrators of the controllers, integrated by Euler at
  the control's sample time, as the closed loop does) and **discrete states** (the
  strategy's sampled decisions, the one-step holds of measurements that depend on a
  tuning input).

`export_control` writes the two files: the relations translated to C by
`emr.codegen.ctranslate`, the statements of `emr.codegen.program.part_program` (the very
statements the closed loop's loop runs for these blocks) written by the C emitter, and
the API of a state struct::

    NAME_params params = NAME_default_params;   /* the derived gains and limits */
    NAME_state state;
    NAME_init(&state, &params);
    /* every sample time (the closed loop's step dt): */
    NAME_step(&state, &measurements, &references, &tuning_inputs);

A step is the closed loop's Euler step of the control: the blocks evaluated from the
measurements and references of step k give the tuning inputs of step k, the sampled
blocks due at step k + 1 update from that evaluation, and the states advance by dt.
The header documents every field with its unit.
"""
from __future__ import annotations

from dataclasses import dataclass

from emr.elements import ControlBlock
from emr.errors import EMRError
from emr.variables import DISCRETE


class EmbeddedError(EMRError):
    """The control of a closed loop cannot be written as a separate program."""


@dataclass
class ControlPart:
    """The control level of a closed loop, as `control_part` splits it."""

    elements: list[str]       # the control blocks, in graph order
    measurements: list[str]   # plant variables the blocks read
    references: list[str]     # the loop's inputs owned by control blocks
    tuning: list[str]         # control variables the plant reads
    states: list[str]         # the blocks' continuous states
    discretes: list[str]      # the blocks' discrete states
    order: list[str]          # the blocks' algebraic variables, in causal order


def _relation_inputs(el, rel: str, alias: dict) -> list[str]:
    out = []
    for a in el.relation_args(rel):
        if a == "t":
            continue
        locs = el.groups[a] if a in el.groups else (a,)
        out += [alias.get(f"{el.name}.{loc}", f"{el.name}.{loc}") for loc in locs]
    return out


def control_part(graph, vg=None) -> ControlPart:
    """Split closed loop ``graph`` into its control blocks and what they exchange with the plant.

    Raises
    ------
    EmbeddedError
        The graph has no control block, or a control block reads an input of the plant
        that nothing computes (the message names it).
    """
    vg = vg or graph.variables()
    names = [el.name for el in graph.elements.values() if isinstance(el, ControlBlock)]
    if not names:
        raise EmbeddedError(f"graph '{graph.name}' has no control block: derive its control first "
                            "(inversion.derive_control) and export the closed loop")
    own = set(names)

    def owned(q):
        return vg.vars[q].element in own

    states = [q for q in vg.states() if owned(q)]
    discretes = [q for q in vg.discretes() if owned(q)]
    order = [q for q in vg.order(audit=False) if owned(q)]
    references = [q for q in vg.inputs() if owned(q)]
    read: list[str] = []
    for name in names:
        el = graph.elements[name]
        rels = [vg.vars[q].relation for q in order if vg.vars[q].element == name]
        rels += ["d_" + vg.vars[q].local for q in states if vg.vars[q].element == name]
        rels += ["next_" + vg.vars[q].local for q in discretes if vg.vars[q].element == name]
        for rel in rels:
            for q in _relation_inputs(el, rel, vg.alias):
                if q not in read:
                    read.append(q)
    measurements = [q for q in read if not owned(q)]
    tuning = []
    for el in graph.elements.values():
        if el.name in own:
            continue
        for rel in el.relations:
            for q in _relation_inputs(el, rel, vg.alias):
                if q in vg.vars and owned(q) and vg.vars[q].role != DISCRETE and q not in tuning:
                    tuning.append(q)
    # in the order the control computes them
    rank = {q: k for k, q in enumerate(order + discretes + states)}
    tuning.sort(key=lambda q: rank.get(q, len(rank)))
    return ControlPart(names, measurements, references, tuning, states, discretes, order)


__all__ = ["ControlPart", "EmbeddedError", "control_part"]
