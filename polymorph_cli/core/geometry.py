"""Planar polygon geometry on (n, 2) float arrays: area, orientation, convexity, simplicity."""

from __future__ import annotations

import functools

import numpy as np

from ..records import record
from ..types import BoolArray, FloatArray, IntArray


@record(frozen=True, eq=False)
class Layout:
    """Several rings stored one after another in one (N, 2) array: a shape's frame.

    sizes : vertices of each ring, in storage order.
    parents : for each ring, the ring directly around it (a hole's outer ring, an island's
        hole), or its own index for a ring inside no other.
    overlap : whether different parts (`part_of`: each outermost ring with the holes and
        islands inside it) may overlap; if not, no two rings may meet.
    """

    sizes: tuple[int, ...]
    parents: tuple[int, ...]
    overlap: bool = False

    @classmethod
    def single(cls, n: int) -> Layout:
        return cls((n,), (0,))

    @property
    def total(self) -> int:
        return int(sum(self.sizes))

    @functools.cached_property
    def starts(self) -> IntArray:
        return np.concatenate([[0], np.cumsum(self.sizes)[:-1]]).astype(np.int64)

    @functools.cached_property
    def ring_of(self) -> IntArray:
        """(N,) ring of each vertex."""
        return np.repeat(np.arange(len(self.sizes)), self.sizes)

    @functools.cached_property
    def succ(self) -> IntArray:
        """(N,) the next vertex round each vertex's ring."""
        idx = np.arange(self.total) + 1
        ends = self.starts + np.asarray(self.sizes) - 1
        idx[ends] = self.starts
        return idx

    @functools.cached_property
    def pred(self) -> IntArray:
        """(N,) the previous vertex round each vertex's ring."""
        out = np.empty(self.total, dtype=np.int64)
        out[self.succ] = np.arange(self.total)
        return out

    def ring(self, p: FloatArray, r: int) -> FloatArray:
        start = int(self.starts[r])
        return p[start:start + self.sizes[r]]

    @functools.cached_property
    def part_of(self) -> IntArray:
        """(R,) each ring's part, where parts may overlap: the outermost ring around it (a
        hole, and an island in it, go with the part they lie in, whose rings keep clear of
        each other)."""
        def root(r: int) -> int:
            for _ in self.parents:  # (a cycle, which layouts refuse, cannot loop for ever)
                if self.parents[r] == r:
                    break
                r = self.parents[r]
            return r

        return np.array([root(r) for r in range(len(self.parents))], dtype=np.int64)

    @functools.cached_property
    def parent_array(self) -> IntArray:
        return np.asarray(self.parents, dtype=np.int64)

    @functools.cached_property
    def children(self) -> tuple[tuple[int, ...], ...]:
        """For each ring, the rings directly inside it."""
        out: list[list[int]] = [[] for _ in self.sizes]
        for r, parent in enumerate(self.parents):
            if parent != r:
                out[parent].append(r)
        return tuple(tuple(c) for c in out)

    def is_inside(self, inner: IntArray | int, outer: IntArray | int) -> np.ndarray:
        """Elementwise: does ring `outer` directly contain ring `inner`?"""
        return (self.parent_array[inner] == outer) & (inner != outer)

    @functools.cached_property
    def holes(self) -> tuple[bool, ...]:
        """Whether each ring is a hole: inside an odd number of rings."""
        def depth(r: int) -> int:
            seen = 0
            while self.parents[r] != r:
                r, seen = self.parents[r], seen + 1
                if seen > len(self.parents):
                    raise ValueError("rings nested in a cycle")
            return seen

        return tuple(depth(r) % 2 == 1 for r in range(len(self.parents)))


