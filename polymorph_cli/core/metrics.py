"""Quality figures of a frame sequence. Every figure is relative, so scale does not matter.

frames : (F, M, 2) with times t : (F,), vertex k of every frame joining source vertex
source_index[k] to target vertex target_index[k].
"""

from __future__ import annotations

import numpy as np

from ..records import asdict, field, record
from ..types import FloatArray, IntArray
from . import geometry
from .geometry import Layout

#: A pair whose best similarity fit leaves less than this (relative) counts as similar.
NEAR_SIMILAR = 1e-3


@record
class Score:
    """See `score` for the definition of each figure."""

    frames: int
    self_intersecting_frames: int
    crossings: list[dict] = field(default_factory=list)
    invalid_frames: int | None = None
    # (None: no number, as for frames whose ends have no area or no length)
    area_deviation: float | None = 0.0
    min_area_ratio: float | None = 1.0
    endpoint_error: float | None = None
    pair_error: float | None = None
    input_similarity_residual: float | None = None
    similarity_residual: float | None = None
    perimeter_deviation: float | None = 0.0
    popping: float = 0.0
    distortion: float | None = 0.0

    def as_dict(self) -> dict:
        return asdict(self)


def frame_crossings(frame: FloatArray, layout: Layout | None = None) -> IntArray:
    """Edge pairs that meet in a frame, as frame edge indices (edge k joins vertex k and the
    next round its ring), after dropping repeated vertices (duplicates coincide at the ends
    of a morph) and rings shrunk to a point (a ring that appears or vanishes, at its end)."""
    layout = layout or Layout.single(len(frame))
    scale = geometry.POINT_RING * geometry.diameter_bound(frame)
    gap = np.hypot(*(frame - frame[layout.pred]).T)
    keep_parts, sizes, kept = [], [], []
    for r in range(len(layout.sizes)):
        start = int(layout.starts[r])
        ring_keep = start + np.flatnonzero(gap[start:start + layout.sizes[r]] > scale)
        if len(ring_keep) >= 3:
            keep_parts.append(ring_keep)
            sizes.append(len(ring_keep))
            kept.append(r)
        elif len(layout.sizes) == 1 or np.ptp(layout.ring(frame, r), axis=0).max() > scale:
            return np.array([[start, start]])  # a ring of fewer than three distinct vertices
    if not keep_parts:  # every ring closed to a point
        return np.zeros((0, 2), dtype=np.int64)
    keep = np.concatenate(keep_parts)
    # Which ring is whose hole does not change crossings; which part a ring is in does,
    # where parts may overlap.
    part = layout.part_of.tolist()
    parents = tuple(kept.index(part[r]) if layout.overlap and part[r] in kept else k for k, r in enumerate(kept))
    hits = geometry.crossing_edges(frame[keep], layout=Layout(tuple(sizes), parents, overlap=layout.overlap))
    # Edge j of the reduced ring runs from keep[j] to the vertex before the next kept one:
    # name it by its first frame vertex.
    return keep[hits] if len(hits) else hits


def _filled_area(frame: FloatArray, layout: Layout) -> float:
    """Area of the outer rings less that of the holes; one ring: its signed area (so a frame
    that turns inside out counts negative)."""
    if len(layout.sizes) == 1:
        return geometry.centred_area(frame)
    total = 0.0
    for r in range(len(layout.sizes)):
        a = abs(geometry.centred_area(layout.ring(frame, r)))
        total += -a if layout.holes[r] else a
    return total


def _ratio(num: float, den: float) -> float | None:
    """num / den, or None where that is no number (an end of no area, say)."""
    with np.errstate(all="ignore"):
        ratio = np.float64(num) / np.float64(den)
    return float(ratio) if den > 0 and np.isfinite(ratio) else None


def _similarity_fit(a: FloatArray, b: FloatArray) -> float:
    """Residual of the best similarity a -> b, relative to b's size."""
    za = a[:, 0] + 1j * a[:, 1]
    zb = b[:, 0] + 1j * b[:, 1]
    za, zb = za - za.mean(), zb - zb.mean()
    denom = np.vdot(za, za)
    if abs(denom) == 0:
        return float("inf")
    s = np.vdot(za, zb) / denom
    return float(np.abs(zb - s * za).max() / max(np.abs(zb).max(), 1e-300))


