"""The local worker pool: a worker that dies costs the call it held, not the whole pool.

A ``concurrent.futures.ProcessPoolExecutor`` breaks whole when one of its workers dies (kill
-9, the OOM killer, a crash in native code): every call in flight or waiting fails with it.
:class:`Pool` gives each worker an executor of its own and hands the calls out one at a time,
so a death loses only the call that worker held: a new worker takes its place and the call is
made once more (a second death is that call's failure, :class:`WorkerDied`). Workers are
spawned, die with the process that started them (Linux), and then call the pool's
``initializer`` if it has one (a pool of runs keeps pandas out,
:func:`repro.store.keep_pandas_out`; a pool of evaluations imports no pyarrow at all). Leaving
the pool on an exception (Ctrl-C, SIGTERM, any error) stops its workers and what they were
computing. A worker that has not started within :data:`START_S` of its spawn (an interpreter
that hangs at start: a ``sitecustomize`` or ``.pth`` file that waits, a filesystem that does
not answer) fails every call of the pool with :class:`WorkerHung`, instead of a wait for ever.
"""

from __future__ import annotations

import collections
import concurrent.futures as cf
import contextlib
import ctypes
import errno
import functools
import multiprocessing
import multiprocessing.spawn
import os
import signal
import sys
import threading
from collections.abc import Callable, Iterator
from concurrent.futures.process import BrokenProcessPool
from dataclasses import dataclass
from multiprocessing import resource_tracker
from typing import Any

from repro.errors import ReproError, ReproException

_PR_SET_PDEATHSIG = 1  # linux/prctl.h
START_S = 120.0  # a worker not started by then hangs (a start takes seconds, under load tens)


class WorkerDied(ReproException, RuntimeError):
    """The worker computing a call died each time the call was made.

    Not a :class:`~repro.errors.ReproError`: the machine's failure, not the user's input.
    """


class WorkerHung(ReproError, RuntimeError):
    """A worker process did not start (run its first call) within :data:`START_S`."""


def _alive() -> int:
    """A worker's first call, which says that it started: its process id."""
    return os.getpid()


def _start(initializer: Callable[[], None] | None) -> None:
    """A worker's first step: die with its parent; then ``initializer``, if any.

    On Linux the kernel sends the worker SIGKILL when the process that started it dies, even by
    kill -9, so no worker is left running for nobody; elsewhere this part does nothing.
    """
    with contextlib.suppress(OSError, AttributeError):
        libc = ctypes.CDLL(None, use_errno=True)
        libc.prctl(_PR_SET_PDEATHSIG, signal.SIGKILL, 0, 0, 0)
        if os.getppid() == 1:  # the parent died before the call: go now
            os._exit(1)
    if initializer is not None:
        initializer()


@contextlib.contextmanager
def _stops_held() -> Iterator[None]:
    """Hold a stop (SIGTERM, Ctrl-C) that comes while a worker is spawned; then let it in.

    A stop raised between the spawn of a worker and the pool's note of it would leave that
    worker unknown to :meth:`Pool.stop`: it would outlive its parent and fail on the parent's
    released semaphores with a traceback. Only the main thread takes signals; elsewhere, or
    where a handler was set outside Python (it could not be put back), this does nothing.
    """
    stops = (signal.SIGTERM, signal.SIGINT)
    if (threading.current_thread() is not threading.main_thread()
            or any(signal.getsignal(signum) is None for signum in stops)):
        yield  # not a thread that takes signals, or a handler Python could not put back
        return
    held: list[int] = []
    before = {signum: signal.signal(signum, lambda signum, _: held.append(signum))
              for signum in stops}
    try:
        yield
    finally:
        for signum, handler in before.items():
            signal.signal(signum, handler)
        if held:
            signal.raise_signal(held[0])  # to the handler it was meant for


