"""Derive the inversion-based control of an EMR graph.

`derive_control` walks every tuning path back from its objective and inverts each
relation met for its upstream variable on the path, the other arguments of the
relation being measured disturbances (``shared/EMR.md``, "Inversion, worked on one
branch of the car"):

* accumulation → closed-loop controller (`inversion.controllers`), the relation
  solved for the path variable with the disturbances compensated;
* conversion → direct inversion by the element's declared closed-form inverse
  ``inv__<output>__<arg>``, or numerically (an affine relation is solved exactly by
  one secant step, any other by a Newton iteration written as njit code on the
  relation itself, warm-started from the previous sample) with a
  `NumericInversionWarning`;
* coupling → distribution of one reference into several (criteria from the strategy)
  or, where several references meet on one variable, weighting.

This module walks the paths and assembles the closed loop; the rule applied to each
element is built by `inversion.rules`, and the result is an `inversion.control.Control`.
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
drive the speed through the machine; see `_Deriver._find_paths`).  A sliding-mode law
needs the rate of its reference; `derive_control` says where it comes from (derived
from a sampled reference, or a filtered differentiator of the reference).

Example
-------
>>> from inversion.examples import ev_two_source
>>> control = derive_control(ev_two_source())        # objectives, tuning, strategy from meta
>>> control.block("dist_bus").gains
{'chop_fc.i_O': 'ratio ← ems.k_1', 'chop_bat.i_O': 'ratio ← ems.k_2'}
>>> sim = control.graph.compile(dt=1e-4, method="euler")   # doctest: +SKIP
>>> res = sim.run(5.0, inputs={"ref.v": ([0.0, 1.0, 5.0], [10.0, 10.0, 12.0])})   # doctest: +SKIP
"""
from __future__ import annotations

import math
from typing import Any

import networkx as nx

from emr import Graph, Var
from emr.elements import ACCUMULATION, COUPLING_MONO, COUPLING_MULTI
from emr.errors import EMRError

from .assembly import settle_holds
from .blocks import make_block
from .control import CONTROLLER, DIRECT, Block, Control
from .controllers import Controller
from .errors import CriterionError, HeldTuningInputWarning, InversionError, UnreachableObjectiveError
from .paths import TuningPath, augmented, find_path
from .rules import DEFAULT_RESPONSE, INF, InversionRules, _group_of, _initial, _is_number, _warn
from .strategy import REFERENCE, WEIGHT, resolve_strategy

#: Inner loops are this many times faster than the loop around them, unless told otherwise.
SEPARATION = 10.0


# ----------------------------------------------------------------------------------------
def derive_control(graph: Graph, objectives: dict[str, Any] | None = None, tuning=None, *,
                   controllers: dict[str, Controller] | None = None, strategy=None,
                   measured=None, compensate=None, limits: dict[str, tuple[float, float]] | None = None,
                   response_time: float | dict[str, float] | None = None,
                   separation: float = SEPARATION) -> Control:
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
        Tuning inputs (``"chop_fc.m"``), assigned to the objectives by `_find_paths`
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
    separation : float
        Loop separation factor (> 1).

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
    return _Deriver(graph, objectives, tuning, controllers, strategy, measured, compensate, limits,
                    response_time, separation).run()


