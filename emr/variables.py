"""The variable graph: the single source of truth read by check, inversion, compile and drawing.

Every variable of every element gets a *canonical* qualified name ``element.local``.
A variable an element receives on a link is an alias of the one the other side
imposes; an input fed by a signal is an alias of the variable it reads.  The
relations of the elements become edges ``argument → output`` of a networkx
``DiGraph`` whose nodes are canonical names; a state's derivative is the node
``d:element.state`` and a discrete update ``next:element.z``; a relation of several
outputs (`emr.computes`) is an edge from each of its arguments to each of its outputs,
and each output's `VarInfo` names the relation and its position in the result.  States, inputs,
discrete states and time are roots: integration (or sampling) breaks every cycle
through them, so a cycle left among algebraic nodes is an algebraic loop.

The relations of the energy audit are variables too: ``bat.loss`` (power dissipated
[W]), ``bat.supplied`` (power drawn from a source's reservoir [W]) and ``bat.stored``
(energy stored [J]), of role ``audit``.  They are algebraic (computed in causal order,
logged, fed to inputs: ``g.feed("heat.P", "bat.loss")``), but a role of their own keeps
them apart from the variables of the power chain: no inversion walks through them
(``algebraic`` below lists only the chain's).
"""
from __future__ import annotations

from dataclasses import dataclass, field

import networkx as nx

from .elements import AUDIT_RELATIONS
from .forms import resolve
from .ports import EFFORT, Var
from .relations import producers

STATE = "state"
ALGEBRAIC = "algebraic"
INPUT = "input"
DISCRETE = "discrete"
TIME = "t"
#: role of the variables of the energy audit (``element.loss``, ``.supplied``, ``.stored``)
AUDIT = "audit"
#: declaration of each audit variable (unit, description of element ``{name}``)
AUDIT_VARS = {
    "loss": Var("W", "power dissipated by '{name}' (its loss relation)"),
    "supplied": Var("W", "power drawn from the reservoir of '{name}' (its supplied relation)"),
    "stored": Var("J", "energy stored in '{name}' (its stored relation)"),
}


@dataclass
class VarInfo:
    """A canonical variable: who owns it, what it is, which relation computes it."""

    name: str
    element: str
    local: str
    role: str
    unit: str
    description: str = ""
    relation: str | None = None  # name of the element relation that computes it
    args: list[str] = field(default_factory=list)  # canonical names of that relation's inputs
    #: index of the variable in the tuple of a relation of several outputs (`emr.computes`);
    #: None for a relation of one
    position: int | None = None


