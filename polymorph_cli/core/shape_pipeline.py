"""The shape layer: every matched ring pair goes through the ring pipeline (core.pipeline),
all sharing one t; rings without a partner grow from or shrink to a point; one fold repair
over all rings keeps every frame's rings apart and simple.

A frame holds the rings of `PreparedShape.layout` one after another, down the nesting: a
part's outer ring, its holes, then the islands in those holes (parts again).

A matched ring inside another (a hole in its part, an island in its hole) follows it: a
point inside it is carried by mean value coordinates of the ring around it, and its own
frame is moved to keep that point there (zero shift at t = 0 and 1; a similar pair stays
similar, as the coordinates are).

A ring without a partner shrinks (or grows) over its life (`_shrunk`: at a steady rate,
easing out as it vanishes) about a point that moves with the morph: inside a matched
ring, a point of its own carried like the above; a part inside no hole, its centroid
carried from one shape's frame into the other's (core.matching.vanishing_point); inside a
ring that goes too, with that ring. Where the ring is not star-shaped about that point, it
shrinks about its kernel's centroid instead (`_shrink_centre`); a stroke with no kernel (a
C, a U) whose shrinking would sweep over another ring retracts into itself (`_Stroke`).

What a repair of crossings cannot see (a ring outside the ring around it, a part inside
another, without any edges crossing) is decided at probe times k / LIFE_PROBES, which
depend on the pair only: see `PreparedShape.lifetimes` and `PreparedShape.closures`.
"""

from __future__ import annotations

import functools
from collections.abc import Callable, Iterator, Sequence
from typing import Any, Protocol

import numpy as np

from ..errors import CorrespondenceError
from ..records import fields, record
from ..types import FloatArray, IntArray, MorphParams
from . import correspondence, geometry, matching, schedule
from .digest import digest
from .geometry import Layout
from .matching import RingMatch
from .pipeline import (
    Prepared,
    Represent,
    _stack,
    _with_ends,
    checked_decimals,
    checked_times,
    one_time,
    prepare,
    raw_source,
    represent,
)
from .repair import FoldRepair
from .ring import make_ring
from .shape import Shape

#: A ring thinner than this part of its frame's extent (its hull's area over its extent)
#: is closed to a point (see `_closed_in`).
TINY_RING = 1e-6
LIFE_PROBES = 32  # a ring without a partner is checked against the others at t = k / LIFE_PROBES
#: Rings without a partner of more vertices, not star-shaped about their anchor, shrink about it
#: as it is (no kernel is looked for, nor a stroke)
KERNEL_UP_TO = 2000
OPEN_EASE = 0.2  # a closed ring opens (and closes) over this much of t
LIFE_ROUNDS = 8  # shortening its life can make it meet another (itself shortened) elsewhere
VANISH_EASE = 0.5  # a ring without a partner eases out over this last part of its life


def _shrunk(x: float) -> float:
    """Scale of a ring without a partner at x of its life: steadily down from 1, easing to
    0 at x = 1 with no speed left (a ring that stopped dead there popped by its size)."""
    rate = 1.0 / (1.0 - 0.5 * VANISH_EASE)
    if x >= 1.0:
        return 0.0
    if x <= 1.0 - VANISH_EASE:
        return 1.0 - rate * x
    return 0.5 * rate * (1.0 - x) ** 2 / VANISH_EASE


#: A ring without a partner and without a point inside it to shrink about goes by retracting
#: into itself when it is a stroke: its perimeter squared at least this many times four times
#: its area (a disc: pi; a stroke: about its length over its width) ...
STROKE_THIN = 6.0
#: ... with two ends, where the outline turns by at least this much within this many stroke
#: widths either side of a vertex (an end cut at a slant turns by its two corners, a width
#: or more apart) ...
STROKE_END_TURN = 0.7 * np.pi
STROKE_END_REACH = 1.5
#: ... whose two sides, paired (see `_stroke`), stay within this many stroke widths apart.
STROKE_APART = 3.0
#: ... the vertices within this part of the stroke ahead of an end start to move (0.15 and
#: 0.3, tried first where they checked out, popped no less on 600 icon pairs: vertices
#: sliding round a bend of an outline of few vertices cut across it, the more the wider)
STROKE_SOFT = 0.08
#: ... when shrinking about a point would leave it less than this much of the morph
STROKE_WHEN = 0.25
#: The retraction is checked simple and inside the ring at this many times (at 16, a tight
#: bend's crossing lived between two checks, t = 0.317-0.326 of a bracket's)
STROKE_CHECKS = 128
STROKE_OUTSIDE = 0.25  # ... within this many stroke widths of it


@record(frozen=True, eq=False)
class _Stroke:
    """A thin ring with two ends (a C, U, J or arc drawn as an outline) that goes by
    retracting into itself: both ends close in on the stroke's middle, each vertex sliding
    along its own side (`tracks`, from end 1 to end 2, at normalised arc length `knots`) as
    an end reaches it, until a piece `piece` long is left; that shrinks to its `centre`.
    `side` and `u` (n,): each vertex's side (0 or 1) and place along it; `split`: the part
    of the way (by distance moved) at which the ends stop."""

    points: FloatArray
    side: IntArray
    u: FloatArray
    tracks: tuple[FloatArray, FloatArray]
    knots: tuple[FloatArray, FloatArray]
    centre: FloatArray
    piece: float
    split: float

    def ring(self, q: float) -> FloatArray:
        """The ring at q of the way (0: itself, 1: its centre)."""
        if q <= self.split:
            return self._retracted(q / self.split)
        return self.centre + (1.0 - q) / (1.0 - self.split) * (self._retracted(1.0) - self.centre)

    def _retracted(self, r: float) -> FloatArray:
        # Both ends close in; a vertex moves once an end comes within STROKE_SOFT of it,
        # picking up speed as it comes (softly clamped into [lo, hi]), and slides along its
        # side. (Every vertex sliding from the start cut the stroke's bends: two vertices
        # either side of a bend, on an outline of few vertices, cut across its inside.)
        soft = STROKE_SOFT
        lo = -soft * (1.0 - r) + (0.5 - 0.5 * self.piece) * r
        hi = (1.0 + soft) * (1.0 - r) + (0.5 + 0.5 * self.piece) * r
        out = self.points.copy()
        moved = (hi - self.u < soft) | (self.u - lo < soft)
        u = hi - _soft_ramp(hi - self.u[moved], soft)
        u = lo + _soft_ramp(u - lo, soft)
        side = self.side[moved]
        rows = np.flatnonzero(moved)
        for k in (0, 1):
            at = side == k
            track, knots = self.tracks[k], self.knots[k]
            out[rows[at], 0] = np.interp(u[at], knots, track[:, 0])
            out[rows[at], 1] = np.interp(u[at], knots, track[:, 1])
        return out


