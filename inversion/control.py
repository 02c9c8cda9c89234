"""What `inversion.derive_control` returns: the derived blocks and the closed loop.

`Block` describes one derived control block (the rule applied, what it inverts, what
it measures, its gains); `Control` holds the tuning paths, the blocks, and the closed
graph that compiles with the plant.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

from emr import Graph

from .errors import InversionError

#: Kinds of derived blocks (the inversion rule applied).
CONTROLLER, DIRECT, DISTRIBUTION, WEIGHTING, ESTIMATOR = ("controller", "direct", "distribution", "weighting",
                                                         "estimator")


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
        Tuning inputs read through their estimator rather than measured, and variables
        not measured read from the block estimating them (an observer).
    limits : dict of str to str
        For each reference the block outputs, how it is limited (the limits given,
        and the range the chain below reaches, `inversion.rules.ranges`).
    anti_windup : str or None
        How a controller's integral is kept from winding up.
    tuning_note : str or None
        Why the automatic tuning aimed at its settling time (the graph's order of
        loops, the range the chain below reaches).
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
    limits: dict = field(default_factory=dict)
    anti_windup: str | None = None
    tuning_note: str | None = None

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
        if self.limits:
            d["limits"] = dict(self.limits)
        if self.anti_windup:
            d["anti_windup"] = self.anti_windup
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
        #: The arguments `derive_control` was called with (beside the plant), from which
        #: `inversion.control_from_json` derives the same control again.
        self.request: dict = {}
        self.plant = plant
        self.graph = graph
        self.tuning_paths = tuning_paths
        self.paths = [p.variables for p in tuning_paths]
        self.blocks = blocks
        self.objectives = objectives
        self.inputs = inputs
        self.strategy = strategy
        self.separation = separation
        #: Every variable of the closed loop at t = 0 (the holds started), as the derivation saw it.
        self.start_values: dict[str, float] = {}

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
        """The control as JSON data: ``{"paths": …, "blocks": [{"kind": …, "inverts": …}, …], "request": …}``.

        ``request`` holds the arguments of `derive_control` (registered types only, as in
        a model file), so that `inversion.control_from_json` derives the same control
        again on the plant.

        Raises
        ------
        emr.modelfile.ModelFileError
            An argument cannot be written (a callable reference or strategy factory).
        InversionError
            A rule given to `derive_control` is not registered (`inversion.rules.register_rule`).
        """
        from emr.modelfile import encode_value

        from .rules import rule_name

        request = dict(self.request)
        if request.get("rules"):
            # a rule is code: the file names it, and loading finds it registered under that name
            request["rules"] = [rule_name(r) for r in request["rules"]]
        return {"format": "emr-control", "graph": self.plant.name, "paths": [list(p) for p in self.paths],
                "objectives": dict(self.objectives),
                "blocks": [b.to_dict() for b in self.blocks],
                "strategy": None if self.strategy is None else self.strategy.name,
                "separation": self.separation,
                "request": encode_value(request, "request")}

    def _repr_html_(self) -> str:
        from emr.display import html_table

        rows = [[b.kind, b.name, f"{b.inverts}.{b.relation}" if b.inverts else b.relation,
                 ", ".join(b.reference_of), ", ".join(f"{k}={v:.4g}" if isinstance(v, float) else f"{k}={v}"
                                                     for k, v in b.gains.items())] for b in self.blocks]
        paths = "; ".join(" → ".join(p) for p in self.paths)
        return html_table(["kind", "block", "inverts", "gives", "gains / criteria"], rows,
                          caption=f"inversion-based control of '{self.plant.name}': {paths}")

    def describe(self) -> str:
        """The tuning paths, element by element, and what each element became."""
        lines = [f"inversion-based control of '{self.plant.name}'"]
        for k, p in enumerate(self.tuning_paths, 1):
            lines.append(f"path {k}: {p}  ({p.integrations} accumulation(s))")
            if p.why:
                lines.append(f"      why: {p.why}")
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
                if b.tuning_note:
                    lines.append(f"      tuning: {b.tuning_note}")
                if b.anti_windup:
                    lines.append(f"      anti-windup: {b.anti_windup}")
            for q, how in b.limits.items():
                if how != "unlimited":
                    lines.append(f"      {q}_ref limited to {how}")
            if b.kind in (DISTRIBUTION, WEIGHTING) and b.gains:
                lines.append("      criteria: " + ", ".join(f"{k} ← {v}" for k, v in b.gains.items()))
            if b.measured:
                held = f"; held one step: {', '.join(b.held)}" if b.held else ""
                lines.append(f"      measures {', '.join(b.measured)}{held}")
            if b.estimated:
                lines.append(f"      reads the estimate of {', '.join(b.estimated)} (not the control output or "
                             "the variable itself)")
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


__all__ = ["Block", "Control", "CONTROLLER", "DIRECT", "DISTRIBUTION", "WEIGHTING", "ESTIMATOR"]
