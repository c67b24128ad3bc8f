"""`ecode.heap`: the memory a trial group leaves goes back to the OS, and what it froze is thawed at the end."""

import gc
import sys
import weakref

import pytest

from ecode import heap


def _resident_mb() -> float:
    with open("/proc/self/statm") as statm:
        return int(statm.read().split()[1]) * 4096 / 2**20


class _Node:
    def __init__(self):
        self.me = self  # a reference cycle: only the cyclic collector frees it
        self.payload = bytearray(10_000_000)


def test_garbage_in_reference_cycles_is_freed_and_the_survivors_are_thawed_at_exit():
    gc.disable()  # no automatic collection may free the cycle first
    try:
        with heap.frozen_between_groups():
            dropped, kept = _Node(), _Node()
            gone = weakref.ref(dropped)
            del dropped
            assert gone() is not None
            heap.release_free_memory()
            assert gone() is None
            assert gc.get_freeze_count() > 0  # the survivors, ``kept`` among them, are not scanned again
        assert gc.get_freeze_count() == 0
        assert kept.payload
    finally:
        gc.enable()


@pytest.mark.skipif(heap._MALLOC_TRIM is None, reason="needs glibc's malloc_trim (Linux)")
def test_free_pages_left_by_many_small_allocations_go_back_to_the_os():
    # Many small blocks come from the heap (not mmap); freeing all but every 64th leaves the heap's pages free
    # but held by malloc, so only a trim gives them back.
    blocks = [bytearray(1000) for _ in range(400_000)]
    kept = blocks[::64]
    del blocks
    before = _resident_mb()
    with heap.frozen_between_groups():
        assert heap.release_free_memory() is True
    after = _resident_mb()
    assert before - after > 100, (before, after)
    assert len(kept) == 6250


def test_without_malloc_trim_the_garbage_is_still_collected(monkeypatch):
    monkeypatch.setattr(heap, "_MALLOC_TRIM", None)
    with heap.frozen_between_groups():
        node = _Node()
        gone = weakref.ref(node)
        del node
        assert heap.release_free_memory() is False
    assert gone() is None


def test_malloc_trim_is_found_with_glibc_and_not_elsewhere():
    import platform

    if sys.platform.startswith("linux") and platform.libc_ver()[0] == "glibc":
        assert heap._MALLOC_TRIM is not None
    elif not sys.platform.startswith("linux"):
        assert heap._find_malloc_trim() is None
