"""What the command-line tests share: two quick runs, made once per test process."""

import pytest
from command_line import exit_code
from testdata import QUICK


@pytest.fixture(scope="session")
def quick_runs(tmp_path_factory):
    """A root with quick single runs 0 and 1, 25 virtual seconds each: read them, or copy them."""
    root = tmp_path_factory.mktemp("quick_runs")
    for seed in ("0", "1"):
        assert exit_code(["run", "--condition", "single", "--seed", seed, "--profile",
                          str(QUICK), "--root", str(root), "--duration", "25"]) == 0
    return root
