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
import warnings
from dataclasses import dataclass, field
from typing import Any

import networkx as nx

from emr import Graph, Var
from emr.elements import (ACCUMULATION, CONVERSION_MONO, CONVERSION_MULTI, COUPLING_MONO, COUPLING_MULTI,
                          SOURCE)
from emr.errors import EMRError

from .assembly import BlockSpec, settle_holds
from .blocks import jit, make_block
from .controllers import PI, Controller
from .errors import (CriterionError, HeldTuningInputWarning, InversionError, LoopSeparationWarning,
                     NumericInversionWarning, UnreachableObjectiveError)
from .numeric import is_affine, scipy_check
from .paths import TuningPath, augmented, find_path
from .strategy import RATIO, REFERENCE, WEIGHT, resolve_strategy

#: Inner loops are this many times faster than the loop around them, unless told otherwise.
SEPARATION = 10.0
#: Settling time of an objective loop when neither the call nor the graph's meta gives one [s].
DEFAULT_RESPONSE = 1.0
#: Newton iterations of a numeric inversion per evaluation.
NEWTON_ITERS = 30
#: A reference rate nobody gives is differentiated through a first-order filter this many times
#: faster than the loop's settling time.
FILTER_RATIO = 80.0
CONTROLLER, DIRECT, DISTRIBUTION, WEIGHTING, ESTIMATOR = ("controller", "direct", "distribution", "weighting",
                                                         "estimator")
_KIND = {CONTROLLER: "inversion-controller", DIRECT: "inversion-direct",
         DISTRIBUTION: "inversion-distribution", WEIGHTING: "inversion-weighting"}
INF = math.inf


@dataclass
class Block:
    """One derived control block and what it inverts.

    Attributes
    ----------
    name : str
        Element name of the block in the closed graph.
    kind : {"controller", "direct", "distribution", "weighting", "estimator"}
        Inversion rule applied (an estimator gives the steady-state value of a tuning
        input read by an inversion).
    inverts : str
        Model element inverted (for a weighting: the element owning the variable).
    relation : str
        Relation of that element inverted (``"d_i"``, ``"u_h"``, ``"i"``).
    reference_of : list of str
        Canonical variables whose references the block outputs.
    reads : str or list of str
        The reference(s) it inverts (canonical variables downstream on the path).
    measured : list of str
        Variables it measures (``held`` ones through a one-step hold).
    held : list of str
        Measurements read through a one-step hold (they depend on a tuning input).
    estimated : list of str
        Tuning inputs read through their estimator rather than measured.
    rate : str or None
        Where a controller whose law uses the rate of its reference (sliding modes)
        takes it: the reference block's ``<ref>_rate`` input (with how it was derived)
        or a filtered differentiator of the reference; None for laws without it.
    dropped : list of str
        Disturbances not compensated (practical structure).
    law : str or None
        Control law of a controller (``"PI"``, ``"BacksteppingSMC"``).
    gains : dict
        Gains of a controller; ratios or criteria names of a distribution.
    settling_time : float or None
        2 % settling time of a controller's nominal loop [s].
    target_time : float or None
        Settling time the automatic tuning aimed at [s] (None for user gains).
    outer : str or None
        The controller of the loop around this one.
    separation : float or None
        Settling time of the outer loop over this one's.
    method : str
        ``"closed-form"``, ``"affine"`` (one exact secant step) or ``"newton"``.
    element : emr.ControlBlock
        The block itself.
    """

    name: str
    kind: str
    inverts: str
    relation: str
    reference_of: list[str]
    reads: Any
    measured: list[str] = field(default_factory=list)
    held: list[str] = field(default_factory=list)
    dropped: list[str] = field(default_factory=list)
    law: str | None = None
    gains: dict = field(default_factory=dict)
    settling_time: float | None = None
    target_time: float | None = None
    outer: str | None = None
    separation: float | None = None
    method: str = "closed-form"
    element: Any = None
    estimated: list[str] = field(default_factory=list)
    rate: str | None = None

    def to_dict(self) -> dict:
        """JSON-ready description (``inf`` limits as None)."""
        d = {"name": self.name, "kind": self.kind, "inverts": self.inverts, "relation": self.relation,
             "reference_of": list(self.reference_of), "reads": self.reads, "measured": list(self.measured),
             "held": list(self.held), "estimated": list(self.estimated), "dropped": list(self.dropped), "method": self.method}
        if self.kind == CONTROLLER:
            d.update(law=self.law, gains={k: _json_num(v) for k, v in self.gains.items()},
                     settling_time=_json_num(self.settling_time), target_time=_json_num(self.target_time),
                     outer=self.outer, separation=_json_num(self.separation), reference_rate=self.rate)
        elif self.gains:
            d["criteria"] = dict(self.gains)
        return d


def _json_num(v):
    if v is None or (isinstance(v, float) and not math.isfinite(v)):
        return None
    return float(v) if isinstance(v, (int, float)) else v


