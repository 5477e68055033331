"""A run's provenance: what made it, and whether a stored run is the run it says it is.

Every file of a run carries it (:func:`repro.store.write_run`): the config as JSON and its
sha256, the run (condition, index) and the entropy words its generators are seeded from
(key ``seed``), the package versions and the git commit. The batch (:mod:`repro.jobs`) asks
:func:`made_by` whether a stored run stands for a task; replays and plots read a run's own
config and run back with :func:`recorded`.
"""

from __future__ import annotations

import importlib.metadata
import json
import subprocess
from pathlib import Path

from repro import store
from repro.config import Config, from_dict
from repro.experiment import Run

PACKAGES = ("repro", "numpy", "scipy", "pybullet", "simpy", "numba", "pyarrow")


class ProvenanceError(store.StoreError):
    """A stored run's provenance is incomplete, or disagrees with itself or its summary."""


def _git_commit() -> str:
    """The commit of the code that ran, or ``unknown`` outside a git checkout."""
    try:
        out = subprocess.run(["git", "rev-parse", "HEAD"], cwd=Path(__file__).parent,
                             capture_output=True, text=True, timeout=10, check=True)
    except (OSError, subprocess.SubprocessError):
        return "unknown"
    return out.stdout.strip()


def make(config: Config, run: Run) -> dict[str, str]:
    """The provenance of ``run`` computed now under ``config``."""
    versions = {name: importlib.metadata.version(name) for name in PACKAGES}
    return {
        "config": config.to_json(), "config_sha256": config.sha256(),
        "condition": run.condition, "index": str(run.index), "seed": run.entropy(),
        "versions": ",".join(f"{k}={v}" for k, v in versions.items()),
        "git_commit": _git_commit(),
    }


def made_by(provenance: dict[str, str], config: Config, run: Run) -> bool:
    """Whether a stored run's or result's provenance is that of ``run`` under ``config``.

    Its config (profile and cadence included) and its condition and index must be the run's:
    a run copied to another run's place is not that run; nor does a run answered by people
    (``repro serve``) stand for one of the surrogates'.
    """
    return (provenance.get("config_sha256") == run.config(config).sha256()
            and run.named_in(provenance) and "users" not in provenance)


def recorded(run_dir: str | Path) -> tuple[dict[str, str], Config, Run]:
    """A run directory's provenance, and the config and run it records, checked.

    The config must match its recorded sha256, the recorded entropy must be the run's, and
    the summary row must name the same run.

    Raises:
        ProvenanceError: any of these does not hold (and StoreError: a file is unreadable).

    """
    provenance = store.read_provenance(run_dir)
    config, run = checked(provenance, store.read_summary(run_dir), run_dir)
    return provenance, config, run


def checked(provenance: dict[str, str], row: dict, where: str | Path) -> tuple[Config, Run]:
    """The config and run a provenance records, checked against itself and its summary row.

    Raises:
        ProvenanceError: as :func:`recorded`, naming ``where``.

    """
    try:
        config = from_dict(json.loads(provenance["config"]))
        run = Run.of(config, provenance["condition"], int(provenance["index"]))
    except (KeyError, ValueError) as err:
        raise ProvenanceError(f"{where}: provenance is incomplete or malformed "
                              f"({err})") from None
    except RecursionError:  # a config nested deeper than any profile: tampered with
        raise ProvenanceError(f"{where}: provenance is malformed (its config is nested too "
                              f"deeply to read)") from None
    if config.sha256() != provenance.get("config_sha256"):
        raise ProvenanceError(f"{where}: the recorded config does not match its recorded "
                              f"sha256 (corrupt)")
    if provenance.get("seed") != run.entropy():
        raise ProvenanceError(f"{where}: the recorded seed {provenance.get('seed')} is not "
                              f"the seed of {run} ({run.entropy()})")
    if not run.summarised_in(row):
        raise ProvenanceError(f"{where}: the summary names another run than the provenance "
                              f"({row['profile']}, {row['cadence_s']}, {row['condition']}, "
                              f"{row['index']})")
    return config, run
