"""Beyond the paper: a fold repair that is local in space and continuous in time.

Where the correspondence itself folds (dissimilar pairs), some intermediate frames cross
themselves. The repair smooths only the vertices near a fold, by masked backward-Euler
steps of curvature flow, (M + tau K) p = M p0, with the flow time tau a per-edge field that
falls off smoothly (in vertex index) around the fold and is zero elsewhere; curvature flow
removes small loops and folds first. The flow time is taken in SUBSTEPS steps: one large
masked step is not monotone in its strength (on spiral-to-comb strengths up to 100 made a
frame simple, 100-3000 did not, 3000 and up did, so a probe needed a blob: 16,384), and
split into eight steps it is nearly so (at most 64 there).

How much, and where, is decided once per pair at probe times that depend on the pair
only, never on the frames asked for:

* a grid k / PROBES, bisected (REFINE times) where a fold begins or ends between two
  probes or its need changes more than JUMP-fold;
* at each probe whose raw frame crosses, the least repair found: fold vertices climb a
  geometric ladder of strengths while crossings remain within their reach, unless their
  ring is already a speck (COLLAPSED; rings that are points are no part of a frame's
  crossings), and step down half a rung at the end if the frame stays simple; each run of
  them spread over a smooth bump in index; runs nearer each other than MERGE reaches climb
  as one (apart, neighbouring probes' ladders stopped at unrelated rungs, 8 / 128 / 64,
  and the blend between them wobbled); at a simple probe (and at t = 0 and 1) nothing;
* each probe's per-vertex amounts fade in and out around it, smoothly and geometrically (at a
  steady rate in log-strength, eased over the first and last EASE of the way, from the need
  down to FLOOR, then to nothing; that profile to the power 1 / FADE_POWER), over LOG_FADE
  of t per halving: a strong need comes and
  goes over many frames, a weak one over a few (at least FADE_MIN). Only t = 0 and 1 cut a
  fade short (nothing reaches past them); a fade cut off at the first or last fold instead
  made the strong needs there come and go within two or three frames (spiral-to-comb popped
  0.088 of its diagonal). So frames a little before and after the folds are smoothed a
  little; the largest amount wins;
* between two neighbouring probes that both fold, each vertex keeps at least the lesser of
  their needs (the fades of similar needs dip between them);
* where this blend leaves the frame at the half, quarter or eighth points of an interval
  next to a fold crossing, that frame becomes a probe too (VERIFY levels), and so does a
  frame of a finer scan of small folding frames (`probe_count`) that folds where the blend
  leaves it; these checks are repeated while they add probes (VERIFY_ROUNDS).

Where t = 0 (or 1) cuts the fades of strong needs short, the needs come in steeply from
the end, and a smoothing that grows turns each vertex's path as well (a weak one moves a
vertex across its outline, a strong one along it): at-to-a popped 0.095 of its diagonal.
So the repair has two levels. The first, as above, is held before the strongest such need
at or before t = 1/2 (`ends`; likewise after the strongest at or after 1/2): there the
frame is smoothed as at that need's time and moved u (2 - u) of the way, u rising from 0 at
t = 0 to 1 there, so each vertex moves steadily along one path. What still folds there (a
part of the way is no repair), or between the first level's probes, is the second level's:
a repair of its own, probed the same way on the first level's frames, at its probes and at
the first level's folds (`refine`; at-to-a 0.064, spiral-to-comb 0.021, from 0.044).

So the correction is a continuous function of t, zero at both ends, and the frame at a
given t is the same however many frames are asked for. A frame that still crosses (a fold
that lives between probes) gets a repair of its own by the same ladder: the last resort,
counted in `FoldRepair.fallbacks`, and not continuous with its neighbours.
"""

from __future__ import annotations

import sys
from collections.abc import Callable, Iterable, Iterator
from typing import Protocol

import numpy as np

from ..records import record
from ..types import BoolArray, FloatArray, IntArray
from . import geometry
from .evolution import PYTHON_SOLVE_UP_TO, implicit_step, solve_tridiagonal_spd
from .geometry import Layout

#: Probe times k / PROBES, as np.linspace(0, 1, PROBES + 1) makes them: the inner frames of
#: a default morph (21 frames), so a pair that folds nowhere hands its probe frames on as
#: those frames (`take_frames`) instead of making them twice. (Against 16 probes the samples
#: keep their crossings, popping and detail, but hand-to-turned-comb pops 0.022 against 0.017
#: and at-to-a 0.095 against 0.101.)
PROBES = 20
#: ... kept while they hold at most this many vertices in all (a 20k pair's 19 are 0.5
#: million, 7.7 MB; a 200k pair's 77 MB), until the first frames are asked for
KEEP_FRAMES_UP_TO = 1 << 23
#: Small frames that fold are scanned at up to eight times as many times, scans times
#: vertices at most this: a fold that lives less than a probe interval slips between them
#: (hand-to-turned-comb's at t = 0.17, with its features matched, which the last resort then
#: repaired apart from its neighbours). Only folds the blend leaves become probes (each probe
#: more sets the blend, and needs close together fade in steeply).
SCAN_BUDGET = 1 << 18
REFINE = 3  # bisections of a probe interval where a fold begins or ends ...
JUMP = 4.0  # ... or its need changes more than this factor
VERIFY = 3  # levels of bisection at which the blend is checked (and probed where it fails)
VERIFY_ROUNDS = 3  # rounds of those checks, while any adds a probe
FIRST_STRENGTH = 0.05  # flow time of the first rung, in squared mean edges
GROWTH = 2.0  # each rung this many times the last
RUNGS = 28
CLUSTER_GAP = 8  # fold vertices further apart than this (in vertices) climb ladders of their own
SAFETY = 1.25  # a probe's need times this: frames between probes may need a little more
SUBSTEPS = 8  # a repair's flow time is taken in this many backward-Euler steps
MERGE = 2.0  # runs of fold vertices closer than this many reaches (of the stronger) climb as one
LOG_FADE = 0.08  # a need fades in and out over this much of t per halving of its strength ...
FLOOR = 0.5  # ... down to this strength (in squared mean edges), then to nothing ...
FADE_MIN = 1 / 32  # ... and over at least this much
EASE = 0.1  # a fade's first and last this much (of its time) ease its rate in and out
#: ... and its geometric profile is taken to the power 1 / FADE_POWER: a fade that t = 0 or 1
#: cuts short falls that much slower in log-strength over most of its way, and steeply only
#: near its end, where the strength left is small. Popping of spiral-to-comb (at-to-a) at
#: powers 1 / 1.25 / 1.4 / 1.5 / 1.75 / 2: 0.052 (0.128) / 0.051 / 0.044 (0.101) / 0.040
#: (0.100) / 0.052 / 0.069 (0.095); the others' within 0.002 of power 1. At 1.5 a fold of
#: coast-to-2 between probes (t = 0.41) was left to the last resort. (Near its end the
#: profile goes as (1 - x)^1.43, so its bend there is unbounded, where little strength is
#: left; fading top and floor to the power 1 / 1.4 instead keeps it bounded, and popped
#: 0.051 / 0.106.)
FADE_POWER = 1.4
#: A frame that crosses once rounded to its written decimals is repaired again, rounded, by
#: at most this strength (in squared mean edges, under an edge's diffusion length), else
#: reported: a spike's tip drawn into four vertices within 1e-7 needs the first rung.
REFIT_MOST = 0.5
#: Frames of this many vertices or more look their findings up in a store before probing:
#: a digest of what the frames are made from and a small file cost less than the probes.
LOOK_UP_FIRST_FROM = 300


