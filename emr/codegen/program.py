"""The program of a graph: the ordered statements of its evaluation, updates and step methods.

`build_program` turns a checked graph and its `Layout` into a `Program`: four functions
(five with the linearly implicit Euler step) made of the nodes of `emr.codegen.nodes`,
written in no language.

* ``_eval`` — one evaluation of the graph at ``(t, x)``: the states and the discrete
  states loaded into local scalars, each input read off its table, every algebraic
  variable in causal order, every derivative, then the powers integrated by the energy
  audit; the values are stored into ``v`` at its end (for logging).
* ``_update`` — the new values of the discrete states of the sampled blocks due.
* ``_jacobian`` (``"linear-implicit-euler"`` only) — :math:`(I - \\Delta t\\,J)^{-1}` by
  forward differences of ``_eval_step``, a copy of ``_eval`` the runner defines.
* ``_loop`` — the whole fixed-step time loop of the method, logging included: the
  statements of the evaluation appear in it once (not a call), a sampled update is
  pasted after it with Euler, and RK4 runs its four stages through one loop.

The statements are those measured in ``docs/codegen.md``: the order of every operation
is fixed here, so that each emitter (`emr.codegen.python`) computes the same numbers.
"""
from __future__ import annotations

from dataclasses import dataclass

from .layout import Layout
from .nodes import (Assign, BoolOp, Call, Comment, Compare, Const, Do, For, Function, If, InvertMatrix,
                    Loop, Name, Neg, NewMatrix, Not, Param, Return, Row, Tuple, Update, add, assign, call,
                    cmp, div, item, mod, mul, sub)
from ..variables import AUDIT

#: Fixed-step methods whose sampled blocks update at the end of the previous step (see
#: `loop_function`): one evaluation a step.
SAMPLED_AT_END = ("euler", "linear-implicit-euler")
#: Steps between two evaluations of the Jacobian of the linearly implicit Euler step.
JACOBIAN_EVERY = 10
#: Relative finite-difference increment of the Jacobian's columns (about √ε of float64).
JAC_REL_STEP = 1.5e-8
#: RK4 tableau, as one loop over the stages reads it: stage times c, increments a of the
#: next stage's state, weights b (×6).
RK_TABLES = {"RK_C": (0.0, 0.5, 0.5, 1.0), "RK_A": (0.5, 0.5, 1.0, 0.0), "RK_B": (1.0, 2.0, 2.0, 1.0)}

# --- the arguments, named for a reader of a traceback ------------------------------------
T = Param("t", "time [s]")
X = Param("x", "state vector: the states, then the energy audit integrals")
V = Param("v", "values: inputs, algebraic variables in causal order, discrete states")
DX = Param("dx", "derivatives of x, written by the evaluation")
PARAMS = Param("params", "the parameter tuples of the elements, in graph order")
INPUTS = [Param("input_times", "sample times of every input table, concatenated"),
          Param("input_values", "sample values of every input table, concatenated"),
          Param("input_offsets", "index of each table's first sample in input_times"),
          Param("input_counts", "number of samples of each table"),
          Param("input_cursors", "each table's current piece, moved by _segment (written)")]
DUE = Param("due", "for each sampled block, whether it updates at this step")
DT = Param("dt", "the step [s]")
WORK = Param("work", "scratch rows: 0, 1 the RK4 stage sums, 2 the implicit increment, 3-5 the Jacobian's")
STEP_MATRIX = Param("step_matrix", "(I - dt J)^-1 of the linearly implicit Euler step (written)")
LOOP_PARAMS = [Param("k_start", "first step of this call"), Param("k_end", "step this call stops at"),
               Param("last_call", "1 when k_end is the end of the run: the row at k_end is logged"),
               DT, Param("t0", "time of step 0 [s]"), X, V, DX, WORK, PARAMS, *INPUTS,
               Param("sample_steps", "each sampled block's period, in steps"), DUE,
               Param("log", "rows [t, x..., v...] logged (written)"),
               Param("log_every", "steps between two logged rows"),
               Param("log_row", "the next row of log to write")]
