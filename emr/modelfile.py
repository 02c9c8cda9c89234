"""Graphs as files: an EMR graph written to JSON (or read from TOML) and read back.

A model file holds the elements by registered type (`emr.registry`) with their
parameters, the links, the feeds and ``meta``::

    {"format": "emr-model", "version": 1, "name": "ev-demo",
     "elements": [{"name": "bat", "type": "VoltageSource", "params": {"voltage": 400.0, ...}}, ...],
     "links": [["bat.out", "L.in"], ...],
     "feeds": {"ctl.u_meas": "L.u2"},
     "meta": {"inputs": {"chop.m": 0.6}, "t_end": 30.0}}

Reading a file is safe: a type is looked up in the registry, never imported, and
nothing is evaluated, so a model received from someone else can be opened. Every
problem of a file (unknown type, unknown or invalid parameter, a link to a missing
port, a feed to a missing input) is collected and raised as one `ModelFileError`
naming the file, the line, the element and the key; no graph is returned unless the
whole file is valid.

Values of ``meta`` are numbers, strings, lists and tables, plus a few tagged forms:
``{"$tuple": [...]}``, ``{"$array": [...], "dtype": "float64"}``, ``{"$float": "inf"}``,
``{"$element": {...}}`` and ``{"$type": name, "fields": {...}}`` for a registered
pydantic model or dataclass.

A graph derived from a plant (``Graph.derivation`` set: the closed loop of
``inversion.derive_control``, whose blocks are classes generated for that plant) is
written as its plant, plus a top-level ``"derived"`` table: the registered derivation
that made it (`emr.registry.register_derivation`), what it was asked (for a control:
`inversion.Control.to_json`, whose ``request`` holds registered types only), and the
derived graph's name and ``meta``.  Reading the file derives the graph again from the
plant through that registered function: generated code is never read from a file.

`emr.Graph` reads and writes model files through this module: ``Graph.to_json()``,
``Graph.from_json(text)``, ``Graph.save(path)``, ``Graph.load(path)``.

>>> from emr import Graph
>>> from emr.examples import ev_demo
>>> g = Graph.from_json(ev_demo().to_json())
>>> sorted(g.elements) == sorted(ev_demo().elements), g.meta["inputs"]
(True, {'chop.m': 0.6})
"""
from __future__ import annotations

import dataclasses
import difflib
import json
import math
import re
from pathlib import Path
from typing import Any

import numpy as np
from pydantic import BaseModel

from . import registry
from .elements import ControlBlock, Element
from .errors import EMRError

FORMAT = "emr-model"
VERSION = 1
_TOP_KEYS = ("format", "version", "name", "elements", "links", "feeds", "meta", "derived")


#: How to make a type known to model files, for the messages naming one that is not.
REGISTER_FIX = ("decorate its class with @emr.register and import the class's module before loading (on the "
                "command line: --plugin MODULE, or the EMR_PLUGINS environment variable), or declare its "
                f"package in the '{registry.ENTRY_POINT_GROUP}' entry point group")


class ModelFileError(EMRError, ValueError):
    """A model file is malformed; ``problems`` lists every problem found, each with its line.

    Parameters
    ----------
    source : str
        The file (or ``<string>``) read.
    problems : list of str
        Every problem, each naming the line, the element and the key.
    """

    def __init__(self, source: str, problems: list[str]):
        self.source = source
        self.problems = list(problems)
        lines = [f"model file '{source}': {len(self.problems)} problem(s):"] + [f"  - {p}" for p in self.problems]
        super().__init__("\n".join(lines))


@dataclasses.dataclass(frozen=True, eq=False)
class Derived:
    """How a derived graph was made: what its model file holds instead of its generated blocks.

    Use `mark_derived` to make one; `Graph.copy` keeps it.

    Attributes
    ----------
    by : str
        Name of the registered derivation (`emr.registry.register_derivation`).
    plant : Graph
        The graph it was derived from, as it was then.
    data : callable
        Returns the JSON data from which ``by`` derives the graph again.
    elements, links, feeds
        The derived graph as it was made, to tell whether it was changed since.
    """

    by: str
    plant: Any
    data: Any
    elements: tuple
    links: tuple
    feeds: tuple

    def changes(self, graph) -> list[str]:
        """What ``graph`` changed since it was derived (elements, links, feeds), one phrase each."""
        out = []
        then = dict(self.elements)
        for name in graph.elements.keys() - then.keys():
            out.append(f"element '{name}' added")
        for name, el in then.items():
            if name not in graph.elements:
                out.append(f"element '{name}' removed")
            elif graph.elements[name] is not el:
                out.append(f"element '{name}' replaced")
        if tuple(map(str, graph.links)) != self.links:
            out.append("links changed")
        if tuple(sorted(graph.feeds.items())) != self.feeds:
            out.append("feeds changed")
        return out


