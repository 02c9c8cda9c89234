"""First systems a newcomer builds; the systems themselves are in ``examples/newcomers.py``."""
import sys
from pathlib import Path

#: The folder of the examples, put on the import path for ``import newcomers``.
EXAMPLES = Path(__file__).resolve().parents[2] / "examples"
if str(EXAMPLES) not in sys.path:
    sys.path.insert(0, str(EXAMPLES))
