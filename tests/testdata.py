"""Where the tests' files are: the project's top, the test data and the quick profiles.

The quick profiles (``data/quick.toml``, the paper profile made small; ``data/quick_code.toml``,
the code profile made small) make a run cost seconds. Test modules import these names
(``from testdata import QUICK``), as they import ``command_line`` and ``synthetic``: the
``tests`` folder is on pytest's ``pythonpath``, and ``TESTS`` is what a subprocess needs on its
``PYTHONPATH`` to import them too.
"""

from pathlib import Path

TESTS = Path(__file__).resolve().parent
TOP = TESTS.parent
DATA = TESTS / "data"
QUICK = DATA / "quick.toml"
QUICK_CODE = DATA / "quick_code.toml"
