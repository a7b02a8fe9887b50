"""The five stages wired together: `prepare` once per pair (stages 1-3), `Prepared.frames`
per batch of times (stages 4-5)."""

from __future__ import annotations

import functools
from collections.abc import Callable, Iterable, Iterator, Sequence
from typing import TYPE_CHECKING

import numpy as np

from ..errors import ConvergenceError, CorrespondenceError, InputError
from ..records import astuple, field, record
from ..types import MAX_FRAMES, FloatArray, IntArray, MorphParams
from . import baselines, correspondence, evolution, geometry, representation, schedule
from .digest import digest
from .interpolate import Interpolator, global_turn, make_interpolator
from .reconstruct import reconstruct, reconstruct_even
from .repair import KEEP_FRAMES_UP_TO, FoldRepair, probe_times
from .representation import Representation
from .ring import Ring, make_ring

if TYPE_CHECKING:
    from .shape_pipeline import PreparedShape

#: Computes a ring's representation; the cache layer passes a caching version.
Represent = Callable[[FloatArray, MorphParams], Representation]


def represent(points: FloatArray, params: MorphParams) -> Representation:
    """Stage 2 for one counter-clockwise ring."""
    return representation.build(evolution.evolve(points, params))


@record(frozen=True, eq=False)
class Prepared:
    """A source/target pair ready for interpolation.

    source_index, target_index : (M,) float arrays
        Input positions of source and target at each output vertex, the full
        correspondence in the source's input orientation: an input vertex index, or
        i + f for the point f of the way along the input edge from vertex i to i + 1
        (a point the completion inserted; see `geometry.at_positions`).
    """

    params: MorphParams
    source: Ring
    target: Ring
    source_index: FloatArray
    target_index: FloatArray
    depth_source: int
    depth_target: int
    steps_source: int
    steps_target: int
    start: correspondence.StartChoice | None
    interpolator: Interpolator
    ends: tuple[FloatArray, FloatArray]  # source and target vertices in output order
    _output_order: IntArray
    _end_areas: tuple[float, float]  # signed areas of the ends, in output order
    _intrinsic: baselines.Intrinsic | None = None
    features_matched: int = 0  # feature pairs stage 1 added to the given (or start) pairs
    #: Raw frames at the repair's probe times that stage 1 made to compare alignments (in
    #: the interpolator's order), handed on once to the first that asks for those times.
    _made_ahead: list[FloatArray] = field(default_factory=list, compare=False)

    #: The values (see `values`) that follow from the input and the others.
    DERIVED = ("source_end", "target_end", "order")

    @property
    def depth(self) -> int:
        """Correlated depth: evolution levels each vertex path has after stage 3."""
        return self.interpolator.depth

    @property
    def global_rotation(self) -> float:
        return self.interpolator.global_rotation

    @functools.cached_property
    def repair(self) -> FoldRepair:
        """The pair's fold repair (probes its raw frames on first use)."""
        repair = FoldRepair(self.raw_frames, geometry.Layout.single(len(self.source_index)))
        self._made_ahead.clear()  # (unused where its findings were restored)
        return repair

    @functools.cached_property
    def digest(self) -> str:
        """SHA-256 of the pair's values (not of how they were obtained): equal for a pair
        computed, read from the pair cache or built on representations read from files."""
        return digest(*self.values().items())

    def values(self) -> dict[str, object]:
        """Everything of the pair but its parameters and rings, as arrays and numbers: what
        a pair cache entry holds (less what the input gives: `DERIVED`), what `digest` is of."""
        it = self.interpolator
        return {"A": it.A, "B": it.B, "omega": it.omega,
                "centroids": np.array([it.centroid0, it.centroid1]), "global_rotation": np.float64(it.global_rotation),
                "source_index": self.source_index, "target_index": self.target_index,
                "levels": np.array([self.depth_source, self.depth_target, self.steps_source, self.steps_target,
                                    self.features_matched]),
                "start": np.array([] if self.start is None else astuple(self.start), dtype=np.float64),
                "source_end": self.ends[0], "target_end": self.ends[1], "order": self._output_order}

    @classmethod
    def restore(cls, source: object, target: object, params: MorphParams, stored: dict[str, np.ndarray],
                names: tuple[str, str] = ("source", "target")) -> Prepared:
        """The pair of `source` and `target` whose `values`, less what the input gives
        (`DERIVED`), are `stored`; ValueError if they cannot be this pair's."""
        p, q = make_ring(source, names[0]), make_ring(target, names[1])
        a, b, omega, centroids, rotation, levels, start, source_pos, target_pos = (
            np.asarray(stored[k]) for k in ("A", "B", "omega", "centroids", "global_rotation", "levels", "start",
                                            "source_index", "target_index"))
        m = len(a)
        floats = (omega, rotation, start, source_pos, target_pos)
        if not (a.dtype == b.dtype == centroids.dtype == np.complex128 and a.ndim == 2 and m >= 3
                and all(x.dtype == np.float64 for x in floats)
                and a.shape == b.shape == omega.shape and a.shape[1] >= 1 and centroids.shape == (2,)
                and rotation.shape == () and levels.shape == (5,) and levels.dtype.kind == "i"
                and start.shape in ((0,), (6,)) and source_pos.shape == target_pos.shape == (m,)):
            raise ValueError("pair values of the wrong shapes")
        for x in (*floats, a, b, centroids):
            if not np.isfinite(x).all():
                raise ValueError("pair values not finite")
        for pos, ring in ((source_pos, source), (target_pos, target)):
            if not (np.all(pos >= 0) and np.all(pos < len(np.asarray(ring)))):
                raise ValueError("input positions outside the polygon")
        order = (-np.arange(m)) % m if p.reversed else np.arange(m)
        ends = (geometry.at_positions(np.asarray(source, dtype=np.float64), source_pos),
                geometry.at_positions(np.asarray(target, dtype=np.float64), target_pos))
        choice = None if len(start) == 0 else correspondence.StartChoice(
            int(start[0]), int(start[1]), float(start[2]), float(start[3]), bool(start[4]), bool(start[5]))
        return cls(params=params, source=p, target=q, source_index=source_pos, target_index=target_pos,
                   depth_source=int(levels[0]), depth_target=int(levels[1]), steps_source=int(levels[2]),
                   steps_target=int(levels[3]), start=choice,
                   interpolator=Interpolator(a, b, omega, complex(centroids[0]), complex(centroids[1]),
                                             float(rotation)),
                   ends=ends, _output_order=order,
                   _end_areas=(geometry.centred_area(ends[0]), geometry.centred_area(ends[1])),
                   _intrinsic=baselines.Intrinsic(*ends) if params.method == "intrinsic" else None,
                   features_matched=int(levels[4]))

    def frame(self, t: float) -> FloatArray:
        """(M, 2) intermediate polygon at time t in [0, 1]."""
        return next(self.iter_frames([one_time(t)]))

    def frames(self, times: Sequence[float] | FloatArray) -> FloatArray:
        """(F, M, 2) intermediate polygons."""
        times = checked_times(times)
        return _stack(self.iter_frames(times), times, len(self._output_order))

    def iter_frames(self, times: Sequence[float] | FloatArray, decimals: int | None = None) -> Iterator[FloatArray]:
        """The frames one by one (for progress reporting); the ends are the input points bit
        for bit. `decimals`: the frames are to be written rounded so (see
        FoldRepair.check_made)."""
        return _with_ends(raw_source(self), functools.partial(self._finish, decimals=checked_decimals(decimals)),
                          self.ends, times)

    def _finish(self, frame: FloatArray, t: float, decimals: int | None = None) -> FloatArray:
        """The corrections: fold repair, then the area schedule (a uniform scaling, which
        cannot make a frame cross)."""
        area, untangle = self.params.corrections
        smoothed, raw = False, frame
        if untangle:
            repaired = self.repair(frame, t)
            smoothed, frame = repaired is not frame, repaired
        if area == "linear":
            a0, a1 = self._end_areas
            sign = 1.0 if a0 > 0 else -1.0
            wanted = sign * ((1 - t) * a0 + t * a1)
            limit = schedule.extent_limit(raw, sign * geometry.centred_area(raw), wanted, self.ends) if smoothed else np.inf
            frame = schedule.scale_to_area(frame, wanted, sign, limit)
        if untangle:
            frame = self.repair.check_made(frame, t, self._orientation, decimals, smoothed)
        return frame

    @functools.cached_property
    def _orientation(self) -> FloatArray:
        """(1,): the ring's turn at the ends (both run round alike in output order)."""
        return np.array([geometry.orientation(self.ends[0])])

    def raw_frames(self, times: FloatArray, direct: bool = False) -> Iterator[FloatArray]:
        """The method's frames before the corrections, in output order; evenly spaced times
        take the cheaper incremental reconstruction unless `direct` (whose frames are the
        same bits however many are asked for), and the probe times the frames stage 1 made
        (`_made_ahead`), once."""
        method = self.params.method
        if method == "linear":
            yield from (baselines.linear(*self.ends, float(t)) for t in times)
        elif self._intrinsic is not None:
            yield from (self._intrinsic(float(t)) for t in times)
        else:
            steps = np.diff(times)
            if self._made_ahead and not direct and np.array_equal(times, probe_times()):
                # (the same bits as _evenly's below)
                polys: Iterable[FloatArray] = self._made_ahead[:]
                self._made_ahead.clear()
            elif not direct and len(times) > 2 and np.all(np.abs(steps - steps[0]) <= 1e-15):
                polys = _evenly(self.interpolator, times)
            else:
                polys = (reconstruct(self.interpolator, float(t)) for t in times)
            yield from (poly[self._output_order] for poly in polys) if self.source.reversed else polys