class _Deriver(InversionRules):
    def __init__(self, graph, objectives, tuning, controllers, strategy, measured, compensate, limits,
                 response_time, separation):
        if not isinstance(graph, Graph):
            raise InversionError(f"derive_control() takes an emr.Graph, got {type(graph).__name__}")
        meta = graph.meta
        self.g = graph
        self.objectives_in = objectives if objectives is not None else meta.get("objectives")
        self.tuning_in = tuning if tuning is not None else meta.get("tuning")
        self.tuning_from_meta = tuning is None
        self.controllers_in = controllers if controllers is not None else meta.get("controllers", {})
        self.strategy_in = strategy if strategy is not None else meta.get("strategy")
        # a strategy taken from meta is a default: attached only when an inversion needs its criteria
        self.strategy_from_meta = strategy is None
        self.measured_in = measured
        self.compensate_in = compensate
        self.limits_in = limits if limits is not None else meta.get("limits", {})
        rt = response_time if response_time is not None else meta.get("response_time")
        self.response_in = rt
        if not isinstance(separation, (int, float)) or not separation > 1.0:
            raise InversionError(f"graph '{graph.name}': separation must be a number > 1, got {separation!r}")
        self.separation = float(separation)
        self.blocks: list[Block] = []
        self.new_elements = []
        self.feeds: dict[str, str] = {}
        self.cand: dict[str, list[tuple[str, str]]] = {}   # var → [(qualified ref output, from var)]
        self.ref_of: dict[str, str] = {}
        self.loop_time: dict[str, tuple[float, str]] = {}   # var → (settling of the loop around, its block)
        self.names: set[str] = set(graph.elements)
        self.run_inputs: dict[str, Any] = {}
        self.estimators: dict[str, str | None] = {}

    # --- validation of the call ------------------------------------------------------------
    def run(self) -> Control:
        g = self.g
        g.check()
        self.vg = g.variables()
        self._resolve_objectives()
        self._resolve_tuning()
        self._resolve_controllers()
        self._resolve_limits()
        self.strategy = resolve_strategy(self.strategy_in, g)
        self._resolve_strategy()
        self._resolve_structure()
        self.held_set = self._algebraic_descendants(self.tunings)
        self._find_paths()
        self._build()
        return self._close()

    def _canon(self, name, what):
        if not isinstance(name, str):
            raise InversionError(f"graph '{self.g.name}': {what} {name!r} must be a variable name 'element.local'")
        if name not in self.vg.alias:
            el = name.split(".")[0]
            hint = ""
            if el in self.g.elements:
                hint = f" (variables of '{el}': {', '.join(self.g.elements[el].variables())})"
            raise InversionError(f"{what} '{name}' is no variable of graph '{self.g.name}'{hint}")
        return self.vg.alias[name]

    def _resolve_objectives(self):
        obj = self.objectives_in
        if not obj:
            raise InversionError(f"graph '{self.g.name}': give objectives={{variable: reference}} "
                                 "(or declare meta['objectives'])")
        if isinstance(obj, (list, tuple)):
            obj = {o: None for o in obj}
        self.objectives: dict[str, Any] = {}
        self.objective_names: dict[str, str] = {}
        for name, ref in obj.items():
            q = self._canon(name, "objective")
            info = self.vg.vars.get(q)
            if info is None or info.role not in ("state", "algebraic"):
                raise InversionError(f"objective '{name}' of graph '{self.g.name}' is {info.role if info else 'time'}: "
                                     "an objective is a state or a link variable, not an input")
            self.objectives[q] = ref
            self.objective_names[q] = name

    def _resolve_tuning(self):
        tun = self.tuning_in
        if not tun:
            raise InversionError(f"graph '{self.g.name}': give tuning=[tuning inputs] or "
                                 "tuning={objective: [tuning inputs]} (or declare meta['tuning'])")
        self.tuning_map: dict[str, list[str]] | None = None
        if isinstance(tun, dict):
            self.tuning_map = {}
            names = []
            for obj, ins in tun.items():
                o = self._canon(obj, "objective of tuning=")
                if o not in self.objectives:
                    raise InversionError(f"tuning={{'{obj}': …}}: '{obj}' is no objective of this derivation "
                                         f"(objectives: {', '.join(self.objective_names.values())})")
                ins = [ins] if isinstance(ins, str) else list(ins)
                if not ins:
                    raise InversionError(f"tuning={{'{obj}': []}}: give at least one tuning input for '{obj}'")
                self.tuning_map[o] = ins
                names += ins
            tun = names
            missing = [self.objective_names[o] for o in self.objectives if o not in self.tuning_map]
            if missing:
                raise InversionError(f"tuning={{objective: [inputs]}} gives no tuning input for objective(s) "
                                     f"{', '.join(missing)} of graph '{self.g.name}'")
        elif isinstance(tun, str):
            tun = [tun]
        self.tunings = []
        for name in tun:
            q = self._canon(name, "tuning input")
            info = self.vg.vars.get(q)
            if info is None or info.role != "input":
                role = "time" if info is None else ("an input already fed by a signal" if info.role == "fed"
                                                    else f"a {info.role} variable")
                ins = ", ".join(self.vg.inputs()) or "none"
                raise InversionError(f"tuning input '{name}' of graph '{self.g.name}' is not an input: it is "
                                     f"{role} (inputs: {ins})")
            if q in self.tunings:
                raise InversionError(f"tuning input '{name}' is listed twice")
            self.tunings.append(q)
        if self.tuning_map is not None:
            self.tuning_map = {o: [self.vg.alias[n] for n in ins] for o, ins in self.tuning_map.items()}

    def _resolve_controllers(self):
        self.ctl_for: dict[str, Controller] = {}
        for key, ctl in dict(self.controllers_in or {}).items():
            if not isinstance(ctl, Controller):
                raise InversionError(f"controller for '{key}' must be a Controller (P, PI, PID, IP, SlidingMode, "
                                     f"BacksteppingSMC), got {type(ctl).__name__}")
            state = self._state_of(key)
            ctl.validate(key)
            self.ctl_for[state] = ctl

    def _state_of(self, key):
        if key in self.g.elements:
            el = self.g.elements[key]
            if el.kind != ACCUMULATION or len(el.states) != 1:
                raise InversionError(f"controller given for '{key}', which is no accumulation of graph "
                                     f"'{self.g.name}' (controllers invert accumulations)")
            return f"{key}.{next(iter(el.states))}"
        q = self._canon(key, "controller key")
        if self.vg.vars[q].role != "state":
            raise InversionError(f"controller given for '{key}', which is no state of graph '{self.g.name}'")
        return q

    def _resolve_limits(self):
        self.limits: dict[str, tuple[float, float]] = {}
        for name, lim in dict(self.limits_in or {}).items():
            q = self._canon(name, "limit on")
            try:
                lo, hi = (float(lim[0]), float(lim[1]))
            except (TypeError, ValueError, IndexError):
                raise InversionError(f"limits of '{name}' must be (low, high), got {lim!r}") from None
            if not lo < hi:
                raise InversionError(f"limits of '{name}' must satisfy low < high, got {lim!r}")
            self.limits[q] = (lo, hi)

    def _resolve_strategy(self):
        self.supplies: dict[tuple, str] = {}   # (mode, canonical var[, from]) → qualified output
        self.used_supplies: set = set()
        st = self.strategy
        if st is None:
            return
        for local, (mode, var) in st.supplied().items():
            if mode == WEIGHT:
                a, _, b = var.partition(":")
                key = (WEIGHT, self._canon(a, f"strategy '{st.name}' weight"),
                       self._canon(b, f"strategy '{st.name}' weight source"))
            else:
                key = (mode, self._canon(var, f"variable supplied by strategy '{st.name}' output '{local}'"))
            if key in self.supplies:
                raise InversionError(f"strategy '{st.name}' supplies {mode} of '{var}' twice")
            self.supplies[key] = f"{st.name}.{local}"

    def _resolve_structure(self):
        self.measure_rule = {}
        m = self.measured_in
        if m is not None:
            if isinstance(m, dict):
                for k, v in m.items():
                    self.measure_rule[self._canon(k, "measured")] = v
            else:
                listed = {self._canon(k, "measured") for k in m}
                for q in self.vg.vars:
                    self.measure_rule[q] = q in listed
        self.comp_rule = {}
        c = self.compensate_in
        self.comp_all = True
        if c is False:
            self.comp_all = False
        elif c is None or c is True:
            pass
        elif isinstance(c, dict):
            for k, v in c.items():
                self.comp_rule[self._canon(k, "compensated")] = bool(v)
        else:
            listed = {self._canon(k, "compensated") for k in c}
            self.comp_all = False
            for q in listed:
                self.comp_rule[q] = True

    def _algebraic_descendants(self, roots):
        seen = set(roots)
        stack = list(roots)
        while stack:
            n = stack.pop()
            for s in self.vg.dag.successors(n):
                info = self.vg.vars.get(s)
                if info is not None and info.role == "algebraic" and s not in seen:
                    seen.add(s)
                    stack.append(s)
        return seen

    # --- paths ---------------------------------------------------------------------------------
    def _find_paths(self):
        """Assign the tuning inputs to the objectives and find their paths.

        A path ends at the first objective it meets: it never passes through another
        objective.  With ``tuning={objective: [inputs]}`` the assignment is the caller's.
        Otherwise the objectives each input reaches are listed; an input reaching one
        objective only is assigned to it; the others first cover the objectives left
        without an input (a maximum-cardinality matching, so that every objective gets
        one when it can, weighted towards the paths crossing the most accumulations),
        then each goes to the objective it reaches through the most accumulations.  An objective still without an input shares the inputs reaching
        it (their references meet on common variables and are weighted).
        """
        h = augmented(self.vg)
        objs = list(self.objectives)
        stops = set(objs)
        found: dict[str, list[TuningPath]] = {o: [] for o in objs}

        def path(t, o):
            return find_path(self.vg, t, o, set(self.tunings) - {t}, h, stops)

        if self.tuning_map is not None:
            for o, ins in self.tuning_map.items():
                for t in ins:
                    p = path(t, o)
                    if p is None:
                        raise UnreachableObjectiveError(
                            f"tuning input '{t}' of graph '{self.g.name}' does not reach objective "
                            f"'{self.objective_names[o]}' without passing through another objective "
                            f"(tuning={{'{self.objective_names[o]}': …}})", objective=o, inputs=list(ins))
                    found[o].append(p)
        else:
            reach = {t: {o: p for o in objs if (p := path(t, o)) is not None} for t in self.tunings}
            if self.tuning_from_meta:
                # default tuning inputs of meta that act on none of the objectives given are left alone
                self.tunings = [t for t in self.tunings if reach[t]] or self.tunings
            for t in self.tunings:
                if not reach[t]:
                    names = ", ".join(self.objective_names.values())
                    raise InversionError(f"tuning input '{t}' of graph '{self.g.name}' acts on no objective "
                                         f"({names}) without passing through another objective")
            assign: dict[str, str] = {}
            for t in self.tunings:
                if len(reach[t]) == 1:
                    assign[t] = next(iter(reach[t]))
            covered = set(assign.values())
            free = [t for t in self.tunings if t not in assign]
            bip = nx.Graph()
            for t in free:
                for o in reach[t]:
                    if o not in covered:
                        p = reach[t][o]
                        # most objectives covered first, then most accumulations inverted, then shortest
                        bip.add_edge(("t", t), ("o", o), weight=1000 * p.integrations - len(p.nodes))
            for u, v in nx.max_weight_matching(bip, maxcardinality=True):
                t, o = (u, v) if u[0] == "t" else (v, u)
                assign[t[1]] = o[1]
            for t in free:
                if t not in assign:
                    assign[t] = min(reach[t], key=lambda o: (-reach[t][o].integrations, len(reach[t][o].nodes),
                                                             objs.index(o)))
            for t in self.tunings:
                found[assign[t]].append(reach[t][assign[t]])
        for o, ps in found.items():
            if ps:
                continue
            for t in self.tunings:
                p = path(t, o)
                if p is not None:
                    ps.append(p)
            if not ps:
                tried = ", ".join(self.tunings)
                raise UnreachableObjectiveError(
                    f"objective '{self.objective_names[o]}' of graph '{self.g.name}' is reached by no tuning input "
                    f"(unreachable from {tried})", objective=o, inputs=list(self.tunings))
        self.tpaths = [p for o in self.objectives for p in found[o]]
        r = nx.DiGraph()
        for p in self.tpaths:
            v = p.variables
            for a, b in zip(v, v[1:]):
                r.add_edge(a, b)
        if not nx.is_directed_acyclic_graph(r):
            cyc = " → ".join(u for u, _ in nx.find_cycle(r))
            raise InversionError(f"graph '{self.g.name}': the tuning paths cross each other in opposite "
                                 f"directions ({cyc}); give fewer tuning inputs per objective")
        for o in self.objectives:
            if r.out_degree(o) if o in r else 0:
                raise InversionError(f"objective '{self.objective_names[o]}' lies on the tuning path of another "
                                     "objective: control one of them only")
        self.r = r

    # --- building -----------------------------------------------------------------------------------
    def _unique(self, base):
        name = base
        k = 2
        while name in self.names:
            name = f"{base}_{k}"
            k += 1
        self.names.add(name)
        return name

    def _build(self):
        self._reference_block()
        order = list(reversed(list(nx.topological_sort(self.r))))
        for x in order:
            if x in self.tunings:
                self._merge(x)
                continue
            self._merge(x)
            preds = list(self.r.predecessors(x))
            info = self.vg.vars[x]
            el = self.g.elements[info.element]
            if info.role == "state":
                if len(preds) != 1:
                    raise InversionError(f"accumulation '{el.name}': several tuning paths enter its state '{x}' "
                                         f"({', '.join(preds)}); put a coupling in front of it")
                self._controller(x, preds[0], el)
            elif el.kind in (COUPLING_MONO, COUPLING_MULTI) and _group_of(el, info.relation, self.vg, preds):
                self._distribution(x, preds, el)
            elif len(preds) == 1:
                self._direct(x, preds[0], el)
            else:
                raise InversionError(f"element '{el.name}' ({el.kind}): relation '{info.relation}' has several "
                                     f"upstream path variables ({', '.join(preds)}); only a coupling can distribute")
        for t in self.tunings:
            self.feeds[t] = self.ref_of[t]
        self._check_held_tuning_inputs()
        self._check_unused_supplies()

    def _reference_block(self):
        """The block whose inputs are the objectives' references (and their rates)."""
        inputs = {}
        self.obj_source, self.obj_rate, self.rate_how = {}, {}, {}
        ref_name = self._unique("ref")
        taken = set()
        for q, ref in self.objectives.items():
            info = self.vg.vars[q]
            if (REFERENCE, q) in self.supplies:
                self.used_supplies.add((REFERENCE, q))
                self.obj_source[q] = self.supplies[(REFERENCE, q)]
                continue
            if isinstance(ref, str):
                if ref == "strategy":
                    raise CriterionError(f"objective '{self.objective_names[q]}': its reference is to come from "
                                         f"the strategy, but no strategy supplies 'reference:{q}'")
                raise InversionError(f"reference of objective '{self.objective_names[q]}': {ref!r} is neither "
                                     "'strategy' nor a number, a (times, values) pair or a callable")
            local = info.local if info.local not in taken else f"{info.element}_{info.local}"
            taken.add(local)
            desc = f"reference of {q} [{info.unit}]"
            if _is_number(ref):
                if not math.isfinite(ref):
                    raise InversionError(f"reference of objective '{q}' is {ref}: give a finite value")
                inputs[local] = Var(info.unit, desc, float(ref))
            else:
                inputs[local] = Var(info.unit, desc, required=True)
                if ref is not None:
                    self.run_inputs[f"{ref_name}.{local}"] = ref
            self.obj_source[q] = f"{ref_name}.{local}"
            rate, how = _reference_rate(ref)
            self.obj_rate[q] = f"{ref_name}.{local}_rate"
            if how is None:
                # given at run time (or as an array on the step grid): no rate is known here; the rate input
                # is an optional feedforward, corrected by the controllers' differentiator of the reference
                inputs[f"{local}_rate"] = Var(f"{info.unit}/s", f"rate of the reference of {q} (optional "
                                              "feedforward of the sliding modes, corrected by their filter)", 0.0)
                continue
            inputs[f"{local}_rate"] = Var(f"{info.unit}/s", f"rate of the reference of {q} (feedforward of "
                                          "the sliding modes)", 0.0)
            self.rate_how[q] = f"{ref_name}.{local}_rate, {how}"
            if rate is not None:
                self.run_inputs[f"{ref_name}.{local}_rate"] = rate
        if inputs:
            self.new_elements.append(make_block(ref_name, "strategy", inverts=None, inputs=inputs, internals={},
                                                relations={}, doc="References of the objectives (run-time inputs)."))
        for q, src in self.obj_source.items():
            self.cand[q] = [(src, None)]

    def _merge(self, x):
        """Set ``ref_of[x]``: its single candidate, or a weighting of several."""
        cands = self.cand.get(x, [])
        if not cands:
            raise InversionError(f"internal: no reference reaches '{x}'")  # pragma: no cover
        self.ref_of[x] = cands[0][0] if len(cands) == 1 else self._weighting(x, cands)

    def _enclose(self, q, loop):
        """Record that the reference of ``q`` is computed inside ``loop`` = (settling time, block)."""
        if loop is None:
            return
        old = self.loop_time.get(q)
        if old is None or loop[0] < old[0]:
            self.loop_time[q] = loop

    def _check_held_tuning_inputs(self):
        """Warn for every inversion reading a tuning input's held output (``measured={t: True}``).

        ``i_L,ref = i_O,ref / m_held``, ``m = u_h,ref / u_bus`` and ``u_h,ref = u_in - k_p
        (i_L,ref - i_L) + …`` close a loop through the one-step hold whose gain is
        :math:`\\partial m/\\partial i_{L,ref} \\cdot \\partial i_{L,ref}/\\partial m
        = k_p i_L / (m u_{bus}) = k_p i_L / u_h`; it is stable only while
        :math:`k_p i_L < u_h`.  The estimator of ``m`` (the default) reads no control output
        and has no such bound.
        """
        for b in self.blocks:
            if b.kind != DIRECT:
                continue
            for t in (q for q in b.held if q in self.tunings):
                path = next(p for p in self.tpaths if p.tuning == t)
                k = next((j for j, n in enumerate(path.nodes) if n.startswith("d:")), None)
                if k is None or k + 1 >= len(path.nodes):
                    continue
                x = path.nodes[k + 1]
                ctl = next((c for c in self.blocks if c.kind == CONTROLLER and c.inverts == self.vg.vars[x].element),
                           None)
                kp = ctl.gains.get("kp") if ctl is not None else None
                u_h = path.nodes[1]
                bound = (f"k_p = {kp:.4g}: {x} < {u_h} / {kp:.4g}" if isinstance(kp, (int, float)) and kp > 0
                         else f"k_p the proportional gain of the loop of '{x}'")
                _warn(f"inversion '{b.name}' reads the held output of tuning input '{t}' (measured={{'{t}': True}}): "
                      f"the loop through the one-step hold has gain k_p·{x}/{u_h} and is stable only while it is "
                      f"below 1 ({bound}); the default estimator of '{t}' has no such bound", HeldTuningInputWarning)

    def _check_unused_supplies(self):
        unused = [k for k in self.supplies if k not in self.used_supplies]
        if self.strategy_from_meta and self.strategy is not None:
            # meta's strategy is a default: it is left out when no inversion reads it, and the criteria
            # it supplies for branches this derivation does not distribute are no error
            if not self.used_supplies:
                self.strategy = None
            return
        if unused:
            st = self.strategy.name
            what = ", ".join(f"{k[0]}:{':'.join(k[1:])}" for k in unused)
            raise CriterionError(f"strategy '{st}' supplies {what}, which no inversion of graph '{self.g.name}' "
                                 "needs (check the branch or objective names)")

    # --- closing ----------------------------------------------------------------------------------------
    def _close(self) -> Control:
        closed = self.g.copy(f"{self.g.name}-closed")
        st = self.strategy
        if st is not None:
            closed.add(st)
            for local, var in st.measures.items():
                if var.startswith("ref:"):
                    q = self._canon(var[4:], f"strategy '{st.name}' measure '{local}'")
                    if q not in self.ref_of:
                        raise InversionError(f"strategy '{st.name}' measures 'ref:{var[4:]}', but no tuning path "
                                             f"computes a reference for '{q}'")
                    self.feeds[f"{st.name}.{local}"] = self.ref_of[q]
                else:
                    self.feeds[f"{st.name}.{local}"] = self._canon(var, f"strategy '{st.name}' measure '{local}'")
        for el in self.new_elements:
            closed.add(el)
        for target, source in self.feeds.items():
            closed.feed(target, source)
        closed.meta = dict(self.g.meta)
        for k in ("objectives", "tuning", "controllers", "strategy"):
            closed.meta.pop(k, None)
        run_inputs = {k: v for k, v in self.run_inputs.items()}
        closed.meta["inputs"] = {k: v for k, v in dict(self.g.meta.get("inputs", {})).items()
                                 if self.vg.alias.get(k) not in self.tunings}
        closed.meta["inputs"].update(run_inputs)
        try:
            closed.check()
        except EMRError as exc:
            raise InversionError(f"the closed loop of '{self.g.name}' is not causal:\n{exc}") from None
        start = {}
        for t in self.tunings:
            lo, hi = self.limits.get(t, (-INF, INF))
            # a ratio starts at 1 (a divisor of the inverses): the fixed point at 0 is singular
            start[t] = min(max(1.0, lo), hi)
        settle_holds(closed, self.obj_source, start, _initial)
        objectives = {self.objective_names[q]: src for q, src in self.obj_source.items()}
        blocks = self.blocks
        return Control(self.g, closed, self.tpaths, blocks, objectives, run_inputs, st, self.separation)


