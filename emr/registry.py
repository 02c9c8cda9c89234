"""The registry of types a model file may name.

A model file (`emr.modelfile`) names each element by a registered type, never by a
module path: loading a file received from someone else therefore imports nothing the
file asks for and runs no code of its own. Three things fill the registry:

* the elements of `emr.library`, registered when the registry is first read;
* the packages installed with an ``emr.elements`` entry point (``name = "package.module"``):
  importing that module registers every concrete element class defined in it or in its
  sub-modules, and whatever it decorates with `register`; the modules come from the
  installed packages, not from the file;
* classes decorated with `register` by user code that has been imported.

Besides elements, `register` takes pydantic models and frozen dataclasses, so that the
values models keep in ``Graph.meta`` (a controller, a vehicle specification) can be
written and read back.

A graph derived from a plant (the closed loop of ``inversion.derive_control``, whose
blocks are classes generated for that plant) is written as its plant and what the
derivation was asked; `register_derivation` names the function that derives it again
when the file is read.  The package doing so registers it when it is imported, or
through the ``emr.derivations`` entry point group (``name = "package.module:function"``).

>>> from emr.registry import lookup
>>> lookup("Inductor").__name__
'Inductor'
"""
from __future__ import annotations

import dataclasses
import importlib
import pkgutil
import sys
from importlib import metadata
from typing import Any

from pydantic import BaseModel

from .elements import Element
from .errors import EMRError

#: Entry-point group of packages that register element types.
ENTRY_POINT_GROUP = "emr.elements"

#: Entry-point group of the functions that derive a graph again from a plant (`register_derivation`).
DERIVATIONS_GROUP = "emr.derivations"

# Not caches: the names model files use, which emr.clear_caches must not forget; one
# entry per registered class, so bounded by the classes of the code
_TYPES: dict[str, type] = {}
_DERIVATIONS: dict[str, Any] = {}
_NAMES: dict[type, str] = {}
_loaded = False


class RegistryError(EMRError):
    """A type cannot be registered (name taken by another class, not a registrable kind)."""


def register(cls: type | None = None, *, name: str | None = None) -> Any:
    """Register ``cls`` (an element class, a pydantic model or a dataclass) under ``name``.

    Usable as a decorator, with or without arguments. The default name is the class
    name; a second class under a taken name is refused (give it another ``name``).

    Parameters
    ----------
    cls : type
        The class to register.
    name : str, optional
        The name model files use for it.

    Raises
    ------
    RegistryError
        ``name`` is taken by another class, or ``cls`` is of a kind a file cannot hold.
    """
    def apply(klass: type) -> type:
        _add(klass, name or klass.__name__)
        return klass

    return apply if cls is None else apply(cls)


def _add(klass: type, name: str) -> None:
    if not isinstance(klass, type) or not (
            issubclass(klass, (Element, BaseModel)) or dataclasses.is_dataclass(klass)):
        raise RegistryError(f"cannot register {klass!r}: only element classes, pydantic models and "
                            "dataclasses can be named in a model file")
    if isinstance(klass, type) and issubclass(klass, Element) and klass._abstract:
        raise RegistryError(f"cannot register '{klass.__name__}': it is an abstract EMR type")
    known = _TYPES.get(name)
    if known is not None and known is not klass:
        raise RegistryError(f"type name '{name}' is already registered for {known.__module__}.{known.__qualname__}; "
                            f"register {klass.__module__}.{klass.__qualname__} under another name")
    _TYPES[name] = klass
    _NAMES.setdefault(klass, name)


def _concrete_elements(prefix: str) -> list[type]:
    out, todo, seen = [], [Element], set()
    while todo:
        cls = todo.pop()
        for sub in cls.__subclasses__():
            if sub in seen:
                continue
            seen.add(sub)
            todo.append(sub)
            mod = sub.__module__
            # a class made at run time (a derived control block) has no stable definition
            # a file could name
            if not sub._abstract and (mod == prefix or mod.startswith(prefix + ".")) and "<locals>" not in sub.__qualname__:
                out.append(sub)
    return sorted(out, key=lambda c: (c.__module__, c.__qualname__))