def _soft_ramp(x: FloatArray, soft: float) -> FloatArray:
    """A smooth max(x, 0): x from `soft` on, 0 up to -soft, (x + soft)^2 / (4 soft) between."""
    return np.where(x >= soft, x, np.where(x <= -soft, 0.0, (x + soft) ** 2 / (4.0 * soft)))


def _stroke(points: FloatArray) -> _Stroke | None:
    """The ring (input order) as a stroke that can retract into itself, or None: not thin,
    not two ends, sides too far apart, or a retraction that would cross itself or leave the
    ring (checked at STROKE_CHECKS times)."""
    import shapely

    n = len(points)
    local = points - points.mean(axis=0)
    area = abs(geometry.centred_area(local))
    s, perimeter = geometry.arc_length_params(local)
    if not 8 <= n <= KERNEL_UP_TO or not area > 0 or perimeter * perimeter < 4.0 * STROKE_THIN * area:
        return None
    width = 2.0 * area / perimeter
    edge = np.roll(local, -1, axis=0) - local
    heading = np.arctan2(edge[:, 1], edge[:, 0])
    turn = geometry.orientation(local) * geometry.wrap_angle(heading - np.roll(heading, 1))
    # Turning within `reach` either side of each vertex (three laps: it wraps round).
    laps = np.concatenate([s - perimeter, s, s + perimeter])
    total = np.concatenate([[0.0], np.cumsum(np.tile(turn, 3))])
    reach = STROKE_END_REACH * width
    windowed = (total[np.searchsorted(laps, s + reach, side="right")]
                - total[np.searchsorted(laps, s - reach, side="left")])

    def far(k: int) -> np.ndarray:  # the vertices more than two reaches along the outline from k
        gap = np.abs(s - s[k])
        return np.minimum(gap, perimeter - gap) > 2.0 * reach

    first = int(np.argmax(windowed))
    others = np.where(far(first), windowed, -np.inf)
    second = int(np.argmax(others))
    rest = np.where(far(first) & far(second), windowed, -np.inf)
    if min(windowed[first], others[second]) < STROKE_END_TURN or rest.max() >= STROKE_END_TURN:
        return None
    a, b = sorted((first, second))
    # Side 0 runs from end 1 (vertex a) to end 2 (vertex b), side 1 back from b round to a,
    # taken from end 1 to end 2 too.
    own = [np.arange(a, b), np.concatenate([np.arange(b, n), np.arange(0, a)])]
    tracks = (points[np.arange(a, b + 1)], points[np.concatenate([np.arange(b, n), np.arange(0, a + 1)])][::-1])
    knots = []
    for track in tracks:
        along = np.concatenate([[0.0], np.cumsum(np.hypot(*np.diff(track, axis=0).T))])
        if not along[-1] > 0:
            return None
        knots.append(along / along[-1])
    lengths = [float(np.hypot(*np.diff(t, axis=0).T).sum()) for t in tracks]
    if max(lengths) > 2.0 * min(lengths):
        return None
    # Both sides on one parameter v, each side's vertices paired with their nearest points
    # on the other side (by arc length alone a bend's long outer side ran out of step with
    # its short inner one, and an end's cross-cut then lay along the inner side).
    # (Side 1's places of side 0's vertices, made to run forward; side 1's own vertices
    # placed on side 0 by that map's inverse, so every vertex keeps its own place.)
    onto = np.maximum.accumulate(np.clip(
        shapely.line_locate_point(shapely.LineString(tracks[1]), shapely.points(tracks[0]), normalized=True), 0.0, 1.0))
    onto[0], onto[-1] = 0.0, 1.0
    at0 = np.concatenate([knots[0], np.interp(knots[1], onto, knots[0])])
    at1 = np.concatenate([onto, knots[1]])
    order = np.lexsort((at1, at0))
    at0, at1 = at0[order], at1[order]
    v = 0.5 * (at0 + at1)
    distinct = np.concatenate([[True], np.diff(v) > 0])
    at0, at1, v = at0[distinct], at1[distinct], v[distinct]
    if len(v) < 3:
        return None
    side = np.zeros(n, dtype=np.int64)
    side[own[1]] = 1
    u = np.empty(n)
    u[own[0]] = v[np.minimum(np.searchsorted(at0, knots[0][:-1]), len(v) - 1)]
    u[own[1]] = v[np.minimum(np.searchsorted(at1, knots[1][::-1][:-1]), len(v) - 1)]
    sampled = [np.stack([np.interp(at, knots[k], tracks[k][:, 0]), np.interp(at, knots[k], tracks[k][:, 1])], 1)
               for k, at in ((0, at0), (1, at1))]
    if np.hypot(*(sampled[0] - sampled[1]).T).max() > STROKE_APART * width:
        return None
    across = [np.stack([np.interp(0.5, v, t[:, 0]), np.interp(0.5, v, t[:, 1])]) for t in sampled]
    centre = 0.5 * (across[0] + across[1])
    length = 0.5 * sum(lengths)
    piece = float(np.clip(width / length, 0.02, 0.3))
    # (An end's cross-cut, between the sides' points at one v, can cut the outer side of a
    # bend a little.)
    region = shapely.Polygon(points).buffer(STROKE_OUTSIDE * width)
    travel = (0.5 + STROKE_SOFT - 0.5 * piece) * length
    stroke = _Stroke(points, side, u, (sampled[0], sampled[1]), (v, v), centre, piece,
                     travel / (travel + 0.5 * (piece * length + width)))
    if all(geometry.is_simple(ring) and shapely.covered_by(shapely.Polygon(ring), region)
           for ring in map(stroke.ring, np.linspace(0.0, 1.0, STROKE_CHECKS + 2)[1:-1].tolist())):
        return stroke
    return None


@record(frozen=True, eq=False)
class _Grown:
    """A ring without a partner: `points` (its own ring, input order) is drawn at
    centre(t) + scale(t) (points - anchor)."""

    points: FloatArray
    anchor: FloatArray
    vanishes: bool  # shrinks from the source (True) or grows into the target
    carrier: int | None  # ring morph whose frame carries the centre (mean value weights)
    weights: FloatArray | None
    gone: FloatArray  # the point it is at the end where it does not exist
    follows: int | None = None  # the ring without a partner around it, whose life it shares
    stroke: _Stroke | None = None  # it retracts into itself (then `anchor` is its centre)

    def at(self, t: float, carried: FloatArray | None, life: float = 1.0, opened: float = 1.0) -> FloatArray:
        """The ring at time t, if it lives for `life` of the morph (next to the end where it
        exists): it is a point beyond that; `opened` scales it too (its carrier's closing)."""
        age = t if self.vanishes else 1.0 - t
        scale = _shrunk(age / life)
        if carried is not None and self.weights is not None:
            centre = self.weights @ carried
        else:
            lam = t if self.vanishes else 1.0 - t
            centre = (1.0 - lam) * self.anchor + lam * self.gone
        if self.stroke is not None:
            return centre + opened * (self.stroke.ring(1.0 - scale) - self.anchor)
        return centre + scale * opened * (self.points - self.anchor)

    def end(self, at_source: bool) -> FloatArray:
        """The ring at t = 0 or 1: its own points bit for bit, or a point."""
        if at_source == self.vanishes:
            return self.points.copy()
        return np.repeat(self.gone[None, :], len(self.points), axis=0)


