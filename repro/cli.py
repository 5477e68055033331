"""``repro``: the one command-line entry point (``python -m repro`` too).

Bad input (an unknown profile or condition, a bad value, a missing or corrupt run, an output
place that cannot be written) gets one line on stderr and exit status 2, never a traceback, and
is found before the first run starts; nothing already written is replaced without ``--force``.
SIGTERM is handled like Ctrl-C: the pool's workers are stopped, complete runs are kept.
"""

from __future__ import annotations

import argparse
import contextlib
import importlib.metadata
import math
import os
import signal
import sys
import tempfile
from collections.abc import Callable, Iterator
from pathlib import Path

from repro.config import Config, ConfigError, load_profile
from repro.experiment import CONDITIONS, MAX_RUNS, Run

EXIT_USAGE = 2
BENCHMARKS = Path(__file__).resolve().parent.parent / "benchmarks"  # in a source checkout only
EXIT_TERMINATED = 128 + signal.SIGTERM
RESUMABLE = "complete runs are kept, rerun to resume"  # what a stopped batch leaves
MAX_PROBE, MAX_MUTANTS = 100_000, 1_000  # the probe's controllers: hours of physics already


class UsageError(Exception):
    """Input the user can fix; shown as one line, exit status 2."""


class Terminated(KeyboardInterrupt):
    """SIGTERM, raised in the main thread so that it unwinds like Ctrl-C."""


def _on_sigterm(signum: int, frame: object) -> None:
    raise Terminated


class _Parser(argparse.ArgumentParser):
    """An argument parser whose errors are one line (with a pointer to ``--help``)."""

    def error(self, message: str) -> None:  # noqa: D102
        self.exit(EXIT_USAGE, f"{self.prog}: error: {message} (see {self.prog} --help)\n")


def _path(text: str) -> Path:
    """A path argument, never empty (that would be the current directory)."""
    if not text.strip():
        raise argparse.ArgumentTypeError("must be a path, got an empty one")
    return Path(text)


def _number(text: str, kind: type = float):
    """``kind(text)``, refusing the underscores Python allows inside numbers (``1_0``)."""
    if "_" in text:
        raise ValueError(text)
    return kind(text)


def _positive(text: str) -> float:
    try:
        value = _number(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"not a number: {text!r}") from None
    if not math.isfinite(value):
        raise argparse.ArgumentTypeError(f"must be a finite number, got {text}")
    if not value > 0:
        raise argparse.ArgumentTypeError(f"must be > 0, got {text}")
    return value


def _whole(minimum: int, maximum: int | None = None):
    """An argparse type: a whole number >= ``minimum`` (and <= ``maximum``)."""

    def parse(text: str) -> int:
        try:
            value = _number(text, int)
        except ValueError:
            raise argparse.ArgumentTypeError(f"not a whole number: {text!r}") from None
        if value < minimum:
            raise argparse.ArgumentTypeError(f"must be >= {minimum}, got {text}")
        if maximum is not None and value > maximum:
            raise argparse.ArgumentTypeError(f"must be <= {maximum}, got {text}")
        return value

    return parse


_count, _index = _whole(1), _whole(0)
_runs, _run_index = _whole(1, MAX_RUNS), _whole(0, MAX_RUNS - 1)


def _writable(path: Path, what: str) -> None:
    """Raise UsageError unless ``path`` is, or can be made, a directory we can write in.

    Nothing is left behind: the check makes and removes a hidden directory in the nearest
    place that exists.
    """
    existing = Path(path)
    while not os.path.lexists(existing) and existing.parent != existing:
        existing = existing.parent
    if not existing.is_dir():
        raise UsageError(f"{what} {path} cannot be made: {existing} is not a directory")
    try:
        os.rmdir(tempfile.mkdtemp(prefix=".repro-check-", dir=existing))
    except OSError as err:
        raise UsageError(f"{what} {path} cannot be written: "
                         f"{err.strerror or err} ({existing})") from None


@contextlib.contextmanager
def _no_empty_leftovers(directory: Path) -> Iterator[None]:
    """On failure, remove ``directory`` (and its parents) if made now and still without runs."""
    made = [d for d in (directory, *directory.parents) if not os.path.lexists(d)]
    try:
        yield
    except BaseException:
        if made:  # deepest first, so that each directory is empty when its turn comes
            for dirpath, _, _ in sorted(os.walk(made[-1]), key=lambda w: -len(w[0])):
                with contextlib.suppress(OSError):
                    os.rmdir(dirpath)
        raise


def _config(args: argparse.Namespace) -> Config:
    """The profile with the command line's overrides (``--set``, then the named options)."""
    profile = config = load_profile(args.profile)
    for text in getattr(args, "set", None) or []:
        config = config.replace(**_overrides(text))
    if args.writes and config.name == profile.name and config.sha256() != profile.sha256():
        raise UsageError(f"--set changes profile {profile.name}: runs of a changed profile need "
                         f"a name of their own (add name=...), or they would mix with its runs")
    overrides = {}
    if getattr(args, "cadence", None) is not None:
        overrides["clients.cadence_s"] = args.cadence
    if getattr(args, "duration", None) is not None:
        overrides["run.duration_s"] = args.duration
    return config.replace(**overrides) if overrides else config


def _workers(args: argparse.Namespace) -> int:
    """``--workers``, or one per core available."""
    from repro.pool import cores

    return args.workers or cores()


