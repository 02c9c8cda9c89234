"""Parameter settings from the command line and from files, and the table of a graph's parameters.

A setting is ``"element.parameter" → value``. `parse_assignments` reads the
``--set KEY=VALUE`` items of the command line; `read_settings_file` reads the same
settings from a TOML or JSON file, nested (``[sc] C_0 = 100``) or flat
(``"sc.C_0" = 100``), so that studies keep their parameters outside the code. Both
give one dictionary that the studies check the same way.

`parameter_table` lists every parameter of a graph with its value, unit, source and
constraints, read from the elements' pydantic models: the unit is the bracket at the
end of a field's description. The source is what the model declares: the graph's
``meta["parameter_sources"]`` (``{"bat.voltage": "paper: Table 2"}``), else the
``source`` of the field's ``json_schema_extra``, else the reference to the paper that
the description of a model's own element class gives (``(Table 1)``, ``(eq. 4)``).
The library's classes cite the equations they implement, which says nothing of where a
model's values come from: their parameters are ``given``, those of other classes
without a source an ``assumption``.

>>> parse_assignments(["sc.C_0=100", "ems.k_v_sc=0", "name=fast"])
{'sc.C_0': 100.0, 'ems.k_v_sc': 0.0, 'name': 'fast'}
"""
from __future__ import annotations

import json
import re
from pathlib import Path
from typing import Any, Iterable

from .errors import EMRError


class SettingsError(EMRError, ValueError):
    """A setting (``--set`` item or settings file) is malformed; the message names it."""


def _value(text: str) -> Any:
    low = text.strip().lower()
    if low in ("true", "false"):
        return low == "true"
    try:
        return float(text)
    except ValueError:
        return text.strip()


def parse_assignments(items: Iterable[str], option: str = "--set") -> dict[str, Any]:
    """``["KEY=VALUE", ...]`` → ``{KEY: value}`` (numbers as floats, true/false as booleans).

    Raises
    ------
    SettingsError
        An item without ``=`` or with an empty key.
    """
    out: dict[str, Any] = {}
    for item in items:
        key, sep, val = str(item).partition("=")
        if not sep or not key.strip():
            raise SettingsError(f"{option} '{item}': give KEY=VALUE (element.parameter=value)")
        out[key.strip()] = _value(val)
    return out


def _line_of(lines: list[str], key: str) -> int | None:
    pat = re.compile(rf'(^|[\s{{,"]){re.escape(key)}"?\s*[:=]')
    for n, line in enumerate(lines, 1):
        if pat.search(line):
            return n
    return None


def read_settings_file(path: str | Path) -> dict[str, Any]:
    """Settings from a TOML or JSON file, flattened to ``{"element.parameter": value}``.

    Raises
    ------
    SettingsError
        The file is missing or malformed, or a value is not a number, a boolean, a
        string or a list of numbers; the message names the file, the key and the line.
    """
    path = Path(path)
    fmt = {".toml": "toml", ".json": "json"}.get(path.suffix.lower())
    if fmt is None:
        raise SettingsError(f"settings file '{path}': give a .toml or .json file")
    try:
        text = path.read_text(encoding="utf-8")
    except OSError as exc:
        raise SettingsError(f"settings file '{path}': cannot read it ({exc.strerror or exc})") from None
    try:
        if fmt == "toml":
            import tomllib
            data = tomllib.loads(text)
        else:
            data = json.loads(text)
    except json.JSONDecodeError as exc:
        raise SettingsError(f"settings file '{path}', line {exc.lineno}: not valid JSON ({exc.msg})") from None
    except ValueError as exc:  # tomllib's error says line and column
        raise SettingsError(f"settings file '{path}': not valid TOML ({exc})") from None
    if not isinstance(data, dict):
        raise SettingsError(f"settings file '{path}': the top level must be a table of settings")
    lines = text.splitlines()
    out: dict[str, Any] = {}

    def walk(prefix: str, table: dict) -> None:
        for key, val in table.items():
            full = f"{prefix}.{key}" if prefix else str(key)
            if isinstance(val, dict):
                walk(full, val)
            elif isinstance(val, (bool, int, float, str)) or (
                    isinstance(val, list) and all(isinstance(v, (int, float)) and not isinstance(v, bool)
                                                  for v in val)):
                out[full] = float(val) if isinstance(val, int) and not isinstance(val, bool) else val
            else:
                line = _line_of(lines, str(key))
                where = f", line {line}" if line else ""
                raise SettingsError(f"settings file '{path}'{where}: '{full}' must be a number, a boolean, a "
                                    f"string or a list of numbers (got {type(val).__name__})")
    walk("", data)
    return out


# --- the table of parameters --------------------------------------------------------
_REF = re.compile(r"\((?:[^()]*?;\s*)?((?:Table|Tab\.|eq\.|Eq\.|eqs\.|Fig\.|Figure|section|Sect\.|§)[^()]*)\)")
_UNIT = re.compile(r"\[([^\[\]]+)\]\s*(?:\([^()]*\))?\s*$")


def _constraints(field) -> str:
    signs = {"gt": ">", "ge": "≥", "lt": "<", "le": "≤", "multiple_of": "multiple of"}
    out = []
    for meta in field.metadata:
        for attr, sign in signs.items():
            val = getattr(meta, attr, None)
            if val is not None:
                out.append(f"{sign} {val:g}" if isinstance(val, (int, float)) else f"{sign} {val}")
    return ", ".join(out)


def _source(cls, field) -> str:
    extra = field.json_schema_extra if isinstance(field.json_schema_extra, dict) else {}
    if extra.get("source"):
        return str(extra["source"])
    library = cls.__module__ == "emr" or cls.__module__.startswith("emr.")
    m = None if library else _REF.search(field.description or "")
    if m:
        return f"paper: {m.group(1).strip()}"
    return "given" if library else "assumption"


def parameter_table(graph) -> list[dict[str, Any]]:
    """Every parameter of every element: element, parameter, value, unit, source, constraints, description."""
    stated = dict(graph.meta.get("parameter_sources", {}))
    rows = []
    for el in graph.elements.values():
        cls = type(el)
        for name, field in type(el.params).model_fields.items():
            desc = field.description or ""
            m = _UNIT.search(desc)
            rows.append({"element": el.name, "type": cls.__name__, "parameter": name,
                         "value": getattr(el.params, name), "unit": m.group(1) if m else "",
                         "source": stated.get(f"{el.name}.{name}") or _source(cls, field), "constraints": _constraints(field),
                         "description": desc})
    return rows


def format_parameter_table(rows: list[dict[str, Any]]) -> str:
    """The parameter table as aligned text, one line per parameter."""
    def fmt(v):
        if isinstance(v, float):
            return f"{v:.6g}"
        if isinstance(v, (tuple, list)):
            return f"[{len(v)} values]"
        return str(v)
    cols = ("element", "parameter", "value", "unit", "source", "constraints")
    table = [[fmt(r[c]) for c in cols] for r in rows]
    widths = [max([len(c)] + [len(t[k]) for t in table]) for k, c in enumerate(cols)]
    lines = ["  ".join(c.ljust(w) for c, w in zip(cols, widths)).rstrip()]
    lines += ["  ".join(v.ljust(w) for v, w in zip(t, widths)).rstrip() for t in table]
    return "\n".join(lines)


__all__ = ["SettingsError", "parse_assignments", "read_settings_file", "parameter_table",
           "format_parameter_table"]