@record(frozen=True, eq=False)
class _Carry:
    """Where a matched ring sits: a point inside it (`own`: mean value weights over the
    ring's frame), which for a ring inside another (a hole in its part, an island in its
    hole) is moved to where the ring around it, the carrier, takes it (weights `start` over
    that ring's frame at t = 0, `end` at t = 1, blended linearly)."""

    carrier: int | None
    own: FloatArray
    start: FloatArray | None = None
    end: FloatArray | None = None

    def anchor(self, t: float, ring: FloatArray, carrier: FloatArray | None) -> FloatArray:
        if self.carrier is None or carrier is None:
            return self.own @ ring
        assert self.start is not None and self.end is not None
        return ((1.0 - t) * self.start + t * self.end) @ carrier

    def place(self, t: float, ring: FloatArray, carrier: FloatArray | None, openness: float) -> FloatArray:
        """The ring moved to its anchor, scaled about it by `openness` (1: as it is)."""
        if self.carrier is None and openness == 1.0:
            return ring
        return self.anchor(t, ring, carrier) + openness * (ring - self.own @ ring)


class RepairStore(Protocol):
    """Where a pair's fold-repair findings are kept between runs (see FoldRepair.state)."""

    def load(self, identity: str) -> dict[str, np.ndarray] | None: ...

    def save(self, identity: str, state: dict[str, np.ndarray]) -> None: ...


