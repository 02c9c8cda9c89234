"""Results in the formats of the ecosystem: pandas, xarray, netCDF, Parquet, CSV.

A `Result` becomes

* a `pandas.DataFrame` (`to_pandas`): the logged times as the index ``t``, one column per
  logged variable; ``df.attrs["units"]`` and ``df.attrs["descriptions"]`` map every
  column (and ``t``) to its unit and its description, ``df.attrs["graph"]`` names the
  graph and ``df.attrs["info"]`` holds the run's figures (method, step, steps, wall time);
* an `xarray.Dataset` (`to_xarray`): one variable per column over the dimension ``t``,
  each with the attributes ``units`` and ``description`` (``long_name`` too, which
  plotting tools read);
* a file (`save`), chosen by extension: ``.nc`` (netCDF-4 through ``h5netcdf``, units as
  variable attributes), ``.parquet`` (through ``pyarrow``, units and descriptions in the
  schema metadata), ``.csv`` (a header ``name [unit]``).  `load` reads any of the three
  back as the same data frame.

The columns are those of ``Result.data``, in order: the states, the energy integrals of
the audit (`audit_names`), then every other variable; then the aliases (`Result.aliases`:
received variables such as ``bat.i``, fed inputs), each a copy of the column it reads, so
that every name ``res[...]`` takes is a column.  `emr.results.load_result` reads a file back as the
`Result` saved (aliases, audit, links, states and run figures in the metadata
`result_meta`: the Parquet schema, a netCDF attribute, a JSON file beside a CSV file).

>>> from emr.examples import ev_demo
>>> res = ev_demo().compile(dt=1e-3, method="euler", engine="python").run(0.01, {"chop.m": 0.6})
>>> df = res.to_pandas()
>>> df.shape == (res.data.shape[0], res.data.shape[1] - 1 + len(res.aliases)), df.attrs["units"]["chassis.v"]
(True, 'm/s')
>>> df["bat.i"].equals(df["L.i"])  # a received variable is the column of the one imposed
True
"""
from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from .errors import EMRError

#: File formats `save` writes, by extension.
FORMATS = (".nc", ".parquet", ".csv")
#: Key of the metadata `save` writes into a Parquet schema and netCDF attributes.
META_KEY = "emr"


def audit_names(res) -> list[str]:
    """Names of the energy integrals the audit logs, in their column order.

    ``E[<link>]`` integrates the power of a link (positive downstream), ``E_loss[<element>]``
    an element's ``loss`` relation, ``E_supplied[<element>]`` its ``supplied`` relation
    (all in J, from the start of the run).
    """
    out = []
    for kind, owner, what in res.layout.audit:
        out.append(f"E[{_link_label(res, owner, what)}]" if kind == "link" else f"E_{kind}[{owner}]")
    return out


def _link_label(res, owner: str, what: str) -> str:
    # the audit names a link by its index (and keeps its text) or by its name
    if owner.isdigit() and int(owner) < len(res.graph.links):
        return str(res.graph.links[int(owner)])
    return owner or what


def audit_description(res, name: str) -> str:
    """The description of an audit column (see `audit_names`)."""
    kind, _, what = name.partition("[")
    what = what[:-1]
    if kind == "E":
        return f"energy through link {what}, positive downstream"
    word = {"loss": "lost by", "supplied": "supplied by the reservoir of"}.get(kind[2:], kind[2:] + " of")
    return f"energy {word} element {what}"


def _columns(res, names) -> list[str]:
    # by default every name res[...] takes: the columns of data, then the aliases
    names = [n for n in (names or res.names + list(res.aliases)) if n != "t"]
    for n in names:
        if not res.has(n):
            res[n]  # raises the result's own error, naming the graph and the variable
    return names


def _info(res) -> dict:
    keep = {}
    for k, v in res.info.items():
        if isinstance(v, (bool, int, float, str)) or v is None:
            keep[k] = v
    return keep


def to_pandas(res, names: list[str] | None = None):
    """The log of ``res`` as a `pandas.DataFrame` indexed by time.

    Parameters
    ----------
    res : Result
        A run.
    names : list of str, optional
        Columns to keep (any name ``res[...]`` takes); all of them by default.

    Returns
    -------
    pandas.DataFrame
        Index ``t`` [s]; ``attrs``: ``units``, ``descriptions`` (both by column, ``t``
        included), ``graph``, ``info``.
    """
    import pandas as pd

    cols = _columns(res, names)
    df = pd.DataFrame({n: res[n] for n in cols}, index=pd.Index(res.t, name="t"))
    df.attrs = {"graph": res.graph_name, "units": {n: res.unit(n) for n in ["t"] + cols},
                "descriptions": {n: res.description(n) for n in ["t"] + cols}, "info": _info(res),
                META_KEY: result_meta(res, cols)}
    return df


