"""Beyond the paper: a fold repair that is local in space and continuous in time.

Where the correspondence itself folds (dissimilar pairs), some intermediate frames cross
themselves. The repair smooths only the vertices near a fold, by a masked backward-Euler
step of curvature flow, (M + tau K) p = M p0, with the flow time tau a per-edge field that
falls off smoothly (in vertex index) around the fold and is zero elsewhere; curvature flow
removes small loops and folds first.

How much, and where, is decided once per pair at probe times that depend on the pair
only, never on the frames asked for:

* a grid k / PROBES, bisected (REFINE times) where a fold begins or ends between two
  probes or its need changes more than JUMP-fold;
* at each probe whose raw frame crosses, the least repair found: every cluster of fold
  vertices climbs its own geometric ladder of strengths while crossings remain within its
  reach, each spread over a smooth bump in index; at a simple probe (and at t = 0 and 1)
  nothing;
* between consecutive probes each probe's per-vertex amounts hold for three quarters of the
  interval and fade smoothly over the last quarter, the larger winning, in log-strength
  (the look of a smoothing changes with the log of its strength, so a linear fade would
  jump);
* where this blend leaves the frame at the half or quarter points of an interval next to a
  fold crossing, that frame becomes a probe too (VERIFY levels).

So the correction is a continuous function of t, zero at both ends, and the frame at a
given t is the same however many frames are asked for. A frame that still crosses (a fold
that lives between probes) gets a repair of its own by the same ladder: the last resort,
counted in `FoldRepair.fallbacks`, and not continuous with its neighbours.
"""

from __future__ import annotations

from collections.abc import Callable, Iterable
from dataclasses import dataclass

import numpy as np

from ..types import BoolArray, FloatArray, IntArray
from . import geometry
from .evolution import implicit_step

PROBES = 16  # probe times k / PROBES
REFINE = 3  # bisections of a probe interval where a fold begins or ends ...
JUMP = 4.0  # ... or its need changes more than this factor
VERIFY = 2  # levels of bisection at which the blend is checked (and probed where it fails)
FIRST_STRENGTH = 0.05  # flow time of the first rung, in squared mean edges
GROWTH = 2.0  # each rung this many times the last
RUNGS = 28
CLUSTER_GAP = 8  # fold vertices further apart than this (in vertices) climb ladders of their own
SAFETY = 1.25  # a probe's need times this: frames between probes may need a little more
FLOOR = FIRST_STRENGTH / GROWTH**2  # log-strength blending is linear below this strength


@dataclass(frozen=True)
class Need:
    """At probe time `t`, the per-vertex strengths `amount` (M,) found around its folds;
    `strength` is the largest."""

    t: float
    amount: FloatArray

    @property
    def strength(self) -> float:
        return float(self.amount.max())


def _bump(x: FloatArray) -> FloatArray:
    """(1 - x^2)^2 on |x| < 1, else 0: smooth, with a flat top and a soft edge."""
    y = np.clip(1.0 - x * x, 0.0, None)
    return y * y


def _radius(strength: float) -> float:
    """Reach in vertices of a flow of this strength: its diffusion length plus a margin."""
    return 4.0 + 3.0 * np.sqrt(strength)


def _fold_sites(frame: FloatArray) -> IntArray:
    """Vertices at the ends of crossing edges."""
    return _ends(geometry.crossing_edges(frame), len(frame))


def _ends(pairs: IntArray, m: int) -> IntArray:
    if len(pairs) == 0:
        return np.zeros(0, dtype=np.int64)
    return np.unique(np.concatenate([pairs.ravel(), pairs.ravel() + 1]) % m)


class _Crossings:
    """Crossings of repaired versions of one frame: the frame's own edges go into one STRtree
    once; each repair tests only the edges it moved, against the unmoved edges in that tree
    and against each other."""

    def __init__(self, frame: FloatArray) -> None:
        import shapely

        self.tree = shapely.STRtree(shapely.linestrings(np.stack([frame, np.roll(frame, -1, axis=0)], axis=1)))

    def sites(self, repaired: FloatArray, moved_vertex: BoolArray) -> IntArray:
        """Fold vertices of `repaired`, which equals the frame except at `moved_vertex`."""
        import shapely

        m = len(repaired)
        nxt = np.roll(repaired, -1, axis=0)
        moved = np.flatnonzero(moved_vertex | np.roll(moved_vertex, -1))  # edges with a moved end
        if len(moved) == 0:
            return np.zeros(0, dtype=np.int64)
        mine = shapely.linestrings(np.stack([repaired[moved], nxt[moved]], axis=1))
        k, j = self.tree.query(mine)  # against the frame's edges: valid where j did not move
        still = ~np.isin(j, moved)
        i, j = moved[k[still]], j[still]
        k2, l2 = shapely.STRtree(mine).query(mine)
        i, j = np.concatenate([i, moved[k2]]), np.concatenate([j, moved[l2]])
        i, j = np.minimum(i, j), np.maximum(i, j)
        apart = (i < j) & (j - i != 1) & ~((i == 0) & (j == m - 1))
        i, j = i[apart], j[apart]
        hit = geometry.segments_meet(repaired[i], nxt[i], repaired[j], nxt[j])
        pairs = np.concatenate([np.stack([i[hit], j[hit]], axis=1), geometry.fold_backs(repaired)])
        return _ends(pairs, m)