class VariableGraph:
    """Canonical variables, aliases and dependencies of a graph.

    Parameters
    ----------
    graph : Graph
        The EMR graph (need not be valid: problems are left for `emr.check` to report).

    Attributes
    ----------
    vars : dict of str to VarInfo
        Canonical variables.
    alias : dict of str to str
        Every qualified name (canonical or not) to its canonical name.
    dag : networkx.DiGraph
        Dependencies between canonical names (plus ``d:`` and ``next:`` nodes).
    unresolved : list of tuple
        ``(qualified name, reason)`` for received variables with no producer.
    forms : dict of str to str
        Causal form chosen for each element that has several (``{"chop": "mirrored"}``,
        see `emr.forms`); each node of ``dag`` carries its element's form as ``form``.
    """

    def __init__(self, graph):
        self.graph = graph
        self.forms: dict[str, str] = resolve(graph)
        self.vars: dict[str, VarInfo] = {}
        self.alias: dict[str, str] = {"t": "t"}
        self.unresolved: list[tuple[str, str]] = []
        self.dag = nx.DiGraph()
        self._declare()
        self._link()
        self._edges()

    # canonical variables owned by each element
    def _declare(self):
        for el in self.graph.elements.values():
            declared = el.variables()
            imposed = {port.imposed for port in el.ports.values()}
            produced = producers(el.relations)[0]
            for local in el.states:
                self._add(el, local, STATE, declared[local])
            for local in el.discrete:
                self._add(el, local, DISCRETE, declared[local], *produced.get(f"next_{local}", (None, None)))
            for local in el.inputs:
                self._add(el, local, INPUT, declared[local])
            for local in list(el.internals) + sorted(imposed - set(el.states)):
                self._add(el, local, ALGEBRAIC, declared[local], *produced.get(local, (None, None)))
            for rel in AUDIT_RELATIONS:
                # a variable of the element's own of that name keeps it (it is not its audit)
                if rel in el.relations and rel not in declared:
                    var = AUDIT_VARS[rel]
                    self._add(el, rel, AUDIT, Var(var.unit, var.description.format(name=el.name)), relation=rel)

    def _add(self, el, local, role, var, relation=None, position=None):
        q = f"{el.name}.{local}"
        self.vars[q] = VarInfo(q, el.name, local, role, var.unit, var.description, relation, position=position)
        self.alias[q] = q

    # received variables alias the imposed ones across links; fed inputs alias their source
    def _link(self):
        for ln in self.graph.links:
            for me, other in ((ln.up, ln.down), (ln.down, ln.up)):
                rec = f"{me.element.name}.{me.spec.received}"
                # the other side imposes the same kind of variable it receives on its side
                want = me.spec.received
                other_imposes = other.spec.imposed
                other_kind = other.spec.imposes
                my_kind = EFFORT if want == me.spec.effort else "flow"
                if other_kind == my_kind:
                    self.alias[rec] = f"{other.element.name}.{other_imposes}"
                else:
                    self.unresolved.append((rec, f"no side of link {ln} imposes it"))
        for el in self.graph.elements.values():
            for port_name, port in el.ports.items():
                rec = f"{el.name}.{port.received}"
                if rec not in self.alias and not any(r == rec for r, _ in self.unresolved):
                    self.unresolved.append((rec, f"port '{el.name}.{port_name}' is not linked"))
        for target, source in self.graph.feeds.items():
            if target in self.vars:
                self.vars[target].role = "fed"
                self.alias[target] = source
        # resolve alias chains (an input fed by a received variable, ...)
        for q in list(self.alias):
            self.alias[q] = self._follow(q)

    def _follow(self, q):
        seen = set()
        while q in self.alias and self.alias[q] != q and q not in seen:
            seen.add(q)
            q = self.alias[q]
        return q

    def canonical(self, qualified: str) -> str:
        """Canonical name of any qualified variable name; KeyError names unknown ones."""
        if qualified in self.alias:
            return self.alias[qualified]
        raise KeyError(f"'{qualified}' is no variable of graph '{self.graph.name}'")

    def _edges(self):
        dag = self.dag
        dag.add_node("t")
        for q, info in self.vars.items():
            if info.role != "fed":
                dag.add_node(q, role=info.role, form=self.graph.elements[info.element].form)
        for el in self.graph.elements.values():
            for rel in el.relations:
                args = el.relation_args(rel)
                srcs = []
                for a in args:
                    for local in el.groups.get(a, (a,)):
                        srcs.append("t" if local == "t" else self.alias.get(f"{el.name}.{local}", f"{el.name}.{local}"))
                if rel.startswith("inv__"):
                    continue
                # a relation of several outputs is an edge from each argument to each output
                for key in el.relation_outputs(rel):
                    if key.startswith("d_"):
                        node = f"d:{el.name}.{key[2:]}"
                    elif key.startswith("next_"):
                        node = f"next:{el.name}.{key[5:]}"
                    else:
                        node = f"{el.name}.{key}"
                        if node in self.vars:
                            self.vars[node].args = srcs
                    dag.add_node(node)
                    for s in srcs:
                        dag.add_edge(s, node, element=el.name, relation=rel)

    # --- queries used by check, compile and inversion ----------------------------------
    def algebraic(self) -> list[str]:
        """Canonical algebraic variables."""
        return [q for q, v in self.vars.items() if v.role == ALGEBRAIC]

    def audit(self) -> list[str]:
        """Canonical variables of the energy audit (``element.loss``, ``.supplied``, ``.stored``)."""
        return [q for q, v in self.vars.items() if v.role == AUDIT]

    def states(self) -> list[str]:
        """Canonical continuous states, in element order."""
        return [q for q, v in self.vars.items() if v.role == STATE]

    def discretes(self) -> list[str]:
        """Canonical discrete states."""
        return [q for q, v in self.vars.items() if v.role == DISCRETE]

    def inputs(self) -> list[str]:
        """Inputs not fed by any signal: they take run-time values."""
        return [q for q, v in self.vars.items() if v.role == INPUT]

    def algebraic_loops(self) -> list[list[str]]:
        """One cycle for each strongly connected set of algebraic variables (audit ones included)."""
        alg = set(self.algebraic()) | set(self.audit())
        sub = self.dag.subgraph(alg)
        loops = []
        for comp in nx.strongly_connected_components(sub):
            if len(comp) > 1 or sub.has_edge(next(iter(comp)), next(iter(comp))):
                cyc = nx.find_cycle(sub.subgraph(comp))
                loops.append([u for u, _ in cyc] + [cyc[0][0]])
        return loops

    def order(self, audit: bool = False) -> list[str]:
        """Algebraic variables in causal (topological) order; raises on a loop.

        With ``audit``, the audit's variables too, each after what it reads and before
        what reads it (the order the compiled loop evaluates them in).
        """
        alg = set(self.algebraic()) | (set(self.audit()) if audit else set())
        sub = self.dag.subgraph(alg)
        return [q for gen in nx.topological_generations(sub) for q in sorted(gen)]

    def upstream(self, node: str) -> set[str]:
        """Every node ``node`` depends on."""
        return nx.ancestors(self.dag, node)
