"""``repro report``: the docs' generated tables remade from the committed summaries."""

from __future__ import annotations

import argparse
from pathlib import Path

from repro.cli.options import UsageError, add_command
from repro.report.kinds import KINDS

EXIT_STALE = 1

HELP = (
    "Remake every generated table of README.md and docs/*.md from the summaries committed "
    "under results/: each block between <!-- report: KIND KEY=VALUE ... --> and "
    f"<!-- /report --> (kinds: {', '.join(KINDS)}) is rewritten as the "
    "package's Table 1 and sweep builders make it, so no number in the docs is typed by hand. "
    "It reads summaries only (no run is made) and is byte-identical on a rerun. --check writes "
    "nothing and exits 1 with one line per stale block. An unknown kind or parameter, or a "
    "block whose results are missing: one line, exit status 2.")


def cmd_report(args: argparse.Namespace) -> int:
    """Rewrite the stale blocks, or (``--check``) name them and exit 1."""
    from repro import report

    if not (args.top / "README.md").is_file():
        raise UsageError(f"--top {args.top} holds no README.md: give the repository's top")
    stale = report.update(args.top, check=args.check)
    for block in stale:
        print(block if args.check else f"{block.page}:{block.line}: {block.spec} rewritten")
    if args.check and stale:
        print(f"{len(stale)} generated block(s) stale: `repro report` (make report) remakes "
              f"them")
        return EXIT_STALE
    if not stale:
        print("every generated block is current")
    return 0


def add_commands(sub: argparse._SubParsersAction) -> None:
    """Register ``report``."""
    p = add_command(sub, "report", cmd_report, HELP)
    p.add_argument("--check", action="store_true",
                   help="change nothing; exit 1 naming each stale block, one line each")
    p.add_argument("--top", type=Path, default=Path("."),
                   help="the repository's top, holding README.md, docs/ and results/ (.)")