def _folds(pair: Prepared | PreparedShape) -> bool:
    """Whether the pair's frames are fold-repaired somewhere. Their raw frames are then made
    directly, not incrementally: the repair's flow magnifies the incremental frames' round-off
    (1e-14) a thousandfold, and the frame at a given t would differ in its last printed digits
    between 21 and 41 frames."""
    return bool(pair.params.corrections[1] and pair.repair.crossing_probes)


def raw_source(pair: Prepared | PreparedShape) -> Callable[[FloatArray], Iterator[FloatArray]]:
    """The pair's raw frames at given times: the repair's probe frames where they are those
    times (a pair that folds nowhere, at the probe times: FoldRepair.take_frames), else
    made (directly if the pair folds, see `_folds`)."""
    direct = _folds(pair)

    def raw(times: FloatArray) -> Iterator[FloatArray]:
        made = pair.repair.take_frames(times) if pair.params.corrections[1] and not direct else None
        return made if made is not None else pair.raw_frames(times, direct=direct)

    return raw


def checked_times(times: object) -> FloatArray:
    """(F,) frame times from a number or a flat list of them (an iterator too): finite
    real numbers (t below 0 or above 1 is the nearer end), else InputError (NaN gave the
    target's frame)."""
    if isinstance(times, Iterator):
        times = list(times)
    try:
        if np.iscomplexobj(times):  # type: ignore[arg-type]
            raise TypeError
        arr = np.asarray(times, dtype=np.float64)
    except (TypeError, ValueError, OverflowError):
        raise InputError("times must be a number or a flat list of numbers") from None
    if arr.ndim > 1:
        raise InputError(f"times must be a flat list of numbers, not of shape {arr.shape}")
    if not np.isfinite(arr).all():
        raise InputError("times must be finite (t outside [0, 1] gives the nearer end)")
    return arr.reshape(-1)


