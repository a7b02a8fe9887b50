"""Stage 4 (paper §5.3): interpolate two correlated representations, coarse to fine.

Each pair of path vectors (v0, v1) is interpolated in polar form:

* same in/out flags:   |v_t| = (1-t)|v0| + t|v1|,  ang(v0, v_t) = t * w,  w ≡ ang(v0, v1);
* different flags:     |v_t| = (1-t)|v0| - t|v1|,  ang(v0, v_t) = t * w,  w ≡ ang(v0, v1) - pi.

The rotation w is only fixed modulo 2 pi by the vectors. The paper interpolates "after
accumulating the effects of all interpolating transformations on earlier path vector
pairs". We read this as: every level is interpolated in the frame already rotated by the
coarser level's rotation, so its own rotation is the coarser one plus a relative turn in
(-pi, pi]; equivalently w is the branch nearest the coarser level's w. The coarsest level
(centroid to convex vertex) takes the branch nearest the global rotation, the
length-weighted mean angle between the low-resolution vectors of all paths. This is what
unwraps the angles: without it a path whose fine vectors turn by a little more than pi
relative to its coarse ones would spin the wrong way round.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..types import FloatArray
from .representation import Representation

#: A vector shorter than this fraction of its polygon's size has no usable direction.
ZERO_LENGTH = 1e-12


def _wrap(angle: np.ndarray) -> np.ndarray:
    """Into (-pi, pi]."""
    return np.pi - np.mod(np.pi - angle, 2 * np.pi)


@dataclass(frozen=True)
class Interpolator:
    """Precomputed per-vector coefficients: v_t = ((1-t) a + t b) * unit * exp(i t w).

    a, b, omega : (M, D+1) float arrays; unit : (M, D+1) complex; centroids complex.
    """

    a: FloatArray
    b: FloatArray
    unit: np.ndarray
    omega: FloatArray
    centroid0: complex
    centroid1: complex
    global_rotation: float

    def centroid(self, t: float) -> complex:
        return (1.0 - t) * self.centroid0 + t * self.centroid1


def make_interpolator(r0: Representation, r1: Representation, use_in_out: bool = True) -> Interpolator:
    """Coefficients for interpolating two representations of equal shape (M, D+1)."""
    v0, v1 = r0.vectors, r1.vectors
    assert v0.shape == v1.shape
    a, b = np.abs(v0), np.abs(v1)
    tiny0 = a <= ZERO_LENGTH * max(float(a[:, 0].max()), 1e-300)
    tiny1 = b <= ZERO_LENGTH * max(float(b[:, 0].max()), 1e-300)
    tiny = tiny0 | tiny1
    flip = (r0.inward != r1.inward) & ~tiny if use_in_out else np.zeros_like(tiny)
    cross = (v1[:, 0] * np.conj(v0[:, 0])).sum()
    global_rotation = float(np.angle(cross)) if abs(cross) > 0 else 0.0
    # Turn from v0 to v1 modulo 2 pi (less pi where the flags differ); level by level
    # (rows of the transposed, contiguous arrays) it is unwrapped next to the coarser turn.
    # A vector without direction turns with the coarser level.
    rel = (np.angle(v1 * np.conj(v0)) - np.where(flip, np.pi, 0.0)).T.copy()
    tiny_t = tiny.T
    omega_t = np.empty_like(rel)
    previous = np.full(v0.shape[0], global_rotation)
    for k in range(rel.shape[0]):
        previous = np.where(tiny_t[k], previous, previous + _wrap(rel[k] - previous))
        omega_t[k] = previous
    omega = omega_t.T
    unit = np.where(tiny0, 1.0, v0 / np.where(tiny0, 1.0, a))
    if tiny0.any():  # direction from the partner, turned back by the level's turn
        unit[tiny0] = np.exp(1j * (np.angle(v1[tiny0]) - omega[tiny0]))
    signed_b = np.where(flip, -b, b)
    return Interpolator(a, signed_b, unit, omega, r0.centroid, r1.centroid, global_rotation)