def _evaluations(args: argparse.Namespace):  # -> repro.evaluations.Evaluations
    """Where a run's physics goes: ``--jobs`` processes, or one per core available."""
    from repro.evaluations import Evaluations
    from repro.pool import cores

    return Evaluations(args.jobs or cores())


def _print_summary(summary: dict, cpu_s: float | None) -> None:
    for key, value in summary.items():
        print(f"{key:>24}: {value}")
    if cpu_s is not None:
        print(f"{'cpu_s':>24}: {cpu_s:.1f}")


# -- run, replay --------------------------------------------------------------------------------

def cmd_run(args: argparse.Namespace) -> int:
    """Run one (condition, seed), write its directory, print its summary."""
    from repro import store
    from repro.events import simulate

    store.keep_pandas_out()
    config = _config(args)
    run = Run.of(config, args.condition, args.seed)
    path = run.path(args.root)
    if store.is_complete(path) and not args.force:
        raise UsageError(f"{path} exists already (use --force to replace it)")
    if not args.force and (odd := store.foreign_files(path)):
        raise UsageError(f"{path} holds files a run does not write ({', '.join(odd)}): move "
                         f"them away, or use --force to replace the directory")
    _writable(args.root, "--root")
    if os.path.lexists(path):  # --force: the old run must be replaceable before it is redone
        if not path.is_dir():
            raise UsageError(f"{path} is not a run directory; it cannot be replaced")
        _writable(path.parent, "the directory of")
    with _no_empty_leftovers(args.root / config.name), store.claim(path, wait=False):
        print(f"running {run.condition} seed {run.index} ({config.run.duration_s:g} virtual "
              f"s) -> {path}", file=sys.stderr)
        with _progress(config) as shown, _evaluations(args) as evaluations:
            tables, provenance, timing = simulate(config, run, on_generation=shown,
                                                  evaluations=evaluations)
        store.write_run(path, tables, provenance=provenance, timing=timing, force=args.force)
    _print_summary(tables["summary"].to_pylist()[0], timing["cpu_s"])
    return 0


@contextlib.contextmanager
def _progress(config: Config) -> Iterator:
    """A bar on stderr of a run's virtual time, with its generations; yields its callback.

    Shown on a terminal only (``disable=None``): in a log it would be a line per generation.
    """
    from tqdm import tqdm

    total = config.run.duration_s
    with tqdm(total=total, unit="virtual s", file=sys.stderr, leave=False, disable=None,
              bar_format="{l_bar}{bar}| {n:.0f}/{total:.0f} virtual s [{elapsed}<{remaining}"
                         "{postfix}]") as bar:
        def shown(generation: int, now_us: int) -> None:
            bar.set_postfix_str(f"generation {generation}", refresh=False)
            bar.update(min(now_us / 1e6, total) - bar.n)

        yield shown


def cmd_replay(args: argparse.Namespace) -> int:
    """Re-run a run directory from its recorded config and seed; compare every table."""
    from repro import store
    from repro.events import simulate
    from repro.experiment import LATER
    from repro.provenance import recorded

    store.keep_pandas_out()
    stored = {**store.read_run(args.run_dir), **store.read_extras(args.run_dir)}
    provenance, config, run = recorded(args.run_dir)
    if "users" in provenance:  # a live run (repro serve): its people's answers are fed back
        from repro.live.answers import ReplayError

        try:
            tables, replayed = _replay_live(args, provenance, config, run, stored)
        except ReplayError as err:
            print(f"differs: answers ({' '.join(str(err).split())})")
            return 1
    else:
        with _progress(config) as shown, _evaluations(args) as evaluations:
            tables, replayed, _ = simulate(config, run, on_generation=shown,
                                           evaluations=evaluations)
    if store.older(stored["summary"].to_pylist()[0]):
        tables["summary"] = store.without_later(tables["summary"])
        print(f"note: the stored summary was made before its columns {', '.join(LATER)}; "
              "compared without them", file=sys.stderr)
    differ = sorted(name for name in {*tables, *stored} if name not in tables
                    or name not in stored
                    or not tables[name].equals(stored[name].replace_schema_metadata(None)))
    if replayed["versions"] != provenance.get("versions"):
        print(f"note: package versions differ: recorded {provenance.get('versions')}, "
              f"now {replayed['versions']}", file=sys.stderr)
    if differ:
        print(f"differs: {', '.join(differ)}")
        return 1
    print("identical")
    return 0


def _replay_live(args: argparse.Namespace, provenance: dict[str, str], config: Config,
                 run: Run, stored: dict) -> tuple[dict, dict[str, str]]:
    """Replay a live run from its ``answers.parquet`` (among the ``stored`` tables)."""
    from repro.live import answers

    run_dir = args.run_dir

    if "answers" not in stored:
        raise UsageError(f"{run_dir} is a live run (users {provenance['users']}) without its "
                         f"answers.parquet")
    try:
        users = answers.check_users(run.condition, provenance["users"].split(","))
    except ValueError as err:
        raise UsageError(f"{run_dir}: the recorded users do not fit the run ({err})") from None
    with _evaluations(args) as evaluations:
        return answers.replay(config, run=run, users=users, answers=stored["answers"],
                              evaluations=evaluations)


# -- serve --------------------------------------------------------------------------------------