@record(frozen=True, eq=False)
class PreparedShape:
    """A source and a target shape ready for interpolation.

    matches : one RingMatch per frame ring, in frame order.
    layout : the frame's rings (sizes, and which outer ring each hole belongs to).
    rings : per frame ring, its Prepared ring pair or its _Grown ring.
    weights : per frame ring, +-1 so that the weighted sum of signed ring areas is the
        filled area (outer rings positive in their own orientation, holes negative).
    """

    params: MorphParams
    source: Shape
    target: Shape
    matches: tuple[RingMatch, ...]
    layout: Layout
    rings: tuple[Prepared | _Grown, ...]
    ends: tuple[FloatArray, FloatArray]
    weights: FloatArray
    carries: tuple[_Carry | None, ...] = ()
    repairs: RepairStore | None = None

    @property
    def pairs(self) -> list[Prepared]:
        return [r for r in self.rings if isinstance(r, Prepared)]

    @property
    def lifetimes(self) -> tuple[float, ...]:
        """For each frame ring without a partner, the part of the morph over which it
        shrinks to (or grows from) its point: `_raw_lifetimes`, cut short where the fold
        repair's first level (unheld) would leave it to the last resort (`_settled`)."""
        return self._settled[0]

    @property
    def closures(self) -> dict[int, list[tuple[float, float]]]:
        """For each matched ring, the spans of probe times (k / LIFE_PROBES) at which it is
        closed to its point, opening again over OPEN_EASE of t either side (`_openness`):
        `_raw_closures`, and where the fold repair's first level (unheld) would leave it
        to the last resort (`_settled`)."""
        return self._settled[1]

    @functools.cached_property
    def _settled(self) -> tuple[tuple[float, ...], dict[int, list[tuple[float, float]]]]:
        """(lifetimes, closures) once the repair is known. Decided on the raw frames alone,
        a ring that the repair's smoothing leaves outside its container, or that a
        smoothed ring swallows, was closed by the last resort in single frames (at-to-a's
        hole, once the @ around it was smoothed hard, popped 0.32 of the diagonal; most
        such rings of icons were rings without a partner). Now the repair of the probes'
        frames is tested at k / LIFE_PROBES too: a ring without a partner is gone by the
        first such probe, and so is one a matched ring would be closed against; else the
        matched ring is closed there. (Both only shrink rings, which seldom makes a crossing
        the repair's needs did not see; a frame that still crosses gets the last resort.)
        Settled on the first level's blend unheld (`FoldRepair.unheld`); the repair's
        second level is then probed on the frames as settled."""
        lifetimes, closures = self._raw_lifetimes, self._raw_closures
        if not self.params.corrections[1]:  # (no repair to probe)
            return lifetimes, closures
        repair = self._repair
        if not repair.crossing_probes:
            return lifetimes, closures
        # Kept with the repair's findings (the probing here costs a rerun as much as its
        # frames); only findings read from the store can have them.
        store = self.repairs
        settled = (lifetimes, closures) if len(self.layout.sizes) < 2 else None
        if settled is None and store is not None and repair.restored and (
                state := store.load(self.identity)) is not None:
            settled = _settled_from(state, lifetimes, {k for k, c in enumerate(self.carries) if c is not None})
        known = settled is not None and repair.restored
        if settled is None:
            settled = self._settle(lifetimes, closures)
        if not repair.refined:  # its second level, on the frames as settled
            lives, shut = settled
            repair.refine(lambda times: self._raw(times, lives, shut))
            known = False
        if store is not None and not known:
            store.save(self.identity, {**repair.state(), **_settled_state(*settled)})
            repair.kept = True
        return settled

    def _settle(self, lifetimes: tuple[float, ...], closures: dict[int, list[tuple[float, float]]],
                ) -> tuple[tuple[float, ...], dict[int, list[tuple[float, float]]]]:
        """`_settled`'s probing, from the raw frames' lifetimes and closures."""
        placed = {k for k, c in enumerate(self.carries) if c is not None}
        grown = [k for k, r in enumerate(self.rings) if isinstance(r, _Grown)]
        life = dict(zip(grown, lifetimes, strict=True))
        probes = np.arange(1, LIFE_PROBES) / LIFE_PROBES

        def cut(k: int, t: float) -> bool:
            """Ring k without a partner (and those that go with it) gone by t."""
            age = t if self.rings[k].vanishes else 1.0 - t  # type: ignore[union-attr]
            changed = False
            for j in grown:
                if self._grown_root(j) == self._grown_root(k) and life[j] > age:
                    life[j], changed = age, True
            return changed

        # A ring without a partner goes where it would be closed, or where a matched ring
        # would be closed against it (the smaller of two closes: longer lives made icons'
        # matched parts vanish for most of the morph under a ring that was going anyway);
        # again with the frames that makes, until none goes; then matched rings close.
        for _ in range(LIFE_ROUNDS):
            frames = self._raw(probes, tuple(life[k] for k in grown), closures)
            found = [(t, self._closed_in(self._repair.unheld(frame, t))[1])
                     for t, frame in zip(probes.tolist(), frames, strict=True)]
            went = False
            for t, closed in found:
                for k, against in closed:
                    if k in life:
                        went |= cut(k, t)
                    elif against in life:
                        went |= cut(against, t)
            if not went:
                break
        shut: dict[int, list[float]] = {}
        for t, closed in found:
            for k, against in closed:
                if k in placed and against not in life:
                    shut.setdefault(k, []).append(t)
        if shut:
            spans = {k: [t for lo, hi in closures.get(k, []) for t in _span_times(lo, hi)] for k in placed}
            closures = {k: _spans(sorted(set(spans[k]) | set(shut.get(k, [])))) for k in sorted(placed)
                        if spans[k] or k in shut}
        return tuple(life[k] for k in grown), closures

    def _grown_root(self, k: int) -> int:
        """The outermost ring without a partner that ring k goes with (k itself if none)."""
        ring = self.rings[k]
        while isinstance(ring, _Grown) and ring.follows is not None:
            k = ring.follows
            ring = self.rings[k]
        return k

    @functools.cached_property
    def _raw_lifetimes(self) -> tuple[float, ...]:
        """For each frame ring without a partner, its life in the raw frames: all of the
        morph, unless on its way it would meet another ring; then half of it, and so on,
        while it still would, and at last gone by the first probe time k / LIFE_PROBES at
        which it would. Decided on the pair alone, so frames do not depend on the times
        asked for."""
        grown = [k for k, r in enumerate(self.rings) if isinstance(r, _Grown)]
        life = dict.fromkeys(grown, 1.0)
        if not grown:
            return ()
        root = self._grown_root

        probes = np.arange(1, LIFE_PROBES) / LIFE_PROBES
        for rounds in range(LIFE_ROUNDS):
            frames = list(self._raw(probes, tuple(life[k] for k in grown), {}))
            areas = [_Areas(f, self.layout) for f in frames]
            changed = False
            for k in grown:
                ring = self.rings[k]
                assert isinstance(ring, _Grown)
                order = range(len(probes)) if ring.vanishes else range(len(probes) - 1, -1, -1)
                for i in order:
                    age = probes[i] if ring.vanishes else 1.0 - probes[i]
                    if age >= life[k]:
                        break
                    if not _clear(frames[i], self.layout, k, areas[i]):
                        # Half its life, if that is longer than its age here (a shorter
                        # life shrinks it sooner, and most rings then clear what they met:
                        # gone by the first probe, it vanished within one frame); in the
                        # last round, gone by here.
                        shorter = float(age) if rounds == LIFE_ROUNDS - 1 else max(float(age), 0.5 * life[k])
                        for j in grown:  # a ring goes with the rings inside it
                            if root(j) == root(k):
                                life[j] = min(life[j], shorter)
                        changed = True
                        break
            if not changed:
                break
        return tuple(life[k] for k in grown)

    @property
    def repair(self) -> FoldRepair:
        """The fold repair, both levels (the second is probed once the rings' lives are
        settled); a folding pair's findings (most of its cost) are kept in `repairs`, by
        `identity`."""
        self._settled  # noqa: B018 (settles the rings' lives, and refines the repair)
        return self._repair

    @functools.cached_property
    def _repair(self) -> FoldRepair:
        """The fold repair as probed on the raw frames, which `_settled` refines (`repair`
        without settling first)."""
        repair = FoldRepair(lambda times: self._raw(times, self._raw_lifetimes, self._raw_closures), self.layout,
                            None if self.repairs is None else _Kept(self), levels=1)
        for ring in self.rings:  # (their stage 1 probe frames, unused where the findings were restored)
            if isinstance(ring, Prepared):
                ring._made_ahead.clear()
        return repair

    @functools.cached_property
    def identity(self) -> str:
        """Digest of what the raw frames are made from (see `_identity`)."""
        return _identity(self)

    def frame(self, t: float) -> FloatArray:
        return next(self.iter_frames([one_time(t)]))

    def frames(self, times: Sequence[float] | FloatArray) -> FloatArray:
        """(F, N, 2) frames, rings stored as `layout` says."""
        times = checked_times(times)
        return _stack(self.iter_frames(times), times, self.layout.total)

    def iter_frames(self, times: Sequence[float] | FloatArray, decimals: int | None = None) -> Iterator[FloatArray]:
        """See `Prepared.iter_frames`."""
        # (A shape that folds nowhere has its raw lifetimes and closures, as the probes did.)
        return _with_ends(raw_source(self), functools.partial(self._finish, decimals=checked_decimals(decimals)),
                          self.ends, times)

    def _finish(self, frame: FloatArray, t: float, decimals: int | None = None) -> FloatArray:
        """Fold repair over all rings, then the area schedule for the whole shape (one
        scaling, which keeps a valid frame valid)."""
        area, untangle = self.params.corrections
        raw = frame
        if untangle:  # smoothed by the repair, or rings closed by the last resort
            frame = self._contained(self.repair(frame, t))
        changed = frame is not raw
        if area == "linear":
            a0, a1 = self._end_areas
            wanted = (1 - t) * a0 + t * a1
            limit = schedule.extent_limit(
                raw, schedule.filled_area(raw, self.layout, self.weights), wanted, self.ends) if changed else np.inf
            frame = schedule.scale_shape_to_area(frame, self.layout, self.weights, wanted, limit)
        if untangle:
            frame = self.repair.check_made(frame, t, self._orientations, decimals, changed)
        return frame

    @functools.cached_property
    def _end_areas(self) -> tuple[float, float]:
        a0, a1 = (schedule.filled_area(end, self.layout, self.weights) for end in self.ends)
        return a0, a1

    @functools.cached_property
    def _orientations(self) -> FloatArray:
        """Each ring's turn at the ends (+1 counter-clockwise): its weight, less the hole's
        sign."""
        return np.where(self.layout.holes, -self.weights, self.weights)

    def _contained(self, frame: FloatArray) -> FloatArray:
        """Last resort for what the repair cannot see (it sees crossings; a ring smoothed
        hard can withdraw from a hole, or swallow a part, without crossing it): a ring
        outside the ring around it, or a part inside another part's filled area (the
        smaller of the two), is closed to a point with everything inside it, in that frame
        only; counted in `closed_rings`. (`closures` closes such rings over a span of t
        where the repair's probes see it coming.)"""
        out, closed = self._closed_in(frame)
        if closed:
            self._counts["closed_rings"] = self._counts.get("closed_rings", 0) + len(closed)
        return out

    def _closed_in(self, frame: FloatArray) -> tuple[FloatArray, list[tuple[int, int | None]]]:
        """`_contained`'s rule: (the frame with those rings closed, each ring it closed with
        the ring it was up against: the ring around it, or the larger it overlaps; None for
        a speck)."""
        import shapely

        layout = self.layout
        count = len(layout.sizes)
        closed: list[tuple[int, int | None]] = []
        if count == 1:
            return frame, closed
        out = frame.copy()

        def real(k: int) -> bool:
            return float(np.ptp(layout.ring(out, k), axis=0).max()) > 0.0

        def close(k: int, point: FloatArray, against: int | None) -> None:
            for r in range(count):
                x = r
                while x != k and layout.parents[x] != x:
                    x = layout.parents[x]
                if x == k:
                    start = int(layout.starts[r])
                    out[start:start + layout.sizes[r]] = point
            closed.append((k, against))

        # A ring the repair smoothed down to a speck or a needle (thinner than a millionth of
        # the frame) is closed: round-off tangles it, and no one sees it.
        thin = TINY_RING * geometry.diameter_bound(out)
        for k in range(count):
            ring = layout.ring(out, k)
            extent = float(np.ptp(ring, axis=0).max())  # (0: closed already, or a point)
            if extent > 0 and abs(geometry.signed_area(ring)) <= thin * extent and \
                    float(shapely.convex_hull(shapely.multipoints(ring)).area) <= thin * extent:
                close(k, ring.mean(axis=0), None)
        for k in range(count):  # containers come before what they hold
            parent = layout.parents[k]
            if parent == k or not real(k):
                continue
            around = shapely.Polygon(layout.ring(out, parent))
            if not around.contains(shapely.Polygon(layout.ring(out, k))):
                # to its own mean (a point ring is no part of the frame): closed on the ring
                # around it, a hole shrinking to its close outside popped 0.29 of the diagonal
                close(k, layout.ring(out, k).mean(axis=0) if real(parent) else layout.ring(out, parent)[0], parent)
        # Parts that overlap (unless they may), and holes of one part that overlap: the
        # smaller closes.
        parts = [o for o in range(count) if not layout.holes[o] and real(o)]
        groups = [] if layout.overlap else [
            [(o, shapely.Polygon(layout.ring(out, o), [layout.ring(out, h) for h in layout.children[o]
                                                       if layout.holes[h] and real(h)])) for o in parts]]
        groups += [[(h, shapely.Polygon(layout.ring(out, h))) for h in layout.children[o] if real(h)] for o in parts]
        for group in groups:
            if len(group) < 2:
                continue
            polygons = [g for _, g in group]
            left, right = shapely.STRtree(polygons).query(polygons, predicate="intersects")
            for i, j in zip(left.tolist(), right.tolist(), strict=True):
                (a, pa), (b, pb) = group[i], group[j]
                if i < j and real(a) and real(b) and _overlap(pa, pb):
                    (small, poly), large = ((a, pa), b) if pa.area <= pb.area else ((b, pb), a)
                    close(small, shapely.get_coordinates(shapely.point_on_surface(poly))[0], large)
        return (frame if np.array_equal(out, frame) else out), closed

    @functools.cached_property
    def _counts(self) -> dict[str, int]:
        return {}

    @property
    def closed_rings(self) -> int:
        """Rings closed by the last resort so far (over all frames made)."""
        return self._counts.get("closed_rings", 0)

    def raw_frames(self, times: FloatArray, direct: bool = False) -> Iterator[FloatArray]:
        """Every ring's frame before the fold repair, side by side (`direct`: see
        `Prepared.raw_frames`)."""
        return self._raw(times, self.lifetimes, self.closures, direct)

    @functools.cached_property
    def _raw_closures(self) -> dict[int, list[tuple[float, float]]]:
        """For each matched ring, the spans of probe times (k / LIFE_PROBES) at which, in the
        raw frames, its point leaves the ring around it (a hole's part, an island's hole),
        or, for a part, lies in the filled area of a larger part. (When two rings are too
        unlike, the morph of one can leave another outside it or swallow it.)"""
        import shapely

        placed = [k for k, c in enumerate(self.carries) if c is not None]
        if len(self.layout.sizes) < 2 or not placed:
            return {}
        layout = self.layout
        probes = np.arange(1, LIFE_PROBES) / LIFE_PROBES
        outside: dict[int, list[float]] = {k: [] for k in placed}
        for t, frame in zip(probes.tolist(), self._raw(probes, self._raw_lifetimes, {}), strict=True):
            found = _Areas(frame, layout)
            parts, order, tree = found.parts, found.order, found.tree
            areas = {o: float(parts[o].area) for o in order}
            anchors: dict[int, FloatArray] = {}
            for k in placed:
                carry = self.carries[k]
                assert carry is not None
                ring = layout.ring(frame, k)
                around = None if carry.carrier is None else layout.ring(frame, carry.carrier)
                anchors[k] = at = carry.anchor(t, ring, around)
                if around is not None and not shapely.contains_xy(found.rings[carry.carrier], at[0], at[1]):
                    outside[k].append(t)
                elif layout.holes[k] and _in_larger_sibling(layout, k, at, found):
                    outside[k].append(t)
            # A part whose point lies in a larger part's filled area (one tree query for all),
            # unless parts may overlap.
            mine = [] if layout.overlap else [
                k for k in placed if not layout.holes[k] and (not outside[k] or outside[k][-1] != t)]
            if mine and len(order) > 1:
                points = shapely.points(np.array([anchors[k] for k in mine]))
                hit, poly = tree.query(points, predicate="within")
                for i, j in zip(hit.tolist(), poly.tolist(), strict=True):
                    k, o = mine[i], order[j]
                    if o != k and areas[o] > areas[k] and (not outside[k] or outside[k][-1] != t):
                        outside[k].append(t)
        return {k: _spans(ts) for k, ts in outside.items() if ts}

    def _raw(self, times: FloatArray, lifetimes: tuple[float, ...],
             closed: dict[int, list[tuple[float, float]]] | None = None, direct: bool = False) -> Iterator[FloatArray]:
        times = np.asarray(times, dtype=np.float64).reshape(-1)
        if closed is None:
            closed = self.closures
        streams = [iter(r.raw_frames(times, direct)) if isinstance(r, Prepared) else None for r in self.rings]
        grown = [k for k, r in enumerate(self.rings) if isinstance(r, _Grown)]
        life = dict(zip(grown, lifetimes, strict=True))
        for t in times.tolist():
            made: list[FloatArray | None] = [next(s) if s is not None else None for s in streams]
            opened = [1.0] * len(made)
            for k, carry in enumerate(self.carries):  # a container comes before what it holds
                if carry is not None:
                    # Closing a ring closes what lies in it.
                    around = 1.0 if carry.carrier is None else opened[carry.carrier]
                    opened[k] = _openness(t, closed.get(k)) * around
                    made[k] = carry.place(t, made[k], None if carry.carrier is None else made[carry.carrier],  # type: ignore[arg-type]
                                          opened[k])
            for k, ring in enumerate(self.rings):
                if isinstance(ring, _Grown):
                    carrier = ring.carrier
                    made[k] = ring.at(t, made[carrier] if carrier is not None else None, life[k],
                                      opened[carrier] if carrier is not None else 1.0)
            yield np.concatenate(made)  # type: ignore[arg-type]