INPUT_ARGS = tuple(Name(p.name) for p in INPUTS)


@dataclass
class Program:
    """The generated program of a graph, in no language.

    Attributes
    ----------
    functions : list of Function
        ``_eval``, ``_update``, ``_jacobian`` (linearly implicit Euler only), ``_loop``.
    layout : Layout
        Where each quantity lives.
    relations : dict of str to callable
        The global names the functions call, mapped to element relations.
    params : tuple
        The parameter tuples, in the order ``params[k]`` reads them.
    tables : dict of str to tuple
        Constant tables the functions read by name (the RK4 tableau).
    method : str
        The step method of ``_loop``.
    """

    functions: list
    layout: Layout
    relations: dict
    params: tuple
    tables: dict
    method: str


def relation_name(element: str, relation: str) -> str:
    """The global name the program calls relation ``relation`` of element ``element`` by."""
    return f"R_{element}__{relation}"


def pairwise_sum(terms: list):
    """A balanced sum of expressions: its dependency chain is log2(n) additions long, not n."""
    if not terms:
        return Const(0.0)
    while len(terms) > 1:
        terms = [add(terms[i], terms[i + 1]) if i + 1 < len(terms) else terms[i]
                 for i in range(0, len(terms), 2)]
    return terms[0]


class _Builder:
    """Statements of one graph: the pieces ``_eval``, ``_update`` and ``_loop`` share."""

    def __init__(self, graph, vg, layout: Layout, order: list[str]):
        self.graph, self.vg, self.layout = graph, vg, layout
        self.elements = list(graph.elements.values())
        self.pindex = {el.name: k for k, el in enumerate(self.elements)}
        self.relations: dict[str, object] = {}
        self.order = order

    def ref(self, canonical: str) -> Name:
        # inside an evaluation every state and value is a local scalar: stores to the dx
        # and v arrays may alias the x array for LLVM, so array operands would be
        # reloaded after each store
        if canonical == "t":
            return Name("t")
        if self.layout.is_state(canonical):
            return Name(f"x_{self.layout.state_index(canonical)}")
        return Name(f"v_{self.layout.value_index(canonical)}")

    def note(self, q: str, what: str = "") -> str:
        # the comment of a statement: the variable it computes, its unit and meaning
        info = self.vg.vars.get(q)
        unit = info.unit if info is not None else "-"
        desc = " ".join((info.description or "").split()) if info is not None else ""
        return f"{what}{q} [{unit}]" + (f" {desc}" if desc else "")

    def call(self, el, rel: str) -> Call:
        gname = relation_name(el.name, rel)
        self.relations[gname] = el.relations[rel]
        args = [Name(f"p{self.pindex[el.name]}")]
        for a in el.relation_args(rel):
            if a == "t":
                args.append(Name("t"))
            elif a in el.groups:
                args.append(Tuple(tuple(self.ref(self.vg.alias.get(f"{el.name}.{loc}", f"{el.name}.{loc}"))
                                        for loc in el.groups[a])))
            else:
                args.append(self.ref(self.vg.alias[f"{el.name}.{a}"]))
        return Call(gname, tuple(args))

    def multi(self, el, rel: str, target) -> Assign:
        """One call of relation ``rel`` of several outputs, bound to ``target(q)`` of each output ``q``."""
        keys = el.relation_outputs(rel)
        qs = [f"{el.name}.{k[5:] if k.startswith('next_') else k}" for k in keys]
        units = [self.vg.vars[q].unit if q in self.vg.vars else "-" for q in qs]
        return Assign(tuple(Name(target(q)) for q in qs), self.call(el, rel),
                      f"{el.name}.{rel} gives " + ", ".join(
                          f"{'next ' if k.startswith('next_') else ''}{q} [{u}]" for k, q, u in zip(keys, qs, units)))

    def unpack(self, ks) -> list:
        return [assign(f"p{k}", item(PARAMS.name, k)) for k in ks]

    def segment(self, k: int) -> Assign:
        # the piece of table k holding t, in five locals (lo, hi, ta, a, s: inputs.segment)
        return Assign(tuple(Name(f"{n}{k}") for n in ("lo", "hi", "ta", "a", "s")),
                      Call("_segment", (Name("input_times"), Name("input_values"), item("input_offsets", k),
                                        item("input_counts", k), Name("input_cursors"), Const(k), Name("t"))))

    def input_value(self, k: int, q: str) -> Assign:
        return assign(f"v_{self.layout.value_index(q)}", add(f"a{k}", mul(sub("t", f"ta{k}"), f"s{k}")),
                      self.note(q, "input "))

    def build(self):
        lay, vg, graph = self.layout, self.vg, self.graph
        self.used = sorted({self.pindex[el.name] for el in self.elements})
        discretes = vg.discretes()
        loads = [assign(f"x_{i}", item("x", i), self.note(q)) for i, q in enumerate(lay.states)]
        # discrete states keep their value between samples: read them from v
        loads += [assign(f"v_{lay.value_index(q)}", item("v", lay.value_index(q)), self.note(q)) for q in discretes]
        # in the loop, each input's current piece of table lives in five local scalars,
        # looked up again only when t leaves it; an interpolation inlined at every step
        # cost the FCHEV 40 ns of its 230
        self.segments = [self.segment(k) for k in range(len(lay.inputs))]
        loop_loads = list(loads)
        for k, q in enumerate(lay.inputs):
            loads += [self.segment(k), self.input_value(k, q)]
            inside = Compare(Name(f"lo{k}"), (("<=", Name("t")), ("<", Name(f"hi{k}"))))
            loop_loads += [If(Not(inside), [self.segment(k)]), self.input_value(k, q)]
        # a relation of the parameters alone is a constant of the run: the loop computes
        # it once, before its first step
        consts, algebraic, const_ps = [], [], set()
        done = set()
        for q in self.order:
            info = vg.vars[q]
            el = graph.elements[info.element]
            if info.position is None:
                stmt = assign(f"v_{lay.value_index(q)}", self.call(el, info.relation), self.note(q))
            elif (el.name, info.relation) in done:
                continue
            else:
                # a relation of several outputs: one call where its first output falls in
                # the causal order (every output reads the same arguments), bound to all
                done.add((el.name, info.relation))
                stmt = self.multi(el, info.relation, lambda q: f"v_{lay.value_index(q)}")
            if el.relation_args(info.relation):
                algebraic.append(stmt)
            else:
                consts.append(stmt)
                const_ps.add(self.pindex[el.name])
        # before the time loop, only the parameter tuples the constants read are unpacked
        self.hoisted = self.unpack(sorted(const_ps)) + consts
        derivs = []
        for i, q in enumerate(lay.states):
            info = vg.vars[q]
            el = graph.elements[info.element]
            unit = info.unit if "/" not in info.unit else f"({info.unit})"
            derivs.append(Assign((item("dx", i),), self.call(el, "d_" + info.local), f"d/dt of {q} [{unit}/s]"))
        nx = lay.nx
        links = {str(ln): ln for ln in graph.links}
        for m, (kind, owner, _) in enumerate(lay.audit):
            if kind == "link":
                ln = links[owner]
                e = vg.alias[f"{ln.up.element.name}.{ln.up.spec.effort}"]
                f = vg.alias[f"{ln.up.element.name}.{ln.up.spec.flow}"]
                derivs.append(Assign((item("dx", nx + m),), mul(self.ref(e), self.ref(f)),
                                     f"power of link {owner} [W]"))
            else:
                q = f"{owner}.{kind}"
                # the power is a value already computed in causal order: read it, not
                # again (an element whose own variable bears the name keeps the call)
                src = (self.ref(q) if lay.has_value(q) and vg.vars[q].role == AUDIT
                       else self.call(graph.elements[owner], kind))
                derivs.append(Assign((item("dx", nx + m),), src, f"{kind} power of {owner} [W]"))
        dset = set(discretes)
        self.stores = [assign(item("v", j), f"v_{j}") for j, q in enumerate(lay.values) if q not in dset]
        self.eval_body = self.unpack(self.used) + loads + consts + algebraic + derivs + self.stores
        # in the loop the values stay local scalars: they are written to v only where the
        # call returns, and logged rows read the locals
        self.loop_body = loop_loads + algebraic + derivs
        self.discretes = discretes

    def update(self, due) -> list:
        """The new discrete states of each block ``b`` for which ``due(b)`` holds."""
        out = []
        for b, (bname, _) in enumerate(self.layout.discrete_blocks):
            el = self.graph.elements[bname]
            zs = [q for q in self.discretes if self.vg.vars[q].element == bname]
            # every next value is computed before any is stored: they read the old ones; a
            # relation of several updates is one call, where its first update falls
            slot = {q: f"z{j}" for j, q in enumerate(zs)}
            body, done = [], set()
            for j, q in enumerate(zs):
                info = self.vg.vars[q]
                if info.position is None:
                    body.append(assign(f"z{j}", self.call(el, "next_" + info.local), self.note(q, "next ")))
                elif info.relation not in done:
                    done.add(info.relation)
                    body.append(self.multi(el, info.relation, slot.__getitem__))
            body += [assign(item("v", self.layout.value_index(q)), f"z{j}") for j, q in enumerate(zs)]
            out.append(If(due(b), body))
        return out


