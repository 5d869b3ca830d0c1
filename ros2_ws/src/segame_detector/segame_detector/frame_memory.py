"""The process's allocator keeps the memory of a frame's arrays for the next frame.

Each frame makes some thirty arrays of the frame's size (3.7 MB each at 1280x720 in float32: the warped model, the
range residual, the thresholds, the labels) and frees them. glibc's malloc serves such sizes by mmap, or trims them
off the top of its heap once freed, so every frame's arrays are new pages that fault in on first touch: on the
shared 2-core machine that was two thirds of the per-pixel stages' process time (the foreground stage 17 ms against
6 ms with the memory kept, segame_scenegen training clip 0, docs/detector.md "Bounded cost"). Raising the mmap and
trim thresholds keeps the freed memory in the heap, so the next frame's arrays reuse pages already mapped; the
process holds its peak of a frame's arrays (tens of MB) instead of returning them.

Only glibc has mallopt; elsewhere (musl, macOS) this does nothing and the detector runs as before, only slower.

Python's cyclic garbage collector is the other cost no frame asked for: a full collection walks every object the
process holds, most of them made by its imports (numpy, OpenCV's bindings, the ROS client) and alive as long as
the process. In bench_detcost's clips one such collection took a frame 28-40 ms of its 200 ms (docs/detector.md
"Bounded cost"). Freezing the objects alive when the detector starts (gc.freeze) leaves them out of every later
collection; they are still freed by their reference counts, only a cycle among them would never be collected.
"""

from __future__ import annotations

import ctypes
import ctypes.util
import functools
import gc

M_TRIM_THRESHOLD = -1  # glibc's malloc.h
M_MMAP_THRESHOLD = -3
# [bytes] glibc's largest mmap threshold on 64-bit (DEFAULT_MMAP_THRESHOLD_MAX): a frame's arrays of up to 32 MB
# (a 4K frame's float32 is 33 MB) come from the heap
MMAP_THRESHOLD = 32 * 1024 * 1024
TRIM_THRESHOLD = 512 * 1024 * 1024  # [bytes] free memory the heap keeps at its top before giving it back


@functools.cache
def keep_frame_memory() -> bool:
    """Sets the thresholds once per process; True where the allocator took them (glibc)."""
    name = ctypes.util.find_library("c")
    if name is None:
        return False
    try:
        libc = ctypes.CDLL(name)
        mallopt = libc.mallopt
    except (OSError, AttributeError):
        return False
    mallopt.argtypes, mallopt.restype = [ctypes.c_int, ctypes.c_int], ctypes.c_int
    return bool(mallopt(M_MMAP_THRESHOLD, MMAP_THRESHOLD)) and bool(mallopt(M_TRIM_THRESHOLD, TRIM_THRESHOLD))


@functools.cache
def freeze_startup_objects() -> int:
    """Once per process: the objects alive now are left out of the cyclic collector's walks; how many."""
    gc.freeze()
    return gc.get_freeze_count()