class Control:
    """The derived control: paths, blocks and the closed-loop graph.

    Attributes
    ----------
    plant : Graph
        The graph the control was derived from (unchanged).
    graph : Graph
        Plant + reference block + strategy + control blocks, fed with `Graph.feed`.
    paths : list of list of str
        Tuning paths, canonical variables from tuning input to objective.
    tuning_paths : list of TuningPath
        The same with their derivative nodes.
    blocks : list of Block
        The derived blocks, outer loops first.
    objectives : dict of str to str
        Canonical objective → the run-time input (or strategy output) giving its reference.
    inputs : dict
        References given to `derive_control` as run inputs (``{"ref.v": (times, values)}``).
    strategy : Strategy or None
        The strategy block.
    separation : float
        Loop separation factor aimed at.
    """

    def __init__(self, plant, graph, tuning_paths, blocks, objectives, inputs, strategy, separation):
        self.plant = plant
        self.graph = graph
        self.tuning_paths = tuning_paths
        self.paths = [p.variables for p in tuning_paths]
        self.blocks = blocks
        self.objectives = objectives
        self.inputs = inputs
        self.strategy = strategy
        self.separation = separation

    def block(self, name: str) -> Block:
        """A block by name (or by the element it inverts, when unique)."""
        for b in self.blocks:
            if b.name == name:
                return b
        found = [b for b in self.blocks if b.inverts == name]
        if len(found) == 1:
            return found[0]
        raise InversionError(f"control of '{self.plant.name}' has no block '{name}' "
                             f"(blocks: {', '.join(b.name for b in self.blocks)})")

    def apply(self, graph: Graph | None = None) -> Graph:
        """The closed-loop graph (a copy); ``graph`` must be the plant it was derived from."""
        if graph is not None and graph is not self.plant:
            raise InversionError(f"control was derived from graph '{self.plant.name}', not from "
                                 f"'{graph.name}': derive it again for that graph")
        return self.graph.copy()

    def to_json(self) -> dict:
        """``{"paths": [[variable, …], …], "blocks": [{"kind": …, "inverts": …, …}, …]}``."""
        return {"graph": self.plant.name, "paths": [list(p) for p in self.paths],
                "objectives": dict(self.objectives),
                "blocks": [b.to_dict() for b in self.blocks],
                "strategy": None if self.strategy is None else self.strategy.name,
                "separation": self.separation}

    def describe(self) -> str:
        """The tuning paths, element by element, and what each element became."""
        lines = [f"inversion-based control of '{self.plant.name}'"]
        for k, p in enumerate(self.tuning_paths, 1):
            lines.append(f"path {k}: {p}  ({p.integrations} accumulation(s))")
        lines.append("blocks (outer loops first):")
        for b in self.blocks:
            if b.kind == ESTIMATOR:
                lines.append(f"  {b.kind:<12} {b.name:<22} estimates {', '.join(b.reference_of)} at "
                             f"{b.relation}")
            else:
                what = f"{b.kind:<12} {b.name:<22} inverts {b.inverts}.{b.relation}"
                lines.append(f"  {what}  → {', '.join(r + '_ref' for r in b.reference_of)}")
            if b.kind == CONTROLLER:
                gains = ", ".join(f"{k}={v:.4g}" for k, v in b.gains.items() if k not in ("c",))
                st = f"{b.settling_time:.4g} s" if b.settling_time is not None else "—"
                tgt = f", target {b.target_time:.4g} s" if b.target_time is not None else " (user gains)"
                lines.append(f"      {b.law}({gains}); nominal 2% settling {st}{tgt}")
                if b.rate is not None:
                    lines.append(f"      reference rate (feedforward): {b.rate}")
                if b.outer is not None:
                    lines.append(f"      inside '{b.outer}': separation ×{b.separation:.3g} "
                                 f"(aimed ×{self.separation:g})")
            if b.kind in (DISTRIBUTION, WEIGHTING) and b.gains:
                lines.append("      criteria: " + ", ".join(f"{k} ← {v}" for k, v in b.gains.items()))
            if b.measured:
                held = f"; held one step: {', '.join(b.held)}" if b.held else ""
                lines.append(f"      measures {', '.join(b.measured)}{held}")
            if b.estimated:
                lines.append(f"      reads the estimate of {', '.join(b.estimated)} (not the control output itself)")
            if b.dropped:
                lines.append(f"      not compensated: {', '.join(b.dropped)}")
            if b.method == "newton":
                lines.append("      no declared inverse: Newton iteration on the relation (warm-started)")
            elif b.method == "affine" and b.kind == DIRECT:
                lines.append("      no declared inverse: relation affine in the path variable, solved exactly")
        if self.inputs or self.objectives:
            refs = ", ".join(f"{o} ← {src}" for o, src in self.objectives.items())
            lines.append(f"references: {refs}")
        return "\n".join(lines)

    def __repr__(self) -> str:
        return f"Control({self.plant.name!r}, {len(self.paths)} path(s), {len(self.blocks)} block(s))"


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
        (``FILTER_RATIO`` times faster than the loop), to which ``ref.<name>_rate``, when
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


