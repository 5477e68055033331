"""``repro``: the one command-line entry point (``python -m repro`` too).

One module per kind of command: :mod:`~repro.cli.runs` (one run), :mod:`~repro.cli.figures`,
:mod:`~repro.cli.batches` (many runs), :mod:`~repro.cli.studies` and :mod:`~repro.cli.audits`
(whether saved results are what today's code makes); their arguments are read
by :mod:`~repro.cli.options` and their output places checked by :mod:`~repro.cli.places`.

Bad input (an unknown profile or condition, a bad value, a missing or corrupt run, an output
place that cannot be written) gets one line on stderr and exit status 2, never a traceback, and
is found before the first run starts; nothing already written is replaced without ``--force``.
SIGTERM is handled like Ctrl-C: the pool's workers are stopped, complete runs are kept; neither
is lost when it comes inside Python called back from C code (numba's compiler), and a SIGINT
that OpenBLAS raises when it cannot start its threads is said to be the thread limit it is.
SIGUSR1 drains a batch: no run starts after it, and it stops once the runs in flight are done
(asked while it plans, before any starts: :mod:`repro.drains`); a lone run is finished first.
"""

from __future__ import annotations

import argparse
import contextlib
import importlib.metadata
import os
import signal
import sys
import threading
import types

from repro import drains
from repro.cli import audits, batches, figures, report, runs, studies
from repro.cli.options import EXIT_USAGE, Parser, UsageError
from repro.errors import Drained, ReproError

EXIT_TERMINATED = 128 + signal.SIGTERM
EXIT_DRAINED = 128 + signal.SIGUSR1


class Terminated(KeyboardInterrupt):
    """SIGTERM, raised in the main thread so that it unwinds like Ctrl-C."""


CALLBACKS = (f"{os.sep}llvmlite{os.sep}binding{os.sep}",)  # Python called back from C code
RETRY_S = 0.05  # a stop that came inside such a callback is raised again after this long


def _in_callback(frame: types.FrameType | None) -> bool:
    """Whether ``frame`` is inside Python called back from C code (see :func:`_on_sigterm`)."""
    while frame is not None:
        if any(part in frame.f_code.co_filename for part in CALLBACKS):
            return True
        frame = frame.f_back
    return False


def _on_sigterm(signum: int, frame: types.FrameType | None) -> None:
    """Raise :class:`Terminated`, unless in a callback from C, where it would be swallowed.

    ctypes prints an exception raised in a callback ("Exception ignored on calling ctypes
    callback function") and goes on: the stop would be lost and the batch would run to its
    end. So there the signal is sent again a moment later, once out of it.
    """
    if _in_callback(frame):
        threading.Timer(RETRY_S, signal.raise_signal, (signum,)).start()
        return
    raise Terminated


def _on_sigint(signum: int, frame: types.FrameType | None) -> None:
    """Ctrl-C: raise KeyboardInterrupt as Python does, but never inside a callback from C.

    There it is sent again a moment later, as :func:`_on_sigterm` does for SIGTERM.
    """
    if _in_callback(frame):
        threading.Timer(RETRY_S, signal.raise_signal, (signum,)).start()
        return
    raise KeyboardInterrupt


def _stop_handlers() -> dict[int, object]:
    """Install the handlers of SIGTERM and SIGINT; the handlers they replace, to put back.

    SIGINT is left alone where it is not Python's own handler (ignored, as in a job started
    with ``nohup`` or ``&``, or set by the program that called :func:`main`).
    """
    before = {}
    with contextlib.suppress(ValueError):  # only the main thread can take signals
        before[signal.SIGTERM] = signal.signal(signal.SIGTERM, _on_sigterm)
        if signal.getsignal(signal.SIGINT) is signal.default_int_handler:
            before[signal.SIGINT] = signal.signal(signal.SIGINT, _on_sigint)
    return before


def build_parser() -> argparse.ArgumentParser:
    """The ``repro`` argument parser with one sub-command per job."""
    parser = Parser(prog="repro", description=(
        "Bernatskiy, Hornby & Bongard's crowd-guided robot evolution (ALife 2014), reproduced "
        "as a pure function of (config, seed): runs, replays, Table 1, cadence sweeps, probes "
        "and live sessions. Each command has --help."))
    parser.add_argument("--version", action="version",
                        version=f"repro {importlib.metadata.version('repro')}")
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND",
                                parser_class=Parser)
    for commands in (runs, figures, batches, studies, audits, report):
        commands.add_commands(sub)
    return parser


def _stdout_open() -> bool:
    """Whether standard output still has a reader (a broken pipe may have been another's)."""
    import select

    try:
        poll = select.poll()
        poll.register(sys.stdout.fileno(), select.POLLOUT)
        events = poll.poll(0)
    except (OSError, ValueError):
        return False
    return not any(mask & (select.POLLERR | select.POLLHUP) for _, mask in events)


