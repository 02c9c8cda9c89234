"""Code generation: the variable graph becomes one flat loop over one state vector.

The generated module holds three functions over flat arrays:

* ``_eval(t, x, v, dx, PS, TT, VV, OFF, CNT, CUR)`` — inputs, then every algebraic
  variable in causal order, then every derivative, then the powers integrated by the
  energy audit; states and values are local scalars inside it, ``v`` is written once
  at its end (for logging);
* ``_update(t, x, v, PS, DUE)`` — new values of the discrete states of the blocks due;
* ``_loop(k0, k1, last, ...)`` — the whole fixed-step time loop (Euler, RK4 or the
  linearly implicit Euler step ``"linear-implicit-euler"``, which adds ``_jacobian``), logging and
  the row at the end time included, so that compiled, it runs without returning to
  Python.

The same source runs as plain Python (the reference loop of the benchmarks and the
tests) or compiled by numba (`emr.jit`); the element relations are called by name in
both, and results are bit-for-bit those of the plain-Python loop (no fast-math).

Each statement carries a comment naming its variable and unit.  The source is
registered with `linecache` (or, compiled with the persistent cache of `emr.cache`, is a
real module file), so that a traceback shows the generated line and
`inspect.getsource` works.  Why the loop has this shape (text pasted rather than calls,
relations inlined, values kept in local scalars) is measured in ``docs/codegen.md``.
"""
from __future__ import annotations

from dataclasses import dataclass, field

# executing and compiling the source is emr.jit's job; its entry points are kept here too
from .jit import build, compile_loop, define_functions, jitted, register_source
from .variables import ALGEBRAIC, AUDIT, DISCRETE, INPUT, STATE


#: Fixed-step methods whose sampled blocks update at the end of the previous step (see
#: `_loop_source`): one evaluation a step.
SAMPLED_AT_END = ("euler", "linear-implicit-euler")
#: Steps between two evaluations of the Jacobian of the linearly implicit Euler step.
JACOBIAN_EVERY = 10
#: Relative finite-difference increment of the Jacobian's columns (about √ε of float64).
JAC_REL_STEP = 1.5e-8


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
        return len(self.states)

    @property
    def n_total(self) -> int:
        return len(self.states) + len(self.audit)

    def column(self, canonical: str) -> int:
        """Column of a canonical variable in a log row ``[t, x..., v...]``."""
        if canonical == "t":
            return 0
        if canonical in self._sidx:
            return 1 + self._sidx[canonical]
        return 1 + self.n_total + self._vidx[canonical]

    def __post_init__(self):
        self._sidx = {q: i for i, q in enumerate(self.states)}
        self._vidx = {q: i for i, q in enumerate(self.values)}


def _ref(layout: Layout, canonical: str, xname: str = "x") -> str:
    # inside _eval every state and value is a local scalar: stores to the dx and v arrays
    # may alias the x array for LLVM, so array operands would be reloaded after each store
    if canonical == "t":
        return "t"
    if canonical in layout._sidx:
        return f"{xname}_{layout._sidx[canonical]}"
    return f"v_{layout._vidx[canonical]}"


def _pairwise_sum(terms: list[str]) -> str:
    # a balanced sum: its dependency chain is log2(n) additions long, not n
    if not terms:
        return "0.0"
    while len(terms) > 1:
        terms = [f"({terms[i]} + {terms[i + 1]})" if i + 1 < len(terms) else terms[i]
                 for i in range(0, len(terms), 2)]
    return terms[0]


