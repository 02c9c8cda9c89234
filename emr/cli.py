"""The ``emr`` command line.

``emr check MODEL`` and ``emr simulate MODEL`` are the core's own subcommands; every
other subcommand is a plug-in, a module registered in the ``emr.commands`` entry-point
group with ``configure(parser)`` and ``run(args)`` (``control`` from ``inversion``,
``diagram`` from ``diagrams``, ``reproduce`` and ``drop-and-pull`` from ``models``).  A
plug-in is imported only when its subcommand runs (or ``emr --help`` lists it), so that
the core never depends on the packages above it.

MODEL is ``path/to/file.py:function``, ``package.module:function`` or a name registered
in the ``emr.models`` group (``fchev``, ``truck``, ``truck-two-source``, ``ev-demo``);
the function returns a `Graph`; the folder of ``file.py`` is put on the import path, so
that the file imports the modules beside it.  Every subcommand takes ``--plugin MODULE``
(repeatable), and the ``EMR_PLUGINS`` environment variable names more modules (separated by
commas or ``os.pathsep``): they are imported before the command runs, so that the elements
they decorate with `emr.register` load from model files.  A package of the user's registers
its models and commands the same way, in its own ``pyproject.toml``::

    [project.entry-points."emr.models"]
    my-car = "my_package.car:build"

    [project.entry-points."emr.commands"]
    my-study = "my_package.study_cli"
"""
from __future__ import annotations

import argparse
import importlib
import importlib.metadata
import importlib.util
import inspect
import os
import re
import sys
from pathlib import Path

from . import __version__
from .errors import EMRError, ModelLoadError

#: Entry-point group of the registered models: name → ``module:function`` returning a Graph.
MODELS_GROUP = "emr.models"
#: Entry-point group of the plug-in subcommands: name → module with ``configure(parser)``
#: and ``run(args)``, and optionally ``HELP`` (else the first line of its docstring).
COMMANDS_GROUP = "emr.commands"
#: Subcommands of the core itself; a plug-in may not take these names.
CORE_COMMANDS = ("check", "simulate", "models")
#: Environment variable naming the modules every command imports first (``--plugin``).
PLUGINS_ENV = "EMR_PLUGINS"
#: Help of ``--plugin``, on every subcommand.
PLUGIN_HELP = ("import this module first (found on the import path or in the current folder), so that the "
               f"elements it registers with emr.register load from model files (repeatable; {PLUGINS_ENV} "
               "names more, comma-separated)")


class DefaultsHelpFormatter(argparse.HelpFormatter):
    """Help that shows each option's default, where it has one worth saying (not None, False or [])."""

    def _get_help_string(self, action):
        text = action.help or ""
        d = action.default
        if "%(default)" in text or d in (None, False, argparse.SUPPRESS) or d == [] or not action.option_strings:
            return text
        return f"{text} (default: %(default)s)"


class PluginError(EMRError):
    """A registered plug-in (entry point of ``emr.models`` or ``emr.commands``) cannot be used."""


def registered(group: str) -> dict[str, importlib.metadata.EntryPoint]:
    """The entry points of ``group``, by name, sorted (nothing is imported).

    A name registered by several installed distributions appears once here; using it
    (`entry_point`) is refused when their targets differ.
    """
    found: dict[str, importlib.metadata.EntryPoint] = {}
    for ep in importlib.metadata.entry_points(group=group):
        found.setdefault(ep.name, ep)
    return dict(sorted(found.items()))


def entry_point(group: str, name: str) -> importlib.metadata.EntryPoint | None:
    """The entry point ``name`` of ``group``, or None when nothing registers it.

    Raises
    ------
    PluginError
        Two installed distributions register ``name`` with different targets.
    """
    eps = [ep for ep in importlib.metadata.entry_points(group=group) if ep.name == name]
    targets = sorted({ep.value for ep in eps})
    if len(targets) > 1:
        raise PluginError(f"entry point '{name}' of group '{group}' is registered twice: "
                          + " and ".join(f"'{t}'" for t in targets))
    return eps[0] if eps else None


