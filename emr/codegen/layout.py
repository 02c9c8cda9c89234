"""Where every quantity of a compiled graph lives: the state vector, the values, the log.

`layout_of` fixes, for a checked graph, the order of the states (``x[0:nx]``), of the
energy audit integrals after them (``x[nx:]``), of the values (``v``: inputs, algebraic
variables in causal order, discrete states), of the inputs (their tables) and of the
sampled blocks.  A logged row is ``[t, x..., v...]``.  The program (`emr.codegen.program`)
and the code that runs it (`emr.simulation`) read positions only from here.
"""
from __future__ import annotations

from dataclasses import dataclass, field

from ..variables import AUDIT


@dataclass
class Layout:
    """Where every quantity lives in the flat arrays."""

    states: list[str]                 # x[0:nx]
    # x[nx:]: (kind, owner, what), kind "link" (owner the link's name, ``str(link)``),
    # "loss" or "supplied" (owner the element's name)
    audit: list[tuple[str, str, str]]
    values: list[str]                 # v[:]
    inputs: list[str]                 # external inputs, in table order
    discrete_blocks: list[tuple[str, float]]  # (element, sample_time)
    alias: dict[str, str] = field(default_factory=dict)

    @property
    def nx(self) -> int:
        """Number of states (the audit integrals not counted)."""
        return len(self.states)

    @property
    def n_total(self) -> int:
        """Length of the state vector: the states, then the audit integrals."""
        return len(self.states) + len(self.audit)

    def column(self, canonical: str) -> int:
        """Column of a canonical variable in a log row ``[t, x..., v...]``."""
        if canonical == "t":
            return 0
        if canonical in self._sidx:
            return 1 + self._sidx[canonical]
        return 1 + self.n_total + self._vidx[canonical]

    def is_state(self, canonical: str) -> bool:
        """Whether ``canonical`` is a state (in ``x``)."""
        return canonical in self._sidx

    def has_value(self, canonical: str) -> bool:
        """Whether ``canonical`` is a value (in ``v``)."""
        return canonical in self._vidx

    def state_index(self, canonical: str) -> int:
        """Index of state ``canonical`` in ``x``."""
        return self._sidx[canonical]

    def value_index(self, canonical: str) -> int:
        """Index of value ``canonical`` in ``v``."""
        return self._vidx[canonical]

    def __post_init__(self):
        self._sidx = {q: i for i, q in enumerate(self.states)}
        self._vidx = {q: i for i, q in enumerate(self.values)}


def layout_of(graph, vg, audit: bool = True) -> tuple[Layout, list[str]]:
    """The layout of checked ``graph`` with variable graph ``vg``.

    Returns
    -------
    layout : Layout
        Where each quantity lives.
    order : list of str
        The algebraic (and audit) variables in causal order, as they are computed; without
        ``audit``, only the audit variables an input of another relation reads are kept.
    """
    elements = list(graph.elements.values())
    states = vg.states()
    inputs = vg.inputs()
    # the audit's variables are values like the others (logged, fed); compiled without
    # the audit, only those an input reads are kept
    order = [q for q in vg.order(audit=True) if audit or vg.vars[q].role != AUDIT or vg.dag.out_degree(q)]
    discretes = vg.discretes()
    values = inputs + order + discretes
    audit_rows: list[tuple[str, str, str]] = []
    if audit:
        for ln in graph.links:
            audit_rows.append(("link", str(ln), "power"))
        for el in elements:
            for rel in ("loss", "supplied"):
                if rel in el.relations:
                    audit_rows.append((rel, el.name, rel))
    blocks = [(el.name, float(getattr(el, "sample_time", 0.0))) for el in elements if el.discrete]
    return Layout(states, audit_rows, values, inputs, blocks, dict(vg.alias)), order


__all__ = ["Layout", "layout_of"]