def _speed(text: str) -> float | None:
    """``--speed``: virtual seconds per wall second, or ``machine`` (None: measured here)."""
    return None if text == "machine" else _positive(text)


def cmd_serve(args: argparse.Namespace) -> int:
    """Run the server in real time: people answer on their pages, surrogates beside them."""
    from repro import store
    from repro.live import answers, session, web

    store.keep_pandas_out()
    config = _config(args)
    try:
        users = answers.check_users(args.condition, args.user)
    except ValueError as err:
        raise UsageError(f"--user: {err}") from None
    index = args.seed
    if index is None:  # the lowest index not taken, so that each session gets a place
        index = next(i for i in range(MAX_RUNS)
                     if not os.path.lexists(Run.of(config, args.condition, i).path(args.root)))
    run = Run.of(config, args.condition, index)
    path = run.path(args.root)
    if store.is_complete(path) and not args.force:
        raise UsageError(f"{path} exists already (use --force to replace it)")
    _writable(args.root, "--root")
    try:
        sockets = web.listen(args.port)
    except OSError as err:
        raise UsageError(f"cannot serve on {web.ADDRESS}:{args.port}: "
                         f"{err.strerror or err}") from None
    evaluations = _evaluations(args)
    speed = session.machine_speed(config, evaluations) if args.speed is None else args.speed
    live = session.Session(config, run=run, users=users, speed=speed, path=path,
                           force=args.force, evaluations=evaluations)
    pace = f"{speed:.3g} virtual s per wall s" + (", machine speed" if args.speed is None
                                                  else "")
    with (evaluations, _no_empty_leftovers(args.root / config.name),
          store.claim(path, wait=False)):
        print(f"serving {run.condition} seed {run.index} ({config.run.duration_s:g} virtual s "
              f"at {pace}) -> {path}", file=sys.stderr)
        for user in live.desk.users:
            print(f"user {user}: http://{web.ADDRESS}:{web.port_of(sockets)}/user/{user}",
                  file=sys.stderr, flush=True)
        tables = session.serve(live, sockets=sockets)
    _print_summary(tables["summary"].to_pylist()[0], None)
    return 0


# -- plots --------------------------------------------------------------------------------------

def cmd_behavior(args: argparse.Namespace) -> int:
    """A top view of given controllers' paths (``repro behavior --weights FILE.npy ...``)."""
    import numpy as np

    from repro import physics
    from repro.physics.controller import N_WEIGHTS
    from repro.stats.topview import plot_topview

    config = _config(args)
    if not args.weights:
        raise UsageError("behavior needs --weights FILE.npy (one or more)")
    default = Path("runs") / f"{Path(args.weights[0]).stem}-topview.png"
    out = _figure_out(Path(args.out) if args.out else default, force=args.force)
    weights, labels = [], []
    for file in args.weights:
        try:
            w = np.atleast_2d(np.load(file, mmap_mode="r"))  # a header's shape costs nothing
        except (OSError, ValueError, EOFError) as err:
            raise UsageError(f"cannot read {file}: {' '.join(str(err).split())}") from None
        if w.ndim != 2 or w.shape[1] != N_WEIGHTS or w.dtype.kind not in "iuf" \
                or not np.isfinite(w).all():
            raise UsageError(f"{file} must hold rows of {N_WEIGHTS} finite numbers, got "
                             f"shape {w.shape} of {w.dtype}"
                             + ("" if w.dtype.kind not in "iuf" or np.isfinite(w).all()
                                else " with NaN or infinite values"))
        if w.shape[0] == 0:
            raise UsageError(f"{file} holds no controllers (shape {w.shape})")
        weights.append(w.astype(float))
        labels += [Path(file).stem] * len(weights[-1])
    behaviors = physics.evaluate_many(np.vstack(weights), config.physics)
    with _writing(out):
        plot_topview(behaviors=behaviors, labels=labels, physics=config.physics, path=out)
    print(out)
    return 0


def cmd_plot(args: argparse.Namespace) -> int:
    """Figure 5 and the top view of a run (``plot behavior`` is :func:`cmd_behavior`'s old name)."""
    import numpy as np

    from repro import physics
    from repro.stats.topview import plot_topview

    if args.target == Path("behavior"):
        print("repro: `plot behavior` is deprecated, use `repro behavior --weights ...`",
              file=sys.stderr)
        return cmd_behavior(args)
    from repro import store
    from repro.provenance import recorded
    from repro.stats import figure5

    run_dir = args.target
    tables = store.read_run(run_dir)
    _, config, run = recorded(run_dir)
    beside = run_dir.resolve()
    default = beside.with_name(f"{beside.name}-figure5.png")  # beside the run, not inside it
    out = _figure_out(Path(args.out) if args.out else default, force=args.force)
    top = _figure_out(beside.with_name(f"{beside.name}-topview.png") if not args.out
                      else out.with_name(out.stem + "-topview.png"), force=args.force)
    with _writing(out):
        figure5.plot(tables["generations"], barrier_y=config.physics.barrier_y, path=out,
                     title=f"{run.condition} seed {run.index}")
    best = figure5.distinct_best(tables["generations"], count=6)
    behaviors = physics.evaluate_many(np.array([w for _, _, w in best]), config.physics)
    with _writing(top):
        plot_topview(behaviors=behaviors, labels=[f"gen {g} (t={t:.0f} s)" for g, t, _ in best],
                     physics=config.physics, path=top)
    print(out)
    print(top)
    return 0