def _settled_state(lifetimes: tuple[float, ...], closures: dict[int, list[tuple[float, float]]],
                   ) -> dict[str, np.ndarray]:
    """`PreparedShape._settled` as arrays: lifetimes, and a (ring, from, to) row per span."""
    rows = [(k, lo, hi) for k, spans in closures.items() for lo, hi in spans]
    return {"settled_lifetimes": np.array(lifetimes, dtype=np.float64),
            "settled_closures": np.array(rows, dtype=np.float64).reshape(len(rows), 3)}


def _settled_from(state: dict[str, np.ndarray], raw_lifetimes: tuple[float, ...], placed: set[int],
                  ) -> tuple[tuple[float, ...], dict[int, list[tuple[float, float]]]] | None:
    """`_settled_state`'s arrays back as they were, or None where they are missing or could
    not be what `_settle` makes: lives in (0, 1] no longer than `raw_lifetimes`, closure
    spans of the rings in `placed`, at probe times, in order and apart."""
    life, rows = state.get("settled_lifetimes"), state.get("settled_closures")
    if life is None or rows is None or life.dtype != np.float64 or rows.dtype != np.float64:
        return None
    if life.shape != (len(raw_lifetimes),) or rows.ndim != 2 or rows.shape[1] != 3:
        return None
    if not np.all((life > 0) & (life <= np.array(raw_lifetimes, dtype=np.float64))):
        return None
    at = rows[:, 1:] * LIFE_PROBES
    if not (np.all((at >= 0) & (at <= LIFE_PROBES) & (at == np.round(at))) and np.all(rows[:, 1] <= rows[:, 2])
            and {float(k) for k in rows[:, 0]} <= set(map(float, placed))):
        return None
    closures: dict[int, list[tuple[float, float]]] = {}
    for k, lo, hi in rows.tolist():
        spans = closures.setdefault(int(k), [])
        if spans and not spans[-1][1] < lo:
            return None
        spans.append((lo, hi))
    return tuple(life.tolist()), closures


