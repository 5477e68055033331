"""One run at a time: ``run``, ``replay`` and ``serve``."""

from __future__ import annotations

import argparse
import os
import sys
from pathlib import Path
from typing import TYPE_CHECKING

from repro import drains
from repro.cli.options import (
    UsageError,
    add_command,
    common_options,
    config_of,
    evaluations_of,
    jobs_option,
    nonempty_path,
    positive,
    refuse_borrowed_name,
    run_index,
    whole,
)
from repro.cli.places import no_empty_leftovers, writable
from repro.config import Config
from repro.errors import Drained
from repro.experiment import CONDITIONS, MAX_RUNS, Cell, Run
from repro.progress import run_progress

if TYPE_CHECKING:
    from repro.replays import Saved


def _print_summary(summary: dict, cpu_s: float | None) -> None:
    for key, value in summary.items():
        print(f"{key:>24}: {value}")
    if cpu_s is not None:
        print(f"{'cpu_s':>24}: {cpu_s:.1f}")


def cmd_run(args: argparse.Namespace) -> int:
    """Run one (condition, seed), write its directory, print its summary."""
    from repro import store
    from repro.events import simulate

    store.keep_pandas_out()
    config = config_of(args)
    refuse_borrowed_name(args)
    run = Run.of(config, args.condition, args.seed)
    path = run.place(args.root)
    _check_place(path, args)
    _one_configuration_there(path, config, args.root)
    with no_empty_leftovers(args.root / config.name), store.claim(path, wait=False):
        print(f"running {run.condition} seed {run.index} ({config.run.duration_s:g} virtual "
              f"s) -> {path}", file=sys.stderr)
        with (run_progress(config.run.duration_s) as shown,
              evaluations_of(args, most=config.evolution.population) as evaluations):
            tables, provenance, timing = simulate(config, run, on_generation=shown,
                                                  evaluations=evaluations)
        store.write_run(path, tables, provenance=provenance, timing=timing, force=args.force)
    _print_summary(tables["summary"].to_pylist()[0], timing["cpu_s"])
    if drains.asked():  # it came while the run ran: a chain of runs should stop here
        args.kept = f"it is saved in {path}"
        raise Drained("drained (SIGUSR1): the run in flight was finished")
    return 0


def _check_place(path: Path, args: argparse.Namespace) -> None:
    """Refuse, before any work, a run's place it could not be saved in at its end."""
    from repro import store

    if store.is_complete(path) and not args.force:
        raise UsageError(f"{path} exists already (use --force to replace it)")
    if not args.force and (odd := store.foreign_files(path)):
        raise UsageError(f"{path} holds files a run does not write ({', '.join(odd)}): move "
                         f"them away, or use --force to replace the directory")
    writable(args.root, "--root")
    if os.path.lexists(path):  # --force: the old run must be replaceable before it is redone
        if not path.is_dir():
            raise UsageError(f"{path} is not a run directory; it cannot be replaced")
        writable(path.parent, f"{path}: its directory")


def _one_configuration_there(path: Path, config: Config, root: Path) -> None:
    """Refuse a run beside runs of its profile and cadence made by another configuration.

    Every study refuses a root whose runs of one profile and cadence mix configurations (a
    profile file under a built-in profile's name, or ``--duration``), so the run is refused
    first, in one line, with nothing made.
    """
    from repro import store

    found = store.a_configuration(root, Cell.of(config), besides=path)
    if found is not None and found[1] != config.sha256():
        raise UsageError(f"{found[0]} was made by another configuration of profile "
                         f"{config.name}: runs of a changed profile need a name of their own "
                         f"(name = ... in its file, or --set name=...), or another --root")


def cmd_replay(args: argparse.Namespace) -> int:
    """Re-run a run directory (or a saved result) from its recorded config and seed; compare."""
    from repro import replays, store
    from repro.events import simulate

    store.keep_pandas_out()
    saved = replays.read(args.run_dir)
    if saved.is_result:
        _say_result_replay(saved)
    if "users" in saved.provenance and not saved.is_result:  # a live run (repro serve)
        from repro.live.answers import ReplayError

        try:
            tables, replayed = _replay_live(args, saved)
        except ReplayError as err:
            print(f"differs: answers ({' '.join(str(err).split())})")
            return 1
    else:
        with (run_progress(saved.config.run.duration_s) as shown,
              evaluations_of(args, most=saved.config.evolution.population) as evaluations):
            tables, replayed, _ = simulate(saved.config, saved.run, on_generation=shown,
                                           evaluations=evaluations)
    differ = saved.differences(tables)
    if not saved.is_result:
        _say_notes(saved, replayed)
    if differ:
        print(f"differs: {', '.join(differ)}")
        for line in differ.values():
            print(f"  {line}")
        return 1
    print("identical")
    return 0


def _say_result_replay(saved: Saved) -> None:
    """Refuse a live run's result (its answers are not in it); say what a result's replay does."""
    if "users" in saved.provenance:
        raise UsageError(f"{saved.path} is the summary of a live run: its people's answers "
                         f"are kept only in its run directory's answers.parquet")
    print(f"{saved.path} holds a run's summary alone: making {saved.run.condition} seed "
          f"{saved.run.index} again to compare it", file=sys.stderr)


def _say_notes(saved: Saved, replayed: dict[str, str]) -> None:
    """What a run directory's replay notes on stderr: an older summary, other versions."""
    from repro import summary

    if summary.older(saved.row):
        print(f"note: the stored summary was made before its columns "
              f"{', '.join(summary.missing(saved.row))}; compared without them", file=sys.stderr)
    if replayed["versions"] != saved.provenance.get("versions"):
        print(f"note: package versions differ: recorded {saved.provenance.get('versions')}, "
              f"now {replayed['versions']}", file=sys.stderr)