def eval_call(function: str, x, dx) -> Do:
    """A call of an evaluation (``_eval_step``) at ``(t, x)`` writing ``dx``."""
    return Do(Call(function, (Name("t"), x, Name("v"), dx, Name("params"), *INPUT_ARGS)))


def eval_function(b: _Builder) -> Function:
    """``_eval(t, x, v, dx, params, input_...)``: one evaluation, the values stored into ``v``."""
    return Function("_eval", [T, X, V, DX, PARAMS, *INPUTS], b.eval_body + [Return((Const(0),))],
                    "one evaluation of the graph at (t, x)")


def update_function(b: _Builder, update: list) -> Function:
    """``_update(t, x, v, params, due)``: the new discrete states of the blocks due."""
    lay = b.layout
    body = b.unpack(b.used)
    body += [assign(f"x_{i}", item("x", i)) for i in range(lay.nx)]
    body += [assign(f"v_{j}", item("v", j)) for j in range(len(lay.values))]
    return Function("_update", [T, X, V, PARAMS, DUE], body + update + [Return((Const(0),))],
                    "the new discrete states of the sampled blocks due")


def jacobian_function(layout: Layout) -> Function:
    """``_jacobian``: :math:`M = (I - \\Delta t\\,J)^{-1}` at ``(t, x)`` into ``step_matrix``.

    :math:`J_{ij} = \\partial f_i / \\partial x_j` over the states (not the audit rows),
    by forward differences of ``_eval_step`` with the discrete states as they are,
    :math:`h_j = \\sqrt{\\epsilon}\\,\\max(|x_j|, 1)`.  Rows 3, 4 and 5 of ``work`` are
    its scratch rows: the derivatives at ``x``, at ``x + h_j e_j`` and the perturbed
    state.  ``_eval_step`` writes the algebraic values of the perturbed states to ``v``;
    the loop keeps its own as local scalars and stores them when it returns, and the
    discrete states it reads from ``v`` are not written.
    """
    nx, n = layout.nx, layout.n_total
    w, mj = WORK.name, STEP_MATRIX.name
    i, j, h = Name("i"), Name("j"), Name("h")
    body = [
        For("i", Const(0), Const(n), [assign(item(w, 5, i), item("x", i))]),
        eval_call("_eval_step", Row(w, Const(5)), Row(w, Const(3))),
        For("j", Const(0), Const(nx), [
            assign(h, mul(Const(JAC_REL_STEP), call("max", call("abs", item("x", j)), Const(1.0)))),
            assign(item(w, 5, j), add(item("x", j), h)),
            eval_call("_eval_step", Row(w, Const(5)), Row(w, Const(4))),
            assign(item(w, 5, j), item("x", j)),
            For("i", Const(0), Const(nx), [
                assign(item(mj, i, j), div(mul(Neg(Name("dt")), sub(item(w, 4, i), item(w, 3, i))), h))]),
            Update(item(mj, j, j), "+", Const(1.0)),
        ]),
        InvertMatrix(mj),
        Return((Const(0),)),
    ]
    return Function("_jacobian", [T, X, V, PARAMS, *INPUTS, DT, WORK, STEP_MATRIX], body,
                    "(I - dt J)^-1 by forward differences of the evaluation")