def _reference_rate(ref):
    """The rate of an objective's reference, as a run input, and how it is obtained.

    Returns ``(value, how)``: for ``(times, values)`` the derivative of the samples by
    `numpy.gradient` (centred differences inside, one-sided at the ends); for a callable
    a centred difference of it (step 1e-4 s); for a number 0 (a constant; the input
    ``<ref>_rate`` may be given at run time with a trajectory); ``(None, None)`` when the
    reference is given at run time or as an array on the step grid (no rate known here).
    """
    import numpy as np

    if _is_number(ref):
        return None, "0 for a constant reference (feed it at run time with a trajectory)"
    if callable(ref):
        h = 1e-4

        def rate(t, f=ref, h=h):
            return (np.asarray(f(t + h), dtype=float) - np.asarray(f(t - h), dtype=float)) / (2.0 * h)
        return rate, "centred difference of the reference function (h = 1e-4 s)"
    if isinstance(ref, (tuple, list)) and len(ref) == 2:
        t, v = (np.asarray(ref[0], dtype=float), np.asarray(ref[1], dtype=float))
        if t.ndim == 1 and v.shape == t.shape and t.size >= 2:
            return (t.copy(), np.gradient(v, t)), "numpy.gradient of the reference samples"
        if t.ndim == 1 and v.shape == t.shape:
            return (t.copy(), np.zeros_like(v)), "0 (a reference of one sample)"
    return None, None


__all__ = ["derive_control", "Control", "Block", "SEPARATION", "DEFAULT_RESPONSE"]