def _describe(ep: importlib.metadata.EntryPoint, group: str) -> str:
    return f"entry point '{ep.name} = {ep.value}' of group '{group}'"


def load_command(name: str):
    """Import the module of the plug-in subcommand ``name`` and check its interface.

    Raises
    ------
    PluginError
        No such command, two distributions register it with different targets, its module
        cannot be imported, or it lacks ``configure``/``run``.
    """
    ep = entry_point(COMMANDS_GROUP, name)
    if ep is None:
        raise PluginError(f"no command '{name}' in group '{COMMANDS_GROUP}' (registered: "
                          f"{', '.join(registered(COMMANDS_GROUP)) or 'none'})")
    where = _describe(ep, COMMANDS_GROUP)
    try:
        module = ep.load()
    except ImportError as exc:
        raise PluginError(f"command '{name}': {where} cannot be imported ({type(exc).__name__}: {exc})") from None
    except Exception as exc:  # noqa: BLE001 - any failure of a foreign module is reported naming it
        raise PluginError(f"command '{name}': importing {where} failed: {type(exc).__name__}: {exc}") from None
    missing = [f for f in ("configure", "run") if not callable(getattr(module, f, None))]
    if missing:
        raise PluginError(f"command '{name}': {where} has no {' and no '.join(f'{m}()' for m in missing)} "
                          "(a command module defines configure(parser) and run(args))")
    return module


def command_help(module) -> str:
    """One-line help of a command module: its ``HELP``, else its docstring's first line."""
    text = getattr(module, "HELP", None) or (inspect.getdoc(module) or "").strip().split("\n")[0]
    return text.replace("``", "")


def plugin_modules(given=None, environ=None) -> list[str]:
    """The modules to import before a command: those of ``EMR_PLUGINS``, then ``given`` (``--plugin``), once each.

    ``EMR_PLUGINS`` separates its names with commas or `os.pathsep`.
    """
    env = (os.environ if environ is None else environ).get(PLUGINS_ENV, "")
    names = [n.strip() for n in re.split(rf"[,{re.escape(os.pathsep)}]", env)] + list(given or [])
    return list(dict.fromkeys(n for n in names if n))


def import_plugins(modules) -> list:
    """Import the user's ``modules`` (``--plugin``, ``EMR_PLUGINS``); returns the modules.

    A module is looked for on the import path, then in the current folder (the ``emr``
    script, unlike ``python``, does not put it on the path).

    Raises
    ------
    PluginError
        A name that is no module name, a module that is not found or fails to import.
    """
    out = []
    for name in modules:
        hint = " (give the module's name, without '.py')" if name.endswith(".py") else ""
        if not all(part.isidentifier() for part in name.split(".")):
            raise PluginError(f"plugin '{name}' is not a module name{hint}")
        try:
            if importlib.util.find_spec(name.split(".")[0]) is None and os.getcwd() not in sys.path:
                sys.path.append(os.getcwd())
            out.append(importlib.import_module(name))
        except ModuleNotFoundError as exc:
            raise PluginError(f"plugin '{name}': module not found ({exc}){hint}; put its folder on PYTHONPATH, "
                              "or run emr from that folder") from None
        except EMRError:
            raise
        except Exception as exc:  # noqa: BLE001 - any failure of the user's module is reported naming it
            raise PluginError(f"plugin '{name}': importing it failed: {type(exc).__name__}: {exc}") from None
    return out


#: What a MODEL argument may be, for the help of every command taking one.
MODEL_HELP = ("a registered name (see 'emr models'), a model file (.json, .toml), "
              "path/to/file.py:function or package.module:function")


