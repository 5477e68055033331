import json
import subprocess
import sys

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq
import pytest
import synthetic
from command_line import naming
from testdata import QUICK

from repro import files, layout, results_tree, store
from repro.config import load_profile
from repro.experiment import Cell, Run, RunError

CONFIG = load_profile("paper").replace(name="synthetic")


def _tables(index=0, condition="allied"):
    return synthetic.tables_for(profile="synthetic", condition=condition, cadence_s=60.0,
                                index=index)


def _path(root, index=0, condition="allied"):
    return Run(Cell("synthetic", 60.0), condition, index).place(root)


def _bytes(path):
    return {f"{name}.parquet": (path / f"{name}.parquet").read_bytes() for name in store.TABLES}


def test_run_dir_layout_is_canonical(tmp_path):
    assert Run(Cell("paper", 60.0), "single", 3).place(tmp_path) == \
        tmp_path / "paper" / "cadence=60" / "single" / "seed=0003"
    assert store.format_cadence(7.5) == "7.5"
    assert store.format_cadence(0.001) == "0.001"
    assert store.format_cadence(240) == "240"
    assert Run(Cell("p", 7.5), "allied", 12345).place(tmp_path).parts[-3:] == \
        ("cadence=7.5", "allied", "seed=12345")
    with pytest.raises(RunError, match=naming("'both'")):
        Run(Cell("p", 1), "both", 0).place(tmp_path)


def test_round_trip_keeps_tables_provenance_and_timing(tmp_path):
    tables, path = _tables(), _path(tmp_path)
    store.write_run(path, tables, provenance=synthetic.provenance(CONFIG), timing={"cpu_s": 1.25})
    back = store.read_run(path)
    for name in store.TABLES:
        assert back[name].replace_schema_metadata().equals(tables[name])
    assert store.read_summary(path) == tables["summary"].to_pylist()[0]
    assert store.read_provenance(path) == synthetic.provenance(CONFIG)
    assert store.read_timing(path) == {"cpu_s": 1.25}
    assert store.is_complete(path)
    assert sorted(p.name for p in path.iterdir()) == sorted(
        [f"{n}.parquet" for n in store.TABLES] + ["timing.json"])


def test_same_tables_and_provenance_give_the_same_bytes(tmp_path):
    tables = _tables()
    store.write_run(_path(tmp_path / "a"), tables, provenance=synthetic.provenance(CONFIG),
                    timing={"cpu_s": 1.0})
    # other chunking, other column order in the summary, other key order, other timing
    chunked = {**tables, "generations": pa.concat_tables(
        [tables["generations"].slice(0, 50), tables["generations"].slice(50)])}
    summary = tables["summary"]
    chunked["summary"] = summary.select(list(reversed(summary.column_names)))
    reordered = dict(reversed(list(synthetic.provenance(CONFIG).items())))
    store.write_run(_path(tmp_path / "b"), chunked, provenance=reordered, timing={"cpu_s": 9.0})
    assert _bytes(_path(tmp_path / "a")) == _bytes(_path(tmp_path / "b"))


def test_a_complete_run_is_kept_without_force_and_replaced_with_it(tmp_path):
    path = _path(tmp_path)
    prov = synthetic.provenance(CONFIG)
    store.write_run(path, _tables(0), provenance=prov, timing={})
    with pytest.raises(store.RunExistsError, match=naming(path)):
        store.write_run(path, _tables(1), provenance=prov, timing={})
    store.write_run(path, _tables(1), provenance=prov, timing={}, force=True)
    assert store.read_run(path)["generations"].num_rows == _tables(1)["generations"].num_rows
    assert [p.name for p in path.parent.iterdir()] == ["seed=0000"]


def test_a_failed_forced_write_leaves_the_old_run(tmp_path, monkeypatch):
    path = _path(tmp_path)
    prov = synthetic.provenance(CONFIG)
    store.write_run(path, _tables(0), provenance=prov, timing={})
    before = _bytes(path)

    def broken(table, where, **kwargs):
        raise OSError("disk full")

    monkeypatch.setattr(pq, "write_table", broken)
    with pytest.raises(store.StoreError, match=naming(path, "disk full")):
        store.write_run(path, _tables(1), provenance=prov, timing={}, force=True)
    assert _bytes(path) == before
    assert [p.name for p in path.parent.iterdir()] == ["seed=0000"]