def _check_interpreter() -> None:
    """Refuse at once a pool whose workers could not start: its interpreter is not executable.

    Spawning from such an interpreter fails inside multiprocessing (its resource tracker's
    pipe breaks, or the pool's callbacks swallow the failure and wait for ever).

    Raises:
        PermissionError: the interpreter workers are spawned with is not executable here.
    """
    executable = multiprocessing.spawn.get_executable()
    if isinstance(executable, bytes):
        executable = os.fsdecode(executable)
    if not os.access(executable, os.X_OK):
        raise PermissionError(errno.EACCES, "cannot start worker processes: this user may not "
                                            "execute their interpreter", executable)


def _quiet_relaunch() -> None:
    """Have multiprocessing relaunch a dead resource tracker without the stderr it would flood.

    Its resource tracker, killed mid-batch, is started again at the next semaphore; the new one
    is then told to forget semaphores it never saw and prints a ``KeyError`` traceback for
    each (the batch's result is right). Relaunched here, its stderr is /dev/null (the
    process inherits file descriptor 2 as it is at its spawn), and the relaunch is one note.
    """
    tracker = resource_tracker._resource_tracker
    if getattr(tracker.ensure_running, "quiet", False):
        return
    launch = tracker.ensure_running

    def ensure_running() -> None:
        if tracker._fd is None or tracker._check_alive():
            return launch()
        sys.stderr.flush()
        kept, null = os.dup(2), os.open(os.devnull, os.O_WRONLY)
        os.dup2(null, 2)  # for the new tracker, and the warning that it was relaunched
        try:
            launch()
        finally:
            os.dup2(kept, 2)
            os.close(kept)
            os.close(null)
        print("note: multiprocessing's resource tracker had died; a new one took its place",
              file=sys.stderr)
        return None

    ensure_running.quiet = True
    tracker.ensure_running = ensure_running


def cores() -> int:
    """The cores this process may use (its CPU affinity where the system tells it)."""
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:  # not on Linux
        return os.cpu_count() or 1


def share(workers: int, calls: int) -> int:
    """The processes each of ``calls`` may use: with fewer calls than workers, the idle split."""
    return workers // calls if 0 < calls < workers else 1


@dataclass
class _Call:
    future: cf.Future
    fn: Callable[..., Any]
    args: tuple
    kwargs: dict
    started: bool = False
    deaths: int = 0


