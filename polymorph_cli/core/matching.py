"""Which ring of the source becomes which ring of the target.

Parts are matched to parts, and holes to holes inside matched parts, by the assignment of
least total cost (scipy's `linear_sum_assignment`), as many pairs as the smaller side has.
Both shapes are first placed in a frame of their own (bounding-box centre at the origin,
diagonal 1), so a shape and its moved or scaled copy match ring for ring. The cost of
matching ring a with ring b, both in those frames, is

    |centroid_a - centroid_b| + |sqrt(area_a) - sqrt(area_b)| + (1 - overlap)

with overlap the intersection over union of the two filled rings. A ring without a partner
grows from, or shrinks to, a point (see core.shape_pipeline).

Pairs given by hand (rings named directly, or bound by a vertex pair) are kept; a hole
pair binds the parts around the holes too.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from ..errors import CorrespondenceError
from ..records import record
from ..types import FloatArray
from . import geometry
from .shape import Shape

FORCED = -1e9  # the cost of a pair given by hand: every assignment of least cost keeps it


@record(frozen=True)
class RingMatch:
    """A source ring and a target ring (either None: the ring appears or vanishes)."""

    source: int | None
    target: int | None
    cost: float | None = None


@record(frozen=True)
class _Frame:
    centre: FloatArray
    scale: float

    @classmethod
    def of(cls, shape: Shape) -> _Frame:
        pts = np.concatenate(shape.rings)
        lo, hi = pts.min(axis=0), pts.max(axis=0)
        return cls(0.5 * (lo + hi), float(np.hypot(*(hi - lo))) or 1.0)

    def __call__(self, p: FloatArray) -> FloatArray:
        return (p - self.centre) / self.scale

    def back(self, p: FloatArray) -> FloatArray:
        return p * self.scale + self.centre


def _features(shape: Shape, frame: _Frame, rings: Sequence[int]) -> tuple[FloatArray, FloatArray, list]:
    import shapely

    placed = [frame(shape.rings[r]) for r in rings]
    centroids = np.array([geometry.area_centroid(p) for p in placed]).reshape(-1, 2)
    sizes = np.array([np.sqrt(abs(geometry.signed_area(p - p.mean(axis=0)))) for p in placed])
    polygons = [shapely.make_valid(shapely.Polygon(p)) for p in placed]
    return centroids, sizes, polygons


def ring_costs(source: Shape, target: Shape, src: Sequence[int], tgt: Sequence[int]) -> FloatArray:
    """(len(src), len(tgt)) matching costs (see the module docstring)."""
    import shapely

    c_a, s_a, poly_a = _features(source, _Frame.of(source), src)
    c_b, s_b, poly_b = _features(target, _Frame.of(target), tgt)
    cost = np.hypot(*(c_a[:, None, :] - c_b[None, :, :]).transpose(2, 0, 1)) + np.abs(s_a[:, None] - s_b[None, :])
    overlap = np.zeros_like(cost)
    if len(poly_a) and len(poly_b):
        # Only pairs whose boxes meet can overlap.
        i, j = shapely.STRtree(poly_b).query(poly_a)
        if len(i):
            a, b = np.asarray(poly_a)[i], np.asarray(poly_b)[j]
            union = shapely.area(shapely.union(a, b))
            overlap[i, j] = np.where(union > 0, shapely.area(shapely.intersection(a, b)) / np.where(union > 0, union, 1), 0)
    return cost + (1.0 - overlap)


#: Up to this many rings on the larger side the assignment is found by dynamic programming
#: over subsets: exact, and it spares a small job importing scipy.optimize (a third of a
#: second, half of an icon's morph).
SMALL_ASSIGNMENT = 10


def _assign(cost: FloatArray) -> list[tuple[int, int]]:
    """The pairs (row, column) of a least-cost assignment of min(rows, columns) pairs."""
    if cost.size == 0:
        return []
    if max(cost.shape) <= SMALL_ASSIGNMENT:
        return _assign_small(cost)
    from scipy.optimize import linear_sum_assignment

    rows, cols = linear_sum_assignment(cost)
    return sorted(zip(rows.tolist(), cols.tolist(), strict=True))


def _assign_small(cost: FloatArray) -> list[tuple[int, int]]:
    """Least-cost assignment by dynamic programming over the sets of columns used."""
    flip = cost.shape[0] > cost.shape[1]
    c = cost.T if flip else cost
    rows, cols = c.shape
    best: dict[int, tuple[float, tuple[int, ...]]] = {0: (0.0, ())}
    for i in range(rows):
        step: dict[int, tuple[float, tuple[int, ...]]] = {}
        for mask, (total, chosen) in best.items():
            for j in range(cols):
                if mask >> j & 1:
                    continue
                key, value = mask | 1 << j, total + float(c[i, j])
                if key not in step or value < step[key][0]:
                    step[key] = (value, (*chosen, j))
        best = step
    _, chosen = min(best.values(), key=lambda v: (v[0], v[1]))
    pairs = [(j, i) if flip else (i, j) for i, j in enumerate(chosen)]
    return sorted(pairs)


def match(source: Shape, target: Shape, forced: Sequence[tuple[int, int]] = ()) -> list[RingMatch]:
    """Every ring of both shapes in one RingMatch: level by level down the nesting (parts,
    their holes, the islands in those holes, ...), each ring's inner rings matched only
    with the inner rings of its partner; then the rings without a partner, source first.

    forced : (source ring, target ring) pairs given by hand; each binds the rings around
        them too.
    """
    implied = _implied(source, target, _check_forced(source, target, forced))
    matches: list[RingMatch] = []

    def level(rings_a: list[int], rings_b: list[int]) -> None:
        pairs = _matched(source, target, rings_a, rings_b, implied)
        matches.extend(RingMatch(a, b, c) for a, b, c in pairs)
        for a, b, _ in pairs:
            level(source.inside(a), target.inside(b))

    level(source.inside(-1), target.inside(-1))
    seen_a = {m.source for m in matches}
    seen_b = {m.target for m in matches}
    matches += [RingMatch(r, None) for r in range(len(source.rings)) if r not in seen_a]
    matches += [RingMatch(None, r) for r in range(len(target.rings)) if r not in seen_b]
    return matches


def _implied(source: Shape, target: Shape, forced: list[tuple[int, int]]) -> set[tuple[int, int]]:
    """The forced pairs and the pairs of rings around them, checked one to one."""
    implied: set[tuple[int, int]] = set()
    for a, b in forced:
        x, y = a, b
        while x != -1 or y != -1:
            if x == -1 or y == -1:
                raise CorrespondenceError(
                    f"source {source.describe_ring(a)} and target {target.describe_ring(b)} lie at different "
                    "depths (inside holes of other parts on one side only): they cannot be matched")
            implied.add((x, y))
            x, y = source.container[x], target.container[y]
    for a, b in implied:
        clash = [(x, y) for x, y in implied if (x == a) != (y == b)]
        if clash:
            raise CorrespondenceError(
                f"the given pairs bind source {source.describe_ring(a)} to target {target.describe_ring(b)}"
                f" and source {source.describe_ring(clash[0][0])} to target {target.describe_ring(clash[0][1])}:"
                " each ring can match one ring only")
    return implied


def _matched(source: Shape, target: Shape, rings_a: list[int], rings_b: list[int],
             forced: set[tuple[int, int]]) -> list[tuple[int, int, float]]:
    """(source ring, target ring, cost) of the least-cost assignment between two ring lists."""
    if not rings_a or not rings_b:
        return []
    if len(rings_a) == len(rings_b) == 1:  # nothing to choose: no cost to compute
        return [(rings_a[0], rings_b[0], None)]  # type: ignore[list-item]
    cost = ring_costs(source, target, rings_a, rings_b)
    biased = cost.copy()
    for a, b in forced:
        if a in rings_a and b in rings_b:
            biased[rings_a.index(a), rings_b.index(b)] = FORCED
    return [(rings_a[i], rings_b[j], float(cost[i, j])) for i, j in _assign(biased)]


def _check_forced(source: Shape, target: Shape, forced: Sequence[tuple[int, int]]) -> list[tuple[int, int]]:
    out: list[tuple[int, int]] = []
    for a, b in forced:
        for r, shape, what in ((a, source, "source"), (b, target, "target")):
            if not 0 <= r < len(shape.rings):
                raise CorrespondenceError(f"{what} ring {r} does not exist ({what} has {len(shape.rings)} rings)")
        if source.hole[a] != target.hole[b]:
            raise CorrespondenceError(
                f"source {source.describe_ring(a)} and target {target.describe_ring(b)}: a hole can only"
                " match a hole, and an outer ring an outer ring")
        for other_a, other_b in out:
            if (other_a == a) != (other_b == b):
                raise CorrespondenceError(
                    f"source ring {a} and target ring {b}: each ring can be paired with one ring only"
                    f" (also paired: {other_a} with {other_b})")
        if (a, b) not in out:
            out.append((a, b))
    return out


def vanishing_point(source: Shape, target: Shape, point: FloatArray, forward: bool) -> FloatArray:
    """Where a point of one shape sits in the other, through both shapes' frames: the place
    a ring without a partner grows from or shrinks to."""
    fa, fb = _Frame.of(source), _Frame.of(target)
    return fb.back(fa(point)) if forward else fa.back(fb(point))
