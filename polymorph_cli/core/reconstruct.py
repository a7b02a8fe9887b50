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


def reconstruct(interpolator: Interpolator, t: float) -> FloatArray:
    """(M, 2) polygon at time t: the centroid plus the sum of each path's vectors."""
    return _sum_paths(interpolator, t, _turn(interpolator.grouped[2], t))


def reconstruct_even(interpolator: Interpolator, t0: float, dt: float, count: int) -> Iterator[FloatArray]:
    """Polygons at t0, t0 + dt, ...: the same as `reconstruct`, about six times cheaper per
    frame, since exp(i (t + dt) w) = exp(i t w) * exp(i dt w) needs no cos or sin."""
    omega = interpolator.grouped[2]
    step = _turn(omega, dt)
    turned = step
    for k in range(count):
        t = t0 + k * dt
        if k % REANCHOR == 0:
            # frames from t = dt on (the usual case) start from the step: the same bits
            turned = step.copy() if t == dt else _turn(omega, t)
            yield _sum_paths(interpolator, t, turned)
        else:
            yield _sum_paths(interpolator, t, turned, advance=step)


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
        angle = t * omega[lo:hi]
        turned.real[lo:hi] = np.cos(angle)
        turned.imag[lo:hi] = np.sin(angle)

    in_parts(part, len(omega), len(omega))
    return turned


def _sum_paths(it: Interpolator, t: float, turned: np.ndarray, advance: np.ndarray | None = None) -> FloatArray:
    """The frame: each path's runs of (A + t (B - A)) turned summed (see
    Interpolator.grouped), after turning each run further by `advance` in place if given;
    block by block, each block's terms in one buffer the cache holds."""
    a, d, _, first, blocks = it.grouped
    z = np.empty(len(first), dtype=np.complex128)

    def part(b0: int, b1: int) -> None:  # blocks b0 to b1
        bounds = blocks[b0:b1 + 1].tolist()
        runs_at = [int(first[p]) if p < len(first) else len(a) for p in bounds]
        terms = np.empty(max(hi - lo for lo, hi in zip(runs_at[:-1], runs_at[1:], strict=True)), dtype=np.complex128)
        for p0, p1, lo, hi in zip(bounds[:-1], bounds[1:], runs_at[:-1], runs_at[1:], strict=True):
            runs = slice(lo, hi)
            if advance is not None:
                np.multiply(turned[runs], advance[runs], out=turned[runs])
            out = terms[:hi - lo]
            np.multiply(d[runs], t, out=out)
            out += a[runs]
            out *= turned[runs]
            z[p0:p1] = np.add.reduceat(out, first[p0:p1] - lo)

    in_parts(part, len(blocks) - 1, len(a))
    z += it.centroid(t)
    return z.view(np.float64).reshape(-1, 2)  # (x, y) rows in place, no copy