def load_model(ref: str):
    """Load a graph from a model file, ``file.py:function``, ``package.module:function`` or a registered name.

    A model file (``.json``, ``.toml``; `emr.modelfile`) runs no code: it names
    registered types only.

    Raises
    ------
    ModelLoadError
        The file or module does not exist, the function is missing, or it does not return a Graph.
    emr.modelfile.ModelFileError
        A model file is malformed (every problem named, with its line).
    """
    from .graph import Graph
    from .modelfile import is_model_file

    if is_model_file(ref):
        return Graph.load(ref)
    ep = entry_point(MODELS_GROUP, ref)
    target = ep.value if ep is not None else ref
    if ":" not in target:
        if ep is not None:
            raise ModelLoadError(f"model '{ref}': {_describe(ep, MODELS_GROUP)} names no function "
                                 "(give 'package.module:function')")
        raise ModelLoadError(f"model '{ref}': give 'path/to/file.py:function', 'package.module:function' "
                             f"or a registered name ({', '.join(registered(MODELS_GROUP)) or 'none registered'})")
    where, func = target.rsplit(":", 1)
    label = f"model '{ref}'" + (f" ({_describe(ep, MODELS_GROUP)})" if ep is not None else "")
    if where.endswith(".py"):
        path = Path(where)
        if not path.is_file():
            raise ModelLoadError(f"{label}: file '{where}' does not exist")
        # as python does for a script: the file imports the modules beside it
        folder = str(path.resolve().parent)
        if folder not in sys.path:
            sys.path.insert(0, folder)
        # registered in sys.modules: pydantic resolves the postponed annotations of a
        # Params model defined in the file through its module
        mod_name = f"_emr_model_{path.stem}_{abs(hash(str(path.resolve())))}"
        spec = importlib.util.spec_from_file_location(mod_name, path)
        module = importlib.util.module_from_spec(spec)
        sys.modules[mod_name] = module
        try:
            spec.loader.exec_module(module)
        except EMRError:
            raise
        except Exception as exc:  # noqa: BLE001 - any failure of the user's file is reported naming it
            sys.modules.pop(mod_name, None)
            raise ModelLoadError(f"{label}: importing '{where}' failed: {type(exc).__name__}: {exc}") from None
    else:
        try:
            module = importlib.import_module(where)
        except ModuleNotFoundError as exc:
            raise ModelLoadError(f"{label}: module '{where}' not found ({exc})") from None
        except EMRError:
            raise
        except Exception as exc:  # noqa: BLE001 - any failure of the module is reported naming it
            raise ModelLoadError(f"{label}: importing '{where}' failed: {type(exc).__name__}: {exc}") from None
    fn = getattr(module, func, None)
    if fn is None or not callable(fn):
        raise ModelLoadError(f"{label}: '{where}' has no function '{func}'")
    try:
        graph = fn()
    except EMRError:
        raise
    except Exception as exc:  # noqa: BLE001 - any failure of the model's function is reported naming it
        raise ModelLoadError(f"{label}: '{func}()' failed: {type(exc).__name__}: {exc}") from None
    if not isinstance(graph, Graph):
        raise ModelLoadError(f"{label}: '{func}()' returned {type(graph).__name__}, not an emr.Graph")
    return graph


def _check(args) -> int:
    from .forms import describe

    graph = load_model(args.model)
    problems = graph.problems()
    if problems:
        print(f"graph '{graph.name}': {len(problems)} problem(s)")
        for p in problems:
            print(f"  - {p}")
        return 1
    vg = graph.variables()
    print(f"graph '{graph.name}' is causal: {len(graph.elements)} elements, {len(graph.links)} links, "
          f"{len(vg.states())} states, inputs: {', '.join(vg.inputs()) or 'none'}")
    # the causal form each conversion took from its neighbours, where it is not the declared one
    for line in describe(graph):
        print(f"  form of {line}")
    return 0


#: Run settings of ``emr simulate`` where neither the command line nor the model's ``meta`` gives them.
SIMULATE_DEFAULTS = {"method": "rk4", "dt": 1e-4, "t_end": 10.0}


