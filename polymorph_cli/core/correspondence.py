"""Stage 1 (paper §5.1): complete a partial correspondence to a full one.

All indices here are into counter-clockwise rings (`ring.Ring.points`).
"""

from __future__ import annotations

from collections.abc import Iterator

import numpy as np

from ..errors import CorrespondenceError
from ..records import record
from ..types import FloatArray, IntArray
from . import geometry

#: A best rotation-aware fit at least this good means "the same shape, turned": the start
#: pair follows the rotation. Below it the shapes differ and the start pair is chosen
#: without rotation, so different upright shapes do not gain a spin...
SIMILAR_FIT = 0.97
#: ... unless turning explains the shapes far better: the turned fit leaves at most this
#: fraction of the upright fit's residual (a glyph of another font, turned: 0.046 against
#: 0.56; L against T turned by 168 degrees only 0.071 against 0.23, so L -> T stays upright).
ROTATION_EVIDENCE = 8.0


@record(frozen=True)
class StartChoice:
    """The automatically chosen start pair and what the choice was based on."""

    source_vertex: int
    target_vertex: int
    rotation: float  # radians, the rotation the fit implies (0 for an upright choice)
    fit: float  # normalised correlation in [0, 1]
    rotation_aware: bool
    similar: bool = False  # the outlines' best turned fit is at least SIMILAR_FIT


#: Indices beyond this cannot be any polygon's (and would not fit an int64 sum).
_INDEX_AT_MOST = 2**53

_PAIRS_MESSAGE = "pairs must be a list of [source, target] vertex index pairs (whole numbers)"


def index_pairs(pairs: object) -> IntArray:
    """(k, 2) int64 from a user's pairs (lists, tuples or arrays): whole numbers only; a
    fraction, a bool, NaN or a ragged row is a CorrespondenceError, not truncated."""
    if isinstance(pairs, np.ndarray) and pairs.dtype.kind in "iu" and pairs.ndim == 2 and pairs.shape[1] == 2:
        values = pairs.reshape(-1).tolist()  # (the common case, without a loop over objects)
    else:
        try:
            rows = [list(row) for row in pairs]  # type: ignore[attr-defined]
        except TypeError:
            raise CorrespondenceError(_PAIRS_MESSAGE) from None
        if any(len(row) != 2 for row in rows):
            raise CorrespondenceError(_PAIRS_MESSAGE)
        values = [v for row in rows for v in row]
        if not all(_whole(v) for v in values):
            raise CorrespondenceError(_PAIRS_MESSAGE)
        values = [int(v) for v in values]
    big = [v for v in values if abs(v) > _INDEX_AT_MOST]
    if big:
        raise CorrespondenceError(f"vertex index {big[0]} is out of range")
    return np.array(values, dtype=np.int64).reshape(-1, 2)


def _whole(v: object) -> bool:
    if isinstance(v, (bool, np.bool_)):
        return False
    if isinstance(v, (int, np.integer)):
        return True
    return isinstance(v, (float, np.floating)) and bool(np.isfinite(v)) and float(v).is_integer()


def first_repeat(values: IntArray) -> int | None:
    """Where in `values` the smallest value that occurs more than once first occurs (None
    if all differ): the pair a "appears in more than one pair" error names."""
    order = np.argsort(values, kind="stable")
    ordered = values[order]
    again = np.flatnonzero(ordered[1:] == ordered[:-1])
    return int(order[again[0]]) if len(again) else None


def check_range(pairs: IntArray, n_p: int, n_q: int) -> None:
    """Raise CorrespondenceError for the first pair with an index outside its polygon."""
    for i, j in pairs:
        if not (0 <= i < n_p):
            raise CorrespondenceError(f"pair {i}:{j}: source index {i} is out of range 0..{n_p - 1}")
        if not (0 <= j < n_q):
            raise CorrespondenceError(f"pair {i}:{j}: target index {j} is out of range 0..{n_q - 1}")


