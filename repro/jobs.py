"""The batch runner: (condition, index) tasks run on a local process pool or a Dask cluster.

:func:`plan` lists the tasks of one cadence (:func:`plan_sweep` of several); :func:`run_tasks`
skips the complete runs, estimates the CPU time from the ``timing.json`` of those already done,
and runs the rest through one ``concurrent.futures.Executor`` interface: the local
:class:`repro.pool.Pool` or ``distributed.Client.get_executor()``. Each task computes one run
and writes its own directory with :func:`repro.store.write_run`, so a task is idempotent (a
second writer finding the run complete leaves it), an interrupted batch (Ctrl-C, ``kill -9``)
loses only the runs in flight, and running it again does only what is missing. A corrupt run
directory counts as not done and is redone; a complete run made with another configuration
stops the batch unless ``force`` is given.

A task is a :class:`repro.experiment.Run`. A worker claims its run before computing it
(:func:`repro.store.claim`): a run that another batch on the same root is computing is passed
over at first and waited for at the end, so two batches share the work instead of both doing
all of it. A local worker that dies (kill -9, out of memory) costs its run one more try in a
new worker, not the batch. If the batch is interrupted (Ctrl-C, SIGTERM, any error), the local
pool's workers are stopped with it, not left running. SIGUSR1 drains it instead: no run starts
after it, the runs in flight finish and are kept, and the batch then raises
:class:`~repro.errors.Drained`; one asked before the batch began (:mod:`repro.drains`) starts
none.
"""

from __future__ import annotations

import concurrent.futures as cf
import contextlib
import json
import math
import os
import signal
import threading
import time
from collections.abc import Callable, Iterable, Iterator, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING

import pyarrow as pa

from repro import drains, pool, provenance, results_tree, store, summary
from repro.config import Config
from repro.errors import Drained, ReproError
from repro.experiment import CONDITIONS, MAX_RUNS, Cell, Run, RunError
from repro.names import RESULT_SUFFIX
from repro.progress import bar, interval, say

if TYPE_CHECKING:
    from repro.axes import Axis

RunOutput = tuple[dict[str, pa.Table], dict[str, str], dict[str, float]]


class JobError(ReproError, RuntimeError):
    """A batch cannot start or some of its runs failed; the message says which."""


@dataclass(frozen=True)
class JobReport:
    """What :func:`run_tasks` did.

    Attributes:
        total: tasks asked for.
        skipped: tasks whose run was already complete.
        ran: tasks computed and written now (including ``redone``).
        redone: of those, runs whose directory was corrupt.

    """

    total: int
    skipped: int
    ran: int
    redone: int


def simulate_task(config: Config, task: Run, jobs: int = 1) -> RunOutput:
    """Compute one real run with :func:`repro.events.simulate` (the default task function).

    Its evaluations are spread over ``jobs`` processes (:mod:`repro.evaluations`): the same
    bytes whatever ``jobs``.
    """
    from repro.evaluations import Evaluations
    from repro.events import simulate

    with Evaluations(jobs) as evaluations:
        return simulate(config, task, evaluations=evaluations)


def task_config(config: Config, task: Run) -> Config:
    """Return ``config`` at the task's cadence (the only field a task may change)."""
    try:
        return task.config(config)
    except RunError as err:
        raise JobError(str(err)) from None


def plan(*, root: str | Path, config: Config, conditions: Sequence[str], runs: int) -> list[Run]:
    """List the tasks of ``runs`` runs of each condition at the config's cadence.

    Args:
        root: the runs root; it must be a directory or not exist yet.
        config: the configuration (its name is the profile, its cadence the cadence).
        conditions: some of single, allied, opposing.
        runs: runs per condition, indices ``0 .. runs - 1``.

    Returns:
        The tasks by condition (in the order given), then index.

    Raises:
        JobError: an unknown condition, a count out of ``0 .. MAX_RUNS`` or a root that is
            not a directory.

    """
    unknown = [c for c in conditions if c not in CONDITIONS]
    if unknown or not 0 <= runs <= MAX_RUNS:
        raise JobError(f"conditions must be among {', '.join(CONDITIONS)} and runs in "
                       f"0 .. {MAX_RUNS}; got {', '.join(conditions)} and {runs}")
    if Path(root).exists() and not Path(root).is_dir():
        raise JobError(f"runs root {root} is not a directory")
    try:
        return [Run.of(config, c, i) for c in dict.fromkeys(conditions) for i in range(runs)]
    except RunError as err:
        raise JobError(str(err)) from None


