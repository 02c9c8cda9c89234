"""Results of a run: every state, link variable and power by name; the energy audit; CSV.

The energy audit closes, per element, the balance

.. math:: E_{in} + E_{supplied} = E_{out} + \\Delta E_{stored} + E_{lost}

where :math:`E_{in}, E_{out}` integrate the powers of the element's ``in`` and ``out``
links, :math:`E_{supplied}` the power a source draws from its internal reservoir,
:math:`E_{lost}` its ``loss`` relation and :math:`\\Delta E_{stored}` the change of its
``stored`` relation.  The integrals are states of the run, integrated by the same
method as the model, so the error left is the integrator's.

A loss fed to an element that takes it as a power input (``g.feed("heat.P",
"bat.loss")``: a `emr.library.HeatSource` declares ``power_inputs = ("P",)``) is
*transferred*: the battery's row keeps it as lost and marks it ``transferred`` to the
heat source, whose row keeps it as supplied and marks it ``received`` from the battery;
the graph's totals (`EnergyAudit.totals`) count that energy once, where it finally
leaves (an ambient) or stays (a heat capacity).
"""
from __future__ import annotations

import csv
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .errors import EMRError


@dataclass
class AuditRow:
    """Energy balance of one element over a run [J]."""

    element: str
    kind: str
    e_in: float
    e_out: float
    supplied: float
    stored: float
    lost: float
    checked: bool
    #: energy of its loss fed to other elements as their supplied power [J], and to whom
    transferred: float = 0.0
    transferred_to: tuple[str, ...] = ()
    #: energy of its supplied power that is another element's loss [J], and whose
    received: float = 0.0
    received_from: tuple[str, ...] = ()

    @property
    def error(self) -> float:
        """Balance residual ``in + supplied - out - stored - lost`` [J]."""
        return self.e_in + self.supplied - self.e_out - self.stored - self.lost

    @property
    def scale(self) -> float:
        """Largest energy term, for a relative error [J]."""
        return max(abs(self.e_in), abs(self.e_out), abs(self.supplied), abs(self.stored), abs(self.lost), 1e-12)

    @property
    def relative_error(self) -> float:
        """``|error| / scale``."""
        return abs(self.error) / self.scale


class EnergyAudit(list):
    """Per-element energy balances; ``str()`` prints a table."""

    @property
    def max_relative_error(self) -> float:
        """Largest relative balance error among checked elements."""
        vals = [r.relative_error for r in self if r.checked]
        return max(vals) if vals else 0.0

    def totals(self) -> dict[str, float]:
        """The graph's balance [J]: ``supplied`` from reservoirs, ``lost``, ``stored``, ``error``.

        An energy transferred from one element's loss to another's supply (see the module
        docstring) is counted once: neither lost by the first nor supplied by the second.
        The links cancel, each counted out of one element and into another, so
        ``error = supplied - lost - stored``, the sum of the rows' errors.
        """
        moved = sum(r.transferred for r in self)
        supplied = sum(r.supplied for r in self) - sum(r.received for r in self)
        lost = sum(r.lost for r in self) - moved
        stored = sum(r.stored for r in self)
        links = sum(r.e_in - r.e_out for r in self)
        return {"supplied": supplied, "lost": lost, "stored": stored, "transferred": moved,
                "error": links + supplied - lost - stored}

    def row(self, element: str) -> AuditRow:
        """The row of one element."""
        for r in self:
            if r.element == element:
                return r
        raise KeyError(f"no element '{element}' in the energy audit")

    def _repr_html_(self) -> str:
        from .display import audit_html
        return audit_html(self)

    def __str__(self) -> str:
        head = f"{'element':<14}{'kind':<18}{'in [J]':>13}{'supplied':>13}{'out [J]':>13}{'stored':>13}" \
               f"{'lost':>13}{'rel.err':>10}"
        lines = [head]
        for r in self:
            err = f"{r.relative_error:10.2e}" if r.checked else f"{'—':>10}"
            lines.append(f"{r.element:<14}{r.kind:<18}{r.e_in:13.5g}{r.supplied:13.5g}{r.e_out:13.5g}"
                         f"{r.stored:13.5g}{r.lost:13.5g}{err}")
        for r in self:
            if r.transferred:
                lines.append(f"  {r.transferred:.5g} J lost by {r.element} transferred to "
                             f"{', '.join(r.transferred_to)} (counted once in the totals)")
        return "\n".join(lines)


