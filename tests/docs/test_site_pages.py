"""The pages the documentation site computes from the code (docs/_ext/emr_docs.py).

The builders are plain functions: they run here without Sphinx.  The whole site is built
by ``bash scripts/docs.sh`` (``.ci/run`` builds it with warnings as errors).
"""
import importlib.util
from pathlib import Path

import pytest

import emr.library as lib

EXT = Path(__file__).resolve().parents[2] / "docs" / "_ext" / "emr_docs.py"


@pytest.fixture(scope="module")
def ext():
    spec = importlib.util.spec_from_file_location("emr_docs", EXT)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


@pytest.mark.parametrize("name", ["VoltageSource", "Inductor", "Chopper", "DCBus", "PlanetaryGear", "Battery"])
def test_pictogram_is_the_kind_of_the_element(ext, name):
    cls = getattr(lib, name)
    svg = ext.pictogram_svg(cls)
    assert svg.startswith("<svg") and f'class="emr-{cls.kind}"' in svg and f">{name}</text>" in svg


def test_section_lists_ports_variables_and_parameters_with_units(ext):
    text = "\n".join(ext.element_section("Inductor", lib.Inductor))
    assert ".. autoclass:: emr.library.electrical.Inductor" in text
    # the ports, with what each imposes, and the state
    assert "``in``" in text and "``out``" in text and "flow" in text
    assert "States" in text and "``i``" in text
    # a parameter's unit is the one in brackets in its description
    rows = text.split("* - ")
    inductance = next(r for r in rows if r.startswith("``inductance``"))
    assert "- H\n" in inductance and "required" in inductance


def test_every_library_element_gets_a_section(ext, tmp_path):
    page = tmp_path / "library_elements.rst"
    ext.write_library(page)
    text = page.read_text(encoding="utf-8")
    for name in lib.__all__:
        assert f"\n{name}\n{'-' * len(name)}\n" in text, name
    assert text.count("<svg") == len(lib.__all__)


def test_unit_of_reads_the_bracket_at_the_end(ext):
    assert ext._unit_of("internal resistance R [Ω]") == "Ω"
    assert ext._unit_of("a ratio") == "—"
