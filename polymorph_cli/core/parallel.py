"""Work split into parts, one thread per processor: numpy's loops release the interpreter
lock, so elementwise work over large arrays runs on every core. Each part is computed as it
would be in one piece, so results are the same bits however many threads there are.
`ahead` makes the next of a sequence of large items (frames) while the caller uses one."""

from __future__ import annotations

import contextlib
import functools
import os
from collections.abc import Callable, Iterable, Iterator
from typing import TYPE_CHECKING, TypeVar, cast

if TYPE_CHECKING:
    from concurrent.futures import ThreadPoolExecutor

#: Work of at least this many elements (a 20k-vertex pair's frame: 0.5 million runs) is
#: split; below it threads cost more than they save.
PARALLEL_FROM = 1 << 18
#: Elementwise work over more elements than this goes piece by piece (see `in_parts`).
CHUNK = 1 << 16


@functools.cache
def pool() -> ThreadPoolExecutor:
    from concurrent.futures import ThreadPoolExecutor  # here: small jobs never need it (6 ms)

    return ThreadPoolExecutor(max_workers=workers())


@functools.cache
def _ahead_pool() -> ThreadPoolExecutor:
    """One thread apart from `pool`, whose threads the items' own work may need."""
    from concurrent.futures import ThreadPoolExecutor

    return ThreadPoolExecutor(max_workers=1)


# A forked child inherits the pools but not their threads: it would wait on them for ever.
if hasattr(os, "register_at_fork"):  # (not on Windows, which does not fork)
    os.register_at_fork(after_in_child=pool.cache_clear)
    os.register_at_fork(after_in_child=_ahead_pool.cache_clear)

Item = TypeVar("Item")
_END = object()


def ahead(items: Iterable[Item], size: int) -> Iterator[Item]:
    """`items` in order, each next one made in a thread apart from `pool` while the caller
    uses this one, when an item is work of PARALLEL_FROM elements (`size`) or more (a frame
    is then made while the one before is written); the same items, made one at a time. Not
    nested: the thread is one."""
    it = iter(items)
    if size < PARALLEL_FROM:
        yield from it
        return
    with held_back():  # (assigned inside: an interrupt as it ends must not lose the future)
        coming = _ahead_pool().submit(next, it, _END)
    try:
        while (item := coming.result()) is not _END:
            with held_back():
                coming = _ahead_pool().submit(next, it, _END)
            yield cast(Item, item)
    finally:
        coming.cancel()
        if not coming.cancelled():  # under way: let it finish before `items` is dropped
            try:
                coming.result()
            except BaseException:  # noqa: BLE001 - the caller's own error is the one to see
                pass


def workers() -> int:
    """Processors this process may run on (not the machine's count), at most four."""
    try:
        usable = len(os.sched_getaffinity(0))
    except (AttributeError, OSError):  # no affinity on this platform
        usable = os.cpu_count() or 1
    return max(1, min(4, usable))


def in_parts(work: Callable[[int, int], None], items: int, size: int, chunk: int | None = None) -> None:
    """work(lo, hi) over items [0, items) in even parts, one per thread when the whole job
    has PARALLEL_FROM elements (`size`) or more, else in one piece. With `chunk`, each part
    is worked piece by piece, at multiples of `chunk` (the same pieces however many
    threads), so that the temporaries of elementwise work stay in the processor's cache."""
    if chunk is not None and items > chunk:
        pieces = [*range(0, items, chunk), items]

        def by_pieces(lo: int, hi: int) -> None:  # pieces lo to hi
            for a, b in zip(pieces[lo:hi], pieces[lo + 1:hi + 1], strict=True):
                work(a, b)

        in_parts(by_pieces, len(pieces) - 1, size)
        return
    parts = workers() if size >= PARALLEL_FROM else 1
    if parts == 1 or items < 2 * parts:
        work(0, items)
        return
    cuts = [items * k // parts for k in range(parts + 1)]
    for done in _submitted(work, cuts):
        done.result()


def _submitted(work: Callable[[int, int], None], cuts: list[int]) -> list:
    """The parts handed to the pool (see `held_back`)."""
    parts = []
    with held_back():
        for lo, hi in zip(cuts[:-1], cuts[1:], strict=True):
            parts.append(pool().submit(work, lo, hi))
    return parts


@contextlib.contextmanager
def held_back() -> Iterator[None]:
    """Ctrl-C held back while work is submitted: a pool starts its threads on the first
    submit, and an interrupt between a thread's start and its registration left a thread
    no exit would ever stop (the process hung at exit)."""
    import signal

    masks = hasattr(signal, "pthread_sigmask")  # (not on Windows)
    held = signal.pthread_sigmask(signal.SIG_BLOCK, {signal.SIGINT}) if masks else None
    try:
        yield
    finally:
        if held is not None:
            signal.pthread_sigmask(signal.SIG_SETMASK, held)