def check_pairs(pairs: IntArray, n_p: int, n_q: int,
                numbers: tuple[IntArray, IntArray] | None = None) -> IntArray:
    """Validate (k, 2) pairs and return them sorted by source index.

    Raises CorrespondenceError for out-of-range, repeated or crossing pairs; `numbers`
    (each ring vertex's number in the input) names vertices as the caller gave them.
    """
    def number(side: int, vertex: int) -> int:
        return int(vertex) if numbers is None else int(numbers[side][vertex])

    pairs = np.asarray(pairs, dtype=np.int64).reshape(-1, 2)
    check_range(pairs, n_p, n_q)
    for col, what in ((0, "source"), (1, "target")):
        if (k := first_repeat(pairs[:, col])) is not None:
            raise CorrespondenceError(f"{what} vertex {number(col, pairs[k, col])} appears in more than one pair")
    pairs = pairs[np.argsort(pairs[:, 0], kind="stable")]
    if len(pairs) >= 3:
        j = pairs[:, 1]
        descents = int(np.sum(geometry.roll(j, -1) < j))
        if descents != 1:
            k = int(np.flatnonzero(geometry.roll(j, -1) < j)[1 if descents > 1 else 0])
            a, b = pairs[k], pairs[(k + 1) % len(pairs)]
            raise CorrespondenceError(
                f"pairs {number(0, a[0])}:{number(1, a[1])} and {number(0, b[0])}:{number(1, b[1])} cross: "
                "pairs must run in the same cyclic order around both polygons"
            )
    return pairs


def _nearest(sorted_values: FloatArray, x: FloatArray) -> IntArray:
    """Index of the nearest entry of `sorted_values` for each x (ties to the lower index)."""
    k = np.searchsorted(sorted_values, x)
    k = np.clip(k, 1, len(sorted_values) - 1)
    left = sorted_values[k - 1]
    right = sorted_values[k]
    return np.where(x - left <= right - x, k - 1, k)


