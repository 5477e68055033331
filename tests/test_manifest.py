"""Results made before a results-changing commit: declared once, listed, refused unless marked."""

import subprocess

import pytest
import synthetic
from testdata import TOP

from repro import changes, layout, manifest, results_tree
from repro.config import load_profile
from repro.errors import StoreError
from repro.experiment import Cell

FIX = changes.by_short("c6ae358")


def _git(*argv):
    return subprocess.run(["git", *argv], cwd=TOP, capture_output=True, text=True)


def _history_here():
    """Whether this checkout holds the declared commits (a full clone, not a tarball)."""
    return all(_git("cat-file", "-e", f"{c.commit}^{{commit}}").returncode == 0
               for c in changes.CHANGES)


needs_history = pytest.mark.skipif(not _history_here(), reason="no git history of the changes")


@needs_history
def test_each_declared_change_is_a_commit_of_this_history_before_head():
    for change in changes.CHANGES:
        assert _git("merge-base", "--is-ancestor", change.commit, "HEAD").returncode == 0
        assert changes.by_short(change.short) == change
    parent = _git("rev-parse", f"{FIX.commit}^").stdout.strip()
    assert changes.lacked_by_history(parent) == (FIX,)  # the commit before the fix lacks it
    assert changes.lacked_by_history(FIX.commit) == ()  # a change holds itself
    assert changes.lacked_by_history("not-a-commit") is None
    assert changes.lacked_by_history("0" * 40) is None  # a hash this history does not know


def test_a_release_at_or_after_every_change_holds_them_and_an_earlier_one_says_nothing():
    assert changes.lacked("unknown", "numpy=2.0,repro=0.2.0") == ()
    assert changes.lacked("unknown", "repro=0.1.0,numpy=2.0") is None
    assert changes.lacked("test", "test") is None
    with pytest.raises(KeyError):
        changes.by_short("1234567")


@pytest.mark.slow  # reads every committed result: about 5 CPU-s
@needs_history
def test_the_committed_manifests_list_every_committed_result_made_before_a_change():
    """Every committed result the history says predates a declared change is marked, at its
    commit, with exactly those changes; no row claims more or less than the history."""
    files = layout.every_result_file(TOP / "results")
    assert len(files) > 1000
    for file in files:
        _, made = results_tree.read_result(file)
        lacking = changes.lacked_by_history(made["git_commit"])
        root, place = manifest.place_in(file)
        listed = manifest.read(root).get(place)
        if listed is not None and listed.git_commit == made["git_commit"]:
            assert listed.predates == tuple(c.short for c in lacking), file
        else:
            assert lacking == (), f"{file} predates {lacking} and is not in its manifest"


def _result(tmp_path, *, git_commit, versions):
    """A synthetic result under tmp_path/results whose provenance names this commit."""
    config = load_profile("paper")
    run_dir = synthetic.write(tmp_path / "runs", config, condition="single", index=0)
    file = results_tree.save_summary(run_dir, tmp_path / "results")
    made = {**synthetic.provenance(config), "git_commit": git_commit, "versions": versions}
    synthetic.with_provenance(file, made)
    return file, Cell.of(config)


def _load(tmp_path, cell):
    return results_tree.load_summaries(tmp_path / "empty", cell, results=tmp_path / "results")


@needs_history
def test_a_result_made_before_the_fix_is_refused_in_one_line_unless_its_manifest_marks_it(
        tmp_path):
    parent = _git("rev-parse", f"{FIX.commit}^").stdout.strip()
    file, cell = _result(tmp_path, git_commit=parent, versions="repro=0.1.0")
    with pytest.raises(StoreError) as refused:
        _load(tmp_path, cell)
    line = str(refused.value)
    assert "\n" not in line and str(file) in line and FIX.short in line and "manifest" in line
    results = tmp_path / "results"
    assert manifest.write(results, manifest.build(results)[results]) == \
        layout.manifest_file(results)
    assert [row["index"] for row in _load(tmp_path, cell)] == [0]  # marked: read
    entry = manifest.read(results)["paper/cadence=60/single/seed=0000.parquet"]
    assert (entry.git_commit, entry.predates, entry.audit) == (parent, (FIX.short,), "")
    manifest.write(results, [manifest.Entry(entry.result, FIX.commit, ())])
    with pytest.raises(StoreError, match=FIX.short):  # listed at another commit: not marked
        _load(tmp_path, cell)


def test_a_result_of_a_release_with_every_change_or_of_no_known_origin_is_read(tmp_path):
    file, cell = _result(tmp_path, git_commit="unknown", versions="repro=0.2.0")
    assert len(_load(tmp_path, cell)) == 1
    synthetic.with_provenance(file, {**results_tree.read_result(file)[1], "versions": "test",
                                     "git_commit": "test"})
    assert len(_load(tmp_path, cell)) == 1  # a test's own: nothing says when it was made


def test_an_earlier_release_no_history_knows_is_refused_unless_listed(tmp_path):
    file, cell = _result(tmp_path, git_commit="f" * 40, versions="repro=0.1.0")
    with pytest.raises(StoreError, match="neither"):
        _load(tmp_path, cell)
    results = tmp_path / "results"
    manifest.write(results, [manifest.Entry("paper/cadence=60/single/seed=0000.parquet",
                                            "f" * 40, (FIX.short,))])
    assert len(_load(tmp_path, cell)) == 1


def test_a_manifest_made_for_other_changes_or_malformed_is_refused(tmp_path):
    file, cell = _result(tmp_path, git_commit="unknown", versions="repro=0.2.0")
    place = layout.manifest_file(tmp_path / "results")
    text = manifest.declared() + "\n" + ",".join(manifest.FIELDS) + "\n"
    for bad, named in ((text.replace(FIX.short, "1234567"), "other results-changing"),
                       (manifest.declared() + "\nresult,commit\n", "not a manifest"),
                       (text + "a,b\n", "fields")):
        place.write_text(bad)
        with pytest.raises(StoreError, match=named):
            _load(tmp_path, cell)
