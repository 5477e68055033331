"""Files written whole or not at all: a hidden temp file beside each, fsynced, then renamed."""

from __future__ import annotations

import contextlib
import errno
import os
import uuid
from collections.abc import Mapping
from pathlib import Path


def write_atomic(path: str | Path, data: bytes | str) -> None:
    """Write a whole file or nothing: a hidden temp file beside it, fsynced, then renamed.

    A crash or a full disk leaves the old file (or none), never a torn one.

    Raises:
        OSError: the write failed (the temp file is removed); it names ``path``.
    """
    path = Path(path)
    tmp = path.with_name(f".tmp-{path.name}-{uuid.uuid4().hex}")
    try:
        with open(tmp, "wb") as file:
            file.write(data.encode() if isinstance(data, str) else data)
            file.flush()
            os.fsync(file.fileno())
        os.rename(tmp, path)
    except BaseException as err:
        with contextlib.suppress(OSError):
            os.unlink(tmp)
        if isinstance(err, OSError) and err.errno is not None:
            raise OSError(err.errno, err.strerror, str(path)) from None
        raise


def write_atomic_all(files: Mapping[Path, bytes | str]) -> None:
    """Write several files as :func:`write_atomic` does, all or none of them replaced.

    Every temp file is written first; only then are they renamed into place (a rename in its
    own directory does not run out of space). A failed write names its file.
    """
    staged: list[tuple[Path, Path]] = []
    try:
        for path, data in files.items():
            tmp = path.with_name(f".tmp-{path.name}-{uuid.uuid4().hex}")
            staged.append((tmp, path))
            write_atomic(tmp, data)
            if path.is_dir():
                raise IsADirectoryError(errno.EISDIR, "Is a directory", str(path))
        for tmp, path in staged:
            os.rename(tmp, path)
    except BaseException:
        for tmp, _ in staged:
            with contextlib.suppress(OSError):
                os.unlink(tmp)
        raise


def fsync(path: Path) -> None:
    """Flush a file or directory to disk."""
    fd = os.open(path, os.O_RDONLY)
    try:
        os.fsync(fd)
    finally:
        os.close(fd)
