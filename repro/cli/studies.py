"""Studies of runs and of the code: probe, persistence, learning, paired and bench."""

from __future__ import annotations

import argparse
import sys
from collections.abc import Callable
from pathlib import Path

from repro import probe
from repro.cli.options import (
    UsageError,
    add_command,
    common_options,
    config_of,
    count,
    evaluations_of,
    every_set,
    jobs_option,
    nonempty_path,
    nonnegative,
    overrides,
    positive,
    whole,
)
from repro.cli.places import file_out, writing
from repro.config import FEATURE_SETS, Config
from repro.experiment import Cell

BENCHMARKS = Path(__file__).resolve().parents[2] / "benchmarks"  # in a source checkout only
MAX_PROBE, MAX_MUTANTS = 100_000, 1_000  # the probe's controllers: hours of physics already
MUTANTS, MUTATION = 4, 0.05  # the probe's mutants of each distinct best, and their weight noise


def cmd_probe(args: argparse.Namespace) -> int:
    """Behaviour statistics of random (and evolved) controllers, one row per physics variant."""
    if args.n < 2 * args.folds:
        raise UsageError(f"--n must be at least 2 x --folds ({2 * args.folds}), got {args.n}")
    if not args.run and (args.mutants, args.mutation) != (None, None):
        raise UsageError("--mutants and --mutation are of the evolved controllers: give --run")
    if args.out is not None:
        file_out(args.out, force=args.force)
    base = config_of(args)
    variants = [("profile" + "".join(f" {t}" for t in args.set or []), base)]
    variants += [(text, _physics_variant(base, text)) for text in args.variant or []]
    sets = [("random", probe.random_weights(args.n, seed=args.draw,
                                            init_range=base.evolution.init_range))]
    if args.run:
        _of_profile(args.run, base)
        evolved = probe.evolved_weights(
            args.run, seed=args.draw, mutants=MUTANTS if args.mutants is None else args.mutants,
            scale=MUTATION if args.mutation is None else args.mutation)
        if len(evolved) < 2 * args.folds:
            fix = "raise --mutants" if len(evolved) else "no run reached its first generation"
            raise UsageError(f"--run: the runs hold {len(evolved)} evolved controllers with "
                             f"mutants, fewer than 2 x --folds {args.folds}; {fix}")
        sets.append((f"evolved ({len(evolved)})", evolved))
    rows = [(label, name, weights, config.physics)
            for label, config in variants for name, weights in sets]
    with evaluations_of(args, most=max(len(weights) for *_, weights, _ in rows)) as evaluations:
        text = probe.table(rows, seed=args.draw, folds=args.folds, evaluations=evaluations)
    if args.out:
        with writing(args.out):
            args.out.write_text(text + "\n")
    print(text)
    return 0


def _of_profile(run_dirs: list[Path], base: Config) -> None:
    """Refuse a ``--run`` of another profile: its bests would be tried in physics not theirs.

    ``--set`` and ``--variant`` still change the physics they are tried in, on purpose.
    """
    from repro import store

    for run_dir in run_dirs:
        made = store.read_summary(run_dir)["profile"]  # checked, and a corrupt run is one line
        if made != base.name:
            raise UsageError(f"--run {run_dir} is a run of profile {made}, not {base.name}: "
                             f"give its --profile")


def _physics_variant(base: Config, text: str) -> Config:
    """``base`` with a ``--variant``'s overrides, which must all be of ``[physics]``."""
    changes = overrides(text)
    if other := [key for key in changes if not key.startswith("physics.")]:
        raise UsageError(f"--variant {text}: the probe varies the physics only, not {other[0]}")
    return base.replace(**changes)


def _sizes(text: str) -> tuple[int, ...]:
    """--sizes: table sizes, each 2 to 64, ascending without repeats."""
    parse = whole(2, 64)
    sizes = tuple(parse(part) for part in text.split(","))
    if list(sizes) != sorted(set(sizes)):
        raise argparse.ArgumentTypeError(f"must ascend without repeats, got {text}")
    return sizes


def _feature_sets(text: str) -> tuple[str, ...]:
    """--features: feature sets of ``models.features`` (all four when empty)."""
    sets = tuple(dict.fromkeys(text.split(","))) if text else FEATURE_SETS
    if unknown := [s for s in sets if s not in FEATURE_SETS]:
        raise argparse.ArgumentTypeError(f"unknown feature set {unknown[0]!r} (known: "
                                         f"{', '.join(FEATURE_SETS)})")
    return sets