def _segment_params(s: FloatArray, perimeter: float, start: int, count: int) -> FloatArray:
    """Normalised arc length of vertices start .. start + count (cyclic) along the segment."""
    n = len(s)
    idx = start + np.arange(count + 1)
    raw = s[idx % n] + perimeter * (idx // n) - s[start]
    return raw / raw[-1]


COMPLETIONS = ("insert", "closest")


@record(frozen=True, eq=False)
class Completion:
    """A full correspondence: output point k is the point `source_fraction[k]` of the way
    along the source ring's edge from vertex `source[k]` to the next (0: the vertex itself),
    likewise on the target. Both run once around their ring in cyclic order, starting at
    the first pair."""

    source: IntArray
    target: IntArray
    source_fraction: FloatArray
    target_fraction: FloatArray


def complete(p: FloatArray, q: FloatArray, pairs: IntArray, mode: str = "insert") -> Completion:
    """Full correspondence, segment by segment between consecutive pairs.

    Parameters
    ----------
    p, q : (m, 2), (n, 2) arrays
        Counter-clockwise rings.
    pairs : (k, 2) int array, k >= 1
        Validated pairs sorted by source index (`check_pairs`).
    mode : "insert" or "closest"
        ``"closest"``: the paper's closest-vertex rule on normalised arc length; a vertex
        matched to several vertices of the other ring is duplicated. ``"insert"`` (no
        duplicates): vertices that are each other's closest stay matched, and every other
        vertex is matched to a point inserted on the other ring's edge, at the normalised arc
        length that the matched vertices map it to (piecewise linearly). A segment with the
        same number of vertices on both sides whose arc lengths agree within one vertex
        spacing is matched vertex by vertex. Points inserted within rounding of a sharp
        tip's other edge are squeezed along their edge clear of it (`_resolvable`).
    """
    if mode not in COMPLETIONS:
        raise ValueError(f"unknown completion {mode!r}")
    m, n = len(p), len(q)
    parts = []
    for i0, j0, a, b, u, w in _segments(p, q, pairs):
        pa, pb, fa, fb = (_closest if mode == "closest" else _inserted)(u, w)
        keep = ~((pa == a) & (pb == b))  # the closing pair starts the next segment
        parts.append(((i0 + pa[keep]) % m, (j0 + pb[keep]) % n, fa[keep], fb[keep]))
    src, tgt, fs, ft = (np.concatenate(col) for col in zip(*parts, strict=True))
    return Completion(src, tgt, _resolvable(p, src, fs), _resolvable(q, tgt, ft))


#: An inserted point lies at least this many units in the last place of the ring's largest
#: coordinate off the other edge at a sharp vertex of its edge (see `_resolvable`).
RESOLVE_ULPS = 64.0


def _resolvable(ring: FloatArray, edge: IntArray, fraction: FloatArray) -> FloatArray:
    """`fraction`, with the points inserted on an edge squeezed (in order) away from an end
    vertex where the edge and its neighbour there meet at an angle so sharp that a point
    that near the vertex lies within rounding of the neighbour: there the frames at t = 0
    and 1 folded by round-off (a sliver triangle with a point inserted 6e-19 from a tip
    whose angle is 1e-5, in coordinates of 1e-7). Other edges keep their fractions bit for
    bit."""
    inside = fraction > 0
    if not inside.any():
        return fraction
    m = len(ring)
    z = np.ascontiguousarray(ring, dtype=np.float64).view(np.complex128)[:, 0]  # (1-D: fast)
    out_edge = np.roll(z, -1) - z  # from each vertex along its edge
    lengths = np.abs(out_edge)
    unit = out_edge / np.maximum(lengths, 1e-300)
    floor = RESOLVE_ULPS * float(np.spacing(np.abs(ring).max()))

    def least(a: np.ndarray, b: np.ndarray) -> FloatArray:
        """Least fraction of an edge from a vertex where it leaves along unit a and the
        other edge along unit b: none unless they make an acute angle."""
        turn = np.conj(a) * b
        off = np.abs(turn.imag) * lengths  # distance off the other edge per unit fraction
        need = np.divide(floor, off, out=np.full_like(off, 0.5), where=off > 2.0 * floor)
        return np.where((turn.real > 0) & (lengths > 0), need, 0.0)

    # at the start of edge k (vertex k, where the last edge comes in: back along it is
    # -unit[k-1]); at its end (vertex k+1: back along the edge is -unit[k], on along unit[k+1])
    lo = least(unit, -np.roll(unit, 1))
    hi = least(-unit, np.roll(unit, -1))
    first, last = lo[edge], 1.0 - hi[edge]
    crowded = inside & ((fraction < first) | (fraction > last))
    if not crowded.any():
        return fraction
    bad = np.zeros(m, dtype=bool)
    bad[edge[crowded]] = True
    squeeze = inside & bad[edge] & (first < last)
    out = fraction.copy()
    out[squeeze] = first[squeeze] + fraction[squeeze] * (last[squeeze] - first[squeeze])
    return np.minimum(out, np.nextafter(1.0, 0.0))  # (rounded up to 1, it would be the next vertex)


def _segments(p: FloatArray, q: FloatArray,
              pairs: IntArray) -> Iterator[tuple[int, int, int, int, FloatArray, FloatArray]]:
    """For each segment between consecutive pairs: its first pair (i0, j0), its edge counts
    a and b on either ring, and the normalised arc length of its vertices on either ring."""
    m, n = len(p), len(q)
    s_p, len_p = geometry.arc_length_params(p)
    s_q, len_q = geometry.arc_length_params(q)
    k = len(pairs)
    for idx in range(k):
        i0, j0 = (int(v) for v in pairs[idx])
        i1, j1 = (int(v) for v in pairs[(idx + 1) % k])
        a = (i1 - i0) % m or m
        b = (j1 - j0) % n or n
        yield i0, j0, a, b, _segment_params(s_p, len_p, i0, a), _segment_params(s_q, len_q, j0, b)


def _closest(u: FloatArray, w: FloatArray) -> tuple[IntArray, IntArray, FloatArray, FloatArray]:
    """The paper's rule on one segment: each interior vertex to the closest vertex of the
    other side, and vice versa, as (P vertex, Q vertex) pairs sorted along the segment."""
    a, b = len(u) - 1, len(w) - 1
    pa = np.concatenate([[0], np.arange(1, a), _nearest(u, w[1:-1])])
    pb = np.concatenate([[0], _nearest(w, u[1:-1]), np.arange(1, b)])
    key = geometry.sorted_unique(pa * (b + 1) + pb)  # sorted lexicographically by (pa, pb)
    pa, pb = key // (b + 1), key % (b + 1)
    zero = np.zeros(len(pa))
    return pa, pb, zero, zero


def _without(a: int, anchors: IntArray) -> IntArray:
    """1 .. a - 1 without the anchors (in 0 .. a), in order."""
    free = np.ones(a + 1, dtype=bool)
    free[anchors] = False
    free[0] = free[a] = False
    return np.flatnonzero(free)


def _inserted(u: FloatArray, w: FloatArray) -> tuple[IntArray, IntArray, FloatArray, FloatArray]:
    """One segment without duplicates (see `complete`): (P edge, Q edge, P fraction, Q
    fraction) per output point, sorted along the segment, ending with the closing pair."""
    a, b = len(u) - 1, len(w) - 1
    if a == b and _same_spacing(u, w):
        idx = np.arange(a + 1)
        zero = np.zeros(a + 1)
        return idx, idx, zero, zero
    # Anchors: the segment ends and interior vertices that are each other's closest.
    near_w = _nearest(w, u[1:-1])  # for P vertex 1..a-1
    near_u = _nearest(u, w[1:-1])  # for Q vertex 1..b-1
    i = np.arange(1, a)
    mutual = (near_w >= 1) & (near_w <= b - 1)
    mutual[mutual] = near_u[near_w[mutual] - 1] == i[mutual]
    anchor_p = np.concatenate([[0], i[mutual], [a]])
    anchor_q = np.concatenate([[0], near_w[mutual], [b]])
    free_p = _without(a, anchor_p)
    free_q = _without(b, anchor_q)
    # Every output point as (arc length on P, arc length on Q); the anchors map between them.
    sp = np.concatenate([u[anchor_p], u[free_p], np.interp(w[free_q], w[anchor_q], u[anchor_p])])
    sq = np.concatenate([w[anchor_q], np.interp(u[free_p], u[anchor_p], w[anchor_q]), w[free_q]])
    real_p = np.concatenate([anchor_p, free_p, np.full(len(free_q), -1)])
    real_q = np.concatenate([anchor_q, np.full(len(free_p), -1), free_q])
    order = np.lexsort((real_q, real_p, sq, sp))  # (vertices at one place in their order)
    sp, sq, real_p, real_q = sp[order], sq[order], real_p[order], real_q[order]
    # A free vertex of each side that the anchors map exactly onto each other: one pair.
    # Two vertices of one side at the same place (an edge below rounding of the arc
    # length) stay two: each is an input vertex, which the ends must hold.
    same = np.flatnonzero((sp[1:] == sp[:-1]) & (sq[1:] == sq[:-1]))
    if len(same):
        keep = np.ones(len(sp), dtype=bool)
        for k in same.tolist():
            if keep[k] and min(real_p[k], real_p[k + 1]) < 0 and min(real_q[k], real_q[k + 1]) < 0:
                real_p[k] = max(real_p[k], real_p[k + 1])
                real_q[k] = max(real_q[k], real_q[k + 1])
                keep[k + 1] = False
        sp, sq, real_p, real_q = sp[keep], sq[keep], real_p[keep], real_q[keep]
    ep, fp = _on_edges(u, sp, real_p)
    eq, fq = _on_edges(w, sq, real_q)
    return ep, eq, fp, fq


def _same_spacing(u: FloatArray, w: FloatArray) -> bool:
    """Equally many vertices spaced alike: every edge within a factor 2 of its partner's
    share of the segment, and arc lengths within one mean spacing. Rounding a turned copy
    moves arc lengths by a fraction of a spacing, enough for the closest-vertex rule to
    duplicate, while vertex by vertex is the exact match."""
    du, dw = np.diff(u), np.diff(w)
    alike = np.all((dw <= 2.0 * du) & (du <= 2.0 * dw))
    return bool(alike and np.abs(u - w).max() * len(du) <= 1.0)


def _on_edges(knots: FloatArray, at: FloatArray, vertex: IntArray) -> tuple[IntArray, FloatArray]:
    """Edge index and fraction along it of arc-length parameters `at` (vertex >= 0: that
    vertex exactly)."""
    edge = np.clip(np.searchsorted(knots, at, side="right") - 1, 0, len(knots) - 2)
    frac = (at - knots[edge]) / (knots[edge + 1] - knots[edge])
    real = vertex >= 0
    edge[real] = vertex[real]
    frac[real] = 0.0
    return edge, np.clip(frac, 0.0, np.nextafter(1.0, 0.0))


#: Feature matching (beyond the paper, which completes by arc length alone): a vertex's
#: turn is the turning of the outline within this fraction of the perimeter either side
#: (a rounded corner drawn with many vertices turns as much as a sharp one) ...
FEATURE_WINDOW = 0.03
#: ... and it is a feature (a corner, or the tip of a spike or a finger) where that turn
#: exceeds this (radians) and is the largest within its window ...
FEATURE_TURN = 0.5
#: ... the sharpest this many of a ring at most.
FEATURE_COUNT = 128
#: Matching two features this far apart in normalised arc length along their segment costs
#: weight * gap^2: a gap of a tenth of the segment costs as much as turns 1 radian apart.
DRIFT_WEIGHT = 100.0
#: ... and features whose places on the coarsest (convex) level lie apart cost this times
#: their squared distance, the source's turned by the pair's rotation, both about their
#: centroids in units of their rms radius: the global rotation is taken from that level,
#: so matches far apart there turn the morph (L into T turned by 37 degrees without this).
POSITION_WEIGHT = 3.0


def _turns(p: FloatArray) -> FloatArray:
    """The turn of the outline at each vertex, in (-pi, pi], positive to the left."""
    e, _ = geometry.edge_vectors(p)
    heading = np.arctan2(e[:, 1], e[:, 0])
    return geometry.wrap_angle(heading - geometry.roll(heading, 1))


def features(p: FloatArray) -> tuple[IntArray, FloatArray]:
    """(vertices, turns) of the ring's features, sorted by vertex: where the turning within
    FEATURE_WINDOW of the perimeter either side exceeds FEATURE_TURN, at the vertex where
    that turning weighted by a triangle over the window peaks, none within a window of
    another (at most FEATURE_COUNT, the sharpest)."""
    s, perimeter = geometry.arc_length_params(p)
    if not perimeter > 0:
        return np.zeros(0, dtype=np.int64), np.zeros(0)
    u = s / perimeter
    turn = _turns(p)
    # Turning within the window, from sums over three laps (the window wraps round); where
    # they peak is found from turns weighted by a triangle over the window, which peaks at
    # the corner itself (a box's sum is as large a few vertices either side).
    laps = np.concatenate([u - 1.0, u, u + 1.0])
    turns = np.tile(turn, 3)
    total = np.concatenate([[0.0], np.cumsum(turns)])
    moment = np.concatenate([[0.0], np.cumsum(turns * laps)])
    lo = np.searchsorted(laps, u - FEATURE_WINDOW, side="left")
    n = len(p)
    # (after each vertex's own place on the middle lap: laps runs below 0, from 0, from 1;
    # a closing edge below rounding of the perimeter puts the last u at 1.0, on the next lap)
    mid = n + 1 + np.arange(n) if np.all(u[1:] > u[:-1]) and u[-1] < 1.0 else np.searchsorted(laps, u, side="right")
    hi = np.searchsorted(laps, u + FEATURE_WINDOW, side="right")
    windowed = total[hi] - total[lo]
    before, after = total[mid] - total[lo], total[hi] - total[mid]
    size = np.abs(before + after - (u * (before - after) - (moment[mid] - moment[lo]) + (moment[hi] - moment[mid]))
                  / FEATURE_WINDOW)
    candidates = np.flatnonzero(np.abs(windowed) > FEATURE_TURN)
    order = candidates[np.argsort(-size[candidates], kind="stable")]  # the sharpest first
    taken: list[int] = []
    blocked = np.zeros(n, dtype=bool)
    at = 0
    while len(taken) < FEATURE_COUNT:
        # The next candidate not blocked, found by one pass (a winding outline has nearly
        # every vertex a candidate: 19,000 of a 20,000-vertex flower, one by one 6 ms).
        free = np.flatnonzero(~blocked[order[at:]])
        if not len(free):
            break
        at += int(free[0])
        k = int(order[at])
        taken.append(k)
        blocked[np.arange(lo[k], hi[k]) % n] = True  # nothing else within its window
        at += 1
    chosen = np.sort(np.array(taken, dtype=np.int64))
    return chosen, windowed[chosen]


def _match(up: FloatArray, tp: FloatArray, uq: FloatArray, tq: FloatArray,
           apart: np.ndarray | None = None) -> list[tuple[int, int]]:
    """The least-cost order-keeping matching of two sequences of features (positions u in
    their segment, turns t): a matched pair costs the squared difference of the turns plus
    DRIFT_WEIGHT times the squared gap in position, a feature left unmatched its squared
    turn (it is matched to a point where the other outline runs straight). By dynamic
    programming, row by row; (index in up, index in uq) pairs in order. `apart` (m, n):
    a further cost of each match."""
    m, n = len(up), len(uq)
    if m == 0 or n == 0:
        return []
    skip_q = np.concatenate([[0.0], np.cumsum(tq * tq)])  # leaving target features 1..j unmatched
    row = skip_q.copy()
    diagonal = np.zeros((m + 1, n + 1), dtype=bool)
    leftward = np.zeros((m + 1, n + 1), dtype=bool)
    leftward[0, 1:] = True
    for i in range(1, m + 1):
        paired = row[:-1] + (tp[i - 1] - tq) ** 2 + DRIFT_WEIGHT * (up[i - 1] - uq) ** 2
        if apart is not None:
            paired += apart[i - 1]
        best = row + tp[i - 1] ** 2  # source feature i unmatched
        diagonal[i, 1:] = paired < best[1:]
        best[1:][diagonal[i, 1:]] = paired[diagonal[i, 1:]]
        # then target features unmatched along the row: min over k <= j of best[k] + skips k+1..j
        relative = best - skip_q
        running = np.minimum.accumulate(relative)
        leftward[i] = running < relative
        row = running + skip_q
    pairs: list[tuple[int, int]] = []
    i, j = m, n
    while i > 0 or j > 0:
        if leftward[i, j]:
            j -= 1
        elif diagonal[i, j]:
            pairs.append((i - 1, j - 1))
            i, j = i - 1, j - 1
        else:
            i -= 1
    return pairs[::-1]


def align(p: FloatArray, q: FloatArray, pairs: IntArray, rotation: float | None = None,
          p_coarse: FloatArray | None = None, q_coarse: FloatArray | None = None) -> IntArray:
    """`pairs` (validated, sorted by source vertex: `check_pairs`) with the features of both
    rings matched in every segment between consecutive pairs (`features`, `_match`), so that
    corners, tips and notches meet their counterparts instead of whatever arc length puts
    there; sorted by source vertex. `rotation`: the turn the pair is taken to make (None:
    the one the pairs make about the centroids); `p_coarse`, `q_coarse`: each vertex's
    place on the coarsest level (see POSITION_WEIGHT; the rings themselves if not given)."""
    m, n = len(p), len(q)
    fp, tp = features(p)
    fq, tq = features(q)
    zp, zq = _as_complex(p if p_coarse is None else p_coarse), _as_complex(q if q_coarse is None else q_coarse)
    if rotation is None:
        rotation = float(np.angle(np.vdot(zp[pairs[:, 0]], zq[pairs[:, 1]])))
    rp, rq = (max(float(np.sqrt(np.mean(np.abs(z) ** 2))), 1e-300) for z in (zp, zq))
    apart = POSITION_WEIGHT * np.abs(zq[fq][None, :] / rq - zp[fp][:, None] * (np.exp(1j * rotation) / rp)) ** 2
    found = [pairs]
    for i0, j0, a, b, u, w in _segments(p, q, pairs):
        offset_p, offset_q = (fp - i0) % m, (fq - j0) % n
        inside_p, inside_q = np.flatnonzero((offset_p > 0) & (offset_p < a)), np.flatnonzero((offset_q > 0) & (offset_q < b))
        inside_p = inside_p[np.argsort(offset_p[inside_p])]
        inside_q = inside_q[np.argsort(offset_q[inside_q])]
        matched = _match(u[offset_p[inside_p]], tp[inside_p], w[offset_q[inside_q]], tq[inside_q],
                         apart[np.ix_(inside_p, inside_q)])
        if matched:
            a_idx, b_idx = (np.array(x, dtype=np.int64) for x in zip(*matched, strict=True))
            found.append(np.stack([fp[inside_p[a_idx]], fq[inside_q[b_idx]]], axis=1))
    out = np.concatenate(found)
    return out[np.argsort(out[:, 0], kind="stable")]


def resample(p: FloatArray, count: int, values: FloatArray | None = None) -> FloatArray:
    """`count` points evenly spaced by arc length of p, the first at vertex 0; with `values`
    ((n, 2), one per vertex), those are interpolated at the same parameters instead."""
    s, perimeter = geometry.arc_length_params(p)
    v = p if values is None else values
    closed = np.vstack([v, v[:1]])
    knots = np.concatenate([s, [perimeter]])
    at = np.arange(count) * (perimeter / count)
    x = np.interp(at, knots, closed[:, 0])
    y = np.interp(at, knots, closed[:, 1])
    return np.stack([x, y], axis=1)


def _as_complex(p: FloatArray) -> np.ndarray:
    c = geometry.area_centroid(p)
    return (p[:, 0] - c[0]) + 1j * (p[:, 1] - c[1])


#: Arc-length misses (parts of the perimeter) closer than this are equal: their order is
#: rounding's (star-to-cross's source vertices 2 and 8 miss by 0.0124999315872555 and
#: ...5635; an ulp more in one edge length swapped them, and the morph turned the other way).
TIE = 1e-9


def _pick(score: FloatArray, angle: FloatArray) -> int:
    """Best score; among near-ties (symmetric shapes) the smallest rotation."""
    best = score.max()
    near = np.flatnonzero(score >= best - 1e-9 * max(abs(best), 1.0))
    return int(near[np.argmin(np.abs(angle[near]))])


def _correlation(zp: np.ndarray, zq: np.ndarray) -> np.ndarray:
    """Normalised sum_k zq[k + s] conj(zp[k]) for every cyclic shift s, by FFT."""
    corr = np.fft.ifft(np.fft.fft(zq) * np.conj(np.fft.fft(zp)))
    # (root by root: the product of the two squared norms overflows past 1e77 coordinates)
    return corr / (np.sqrt(np.vdot(zp, zp).real) * np.sqrt(np.vdot(zq, zq).real))


def choose_start(
    p: FloatArray,
    q: FloatArray,
    p_coarse: FloatArray | None = None,
    q_coarse: FloatArray | None = None,
    samples: int = 1024,
    rotation: float | None = None,
) -> StartChoice:
    """Choose the target vertex to pair with source vertex 0, by FFT cross-correlation over
    every cyclic shift of arc-length resamplings (O(N log N)).

    If the shapes are near-similar (rotation-aware fit |correlation| >= SIMILAR_FIT) or the
    turned fit is far better than the upright one (ROTATION_EVIDENCE), the best
    rotation-aware shift is taken, so a turned copy is recognised. Otherwise the shift
    whose low-resolution polygons (`p_coarse`, `q_coarse`: the convex evolution level, per
    vertex) agree best without rotation (real part), so that the global rotation the
    interpolation derives from those same vectors stays small and upright pairs of
    different shapes do not spin.

    With `rotation` given (a ring of a shape whose other rings turn by it), the best shift
    upright relative to that rotation is taken.
    """
    if rotation is None:
        return _choose_start(p, q, p_coarse, q_coarse, samples, upright=False)
    # Turn the target back by the rotation and take the best upright shift against it.
    back = np.array([[np.cos(rotation), np.sin(rotation)], [-np.sin(rotation), np.cos(rotation)]])
    start = _choose_start(p, q @ back.T, p_coarse, None if q_coarse is None else q_coarse @ back.T,
                          samples, upright=True)
    return StartChoice(start.source_vertex, start.target_vertex, rotation, start.fit, rotation != 0.0, start.similar)


def _choose_start(p: FloatArray, q: FloatArray, p_coarse: FloatArray | None, q_coarse: FloatArray | None,
                  samples: int, upright: bool) -> StartChoice:
    m, n = len(p), len(q)
    count = int(min(samples, max(64, 2 * max(m, n))))
    corr = _correlation(_as_complex(resample(p, count)), _as_complex(resample(q, count)))
    angle = np.angle(corr)
    aware = _pick(np.abs(corr), angle)
    residual_turned = 1.0 - float(np.abs(corr[aware]))
    residual_upright = 1.0 - float(corr.real.max())
    rotation_aware = not upright and (residual_turned <= 1.0 - SIMILAR_FIT or (
        residual_upright >= ROTATION_EVIDENCE * residual_turned
    ))
    if rotation_aware:
        score, shift = np.abs(corr), aware
    else:
        if p_coarse is not None and q_coarse is not None:
            corr = _correlation(
                _as_complex(resample(p, count, p_coarse)), _as_complex(resample(q, count, q_coarse))
            )
        score = corr.real
        shift = _pick(score, np.zeros(count))
    # Parabolic refinement of the peak to a fraction of a sample.
    y0, y1, y2 = score[(shift - 1) % count], score[shift], score[(shift + 1) % count]
    denom = y0 - 2 * y1 + y2
    frac = 0.5 * (y0 - y2) / denom if denom < 0 else 0.0
    offset = ((shift + float(np.clip(frac, -0.5, 0.5))) / count) % 1.0
    s_p, len_p = geometry.arc_length_params(p)
    s_q, len_q = geometry.arc_length_params(q)
    w = np.concatenate([s_q / len_q, [1.0]])
    if m == n:
        i0 = 0
        j0 = int(_nearest(w, np.array([offset]))[0]) % n
        j0 = _refine_equal_counts(p, q, j0, rotation_aware, window=2 * n // count + 2)
    else:
        # The vertex pair that realises the best arc-length offset most closely; of pairs
        # that do so equally but for rounding (a symmetric shape's), the first source vertex.
        want = (s_p / len_p + offset) % 1.0
        near = _nearest(w, want)
        miss = np.abs(w[near] - want)
        i0 = int(np.flatnonzero(miss <= miss.min() + TIE)[0])
        j0 = int(near[i0]) % n
    if not rotation_aware:
        rotation = 0.0
    elif m == n:  # exact, from the vertices themselves
        rotation = float(np.angle(np.vdot(_as_complex(p), _as_complex(geometry.roll(q, -j0, axis=0)))))
    else:
        rotation = float(angle[shift])
    return StartChoice(
        source_vertex=i0,
        target_vertex=j0,
        rotation=rotation,
        fit=float(score[shift]),
        rotation_aware=rotation_aware,
        similar=residual_turned <= 1.0 - SIMILAR_FIT,
    )


#: Shifts times vertices up to which the shifts near the estimate are summed directly; past
#: it every shift is taken by FFT (20k vertices, 83 shifts: 50 ms direct, 3 ms by FFT).
DIRECT_SHIFTS_UP_TO = 250_000


def _refine_equal_counts(
    p: FloatArray, q: FloatArray, j0: int, rotation_aware: bool, window: int
) -> int:
    """With equal vertex counts, test the vertex shifts near the estimate exactly."""
    n = len(q)
    zp, zq = _as_complex(p), _as_complex(q)
    shifts = (j0 + np.arange(-window, window + 1)) % n
    shifts = geometry.sorted_unique(shifts)
    if len(shifts) * n <= DIRECT_SHIFTS_UP_TO:
        idx = (shifts[:, None] + np.arange(n)[None, :]) % n
        corr = (zq[idx] * np.conj(zp)[None, :]).sum(axis=1)
    else:  # every shift by FFT: O(n log n) where the direct sums cost shifts x n
        corr = np.fft.ifft(np.fft.fft(zq) * np.conj(np.fft.fft(zp)))[shifts]
    score = np.abs(corr) if rotation_aware else corr.real
    angle = np.angle(corr) if rotation_aware else np.zeros(len(shifts))
    return int(shifts[_pick(score, angle)])
