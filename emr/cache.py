"""The persistent compile cache: compiled loops kept on disk between processes.

A compiled loop is kept as a module file holding its generated source, named by a key
that covers everything that changes the machine code: the generated source, the
code of every relation and helper it calls (followed through everything they reach:
functions, numba dispatchers, attribute chains such as ``mod.f`` and ``Cls.f``,
partials with their arguments, the values of simple constants, the cells of closures),
the options it is compiled with, and the emr, numba, llvmlite, numpy and Python
versions.  numba compiles the module's functions with ``cache=True`` and keeps their
machine code beside the file, in ``__pycache__``; a new process with the same key loads
it instead of compiling.  An element whose equations change gets another key: stale
code is never reused.

The folder is ``$EMR_CACHE_DIR`` when set, else the user's cache folder
(``$XDG_CACHE_HOME/emr`` or ``~/.cache/emr`` on Linux, ``~/Library/Caches/emr`` on
macOS, ``%LOCALAPPDATA%\\emr\\Cache`` on Windows).  ``EMR_CACHE=0`` or
``graph.compile(..., cache=False)`` turns it off.  Files are written to a temporary
name and moved into place, so that processes compiling the same graph at the same time
never see a partial file; a damaged entry is removed and compiled again, with a warning.
Figures and the design are in ``docs/cache.md``; ``emr cache info`` and ``emr cache
clear`` manage the folder.

The in-memory caches of emr (and of packages built on it) are `LRU` instances, or
register how to empty them with `register_memory`; `clear_memory` (``emr.clear_caches``)
empties them all.
"""
from __future__ import annotations

import dis
import functools
import hashlib
import importlib.util
import inspect
import os
import shutil
import sys
import threading
import types
import uuid
import warnings
from collections import OrderedDict
from collections.abc import Callable
from pathlib import Path
from typing import Any

#: Bumped when the layout of an entry, or what its key covers, changes.
FORMAT = "2"
ENV_DIR = "EMR_CACHE_DIR"
ENV_SWITCH = "EMR_CACHE"
_PREFIX = "emr_loop_"


class CacheWarning(UserWarning):
    """A cache entry could not be used (damaged, unwritable folder); the loop is compiled again."""


def folder() -> Path:
    """The cache folder (not created)."""
    given = os.environ.get(ENV_DIR)
    if given:
        return Path(given).expanduser()
    home = Path.home()
    if sys.platform == "win32":
        base = os.environ.get("LOCALAPPDATA")
        return (Path(base) if base else home / "AppData" / "Local") / "emr" / "Cache"
    if sys.platform == "darwin":
        return home / "Library" / "Caches" / "emr"
    xdg = os.environ.get("XDG_CACHE_HOME")
    return (Path(xdg) if xdg else home / ".cache") / "emr"


def loops_folder() -> Path:
    """Where the loop modules and numba's files are kept."""
    return folder() / "loops"


def c_folder() -> Path:
    """Where the C backend's compiled libraries are kept (`emr.cbackend`)."""
    return folder() / "c"


def enabled(option: bool | None = None) -> bool:
    """Whether compiled loops go to disk: ``option`` if given, else ``$EMR_CACHE`` (default on)."""
    if option is not None:
        return bool(option)
    return os.environ.get(ENV_SWITCH, "1").strip().lower() not in ("0", "false", "no", "off")


def versions() -> dict[str, str]:
    """Versions of what makes the machine code: emr, numba, llvmlite, numpy, Python."""
    import llvmlite
    import numba
    import numpy

    from . import __version__
    return {"emr": __version__, "numba": numba.__version__, "llvmlite": llvmlite.__version__,
            "numpy": numpy.__version__, "python": sys.version, "format": FORMAT}


def key(source: str, functions: dict[str, Any], options: str = "", opaque: list | None = None) -> str:
    """The key of a loop: a SHA-256 of its source, its functions and the versions.

    Parameters
    ----------
    source : str
        Generated source.
    functions : dict of str to callable
        Every global name the source calls, with what it is bound to (plain functions or
        numba dispatchers); their code is followed through the globals they read (see
        `fingerprint`).
    options : str
        Compile options (numba flags) that change the machine code.
    opaque : list, optional
        When given, every object the key could only name (a class, an object whose
        ``repr`` holds an address) is appended to it: two such objects of one name are not
        told apart by the key, so an in-memory cache adds their identities (`emr.jit`).
    """
    h = hashlib.sha256()
    for name, value in sorted(versions().items()):
        h.update(f"{name}={value}\n".encode())
    h.update(options.encode() + b"\n")
    h.update(source.encode())
    feeder = _Feeder(h, opaque)
    for name in sorted(functions):
        h.update(f"\n{name}:".encode())
        feeder.feed(functions[name])
    return h.hexdigest()


