"""Derive the inversion-based control of an EMR graph.

`derive_control` walks every tuning path back from its objective and inverts each
relation met for its upstream variable on the path, the other arguments of the
relation being measured disturbances (``shared/EMR.md``, "Inversion, worked on one
branch of the car"):

* accumulation → closed-loop controller (`inversion.laws`), the relation
  solved for the path variable with the disturbances compensated;
* conversion → direct inversion by the element's declared closed-form inverse
  ``inv__<output>__<arg>``, or numerically (an affine relation is solved exactly by
  one secant step, any other by a Newton iteration written as njit code on the
  relation itself, warm-started from the previous sample) with a
  `NumericInversionWarning`;
* coupling → distribution of one reference into several (criteria from the strategy)
  or, where several references meet on one variable, weighting.

The call is resolved first into one frozen value (`inversion.resolve`, giving an
`inversion.resolve.Derivation`); this module then walks the paths outer loops first
and applies to each relation the rule of `inversion.rules` that fits it, every rule
adding its block to one `inversion.assembly.Assembly`; the closed loop is made from the
assembly, and the result is an `inversion.control.Control`.
The blocks are ordinary `emr.ControlBlock` elements fed by `Graph.feed`; the closed
graph compiles with the plant through the core's numba loop.

A measurement that depends algebraically on a tuning input (a chopper current
``i_O = m i_L``, a bus voltage ``u = k\\Omega + R i`` through the bus current) would
close an algebraic loop through the control; it is read through a one-step
sample-and-hold, as a digital controller reads its sensors.  A tuning input read by an
inversion (the ``m`` of ``i_L,ref = i_O,ref / m``) is not read back from the control
output but *estimated* at the equilibrium of its first accumulation (a block of kind
``estimator``, ``m = (u_in - R i) / u_bus`` for a chopper on an inductor): reading the
output itself closes a loop of gain ``k_p i_L / u_h`` through the current controller,
unstable for fast current loops (measured: a limit cycle on the DC drive's speed with
a 36 ms current loop).  ``measured={"chop.m": True}`` reads the held output instead.

Several objectives are derived in one call: a tuning path ends at the first objective
it meets (the FCHEV's choppers reach the bus voltage through the bus coupling, its
drive the speed through the machine; see `inversion.paths.assign_paths`).  A sliding-mode law
needs the rate of its reference; `derive_control` says where it comes from (derived
from a sampled reference, or a filtered differentiator of the reference).

Examples
--------
>>> from inversion.examples import ev_two_source
>>> control = derive_control(ev_two_source())        # objectives, tuning, strategy from meta
>>> control.block("dist_bus").gains
{'chop_fc.i_O': 'ratio ← ems.k_1', 'chop_bat.i_O': 'ratio ← ems.k_2'}
>>> sim = control.graph.compile(dt=1e-4, method="euler")   # doctest: +SKIP
>>> res = sim.run(5.0, inputs={"ref.v": ([0.0, 1.0, 5.0], [10.0, 10.0, 12.0])})   # doctest: +SKIP
"""
from __future__ import annotations

import json
from typing import Any

import networkx as nx

from emr import Graph
from emr.registry import register_derivation

from .assembly import Assembly
from .closing import close
from .control import CONTROLLER, DIRECT, Block, Control
from .errors import HeldTuningInputWarning, InversionError
from .laws import Controller
from .modelfile import DERIVATION, mark
from .resolve import DEFAULT_RESPONSE, SEPARATION, Derivation, resolve
from .rules import RULES, reference_block, resolve_rules, rule_for, weighting
from .rules.ranges import carried_set, feed_ranges
from .timing import limited_times
from .warn import warn