def existing(tasks: Sequence[Run], root: str | Path, *, suffix: str = "") -> list[Run]:
    """The tasks with an entry at their place under ``root`` (+ ``suffix``, e.g. ``.parquet``).

    Each condition's directory is listed once, so that a plan of millions is quick.
    """
    listed: dict[tuple[Cell, str], set[str]] = {}
    found = []
    for task in tasks:
        key = (task.cell, task.condition)
        if key not in listed:
            try:
                listed[key] = set(os.listdir(task.place(root).parent))
            except OSError:  # not there (yet), or not a directory
                listed[key] = set()
        if task.name + suffix in listed[key]:
            found.append(task)
    return found


def unsaved(tasks: Sequence[Run], *, results: str | Path, config: Config,
            older_too: bool = False) -> list[Run]:
    """The tasks whose summaries ``results`` does not hold yet: a saved result is a run done.

    With ``older_too`` a result saved before the summary's later columns existed
    (:func:`repro.summary.older`) is not done either: its run is made again to fill them.

    Raises:
        JobError: a saved result was made with another configuration than its task's (the
            profile changed under its name): it would stand in for a run it is not.

    """
    todo, stale = [], []
    there = set(existing(tasks, results, suffix=RESULT_SUFFIX))
    for task in tasks:
        if task not in there:
            todo.append(task)
            continue
        file = task.result_file(results)
        row, made = results_tree.read_result(file)
        if not provenance.made_by(made, config, task):
            stale.append(file)
        elif older_too and summary.older(row):
            todo.append(task)
    if stale:
        raise JobError(f"{len(stale)} saved results were made with another configuration of "
                       f"profile {tasks[0].profile}, e.g. {stale[0]}; rename the changed "
                       f"profile, or move those results away")
    return todo


def plan_sweep(*, root: str | Path, config: Config, conditions: Sequence[str], runs: int,
               cadence_values: Iterable[float]) -> list[Run]:
    """List the tasks of :func:`plan` at each cadence, each cadence its own directory.

    Raises:
        JobError: as :func:`plan`, or more runs in all than the largest Table 1 (a list of
            tasks that would not fit in memory).

    """
    values = dict.fromkeys(float(c) for c in cadence_values)
    if len(values) * len(conditions) * runs > MAX_RUNS * len(CONDITIONS):
        raise JobError(f"a sweep makes at most {MAX_RUNS * len(CONDITIONS)} runs, as the largest "
                       f"Table 1; got {len(values)} cadences x {len(conditions)} conditions x "
                       f"{runs} runs")
    return [task for cadence_s in values
            for task in plan(root=root, config=Cell(config.name, cadence_s).config(config),
                             conditions=conditions, runs=runs)]


def plan_axis(*, root: str | Path, axis: Axis, config: Config, points: Mapping[float, Config],
              conditions: Sequence[str], runs: int) -> list[tuple[Config, list[Run]]]:
    """A sweep's batches, each its config and tasks: one over every cadence, else one a point.

    A point's tasks are its runs of each condition (:meth:`repro.axes.Axis.conditions_at`: a
    crowd of one's are the base profile's single runs), in the order of ``points``.

    Raises:
        JobError: as :func:`plan_sweep` and :func:`plan`.
    """
    if axis.of_runs:
        return [(config, plan_sweep(root=root, config=config, conditions=conditions, runs=runs,
                                    cadence_values=points))]
    return [(point, plan(root=root, config=point, conditions=axis.conditions_at(value, conditions),
                         runs=runs))
            for value, point in points.items()]


def execute(task: Run, *, root: str | Path, config: Config, force: bool,
            compute: Callable[[Config, Run, int], RunOutput], wait: bool = True,
            jobs: int = 1) -> bool:
    """Claim one task's run, compute it and write its run directory; runs in a worker.

    Args:
        task: the run to make.
        root: the runs root.
        config: the batch's configuration (adjusted to the task's cadence here).
        force: replace a complete run.
        compute: module-level callable ``(config, task, jobs) -> (tables, provenance,
            timing)``.
        wait: if another writer holds the run's claim, wait for it (then the run is usually
            complete and left); else raise :class:`repro.store.RunBusyError` at once.
        jobs: the processes the run may spread its evaluations over.

    Returns:
        Whether this call wrote the run (False if it found it complete, e.g. a Dask retry or
        another batch's run).

    """
    path = task.place(root)
    if not force and store.is_complete(path):
        return False
    with store.claim(path, wait=wait):
        if not force and store.is_complete(path):
            return False
        wall, cpu = time.perf_counter(), time.process_time()
        tables, provenance, timing = compute(task_config(config, task), task, jobs)
        timing = {"cpu_s": time.process_time() - cpu, "wall_s": time.perf_counter() - wall,
                  **timing}
        try:
            store.write_run(path, tables, provenance=provenance, timing=timing, force=force)
        except store.RunExistsError:
            return False
    return True


