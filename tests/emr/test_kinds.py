"""Control kinds: any name a layer declares, and the registry of how each is drawn."""
from __future__ import annotations

import pytest

from emr import ControlBlock, DefinitionError, Var
from emr.kinds import GENERIC, SHAPES, control_kind, control_kinds, register_control_kind


def test_a_control_block_takes_any_kind_name_its_layer_declares():
    class Estimator(ControlBlock):
        kind = "my-package_estimator"
        inputs = {"u": Var("V", "measured voltage")}
        internals = {"x": Var("V", "estimate")}

        @staticmethod
        def x(p, u):
            return u

    assert Estimator("est").kind == "my-package_estimator"
    assert ControlBlock.kind == GENERIC and not ControlBlock.settled_holds


@pytest.mark.parametrize("kind, why", [("Observer", "must be lower-case words"), ("two words", "must be lower-case"),
                                       ("source", r"may not be a power-level kind")])
def test_a_bad_control_kind_is_refused_naming_the_class(kind, why):
    with pytest.raises(DefinitionError, match=rf"element class 'Bad' \(.*\): .*{why}"):
        type("Bad", (ControlBlock,), {"kind": kind, "internals": {"y": Var("-", "y")},
                                      "y": staticmethod(lambda p: 0.0)})


def test_the_registry_holds_what_each_layer_registered():
    import inversion.kinds  # noqa: F401 - inversion registers its own kinds

    k = register_control_kind("test-kinds-observer", "observer", shape="barred-parallelogram", fill="#112233",
                              size=(60, 30))
    assert control_kind("test-kinds-observer") is k and k in control_kinds()
    assert (k.label, k.shape, k.fill, k.stroke, k.size) == ("observer", "barred-parallelogram", "#112233", None,
                                                           (60.0, 30.0))
    assert control_kind("inversion-controller").shape == "barred-parallelogram"
    assert control_kind("strategy").shape == "band" and "band" in SHAPES
    with pytest.raises(DefinitionError, match=r"control kind 'test-kinds-observer' is already registered"):
        register_control_kind("test-kinds-observer", "another")
    with pytest.raises(DefinitionError, match=r"shape 'hexagon' is none of parallelogram"):
        register_control_kind("test-kinds-hex", "hex", shape="hexagon")
    with pytest.raises(DefinitionError, match=r"fill 'green' is no '#RRGGBB' colour"):
        register_control_kind("test-kinds-green", "green", fill="green")
    with pytest.raises(DefinitionError, match=r"control kind 'Bad Kind' must be lower-case"):
        register_control_kind("Bad Kind", "bad")
