"""The C heap of a training process: freed memory stays mapped for the next gradient step.

XLA's CPU runtime (the sbx backend) allocates the temporaries of each jitted gradient step in buffers above
the largest threshold (32 MB) below which glibc's ``malloc`` keeps freed memory for reuse, and glibc maps
them fresh with ``mmap`` at every step and unmaps them on free, so that the kernel faults every page in again
at every gradient step and a large share of a training's CPU time goes to the kernel.

:func:`reuse_freed_memory` sets ``mallopt(M_MMAP_MAX, 0)`` (every allocation from the heap) and the largest
``M_TRIM_THRESHOLD`` (freed memory is not handed back to the kernel), so the buffers' pages stay mapped from
one step to the next, at the cost of a somewhat larger resident memory. It changes no result: the trained
parameters are the same to the bit. ``benchmarks/train_throughput.py --malloc reuse,default`` compares the
two settings (measurements: ``docs/speed_history.md``, Training). ``ppb train`` calls it
unless ``--malloc default``; other launchers (rl-zoo3) get the same from the environment,
``MALLOC_MMAP_MAX_=0 MALLOC_TRIM_THRESHOLD_=2147483647``.
"""

from __future__ import annotations

import ctypes
import platform

#: Choices of ``ppb train --malloc``: ``reuse`` (:func:`reuse_freed_memory`) or glibc's ``default``.
MALLOC_CHOICES = ("reuse", "default")
# mallopt's parameter numbers, from glibc's malloc.h.
_M_TRIM_THRESHOLD, _M_MMAP_MAX = -1, -4
_LARGEST_INT = 2**31 - 1


def reuse_freed_memory() -> bool:
    """Keep freed heap memory mapped in this process (see the module docstring); applies to allocations made
    from now on. Returns ``False``, changing nothing, where the C library is not glibc."""
    if platform.libc_ver()[0] != "glibc":
        return False
    mallopt = ctypes.CDLL(None).mallopt
    mallopt.argtypes, mallopt.restype = [ctypes.c_int, ctypes.c_int], ctypes.c_int
    if not (mallopt(_M_MMAP_MAX, 0) and mallopt(_M_TRIM_THRESHOLD, _LARGEST_INT)):
        raise RuntimeError("glibc's mallopt refused the heap settings")
    return True


def apply_malloc(choice: str) -> bool:
    """Apply a :data:`MALLOC_CHOICES` entry; whether anything changed. ``ValueError`` for another value."""
    if choice not in MALLOC_CHOICES:
        raise ValueError(f"malloc must be one of {', '.join(MALLOC_CHOICES)}, got {choice!r}")
    return choice == "reuse" and reuse_freed_memory()
