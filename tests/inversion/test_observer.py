"""A block kind the library does not have, declared here: a Luenberger observer of the chassis speed.

The two-source EV of `inversion.examples` is driven with its speed *not measured*
(``measured={"chassis.v": False}``): the library's controller refuses that.  A rule of
this module, passed to ``derive_control(rules=[...])``, adds before the speed controller
an observer of kind ``"observer"`` (declared by this module, drawn as this module
registers it) that estimates the speed from the forces on the chassis and the machine's
speed sensor,

.. math:: m\\,\\dot{\\hat v} = F_T - F_R - b\\,\\hat v + \\ell\\,(\\Omega_{in} - c\\,\\hat v),
          \\qquad c = k_{gear} / r_{wheel},

so that the estimation error decays as :math:`e^{-t/\\tau}`, :math:`\\tau = m / (b + \\ell c)`.
The controller reads the estimate (`inversion.assembly.Assembly.estimates`).
"""
from __future__ import annotations

import json
import warnings

import numpy as np
import pytest

import diagrams
from emr.kinds import control_kind, register_control_kind
from emr.library import Chassis
from emr import Var
from inversion import InversionError, control_from_json, derive_control
from inversion.examples import ev_two_source
from inversion.blockspec import BlockSpec
from inversion.control import Block
from inversion.rules import Rule, controller, register_rule, wire
from inversion.rules.relations import rel_args
from emr.jit import jitted

#: The kind of block this package declares (neither emr's nor inversion's).
OBSERVER = "observer"
OBSERVER_FILL = "#C8F0C8"
register_control_kind(OBSERVER, "Luenberger observer", fill=OBSERVER_FILL)

#: Time constant of the estimation error [s], and the estimate's initial error [m/s].
TAU = 0.05
ERR0 = 3.0
SENSOR = "gear.omega_in"


def is_unmeasured_chassis(d, x, preds, el) -> bool:
    """Where the rule applies: the speed of a chassis, not measured."""
    return isinstance(el, Chassis) and d.measured.get(x) is False


def observing(kind: str):
    """The rule's ``apply``: an observer of ``kind`` estimating the speed, then the library's controller."""
    def apply(d, asm, x, preds, el):
        vg = d.variables
        name = asm.unique(f"obs_{el.name}")
        spec = BlockSpec(name)
        owner = f"observer '{name}' of '{x}'"
        rel = f"d_{vg.vars[x].local}"
        args = rel_args(el, rel, vg)
        exprs = {local: "v_hat" if q == x else wire(d, asm, spec, f"w_{local}", q, owner, compensation=False,
                                                     required=True)
                 for local, q in args}
        y = wire(d, asm, spec, "y", SENSOR, owner, compensation=False, required=True)
        c = d.graph.elements["gear"].params.ratio / d.graph.elements["wheel"].params.radius
        m = el.params.mass
        spec.params.update(ell=((m / TAU - el.params.damping) / c, "observer gain ℓ [N·s/rad]"),
                           c=(c, "speed sensor gain Ω_in / v [rad/m]"), m=(m, "mass [kg]"))
        spec.states["v_hat"] = Var("m/s", f"estimate of '{x}'", el.params.initial_speed + ERR0)
        spec.env.update({"_f": jitted(el.relations[rel]), "PP": el.params.as_tuple()})
        call = ", ".join(exprs[local] for local, _ in args)
        spec.add("d_v_hat", None, f"return _f(PP, {call}) + p.ell * ({y} - p.c * v_hat) / p.m")
        blk = spec.build(kind, el.name, f"Luenberger observer of '{x}' from '{SENSOR}'")
        asm.add(Block(name, kind, el.name, rel, [], x, list(spec.measured), list(spec.held), list(spec.dropped),
                      element=blk), spec.feeds)
        asm.estimates[x] = f"{name}.v_hat"
        controller(d, asm, x, preds, el)
    return apply


OBSERVER_RULE = register_rule(Rule("chassis-observer", is_unmeasured_chassis, observing(OBSERVER)))


def _derive(rules):
    return derive_control(ev_two_source(), measured={"chassis.v": False}, rules=rules)


@pytest.fixture(scope="module")
def observed():
    return _derive([OBSERVER_RULE])


def test_without_the_rule_an_unmeasured_state_is_refused():
    with pytest.raises(InversionError, match=r"controller 'ctl_chassis' of 'chassis' needs its state 'chassis\.v' "
                                             r"measured \(no block estimates it\)"):
        _derive(None)


