"""Keeping the memory a process frees, for the next array to reuse.

rio3d's stages make and drop large arrays all the time (volumes, patches, index arrays of
millions of voxels). glibc's allocator serves every block over 128 KiB to 32 MiB by a fresh
``mmap`` and hands it back to the kernel when freed, so each such array is paid for again
with page faults the first time it is written. On a bare machine that costs little. On a
virtual machine whose kernel reports freed pages back to its host (memory ballooning with
free page reporting, common on cloud machines and CI runners), a page touched for the
first time after that costs a fault on the host too: on the development machine of
docs/benchmarks.md, filling a new 100 MB array took 1.2 s against 0.02 s for one already
touched, and a re-localization pair spent seconds on it.

:func:`keep_freed_memory` asks glibc (``mallopt``) to serve large blocks from the heap and
to keep what is freed there, so that later arrays reuse pages already faulted in. Nothing
computed changes: only where the allocator finds its memory. The cost is that a process
keeps its peak memory until it exits (which the benchmark's and the generator's worker
processes do when their jobs are done). ``RIO3D_KEEP_MEMORY=0`` turns it off; on other C
libraries and platforms it does nothing.
"""

from __future__ import annotations

import ctypes
import os
import sys

KEEP_MEMORY_ENV = "RIO3D_KEEP_MEMORY"
"""Set to ``0`` to leave the allocator's settings alone."""

_M_TRIM_THRESHOLD, _M_TOP_PAD, _M_MMAP_MAX = -1, -2, -4  # glibc's mallopt parameters
_TRIM_THRESHOLD = 2**31 - 1  # the largest an int holds: freed memory is not given back
_TOP_PAD = 64 << 20  # the heap grows 64 MiB at a time, not a page at a time

_applied: bool | None = None


def keep_freed_memory() -> bool:
    """Make glibc keep freed memory in the process (see the module docstring); returns
    whether the settings are in force. Called once per process by the ``rio3d`` command
    and by each worker process of :mod:`rio3d.utils.parallel`; calling it again does
    nothing more."""
    global _applied
    if _applied is not None:
        return _applied
    _applied = False
    if os.environ.get(KEEP_MEMORY_ENV, "1").strip() == "0" or not sys.platform.startswith(
            "linux"):
        return False
    try:
        libc = ctypes.CDLL("libc.so.6")
        mallopt = libc.mallopt
    except (OSError, AttributeError):  # not glibc
        return False
    mallopt.argtypes, mallopt.restype = [ctypes.c_int, ctypes.c_int], ctypes.c_int
    # mallopt returns 1 on success
    _applied = bool(mallopt(_M_MMAP_MAX, 0) and mallopt(_M_TRIM_THRESHOLD, _TRIM_THRESHOLD)
                    and mallopt(_M_TOP_PAD, _TOP_PAD))
    return _applied
