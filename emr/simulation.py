r"""Compiled simulation of a checked graph: fixed-step Euler/RK4 or scipy's adaptive solvers.

``Graph.compile()`` generates the loop (`emr.codegen`) and compiles it there: a relation
numba cannot type is a `CompileError` naming the element and the relation, and the
compiled code comes from, or goes to, the persistent cache (`emr.cache`).

Fixed steps run the generated loop compiled by numba (``engine="numba"``, the default)
or as plain Python (``engine="python"``, the reference).  Adaptive steps go through
the solvers of `scipy.integrate.solve_ivp`, stepped one by one so that a stopped run keeps
its rows, with the compiled right-hand side; they are refused for
graphs holding a discontinuous relation (``sign()``, a switch on power direction),
on which scipy's solvers stall — measured on the FCHEV: LSODA reached 15 s of an
1800 s cycle in a minute — unless ``allow_discontinuous=True``.

Euler and RK4 are stable while :math:`|R(\lambda\,\Delta t)| \le 1` for every eigenvalue of
the states' Jacobian (`emr.stability`): a run of theirs that turns non-finite says the
stable step estimated at its last finite logged state, and ``compile()`` (or the first
run, when some input has no default) warns with a `emr.stability.StepWarning` when the step
already exceeds it at the initial state.
"""
from __future__ import annotations

import copy
import dataclasses
import math
import time
from pathlib import Path
from typing import Any

import numpy as np

from . import codegen, jit
from .elements import Element
from .errors import CompileError, EMRError, InputError, ParameterError, SimulationError
from .inputs import pack, to_table
from .params import build_params
from .saturation import warn_saturations
from .results import Result
from .stability import REAL_AXIS, estimate, warn_if_unstable

FIXED = ("euler", "rk4", "linear-implicit-euler")
#: Former method names, refused with their new name: "rosenbrock" names a family of
#: methods, mostly multi-stage and of higher order; this step is its one-stage, first-order
#: member, with a Jacobian held over several steps.
RENAMED = {"rosenbrock": ("linear-implicit-euler", "a linearly implicit Euler step, "
                          "x_{k+1} = x_k + dt (I - dt J)^-1 f(t_k, x_k)")}
ADAPTIVE = ("RK45", "RK23", "DOP853", "Radau", "BDF", "LSODA")
#: Log rows kept by default; a run logs every ``ceil(steps / DEFAULT_ROWS)`` steps.
DEFAULT_ROWS = 20_000
#: Steps per call of the compiled loop when a progress bar is shown.
CHUNK = 2_000_000