def _plain(value: Any, where: str) -> Any:
    """``value`` if it is plain JSON data already (a derivation's data is encoded by its package)."""
    try:
        return json.loads(json.dumps(value, allow_nan=False))
    except (TypeError, ValueError) as exc:
        raise ModelFileError("<graph>", [f"{where}: not plain JSON data ({exc})"]) from None


def mark_derived(graph, by: str, plant, data) -> None:
    """Mark ``graph`` as derived from ``plant`` by the registered derivation ``by``.

    Parameters
    ----------
    graph : Graph
        The derived graph (its current elements, links and feeds are those derived).
    by : str
        Name under which the function deriving it again is registered.
    plant : Graph
        The graph it was derived from (a copy is kept: a later change of the plant is
        not the derived graph's).
    data : callable
        Called when the graph is written; returns the JSON data ``by`` derives it again from.
    """
    graph.derivation = Derived(by, plant.copy(), data, tuple(graph.elements.items()),
                               tuple(map(str, graph.links)), tuple(sorted(graph.feeds.items())))


# --- writing ------------------------------------------------------------------------
def _type_name(obj: Any, where: str) -> str:
    name = registry.name_of(type(obj))
    if name is None:
        cls = type(obj)
        raise ModelFileError("<graph>", [f"{where}: {cls.__module__}.{cls.__qualname__} is not a registered type: "
                                         "decorate the class with @emr.register (then, to load the file, import "
                                         "its module: --plugin MODULE or EMR_PLUGINS on the command line), or "
                                         f"declare its package in the '{registry.ENTRY_POINT_GROUP}' entry point "
                                         "group"])
    return name


def element_to_dict(el: Element) -> dict[str, Any]:
    """One element as a file entry: name, registered type, parameters (and block settings)."""
    out: dict[str, Any] = {"name": el.name, "type": _type_name(el, f"element '{el.name}'"),
                           "params": _encode(el.params.model_dump(), f"element '{el.name}' params")}
    if isinstance(el, ControlBlock):
        cls = type(el)
        if el.inverts != cls.inverts:
            out["inverts"] = el.inverts
        if el.sample_time != cls.sample_time:
            out["sample_time"] = el.sample_time
    return out


def _encode(value: Any, where: str) -> Any:
    if value is None or isinstance(value, (bool, str, int)):
        return value
    if isinstance(value, (float, np.floating)):
        v = float(value)
        return v if math.isfinite(v) else {"$float": repr(v)}
    if isinstance(value, np.integer):
        return int(value)
    if isinstance(value, np.ndarray):
        return {"$array": _encode(value.tolist(), where), "dtype": str(value.dtype)}
    if isinstance(value, tuple):
        return {"$tuple": [_encode(v, f"{where}[{k}]") for k, v in enumerate(value)]}
    if isinstance(value, list):
        return [_encode(v, f"{where}[{k}]") for k, v in enumerate(value)]
    if isinstance(value, dict):
        out = {}
        for k, v in value.items():
            if not isinstance(k, str):
                raise ModelFileError("<graph>", [f"{where}: key {k!r} is not a string"])
            if k.startswith("$"):
                raise ModelFileError("<graph>", [f"{where}: key '{k}' starts with '$', which marks tagged values"])
            out[k] = _encode(v, f"{where}.{k}")
        return out
    if isinstance(value, Element):
        return {"$element": element_to_dict(value)}
    if isinstance(value, BaseModel) or (dataclasses.is_dataclass(value) and not isinstance(value, type)):
        name = _type_name(value, where)
        fields = {f: _encode(getattr(value, f), f"{where}.{f}") for f in registry.field_names(type(value))}
        return {"$type": name, "fields": fields}
    cls = type(value)
    raise ModelFileError("<graph>", [f"{where}: a {cls.__module__}.{cls.__qualname__} cannot be written to a "
                                     "model file (register its class, or keep it out of meta)"])