def _spans(times: list[float]) -> list[tuple[float, float]]:
    """Runs of consecutive probe times as (first, last)."""
    step = 1.0 / LIFE_PROBES
    spans: list[tuple[float, float]] = []
    for t in times:
        if spans and t - spans[-1][1] <= 1.5 * step:
            spans[-1] = (spans[-1][0], t)
        else:
            spans.append((t, t))
    return spans


def _span_times(lo: float, hi: float) -> list[float]:
    """The probe times of a span."""
    return [k / LIFE_PROBES for k in range(round(lo * LIFE_PROBES), round(hi * LIFE_PROBES) + 1)]


def _openness(t: float, spans: list[tuple[float, float]] | None) -> float:
    """0 inside every span, rising to 1 over OPEN_EASE of t either side (less where t = 0
    or 1 comes first), at a steady acceleration and then deceleration: the least bend a
    ring can take to close and open again (over one probe interval, at-to-a's hole closed
    and opened within a frame and popped 0.13 of the diagonal)."""
    if not spans:
        return 1.0
    value = 1.0
    for lo, hi in spans:
        if lo <= t <= hi:
            return 0.0
        gap, width = (lo - t, min(OPEN_EASE, lo)) if t < lo else (t - hi, min(OPEN_EASE, 1.0 - hi))
        x = min(1.0, gap / width)
        value = min(value, 2.0 * x * x if x < 0.5 else 1.0 - 2.0 * (1.0 - x) ** 2)
    return value


def _overlap(a: Any, b: Any) -> bool:
    """Whether two polygons share area (GEOS may refuse an invalid one: then touching counts)."""
    import shapely

    try:
        return float(shapely.area(shapely.intersection(a, b))) > 0.0
    except shapely.errors.GEOSException:
        return bool(shapely.intersects(a, b))


def _in_larger_sibling(layout: Layout, k: int, at: FloatArray, areas: _Areas) -> bool:
    """Whether hole k's point lies inside a larger hole of the same part."""
    import shapely

    larger = [h for h in layout.children[layout.parents[k]] if h != k and areas.sizes[h] > areas.sizes[k]]
    return bool(larger) and bool(np.any(shapely.contains_xy(areas.rings[larger], at[0], at[1])))


class _Areas:
    """One frame's rings as shapely Polygons, made once for the many tests of every ring
    against the others (made one at a time they cost minutes on a shape of hundreds of
    holes): each ring's own polygon, each part's filled area (outer ring -> Polygon with
    its holes) and an STRtree of those, and each ring's unsigned area."""

    def __init__(self, frame: FloatArray, layout: Layout) -> None:
        import shapely

        self.frame, self.layout = frame, layout
        self.rings = shapely.polygons(shapely.linearrings(frame, indices=layout.ring_of))
        holes = [[h for h in layout.children[o] if layout.holes[h]] for o in range(len(layout.sizes))]
        self.parts = {o: shapely.Polygon(layout.ring(frame, o), [layout.ring(frame, h) for h in holes[o]])
                      if holes[o] else self.rings[o] for o in range(len(layout.sizes)) if not layout.holes[o]}
        self.order = list(self.parts)
        self.tree = shapely.STRtree([self.parts[o] for o in self.order])

    @functools.cached_property
    def sizes(self) -> FloatArray:
        return np.array([abs(geometry.signed_area(self.layout.ring(self.frame, r)))
                         for r in range(len(self.layout.sizes))])


def _clear(frame: FloatArray, layout: Layout, k: int, areas: _Areas | None = None) -> bool:
    """Whether ring k of the frame keeps clear of the others: inside the ring directly
    around it, and apart from the other rings in there (a part from the filled area of every
    other part, unless parts may overlap: it may lie in another part's hole). `areas`:
    the frame's `_Areas`."""
    import shapely

    ring = layout.ring(frame, k)
    if float(np.ptp(ring, axis=0).max()) == 0.0:
        return True
    areas = _Areas(frame, layout) if areas is None else areas
    mine = areas.rings[k]
    parent = layout.parents[k]
    if parent != k and not shapely.contains(areas.rings[parent], mine):
        return False
    if layout.holes[k]:
        siblings = [h for h in layout.children[parent] if h != k and layout.holes[h]]
        return not bool(np.any(shapely.intersects(mine, areas.rings[siblings]))) if siblings else True
    if layout.overlap:  # a part may overlap the others
        return True
    return all(areas.order[j] == k for j in areas.tree.query(mine, predicate="intersects").tolist())


def _input_order(vertices: object, name: str) -> FloatArray:
    """The ring's distinct vertices in input order."""
    ring = make_ring(vertices, name)
    n = ring.n
    return ring.points[(-np.arange(n)) % n] if ring.reversed else ring.points


