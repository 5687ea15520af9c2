"""Freed memory kept in the process for the next crossing (glibc only; elsewhere a no-op).

Every crossing allocates its state history, tyre forces and road samples (a few MB for a
100 m approach) and frees them when it is done. With glibc's defaults such blocks go back to
the system when freed (blocks above the mmap threshold, and the heap trimmed once more than
twice the last such block is free at its top), so the next crossing faults every page in
again and the kernel zeroes it: on a class A crossing that was 43 % of the time
(docs/PERFORMANCE.md, "Engine"). :func:`retain_freed_memory` raises both thresholds, so
freed blocks stay in the heap and are reused; the process keeps its peak heap (up to
``trim`` bytes free) instead of returning it between crossings.

It is a setting of the whole process, so it is made only by processes that do nothing but
run crossings (the workers of a campaign's local pool, :mod:`assess.studies.runner`, and the
engine benchmark), not on import: set in a process that also ran the assessment node, the
node's back-pressure test lost frames (not yet understood), so the node keeps glibc's
defaults.
"""

from __future__ import annotations

import ctypes
import sys

__all__ = ["retain_freed_memory"]

_M_TRIM_THRESHOLD = -1  # glibc malloc.h
_M_MMAP_THRESHOLD = -3
_done = False


def retain_freed_memory(trim: int = 256 << 20, mmap: int = 32 << 20) -> bool:
    """Keep up to ``trim`` bytes of freed heap, and serve blocks up to ``mmap`` bytes (32 MB
    is glibc's largest) from the heap. Returns whether the settings took effect (False off
    Linux or without glibc). Idempotent."""
    global _done
    if _done:
        return True
    if not sys.platform.startswith("linux"):
        return False
    try:
        mallopt = ctypes.CDLL(None).mallopt
    except (OSError, AttributeError):
        return False
    mallopt.argtypes = (ctypes.c_int, ctypes.c_int)
    mallopt.restype = ctypes.c_int
    _done = bool(mallopt(_M_MMAP_THRESHOLD, mmap)) and bool(mallopt(_M_TRIM_THRESHOLD, trim))
    return _done