def checked_decimals(decimals: object) -> int | None:
    """The decimals frames are written with (None: not rounded): 0 to 15."""
    if decimals is None:
        return None
    if not isinstance(decimals, (int, np.integer)) or isinstance(decimals, bool) or not 0 <= decimals <= 15:
        raise InputError(f"decimals must be a whole number from 0 to 15 or None, got {decimals!r}")
    return int(decimals)


def one_time(t: object) -> float:
    """The t of a single frame (`frame`; several are `frames`)."""
    if np.ndim(t) != 0:  # type: ignore[arg-type]
        raise InputError("frame takes one t; frames takes several")
    return float(checked_times(t)[0])


def _stack(frames: Iterator[FloatArray], times: Sequence[float] | FloatArray, n: int) -> FloatArray:
    out = np.empty((len(np.asarray(times).reshape(-1)), n, 2))
    for k, frame in enumerate(frames):
        out[k] = frame
    return out


def _with_ends(raw: Callable[[FloatArray], Iterator[FloatArray]], finish: Callable[[FloatArray, float], FloatArray],
               ends: tuple[FloatArray, FloatArray], times: Sequence[float] | FloatArray) -> Iterator[FloatArray]:
    """Frames at `times`: the ends bit for bit at t <= 0 and t >= 1, the raw frames
    corrected by `finish` in between."""
    times = checked_times(times)
    inner = (times > 0.0) & (times < 1.0)
    frames = iter(raw(times[inner]))
    for t, is_inner in zip(times, inner, strict=True):
        if is_inner:
            frame = next(frames)
            yield finish(frame, float(t))
        else:
            yield ends[0 if t <= 0.0 else 1].copy()


