"""Studies: many runs of one graph, on threads, serially or on Dask, reduced where they ran.

A `Study` runs one graph once per `Case`.  A case overrides

* parameters, ``"element.parameter": value`` (``"sc.C_0": 60.0``);
* initial states, ``"initial:element.state": value``;
* inputs, ``"input:element.input": value`` (a constant, a ``(times, values)`` table);
* the whole set of inputs (a driving cycle), key ``"inputs"``: a dict of inputs;
* the end time, key ``"t_end"``.

Keys are checked against the graph when the study is made: a key naming no element, no
parameter, no state or no input is an error before anything runs.  Values are checked
when their case runs: a value a parameter refuses, like a run that turns non-finite or a
metric that fails, is recorded as that case's error and the other cases go on.

**Grids.**  `Study.grid` expands axes into the cartesian product of their values, in the
order of `itertools.product`: the first axis varies slowest, the last fastest (C order, so
the metric of a two-axis grid reshapes to ``(len(axis 1), len(axis 2))``)::

    Study.grid({"sc.C_0": [40, 60], "ems.k_v_sc": [0, 1e-4, 2e-4]})
    # (40, 0), (40, 1e-4), (40, 2e-4), (60, 0), (60, 1e-4), (60, 2e-4)

An axis ``"inputs"`` takes a dict ``{label: inputs}`` (one entry per cycle), its label
becoming the coordinate.  A *zipped* axis moves several keys together: its key is a
tuple of keys and each of its values a tuple of as many values::

    Study.grid({("chassis.mass", "road.mass"): [(1200, 1200), (1500, 1500)], "chop.m": [0.5, 0.6]})
    # 2 × 2 cases: the two masses always equal

**Ties.**  ``Study(..., tie={"chassis.mass": ["road.mass"]})`` makes parameters that
stand for one physical quantity move together: in every case each follower takes the
leader's value (the case's, or the graph's where the case leaves the leader alone), and
the followers appear among the case's parameters and coordinates.  A case that sets a
follower to another value than its leader's is an error, as is a tie naming no parameter.

**What comes back.**  Each case returns what was asked: `metrics` (`emr.metrics`:
callables ``f(result) -> float`` or registered names, computed where the case ran) and
the logged ``columns`` asked for, nothing else.  With metrics only, a case sends back a
few hundred bytes, and the memory of a study does not grow with the length of the runs.
`StudyResult` holds them in case order: ``metrics``, a `pandas.DataFrame` (one row per
case: its parameters, its metrics, its error, its wall time) and ``dataset``, an
`xarray.Dataset` with the dimension ``case``, the parameters as coordinates on it, the
metrics and the columns (over ``case`` and ``t``) as variables.

**Where the cases run** (`Study.run`, ``scheduler=``):

* ``"threads"`` (the default): a pool of threads, one per core.  The compiled loop
  releases the GIL and every thread shares it: a parameter override builds the graph
  again (`Graph.replace` with `Element.with_params`) and compiles it, which finds the
  loop already compiled because parameters are arguments of the loop, not constants;
* ``"serial"``: one after the other, in this thread;
* ``"dask"``, a `distributed.Client`, or a scheduler address (``"tcp://host:8786"``):
  on Dask.  Without a client, a `distributed.LocalCluster` of ``workers`` processes is
  started and closed after.  An address that cannot be reached is an error before
  anything runs.  The study ships **the graph itself** to the workers (Dask pickles it
  with cloudpickle: elements are instances of importable classes, parameters pydantic
  models, relations static functions; the relations the inversion generates travel by
  value), once per worker (``scatter(..., broadcast=True)``); each worker process
  compiles it once and runs all its cases on that loop.  A real cluster's workers need
  the same packages installed (emr and the model's package).

A case runs the same code whatever the scheduler, so the results are the same, bit for
bit: the compiled loop is deterministic and no case sees another.
"""
from __future__ import annotations

import itertools
import math
import os
import threading
import time
import uuid
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from .cache import LRU
from .errors import EMRError, ParameterError
from .metrics import Metric, resolve
from .simulation import FIXED, Simulation

