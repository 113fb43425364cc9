"""The C heap of a process that ticks: freed memory is kept for the next tick.

ROS-free (the live node and ``importance bench`` use it, like :mod:`importance_node.collector`).

Every tick allocates and frees the same large blocks: the decoded sweep (64 x 1024 points,
1.5-3 MB), its columns and masks, the estimator's per-tick arrays and tensors (hundreds of
kB each). With glibc's default policy each block above its mmap threshold (128 kB, raised
only by frees of mapped blocks) is an ``mmap`` and ``munmap``, and ``free`` gives the heap's
top back to the kernel once more than twice that is free: the next tick then faults every
page of those blocks in again. Measured on the estimator alone (64 objects, 120k points):
1,000-1,700 minor page faults per step, about 3 ms of a 10 ms step.

:func:`hold_heap` fixes both thresholds high (:data:`MMAP_THRESHOLD`,
:data:`TRIM_THRESHOLD`; a fixed mmap threshold also stops glibc from moving it), so after
the first ticks a tick reuses pages that are already mapped and faults almost none in. The
cost is that memory freed after a peak stays with the process up to
:data:`TRIM_THRESHOLD` beyond what it uses; blocks above :data:`MMAP_THRESHOLD` are still
mapped and returned one by one. :func:`thread_page_faults` counts the calling thread's
minor faults, so a node can show per tick that the policy holds.
"""

from __future__ import annotations

import ctypes
import ctypes.util
import functools
import resource
import sys
from dataclasses import dataclass

MMAP_THRESHOLD = 32 * 1024 * 1024  # [B] glibc's largest accepted value on 64-bit
TRIM_THRESHOLD = 256 * 1024 * 1024  # [B] free memory at the heap's top kept mapped
# mallopt parameters (glibc's malloc.h)
_M_TRIM_THRESHOLD = -1
_M_MMAP_THRESHOLD = -3


@dataclass(frozen=True)
class HeapPolicy:
    """What :func:`hold_heap` did: applied or not, in words for logs and /diagnostics."""

    applied: bool
    text: str


@functools.cache
def libc() -> ctypes.CDLL | None:
    """The process' C library (``errno`` kept for ``ctypes.get_errno``), None if not found."""
    try:
        return ctypes.CDLL(ctypes.util.find_library("c") or "libc.so.6", use_errno=True)
    except OSError:
        return None


def hold_heap(
    mmap_threshold: int = MMAP_THRESHOLD, trim_threshold: int = TRIM_THRESHOLD
) -> HeapPolicy:
    """Keep freed heap memory mapped for reuse (glibc ``mallopt``); idempotent.

    Elsewhere (musl, macOS, Windows) nothing changes and the policy says why.
    """
    if not sys.platform.startswith("linux"):
        return HeapPolicy(False, f"default allocator kept: not Linux ({sys.platform})")
    mallopt = getattr(libc(), "mallopt", None)
    if mallopt is None:
        return HeapPolicy(False, "default allocator kept: the C library has no mallopt")
    ok = mallopt(_M_MMAP_THRESHOLD, mmap_threshold) == 1
    ok = mallopt(_M_TRIM_THRESHOLD, trim_threshold) == 1 and ok
    if not ok:
        return HeapPolicy(False, "default allocator kept: mallopt refused the thresholds")
    mib = 1024 * 1024
    return HeapPolicy(
        True,
        f"freed memory kept: mmap threshold {mmap_threshold // mib} MiB, "
        f"trim threshold {trim_threshold // mib} MiB",
    )


def thread_page_faults() -> int:
    """Minor page faults of the calling thread so far (process-wide where the OS has no
    per-thread count)."""
    who = getattr(resource, "RUSAGE_THREAD", resource.RUSAGE_SELF)
    return int(resource.getrusage(who).ru_minflt)
