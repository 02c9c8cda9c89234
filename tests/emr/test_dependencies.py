"""Dependencies declared as they are used (pyproject.toml).

Every third-party package the installed packages import is a declared dependency, every
declared dependency is used, and none is treated as optional: no import of one sits in a
``try`` that catches `ImportError` (a missing dependency is an install error, not a feature
that turns itself off quietly).
"""
from __future__ import annotations

import ast
import re
import sys
import functools
from importlib.metadata import packages_distributions
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
#: The packages pyproject.toml installs (``[tool.setuptools.packages.find]``).
FIRST_PARTY = ("emr", "inversion", "models", "diagrams")
#: Declared, used, and not imported by name: why each is there.
NOT_IMPORTED = {
    "dask": "declared as dask[distributed]: the distributed package is what emr.study imports",
    "h5netcdf": "xarray's engine='h5netcdf' of the .nc files (emr.export)",
    "h5py": "h5netcdf's HDF5 backend, an extra of recent h5netcdf",
}
#: The handlers that make a failed import a silent fallback.
IMPORT_ERRORS = {"ImportError", "ModuleNotFoundError"}


def _norm(name: str) -> str:
    return re.sub(r"[-_.]+", "-", name).lower()


def declared() -> set[str]:
    """Distributions of ``[project] dependencies``, with those their extras bring by name
    (``dask[distributed]`` declares ``distributed``)."""
    tomllib = pytest.importorskip("tomllib")  # Python >= 3.11
    deps = tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]["dependencies"]
    out = set()
    for dep in deps:
        m = re.match(r"\s*([A-Za-z0-9_.-]+)\s*(?:\[([^\]]*)\])?", dep)
        assert m, f"pyproject.toml: cannot read the dependency {dep!r}"
        out.add(_norm(m.group(1)))
        out.update(_norm(e) for e in (m.group(2) or "").split(",") if e.strip())
    return out


def _sources():
    for pkg in FIRST_PARTY:
        for path in sorted((ROOT / pkg).rglob("*.py")):
            yield path, ast.parse(path.read_text(), str(path))


def _imported(node) -> list[str]:
    """Top-level names of the third-party modules one import statement imports."""
    if isinstance(node, ast.Import):
        names = [a.name for a in node.names]
    elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
        names = [node.module]
    else:
        return []
    tops = (n.split(".")[0] for n in names)
    return [t for t in tops if t not in sys.stdlib_module_names and t not in FIRST_PARTY]


@functools.lru_cache(maxsize=1)
def _distributions() -> dict[str, list[str]]:
    # scanning every installed distribution costs a second: once for the whole tree
    return packages_distributions()


def _distribution(module: str) -> str:
    dists = _distributions().get(module)
    assert dists, f"module '{module}' is imported by the code but belongs to no installed distribution"
    return _norm(dists[0])


def used() -> dict[str, set[str]]:
    """``{distribution: files importing it}`` over the installed packages."""
    out: dict[str, set[str]] = {}
    for path, tree in _sources():
        for node in ast.walk(tree):
            for module in _imported(node):
                out.setdefault(_distribution(module), set()).add(str(path.relative_to(ROOT)))
    return out


def test_every_imported_package_is_declared():
    uses = used()
    missing = {d: sorted(files) for d, files in uses.items() if d not in declared()}
    assert missing == {}
    # the packages the issue names, and the two a lazy import once left implicit
    for dist in ("numpy", "numba", "llvmlite", "tqdm", "pandas", "xarray", "distributed", "cloudpickle",
                 "pyarrow"):
        assert dist in uses and dist in declared()


def test_every_declared_package_is_used():
    unused = declared() - set(used())
    assert unused == set(NOT_IMPORTED)
    export = (ROOT / "emr" / "export.py").read_text()
    assert export.count('engine="h5netcdf"') == 2  # written and read with it


def _catches_import_error(handler: ast.ExceptHandler) -> bool:
    if handler.type is None:  # a bare except catches it too
        return True
    types = handler.type.elts if isinstance(handler.type, ast.Tuple) else [handler.type]
    return any(isinstance(t, ast.Name) and t.id in IMPORT_ERRORS for t in types)


def guarded_imports() -> list[str]:
    """``file:line: module`` of every declared dependency imported inside a ``try`` that
    catches `ImportError`."""
    deps = declared()
    found = []
    for path, tree in _sources():
        for node in ast.walk(tree):
            if not isinstance(node, ast.Try) or not any(_catches_import_error(h) for h in node.handlers):
                continue
            for stmt in node.body:
                for sub in ast.walk(stmt):
                    for module in _imported(sub):
                        if _distribution(module) in deps:
                            found.append(f"{path.relative_to(ROOT)}:{sub.lineno}: {module}")
    return found


def test_no_dependency_is_guarded_as_optional():
    assert guarded_imports() == []


def test_the_check_finds_a_guard(tmp_path, monkeypatch):
    # the detector itself, on a module holding the two former guards' shape
    pkg = tmp_path / "emr"
    pkg.mkdir()
    (pkg / "guarded.py").write_text(
        "def bar():\n"
        "    try:\n"
        "        from tqdm import tqdm\n"
        "    except ImportError:\n"
        "        tqdm = None\n"
        "    return tqdm\n"
        "\n"
        "def connect():\n"
        "    try:\n"
        "        import distributed.client\n"
        "    except (OSError, ModuleNotFoundError):\n"
        "        raise RuntimeError('no distributed')\n"
        "    try:\n"
        "        import numpy\n"
        "    except ValueError:\n"  # not an import guard
        "        pass\n")
    (tmp_path / "pyproject.toml").write_text((ROOT / "pyproject.toml").read_text())
    monkeypatch.setitem(globals(), "ROOT", tmp_path)
    monkeypatch.setitem(globals(), "FIRST_PARTY", ("emr",))
    assert guarded_imports() == ["emr/guarded.py:3: tqdm", "emr/guarded.py:10: distributed"]
