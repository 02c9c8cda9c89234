"""The Python blocks of the design notes run, in order, as one script: a note cannot rot.

Each ```python block of a note is appended to one module written beside the test, then
run: a later block reads the names of an earlier one (the worked example of
docs/strategy.md builds its control once, then runs and sweeps it).  ```console blocks
are not run.
"""
from __future__ import annotations

import re
import runpy
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
#: The notes whose examples run (add a note here when its blocks are meant to run).
NOTES = ["docs/strategy.md"]
BLOCK = re.compile(r"^```python\n(.*?)^```", re.S | re.M)


def python_blocks(text: str) -> list[str]:
    """The ```python blocks of a Markdown text, in order."""
    return BLOCK.findall(text)


def test_blocks_are_found():
    text = "a\n```python\nx = 1\n```\n```console\n$ emr\n```\n```python\ny = x\n```\n"
    assert python_blocks(text) == ["x = 1\n", "y = x\n"]


@pytest.mark.parametrize("note", NOTES)
def test_the_python_blocks_of_a_note_run(note, tmp_path):
    blocks = python_blocks((ROOT / note).read_text(encoding="utf-8"))
    assert blocks, f"{note} has no python block"
    # a file, not exec(): the rules are compiled by numba, which reads their source lines
    script = tmp_path / (Path(note).stem + "_md.py")
    script.write_text("\n\n".join(f"# --- block {k + 1} of {note}\n{b}" for k, b in enumerate(blocks)),
                      encoding="utf-8")
    runpy.run_path(str(script), run_name="__doc_example__")