def result_meta(res, cols: list[str]) -> dict:
    """What `emr.results.load_result` needs besides the columns to give back the `Result` saved.

    ``aliases`` maps each alias among ``cols`` to the column it reads (`Result.aliases`),
    ``states`` names the states, ``links`` lists every link as `Result.links` does and
    ``audit`` holds the rows of `Result.energy_audit` (None when the run kept none) and
    ``model`` the model file of the graph that ran (`model_data`).
    JSON writes every float by its shortest exact text, so the audit reads back bit for bit.
    """
    aliases = res.aliases
    try:
        audit = [[r.element, r.kind, r.e_in, r.e_out, r.supplied, r.stored, r.lost, r.checked]
                 for r in res.energy_audit()]
    except EMRError:
        audit = None
    return {"format": 1, "aliases": {a: aliases[a] for a in cols if a in aliases},
            "states": list(res.final_state()), "links": [list(x) for x in res.links()], "audit": audit,
            "model": model_data(res)}


def model_data(res) -> dict | None:
    """The model file (`emr.modelfile.to_dict`) of the graph that ran, for `result_meta`:
    what redraws its diagram (``emr view``) from a saved result.

    A result read back gives the model it was saved with.  Entries of the graph's ``meta``
    that a model file cannot hold (a study's objects) are left out, and named in the
    model's ``meta`` under ``"not_saved"``: the model redraws and rebuilds the graph, not the
    study around it.  None when the graph itself cannot be written (an element type that is
    not registered), or is not known.
    """
    from .modelfile import ModelFileError, encode_value, to_dict

    if res.graph is None:
        return res._saved.model if res._saved is not None else None
    graph = res.graph
    kept, dropped = {}, []
    for key, value in graph.meta.items():
        try:
            encode_value(value, f"meta.{key}")
            kept[key] = value
        except ModelFileError:
            dropped.append(key)
    if dropped:
        kept["not_saved"] = dropped
    try:
        return to_dict(_WithMeta(graph, kept) if dropped else graph)
    except ModelFileError:
        return None


class _WithMeta:
    """A graph seen with another ``meta`` (`model_data`), everything else its own."""

    def __init__(self, graph, meta: dict):
        self._graph = graph
        self.meta = meta

    def __getattr__(self, name):
        return getattr(self._graph, name)


def to_xarray(res, names: list[str] | None = None):
    """The log of ``res`` as an `xarray.Dataset` over the dimension ``t``.

    Every variable carries ``units``, ``description`` and ``long_name`` attributes; the
    dataset's attributes name the graph and hold the run's figures.
    """
    import xarray as xr

    cols = _columns(res, names)
    t = xr.Variable("t", res.t, attrs={"units": "s", "description": "time", "long_name": "time"})
    data = {n: xr.Variable("t", res[n], attrs={"units": res.unit(n), "description": res.description(n),
                                               "long_name": res.description(n) or n}) for n in cols}
    attrs = {"graph": res.graph_name, **{k: _attr(v) for k, v in _info(res).items()},
             META_KEY: json.dumps(result_meta(res, cols), default=_json_default)}
    return xr.Dataset(data, coords={"t": t}, attrs=attrs)


def _attr(v):
    # netCDF attributes are numbers or strings: None and booleans are written as text
    if v is None or isinstance(v, bool):
        return str(v)
    return v


def _from_attr(v):
    # the text _attr wrote back to None and booleans
    return {"None": None, "True": True, "False": False}.get(v, v) if isinstance(v, str) else v


def save(res, path, names: list[str] | None = None, compress: bool = False) -> Path:
    """Write the log of ``res`` to ``path``; the extension chooses the format (`FORMATS`).

    ``compress`` gzips the variables of a netCDF file (Parquet is always compressed).

    Raises
    ------
    EMRError
        An extension not in `FORMATS`, or a file that cannot be written (the message names it).
    """
    path = Path(path)
    ext = path.suffix.lower()
    if ext not in FORMATS:
        raise EMRError(f"cannot save results to '{path}': unknown extension '{ext}' "
                       f"(use {', '.join(FORMATS)})")
    if ext == ".csv":
        cols = _columns(res, names)
        res.to_csv(path, names=["t"] + cols)
        # a CSV header holds names and units only: the rest goes beside it, in JSON
        side = csv_sidecar(path)
        try:
            side.write_text(json.dumps({"graph": res.graph_name, "descriptions": {n: res.description(n)
                                        for n in ["t"] + cols}, "info": _info(res),
                                        META_KEY: result_meta(res, cols)}, default=_json_default),
                            encoding="utf-8")
        except OSError as exc:
            raise EMRError(f"cannot write results to '{side}': {exc.strerror or exc}") from None
        return path
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        if ext == ".nc":
            write_netcdf(to_xarray(res, names), path, compress)
        else:
            write_parquet(to_pandas(res, names), path)
    except OSError as exc:
        raise EMRError(f"cannot write results to '{path}': {exc.strerror or exc}") from None
    return path


def csv_sidecar(path) -> Path:
    """The JSON file `save` writes beside a CSV log: ``run.csv`` → ``run.csv.json``."""
    path = Path(path)
    return path.with_name(path.name + ".json")