def _triage(tasks: Sequence[Run], *, root: str | Path, config: Config,
            force: bool) -> tuple[list[Run], list[Run], int]:
    """Split tasks into (done, todo) and count the corrupt runs among todo."""
    done, todo, corrupt, stale, foreign = [], [], 0, [], []
    for task in tasks:
        path = task.place(root)
        if force or not path.exists():
            todo.append(task)
            continue
        if not path.is_dir():  # someone's file where the run goes: not a corrupt run
            foreign.append(f"{path} (a file, not a run directory)")
            continue
        if odd := store.foreign_files(path):
            foreign.append(f"{path} ({', '.join(odd)})")
            continue
        try:
            store.read_run(path)
        except store.StoreError as err:
            say(f"redoing a corrupt run: {err}")
            todo.append(task)
            corrupt += 1
            continue
        made = provenance.made_by(store.read_provenance(path), config, task)
        (done if made else stale).append(task)
    if foreign:
        raise JobError(f"{len(foreign)} run directories hold files a run does not write, e.g. "
                       f"{foreign[0]}: move them away, or use --force to replace them")
    if stale:
        raise JobError(f"{len(stale)} complete runs were made as another run or with another "
                       f"configuration, e.g. {stale[0].place(root)}; use --force to "
                       f"replace them")
    return done, todo, corrupt


def made_there(task: Run, *, root: str | Path, config: Config) -> bool:
    """Whether ``root`` holds a run of ``task`` made under ``config`` (by its provenance)."""
    with contextlib.suppress(store.StoreError):
        return provenance.made_by(store.read_provenance(task.place(root)), config, task)
    return False


def _probe(config: Config) -> float:
    """A run's CPU seconds from a quick probe: physics time of the evaluations it can afford.

    A run has room for at most duration / evaluation_s evaluations, less what training takes,
    and training's real CPU time comes on top, so this is rough.
    """
    from repro.evaluations import Evaluations

    with Evaluations() as evaluations:
        _, per_evaluation = evaluations.timed(config.physics)
    return per_evaluation * config.run.duration_s / max(config.cost.evaluation_s, 1e-9)


def _estimate(done: Sequence[Run], todo: Sequence[Run], *, root: str | Path,
              config: Config, slots: int) -> str:
    """Estimate the CPU time of ``todo`` from the timing of ``done`` or a probe, as one line."""
    total, source = _cpu_seconds(done, todo, root=root, config=config)
    return estimate_line(len(todo), total, source, slots=slots)


def estimate_line(runs: int, total: float, source: str, *, slots: int) -> str:
    """The estimate of ``runs`` runs of ``total`` CPU seconds in all, as one line."""
    per_run = total / max(runs, 1)
    return (f"{runs} runs to do at ~{per_run:.1f} CPU-s each ({source}): "
            f"~{interval(total)} of CPU time, "
            f"~{interval(total / slots)} on {slots} worker slots")


def _cpu_seconds(done: Sequence[Run], todo: Sequence[Run], *, root: str | Path,
                 config: Config) -> tuple[float, str]:
    """The CPU seconds ``todo`` should take, and where the figure comes from.

    A run to do is estimated by the mean CPU time of the done runs of its condition, else of
    all done runs, else by a physics probe (two-user runs train too, so that is low for them).
    """
    seconds: dict[str, list[float]] = {}
    for task in done:  # timing.json is outside the integrity check: a value edited is no bar
        with contextlib.suppress(store.StoreError, KeyError, TypeError, ValueError):
            cpu = float(store.read_timing(task.place(root))["cpu_s"])
            if math.isfinite(cpu) and cpu >= 0:
                seconds.setdefault(task.condition, []).append(cpu)
    every = [s for values in seconds.values() for s in values]
    if every:
        means = {c: sum(v) / len(v) for c, v in seconds.items()}
        fallback = sum(every) / len(every)
        total = sum(means.get(t.condition, fallback) for t in todo)
        return total, f"by condition, from {len(every)} done, timed on the machine that made them"
    return _probe(config) * len(todo), "rough, from a physics probe on this machine now"


