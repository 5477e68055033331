"""PyBullet, imported once without the build-time banner it prints on standard error."""

import ctypes
import os
import sys


def _import_quietly():
    """Import pybullet with file descriptor 2 pointed at /dev/null (C's buffers flushed)."""
    sys.stderr.flush()
    saved = os.dup(2)
    devnull = os.open(os.devnull, os.O_WRONLY)
    os.dup2(devnull, 2)
    try:
        import pybullet

        ctypes.CDLL(None).fflush(None)
    finally:
        os.dup2(saved, 2)
        os.close(saved)
        os.close(devnull)
    return pybullet


pybullet = _import_quietly()