@pytest.mark.parametrize("change, named", [  # the table, and what of it is wrong
    (lambda t: t.pop("models"), ["generations, preferences, summary"]),  # those given
    (lambda t: t.update(summary=pa.concat_tables([t["summary"]] * 2)), ["summary", "2"]),
    (lambda t: t.update(summary=t["summary"].drop_columns(["side"])), ["summary", "side"]),
    (lambda t: t.update(summary=t["summary"].set_column(
        t["summary"].schema.get_field_index("generations"), "generations", pa.array(["many"]))),
     ["summary", "'many'"]),
])
def test_malformed_tables_are_refused(tmp_path, change, named):
    tables = _tables()
    change(tables)
    with pytest.raises(store.StoreError, match=naming(*named)):
        store.write_run(_path(tmp_path), tables, provenance=synthetic.provenance(CONFIG),
                        timing={})
    assert not _path(tmp_path).exists()


def test_the_store_checks_a_summarys_schema_not_its_values(tmp_path):
    path = synthetic.write(tmp_path, CONFIG, condition="single", index=0, side="up")
    assert store.read_summary(path)["side"] == "up"  # refused by the stats, not here


def test_the_store_and_the_events_do_not_import_each_other():
    code = ("import sys, repro.store; assert 'repro.events.run' not in sys.modules; "
            "assert 'simpy' not in sys.modules; del sys.modules['repro.store']; "
            "import repro.events.run; assert 'repro.store' not in sys.modules")
    subprocess.run([sys.executable, "-c", code], check=True, capture_output=True)


def test_provenance_needs_its_keys(tmp_path):
    with pytest.raises(store.StoreError, match=naming(_path(tmp_path), "'seed'")):
        store.write_run(_path(tmp_path), _tables(), provenance={"config": "{}"}, timing={})


def _corrupt_truncate(file):
    file.write_bytes(file.read_bytes()[:-40])


def _corrupt_garbage(file):
    file.write_bytes(b"not parquet at all" * 10)


def _corrupt_flip(file):
    column = pq.ParquetFile(file).metadata.row_group(0).column(0)
    data = bytearray(file.read_bytes())
    # the last byte of the first column chunk: inside a data page, caught by the page checksum
    data[column.data_page_offset + column.total_compressed_size - 1] ^= 0xFF
    file.write_bytes(bytes(data))


def _foreign(file):
    pq.write_table(pa.table({"x": [1, 2]}), file)


def _missing(file):
    file.unlink()


@pytest.mark.parametrize("damage", [_corrupt_truncate, _corrupt_garbage, _corrupt_flip, _foreign,
                                    _missing])
@pytest.mark.parametrize("name", ["generations", "summary"])
def test_damaged_files_raise_a_store_error_naming_them(tmp_path, damage, name):
    path = _path(tmp_path)
    store.write_run(path, _tables(), provenance=synthetic.provenance(CONFIG), timing={})
    damage(path / f"{name}.parquet")
    with pytest.raises(store.StoreError, match=str(path / name)) as info:
        store.read_run(path)
    assert "\n" not in str(info.value)
    assert not store.is_complete(path)
    # an incomplete run is replaced without force
    store.write_run(path, _tables(), provenance=synthetic.provenance(CONFIG), timing={})
    assert store.is_complete(path)


def test_one_table_reads_alone_and_checked(tmp_path):
    path = _path(tmp_path)
    store.write_run(path, _tables(), provenance=synthetic.provenance(CONFIG), timing={})
    assert store.read_table(path, "generations").equals(store.read_run(path)["generations"])
    _corrupt_flip(path / "models.parquet")  # another table's damage is not in the way
    assert store.read_table(path, "generations").num_rows > 0
    with pytest.raises(store.StoreError, match=str(path / "models")):
        store.read_table(path, "models")
    with pytest.raises(store.StoreError, match=naming("'gens'")):
        store.read_table(path, "gens")


def test_missing_directory(tmp_path):
    with pytest.raises(store.StoreError, match=naming(tmp_path / "nope")):
        store.read_run(tmp_path / "nope")
    with pytest.raises(store.StoreError, match=naming(tmp_path / "summary.parquet")):
        store.read_summary(tmp_path)
    with pytest.raises(store.StoreError, match=naming(tmp_path / "timing.json")):
        store.read_timing(tmp_path)


def test_leftovers_of_a_killed_writer_are_ignored_then_cleaned(tmp_path):
    path = _path(tmp_path)
    leftover = path.parent / ".tmp-seed=0000-dead"
    leftover.mkdir(parents=True)
    (leftover / "generations.parquet").write_bytes(b"half")
    assert layout.run_dirs(tmp_path, Cell("synthetic", 60.0)) == []
    assert not store.is_complete(path)
    store.write_run(path, _tables(), provenance=synthetic.provenance(CONFIG), timing={})
    assert not leftover.exists()
    assert layout.run_dirs(tmp_path, Cell("synthetic", 60.0)) == [path]