@record(frozen=True, eq=False)
class Need:
    """At probe time `t`, the per-vertex strengths `amount` (M,) found around its folds;
    `strength` is the largest."""

    t: float
    amount: FloatArray

    @property
    def strength(self) -> float:
        return float(self.amount.max())


def probe_count(total: int) -> int:
    """Scan times (PROBES times a power of two) for frames of `total` vertices: PROBES, doubled while
    twice as many cost at most SCAN_BUDGET vertex frames, at most 8 PROBES."""
    count = PROBES
    while count < 8 * PROBES and 2 * count * total <= SCAN_BUDGET:
        count *= 2
    return count


def _handed(frames: list[FloatArray]) -> Iterator[FloatArray]:
    """The frames in order, each dropped from the list as it goes."""
    frames.reverse()
    while frames:
        yield frames.pop()


def probe_times() -> FloatArray:
    """The probe grid k / PROBES, 0 < k < PROBES, with the bits of the inner times of
    np.linspace(0, 1, PROBES + 1)."""
    return np.linspace(0.0, 1.0, PROBES + 1)[1:-1]


def _bump(x: FloatArray) -> FloatArray:
    """(1 - x^2)^2 on |x| < 1, else 0: smooth, with a flat top and a soft edge."""
    y = np.clip(1.0 - x * x, 0.0, None)
    return y * y


def _eased(x: FloatArray) -> FloatArray:
    """0 to 1 on [0, 1] at a steady rate, eased in and out over EASE at each end (its rate
    rising and falling linearly): smooth, and at most 1 / (1 - EASE) times the mean rate
    (a smoothstep's peak is 1.5 times it, and the frames there popped)."""
    rate = 1.0 / (1.0 - EASE)
    return np.where(x < EASE, 0.5 * rate * x * x / EASE,
                    np.where(x > 1.0 - EASE, 1.0 - 0.5 * rate * (1.0 - x) ** 2 / EASE, rate * (x - 0.5 * EASE)))


def _radius(strength: float) -> float:
    """Reach in vertices of a flow of this strength: its diffusion length plus a margin."""
    return 4.0 + 3.0 * np.sqrt(strength)


def _ends(pairs: IntArray, layout: Layout) -> IntArray:
    """The vertices of crossing edge pairs that the repair moves: both edges' ends, except
    that where a ring meets the ring directly around it (a hole its part's outer ring, an
    island its hole) only the inner one moves (the flow pulls each ring in on itself, so
    moving the outer one would push it into the inner one)."""
    if len(pairs) == 0:
        return np.zeros(0, dtype=np.int64)
    i, j = pairs[:, 0], pairs[:, 1]
    ring_i, ring_j = layout.ring_of[i], layout.ring_of[j]
    keep_i = ~layout.is_inside(ring_j, ring_i)
    keep_j = ~layout.is_inside(ring_i, ring_j)
    edges = np.concatenate([i[keep_i], j[keep_j]])
    return np.unique(np.concatenate([edges, layout.succ[edges]]))


def _fold_sites(frame: FloatArray, layout: Layout) -> IntArray:
    """Vertices at the ends of crossing edges."""
    return _ends(_of_real_rings(geometry.crossing_edges(frame, layout=layout), frame, layout), layout)


def _of_real_rings(pairs: IntArray, frame: FloatArray, layout: Layout) -> IntArray:
    """The edge pairs whose rings are both more than points (a ring that has shrunk to its
    point is no part of the frame, as in shape.frame_geometry; its edges of no length
    touch each other and whatever passes through the point, and no flow moves them)."""
    if len(pairs) == 0 or len(layout.sizes) == 1:
        return pairs
    point = geometry.point_rings(frame, layout)[layout.ring_of]
    return pairs[~(point[pairs[:, 0]] | point[pairs[:, 1]])]


class _Crossings:
    """Crossings of repaired versions of one frame: the frame's own edges go into one STRtree
    once; each repair tests only the edges it moved, against the unmoved edges in that tree
    and against each other."""

    def __init__(self, frame: FloatArray, layout: Layout) -> None:
        import shapely

        self.layout = layout
        self.tree = shapely.STRtree(shapely.linestrings(np.stack([frame, frame[layout.succ]], axis=1)))

    def sites(self, repaired: FloatArray, moved_vertex: BoolArray) -> IntArray:
        """Fold vertices of `repaired`, which equals the frame except at `moved_vertex`."""
        import shapely

        layout = self.layout
        nxt = repaired[layout.succ]
        moved = np.flatnonzero(moved_vertex | moved_vertex[layout.succ])  # edges with a moved end
        if len(moved) == 0:
            return np.zeros(0, dtype=np.int64)
        mine = shapely.linestrings(np.stack([repaired[moved], nxt[moved]], axis=1))
        k, j = self.tree.query(mine)  # against the frame's edges: valid where j did not move
        still = ~np.isin(j, moved)
        i, j = moved[k[still]], j[still]
        k2, l2 = shapely.STRtree(mine).query(mine)
        i, j = np.concatenate([i, moved[k2]]), np.concatenate([j, moved[l2]])
        i, j = np.minimum(i, j), np.maximum(i, j)
        apart = geometry.kept_apart(i, j, layout)
        i, j = i[apart], j[apart]
        hit = geometry.segments_meet(repaired[i], nxt[i], repaired[j], nxt[j])
        near = np.unique(np.concatenate([moved, layout.succ[moved]]))
        pairs = np.concatenate([np.stack([i[hit], j[hit]], axis=1), geometry.fold_backs(repaired, layout, near)])
        return _ends(_of_real_rings(pairs, repaired, layout), layout)