def _mark_transfers(rows: EnergyAudit, graph, alias: dict[str, str], integ: dict) -> None:
    # a power input fed from another element's loss takes that loss as its supply: the
    # energy is the integral of the loss the audit already holds
    by_name = {r.element: r for r in rows}
    for target, source in graph.feeds.items():
        name, _, local = target.partition(".")
        el = graph.elements.get(name)
        canon = alias.get(source, source)
        owner, _, what = canon.partition(".")
        if el is None or local not in getattr(el, "power_inputs", ()) or what != "loss":
            continue
        if ("loss", owner) not in integ or owner not in by_name or name not in by_name:
            continue
        energy = integ[("loss", owner)]
        giver, taker = by_name[owner], by_name[name]
        giver.transferred += energy
        giver.transferred_to += (name,)
        taker.received += energy
        taker.received_from += (owner,)


class Result:
    """Logged run of a `Simulation`, or one read back from a file (`Result.load`).

    ``res["chassis.v"]`` gives a variable over the logged times ``res.t`` (any qualified
    name: canonical, an alias such as a received variable, a fed input).  `names` are the
    columns of ``data``; `aliases` the other names ``res[...]`` takes, each the same
    column as its canonical variable (``bat.i`` is the current the inductor imposes).
    `saturations` lists the stretches where a control block's output sat at its limit
    longer than its loop's settling time (`emr.saturation`; empty for a result read back).
    """

    def __init__(self, sim, data: np.ndarray, info: dict):
        self._sim = sim
        self.graph = sim.graph if sim is not None else None
        self.layout = sim.layout if sim is not None else None
        self.data = data
        self.info = dict(info)
        self.saturations: list[dict] = []
        self._audit: dict[str, int] | None = None
        # a result read from a file has no simulation: what it needs was saved (`_Saved`)
        self._saved: _Saved | None = None

    @property
    def graph_name(self) -> str:
        """Name of the graph that ran (also for a result read from a file)."""
        return self._saved.graph if self._saved is not None else self.graph.name

    @property
    def t(self) -> np.ndarray:
        """Logged times [s]."""
        return self.data[:, 0]

    @property
    def names(self) -> list[str]:
        """The name of every column of ``data``, in order: ``t``, the states, the energy
        integrals of the audit (`emr.export.audit_names`), the other variables."""
        if self._saved is not None:
            return list(self._saved.names)
        return ["t"] + list(self.layout.states) + list(self._audit_columns()) + list(self.layout.values)

    @property
    def aliases(self) -> dict[str, str]:
        """The names ``res[...]`` takes that are not columns of ``data``, each mapped to
        the column it reads: a received variable to the variable the other side imposes
        (``{"bat.i": "L.i"}``), a fed input to the variable it reads."""
        if self._saved is not None:
            return dict(self._saved.aliases)
        cols = set(self.names)
        out = {}
        for q, canon in self.layout.alias.items():
            if q not in cols and (canon == "t" or canon in self.layout._sidx or canon in self.layout._vidx):
                out[q] = canon
        return out

    def _audit_columns(self) -> dict[str, int]:
        if self._audit is None:
            if self._saved is not None:
                self._audit = {}
            else:
                from .export import audit_names

                self._audit = {n: 1 + self.layout.nx + m for m, n in enumerate(audit_names(self))}
        return self._audit

    def keys(self) -> list[str]:
        """Same as `names`."""
        return list(self.names)

    def __iter__(self):
        return iter(self.names)

    def __contains__(self, name) -> bool:
        return isinstance(name, str) and self.has(name)

    def has(self, name: str) -> bool:
        """Whether ``name`` is a column (a variable, an alias of one, an audit integral)."""
        if self._saved is not None:
            return name in self._saved.index
        return name in self.layout.alias or name in self._audit_columns()

    def _col(self, name: str) -> int:
        if self._saved is not None:
            if isinstance(name, str) and name in self._saved.index:
                return self._saved.index[name]
        else:
            try:
                return self.layout.column(self.layout.alias[name])
            except (KeyError, TypeError):
                if isinstance(name, str) and name in self._audit_columns():
                    return self._audit[name]
        raise EMRError(f"result of graph '{self.graph_name}' has no variable '{name}' "
                       f"(try one of: {', '.join(self.names[:12])}, ...)") from None

    def __getitem__(self, name: str) -> np.ndarray:
        return self.data[:, self._col(name)]

    def final(self, name: str) -> float:
        """Last logged value of a variable."""
        return float(self.data[-1, self._col(name)])

    def final_state(self) -> dict[str, float]:
        """Every state at the end of the run."""
        states = self._saved.states if self._saved is not None else self.layout.states
        return {q: self.final(q) for q in states}

    def unit(self, name: str) -> str:
        """Unit of a column."""
        if self._saved is not None:
            self._col(name)
            return self._saved.units.get(name, "")
        if name not in self.layout.alias and self.has(name):
            return "J"
        canon = self.layout.alias[name]
        info = self._sim.vg.vars.get(canon)
        return "s" if canon == "t" else (info.unit if info else "-")

    def description(self, name: str) -> str:
        """What a column holds, in words.

        A received variable is described from the side of the element that receives it
        (``bat.i``: "i received by 'bat' on its port 'out', imposed by 'L.i' (inductor
        current)"), a fed input as what it is and what feeds it; a variable a port
        imposes names its element as well as its port.
        """
        if self._saved is not None:
            self._col(name)
            return self._saved.descriptions.get(name, "")
        if name not in self.layout.alias and self.has(name):
            from .export import audit_description

            return audit_description(self, name)
        self._col(name)  # an unknown name raises, naming the graph
        canon = self.layout.alias[name]
        if canon == "t":
            return "time"
        own = self._own_description(canon)
        if name == canon:
            return own
        vars_ = self._sim.vg.vars
        if name in vars_:  # an input fed by a signal
            mine = vars_[name]
            what = mine.description or mine.local
            return f"{what} (input of '{mine.element}'), fed by '{canon}'" + (f" ({own})" if own else "")
        el_name, _, local = name.partition(".")
        el = self.graph.elements.get(el_name)
        port = next((pn for pn, p in el.ports.items() if p.received == local), None) if el is not None else None
        if port is None:
            return own
        return f"{local} received by '{el_name}' on its port '{port}', imposed by '{canon}'" + (
            f" ({own})" if own else "")

    def _own_description(self, canon: str) -> str:
        info = self._sim.vg.vars.get(canon)
        if info is None:
            return ""
        text = info.description
        # a port's variable is declared as "<symbol> on port '<port>'": which element's
        # port it is must be said, or a received alias seems to name a port of its own
        if text.endswith("'") and " on port '" in text:
            text += f" of '{info.element}'"
        return text

    # --- powers and energy -----------------------------------------------------------
    def links(self) -> list[tuple[str, str, str, str, str]]:
        """Every link as ``(name, upstream element, its effort, its flow, downstream
        element)``, the effort and flow qualified on the upstream side (``"bat.u"``)."""
        if self._saved is not None:
            return [tuple(x) for x in self._saved.links]
        return [(str(ln), ln.up.element.name, f"{ln.up.element.name}.{ln.up.spec.effort}",
                 f"{ln.up.element.name}.{ln.up.spec.flow}", ln.down.element.name) for ln in self.graph.links]

    def _link(self, a: str, b: str):
        for ln in self.links():
            if (ln[1], ln[4]) in ((a, b), (b, a)):
                return ln
        raise EMRError(f"graph '{self.graph_name}' has no link between '{a}' and '{b}'")

    def power(self, a: str, b: str) -> np.ndarray:
        """Power on the link between elements ``a`` and ``b``, positive from ``a`` to ``b`` [W]."""
        _, up, effort, flow, _ = self._link(a, b)
        p = self[effort] * self[flow]
        return p if up == a else -p

    def link_powers(self) -> dict[str, np.ndarray]:
        """Power of every link, positive downstream [W]."""
        return {ln[0]: self.power(ln[1], ln[4]) for ln in self.links()}

    def energy_audit(self) -> EnergyAudit:
        """Per-element energy balance over the run (see the module docstring)."""
        if self._saved is not None:
            if self._saved.audit is None:
                raise EMRError(f"result of graph '{self.graph_name}' read from '{self._saved.path}' holds no "
                               "energy audit (compiled with audit=False, or a CSV file without its "
                               f"'{self._saved.path.name}.json' beside it)")
            return EnergyAudit(AuditRow(*row) for row in self._saved.audit)
        lay = self.layout
        if not lay.audit:
            raise EMRError(f"graph '{self.graph.name}' was compiled with audit=False: no energy audit")
        first, last = self.data[0], self.data[-1]
        integ = {}
        for m, (kind, owner, _) in enumerate(lay.audit):
            integ[(kind, owner)] = last[1 + lay.nx + m] - first[1 + lay.nx + m]
        rows = EnergyAudit()
        for el in self.graph.elements.values():
            if not el.ports:
                continue
            e_in = e_out = 0.0
            # keyed by the link's name: the graph is the one compiled (a snapshot), and a
            # link missing from the audit is an error, not another link's energy
            for ln in self.graph.links:
                if ln.down.element is el:
                    e_in += integ[("link", str(ln))]
                if ln.up.element is el:
                    e_out += integ[("link", str(ln))]
            lost = integ.get(("loss", el.name), 0.0)
            supplied = integ.get(("supplied", el.name), 0.0)
            stored = 0.0
            if "stored" in el.relations:
                stored = self._relation_at(el, "stored", last) - self._relation_at(el, "stored", first)
            checked = True
            if el.kind == "source" and "supplied" not in el.relations and "loss" not in el.relations:
                checked = False  # an ideal source: nothing independent to check
            rows.append(AuditRow(el.name, el.kind, e_in, e_out, supplied, stored, lost, checked))
        _mark_transfers(rows, self.graph, lay.alias, integ)
        return rows

    def _relation_at(self, el, rel, row) -> float:
        vals = []
        for a in el.relation_args(rel):
            if a == "t":
                vals.append(row[0])
            else:
                vals.append(row[self.layout.column(self.layout.alias[f"{el.name}.{a}"])])
        return float(el.relations[rel](el.params.as_tuple(), *vals))

    # --- export -----------------------------------------------------------------------
    def to_csv(self, path, names: list[str] | None = None) -> Path:
        """Write the log to CSV (a header of names with units, one row per logged time)."""
        path = Path(path)
        names = names or self.names + list(self.aliases)
        cols = [self._col(n) for n in names]
        try:
            path.parent.mkdir(parents=True, exist_ok=True)
            with path.open("w", newline="") as fh:
                w = csv.writer(fh)
                w.writerow([f"{n} [{self.unit(n)}]" for n in names])
                for row in self.data[:, cols]:
                    w.writerow([repr(float(x)) for x in row])
        except OSError as exc:
            raise EMRError(f"cannot write results to '{path}': {exc.strerror or exc}") from None
        return path

    def thinned(self, every: int) -> Result:
        """The same run keeping one logged row in ``every``, and the last."""
        keep = np.arange(0, self.data.shape[0], max(1, int(every)))
        if keep[-1] != self.data.shape[0] - 1:
            keep = np.append(keep, self.data.shape[0] - 1)
        out = Result(self._sim, self.data[keep], {**self.info, "log_every": self.info.get("log_every", 1) * every})
        out._saved = self._saved
        return out

    def to_pandas(self, names: list[str] | None = None):
        """The log as a `pandas.DataFrame` (see `emr.export.to_pandas`)."""
        from .export import to_pandas

        return to_pandas(self, names)

    def to_xarray(self, names: list[str] | None = None):
        """The log as an `xarray.Dataset` (see `emr.export.to_xarray`)."""
        from .export import to_xarray

        return to_xarray(self, names)

    def save(self, path, names: list[str] | None = None, compress: bool = False) -> Path:
        """Write the log to ``.nc``, ``.parquet`` or ``.csv``, by extension (`emr.export.save`)."""
        from .export import save

        return save(self, path, names, compress)

    @staticmethod
    def load(path) -> Result:
        """Read a log written by `save` back as a `Result` (`load_result`).

        Its columns, aliases, units, descriptions, run figures, states, links and energy
        audit are those of the result saved (a CSV file keeps them in ``<file>.csv.json``
        beside it); ``graph`` is None, and `model_data` holds the model file of the graph,
        saved with it.
        """

        return load_result(path)

    @property
    def model_data(self) -> dict | None:
        """The model file (`emr.modelfile.to_dict`) of the graph that ran: the live graph's,
        or the one saved in the metadata of a result read from a file; None when the graph
        cannot be written as a model file (an element type that is not registered) or was
        not saved with the result.  ``emr.Graph.from_dict``-style reading
        (`emr.modelfile.from_dict`) builds the graph again; `diagrams.view.graph_of` does.
        """
        from .export import model_data

        return model_data(self)

    def view(self, path=None, **options):
        """The run drawn on its EMR in the browser: one self-contained HTML page.

        Found through the entry point ``view`` of group ``emr.display``
        (`diagrams.view.view_result`): power links set by a time slider, the energy audit
        up to that time, time series on click, the energy flows of the run.  Returns an
        object that Jupyter shows inline; with ``path`` the page is also written there.

        Raises
        ------
        EMRError
            No viewer is installed, or the graph is not known (a result read from a file
            saved without its model: `model_data` is None).
        """
        from importlib.metadata import entry_points

        eps = [ep for ep in entry_points(group="emr.display") if ep.name == "view"]
        if not eps:
            raise EMRError(f"result of graph '{self.graph_name}': no viewer registered as entry point 'view' of "
                           "group 'emr.display'; install emr with its diagrams package")
        return eps[0].load()(self, path, **options)

    def summary(self) -> str:
        """A few lines: solver, steps, wall time, final states."""
        i = self.info
        lines = [(f"graph '{self.graph_name}': {i.get('method')} ({i.get('engine')}), dt = {i.get('dt')} s, "
                  f"{i.get('steps')} steps, {i.get('wall_s', 0):.3f} s wall, compile {i.get('compile_s', 0):.2f} s")]
        for q, val in self.final_state().items():
            lines.append(f"  {q:<24} = {val:.6g} {self.unit(q)}")
        return "\n".join(lines)

    def plot(self, *names: str, ax=None):
        """Plot logged variables against time, one axis per unit, labelled with its unit.

        ``res.plot("chassis.v", "ref.v")``; with no name, every state. Returns the figure
        (see `emr.display.plot_result`).
        """
        from .display import plot_result
        return plot_result(self, *names, ax=ax)

    def _repr_html_(self) -> str:
        from .display import result_html
        return result_html(self)

    def __repr__(self) -> str:
        return f"Result({self.graph_name!r}, {self.data.shape[0]} rows, t = {self.t[0]:g} … {self.t[-1]:g} s)"


