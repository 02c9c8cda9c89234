"""Inversion-based control of the articulated truck, derived by the `inversion` package.

`control_options` gives the arguments of `inversion.derive_control` for a truck plant
(`models.truck.plant.build_plant`): the objectives (vehicle speed, bus voltage), the tuning
inputs assigned to them, the strategy (`models.truck.strategy`) and the limits and settling
times of the derived loops.  `controlled` derives the control and closes the loop;
`build` and `build_two_source` are the registered models ``truck`` and ``truck-two-source``
(the plant with its control defaults in ``meta``).
"""
from __future__ import annotations

import numpy as np

from emr import Graph
from emr.library import Chopper
from emr.quasistatic import quasi_static, static_loops
from inversion import derive_control

from ..cycles import wltc_class3b
from ..study_io import Steps
from .components import HubMotorDrive, LithiumPack, UltracapacitorPack
from .plant import Configuration, TruckSpec, build_plant, cycle_demand, fc_stack
from .strategy import SAMPLE_TIME, make_strategy, with_brakes, with_force_split

#: Steps of the closed loop: RK4 at 0.5 ms, logged every 0.1 s (the derived current loops settle
#: in 20 ms and the double layer of the stack has a 0.75 ms small-signal time constant at 200 A).
STEPS = Steps(dt=5e-4, method="rk4", log_dt=0.1)
#: Settling times of the derived loops [s]: speed, then bus voltage (its current loops are
#: derived ten times faster).
SPEED_RESPONSE = 2.0
BUS_RESPONSE = 0.2
#: Step of the coarse mode of long horizons [s] (docs/long_horizons.md): a divisor of the
#: strategy's sample time.
COARSE_DT = 0.05
#: In the coarse mode every loop settling faster than this [s] is static: the electrical
#: ones (current loops 20 ms, bus 0.2 s), not the speed loop (2 s).
STATIC_BELOW = 1.0


def control_options(plant: Graph, cycle=None, *, strategy=None) -> dict:
    """Arguments of `inversion.derive_control` for a truck plant: objectives, tuning inputs,
    strategy, limits and settling times.

    The same role as `models.fchev.control.control_options`: ``derive_control(plant,
    **control_options(plant, cycle))`` is the truck's control.

    Parameters
    ----------
    plant : Graph
        The truck's plant (`models.truck.plant.build_plant`; its ``meta`` gives the spec,
        the configuration and the trailer mass).
    cycle : DrivingCycle, optional
        Reference of ``chassis.v``; None: given at run time (input ``ref.chassis.v``).
    strategy : TruckStrategy, optional
        Energy management; by default `models.truck.strategy.make_strategy`, its averages
        designed from the demand of ``cycle`` (of WLTC class 3b, a stand-in, when the
        reference is given at run time).  The wheel coupling's force split and, with
        friction brakes, the brakes' force are added as parts of the block
        (`models.truck.strategy.with_force_split`, `models.truck.strategy.with_brakes`).
    """
    spec, cfg = plant.meta["spec"], plant.meta["config"]
    profile = None if cycle is None else (np.asarray(cycle.time_s, float), np.asarray(cycle.speed_ms, float))
    if strategy is None:
        t, p_req = cycle_demand(cycle if cycle is not None else wltc_class3b(), spec, plant.meta["masses"]["trailer"])
        strategy = make_strategy(cfg, spec, t, p_req, speed=profile, trailer_mass=plant.meta["masses"]["trailer"])
    # a governed strategy (the addition TruckSpec.governor) supplies the speed reference itself: it
    # follows the profile where the sources allow
    speed_ref = "strategy" if "reference:chassis.v" in strategy.supplies.values() else profile
    drives = [n for n, el in plant.elements.items() if isinstance(el, HubMotorDrive)]
    choppers = [n for n, el in plant.elements.items() if isinstance(el, Chopper)]
    # the stack current stays on the rising branch of its power curve: past the maximum-power
    # current more current gives less power, and a power loop would run away
    i_fc_max = fc_stack(spec).max_power()[1]
    # the converter's inductor-side voltage stays between 0 and twice the source's open-circuit
    # voltage: a saturated current loop then winds back instead of reversing the converter
    u_src = {"fc": fc_stack(spec).steady_voltage(0.0), "uc": UltracapacitorPack("uc").u_max,
             "bat": LithiumPack("bat").params.n_series * max(LithiumPack("bat").params.ocv)}
    limits = {"L_fc.i": (0.0, i_fc_max)}
    for c in choppers:
        limits[f"{c}.u_h"] = (0.0, 2.0 * u_src[c.split("_", 1)[1]])
    strategy = with_force_split(strategy, force_split(plant, spec))
    speed_inputs = [f"{d}.T_ref" for d in drives]
    if "fb" in plant.elements:
        # friction brakes (the addition TruckSpec.friction_brakes): the braking distribution at 'brakes' gives
        # them what the storages cannot take
        strategy = with_brakes(strategy, spec)
        speed_inputs.append("fb.F_cmd")
    return {
        "objectives": {"chassis.v": speed_ref, "C_bus.u": spec.u_bus},
        "tuning": {"chassis.v": speed_inputs, "C_bus.u": [f"{c}.m" for c in choppers]},
        "strategy": strategy,
        "response_time": {"chassis": SPEED_RESPONSE, "C_bus": BUS_RESPONSE},
        "limits": limits,
    }