def smooth(frame: FloatArray, amount: FloatArray) -> FloatArray:
    """The frame after one masked implicit curvature-flow step: vertex amounts (M,) in
    squared mean edges; vertices away from every weighted edge are returned bit for bit."""
    tau_edge = 0.5 * (amount + np.roll(amount, -1))
    moving = (tau_edge > 0) | (np.roll(tau_edge, 1) > 0)
    if not moving.any():
        return frame
    lengths = geometry.edge_lengths(frame)
    mean = float(lengths.mean())
    stepped = implicit_step(frame, tau_edge * mean * mean, np.maximum(lengths, 1e-9 * mean))
    out = frame.copy()
    out[moving] = stepped[moving]
    return out


def _clusters(sites: IntArray, m: int) -> tuple[IntArray, IntArray]:
    """Fold vertices as cyclic runs (first vertex, length) with gaps of more than
    CLUSTER_GAP between them."""
    sites = np.unique(sites % m)
    gaps = (np.roll(sites, -1) - sites) % m
    if len(sites) == 1:
        gaps = np.array([m])
    ends = np.flatnonzero(gaps > CLUSTER_GAP)
    if len(ends) == 0:  # fold vertices all round the ring
        return np.array([0]), np.array([m])
    first = sites[(ends + 1) % len(sites)]
    last = sites[np.roll(ends, -1)]
    return first, (last - first) % m + 1


def _distance_to_runs(points: IntArray, first: IntArray, length: IntArray, m: int) -> FloatArray:
    """(P, C) cyclic distance in vertices from each point to each run (0 inside it)."""
    offset = (points[:, None] - first[None, :]) % m  # 0 .. m-1 past the run's start
    after = offset - (length[None, :] - 1)
    inside = after <= 0
    return np.where(inside, 0, np.minimum(after, m - offset)).astype(np.float64)


def _run_masks(m: int, first: IntArray, length: IntArray, strength: FloatArray) -> FloatArray:
    """(M,) largest of every run's bump, each over a window of its own reach."""
    amount = np.zeros(m)
    for f, n, s in zip(first.tolist(), length.tolist(), strength.tolist(), strict=True):
        reach = int(np.ceil(_radius(s)))
        idx = np.arange(f - reach, f + n + reach) % m if n + 2 * reach < m else np.arange(m)
        d = _distance_to_runs(idx, np.array([f]), np.array([n]), m)[:, 0]
        np.maximum.at(amount, idx, s * _bump(d / _radius(s)))
    return amount


def _ladder(frame: FloatArray) -> tuple[FloatArray, FloatArray, bool]:
    """The least repair found that makes `frame` simple: (repaired frame, per-vertex
    amounts, success). Each run of fold vertices climbs its own ladder, and
    only while crossings remain within its reach, so an easy fold is not smoothed as hard as
    the hardest one."""
    m = len(frame)
    sites = _fold_sites(frame)
    if len(sites) == 0:  # GEOS saw a touch our candidate test did not: repair everywhere
        sites = np.arange(m)
    first, length = _clusters(sites, m)
    strength = np.full(len(first), FIRST_STRENGTH)
    crossings = _Crossings(frame)
    top = FIRST_STRENGTH * GROWTH ** (RUNGS - 1)
    amount = np.zeros(m)
    repaired = frame
    for _ in range(2 * RUNGS):
        amount = _run_masks(m, first, length, strength)
        repaired = smooth(frame, amount)
        if geometry.is_simple(repaired):
            return repaired, amount, True
        # Edges nothing moved cross only where they crossed before, inside some reach.
        left = crossings.sites(repaired, np.any(repaired != frame, axis=1))
        if len(left) == 0:
            left = np.arange(m)
        reach = _distance_to_runs(left, first, length, m) <= np.array([_radius(x) for x in strength])
        climb = reach.any(axis=0) & (strength < top)
        strength[climb] *= GROWTH
        fresh = left[~reach.any(axis=1)]
        if len(fresh):
            f2, n2 = _clusters(fresh, m)
            first, length = np.concatenate([first, f2]), np.concatenate([length, n2])
            strength = np.concatenate([strength, np.full(len(f2), FIRST_STRENGTH)])
        elif not climb.any():
            break
    return repaired, amount, False