def generate(graph, vg, method: str, audit: bool = True, jacobian_every: int = JACOBIAN_EVERY):
    """Generate the loop source for ``graph``.

    ``method`` is ``"euler"``, ``"rk4"`` or ``"linear-implicit-euler"`` (its Jacobian
    evaluated every ``jacobian_every`` steps: `_linear_implicit_increment`).

    Returns
    -------
    source : str
        Python source of ``_eval``, ``_update`` and ``_loop``.
    layout : Layout
        Array layout.
    relations : dict of str to callable
        Global names the source calls, mapped to element relations.
    params : tuple
        Parameter tuples in the order ``PS[k]`` reads them.
    """
    elements = list(graph.elements.values())
    pindex = {el.name: k for k, el in enumerate(elements)}
    params = tuple(el.params.as_tuple() for el in elements)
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
    blocks = []
    for el in elements:
        if el.discrete:
            blocks.append((el.name, float(getattr(el, "sample_time", 0.0))))
    layout = Layout(states, audit_rows, values, inputs, blocks, dict(vg.alias))
    rels: dict[str, object] = {}

    def note(q, what=""):
        # the comment of a statement: the variable it computes, its unit and meaning
        info = vg.vars.get(q)
        unit = info.unit if info is not None else "-"
        desc = " ".join((info.description or "").split()) if info is not None else ""
        return f"  # {what}{q} [{unit}]" + (f" {desc}" if desc else "")

    def call(el, rel, xname="x"):
        gname = f"R_{el.name}__{rel}"
        rels[gname] = el.relations[rel]
        args = []
        for a in el.relation_args(rel):
            if a == "t":
                args.append("t")
            elif a in el.groups:
                parts = [_ref(layout, vg.alias.get(f"{el.name}.{loc}", f"{el.name}.{loc}"), xname)
                         for loc in el.groups[a]]
                args.append("(" + ", ".join(parts) + ("," if len(parts) == 1 else "") + ")")
            else:
                args.append(_ref(layout, vg.alias[f"{el.name}.{a}"], xname))
        return f"{gname}(p{pindex[el.name]}, {', '.join(args)})" if args else f"{gname}(p{pindex[el.name]})"

    used = sorted({pindex[el.name] for el in elements})
    unpack = [f"p{k} = PS[{k}]" for k in used]
    # the evaluation of the graph at (t, x), as statements: the body of _eval and, pasted
    # as text, of the loop (docs/codegen.md says why it is not a call there)
    loads = [f"x_{i} = x[{i}]" + note(q) for i, q in enumerate(states)]
    # discrete states keep their value between samples: read them from v
    loads += [f"v_{layout._vidx[q]} = v[{layout._vidx[q]}]" + note(q) for q in discretes]
    # in the loop, each input's current piece of table lives in five local scalars
    # (lo, hi, ta, a, s: see inputs.segment), looked up again only when t leaves it;
    # an interpolation inlined at every step cost the FCHEV 40 ns of its 230
    seg = [f"lo{k}, hi{k}, ta{k}, a{k}, s{k} = _segment(TT, VV, OFF[{k}], CNT[{k}], CUR, {k}, t)"
           for k in range(len(inputs))]
    loop_loads = list(loads)
    for k, q in enumerate(inputs):
        loads += [seg[k], f"v_{layout._vidx[q]} = a{k} + (t - ta{k}) * s{k}" + note(q, "input ")]
        loop_loads += [f"if not (lo{k} <= t < hi{k}):", "    " + seg[k],
                       f"v_{layout._vidx[q]} = a{k} + (t - ta{k}) * s{k}" + note(q, "input ")]
    # a relation of the parameters alone is a constant of the run: the loop computes it
    # once, before its first step
    consts, algebraic, const_ps = [], [], set()
    for q in order:
        info = vg.vars[q]
        el = graph.elements[info.element]
        stmt = f"v_{layout._vidx[q]} = {call(el, info.relation)}" + note(q)
        if el.relation_args(info.relation):
            algebraic.append(stmt)
        else:
            consts.append(stmt)
            const_ps.add(pindex[el.name])
    # before the time loop, only the parameter tuples the constants read are unpacked
    hoisted = [f"p{k} = PS[{k}]" for k in sorted(const_ps)] + consts
    derivs = []
    for i, q in enumerate(states):
        info = vg.vars[q]
        el = graph.elements[info.element]
        unit = info.unit if "/" not in info.unit else f"({info.unit})"
        derivs.append(f"dx[{i}] = {call(el, 'd_' + info.local)}  # d/dt of {q} [{unit}/s]")
    nx = len(states)
    links = {str(ln): ln for ln in graph.links}
    for m, (kind, owner, _) in enumerate(audit_rows):
        if kind == "link":
            ln = links[owner]
            e = vg.alias[f"{ln.up.element.name}.{ln.up.spec.effort}"]
            f = vg.alias[f"{ln.up.element.name}.{ln.up.spec.flow}"]
            derivs.append(f"dx[{nx + m}] = {_ref(layout, e)} * {_ref(layout, f)}  # power of link {owner} [W]")
        else:
            q = f"{owner}.{kind}"
            # the power is a value already computed in causal order: read it, not again
            # (an element whose own variable bears the name keeps the relation's call)
            src = (_ref(layout, q) if q in layout._vidx and vg.vars[q].role == AUDIT
                   else call(graph.elements[owner], kind))
            derivs.append(f"dx[{nx + m}] = {src}  # {kind} power of {owner} [W]")
    dset = set(discretes)
    stores = [f"v[{j}] = v_{j}" for j, q in enumerate(values) if q not in dset]
    body = loads + consts + algebraic + derivs + stores
    # in the loop the values stay local scalars: they are written to v only where the
    # call returns, and logged rows read the locals
    loop_body = loop_loads + algebraic + derivs

    # the new values of the discrete states of the blocks due, from the values of body
    def update_lines(due) -> list[str]:
        out = []
        for b, (name, _) in enumerate(blocks):
            el = graph.elements[name]
            out.append(f"if {due(b)}:")
            zs = [q for q in discretes if vg.vars[q].element == name]
            for j, q in enumerate(zs):
                out.append(f"    z{j} = {call(el, 'next_' + vg.vars[q].local)}" + note(q, "next "))
            for j, q in enumerate(zs):
                out.append(f"    v[{layout._vidx[q]}] = z{j}")
        return out

    update = update_lines(lambda b: f"DUE[{b}]")
    L = ["def _eval(t, x, v, dx, PS, TT, VV, OFF, CNT, CUR):"]
    L += ["    " + ln for ln in unpack + body]
    L.append("    return 0")
    L.append("")
    L.append("def _update(t, x, v, PS, DUE):")
    L += ["    " + ln for ln in unpack]
    L += [f"    x_{i} = x[{i}]" for i in range(len(states))]
    L += [f"    v_{j} = v[{j}]" for j in range(len(values))]
    L += ["    " + ln for ln in update]
    L.append("    return 0")
    L.append("")
    # the pasted Euler update: block b is due at step k + 1 when k % SAMPLE[b] == S - 1,
    # read off a counter r_b = k % SAMPLE[b]
    pasted = update_lines(lambda b: f"r{b} == S{b} - 1") if update else []
    if method == "linear-implicit-euler" and layout.nx:
        L += _jacobian_source(layout)
    L += _loop_source(method, layout, unpack, hoisted, seg, loop_body, stores, bool(update), pasted,
                      jacobian_every)
    return "\n".join(L) + "\n", layout, rels, params


