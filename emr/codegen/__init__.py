"""Code generation: the variable graph becomes one flat loop over one state vector.

Three parts, one job each:

* `emr.codegen.layout` — where every quantity lives (`Layout`): the states and the
  energy audit integrals in ``x``, the values in ``v``, the input tables, the sampled
  blocks, the columns of a logged row;
* `emr.codegen.program` — the program (`Program`): the ordered statements, in no
  language (`emr.codegen.nodes`), of one evaluation (inputs, relations, derivatives,
  audit powers: ``_eval``), of the sampled updates (``_update``), of the Jacobian of the
  linearly implicit Euler step (``_jacobian``) and of the time loop of each step method
  (``_loop``: Euler, RK4 or ``"linear-implicit-euler"``, logging and the row at the
  end time included, so that compiled, it runs without returning to Python);
* `emr.codegen.python` — the emitter that writes the program as Python source, through
  the line and block builder of `emr.codegen.writer`; `emr.codegen.c` writes the same
  program as one C99 translation unit, the relations translated from their Python source
  by `emr.codegen.ctranslate` (compiled and loaded by `emr.cbackend`).

`generate` runs the three.  The same source runs as plain Python (the reference loop of
the benchmarks and the tests) or compiled by numba (`emr.jit`); the element relations
are called by name in both, and results are bit-for-bit those of the plain-Python loop
(no fast-math).  The generated functions' arguments are named for what they hold
(``input_times``, ``sample_steps``, ``log_row``, ...), and each function begins with
comments saying so.

Each statement carries a comment naming its variable and unit.  The source is
registered with `linecache` (or, compiled with the persistent cache of `emr.cache`, is a
real module file), so that a traceback shows the generated line and
`inspect.getsource` works.  Why the loop has this shape (the evaluation pasted rather
than called, relations inlined, values kept in local scalars) is measured in
``docs/codegen.md``, which also says how a second emitter plugs in.
"""
from __future__ import annotations

# executing and compiling the source is emr.jit's job; its entry points are kept here too
from ..jit import build, compile_loop, define_functions, jitted, register_source
from ..variables import ALGEBRAIC, DISCRETE, INPUT, STATE
from . import python
from .layout import Layout, layout_of
from .program import (JAC_REL_STEP, JACOBIAN_EVERY, RK_TABLES, SAMPLED_AT_END, Program, build_program,
                      pairwise_sum)


def generate(graph, vg, method: str, audit: bool = True, jacobian_every: int = JACOBIAN_EVERY):
    """Generate the loop source for ``graph``.

    ``method`` is ``"euler"``, ``"rk4"`` or ``"linear-implicit-euler"`` (its Jacobian
    evaluated every ``jacobian_every`` steps: `emr.codegen.program.linear_implicit_increment`).

    Returns
    -------
    source : str
        Python source of ``_eval``, ``_update``, ``_loop`` (and ``_jacobian``).
    layout : Layout
        Array layout.
    relations : dict of str to callable
        Global names the source calls, mapped to element relations.
    params : tuple
        Parameter tuples in the order ``params[k]`` reads them.
    """
    program = generate_program(graph, vg, method, audit, jacobian_every)
    return python.emit(program), program.layout, program.relations, program.params


def generate_program(graph, vg, method: str, audit: bool = True,
                     jacobian_every: int = JACOBIAN_EVERY) -> Program:
    """The `Program` of ``graph`` for ``method``, before any emitter writes it."""
    layout, order = layout_of(graph, vg, audit)
    return build_program(graph, vg, layout, order, method, jacobian_every)


__all__ = ["ALGEBRAIC", "DISCRETE", "INPUT", "JACOBIAN_EVERY", "JAC_REL_STEP", "Layout", "Program", "RK_TABLES",
           "SAMPLED_AT_END", "STATE", "build", "build_program", "compile_loop", "define_functions", "generate",
           "generate_program", "jitted", "layout_of", "pairwise_sum", "register_source"]