def fingerprint(obj: Any, opaque: list | None = None) -> str:
    """SHA-256 of what ``obj`` computes: its code and everything that code reaches.

    Functions and numba dispatchers (with their options) count by their bytecode,
    constants, names, defaults and closure cells, and by every global their code reads,
    recursively, attribute chains included: ``mod.f``, ``Cls.f`` and ``mod.Cls.f`` count
    by what ``f`` is, not by its name.  A `functools.partial` counts by its function, its
    arguments and its keywords; a bound method by its function and its object.  Arrays
    and tuples count by their content, simple constants by value, modules and classes by
    name.  A function reached twice (recursion, a cycle of helpers) is followed once.

    Parameters
    ----------
    obj : object
        Usually a function or a numba dispatcher.
    opaque : list, optional
        Filled as in `key`.
    """
    h = hashlib.sha256()
    _Feeder(h, opaque).feed(obj)
    return h.hexdigest()


_MISSING = object()
#: Instructions that extend a chain of attribute reads (``LOAD_METHOD`` before Python
#: 3.12, ``LOAD_ATTR`` always); a chain starts at a global or a closure cell.
_CHAIN_LINK = frozenset({"LOAD_ATTR", "LOAD_METHOD"})
#: Beyond this nesting an object counts by a marker: deep data is no code.
_MAX_DEPTH = 50


