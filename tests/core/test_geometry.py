import numpy as np
import pytest

from polymorph_cli.core import geometry
from tests.conftest import star_polygon

SQUARE = np.array([[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0]])


def test_area_and_centroid_of_square():
    assert geometry.signed_area(SQUARE) == 1.0
    assert geometry.signed_area(SQUARE[::-1]) == -1.0
    np.testing.assert_allclose(geometry.area_centroid(SQUARE), [0.5, 0.5])


def test_moments_are_centred_and_agree_with_orientation():
    # Far from the origin the plain shoelace sums cancel; the centred ones keep the area,
    # and give `orientation` (and the area schedule, which scales by it) the same bits.
    rng = np.random.default_rng(3)
    ring = star_polygon(rng, 40) * 0.37 + [13040.26, 9471.77]
    area, centre = geometry.moments(ring)
    assert area == geometry.centred_area(ring)
    assert geometry.orientation(ring) == 1.0
    np.testing.assert_array_equal(centre, geometry.area_centroid(ring))
    far = SQUARE * 0.375 + [2.0**40, -(2.0**39)]  # every coordinate exact
    assert geometry.moments(far)[0] == 0.375**2 == geometry.centred_area(far)
    assert geometry.signed_area(far) != 0.375**2  # the plain sums' round-off
    np.testing.assert_array_equal(geometry.moments(far)[1], [2.0**40 + 0.1875, 0.1875 - 2.0**39])
    area, centre = geometry.moments(np.full((3, 2), 5.0))  # no area: the vertex mean
    assert area == 0.0 and np.array_equal(centre, [5.0, 5.0])


def test_scaling_about_a_centre_has_the_column_by_column_bits():
    from polymorph_cli.core import schedule

    rng = np.random.default_rng(4)
    for scale in (1e-8, 1.0, 1e7):
        frame = rng.normal(size=(1001, 2)) * scale + rng.normal(size=2) * 1e3
        centre, factor = geometry.area_centroid(frame), float(rng.uniform(0.2, 3.0))
        expected = np.stack([centre[j] + (frame[:, j] - centre[j]) * factor for j in range(2)], axis=1)
        np.testing.assert_array_equal(schedule._scaled(frame, centre, factor), expected)


def test_convexity_needs_strict_left_turns_and_one_winding():
    assert geometry.is_strictly_convex(SQUARE)
    assert not geometry.is_strictly_convex(SQUARE[::-1])
    with_collinear = np.insert(SQUARE, 1, [0.5, 0.0], axis=0)
    assert not geometry.is_strictly_convex(with_collinear)
    a = np.linspace(0, 4 * np.pi, 20, endpoint=False)  # a pentagon... wound twice
    twice = np.stack([np.cos(a), np.sin(a)], axis=1)
    assert not geometry.is_strictly_convex(twice)


def test_crossing_edges_names_the_pair():
    bowtie = np.array([[0.0, 0.0], [1.0, 1.0], [1.0, 0.0], [0.0, 1.0]])
    assert geometry.crossing_edges(bowtie).tolist() == [[0, 2]]
    assert geometry.is_simple(SQUARE)


def test_touching_vertex_and_fold_back_are_not_simple():
    touching = np.array([[0, 0], [2, 0], [2, 2], [1, 0], [0, 2]], float)  # vertex 3 on edge 0
    assert not geometry.is_simple(touching)
    spike = np.array([[0, 0], [2, 0], [1, 0], [1, 1]], float)  # edge 1 folds back on edge 0
    assert not geometry.is_simple(spike)


def _orient(a, b, c):
    return (b[0] - a[0]) * (c[1] - a[1]) - (b[1] - a[1]) * (c[0] - a[0])


def _segments_meet(a, b, c, d):
    """Closed-segment test by orientations (touching counts)."""
    def on(p, q, r):
        return min(p[0], q[0]) <= r[0] <= max(p[0], q[0]) and min(p[1], q[1]) <= r[1] <= max(p[1], q[1])
    o1, o2, o3, o4 = _orient(a, b, c), _orient(a, b, d), _orient(c, d, a), _orient(c, d, b)
    if o1 * o2 < 0 and o3 * o4 < 0:
        return True
    return ((o1 == 0 and on(a, b, c)) or (o2 == 0 and on(a, b, d))
            or (o3 == 0 and on(c, d, a)) or (o4 == 0 and on(c, d, b)))


def test_crossing_edges_agree_with_brute_force(rng):
    for trial in range(30):
        n = int(rng.integers(4, 60))
        p = rng.uniform(-1, 1, (n, 2)) if trial % 2 else star_polygon(rng, n)
        nxt = np.roll(p, -1, axis=0)
        brute = set()
        for i in range(n):
            for j in range(i + 2, n):
                if i == 0 and j == n - 1:
                    continue
                if _segments_meet(p[i], nxt[i], p[j], nxt[j]):
                    brute.add((i, j))
        assert {tuple(x) for x in geometry.crossing_edges(p).tolist()} == brute
        assert geometry.is_simple(p) == (not brute)


def test_large_star_polygon_is_simple(rng):
    assert geometry.is_simple(star_polygon(rng, 20000, spread=0.01))


def test_simplicity_as_a_closed_line_is_simplicity_as_a_ring():
    # is_simple builds a closed LineString (faster); GEOS must answer as for the LinearRing,
    # touches, repeated vertices, spikes and collinear overlaps included.
    import shapely

    rng = np.random.default_rng(5)
    agree = simple = 0
    for k in range(1500):
        n = int(rng.integers(3, 25))
        if k % 3 == 0:
            p = rng.integers(0, 4, (n, 2)).astype(float)  # grid points: touches and overlaps
        else:
            a = np.sort(rng.random(n)) * 2 * np.pi
            p = np.c_[np.cos(a), np.sin(a)] * rng.uniform(0.2, 1, (n, 1))
            i, j = rng.integers(n, size=2)
            if k % 3 == 1:
                p[i] = p[j]  # a vertex onto another (or itself: a repeat)
        ring = bool(shapely.is_simple(shapely.linearrings(p)))
        agree += geometry.is_simple(p) == ring
        simple += ring
    assert agree == 1500 and 300 < simple < 1200


def test_folded_area_is_what_lies_over_itself():
    square = np.array([[0.0, 0.0], [2.0, 0.0], [2.0, 2.0], [0.0, 2.0]])
    assert geometry.folded_area(square) == 0.0
    # a bow tie: two triangles of area 1 run opposite ways round, so the shoelace gives 0
    bow_tie = np.array([[0.0, 0.0], [2.0, 2.0], [2.0, 0.0], [0.0, 2.0]])
    assert geometry.folded_area(bow_tie) == pytest.approx(1.0)
    # a square run round twice: GEOS keeps what is wound round once (a sliver), the
    # shoelace counts the square twice; all of it lies over itself
    twice = np.concatenate([square, 1.0 + 0.999 * (square - 1.0)])
    assert geometry.folded_area(twice) == pytest.approx(1.0, rel=1e-2)
    # a triangle of 3.2 and one of 0.2 that runs backwards (crossing at (0.8, 1.6)): the
    # shoelace gives 3.0, GEOS covers 3.4
    looped = np.array([[0.0, 0.0], [4.0, 0.0], [0.0, 2.0], [1.0, 2.0]])
    assert geometry.folded_area(looped) == pytest.approx(0.4 / 3.4)