def _figure_out(path: Path, *, force: bool) -> Path:
    """Return a figure's path once it is known to be writable and not in the way."""
    if path.suffix.lower() != ".png":
        raise UsageError(f"{path}: figures are PNG files, name it *.png")
    return _file_out(path, force=force)


def _file_out(path: Path, *, force: bool) -> Path:
    """Return an output file's path once its place is writable and nothing is in the way."""
    if path.is_dir():
        raise UsageError(f"{path} is a directory, not a file")
    if path.exists() and not force:
        raise UsageError(f"{path} exists already (use --force to replace it)")
    if not path.parent.is_dir():
        raise UsageError(f"{path} cannot be written: {path.parent} is not a directory")
    _writable(path.parent, "the directory of")
    return path


@contextlib.contextmanager
def _writing(path: Path) -> Iterator[None]:
    """Turn a failed write of ``path`` into one line."""
    try:
        yield
    except OSError as err:
        raise UsageError(f"cannot write {err.filename or path}: {err.strerror or err}") from None


# -- batches ------------------------------------------------------------------------------------

def cmd_table1(args: argparse.Namespace) -> int:
    """Run every missing (condition, seed) of Table 1, then compute and write the table."""
    from repro import jobs
    from repro.stats import write_table1

    config = _config(args)
    cadence_s = config.clients.cadence_s
    _batch_places(args)
    _run_batch(args, config, jobs.plan(root=args.root, config=config,
                                       conditions=args.conditions, runs=args.runs))
    out_dir = _table_dir(args, config)
    with _writing(out_dir or "Table 1's files"):
        text = write_table1(args.root, profile=config.name, cadence_s=cadence_s,
                            success_rule=config.run.success_rule, results=args.results,
                            runs=args.runs, conditions=args.conditions, out_dir=out_dir)
    print(text)
    return 0


def _batch_places(args: argparse.Namespace) -> None:
    """Refuse, before any run, a ``--root``, ``--results`` or ``--out`` that cannot be written."""
    for option in ("root", "results", "out"):
        if getattr(args, option) is not None:
            _writable(getattr(args, option), f"--{option}")


def _run_batch(args: argparse.Namespace, config: Config, planned: list[Run], *,
               older_too: bool = False) -> None:
    """Run what ``planned`` lacks; with ``--results``, skip what it holds and save there.

    Every place it will save in is checked first. Each summary is saved as soon as its run is
    complete, and what is complete is saved even after a failure or a stop. With
    ``older_too`` a result saved before the summary's later columns existed counts as lacking
    (:func:`repro.jobs.unsaved`).
    """
    from repro import jobs, store

    if args.results is not None:  # each condition's place, e.g. not under a file
        for place in dict.fromkeys(store.result_file(args.results, t).parent for t in planned):
            _writable(place, "--results")
    tasks = planned
    if args.results is not None and not args.force:
        tasks = jobs.unsaved(planned, results=args.results, config=config, older_too=older_too)
        if len(planned) > len(tasks):
            print(f"{len(planned) - len(tasks)} of {len(planned)} runs are saved in "
                  f"{args.results}", file=sys.stderr)

    def save(task: jobs.Task) -> None:
        store.save_summary(task.path(args.root), args.results)

    try:
        with _no_empty_leftovers(args.root / config.name):
            jobs.run_tasks(tasks, root=args.root, config=config, workers=_workers(args),
                           dask_address=args.dask, force=args.force,
                           on_done=save if args.results is not None else None,
                           measured=planned)
    finally:
        failed = []
        for task in tasks if args.results is not None else ():
            if store.is_complete(task.path(args.root)):
                try:
                    save(task)
                except store.StoreError as err:  # the others are still saved
                    failed.append(err)
        if failed:
            raise failed[0]


def _table_dir(args: argparse.Namespace, config: Config) -> Path | None:
    """Where Table 1 goes: ``--out``; else beside the results only if it shows all of them.

    A committed table stands for every summary saved under ``--results``; a table of fewer
    runs or conditions goes under ``--root`` instead, and a line on stderr says so.
    """
    from repro import store

    if args.out is not None or args.results is None:
        return args.out
    cadence_s = config.clients.cadence_s
    saved = store.result_files(args.results, profile=config.name, cadence_s=cadence_s)
    # a result's place names its run (<condition>/seed=NNNN.parquet); the table reads them whole
    if all(int(f.stem.removeprefix("seed=")) < args.runs and f.parent.name in args.conditions
           for f in saved):
        return None
    out = store.cadence_dir(args.root, profile=config.name, cadence_s=cadence_s)
    _note_elsewhere(store.cadence_dir(args.results, profile=config.name, cadence_s=cadence_s),
                    "table", out)
    return out


def _sweep_dir(args: argparse.Namespace, config: Config) -> Path | None:
    """Where the sweep goes: ``--out``; else ``<results>/<profile>`` unless it would drop points.

    A sweep saved there is replaced only by one that shows each of its cadences and conditions
    (and every run saved at them); a sweep of fewer goes under ``--root`` with a line on stderr.
    """
    import csv

    if args.out is not None or args.results is None:
        return args.out
    place = args.results / config.name
    try:
        with open(place / "sweep.csv", newline="") as file:
            shown = {(float(row["cadence_s"]), row["condition"]) for row in csv.DictReader(file)}
    except (OSError, KeyError, ValueError):
        return place  # none there yet (or not one of ours: it is replaced)
    if shown <= {(c, condition) for c in args.values for condition in args.conditions}:
        return place
    out = args.root / config.name
    _note_elsewhere(place, "sweep", out)
    return out