# ----------------------------------------------------------------------------------------
def derive_control(graph: Graph, objectives: dict[str, Any] | None = None, tuning=None, *,
                   controllers: dict[str, Controller] | None = None, strategy=None,
                   measured=None, compensate=None, limits: dict[str, tuple[float, float]] | None = None,
                   response_time: float | dict[str, float] | None = None,
                   separation: float = SEPARATION, avoid=None, rules=None) -> Control:
    """Derive the inversion-based control of ``graph``.

    Parameters
    ----------
    graph : Graph
        The plant; checked first.  Its ``meta`` may hold defaults for ``objectives``,
        ``tuning``, ``controllers``, ``strategy``, ``limits``, ``response_time``; each
        is used only for an argument the call does not give.
    objectives : dict
        ``{variable: reference}``; the reference is None (given at run time as input
        ``ref.<name>``), a number (the input's default), ``(times, values)`` or a callable
        (kept in `Control.inputs` for the run), or ``"strategy"`` (a strategy output).
        A law using the reference's rate (sliding modes) reads input ``ref.<name>_rate``:
        for ``(times, values)`` it is derived from the samples (`numpy.gradient`), for a
        callable by a centred difference, for a number it is 0; for a reference given at
        run time the law differentiates its reference through a first-order filter
        (`inversion.rules.FILTER_RATIO` times faster than the loop), to which ``ref.<name>_rate``, when
        fed, is added as a feedforward (exact when the fed rate is).  `Block.rate` and
        `Control.describe` say which.
    tuning : list of str or dict
        Tuning inputs (``"chop_fc.m"``), assigned to the objectives by `inversion.paths.assign_paths`
        (a tuning path ends at the first objective it meets), or ``{objective:
        [tuning inputs]}`` to give the assignment.  Inputs taken from ``meta`` that act
        on none of the objectives given are left out.
    controllers : dict
        ``{accumulation element or state: Controller}``; PI, auto-tuned, otherwise.
    strategy : Strategy, factory or callable
        Supplies distribution criteria and references (`inversion.strategy`).  Needed
        only by a distribution or weighting; a strategy taken from ``meta`` is attached
        only when an inversion reads its criteria, and its criteria for branches this
        derivation does not distribute are no error (they are for a strategy given in
        the call).
    measured : None, collection or dict
        Maximal structure when None; otherwise the measured variables, or
        ``{variable: True | False | nominal value}``.  A disturbance not measured is
        replaced by its nominal value (0 unless given) and not compensated.
    compensate : None, bool, collection or dict
        Maximal structure when None/True; False drops every compensation; otherwise
        the disturbances compensated, or ``{variable: bool}``.
    limits : dict
        ``{variable: (low, high)}``: saturation of the reference computed for a variable
        (a tuning input, a current).
    response_time : float or dict
        2 % settling time of the objective loops [s], or ``{element: seconds}`` for any
        loop; inner loops are ``separation`` times faster than the loop around them.
        An objective loop without a given time settles in `DEFAULT_RESPONSE`, or
        ``separation`` times faster than a loop that loads it (`inversion.timing`).
    separation : float
        Loop separation factor (> 1).
    avoid : list of str
        Variables no tuning path may cross (``["bat.T"]``).  Whatever the list, a path
        never crosses a source (its reaction, off the power chain) while another path
        reaches the objective (`inversion.paths`).
    rules : list of Rule or str
        Inversion rules (`inversion.rules.Rule`, or names registered with
        `inversion.rules.register_rule`) tried before the library's `inversion.rules.RULES`:
        the first that applies to a relation inverts it.  They are recorded in
        `Control.request`; a control saves (`Control.to_json`) with the names of its
        rules, which must be registered.

    Returns
    -------
    Control

    Raises
    ------
    InversionError
        An objective or tuning input that is no variable / no input, a coupling without
        criteria (`CriterionError`), a gain of the wrong sign (`GainError`), an objective
        no tuning input reaches (`UnreachableObjectiveError`), …

    Examples
    --------
    >>> from emr.examples import ev_demo
    >>> control = derive_control(ev_demo(), {"chassis.v": 15.0}, ["chop.m"])
    >>> control.paths[0][0], control.paths[0][-1]
    ('chop.m', 'chassis.v')
    >>> [b.kind for b in control.blocks]
    ['controller', 'direct', 'direct', 'direct', 'estimator', 'direct', 'controller', 'direct']
    """
    own = resolve_rules(rules)[:-len(RULES)] if rules is not None else ()
    tried = (*own, *RULES)

    def derive(rt):
        d = resolve(graph, objectives, tuning, controllers=controllers, strategy=strategy, measured=measured,
                    compensate=compensate, limits=limits, response_time=rt, separation=separation, avoid=avoid)
        return d, close(d, build(d, tried))

    d, control = derive(response_time)
    longer = limited_times(d, control, control.start_values)
    if longer:
        # once more, with the outer loops no faster than the limited chain below them follows
        rt = d.response_time
        given_rt = dict(rt) if isinstance(rt, dict) or hasattr(rt, "items") else (
            {d.variables.vars[o].element: rt for o in d.objectives} if rt is not None else {})
        given_rt.update({el: t for el, (t, _) in longer.items()})
        d, control = derive(given_rt)
        for b in control.blocks:
            if b.inverts in longer and b.kind == CONTROLLER:
                b.tuning_note = longer[b.inverts][1]
    # what was asked (not what was resolved from meta): enough to derive the same control again
    given = dict(objectives=objectives, tuning=tuning, controllers=controllers, strategy=strategy,
                 measured=measured, compensate=compensate, limits=limits, response_time=response_time,
                 separation=separation, avoid=list(avoid) if avoid is not None and not isinstance(avoid, str) else avoid,
                 rules=list(own) or None)
    control.request = {k: v for k, v in given.items() if v is not None and not (k == "separation" and v == SEPARATION)}
    # the closed loop saves as its plant and this request (its blocks are generated code)
    mark(control)
    return control


