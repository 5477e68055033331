import json

import pyarrow as pa
import pyarrow.parquet as pq
import pytest
import synthetic

from repro import store
from repro.config import load_profile

CONFIG = load_profile("paper").replace(name="synthetic")


def _tables(index=0, condition="allied"):
    return synthetic.tables_for(profile="synthetic", condition=condition, cadence_s=60.0,
                                index=index)


def _path(root, index=0, condition="allied"):
    return store.run_dir(root, profile="synthetic", cadence_s=60.0, condition=condition,
                         index=index)


def _bytes(path):
    return {f"{name}.parquet": (path / f"{name}.parquet").read_bytes() for name in store.TABLES}


def test_run_dir_layout_is_canonical(tmp_path):
    assert store.run_dir(tmp_path, profile="paper", cadence_s=60.0, condition="single",
                         index=3) == tmp_path / "paper" / "cadence=60" / "single" / "seed=0003"
    assert store.format_cadence(7.5) == "7.5"
    assert store.format_cadence(0.001) == "0.001"
    assert store.format_cadence(240) == "240"
    assert store.run_dir(tmp_path, profile="p", cadence_s=7.5, condition="allied",
                         index=12345).parts[-3:] == ("cadence=7.5", "allied", "seed=12345")
    with pytest.raises(store.StoreError, match="unknown condition"):
        store.run_dir(tmp_path, profile="p", cadence_s=1, condition="both", index=0)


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
    with pytest.raises(store.RunExistsError, match="already a complete run"):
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
    with pytest.raises(store.StoreError, match="disk full"):
        store.write_run(path, _tables(1), provenance=prov, timing={}, force=True)
    assert _bytes(path) == before
    assert [p.name for p in path.parent.iterdir()] == ["seed=0000"]


@pytest.mark.parametrize("change, message", [
    (lambda t: t.pop("models"), "exactly the tables"),
    (lambda t: t.update(summary=pa.concat_tables([t["summary"]] * 2)), "one row"),
    (lambda t: t.update(summary=t["summary"].drop_columns(["side"])), "missing columns"),
    (lambda t: t.update(summary=t["summary"].set_column(
        t["summary"].schema.get_field_index("side"), "side", pa.array(["up"]))),
     "side 'up'"),
])
def test_malformed_tables_are_refused(tmp_path, change, message):
    tables = _tables()
    change(tables)
    with pytest.raises(store.StoreError, match=message):
        store.write_run(_path(tmp_path), tables, provenance=synthetic.provenance(CONFIG),
                        timing={})
    assert not _path(tmp_path).exists()


def test_provenance_needs_its_keys(tmp_path):
    with pytest.raises(store.StoreError, match="provenance lacks"):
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


def test_missing_directory(tmp_path):
    with pytest.raises(store.StoreError, match="not a run directory"):
        store.read_run(tmp_path / "nope")
    with pytest.raises(store.StoreError, match="missing"):
        store.read_summary(tmp_path)
    with pytest.raises(store.StoreError, match="timing"):
        store.read_timing(tmp_path)


def test_leftovers_of_a_killed_writer_are_ignored_then_cleaned(tmp_path):
    path = _path(tmp_path)
    leftover = path.parent / ".tmp-seed=0000-dead"
    leftover.mkdir(parents=True)
    (leftover / "generations.parquet").write_bytes(b"half")
    assert store.run_dirs(tmp_path, profile="synthetic", cadence_s=60.0) == []
    assert not store.is_complete(path)
    store.write_run(path, _tables(), provenance=synthetic.provenance(CONFIG), timing={})
    assert not leftover.exists()
    assert store.run_dirs(tmp_path, profile="synthetic", cadence_s=60.0) == [path]


def test_load_summaries_orders_checks_location_and_config(tmp_path):
    for condition, index in [("opposing", 1), ("single", 2), ("allied", 0), ("single", 0)]:
        synthetic.write(tmp_path, CONFIG, condition=condition, index=index)
    rows = store.load_summaries(tmp_path, profile="synthetic", cadence_s=60.0)
    assert [(r["condition"], r["index"]) for r in rows] == [
        ("single", 0), ("single", 2), ("allied", 0), ("opposing", 1)]
    assert store.cadences(tmp_path, profile="synthetic") == [60.0]

    other = CONFIG.replace(**{"run.success_window": 7})
    synthetic.write(tmp_path, other, condition="allied", index=1)
    with pytest.raises(store.StoreError, match="2 configurations"):
        store.load_summaries(tmp_path, profile="synthetic", cadence_s=60.0)


def test_a_run_copied_to_another_place_is_foreign(tmp_path):
    import shutil

    path = synthetic.write(tmp_path, CONFIG, condition="single", index=0)
    shutil.copytree(path, path.parent / "seed=0005")
    with pytest.raises(store.StoreError, match="seed=0005.*belongs to"):
        store.load_summaries(tmp_path, profile="synthetic", cadence_s=60.0)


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
    with pytest.raises(store.RunExistsError, match="another writer"):
        store.write_run(path, _tables(1), provenance=prov, timing={})
    assert _bytes(path) == before
    assert [p.name for p in path.parent.iterdir()] == ["seed=0000"]