def _ring_pairs(pairs: object, source: Ring, target: Ring) -> IntArray:
    n_src, n_tgt = len(source.from_input), len(target.from_input)
    arr = correspondence.index_pairs(pairs)
    correspondence.check_range(arr, n_src, n_tgt)
    mapped = np.stack([source.from_input[arr[:, 0]], target.from_input[arr[:, 1]]], axis=1)
    for col, what in ((0, "source"), (1, "target")):
        if (k := correspondence.first_repeat(mapped[:, col])) is not None:
            raise CorrespondenceError(
                f"{what} vertex {arr[k, col]} appears in more than one pair (repeated vertices count as one)")
    return mapped


#: Two rings of at least this many vertices each are evolved side by side, one in a
#: second thread (numpy and LAPACK work without the interpreter lock): 200k vertices each,
#: 4.8 -> 3.0 s on two cores. Each ring's representation is the same either way.
SIDE_BY_SIDE_FROM = 50_000


def _both(represent_fn: Represent, p: FloatArray, q: FloatArray, params: MorphParams,
          names: tuple[str, str] = ("source", "target")) -> tuple[Representation, Representation]:
    """Stage 2 for both rings (side by side if large); an evolution that fails names its
    polygon."""
    def one(points: FloatArray, name: str) -> Representation:
        try:
            return represent_fn(points, params)
        except ConvergenceError as exc:
            raise ConvergenceError(f"{name}: {exc}") from None

    if min(len(p), len(q)) < SIDE_BY_SIDE_FROM or (p.shape == q.shape and np.array_equal(p, q)):
        # (the same ring twice: the second is the first's cache hit)
        return one(p, names[0]), one(q, names[1])
    from concurrent.futures import ThreadPoolExecutor

    with ThreadPoolExecutor(max_workers=1) as other:
        later = other.submit(one, q, names[1])
        rep_p = one(p, names[0])
        return rep_p, later.result()


#: Matched features are kept unless the morph's global rotation they imply (read off the
#: coarsest level, as the interpolation does) lies further from the pair's own (the start
#: choice's, or by arc length) than arc length's by more than this: matching an outline's
#: ends to another's corners can swing it round (a slider into a bracket: 84 degrees; the
#: spiral of spiral-to-comb, which then folded at once and popped twice as much).
EXTRA_TURN = np.radians(10.0)
#: ... and unless the raw frames they give fold over this many times as much as arc
#: length's do (the folded parts of their areas, geometry.folded_area, summed over the
#: probe times): matching the corners of @ and a made its frames fold 5.8 times as much,
#: and the repair's blobs popped 0.064 of the diagonal (arc length: 0.034). Where they fold
#: less (coast-to-2, hand-to-turned-comb: 0.13, 0.16 times), they keep detail.
FOLD_MARGIN = 2.0