def _jacobian_source(layout: Layout) -> list[str]:
    """Source of ``_jacobian``: :math:`M = (I - \\Delta t\\,J)^{-1}` at ``(t, x)`` into ``MJ``.

    :math:`J_{ij} = \\partial f_i / \\partial x_j` over the states (not the audit rows),
    by forward differences of ``_eval_step`` with the discrete states as they are,
    :math:`h_j = \\sqrt{\\epsilon}\\,\\max(|x_j|, 1)`.  ``W[3]``, ``W[4]`` and
    ``W[5]`` are its scratch rows: the derivatives at ``x``, at ``x + h_j e_j`` and the
    perturbed state.  ``_eval_step`` writes the algebraic values of the perturbed
    states to ``v``; the loop keeps its own as local scalars and stores them when it
    returns, and the discrete states it reads from ``v`` are not written.
    """
    nx, n = layout.nx, layout.n_total
    return [
        "def _jacobian(t, x, v, PS, TT, VV, OFF, CNT, CUR, dt, W, MJ):",
        f"    for i in range({n}):",
        "        W[5, i] = x[i]",
        "    _eval_step(t, W[5], v, W[3], PS, TT, VV, OFF, CNT, CUR)",
        f"    for j in range({nx}):",
        f"        h = {JAC_REL_STEP!r} * max(abs(x[j]), 1.0)",
        "        W[5, j] = x[j] + h",
        "        _eval_step(t, W[5], v, W[4], PS, TT, VV, OFF, CNT, CUR)",
        "        W[5, j] = x[j]",
        f"        for i in range({nx}):",
        "            MJ[i, j] = -dt * (W[4, i] - W[3, i]) / h",
        "        MJ[j, j] += 1.0",
        "    MJ[:, :] = np.linalg.inv(MJ)",
        "    return 0",
        "",
    ]