#: Prefixes of the case keys that are not parameters.
INITIAL, INPUT = "initial:", "input:"
#: Seconds to wait for a Dask scheduler before calling it unreachable.
CONNECT_TIMEOUT_S = 5.0
#: Keys of a case that are not ``element.parameter``.
SPECIAL = ("inputs", "t_end", "label")


class StudyError(EMRError):
    """A study that cannot run: no case, a bad key, a scheduler out of reach."""


@dataclass(frozen=True)
class Case:
    """One run of a study: what it changes from the study's defaults.

    Attributes
    ----------
    params : dict
        ``{"element.parameter": value}``.
    initial : dict
        ``{"element.state": value}``.
    inputs : dict
        ``{"element.input": value}``, over the study's inputs.
    t_end : float, optional
        End time [s]; the study's by default.
    label : str
        A name for the case's inputs (a cycle), the coordinate of an ``"inputs"`` axis.
    """

    params: Mapping[str, Any] = field(default_factory=dict)
    initial: Mapping[str, float] = field(default_factory=dict)
    inputs: Mapping[str, Any] = field(default_factory=dict)
    t_end: float | None = None
    label: str = ""

    @classmethod
    def of(cls, spec) -> Case:
        """A case from a `Case` or a flat mapping of keys (see the module docstring)."""
        if isinstance(spec, Case):
            return spec
        if not isinstance(spec, Mapping):
            raise StudyError(f"case {spec!r}: give a Case or a mapping of 'element.parameter' to values")
        params, initial, inputs, t_end, label = {}, {}, {}, None, ""
        for key, val in spec.items():
            key = str(key)
            if key == "inputs":
                inputs.update(dict(val))
            elif key == "t_end":
                t_end = float(val)
            elif key == "label":
                label = str(val)
            elif key.startswith(INITIAL):
                initial[key[len(INITIAL):]] = val
            elif key.startswith(INPUT):
                inputs[key[len(INPUT):]] = val
            else:
                params[key] = val
        return cls(params, initial, inputs, t_end, label)


def grid(axes: Mapping[str, Sequence]) -> list[Case]:
    """The cartesian product of ``axes``, first axis slowest, last fastest.

    Parameters
    ----------
    axes : mapping
        Case key (see the module docstring) → the values it takes.  The values of an
        ``"inputs"`` axis are a dict ``{label: inputs}``.

    Raises
    ------
    StudyError
        No axis, or an axis without values.

    A zipped axis, keyed by a tuple of keys, takes tuples of as many values: its keys
    move together over the one axis.

    Examples
    --------
    >>> [c.params for c in grid({"a.x": [1, 2], "b.y": [10, 20]})]
    [{'a.x': 1, 'b.y': 10}, {'a.x': 1, 'b.y': 20}, {'a.x': 2, 'b.y': 10}, {'a.x': 2, 'b.y': 20}]
    >>> [c.params for c in grid({("a.x", "b.x"): [(1, 1), (2, 2)]})]
    [{'a.x': 1, 'b.x': 1}, {'a.x': 2, 'b.x': 2}]
    """
    if not axes:
        raise StudyError("empty grid: give at least one axis {key: [values]}")
    keys, values = [], []
    for key, vals in axes.items():
        if key == "inputs":
            if not isinstance(vals, Mapping):
                raise StudyError("grid axis 'inputs': give a dict {label: inputs}")
            vals = [("__label__", k, v) for k, v in vals.items()]
        vals = list(vals)
        if not vals:
            raise StudyError(f"empty grid: axis '{key}' has no values")
        if isinstance(key, tuple):
            if "inputs" in key or len(key) < 2:
                raise StudyError(f"grid axis {key!r}: a zipped axis takes two keys or more, 'inputs' not among them")
            for v in vals:
                if not isinstance(v, (tuple, list)) or len(v) != len(key):
                    raise StudyError(f"zipped grid axis {key!r}: value {v!r} is not a tuple of {len(key)} "
                                     "values, one per key")
        keys.append(key)
        values.append(vals)
    cases = []
    for combo in itertools.product(*values):
        spec: dict[str, Any] = {}
        for key, val in zip(keys, combo):
            if key == "inputs":
                spec["label"], spec["inputs"] = val[1], val[2]
            elif isinstance(key, tuple):
                spec.update(zip(key, val))
            else:
                spec[key] = val
        cases.append(Case.of(spec))
    return cases