def estimate(tasks: Sequence[Run], *, root: str | Path, config: Config, force: bool = False,
             measured: Sequence[Run] = ()) -> tuple[int, float, str]:
    """What :func:`run_tasks` would make of ``tasks``, without making any.

    Returns:
        The runs it would make (those not complete under ``root``, or all with ``force``),
        their CPU seconds as :func:`run_tasks` estimates them as it starts (from the complete
        runs of ``tasks`` and ``measured`` under ``root``, else from a physics probe), and
        where that figure comes from.

    Raises:
        JobError: as :func:`run_tasks`, a complete run of another configuration is in the way.
    """
    done, todo, _ = _triage(tasks, root=root, config=config, force=force)
    if not todo:
        return 0, 0.0, "none to do"
    known = {*done, *todo}
    timed = [*done, *(t for t in measured
                      if t not in known and made_there(t, root=root, config=config))]
    total, source = _cpu_seconds(timed, todo, root=root, config=config)
    return len(todo), total, source


def _check_scheduler_file(path: Path) -> None:
    """Raise JobError unless ``path`` is a Dask scheduler file (JSON with an address)."""
    if not path.is_file():
        raise JobError(f"no Dask scheduler file at {path} (or give tcp://host:port)")
    try:
        address = json.loads(path.read_text()).get("address")
    except (OSError, UnicodeDecodeError, ValueError, AttributeError):
        address = None
    if not isinstance(address, str):
        raise JobError(f"{path} is not a Dask scheduler file (JSON with an \"address\")")


@contextlib.contextmanager
def _executor(*, workers: int, dask_address: str | None,
              on_death: Callable[[tuple], None]) -> Iterator[tuple[cf.Executor, int]]:
    """Yield an executor and its number of worker slots: a local pool or a Dask cluster."""
    if dask_address is None:
        if workers < 1:
            raise JobError(f"workers must be >= 1, got {workers}")
        with pool.Pool(workers, on_death=on_death, initializer=_worker_start) as local:
            yield local, workers
        return
    try:
        from distributed import Client
    except ImportError:
        raise JobError("a Dask cluster needs the 'cluster' extra: "
                       "pip install 'repro[cluster]'") from None
    if "://" not in dask_address:
        _check_scheduler_file(Path(dask_address))
    try:
        client = (Client(dask_address, timeout=30) if "://" in dask_address
                  else Client(scheduler_file=dask_address, timeout=30))
    except Exception as err:  # noqa: BLE001 (Dask raises many kinds; each means "unreachable")
        raise JobError(f"cannot reach the Dask scheduler at {dask_address}: "
                       f"{' '.join(str(err).split()) or type(err).__name__}") from None
    with client:
        # A run holds the GIL nearly all the time, so a worker process is one slot whatever
        # its threads (they stay correct: their evaluations take turns with the physics).
        slots = len(client.scheduler_info()["workers"])
        with client.get_executor() as executor:
            yield executor, max(slots, 1)


def _worker_start() -> None:
    """A local worker's first step: no pandas, and a drain (SIGUSR1) left to the batch."""
    store.keep_pandas_out()
    signal.signal(signal.SIGUSR1, signal.SIG_IGN)


