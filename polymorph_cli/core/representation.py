"""Stage 2b and 3 (paper §3.2, §5.2): multiresolution representation and depth correlation.

A representation holds, for every vertex, its path of vectors from the centroid out to the
vertex, coarse to fine, as complex numbers: column 0 is the vector from the centroid to the
vertex of the convex polygon, column j (1..d) the vector from evolution level d-j+1 to level
d-j. Summing a row from the centroid gives back the vertex.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..types import BoolArray, FloatArray, IntArray
from . import geometry
from .evolution import Evolution

#: A vector counts as pointing inward unless it points outward by more than this (cosine).
#: A small dead zone keeps the flag of a vector along the boundary stable under round-off.
IN_OUT_DEAD_ZONE = 1e-9


@dataclass(frozen=True)
class Representation:
    """centroid : complex; vectors : (n, d+1) complex; inward : (n, d+1) bool."""

    centroid: complex
    vectors: np.ndarray
    inward: BoolArray
    steps: int

    @property
    def depth(self) -> int:
        return self.vectors.shape[1] - 1

    def coarsest(self) -> FloatArray:
        """(n, 2) vertices of the convex (coarsest) evolution level."""
        z = self.centroid + self.vectors[:, 0]
        return np.stack([z.real, z.imag], axis=1)

    def take(self, index: IntArray) -> "Representation":
        """Paths of the given vertices (a duplicated vertex gets its vertex's path)."""
        return Representation(self.centroid, self.vectors[index], self.inward[index], self.steps)


def _to_complex(p: FloatArray) -> np.ndarray:
    return p[..., 0] + 1j * p[..., 1]


def _points_inward(rings: np.ndarray, step: np.ndarray) -> BoolArray:
    """For (levels, n) complex rings and the evolution's motion from each: does the motion
    point to the inside (the left of the counter-clockwise tangent, along the bisector)?
    Same normal as geometry.inward_normals, in complex form for a stack of levels."""
    e_out = np.roll(rings, -1, axis=1) - rings
    t_out = e_out / np.maximum(np.abs(e_out), 1e-300)
    tangent = np.roll(t_out, 1, axis=1) + t_out
    flat = np.abs(tangent) < 1e-12  # a spike turning back: the incoming edge's normal
    tangent[flat] = np.roll(t_out, 1, axis=1)[flat]
    along = (1j * tangent * np.conj(step)).real / np.maximum(np.abs(tangent), 1e-300)
    return along >= -IN_OUT_DEAD_ZONE * np.abs(step)


def build(evolution: Evolution) -> Representation:
    levels = evolution.levels
    d = evolution.depth
    convex = levels[-1]
    centroid = geometry.area_centroid(convex)
    z = _to_complex(levels)  # (d+1, n)
    c = complex(centroid[0], centroid[1])
    n = levels.shape[1]
    vectors = np.empty((n, d + 1), dtype=np.complex128)
    inward = np.ones((n, d + 1), dtype=bool)
    vectors[:, 0] = z[d] - c
    if d:
        # Column j holds level d-j minus level d-j+1: the fine levels reversed.
        vectors[:, 1:] = (z[:-1] - z[1:])[::-1].T
        inward[:, 1:] = _points_inward(z[:-1], z[1:] - z[:-1])[::-1].T
    return Representation(c, vectors, inward, evolution.steps)


def correlated_depth(d1: int, d2: int) -> int:
    """The paper's d1 + d2 - gcd(d1, d2); a depth of 0 takes the other depth."""
    if d1 == 0 or d2 == 0:
        return max(d1, d2)
    return d1 + d2 - math.gcd(d1, d2)


def correlate(a: Representation, b: Representation) -> tuple[Representation, Representation]:
    """Split both representations' vectors collinearly onto the union of their level
    boundaries (proportional depth), so both get the correlated depth."""
    d1, d2 = a.depth, b.depth
    if d1 == d2:
        return a, b
    if d1 == 0 or d2 == 0:
        return _pad(a, max(d1, d2)), _pad(b, max(d1, d2))
    # Boundaries in units of 1 / (d1 * d2): multiples of d2 (from a) and of d1 (from b).
    cuts = np.union1d(np.arange(d1 + 1) * d2, np.arange(d2 + 1) * d1)
    lo, hi = cuts[:-1], cuts[1:]
    return _resample(a, lo, hi, d2), _resample(b, lo, hi, d1)


def _resample(r: Representation, lo: IntArray, hi: IntArray, unit: int) -> Representation:
    """New level [lo, hi) takes the part (hi - lo) / unit of old level lo // unit."""
    src = 1 + lo // unit  # +1: column 0 is the root vector, kept as it is
    weight = (hi - lo) / unit
    vectors = np.concatenate([r.vectors[:, :1], r.vectors[:, src] * weight], axis=1)
    inward = np.concatenate([r.inward[:, :1], r.inward[:, src]], axis=1)
    return Representation(r.centroid, vectors, inward, r.steps)


def _pad(r: Representation, depth: int) -> Representation:
    """A convex polygon (depth 0) gets `depth` zero vectors, or is returned as it is."""
    if r.depth == depth:
        return r
    n = r.vectors.shape[0]
    vectors = np.concatenate([r.vectors, np.zeros((n, depth), dtype=np.complex128)], axis=1)
    inward = np.concatenate([r.inward, np.ones((n, depth), dtype=bool)], axis=1)
    return Representation(r.centroid, vectors, inward, r.steps)
