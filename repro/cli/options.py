"""The command line's vocabulary: argument types, option groups, and what they make.

Every type refuses bad input with one line (argparse's error, then exit status 2); what it
makes from the arguments (the config, the workers, where the physics runs) is here too, so
each command reads its arguments the same way.
"""

from __future__ import annotations

import argparse
import math
from collections.abc import Callable, Iterator
from pathlib import Path

from repro.config import Config, OwnName, load_profile
from repro.errors import ReproError
from repro.experiment import CONDITIONS, MAX_RUNS

EXIT_USAGE = 2
MAX_PROCESSES = 1_024  # --jobs, --workers: each process costs open files before it starts


class UsageError(ReproError):
    """Input the user can fix; shown as one line, exit status 2."""


class Parser(argparse.ArgumentParser):
    """An argument parser whose errors are one line (with a pointer to ``--help``)."""

    def error(self, message: str) -> None:  # noqa: D102
        self.exit(EXIT_USAGE, f"{self.prog}: error: {message} (see {self.prog} --help)\n")


def nonempty_path(text: str) -> Path:
    """A path argument, never empty (that would be the current directory), that can be used.

    Refused: a NUL byte (no system call takes one) and bytes that are not UTF-8 (pyarrow, which
    writes and reads the runs' files, cannot name such a path), before anything runs.
    """
    if not text.strip():
        raise argparse.ArgumentTypeError("must be a path, got an empty one")
    if "\0" in text:
        raise argparse.ArgumentTypeError(f"{text!r} holds a NUL byte, which no path can hold")
    try:
        text.encode("utf-8")
    except UnicodeEncodeError:
        raise argparse.ArgumentTypeError(f"{text!r} holds bytes that are not UTF-8: the runs' "
                                         f"Parquet files cannot be named there") from None
    return Path(text)


def dask_address(text: str) -> str:
    """``--dask``: a scheduler's tcp://host:port or file, never empty (that would be ``.``)."""
    if not text.strip():
        raise argparse.ArgumentTypeError("must be tcp://host:port or a scheduler file, got an "
                                         "empty one")
    return text


def number(text: str, kind: type = float):
    """``kind(text)``, refusing the underscores Python allows inside numbers (``1_0``)."""
    if "_" in text:
        raise ValueError(text)
    return kind(text)


def positive(text: str) -> float:
    """A finite number > 0."""
    try:
        value = number(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"not a number: {text!r}") from None
    if not math.isfinite(value):
        raise argparse.ArgumentTypeError(f"must be a finite number, got {text}")
    if not value > 0:
        raise argparse.ArgumentTypeError(f"must be > 0, got {text}")
    return value


def whole(minimum: int, maximum: int | None = None):
    """An argparse type: a whole number >= ``minimum`` (and <= ``maximum``)."""

    def parse(text: str) -> int:
        try:
            value = number(text, int)
        except ValueError:
            raise argparse.ArgumentTypeError(f"not a whole number: {text!r}") from None
        if value < minimum:
            raise argparse.ArgumentTypeError(f"must be >= {minimum}, got {text}")
        if maximum is not None and value > maximum:
            raise argparse.ArgumentTypeError(f"must be <= {maximum}, got {text}")
        return value

    return parse


count, nonnegative, processes = whole(1), whole(0), whole(1, MAX_PROCESSES)
run_count, run_index = whole(1, MAX_RUNS), whole(0, MAX_RUNS - 1)


def _items(text: str, what: str) -> list[str]:
    """The items of a comma-separated list: none empty, none twice."""
    items = [v.strip() for v in text.split(",")]
    if not all(items):
        raise argparse.ArgumentTypeError(f"{what} are a comma-separated list without empty "
                                         f"items, got {text!r}")
    if len(set(items)) < len(items):
        raise argparse.ArgumentTypeError(f"{what} are each given once, got {text!r}")
    return items


def condition_list(text: str) -> list[str]:
    """``--conditions``: some of Table 1's conditions, e.g. ``single,allied``."""
    names = _items(text, "conditions")
    if any(c not in CONDITIONS for c in names):
        raise argparse.ArgumentTypeError(f"conditions are among {', '.join(CONDITIONS)}; "
                                         f"got {text!r}")
    return names


def value_list(text: str) -> list[float]:
    """``--values`` of a sweep: the axis' values, e.g. ``15,30,60`` (each finite, given once).

    Whether each is one the axis takes (a cadence > 0, a whole number of users) is the
    config's to say, as the sweep makes each point's config.
    """
    try:
        values = [number(v) for v in _items(text, "values")]
    except ValueError:
        raise argparse.ArgumentTypeError(f"not a comma-separated list of numbers: {text!r}")\
            from None
    if any(not math.isfinite(v) for v in values):
        raise argparse.ArgumentTypeError(f"values must be finite numbers, got {text!r}")
    if len(set(values)) < len(values):
        raise argparse.ArgumentTypeError(f"values are each given once, got {text!r}")
    return values