def _note_elsewhere(place: Path, what: str, out: Path) -> None:
    print(f"note: {place} holds runs this {what} leaves out, so its {what} there stays; this one "
          f"goes to {out}", file=sys.stderr)


def cmd_sweep(args: argparse.Namespace) -> int:
    """Table 1's conditions at each cadence, then the sweep's table and plot."""
    from repro import jobs
    from repro.stats import write_sweep

    config = _config(args)
    _batch_places(args)
    _run_batch(args, config, jobs.plan_sweep(root=args.root, config=config,
                                             conditions=args.conditions, runs=args.runs,
                                             cadence_values=args.values), older_too=True)
    out_dir = _sweep_dir(args, config)
    with _writing(out_dir or "the sweep's files"):
        text = write_sweep(args.root, profile=config.name, cadence_values=args.values,
                           results=args.results, runs=args.runs, conditions=args.conditions,
                           out_dir=out_dir)
    print(text)
    return 0


def cmd_calibrate(args: argparse.Namespace) -> int:
    """Fit the cost model to the paper's generations per run (single 312, allied 259)."""
    from repro.events import calibrate

    config = _config(args)
    print(calibrate.calibrate(config, runs=args.runs, workers=_workers(args),
                              rounds=args.rounds, jobs=args.jobs))
    return 0


def _overrides(text: str) -> dict[str, object]:
    """``KEY=VALUE[,KEY=VALUE...]`` as config overrides; a value is TOML, else a string.

    A comma starts the next override only where a ``KEY=`` follows, so a value may be a TOML
    list: ``physics.light_position=[2, 5, 0.25]``.
    """
    import re
    import tomllib

    overrides: dict[str, object] = {}
    parts = re.split(r",(?=\s*[A-Za-z_][\w.]*\s*=)", text)
    for item in filter(None, (part.strip() for part in parts)):
        key, sep, value = item.partition("=")
        if not sep or not key.strip():
            raise UsageError(f"not KEY=VALUE: {item!r} (e.g. physics.compass=parts_1_2_x)")
        try:
            overrides[key.strip()] = tomllib.loads(f"v = {value.strip()}")["v"]
        except tomllib.TOMLDecodeError:
            overrides[key.strip()] = value.strip()
        except RecursionError:
            raise UsageError(f"{key.strip()}: the value nests too deeply") from None
    return overrides


def cmd_probe(args: argparse.Namespace) -> int:
    """Behaviour statistics of random (and evolved) controllers, one row per physics variant."""
    from repro import probe

    if args.n < 2 * args.folds:
        raise UsageError(f"--n must be at least 2 x --folds ({2 * args.folds}), got {args.n}")
    if args.out is not None:
        _file_out(args.out, force=args.force)
    base = _config(args)
    variants = [("profile" + "".join(f" {t}" for t in args.set or []), base)]
    variants += [(text, base.replace(**_overrides(text))) for text in args.variant or []]
    sets = [("random", probe.random_weights(args.n, seed=args.draw,
                                            init_range=base.evolution.init_range))]
    if args.run:
        evolved = probe.evolved_weights(args.run, mutants=args.mutants, scale=args.mutation,
                                        seed=args.draw)
        if len(evolved) < 2 * args.folds:
            raise UsageError(f"the runs hold {len(evolved)} evolved controllers with mutants, "
                             f"fewer than 2 x --folds; raise --mutants")
        sets.append((f"evolved ({len(evolved)})", evolved))
    rows = [(label, name, weights, config.physics)
            for label, config in variants for name, weights in sets]
    with _evaluations(args) as evaluations:
        text = probe.table(rows, seed=args.draw, folds=args.folds, evaluations=evaluations)
    if args.out:
        with _writing(args.out):
            args.out.write_text(text + "\n")
    print(text)
    return 0


def _report(*tables: Callable[[str, float], str | None], args: argparse.Namespace) -> int:
    """Print what ``table(profile, cadence_s)`` makes for each table (None: left out).

    Bad input (no runs there, a corrupt run) is one line.
    """
    from repro import store

    config = _config(args)
    try:
        texts = [table(config.name, config.clients.cadence_s) for table in tables]
    except (ValueError, store.StoreError) as err:
        raise UsageError(str(err)) from None
    print("\n\n".join(text for text in texts if text is not None))
    return 0


def cmd_persistence(args: argparse.Namespace) -> int:
    """How long runs keep a controller past the line, and how each streak ended."""
    from repro.stats import persistence

    def ends(profile: str, cadence_s: float) -> str | None:
        table = persistence.endings_table(args.root, profile=profile, cadence_s=cadence_s)
        return None if table is None else f"How each streak ended:\n\n{table}"

    return _report(lambda profile, cadence_s: persistence.table(
        args.root, profile=profile, cadence_s=cadence_s, window=args.window), ends, args=args)


def cmd_learning(args: argparse.Namespace) -> int:
    """What the user models learn: their archives, and the population."""
    from repro.stats import learning

    return _report(lambda profile, cadence_s: learning.table(
        args.root, profile=profile, cadence_s=cadence_s), args=args)