class _Deriver:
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
        self.vg = vg = g.variables()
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

    # --- sensors -------------------------------------------------------------------------------------
    def _sensor(self, q, owner, compensation):
        """How a block reads variable ``q``: ('meas'|'hold'|'nominal', nominal value)."""
        rule = self.measure_rule.get(q, True) if self.measure_rule else True
        if isinstance(rule, bool):
            measured, nominal = rule, 0.0
        else:
            try:
                measured, nominal = False, float(rule)
            except (TypeError, ValueError):
                raise InversionError(f"measured['{q}'] must be True, False or a nominal value, got {rule!r}") from None
        if compensation:
            comp = self.comp_rule.get(q, self.comp_all)
            if not comp:
                return "nominal", nominal
        if not measured:
            return "nominal", nominal
        return ("hold" if q in self.held_set else "meas"), None

    def _wire(self, spec, local, q, owner, compensation=True, required=False):
        """Declare how ``spec`` reads ``q`` under name ``local``; returns the expression to use."""
        if q in self.tunings and self.measure_rule.get(q) is not True:
            est = self._estimate(q)
            if est is not None:
                info = self.vg.vars[q]
                spec.inputs[local] = Var(info.unit, f"estimate of '{q}'")
                spec.feeds[local] = est
                spec.estimated.append(q)
                return local
        mode, nominal = self._sensor(q, owner, compensation)
        info = self.vg.vars.get(q)
        unit = info.unit if info else "-"
        if mode == "nominal":
            if required and not _is_number(self.measure_rule.get(q)):
                raise InversionError(f"{owner} needs '{q}' measured: it is no compensation that can be dropped "
                                     f"(or give its nominal value: measured={{'{q}': value}})")
            pname = f"nom_{local}"
            spec.params[pname] = (nominal, f"nominal value of '{q}' (not measured or not compensated) [{unit}]")
            spec.dropped.append(q)
            return f"p.{pname}"
        spec.measured.append(q)
        if mode == "hold":
            raw = f"raw_{local}"
            spec.inputs[raw] = Var(unit, f"measurement of '{q}'")
            spec.feeds[raw] = q
            spec.discrete[local] = Var(unit, f"'{q}' held one step (it depends on a tuning input)")
            spec.add_shared(f"next_{local}", raw)
            spec.held.append(q)
            return local
        spec.inputs[local] = Var(unit, f"measurement of '{q}'")
        spec.feeds[local] = q
        return local

    def _lim(self, q, extra=None):
        lo, hi = self.limits.get(q, (-INF, INF))
        if extra is not None:
            lo, hi = max(lo, extra[0]), min(hi, extra[1])
            if not lo < hi:
                raise InversionError(f"limits on '{q}' from the controller and from limits= do not overlap")
        return lo, hi

    # --- controllers -----------------------------------------------------------------------------------
    def _controller(self, x, a, el):
        vg = self.vg
        info = vg.vars[x]
        rel = f"d_{info.local}"
        fn = el.relations[rel]
        args = _rel_args(el, rel, vg)
        ctl = self.ctl_for.get(x, PI())
        c = float(getattr(el.params, el.coefficient)) if el.coefficient else 1.0
        if not c > 0:
            raise InversionError(f"accumulation '{el.name}': storage coefficient {el.coefficient} = {c} must be > 0")
        outer = self.loop_time.get(x)
        given = self._response_for(el.name, outer is None)
        target = None
        if not ctl.tuned:
            if given is not None:
                target = given
            elif outer is not None:
                target = outer[0] / self.separation
            else:
                target = DEFAULT_RESPONSE
            ctl = ctl.tune(c, target)
            ctl.validate(el.name)
        ts = ctl.settling_time(c)
        sep = None
        if outer is not None:
            sep = outer[0] / ts if ts > 0 else INF
            if sep < 0.95 * self.separation:
                _warn(f"loop of '{el.name}' ({ctl.describe()}, settling {ts:.3g} s) is only ×{sep:.3g} faster "
                      f"than the loop around it ('{outer[1]}', {outer[0]:.3g} s); the separation aimed at is "
                      f"×{self.separation:g}", LoopSeparationWarning)
        name = self._unique(f"ctl_{el.name}")
        spec = BlockSpec(name)
        owner = f"controller '{name}' of '{el.name}'"
        spec.inputs["ref"] = Var(info.unit, f"reference of '{x}'")
        spec.feeds["ref"] = self.ref_of[x]
        spec.inputs["meas"] = Var(info.unit, f"measurement of '{x}'")
        if self._sensor(x, owner, False)[0] == "nominal":
            raise InversionError(f"{owner} needs its state '{x}' measured (no estimator is derived); "
                                 "keep it in measured=")
        spec.feeds["meas"] = x
        spec.measured.append(x)
        exprs = {}
        la = None
        for local, q in args:
            if q == a and la is None:
                la = local
                exprs[local] = "a"
            elif q == x:
                exprs[local] = "meas"
            elif local == "t":
                exprs[local] = "t"
            else:
                exprs[local] = self._wire(spec, f"w_{local}", q, owner, compensation=True)
        rate_src = self.obj_rate.get(x) if x in self.objectives else None
        states = dict(ctl.initial_states(c, _initial(self.g, x)))
        rate_expr = "0.0"
        rate_how = None
        if ctl.uses_rate:
            if rate_src is not None and self.rate_how.get(x) is not None:
                spec.inputs["rate"] = Var(f"{info.unit}/s", f"rate of the reference of '{x}'")
                spec.feeds["rate"] = rate_src
                rate_expr = "rate"
                rate_how = self.rate_how[x]
            else:
                # an inner reference, or an objective's reference given at run time, has no known rate:
                # a filtered differentiator whose time constant is 80 times shorter than the loop's
                # settling time, started on the state (the loop at rest)
                states["rf"] = _initial(self.g, x)
                spec.params["tfr"] = (ts / FILTER_RATIO, "time constant of the reference-rate filter [s]")
                rate_expr = "(ref - rf) / p.tfr"
                if rate_src is not None:
                    # the objective's rate input is a feedforward the filter corrects:
                    # drf/dt = rate_in + (ref - rf)/tau; exact when rate_in is, a plain filter when it is 0
                    spec.inputs["rate_in"] = Var(f"{info.unit}/s", f"rate of the reference of '{x}' (0: not fed)")
                    spec.feeds["rate_in"] = rate_src
                    rate_expr = "rate_in + (ref - rf) / p.tfr"
                rate_how = ("" if rate_src is None else f"{rate_src} (0 unless fed) corrected by a ") + (
                            f"filtered differentiator of the reference, (ref - rf)/tau, tau = {ts / FILTER_RATIO:.3g} s "
                            f"(settling time / {FILTER_RATIO:g})")
        params = ctl.params(c)
        lo, hi = self._lim(a, ctl.limits)
        params["lo"] = (lo, "lower limit of the output [unit of the output]")
        params["hi"] = (hi, "upper limit of the output")
        spec.params.update(params)
        for s, v0 in states.items():
            spec.states[s] = Var("-", f"state '{s}' of the {ctl.law} law", float(v0))
        out_local = f"{_var_local(a)}_ref"
        method, solve = self._solver(el, rel, fn, args, la, exprs, "target", owner, spec, a, out_local)
        # the law, the inverse and the anti-windup as variables of the block, each computed
        # once in the loop's causal order (one function computing all of them, called by
        # the output and again by each derivative, cost the FCHEV's six loops 20 ns a step)
        base = spec.arg_list()
        head = ["e = ref - meas", f"rate = {rate_expr}"]
        raw = f"{_var_local(a)}_raw"
        unit_a = vg.vars[a].unit if a in vg.vars else "-"
        spec.internals["q"] = Var("-", f"output of the {ctl.law} law: c times the rate wanted of '{x}'")
        spec.internals[raw] = Var(unit_a, f"inverse of {el.name}.{rel} for '{a}', before the limits")
        spec.internals[out_local] = Var(unit_a, f"reference of '{a}'")
        spec.internals["q_sat"] = Var("-", "law output the limited reference achieves (anti-windup)")
        spec.add("q", base, "\n    ".join(head + ctl.q_source() + ["return q"]))
        spec.add(raw, base + ["q"], "\n    ".join(["target = q / p.c"] + solve + ["return a"]))
        spec.add(out_local, [raw], f"return _clip({raw}, p.lo, p.hi)")
        spec.add("q_sat", base + ["q", raw, out_local], "\n    ".join([
            f"if {out_local} != {raw}:",
            f"    return p.c * _f(PP, {_call_expr(args, {**exprs, la: out_local})})",
            "return q"]))
        derivs = dict(ctl.deriv_source())
        if "rf" in states:
            derivs["rf"] = "rate"
        spec.env.update({"_f": jit(fn), "PP": el.params.as_tuple()})
        for s, expr in derivs.items():
            spec.add(f"d_{s}", base + ["q", "q_sat"], "\n    ".join(head + ["return " + expr]))
        law_doc = f"{ctl.law} controller inverting {el.name}.{rel} for '{a}' (state '{x}')"
        blk = spec.build("inversion-controller", el.name, law_doc)
        gains = {k: v for k, (v, _) in params.items() if k not in ("lo", "hi")}
        b = Block(name, CONTROLLER, el.name, rel, [a], self.ref_of[x], list(spec.measured), list(spec.held),
                  list(spec.dropped), ctl.law, gains, ts, target, outer[1] if outer else None, sep, method, blk)
        b.rate = rate_how
        self._register(b, spec, {a: f"{name}.{out_local}"}, x)
        self._enclose(a, (ts, name))

    def _response_for(self, element, is_objective):
        rt = self.response_in
        if rt is None:
            return None
        if isinstance(rt, dict):
            v = rt.get(element)
        else:
            v = rt if is_objective else None
        if v is None:
            return None
        if not isinstance(v, (int, float)) or not v > 0:
            raise InversionError(f"response_time of '{element}' must be > 0 s, got {v!r}")
        return float(v)

    # --- direct inversions -----------------------------------------------------------------------------
    def _direct(self, y, a, el):
        vg = self.vg
        info = vg.vars[y]
        rel = info.relation
        fn = el.relations[rel]
        args = _rel_args(el, rel, vg)
        name = self._unique(f"inv_{el.name}_{info.local}")
        spec = BlockSpec(name)
        owner = f"inversion '{name}' of '{el.name}.{rel}'"
        if el.kind not in (CONVERSION_MONO, CONVERSION_MULTI, COUPLING_MONO, COUPLING_MULTI, SOURCE):
            raise InversionError(f"{owner}: element '{el.name}' of kind '{el.kind}' cannot be inverted")
        spec.inputs["y_ref"] = Var(info.unit, f"reference of '{y}'")
        spec.feeds["y_ref"] = self.ref_of[y]
        exprs, la = {}, None
        for local, q in args:
            if q == a and la is None:
                la = local
                exprs[local] = "a"
            elif local == "t":
                exprs[local] = "t"
            else:
                exprs[local] = self._wire(spec, f"w_{local}", q, owner, compensation=False, required=True)
        lo, hi = self._lim(a)
        spec.params["lo"] = (lo, "lower limit of the output")
        spec.params["hi"] = (hi, "upper limit of the output")
        inv = el.inverse(rel, la)
        out_local = f"{_var_local(a)}_ref"
        spec.internals[out_local] = Var(vg.vars[a].unit if a in vg.vars else "-", f"reference of '{a}'")
        if inv is not None:
            method = "closed-form"
            names = list(_inv_args(inv))
            if not names or names[0] != rel:
                raise InversionError(f"element '{el.name}': inverse inv__{rel}__{la} must take (p, {rel}, …), "
                                     f"takes (p, {', '.join(names)})")
            call = []
            for n in names[1:]:
                if n not in exprs or n == la:
                    raise InversionError(f"element '{el.name}': inverse inv__{rel}__{la} reads '{n}', which is no "
                                         f"other argument of relation '{rel}'")
                call.append(exprs[n])
            spec.env["_inv"] = jit(inv)
            spec.env["PP"] = el.params.as_tuple()
            spec.add(out_local, None, f"return _clip(_inv(PP, y_ref{''.join(', ' + c for c in call)}), p.lo, p.hi)")
        else:
            method, solve = self._solver(el, rel, fn, args, la, exprs, "y_ref", owner, spec, a, out_local)
            spec.env.update({"_f": jit(fn), "PP": el.params.as_tuple()})
            spec.add(out_local, None, "\n    ".join(solve + ["return _clip(a, p.lo, p.hi)"]))
        blk = spec.build("inversion-direct", el.name, f"direct inversion of {el.name}.{rel} for '{a}'")
        b = Block(name, DIRECT, el.name, rel, [a], self.ref_of[y], list(spec.measured), list(spec.held),
                  list(spec.dropped), method=method, element=blk)
        self._register(b, spec, {a: f"{name}.{out_local}"}, y)

    def _solver(self, el, rel, fn, args, la, exprs, target, owner, spec, a_q, out_local, *, fname="_f",
                pname="PP", res="a", bounds=("p.lo", "p.hi"), warm=True, tag=""):
        """Source lines setting ``res`` so that ``fname(pname, ...) == target``; the method used.

        An affine relation is solved by one exact secant step; any other by a Newton
        iteration on the relation itself, started from the previous output (``warm``)
        or from the scipy solution at a nominal point.
        """
        if la is None:
            raise InversionError(f"{owner}: path variable not found among the arguments of '{rel}'")  # pragma: no cover
        if any(local in el.groups for local, _ in args):
            raise InversionError(f"{owner}: relation '{rel}' takes a group of variables; it can only be distributed")
        p_el = el.params.as_tuple()
        affine = is_affine(fn, p_el, [loc for loc, _ in args], la)
        at0 = _call_expr(args, {**exprs, la: "0.0"})
        at1 = _call_expr(args, {**exprs, la: "1.0"})
        f0, slope = f"f0{tag}", f"slope{tag}"
        if affine:
            if el.kind in (CONVERSION_MONO, CONVERSION_MULTI, SOURCE):
                _warn(f"element '{el.name}' ({type(el).__name__}) declares no inverse "
                      f"inv__{rel}__{la}: relation '{rel}' is affine in '{la}' and is solved by one exact "
                      "secant step", NumericInversionWarning)
            # f(a) = f0 + slope a: exact; a vanishing slope (a singular inverse) keeps a = 0
            return "affine", [f"{f0} = {fname}({pname}, {at0})",
                              f"{slope} = {fname}({pname}, {at1}) - {f0}",
                              f"{res} = 0.0",
                              f"if abs({slope}) > 1e-12:",
                              f"    {res} = ({target} - {f0}) / {slope}"]
        guess = scipy_check(fn, p_el, [loc for loc, _ in args], la, el.name, rel)
        _warn(f"element '{el.name}' ({type(el).__name__}) declares no inverse inv__{rel}__{la}: relation "
              f"'{rel}' is solved for '{la}' by a Newton iteration (checked with scipy at a nominal point)",
              NumericInversionWarning)
        spec.params[f"guess{tag}"] = (guess, "start of the Newton iteration before the first sample")
        x, h = f"x{tag}", f"h{tag}"
        at_x = _call_expr(args, {**exprs, la: x})
        at_xh = _call_expr(args, {**exprs, la: f"{x} + {h}"})
        if warm:
            spec.discrete["prev"] = Var(self.vg.vars[a_q].unit if a_q in self.vg.vars else "-",
                                        "previous output (start of the Newton iteration)")
            spec.add("next_prev", [out_local], f"return {out_local}")
            start = [f"{x} = prev", f"if not ({x} - {x} == 0.0):", f"    {x} = p.guess{tag}"]
        else:
            start = [f"{x} = p.guess{tag}"]
        return "newton", start + [
            f"for _k in range({NEWTON_ITERS}):",
            f"    r = {fname}({pname}, {at_x}) - {target}",
            f"    {h} = 1e-7 * (1.0 + abs({x}))",
            f"    d = ({fname}({pname}, {at_xh}) - {target} - r) / {h}",
            "    if abs(d) < 1e-12:",
            "        break",  # singular: keep the last iterate, the clip below bounds it
            "    step = r / d",
            f"    {x} = _clip({x} - step, {bounds[0]}, {bounds[1]})",
            f"    if abs(step) <= 1e-10 * (1.0 + abs({x})):",
            "        break",
            f"{res} = {x}"]

    # --- estimators -----------------------------------------------------------------------------------
    def _estimate(self, t):
        """Qualified output of the estimator of tuning input ``t`` (None when it has no accumulation).

        Reading ``m`` itself in ``i_L,ref = i_O,ref / m`` closes a loop through the current
        controller (``m`` falls when ``i_L,ref`` rises): its gain is ``k_p i_L / u_h``
        and a fast current loop makes it unstable.  The estimator gives instead the
        value the tuning input takes at the equilibrium of its first accumulation,
        :math:`f_X(y_k, w, x) = 0` solved for ``y_k`` and inverted back to ``t`` —
        for a chopper on an inductor :math:`m = (u_{in} - R i)/u_{bus}` — from
        measurements that do not depend on the control output.
        """
        if t in self.estimators:
            return self.estimators[t]
        path = next(p for p in self.tpaths if p.tuning == t)
        nodes = path.nodes
        k = next((j for j, n in enumerate(nodes) if n.startswith("d:")), None)
        if k is None or k < 2:
            self.estimators[t] = None
            return None
        chain = nodes[:k]            # t, y1, ..., yk
        x = nodes[k + 1]
        vg = self.vg
        for j in range(1, len(chain)):
            el = self.g.elements[vg.vars[chain[j]].element]
            if chain[j - 1] not in [q for _, q in _rel_args(el, vg.vars[chain[j]].relation, vg)]:
                # the chain to the first accumulation crosses a coupling's sum: no closed-form equilibrium
                self.estimators[t] = None
                return None
        xel = self.g.elements[vg.vars[x].element]
        tinfo = vg.vars[t]
        name = self._unique(f"est_{tinfo.element}_{tinfo.local}")
        spec = BlockSpec(name)
        owner = f"estimator '{name}' of '{t}'"
        lines = []
        # equilibrium of the accumulation: d_x(y_k, w, x) = 0
        rel = f"d_{vg.vars[x].local}"
        fn = xel.relations[rel]
        args = _rel_args(xel, rel, vg)
        exprs, la = {}, None
        spec.inputs["x0"] = Var(vg.vars[x].unit, f"measurement of '{x}'")
        spec.feeds["x0"] = x
        spec.measured.append(x)
        for local, q in args:
            if q == chain[-1] and la is None:
                la, exprs[local] = local, "y0"
            elif q == x:
                exprs[local] = "x0"
            elif local == "t":
                exprs[local] = "t"
            else:
                exprs[local] = self._wire(spec, f"w0_{local}", q, owner, compensation=False, required=True)
        spec.env.update({"_f0": jit(fn), "PP0": xel.params.as_tuple()})
        spec.params["lo"], spec.params["hi"] = (-INF, "unused lower bound"), (INF, "unused upper bound")
        _, solve = self._solver(xel, rel, fn, args, la, exprs, "0.0", owner, spec, chain[-1], "", fname="_f0",
                                pname="PP0", res="y0", warm=False, tag="0")
        lines += solve
        # back along the direct relations to the tuning input
        cur = "y0"
        for j in range(len(chain) - 1, 0, -1):
            y, a = chain[j], chain[j - 1]
            el = self.g.elements[vg.vars[y].element]
            r = vg.vars[y].relation
            args = _rel_args(el, r, vg)
            exprs, la = {}, None
            for local, q in args:
                if q == a and la is None:
                    la, exprs[local] = local, "_unknown"
                elif local == "t":
                    exprs[local] = "t"
                else:
                    exprs[local] = self._wire(spec, f"w{j}_{local}", q, owner, compensation=False, required=True)
            res = f"y{j}"
            inv = el.inverse(r, la)
            if inv is not None:
                names = list(_inv_args(inv))
                spec.env[f"_inv{j}"] = jit(inv)
                spec.env[f"PP{j}"] = el.params.as_tuple()
                call = "".join(", " + exprs[n] for n in names[1:])
                lines.append(f"{res} = _inv{j}(PP{j}, {cur}{call})")
            else:
                fnj = el.relations[r]
                spec.env.update({f"_f{j}": jit(fnj), f"PP{j}": el.params.as_tuple()})
                _, solve = self._solver(el, r, fnj, args, la, exprs, cur, owner, spec, a, "", fname=f"_f{j}",
                                        pname=f"PP{j}", res=res, warm=False, tag=str(j))
                lines += solve
            cur = res
        lo, hi = self._lim(t)
        spec.params["lo"], spec.params["hi"] = (lo, f"lower limit of '{t}'"), (hi, f"upper limit of '{t}'")
        out = f"{tinfo.local}_est"
        spec.internals[out] = Var(tinfo.unit, f"estimate of '{t}' at the equilibrium of '{x}'")
        spec.add(out, None, "\n    ".join(lines + [f"return _clip({cur}, p.lo, p.hi)"]))
        blk = spec.build("estimator", tinfo.element,
                         f"steady-state estimate of tuning input '{t}' from the equilibrium of '{x}'")
        b = Block(name, ESTIMATOR, tinfo.element, f"{xel.name}.{rel} = 0", [t], x, list(spec.measured),
                  list(spec.held), [], method="closed-form", element=blk)
        self.blocks.append(b)
        self.new_elements.append(blk)
        self.feeds.update({f"{name}.{kk}": v for kk, v in spec.feeds.items()})
        self.estimators[t] = f"{name}.{out}"
        return self.estimators[t]

    # --- distribution and weighting ----------------------------------------------------------------
    def _distribution(self, y, preds, el):
        vg = self.vg
        info = vg.vars[y]
        rel = info.relation
        group = _group_of(el, rel, vg, preds)
        parts = [(loc, vg.alias.get(f"{el.name}.{loc}", f"{el.name}.{loc}")) for loc in el.groups[group]]
        fn = el.relations[rel]
        if len(el.relation_args(rel)) != 1:
            raise InversionError(f"coupling '{el.name}': relation '{rel}' reads more than its branches; "
                                 "it cannot be distributed")
        p_el = el.params.as_tuple()
        n = len(parts)
        base = [0.0] * n
        f0 = fn(p_el, tuple(base))
        for j in range(n):
            one = list(base)
            one[j] = 1.0
            two = list(base)
            two[j] = 2.0
            s1, s2 = fn(p_el, tuple(one)) - f0, fn(p_el, tuple(two)) - f0
            if abs(s1 - 1.0) > 1e-9 or abs(s2 - 2.0) > 1e-9 or abs(f0) > 1e-12:
                raise InversionError(f"coupling '{el.name}': relation '{rel}' is not the sum of its branches; "
                                     "distribution needs y = Σ y_k")
        on = [(loc, q) for loc, q in parts if q in preds]
        off = [(loc, q) for loc, q in parts if q not in preds]
        name = self._unique(f"dist_{el.name}")
        spec = BlockSpec(name)
        owner = f"distribution '{name}' of '{el.name}'"
        spec.inputs["y_ref"] = Var(info.unit, f"reference of '{y}'")
        spec.feeds["y_ref"] = self.ref_of[y]
        rest = []
        for loc, q in off:
            rest.append(self._wire(spec, f"w_{loc}", q, owner, compensation=True))
        refs, ratios, free, criteria = [], [], [], {}
        for loc, q in on:
            kr, kk = (REFERENCE, q), (RATIO, q)
            if kr in self.supplies and kk in self.supplies:
                raise CriterionError(f"strategy '{self.strategy.name}' supplies both a ratio and a reference for "
                                     f"branch '{q}' of coupling '{el.name}'")
            if kr in self.supplies:
                spec.inputs[f"r_{loc}"] = Var(vg.vars[q].unit, f"reference of branch '{q}' from the strategy")
                spec.feeds[f"r_{loc}"] = self.supplies[kr]
                self.used_supplies.add(kr)
                refs.append(loc)
                criteria[q] = f"reference ← {self.supplies[kr]}"
            elif kk in self.supplies:
                spec.inputs[f"k_{loc}"] = Var("-", f"criterion k_D of branch '{q}' from the strategy")
                spec.feeds[f"k_{loc}"] = self.supplies[kk]
                self.used_supplies.add(kk)
                ratios.append(loc)
                criteria[q] = f"ratio ← {self.supplies[kk]}"
            else:
                free.append((loc, q))
        if len(on) >= 2 and not refs and not ratios:
            raise CriterionError(
                f"coupling '{el.name}' distributes the reference of '{y}' between {', '.join(q for _, q in on)}: "
                "no strategy supplies their criteria (give strategy=FixedRatio({branch: k_D, ...}) or a "
                "RuleBasedStrategy supplying 'ratio:<branch>' / 'reference:<branch>')")
        if len(free) > 1 or (free and ratios):
            raise CriterionError(
                f"coupling '{el.name}': no criterion for branch(es) {', '.join(q for _, q in free)} of '{y}' "
                f"(the strategy supplies {', '.join(sorted(criteria)) or 'nothing'}); give each branch a ratio, "
                "or leave exactly one branch free beside absolute references")
        if not free and not ratios:
            raise CriterionError(f"coupling '{el.name}': the strategy fixes every branch of '{y}' by an absolute "
                                 "reference; leave one branch to a ratio or free so that the sum is met")
        lines = ["rem = y_ref" + "".join(f" - {r}" for r in rest) + "".join(f" - r_{loc}" for loc in refs)]
        outputs = {}
        for loc, q in on:
            # branches of one coupling often share a local name (i_O of every chopper)
            out = f"{q.replace('.', '_')}_ref"
            spec.internals[out] = Var(vg.vars[q].unit, f"reference of branch '{q}'")
            lo, hi = self._lim(q)
            spec.params[f"lo_{loc}"] = (lo, f"lower limit of the reference of '{q}'")
            spec.params[f"hi_{loc}"] = (hi, f"upper limit of the reference of '{q}'")
            clip = f", p.lo_{loc}, p.hi_{loc})"
            body = list(lines)
            if loc in refs:
                body.append(f"return _clip(r_{loc}{clip}")
            elif loc in ratios:
                body.append("ks = " + " + ".join(f"k_{r}" for r in ratios))
                # criteria vanishing together state no preference: equal split
                body.append("if abs(ks) <= 1e-12:")
                body.append(f"    return _clip(rem / {float(len(ratios))}{clip}")
                body.append(f"return _clip(k_{loc} / ks * rem{clip}")
            else:
                body.append(f"return _clip(rem{clip}")
            spec.add(out, None, "\n    ".join(body))
            outputs[q] = f"{name}.{out}"
        blk = spec.build("inversion-distribution", el.name,
                         f"distribution of the reference of '{y}' between its branches (Σ k_D = 1)")
        b = Block(name, DISTRIBUTION, el.name, rel, [q for _, q in on], self.ref_of[y], list(spec.measured),
                  list(spec.held), list(spec.dropped), gains=criteria, element=blk)
        self._register(b, spec, outputs, y)

    def _weighting(self, x, cands):
        info = self.vg.vars[x]
        name = self._unique(f"wgt_{info.element}_{info.local}")
        spec = BlockSpec(name)
        criteria = {}
        terms = []
        missing = [f"'weight:{x}:{frm}'" for _, frm in cands if (WEIGHT, x, frm) not in self.supplies]
        if missing:
            raise CriterionError(f"variable '{x}' receives {len(cands)} references (from "
                                 f"{', '.join(str(f) for _, f in cands)}): weighting them needs the criteria "
                                 f"{', '.join(missing)}, which no strategy supplies")
        for j, (src, frm) in enumerate(cands, 1):
            key = (WEIGHT, x, frm)
            self.used_supplies.add(key)
            spec.inputs[f"y{j}"] = Var(info.unit, f"reference of '{x}' wanted by '{frm}'")
            spec.feeds[f"y{j}"] = src
            spec.inputs[f"k{j}"] = Var("-", f"weighting criterion k_W of the reference from '{frm}'")
            spec.feeds[f"k{j}"] = self.supplies[key]
            criteria[str(frm)] = f"weight ← {self.supplies[key]}"
            terms.append(j)
        ks = " + ".join(f"k{j}" for j in terms)
        num = " + ".join(f"k{j} * y{j}" for j in terms)
        out = f"{info.local}_ref"
        spec.internals[out] = Var(info.unit, f"weighted reference of '{x}'")
        spec.add(out, None, f"ks = {ks}\n    if abs(ks) < 1e-12:\n        return ({' + '.join(f'y{j}' for j in terms)})"
                            f" / {float(len(terms))}\n    return ({num}) / ks")
        blk = spec.build("inversion-weighting", info.element, f"weighting of the references of '{x}' (Σ k_W = 1)")
        b = Block(name, WEIGHTING, info.element, info.relation or info.local, [x], [s for s, _ in cands],
                  gains=criteria, element=blk)
        self.blocks.append(b)
        self.new_elements.append(blk)
        self.feeds.update({f"{name}.{k}": v for k, v in spec.feeds.items()})
        return f"{name}.{out}"

    def _register(self, b, spec, outputs, downstream):
        b.estimated = list(spec.estimated)
        self.blocks.append(b)
        self.new_elements.append(b.element)
        self.feeds.update({f"{b.name}.{k}": v for k, v in spec.feeds.items()})
        for q, src in outputs.items():
            self.cand.setdefault(q, []).append((src, downstream))
            if b.kind != CONTROLLER:
                self._enclose(q, self.loop_time.get(downstream))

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