def to_dict(graph) -> dict[str, Any]:
    """The graph as a plain dictionary (the content of its JSON file).

    Raises
    ------
    ModelFileError
        An element or a ``meta`` value is of a type that is not registered, or a derived
        graph was changed since it was derived (its generated blocks cannot be written).
    """
    derived = getattr(graph, "derivation", None)
    if derived is not None:
        changed = derived.changes(graph)
        if changed:
            raise ModelFileError("<graph>", [
                f"graph '{graph.name}' was derived from '{derived.plant.name}' by '{derived.by}' and changed since "
                f"({'; '.join(changed)}): a model file holds a derived graph as its plant and what the derivation "
                "was asked, not its generated blocks; change the plant and derive again, then save"])
        out = to_dict(derived.plant)
        out["derived"] = {"by": derived.by, "name": graph.name, "data": _plain(derived.data(), "derived.data"),
                          "meta": _encode(dict(graph.meta), "meta")}
        return out
    return {
        "format": FORMAT, "version": VERSION, "name": graph.name,
        "elements": [element_to_dict(el) for el in graph.elements.values()],
        "links": [[str(ln.up), str(ln.down)] for ln in graph.links],
        "feeds": dict(graph.feeds),
        "meta": _encode(dict(graph.meta), "meta"),
    }


def dumps(graph, indent: int | None = 2) -> str:
    """The graph as JSON text (strict JSON: non-finite numbers are tagged)."""
    return json.dumps(to_dict(graph), indent=indent, allow_nan=False) + "\n"


def save(graph, path: str | Path, text: str | None = None) -> Path:
    """Write the graph (or its already encoded ``text``) to ``path`` (``.json``), creating its folder.

    Returns the path.
    """
    path = Path(path)
    if path.suffix.lower() != ".json":
        raise ModelFileError(str(path), ["a model is written as JSON: give a file name ending in .json"])
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(dumps(graph) if text is None else text, encoding="utf-8")
    return path


# --- reading ------------------------------------------------------------------------
class _Reader:
    """Collects the problems of one file, each with the line where it sits."""

    def __init__(self, source: str, text: str | None):
        self.source = source
        self.lines = text.splitlines() if text else []
        self.problems: list[str] = []

    def line_of(self, key: str, value: str | None = None, after: int = 0) -> int | None:
        if not self.lines:
            return None
        if value is None:
            pat = re.compile(rf'(^|[{{,\s])"?{re.escape(key)}"?\s*[:=]')
        else:
            pat = re.compile(rf'"?{re.escape(key)}"?\s*[:=]\s*"{re.escape(value)}"')
        for n, line in enumerate(self.lines[after:], start=after + 1):
            if pat.search(line):
                return n
        return None

    def add(self, message: str, line: int | None = None) -> None:
        self.problems.append(f"line {line}: {message}" if line else message)


def encode_value(value: Any, where: str = "value") -> Any:
    """A value (numbers, strings, lists, tables, arrays, tuples, registered types) as plain JSON data.

    The same tagged forms as ``meta`` in a model file; ``where`` names the value in errors.
    """
    return _encode(value, where)


def decode_value(data: Any, where: str = "value", source: str = "<data>") -> Any:
    """The value `encode_value` wrote; only registered types are built.

    Raises
    ------
    ModelFileError
        An unknown type or tag, or a value that cannot be built.
    """
    rd = _Reader(source, None)
    out = _decode(data, where, rd)
    if rd.problems:
        raise ModelFileError(source, rd.problems)
    return out


