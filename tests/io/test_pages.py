"""rigid.io._pages.small_pages: a large fresh array is advised off transparent huge pages (the
mapping that holds it carries Linux's ``nh`` flag), a small or non-contiguous one is left as it
is, and the values written afterwards are unaffected."""

from __future__ import annotations

import os
import sys

import numpy as np
import pytest

from rigid.io._pages import small_pages


def _vm_flags(address: int) -> set[str]:
    """The VmFlags of the mapping of this process that holds ``address`` (Linux's smaps)."""
    flags: set[str] = set()
    inside = False
    with open("/proc/self/smaps") as fh:
        for line in fh:
            head = line.split()[0]
            if "-" in head and not head.endswith(":"):
                lo, hi = (int(x, 16) for x in head.split("-"))
                inside = lo <= address < hi
            elif inside and line.startswith("VmFlags:"):
                flags = set(line.split()[1:])
                break
    return flags


_THP = "/sys/kernel/mm/transparent_hugepage/enabled"


@pytest.mark.skipif(not sys.platform.startswith("linux") or not os.path.exists(_THP),
                    reason="madvise, smaps and transparent huge pages are Linux's")
def test_a_large_array_is_off_huge_pages_and_keeps_its_values():
    a = small_pages(np.empty(3_000_000))  # 24 MB: numpy would advise huge pages
    inner = a.ctypes.data + a.nbytes // 2
    assert "nh" in _vm_flags(inner) and "hg" not in _vm_flags(inner)
    a[:] = np.arange(a.size) * 0.5
    np.testing.assert_array_equal(a[::100_000], np.arange(0, a.size, 100_000) * 0.5)


@pytest.mark.skipif(not sys.platform.startswith("linux") or not os.path.exists(_THP),
                    reason="madvise, smaps and transparent huge pages are Linux's")
def test_numpy_alone_advises_huge_pages_so_the_advice_is_what_changes_it():
    """The control: without small_pages, numpy's own advice stands (where the kernel lets
    programs ask for huge pages at all), so the test above does not pass by default."""
    b = np.empty(3_000_000)
    flags = _vm_flags(b.ctypes.data + b.nbytes // 2)
    with open(_THP) as fh:
        mode = fh.read()
    if "[never]" in mode:
        pytest.skip("transparent huge pages are off on this machine")
    assert "nh" not in flags


def test_small_and_strided_arrays_are_returned_untouched():
    small = np.empty(1000)
    assert small_pages(small) is small
    big = np.empty((2000, 1000))
    view = big[:, ::2]
    assert small_pages(view) is view and not view.flags.c_contiguous
