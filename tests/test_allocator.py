"""The training processes' heap setting: freed large buffers stay mapped instead of faulting in again."""

import platform
import subprocess
import sys

import pytest

from baselines.agent.allocator import apply_malloc

# Allocate, touch and free a 40 MB buffer (above glibc's largest mmap threshold, as some of XLA's temporaries of
# a push_cpu gradient step are) ten times; print the minor page faults of the last nine.
_PROGRAM = """
import resource, sys
import numpy as np
from baselines.agent.allocator import apply_malloc
applied = apply_malloc(sys.argv[1])
def touch():
    buffer = np.empty(40 * 2**20, dtype=np.uint8)
    buffer[::4096] = 1
touch()
before = resource.getrusage(resource.RUSAGE_SELF).ru_minflt
for _ in range(9):
    touch()
print(applied, resource.getrusage(resource.RUSAGE_SELF).ru_minflt - before)
"""


def _page_faults(choice: str) -> tuple[str, int]:
    result = subprocess.run([sys.executable, "-c", _PROGRAM, choice], capture_output=True, text=True, check=True)
    applied, faults = result.stdout.split()
    return applied, int(faults)


@pytest.mark.skipif(platform.libc_ver()[0] != "glibc", reason="mallopt's settings are glibc's")
def test_reuse_keeps_a_freed_40_mb_buffer_mapped():
    applied, default_faults = _page_faults("default")
    # glibc maps each buffer afresh: at least one fault per 2 MiB (huge) page of each, one per 4 KiB without.
    assert applied == "False" and default_faults >= 9 * 20
    applied, reuse_faults = _page_faults("reuse")
    assert applied == "True" and reuse_faults * 10 < default_faults


def test_an_unknown_setting_is_refused():
    with pytest.raises(ValueError, match="malloc must be one of .*, got 'jemalloc'"):
        apply_malloc("jemalloc")
