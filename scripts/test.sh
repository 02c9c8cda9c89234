#!/usr/bin/env bash
# The test suite: sets up what it needs, lints the tree (ruff, the rules of pyproject.toml),
# then runs pytest over the tests and the example notebooks (arguments are passed on), on every
# core (pytest-xdist; EMR_TEST_WORKERS=N sets the number of workers, 0 runs in one process).
set -euo pipefail
here=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
bash "$here/scripts/setup.sh" --browser
cd "$here"
.venv/bin/ruff check --quiet . || { echo "test: ruff found the problems above (fix them, or 'ruff check --fix')" >&2; exit 1; }
# one test file per worker (module fixtures are built once), on every core unless told
workers=${EMR_TEST_WORKERS:-auto}
if [ "$workers" = 0 ]; then exec .venv/bin/python -m pytest "$@"; fi
exec .venv/bin/python -m pytest -n "$workers" --dist loadfile "$@"