@dataclass
class Outcome:
    """What one case sends back: its metrics, the columns asked for, its error."""

    index: int
    metrics: dict[str, float]
    columns: dict[str, np.ndarray]
    t: np.ndarray | None
    error: str | None
    wall_s: float


class _Plan:
    """Everything a worker needs to run cases: the graph, how to compile and run it.

    Pickled to Dask workers; each process compiles it once, keyed by ``token``.
    """

    def __init__(self, graph, compile_options: dict, inputs: dict, initial: dict, t_end: float,
                 log: dict, metrics: list[Metric], columns: list[str]):
        self.token = uuid.uuid4().hex
        self.graph = graph
        self.compile_options = compile_options
        self.inputs = inputs
        self.initial = initial
        self.t_end = t_end
        self.log = log
        self.metrics = metrics
        self.columns = columns
        self._blob: bytes | None = None

    def __reduce__(self):
        # the relations the inversion generates hold parameter tuples of the elements they
        # invert; their named-tuple classes exist in a process once it has made them
        # (emr.params): the receiving process makes them first, then reads the plan
        import cloudpickle

        kinds = list({type(el.params): None for el in self.graph.elements.values()})
        if self._blob is None:
            # pickled once: cloudpickle looks up the module of every generated relation
            # (about a second for the closed FCHEV loop), and a plan does not change
            self._blob = cloudpickle.dumps({k: v for k, v in self.__dict__.items() if k != "_blob"})
        return _unpickle_plan, (kinds, self._blob)


def _unpickle_plan(kinds: list, state: bytes) -> _Plan:
    import cloudpickle

    from .params import _tuple_type

    for cls in kinds:
        _tuple_type(cls, tuple(cls.model_fields))
    plan = _Plan.__new__(_Plan)
    plan.__dict__.update(cloudpickle.loads(state))
    plan._blob = state
    return plan


_LOCK = threading.Lock()
KEEP_PLANS = 8
#: Compiled base simulations of the plans this process has run, by token (the last few).
_SIMS = LRU("emr.study.simulations", KEEP_PLANS)


def _keep(token: str, sim) -> None:
    _SIMS[token] = sim


def _base(plan: _Plan):
    sim = _SIMS.get(plan.token)
    if sim is None:
        with _LOCK:
            sim = _SIMS.get(plan.token)
            if sim is None:
                sim = plan.graph.compile(**plan.compile_options)
                _warm(sim)
                _keep(plan.token, sim)
    return sim


def _warm(sim) -> None:
    # the first run of a compiled loop compiles it: once, here, not in every thread.  A
    # table of one point has the types of any table, so constant inputs compile the loop
    from .errors import SimulationError

    if sim.method in FIXED and sim.engine == "numba":
        # with zero inputs: not the run whose initial state the step check must look at
        due, sim._step_check = getattr(sim, "_step_check", False), False
        try:
            sim.run(sim.dt, {q: 0.0 for q in sim.inputs}, log_every=1)
        except SimulationError:
            pass  # compiled all the same
        finally:
            sim._step_check = due


def _variant(base, plan: _Plan, params: Mapping[str, Any]):
    # a parameter is an argument of the compiled loop: the graph built again with the new
    # values compiles to the same source and relations, which the build cache has already
    g = base.graph.copy()
    by_element: dict[str, dict] = {}
    for key, val in params.items():
        el, _, name = key.partition(".")
        by_element.setdefault(el, {})[name] = val
    for el, changes in by_element.items():
        try:
            new = g[el].with_params(**changes)
        except ParameterError:
            raise
        except Exception as exc:  # noqa: BLE001 - pydantic's ValidationError, a model's own check
            text = "; ".join(str(exc).splitlines()[:3])
            raise ParameterError(f"parameters {changes} of element '{el}' refused: {text}") from None
        g.replace(el, new)
    return g.compile(**plan.compile_options)