def limit_hint(err: BaseException) -> str:
    """What a process limit has to do with ``err``, if one is the likely cause (else "")."""
    import errno
    import resource

    if isinstance(err, OSError) and err.errno in (errno.EMFILE, errno.ENFILE):
        soft = resource.getrlimit(resource.RLIMIT_NOFILE)[0]
        return f"; this process may open {soft} files (ulimit -n): raise the limit"
    if isinstance(err, OSError) and err.errno == errno.EAGAIN:  # fork, clone: no process left
        soft = resource.getrlimit(resource.RLIMIT_NPROC)[0]
        if soft != resource.RLIM_INFINITY:
            return (f"; its user may run {soft} processes and threads (ulimit -u): raise the "
                    f"limit")
    soft = resource.getrlimit(resource.RLIMIT_AS)[0]
    if soft != resource.RLIM_INFINITY and (isinstance(err, MemoryError)
                                           or "shared object" in str(err)):
        return (f"; this process may use {soft / 2**20:.0f} MiB of address space (ulimit -v), "
                f"too little to load its libraries or run: raise the limit")
    return ""


def thread_limit() -> str:
    """Why this process cannot start a thread now, with the limit to raise ("": it can).

    OpenBLAS that cannot start its threads raises SIGINT in its own process, which would read
    as the user's Ctrl-C; this tells the two apart by trying to start one.
    """
    import resource

    try:
        probe = threading.Thread(target=lambda: None)
        probe.start()
        probe.join()
    except RuntimeError:
        soft = resource.getrlimit(resource.RLIMIT_NPROC)[0]
        limit = "" if soft == resource.RLIM_INFINITY else f" {soft}"
        return (f"this process cannot start a thread: its user may run{limit} processes and "
                f"threads (ulimit -u), or the system's limit is reached: raise the limit")
    return ""


def cannot_import(err: ImportError) -> str:
    """What an import that failed says, where it failed, and what to do, in one line."""
    import traceback

    frames = traceback.extract_tb(err.__traceback__)
    where = frames[-1].filename if frames else err.path
    said = " ".join(str(err).split()) or type(err).__name__
    return (f"a module could not be imported ({said}, in {where}): take what hides an "
            f"installed module off PYTHONPATH, or reinstall (make venv)")


def main(argv: list[str] | None = None) -> int:
    """Parse, dispatch, and turn the user's mistakes into one line and exit status 2."""
    before = _stop_handlers()
    args = argparse.Namespace(kept="nothing was written")  # until the command is known
    try:
        if sys.stdout is None:  # started with its stdout closed (`>&-`): what it says is lost
            raise UsageError("standard output is closed; give it a file (> FILE) or /dev/null")
        args, extra = build_parser().parse_known_args(argv)
        if extra:  # said by the command's own parser, so that it points to its own --help
            args.command_parser.error(f"unrecognized arguments: {' '.join(extra)}")
        with drains.taking_usr1():
            return args.func(args)
    except Terminated:  # first: a stop during the imports above leaves their names unbound
        print(f"repro: terminated (SIGTERM); {args.kept}", file=sys.stderr)
        return EXIT_TERMINATED
    except KeyboardInterrupt:
        if limit := thread_limit():  # OpenBLAS's SIGINT: not the user's
            print(f"repro: error: {limit}; {args.kept}", file=sys.stderr)
            return EXIT_USAGE
        print(f"repro: interrupted; {args.kept}", file=sys.stderr)
        return 130
    except Drained as err:
        print(f"repro: {err}; {args.kept}", file=sys.stderr)
        return EXIT_DRAINED
    except ReproError as err:  # bad input, a store or job that cannot be used: one line
        print(f"repro: error: {' '.join(str(err).split())}", file=sys.stderr)
        return EXIT_USAGE
    except BrokenPipeError as err:  # the reader of stdout left (`| head`): not an error of ours
        if _stdout_open():  # another pipe broke: a worker's, multiprocessing's own
            print(f"repro: error: a pipe to another process broke ({err.strerror}): it could "
                  f"not start or died", file=sys.stderr)
            return EXIT_USAGE
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return 0
    except OSError as err:  # a path the system refuses (too long, no space left on stdout...)
        where = f" ({err.filename})" if err.filename else ""
        text, hint = str(err.strerror or err), limit_hint(err)
        if "address space" in hint:  # a loader's paragraph of guesses: its first sentence
            text = text.split(". ")[0]
        print(f"repro: error: {text}{where}{hint}", file=sys.stderr)
        return EXIT_USAGE
    except MemoryError as err:
        print(f"repro: error: out of memory{limit_hint(err)}", file=sys.stderr)
        return EXIT_USAGE
    except ImportError as err:  # a broken install, or a module hiding an installed one
        print(f"repro: error: {cannot_import(err)}; {args.kept}", file=sys.stderr)
        return EXIT_USAGE
    except RuntimeError as err:
        if "can't start new thread" not in str(err):
            raise
        print(f"repro: error: {thread_limit() or 'this process cannot start a thread'}; "
              f"{args.kept}", file=sys.stderr)
        return EXIT_USAGE
    finally:
        for signum, handler in before.items():
            signal.signal(signum, handler if handler is not None else signal.SIG_DFL)