def cmd_paired(args: argparse.Namespace) -> int:
    """Two results roots compared seed by seed."""
    from repro.stats import paired

    return _report(lambda profile, cadence_s: paired.table(
        args.a, args.b, profile=profile, cadence_s=cadence_s), args=args)


def cmd_bench(args: argparse.Namespace) -> int:
    """Run the benchmarks of the source checkout this package runs from (``make bench``).

    The benchmarks are not part of the installed package: they run in their own process from
    the checkout's ``benchmarks/`` folder, found beside this package or refused in one line.
    """
    import subprocess

    if not ((BENCHMARKS / "__main__.py").is_file()
            and (BENCHMARKS.parent / "pyproject.toml").is_file()):
        raise UsageError(f"no benchmarks at {BENCHMARKS}: they live in the source checkout, "
                         "run `make bench` there")
    unknown = [n for n in args.names
               if not n.isidentifier() or not (BENCHMARKS / f"{n}.py").is_file()]
    if unknown:
        raise UsageError(f"no benchmark module {', '.join(unknown)} in {BENCHMARKS}")
    return subprocess.run([sys.executable, "-m", "benchmarks", *args.names],
                          cwd=BENCHMARKS.parent, check=False).returncode


# -- the parser ---------------------------------------------------------------------------------

def _items(text: str, what: str) -> list[str]:
    """The items of a comma-separated list: none empty, none twice."""
    items = [v.strip() for v in text.split(",")]
    if not all(items):
        raise argparse.ArgumentTypeError(f"{what} are a comma-separated list without empty "
                                         f"items, got {text!r}")
    if len(set(items)) < len(items):
        raise argparse.ArgumentTypeError(f"{what} are each given once, got {text!r}")
    return items


def _conditions(text: str) -> list[str]:
    names = _items(text, "conditions")
    if any(c not in CONDITIONS for c in names):
        raise argparse.ArgumentTypeError(f"conditions are among {', '.join(CONDITIONS)}; "
                                         f"got {text!r}")
    return names


def _values(text: str) -> list[float]:
    try:
        values = [_number(v) for v in _items(text, "cadences")]
    except ValueError:
        raise argparse.ArgumentTypeError(f"not a comma-separated list of numbers: {text!r}")\
            from None
    if any(not (v > 0 and math.isfinite(v)) for v in values):
        raise argparse.ArgumentTypeError(f"cadences must be finite numbers > 0, got {text!r}")
    if len(set(values)) < len(values):
        raise argparse.ArgumentTypeError(f"cadences are each given once, got {text!r}")
    return values


def _probe_columns() -> str:
    """The probe's columns, as its module docstring explains them."""
    from repro import probe

    text = probe.__doc__.split("how well the features predict x at T/2:", 1)[1]
    return text.split("Everything is seeded", 1)[0].rstrip()


def _add(sub: argparse._SubParsersAction, name: str, func: Callable[[argparse.Namespace], int],
         help_: str, *, kept: str = "nothing was written",
         writes: bool = False) -> argparse.ArgumentParser:
    """A subcommand; ``kept`` says what a stop (SIGTERM, Ctrl-C) leaves; ``writes``: runs."""
    p = sub.add_parser(name, help=help_, description=help_)
    p.set_defaults(func=func, kept=kept, writes=writes, command_parser=p)
    return p


def _common(p: argparse.ArgumentParser, *, cadence: bool = True,
            root: Path | None = Path("runs"), root_help: str = "output root (runs)") -> None:
    """The options every command with a profile takes: --profile, --set, --root, --cadence."""
    p.add_argument("--profile", default="paper", help="profile name or .toml file (paper)")
    p.add_argument("--set", action="append", metavar="KEY=VALUE[,...]",
                   help="override the profile, e.g. physics.steps=500 (repeatable; runs of a "
                        "changed profile need a name of their own: name=...)")
    if root is not None:
        p.add_argument("--root", type=_path, default=root, help=root_help)
    if cadence:
        p.add_argument("--cadence", type=_positive,
                       help="seconds between answers (the profile's; paper: 60)")


def _jobs(p: argparse.ArgumentParser) -> None:
    """--jobs: the processes a run's evaluations are spread over (the same bytes)."""
    from repro.pool import cores

    p.add_argument("--jobs", type=_count, default=None,
                   help=f"processes evaluating each generation's controllers, the same bytes "
                        f"with any (the cores available: {cores()})")


def _batch(p: argparse.ArgumentParser, *, files: str, saved: str, out: str) -> None:
    """The options of a batch of runs: how many, where computed and saved, what is shown."""
    p.add_argument("--runs", type=_runs, default=300,
                   help=f"runs per condition (300; at most {MAX_RUNS})")
    p.add_argument("--workers", type=_count, default=None,
                   help="local worker processes (one per core)")
    p.add_argument("--dask", metavar="ADDRESS",
                   help="a Dask scheduler tcp://host:port or scheduler file (start "
                        "its workers with --nthreads 1: one run per process and core)")
    p.add_argument("--force", action="store_true", help="recompute complete runs")
    p.add_argument("--results", type=_path, metavar="DIR",
                   help=f"committed run summaries: runs saved there are not redone, new runs "
                        f"are saved there, and {saved}")
    p.add_argument("--conditions", type=_conditions, default=list(CONDITIONS),
                   metavar="LIST", help="run and show only these conditions, e.g. single "
                                        "(all three)")
    p.add_argument("--out", type=_path, metavar="DIR",
                   help=f"write {files} here (default: {out})")