def median(x: FloatArray) -> FloatArray:
    """np.median(x, axis=0) of values without NaNs, the same numbers, without the numpy.ma
    import np.median makes (20 ms of a small job's start-up)."""
    n = len(x)
    if n % 2:
        return np.partition(x, n // 2, axis=0)[n // 2]
    middle = np.partition(x, [n // 2 - 1, n // 2], axis=0)
    return 0.5 * (middle[n // 2 - 1] + middle[n // 2])


def roll(a: np.ndarray, shift: int, axis: int = 0) -> np.ndarray:
    """np.roll(a, shift, axis), the same array, without its generic set-up (a third of its
    time on a ring of 20k vertices, and a ring's evolution rolls some 800 times)."""
    axis %= a.ndim
    n = a.shape[axis]
    s = shift % n if n else 0
    out = np.empty_like(a)
    if s == 0:
        out[...] = a
        return out
    before = (slice(None),) * axis
    out[before + (slice(s, None),)] = a[before + (slice(None, n - s),)]
    out[before + (slice(None, s),)] = a[before + (slice(n - s, None),)]
    return out


def sorted_unique(a: np.ndarray) -> np.ndarray:
    """np.unique of a 1-d array without NaNs, minus its masked-array check, whose import
    (numpy.ma) costs a small job ~15 ms."""
    s = np.sort(a, axis=None)
    return s[np.concatenate([[True], s[1:] != s[:-1]])]


def signed_area(p: FloatArray) -> float:
    """Shoelace area of an (n, 2) ring; positive for counter-clockwise order."""
    return _shoelace(p[:, 0], p[:, 1])


def _shoelace(x: FloatArray, y: FloatArray) -> float:
    # Elementwise, not np.dot: BLAS on strided columns costs ten times more here.
    return 0.5 * float((x * roll(y, -1) - roll(x, -1) * y).sum())


def orientation(p: FloatArray) -> float:
    """+1 for a counter-clockwise ring, -1 for a clockwise one, 0 for one whose area is
    round-off (at most 1e-12 of its squared extent). Centred first: far from the origin the
    shoelace sums cancel, and their rounding could decide the orientation of a thin ring."""
    area = centred_area(p)
    if not abs(area) > 1e-12 * diameter_bound(p) ** 2:
        return 0.0
    return 1.0 if area > 0 else -1.0


def centred_area(p: FloatArray) -> float:
    """`signed_area` from coordinates centred on the vertex mean: far from the origin the
    plain shoelace sums cancel (the bits of `moments`' area)."""
    # Column by column (numpy runs (n, 2) reductions as inner loops of length 2: ten times
    # slower at 23,500 vertices).
    return _shoelace(p[:, 0] - p[:, 0].mean(), p[:, 1] - p[:, 1].mean())


def moments(p: FloatArray) -> tuple[float, FloatArray]:
    """(signed area, centroid) of the region an (n, 2) ring encloses, both from sums
    centred on the vertex mean (the area has `orientation`'s bits; the centroid is the
    vertex mean if the area vanishes)."""
    # Column by column with 1-D (pairwise) sums: numpy runs (n, 2) broadcasts and row
    # reductions as inner loops of length 2, several times slower.
    x, y = p[:, 0], p[:, 1]
    n = len(p)
    mean = np.array([x.sum(), y.sum()]) / n
    qx, qy = x - mean[0], y - mean[1]  # centring keeps the shoelace sums well conditioned
    nx, ny = roll(qx, -1), roll(qy, -1)
    cross = qx * ny - nx * qy
    a = cross.sum()
    if abs(a) <= 1e-300:
        return 0.5 * float(a), mean
    c = np.array([((qx + nx) * cross).sum(), ((qy + ny) * cross).sum()]) / (3.0 * a)
    return 0.5 * float(a), c + mean


def area_centroid(p: FloatArray) -> FloatArray:
    """Centroid of the region an (n, 2) simple ring encloses (vertex mean if degenerate)."""
    return moments(p)[1]


def norms(v: FloatArray) -> FloatArray:
    """Lengths of the (x, y) rows of v, (..., 2): the absolute value of x + iy, which numpy
    takes in SIMD without overflow (np.hypot, one libm call per number, took 5.5 ms of a
    200k-vertex ring's 18 ms evolution step; this 0.4 ms). Not always np.hypot's bits."""
    z = np.ascontiguousarray(v, dtype=np.float64).view(np.complex128)
    return np.abs(z[..., 0])


def edge_lengths(p: FloatArray) -> FloatArray:
    """Length of edge i, from vertex i to vertex i + 1 (cyclic)."""
    return norms(roll(p, -1, axis=0) - p)


def diameter_bound(p: FloatArray) -> float:
    """Diagonal of the bounding box: the length scale tolerances are relative to."""
    if p.ndim == 2 and p.shape[1] == 2:  # column by column, as in `orientation`
        x, y = p[:, 0], p[:, 1]
        return float(np.hypot(x.max() - x.min(), y.max() - y.min()))
    return float(np.hypot(*(p.max(axis=0) - p.min(axis=0))))


def edge_vectors(p: FloatArray) -> tuple[FloatArray, FloatArray]:
    """Edge i as a vector (vertex i to i + 1, cyclic) and its length."""
    e = roll(p, -1, axis=0) - p
    return e, norms(e)


def turning_cross(p: FloatArray, edges: tuple[FloatArray, FloatArray] | None = None) -> FloatArray:
    """Normalised cross product of the two edges at every vertex: sin of the turning angle.
    `edges` may pass in `edge_vectors(p)`."""
    e_out, lengths = edge_vectors(p) if edges is None else edges
    return _turning_cross(e_out, lengths)


def _turning_cross(e_out: FloatArray, lengths: FloatArray) -> FloatArray:
    e_in = roll(e_out, 1, axis=0)
    cross = e_in[:, 0] * e_out[:, 1] - e_in[:, 1] * e_out[:, 0]
    return cross / np.maximum(roll(lengths, 1) * lengths, 1e-300)


def is_strictly_convex(
    p: FloatArray, margin: float = 1e-9, edges: tuple[FloatArray, FloatArray] | None = None
) -> bool:
    """True if the counter-clockwise ring turns left by more than `margin` (sine) at every
    vertex and turns once in all. `edges` may pass in `edge_vectors(p)`.

    The margin makes the decision stable under round-off, so a rotated or scaled copy
    reaches convexity at the same evolution step.
    """
    e_out, lengths = edge_vectors(p) if edges is None else edges
    if np.any(_turning_cross(e_out, lengths) <= margin):
        return False
    e_in = roll(e_out, 1, axis=0)
    turn = np.arctan2(
        e_in[:, 0] * e_out[:, 1] - e_in[:, 1] * e_out[:, 0],
        (e_in * e_out).sum(axis=1),
    )
    return bool(abs(turn.sum() - 2 * np.pi) < 1e-6)


def inward_normals(p: FloatArray) -> FloatArray:
    """Unit bisector normals pointing to the left of a counter-clockwise ring (inside at
    convex vertices); the edge normal where the bisector is undefined.

    p may be a stack of rings, (..., n, 2).
    """
    e_out = roll(p, -1, axis=-2) - p
    e_in = roll(e_out, 1, axis=-2)
    t_in = e_in / np.maximum(norms(e_in), 1e-300)[..., None]
    t_out = e_out / np.maximum(norms(e_out), 1e-300)[..., None]
    t = t_in + t_out
    n = np.stack([-t[..., 1], t[..., 0]], axis=-1)
    norm = norms(n)
    flat = norm < 1e-12  # a spike turning back on itself: use the incoming edge's normal
    if flat.any():
        n[flat] = np.stack([-t_in[flat][:, 1], t_in[flat][:, 0]], axis=-1)
        norm[flat] = 1.0
    return n / norm[..., None]


def at_positions(p: FloatArray, positions: FloatArray) -> FloatArray:
    """Points of the ring p ((n, 2)) at positions: vertex i at i, and i + f the point f of
    the way along the edge from vertex i to vertex i + 1 (cyclic). Whole positions give the
    vertices bit for bit."""
    positions = np.asarray(positions, dtype=np.float64)
    base = np.floor(positions).astype(np.int64)
    frac = (positions - base)[:, None]
    out = p[base % len(p)].copy()
    inside = frac[:, 0] > 0
    if inside.any():
        nxt = p[(base[inside] + 1) % len(p)]
        out[inside] = (1.0 - frac[inside]) * out[inside] + frac[inside] * nxt
    return out


def wrap_angle(x: FloatArray | float) -> FloatArray:
    """Angles into (-pi, pi] (a 0-d array for a number)."""
    return np.pi - np.mod(np.pi - np.asarray(x, dtype=np.float64), 2 * np.pi)


def arc_length_params(p: FloatArray) -> tuple[FloatArray, float]:
    """Cumulative arc length at each vertex (starting at 0) and the perimeter."""
    lengths = edge_lengths(p)
    s = np.concatenate([[0.0], np.cumsum(lengths)[:-1]])
    return s, float(lengths.sum())


def _orient(a: FloatArray, b: FloatArray, c: FloatArray) -> FloatArray:
    return (b[:, 0] - a[:, 0]) * (c[:, 1] - a[:, 1]) - (b[:, 1] - a[:, 1]) * (c[:, 0] - a[:, 0])


def _within_box(a: FloatArray, b: FloatArray, c: FloatArray) -> np.ndarray:
    """For c collinear with segment ab: does it lie in ab's bounding box?"""
    lo, hi = np.minimum(a, b), np.maximum(a, b)
    return np.all((lo <= c) & (c <= hi), axis=1)


def segments_meet(a: FloatArray, b: FloatArray, c: FloatArray, d: FloatArray) -> np.ndarray:
    """Vectorised closed-segment test: does ab meet cd (touching counts)?"""
    o1, o2 = _orient(a, b, c), _orient(a, b, d)
    o3, o4 = _orient(c, d, a), _orient(c, d, b)
    proper = (np.sign(o1) * np.sign(o2) < 0) & (np.sign(o3) * np.sign(o4) < 0)
    touch = (((o1 == 0) & _within_box(a, b, c)) | ((o2 == 0) & _within_box(a, b, d))
             | ((o3 == 0) & _within_box(c, d, a)) | ((o4 == 0) & _within_box(c, d, b)))
    return proper | touch


def fold_backs(p: FloatArray, layout: Layout | None = None, at: IntArray | None = None) -> IntArray:
    """Pairs of neighbouring edges (i - 1, i) that are collinear and point back at each other:
    they meet beyond their shared vertex. Edge i joins vertex i to the next round its ring.
    `at`: only these vertices i are looked at (all by default)."""
    layout = layout or Layout.single(len(p))
    at = np.arange(len(p)) if at is None else at
    e_out = p[layout.succ[at]] - p[at]
    e_in = p[at] - p[layout.pred[at]]
    cross = e_in[:, 0] * e_out[:, 1] - e_in[:, 1] * e_out[:, 0]
    dot = (e_in * e_out).sum(axis=1)
    fold = at[(cross == 0) & (dot < 0)]
    prev = layout.pred[fold]
    return np.stack([np.minimum(prev, fold), np.maximum(prev, fold)], axis=1)


def neighbours(i: IntArray, j: IntArray, layout: Layout) -> np.ndarray:
    """Elementwise: do edges i and j share a vertex (or are they one edge)?"""
    return (i == j) | (layout.succ[i] == j) | (layout.succ[j] == i)


def kept_apart(i: IntArray, j: IntArray, layout: Layout) -> BoolArray:
    """Which candidate edge pairs (i, j) may not meet, each taken once (i < j): edges that
    are not neighbours, of one part where parts may overlap."""
    apart = (i < j) & ~neighbours(i, j, layout)
    if layout.overlap:
        part = layout.part_of[layout.ring_of]
        apart &= part[i] == part[j]
    return apart


def crossing_edges(p: FloatArray, limit: int | None = None, layout: Layout | None = None) -> IntArray:
    """Pairs (i, j), i < j, of edges that meet although they are not neighbours, plus
    neighbouring edges that fold back onto each other. Edge i joins vertex i to the next
    round its ring (`layout`: one ring by default); edges of different rings never share a
    vertex, so any meeting between rings counts.

    Candidate pairs come from GEOS's STRtree (bounding boxes, ten times faster than its
    `intersects` predicate), the exact test from orientation signs here.
    """
    import shapely  # GEOS; imported here so commands that never test simplicity start fast

    layout = layout or Layout.single(len(p))
    if len(p) < 3:
        return np.zeros((0, 2), dtype=np.int64)
    nxt = p[layout.succ]
    found = [fold_backs(p, layout)]
    segments = shapely.linestrings(np.stack([p, nxt], axis=1))
    i, j = shapely.STRtree(segments).query(segments)
    apart = kept_apart(i, j, layout)
    i, j = i[apart], j[apart]
    hit = segments_meet(p[i], nxt[i], p[j], nxt[j])
    found.append(np.stack([i[hit], j[hit]], axis=1).astype(np.int64))
    out = np.unique(np.concatenate(found), axis=0)
    return out[:limit] if limit is not None else out


#: A ring spanning at most this part of its frame's diameter is a point (a ring that
#: appears or vanishes there): no part of the frame's geometry.
POINT_RING = 1e-12


def ring_extents(frame: FloatArray, layout: Layout) -> FloatArray:
    """(R,) the larger side of each ring's bounding box."""
    lo, hi = np.minimum.reduceat(frame, layout.starts), np.maximum.reduceat(frame, layout.starts)
    return (hi - lo).max(axis=1)


def point_rings(frame: FloatArray, layout: Layout) -> BoolArray:
    """(R,) whether each ring of the frame is a point (see POINT_RING)."""
    tiny = POINT_RING * max(diameter_bound(frame), 1e-300)
    return (ring_extents(frame, layout) <= tiny) | (np.asarray(layout.sizes) < 3)


def is_simple(p: FloatArray, layout: Layout | None = None) -> bool:
    """Whether no two edges meet beyond the vertices they share (GEOS): the (n, 2) ring is
    simple, or, with a `layout` of several rings, every ring is and no two rings meet."""
    import shapely

    if layout is None or len(layout.sizes) == 1:
        if len(p) < 3:
            return False
        # As a closed LineString: the same answer as a LinearRing (no boundary either), and
        # made four times faster (0.08 against 0.35 ms at 23,500 vertices).
        return bool(shapely.is_simple(shapely.linestrings(np.concatenate([p, p[:1]]))))
    if min(layout.sizes) < 3:
        return False
    # Rings that are points (appearing or vanishing) are left out, as from the frame's
    # geometry (shape.frame_geometry); not all may be.
    real = np.flatnonzero(~point_rings(p, layout)).tolist()
    if not real:
        return False
    closed = [shapely.linestrings(np.concatenate([ring, ring[:1]])) for ring in (layout.ring(p, r) for r in real)]
    # A MultiLineString is simple when its closed members (which have no boundary) neither
    # cross themselves nor meet each other at all: one of all rings, or one per part.
    if not layout.overlap:
        return bool(shapely.is_simple(shapely.multilinestrings(closed)))
    part = [layout.part_of[r] for r in real]
    groups = [shapely.multilinestrings([c for c, q in zip(closed, part, strict=True) if q == o])
              for o in sorted(set(part))]
    return bool(np.all(shapely.is_simple(groups)))


def folded_area(p: FloatArray) -> float:
    """How much of the (n, 2) ring lies over itself, as a part of its area (0 to 1; 0 for a
    simple ring): GEOS's valid form of it covers what it winds round an odd number of times,
    and against the shoelace area a loop that runs backwards, or a part wound round twice,
    each differ by twice their area."""
    import shapely

    if is_simple(p):
        return 0.0
    covered = float(shapely.make_valid(shapely.polygons(np.concatenate([p, p[:1]]))).area)
    shoelace = abs(signed_area(p))
    return abs(covered - shoelace) / max(covered, shoelace, 1e-300)


def drop_repeats(p: FloatArray, tol: float = 0.0) -> FloatArray:
    """The ring without vertices within `tol` (relative to its size) of their predecessor."""
    gap = np.hypot(*(p - roll(p, 1, axis=0)).T)
    keep = gap > tol * diameter_bound(p)
    if not keep.any():
        return p[:1]
    return p[keep]


def frame_is_simple(p: FloatArray) -> bool:
    """Simplicity of a morph frame. Duplicated vertices coincide at the ends of a morph up
    to round-off, so repeats within 1e-12 of the size are dropped first."""
    q = drop_repeats(p, 1e-12)
    return len(q) >= 3 and is_simple(q)