@dataclass
class _Saved:
    """What a result read from a file knows in place of its simulation."""

    path: Path
    graph: str
    names: list[str]                 # the columns of ``data``, ``t`` first
    aliases: dict[str, str]          # other names, to the column each reads
    units: dict[str, str]
    descriptions: dict[str, str]
    states: list[str]
    links: list
    audit: list | None
    model: dict | None = None        # the model file of the graph that ran (emr.export.model_data)

    @property
    def index(self) -> dict[str, int]:
        out = {n: j for j, n in enumerate(self.names)}
        out.update({a: out[c] for a, c in self.aliases.items() if c in out})
        return out


def load_result(path):
    """Read a log written by `save` back as the `Result` saved (`Result.load`).

    Its columns (``data``), aliases, units, descriptions, run figures (``info``), states,
    links and energy audit are those of the result saved; an alias saved with its
    column reads that column again.  A file without the metadata of `result_meta` (a CSV
    file alone, a frame written by other means) gives a result whose every column is its
    own, with no audit.

    Raises
    ------
    EMRError
        As `load`.
    """
    from .export import META_KEY, load

    df = load(path)
    attrs = dict(df.attrs)
    meta = attrs.get(META_KEY) or {}
    aliases = {a: c for a, c in (meta.get("aliases") or {}).items() if c in df.columns or c == "t"}
    cols = [c for c in df.columns if c not in aliases]
    data = np.empty((len(df), 1 + len(cols)))
    data[:, 0] = df.index.to_numpy(dtype=float)
    for j, c in enumerate(cols):
        data[:, 1 + j] = df[c].to_numpy(dtype=float)
    res = Result(None, data, attrs.get("info") or {})
    units = dict(attrs.get("units") or {})
    desc = dict(attrs.get("descriptions") or {})
    res._saved = _Saved(Path(path), attrs.get("graph", ""), ["t"] + cols, aliases, units, desc,
                        [q for q in meta.get("states", []) if q in df.columns],
                        [tuple(x) for x in meta.get("links", [])], meta.get("audit"), meta.get("model"))
    return res