def test_load_summaries_orders_checks_location_and_config(tmp_path):
    for condition, index in [("opposing", 1), ("single", 2), ("allied", 0), ("single", 0)]:
        synthetic.write(tmp_path, CONFIG, condition=condition, index=index)
    rows = results_tree.load_summaries(tmp_path, Cell("synthetic", 60.0))
    assert [(r["condition"], r["index"]) for r in rows] == [
        ("single", 0), ("single", 2), ("allied", 0), ("opposing", 1)]
    assert layout.cadences(tmp_path, profile="synthetic") == [60.0]

    other = CONFIG.replace(**{"run.success_window": 7})
    mixed = synthetic.write(tmp_path, other, condition="allied", index=1)
    with pytest.raises(store.StoreError, match=naming("2 configurations", mixed)):
        results_tree.load_summaries(tmp_path, Cell("synthetic", 60.0))


def test_a_run_saved_in_results_is_not_read_from_the_users_own_runs(tmp_path):
    results = tmp_path / "results"
    for index in range(2):
        results_tree.save_summary(synthetic.write(tmp_path / "made", CONFIG, condition="single",
                                               index=index), results)
    other = CONFIG.replace(**{"run.success_window": 7})  # a run of the user's, same name
    synthetic.write(tmp_path / "runs", other, condition="single", index=1)
    rows = results_tree.load_summaries(tmp_path / "runs", Cell("synthetic", 60.0),
                                       results=results)
    assert [r["index"] for r in rows] == [0, 1]
    mixed = synthetic.write(tmp_path / "runs", other, condition="single", index=2)  # not saved
    with pytest.raises(store.StoreError, match=naming("2 configurations", mixed)):
        results_tree.load_summaries(tmp_path / "runs", Cell("synthetic", 60.0),
                                    results=results)


def test_a_run_copied_to_another_place_is_foreign(tmp_path):
    import shutil

    path = synthetic.write(tmp_path, CONFIG, condition="single", index=0)
    shutil.copytree(path, path.parent / "seed=0005")
    with pytest.raises(store.StoreError, match=naming(path.parent / "seed=0005")):
        results_tree.load_summaries(tmp_path, Cell("synthetic", 60.0))


def test_timing_is_plain_json(tmp_path):
    path = synthetic.write(tmp_path, CONFIG, condition="single", index=0)
    assert json.loads((path / "timing.json").read_text()) == {"cpu_s": 2.0}


def test_a_writer_losing_the_race_leaves_the_winners_run(tmp_path, monkeypatch):
    path = _path(tmp_path)
    prov = synthetic.provenance(CONFIG)
    store.write_run(path, _tables(0), provenance=prov, timing={})
    before = _bytes(path)
    calls = []
    real = store.is_complete

    def first_not_yet(p):  # as if the winner renamed its run in after our first check
        calls.append(p)
        return len(calls) > 1 and real(p)

    monkeypatch.setattr(store, "is_complete", first_not_yet)
    with pytest.raises(store.RunExistsError, match=naming(path)):
        store.write_run(path, _tables(1), provenance=prov, timing={})
    assert _bytes(path) == before
    assert [p.name for p in path.parent.iterdir()] == ["seed=0000"]


def _rewrite_provenance(file, old, new, where="arrow"):
    """Change bytes of the provenance in a file's footer.

    The footer holds it twice: as plain key-value metadata (``where="plain"``) and inside the
    base64 ``ARROW:schema`` blob (``"arrow"``); pyarrow's readers use one or the other.
    """
    import base64

    data = file.read_bytes()
    assert len(old) == len(new)
    if where == "plain":
        assert data.count(old) == 1
        file.write_bytes(data.replace(old, new))
        return
    blob = pq.ParquetFile(file).metadata.metadata[b"ARROW:schema"]
    raw = base64.b64decode(blob)
    assert raw.count(old) == 1
    file.write_bytes(data.replace(blob, base64.b64encode(raw.replace(old, new))))


@pytest.mark.parametrize("where", ["plain", "arrow"])
@pytest.mark.parametrize("new", [
    b'"cadence_s":61.0',  # a valid JSON, another config
    b'"cadence_s":6\xff.0',  # not UTF-8 any more
])
@pytest.mark.parametrize("name", ["summary", "models"])
def test_a_flipped_provenance_is_a_store_error_naming_the_file(tmp_path, new, name, where):
    path = synthetic.write(tmp_path, CONFIG, condition="single", index=0)
    _rewrite_provenance(path / f"{name}.parquet", b'"cadence_s":60.0', new, where)
    with pytest.raises(store.StoreError, match=naming(path / f"{name}.parquet")):
        store.read_run(path)
    assert not store.is_complete(path)


