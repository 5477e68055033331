"""What every test module shares: the test profiles' paths, and a loaded quick config.

The quick profiles (``data/quick.toml``, the paper profile made small; ``data/quick_code.toml``,
the code profile made small) make a run cost seconds. Modules import the paths from here
(``from conftest import QUICK``), as they import ``command_line`` and ``synthetic``.
"""

from pathlib import Path

import pytest

from repro.config import Config, load_profile

DATA = Path(__file__).parent / "data"
QUICK = DATA / "quick.toml"
QUICK_CODE = DATA / "quick_code.toml"


@pytest.fixture(scope="session")
def quick_config() -> Config:
    """The quick profile, loaded once."""
    return load_profile(QUICK)