def smooth(frame: FloatArray, amount: FloatArray, layout: Layout | None = None) -> FloatArray:
    """The frame after masked curvature flow for the vertex amounts (N,), in squared mean
    edges of their ring, taken in SUBSTEPS implicit steps; vertices away from every
    weighted edge are returned bit for bit."""
    if not amount.any():
        return frame
    part = amount / SUBSTEPS
    plan = _Plan(part, layout or Layout.single(len(frame)), frame)
    for _ in range(SUBSTEPS):
        stepped = plan.step(frame)
        frame = _step(frame, part, layout) if stepped is None else stepped
    return frame


#: A ring that moves all round with more vertices than this is stepped on its own by
#: `implicit_step`, whose corner solves are truncated there; smaller ones join the rest.
JOINED_UP_TO = 128


class _Plan:
    """One smoothing's steps for every ring at once (`_step` ring by ring cost more in
    numpy calls than in arithmetic: an icon's ladders made 64,000 of them): the moving
    vertices of all rings in one tridiagonal system, joined by zeros (the same bits as
    apart). A ring that moves all round is Sherman-Morrison's reduced system, as in
    `evolution._solve_cyclic_spd`, with its corner column in a third column; one of more
    than JOINED_UP_TO vertices is stepped by `implicit_step` itself. Made for the edges
    whose amounts are positive; `step` gives None (step ring by ring) where a step's flow
    times are not positive and finite just there, or a ring's mean edge is not."""

    def __init__(self, amount: FloatArray, layout: Layout, frame: FloatArray) -> None:
        self.amount, self.layout = amount, layout
        succ = layout.succ
        edge_on = (amount + amount[succ]) > 0
        # (a ring shrunk to a point has nothing to smooth, and nothing here moves it)
        self.rings = [r for r in range(len(layout.sizes))
                      if amount[int(layout.starts[r]):int(layout.starts[r]) + layout.sizes[r]].any()
                      and np.ptp(layout.ring(frame, r), axis=0).max() > 0]
        self.spans = [(int(layout.starts[r]), int(layout.starts[r]) + layout.sizes[r]) for r in self.rings]
        self.ring_sizes = [layout.sizes[r] for r in self.rings]
        self.alone: list[tuple[int, int]] = []  # (start, stop) of the rings for implicit_step
        order: list[IntArray] = []  # each block's vertices, in system order
        joined: list[BoolArray] = []
        cyclic: list[bool] = []
        for r in self.rings:
            start, size = int(layout.starts[r]), layout.sizes[r]
            positive = edge_on[start:start + size]
            if positive.all():
                if size > JOINED_UP_TO:
                    self.alone.append((start, start + size))
                    continue
                v = np.arange(size)
                link = np.ones(size - 1, dtype=bool)
            else:
                v, link = _moving_runs(~positive, positive)
            order.append(start + v)
            joined.append(link)
            cyclic.append(bool(positive.all()))
        self.edges = np.concatenate([np.arange(lo, hi) for lo, hi in self.spans] or [np.zeros(0, dtype=np.int64)])
        self.edge_on = edge_on[self.edges]
        self.sizes = [len(v) for v in order]
        self.v = np.concatenate(order) if order else np.zeros(0, dtype=np.int64)
        self.pred = layout.pred[self.v]
        ends = np.cumsum(self.sizes, dtype=np.int64)
        self.first = ends - np.asarray(self.sizes, dtype=np.int64)
        self.last = ends - 1
        # off-diagonal k joins rows k and k + 1: within a run, never across blocks
        self.joined = np.concatenate([np.append(link, False) for link in joined])[:-1] if order else np.zeros(0, bool)
        self.cyclic = np.flatnonzero(cyclic)
        self.cyclic_first, self.cyclic_last = self.first[self.cyclic], self.last[self.cyclic]
        # the rows of cyclic blocks, and for each the block's place among them
        block = np.full(len(order), -1)
        block[self.cyclic] = np.arange(len(self.cyclic))
        of_row = block[np.repeat(np.arange(len(order)), self.sizes)] if order else np.zeros(0, dtype=np.int64)
        self.cyclic_rows = np.flatnonzero(of_row >= 0)
        self.cyclic_of_row = of_row[self.cyclic_rows]

    def step(self, frame: FloatArray) -> FloatArray | None:
        layout, edges = self.layout, self.edges
        if not self.rings:  # (what `_step` gives: the frame itself)
            return frame
        lengths = np.zeros(layout.total)
        lengths[edges] = geometry.norms(frame[layout.succ[edges]] - frame[edges])
        # each ring's mean edge as ndarray.mean makes it (a pairwise sum over the ring, / n)
        means = [float(np.add.reduce(lengths[lo:hi]) / (hi - lo)) for lo, hi in self.spans]
        if not all(m > 0 for m in means):
            return None
        per_edge = np.repeat(means, self.ring_sizes)
        tau = np.zeros(layout.total)
        tau[edges] = 0.5 * (self.amount[edges] + self.amount[layout.succ[edges]]) * (per_edge * per_edge)
        lengths[edges] = np.maximum(lengths[edges], 1e-9 * per_edge)
        stiff = np.zeros(layout.total)
        stiff[edges] = tau[edges] / lengths[edges]
        # (an infinite one, of a ring near the float maximum, would spread NaN to the rest)
        if not (np.array_equal(stiff[edges] > 0, self.edge_on) and np.isfinite(stiff[edges]).all()):
            return None
        out = frame.copy()
        for start, stop in self.alone:
            out[start:stop] = implicit_step(frame[start:stop], tau[start:stop], lengths[start:stop])
        if not len(self.v):
            return out
        v, pred = self.v, self.pred
        mass = 0.5 * (lengths[pred] + lengths[v])
        diag = mass + stiff[v] + stiff[pred]
        off = np.where(self.joined, -stiff[v[:-1]], 0.0)
        rhs = frame[v] * mass[:, None]
        first, last = self.cyclic_first, self.cyclic_last
        if len(self.cyclic):
            gamma, corner = -diag[first], -stiff[v[last]]
            diag[first] -= gamma
            diag[last] -= corner * corner / gamma
            u = np.zeros((len(v), 1))
            u[first, 0], u[last, 0] = gamma, corner
            rhs = np.concatenate([rhs, u], axis=1)
        y = np.empty(rhs.shape)
        for lo, hi in _batches(self.sizes):
            rows = slice(int(self.first[lo]), int(self.last[hi - 1]) + 1)
            y[rows] = solve_tridiagonal_spd(diag[rows], off[rows.start:rows.stop - 1], rhs[rows])
        if len(self.cyclic):
            y, z = y[:, :-1], y[:, -1]
            scale = corner / gamma
            factor = (y[first] + y[last] * scale[:, None]) / (1.0 + z[first] + z[last] * scale)[:, None]
            at = self.cyclic_rows
            for j in range(frame.shape[1]):
                y[at, j] -= z[at] * factor[self.cyclic_of_row, j]
        out[v] = y
        return out