def _global_turn(rep_p: Representation, rep_q: Representation, full: correspondence.Completion) -> float:
    return global_turn(rep_p.roots(full.source, full.source_fraction), rep_q.roots(full.target, full.target_fraction))


def _turns_no_further(rep_p: Representation, rep_q: Representation, by_arc: correspondence.Completion,
                      aligned: correspondence.Completion, start: correspondence.StartChoice | None) -> bool:
    """Whether the global rotation `aligned` implies lies at most EXTRA_TURN further from the
    pair's own than arc length's (`by_arc`)."""
    arc_turn = _global_turn(rep_p, rep_q, by_arc)
    upright = arc_turn if start is None else start.rotation
    turn = _global_turn(rep_p, rep_q, aligned)
    return bool(abs(geometry.wrap_angle(turn - upright)) <= abs(geometry.wrap_angle(arc_turn - upright)) + EXTRA_TURN)


def _interpolator(rep_p: Representation, rep_q: Representation, full: correspondence.Completion,
                  params: MorphParams) -> Interpolator:
    r0, r1 = representation.correlate(rep_p.take(full.source, full.source_fraction),
                                      rep_q.take(full.target, full.target_fraction))
    return make_interpolator(r0, r1, use_in_out=params.use_in_out)


def _evenly(interpolator: Interpolator, times: FloatArray) -> Iterator[FloatArray]:
    """Raw frames at evenly spaced `times`, by the incremental reconstruction."""
    return reconstruct_even(interpolator, float(times[0]), float(times[1] - times[0]), len(times))


def _folded(interpolator: Interpolator, keep: bool) -> tuple[float, list[FloatArray]]:
    """The raw frames at the repair's probe times: their folded parts (geometry.folded_area)
    summed, and the frames themselves if `keep` (as `Prepared.raw_frames` makes them)."""
    total, kept = 0.0, []
    for frame in _evenly(interpolator, probe_times()):
        total += geometry.folded_area(frame)
        if keep:
            kept.append(frame)
    return total, kept