def _report(*tables: Callable[[Config], str | None], args: argparse.Namespace) -> int:
    """Print what ``table(config)`` makes for each table (None: left out).

    Bad input (no runs there, a corrupt run, runs of another configuration) is one line.
    """
    from repro import store

    config = config_of(args)
    if ignored := sorted(every_set(args).keys() - {"name", "clients.cadence_s"}):
        raise UsageError(f"--set {', '.join(ignored)} cannot change what {args.command} reads: "
                         f"it reads the runs of a profile's name and cadence as they were made")
    try:
        texts = [table(config) for table in tables]
    except (ValueError, store.StoreError) as err:
        raise UsageError(str(err)) from None
    print("\n\n".join(text for text in texts if text is not None))
    return 0


def _made_by(config: Config) -> dict:
    """What a study of stored runs reads: the runs of the config's cell, made by that config."""
    return {"cell": Cell.of(config), "config_sha256": config.sha256()}


def cmd_persistence(args: argparse.Namespace) -> int:
    """How long runs keep a controller past the line, and how each streak ended."""
    from repro.stats import persistence

    def ends(config: Config) -> str | None:
        table = persistence.endings_table(args.root, **_made_by(config))
        return None if table is None else f"How each streak ended:\n\n{table}"

    return _report(lambda config: persistence.table(args.root, window=args.window,
                                                    **_made_by(config)), ends, args=args)


def cmd_learning(args: argparse.Namespace) -> int:
    """What the user models learn: their archives, and the population."""
    from repro.stats import learning

    return _report(lambda config: learning.table(args.root, **_made_by(config)), args=args)


def cmd_paired(args: argparse.Namespace) -> int:
    """Two results roots compared seed by seed."""
    from repro.stats import paired

    return _report(lambda config: paired.table(
        args.a, args.b, Cell.of(config)), args=args)


def cmd_learnability(args: argparse.Namespace) -> int:
    """Learning curves of the user models, offline: agreement by feature set and table size."""
    from repro import learnability
    from repro.experiment import Run
    from repro.files import write_atomic_all
    from repro.pool import Pool, cores

    config = config_of(args)
    runs = [Run.of(config, args.condition, k) for k in range(args.runs)]
    place = Cell.of(config).place(args.root / "learnability") / args.condition
    out = args.out or place
    names = {kind: out / f"curve.{kind}" for kind in ("md", "csv", "png")}
    for path in names.values():
        if path.exists() and not args.force:
            raise UsageError(f"{path} exists already (use --force to replace it)")
    with writing(place):
        place.mkdir(parents=True, exist_ok=True)
        out.mkdir(parents=True, exist_ok=True)
    saved = [learnability.cache_path(place, config, run, args.features) for run in runs]
    todo = [(run, path) for run, path in zip(runs, saved, strict=True) if _remake(path, args)]
    study = dict(condition=args.condition, sets=args.features, sizes=args.sizes,
                 every=args.every)
    with Pool(max(1, min(args.jobs or cores(), len(runs)))) as workers:
        for done, future in enumerate([workers.submit(learnability.made, config, run,
                                                      args.features, path)
                                       for run, path in todo], 1):
            print(f"populations of run {done} of {len(todo)}: {future.result()}",
                  file=sys.stderr, flush=True)
        by_run = [f.result() for f in [workers.submit(learnability.means_of, path, config,
                                                      **study) for path in saved]]
    points = learnability.curve(by_run, sets=args.features, sizes=args.sizes)
    if not any(point.runs for point in points):  # a curve of nothing: said, not drawn
        raise UsageError(f"no generation of the runs could be studied at --every {args.every} "
                         f"with tables of --sizes {','.join(map(str, args.sizes))} (too few "
                         f"generations, or fewer controllers shown); the populations are kept "
                         f"in {place}")
    text = learnability.markdown(points, sizes=args.sizes)
    title = (f"{config.name}, {args.condition}: {args.runs} runs, every {args.every}th "
             f"generation")
    with writing(out):
        write_atomic_all({names["md"]: text + "\n", names["csv"]: learnability.csv_text(points),
                          names["png"]: learnability.figure_png(points, title=title)})
    print(text)
    return 0


def _remake(path: Path, args: argparse.Namespace) -> bool:
    """Whether a run's populations must be made (again): none at ``path``, or unreadable."""
    from repro import learnability

    if not path.exists():
        return True
    if why := learnability.unreadable(path, args.features):
        print(f"note: {path} cannot be read ({' '.join(why.split())}): made again",
              file=sys.stderr)
        return True
    return False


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