def linear_implicit_increment(nx: int, n: int, every: int) -> list:
    """The linearly implicit Euler increment of the states, explicit for the audit rows.

    .. math:: x_{k+1} = x_k + \\Delta t\\,(I - \\Delta t\\,J)^{-1} f(t_k, x_k)

    with :math:`J` evaluated every ``every`` steps and held in between (a W-method:
    first order with any :math:`J`, stable for the fast modes :math:`J` holds).  The
    energy audit integrates its powers explicitly: they feed no derivative.
    """
    w, mj = WORK.name, STEP_MATRIX.name
    i, j = Name("i"), Name("j")
    return [
        If(cmp("jk", "==", 0), [Do(Call("_jacobian", (Name("t"), Name("x"), Name("v"), Name("params"),
                                                      *INPUT_ARGS, Name("dt"), Name(w), Name(mj))))]),
        Update(Name("jk"), "+", Const(1)),
        If(cmp("jk", "==", int(every)), [assign("jk", 0)]),
        For("i", Const(0), Const(nx), [
            assign("acc", 0.0),
            For("j", Const(0), Const(nx), [Update(Name("acc"), "+", mul(item(mj, i, j), item("dx", j)))]),
            assign(item(w, 2, i), "acc"),
        ]),
        For("i", Const(0), Const(nx), [Update(item("x", i), "+", mul("dt", item(w, 2, i)))]),
        For("i", Const(nx), Const(n), [Update(item("x", i), "+", mul("dt", item("dx", i)))]),
    ]