def _batches(sizes: list[int]) -> list[tuple[int, int]]:
    """Consecutive groups of systems of these sizes to solve as one: of at most
    PYTHON_SOLVE_UP_TO rows together while small systems are solved in Python (a larger one
    would import LAPACK, 0.2-0.4 s, for what Python solves in a millisecond), else all."""
    if "scipy.linalg" in sys.modules:
        return [(0, len(sizes))]
    groups, lo, rows = [], 0, 0
    for k, size in enumerate(sizes):
        if k > lo and rows + size > PYTHON_SOLVE_UP_TO:
            groups.append((lo, k))
            lo, rows = k, 0
        rows += size
    groups.append((lo, len(sizes)))
    return groups


def _step(frame: FloatArray, amount: FloatArray, layout: Layout | None = None) -> FloatArray:
    """One masked implicit curvature-flow step of each ring (see `smooth`), ring by ring:
    `_Plan`'s reference, and its fallback."""
    layout = layout or Layout.single(len(frame))
    out = frame
    for r in range(len(layout.sizes)):
        start, stop = int(layout.starts[r]), int(layout.starts[r]) + layout.sizes[r]
        ring_amount = amount[start:stop]
        if not ring_amount.any():
            continue
        ring = frame[start:stop]
        lengths = geometry.edge_lengths(ring)
        mean = float(lengths.mean())
        if not mean > 0:  # a ring shrunk to a point has nothing to smooth
            continue
        tau_edge = 0.5 * (ring_amount + geometry.roll(ring_amount, -1)) * (mean * mean)
        moving, stepped = _masked_step(ring, tau_edge, np.maximum(lengths, 1e-9 * mean))
        if out is frame:
            out = frame.copy()
        out[start:stop][moving] = stepped
    return out


def _masked_step(ring: FloatArray, tau: FloatArray, lengths: FloatArray) -> tuple[IntArray, FloatArray]:
    """`implicit_step` with per-edge flow times `tau`, solved only where it moves anything:
    (vertices on an edge with tau > 0, their new positions). A vertex whose edges both have
    tau = 0 keeps its place exactly, so the system splits into the runs of moving vertices,
    each a tridiagonal system of its own; they are solved as one, joined by zeros."""
    if tau.all():
        return np.arange(len(ring)), implicit_step(ring, tau, lengths)
    stiff = tau / lengths
    v, joined = _moving_runs(tau == 0, stiff > 0)
    mass = 0.5 * (lengths[v - 1] + lengths[v])
    diag = mass + stiff[v] + stiff[v - 1]
    off = np.where(joined, -stiff[v[:-1]], 0.0)
    return v, solve_tridiagonal_spd(diag, off, ring[v] * mass[:, None])


def _moving_runs(still: BoolArray, positive: BoolArray) -> tuple[IntArray, BoolArray]:
    """The vertices a masked step moves, those on an edge of positive flow time, in ring
    order from the first `still` edge on (so no run joins the last and the first), and
    which of them follow one another."""
    still_edge = int(np.flatnonzero(still)[0])
    order = geometry.roll(np.arange(len(positive)), -(still_edge + 1))
    on = positive[order] | positive[order - 1]
    return order[on], np.diff(np.flatnonzero(on)) == 1


@record(frozen=True, eq=False)
class _Runs:
    """Runs of consecutive fold vertices: ring, first vertex (index within its ring) and
    length of each."""

    ring: IntArray
    first: IntArray
    length: IntArray

    def __len__(self) -> int:
        return len(self.ring)

    def __add__(self, other: _Runs) -> _Runs:
        return _Runs(*(np.concatenate([a, b]) for a, b in
                       zip((self.ring, self.first, self.length), (other.ring, other.first, other.length),
                           strict=True)))


def _clusters(sites: IntArray, layout: Layout) -> _Runs:
    """Fold vertices as cyclic runs in their rings with gaps of more than CLUSTER_GAP
    between them."""
    sites = np.unique(sites)
    rings, firsts, lengths = [], [], []
    for r in np.unique(layout.ring_of[sites]).tolist():
        m = layout.sizes[r]
        local = sites[layout.ring_of[sites] == r] - layout.starts[r]
        gaps = (geometry.roll(local, -1) - local) % m
        if len(local) == 1:
            gaps = np.array([m])
        ends = np.flatnonzero(gaps > CLUSTER_GAP)
        if len(ends) == 0:  # fold vertices all round the ring
            first, length = np.array([0]), np.array([m])
        else:
            first = local[(ends + 1) % len(local)]
            last = local[geometry.roll(ends, -1)]
            first, length = first, (last - first) % m + 1
        rings.append(np.full(len(first), r))
        firsts.append(first)
        lengths.append(length)
    return _Runs(*(np.concatenate(x).astype(np.int64) for x in (rings, firsts, lengths)))


def _distance_to_runs(points: IntArray, runs: _Runs, layout: Layout) -> FloatArray:
    """(P, C) cyclic distance in vertices from each point to each run (0 inside it, inf on
    another ring)."""
    sizes = np.asarray(layout.sizes)[runs.ring][None, :]
    local = (points - layout.starts[layout.ring_of[points]])[:, None]
    offset = (local - runs.first[None, :]) % sizes  # 0 .. m-1 past the run's start
    after = offset - (runs.length[None, :] - 1)
    d = np.where(after <= 0, 0, np.minimum(after, sizes - offset)).astype(np.float64)
    return np.where(layout.ring_of[points][:, None] == runs.ring[None, :], d, np.inf)


def _run_masks(layout: Layout, runs: _Runs, strength: FloatArray) -> FloatArray:
    """(N,) largest of every run's bump, each over a window of its own reach."""
    amount = np.zeros(layout.total)
    for r, f, n, s in zip(runs.ring.tolist(), runs.first.tolist(), runs.length.tolist(), strength.tolist(),
                          strict=True):
        m = layout.sizes[r]
        reach = int(np.ceil(_radius(s)))
        local = np.arange(f - reach, f + n + reach) % m if n + 2 * reach < m else np.arange(m)
        offset = (local - f) % m
        after = offset - (n - 1)
        d = np.where(after <= 0, 0, np.minimum(after, m - offset)).astype(np.float64)
        np.maximum.at(amount, local + layout.starts[r], s * _bump(d / _radius(s)))
    return amount