def _linear_implicit_increment(nx: int, n: int, every: int) -> list[str]:
    """The linearly implicit Euler increment of the states, explicit for the audit rows.

    .. math:: x_{k+1} = x_k + \\Delta t\\,(I - \\Delta t\\,J)^{-1} f(t_k, x_k)

    with :math:`J` evaluated every ``every`` steps and held in between (a W-method:
    first order with any :math:`J`, stable for the fast modes :math:`J` holds).  The
    energy audit integrates its powers explicitly: they feed no derivative.
    """
    return [
        "        if jk == 0:",
        "            _jacobian(t, x, v, PS, TT, VV, OFF, CNT, CUR, dt, W, MJ)",
        "        jk += 1",
        f"        if jk == {int(every)}:",
        "            jk = 0",
        f"        for i in range({nx}):",
        "            acc = 0.0",
        f"            for j in range({nx}):",
        "                acc += MJ[i, j] * dx[j]",
        "            W[2, i] = acc",
        f"        for i in range({nx}):",
        "            x[i] += dt * W[2, i]",
        f"        for i in range({nx}, {n}):",
        "            x[i] += dt * dx[i]",
    ]


def _loop_source(method: str, layout: Layout, unpack: list[str], hoisted: list[str], seg: list[str],
                 body: list[str], stores: list[str], sampled: bool, pasted_update: list[str],
                 jacobian_every: int = JACOBIAN_EVERY) -> list[str]:
    """Source of ``_loop(k0, k1, last, ...)``: steps ``k0`` to ``k1``.

    The statements of ``_eval`` (``body``) appear once in the loop, as text: the loop
    evaluates the graph at step ``k1`` too and, when ``last`` (or when a state became
    non-finite), logs that final row; RK4 runs its four stages through one loop over
    ``stage``.  One copy keeps the compile time that of one evaluation.  ``hoisted``
    (the relations of the parameters alone) runs once before the first step; the values
    live as local scalars, written to ``v`` (``stores``) only when the call returns.
    A step where a block is due first calls ``_eval_step`` (the same statements,
    compiled apart) and ``_update``, or with Euler runs ``pasted_update``.
    Returns ``(status, k, row)``: status 1 when a state became non-finite at step ``k``.
    """
    n = layout.n_total
    nx = layout.nx
    nv = len(layout.values)
    nb = len(layout.discrete_blocks)
    L = [
        "def _loop(k0, k1, last, dt, t0, x, v, dx, W, PS, TT, VV, OFF, CNT, CUR, SAMPLE, DUE, LOG, log_every, row):",
        "    # W holds the RK4 stage arrays: W[0] = x at step start, W[1] = k1 + 2 k2 + 2 k3 + k4",
        # a counter instead of k % log_every: an integer division per step costs as much
        # as a small graph's relations
        "    phase = k0 % log_every",
        "    status = 0",
        "    k = k0",
    ]
    # r_b = k % SAMPLE[b], kept by counting for the same reason
    for b in range(nb):
        L += [f"    S{b} = SAMPLE[{b}]", f"    r{b} = k0 % S{b}"]
    if method == "linear-implicit-euler" and nx:
        # M = (I - dt J)^-1, evaluated at the first step of every call and then every
        # jacobian_every steps
        L += [f"    MJ = np.empty(({nx}, {nx}))", "    jk = 0"]
    L += ["    " + ln for ln in hoisted]
    if seg:
        L.append("    t = t0 + k0 * dt")
        L += ["    " + ln for ln in seg]
    L += [
        "    while True:",
        "        tk = t0 + k * dt",
        "        anydue = False",
    ]
    if nb:
        L.append(
            # with Euler, only the first step of a run updates here (see evaluation())
            f"        if k < k1 and status == 0{' and k == 0' if method in SAMPLED_AT_END else ''}:")
        for b in range(nb):
            L += [f"            DUE[{b}] = r{b} == 0", f"            anydue = anydue or DUE[{b}]"]

    def evaluation(indent: str, due: str) -> list[str]:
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
            out += [f"if {due}:", "    _eval_step(t, x, v, dx, PS, TT, VV, OFF, CNT, CUR)",
                    "    _update(t, x, v, PS, DUE)"]
        return [indent + ln for ln in out + unpack + body]

    # a logged row reads the local values; the discrete states are locals too (loaded
    # at the start of the evaluation, before the update of the next step writes v)
    row_store = ["    LOG[row, 0] = t"]
    row_store += [f"    LOG[row, {1 + i}] = x[{i}]" for i in range(layout.nx)]
    if n > layout.nx:
        row_store += [f"    for i in range({layout.nx}, {n}):", "        LOG[row, 1 + i] = x[i]"]
    row_store += [f"    LOG[row, {1 + n + j}] = v_{j}" for j in range(nv)]
    row_store.append("    row += 1")
    log = [
        "if k == k1 or status != 0:",
        "    if last or status != 0:",
    ] + ["    " + ln for ln in row_store] + ["    " + ln for ln in stores] + [
        "    return status, k, row",
        "if phase == 0:",
    ] + row_store + [
        "phase += 1",
        "if phase == log_every:",
        "    phase = 0",
    ]
    if method in SAMPLED_AT_END:
        L.append("        t = tk")
        L += evaluation("        ", "anydue")
        L += ["        " + ln for ln in log]
        if pasted_update:
            # the blocks due at step k + 1 update now, from this evaluation (t, x and v
            # of step k): see evaluation(); a call ending before the end of the run
            # updates for the first step of the next call.  The update is pasted as
            # text (a few relations), reading the local values of the evaluation: the
            # FCHEV's bus controller is sampled at every step
            L.append("        if k + 1 < k1 or last == 0:")
            L += ["            " + ln for ln in pasted_update]
        if method == "euler" or nx == 0:
            L += [
                f"        for i in range({n}):",
                "            x[i] += dt * dx[i]",
            ]
        else:
            L += _linear_implicit_increment(nx, n, jacobian_every)
    elif method == "rk4":
        # the stages differ only by their coefficients, so one loop body serves all four;
        # the sum k1 + 2 k2 + 2 k3 + k4 accumulates in W[1] in the order of the formula;
        # at stage 0, t is tk exactly (tk + 0.0 * dt)
        L += [
            "        for stage in range(4):",
            "            t = tk + RK_C[stage] * dt",
        ]
        L += evaluation("            ", "anydue and stage == 0")
        L += [
            "            if stage == 0:",
        ]
        L += ["                " + ln for ln in log]
        L += [
            f"                for i in range({n}):",
            "                    W[0, i] = x[i]",
            "                    W[1, i] = 0.0",
            "            a = RK_A[stage] * dt",
            "            b = RK_B[stage]",
            f"            for i in range({n}):",
            "                W[1, i] += b * dx[i]",
            "                x[i] = W[0, i] + a * dx[i]",
            f"        for i in range({n}):",
            "            x[i] = W[0, i] + dt / 6.0 * W[1, i]",
        ]
    else:  # pragma: no cover - guarded by Simulation
        raise ValueError(method)
    # one sum of the states is NaN or infinite as soon as one state is (inf - inf is NaN);
    # the next pass of the loop evaluates and logs that state, then returns
    L.append("        k += 1")
    for b in range(nb):
        L += [f"        r{b} += 1", f"        if r{b} == S{b}:", f"            r{b} = 0"]
    L += [
        f"        s = {_pairwise_sum([f'x[{i}]' for i in range(layout.nx)])}",
        "        if not (s - s == 0.0):",
        "            status = 1",
    ]
    return L


__all__ = ["ALGEBRAIC", "DISCRETE", "INPUT", "STATE", "Layout", "build", "compile_loop", "define_functions",
           "generate", "jitted", "register_source"]