def _decode(value: Any, where: str, rd: _Reader) -> Any:
    if isinstance(value, list):
        return [_decode(v, f"{where}[{k}]", rd) for k, v in enumerate(value)]
    if not isinstance(value, dict):
        return value
    tags = [k for k in value if k.startswith("$")]
    if not tags:
        return {k: _decode(v, f"{where}.{k}", rd) for k, v in value.items()}
    tag = tags[0]
    if tag == "$tuple":
        return tuple(_decode(v, where, rd) for v in value["$tuple"])
    if tag == "$float":
        try:
            return float(value["$float"])
        except (TypeError, ValueError):
            rd.add(f"{where}: '$float' must be 'inf', '-inf' or 'nan' (got {value['$float']!r})")
            return math.nan
    if tag == "$array":
        try:
            return np.asarray(_decode(value["$array"], where, rd), dtype=np.dtype(value.get("dtype", "float64")))
        except (TypeError, ValueError) as exc:
            rd.add(f"{where}: bad array ({exc})")
            return None
    if tag == "$element":
        return _element(value["$element"], where, rd)
    if tag == "$type":
        name = value["$type"]
        cls = registry.value_types().get(name)
        if cls is None:
            rd.add(f"{where}: unknown type '{name}'{_hint(name, registry.value_types())} — only registered "
                   f"types can be loaded: {REGISTER_FIX}", rd.line_of("$type", name))
            return None
        fields = {k: _decode(v, f"{where}.{k}", rd) for k, v in dict(value.get("fields", {})).items()}
        try:
            return cls(**fields)
        except Exception as exc:  # pydantic or dataclass constructor: named, not raised
            rd.add(f"{where}: cannot build '{name}' ({type(exc).__name__}: {exc})", rd.line_of("$type", name))
            return None
    rd.add(f"{where}: unknown tag '{tag}' (tags: $tuple, $array, $float, $element, $type)")
    return None


def _hint(name: str, known) -> str:
    close = difflib.get_close_matches(name, list(known), n=1)
    return f" (did you mean '{close[0]}'?)" if close else ""


def _element(entry: Any, where: str, rd: _Reader) -> Element | None:
    if not isinstance(entry, dict):
        rd.add(f"{where}: an element is a table with 'name', 'type' and 'params', not {type(entry).__name__}")
        return None
    name, tname = entry.get("name"), entry.get("type")
    line = rd.line_of("name", name) if isinstance(name, str) else None
    label = f"element '{name}'" if isinstance(name, str) else where
    unknown = sorted(set(entry) - {"name", "type", "params", "inverts", "sample_time"})
    if unknown:
        rd.add(f"{label}: unknown key(s) {', '.join(map(repr, unknown))} (keys: name, type, params, inverts, "
               "sample_time)", line)
    if not isinstance(name, str) or not isinstance(tname, str):
        rd.add(f"{label}: 'name' and 'type' must be strings", line)
        return None
    cls = registry.element_types().get(tname)
    if cls is None:
        rd.add(f"{label}: unknown type '{tname}'{_hint(tname, registry.element_types())} — only registered "
               f"types can be loaded: {REGISTER_FIX}", rd.line_of("type", tname, after=(line or 1) - 1) or line)
        return None
    params = entry.get("params", {})
    if not isinstance(params, dict):
        rd.add(f"{label}: 'params' must be a table", line)
        return None
    params = {k: _decode(v, f"{label}.params.{k}", rd) for k, v in params.items()}
    kw = {}
    if issubclass(cls, ControlBlock):
        kw = {k: entry[k] for k in ("inverts", "sample_time") if k in entry}
    try:
        return cls(name, **kw, **params)
    except EMRError as exc:
        # the parameter error names the key: point at its line when the file has it
        m = re.search(r"parameter '(\w+)'", str(exc))
        at = rd.line_of(m.group(1), after=(line or 1) - 1) if m else None
        rd.add(f"{label} (type '{tname}'): {exc}", at or line)
    except Exception as exc:  # a constructor of a user class failing is a problem of the file
        rd.add(f"{label} (type '{tname}'): {type(exc).__name__}: {exc}", line)
    return None


