"""Stage 5 (paper §5.4): sum each path's vectors from the centroid."""

from __future__ import annotations

import numpy as np

from ..types import FloatArray
from .interpolate import Interpolator


def reconstruct(interpolator: Interpolator, t: float) -> FloatArray:
    """(M, 2) polygon at time t: the centroid plus the sum of each path's vectors.

    Real arithmetic on the parts avoids complex temporaries on this hot path.
    """
    it = interpolator
    length = (1.0 - t) * it.a + t * it.b
    turn = t * it.omega
    c, s = np.cos(turn), np.sin(turn)
    ux, uy = it.unit.real, it.unit.imag
    centre = it.centroid(t)
    x = np.einsum("ij,ij->i", length, ux * c - uy * s) + centre.real
    y = np.einsum("ij,ij->i", length, ux * s + uy * c) + centre.imag
    return np.stack([x, y], axis=1)