def _merged(runs: _Runs, strength: FloatArray, layout: Layout) -> tuple[_Runs, FloatArray]:
    """Runs of a ring whose gap is at most MERGE reaches of the stronger of the two joined
    (going round the ring) into one run of that strength."""
    joined: list[tuple[int, int, int, float]] = []  # ring, first, length, strength
    for r in np.unique(runs.ring).tolist():
        m = layout.sizes[r]
        mine = np.flatnonzero(runs.ring == r)
        mine = mine[np.argsort(runs.first[mine])]
        items = [[int(runs.first[k]), int(runs.length[k]), float(strength[k])] for k in mine]
        k = 0
        while len(items) > 1 and k < len(items):
            here, after = items[k], items[(k + 1) % len(items)]
            gap = (after[0] - (here[0] + here[1] - 1)) % m
            if gap <= MERGE * _radius(max(here[2], after[2])):
                here[1] = min(m, here[1] + gap - 1 + after[1])
                here[2] = max(here[2], after[2])
                items.remove(after)
                k = 0  # a longer run may now reach the one before it
            else:
                k += 1
        if len(items) == 1 and m - items[0][1] <= MERGE * _radius(items[0][2]):
            items[0][1] = m  # a run whose ends nearly meet round the ring covers it
        joined += [(r, int(first) % m, int(length), s) for first, length, s in items]
    ring, first, length, merged = (np.array(x) for x in zip(*joined, strict=True))
    return _Runs(ring.astype(np.int64), first.astype(np.int64), length.astype(np.int64)), merged.astype(np.float64)


def _ladder(frame: FloatArray, layout: Layout, most: float = np.inf) -> tuple[FloatArray, FloatArray, bool]:
    """The least repair found that makes `frame` simple: (repaired frame, per-vertex
    amounts, success). Each run of fold vertices climbs its own ladder, and
    only while crossings remain within its reach, so an easy fold is not smoothed as hard as
    the hardest one; no run climbs past `most`."""
    n = layout.total
    sites = _fold_sites(frame, layout)
    if len(sites) == 0:  # GEOS saw a touch our candidate test did not: repair everywhere
        sites = np.arange(n)
    runs = _clusters(sites, layout)
    strength = np.full(len(runs), FIRST_STRENGTH)
    crossings = _Crossings(frame, layout)
    top = min(FIRST_STRENGTH * GROWTH ** (RUNGS - 1), most)
    amount = np.zeros(n)
    repaired = frame
    for _ in range(2 * RUNGS):
        if len(runs) > 1:
            runs, strength = _merged(runs, strength, layout)
        amount = _run_masks(layout, runs, strength)
        repaired = smooth(frame, amount, layout)
        if geometry.is_simple(repaired, layout):
            return _half_rung_down(frame, layout, runs, strength, repaired, amount)
        # Edges nothing moved cross only where they crossed before, inside some reach.
        left = crossings.sites(repaired, np.any(repaired != frame, axis=1))
        if len(left) == 0:
            left = np.arange(n)
        reach = _distance_to_runs(left, runs, layout) <= np.array([_radius(x) for x in strength])
        climb = reach.any(axis=0) & (strength < top) & ~_collapsed(repaired, layout, runs.ring)
        strength[climb] *= GROWTH
        fresh = left[~reach.any(axis=1)]
        if len(fresh):
            more = _clusters(fresh, layout)
            runs = runs + more
            strength = np.concatenate([strength, np.full(len(more), FIRST_STRENGTH)])
        elif not climb.any():
            break
    return repaired, amount, False


#: A run whose ring the repair has shrunk below this part of the frame's diameter climbs
#: no further: more flow only collapses the ring onto itself (vertices within 1e-7 of each
#: other, which cross by round-off), and what still crosses is the last resort's.
COLLAPSED = 1e-6


def _collapsed(frame: FloatArray, layout: Layout, rings: IntArray) -> BoolArray:
    """Per run, whether the ring it lies in is a speck in `frame` (see COLLAPSED)."""
    return geometry.ring_extents(frame, layout)[rings] <= COLLAPSED * geometry.diameter_bound(frame)


def _half_rung_down(frame: FloatArray, layout: Layout, runs: _Runs, strength: FloatArray, repaired: FloatArray,
                    amount: FloatArray) -> tuple[FloatArray, FloatArray, bool]:
    """The ladder's success (`repaired` with `amount`), or the same runs half a rung weaker
    if that is simple too: a need is then on average 1.19 times the least rather than 1.44,
    for one more repair than whole rungs (half rungs all the way cost twice as many)."""
    lower = np.maximum(strength / np.sqrt(GROWTH), FIRST_STRENGTH)
    if np.array_equal(lower, strength):
        return repaired, amount, True
    weaker = _run_masks(layout, runs, lower)
    smoothed = smooth(frame, weaker, layout)
    if geometry.is_simple(smoothed, layout):
        return smoothed, weaker, True
    return repaired, amount, True


class Store(Protocol):
    """Where one pair's findings (`FoldRepair.state`) are kept between runs."""

    def load(self) -> dict[str, np.ndarray] | None: ...

    def save(self, state: dict[str, np.ndarray]) -> None: ...


#: Key prefix of the second level's findings in a repair's `state`.
FINE = "fine_"


class _HeldWorse(Exception):
    """A second level's probe found the held frames folding worse than the raw ones."""


def _held_ends(at: FloatArray, top: FloatArray, fade: FloatArray) -> tuple[float, float]:
    """Where the first level is held, (first, last): the time of the strongest need at or
    before t = 1/2 whose fade t = 0 cuts short (0 if none; of equal needs, the one nearest
    t = 0), and of the strongest at or after 1/2 whose fade t = 1 cuts short (1 if none; the
    one nearest t = 1), so a morph run backwards is held where it is run forwards."""
    early = np.flatnonzero((fade > at) & (at <= 0.5))
    late = np.flatnonzero((fade > 1.0 - at) & (at >= 0.5))[::-1]
    first = float(at[early[np.argmax(top[early])]]) if len(early) else 0.0
    last = float(at[late[np.argmax(top[late])]]) if len(late) else 1.0
    return first, last


def _differ(a: Need | None, b: Need | None) -> bool:
    if a is None or b is None:
        return (a is None) != (b is None)
    return max(a.strength, b.strength) > JUMP * min(a.strength, b.strength)