def from_dict(data: Any, new_graph, *, source: str = "<dict>", text: str | None = None):
    """Build a graph from the dictionary of a model file.

    Parameters
    ----------
    data : dict
        Parsed content of the file.
    new_graph : callable
        Makes an empty graph from its name (`emr.Graph`).
    source : str
        File name used in messages.
    text : str, optional
        The file's text, to give line numbers in messages.

    Raises
    ------
    ModelFileError
        Every problem of the file, in one error; nothing partial is returned.
    """
    rd = _Reader(source, text)
    if not isinstance(data, dict):
        raise ModelFileError(source, [f"the top level must be a table, not {type(data).__name__}"])
    for key in sorted(set(data) - set(_TOP_KEYS)):
        rd.add(f"unknown top-level key '{key}' (keys: {', '.join(_TOP_KEYS)})", rd.line_of(key))
    if data.get("format") != FORMAT:
        rd.add(f"'format' must be '{FORMAT}' (got {data.get('format')!r})", rd.line_of("format"))
    if data.get("version") != VERSION:
        rd.add(f"'version' must be {VERSION} (got {data.get('version')!r})", rd.line_of("version"))
    name = data.get("name")
    if not isinstance(name, str) or not name:
        rd.add("'name' must be a non-empty string", rd.line_of("name"))
        name = "model"
    g = new_graph(name)
    entries = data.get("elements", [])
    if not isinstance(entries, list) or not entries:
        rd.add("'elements' must be a non-empty list of elements", rd.line_of("elements"))
        entries = []
    for k, entry in enumerate(entries):
        el = _element(entry, f"elements[{k}]", rd)
        if el is None:
            continue
        if el.name in g.elements:
            rd.add(f"element '{el.name}' is defined twice", rd.line_of("name", el.name))
            continue
        g.add(el)
    links = data.get("links", [])
    if not isinstance(links, list):
        rd.add("'links' must be a list of [\"element.port\", \"element.port\"] pairs", rd.line_of("links"))
        links = []
    for k, pair in enumerate(links):
        if not (isinstance(pair, list) and len(pair) == 2 and all(isinstance(p, str) for p in pair)):
            rd.add(f"links[{k}]: a link is a pair [\"element.port\", \"element.port\"], not {pair!r}")
            continue
        refs = []
        for end in pair:
            el_name, _, port = end.partition(".")
            line = rd.line_of(end.split(".")[0] + "." + port) if port else None
            if el_name not in g.elements:
                # an element already reported broken is not reported again through its links
                if not any(f"element '{el_name}'" in p for p in rd.problems):
                    rd.add(f"links[{k}] ('{pair[0]}' → '{pair[1]}'): no element '{el_name}'", line)
                refs = None
                break
            el = g.elements[el_name]
            if port not in el.ports:
                rd.add(f"links[{k}] ('{pair[0]}' → '{pair[1]}'): element '{el_name}' has no port '{port}' "
                       f"(ports: {', '.join(el.ports) or 'none'})", line)
                refs = None
                break
            refs.append(el.port(port))
        if refs:
            try:
                g.connect(*refs)
            except EMRError as exc:
                rd.add(f"links[{k}]: {exc}", rd.line_of(pair[0]))
    feeds = data.get("feeds", {})
    if not isinstance(feeds, dict):
        rd.add("'feeds' must be a table {\"element.input\": \"element.variable\"}", rd.line_of("feeds"))
        feeds = {}
    for target, src in feeds.items():
        if target.split(".")[0] not in g.elements and any(f"element '{target.split('.')[0]}'" in p
                                                          for p in rd.problems):
            continue
        try:
            g.feed(target, str(src))
        except EMRError as exc:
            rd.add(f"feeds['{target}']: {exc}", rd.line_of(target))
    meta = data.get("meta", {})
    if not isinstance(meta, dict):
        rd.add("'meta' must be a table", rd.line_of("meta"))
        meta = {}
    g.meta = _decode(meta, "meta", rd)
    derived = data.get("derived")
    if derived is not None:
        by = derived.get("by") if isinstance(derived, dict) else None
        if not isinstance(by, str) or not isinstance(derived.get("data"), dict):
            rd.add("'derived' must be a table with 'by' (a registered derivation) and 'data'", rd.line_of("derived"))
        else:
            try:
                rebuild = registry.derivation(by)
            except EMRError as exc:
                rd.add(f"derived: {exc}", rd.line_of("by", by))
                rebuild = None
            else:
                if rebuild is None:
                    rd.add(f"derived: the graph was derived by '{by}', which is not registered: import the package "
                           f"that registers it (for 'inversion.derive_control': import inversion; on the command "
                           f"line: --plugin inversion), or install it with its '{registry.DERIVATIONS_GROUP}' "
                           "entry point", rd.line_of("by", by))
            closed_meta = _decode(derived.get("meta", {}), "derived.meta", rd)
    if rd.problems:
        raise ModelFileError(source, rd.problems)
    if derived is not None:
        try:
            closed = rebuild(g, derived["data"])
        except EMRError as exc:
            raise ModelFileError(source, [f"derived: deriving the graph again from its plant '{g.name}' by '{by}' "
                                          f"failed: {exc}"]) from None
        name = derived.get("name")
        if isinstance(name, str) and name:
            closed.name = name
        if isinstance(closed_meta, dict):
            closed.meta = closed_meta
        return closed
    return g


