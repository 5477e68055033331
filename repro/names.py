"""Every file name in a tree of runs or results, declared once, on the ground floor.

A run's place is ``<root>/<profile>/cadence=<s>/<condition>/seed=<NNNN>/`` (formatted and read
by :class:`repro.experiment.Run`), its result ``.../seed=<NNNN>.parquet``; a run directory
holds a file per table (:func:`table_file`) and :data:`TIMING`; a results root its
:data:`MANIFEST`; a table's or a sweep's directory what :mod:`repro.stats` writes there.
"""

from __future__ import annotations

import re
from pathlib import Path

SEED_PREFIX = "seed="  # the last part of a run's place: seed=<NNNN>
PLACE_NAME = re.compile(rf"{SEED_PREFIX}(\d{{4,}})")
CADENCE_PREFIX = "cadence="  # a cell's place: <root>/<profile>/cadence=<s>
RESULT_SUFFIX = ".parquet"  # a table's file, and a result: a run's place + this
TIMING = "timing.json"  # a run's real seconds, beside its tables
MANIFEST = "manifest.csv"  # a results root's (repro.manifest)
TABLE1_FILES = ("table1.md", "table1.csv", "table1.png")  # repro.stats.write_table1
SWEEP_CSV = "sweep.csv"  # what a sweep's point shows (read back by repro sweep --results)
SWEEP_FILES = ("sweep.md", SWEEP_CSV, "trend.csv", "sweep.png")  # repro.stats.write_sweep


def table_file(run_dir: str | Path, name: str) -> Path:
    """The file of a run's table ``name`` (``summary``, ``generations``, ...) in its directory."""
    return Path(run_dir) / f"{name}{RESULT_SUFFIX}"