def _replay_live(args: argparse.Namespace, saved: Saved) -> tuple[dict, dict[str, str]]:
    """Replay a saved live run from its ``answers.parquet``."""
    from repro.live import answers

    provenance, config, run = saved.provenance, saved.config, saved.run
    if "answers" not in saved.tables:
        raise UsageError(f"{saved.path} is a live run (users {provenance['users']}) without its "
                         f"answers.parquet")
    try:
        users = answers.check_users(run.condition, provenance["users"].split(","),
                                    config.clients)
    except ValueError as err:
        raise UsageError(f"{saved.path}: the recorded users do not fit the run ({err})") from None
    with evaluations_of(args, most=config.evolution.population) as evaluations:
        return answers.replay(config, run=run, users=users, answers=saved.tables["answers"],
                              evaluations=evaluations)


def _speed(text: str) -> float | None:
    """``--speed``: virtual seconds per wall second, or ``machine`` (None: measured here)."""
    return None if text == "machine" else positive(text)


def cmd_serve(args: argparse.Namespace) -> int:
    """Run the server in real time: people answer on their pages, surrogates beside them."""
    from repro import store
    from repro.live import answers, session, web

    store.keep_pandas_out()
    config = config_of(args)
    refuse_borrowed_name(args)
    try:
        users = answers.check_users(args.condition, args.user, config.clients)
    except ValueError as err:
        raise UsageError(f"--user: {err}") from None
    index = free_index(config, args.condition, args.root) if args.seed is None else args.seed
    run = Run.of(config, args.condition, index)
    path = run.place(args.root)
    _check_place(path, args)
    try:
        sockets = web.listen(args.port)
    except OSError as err:
        raise UsageError(f"cannot serve on {web.ADDRESS}:{args.port}: "
                         f"{err.strerror or err}") from None
    evaluations = evaluations_of(args, most=config.evolution.population)
    speed = session.machine_speed(config, evaluations) if args.speed is None else args.speed
    live = session.Session(config, run=run, users=users, speed=speed, path=path,
                           force=args.force, evaluations=evaluations)
    pace = f"{speed:.3g} virtual s per wall s" + (", machine speed" if args.speed is None
                                                  else "")
    with (evaluations, no_empty_leftovers(args.root / config.name),
          store.claim(path, wait=False)):
        print(f"serving {run.condition} seed {run.index} ({config.run.duration_s:g} virtual s "
              f"at {pace}) -> {path}", file=sys.stderr)
        for user in live.desk.users:
            print(f"user {user}: http://{web.ADDRESS}:{web.port_of(sockets)}/user/{user}",
                  file=sys.stderr, flush=True)
        tables = session.serve(live, sockets=sockets)
    _print_summary(tables["summary"].to_pylist()[0], None)
    return 0


def free_index(config: Config, condition: str, root: Path) -> int:
    """The lowest run index whose place is free: no run there, and no session serving it."""
    from repro import store

    return next(i for i in range(MAX_RUNS)
                if not os.path.lexists(path := Run.of(config, condition, i).place(root))
                and not store.claimed(path))


def add_commands(sub: argparse._SubParsersAction) -> None:
    """run, replay and serve: one run at a time."""
    p = add_command(sub, "run", cmd_run,
                    "run one condition and seed, write its directory",
                    kept="the run was not written (a run is saved whole, at its end)", writes=True)
    p.add_argument("--condition", required=True, choices=CONDITIONS)
    p.add_argument("--seed", type=run_index, required=True,
                   help=f"run index (0, 1, ... {MAX_RUNS - 1})")
    p.add_argument("--duration", type=positive,
                   help="virtual seconds (the profile's; paper: 1800)")
    p.add_argument("--force", action="store_true", help="replace an existing run")
    jobs_option(p)
    common_options(p)

    p = add_command(sub, "replay", cmd_replay,
                    "re-run a run directory and compare it with what is stored (or a saved "
                    "result, whose summary alone is compared)")
    p.add_argument("run_dir", type=nonempty_path,
                   help="a run directory, e.g. runs/paper/cadence=60/allied/seed=0017, or a "
                        "result, e.g. results/paper/cadence=60/allied/seed=0017.parquet")
    jobs_option(p)

    p = add_command(sub, "serve", cmd_serve,
                    "run the server in real time, answered by people from a browser page each (and"
                    " surrogates)",
                    kept="the session was not saved (a live run is saved whole, at its end) and "
                         "its answers are lost",
                    writes=True)
    p.add_argument("--condition", required=True, choices=CONDITIONS)
    p.add_argument("--user", nargs="+", metavar="WHO",
                   help="who answers for each user of the condition, in order: human (a "
                        "person, on her page) or the condition's surrogate for that user, "
                        "e.g. --user human leftmost (default: a person for every user)")
    p.add_argument("--seed", type=run_index,
                   help="run index (default: the lowest with no run under --root and no "
                        "session serving it)")
    p.add_argument("--speed", type=_speed, default=1.0, metavar="S|machine",
                   help="virtual seconds per wall second (1: the cost model paces the server "
                        "in real time, as the paper's server ran); machine: measured, as fast "
                        "as this machine computes the physics")
    p.add_argument("--port", type=whole(0, 65535), default=8000,
                   help="the pages' port, on 127.0.0.1 only (8000; 0: any free port)")
    p.add_argument("--duration", type=positive,
                   help="virtual seconds (the profile's; paper: 1800)")
    p.add_argument("--force", action="store_true", help="replace an existing run")
    jobs_option(p)
    common_options(p, root=Path("runs/live"),
                   root_help="output root (runs/live: live runs apart from simulated ones)")