def _ties(graph, tie) -> dict[str, list[str]]:
    # {leader: [followers]}: a follower has one leader, a leader follows no one
    if not tie:
        return {}
    if not isinstance(tie, Mapping):
        raise StudyError(f"study of graph '{graph.name}': tie takes {{'element.parameter': ['element.parameter', "
                         f"...]}}, not {tie!r}")
    out: dict[str, list[str]] = {}
    seen: dict[str, str] = {}
    for lead, followers in tie.items():
        followers = [followers] if isinstance(followers, str) else list(followers)
        for f in followers:
            if f == lead or f in seen or f in tie:
                why = ("to itself" if f == lead else f"to '{seen[f]}' already" if f in seen else
                       "while it leads a tie of its own")
                raise StudyError(f"study of graph '{graph.name}': tie of '{f}' {why}: a parameter follows one "
                                 "leader, which follows none")
            seen[f] = lead
        out[str(lead)] = [str(f) for f in followers]
    return out


def run_case(plan: _Plan, index: int, case: Case) -> Outcome:
    """Run one case of ``plan``; any error is recorded in the outcome, not raised."""
    t0 = time.perf_counter()
    try:
        base = _base(plan)
        sim = _variant(base, plan, case.params) if case.params else base
        inputs = {**plan.inputs, **dict(case.inputs)}
        initial = {**plan.initial, **dict(case.initial)} or None
        t_end = case.t_end if case.t_end is not None else plan.t_end
        res = sim.run(t_end, inputs, initial=initial, **plan.log)
        metrics = {m.name: float(m(res)) for m in plan.metrics}
        cols = {n: np.array(res[n]) for n in plan.columns}
        t = np.array(res.t) if plan.columns else None
        return Outcome(index, metrics, cols, t, None, time.perf_counter() - t0)
    except Exception as exc:  # noqa: BLE001 - recorded: one case does not stop the others
        msg = f"{type(exc).__name__}: {exc}"
        return Outcome(index, {m.name: math.nan for m in plan.metrics}, {}, None, msg, time.perf_counter() - t0)


def _prepare(plan: _Plan) -> None:
    _base(plan)  # on a Dask worker: compiled and kept, nothing sent back


