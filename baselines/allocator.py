"""The C heap of a training process: freed memory stays mapped for the next gradient step.

XLA's CPU runtime (the sbx backend) allocates the temporaries of each jitted gradient step in large buffers
above the largest threshold (32 MB) below which glibc's ``malloc`` keeps freed memory for reuse (raising the
threshold to those 32 MB did not help, measured), and glibc maps them fresh with ``mmap`` at every step and
unmaps them on free, so the kernel faults every page in again. Measured in a running PandaPush-v0
``push_cpu`` sbx training on one thread: 13,000 page faults per gradient step, about one ``mmap`` and one
``munmap`` each, and a quarter of the process's CPU time in the kernel (``perf record -e page-faults``:
inside XLA's compiled code).

:func:`reuse_freed_memory` sets ``mallopt(M_MMAP_MAX, 0)`` (every allocation from the heap) and the largest
``M_TRIM_THRESHOLD`` (freed memory is not handed back to the kernel), so the buffer's pages stay mapped from
one step to the next. Measured side by side (``benchmarks/train_throughput.py --malloc reuse,default``, quiet
machine, one thread): ``push_cpu`` sbx 30.0 against 20.5 env steps/s, sb3 14.3 against 11.9; ``small`` and
``paper`` unchanged. In two runs of the same benchmark under ``perf stat``: page faults 0.25M against 3.5M,
peak resident memory 1.11 against 0.98 GB. The trained parameters are the same to the bit. ``ppb train`` calls it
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
