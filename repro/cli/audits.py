"""Whether saved results are what today's code makes: ``audit`` and ``manifest``.

``repro audit`` makes a seeded sample of the results under ``--results`` again (their runs kept
under ``--root``, so a rerun makes none) and writes what each gave to ``--out``
(:mod:`repro.audit`); ``repro manifest`` lists every result with the results-changing commits
it predates, the file a table's loading consults (:mod:`repro.manifest`).
"""

from __future__ import annotations

import argparse
import os
import sys
from pathlib import Path

from repro.cli.options import (
    UsageError,
    add_command,
    count,
    nonempty_path,
    nonnegative,
    processes,
    workers_of,
)
from repro.cli.places import no_empty_leftovers, replaceable, writable, writing


def _inside(path: Path, place: Path) -> bool:
    """Whether ``path`` is ``place`` or lies under it (both as they resolve)."""
    path, place = Path(os.path.realpath(path)), Path(os.path.realpath(place))
    return path == place or place in path.parents


def profile_names(text: str) -> list[str]:
    """``--profiles``: profile names, comma-separated, e.g. ``paper,code``."""
    names = [name.strip() for name in text.split(",")]
    if not all(names):
        raise argparse.ArgumentTypeError(f"profiles are a comma-separated list of names without "
                                         f"empty items, got {text!r}")
    return names


def _results_of(args: argparse.Namespace) -> None:
    """Refuse a ``--results`` that is not a directory."""
    if not args.results.is_dir():
        raise UsageError(f"--results {args.results} is not a directory")


def cmd_audit(args: argparse.Namespace) -> int:
    """Make a seeded sample of saved results again; say, and write, what each gave."""
    from repro import audit, store

    store.keep_pandas_out()
    _results_of(args)
    args.out = args.root / "audit" if args.out is None else args.out
    for option in ("root", "out"):
        if _inside(getattr(args, option), args.results):
            raise UsageError(f"--{option} {getattr(args, option)} is inside --results "
                             f"{args.results}, which holds only results and their manifests")
        writable(getattr(args, option), f"--{option}")
    replaceable(args.out, audit.REPORT_FILES, "the audit's report")
    if args.record:
        writable(args.results, "--results")
    files = audit.candidates(args.results, profiles=args.profiles, predating=args.predating)
    profiles = f"profile {','.join(args.profiles)}" if args.profiles else ""
    if not files:
        which = " ".join(filter(None, [f"of {profiles}" if profiles else "",
                                       "made before a results-changing commit"
                                       if args.predating else ""]))
        raise UsageError(f"--results {args.results} holds no result{' ' * bool(which)}{which}")
    chosen = audit.sample(files, size=args.sample, seed=args.seed)
    if len(chosen) < args.sample:
        print(f"note: {len(files)} results to draw from, fewer than --sample {args.sample}: "
              f"all of them", file=sys.stderr)
    print(f"remaking {len(chosen)} of {len(files)} results under {args.results} (seed "
          f"{args.seed}); runs under {args.root}", file=sys.stderr)

    def said(verdict: audit.Verdict) -> None:
        tail = f": {verdict.difference}" if verdict.difference else ""
        print(f"{verdict.outcome:<9} {verdict.result}{tail}", flush=True)

    with no_empty_leftovers(args.root):  # a stop keeps the complete runs, not empty places
        verdicts = audit.remake(chosen, top=args.results, root=args.root,
                                workers=workers_of(args), jobs=args.jobs, on_verdict=said)
    commits = sorted({v.remade_at[:10] for v in verdicts})
    heading = (f"Audit: {len(verdicts)} of the {len(files)} results under {args.results}"
               f"{f' ({profiles})' if profiles else ''}, sample seed "
               f"{args.seed}, made again at commit {', '.join(commits)}")
    with writing(args.out):
        written = audit.write_report(verdicts, args.out, top=args.results, heading=heading)
        if args.record:
            written += audit.record(verdicts)
    same = sum(v.difference is None for v in verdicts)
    print(f"{same} of {len(verdicts)} identical; written: {', '.join(map(str, written))}",
          file=sys.stderr)
    return 0 if same == len(verdicts) else 1


def cmd_manifest(args: argparse.Namespace) -> int:
    """Write each results root's manifest from the git history, keeping recorded audits."""
    from repro import audit, manifest

    _results_of(args)
    writable(args.results, "--results")
    made = manifest.build(args.results)
    if not made:
        raise UsageError(f"--results {args.results} holds no result")
    with writing(args.results):
        for root, entries in made.items():
            old = sum(bool(e.predates) for e in entries)
            file = manifest.write(root, entries)
            print(f"{file}: {len(entries)} results, {old} made before a results-changing "
                  f"commit ({manifest.declared().partition(': ')[2]})")
    print(f"\nThe audit so far:\n\n{audit.so_far(args.results)}", end="")
    return 0


def add_commands(sub: argparse._SubParsersAction) -> None:
    """Audit and manifest: whether saved results are what today's code makes."""
    p = add_command(sub, "audit", cmd_audit,
                    "make a seeded sample of saved results again with today's code and say, "
                    "for each, identical or what differs (exit 1 if any differs); a report "
                    "(audit.md, audit.csv) goes to --out",
                    kept="the runs made are kept under --root: rerun to resume", writes=True)
    p.add_argument("--results", type=nonempty_path, default=Path("results"), metavar="DIR",
                   help="the saved results to draw from, any results roots under it too "
                        "(results)")
    p.add_argument("--sample", type=count, required=True, metavar="N",
                   help="how many results to make again (all, if fewer are there)")
    p.add_argument("--seed", type=nonnegative, default=0, help="the sample's seed (0)")
    p.add_argument("--profiles", type=profile_names, metavar="LIST",
                   help="draw only these profile directories' results, e.g. paper,code "
                        "(libm/paper: results/libm's; all)")
    p.add_argument("--predating", action="store_true",
                   help="draw only results made before a results-changing commit "
                        "(repro/changes.py)")
    p.add_argument("--root", type=nonempty_path, default=Path("runs"),
                   help="where the runs are made and kept (runs; ROOT/libm for "
                        "results/libm's); a run complete there is read, not made again")
    p.add_argument("--out", type=nonempty_path, metavar="DIR",
                   help="where audit.md and audit.csv go (ROOT/audit); not under --results")
    p.add_argument("--workers", type=processes, default=None,
                   help="local worker processes, a run each (one per core)")
    p.add_argument("--jobs", type=processes, default=None,
                   help="processes evaluating each run's controllers, the same bytes with any "
                        "(the workers a batch leaves idle)")
    p.add_argument("--record", action="store_true",
                   help="also write each result's outcome into its manifest under --results")

    p = add_command(sub, "manifest", cmd_manifest,
                    "list every result under --results with its commit and the "
                    "results-changing commits it predates (each results root's manifest.csv, "
                    "which loading a table consults); needs the git history, keeps what "
                    "audits recorded")
    p.add_argument("--results", type=nonempty_path, default=Path("results"), metavar="DIR",
                   help="the results (results)")