class FoldRepair:
    """Needs found at the probe times of one pair's raw frames, and the repair they imply.

    raw : callable, (F,) times -> iterable of F raw (N, 2) frames.
    layout : the rings of a frame (one ring by default).
    store : where the findings are kept between runs (used with a `layout`, which gives
        the frames' size before any is made).
    levels : 2 for a second level (`refine`) made at once, on `raw`; 1 for none yet.
    also : times probed besides the grid (the second level probes the first's folds).
    bounds : (from, to, most) for a second level: a fold outside [from, to], or one needing
        more than `most` or not untangled, raises _HeldWorse (see `refine`).
    """

    def __init__(self, raw: Callable[[FloatArray], Iterable[FloatArray]], layout: Layout | None = None,
                 store: Store | None = None, levels: int = 2, also: Iterable[float] = (),
                 bounds: tuple[float, float, float] | None = None) -> None:
        self.layout = layout
        self._bounds = bounds
        self.fine: FoldRepair | None = None  # the second level (see `refine`)
        self.refined = False  # whether `refine` has run (or the restored findings had run it)
        self.held = True  # whether the first level is held at its `ends` (see `refine`)
        self.unresolved = 0  # probes no rung could untangle
        self.fallbacks = 0  # frames that needed a repair of their own
        self.restored = False  # made by `restore`, not by probing
        self.kept = False  # findings handed to the store
        self.left_crossing: set[float] = set()  # times of frames no rung made simple (or made inside out)
        self.left_rounded: set[float] = set()  # times of repaired frames that cross once rounded
        self.refit_rounded: set[float] = set()  # ... and of those repaired again, rounded, instead
        self._unresolved_at: set[float] = set()  # times of frames the last resort's ladder left crossing
        self._made: list[FloatArray] | None = None  # the raw probe frames of a pair that folds nowhere
        kept = store if layout is not None else None
        total = layout.total if layout is not None else 0
        if kept is not None and total >= LOOK_UP_FIRST_FROM and self._restored_from(kept, total):
            return
        grid = probe_times()
        folded: dict[float, FloatArray] = {}  # (only frames that fold are kept: a 200k pair's are 4 MB each)
        crossing = []
        made: list[FloatArray] | None = []
        for t, frame in zip(grid.tolist(), raw(grid), strict=True):
            crossing.append(not geometry.is_simple(frame, self._layout(frame)))
            if crossing[-1]:
                folded[t] = frame.copy()  # (a view would keep its batch of frames)
                made = None
            elif made is not None and len(frame) * len(grid) <= KEEP_FRAMES_UP_TO:
                made.append(frame)
            else:
                made = None
        self._made = made
        # Smaller frames ask the store only when the probes fold (a repair's ladders cost
        # more than any probe), and keep findings only then.
        if kept is not None and total < LOOK_UP_FIRST_FROM:
            if not any(crossing):
                kept = None
            elif self._restored_from(kept, total):
                return
        found: dict[float, Need | None] = {0.0: None, 1.0: None}
        for t in grid.tolist():
            found[t] = self._need(t, folded[t]) if t in folded else None
        del folded
        extra = sorted(set(also) - set(found))
        for t, frame in zip(extra, raw(np.array(extra)) if extra else (), strict=True):
            found[t] = self._need(t, frame)
        # Small frames that fold somewhere are scanned at a finer grid too (`probe_count`): a
        # fold found there that the blend of the probes' needs leaves becomes a probe (below).
        folds = any(crossing) or any(found[t] is not None for t in extra)
        count = probe_count(total) if layout is not None and folds else PROBES
        finer = np.arange(1, count) / count
        finer = finer[np.arange(1, count) % (count // PROBES) != 0]
        scanned = [t for t, frame in zip(finer.tolist(), raw(finer) if len(finer) else (), strict=True)
                   if not geometry.is_simple(frame, self._layout(frame))]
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
        # The blend is checked at the half, quarter and eighth points of every interval next to
        # a fold, and at the scanned folds; a frame that folds raw and crossing there is left
        # by the blend becomes a probe too. A probe added can lower the blend elsewhere (it
        # splits a bridge), so the checks are repeated until none adds one (VERIFY_ROUNDS).
        checks: set[float] = set(scanned)
        for lo, hi, a, b in self._intervals():
            if a is not None or b is not None:
                checks.update((lo + (hi - lo) * np.arange(1, 2 ** VERIFY) / 2 ** VERIFY).tolist())
        todo_checks = sorted(checks)
        for _ in range(VERIFY_ROUNDS):
            added: list[float] = []
            for t in todo_checks:
                if t in found:
                    continue
                frame = next(iter(raw(np.array([t]))))
                layout = self._layout(frame)
                if not geometry.is_simple(smooth(frame, self.amount(t, len(frame)), layout), layout):
                    need = self._need(t, frame)
                    if need is not None:
                        found[t] = need
                        self._settle(found)
                        added.append(t)
            # again where a bridge was split: between each added probe's neighbouring probes
            spans = [(self.times[k - 1], self.times[k + 1]) for k in np.searchsorted(self.times, added)]
            todo_checks = [t for t in sorted(checks) if any(lo < t < hi for lo, hi in spans)]
            if not todo_checks:
                break
        if levels > 1 or not self.crossing_probes:  # (nothing to refine where nothing folds)
            self.refine(raw)
        if kept is not None and self.refined:  # (else kept once refined: see `refine`)
            kept.save(self.state())
            self.kept = True

    def take_frames(self, times: FloatArray) -> Iterator[FloatArray] | None:
        """The raw frames at `times` if they are the probe times, exactly, and the probes
        kept their frames (the pair folds nowhere, so its frames are made incrementally,
        the probes' bits), each let go as it is handed on. Asked once: None after, and the
        kept frames are dropped if `times` are any others (a request of other times does
        not come back for them)."""
        made, self._made = self._made, None
        grid = probe_times()
        if made is None or not (times.shape == grid.shape and np.array_equal(times, grid)):
            return None
        return _handed(made)

    def _restored_from(self, store: Store, total: int) -> bool:
        """Whether the store held this pair's findings (now this repair's)."""
        state = store.load()
        if state is None:
            return False
        try:
            self.__dict__.update(FoldRepair.restore(state, total, self.layout).__dict__)
        except (KeyError, ValueError):
            return False  # a stored state that does not fit: probe, and replace it
        return True

    def state(self) -> dict[str, np.ndarray]:
        """What the probes found, as plain arrays (for a cache): `restore` makes the same
        repair from them, bit for bit."""
        crossing = [k for k, need in enumerate(self.needs) if need is not None]
        support = self._support if self._lengths is not None else np.zeros(0, dtype=np.int64)
        amounts = np.array([self.needs[k].amount[support] for k in crossing])  # type: ignore[union-attr]
        fine = {} if self.fine is None else {f"{FINE}{k}": v for k, v in self.fine.state().items()}
        return {"times": self.times, "crossing": np.array(crossing, dtype=np.int64),
                "support": support.astype(np.int64), "amounts": amounts.reshape(len(crossing), len(support)),
                "unresolved": np.array(self.unresolved, dtype=np.int64),
                "refined": np.array(int(self.refined), dtype=np.int64),
                "held": np.array(int(self.held), dtype=np.int64), **fine}

    @classmethod
    def restore(cls, state: dict[str, np.ndarray], total: int, layout: Layout | None = None) -> FoldRepair:
        """The repair whose `state` this is, for frames of `total` vertices; ValueError if
        the arrays do not make one."""
        times, crossing, support, amounts, unresolved = (
            np.asarray(state[k]) for k in ("times", "crossing", "support", "amounts", "unresolved"))
        def fits() -> bool:
            if not (unresolved.shape == () and unresolved.dtype.kind == "i" and int(unresolved) >= 0):
                return False
            if times.dtype != np.float64 or times.ndim != 1 or len(times) < 2 or not times[0] == 0.0 == 1.0 - times[-1]:
                return False
            if not (crossing.ndim == support.ndim == 1 and crossing.dtype.kind == support.dtype.kind == "i"):
                return False
            return (bool(np.all(np.diff(times) > 0) and np.all((crossing > 0) & (crossing < len(times) - 1)))
                    and bool(np.all(np.diff(crossing) > 0) and np.all((support >= 0) & (support < total)))
                    and bool(np.all(np.diff(support) > 0)) and amounts.dtype == np.float64
                    and amounts.shape == (len(crossing), len(support))
                    and bool(np.all(np.isfinite(amounts) & (amounts >= 0))))

        if not fits():
            raise ValueError("not a fold repair of this pair")
        self = cls.__new__(cls)
        self.layout = layout
        self.unresolved = int(unresolved)
        self.fallbacks = 0
        self.restored = True
        self.kept = False
        self.left_crossing = set()
        self.left_rounded = set()
        self.refit_rounded = set()
        self._unresolved_at = set()
        self._made = None
        self._bounds = None
        refined, held = np.asarray(state.get("refined", 0)), np.asarray(state.get("held", 1))
        if not all(f.shape == () and f.dtype.kind == "i" and int(f) in (0, 1) for f in (refined, held)):
            raise ValueError("not a fold repair of this pair")
        self.refined, self.held = bool(refined), bool(held)
        fine = {k[len(FINE):]: v for k, v in state.items() if k.startswith(FINE)}
        try:
            self.fine = cls.restore(fine, total, layout) if fine and self.refined else None
        except KeyError:
            raise ValueError("not a fold repair of this pair") from None
        found: dict[float, Need | None] = dict.fromkeys(times.tolist())
        for k, row in zip(crossing.tolist(), amounts, strict=True):
            amount = np.zeros(total)
            amount[support] = row
            found[float(times[k])] = Need(float(times[k]), amount)
        self._settle(found)
        return self

    def _settle(self, found: dict[float, Need | None]) -> None:
        self.times = np.array(sorted(found))
        self.needs = [found[t] for t in self.times.tolist()]
        crossing = [(t, need) for t, need in zip(self.times.tolist(), self.needs, strict=True) if need is not None]
        self._at = np.array([t for t, _ in crossing])[:, None]
        # A need fades in and out over a time that grows with its diffusion length (the
        # square root of its strength: how far it smooths), so a strong repair comes and goes
        # over several frames; it never reaches t = 0 or 1.
        self._lengths = None
        self._ends = (0.0, 1.0)
        lengths = np.sqrt(np.stack([need.amount for _, need in crossing])) if crossing else np.zeros((0, 0))
        if lengths.any():  # (needs of nothing at all move nothing)
            self._support = np.flatnonzero(lengths.any(axis=0))
            self._lengths = lengths[:, self._support]
            top = np.maximum(self._lengths.max(axis=1, keepdims=True) ** 2, 1e-300)  # (P, 1) strengths
            self._top, self._floor = top, np.minimum(FLOOR, 0.5 * top)
            fade = np.maximum(LOG_FADE * np.log2(top / self._floor), FADE_MIN)
            self._fade_in = np.minimum(fade, self._at)
            self._fade_out = np.minimum(fade, 1.0 - self._at)
            self._ends = _held_ends(self._at[:, 0], top[:, 0], fade[:, 0])
            # Between two neighbouring probes that both fold, each vertex keeps at least the
            # lesser of their needs: the fades of similar needs dip between them, and the fold
            # in between (which needs about as much) crossed in the dip.
            index = np.flatnonzero([need is not None for need in self.needs])
            joined = np.flatnonzero(np.diff(index) == 1)
            self._bridge_from = self.times[index[joined]]
            self._bridge_to = self.times[index[joined + 1]]
            self._bridge = np.minimum(self._lengths[joined], self._lengths[joined + 1]) ** 2

    def _intervals(self) -> list[tuple[float, float, Need | None, Need | None]]:
        t = self.times.tolist()
        return list(zip(t[:-1], t[1:], self.needs[:-1], self.needs[1:], strict=True))

    def _layout(self, frame: FloatArray) -> Layout:
        return self.layout or Layout.single(len(frame))

    def _need(self, t: float, frame: FloatArray) -> Need | None:
        layout = self._layout(frame)
        if geometry.is_simple(frame, layout):
            return None
        bounds = self._bounds
        if bounds is not None and not bounds[0] <= t <= bounds[1]:
            raise _HeldWorse
        # (a second level's runs climb no further than past its bound: a need above it
        # ends the probing, and ladders of blobs cost a fuzzed needle a minute)
        _, amount, resolved = _ladder(frame, layout, np.inf if bounds is None else 2.0 * bounds[2])
        need = Need(float(t), SAFETY * amount)
        if bounds is not None and (not resolved or need.strength > bounds[2]):
            raise _HeldWorse
        if not resolved:
            self.unresolved += 1
        return need

    @property
    def crossing_probes(self) -> list[Need]:
        return [n for n in self.needs if n is not None]  # type: ignore[misc]

    def amount(self, t: float, m: int) -> FloatArray:
        """(N,) strengths at time t: smooth in t, zero at t = 0 and 1 and beyond every
        need's fade (which for a strong need reaches frames that do not fold), and at a
        probe at least its need."""
        out = np.zeros(m)
        if self._lengths is None:
            return out
        x = np.clip(np.abs(t - self._at) / np.where(t < self._at, self._fade_in, self._fade_out), 0.0, 1.0)
        x = _eased(x)
        top, floor = self._top, self._floor
        # (P, 1): 1 at the probe, down geometrically to floor / top, then 0 where x = 1 (to
        # the power 1 / FADE_POWER)
        scale = ((top ** (1.0 - x) * floor ** x - floor) / (top - floor)) ** (1.0 / FADE_POWER)
        out[self._support] = (scale * self._lengths ** 2).max(axis=0)
        b = int(np.searchsorted(self._bridge_from, t, side="right")) - 1
        if b >= 0 and t <= self._bridge_to[b]:
            out[self._support] = np.maximum(out[self._support], self._bridge[b])
        return out

    def blend(self, frame: FloatArray, t: float) -> FloatArray:
        """The frame repaired at t by both levels (no last resort)."""
        coarse = self._coarse(frame, t)
        return coarse if self.fine is None else self.fine.blend(coarse, t)

    @property
    def ends(self) -> tuple[float, float]:
        """Where the first level is held: before the first, after the second ((0, 1): nowhere)."""
        return self._ends if self.held else (0.0, 1.0)

    def unheld(self, frame: FloatArray, t: float) -> FloatArray:
        """The first level's blend at t as if it were held nowhere: what a shape settles the
        lives of its rings on (held, its part-way smoothing of strong needs early on met
        other rings, in frames the second level then repairs, and the rings closed for that
        popped: Bootstrap's bookmarks-fill -> cloud-rain 0.10 -> 0.42)."""
        return smooth(frame, self.amount(t, len(frame)), self._layout(frame))

    def _coarse(self, frame: FloatArray, t: float) -> FloatArray:
        """The first level at t: the frame smoothed by the probes' blend; before the first
        of `ends` (after the second), the frame smoothed as at that end, moved that far
        only in part: u (2 - u) of the way, u rising from 0 at t = 0 (1) to 1 there."""
        first, last = self.ends
        if first <= t <= last:
            return self.unheld(frame, t)
        if not 0.0 < t < 1.0:  # (nothing at or beyond the ends)
            return frame
        layout = self._layout(frame)
        u = t / first if t < first else (1.0 - t) / (1.0 - last)
        part = u * (2.0 - u)
        if not part > 0.0:
            return frame
        held = smooth(frame, self.amount(first if t < first else last, len(frame)), layout)
        return frame + part * (held - frame)

    def refine(self, raw: Callable[[FloatArray], Iterable[FloatArray]]) -> None:
        """Makes the second level (`fine`): a repair of its own, probed on the first
        level's frames of `raw` (the raw frames the repair is for, which for a shape are
        settled only once the first level is known), for what folds where the first level
        is held (before and after its `ends`) or between its probes. None where the first
        level is not held or nothing folds. The caller of a repair made with levels = 1
        keeps its findings in the store once this has run."""
        self.refined = True
        if self.ends == (0.0, 1.0):
            return

        def coarse(times: FloatArray) -> Iterator[FloatArray]:
            for t, frame in zip(times.tolist(), raw(times), strict=True):
                yield self._coarse(frame, t)

        folds = [need.t for need in self.crossing_probes]
        strongest = max(need.strength for need in self.crossing_probes)
        try:
            fine = FoldRepair(coarse, self.layout, levels=1, also=folds,
                              bounds=(min(folds), max(folds), strongest))
        except _HeldWorse:
            # Held, the frames fold worse than raw, or where raw frames do not (a ring
            # smoothed part of the way early on runs into others: Bootstrap's building-check
            # -> file-check-fill needed 2,048 mean edge² where its raw frames needed 16, MDI's
            # emoticon-remove-outline -> car-light-alert folded from t = 0.04, raw from
            # 0.19): not held, one level.
            self.held = False
            return
        fine._made = None  # (its frames are no raw frames)
        fine.refined, fine.held, fine._bounds = True, False, None  # (the second level is the last: never held)
        self.fine = fine if fine.crossing_probes else None

    def __call__(self, frame: FloatArray, t: float) -> FloatArray:
        layout = self._layout(frame)
        repaired = self.blend(frame, t)
        if 0.0 < t < 1.0 and not geometry.is_simple(repaired, layout):
            # A frame no rung makes simple (one that winds twice, say) is recorded by
            # `check_made` as it is finished: the shape's last resort may yet close the
            # rings that cross.
            self.fallbacks += 1
            repaired, _, resolved = _ladder(repaired, layout)
            if not resolved:
                self._unresolved_at.add(t)
        return repaired

    def check_made(self, frame: FloatArray, t: float, orientation: FloatArray, decimals: int | None = None,
                   repaired: bool = True) -> FloatArray:
        """`frame`, finished at `t` (repaired by this repair if `repaired`, then scaled by
        the area schedule), is recorded in `left_crossing` if a ring runs the wrong way round
        (against `orientation`, each ring's turn at the ends) or, if repaired, it crosses.
        If, repaired, it crosses once rounded to `decimals` (as it is written), the ladder
        repairs the rounded copy, and that is returned if it stays simple rounded and took
        at most REFIT_MOST (counted in `refit_rounded`; else the frame is recorded in
        `left_rounded`). It is not scaled to the area schedule again (it moved less than an
        edge's diffusion length, in one frame). A frame smoothed nearly to nothing is a
        sliver whose round-off a large scaling magnifies into crossings; a fold whose
        reversed loop is the larger smooths into a simple ring turned inside out, which no
        further smoothing turns back (or such a frame is simple unrepaired); and the flow
        can draw a tight arc or a thin ring finer than the written decimals (its 1/length
        weights draw short edges together: a spike's tip into four vertices within 1e-7).
        (An unrepaired frame was found simple already.)"""
        if not 0.0 < t < 1.0:
            return frame
        repaired = repaired or t in self._unresolved_at  # (tested again, however it came back)
        layout = self._layout(frame)
        # The frame as written: scaling a sliver far from the origin can turn it by round-off.
        turns = np.array([geometry.orientation(layout.ring(frame, r)) for r in range(len(layout.sizes))])
        if np.any(turns * orientation < 0) or (repaired and not geometry.is_simple(frame, layout)):
            self.left_crossing.add(t)
        elif repaired and decimals is not None:
            rounded = np.round(frame, decimals) + 0.0
            if not geometry.is_simple(rounded, layout):
                refit, amount, resolved = _ladder(rounded, layout)
                if resolved and amount.max() <= REFIT_MOST and geometry.is_simple(np.round(refit, decimals) + 0.0,
                                                                                 layout):
                    self.refit_rounded.add(t)
                    return refit
                self.left_rounded.add(t)
        return frame