class _Feeder:
    # one walk over what a set of functions reaches: ``seen`` numbers every function,
    # partial and mutable container met, so that one reached twice (a cycle) is fed once
    # and then by its number, which keeps the hash the same in every process
    def __init__(self, h, opaque: list | None):
        self.h = h
        self.seen: dict[int, int] = {}
        # what was numbered stays alive for the walk, so that no id is given again
        self._kept: list = []
        self.opaque = opaque

    def _first(self, obj) -> bool:
        k = self.seen.get(id(obj))
        if k is not None:
            self.h.update(f"<seen {k}>".encode())
            return False
        self.seen[id(obj)] = len(self.seen)
        self._kept.append(obj)
        return True

    def _name_only(self, obj, text: str) -> None:
        self.h.update(text.encode())
        if self.opaque is not None:
            self.opaque.append(obj)

    def feed(self, obj, depth: int = 0) -> None:
        # functions and dispatchers by their code and what it reads, recursively; values
        # by their content; anything else by its type (and repr when that is stable)
        h = self.h
        if depth > _MAX_DEPTH:
            h.update(b"<deep>")
            return
        py_func = getattr(obj, "py_func", None)
        if py_func is not None and isinstance(py_func, types.FunctionType):
            opts = getattr(obj, "targetoptions", {})
            h.update(f"<dispatcher {sorted((k, repr(v)) for k, v in opts.items())}>".encode())
            obj = py_func
        if isinstance(obj, (staticmethod, classmethod)):
            obj = obj.__func__
        if isinstance(obj, property):
            h.update(b"<property>")
            obj = obj.fget
        if isinstance(obj, types.FunctionType):
            h.update(f"<function {obj.__module__}.{obj.__qualname__}>".encode())
            if self._first(obj):
                self._function(obj, depth)
            return
        if isinstance(obj, functools.partial):
            h.update(b"<partial>")
            if self._first(obj):
                self.feed(obj.func, depth + 1)
                self.feed(obj.args, depth + 1)
                self.feed(obj.keywords, depth + 1)
            return
        if isinstance(obj, types.MethodType):
            h.update(b"<method>")
            self.feed(obj.__func__, depth + 1)
            self.feed(obj.__self__, depth + 1)
            return
        if obj is None or isinstance(obj, (bool, int, float, complex, str, bytes)):
            h.update(f"<{type(obj).__name__} {obj!r}>".encode())
            return
        if isinstance(obj, types.ModuleType):
            # by name: what the code reads of it is followed as a chain (`_function`)
            h.update(f"<module {obj.__name__}>".encode())
            return
        if isinstance(obj, type):
            self._name_only(obj, f"<class {obj.__module__}.{obj.__qualname__}>")
            return
        if isinstance(obj, (tuple, list, frozenset, set)):
            if not isinstance(obj, tuple) and not self._first(obj):
                return
            items = sorted(obj, key=repr) if isinstance(obj, (set, frozenset)) else obj
            h.update(f"<{type(obj).__name__} {len(items)}>".encode())
            for item in items:
                self.feed(item, depth + 1)
            return
        if isinstance(obj, dict):
            if not self._first(obj):
                return
            h.update(f"<dict {len(obj)}>".encode())
            for k in sorted(obj, key=repr):
                h.update(repr(k).encode())
                self.feed(obj[k], depth + 1)
            return
        import numpy as np
        if isinstance(obj, np.ndarray):
            h.update(f"<ndarray {obj.dtype} {obj.shape}>".encode())
            h.update(np.ascontiguousarray(obj).tobytes())
            return
        if isinstance(obj, np.generic):
            h.update(f"<{type(obj).__name__} {obj!r}>".encode())
            return
        text = repr(obj)
        kind = f"{type(obj).__module__}.{type(obj).__qualname__}"
        if " at 0x" in text:
            # a repr holding an address changes in every process: the type alone then
            self._name_only(obj, f"<{kind}>")
        else:
            h.update(f"<{kind} {text}>".encode())

    def _function(self, fn: types.FunctionType, depth: int) -> None:
        h = self.h
        names: list[str] = []
        chains: set[tuple[str, ...]] = set()
        _feed_code(h, fn.__code__, names, chains, top=True)
        self.feed(fn.__defaults__, depth + 1)
        self.feed(fn.__kwdefaults__, depth + 1)
        cells = {}
        for name, cell in zip(fn.__code__.co_freevars, fn.__closure__ or ()):
            try:
                cells[name] = cell.cell_contents
            except ValueError:  # an empty cell
                h.update(b"<empty cell>")
                continue
            self.feed(cells[name], depth + 1)
        glb = fn.__globals__
        for name in sorted(set(names)):
            if name in glb:
                h.update(f"<global {name}>".encode())
                self.feed(glb[name], depth + 1)
        # attribute chains: what ``mod.f`` or ``Cls.f`` is, not only the name of ``mod``
        for chain in sorted(chains):
            root, *attrs = chain
            # a chain's root is a cell of this function (its name in co_freevars,
            # marked by a leading '.') or one of its globals
            obj = cells.get(root[1:], _MISSING) if root.startswith(".") else glb.get(root, _MISSING)
            if obj is _MISSING:
                continue  # a builtin, or a global not defined yet: fed by name above
            h.update(f"<chain {'.'.join(chain)}>".encode())
            for attr in attrs:
                obj = _attribute(obj, attr)
                if obj is _MISSING:
                    h.update(b"<missing>")
                    break
                self.feed(obj, depth + 1)


def _attribute(obj, name: str):
    # the attribute as the code would read it, without running a property or a module's
    # __getattr__ (an import) to get it
    try:
        value = inspect.getattr_static(obj, name, _MISSING)
    except Exception:  # an object whose attributes cannot be inspected
        return _MISSING
    if isinstance(value, (staticmethod, classmethod)):
        return value.__func__
    return value


def _feed_code(h, code: types.CodeType, names: list[str], chains: set, top: bool) -> None:
    h.update(code.co_code)
    h.update(repr((code.co_argcount, code.co_kwonlyargcount, code.co_flags, code.co_varnames,
                   code.co_names, code.co_freevars)).encode())
    names.extend(code.co_names)
    chains.update(_chains(code, top))
    for const in code.co_consts:
        if isinstance(const, types.CodeType):
            _feed_code(h, const, names, chains, top=False)
        else:
            h.update(f"<const {type(const).__name__} {const!r}>".encode())