def parse(text: str, *, fmt: str = "json", source: str = "<string>") -> Any:
    """The content of a model file's text (``fmt`` "json" or "toml"), before it is checked."""
    try:
        if fmt == "json":
            data = json.loads(text)
        elif fmt == "toml":
            import tomllib
            data = tomllib.loads(text)
        else:
            raise ModelFileError(source, [f"unknown model file format {fmt!r} (json, toml)"])
    except json.JSONDecodeError as exc:
        raise ModelFileError(source, [f"line {exc.lineno}, column {exc.colno}: not valid JSON: {exc.msg}"]) from None
    except ValueError as exc:  # tomllib.TOMLDecodeError says its line and column
        if isinstance(exc, ModelFileError):
            raise
        raise ModelFileError(source, [f"not valid TOML: {exc}"]) from None
    return data


def read(path: str | Path) -> tuple[Any, str]:
    """The content and the text of a model file (``.json`` or ``.toml``).

    Raises
    ------
    ModelFileError
        The file is missing, unreadable, or not valid JSON/TOML.
    """
    path = Path(path)
    fmt = {".json": "json", ".toml": "toml"}.get(path.suffix.lower())
    if fmt is None:
        raise ModelFileError(str(path), ["a model file ends in .json or .toml"])
    try:
        text = path.read_text(encoding="utf-8")
    except OSError as exc:
        raise ModelFileError(str(path), [f"cannot read the file: {exc.strerror or exc}"]) from None
    return parse(text, fmt=fmt, source=str(path)), text


def is_model_file(ref: str) -> bool:
    """Whether a model reference names a model file rather than Python code."""
    return Path(ref).suffix.lower() in (".json", ".toml")


# --- schema -------------------------------------------------------------------------
def json_schema() -> dict[str, Any]:
    """The JSON Schema of model files, generated from the registry and the parameter models."""
    variants, defs = [], {}
    for name, cls in sorted(registry.element_types().items()):
        try:
            ps = cls.Params.model_json_schema(ref_template="#/$defs/{model}")
        except Exception:  # a parameter type pydantic cannot describe: accept any table
            ps = {"type": "object"}
        defs.update(ps.pop("$defs", {}))
        ps.pop("title", None)
        ps["description"] = (cls.__doc__ or name).strip().splitlines()[0]
        props = {"type": {"const": name}, "name": {"type": "string", "pattern": r"^[A-Za-z_]\w*$"},
                 "params": ps}
        if issubclass(cls, ControlBlock):
            props["inverts"] = {"type": ["string", "null"]}
            props["sample_time"] = {"type": "number", "minimum": 0}
        variants.append({"type": "object", "title": name, "properties": props, "required": ["name", "type"],
                         "additionalProperties": False})
    port = {"type": "string", "pattern": r"^[A-Za-z_]\w*\.[A-Za-z_]\w*$"}
    return {
        "$schema": "https://json-schema.org/draft/2020-12/schema",
        "title": "emr model file",
        "type": "object",
        "required": ["format", "version", "name", "elements"],
        "additionalProperties": False,
        "properties": {
            "format": {"const": FORMAT},
            "version": {"const": VERSION},
            "name": {"type": "string", "minLength": 1},
            "elements": {"type": "array", "minItems": 1, "items": {"oneOf": variants}},
            "links": {"type": "array", "items": {"type": "array", "prefixItems": [port, port],
                                                 "minItems": 2, "maxItems": 2}},
            "feeds": {"type": "object", "additionalProperties": {"type": "string"}},
            "meta": {"type": "object"},
            "derived": {"type": "object", "required": ["by", "data"],
                        "properties": {"by": {"type": "string"}, "name": {"type": "string"},
                                       "data": {"type": "object"}, "meta": {"type": "object"}}},
        },
        "$defs": defs,
    }


__all__ = ["to_dict", "from_dict", "dumps", "parse", "save", "read", "json_schema", "is_model_file",
           "element_to_dict", "encode_value", "decode_value", "mark_derived", "Derived", "ModelFileError",
           "REGISTER_FIX", "FORMAT", "VERSION"]