def overrides(text: str) -> dict[str, object]:
    """``KEY=VALUE[,KEY=VALUE...]`` as config overrides; a value is TOML, else a string.

    A comma starts the next override only outside brackets, braces and quotes and where a
    ``KEY=`` follows, so a value may be a TOML list or table: ``physics.light_position=[2, 5,
    0.25]``. A table merges key by key, as ``extends`` does: ``physics={steps=200}`` is
    ``physics.steps=200``.
    """
    import tomllib

    found: dict[str, object] = {}
    for item in _items_of(text):
        key, sep, value = item.partition("=")
        if not sep or not key.strip():
            raise UsageError(f"not KEY=VALUE: {item!r} (e.g. physics.compass=parts_1_2_x)")
        try:
            parsed = tomllib.loads(f"v = {value.strip()}")["v"]
        except tomllib.TOMLDecodeError:
            parsed = value.strip()
        except RecursionError:
            raise UsageError(f"{key.strip()}: the value nests too deeply") from None
        for name, one in _flat(key.strip(), parsed):
            if name in found:
                raise UsageError(f"{name} is given twice in {text!r}")
            found[name] = one
    if not found:
        raise UsageError(f"no KEY=VALUE in {text!r} (e.g. physics.compass=parts_1_2_x)")
    return found


def _items_of(text: str) -> list[str]:
    """``text`` split at each comma that is outside brackets and quotes and before a KEY=."""
    import re

    items, depth, quote, start = [], 0, "", 0
    for i, char in enumerate(text):
        if quote:
            quote = "" if char == quote else quote
        elif char in "\"'":
            quote = char
        elif char in "[{":
            depth += 1
        elif char in "]}":
            depth -= 1
        elif char == "," and depth == 0 and re.match(r"\s*[A-Za-z_][\w.]*\s*=", text[i + 1:]):
            items.append(text[start:i])
            start = i + 1
    items.append(text[start:])
    return [item.strip() for item in items if item.strip()]


def _flat(key: str, value: object) -> Iterator[tuple[str, object]]:
    """A table's keys as dotted keys under ``key``; any other value as it is."""
    if isinstance(value, dict):
        for name, inner in value.items():
            yield from _flat(f"{key}.{name}", inner)
    else:
        yield key, value


def every_set(args: argparse.Namespace) -> dict[str, object]:
    """The overrides of every ``--set`` as one; a key given twice is refused, not last-wins."""
    found: dict[str, object] = {}
    for text in getattr(args, "set", None) or []:
        for key, value in overrides(text).items():
            if key in found:
                raise UsageError(f"{key} is given twice in --set")
            found[key] = value
    return found


OWN_NAME = OwnName(overrides="--set", rename="add name=...", source="profile file",
                   in_file=' (name = "...")')  # repro.config.OwnName, in the command line's words


def refuse_borrowed_name(args: argparse.Namespace) -> None:
    """Refuse to make runs of a profile file under a built-in name with another configuration.

    Its runs would pass for that profile's runs (:meth:`repro.config.OwnName.check_file`).
    """
    OWN_NAME.check_file(args.profile, load_profile(args.profile))


def config_of(args: argparse.Namespace) -> Config:
    """The profile with the command line's overrides (``--set``, then the named options).

    Every ``--set`` is applied at once, so their order cannot matter; a key is set once, by
    ``--set`` or by its own option (``--cadence``, ``--duration``).
    """
    profile = load_profile(args.profile)
    changes = every_set(args)
    config = profile.replace(**changes) if changes else profile
    if args.writes:
        OWN_NAME.check_changed(profile, config)
    named = {}
    for key, option in (("clients.cadence_s", "cadence"), ("run.duration_s", "duration")):
        if getattr(args, option, None) is not None:
            if key in changes:
                raise UsageError(f"--{option} and --set {key} both set {key}: give one")
            named[key] = getattr(args, option)
    return config.replace(**named) if named else config


def workers_of(args: argparse.Namespace) -> int:
    """``--workers``, or one per core available."""
    from repro.pool import cores

    return args.workers or cores()


def evaluations_of(args: argparse.Namespace, *, most: int):  # -> evaluations.Evaluations
    """Where a run's physics goes: ``--jobs`` processes, or one per core available.

    Never more than ``most``, the controllers evaluated at once: a process more would idle.
    """
    from repro.evaluations import Evaluations
    from repro.pool import cores

    return Evaluations(max(1, min(args.jobs or cores(), most)))


def add_command(sub: argparse._SubParsersAction, name: str,
                func: Callable[[argparse.Namespace], int], help_: str, *,
                kept: str = "nothing was written",
                writes: bool = False) -> argparse.ArgumentParser:
    """A subcommand; ``kept`` says what a stop (SIGTERM, Ctrl-C) leaves; ``writes``: runs."""
    # argparse %-formats a command's help in the list of commands, not its description
    p = sub.add_parser(name, help=help_.replace("%", "%%"), description=help_)
    p.set_defaults(func=func, kept=kept, writes=writes, command_parser=p)
    return p


def common_options(p: argparse.ArgumentParser, *, cadence: bool = True,
                   root: Path | None = Path("runs"),
                   root_help: str = "output root (runs)") -> None:
    """The options every command with a profile takes: --profile, --set, --root, --cadence."""
    p.add_argument("--profile", default="paper", help="profile name or .toml file (paper)")
    p.add_argument("--set", action="append", metavar="KEY=VALUE[,...]",
                   help="override the profile, e.g. physics.steps=500 (repeatable; runs of a "
                        "changed profile need a name of their own: name=...)")
    if root is not None:
        p.add_argument("--root", type=nonempty_path, default=root, help=root_help)
    if cadence:
        p.add_argument("--cadence", type=positive,
                       help="seconds between answers (the profile's; paper: 60)")


def jobs_option(p: argparse.ArgumentParser) -> None:
    """--jobs: the processes a run's evaluations are spread over (the same bytes)."""
    from repro.pool import cores

    p.add_argument("--jobs", type=processes, default=None,
                   help=f"processes evaluating each generation's controllers, the same bytes "
                        f"with any (the cores available: {cores()})")