def run_tasks(tasks: Sequence[Run], *, root: str | Path, config: Config, workers: int,
              dask_address: str | None = None, force: bool = False, progress: bool = True,
              compute: Callable[[Config, Run, int], RunOutput] = simulate_task,
              on_done: Callable[[Run], None] | None = None,
              measured: Sequence[Run] = ()) -> JobReport:
    """Run the tasks whose run is not complete yet, in parallel, with a progress bar.

    Args:
        tasks: from :func:`plan` or :func:`plan_sweep`.
        root: the runs root.
        config: the configuration the tasks were planned with (any cadence).
        workers: processes of the local pool (ignored with ``dask_address``).
        dask_address: a Dask scheduler, ``tcp://host:port`` or the path of a scheduler file.
        force: redo and replace complete runs too.
        progress: show progress on stderr: a bar with its ETA on a terminal, a line
            per run done in a log.
        compute: module-level callable ``(config, task, jobs) -> (tables, provenance,
            timing)``; with fewer runs to do than local worker slots, each run gets ``jobs``
            > 1, the slots it leaves idle.
        on_done: called here, in this process, with each task as soon as its run is complete.
        measured: more tasks, not to run (e.g. those whose summaries are saved elsewhere):
            those with a run of this configuration under ``root`` give the estimate their
            measured costs too.

    Returns:
        What was skipped and what was run.

    Raises:
        JobError: complete runs of another configuration are in the way (without ``force``),
            the executor cannot start, or some runs failed (the others are kept).

    """
    done, todo, corrupt = _triage(tasks, root=root, config=config, force=force)
    if not todo:
        if tasks:
            say(f"all {len(tasks)} runs are already complete")
        return JobReport(total=len(tasks), skipped=len(done), ran=0, redone=0)
    failures: list[str] = []
    try:
        drain = _Drain()
        with drains.taking_usr1(), drains.telling(drain):
            ran = _run_todo(todo, done=done, measured=measured, root=root, config=config,
                            workers=workers, dask_address=dask_address, force=force,
                            progress=progress, compute=compute, on_done=on_done,
                            failures=failures, drain=drain)
            drained = drains.asked()  # read here: leaving a block that took it clears it
    except BaseException:  # stopped: the workers killed on their runs left their claims
        for task in todo:
            store.clear_claim(task.place(root))
        raise
    for failure in failures:
        say(f"failed: {failure}")
    if drained:
        raise Drained(f"drained (SIGUSR1): the runs in flight were finished, {ran} of the "
                      f"{len(todo)} to do were made")
    if failures:
        raise JobError(f"{len(failures)} of {len(todo)} runs failed (rerun to retry them); "
                       f"first: {failures[0]}")
    return JobReport(total=len(tasks), skipped=len(tasks) - ran, ran=ran, redone=corrupt)


class _Drain:
    """The batch's runs, whose waiting ones a drain (:mod:`repro.drains`) cancels."""

    def __init__(self) -> None:
        self.futures: Iterable[cf.Future] = ()

    def __call__(self) -> None:
        """Told of a drain: cancel from a thread, as the main one may hold a future's lock."""
        threading.Thread(target=self.watch, args=(self.futures,), daemon=True).start()

    def watch(self, futures: Iterable[cf.Future]) -> None:
        """These are the batch's runs now: cancel the waiting ones if a drain was asked."""
        self.futures = futures
        for future in futures if drains.asked() else ():
            future.cancel()


def _run_todo(todo: list[Run], *, done: list[Run], measured: Sequence[Run],
              root: str | Path, config: Config, workers: int, dask_address: str | None,
              force: bool, progress: bool, compute: Callable[[Config, Run, int], RunOutput],
              on_done: Callable[[Run], None] | None, failures: list[str],
              drain: _Drain) -> int:
    """Run ``todo`` (:func:`run_tasks`); return how many ran, adding failures to ``failures``.

    A drain (:func:`repro.drains.asked`) cancels the runs not yet started and the wait for
    others'.
    """
    ran = 0

    def redo(args: tuple) -> None:
        say(f"a worker died computing {args[0].place(root)}; computing it again in a "
            f"new one")

    with _executor(workers=workers, dask_address=dask_address, on_death=redo) as (executor,
                                                                                  slots):
        known = {*done, *todo}
        timed = [*done, *(t for t in measured
                          if t not in known and made_there(t, root=root, config=config))]
        say(_estimate(timed, todo, root=root, config=config, slots=slots))
        where = Path(root).absolute()  # workers of a cluster need not share our cwd
        jobs = pool.share(slots, len(todo)) if dask_address is None else 1
        with bar(len(todo), shown=progress) as shown_bar:
            # first what nobody else is computing, then wait for the runs others hold
            busy = todo
            for wait in (False, True):
                if drains.asked():  # drained: nothing more starts, the wait for others' neither
                    break
                futures = {executor.submit(execute, task, root=where, config=config,
                                           force=force, compute=compute, wait=wait,
                                           jobs=jobs): task
                           for task in busy}
                drain.watch(futures)
                busy = []
                try:
                    for future in cf.as_completed(futures):
                        if future.cancelled():  # drained before it started
                            continue
                        try:
                            ran += future.result()
                            if on_done is not None:
                                on_done(futures[future])
                        except store.RunBusyError:
                            busy.append(futures[future])
                            continue
                        except pool.WorkerHung:  # no run can be made: the batch stops here
                            raise
                        except Exception as err:  # reported below; the batch goes on
                            reason = " ".join(str(err).split())
                            failures.append(f"{futures[future].place(root)}: "
                                            f"{type(err).__name__}: {reason}")
                            shown_bar.update(failed=True)
                            continue
                        shown_bar.update()
                finally:
                    for future in futures:
                        future.cancel()
                if busy:
                    say(f"waiting for {len(busy)} runs another batch is computing")
    return ran