@pytest.mark.parametrize("where", ["plain", "arrow"])
def test_a_flipped_result_file_is_a_store_error(tmp_path, where):
    path = synthetic.write(tmp_path / "runs", CONFIG, condition="single", index=0)
    saved = results_tree.save_summary(path, tmp_path / "results")
    _rewrite_provenance(saved, b'"cadence_s":60.0', b'"cadence_s":6\xff.0', where)
    with pytest.raises(store.StoreError, match=naming(saved)):
        results_tree.read_result(saved)


def test_a_renamed_column_fails_the_integrity_check(tmp_path):
    path = synthetic.write(tmp_path, CONFIG, condition="single", index=0)
    file = path / "generations.parquet"
    data = file.read_bytes()
    assert b"best_fu" in data
    file.write_bytes(data.replace(b"best_fu", b"best_gu"))
    with pytest.raises(store.StoreError, match=naming(file)):
        store.read_run(path)



def test_files_without_the_integrity_key_still_read(tmp_path):
    """Runs written before the integrity key existed stay readable (and are not redone)."""
    path = synthetic.write(tmp_path, CONFIG, condition="single", index=0)
    for name in store.TABLES:
        table = pq.read_table(path / f"{name}.parquet")
        meta = {k: v for k, v in table.schema.metadata.items() if k != b"repro.integrity"}
        pq.write_table(table.replace_schema_metadata(meta), path / f"{name}.parquet")
    assert store.is_complete(path)
    assert store.read_provenance(path) == synthetic.provenance(CONFIG)


def test_old_leftovers_of_any_run_go_with_the_next_write_beside_them(tmp_path):
    first = synthetic.write(tmp_path, CONFIG, condition="single", index=1)
    stale = first.parent / f".old-seed=0001-{'a' * 32}"
    swapping = first.parent / f".old-seed=0007-{'b' * 32}"  # seed=0007 is not back yet
    stale.mkdir()
    swapping.mkdir()
    synthetic.write(tmp_path, CONFIG, condition="single", index=0)
    assert not stale.exists() and swapping.exists()


def test_a_claimed_run_is_busy_for_another_writer(tmp_path):
    path = _path(tmp_path)
    with store.claim(path):
        with pytest.raises(store.RunBusyError, match=naming(path)):
            with store.claim(path, wait=False):
                pass
        assert (path.parent / ".lock-seed=0000").exists()
    assert not (path.parent / ".lock-seed=0000").exists()  # no lock files left behind
    with store.claim(path, wait=False):
        pass


def test_a_run_dir_under_a_plain_file_is_one_store_error(tmp_path):
    (tmp_path / "file").write_text("")
    with pytest.raises(store.StoreError, match=naming(tmp_path / "file")):
        store.write_run(_path(tmp_path / "file"), _tables(),
                        provenance=synthetic.provenance(CONFIG), timing={})


def test_unsafe_profile_names_are_refused_by_the_layout(tmp_path):
    with pytest.raises(RunError, match=naming("'../../x'")):
        Run(Cell("../../x", 60.0), "single", 0).place(tmp_path)
    with pytest.raises(RunError, match=naming("cadence", "inf")):
        Run(Cell("p", float("inf")), "single", 0).place(tmp_path)


def test_runs_beyond_the_count_asked_for_are_not_read(tmp_path):
    for index in range(3):
        synthetic.write(tmp_path, CONFIG, condition="single", index=index)
    stray = _path(tmp_path, index=7, condition="single")
    stray.mkdir()
    (stray / "summary.parquet").write_bytes(b"half a run")
    rows = results_tree.load_summaries(tmp_path, Cell("synthetic", 60.0), runs=2)
    assert [r["index"] for r in rows] == [0, 1]
    with pytest.raises(store.StoreError, match=naming(stray)):
        results_tree.load_summaries(tmp_path, Cell("synthetic", 60.0))


def test_results_beyond_the_count_asked_for_are_not_read(tmp_path):
    results = tmp_path / "results"
    for index in range(3):
        results_tree.save_summary(synthetic.write(tmp_path / "runs", CONFIG, condition="single",
                                               index=index), results)
    stray = Run(Cell("synthetic", 60.0), "single", 7).result_file(results)
    stray.write_bytes(b"half a summary")
    rows = results_tree.load_summaries(tmp_path / "none", Cell("synthetic", 60.0),
                                       results=results, runs=2)
    assert [r["index"] for r in rows] == [0, 1]
    with pytest.raises(store.StoreError, match=naming(stray)):
        results_tree.load_summaries(tmp_path / "none", Cell("synthetic", 60.0),
                                    results=results)


