"""Stage 2b and 3 (paper §3.2, §5.2): multiresolution representation and depth correlation.

A representation holds, for every vertex, its path of vectors from the centroid out to the
vertex, coarse to fine, as complex numbers: column 0 is the vector from the centroid to the
vertex of the convex polygon, column j (1..d) the vector from evolution level d-j+1 to level
d-j. Summing a row from the centroid gives back the vertex.
"""

from __future__ import annotations

import math

import numpy as np

from ..records import record
from ..types import FloatArray, IntArray
from . import geometry, parallel
from .evolution import Evolution

#: Noise floor of a representation, as a fraction of its input's mean edge length: an
#: in/out component or a vector shorter than this is not trusted to have a direction.
#: Files round coordinates (2-3 decimals) and a turned copy rounds differently, so fine-level
#: motions below a small fraction of an edge are decided by that rounding, not by the shape.
NOISE_EDGE = 0.05
#: ... and never below this many units in the last place of the largest coordinate.
NOISE_ULPS = 1e4


@record(frozen=True, eq=False)
class Representation:
    """centroid : complex; vectors : (n, d+1) complex; along : (n, d+1) float, the signed
    inward component of each vector's evolution motion (positive: towards the inside of its
    polygon; column 0 holds |vector|); noise : the length below which a component or vector
    is not trusted (see NOISE_EDGE)."""

    centroid: complex
    vectors: np.ndarray
    along: FloatArray
    noise: float
    steps: int

    @property
    def depth(self) -> int:
        return self.vectors.shape[1] - 1

    def coarsest(self) -> FloatArray:
        """(n, 2) vertices of the convex (coarsest) evolution level."""
        z = self.centroid + self.vectors[:, 0]
        return np.stack([z.real, z.imag], axis=1)

    def roots(self, index: IntArray, fraction: FloatArray) -> np.ndarray:
        """(M,) root vectors (centroid to the convex level) of the given points, as `take`
        makes them."""
        roots = self.vectors[index, 0]
        inside = np.flatnonzero(fraction > 0)
        lam = fraction[inside]
        roots[inside] = (1.0 - lam) * self.vectors[index[inside], 0] + lam * self.vectors[(index[inside] + 1) % len(self.vectors), 0]
        return roots

    def take(self, index: IntArray, fraction: FloatArray | None = None) -> "Representation":
        """Paths of the given points of the ring, (M,) vertex indices and, optionally, (M,)
        fractions in [0, 1) along the edge from that vertex to the next.

        A point inside an edge follows the edge at every level (its path is the blend of the
        two end paths), and its in/out component is taken against that edge's normal; a
        vertex taken twice gets its vertex's path.
        """
        if fraction is None or not np.any(fraction > 0):
            return Representation(self.centroid, self.vectors[index], self.along[index], self.noise, self.steps)
        n, levels = self.vectors.shape
        vectors = np.empty((len(index), levels), dtype=np.complex128)
        along = np.empty((len(index), levels))

        def part(lo: int, hi: int) -> None:  # points lo to hi, each row on its own
            rows = vectors[lo:hi]
            np.take(self.vectors, index[lo:hi], axis=0, out=rows)
            np.take(self.along, index[lo:hi], axis=0, out=along[lo:hi])
            inside = np.flatnonzero(fraction[lo:hi] > 0)
            if not len(inside):
                return
            start = index[lo:hi][inside]
            end = (start + 1) % n
            lam = fraction[lo:hi][inside, None]
            at_start, at_end = self.vectors[start], self.vectors[end]
            rows[inside] = (1.0 - lam) * at_start + lam * at_end
            if self.depth:
                # Column j >= 1 is minus the motion from level d-j to level d-j+1; its in/out
                # component is taken against the edge's normal at level d-j: the edge is the
                # running sum of the difference of its two end paths (level-major, where the
                # sums run along contiguous rows).
                gap = (at_end - at_start).T
                edge = np.cumsum(gap, axis=0)[1:].T
                motion = -rows[inside, 1:]
                # The product in this order always (see interpolate.make_interpolator's).
                turned = np.multiply(motion, np.conj(edge), out=np.empty(motion.shape, dtype=np.complex128))
                along[lo + inside, 1:] = turned.imag / np.maximum(np.abs(edge), 1e-300)
                along[lo + inside, 0] = np.abs(rows[inside, 0])

        # Piece by piece (the temporaries stay in cache), on every core for large rings.
        parallel.in_parts(part, len(index), vectors.size, max(1, parallel.CHUNK // levels))
        return Representation(self.centroid, vectors, along, self.noise, self.steps)


def _to_complex(p: FloatArray) -> np.ndarray:
    return p[..., 0] + 1j * p[..., 1]


def _inward_component(rings: np.ndarray, step: np.ndarray) -> FloatArray:
    """For (levels, n) complex rings and the evolution's motion from each: the component of
    the motion towards the inside (the left of the counter-clockwise tangent, along the
    bisector). Same normal as geometry.inward_normals, in complex form for a stack of levels."""
    e_out = geometry.roll(rings, -1, axis=1) - rings
    t_out = e_out / np.maximum(np.abs(e_out), 1e-300)
    t_in = geometry.roll(t_out, 1, axis=1)
    tangent = t_in + t_out
    size = np.abs(tangent)
    flat = size < 1e-12  # a spike turning back: the incoming edge's normal
    if flat.any():
        tangent[flat] = t_in[flat]
        size[flat] = np.abs(tangent[flat])
    return (1j * tangent * np.conj(step)).real / np.maximum(size, 1e-300)


def noise_floor(points: FloatArray) -> float:
    """Length below which motions of this input's representation are not trusted."""
    edge = float(geometry.edge_lengths(points).mean())
    ulp = float(np.spacing(np.abs(points).max()))
    return max(NOISE_EDGE * edge, NOISE_ULPS * ulp)


def build(evolution: Evolution) -> Representation:
    levels = evolution.levels
    d = evolution.depth
    convex = levels[-1]
    centroid = geometry.area_centroid(convex)
    c = complex(centroid[0], centroid[1])
    # Built level by level, (d+1, n), then transposed: the temporaries of one level stay in
    # cache, which halves the time on a large ring.
    vectors = np.empty((d + 1, levels.shape[1]), dtype=np.complex128)
    along = np.empty(vectors.shape)
    coarser = _to_complex(convex)
    vectors[0] = coarser - c
    along[0] = np.abs(vectors[0])
    for j in range(1, d + 1):  # level d-j minus level d-j+1
        finer = _to_complex(levels[d - j])
        vectors[j] = finer - coarser
        along[j] = _inward_component(finer[None], (coarser - finer)[None])[0]
        coarser = finer
    return Representation(c, np.ascontiguousarray(vectors.T), np.ascontiguousarray(along.T),
                          noise_floor(levels[0]), evolution.steps)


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
    cuts = geometry.sorted_unique(np.concatenate([np.arange(d1 + 1) * d2, np.arange(d2 + 1) * d1]))
    lo, hi = cuts[:-1], cuts[1:]
    return _resample(a, lo, hi, d2), _resample(b, lo, hi, d1)


def _resample(r: Representation, lo: IntArray, hi: IntArray, unit: int) -> Representation:
    """New level [lo, hi) takes the part (hi - lo) / unit of old level lo // unit."""
    src = 1 + lo // unit  # +1: column 0 is the root vector, kept as it is
    weight = (hi - lo) / unit
    vectors = np.concatenate([r.vectors[:, :1], r.vectors[:, src] * weight], axis=1)
    along = np.concatenate([r.along[:, :1], r.along[:, src] * weight], axis=1)
    return Representation(r.centroid, vectors, along, r.noise, r.steps)


def _pad(r: Representation, depth: int) -> Representation:
    """A convex polygon (depth 0) gets `depth` zero vectors, or is returned as it is."""
    if r.depth == depth:
        return r
    n = r.vectors.shape[0]
    vectors = np.concatenate([r.vectors, np.zeros((n, depth), dtype=np.complex128)], axis=1)
    along = np.concatenate([r.along, np.zeros((n, depth))], axis=1)
    return Representation(r.centroid, vectors, along, r.noise, r.steps)