def test_the_rule_adds_the_observer_read_by_the_controller(observed):
    obs, ctl = observed.block("obs_chassis"), observed.block("ctl_chassis")
    assert (obs.kind, obs.inverts, obs.element.kind) == (OBSERVER, "chassis", OBSERVER)
    assert sorted(obs.measured) == sorted([SENSOR, "wheel.F", "road.F", "chassis.delta"])
    assert "chassis.v" not in ctl.measured and ctl.estimated == ["chassis.v"]
    assert observed.graph.feeds["ctl_chassis.meas"] == "obs_chassis.v_hat"
    # no block reads the speed itself
    assert "chassis.v" not in observed.graph.feeds.values()
    assert observed.request["rules"] == [OBSERVER_RULE]


@pytest.mark.slow
def test_the_estimate_converges_and_the_loop_tracks_on_it(observed):
    res = observed.graph.compile(dt=1e-4, method="euler").run(3.0, {**observed.inputs, "ref.v": 12.0})
    t, v, v_hat = res.t, res["chassis.v"], res["obs_chassis.v_hat"]
    assert v[0] == 10.0 and v_hat[0] == 10.0 + ERR0
    err = np.abs(v_hat - v)
    # the error decays with its time constant: e^-4 of it after 4 tau, nothing after 1 s
    k = np.searchsorted(t, 4 * TAU)
    assert err[k] == pytest.approx(ERR0 * np.exp(-4.0), rel=0.1)
    assert err[t > 1.0].max() < 1e-3
    # the loop, closed on the estimate, tracks the reference
    assert v[-1] == pytest.approx(12.0, abs=0.05)


def test_the_control_round_trips_through_json_by_the_rule_name(observed):
    data = json.loads(json.dumps(observed.to_json()))
    assert data["request"]["rules"] == ["chassis-observer"]
    again = control_from_json(data, ev_two_source())
    assert [b.to_dict() for b in again.blocks] == [b.to_dict() for b in observed.blocks]
    assert again.request["rules"] == [OBSERVER_RULE]
    data["request"]["rules"] = ["no-such-rule"]
    with pytest.raises(InversionError, match=r"no inversion rule is registered as 'no-such-rule' \(registered: "
                                             r"controller, distribution, direct, .*chassis-observer"):
        control_from_json(data, ev_two_source())


def test_rules_are_given_by_registered_name_too():
    by_name = _derive(["chassis-observer"])
    assert [b.name for b in by_name.blocks][:2] == ["obs_chassis", "ctl_chassis"]
    with pytest.raises(InversionError, match=r"no inversion rule is registered as 'nope'"):
        _derive(["nope"])
    with pytest.raises(InversionError, match=r"expected inversion.rules.Rule objects or registered rule names, "
                                             r"got int 3"):
        _derive([3])


def test_another_rule_under_a_registered_name_is_refused():
    with pytest.raises(InversionError, match=r"rule named 'chassis-observer' is already registered"):
        register_rule(Rule("chassis-observer", is_unmeasured_chassis, controller))
    assert register_rule(OBSERVER_RULE) is OBSERVER_RULE


def test_the_observer_is_drawn_with_its_registered_pictogram(observed):
    with warnings.catch_warnings():
        warnings.simplefilter("error", diagrams.UnknownKindWarning)
        svg = diagrams.render_svg(observed.plant, observed)
    group = svg[svg.index('<g class="emr-observer" data-element="obs_chassis"'):]
    group = group[:group.index("</g>")]
    assert f'fill="{OBSERVER_FILL}"' in group and "<polygon" in group
    assert 'data-kind="observer"' in svg and "Luenberger observer" in svg


def test_an_unregistered_kind_is_drawn_generic_with_a_warning():
    kind = "plain-observer"
    assert control_kind(kind) is None
    plain = _derive([Rule("plain observer", is_unmeasured_chassis, observing(kind))])
    with pytest.warns(diagrams.UnknownKindWarning, match=r"element 'obs_chassis' .*control kind 'plain-observer' "
                                                         r"is registered by no layer"):
        svg = diagrams.render_svg(plain.plant, plain)
    group = svg[svg.index('<g class="emr-plain-observer" data-element="obs_chassis"'):]
    group = group[:group.index("</g>")]
    assert 'fill="#BFEFFF"' in group and "<polygon" in group   # the generic control block's
    # a rule not registered cannot be saved: the file could not name it
    with pytest.raises(InversionError, match=r"rule 'plain observer' is not registered"):
        plain.to_json()


def test_the_closed_loop_saves_as_a_model_file_and_loads_with_its_rule(observed):
    from emr import Graph

    again = Graph.from_json(observed.graph.to_json())
    assert sorted(again.elements) == sorted(observed.graph.elements)
    assert again.elements["obs_chassis"].kind == OBSERVER and again.feeds["ctl_chassis.meas"] == "obs_chassis.v_hat"