class Study:
    """Many runs of one graph (see the module docstring).

    Parameters
    ----------
    model : Graph or Simulation
        The graph, or a graph compiled already (its step, method and options are reused,
        and its compiled loop, on threads).
    cases : iterable of Case or mapping
        The cases, in order (`grid` makes a grid).
    inputs : dict, optional
        Inputs of every case (``graph.meta["inputs"]`` by default).
    t_end : float, optional
        End time of every case [s] (``graph.meta["t_end"]`` by default).
    initial : dict, optional
        Initial states of every case.
    metrics : list
        Metrics computed on each run (`emr.metrics.resolve`).
    columns : list of str
        Logged variables each case sends back whole (none by default).
    log_dt, log_every : float, int, optional
        Log interval of the runs (see `Simulation.run`; ``graph.meta["log_dt"]`` by default).
    dt, method : optional
        Step and method for a graph (``graph.meta`` ``dt``/``method``, else 1e-4 s Euler).
    tie : mapping, optional
        ``{"leader": ["follower", ...]}``, parameters ``element.parameter`` that move
        together: in every case each follower takes its leader's value (module docstring).
    **compile_options
        Other options of `Graph.compile` (``audit``, ``engine``, ...).

    Raises
    ------
    StudyError, ParameterError, InputError, MetricError
        No case; a key naming no element, parameter, state or input; an unknown metric or
        column; a tie naming no parameter, a parameter tied twice, a case setting a
        follower apart from its leader — before anything runs.
    """

    def __init__(self, model, cases: Iterable, *, inputs: Mapping | None = None, t_end: float | None = None,
                 initial: Mapping | None = None, metrics: Sequence = (), columns: Sequence[str] = (),
                 log_dt: float | None = None, log_every: int | None = None, dt: float | None = None,
                 method: str | None = None, tie: Mapping[str, Sequence[str]] | None = None, **compile_options):
        from .graph import Graph

        self._sim = None
        if isinstance(model, Simulation):
            self._sim = model
            graph = model.graph
            backend = getattr(model, "backend", "numba")
            opts = {"dt": model.dt, "method": model.method, "backend": backend,
                    "engine": "numba" if backend == "c" else model.engine,
                    "audit": bool(model.layout.audit), "rtol": model.rtol, "atol": model.atol,
                    "max_wall_s": model.max_wall_s}
            opts.update(compile_options)
        elif isinstance(model, Graph):
            graph = model
            opts = {"dt": dt if dt is not None else float(graph.meta.get("dt", 1e-4)),
                    "method": method or graph.meta.get("method", "euler"), **compile_options}
        else:
            raise StudyError(f"a study runs a Graph or a Simulation, not {type(model).__name__}")
        self.graph = graph
        self.cases = [Case.of(c) for c in cases]
        if not self.cases:
            raise StudyError(f"study of graph '{graph.name}': no case to run (an empty list or grid)")
        inputs = dict(graph.meta.get("inputs", {}) if inputs is None else inputs)
        t_end = float(t_end if t_end is not None else graph.meta.get("t_end", math.nan))
        if not math.isfinite(t_end) and any(c.t_end is None for c in self.cases):
            raise StudyError(f"study of graph '{graph.name}': give t_end (the graph's meta has none)")
        self.metrics = [resolve(m, graph) for m in metrics]
        names = [m.name for m in self.metrics]
        dup = sorted({n for n in names if names.count(n) > 1})
        if dup:
            raise StudyError(f"study of graph '{graph.name}': metric(s) {', '.join(dup)} given twice")
        self.tie = _ties(graph, tie)
        self._check_keys(inputs, dict(initial or {}), list(columns),
                         [k for lead, fs in self.tie.items() for k in (lead, *fs)])
        self.cases = [self._tied(i, c) for i, c in enumerate(self.cases)]
        if log_dt is None and log_every is None:
            log_dt = graph.meta.get("log_dt")
        log = {"log_dt": log_dt, "log_every": log_every}
        self.plan = _Plan(graph, opts, inputs, dict(initial or {}), t_end, log, self.metrics, list(columns))

    grid = staticmethod(grid)

    # --- checks before anything runs ------------------------------------------------
    def _tied(self, index: int, case: Case) -> Case:
        # the followers take the leader's value: the case's, or the graph's
        if not self.tie:
            return case
        params = dict(case.params)
        for lead, followers in self.tie.items():
            el, _, name = lead.partition(".")
            value = params.get(lead, getattr(self.graph[el].params, name))
            for f in followers:
                if f in params and params[f] != value:
                    raise StudyError(f"study of graph '{self.graph.name}': case {index} sets '{f}' = {params[f]!r}, "
                                     f"but it is tied to '{lead}' = {value!r} (tie={{{lead!r}: [...]}}): "
                                     "drop the follower from the case or the tie")
                fel, _, fname = f.partition(".")
                if f in params or lead in params or getattr(self.graph[fel].params, fname) != value:
                    params[f] = value
        return Case(params, case.initial, case.inputs, case.t_end, case.label)

    def _check_keys(self, inputs, initial, columns, tied=()) -> None:
        g = self.graph
        vg = g.variables()
        states = set(vg.states()) | {q for q, v in vg.vars.items() if v.role == "discrete"}
        known_inputs = set(vg.inputs())
        problems = []
        in_cases = {k for c in self.cases for k in c.params}
        for key in _ordered([*sorted(in_cases), *tied]):
            el, _, name = key.partition(".")
            where = "" if key in in_cases else "tie "
            if el not in g.elements or not name:
                problems.append(f"{where}'{key}': no element '{el}' in graph '{g.name}' (give 'element.parameter')")
                continue
            fields = type(g[el].params).model_fields
            if name not in fields:
                problems.append(f"{where}'{key}': element '{el}' ({type(g[el]).__name__}) has no parameter '{name}' "
                                f"(parameters: {', '.join(fields) or 'none'})")
        for key in sorted({k for c in self.cases for k in c.initial} | set(initial)):
            if vg.alias.get(key) not in states:
                problems.append(f"'{INITIAL}{key}': not a state of graph '{g.name}'")
        for key in sorted({k for c in self.cases for k in c.inputs} | set(inputs)):
            if vg.alias.get(key) not in known_inputs:
                problems.append(f"'{INPUT}{key}': not an input of graph '{g.name}' "
                                f"(inputs: {', '.join(sorted(known_inputs)) or 'none'})")
        for name in columns:
            if name not in vg.alias:
                problems.append(f"column '{name}': graph '{g.name}' has no variable '{name}'")
        if problems:
            raise StudyError(f"study of graph '{g.name}': " + "; ".join(problems))

    # --- running --------------------------------------------------------------------
    def run(self, scheduler=None, *, workers: int | None = None, client=None, progress: bool = True,
            cluster_options: Mapping | None = None) -> StudyResult:
        """Run every case and gather the outcomes in case order.

        Parameters
        ----------
        scheduler : {"threads", "serial", "dask"}, str address or distributed.Client, optional
            Where the cases run (module docstring); ``"threads"`` by default, ``"dask"``
            when ``client`` is given.
        workers : int, optional
            Threads, or the processes of the `LocalCluster` started for ``"dask"``; one
            per core by default.
        client : distributed.Client, optional
            An existing client (the same as ``scheduler=client``).
        progress : bool
            A progress bar over the cases (tqdm, on stderr).
        cluster_options : mapping, optional
            Options of the `LocalCluster` (``{"processes": False}``: workers as threads).

        Raises
        ------
        StudyError
            An unknown scheduler, or a Dask scheduler that cannot be reached — before any case runs.
        """
        if client is not None:
            scheduler = client
        if scheduler is None:
            scheduler = "threads"
        n = workers or _cores()
        if n < 1:
            raise StudyError(f"workers must be >= 1 (got {workers})")
        t0 = time.perf_counter()
        if isinstance(scheduler, str) and scheduler in ("threads", "serial"):
            self.compile()
            outcomes = self._run_local(scheduler, n, progress)
        else:
            outcomes = self._run_dask(scheduler, n, progress, dict(cluster_options or {}))
        return StudyResult(self, outcomes, time.perf_counter() - t0)

    def compile(self, client=None) -> float:
        """Compile the loop before any case runs; returns the seconds it took.

        Without ``client``, in this process (threads and serial runs share it); with a
        `distributed.Client`, once on every worker (``run`` compiles where it is missing).
        """
        t0 = time.perf_counter()
        if client is not None:
            client.run(_prepare, self.plan)
            return time.perf_counter() - t0
        if self._sim is not None and self.plan.token not in _SIMS:
            _warm(self._sim)
            with _LOCK:
                _keep(self.plan.token, self._sim)
        _base(self.plan)
        return time.perf_counter() - t0

    def _bar(self, progress: bool):
        from tqdm import tqdm

        return tqdm(total=len(self.cases), unit="case", desc=f"study {self.graph.name}", disable=not progress)

    def _run_local(self, scheduler: str, n: int, progress: bool) -> list[Outcome]:
        out: list[Outcome | None] = [None] * len(self.cases)
        with self._bar(progress) as bar:
            if scheduler == "serial" or n == 1:
                for i, case in enumerate(self.cases):
                    out[i] = run_case(self.plan, i, case)
                    bar.update(1)
            else:
                from concurrent.futures import ThreadPoolExecutor, as_completed

                with ThreadPoolExecutor(max_workers=n, thread_name_prefix="emr-study") as pool:
                    futs = [pool.submit(run_case, self.plan, i, c) for i, c in enumerate(self.cases)]
                    for f in as_completed(futs):
                        o = f.result()
                        out[o.index] = o
                        bar.update(1)
        return out

    def _run_dask(self, scheduler, n: int, progress: bool, cluster_options: dict) -> list[Outcome]:
        client, cluster = _connect(scheduler, n, cluster_options)
        try:
            from distributed import as_completed

            plan = client.scatter(self.plan, broadcast=True, hash=False)
            futs = [client.submit(run_case, plan, i, c, pure=False) for i, c in enumerate(self.cases)]
            out: list[Outcome | None] = [None] * len(self.cases)
            with self._bar(progress) as bar:
                for f in as_completed(futs):
                    o = f.result()
                    out[o.index] = o
                    f.release()
                    bar.update(1)
            return out
        finally:
            if cluster is not None:
                client.close()
                cluster.close()