def loop_function(b: _Builder, method: str, update: list, pasted: list,
                  jacobian_every: int = JACOBIAN_EVERY) -> Function:
    """``_loop(k_start, k_end, last_call, ...)``: steps ``k_start`` to ``k_end``.

    The statements of the evaluation appear once in the loop: the loop evaluates the
    graph at step ``k_end`` too and, when ``last_call`` (or when a state became
    non-finite), logs that final row; RK4 runs its four stages through one loop over
    ``stage``.  One copy keeps the compile time that of one evaluation.  The relations of
    the parameters alone run once before the first step; the values live as local
    scalars, written to ``v`` only when the call returns.  A step where a block is due
    first calls ``_eval_step`` (the same statements, compiled apart) and ``_update``, or
    with Euler runs ``pasted`` after the evaluation.  Returns ``(status, k, log_row)``:
    status 1 when a state became non-finite at step ``k``.
    """
    lay = b.layout
    n, nx, nv, nb = lay.n_total, lay.nx, len(lay.values), len(lay.discrete_blocks)
    w, mj = WORK.name, STEP_MATRIX.name
    k, k_end, status, row, phase = Name("k"), Name("k_end"), Name("status"), Name("log_row"), Name("phase")
    i = Name("i")
    sampled = bool(update)
    body = [Comment("work holds the RK4 stage arrays: work[0] = x at step start, work[1] = k1 + 2 k2 + 2 k3 + k4")
            ] if method == "rk4" else []
    body += [
        # a counter instead of k % log_every: an integer division per step costs as much
        # as a small graph's relations
        assign(phase, mod("k_start", "log_every")),
        assign(status, 0),
        assign(k, Name("k_start")),
    ]
    # r_b = k % sample_steps[b], kept by counting for the same reason
    for bb in range(nb):
        body += [assign(f"S{bb}", item("sample_steps", bb)), assign(f"r{bb}", mod("k_start", f"S{bb}"))]
    if method == "linear-implicit-euler" and nx:
        # M = (I - dt J)^-1, evaluated at the first step of every call and then every
        # jacobian_every steps
        body += [NewMatrix(mj, nx, nx), assign("jk", 0)]
    body += b.hoisted
    if b.segments:
        body.append(assign("t", add("t0", mul("k_start", "dt"))))
        body += b.segments
    step = [assign("tk", add("t0", mul(k, "dt"))), assign("anydue", False)]
    if nb:
        # with Euler, only the first step of a run updates here (see evaluation())
        first = [cmp(k, "<", k_end), cmp(status, "==", 0)]
        if method in SAMPLED_AT_END:
            first.append(cmp(k, "==", 0))
        marks = []
        for bb in range(nb):
            marks += [assign(item("due", bb), cmp(f"r{bb}", "==", 0)),
                      assign("anydue", BoolOp("or", (Name("anydue"), item("due", bb))))]
        step.append(If(BoolOp("and", tuple(first)), marks))

    def evaluation(due) -> list:
        # the graph at (t, x); on a sampled step, the blocks' update first.  Sampling
        # convention with Euler: a block due at step k updates at the end of step k - 1,
        # from the t, x and values of the evaluation of step k - 1 (before the Euler
        # increment), as a digital controller samples its measurements at the end of
        # the previous step; only at the first step of a run (no evaluation yet) is the
        # graph evaluated before the update, by _eval_step.  This saves the second
        # evaluation of every sampled step (the FCHEV, strategy at 1 ms and dt = 0.1 ms:
        # one evaluation in ten).  With RK4 the update reads an evaluation of the step
        # start by _eval_step, called: a second copy of the body in the loop would
        # double the compile time, and a loop around the one copy cost the straight-line
        # evaluation 10 % of its speed
        out = []
        if sampled:
            out.append(If(due, [eval_call("_eval_step", Name("x"), Name("dx")),
                                Do(Call("_update", (Name("t"), Name("x"), Name("v"), Name("params"), Name("due"))))]))
        return out + b.unpack(b.used) + b.loop_body

    # a logged row reads the local values; the discrete states are locals too (loaded at
    # the start of the evaluation, before the update of the next step writes v)
    row_store = [assign(item("log", row, 0), "t")]
    row_store += [assign(item("log", row, 1 + j), item("x", j)) for j in range(nx)]
    if n > nx:
        row_store.append(For("i", Const(nx), Const(n), [assign(item("log", row, add(1, i)), item("x", i))]))
    row_store += [assign(item("log", row, 1 + n + j), f"v_{j}") for j in range(nv)]
    row_store.append(Update(row, "+", Const(1)))
    log = [
        If(BoolOp("or", (cmp(k, "==", k_end), cmp(status, "!=", 0))), [
            If(BoolOp("or", (Name("last_call"), cmp(status, "!=", 0))), list(row_store)),
            *b.stores,
            Return((status, k, row)),
        ]),
        If(cmp(phase, "==", 0), list(row_store)),
        Update(phase, "+", Const(1)),
        If(cmp(phase, "==", "log_every"), [assign(phase, 0)]),
    ]
    if method in SAMPLED_AT_END:
        step.append(assign("t", "tk"))
        step += evaluation(Name("anydue"))
        step += log
        if pasted:
            # the blocks due at step k + 1 update now, from this evaluation (t, x and v of
            # step k): see evaluation(); a call ending before the end of the run updates
            # for the first step of the next call.  The update is pasted (a few
            # relations), reading the local values of the evaluation: the FCHEV's bus
            # controller is sampled at every step
            step.append(If(BoolOp("or", (cmp(add(k, 1), "<", k_end), cmp("last_call", "==", 0))), pasted))
        if method == "euler" or nx == 0:
            step.append(For("i", Const(0), Const(n), [Update(item("x", i), "+", mul("dt", item("dx", i)))]))
        else:
            step += linear_implicit_increment(nx, n, jacobian_every)
    elif method == "rk4":
        # the stages differ only by their coefficients, so one loop body serves all four;
        # the sum k1 + 2 k2 + 2 k3 + k4 accumulates in work[1] in the order of the
        # formula; at stage 0, t is tk exactly (tk + 0.0 * dt)
        stage = Name("stage")
        st = [assign("t", add("tk", mul(item("RK_C", stage), "dt")))]
        st += evaluation(BoolOp("and", (Name("anydue"), cmp(stage, "==", 0))))
        st.append(If(cmp(stage, "==", 0), log + [
            For("i", Const(0), Const(n), [assign(item(w, 0, i), item("x", i)), assign(item(w, 1, i), 0.0)])]))
        st += [
            assign("a", mul(item("RK_A", stage), "dt")),
            assign("b", item("RK_B", stage)),
            For("i", Const(0), Const(n), [Update(item(w, 1, i), "+", mul("b", item("dx", i))),
                                          assign(item("x", i), add(item(w, 0, i), mul("a", item("dx", i))))]),
        ]
        step.append(For("stage", Const(0), Const(4), st))
        step.append(For("i", Const(0), Const(n),
                        [assign(item("x", i), add(item(w, 0, i), mul(div("dt", 6.0), item(w, 1, i))))]))
    else:  # pragma: no cover - guarded by Simulation
        raise ValueError(method)
    # one sum of the states is NaN or infinite as soon as one state is (inf - inf is NaN);
    # the next pass of the loop evaluates and logs that state, then returns
    step.append(Update(k, "+", Const(1)))
    for bb in range(nb):
        step += [Update(Name(f"r{bb}"), "+", Const(1)), If(cmp(f"r{bb}", "==", f"S{bb}"), [assign(f"r{bb}", 0)])]
    step += [assign("s", pairwise_sum([item("x", j) for j in range(nx)])),
             If(Not(cmp(sub("s", "s"), "==", 0.0)), [assign(status, 1)])]
    body.append(Loop(step))
    return Function("_loop", list(LOOP_PARAMS), body, f"the time loop ({method}), logging included")