def coarse(closed: Graph) -> Graph:
    """The closed loop of a long-horizon run: the EMR's time-scale separation.

    The stack's double layer is quasi-static (`emr.quasistatic.quasi_static`), and every
    derived loop settling faster than `STATIC_BELOW` is static with its accumulation
    (`emr.quasistatic.static_loops`): the converters' current loops (20 ms) and the bus
    voltage loop (`BUS_RESPONSE`, 0.2 s) — the current loops alone static would leave the
    bus loop unstable at coarse steps (docs/long_horizons.md).  The speed loop (2 s) and
    the strategy (sampled at 0.1 s) stay, and set the step: `COARSE_DT`.  Validated against
    the fine run over one whole C-WTVC in ``benchmarks/transport_day.py``.
    """
    return static_loops(quasi_static(closed), faster_than=STATIC_BELOW)


def controlled(cfg: Configuration, spec: TruckSpec, cycle, strategy=None, *, t=None, p_req=None):
    """Plant + inversion-based control + strategy for ``cfg`` following ``cycle``.

    The control is derived in one call of `inversion.derive_control`, with the tuning
    inputs assigned to their objectives (`control_options`):

    1. speed: objective ``chassis.v`` (the cycle speed), tuning inputs the drives' torque
       references; the wheel coupling's distribution splits the force by unit mass (ratio
       outputs ``k_tr``, ``k_tl`` of the strategy block, `models.truck.strategy.with_force_split`);
    2. bus voltage: objective ``C_bus.u`` = 408 V, tuning inputs the converters' ratios; the
       bus coupling's distribution takes the fuel-cell and ultracapacitor branch references
       from the energy-management strategy and the battery takes the rest (the
       ultracapacitor when the trailer and its battery are unhooked).

    The assignment is given (``tuning={objective: [inputs]}``): EMR ties each tuning input
    to the objective of its own chain.

    Parameters
    ----------
    cfg, spec
        Parts and numbers of the truck (`models.truck.plant.build_plant`).
    cycle : DrivingCycle
        The speed reference.
    strategy : TruckStrategy, optional
        Energy management; by default designed from the demand ``(t, p_req)`` when given,
        else from the demand of ``cycle`` for this configuration (`control_options`).

    Returns
    -------
    graph : Graph
        The closed-loop graph; its ``meta`` holds the plant's and the `inversion.Control`
        (``meta["control"]``).
    inputs : dict
        Run inputs (the speed reference table; for a governed strategy, the profile it
        follows, `profile_inputs`).
    """
    plant = build_plant(cfg, spec)
    profile = (np.asarray(cycle.time_s, float), np.asarray(cycle.speed_ms, float))
    if strategy is None and t is not None:
        strategy = make_strategy(cfg, spec, t, p_req, speed=profile, trailer_mass=plant.meta["masses"]["trailer"])
    opts = control_options(plant, cycle, strategy=strategy)
    control = derive_control(plant, **opts)
    g = control.graph
    g.meta.update(plant.meta)
    g.meta["control"] = control
    inputs = dict(control.inputs)
    if opts["objectives"]["chassis.v"] == "strategy":
        inputs.update(profile_inputs(opts["strategy"].name, *profile))
    return g, inputs


def profile_inputs(name: str, times, speeds) -> dict:
    """Run inputs of a governed strategy ``name``: the profile now and one sample ahead."""
    times = np.asarray(times, float)
    return {f"{name}.v_profile": (times, speeds), f"{name}.v_ahead": (times - SAMPLE_TIME, speeds)}


def force_split(plant: Graph, spec: TruckSpec) -> dict[str, float] | None:
    """Ratios of the wheel coupling's force split, by unit mass (None without the trailer)."""
    if "wheels" not in plant.elements:
        return None
    m_tl = plant.meta["masses"]["trailer"]
    m = spec.m_tractor + m_tl
    return {"k_tr": spec.m_tractor / m, "k_tl": m_tl / m}


def build() -> Graph:
    """The three-source truck (fuel cell + ultracapacitor + trailer battery), masses merged.

    Registered as ``truck``; ``meta`` holds the defaults `emr simulate` needs.
    """
    g = build_plant(Configuration())
    _defaults(g)
    return g


def build_two_source() -> Graph:
    """The fuel cell + battery counterpart, registered as ``truck-two-source``."""
    g = build_plant(Configuration(ultracap=False))
    _defaults(g)
    return g


def _defaults(g: Graph) -> None:
    # `emr simulate` of the bare plant: converter ratios near their operating points
    # (stack ≈ 1.3 × the bus voltage, ultracapacitor ≈ 0.35, battery ≈ 1), drives idle.
    # The closed loop with the cycle is `controlled` (or `emr reproduce truck`).
    ratios = {"dcdc_fc.m": 1.3, "dcdc_uc.m": 0.35, "dcdc_bat.m": 1.0}
    inputs = {k: v for k, v in ratios.items() if k.split(".")[0] in g.elements}
    g.meta.update(inputs=inputs, t_end=1.0, dt=STEPS.dt)
    # `emr control` / `derive_control(g)`: the control of `controlled`, the speed reference
    # given at run time (input ``ref.chassis.v``); the C-WTVC table is not distributed, so
    # the strategy's cycle averages are designed from WLTC class 3b's demand (a stand-in:
    # `controlled` designs them from the cycle it follows)
    g.meta.update(control_options(g))


__all__ = ["BUS_RESPONSE", "COARSE_DT", "SPEED_RESPONSE", "STATIC_BELOW", "STEPS", "build", "build_two_source",
           "coarse", "control_options", "controlled", "force_split", "profile_inputs"]