def _smoothstep(x: float) -> float:
    x = min(max(x, 0.0), 1.0)
    return x * x * (3.0 - 2.0 * x)


def _differ(a: Need | None, b: Need | None) -> bool:
    if a is None or b is None:
        return (a is None) != (b is None)
    return max(a.strength, b.strength) > JUMP * min(a.strength, b.strength)


class FoldRepair:
    """Needs found at the probe times of one pair's raw frames, and the repair they imply.

    raw : callable, (F,) times -> iterable of F raw (M, 2) frames.
    """

    def __init__(self, raw: Callable[[FloatArray], Iterable[FloatArray]]) -> None:
        self.unresolved = 0  # probes no rung could untangle
        self.fallbacks = 0  # frames that needed a repair of their own
        grid = np.arange(1, PROBES) / PROBES
        found: dict[float, Need | None] = {0.0: None, 1.0: None}
        found.update(zip(grid.tolist(), (self._need(t, f) for t, f in zip(grid, raw(grid), strict=True)),
                         strict=True))
        # Where a fold begins or ends between two probes, or its need changes more than
        # JUMP-fold, bisect towards the change.
        times = sorted(found)
        todo = [(lo, hi, 0) for lo, hi in zip(times[:-1], times[1:], strict=True)]
        while todo:
            lo, hi, depth = todo.pop()
            if depth < REFINE and _differ(found[lo], found[hi]):
                mid = 0.5 * (lo + hi)
                found[mid] = self._need(mid, next(iter(raw(np.array([mid])))))
                todo += [(lo, mid, depth + 1), (mid, hi, depth + 1)]
        self._settle(found)
        # The blend is checked at the half (and quarter) points of every interval next to a
        # fold; where it leaves the frame crossing, that frame becomes a probe too.
        todo = [(lo, hi, 0) for lo, hi, a, b in self._intervals() if a is not None or b is not None]
        while todo:
            lo, hi, depth = todo.pop()
            mid = 0.5 * (lo + hi)
            frame = next(iter(raw(np.array([mid]))))
            if not geometry.is_simple(smooth(frame, self.amount(mid, len(frame)))):
                found[mid] = self._need(mid, frame)
                self._settle(found)
            if depth + 1 < VERIFY:
                todo += [(lo, mid, depth + 1), (mid, hi, depth + 1)]

    def _settle(self, found: dict[float, Need | None]) -> None:
        self.times = np.array(sorted(found))
        self.needs = [found[t] for t in self.times.tolist()]

    def _intervals(self) -> list[tuple[float, float, Need | None, Need | None]]:
        t = self.times.tolist()
        return list(zip(t[:-1], t[1:], self.needs[:-1], self.needs[1:], strict=True))

    def _need(self, t: float, frame: FloatArray) -> Need | None:
        if geometry.is_simple(frame):
            return None
        _, amount, resolved = _ladder(frame)
        if not resolved:
            self.unresolved += 1
        return Need(float(t), SAFETY * amount)

    @property
    def crossing_probes(self) -> list[Need]:
        return [n for n in self.needs if n is not None]  # type: ignore[misc]

    def _level(self, k: int, m: int) -> FloatArray:
        need = self.needs[k]
        if need is None:
            return np.zeros(m)
        return np.log1p(need.amount / FLOOR)

    def amount(self, t: float, m: int) -> FloatArray:
        """(M,) strengths at time t: continuous in t, zero at t = 0 and 1 and wherever the
        probes either side are simple."""
        k = int(np.clip(np.searchsorted(self.times, t, side="right") - 1, 0, len(self.times) - 2))
        if self.needs[k] is None and self.needs[k + 1] is None:
            return np.zeros(m)
        x = float(np.clip((t - self.times[k]) / (self.times[k + 1] - self.times[k]), 0.0, 1.0))
        # Each probe's level holds for three quarters of the interval and fades smoothly over
        # the last; the larger wins, so between two folding probes both are fully repaired.
        keep = 1.0 - _smoothstep(4.0 * x - 3.0)
        rise = _smoothstep(4.0 * x)
        level = np.maximum(keep * self._level(k, m), rise * self._level(k + 1, m))
        return FLOOR * np.expm1(level)

    def __call__(self, frame: FloatArray, t: float) -> FloatArray:
        repaired = smooth(frame, self.amount(t, len(frame)))
        if 0.0 < t < 1.0 and not geometry.is_simple(repaired):
            self.fallbacks += 1
            repaired = _ladder(repaired)[0]
        return repaired