# ----------------------------------------------------------------------------------------
def _rel_args(el, rel, vg):
    out = []
    for local in el.relation_args(rel):
        if local == "t":
            out.append(("t", "t"))
        elif local in el.groups:
            out.append((local, None))
        else:
            out.append((local, vg.alias.get(f"{el.name}.{local}", f"{el.name}.{local}")))
    return out


def _group_of(el, rel, vg, preds):
    if rel is None:
        return None
    for local in el.relation_args(rel):
        if local in el.groups:
            members = {vg.alias.get(f"{el.name}.{m}", f"{el.name}.{m}") for m in el.groups[local]}
            if set(preds) <= members:
                return local
    return None


def _warn(message: str, category: type[Warning]) -> None:
    """Warn at the caller's line, outside this package (the call of `derive_control`)."""
    import os
    import sys

    here = os.path.dirname(os.path.abspath(__file__))
    level, frame = 2, sys._getframe(1)
    while frame is not None and os.path.dirname(os.path.abspath(frame.f_code.co_filename)) == here:
        frame = frame.f_back
        level += 1
    warnings.warn(message, category, stacklevel=level)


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


def _is_number(v) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool)


def _call_expr(args, exprs):
    return ", ".join(exprs[local] for local, _ in args)


def _var_local(q):
    return q.split(".", 1)[1] if "." in q else q


def _inv_args(inv):
    import inspect
    return list(inspect.signature(inv).parameters)[1:]


def _initial(graph, q):
    el, _, local = q.partition(".")
    return float(graph.elements[el].initial_state().get(local, 0.0))


__all__ = ["derive_control", "Control", "Block", "SEPARATION", "DEFAULT_RESPONSE"]
