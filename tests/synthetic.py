"""Small, real, deterministic runs for testing the store, the statistics and the job machinery.

The tables are synthetic but derived from the run's seed (``Run.seed``), so the same task gives
the same tables in any process, in any order.
"""

import os
import signal
import time
from pathlib import Path

import numpy as np
import pyarrow as pa

from repro import seeding, store
from repro import summary as run_summary
from repro.experiment import Cell, Run

RATES = {"single": 0.18, "allied": 0.29, "opposing": 0.08}


def summary(*, profile, condition, cadence_s, index, success, generations, collective=0,
            side="none", evaluations=None, preferences=7, readings=None, shared=(0, 0),
            training_share=None, ended_share=None, longest_streak=None):
    """One summary row; every reading of a win is ``success`` unless ``readings`` says.

    The columns after the first version are null unless given, as in a summary made before them.
    """
    wins = {reading: success for reading in run_summary.READINGS} | (readings or {})
    return pa.Table.from_pylist([dict(
        profile=profile, condition=condition, cadence_s=float(cadence_s), index=index,
        success=success, **{f"success_{k}": v for k, v in wins.items()},
        generations=generations, generations_collective=collective, side=side,
        evaluations=generations * 30 if evaluations is None else evaluations,
        preferences=preferences, shared_agree=shared[0], shared_disagree=shared[1],
        spearman_sigma_x_median=None, agree_u0_median=None, training_share=training_share,
        ended_share=ended_share, longest_streak=longest_streak)], schema=run_summary.SCHEMA)


def provenance(config, condition="single", index=0):
    return {"config": config.to_json(), "config_sha256": config.sha256(), "seed": "1,2,3",
            "condition": condition, "index": str(index), "versions": "test",
            "git_commit": "test"}


def tables_for(*, profile, condition, cadence_s, index, **row):
    """Four tables of one run; summary fields in ``row`` override the seeded ones."""
    seed = Run(Cell(profile, cadence_s), condition, index).seed_sequence()
    rng = seeding.streams(seed)["evolution"]
    n = int(rng.integers(200, 320))
    success = bool(rng.random() < RATES[condition])
    fields = dict(success=success, generations=n,
                  collective=0 if condition == "single" else int(rng.integers(0, n)),
                  side=str(rng.choice(["left", "right"])) if success else "none")
    fields.update(row)
    n = fields["generations"]
    return {
        "generations": pa.table({"generation": np.arange(n), "time_s": rng.random(n).cumsum(),
                                 "best_fu": rng.random(n),
                                 "rule": rng.choice(["u0", "coll"], n)}),
        "preferences": pa.table({"time_s": rng.random(7), "user": rng.integers(0, 2, 7)}),
        "models": pa.table({"model": ["u0"] * 3, "error": rng.random(3)}),
        "summary": summary(profile=profile, condition=condition, cadence_s=cadence_s,
                           index=index, **fields),
    }


def write(root, config, *, condition, index, **row):
    """Write one synthetic run of ``config`` under ``root``; return its directory."""
    path = Run.of(config, condition, index).place(root)
    tables = tables_for(profile=config.name, condition=condition,
                        cadence_s=config.clients.cadence_s, index=index, **row)
    store.write_run(path, tables, provenance=provenance(config, condition, index),
                    timing={"cpu_s": 2.0})
    return path


def compute(config, task, jobs=1):
    """A deterministic task function for repro.jobs."""
    tables = tables_for(profile=task.profile, condition=task.condition,
                        cadence_s=task.cadence_s, index=task.index)
    return tables, provenance(config, task.condition, task.index), {"cpu_s": 1.5}


def compute_failing_on_3(config, task, jobs=1):
    if task.index == 3:
        raise RuntimeError("synthetic failure")
    return compute(config, task)


def compute_dying_on_3(config, task, jobs=1):
    if task.index == 3:
        os.kill(os.getpid(), signal.SIGKILL)  # kill -9 of the worker, each time
    return compute(config, task)


def compute_dying_once_on_3(config, task, jobs=1):
    """Kill -9 of the worker computing index 3 of a condition, the first time only.

    The first deaths are marked in the directory ``$SYNTHETIC_MARKS`` (workers inherit it).
    """
    mark = Path(os.environ["SYNTHETIC_MARKS"]) / f"{task.condition}-{task.index}"
    if task.index == 3 and not mark.exists():
        mark.touch()
        os.kill(os.getpid(), signal.SIGKILL)
    return compute(config, task)


def compute_slow(config, task, jobs=1):
    time.sleep(0.15)
    return compute(config, task)


def as_older(file):
    """Rewrite a summary file as an earlier commit wrote it: in the first version's columns."""
    import pyarrow.parquet as pq


    older = pq.read_table(file).drop_columns(list(run_summary.VERSIONS.added(1)))
    meta = dict(older.schema.metadata)
    provenance = {k.decode(): v.decode() for k, v in meta.items()
                  if not k.startswith((b"repro.", b"ARROW:"))}
    meta[b"repro.integrity"] = store._integrity("summary", older.column_names, provenance)
    pq.write_table(older.replace_schema_metadata(meta), file, **store._WRITE_OPTIONS)


def _rewrite(file, table, provenance):
    """Write a summary file again as the store writes one: ``table`` with ``provenance``."""
    import pyarrow.parquet as pq

    meta = {k.encode(): v.encode() for k, v in sorted(provenance.items())}
    meta[b"repro.table"] = b"summary"
    meta[b"repro.integrity"] = store._integrity("summary", table.column_names, provenance)
    pq.write_table(table.replace_schema_metadata(meta), file, **store._WRITE_OPTIONS)


def with_provenance(file, provenance):
    """Rewrite a summary file with another provenance (e.g. another git commit), intact."""
    import pyarrow.parquet as pq

    _rewrite(file, pq.read_table(file), provenance)


def with_values(file, **values):
    """Rewrite a summary file with some of its row's values changed, its provenance kept:
    a result another code made (the store's checks cover its provenance, not its data)."""
    import pyarrow.parquet as pq

    table = pq.read_table(file)
    provenance = store.summary_file(file)[1]
    for name, value in values.items():
        k = table.schema.get_field_index(name)
        table = table.set_column(k, table.schema.field(k), pa.array([value],
                                                                     table.schema.field(k).type))
    _rewrite(file, table, provenance)
