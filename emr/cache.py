"""The persistent compile cache: compiled loops kept on disk between processes.

A compiled loop is kept as a module file holding its generated source, named by a key
that covers everything that changes the machine code: the generated source, the
code of every relation and helper it calls (followed through the globals they read:
functions, numba dispatchers, the values of simple constants, the cells of closures),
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
"""
from __future__ import annotations

import hashlib
import importlib.util
import os
import shutil
import sys
import types
import uuid
import warnings
from pathlib import Path
from typing import Any

import numpy as np

#: Bumped when the layout of an entry changes.
FORMAT = "1"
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


def key(source: str, functions: dict[str, Any], options: str = "") -> str:
    """The key of a loop: a SHA-256 of its source, its functions and the versions.

    Parameters
    ----------
    source : str
        Generated source.
    functions : dict of str to callable
        Every global name the source calls, with what it is bound to (plain functions or
        numba dispatchers); their code is followed through the globals they read.
    options : str
        Compile options (numba flags) that change the machine code.
    """
    h = hashlib.sha256()
    for name, value in sorted(versions().items()):
        h.update(f"{name}={value}\n".encode())
    h.update(options.encode() + b"\n")
    h.update(source.encode())
    seen: set[int] = set()
    for name in sorted(functions):
        h.update(f"\n{name}:".encode())
        _feed(h, functions[name], seen)
    return h.hexdigest()


def fingerprint(obj: Any) -> str:
    """SHA-256 of what ``obj`` computes (see `key`): its code and what that code reads."""
    h = hashlib.sha256()
    _feed(h, obj, set())
    return h.hexdigest()


def _feed(h, obj, seen: set[int], depth: int = 0) -> None:
    # functions and dispatchers by their code and the globals it reads, recursively;
    # values by their content; anything else by its type (and repr when that is stable)
    if depth > 50:
        h.update(b"<deep>")
        return
    py_func = getattr(obj, "py_func", None)
    if py_func is not None and isinstance(py_func, types.FunctionType):
        opts = getattr(obj, "targetoptions", {})
        h.update(f"<dispatcher {sorted((k, repr(v)) for k, v in opts.items())}>".encode())
        obj = py_func
    if isinstance(obj, (staticmethod, classmethod)):
        obj = obj.__func__
    if isinstance(obj, types.FunctionType):
        h.update(f"<function {obj.__module__}.{obj.__qualname__}>".encode())
        if id(obj) in seen:
            return
        seen.add(id(obj))
        names: list[str] = []
        _feed_code(h, obj.__code__, names)
        _feed(h, obj.__defaults__, seen, depth + 1)
        for cell in obj.__closure__ or ():
            try:
                _feed(h, cell.cell_contents, seen, depth + 1)
            except ValueError:  # an empty cell
                h.update(b"<empty cell>")
        glb = obj.__globals__
        for name in sorted(set(names)):
            if name in glb:
                h.update(f"<global {name}>".encode())
                _feed(h, glb[name], seen, depth + 1)
        return
    if obj is None or isinstance(obj, (bool, int, float, complex, str, bytes)):
        h.update(f"<{type(obj).__name__} {obj!r}>".encode())
        return
    if isinstance(obj, types.ModuleType):
        h.update(f"<module {obj.__name__}>".encode())
        return
    if isinstance(obj, type):
        h.update(f"<class {obj.__module__}.{obj.__qualname__}>".encode())
        return
    if isinstance(obj, (tuple, list, frozenset, set)):
        items = sorted(obj, key=repr) if isinstance(obj, (set, frozenset)) else obj
        h.update(f"<{type(obj).__name__} {len(items)}>".encode())
        for item in items:
            _feed(h, item, seen, depth + 1)
        return
    if isinstance(obj, dict):
        h.update(f"<dict {len(obj)}>".encode())
        for k in sorted(obj, key=repr):
            h.update(repr(k).encode())
            _feed(h, obj[k], seen, depth + 1)
        return
    if isinstance(obj, np.ndarray):
        h.update(f"<ndarray {obj.dtype} {obj.shape}>".encode())
        h.update(np.ascontiguousarray(obj).tobytes())
        return
    if isinstance(obj, np.generic):
        h.update(f"<{type(obj).__name__} {obj!r}>".encode())
        return
    text = repr(obj)
    # a repr holding an address changes in every process: the type alone then
    h.update(f"<{type(obj).__module__}.{type(obj).__qualname__}"
             f"{'' if ' at 0x' in text else ' ' + text}>".encode())


def _feed_code(h, code: types.CodeType, names: list[str]) -> None:
    h.update(code.co_code)
    h.update(repr((code.co_argcount, code.co_kwonlyargcount, code.co_flags, code.co_varnames,
                   code.co_names, code.co_freevars)).encode())
    names.extend(code.co_names)
    for const in code.co_consts:
        if isinstance(const, types.CodeType):
            _feed_code(h, const, names)
        else:
            h.update(f"<const {type(const).__name__} {const!r}>".encode())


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
    size = sum(p.stat().st_size for p in root.rglob("*") if p.is_file()) if root.is_dir() else 0
    return {"folder": str(root), "entries": len(entries), "bytes": size, "enabled": enabled()}


def clear() -> int:
    """Remove every entry; returns how many there were."""
    n = info()["entries"]
    loops = loops_folder()
    if loops.is_dir():
        shutil.rmtree(loops, ignore_errors=True)
    return n


__all__ = [
    "CacheWarning",
    "clear",
    "enabled",
    "fingerprint",
    "folder",
    "info",
    "key",
    "load_module",
    "loops_folder",
    "module_path",
    "purge",
    "versions",
]