def write_netcdf(ds, path, compress: bool = False) -> Path:
    """Write a dataset to netCDF-4 with ``h5netcdf``; ``compress``: gzip (level 4, shuffled)
    every numeric variable, which makes a log of smooth or constant signals several times
    smaller."""
    path = Path(path)
    enc = {n: {"zlib": True, "complevel": 4, "shuffle": True} for n, v in ds.variables.items()
           if compress and v.dtype.kind == "f" and v.ndim > 0}
    ds.to_netcdf(path, engine="h5netcdf", encoding=enc)
    return path


def write_parquet(df, path) -> Path:
    """Write a data frame to Parquet, its ``attrs`` as JSON in the schema metadata."""
    import pyarrow as pa
    import pyarrow.parquet as pq

    table = pa.Table.from_pandas(df, preserve_index=True)
    meta = dict(table.schema.metadata or {})
    meta[META_KEY.encode()] = json.dumps(df.attrs, default=_json_default).encode()
    pq.write_table(table.replace_schema_metadata(meta), Path(path))
    return Path(path)


def provenance(argv: list[str] | None = None) -> dict:
    """What made a result: the emr, numba, numpy and Python versions and the command line.

    >>> sorted(provenance(["emr", "reproduce", "fchev"]))
    ['command', 'emr', 'numba', 'numpy', 'python']
    """
    import platform
    import shlex
    import sys

    import numba

    from . import __version__

    args = list(sys.argv if argv is None else argv)
    if args:
        args[0] = Path(args[0]).name
    return {"emr": __version__, "numba": numba.__version__, "numpy": np.__version__,
            "python": platform.python_version(), "command": shlex.join(args)}


def _json_default(x):
    if isinstance(x, (np.floating, np.integer, np.bool_)):
        return x.item()
    return str(x)


def load(path):
    """Read a log written by `save` (or `Result.to_csv`) back as a `pandas.DataFrame`.

    The frame is the one `to_pandas` gives: index ``t``, ``attrs["units"]`` and
    ``attrs["descriptions"]`` (CSV keeps units only: its descriptions are empty).

    Raises
    ------
    EMRError
        A missing file, an unknown extension, or a file this module did not write.
    """
    import pandas as pd

    path = Path(path)
    ext = path.suffix.lower()
    if ext not in FORMATS:
        raise EMRError(f"cannot read results from '{path}': unknown extension '{ext}' (use {', '.join(FORMATS)})")
    if not path.is_file():
        raise EMRError(f"cannot read results from '{path}': no such file")
    if ext == ".nc":
        ds = load_dataset(path)
        df = ds.to_dataframe()
        units = {"t": ds["t"].attrs.get("units", "")}
        desc = {"t": ds["t"].attrs.get("description", "")}
        for n in ds.data_vars:
            units[n] = ds[n].attrs.get("units", "")
            desc[n] = ds[n].attrs.get("description", "")
        info = {k: v for k, v in ds.attrs.items() if k not in ("graph", META_KEY)}
        df.attrs = {"graph": ds.attrs.get("graph", ""), "units": units, "descriptions": desc,
                    "info": {k: _from_attr(v.item() if isinstance(v, np.generic) else v) for k, v in info.items()}}
        if META_KEY in ds.attrs:
            df.attrs[META_KEY] = json.loads(ds.attrs[META_KEY])
        return df
    if ext == ".parquet":
        import pyarrow.parquet as pq

        table = pq.read_table(path)
        raw = (table.schema.metadata or {}).get(META_KEY.encode())
        df = table.to_pandas()
        df.attrs = json.loads(raw) if raw else {}
        return df
    df = _read_csv(path, pd)
    side = csv_sidecar(path)
    if side.is_file():
        try:
            extra = json.loads(side.read_text(encoding="utf-8"))
        except (OSError, ValueError) as exc:
            raise EMRError(f"cannot read '{side}' (saved beside '{path.name}'): {exc}") from None
        df.attrs.update({k: extra[k] for k in ("graph", "descriptions", "info", META_KEY) if k in extra})
    return df


def _read_csv(path: Path, pd):
    df = pd.read_csv(path)
    units, names = {}, []
    for head in df.columns:
        name, sep, unit = str(head).rpartition(" [")
        if not sep or not unit.endswith("]"):
            raise EMRError(f"'{path}': column '{head}' is not 'name [unit]': not a log written by emr")
        names.append(name)
        units[name] = unit[:-1]
    df.columns = names
    if names[0] != "t":
        raise EMRError(f"'{path}': the first column is '{names[0]}', not the time 't'")
    df = df.set_index("t")
    df.attrs = {"graph": "", "units": units, "descriptions": {n: "" for n in names}, "info": {}}
    return df


def load_dataset(path):
    """Read a netCDF file written by `save` (or a study) into memory as an `xarray.Dataset`."""
    import xarray as xr

    path = Path(path)
    if not path.is_file():
        raise EMRError(f"cannot read '{path}': no such file")
    with xr.open_dataset(path, engine="h5netcdf") as ds:
        return ds.load()


__all__ = [
    "FORMATS",
    "audit_description",
    "audit_names",
    "load",
    "csv_sidecar",
    "load_dataset",
    
    "result_meta",
    "provenance",
    "save",
    "to_pandas",
    "to_xarray",
    "write_netcdf",
    "write_parquet",
]
