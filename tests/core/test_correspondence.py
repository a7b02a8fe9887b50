import numpy as np
import pytest

from polymorph_cli import MorphParams, prepare
from polymorph_cli.core import correspondence
from polymorph_cli.core.ring import make_ring
from polymorph_cli.errors import CorrespondenceError
from tests.conftest import load_sample, similarity, star_polygon


def _monotone_cover(idx: np.ndarray, n: int) -> bool:
    steps = (np.roll(idx, -1) - idx) % n
    return set(idx.tolist()) == set(range(n)) and np.all(steps <= 1) and steps.sum() == n


@pytest.mark.parametrize("m, n", [(4, 3), (10, 10), (7, 40), (40, 7)])
def test_closest_completion_covers_both_rings_in_order(rng, m, n):
    p, q = star_polygon(rng, m), star_polygon(rng, n)
    pairs = np.array([[0, 0], [m // 2, n // 3]])
    full = correspondence.complete(p, q, pairs, "closest")
    src, tgt = full.source, full.target
    assert _monotone_cover(src, m) and _monotone_cover(tgt, n)
    assert max(m, n) <= len(src) <= m + n
    assert not full.source_fraction.any() and not full.target_fraction.any()
    # The given pairs are matched.
    assert any((src == m // 2) & (tgt == n // 3))


def _strictly_round(vertex: np.ndarray, fraction: np.ndarray, n: int) -> bool:
    """Positions vertex + fraction run once round the ring, strictly increasing, and every
    vertex appears as itself (fraction 0) exactly once."""
    pos = vertex + fraction
    steps = (np.roll(pos, -1) - pos) % n
    real = vertex[fraction == 0]
    return bool(np.all(steps > 0) and abs(steps.sum() - n) < 1e-9
                and sorted(real.tolist()) == list(range(n)))


@pytest.mark.parametrize("m, n", [(4, 3), (10, 10), (7, 40), (40, 7), (300, 290)])
def test_inserting_completion_has_no_duplicates(rng, m, n):
    p, q = star_polygon(rng, m), star_polygon(rng, n)
    pairs = np.array([[0, 0], [m // 2, n // 3]])
    full = correspondence.complete(p, q, pairs)
    assert _strictly_round(full.source, full.source_fraction, m)
    assert _strictly_round(full.target, full.target_fraction, n)
    assert len(full.source) <= m + n
    # The given pairs are matched vertex to vertex.
    hit = (full.source == m // 2) & (full.target == n // 3)
    assert any(hit & (full.source_fraction == 0) & (full.target_fraction == 0))
    # Every output point is a vertex of at least one side.
    assert np.all((full.source_fraction == 0) | (full.target_fraction == 0))
    # No zero-length edge in either completed ring.
    for ring, v, f in ((p, full.source, full.source_fraction), (q, full.target, full.target_fraction)):
        from polymorph_cli.core import geometry
        pts = geometry.at_positions(ring, v + f)
        assert geometry.edge_lengths(pts).min() > 1e-9 * geometry.diameter_bound(ring)


def test_inserted_points_sit_at_the_matched_arc_length():
    # A square against a square with an extra vertex in the middle of its bottom edge: the
    # extra vertex gets a point inserted half-way along the other square's bottom edge.
    p = np.array([[0, 0], [2, 0], [2, 2], [0, 2]], float)
    q = np.array([[0, 0], [1, 0], [2, 0], [2, 2], [0, 2]], float)
    full = correspondence.complete(p, q, np.array([[0, 0]]))
    assert full.source.tolist() == [0, 0, 1, 2, 3]
    np.testing.assert_allclose(full.source_fraction, [0, 0.5, 0, 0, 0])
    assert full.target.tolist() == [0, 1, 2, 3, 4]
    assert not full.target_fraction.any()


def test_equal_counts_with_agreeing_arc_lengths_match_vertex_by_vertex(rng):
    p = star_polygon(rng, 500)
    q = similarity(np.round(p * 50, 2), 135, 1.3) + rng.normal(0, 1e-3, p.shape)
    full = correspondence.complete(p, q, np.array([[0, 0]]))
    assert full.source.tolist() == full.target.tolist() == list(range(500))


def test_one_pair_is_one_segment_round_the_boundary(rng):
    p = star_polygon(rng, 12)
    for mode in ("insert", "closest"):
        full = correspondence.complete(p, p, np.array([[3, 3]]), mode)
        assert full.source.tolist() == full.target.tolist() == [(3 + k) % 12 for k in range(12)]


def test_paper_figure_6_duplicates_a_vertex():
    # Segment with 4 vertices on P and 3 on Q: one vertex of Q is duplicated.
    p = np.array([[0, 0], [1, 0], [2.2, 0], [3, 0], [3, 3], [0, 3]], float)
    q = np.array([[0, 0], [1.5, 0], [3, 0], [3, 3], [0, 3]], float)
    full = correspondence.complete(p, q, np.array([[0, 0], [3, 2]]), "closest")
    first = [(int(a), int(b)) for a, b in zip(full.source, full.target, strict=True)][:3]
    assert first == [(0, 0), (1, 1), (2, 1)]
    # Without duplicates Q's middle vertex stays with P's closest vertex and P's other
    # interior vertex gets a point on Q's edge.
    full = correspondence.complete(p, q, np.array([[0, 0], [3, 2]]))
    assert full.source[:4].tolist() == [0, 1, 2, 3]
    assert full.target[:4].tolist() == [0, 1, 1, 2]
    assert full.target_fraction[1] == 0 and full.target_fraction[2] > 0


@pytest.mark.parametrize(
    "pairs, message",
    [
        ([[0, 0], [0, 1]], "source vertex 0 appears in more than one pair"),
        ([[0, 0], [1, 0]], "target vertex 0 appears in more than one pair"),
        ([[0, 0], [1, 2], [2, 1]], "cross"),
        ([[9, 0]], "out of range"),
    ],
)
def test_bad_pairs(pairs, message):
    with pytest.raises(CorrespondenceError, match=message):
        correspondence.check_pairs(np.array(pairs), 5, 5)


def test_pairs_in_cyclic_order_starting_anywhere_are_fine():
    out = correspondence.check_pairs(np.array([[3, 0], [0, 2], [1, 3]]), 5, 5)
    assert out[:, 0].tolist() == [0, 1, 3]


@pytest.mark.parametrize("degrees", [30, 90, 170, -135])
@pytest.mark.parametrize("shift", [0, 1, 7])
def test_start_pair_recognises_a_turned_copy(degrees, shift):
    f = make_ring(load_sample("F-rotated")["source"]).points
    q = np.roll(similarity(f, degrees, 1.7, (5, -2)), -shift, axis=0)
    start = correspondence.choose_start(f, q)
    assert start.rotation_aware
    assert start.target_vertex == (-shift) % len(f)
    assert np.degrees(start.rotation) == pytest.approx(degrees, abs=1e-6)


def test_start_pair_on_dense_equal_counts_is_exact(rng):
    p = star_polygon(rng, 5000, 0.2)
    q = np.roll(similarity(p, 77, 0.3), -1234, axis=0)
    assert correspondence.choose_start(p, q).target_vertex == 5000 - 1234


@pytest.mark.parametrize("name, completion", [
    ("S-to-2", "insert"), ("S-to-2", "closest"), ("L-to-T", "closest"), ("L-to-T", "insert"),
])
def test_upright_pairs_of_different_shapes_do_not_spin(name, completion):
    case = load_sample(name)
    prepared = prepare(case["source"], case["target"], params=MorphParams(completion=completion))
    assert not prepared.start.rotation_aware
    assert abs(np.degrees(prepared.global_rotation)) < 10.0


def test_free_vertices_mapped_onto_each_other_become_one_pair():
    # Neither is the other's closest, yet the anchors map them exactly onto each other.
    u = np.array([0, 3, 5, 9, 13, 16]) / 16
    w = np.array([0, 1, 2, 4, 5, 7, 8]) / 8
    ep, eq, fp, fq = correspondence._inserted(u, w)
    pos = np.stack([ep + fp, eq + fq], axis=1)
    assert len(np.unique(pos, axis=0)) == len(pos)
    assert np.all(np.diff(ep + fp) > 0) and np.all(np.diff(eq + fq) > 0)


def test_equal_counts_refinement_of_a_large_ring_finds_the_shift(rng):
    # 40,000 vertices: the shifts near the estimate are tested by FFT, not by direct sums
    # that would need shifts x n memory.
    p = star_polygon(rng, 40000, spread=0.3)
    q = similarity(np.roll(p, 1234, axis=0), 135.0, 1.3)
    assert correspondence._refine_equal_counts(p, q, 1234 + 30, True, window=80) == 1234


def _regular_star(tips: int, inner: float = 0.4, per_edge: int = 1) -> np.ndarray:
    """A star with `tips` points, each edge cut into `per_edge` pieces (counter-clockwise)."""
    angles = np.arange(2 * tips) * np.pi / tips
    radius = np.where(np.arange(2 * tips) % 2 == 0, 1.0, inner)
    corners = np.stack([radius * np.cos(angles), radius * np.sin(angles)], axis=1)
    ends = np.roll(corners, -1, axis=0)
    t = (np.arange(per_edge) / per_edge)[None, :, None]
    return (corners[:, None] + t * (ends - corners)[:, None]).reshape(-1, 2)


def test_features_are_the_corners_however_finely_the_edges_are_cut():
    for per_edge in (1, 7, 50, 1000):
        star = _regular_star(5, per_edge=per_edge)
        vertices, turns = correspondence.features(star)
        assert vertices.tolist() == list(range(0, len(star), per_edge))
        assert np.all(turns[::2] > 0) and np.all(turns[1::2] < 0)  # tips turn left, notches right
    # A house, its edges cut evenly: corners of 90 and 45 degrees and its apex are found at
    # any density (once the sharpest corner's neighbours crowded the weaker corners out).
    house = np.array([[0, 0], [4, 0], [4, 3], [2, 5], [0, 3]], dtype=float)
    edges = np.roll(house, -1, axis=0) - house
    for count in (50, 20000):
        pieces = np.maximum(1, np.round(count * np.hypot(*edges.T) / np.hypot(*edges.T).sum())).astype(int)
        ring = np.concatenate([house[k] + (np.arange(c) / c)[:, None] * edges[k] for k, c in enumerate(pieces)])
        assert correspondence.features(ring)[0].tolist() == np.concatenate([[0], np.cumsum(pieces)[:-1]]).tolist()
    # A round outline has none: a circle turns 2 pi * 2 FEATURE_WINDOW (0.38) within a window.
    angles = np.arange(400) / 400 * 2 * np.pi
    assert len(correspondence.features(np.stack([np.cos(angles), np.sin(angles)], axis=1))[0]) == 0


def test_features_are_matched_alike_to_alike_in_order():
    u = np.array([0.1, 0.3, 0.5, 0.7])
    tips = np.array([1.5, -1.0, 1.5, -1.0])
    assert correspondence._match(u, tips, u + 0.01, tips) == [(0, 0), (1, 1), (2, 2), (3, 3)]
    # A tip is not matched to a notch: with the target's notches gone, tips meet tips.
    assert correspondence._match(u, tips, u[[0, 2]], tips[[0, 2]]) == [(0, 0), (2, 1)]
    assert correspondence._match(u, tips, u[:0], tips[:0]) == []


def test_aligned_pairs_keep_the_given_ones_and_run_round_in_order():
    star, cross = (make_ring(load_sample("star-to-cross")[k]).points for k in ("source", "target"))
    given = correspondence.check_pairs(np.array([[0, 3], [5, 9]]), len(star), len(cross))
    aligned = correspondence.align(star, cross, given)
    assert len(aligned) > len(given)
    assert {tuple(p) for p in given.tolist()} <= {tuple(p) for p in aligned.tolist()}
    np.testing.assert_array_equal(correspondence.check_pairs(aligned, len(star), len(cross)), aligned)


def test_matched_corners_keep_the_outline_of_a_star_into_a_cross():
    # By arc length alone the star's tips land between the cross's corners and the middle
    # frames lose a fifth of their outline; with the corners matched, the tips become arms.
    from polymorph_cli.core.metrics import score

    case = load_sample("star-to-cross")
    times = np.linspace(0, 1, 21)
    deviation = {align: score(times, prepare(case["source"], case["target"], params=MorphParams(align=align))
                              .frames(times)).perimeter_deviation for align in ("arc", "features")}
    assert deviation["features"] < 0.5 * deviation["arc"]


def test_features_that_would_swing_the_morph_round_are_not_kept():
    # spiral-to-comb's ends matched to the comb's corners would turn the morph by 38 degrees
    # against 27 by arc length (it then folded at once and popped 0.18): arc length is kept.
    # L-to-T's matched corners turn it less than arc length (-19 degrees): they are kept.
    for name, kept in (("spiral-to-comb", False), ("L-to-T", True)):
        case = load_sample(name)
        pairs = {align: prepare(case["source"], case["target"], params=MorphParams(align=align))
                 for align in ("arc", "features")}
        same = all(np.array_equal(getattr(pairs["arc"], k), getattr(pairs["features"], k))
                   for k in ("source_index", "target_index"))
        assert same != kept


@pytest.mark.parametrize("seed", range(8))
def test_a_symmetric_pairs_start_is_not_decided_by_rounding(seed):
    # star-to-cross: source vertices 2 and 8 realise the best offset equally but for
    # rounding; coordinates off by 1e-12 must not swap them (an ulp more in one edge length
    # swapped them, and the morph turned the other way).
    case = load_sample("star-to-cross")
    want = prepare(case["source"], case["target"]).start
    rng = np.random.default_rng(seed)
    source = np.asarray(case["source"], float)
    nudged = source * (1 + 1e-12 * rng.uniform(-1, 1, source.shape))
    got = prepare(nudged, case["target"]).start
    assert (got.source_vertex, got.target_vertex) == (want.source_vertex, want.target_vertex)


def test_points_inserted_near_a_sharp_tip_stay_off_its_other_edge():
    """A sliver triangle 1e-10 long in coordinates of 1e-7 (a tip of 1e-5 radians), into a
    ring whose vertices map to within 1e-8 of the tip: points inserted 1e-18 from the tip
    lay within rounding of its other edge, and frame 0 folded (GEOS) for 15 of these 39
    rings (a fuzz find: a triangle into a comb at 1e17). They are squeezed along their edge
    away from such a tip; edges without one keep their fractions bit for bit."""
    from polymorph_cli.core import geometry

    tri = np.array([[-1.2959992908793292e-08, 1.230332562311708e-07], [-1.291732544791721e-08, 1.2308044013492274e-07],
                    [-1.2907945607599174e-08, 1.2309081259952212e-07]])
    for k in range(1, 40):
        near = 0.5 + np.array([1, 2, 3, 5, 8]) * k * 1e-9
        w = np.unique(np.concatenate([np.arange(0, 1, 0.1), near, 1.5 - near]) % 1.0)
        q = np.stack([np.cos(2 * np.pi * w), np.sin(2 * np.pi * w)], 1)
        if geometry.signed_area(q) * geometry.signed_area(tri) < 0:
            q = q[::-1]
        frames = prepare(tri, q, [[0, 0]]).frames(np.array([0.0, 1.0]))
        assert geometry.is_simple(frames[0]) and geometry.is_simple(frames[1])
    # near the tip (vertex 2, on edge 2 out of it) a point moves, and the others on that
    # edge move with it, in order; on a square nothing moves
    edge = np.array([0, 1, 2, 2, 2])
    fraction = np.array([0.0, 0.5, 1e-8, 0.3, 0.0])
    out = correspondence._resolvable(tri, edge, fraction)
    assert out[2] > 1e-7 and out[0] == 0.0 == out[4] and out[1] == 0.5 and 0 < out[2] < out[3] < 1
    square = np.array([[0, 0], [1, 0], [1, 1], [0, 1]], float)
    tiny = np.array([1e-15, 0.5, 1 - 1e-15, 0.0])
    assert correspondence._resolvable(square, np.arange(4), tiny) is tiny


def test_features_whose_frames_fold_more_than_arc_lengths_are_not_kept(monkeypatch):
    # @ into a: its corners matched, the raw frames fold 5.8 times as much as arc length's,
    # and the repair's blobs popped twice as much: arc length is kept. coast-to-2's and
    # hand-to-turned-comb's matched features fold less than arc length (0.13, 0.16 times):
    # they are kept.
    from polymorph_cli.core import pipeline

    at, a = (load_sample("at-to-a")[k][0] for k in ("source", "target"))
    cases = [(at, a, False)] + [(load_sample(name)["source"], load_sample(name)["target"], True)
                                for name in ("coast-to-2", "hand-to-turned-comb")]
    for source, target, kept in cases:
        assert (prepare(source, target).features_matched > 0) == kept
    # ... and it is the folding that decides: with no margin to clear, @'s features stay.
    monkeypatch.setattr(pipeline, "FOLD_MARGIN", np.inf)
    assert prepare(at, a).features_matched > 0
