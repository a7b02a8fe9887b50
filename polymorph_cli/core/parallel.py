"""Work split into parts, one thread per processor: numpy's loops release the interpreter
lock, so elementwise work over large arrays runs on every core. Each part is computed as it
would be in one piece, so results are the same bits however many threads there are."""

from __future__ import annotations

import functools
import os
from collections.abc import Callable
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from concurrent.futures import ThreadPoolExecutor

#: Work of at least this many elements (a 20k-vertex pair's frame: 0.5 million runs) is
#: split; below it threads cost more than they save.
PARALLEL_FROM = 1 << 18


@functools.cache
def pool() -> ThreadPoolExecutor:
    from concurrent.futures import ThreadPoolExecutor  # here: small jobs never need it (6 ms)

    return ThreadPoolExecutor(max_workers=workers())


# A forked child inherits the pool but not its threads: it would wait on them for ever.
if hasattr(os, "register_at_fork"):  # (not on Windows, which does not fork)
    os.register_at_fork(after_in_child=pool.cache_clear)


def workers() -> int:
    """Processors this process may run on (not the machine's count), at most four."""
    try:
        usable = len(os.sched_getaffinity(0))
    except (AttributeError, OSError):  # no affinity on this platform
        usable = os.cpu_count() or 1
    return max(1, min(4, usable))


def in_parts(work: Callable[[int, int], None], items: int, size: int) -> None:
    """work(lo, hi) over items [0, items) in even parts, one per thread when the whole job
    has PARALLEL_FROM elements (`size`) or more, else in one piece."""
    parts = workers() if size >= PARALLEL_FROM else 1
    if parts == 1 or items < 2 * parts:
        work(0, items)
        return
    cuts = [items * k // parts for k in range(parts + 1)]
    for done in _submitted(work, cuts):
        done.result()


def _submitted(work: Callable[[int, int], None], cuts: list[int]) -> list:
    """The parts handed to the pool with Ctrl-C held back: the pool starts its threads on
    the first submit, and an interrupt between a thread's start and its registration left
    a thread no exit would ever stop (the process hung at exit)."""
    import signal

    masks = hasattr(signal, "pthread_sigmask")  # (not on Windows)
    held = signal.pthread_sigmask(signal.SIG_BLOCK, {signal.SIGINT}) if masks else None
    try:
        return [pool().submit(work, lo, hi) for lo, hi in zip(cuts[:-1], cuts[1:], strict=True)]
    finally:
        if held is not None:
            signal.pthread_sigmask(signal.SIG_SETMASK, held)