@pytest.mark.slow
def test_a_run_process_imports_neither_pandas_nor_plotting_nor_statistics(tmp_path):
    quick = QUICK
    code = ("import sys; from repro.cli import main; "
            f"main(['run', '--condition', 'single', '--seed', '0', '--profile', '{quick}', "
            f"'--root', '{tmp_path}']); "
            "print(sorted({m.split('.')[0] for m in sys.modules} & {'pandas', 'matplotlib', "
            "'statsmodels', 'distributed', 'dask'}))")
    out = subprocess.run([sys.executable, "-c", code], check=True, capture_output=True,
                         text=True).stdout
    assert out.splitlines()[-1] == "[]"


def test_keeping_pandas_out_leaves_statistics_working():
    code = ("import sys, repro.store as s, pyarrow as pa; s.keep_pandas_out(); "
            "pa.Table.from_pylist([{'a': 1.0}]); assert 'pandas' not in sys.modules; "
            "import statsmodels.stats.proportion; assert 'pandas' in sys.modules")
    subprocess.run([sys.executable, "-c", code], check=True, capture_output=True)


def test_a_bit_flip_anywhere_in_a_footer_is_a_store_error_or_changes_nothing(tmp_path):
    """400 of the footer's bytes, drawn seeded, and its length and magic: each flipped once
    (trying every byte took over 100 s and found nothing these do not)."""
    path = _path(tmp_path)
    store.write_run(path, _tables(), provenance=synthetic.provenance(CONFIG), timing={})
    original = store.read_run(path)
    file = path / "summary.parquet"
    data = file.read_bytes()
    footer = int.from_bytes(data[-8:-4], "little") + 8  # the footer, its length and the magic
    outcomes = {"error": 0, "same": 0}
    start = len(data) - footer
    drawn = np.random.default_rng(0).choice(footer - 8, size=min(400, footer - 8), replace=False)
    positions = sorted({*(start + int(k) for k in drawn), *range(len(data) - 8, len(data))})
    for position in positions:
        flipped = bytearray(data)
        flipped[position] ^= 1 << (position % 8)
        file.write_bytes(bytes(flipped))
        try:
            back = store.read_table(path, "summary")
        except store.StoreError as err:
            assert "\n" not in str(err)
            outcomes["error"] += 1
            continue
        assert back.equals(original["summary"]), f"byte {position} changed the summary silently"
        outcomes["same"] += 1
    assert outcomes["error"] > 0 and sum(outcomes.values()) == len(positions)


def test_a_column_of_another_type_is_corrupt(tmp_path):
    path = _path(tmp_path)
    store.write_run(path, _tables(), provenance=synthetic.provenance(CONFIG), timing={})
    file = path / "generations.parquet"
    table = pq.read_table(file)
    k = table.schema.get_field_index("best_fu")
    changed = table.set_column(k, pa.field("best_fu", pa.float32()),
                               table.column(k).cast(pa.float32()))
    pq.write_table(changed.replace_schema_metadata(table.schema.metadata), file)
    with pytest.raises(store.StoreError, match=naming(file, "best_fu")):
        store.read_run(path)


def test_a_file_of_another_run_in_a_run_directory_is_foreign(tmp_path):
    a, b = _path(tmp_path, index=1), _path(tmp_path, index=2)
    store.write_run(a, _tables(index=1), provenance=synthetic.provenance(CONFIG), timing={})
    other = {**synthetic.provenance(CONFIG), "seed": "4,5,6"}
    store.write_run(b, _tables(index=2), provenance=other, timing={})
    (a / "generations.parquet").write_bytes((b / "generations.parquet").read_bytes())
    with pytest.raises(store.StoreError, match=naming(a / "generations.parquet")):
        store.read_run(a)
    assert not store.is_complete(a)


def test_an_atomic_write_that_fails_leaves_the_old_file_and_no_temp(tmp_path, monkeypatch):
    target = tmp_path / "table1.md"
    files.write_atomic(target, "old")
    assert target.read_text() == "old"

    def full(fd):
        raise OSError(28, "No space left on device")

    monkeypatch.setattr(files.os, "fsync", full)
    with pytest.raises(OSError, match="No space"):
        files.write_atomic(target, "new " * 1000)
    assert target.read_text() == "old"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["table1.md"]