def score(
    times: FloatArray,
    frames: FloatArray,
    source: FloatArray | None = None,
    target: FloatArray | None = None,
    source_index: FloatArray | IntArray | None = None,
    target_index: FloatArray | IntArray | None = None,
    pairs: list[tuple[int, int, int]] | None = None,
    max_crossings: int = 20,
    layout: Layout | None = None,
) -> Score:
    """Figures for a morph.

    - self-intersecting frames: frames in which two non-adjacent edges meet (of one ring or
      of two rings of a `layout`), with the first `max_crossings` (frame, edge, edge) listed;
    - area deviation: max over t of |A(t) - ((1-t) A0 + t A1)| / max(A0, A1), A the enclosed
      (signed, source orientation) area, holes counted negative; min area ratio:
      min A(t) / min(A0, A1);
    - endpoint error: largest distance of a vertex of the first (last) frame from its source
      (target) vertex, relative to the bounding-box diagonal;
    - pair error: the same at t = 1 for the given pairs (source, target, frame vertex);
    - similarity residual: when the target is nearly a similarity of the source under the
      correspondence (input similarity residual, the best fit's largest residual relative
      to the target's size, below NEAR_SIMILAR), the largest such residual of any frame
      against the source;
    - perimeter deviation: max over t of |L(t) - ((1-t) L0 + t L1)| / max(L0, L1), L the
      perimeter (lost detail shortens the outline);
    - invalid frames (several rings): frames that are not a valid shape (GEOS: a ring
      crossing itself or another, a hole outside its part, overlapping parts);
    - popping: largest second difference of a vertex trajectory over consecutive frames,
      relative to the diagonal;
    - distortion: largest |L(t) - ((1-t) L0 + t L1)| over edges and frames, relative to the
      mean edge length of the two ends.
    """
    times = np.asarray(times, dtype=np.float64)
    frames = np.asarray(frames, dtype=np.float64)
    f_count = len(frames)
    crossings: list[dict] = []
    bad = 0
    for k, frame in enumerate(frames):
        hits = frame_crossings(frame, layout)
        if len(hits):
            bad += 1
            for i, j in hits[: max(0, max_crossings - len(crossings))]:
                crossings.append({"frame": k, "edges": [int(i), int(j)]})
    layout = layout or Layout.single(frames.shape[1])
    areas = np.array([_filled_area(f, layout) for f in frames])
    areas *= 1.0 if areas[0] >= 0 else -1.0  # one ring: its orientation at the start counts positive
    a0, a1 = areas[0], areas[-1]
    linear = (1 - times) * a0 + times * a1
    diag = max(geometry.diameter_bound(frames.reshape(-1, 2)), 1e-300)
    result = Score(
        frames=f_count,
        self_intersecting_frames=bad,
        crossings=crossings,
        area_deviation=_ratio(np.abs(areas - linear).max(), max(abs(a0), abs(a1))),
        min_area_ratio=_ratio(areas.min(), min(abs(a0), abs(a1))),
    )
    if len(layout.sizes) > 1:
        from .shape import frame_is_valid

        result.invalid_frames = sum(not frame_is_valid(f, layout) for f in frames)
    if f_count >= 3:
        second = frames[2:] - 2 * frames[1:-1] + frames[:-2]
        result.popping = float(np.hypot(second[..., 0], second[..., 1]).max() / diag)
    lengths = np.hypot(*(frames[:, layout.succ] - frames).transpose(2, 0, 1))
    perimeter = lengths.sum(axis=1)
    lin_perimeter = (1 - times) * perimeter[0] + times * perimeter[-1]
    result.perimeter_deviation = _ratio(np.abs(perimeter - lin_perimeter).max(), max(perimeter[0], perimeter[-1]))
    lin_len = (1 - times)[:, None] * lengths[0] + times[:, None] * lengths[-1]
    result.distortion = _ratio(np.abs(lengths - lin_len).max(), 0.5 * (lengths[0].mean() + lengths[-1].mean()))
    if source is not None and target is not None and source_index is not None and target_index is not None:
        src, tgt = np.asarray(source, float), np.asarray(target, float)
        d_src = max(geometry.diameter_bound(src), 1e-300)
        d_tgt = max(geometry.diameter_bound(tgt), 1e-300)
        ends_src = geometry.at_positions(src, np.asarray(source_index, dtype=np.float64))
        ends_tgt = geometry.at_positions(tgt, np.asarray(target_index, dtype=np.float64))
        e0 = np.hypot(*(frames[0] - ends_src).T).max() / d_src
        e1 = np.hypot(*(frames[-1] - ends_tgt).T).max() / d_tgt
        result.endpoint_error = float(max(e0, e1))
        if pairs:
            result.pair_error = float(max(
                np.hypot(*(frames[-1][k] - tgt[j])) / d_tgt for _, j, k in pairs
            ))
        own = _similarity_fit(ends_src, ends_tgt)
        if own < NEAR_SIMILAR:
            result.input_similarity_residual = own
            result.similarity_residual = float(max(_similarity_fit(ends_src, f) for f in frames))
    return result