def _run_commands(sub: argparse._SubParsersAction) -> None:
    """run, replay, serve, plot and behavior: one run (or controller set) at a time."""
    p = _add(sub, "run", cmd_run, "run one condition and seed, write its directory",
             kept="the run was not written (a run is saved whole, at its end)", writes=True)
    p.add_argument("--condition", required=True, choices=CONDITIONS)
    p.add_argument("--seed", type=_run_index, required=True,
                   help=f"run index (0, 1, ... {MAX_RUNS - 1})")
    p.add_argument("--duration", type=_positive,
                   help="virtual seconds (the profile's; paper: 1800)")
    p.add_argument("--force", action="store_true", help="replace an existing run")
    _jobs(p)
    _common(p)

    p = _add(sub, "replay", cmd_replay,
             "re-run a run directory and compare it with what is stored")
    p.add_argument("run_dir", type=_path,
                   help="a run directory, e.g. runs/paper/cadence=60/allied/seed=0017")
    _jobs(p)

    p = _add(sub, "serve", cmd_serve, "run the server in real time, answered by people from a "
                                      "browser page each (and surrogates)",
             kept="the session was not saved (a live run is saved whole, at its end) and its "
                  "answers are lost", writes=True)
    p.add_argument("--condition", required=True, choices=CONDITIONS)
    p.add_argument("--user", nargs="+", metavar="WHO",
                   help="who answers for each user of the condition, in order: human (a "
                        "person, on her page) or the condition's surrogate for that user, "
                        "e.g. --user human leftmost (default: a person for every user)")
    p.add_argument("--seed", type=_run_index,
                   help="run index (default: the lowest with no directory under --root)")
    p.add_argument("--speed", type=_speed, default=1.0, metavar="S|machine",
                   help="virtual seconds per wall second (1: the cost model paces the server "
                        "in real time, as the paper's server ran); machine: measured, as fast "
                        "as this machine computes the physics")
    p.add_argument("--port", type=_whole(0, 65535), default=8000,
                   help="the pages' port, on 127.0.0.1 only (8000; 0: any free port)")
    p.add_argument("--duration", type=_positive,
                   help="virtual seconds (the profile's; paper: 1800)")
    p.add_argument("--force", action="store_true", help="replace an existing run")
    _jobs(p)
    _common(p, root=Path("runs/live"),
            root_help="output root (runs/live: live runs apart from simulated ones)")

    p = _add(sub, "plot", cmd_plot, "Figure 5 and the top view of a run directory")
    p.add_argument("target", type=_path,
                   help="a run directory (`behavior`: deprecated, see `behavior`)")
    p.add_argument("--weights", nargs="+", help=argparse.SUPPRESS)
    p.add_argument("--out", help="the PNG to write (beside the run directory: "
                                 "seed=NNNN-figure5.png; the top view: ...-topview.png)")
    p.add_argument("--profile", default="paper", help=argparse.SUPPRESS)
    p.add_argument("--force", action="store_true", help="replace existing figures")

    p = _add(sub, "behavior", cmd_behavior, "a top view of given controllers' paths")
    p.add_argument("--weights", nargs="+", required=True, metavar="FILE.npy",
                   help="files of rows of 44 weights each")
    p.add_argument("--out", help="the PNG to write (runs/<first weights file>-topview.png)")
    p.add_argument("--force", action="store_true", help="replace an existing figure")
    _common(p, cadence=False, root=None)


def _batch_commands(sub: argparse._SubParsersAction) -> None:
    """table1, sweep and calibrate: many runs, on a pool or a cluster."""
    p = _add(sub, "table1", cmd_table1, "run what is missing of Table 1, then write the table",
             kept=RESUMABLE, writes=True)
    _common(p)
    _batch(p, files="table1.md, .csv, .png", saved="the table is written there",
           out="beside the runs, under --results when the table shows every run saved there")

    p = _add(sub, "sweep", cmd_sweep, "Table 1's conditions over several cadences: each "
                                      "measure of a run per cadence with 95% intervals, its "
                                      "trend per doubling, one panel each (docs/cadence.md)",
             kept=RESUMABLE, writes=True)
    p.add_argument("parameter", choices=["cadence"])
    p.add_argument("--values", type=_values, required=True, help="e.g. 15,30,60,120,240")
    _common(p, cadence=False)
    _batch(p, files="sweep.md, sweep.csv, trend.csv, sweep.png",
           saved="the sweep is written under DIR/<profile>; a result saved before the "
                 "summary's later columns is made again to fill them",
           out="under --results, else beside the runs")

    p = _add(sub, "calibrate", cmd_calibrate, "fit the cost model to the paper's generation "
                                              "counts: real runs (--runs per condition, single "
                                              "and allied, each --rounds), then the profile's "
                                              "new [cost] table", kept="nothing was fitted")
    _common(p, root=None)
    p.add_argument("--runs", type=_count, default=4, help="runs per condition per round (4)")
    p.add_argument("--rounds", type=_count, default=2, help="fixed-point rounds (2)")
    p.add_argument("--workers", type=_count, default=None,
                   help="worker processes, one run each (one per core)")
    p.add_argument("--jobs", type=_count, default=None,
                   help="processes evaluating each run's controllers (the workers a round "
                        "leaves idle)")