def prepare(
    source: object,
    target: object,
    pairs: object = None,
    params: MorphParams | None = None,
    *,
    names: tuple[str, str] = ("source", "target"),
    represent_fn: Represent = represent,
    rotation: float | None = None,
    features: bool | None = None,
) -> Prepared:
    """Stages 1-3: complete the correspondence, build and correlate both representations.

    Parameters
    ----------
    source, target : (n, 2) array-likes
        Simple polygons, either orientation, open rings.
    pairs : (k, 2) int array-like or None
        Partial correspondence as input vertex indices; None or empty chooses a start pair.
    names : (str, str)
        How error messages name the two polygons.
    represent_fn : callable
        Stage 2 for one ring (the CLI passes a caching one).
    rotation : float or None
        For an automatic start pair: the rotation (radians) the pair is taken to turn by,
        as the other rings of its shape do; None decides it from this pair alone.
    features : bool or None
        Whether matched features are kept, as stage 1 decided it before for the same pair
        and parameters (`features_matched` > 0; the pair cache keeps it for pairs too large
        to store); None decides it (the turn and fold tests below).
    """
    params = params or MorphParams()
    if not isinstance(params, MorphParams):
        raise InputError(f"params must be a MorphParams, got {type(params).__name__}")
    if rotation is not None and not (isinstance(rotation, (int, float, np.integer, np.floating))
                                     and np.isfinite(rotation)):
        raise InputError(f"rotation must be a finite number of radians, got {rotation!r}")
    if features is not None and not isinstance(features, bool):
        raise InputError(f"features must be True, False or None, got {features!r}")
    p = make_ring(source, names[0])
    q = make_ring(target, names[1])
    # Evolution does not depend on the correspondence; the automatic start pair uses its
    # coarsest level, so stage 2 runs before stage 1 here.
    rep_p, rep_q = _both(represent_fn, p.points, q.points, params, names)
    start = None
    if pairs is not None:
        pairs = correspondence.index_pairs(pairs)
    if pairs is None or len(pairs) == 0:
        start = correspondence.choose_start(p.points, q.points, rep_p.coarsest(), rep_q.coarsest(),
                                            rotation=rotation)
        ring_pairs = np.array([[start.source_vertex, start.target_vertex]])
    else:
        ring_pairs = _ring_pairs(pairs, p, q)
    try:
        ring_pairs = correspondence.check_pairs(ring_pairs, p.n, q.n, (p.input_index, q.input_index))
    except CorrespondenceError as exc:
        if p.reversed == q.reversed:  # both run as given, or both the other way: the same order
            raise
        raise CorrespondenceError(f"{exc} (one polygon runs clockwise, the other counter-clockwise)") from None
    full = correspondence.complete(p.points, q.points, ring_pairs, params.completion_used)
    matched = 0
    interp: Interpolator | None = None
    made: list[FloatArray] = []  # raw frames at the probe times, if stage 1 made them

    def keep(completion: correspondence.Completion) -> bool:
        """Whether stage 1 keeps the probe frames it makes for the repair (within its budget)."""
        return (params.method == "gg" and params.corrections[1]
                and len(probe_times()) * len(completion.source) <= KEEP_FRAMES_UP_TO)
    # A similar pair is aligned by arc length already: matching could only move it off that.
    if params.align_used == "features" and features is not False and not (start is not None and start.similar):
        anchors = correspondence.align(p.points, q.points, ring_pairs, None if start is None else start.rotation,
                                       rep_p.coarsest(), rep_q.coarsest())
        if len(anchors) > len(ring_pairs):
            aligned = correspondence.complete(p.points, q.points, anchors, params.completion_used)
            if features:
                full, matched = aligned, len(anchors) - len(ring_pairs)
            elif _turns_no_further(rep_p, rep_q, full, aligned, start):
                by_features = _interpolator(rep_p, rep_q, aligned, params)
                folded, made = _folded(by_features, keep(aligned))
                # (arc length's frames are made only where these fold: else none fold less)
                arc = _interpolator(rep_p, rep_q, full, params) if folded > 0.0 else None
                arc_folded, arc_made = (0.0, []) if arc is None else _folded(arc, keep(full))
                if arc is not None and folded > FOLD_MARGIN * arc_folded:
                    interp, made = arc, arc_made
                else:
                    full, matched, interp = aligned, len(anchors) - len(ring_pairs), by_features
    if interp is None:
        interp = _interpolator(rep_p, rep_q, full, params)
    m = len(full.source)
    order = (-np.arange(m)) % m if p.reversed else np.arange(m)
    source_pos = p.input_position(full.source, full.source_fraction)[order]
    target_pos = q.input_position(full.target, full.target_fraction)[order]
    source_pts = geometry.at_positions(np.asarray(source, dtype=np.float64), source_pos)
    target_pts = geometry.at_positions(np.asarray(target, dtype=np.float64), target_pos)
    return Prepared(
        params=params,
        source=p,
        target=q,
        source_index=source_pos,
        target_index=target_pos,
        depth_source=rep_p.depth,
        depth_target=rep_q.depth,
        steps_source=rep_p.steps,
        steps_target=rep_q.steps,
        start=start,
        interpolator=interp,
        ends=(source_pts, target_pts),
        _output_order=order,
        _end_areas=(geometry.centred_area(source_pts), geometry.centred_area(target_pts)),
        _intrinsic=baselines.Intrinsic(source_pts, target_pts) if params.method == "intrinsic" else None,
        features_matched=matched,
        _made_ahead=made,
    )


def morph(
    source: object,
    target: object,
    pairs: object = None,
    frames: int = 21,
    params: MorphParams | None = None,
) -> FloatArray:
    """(frames, M, 2) polygons at t evenly spaced from 0 to 1 inclusive."""
    if not isinstance(frames, (int, np.integer)) or isinstance(frames, bool) or not 2 <= frames <= MAX_FRAMES:
        raise InputError(f"frames must be a whole number from 2 to {MAX_FRAMES}, got {frames!r}")
    return prepare(source, target, pairs, params).frames(np.linspace(0.0, 1.0, frames))