@functools.lru_cache(maxsize=4096)
def _chains(code: types.CodeType, top: bool) -> frozenset[tuple[str, ...]]:
    # the attribute chains read by ``code``: a global or a cell followed by attribute
    # reads (``mod.sub.f`` is LOAD_GLOBAL mod, LOAD_ATTR sub, LOAD_ATTR/LOAD_METHOD f).
    # A cell is only known in the function's own code (``top``), not in nested code,
    # whose cells are locals of the function.  Kept per code object (reading the
    # bytecode is most of the time of a key): a code object never changes, a function
    # whose __code__ is replaced has another one
    out: set[tuple[str, ...]] = set()
    if not code.co_names:
        return frozenset()
    current: list[str] = []
    free = set(code.co_freevars)
    for ins in dis.get_instructions(code):
        if ins.opname in _CHAIN_LINK and current:
            current.append(ins.argval)
            continue
        if len(current) > 1:
            out.add(tuple(current))
        current = []
        if ins.opname == "LOAD_GLOBAL":
            current = [ins.argval]
        elif ins.opname == "LOAD_DEREF" and top and ins.argval in free:
            current = ["." + ins.argval]
    if len(current) > 1:
        out.add(tuple(current))
    return frozenset(out)


# --- in-memory caches ----------------------------------------------------------------
class LRU:
    """A bounded in-memory cache: beyond ``maxsize`` entries the least recently used goes.

    Every module-level cache of emr (and of the packages built on it) is one of these,
    or registers how to empty it with `register_memory`, so that `clear_memory`
    (``emr.clear_caches()``) empties them all.  Safe to use from several threads.

    Parameters
    ----------
    name : str
        Name under which `clear_memory` reports it (``"emr.jit.build"``).
    maxsize : int
        Most entries kept.
    register : bool
        Register it for `clear_memory` (a cache made for a test need not be).
    """

    def __init__(self, name: str, maxsize: int, register: bool = True):
        if maxsize < 1:
            raise ValueError(f"cache '{name}': maxsize must be at least 1, not {maxsize}")
        self.name = name
        self.maxsize = maxsize
        self._data: OrderedDict = OrderedDict()
        self._lock = threading.RLock()
        if register:
            register_memory(name, self.clear, self.__len__)

    def get(self, key, default=None):
        """The value of ``key`` (now the most recently used), or ``default``."""
        with self._lock:
            if key not in self._data:
                return default
            self._data.move_to_end(key)
            return self._data[key]

    def __getitem__(self, key):
        value = self.get(key, _MISSING)
        if value is _MISSING:
            raise KeyError(key)
        return value

    def __setitem__(self, key, value) -> None:
        with self._lock:
            self._data[key] = value
            self._data.move_to_end(key)
            while len(self._data) > self.maxsize:
                self._data.popitem(last=False)

    def __contains__(self, key) -> bool:
        with self._lock:
            return key in self._data

    def __len__(self) -> int:
        with self._lock:
            return len(self._data)

    def values(self) -> list:
        """The values, least recently used first (a copy)."""
        with self._lock:
            return list(self._data.values())

    def clear(self) -> int:
        """Empty it; returns how many entries there were."""
        with self._lock:
            n = len(self._data)
            self._data.clear()
            return n

    def __repr__(self) -> str:
        return f"LRU({self.name!r}, {len(self)}/{self.maxsize})"


# name → (clear, size): one entry per registered cache, all made at import time, so
# bounded by the number of caches in the code
_MEMORY: dict[str, tuple[Callable[[], Any], Callable[[], int]]] = {}


def register_memory(name: str, clear: Callable[[], Any], size: Callable[[], int] | None = None) -> None:
    """Register an in-memory cache with `clear_memory`.

    A package built on emr (`inversion`) registers its own caches here: emr does not
    import it.

    Parameters
    ----------
    name : str
        Name of the cache (``"inversion.law.unit_settling"``); registering a name again
        replaces the former entry (a module imported again).
    clear : callable
        Empties the cache (``functools.lru_cache``'s ``cache_clear``, `LRU.clear`).
    size : callable, optional
        Its number of entries (``lambda: f.cache_info().currsize``).
    """
    _MEMORY[name] = (clear, size or (lambda: 0))


def memory_info() -> dict[str, int]:
    """The number of entries of every registered in-memory cache, by name."""
    return {name: size() for name, (_, size) in sorted(_MEMORY.items())}


