"""Stage 5 (paper §5.4): sum each path's vectors from the centroid."""

from __future__ import annotations

from collections.abc import Iterator

import numpy as np

from ..types import FloatArray
from .interpolate import Interpolator

#: Evenly spaced frames advance each vector's turn by one complex multiplication; every
#: this many frames the turn is recomputed directly so round-off cannot build up (32 steps
#: drift by about 1e-14 of a vector's length).
REANCHOR = 32


def reconstruct(interpolator: Interpolator, t: float) -> FloatArray:
    """(M, 2) polygon at time t: the centroid plus the sum of each path's vectors."""
    turned = _turn(interpolator.grouped[2], t)
    return _sum_paths(interpolator, t, turned, np.empty_like(turned))


def reconstruct_even(interpolator: Interpolator, t0: float, dt: float, count: int) -> Iterator[FloatArray]:
    """Polygons at t0, t0 + dt, ...: the same as `reconstruct`, about six times cheaper per
    frame, since exp(i (t + dt) w) = exp(i t w) * exp(i dt w) needs no cos or sin."""
    omega = interpolator.grouped[2]
    step = _turn(omega, dt)
    turned = step
    scratch = np.empty_like(step)
    for k in range(count):
        t = t0 + k * dt
        if k % REANCHOR == 0:
            # frames from t = dt on (the usual case) start from the step: the same bits
            turned = step.copy() if t == dt else _turn(omega, t)
        else:
            np.multiply(turned, step, out=turned)
        yield _sum_paths(interpolator, t, turned, scratch)


def _turn(omega: FloatArray, t: float) -> np.ndarray:
    """exp(i t omega), from a real cos and sin (half the time of numpy's complex exp)."""
    angle = t * omega
    turned = np.empty(omega.shape, dtype=np.complex128)
    turned.real = np.cos(angle)
    turned.imag = np.sin(angle)
    return turned


def _sum_paths(it: Interpolator, t: float, turned: np.ndarray, scratch: np.ndarray) -> FloatArray:
    # sum over each path's runs of (A + t (B - A)) turned (see Interpolator.grouped), in a
    # scratch array of the runs' size: fresh temporaries of that size cost page faults.
    a, d, _, first = it.grouped
    np.multiply(d, t, out=scratch)
    scratch += a
    scratch *= turned
    z = np.add.reduceat(scratch, first)
    z += it.centroid(t)
    return np.stack([z.real, z.imag], axis=1)