def register_module(module_name: str) -> list[str]:
    """Import an installed module (a package: with its sub-modules) and register the concrete elements defined under it.

    Returns the names registered. Used for the ``emr.elements`` entry points; a module
    named here comes from the installed packages, never from a model file.
    """
    module = importlib.import_module(module_name)
    for info in pkgutil.walk_packages(getattr(module, "__path__", []), module_name + "."):
        importlib.import_module(info.name)
    names = []
    for cls in _concrete_elements(module_name):
        if cls in _NAMES:
            names.append(_NAMES[cls])
            continue
        name = cls.__name__ if cls.__name__ not in _TYPES else f"{cls.__module__}.{cls.__qualname__}"
        _add(cls, name)
        names.append(name)
    return names


def _load() -> None:
    global _loaded
    if _loaded:
        return
    _loaded = True
    register_module("emr.library")
    for ep in metadata.entry_points(group=ENTRY_POINT_GROUP):
        try:
            register_module(ep.value.split(":")[0])
        except Exception as exc:  # a broken plug-in names itself, the others still load
            print(f"emr: element plug-in '{ep.name}' ({ep.value}) failed to load: "
                  f"{type(exc).__name__}: {exc}", file=sys.stderr)


def registered() -> dict[str, type]:
    """Every registered type by name (library, plug-ins, user classes)."""
    _load()
    return dict(_TYPES)


def lookup(name: str) -> type | None:
    """The class registered under ``name``, or None."""
    _load()
    return _TYPES.get(name)


def name_of(cls: type) -> str | None:
    """The name ``cls`` is registered under, or None (registering a library class on first use)."""
    _load()
    return _NAMES.get(cls)


def register_derivation(name: str, rebuild) -> None:
    """Register ``rebuild(plant, data) -> Graph``, which makes again a graph derived from ``plant``.

    ``data`` is the JSON data the derived graph's `emr.modelfile.Derived` gave when it was
    written.  ``rebuild`` must make the graph from its own code, never from code the
    data holds.

    Raises
    ------
    RegistryError
        ``name`` is taken by another function, or ``rebuild`` is not callable.
    """
    if not callable(rebuild):
        raise RegistryError(f"derivation '{name}': {rebuild!r} is not callable")
    known = _DERIVATIONS.get(name)
    if known is not None and known is not rebuild:
        raise RegistryError(f"derivation name '{name}' is already registered for "
                            f"{getattr(known, '__module__', '?')}.{getattr(known, '__qualname__', known)}")
    _DERIVATIONS[name] = rebuild


def derivation(name: str):
    """The function registered to derive again a graph of derivation ``name``, or None.

    Looked up among those registered by imported packages, then in the
    ``emr.derivations`` entry points of the installed ones (imported only then).
    """
    if name not in _DERIVATIONS:
        for ep in metadata.entry_points(group=DERIVATIONS_GROUP):
            if ep.name == name:
                try:
                    register_derivation(name, ep.load())
                except Exception as exc:  # a broken plug-in names itself
                    raise RegistryError(f"derivation '{name}' (entry point '{ep.value}' of group "
                                        f"'{DERIVATIONS_GROUP}') failed to load: {type(exc).__name__}: {exc}") from None
                break
    return _DERIVATIONS.get(name)


def element_types() -> dict[str, type]:
    """The registered element classes by name."""
    return {k: v for k, v in registered().items() if issubclass(v, Element)}


def value_types() -> dict[str, type]:
    """The registered pydantic models and dataclasses (values of ``Graph.meta``) by name."""
    return {k: v for k, v in registered().items() if not issubclass(v, Element)}


def field_names(cls: type) -> list[str]:
    """Constructor fields of a registered value type."""
    if issubclass(cls, BaseModel):
        return list(cls.model_fields)
    return [f.name for f in dataclasses.fields(cls) if f.init]


__all__ = ["register", "register_module", "registered", "lookup", "name_of", "element_types", "value_types",
           "field_names", "register_derivation", "derivation", "RegistryError", "ENTRY_POINT_GROUP",
           "DERIVATIONS_GROUP"]
