"""Frees the memory a trial group leaves behind.

A search builds and drops a batched env, its specs and rollouts for every trial group. Some of those objects
sit in reference cycles (TorchRL's specs hold bound methods of themselves), so only the cyclic garbage collector
frees them, and beside the many long-lived objects of torch and the compiled update its full collections come
rarely: over hundreds of groups (a Transform2Act-style or nLimb run, or a multirun's several runs in one
process) the resident memory kept growing. And glibc's malloc keeps pages it freed for reuse. So the run loop calls
:func:`release_free_memory` after each group, inside :func:`frozen_between_groups`, and the collector process
after each env it closes.
"""

from __future__ import annotations

import contextlib
import ctypes
import ctypes.util
import gc
import sys
from collections.abc import Iterator

__all__ = ["frozen_between_groups", "release_free_memory"]


def _find_malloc_trim():
    """glibc's ``malloc_trim``, or None where the C library has none (macOS, Windows, musl)."""
    if not sys.platform.startswith("linux"):
        return None
    try:
        libc = ctypes.CDLL(ctypes.util.find_library("c") or "libc.so.6")
    except OSError:
        return None
    trim = getattr(libc, "malloc_trim", None)
    if trim is not None:
        trim.argtypes, trim.restype = [ctypes.c_size_t], ctypes.c_int
    return trim


_MALLOC_TRIM = _find_malloc_trim()  # ctypes reaches it because neither Python nor torch exposes it


def release_free_memory() -> bool:
    """Collects the garbage in reference cycles, moves the objects still alive to the collector's permanent
    generation (``gc.freeze``), so that the next call scans only the objects made since, and hands the C heap's
    free pages back to the OS. Returns whether the heap could be trimmed (glibc's ``malloc_trim``).

    Examples:
        >>> with frozen_between_groups():
        ...     trimmed = release_free_memory()
        >>> trimmed in (True, False)
        True
    """
    gc.collect()
    gc.freeze()
    if _MALLOC_TRIM is None:
        return False
    _MALLOC_TRIM(0)
    return True


@contextlib.contextmanager
def frozen_between_groups() -> Iterator[None]:
    """Gives the objects that :func:`release_free_memory` froze inside back to the collector at exit, so that
    they are collected as usual once they become garbage. A process that does nothing else (the collector
    process) may call :func:`release_free_memory` without it."""
    try:
        yield
    finally:
        gc.unfreeze()