class Simulation:
    """A graph compiled for simulation.

    Parameters
    ----------
    graph : Graph
        The graph; it is checked first (`CausalityError` lists every problem).
    dt : float
        Fixed step [s]; for adaptive methods, the largest step (optional).
    method : {"euler", "rk4", "linear-implicit-euler"} or a `solve_ivp` method name
        Integration method.  ``"linear-implicit-euler"`` is the linearly implicit Euler step
        :math:`x_{k+1} = x_k + \\Delta t\\,(I - \\Delta t\\,J)^{-1} f(t_k, x_k)`, the
        Jacobian :math:`J` of the states taken by finite differences of the compiled
        evaluation and held for ``jacobian_every`` steps: stable on stiff linear(ised)
        modes far faster than the step, first order like Euler.  Its former name
        ``"rosenbrock"`` is refused with a `CompileError` giving the new one.
    engine : {"numba", "python"}
        Compiled loop or plain-Python reference loop (fixed steps only).
    backend : {"numba", "c"}
        What compiles the loop: numba, or the system C compiler (`emr.cbackend`: the
        program written as C by `emr.codegen.c`, every relation translated from its
        Python source, loaded in-process; a relation outside the C subset is a
        `CompileError` naming it).  Same results within rounding, same API.
    audit : bool
        Integrate link powers and losses for `Result.energy_audit` (a few extra states).
    rtol, atol : float
        Tolerances of adaptive methods.
    allow_discontinuous : bool
        Let adaptive methods run graphs with discontinuous relations anyway.
    max_wall_s : float
        Wall-clock limit of an adaptive run [s]; past it the run stops with what it has.
    jacobian_every : int
        Steps between two evaluations of the Jacobian of ``"linear-implicit-euler"`` (each costs
        one evaluation of the graph per state and one inversion).
    cache : bool or None
        Keep the compiled loop on disk for the next process (`emr.cache`); None lets
        ``$EMR_CACHE`` decide (on by default).

    Attributes
    ----------
    graph : Graph
        A snapshot of the graph as compiled: changing the graph afterwards (removing an
        element) changes neither this simulation nor its results.
    source : str
        The generated Python source of the loop (``_eval``, ``_update``, ``_loop``), one
        statement per variable, each commented with the variable's name and unit.  A
        traceback through the plain-Python engine shows its lines; `write_source` saves it.
    layout : emr.codegen.Layout
        Where each state and variable sits in the state vector, the values and the log.
    compile_s : float
        Time to generate and compile the loop [s] (measured in ``Graph.compile()``).
    cache_hit : bool
        Whether the compiled loop came from the persistent cache.
    """

    def __init__(self, graph, dt: float | None = None, method: str = "rk4", *, engine: str = "numba",
                 audit: bool = True, rtol: float = 1e-6, atol: float = 1e-9,
                 allow_discontinuous: bool = False, max_wall_s: float = 600.0, cache: bool | None = None,
                 jacobian_every: int = codegen.JACOBIAN_EVERY, backend: str = "numba"):
        graph.check()
        if isinstance(jacobian_every, bool) or not isinstance(jacobian_every, int) or jacobian_every < 1:
            raise CompileError(f"jacobian_every must be an integer >= 1 (got {jacobian_every!r})")
        if isinstance(method, str) and method in RENAMED:
            new, what = RENAMED[method]
            raise CompileError(f"method {method!r} is now called {new!r} ({what})")
        if method not in FIXED + ADAPTIVE:
            raise CompileError(f"unknown method {method!r}: use one of {', '.join(FIXED + ADAPTIVE)}")
        if method in FIXED and (dt is None or not (dt > 0) or not math.isfinite(dt)):
            raise CompileError(f"method '{method}' needs a fixed step dt > 0 s (got {dt!r})")
        if engine not in ("numba", "python"):
            raise CompileError(f"unknown engine {engine!r}: use 'numba' or 'python'")
        if backend not in ("numba", "c"):
            raise CompileError(f"unknown backend {backend!r}: use 'numba' or 'c'")
        if backend == "c" and engine != "numba":
            raise CompileError(f"backend 'c' compiles the loop: engine {engine!r} is the plain-Python loop")
        if method in ADAPTIVE and not allow_discontinuous:
            rough = [f"{el.name} ({type(el).__name__})" for el in graph.elements.values() if not el.is_smooth()]
            if rough:
                raise CompileError(
                    f"graph '{graph.name}': adaptive method '{method}' stalls on discontinuous relations of "
                    f"{', '.join(rough)} (sign or power-direction switches); use method='euler' or 'rk4' with "
                    "a fixed dt, or allow_discontinuous=True")
        # a snapshot: the graph may change after compiling (an element removed, replaced),
        # and the results of this simulation must keep describing what it ran
        graph = graph.copy()
        self.graph = graph
        self.dt = dt
        self.method = method
        self.engine = "c" if backend == "c" else (engine if method in FIXED else "numba")
        self.backend = backend
        self.rtol, self.atol = rtol, atol
        self.max_wall_s = max_wall_s
        self.allow_discontinuous = allow_discontinuous
        self.vg = graph.variables()
        t0 = time.perf_counter()
        self.jacobian_every = jacobian_every
        program = codegen.generate_program(graph, self.vg, method if method in FIXED else "euler", audit,
                                           jacobian_every)
        src, layout, rels, params = codegen.python.emit(program), program.layout, program.relations, program.params
        self.source, self.layout, self.params = src, layout, params
        # the relations as compiled, for the plain-Python reference and `evaluate`
        self._relations = rels
        # sampling problems are known now: say so before compiling, not at the first run
        if method in ADAPTIVE and layout.discrete_blocks:
            raise CompileError(f"graph '{graph.name}': sampled blocks "
                               f"({', '.join(n for n, _ in layout.discrete_blocks)}) need a fixed-step method")
        if method in FIXED:
            self._sample_steps()
        self._program = program
        self._cache_option = cache
        self.cache_hit = False
        if self.engine == "c":
            from . import cbackend
            self._ns = cbackend.build(program, name=graph.name, graph=graph, cache=cache)
            self.cache_hit = self._ns["_cache_hit"]
        else:
            self._ns = jit.build(src, rels, compiled=self.engine == "numba", name=graph.name, cache=cache,
                                 types=" ".join(type(p).__name__ for p in params))
        self._py_ns = self._ns if self.engine == "python" else None
        if self.engine == "numba":
            self.cache_hit = self._compile(self.params)
        self.compile_s = time.perf_counter() - t0
        # an explicit step beyond the stable step of the initial state is said now, not
        # after a blow-up; without a value for every input it is said at the first run
        self._step_check = method in REAL_AXIS and layout.nx > 0
        if self._step_check:
            try:
                tables = self.input_tables(None, 0.0, 0.0)
            except InputError:
                tables = None
            if tables is not None:
                x0, v0 = self.initial_state()
                warn_if_unstable(self, 0.0, x0, v0, tables, "at its initial state", stacklevel=5)
                self._step_check = False

    # --- compiling --------------------------------------------------------------------
    def _sample_args(self, params) -> dict[str, tuple]:
        # arguments of the types a run passes (a run builds its own arrays the same way)
        lay = self.layout
        n = lay.n_total
        # the five arrays of the input tables: input_times, input_values, input_offsets,
        # input_counts, input_cursors of the generated functions
        tables = pack([(np.zeros(1), np.zeros(1))] * len(lay.inputs))
        x, v, dx = np.zeros(n), np.zeros(len(lay.values)), np.zeros(n)
        if self.method in ADAPTIVE:
            return {"_eval_call": (0.0, x, v, dx, params, *tables)}
        sample = np.ones(max(len(lay.discrete_blocks), 1), dtype=np.int64)
        log = np.zeros((3, 1 + n + len(lay.values)))
        return {"_loop": (0, 1, 1, 1.0, 0.0, x, v, dx, np.zeros((6, max(n, 1))), params, *tables,
                          sample, np.zeros(sample.size, dtype=np.bool_), log, 1, 0)}

    def _compile(self, params) -> bool:
        # compiled here, for its signature, rather than at the first run: a relation numba
        # cannot type is an error of compile(), naming the element and the relation
        from numba.core.errors import NumbaError
        try:
            return jit.compile_loop(self._ns, self._sample_args(params))
        except NumbaError as exc:
            raise self._typing_error(exc, params) from None

    def _typing_error(self, exc, params) -> CompileError:
        found = jit.locate_typing_error(self.graph, self._relations, params)
        if found is not None:
            el, rel, err = found
            return CompileError(f"graph '{self.graph.name}': relation '{rel}' of element '{el.name}' "
                                f"({type(el).__name__}) cannot be compiled by numba: {jit.first_lines(err)}")
        return CompileError(f"graph '{self.graph.name}': numba cannot compile the generated loop "
                            f"(Simulation.write_source saves it): {jit.first_lines(exc)}")

    # --- the generated source -------------------------------------------------------
    def write_source(self, path) -> Path:
        """Write the generated source (`source`) to a file, to read or debug it; returns the path."""
        path = Path(path)
        try:
            path.parent.mkdir(parents=True, exist_ok=True)
            path.write_text(f"# generated loop of graph '{self.graph.name}' ({self.method}, emr.codegen)\n"
                            + self.source, encoding="utf-8")
        except OSError as exc:
            raise EMRError(f"cannot write the source of graph '{self.graph.name}' to '{path}': "
                           f"{exc.strerror or exc}") from None
        return path

    # --- other parameter values -------------------------------------------------------
    def with_params(self, changes: dict[str, Any]) -> Simulation:
        """The same compiled loop with other parameter values.

        Parameters
        ----------
        changes : dict
            ``{"element.parameter": value}`` (``{"sc.C_0": 25.0}``), each validated by the
            element's parameter model.

        Raises
        ------
        ParameterError
            A key that names no element or no parameter, a value the model refuses, a
            value another element's must agree with (`Element.graph_problems`), or a
            parameter that would change the generated loop (the number of ports of a
            bus): build and compile that graph instead.

        Examples
        --------
        >>> import emr
        >>> from emr.library import Capacitor, Inductor, ResistiveLoad, VoltageSource
        >>> g = emr.Graph("rlc")
        >>> _ = g.chain(VoltageSource("bat", voltage=10.0), Inductor("L", inductance=1e-3),
        ...             Capacitor("C", capacitance=1e-3), ResistiveLoad("load", resistance=2.0))
        >>> sim = g.compile(dt=1e-4, method="euler", engine="python")
        >>> sim.evaluate(0.0, initial={"C.u": 4.0})["load.i"]
        2.0
        >>> sim.with_params({"load.resistance": 4.0}).evaluate(0.0, initial={"C.u": 4.0})["load.i"]
        1.0
        """
        per_element: dict[str, dict[str, Any]] = {}
        for key, value in dict(changes).items():
            name, dot, pname = str(key).partition(".")
            if not dot or not pname:
                raise ParameterError(f"parameter key '{key}': give 'element.parameter' (e.g. 'sc.C_0')")
            if name not in self.graph.elements:
                raise ParameterError(f"parameter '{key}': graph '{self.graph.name}' has no element '{name}' "
                                     f"(elements: {', '.join(self.graph.elements)})")
            per_element.setdefault(name, {})[pname] = value
        graph = self.graph.copy()
        for name, upd in per_element.items():
            graph.replace(name, self._changed(self.graph.elements[name], upd))
        # values that must agree between elements (a machine's inductances and its
        # windings') are checked as Graph.check does: a sweep of one of them alone is refused
        clashes = [f"{msg} ({', '.join(names)})" for el in graph.elements.values()
                   for msg, names in el.graph_problems(graph)]
        if clashes:
            raise ParameterError(f"graph '{graph.name}': changing {', '.join(map(repr, changes))} leaves "
                                 + "; ".join(clashes) + ": change the agreeing parameters together")
        new = copy.copy(self)
        new.graph = graph
        new.params = tuple(el.params.as_tuple() for el in graph.elements.values())
        new._step_check = self.method in REAL_AXIS and self.layout.nx > 0  # other values, other modes
        if self.engine == "c":
            from . import cbackend
            from .codegen.c import params_shape
            if params_shape(new.params) != params_shape(self.params):
                # tables of other lengths: other parameter structs, the unit emitted again
                t0 = time.perf_counter()
                new._program = dataclasses.replace(self._program, params=new.params)
                new._ns = cbackend.build(new._program, name=graph.name, graph=graph, cache=self._cache_option)
                new.compile_s = self.compile_s + time.perf_counter() - t0
        if self.engine == "numba":
            import numba
            if numba.typeof(new.params) != numba.typeof(self.params):
                # a table of another length: the same source, compiled for the new types
                t0 = time.perf_counter()
                new._compile(new.params)
                new.compile_s = self.compile_s + time.perf_counter() - t0
        return new

    def _changed(self, el, upd):
        params = build_params(type(el.params), el.name, {**dict(el.params), **upd})
        new = copy.copy(el)
        new.params = params
        base = Element
        shaped = type(el).dynamic_ports or any(getattr(type(el), m) is not getattr(base, m)
                                               for m in ("make_ports", "make_groups", "make_relations"))
        if shaped:
            # the shape of such an element comes from its parameters: it must stay the same
            from . import cache
            new.ports = dict(new.make_ports())
            new.groups = dict(new.make_groups())
            extra = new.make_relations()
            same = (list(new.ports) == list(el.ports) and new.groups == el.groups
                    and all(r in el.relations and cache.fingerprint(fn) == cache.fingerprint(el.relations[r])
                            for r, fn in extra.items()))
            if not same:
                raise ParameterError(f"element '{el.name}': changing {', '.join(map(repr, upd))} changes the "
                                     "generated loop (its ports or relations): build the graph with the new "
                                     "value and compile it")
            new.relations = dict(el.relations)
        if self.method in ADAPTIVE and not self.allow_discontinuous and not new.is_smooth():
            raise ParameterError(f"element '{el.name}': with {', '.join(map(repr, upd))} its relations are "
                                 f"discontinuous, which adaptive method '{self.method}' refuses")
        return new

    # --- names ----------------------------------------------------------------------
    @property
    def inputs(self) -> list[str]:
        """External inputs a run may set."""
        return list(self.layout.inputs)

    def input_tables(self, inputs: dict[str, Any] | None, t_start: float, t_end: float):
        """The table of every input of a run, in the order of `inputs`.

        Parameters
        ----------
        inputs : dict
            As `run` takes them; an input not given takes its element's default.
        t_start, t_end : float
            Run interval [s].

        Returns
        -------
        list of (times, values)
            One table per input; the loop interpolates it linearly and holds its ends.

        Raises
        ------
        InputError
            An unknown name, a variable that is not an input, a missing required input.
        """
        t0 = t_start
        given = dict(inputs or {})
        tables = []
        resolved = {}
        for name in list(given):
            canon = self.layout.alias.get(name)
            if canon not in self.layout.inputs:
                known = ", ".join(self.layout.inputs) or "none"
                if canon is not None:
                    raise InputError(f"'{name}' is a variable of graph '{self.graph.name}' computed by the graph, "
                                     f"not an input (inputs: {known})")
                raise InputError(f"graph '{self.graph.name}' has no input '{name}' (inputs: {known})")
            resolved[canon] = given[name]
        missing = []
        for q in self.layout.inputs:
            if q in resolved:
                tables.append(to_table(q, resolved[q], t0, t_end, self.dt if self.method in FIXED else None))
                continue
            info = self.vg.vars[q]
            defaults = self.graph.elements[info.element].input_defaults()
            if info.local in defaults:
                tables.append(to_table(q, defaults[info.local], t0, t_end, None))
            else:
                missing.append(f"'{q}' ({info.description or info.unit})")
        if missing:
            raise InputError(f"graph '{self.graph.name}': run needs a value for input(s) {', '.join(missing)}")
        return tables

    def initial_state(self, initial=None) -> tuple[np.ndarray, np.ndarray]:
        """The state vector and the values a run starts from.

        Parameters
        ----------
        initial : dict or Result, optional
            As `run` takes it: ``{"element.state": value}`` (discrete states too), or a
            result whose final states start the run; other states take their declared
            initial values.

        Returns
        -------
        x : ndarray
            States in the order of ``layout.states``, then the audit integrals (0).
        v : ndarray
            Values in the order of ``layout.values`` (the discrete states set).
        """
        lay = self.layout
        x = np.zeros(lay.n_total)
        v = np.zeros(len(lay.values))
        known = {}
        for el in self.graph.elements.values():
            for local, val in el.initial_state().items():
                known[f"{el.name}.{local}"] = float(val)
        if initial is not None:
            if isinstance(initial, Result):
                over = {q: initial.final(q) for q in list(lay.states) + [q for q in lay.values
                        if self.vg.vars.get(q) is not None and self.vg.vars[q].role == "discrete"]
                        if initial.has(q)}
            else:
                over = {}
                for name, val in dict(initial).items():
                    canon = lay.alias.get(name)
                    if canon is None or (canon not in lay.states and not (
                            canon in self.vg.vars and self.vg.vars[canon].role == "discrete")):
                        raise InputError(f"initial value for '{name}': not a state of graph '{self.graph.name}' "
                                         f"(states: {', '.join(lay.states)})")
                    over[canon] = float(val)
            known.update(over)
        for i, q in enumerate(lay.states):
            x[i] = known.get(q, 0.0)
        for j, q in enumerate(lay.values):
            if q in known:
                v[j] = known[q]
        bad = [q for q, val in known.items() if not math.isfinite(val)]
        if bad:
            raise InputError(f"initial value of '{bad[0]}' is not finite")
        return x, v

    # --- running --------------------------------------------------------------------
    def run(self, t_end: float, inputs: dict[str, Any] | None = None, *, t_start: float | None = None,
            initial=None, log_every: int | None = None, log_dt: float | None = None,
            progress: bool = False) -> Result:
        """Run from ``t_start`` to ``t_end`` [s] and return a `Result`.

        Parameters
        ----------
        t_end : float
            End time [s].
        inputs : dict
            ``{"element.input": value}``, value a constant, ``(times, values)``, an array on
            the step grid or a callable ``f(t)``.
        t_start : float, optional
            Start time [s]; by default the end time of ``initial`` when it is a `Result`
            (a run continuing another one, on the same graph or a changed one), else 0.
        initial : dict or Result
            Initial states ``{"element.state": value}``, or a previous result whose final
            states (matched by name) start this run.
        log_every, log_dt : int, float
            Keep one log row every so many steps, or every so many seconds; by default about
            `DEFAULT_ROWS` rows.
        progress : bool
            Show a progress bar (tqdm, on stderr) advancing in chunks of the run.
        """
        if t_start is None:
            t_start = float(initial.t[-1]) if isinstance(initial, Result) else 0.0
        if not (t_end > t_start):
            raise InputError(f"t_end ({t_end} s) must be after t_start ({t_start} s)")
        t_start, t_end = float(t_start), float(t_end)
        tables = self.input_tables(inputs, t_start, t_end)
        x, v = self.initial_state(initial)
        if getattr(self, "_step_check", False):
            self._step_check = False
            warn_if_unstable(self, t_start, x, v, tables, f"at the start of its first run (t = {t_start:g} s)",
                             stacklevel=4)
        if self.method in FIXED:
            return self._run_fixed(t_start, t_end, tables, x, v, log_every, log_dt, progress)
        return self._run_adaptive(t_start, t_end, tables, x, v, log_every, log_dt)

    def evaluate(self, t: float, inputs: dict[str, Any] | None = None, initial=None) -> dict[str, float]:
        """Every variable of the graph at one instant, without running.

        The states are those of ``initial`` (see `initial_state`), the inputs those of
        ``inputs`` at ``t`` (see `input_tables`); the graph is evaluated once, in causal
        order, by the plain-Python loop (bit for bit the compiled one).

        Returns
        -------
        dict of str to float
            Canonical name → value, for every state and every variable (inputs,
            algebraic variables, discrete states).
        """
        t = float(t)
        tables = self.input_tables(inputs, t, t)
        x, v = self.initial_state(initial)
        if self._py_ns is None:
            self._py_ns = jit.build(self.source, self._relations, compiled=False, name=self.graph.name)
        self._py_ns["_eval"](t, x, v, np.zeros(self.layout.n_total), self.params, *pack(tables))
        out = {q: float(x[i]) for i, q in enumerate(self.layout.states)}
        out.update({q: float(v[j]) for j, q in enumerate(self.layout.values)})
        return out

    def _log_every(self, n_steps, log_every, log_dt):
        if log_every is None and log_dt is not None:
            log_every = max(1, round(log_dt / self.dt))
        if log_every is None:
            log_every = max(1, math.ceil(n_steps / DEFAULT_ROWS))
        if int(log_every) < 1:
            raise InputError(f"log_every must be >= 1 (got {log_every})")
        return int(log_every)

    def _sample_steps(self):
        out = []
        for name, ts in self.layout.discrete_blocks:
            if ts <= 0:
                out.append(1)
                continue
            n = ts / self.dt
            if abs(n - round(n)) > 1e-6 * max(1.0, n):
                raise CompileError(f"block '{name}': sample time {ts} s is not a multiple of dt = {self.dt} s")
            out.append(max(1, round(n)))
        return np.array(out or [1], dtype=np.int64)

    def _run_fixed(self, t0, t_end, tables, x, v, log_every, log_dt, progress):
        dt = self.dt
        n_steps = round((t_end - t0) / dt)
        if abs(n_steps * dt - (t_end - t0)) > 1e-9 * max(1.0, t_end):
            raise InputError(f"t_end - t_start = {t_end - t0} s is not a whole number of steps dt = {dt} s")
        every = self._log_every(n_steps, log_every, log_dt)
        # the rows at k = 0, every, 2 every, ... below n_steps, and the row at t_end
        rows = -(-n_steps // every) + 1
        lay = self.layout
        ncol = 1 + lay.n_total + len(lay.values)
        log = np.zeros((rows, ncol))
        packed = pack(tables)  # input_times, input_values, input_offsets, input_counts, input_cursors
        dx = np.zeros(lay.n_total)
        work = np.zeros((6, max(lay.n_total, 1)))
        sample_steps = self._sample_steps()
        due = np.zeros(sample_steps.size, dtype=np.bool_)
        ns = self._ns
        bar = None
        if progress and n_steps >= 2:
            from tqdm import tqdm  # a dependency (pyproject.toml), needed only once a bar is shown

            bar = tqdm(total=n_steps, unit="step", unit_scale=True, desc=self.graph.name)
        # about a hundred updates of the bar, each compiled call long enough to cost nothing
        chunk = min(CHUNK, max(10_000, n_steps // 100)) if bar is not None else n_steps
        tw = time.perf_counter()
        row, k, status = 0, 0, 0
        while True:
            k1 = min(n_steps, k + chunk)
            # the last call also evaluates and logs the row at t_end
            # the arguments in the order of the generated _loop (emr.codegen.program.LOOP_PARAMS)
            status, k, row = ns["_loop"](k, k1, int(k1 == n_steps), dt, t0, x, v, dx, work, self.params, *packed,
                                         sample_steps, due, log, every, row)
            if bar is not None:
                bar.update(k - bar.n)
            if status or k >= n_steps:
                break
        if bar is not None:
            bar.close()
        t_last = t0 + k * dt
        wall = time.perf_counter() - tw
        info = {"method": self.method, "engine": self.engine, "dt": dt, "steps": k, "log_every": every,
                "wall_s": wall, "compile_s": self.compile_s}
        # a full log is handed over as it is: copying 20 000 rows costs more than a short run
        res = Result(self, log if row == log.shape[0] else log[:row].copy(), info)
        if status:
            self._raise_nonfinite(res, t_last, x, v, tables)
        res.saturations = warn_saturations(self.graph, res)
        return res

    def _last_finite_step(self, res, tables):
        # the stable step at the last logged row whose states and values are all finite
        # (the blow-up of an unstable step starts well before the overflow)
        if self.method not in REAL_AXIS:
            return None
        n = self.layout.n_total
        finite = np.all(np.isfinite(res.data), axis=1)
        rows = np.flatnonzero(finite)
        if rows.size == 0:
            return None
        row = res.data[rows[-1]]
        try:
            return estimate(self, float(row[0]), row[1:1 + n], row[1 + n:], tables)
        except Exception:  # noqa: BLE001 - the error of the run is the one to raise
            return None

    def _raise_nonfinite(self, res, t, x, v, tables=None):
        lay = self.layout
        bad = [q for i, q in enumerate(lay.states) if not math.isfinite(x[i])]
        name = bad[0] if bad else None
        element = self.vg.vars[name].element if name else None
        # the variables are evaluated at the non-finite state: the first one in causal
        # order that is not finite is where the blow-up shows first
        first_v = next((q for j, q in enumerate(lay.values) if not math.isfinite(v[j])), None)
        others = f" (with {', '.join(repr(q) for q in bad[1:4])}{', ...' if len(bad) > 4 else ''})" \
            if len(bad) > 1 else ""
        step = self._last_finite_step(res, tables) if tables is not None else None
        raise SimulationError(
            f"graph '{self.graph.name}': run stopped at t = {t:.6g} s: state '{name}' of element '{element}' "
            f"became non-finite{others}"
            + (f"; first non-finite variable '{first_v}'" if first_v else "")
            + (f"; {step.text()}" if step is not None else "")
            + "; the rows computed so far are in error.result",
            t=t, variable=name, element=element, result=res, stable_dt=step.stable_dt if step else None)

    def _run_adaptive(self, t0, t_end, tables, x, v, log_every, log_dt):
        from .adaptive import run_adaptive
        return run_adaptive(self, t0, t_end, tables, x, v, log_dt, DEFAULT_ROWS)

    def run_python_reference(self, t_end: float, inputs=None, **kw) -> Result:
        """The same run through the generated loop as plain Python (for checks and benchmarks)."""
        ref = Simulation.__new__(Simulation)
        ref.__dict__.update(self.__dict__)
        ref.engine = "python"
        if self._py_ns is None:
            self._py_ns = jit.build(self.source, self._relations, compiled=False, name=self.graph.name)
        ref._ns = self._py_ns
        return ref.run(t_end, inputs, **kw)

