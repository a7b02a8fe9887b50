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
    phi0, phi1 = np.angle(v0), np.angle(v1)
    tiny0 = a <= ZERO_LENGTH * max(float(a[:, 0].max()), 1e-300)
    tiny1 = b <= ZERO_LENGTH * max(float(b[:, 0].max()), 1e-300)
    flip = (r0.inward != r1.inward) & ~tiny0 & ~tiny1 if use_in_out else np.zeros_like(tiny0)
    cross = (v1[:, 0] * np.conj(v0[:, 0])).sum()
    global_rotation = float(np.angle(cross)) if abs(cross) > 0 else 0.0
    omega = np.empty_like(a)
    previous = np.full(v0.shape[0], global_rotation)
    for k in range(v0.shape[1]):
        # A vector without direction takes its partner's direction less the coarser turn.
        p0 = np.where(tiny0[:, k], phi1[:, k] - previous, phi0[:, k])
        p1 = np.where(tiny1[:, k] & ~tiny0[:, k], p0 + previous, phi1[:, k])
        raw = p1 - p0 - np.where(flip[:, k], np.pi, 0.0)
        omega[:, k] = previous + _wrap(raw - previous)
        phi0[:, k] = p0
        previous = omega[:, k]
    signed_b = np.where(flip, -b, b)
    unit = np.exp(1j * phi0)
    return Interpolator(a, signed_b, unit, omega, r0.centroid, r1.centroid, global_rotation)