def _study_commands(sub: argparse._SubParsersAction) -> None:
    """probe, persistence, learning, paired and bench: studies of runs and of the code."""
    p = _add(sub, "probe", cmd_probe, "behaviour statistics of controllers, one row per "
                                      "physics variant: can the model features predict x at "
                                      "T/2?")
    p.epilog = "columns:\n" + _probe_columns()
    p.formatter_class = argparse.RawDescriptionHelpFormatter
    _common(p, cadence=False, root=None)
    p.add_argument("--variant", action="append", metavar="KEY=VALUE[,...]",
                   help="one more row with these overrides, e.g. physics.compass=parts_1_2_x "
                        "(repeatable)")
    p.add_argument("--n", type=_whole(1, MAX_PROBE), default=200,
                   help=f"random controllers (200; at most {MAX_PROBE})")
    p.add_argument("--run", nargs="+", type=_path, metavar="RUN_DIR",
                   help="also the best controller of each generation of these runs")
    p.add_argument("--mutants", type=_whole(0, MAX_MUTANTS), default=4,
                   help=f"with --run: mutants per distinct best (4; at most {MAX_MUTANTS})")
    p.add_argument("--mutation", type=_positive, default=0.05,
                   help="with --run: the mutants' weight noise, standard deviation (0.05)")
    p.add_argument("--folds", type=_whole(2), default=5, help="cross-validation folds (5)")
    p.add_argument("--draw", type=_index, default=0,
                   help="which draw of random weights, mutants, folds and pairs: the "
                        "generator's seed (0)")
    p.add_argument("--out", type=_path, help="also write the Markdown table to this file")
    p.add_argument("--force", action="store_true", help="replace an existing --out file")
    _jobs(p)

    p = _add(sub, "persistence", cmd_persistence, "how long the runs under a root keep a "
                                                  "controller past the barrier line, and how "
                                                  "each streak ended")
    p.add_argument("root", type=_path, help="a runs root holding run directories (not results)")
    _common(p, root=None)
    p.add_argument("--window", type=_count, default=20,
                   help="the last generations counted (20, the paper's)")

    p = _add(sub, "learning", cmd_learning, "what the user models of the runs under a root "
                                            "learn: their fit to their archives, and to the "
                                            "population")
    p.add_argument("root", type=_path, help="a runs root holding run directories (not results)")
    _common(p, root=None)

    p = _add(sub, "paired", cmd_paired, "two results roots compared seed by seed (generations, "
                                        "paired t-test, wins with Fisher's exact test)")
    p.add_argument("a", type=_path, help="results root A, e.g. results")
    p.add_argument("b", type=_path, help="results root B, e.g. results/libm")
    _common(p, root=None)

    p = _add(sub, "bench", cmd_bench, "run the benchmarks (from a source checkout)")
    p.add_argument("names", nargs="*", help="benchmark modules (all)")


def build_parser() -> argparse.ArgumentParser:
    """The ``repro`` argument parser with one sub-command per job."""
    parser = _Parser(prog="repro", description=(
        "Bernatskiy, Hornby & Bongard's crowd-guided robot evolution (ALife 2014), reproduced "
        "as a pure function of (config, seed): runs, replays, Table 1, cadence sweeps, probes "
        "and live sessions. Each command has --help."))
    parser.add_argument("--version", action="version",
                        version=f"repro {importlib.metadata.version('repro')}")
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND",
                               parser_class=_Parser)
    _run_commands(sub)
    _batch_commands(sub)
    _study_commands(sub)
    return parser


def main(argv: list[str] | None = None) -> int:
    """Parse, dispatch, and turn the user's mistakes into one line and exit status 2."""
    previous, installed = signal.SIG_DFL, False
    with contextlib.suppress(ValueError):  # only the main thread can take signals
        previous, installed = signal.signal(signal.SIGTERM, _on_sigterm), True
    args = argparse.Namespace(kept="nothing was written")  # until the command is known
    try:
        from repro.jobs import JobError
        from repro.store import StoreError

        if sys.stdout is None:  # started with its stdout closed (`>&-`): what it says is lost
            raise UsageError("standard output is closed; give it a file (> FILE) or /dev/null")
        args, extra = build_parser().parse_known_args(argv)
        if extra:  # said by the command's own parser, so that it points to its own --help
            args.command_parser.error(f"unrecognized arguments: {' '.join(extra)}")
        return args.func(args)
    except Terminated:  # first: a stop during the imports above leaves their names unbound
        print(f"repro: terminated (SIGTERM); {args.kept}", file=sys.stderr)
        return EXIT_TERMINATED
    except KeyboardInterrupt:
        print(f"repro: interrupted; {args.kept}", file=sys.stderr)
        return 130
    except (UsageError, ConfigError, StoreError, JobError) as err:
        print(f"repro: error: {' '.join(str(err).split())}", file=sys.stderr)
        return EXIT_USAGE
    except BrokenPipeError:  # the reader of stdout left (e.g. `| head`): not an error of ours
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return 0
    except OSError as err:  # a path the system refuses (too long, no space left on stdout...)
        where = f" ({err.filename})" if err.filename else ""
        print(f"repro: error: {err.strerror or err}{where}", file=sys.stderr)
        return EXIT_USAGE
    finally:
        if installed:
            signal.signal(signal.SIGTERM, previous if previous is not None else signal.SIG_DFL)