class Pool(cf.Executor):
    """``workers`` spawned processes, each making one submitted call at a time.

    Args:
        workers: how many processes (at least 1).
        on_death: told the arguments of a call whose worker died, when the call is made again.
        initializer: what each worker calls once, when it starts (a module-level function).

    """

    def __init__(self, workers: int, *, on_death: Callable[[tuple], None] | None = None,
                 initializer: Callable[[], None] | None = None):
        if workers < 1:
            raise ValueError(f"a pool needs at least 1 worker, got {workers}")
        _check_interpreter()
        _quiet_relaunch()
        self._context = multiprocessing.get_context("spawn")
        self._initializer = initializer
        self._lock = threading.RLock()
        self._waiting: collections.deque[_Call] = collections.deque()
        self._pending: set[cf.Future] = set()
        self._before = set(multiprocessing.active_children())
        self._workers = [self._worker() for _ in range(workers)]
        self._free = list(self._workers)
        self._on_death = on_death
        self._closed = self._cancelled = False
        self._started: set[cf.ProcessPoolExecutor] = set()  # workers whose process answered
        self._hung: WorkerHung | None = None

    def _worker(self) -> cf.ProcessPoolExecutor:
        return cf.ProcessPoolExecutor(max_workers=1, mp_context=self._context,
                                      initializer=_start, initargs=(self._initializer,))

    def submit(self, fn: Callable[..., Any], /, *args: Any, **kwargs: Any) -> cf.Future:
        """Queue ``fn(*args, **kwargs)`` for the next free worker."""
        future: cf.Future = cf.Future()
        with self._lock:
            if self._hung is not None:
                raise self._hung
            if self._closed:
                raise RuntimeError("cannot submit to a pool that is shut down")
            self._waiting.append(_Call(future, fn, args, kwargs))
            self._pending.add(future)
            future.add_done_callback(self._pending.discard)
            self._hand_out()
        return future

    def _hand_out(self) -> None:
        """Give waiting calls to free workers (under the lock)."""
        while self._free and self._waiting:
            call = self._waiting.popleft()
            if not call.started and not call.future.set_running_or_notify_cancel():
                continue  # cancelled while it waited
            call.started = True
            worker = self._free.pop()
            with _stops_held():  # a worker's first call spawns its process
                if worker not in self._started:
                    self._watch(worker)
                inner = worker.submit(call.fn, *call.args, **call.kwargs)
            inner.add_done_callback(functools.partial(self._finished, worker, call))

    def _watch(self, worker: cf.ProcessPoolExecutor) -> None:
        """Have ``worker`` say it started before its first call; if it does not, it hangs."""
        ready = worker.submit(_alive)
        timer = threading.Timer(START_S, self._check_started, (worker, ready))
        timer.daemon = True
        ready.add_done_callback(lambda _: timer.cancel())
        ready.add_done_callback(lambda done: done.exception() is None
                                and self._started.add(worker))
        timer.start()

    def _check_started(self, worker: cf.ProcessPoolExecutor, ready: cf.Future) -> None:
        """``worker`` was given :data:`START_S`: unless it started, fail every call."""
        with self._lock:
            if ready.done() or worker not in self._workers or self._closed:
                return
            self._hung = WorkerHung(
                f"a worker process did not start within {START_S:.0f} s: its interpreter "
                f"hangs at start ({os.fsdecode(multiprocessing.spawn.get_executable())}; is a "
                f"sitecustomize or .pth file on its path waiting?)")
            for call in self._waiting:
                call.future.cancel()
            self._waiting.clear()
            for future in list(self._pending):
                if not future.done():
                    future.set_exception(self._hung)

    def _finished(self, worker: cf.ProcessPoolExecutor, call: _Call, inner: cf.Future) -> None:
        """A worker's call ended: pass its outcome on, or replace a dead worker and retry."""
        error = inner.exception() if not inner.cancelled() else cf.CancelledError()
        with self._lock:
            if call.future.done():  # failed already (a worker that hung): nothing to pass on
                return
            if isinstance(error, BrokenProcessPool):
                worker.shutdown(wait=False)
                self._workers.remove(worker)
                call.deaths += 1
                if self._cancelled:
                    call.future.set_exception(cf.CancelledError())
                    return
                worker = self._worker()
                self._workers.append(worker)
                if call.deaths == 1:
                    self._waiting.appendleft(call)
                    if self._on_death is not None:
                        self._on_death(call.args)
                else:
                    call.future.set_exception(WorkerDied(
                        "its worker died both times it was made (killed, or out of memory?)"))
            elif error is not None:
                call.future.set_exception(error)
            else:
                call.future.set_result(inner.result())
            self._free.append(worker)
            self._hand_out()

    def shutdown(self, wait: bool = True, *, cancel_futures: bool = False) -> None:
        """Finish (``wait``) or drop (``cancel_futures``) the calls, then stop the workers."""
        with self._lock:
            self._closed = True
            if cancel_futures:
                self._cancelled = True
                for call in self._waiting:
                    if not call.future.cancel():
                        call.future.set_exception(cf.CancelledError())
                self._waiting.clear()
            pending = list(self._pending)
        if wait:
            cf.wait(pending)
        with self._lock:
            workers = list(self._workers)
        for worker in workers:
            worker.shutdown(wait=wait, cancel_futures=cancel_futures)

    def stop(self) -> None:
        """Drop every call and terminate the workers now (their calls are lost whole)."""
        self.shutdown(wait=False, cancel_futures=True)
        workers = [p for p in multiprocessing.active_children() if p not in self._before]
        for worker in workers:
            worker.terminate()
        for worker in workers:
            worker.join(timeout=10)
            if worker.is_alive():
                worker.kill()
                worker.join()

    def __exit__(self, kind: type[BaseException] | None, *_: object) -> bool:
        if kind is None:
            self.shutdown(wait=True)
        else:  # Ctrl-C, SIGTERM, any error: stop the calls in flight
            self.stop()
        return False
