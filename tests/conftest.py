"""What every test shares: a loaded quick config (the paths are in ``testdata``)."""

import pytest
from testdata import QUICK

from repro.config import Config, load_profile


@pytest.fixture(scope="session")
def quick_config() -> Config:
    """The quick profile, loaded once."""
    return load_profile(QUICK)