def read_input_table(name: str, path: str):
    """The ``(times, values)`` table of ``--input NAME=@FILE.csv``: two columns, time [s] and value.

    A header line is skipped; a repeated time is a step (`emr.inputs`).

    Raises
    ------
    EMRError
        The file is missing or a row is not two numbers (the message names the file and line).
    """
    import csv

    import numpy as np

    times, values = [], []
    try:
        with open(path, newline="", encoding="utf-8-sig") as fh:
            for n, row in enumerate(csv.reader(fh), 1):
                if not any(c.strip() for c in row):
                    continue
                try:
                    t, v = (float(c) for c in row[:2])
                    if len(row) != 2:
                        raise ValueError
                except ValueError:
                    if n == 1 and not times:
                        continue  # the header
                    raise EMRError(f"--input {name}=@{path}, line {n}: expected two numbers (time [s], value), "
                                   f"got {row!r}") from None
                times.append(t)
                values.append(v)
    except OSError as exc:
        raise EMRError(f"--input {name}=@{path}: cannot read the file ({exc.strerror or exc})") from None
    if not times:
        raise EMRError(f"--input {name}=@{path}: no rows")
    return np.array(times), np.array(values)


def _simulate(args) -> int:
    graph = load_model(args.model)
    meta = graph.meta
    inputs = dict(meta.get("inputs", {}))
    if args.control:
        from inversion import derive_control  # the CLI may use the upper layers, inside its commands

        control = derive_control(graph)
        graph = control.graph
        # the closed loop's own inputs: the tuning inputs are now computed by its blocks
        inputs = {**graph.meta.get("inputs", {}), **control.inputs}
    for item in args.input or []:
        name, sep, val = item.partition("=")
        if not sep or not name:
            raise EMRError(f"--input '{item}': give NAME=VALUE or NAME=@FILE.csv")
        if val.startswith("@"):
            inputs[name] = read_input_table(name, val[1:])
            continue
        try:
            inputs[name] = float(val)
        except ValueError:
            raise EMRError(f"--input '{item}': give NAME=VALUE with a number, or NAME=@FILE.csv") from None
    # the command line first, then what the model says of itself, then the defaults
    run = {k: getattr(args, k) if getattr(args, k) is not None else meta.get(k, d)
           for k, d in SIMULATE_DEFAULTS.items()}
    sim = graph.compile(dt=float(run["dt"]), method=run["method"])
    try:
        res = sim.run(float(run["t_end"]), inputs, progress=not args.quiet)
    except EMRError as exc:
        # the rows computed before the stop are kept for the user, then the run fails
        partial = getattr(exc, "result", None)
        if args.out and partial is not None:
            print(f"wrote the rows computed before the stop to {partial.to_csv(args.out)}", file=sys.stderr)
        raise
    print(res.summary())
    audit = res.energy_audit()
    print(f"energy balance: max relative error {audit.max_relative_error:.2e}")
    if args.out:
        path = res.to_csv(args.out)
        print(f"wrote {path}")
    if args.view:
        # drawn by the viewer registered in the 'emr.display' group (Result.view)
        res.view(args.view)
        print(f"wrote {args.view}")
    return 0


def _models(args) -> int:
    for name, ep in registered(MODELS_GROUP).items():
        try:
            module, _, func = ep.value.partition(":")
            fn = getattr(importlib.import_module(module), func)
            text = (inspect.getdoc(fn) or "").split("\n")[0]
        except Exception as exc:  # a broken model says so in its line; the others are listed
            text = f"(unavailable: {type(exc).__name__}: {exc})"
        print(f"{name:<18} {text}  [{ep.value}]")
    return 0