def mean_value_weights(point: FloatArray, ring: FloatArray) -> FloatArray:
    """(n,) mean value coordinates (Floater) of a point strictly inside the ring: weights
    summing to 1 that reproduce the point from the ring's vertices, smooth in the vertices."""
    d = ring - point
    r = np.hypot(d[:, 0], d[:, 1])
    nxt = geometry.roll(d, -1, axis=0)
    cross = d[:, 0] * nxt[:, 1] - d[:, 1] * nxt[:, 0]
    dot = (d * nxt).sum(axis=1)
    angle = np.arctan2(cross, dot)  # angle at the point from vertex i to vertex i + 1
    half = np.tan(0.5 * angle)
    w = (geometry.roll(half, 1) + half) / np.maximum(r, 1e-300)
    return w / w.sum()


def _shrink_centre(ring: FloatArray, anchor: FloatArray) -> FloatArray | None:
    """A point the ring shrinks to (or grows from) within itself: `anchor` if the ring is
    star-shaped about it, else the centroid of its kernel (the points it is star-shaped
    about) if that has area, else None (so too for a ring of more than KERNEL_UP_TO
    vertices not star-shaped about `anchor`). (Worked about `anchor`: far from the origin
    the shoelace sums and GEOS's coordinates would lose the ring's orientation and shape.)"""
    import shapely

    local = ring - anchor
    turn = geometry.orientation(local)
    edge = np.roll(local, -1, axis=0) - local
    side = turn * (edge[:, 1] * local[:, 0] - edge[:, 0] * local[:, 1])
    if turn == 0 or np.all(side >= 0):
        return anchor
    if len(ring) > KERNEL_UP_TO:
        return None
    lengths = np.hypot(edge[:, 0], edge[:, 1])
    keep = lengths > 0
    span = 4.0 * float(np.ptp(local, axis=0).max())
    u = edge[keep] / lengths[keep, None]
    inward = turn * np.stack([-u[:, 1], u[:, 0]], axis=1)
    a, b = local[keep] - span * u, local[keep] + edge[keep] + span * u
    halves = shapely.polygons(np.stack([a, b, b + span * inward, a + span * inward], axis=1))
    kernel = shapely.intersection_all(np.append(halves, shapely.Polygon(local)))
    if kernel.is_empty or kernel.area <= 1e-9 * span * span:
        return None
    return anchor + shapely.get_coordinates(kernel.centroid)[0]


def _inside_point(ring: FloatArray) -> FloatArray:
    import shapely

    return shapely.get_coordinates(shapely.point_on_surface(shapely.Polygon(ring)))[0]


def prepare_shape(
    source: Shape,
    target: Shape,
    pairs: object = None,
    params: MorphParams | None = None,
    *,
    ring_pairs: Sequence[tuple[int, int]] = (),
    names: tuple[str, str] = ("source", "target"),
    represent_fn: Represent = represent,
    prepare_fn: Callable[..., Prepared] = prepare,
    repairs: RepairStore | None = None,
) -> PreparedShape:
    """Match the rings, prepare every matched pair, place the rest.

    pairs : (k, 2) vertex numbers (through all rings, see core.shape); a pair binds the
        rings it touches, and its vertices are paired within them.
    ring_pairs : (source ring, target ring) pairs given by hand.
    represent_fn : stage 2 for one ring, passed on to `prepare_fn`.
    prepare_fn : `pipeline.prepare`, or a caching version of it.
    repairs : where the shape's fold-repair findings are kept (see `_identity`).
    """
    params = params or MorphParams()
    vertex_pairs = _vertex_pairs(source, target, pairs)
    forced = [*ring_pairs, *((a, b) for a, b, _, _ in vertex_pairs)]
    matches = matching.match(source, target, forced)
    matches = _frame_order(source, target, matches)
    built: list[Prepared | _Grown | None] = [None] * len(matches)
    matched = [k for k, m in enumerate(matches) if m.source is not None and m.target is not None]
    # The largest matched pair decides the turn of its own start; the others take it, so
    # the rings of a shape turn together (a round hole would otherwise pick any turn).
    def size(k: int) -> float:
        ring = source.rings[matches[k].source]  # type: ignore[index]
        return abs(geometry.signed_area(ring - ring.mean(axis=0)))

    matched.sort(key=lambda k: -size(k))
    rotation = None
    for k in matched:
        m = matches[k]
        assert m.source is not None and m.target is not None
        local = [[i, j] for a, b, i, j in vertex_pairs if (a, b) == (m.source, m.target)] or None
        where = (f"{names[0]} {source.describe_ring(m.source)}" if len(source.rings) > 1 else names[0],
                 f"{names[1]} {target.describe_ring(m.target)}" if len(target.rings) > 1 else names[1])
        pair = prepare_fn(source.rings[m.source], target.rings[m.target], local, params,
                          names=where, represent_fn=represent_fn, rotation=rotation)
        if rotation is None:  # as it turns: its matched features may have moved it off its start
            rotation = pair.global_rotation
        built[k] = pair
    around = _containers(matches, source, target)

    def depth(k: int) -> int:
        c = around[k]
        return 0 if c is None else 1 + depth(c)

    unmatched = [k for k, m in enumerate(matches) if m.source is None or m.target is None]
    strokes: dict[int, _Stroke] = {}
    for k in sorted(unmatched, key=depth):  # a ring's container before the ring
        m = matches[k]
        vanishes = m.target is None
        shape, other = (source, target) if vanishes else (target, source)
        ring = m.source if vanishes else m.target
        assert ring is not None
        name = names[0 if vanishes else 1]
        points = _input_order(shape.rings[ring], f"{name} {shape.describe_ring(ring)}")
        c = around[k]
        held = built[c] if c is not None else None
        if isinstance(held, _Grown):  # inside a ring that goes too: go with it
            built[k] = _Grown(points, held.anchor, vanishes, held.carrier, held.weights, held.gone, follows=c)
            continue
        # carried by the matched ring around it, or a part inside no hole (to its place in
        # the other shape)
        start = _inside_point(points) if isinstance(held, Prepared) else geometry.area_centroid(points)
        anchor = _shrink_centre(points, start)
        if anchor is None:
            anchor = start
            # (Not one that holds rings: they would shrink about its old anchor.)
            if k not in around and (stroke := _stroke(points)) is not None:
                strokes[k] = stroke
        built[k] = _placed(points, anchor, vanishes, c, held, shape, other)

    def made() -> PreparedShape:
        done = [r for r in built if r is not None]
        assert len(done) == len(built)
        layout = Layout(tuple(len(_end(r, True)) for r in done), _parents(matches, source, target),
                        overlap=params.parts == "overlap")
        ends = (np.concatenate([_end(r, True) for r in done]), np.concatenate([_end(r, False) for r in done]))
        return PreparedShape(params=params, source=source, target=target, matches=tuple(matches),
                             layout=layout, rings=tuple(done), ends=ends,
                             weights=_weights(done, layout), carries=_carries(done, layout), repairs=repairs)

    prepared = made()
    # A stroke that shrinking about a point would sweep over another ring, and so would
    # live less than STROKE_WHEN of the morph, retracts into itself instead, if that lets it
    # live longer (in as short a life, retracting moves it further: it popped more).
    if strokes:
        grown = [k for k, r in enumerate(built) if isinstance(r, _Grown)]
        lives = dict(zip(grown, prepared._raw_lifetimes, strict=True))
        shrinking = {k: r for k, r in enumerate(built) if k in strokes and isinstance(r, _Grown) and lives[k] < STROKE_WHEN}
        for k, before in shrinking.items():
            shape, other = (source, target) if before.vanishes else (target, source)
            c = around[k]
            built[k] = _placed(before.points, strokes[k].centre, before.vanishes, c, built[c] if c is not None else None,
                               shape, other, strokes[k])
        if shrinking:
            first, prepared = prepared, made()
            retracting = dict(zip(grown, prepared._raw_lifetimes, strict=True))
            back = [k for k in shrinking if retracting[k] <= lives[k]]
            for k in back:
                built[k] = shrinking[k]
            if len(back) == len(shrinking):
                return first
            if back:
                prepared = made()
    return prepared