def clear_memory() -> dict[str, int]:
    """Empty every registered in-memory cache (compiled loops, dispatchers, derived helpers).

    What was compiled is compiled again at its next use (from the disk cache when it is
    on).  Objects already made (a compiled `emr.simulation.Simulation`) keep what they
    hold.  Returns the number of entries each cache held, by name.
    """
    before = memory_info()
    for clear, _ in list(_MEMORY.values()):
        clear()
    return before


register_memory("emr.cache.chains", _chains.cache_clear, lambda: _chains.cache_info().currsize)


# --- entries ------------------------------------------------------------------------
def module_path(loop_key: str) -> Path:
    """File of the loop module of ``loop_key``."""
    return loops_folder() / f"{_PREFIX}{loop_key[:32]}.py"


def load_module(source: str, loop_key: str, env: dict) -> tuple[dict, Path] | None:
    """The loop module of ``loop_key`` (written if absent), executed on top of ``env``.

    Returns its namespace and its file, or None when the folder cannot be written (a
    `CacheWarning` says so; the caller compiles in memory).
    """
    path = module_path(loop_key)
    text = f"# emr generated loop (emr.codegen), cache key {loop_key}\n{source}"
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        try:
            current = path.read_text(encoding="utf-8")
        except FileNotFoundError:
            current = None
        if current != text:
            if current is not None:
                warnings.warn(f"damaged compile cache entry '{path}' (its source does not match its key): "
                              "compiling it again", CacheWarning, stacklevel=3)
                purge(path)
            _write(path, text, replace=current is not None)
    except OSError as exc:
        warnings.warn(f"compile cache folder '{path.parent}' cannot be written ({exc}); compiling in memory "
                      f"(set {ENV_DIR} to another folder, or {ENV_SWITCH}=0)", CacheWarning, stacklevel=3)
        return None
    spec = importlib.util.spec_from_file_location(path.stem, path)
    module = importlib.util.module_from_spec(spec)
    module.__dict__.update(env)
    # numba finds a function's module through sys.modules (and rebuilds cached code in it)
    sys.modules[path.stem] = module
    spec.loader.exec_module(module)
    return module.__dict__, path


def _write(path: Path, text: str, replace: bool) -> None:
    # to a temporary name first, then moved into place: another process sees either no
    # file or the whole of it.  A new file is linked (which fails if another process
    # made it meanwhile, keeping the one numba may already have stamped), a damaged one
    # replaced
    tmp = path.with_name(f"{path.name}.tmp.{uuid.uuid4().hex[:12]}")
    tmp.write_text(text, encoding="utf-8")
    try:
        if replace:
            os.replace(tmp, path)
            return
        try:
            os.link(tmp, path)
        except FileExistsError:
            pass
        except OSError:  # no hard links on this file system
            os.replace(tmp, path)
    finally:
        if tmp.exists():
            tmp.unlink()


def purge(path: Path) -> None:
    """Remove one entry: its module file and numba's files for it."""
    path = Path(path)
    for p in [path, *sorted((path.parent / "__pycache__").glob(f"{path.stem}.*"))]:
        try:
            p.unlink()
        except FileNotFoundError:
            pass


def info() -> dict[str, Any]:
    """The folder, its number of entries (compiled loops) and its size [bytes]."""
    root = folder()
    loops = loops_folder()
    entries = sorted(loops.glob(f"{_PREFIX}*.py")) if loops.is_dir() else []
    libs = c_folder()
    entries += sorted(libs.glob("emr_c_*.so")) if libs.is_dir() else []
    size = sum(p.stat().st_size for p in root.rglob("*") if p.is_file()) if root.is_dir() else 0
    return {"folder": str(root), "entries": len(entries), "bytes": size, "enabled": enabled()}


def clear() -> int:
    """Remove every entry; returns how many there were."""
    n = info()["entries"]
    for sub in (loops_folder(), c_folder()):
        if sub.is_dir():
            shutil.rmtree(sub, ignore_errors=True)
    return n


__all__ = [
    "LRU",
    "CacheWarning",
    "c_folder",
    "clear",
    "clear_memory",
    "enabled",
    "fingerprint",
    "folder",
    "info",
    "key",
    "load_module",
    "loops_folder",
    "memory_info",
    "module_path",
    "purge",
    "register_memory",
    "versions",
]