def build_parser(describe: bool = True) -> argparse.ArgumentParser:
    """The ``emr`` parser: the core's subcommands and one entry per registered plug-in.

    With ``describe`` the plug-in modules are imported for their one-line help (what
    ``emr --help`` prints); a plug-in that cannot be imported says why in its help line.
    """
    parser = argparse.ArgumentParser(prog="emr", description="Energetic Macroscopic Representation toolkit: "
                                     "check, control, simulate and draw EMR graphs")
    parser.add_argument("--version", action="version", version=f"%(prog)s {__version__}")
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")
    p = sub.add_parser("check", help="check the causality of a model and list every problem",
                       description="Check the causality of a model: every problem is listed; exit 1 if any.")
    p.add_argument("model", help=MODEL_HELP)
    p.add_argument("--plugin", action="append", metavar="MODULE", help=PLUGIN_HELP)
    p.set_defaults(func=_check)
    d = SIMULATE_DEFAULTS
    p = sub.add_parser("simulate", help="compile and run a model, print its final states and energy balance",
                       description="Compile and run a model. Method, step and end time come from the command "
                                   "line, else from the model's meta, else from the defaults shown.")
    p.add_argument("model", help=MODEL_HELP)
    p.add_argument("--dt", type=float, default=None, help=f"fixed step [s] (model's meta, else {d['dt']:g})")
    p.add_argument("--t-end", type=float, default=None, help=f"end time [s] (model's meta, else {d['t_end']:g})")
    p.add_argument("--method", default=None,
                   help=f"euler, rk4, linear-implicit-euler or a scipy solve_ivp method (model's meta, else "
                        f"{d['method']})")
    p.add_argument("--control", action="store_true",
                   help="derive the inversion-based control from the model's meta and run the closed loop")
    p.add_argument("--input", action="append", metavar="NAME=VALUE|NAME=@FILE.csv",
                   help="an input: a constant, or a table of time [s] and value from a CSV file (repeatable)")
    p.add_argument("--out", metavar="FILE.csv", help="write the results to this CSV file")
    p.add_argument("--view", metavar="FILE.html",
                   help="write the run drawn on its EMR, as one self-contained HTML page (emr view)")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    p.add_argument("--plugin", action="append", metavar="MODULE", help=PLUGIN_HELP)
    p.set_defaults(func=_simulate)
    p = sub.add_parser("models", help="list the registered models, one line each",
                       description="List the models registered in the 'emr.models' entry-point group.")
    p.add_argument("--plugin", action="append", metavar="MODULE", help=PLUGIN_HELP)
    p.set_defaults(func=_models)
    for name in registered(COMMANDS_GROUP):
        if name in CORE_COMMANDS:
            continue
        text = None
        if describe:
            try:
                text = command_help(load_command(name))
            except PluginError as exc:
                text = f"(unavailable: {exc})"
        sub.add_parser(name, help=text, add_help=False)
    return parser


def main(argv: list[str] | None = None) -> int:
    """Run ``emr`` with ``argv`` (``sys.argv[1:]`` by default); returns the exit code.

    A plug-in command that cannot be loaded exits with 2 and a message naming its entry point.
    """
    argv = list(sys.argv[1:] if argv is None else argv)
    if argv and argv[0] not in CORE_COMMANDS and argv[0] in registered(COMMANDS_GROUP):
        name = argv[0]
        try:
            module = load_command(name)
        except PluginError as exc:
            print(f"emr {name}: {exc}", file=sys.stderr)
            return 2
        sp = argparse.ArgumentParser(prog=f"emr {name}", description=command_help(module),
                                     formatter_class=DefaultsHelpFormatter)
        module.configure(sp, name) if _takes_name(module.configure) else module.configure(sp)
        try:
            sp.add_argument("--plugin", action="append", metavar="MODULE", help=PLUGIN_HELP)
        except argparse.ArgumentError:
            pass  # the command declares its own --plugin (and imports them itself)
        args = sp.parse_args(argv[1:])
        runner = module.run
    else:
        parser = build_parser(describe=not argv or argv[0] in ("-h", "--help"))
        args = parser.parse_args(argv)
        runner = args.func
    try:
        import_plugins(plugin_modules(getattr(args, "plugin", None)))
        return int(runner(args) or 0)
    except EMRError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 1
    except OSError as exc:  # an output that cannot be written: named, not a traceback
        print(f"error: {exc.strerror or exc}: {exc.filename or ''}".rstrip(": "), file=sys.stderr)
        return 1


def _takes_name(fn) -> bool:
    return len(inspect.signature(fn).parameters) >= 2


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