def _of_runs(sub: argparse._SubParsersAction, name: str,
             func: Callable[[argparse.Namespace], int], help_: str) -> argparse.ArgumentParser:
    """A study of the run directories under a root (not of results)."""
    p = add_command(sub, name, func, help_)
    p.add_argument("root", type=nonempty_path,
                   help="a runs root holding run directories (not results)")
    common_options(p, root=None)
    p.add_argument("--duration", type=positive,
                   help="virtual seconds the runs were made with, if not the profile's "
                        "(repro run --duration): a study reads only the runs of its config")
    return p


def add_commands(sub: argparse._SubParsersAction) -> None:
    """probe, persistence, learning, paired and bench: studies of runs and of the code."""
    p = add_command(sub, "probe", cmd_probe,
                    "behaviour statistics of controllers, one row per physics variant: can the "
                    "model features predict x at T/2?")
    p.epilog = "columns:\n" + probe.COLUMNS_HELP
    p.formatter_class = argparse.RawDescriptionHelpFormatter
    common_options(p, cadence=False, root=None)
    p.add_argument("--variant", action="append", metavar="KEY=VALUE[,...]",
                   help="one more row with these overrides, e.g. physics.compass=parts_1_2_x "
                        "(repeatable)")
    p.add_argument("--n", type=whole(1, MAX_PROBE), default=200,
                   help=f"random controllers (200; at most {MAX_PROBE})")
    p.add_argument("--run", nargs="+", type=nonempty_path, metavar="RUN_DIR",
                   help="also the best controller of each generation of these runs")
    p.add_argument("--mutants", type=whole(0, MAX_MUTANTS),
                   help=f"with --run: mutants per distinct best ({MUTANTS}; at most "
                        f"{MAX_MUTANTS})")
    p.add_argument("--mutation", type=positive,
                   help=f"with --run: the mutants' weight noise, standard deviation "
                        f"({MUTATION})")
    p.add_argument("--folds", type=whole(2), default=5, help="cross-validation folds (5)")
    p.add_argument("--draw", type=nonnegative, default=0,
                   help="which draw of random weights, mutants, folds and pairs: the "
                        "generator's seed (0)")
    p.add_argument("--out", type=nonempty_path, help="also write the Markdown table to this file")
    p.add_argument("--force", action="store_true", help="replace an existing --out file")
    jobs_option(p)

    p = _of_runs(sub, "persistence", cmd_persistence,
                 "how long the runs under a root keep a controller past the barrier line, and "
                 "how each streak ended")
    p.add_argument("--window", type=count, default=20,
                   help="the last generations counted (20, the paper's)")

    _of_runs(sub, "learning", cmd_learning, "what the user models of the runs under a root "
                                            "learn: their fit to their archives, and to the "
                                            "population")

    p = add_command(sub, "learnability", cmd_learnability,
                    "learning curves of the user models, offline: how well a model of n answers "
                    "orders the population as its user would, per feature set")
    common_options(p, root=Path("runs"), root_help="where the runs' populations are kept "
                   "(runs; under learnability/)")
    p.add_argument("--condition", choices=("single", "allied", "opposing"), default="single",
                   help="whose surrogate answers: user 0's of this condition (single)")
    p.add_argument("--runs", type=whole(1, 1000), default=4, help="runs 0..N-1 made again (4)")
    p.add_argument("--every", type=whole(1), default=25,
                   help="study every Nth generation of each run (25)")
    p.add_argument("--sizes", type=_sizes, default=(2, 4, 8, 10, 16),
                   help="table sizes n, each 2 to 64 (2,4,8,10,16: a 30-minute run places "
                        "about 10)")
    p.add_argument("--features", type=_feature_sets, default=_feature_sets(""),
                   help="feature sets (paper,pose,sensors_series,pose_series)")
    p.add_argument("--out", type=nonempty_path,
                   help="the directory for curve.md, .csv and .png (beside the populations)")
    p.add_argument("--force", action="store_true", help="replace existing curve files")
    jobs_option(p)

    p = add_command(sub, "paired", cmd_paired,
                    "two results roots compared seed by seed (generations, paired t-test, wins "
                    "with Fisher's exact test)")
    p.add_argument("a", type=nonempty_path, help="results root A, e.g. results")
    p.add_argument("b", type=nonempty_path, help="results root B, e.g. results/libm")
    common_options(p, root=None)

    p = add_command(sub, "bench", cmd_bench,
                    "run the benchmarks (from a source checkout)")
    p.add_argument("names", nargs="*", help="benchmark modules (all)")
