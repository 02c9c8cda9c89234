"""Validated, frozen parameter models (emr/params.py)."""
from __future__ import annotations

import pytest
from pydantic import Field, ValidationError

from emr import ParameterError, Params
from emr.library import Chopper, DCBus, Inductor, RoadLoad, VoltageSource


def test_bounds_are_enforced_naming_the_element_and_the_field():
    with pytest.raises(ParameterError, match=r"element 'L1': parameter 'inductance' \[inductance L \[H\]\]"
                                             r".*greater than 0 \(got -0.001\)"):
        Inductor("L1", inductance=-1e-3)
    with pytest.raises(ParameterError, match=r"element 'chop': parameter 'efficiency'.*less than or equal to 1"):
        Chopper("chop", efficiency=1.2)
    with pytest.raises(ParameterError, match=r"element 'bus': parameter 'n_inputs'.*greater than or equal to 2"):
        DCBus("bus", n_inputs=1)


def test_missing_required_parameter():
    with pytest.raises(ParameterError, match=r"element 'L1': parameter 'inductance' \[inductance L \[H\]\] is required"):
        Inductor("L1")


def test_unknown_keyword_is_refused_listing_the_known_ones():
    with pytest.raises(ParameterError, match=r"^element 'L1': unknown parameter 'inductence' "
                                             r"\(known: inductance, resistance, initial_current; did you mean 'inductance'\?\)"):
        Inductor("L1", inductance=1e-3, inductence=1e-3)


def test_every_problem_is_listed_in_one_error():
    with pytest.raises(ParameterError) as info:
        RoadLoad("road", mass=-1.0, rolling=-0.1, colour="red")
    msg = str(info.value)
    assert msg.startswith("element 'road':")
    assert "'mass'" in msg and "'rolling'" in msg and "unknown parameter 'colour'" in msg


def test_parameters_are_frozen_and_copied_on_change():
    L = Inductor("L1", inductance=1e-3)
    with pytest.raises(ValidationError, match="frozen"):
        L.params.inductance = 2.0
    changed = L.params.model_copy(update={"inductance": 2e-3})
    assert (L.params.inductance, changed.inductance) == (1e-3, 2e-3)


def test_as_tuple_turns_numbers_and_tables_into_floats():
    class TableParams(Params):
        gain: int = Field(3, description="gain [-]")
        on: bool = Field(True, description="switch [-]")
        table: tuple[float, ...] = Field((1.0, 2.0, 4.0), description="a table [-]")

    tup = TableParams().as_tuple()
    assert tup.gain == 3.0 and isinstance(tup.gain, float)
    assert tup.on == 1.0
    # a tuple of floats, not an array: an array in the loop's parameters is reference
    # counted at every unpacking (15 % of the FCHEV loop's time went to it)
    assert tup.table == (1.0, 2.0, 4.0) and all(type(x) is float for x in tup.table)
    assert VoltageSource("b", voltage=400.0).params.as_tuple() == (400.0, 0.0)


def test_every_library_parameter_is_documented():
    import inspect

    import emr.library as lib

    for name in lib.__all__:
        cls = getattr(lib, name)
        for field, info in cls.Params.model_fields.items():
            assert info.description, f"{name}.Params.{field} has no description"
        assert cls.__doc__ and ".. math::" in cls.__doc__, f"{name} documents no equation"
        assert inspect.isclass(cls)
