"""The control being assembled while the rules walk the tuning paths.

An `Assembly` is the one mutable object of a derivation: each inversion rule
(`inversion.rules`) reads the resolved inputs (a frozen `inversion.resolve.Derivation`)
and adds its block here — the `inversion.control.Block` describing it, the
`emr.ControlBlock` element, the feeds of its inputs, and the references it computes,
offered to the variables upstream.  The attributes are declared, and the rules change
them only through the methods below or by adding to the mappings.

Examples
--------
>>> from emr.examples import ev_demo
>>> asm = Assembly.for_graph(ev_demo())
>>> asm.unique("ref"), asm.unique("ref"), asm.unique("chop")
('ref', 'ref_2', 'chop_2')
>>> asm.offer("chassis.v", "ref.v")
>>> asm.merge("chassis.v")
'ref.v'
"""
from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

from emr import Graph

from .control import CONTROLLER, Block
from .errors import InversionError


@dataclass
class Assembly:
    """Blocks, feeds and references of the control being derived.

    Attributes
    ----------
    names : set of str
        Element names taken (the plant's and the blocks' so far).
    blocks : list of Block
        Derived blocks, in the order built (outer loops first).
    elements : list of emr.ControlBlock
        Elements to add to the closed graph (the reference block, then every block).
    feeds : dict of str to str
        ``{block input: variable or block output}`` to feed in the closed graph.
    candidates : dict of str to list of (str, str or None)
        Canonical variable → the references offered for it: (qualified block output,
        the variable downstream whose inversion computed it; None for an objective).
    references : dict of str to str
        Canonical variable → the qualified output giving its reference (one candidate,
        or the output of the weighting of several).
    loop_time : dict of str to (float, str)
        Canonical variable → (settling time [s], block) of the fastest loop its
        reference is computed inside.
    run_inputs : dict
        Run-time inputs (``{"ref.v": (times, values)}``) of the closed loop.
    estimators : dict of str to str or None
        Tuning input → qualified output of its estimator (None: it has none).
    estimates : dict of str to str
        Canonical variable not measured → the qualified output (or state) of the block
        estimating it (an observer a rule added, `derive_control(rules=...)`): the blocks
        read it there instead of its nominal value (`inversion.rules.reading.wire`).
    used_supplies : set of tuple
        Strategy supplies (keys of `Derivation.supplies`) some block reads.
    objective_sources : dict of str to str
        Canonical objective → the reference input or strategy output giving its reference.
    objective_rates : dict of str to str
        Canonical objective → the input giving the rate of its reference.
    rate_how : dict of str to str
        Canonical objective → how the rate of its reference is derived (when known here).
    carried : frozenset of str
        Path variables whose inverting block computes the range reachable from below
        (`inversion.rules.ranges`).
    ranges : dict of str to (str, str)
        Canonical variable → the two qualified outputs giving the ends of its range.
    range_feeds : list of (str, str, int)
        (block input, variable, end): range inputs to feed once every block is built.
    """

    names: set[str] = field(default_factory=set)
    blocks: list[Block] = field(default_factory=list)
    elements: list[Any] = field(default_factory=list)
    feeds: dict[str, str] = field(default_factory=dict)
    candidates: dict[str, list[tuple[str, str | None]]] = field(default_factory=dict)
    references: dict[str, str] = field(default_factory=dict)
    loop_time: dict[str, tuple[float, str]] = field(default_factory=dict)
    run_inputs: dict[str, Any] = field(default_factory=dict)
    estimators: dict[str, str | None] = field(default_factory=dict)
    estimates: dict[str, str] = field(default_factory=dict)
    used_supplies: set[tuple] = field(default_factory=set)
    objective_sources: dict[str, str] = field(default_factory=dict)
    objective_rates: dict[str, str] = field(default_factory=dict)
    rate_how: dict[str, str] = field(default_factory=dict)
    carried: frozenset[str] = frozenset()
    ranges: dict[str, tuple[str, str]] = field(default_factory=dict)
    range_feeds: list[tuple[str, str, int]] = field(default_factory=list)

    @classmethod
    def for_graph(cls, graph: Graph) -> Assembly:
        """An empty assembly for ``graph`` (its element names taken)."""
        return cls(names=set(graph.elements))

    def unique(self, base: str) -> str:
        """``base``, or ``base_2``, ``base_3``…, the first name not taken; it is taken."""
        name = base
        k = 2
        while name in self.names:
            name = f"{base}_{k}"
            k += 1
        self.names.add(name)
        return name

    def add(self, block: Block, feeds: dict[str, str]) -> None:
        """Add ``block`` and its element; ``feeds`` are ``{input local: source}`` of the element."""
        self.blocks.append(block)
        self.elements.append(block.element)
        self.feeds.update({f"{block.name}.{k}": v for k, v in feeds.items()})

    def register(self, block: Block, spec, outputs: dict[str, str], downstream: str) -> None:
        """Add ``block`` built from ``spec`` and offer its ``outputs`` upstream.

        Parameters
        ----------
        block : Block
            The block (``block.estimated`` is set from ``spec``).
        spec : BlockSpec
            What it was made of (its feeds and the tuning inputs it reads the estimate of).
        outputs : dict of str to str
            Canonical variable → qualified output giving its reference.
        downstream : str
            The variable whose reference the block inverted.  The loop it lies inside
            encloses the outputs, except for a controller (which starts a loop of its own).
        """
        block.estimated = list(spec.estimated)
        self.add(block, spec.feeds)
        for q, src in outputs.items():
            self.offer(q, src, downstream)
            if block.kind != CONTROLLER:
                self.enclose(q, self.loop_time.get(downstream))

    def offer(self, q: str, source: str, downstream: str | None = None) -> None:
        """Offer ``source`` as a reference of ``q`` (computed for ``downstream``)."""
        self.candidates.setdefault(q, []).append((source, downstream))

    def merge(self, q: str, weighting: Callable[[str, list], str] | None = None) -> str:
        """Set and return the reference of ``q``: its one candidate, or ``weighting(q, candidates)``."""
        cands = self.candidates.get(q, [])
        if not cands:
            raise InversionError(f"no reference reaches '{q}'")
        if len(cands) > 1 and weighting is None:
            raise InversionError(f"'{q}' receives {len(cands)} references and nothing weights them")
        self.references[q] = cands[0][0] if len(cands) == 1 else weighting(q, cands)
        return self.references[q]

    def enclose(self, q: str, loop: tuple[float, str] | None) -> None:
        """Record that the reference of ``q`` is computed inside ``loop`` = (settling time, block)."""
        if loop is None:
            return
        old = self.loop_time.get(q)
        if old is None or loop[0] < old[0]:
            self.loop_time[q] = loop


__all__ = ["Assembly"]
