"""Stage 5 (paper §5.4): sum each path's vectors from the centroid."""

from __future__ import annotations

from collections.abc import Iterator

import numpy as np

from ..types import FloatArray
from .interpolate import Interpolator
from .parallel import in_parts

#: Evenly spaced frames advance each vector's turn by one complex multiplication; every
#: this many frames the turn is recomputed directly so round-off cannot build up (32 steps
#: drift by about 1e-14 of a vector's length).
REANCHOR = 32


#: Evenly spaced frames are summed this many at a time, block by block: a block's runs are
#: read from memory once for all of them (the sums are bound by memory, not arithmetic: 21
#: frames of a 20k pair, 670k runs, 81 ms one at a time, 60 ms eight at a time). Each frame
#: is the same bits however many are summed together.
BATCH = 8


def reconstruct(interpolator: Interpolator, t: float) -> FloatArray:
    """(M, 2) polygon at time t: the centroid plus the sum of each path's vectors."""
    return _frame(interpolator, t, _sum_paths(interpolator, [t])[0])


def reconstruct_even(interpolator: Interpolator, t0: float, dt: float, count: int) -> Iterator[FloatArray]:
    """Polygons at t0, t0 + dt, ...: the same as `reconstruct`, about six times cheaper per
    frame, since exp(i (t + dt) w) = exp(i t w) * exp(i dt w) needs no cos or sin."""
    omega = interpolator.grouped[2]
    step = _turn(omega, dt)
    turned = step
    k = 0
    while k < count:
        anchored = k % REANCHOR == 0
        if anchored:
            t = t0 + k * dt
            # frames from t = dt on (the usual case) start from the step: the same bits
            turned = step.copy() if t == dt else _turn(omega, t)
        end = min(count, k + BATCH, (k // REANCHOR + 1) * REANCHOR)
        times = [t0 + j * dt for j in range(k, end)]
        sums = _sum_paths(interpolator, times, turned, step, advance_first=not anchored)
        for t, z in zip(times, sums, strict=True):
            yield _frame(interpolator, t, z)
        k = end


# Frames of at least parallel.PARALLEL_FROM runs (a ring of about 10k vertices) are made by
# one thread per processor (at most four): the turns elementwise, the sums block by block
# (Interpolator.grouped), each block of whole paths, so every path's sum is made as in one
# piece and every block's elementwise work over the same runs: the same bits however many
# threads (checked on the 20k and 200k pairs with 1 to 4). On two, a 200k-vertex frame
# (5.7 million runs) takes half the time.


def _turn(omega: FloatArray, t: float) -> np.ndarray:
    """exp(i t omega), from a real cos and sin (half the time of numpy's complex exp)."""
    turned = np.empty(omega.shape, dtype=np.complex128)

    def part(lo: int, hi: int) -> None:
        _turn_into(turned[lo:hi], omega[lo:hi], t)

    in_parts(part, len(omega), len(omega))
    return turned


def _turn_into(out: np.ndarray, omega: FloatArray, t: float) -> None:
    angle = t * omega
    out.real = np.cos(angle)
    out.imag = np.sin(angle)


def _sum_paths(it: Interpolator, times: list[float], turned: np.ndarray | None = None,
               advance: np.ndarray | None = None, advance_first: bool = True) -> np.ndarray:
    """(F, M) complex, each path's runs of (A + t (B - A)) turned summed (see
    Interpolator.grouped) at each of `times`: turned by `turned`, further by `advance` in
    place before each time if given (not before the first unless `advance_first`); without
    `turned`, by exp(i t omega) made block by block. Block by block, all times at once, so
    each block's runs are read from memory once and its terms stay in the processor's cache."""
    a, d, omega, first, blocks = it.grouped
    sums = np.empty((len(times), len(first)), dtype=np.complex128)

    def part(b0: int, b1: int) -> None:  # blocks b0 to b1
        bounds = blocks[b0:b1 + 1].tolist()
        runs_at = [int(first[p]) if p < len(first) else len(a) for p in bounds]
        widest = max(hi - lo for lo, hi in zip(runs_at[:-1], runs_at[1:], strict=True))
        terms = np.empty(widest, dtype=np.complex128)
        own = np.empty(widest, dtype=np.complex128) if turned is None else None
        for p0, p1, lo, hi in zip(bounds[:-1], bounds[1:], runs_at[:-1], runs_at[1:], strict=True):
            runs = slice(lo, hi)
            starts = first[p0:p1] - lo
            for k, t in enumerate(times):
                if own is not None:
                    turn = own[:hi - lo]
                    _turn_into(turn, omega[runs], t)
                else:
                    turn = turned[runs]  # type: ignore[index]
                    if advance is not None and (k or advance_first):
                        np.multiply(turn, advance[runs], out=turn)
                out = terms[:hi - lo]
                np.multiply(d[runs], t, out=out)
                out += a[runs]
                out *= turn
                sums[k, p0:p1] = np.add.reduceat(out, starts)

    in_parts(part, len(blocks) - 1, len(a) * len(times))
    return sums


def _frame(it: Interpolator, t: float, z: np.ndarray) -> FloatArray:
    """The (M, 2) frame of the path sums z at t: the centroid added in place."""
    z += it.centroid(t)
    return z.view(np.float64).reshape(-1, 2)  # (x, y) rows in place, no copy
