"""Keeping freed memory for the next frame.

A frame allocates tens of megabytes of short-lived arrays (fragment
streams, interpolated varyings, shaded colours). glibc's malloc serves large
blocks with ``mmap`` and returns freed ones to the kernel, so every frame
page-faults all of them in again: on the transparent cube (373,000
fragments) that was 7,700 faults and 9 ms of a 40 ms frame, spent in the
kernel zeroing pages. :func:`keep_freed_memory` raises malloc's mmap and trim
thresholds so freed blocks stay in the process and the next frame reuses
them; the process keeps its peak heap instead of shrinking after each frame
(bounded by the A-buffer cap, ``transparency.ABUFFER_CAP``).

It is called once when ``softrender.pipeline.draw`` is imported. It changes the
whole process's allocator settings, which is the point for a renderer; set
``SOFTRENDER_KEEP_MEMORY=0`` to leave malloc as it is. Where the C library
is not glibc (no ``mallopt``) it does nothing.
"""

from __future__ import annotations

import ctypes
import ctypes.util
import os

M_TRIM_THRESHOLD, M_MMAP_THRESHOLD = -1, -3
THRESHOLD = 1 << 30  # bytes: blocks below this come from the heap and are kept when freed


def keep_freed_memory(threshold: int = THRESHOLD) -> bool:
    """Set glibc's mmap and trim thresholds to ``threshold``; whether it took effect."""
    if os.environ.get("SOFTRENDER_KEEP_MEMORY", "1") == "0":
        return False
    try:
        libc = ctypes.CDLL(ctypes.util.find_library("c") or "libc.so.6")
        mallopt = libc.mallopt
    except (OSError, AttributeError):
        return False
    mallopt.argtypes, mallopt.restype = (ctypes.c_int, ctypes.c_int), ctypes.c_int
    return bool(mallopt(M_MMAP_THRESHOLD, threshold)) and bool(mallopt(M_TRIM_THRESHOLD, threshold))
