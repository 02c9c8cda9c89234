"""Resolution of conflicts of association by the permutation and merging rules.

Two accumulations tied rigidly (directly, or through conversions of constant ratio
and parallel couplings) cannot both be integral.  The upstream one is *permuted*
across the tie — a storage coefficient :math:`c_A` seen through a ratio
:math:`x_A = k\\,x_B` becomes :math:`c_A k^2` on the other side, which keeps its
stored energy :math:`\\tfrac12 c_A x_A^2` — and *merged* into the downstream one:

.. math:: c_{eq} = c_B + c_A k^2, \\qquad d_{eq} = d_B + d_A k^2

(two capacitors in parallel: :math:`C_1 + C_2`; a shaft inertia through gearbox and
wheel: :math:`m + J k^2`).  The same scaling holds for the damping coefficient
(series resistance, viscous friction), whose dissipated power :math:`d\\,x^2` is kept.
"""
from __future__ import annotations

from dataclasses import dataclass

from .check import CONFLICT, DOUBLE, Problem, association_conflict, conflict_fix, merge_obstacle, merge_roles
from .errors import CausalityError
from .registry import register


@register
@dataclass(frozen=True)
class Merge:
    """One application of the rules: ``removed`` permuted and merged into ``kept``."""

    kept: str
    removed: str
    chain: tuple[str, ...]
    gain: float
    coefficient: str
    before: float
    added: float
    damping_added: float

    @property
    def after(self) -> float:
        """Equivalent coefficient of the kept element."""
        return self.before + self.added

    def __str__(self) -> str:
        return (f"merged '{self.removed}' into '{self.kept}' through {' – '.join(self.chain)}: "
                f"{self.coefficient} = {self.before:g} + {self.added / self.gain ** 2:g}·{self.gain:g}² "
                f"= {self.after:g}")


def resolve_conflicts(graph):
    """Return ``(new_graph, merges)`` with every conflict of association resolved.

    Parameters
    ----------
    graph : Graph
        The graph; it is not modified.

    Returns
    -------
    Graph, list of Merge
        The equivalent graph and what was merged.  The kept element keeps its own
        initial state: the tie makes the removed one's redundant.

    Raises
    ------
    CausalityError
        A conflict whose accumulations declare no ``coefficient``, or whose tie has no
        constant ratio (a conversion without ``tie_gain``); and a link both of whose sides
        impose the same variable with no accumulation tied on each side (a voltage source
        straight onto a capacitor), which no merging resolves: the message names the
        elements, says what it merged before, and how to fix the link.  Raised rather than
        warned: the graph returned would fail its check anyway, further from the cause.
    """
    g = graph.copy()
    merges: list[Merge] = []
    for _ in range(len(g.elements)):
        found = None
        for ln in g.links:
            if ln.up.spec.imposes == ln.down.spec.imposes:
                found = association_conflict(g, ln)
                if found:
                    break
        if not found:
            left = [p for p in g.problems() if p.kind == DOUBLE]
            if left:
                done = f" (after {'; '.join(map(str, merges))})" if merges else ""
                raise CausalityError(g.name, [Problem(
                    p.kind, f"Graph.resolve_conflicts() merges tied accumulations only and cannot resolve "
                    f"this{done}: {p.message}", p.elements, p.ports, p.variables) for p in left])
            return g, merges
        up, down = found
        merges.append(_merge(g, up, down))
    problems = [p for p in g.problems() if p.kind == CONFLICT]
    raise CausalityError(g.name, problems)


def _merge(g, up, down) -> Merge:
    chain = tuple(list(reversed(up.chain)) + down.chain)
    obstacle = merge_obstacle(g, up, down)
    if obstacle is not None:
        domain = up.port.spec.domain
        kind = up.port.spec.imposes
        raise CausalityError(g.name, [Problem(
            CONFLICT, f"{obstacle}: {conflict_fix(g, up, down, kind, domain).split(': ', 1)[1]}",
            [up.element, down.element])])
    rem, keep = merge_roles(up, down)
    a, b = g.element(rem.element), g.element(keep.element)
    # the link variable is y = g_A x_A = g_B x_B, so x_A = k x_B
    k = keep.gain / rem.gain
    ca = getattr(a.params, a.coefficient)
    cb = getattr(b.params, b.coefficient)
    da = getattr(a.params, a.damping) if a.damping else 0.0
    changes = {b.coefficient: cb + ca * k * k}
    if da:
        changes[b.damping] = getattr(b.params, b.damping) + da * k * k
    new_b = b.with_params(**changes)
    # A's other port: its neighbour joins the chain where A stood
    chain_link = g.link_of(rem.port)
    other_port = next(n for n in a.ports if n != rem.port.name)
    other_link = g.link_of(a.port(other_port))
    chain_end = chain_link.down if chain_link.up.element is a else chain_link.up
    neighbour = None
    if other_link is not None:
        neighbour = other_link.down if other_link.up.element is a else other_link.up
    g.remove(a.name)
    g.replace(b.name, new_b)
    if chain_end.element is b:
        chain_end = new_b.port(chain_end.name)
    if neighbour is not None:
        g.connect(neighbour, chain_end)
    return Merge(b.name, a.name, chain, k, b.coefficient, cb, ca * k * k, da * k * k)
