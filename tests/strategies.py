"""Hypothesis strategies for awkward simple polygons, and the morph properties checked on
them (shared by tests/test_fuzz.py and bench/fuzz.py).

Each polygon is built by numpy from a few drawn numbers (kind, size, a seed and shape
parameters), then placed at a drawn scale (1e-30 .. 1e30), rotation and offset (up to 1e5
of its size away from the origin).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from hypothesis import strategies as st

from polymorph_cli import PolymorphError, prepare
from polymorph_cli.core import geometry
from polymorph_cli.core.ring import make_ring

KINDS = ("star", "spikes", "concave-hull", "comb", "collinear", "spiral", "triangle", "needle")


def _star(rng: np.random.Generator, n: int, spread: float) -> np.ndarray:
    angles = 2 * np.pi * (np.arange(n) + rng.uniform(0.05, 0.95, n)) / n
    radii = 1.0 + spread * rng.uniform(-1, 1, n)
    return np.stack([radii * np.cos(angles), radii * np.sin(angles)], axis=1)


def _spikes(rng: np.random.Generator, n: int, depth: float) -> np.ndarray:
    # Alternating tips and valleys: a star with needle-sharp points.
    k = np.arange(2 * max(n // 2, 3))
    angles = np.pi * k / (len(k) / 2) + rng.uniform(-0.2, 0.2, len(k)) * np.pi / len(k)
    radii = np.where(k % 2 == 0, rng.uniform(0.8, 1.2, len(k)), depth * rng.uniform(0.5, 1.0, len(k)))
    return np.stack([radii * np.cos(angles), radii * np.sin(angles)], axis=1)


def _concave_hull(rng: np.random.Generator, n: int, ratio: float) -> np.ndarray | None:
    import shapely

    hull = shapely.concave_hull(shapely.multipoints(rng.uniform(size=(max(n, 4), 2))), ratio=ratio)
    if hull.geom_type != "Polygon" or hull.is_empty:
        return None
    return np.asarray(hull.exterior.coords)[:-1]


def _comb(rng: np.random.Generator, n: int, gap: float) -> np.ndarray:
    # Teeth 1 wide and 5 long, `gap` apart: neighbouring teeth nearly touch.
    teeth = max(2, n // 4)
    pts = [[0.0, 0.0], [teeth * (1 + gap) - gap, 0.0]]
    for k in reversed(range(teeth)):
        x0 = k * (1 + gap)
        pts += [[x0 + 1, 5.0], [x0, 5.0]]
        if k:
            pts += [[x0, 0.2], [x0 - gap, 0.2]]
    return np.array(pts)[::-1] * [1, rng.uniform(0.5, 2)]


def _collinear(rng: np.random.Generator, n: int, run: int) -> np.ndarray:
    # An L whose edges are long runs of collinear vertices.
    corners = np.array([[0, 0], [3, 0], [3, 1], [1, 1], [1, 3], [0, 3]], float)
    nxt = np.roll(corners, -1, axis=0)
    s = np.arange(run) / run
    return (corners[:, None] + s[None, :, None] * (nxt - corners)[:, None]).reshape(-1, 2)


def _spiral(rng: np.random.Generator, n: int, turns: float) -> np.ndarray:
    s = np.linspace(0, 1, max(n // 2, int(8 * turns) + 4))  # coarser would cross itself
    a = 2 * np.pi * turns * s
    outer = np.stack([(1.25 + 3 * s) * np.cos(a), (1.25 + 3 * s) * np.sin(a)], 1)
    inner = np.stack([(1 + 3 * s) * np.cos(a), (1 + 3 * s) * np.sin(a)], 1)
    return np.vstack([outer, inner[::-1]])


def _needle(rng: np.random.Generator, n: int, width: float) -> np.ndarray:
    length = rng.uniform(2, 200)
    lo, hi = 0.5 - width / 2, 0.5 + width / 2
    return np.array([[0, 0], [1, 0], [1, lo], [1 + length, 0.5], [1, hi], [1, 1], [0, 1]], float)


@dataclass(frozen=True)
class Shape:
    kind: str
    vertices: np.ndarray

    def __repr__(self) -> str:  # what hypothesis prints for a failing example
        return f"Shape({self.kind!r}, np.array({self.vertices.tolist()!r}))"


@st.composite
def polygons(draw: st.DrawFn, max_vertices: int = 60, kinds: tuple[str, ...] = KINDS) -> Shape:
    """An awkward polygon, not always simple after placement (rounding far from the
    origin can fold it; such inputs must be refused with a PolymorphError)."""
    kind = draw(st.sampled_from(kinds))
    n = draw(st.integers(3, max_vertices))
    rng = np.random.default_rng(draw(st.integers(0, 2**32 - 1)))
    if kind == "star":
        p = _star(rng, n, draw(st.floats(0.0, 0.95)))
    elif kind == "spikes":
        p = _spikes(rng, n, draw(st.floats(0.001, 0.5)))
    elif kind == "concave-hull":
        p = _concave_hull(rng, n, draw(st.floats(0.05, 1.0)))
        if p is None:
            p = _star(rng, n, 0.5)
    elif kind == "comb":
        p = _comb(rng, n, draw(st.sampled_from([1e-6, 1e-4, 1e-2, 0.3])))
    elif kind == "collinear":
        p = _collinear(rng, n, draw(st.integers(1, max(1, max_vertices // 6))))
    elif kind == "spiral":
        p = _spiral(rng, n, draw(st.floats(0.3, 2.5)))
    elif kind == "triangle":
        p = rng.normal(size=(3, 2)) * [1, draw(st.sampled_from([1.0, 1e-3, 1e-6]))]
    else:
        p = _needle(rng, n, draw(st.sampled_from([1e-2, 1e-3, 1e-5])))
    if draw(st.booleans()):
        p = p[::-1]  # clockwise
    scale = 10.0 ** draw(st.integers(-30, 30))
    turn = draw(st.floats(0, 2 * np.pi))
    rot = np.array([[np.cos(turn), -np.sin(turn)], [np.sin(turn), np.cos(turn)]])
    far = 10.0 ** draw(st.integers(0, 5)) * draw(st.sampled_from([0.0, 1.0]))
    offset = far * rng.normal(size=2)
    return Shape(kind, ((p @ rot.T) + offset) * scale)


@st.composite
def pairs_for(draw: st.DrawFn, n_source: int, n_target: int) -> list[list[int]] | None:
    """None, or up to 3 pairs in the same (ascending) cyclic order on both polygons."""
    k = draw(st.integers(0, min(3, n_source, n_target)))
    if k == 0:
        return None
    src = sorted(draw(st.lists(st.integers(0, n_source - 1), min_size=k, max_size=k, unique=True)))
    tgt = sorted(draw(st.lists(st.integers(0, n_target - 1), min_size=k, max_size=k, unique=True)))
    return [[int(i), int(j)] for i, j in zip(src, tgt, strict=True)]


def same_orientation(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """b, reversed if needed to run the same way round as a (so ascending pairs keep
    the same cyclic order on both)."""
    return b if (geometry.signed_area(a) > 0) == (geometry.signed_area(b) > 0) else b[::-1]


def check_morph(source: np.ndarray, target: np.ndarray, pairs: list[list[int]] | None,
                frames: int = 7) -> str:
    """Run a morph and check its properties; returns "ok", "Class: message" of the
    PolymorphError (the only exceptions allowed out) or "CrossingReported: ..." for frames
    the fold repair reports it could not untangle. AssertionError on a broken property; any
    other exception propagates (a bug)."""
    try:
        prepared = prepare(source, target, pairs)
        out = prepared.frames(np.linspace(0.0, 1.0, frames))
    except PolymorphError as exc:
        return f"{type(exc).__name__}: {exc}"
    assert out.shape == (frames, len(prepared.source_index), 2)
    assert np.isfinite(out).all(), "a frame has a non-finite coordinate"
    # The ends are the input points bit for bit, and every input vertex is among them.
    np.testing.assert_array_equal(out[0], geometry.at_positions(np.asarray(source, float), prepared.source_index))
    np.testing.assert_array_equal(out[-1], geometry.at_positions(np.asarray(target, float), prepared.target_index))
    rings = make_ring(source), make_ring(target)
    for ring, pos in zip(rings, (prepared.source_index, prepared.target_index), strict=True):
        whole = set(pos[pos == np.floor(pos)].astype(int).tolist())
        assert set(ring.input_index.tolist()) <= whole, "an input vertex is missing from the frames"
    # Frames are simple (GEOS) and run round as the ends do, but for those the repair could
    # not untangle and says so.
    times = np.linspace(0.0, 1.0, frames).tolist()
    sign = geometry.orientation(out[0])
    crossing = {t for t, frame in zip(times, out, strict=True)
                if not geometry.is_simple(frame) or geometry.orientation(frame) * sign < 0}
    silent = crossing - prepared.repair.left_crossing
    assert not silent, f"frames at t = {sorted(silent)} cross or run inside out, and the repair did not say so"
    for i, j in pairs or []:  # each pair is one output vertex at both ends
        # A run of repeated input vertices is held at its first vertex.
        si = rings[0].input_index[rings[0].from_input[i]]
        tj = rings[1].input_index[rings[1].from_input[j]]
        at = np.flatnonzero((prepared.source_index == si) & (prepared.target_index == tj))
        assert len(at) >= 1, f"pair {i}:{j} is not held"
        assert np.array_equal(out[0][at[0]], source[i]) and np.array_equal(out[-1][at[0]], target[j])
    if crossing:
        return f"CrossingReported: {len(crossing)} of {frames} frames the repair could not untangle"
    return "ok"