def build_program(graph, vg, layout: Layout, order: list[str], method: str,
                  jacobian_every: int = JACOBIAN_EVERY) -> Program:
    """The program of checked ``graph`` for fixed-step ``method``.

    Parameters
    ----------
    graph : Graph
        The checked graph.
    vg : VariableGraph
        Its variable graph.
    layout, order : Layout, list of str
        From `emr.codegen.layout.layout_of`.
    method : {"euler", "rk4", "linear-implicit-euler"}
        The step of ``_loop``.
    jacobian_every : int
        Steps between two Jacobians of ``"linear-implicit-euler"``.
    """
    b = _Builder(graph, vg, layout, order)
    b.build()
    update = b.update(lambda bb: item("due", bb))
    # the pasted Euler update: block b is due at step k + 1 when k % S_b == S_b - 1, read
    # off the counter r_b = k % S_b
    pasted = b.update(lambda bb: cmp(f"r{bb}", "==", sub(f"S{bb}", 1))) if update else []
    functions = [eval_function(b), update_function(b, update)]
    if method == "linear-implicit-euler" and layout.nx:
        functions.append(jacobian_function(layout))
    functions.append(loop_function(b, method, update, pasted, jacobian_every))
    params = tuple(el.params.as_tuple() for el in b.elements)
    return Program(functions, layout, b.relations, params, dict(RK_TABLES), method)


__all__ = ["JACOBIAN_EVERY", "JAC_REL_STEP", "Program", "RK_TABLES", "SAMPLED_AT_END", "build_program",
           "eval_function", "jacobian_function", "linear_implicit_increment", "loop_function", "pairwise_sum",
           "relation_name", "update_function"]