def _cores() -> int:
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:  # pragma: no cover - not on Linux
        return os.cpu_count() or 1


def _connect(scheduler, n: int, cluster_options: dict):
    """A Dask client for ``scheduler`` and the cluster started for it (None if given)."""
    # a dependency (pyproject.toml: dask[distributed]), imported at the first Dask run rather
    # than with emr: importing it takes about a second
    from distributed import Client, LocalCluster

    if isinstance(scheduler, Client):
        return scheduler, None
    if scheduler == "dask":
        opts = {"n_workers": n, "threads_per_worker": 1, "processes": True, "dashboard_address": ":0"}
        opts.update(cluster_options)
        cluster = LocalCluster(**opts)
        return Client(cluster), cluster
    if isinstance(scheduler, str) and scheduler not in ("threads", "serial"):
        address = scheduler if "://" in scheduler else f"tcp://{scheduler}"
        try:
            client = Client(address, timeout=cluster_options.get("timeout", CONNECT_TIMEOUT_S))
        except (OSError, TimeoutError, ValueError) as exc:  # ValueError: an address without a port
            raise StudyError(f"cannot reach the Dask scheduler at '{scheduler}': {exc}") from None
        return client, None
    raise StudyError(f"unknown scheduler {scheduler!r}: use 'threads', 'serial', 'dask', a Dask scheduler "
                     "address or a distributed.Client")