def _placed(points: FloatArray, anchor: FloatArray, vanishes: bool, c: int | None, held: Prepared | _Grown | None,
            shape: Shape, other: Shape, stroke: _Stroke | None = None) -> _Grown:
    """A ring without a partner (not inside another such) about `anchor`: carried by the
    matched ring `c` around it (`held`), else going to its place in the other shape."""
    if isinstance(held, Prepared):
        weights = mean_value_weights(anchor, held.ends[0 if vanishes else 1])
        return _Grown(points, anchor, vanishes, c, weights, weights @ held.ends[1 if vanishes else 0], stroke=stroke)
    there = matching.vanishing_point(shape, other, anchor, forward=True)
    return _Grown(points, anchor, vanishes, None, None, there, stroke=stroke)


@record(frozen=True, eq=False)
class _Kept:
    """A pair's place in a RepairStore (FoldRepair's Store)."""

    prepared: PreparedShape

    def load(self) -> dict[str, np.ndarray] | None:
        assert self.prepared.repairs is not None
        return self.prepared.repairs.load(self.prepared.identity)

    def save(self, state: dict[str, np.ndarray]) -> None:
        assert self.prepared.repairs is not None
        self.prepared.repairs.save(self.prepared.identity, state)


def _identity(prepared: PreparedShape) -> str:
    """Digest of everything the raw frames are made from: the parameters, the layout, each
    ring pair's values (its `digest`: representations however obtained, computed, cached
    or read from .rep files, count by their values) and each unmatched ring and carry."""
    import json

    def plain(ring: Prepared | _Grown | _Carry | _Stroke | None) -> object:
        if isinstance(ring, Prepared):
            return ring.digest
        if ring is None:
            return None
        return [plain(v) if isinstance(v, _Stroke) else v for v in (getattr(ring, f.name) for f in fields(ring))]

    return digest(json.dumps(prepared.params.as_dict(), sort_keys=True), list(prepared.layout.sizes),
                  list(prepared.layout.parents), [plain(r) for r in prepared.rings],
                  [plain(c) for c in prepared.carries])


def _carries(built: list[Prepared | _Grown], layout: Layout) -> tuple[_Carry | None, ...]:
    """How each matched hole follows its part's outer ring (None for the other rings)."""
    out: list[_Carry | None] = []
    several = len(built) > 1
    for k, ring in enumerate(built):
        outer = built[layout.parents[k]]
        if not several or not isinstance(ring, Prepared):
            out.append(None)
            continue
        inside = _inside_point(ring.ends[0])
        own = mean_value_weights(inside, ring.ends[0])
        if layout.parents[k] == k or not isinstance(outer, Prepared):
            out.append(_Carry(None, own))
            continue
        out.append(_Carry(layout.parents[k], own, mean_value_weights(inside, outer.ends[0]),
                          mean_value_weights(own @ ring.ends[1], outer.ends[1])))
    return tuple(out)


def _weights(built: list[Prepared | _Grown], layout: Layout) -> FloatArray:
    out = np.empty(len(built))
    for k, ring in enumerate(built):
        # (a ring that appears or vanishes: its orientation at the end where it is a ring)
        sign = geometry.orientation(_end(ring, True)) or geometry.orientation(_end(ring, False)) or 1.0
        out[k] = -sign if layout.holes[k] else sign
    return out


def _end(ring: Prepared | _Grown, at_source: bool) -> FloatArray:
    if isinstance(ring, Prepared):
        return ring.ends[0 if at_source else 1]
    return ring.end(at_source)


def _containers(matches: list[RingMatch], source: Shape, target: Shape) -> list[int | None]:
    """For each match, the index of the match holding the ring directly around it (None
    for a part inside no hole), on whichever side the ring exists."""
    by_source = {m.source: k for k, m in enumerate(matches) if m.source is not None}
    by_target = {m.target: k for k, m in enumerate(matches) if m.target is not None}
    out: list[int | None] = []
    for m in matches:
        if m.source is not None:
            c = source.container[m.source]
            out.append(by_source[c] if c != -1 else None)
        else:
            assert m.target is not None
            c = target.container[m.target]
            out.append(by_target[c] if c != -1 else None)
    return out


def _frame_order(source: Shape, target: Shape, matches: list[RingMatch]) -> list[RingMatch]:
    """Down the nesting: each part's outer ring, then its holes, then the islands in those
    holes (parts again), in the order `match` gives them."""
    around = _containers(matches, source, target)
    out: list[RingMatch] = []

    def walk(k: int) -> None:
        out.append(matches[k])
        holes = [h for h in range(len(matches)) if around[h] == k]
        out.extend(matches[h] for h in holes)
        for h in holes:
            for island in (i for i in range(len(matches)) if around[i] == h):
                walk(island)

    for k in range(len(matches)):
        if around[k] is None:
            walk(k)
    return out


def _parents(matches: list[RingMatch], source: Shape, target: Shape) -> tuple[int, ...]:
    around = _containers(matches, source, target)
    return tuple(k if c is None else c for k, c in enumerate(around))


def _vertex_pairs(source: Shape, target: Shape, pairs: object) -> list[tuple[int, int, int, int]]:
    """(source ring, target ring, index in source ring, index in target ring) per pair."""
    if pairs is None:
        return []
    arr = correspondence.index_pairs(pairs)
    for col, what in ((0, "source"), (1, "target")):  # in the shape's numbers, before rings split them
        if (k := correspondence.first_repeat(arr[:, col])) is not None:
            raise CorrespondenceError(f"{what} vertex {arr[k, col]} appears in more than one pair")
    out = []
    for i, j in arr.tolist():
        for v, shape, what in ((i, source, "source"), (j, target, "target")):
            if not 0 <= v < shape.vertex_count:
                raise CorrespondenceError(
                    f"{what} vertex {v} is out of range (the {what} has {shape.vertex_count} vertices)")
        (a, ia), (b, jb) = source.locate(i), target.locate(j)
        out.append((a, b, ia, jb))
    return out
