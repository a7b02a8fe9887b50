"""Stage 5 (paper §5.4): sum each path's vectors from the centroid."""

from __future__ import annotations

import numpy as np

from ..types import FloatArray


def reconstruct(centroid: complex, vectors: np.ndarray) -> FloatArray:
    """(M, D+1) complex path vectors -> (M, 2) polygon."""
    z = centroid + vectors.sum(axis=1)
    return np.stack([z.real, z.imag], axis=1)