def control_from_json(data: dict, plant: Graph) -> Control:
    """Derive again, on ``plant``, the control that `Control.to_json` wrote, and check it is the same.

    A derived block is generated code: it is made again from the saved request, never
    read from the data, so that loading a control runs nothing the data holds.

    Raises
    ------
    InversionError
        The data is no control, was derived on another graph, or the blocks derived now
        differ from those saved (the plant or emr changed since).
    """
    from emr.modelfile import decode_value

    if not isinstance(data, dict) or data.get("format") != "emr-control":
        raise InversionError("control data: expected the output of Control.to_json() (format 'emr-control')")
    if data.get("graph") != plant.name:
        raise InversionError(f"control data was derived on graph '{data.get('graph')}', not '{plant.name}'")
    control = derive_control(plant, **decode_value(data.get("request", {}), "request", "control data"))
    # compared through JSON, as the saved blocks went through it
    now = json.loads(json.dumps([b.to_dict() for b in control.blocks], default=str))
    saved = data.get("blocks", [])
    if now != saved:
        differ = [b.get("name") for b in now if b not in saved] + [b.get("name") for b in saved if b not in now]
        raise InversionError(f"the control derived now on '{plant.name}' differs from the one saved (blocks "
                             f"{', '.join(dict.fromkeys(map(str, differ)))}): the plant or emr changed")
    return control



def rebuild(plant, data: dict):
    """The closed loop derived again on ``plant`` from the data `inversion.Control.to_json` wrote.

    What a model file holding a closed loop is loaded through (`emr.registry.register_derivation`).

    Raises
    ------
    InversionError
        The data is no control's, was derived on another graph, or the blocks derived now
        differ from those saved.
    """
    return control_from_json(data, plant).graph


register_derivation(DERIVATION, rebuild)

def build(d: Derivation, rules=RULES) -> Assembly:
    """Apply the inversion rules along the tuning paths of ``d``, outer loops first.

    Every path variable gets its reference (one candidate, or a weighting of several)
    before the rule inverting the relation that gives it is applied; the tuning inputs
    are fed last with theirs.

    Parameters
    ----------
    d : Derivation
        The resolved inputs.
    rules : sequence of Rule
        The rules tried, in order (`inversion.rules.RULES`).

    Returns
    -------
    Assembly
    """
    asm = Assembly.for_graph(d.graph)
    asm.carried = carried_set(d, rules)
    reference_block(d, asm)
    vg = d.variables

    def weigh(q, cands):
        return weighting(d, asm, q, cands)

    for x in reversed(list(nx.topological_sort(d.order))):
        asm.merge(x, weigh)
        if x in d.tunings:
            continue
        preds = list(d.order.predecessors(x))
        el = d.graph.elements[vg.vars[x].element]
        rule_for(d, x, preds, el, rules).apply(d, asm, x, preds, el)
    for t in d.tunings:
        asm.feeds[t] = asm.references[t]
    feed_ranges(asm)
    check_held_tuning_inputs(d, asm)
    return asm


def check_held_tuning_inputs(d: Derivation, asm: Assembly) -> None:
    """Warn for every inversion reading a tuning input's held output (``measured={t: True}``).

    ``i_L,ref = i_O,ref / m_held``, ``m = u_h,ref / u_bus`` and ``u_h,ref = u_in - k_p
    (i_L,ref - i_L) + …`` close a loop through the one-step hold whose gain is
    :math:`\\partial m/\\partial i_{L,ref} \\cdot \\partial i_{L,ref}/\\partial m
    = k_p i_L / (m u_{bus}) = k_p i_L / u_h`; it is stable only while
    :math:`k_p i_L < u_h`.  The estimator of ``m`` (the default) reads no control output
    and has no such bound.
    """
    for b in asm.blocks:
        if b.kind != DIRECT:
            continue
        for t in (q for q in b.held if q in d.tunings):
            path = d.path_of(t)
            k = next((j for j, n in enumerate(path.nodes) if n.startswith("d:")), None)
            if k is None or k + 1 >= len(path.nodes):
                continue
            x = path.nodes[k + 1]
            ctl = next((c for c in asm.blocks if c.kind == CONTROLLER and c.inverts == d.variables.vars[x].element),
                       None)
            kp = ctl.gains.get("kp") if ctl is not None else None
            u_h = path.nodes[1]
            bound = (f"k_p = {kp:.4g}: {x} < {u_h} / {kp:.4g}" if isinstance(kp, (int, float)) and kp > 0
                     else f"k_p the proportional gain of the loop of '{x}'")
            warn(f"inversion '{b.name}' reads the held output of tuning input '{t}' (measured={{'{t}': True}}): "
                 f"the loop through the one-step hold has gain k_p·{x}/{u_h} and is stable only while it is "
                 f"below 1 ({bound}); the default estimator of '{t}' has no such bound", HeldTuningInputWarning)


__all__ = [
    "DEFAULT_RESPONSE",
    "SEPARATION",
    "control_from_json",
    "Block",
    "Control",
    "build",
    "check_held_tuning_inputs",
    "derive_control",
]