def connect(scheduler, workers: int | None = None, **cluster_options):
    """A Dask client for ``scheduler`` and the cluster started for it (None if none was).

    ``scheduler`` is ``"dask"`` (a `distributed.LocalCluster` of ``workers`` processes, one
    thread each, the cores by default), a scheduler address, or a `distributed.Client`
    (returned as it is).  The caller closes what it got: the client unless it gave it, the
    cluster if any.  For batch work that is not a `Study` (the legs of a fleet's day).

    Raises
    ------
    StudyError
        An unknown scheduler, an unreachable address.
    """
    return _connect(scheduler, workers or _cores(), cluster_options)


def check_scheduler(address: str, timeout: float | None = None) -> None:
    """Raise `StudyError` when the Dask scheduler at ``address`` cannot be reached
    within ``timeout`` seconds (`CONNECT_TIMEOUT_S` by default)."""
    client, _ = _connect(address, 1, {"timeout": CONNECT_TIMEOUT_S if timeout is None else timeout})
    client.close()


class StudyResult:
    """The outcomes of a study, in case order.

    Attributes
    ----------
    cases : list of Case
    outcomes : list of Outcome
    wall_s : float
        Wall time of the whole study [s].
    """

    def __init__(self, study: Study, outcomes: list[Outcome], wall_s: float):
        self.study = study
        self.cases = study.cases
        self.outcomes = outcomes
        self.wall_s = wall_s

    @property
    def errors(self) -> dict[int, str]:
        """``{case index: error message}`` of the cases that failed."""
        return {o.index: o.error for o in self.outcomes if o.error is not None}

    def coordinates(self) -> dict[str, list]:
        """Per case, the value of every key some case sets (the graph's value where it does not)."""
        g = self.study.graph
        plan = self.study.plan
        coords: dict[str, list] = {}
        for key in _ordered(k for c in self.cases for k in c.params):
            el, _, name = key.partition(".")
            base = getattr(g[el].params, name)
            coords[key] = [c.params.get(key, base) for c in self.cases]
        for key in _ordered(k for c in self.cases for k in c.initial):
            coords[INITIAL + key] = [c.initial.get(key, plan.initial.get(key, math.nan)) for c in self.cases]
        for key in _ordered(k for c in self.cases for k in c.inputs):
            vals = [c.inputs.get(key, plan.inputs.get(key, math.nan)) for c in self.cases]
            if all(isinstance(v, (int, float)) for v in vals):
                coords[INPUT + key] = vals
        if any(c.label for c in self.cases):
            coords["inputs"] = [c.label for c in self.cases]
        if any(c.t_end is not None for c in self.cases):
            coords["t_end"] = [c.t_end if c.t_end is not None else plan.t_end for c in self.cases]
        return coords

    @property
    def metrics(self):
        """One row per case: its coordinates, its metrics, ``error`` and ``wall_s``."""
        import pandas as pd

        table = {**self.coordinates()}
        for m in self.study.metrics:
            table[m.name] = [o.metrics[m.name] for o in self.outcomes]
        table["error"] = [o.error or "" for o in self.outcomes]
        table["wall_s"] = [o.wall_s for o in self.outcomes]
        df = pd.DataFrame(table, index=pd.RangeIndex(len(self.cases), name="case"))
        df.attrs = {"graph": self.study.graph.name, "units": {m.name: m.unit for m in self.study.metrics}}
        return df

    @property
    def dataset(self):
        """An `xarray.Dataset` over ``case`` (and ``t`` for the columns asked for)."""
        import xarray as xr

        coords = {"case": np.arange(len(self.cases))}
        for key, vals in self.coordinates().items():
            coords[key] = ("case", np.asarray(vals))
        data = {}
        for m in self.study.metrics:
            data[m.name] = xr.Variable("case", np.array([o.metrics[m.name] for o in self.outcomes]),
                                       attrs={"units": m.unit, "description": f"metric {m.name}"})
        data["error"] = xr.Variable("case", np.array([o.error or "" for o in self.outcomes], dtype=object),
                                    attrs={"description": "error of the case, empty if it ran"})
        data["wall_s"] = xr.Variable("case", np.array([o.wall_s for o in self.outcomes]),
                                     attrs={"units": "s", "description": "wall time of the case"})
        ds = xr.Dataset(data, coords=coords, attrs={"graph": self.study.graph.name})
        if self.study.plan.columns:
            ds = ds.merge(self._columns(xr))
        return ds

    def _columns(self, xr):
        g = self.study.graph
        vg = g.variables()
        ts = [o.t for o in self.outcomes if o.t is not None]
        same = bool(ts) and all(t.shape == ts[0].shape and np.array_equal(t, ts[0]) for t in ts)
        t = ts[0] if same else (np.unique(np.concatenate(ts)) if ts else np.zeros(0))
        data = {}
        for name in self.study.plan.columns:
            arr = np.full((len(self.cases), t.size), np.nan)
            for o in self.outcomes:
                if o.t is None:
                    continue
                arr[o.index] = o.columns[name] if same else np.interp(t, o.t, o.columns[name], np.nan, np.nan)
            info = vg.vars.get(vg.alias[name])
            data[name] = xr.Variable(("case", "t"), arr, attrs={"units": info.unit if info else "-",
                                                                 "description": info.description if info else ""})
        return xr.Dataset(data, coords={"t": ("t", t, {"units": "s"})})

    def save(self, folder) -> list:
        """Write ``metrics.csv`` and ``study.nc`` into ``folder``; returns their paths."""
        from pathlib import Path

        from .export import write_netcdf

        folder = Path(folder)
        try:
            folder.mkdir(parents=True, exist_ok=True)
            csv = folder / "metrics.csv"
            self.metrics.to_csv(csv)
            nc = write_netcdf(self.dataset, folder / "study.nc")
        except OSError as exc:
            raise EMRError(f"cannot write the study to '{folder}': {exc.strerror or exc}") from None
        return [csv, nc]

    def __repr__(self) -> str:
        return (f"StudyResult({self.study.graph.name!r}, {len(self.cases)} cases, {len(self.errors)} failed, "
                f"{self.wall_s:.2f} s)")


def _ordered(keys) -> list[str]:
    return list(dict.fromkeys(keys))


def pareto_front(x: Sequence[float], y: Sequence[float]) -> np.ndarray:
    """Indices of the points no other point beats on both ``x`` and ``y`` (both minimised).

    NaN points (failed cases) are never on the front.

    >>> pareto_front([1, 2, 3, 2], [3, 1, 2, 2]).tolist()
    [0, 1]
    """
    x, y = np.asarray(x, float), np.asarray(y, float)
    ok = np.isfinite(x) & np.isfinite(y)
    front = []
    for i in np.nonzero(ok)[0]:
        beaten = ok & (x <= x[i]) & (y <= y[i]) & ((x < x[i]) | (y < y[i]))
        if not beaten.any():
            front.append(i)
    return np.array(front, dtype=int)


__all__ = [
    "INITIAL",
    "INPUT",
    "Case",
    "Outcome",
    "Study",
    "StudyError",
    "StudyResult",
    "check_scheduler",
    "connect",
    "grid",
    "pareto_front",
    "run_case",
]
