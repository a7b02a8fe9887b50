import numpy as np
import pytest

from polymorph_cli import ConvergenceError, MorphParams, morph
from polymorph_cli.core import evolution, geometry
from polymorph_cli.core.pipeline import represent
from polymorph_cli.core.ring import make_ring
from tests.conftest import load_sample, sample_names, similarity, star_polygon


def _rings(name):
    case = load_sample(name)
    return make_ring(case["source"]).points, make_ring(case["target"]).points


@pytest.mark.parametrize("name", sample_names())
def test_samples_reach_convexity_with_simple_bounded_levels(name):
    params = MorphParams()
    for ring in _rings(name):
        evo = evolution.evolve(ring, params)
        assert evo.depth <= params.max_levels
        assert geometry.is_strictly_convex(geometry.drop_repeats(evo.levels[-1]))
        np.testing.assert_array_equal(evo.levels[0], ring)
        for level in evo.levels:
            assert geometry.is_simple(geometry.drop_repeats(level, 1e-12))


def test_cyclic_tridiagonal_solver_matches_dense(rng):
    n = 9
    off = -rng.uniform(0.1, 1, n)
    diag = 1 + rng.uniform(2, 3, n)
    a = np.diag(diag) + np.diag(off[:-1], 1) + np.diag(off[:-1], -1)
    a[0, -1] = a[-1, 0] = off[-1]
    rhs = rng.normal(size=(n, 2))
    np.testing.assert_allclose(evolution._solve_cyclic_spd(diag, off, rhs),
                               np.linalg.solve(a, rhs), rtol=1e-12)


@pytest.mark.parametrize("coupling", [0.3, 30.0, 3000.0])
def test_cyclic_solver_with_truncated_corner_solves_matches_dense(rng, coupling):
    n = 600
    off = -coupling * rng.uniform(0.5, 1.5, n)
    diag = rng.uniform(0.5, 1.0, n) - off - np.roll(off, 1)
    a = np.diag(diag) + np.diag(off[:-1], 1) + np.diag(off[:-1], -1)
    a[0, -1] = a[-1, 0] = off[-1]
    rhs = rng.normal(size=(n, 2))
    want = np.linalg.solve(a, rhs)
    got = evolution._solve_cyclic_spd(diag, off, rhs)
    assert np.abs(got - want).max() <= 1e-10 * np.abs(want).max()


def test_explicit_scheme_is_available_and_converges():
    params = MorphParams(scheme="explicit", max_steps=200000)
    ring = _rings("S-to-2")[0]
    evo = evolution.evolve(ring, params)
    assert evo.steps > 1000 and evo.depth == params.max_levels  # many fine steps, bounded levels
    assert geometry.is_strictly_convex(geometry.drop_repeats(evo.levels[-1]))
    implicit = evolution.evolve(ring, MorphParams())
    assert implicit.steps * 100 < evo.steps


def _spiral(n):
    s = np.linspace(0, 1, n // 2)
    a = 2 * np.pi * 3 * s
    outer = np.stack([(1.2 + 3 * s) * np.cos(a), (1.2 + 3 * s) * np.sin(a)], 1)
    inner = np.stack([(1 + 3 * s) * np.cos(a), (1 + 3 * s) * np.sin(a)], 1)
    return np.vstack([outer, inner[::-1]])


def _comb(teeth, per_edge):
    """A comb whose every edge is subdivided into a collinear run."""
    pts = [[0.0, 0.0], [float(teeth), 0.0]]
    for k in reversed(range(teeth)):
        pts += [[k + 1.0, 5.0], [k + 0.5, 5.0]] + ([[k + 0.5, 0.2]] if k else [[0.0, 5.0]])
    p = np.array(pts)
    nxt = np.roll(p, -1, axis=0)
    s = np.arange(per_edge) / per_edge
    return (p[:, None, :] + s[None, :, None] * (nxt - p)[:, None, :]).reshape(-1, 2)


@pytest.mark.parametrize(
    "make",
    [
        lambda rng: _spiral(4000),
        lambda rng: _comb(40, 25),
        lambda rng: star_polygon(rng, 20000, 0.01),
        lambda rng: np.vstack([star_polygon(rng, 300), [[40.0, 0.0]]])[np.r_[0, 300, 1:300]],
    ],
    ids=["spiral-4000", "comb-collinear", "star-20000", "sharp-spike"],
)
def test_hard_polygons_reach_convexity(rng, make):
    p = make(rng)
    ring = make_ring(p).points
    evo = evolution.evolve(ring, MorphParams())
    assert geometry.is_strictly_convex(geometry.drop_repeats(evo.levels[-1]))
    assert evo.depth <= MorphParams().max_levels


def test_very_short_edges_converge(rng):
    p = star_polygon(rng, 200)
    nxt = np.roll(p, -1, axis=0)
    rows = []
    for i in range(200):
        rows.append(p[i])
        if i % 3 == 0:  # a vertex 1e-9 of an edge further on
            rows.append(p[i] + 1e-9 * (nxt[i] - p[i]))
    p = np.array(rows)
    evo = evolution.evolve(make_ring(p).points, MorphParams())
    assert geometry.is_strictly_convex(geometry.drop_repeats(evo.levels[-1]))


@pytest.mark.parametrize("name", ["S-to-2", "comb-to-hand", "spiral-to-comb"])
def test_representation_is_similarity_equivariant(name):
    ring = _rings(name)[1 if name == "comb-to-hand" else 0]
    a = represent(ring, MorphParams())
    moved = similarity(ring, 123.0, 3.7, (1e3, -50.0))
    b = represent(moved, MorphParams())
    assert a.depth == b.depth and a.steps == b.steps
    turn = 3.7 * np.exp(1j * np.deg2rad(123.0))
    scale = np.abs(a.vectors).max() * 3.7
    assert np.abs(b.vectors - a.vectors * turn).max() <= 1e-9 * scale
    assert np.abs(b.along - 3.7 * a.along).max() <= 1e-9 * scale
    assert b.noise == pytest.approx(3.7 * a.noise, rel=1e-9)


def _needle_square(width, length, kind="tip"):
    """A unit square with a needle `width` wide and `length` long out of its right side."""
    lo, hi = 0.5 - width / 2, 0.5 + width / 2
    needle = [[1 + length, 0.5]] if kind == "tip" else [[1 + length, lo], [1 + length, hi]]
    return np.array([[0, 0], [1, 0], [1, lo], *needle, [1, hi], [1, 1], [0, 1]], float)


@pytest.mark.parametrize("scheme", ["implicit", "explicit"])
@pytest.mark.parametrize("kind", ["tip", "flat"])
@pytest.mark.parametrize("width, length", [(1e-3, 10), (1e-3, 30), (1e-3, 100), (1e-5, 1000)])
def test_a_long_needle_spike_converges(scheme, kind, width, length):
    ring = make_ring(_needle_square(width, length, kind)).points
    evo = evolution.evolve(ring, MorphParams(scheme=scheme))
    assert geometry.is_strictly_convex(geometry.drop_repeats(evo.levels[-1]))
    assert evo.levels.shape[1:] == ring.shape  # the extra vertices are not stored
    assert evo.depth <= MorphParams().max_levels
    # Subdivided, the square survives to the convex level (unsubdivided, a needle 10 long
    # left 0.16 of it, 30 long none).
    assert geometry.signed_area(evo.levels[-1]) >= 0.4
    np.testing.assert_array_equal(evo.levels[0], ring)


def test_collapse_and_step_budget_are_reported_as_such():
    q = make_ring(_needle_square(1e-3, 30)).points
    q = (q - geometry.area_centroid(q)) / np.sqrt(geometry.signed_area(q))
    with pytest.raises(ConvergenceError, match=r"collapsed to 2 vertices at step \d before becoming convex$"):
        evolution._flow(q, MorphParams())  # unsubdivided: the square vanishes in one step
    spiral = make_ring(_spiral(400)).points
    with pytest.raises(ConvergenceError, match=r"did not become convex within 3 steps$"):
        evolution.evolve(spiral, MorphParams(max_steps=3))


def test_a_needle_morphs_end_to_end():
    frames = morph(_needle_square(1e-3, 30), [[0, 0], [2, 0], [2, 2], [0, 2]], None, 5, MorphParams())
    assert np.isfinite(frames).all() and frames.shape[0] == 5


@pytest.mark.parametrize("n", [2, 3, 10, 150, 2000])
def test_python_tridiagonal_solver_is_lapacks_to_the_bit(rng, n):
    from scipy.linalg import lapack

    for _ in range(5):
        off = -rng.uniform(0.1, 30, n - 1) * 10 ** rng.uniform(-3, 3)
        diag = rng.uniform(0.5, 1, n) + np.abs(np.r_[off, 0]) + np.abs(np.r_[0, off])
        rhs = rng.normal(size=(n, 2))
        want = lapack.dptsv(diag, off, np.asfortranarray(rhs))[2]
        np.testing.assert_array_equal(evolution._ldlt_solve(diag, off, rhs), want)


def test_large_systems_go_to_lapack_with_the_same_answer(rng):
    n = evolution.PYTHON_SOLVE_UP_TO + 500
    off = -rng.uniform(0.1, 30, n - 1)
    diag = rng.uniform(0.5, 1, n) + np.abs(np.r_[off, 0]) + np.abs(np.r_[0, off])
    rhs = rng.normal(size=(n, 2))
    np.testing.assert_array_equal(evolution.solve_tridiagonal_spd(diag, off, rhs),
                                  evolution._ldlt_solve(diag, off, rhs))


def test_a_coarse_spiral_that_shrinks_to_a_point_is_refined_until_it_converges():
    # Found by bench/fuzz.py: 1.5 turns in 10 vertices; the unrefined flow shrinks it to a
    # point before it is convex (then to NaN).
    p = np.array([[125.0, 0.0], [-14.743, 199.456], [-272.011, -40.433], [76.841, -341.461],
                  [406.625, 123.618], [382.706, 116.346], [71.352, -317.071], [-247.283, -36.758],
                  [-12.9, 174.524], [100.0, 0.0]])
    ring = make_ring(p).points
    q = (ring - geometry.area_centroid(ring)) / np.sqrt(geometry.signed_area(ring))
    with pytest.raises(ConvergenceError, match="collapsed to a point"):
        evolution._flow(q, MorphParams())
    evo = evolution.evolve(ring, MorphParams())
    assert geometry.is_strictly_convex(geometry.drop_repeats(evo.levels[-1]))


def test_a_far_sliver_evolves():
    from tests.core.test_ring import FAR_SLIVER

    evo = evolution.evolve(make_ring(FAR_SLIVER).points, MorphParams())
    assert np.isfinite(evo.levels).all() and evo.depth == 0  # a triangle is convex


def test_huge_coordinates_evolve_like_small_ones(rng):
    p = make_ring(star_polygon(rng, 60)).points
    small = evolution.evolve(p, MorphParams())
    huge = evolution.evolve(p * 2.0**300, MorphParams())  # the centroid's sums would overflow
    assert huge.steps == small.steps
    np.testing.assert_array_equal(huge.levels, small.levels * 2.0**300)


@pytest.mark.parametrize("offset", [1e-17, 1e-300, 1.2e-16])
def test_a_vertex_a_rounding_error_from_its_neighbour_does_not_stop_the_evolution(offset):
    # The first step's system was singular ("collapsed to a point at step 1").
    from polymorph_cli import prepare

    square = np.array([[0, 0], [1, 0], [1, offset], [1, 1], [0, 1]], float)
    star = np.array([[np.cos(a) * (1 + k % 2), np.sin(a) * (1 + k % 2)] for k, a in
                     enumerate(np.linspace(0, 2 * np.pi, 11)[:-1])])
    frames = prepare(square, star).frames(np.linspace(0, 1, 11))
    # (simple once the two vertices, which move as one, are taken as one)
    assert np.isfinite(frames).all() and all(geometry.frame_is_simple(f) for f in frames)
    # Both are in the first frame, bit for bit and in order: at one arc length, the
    # completion kept one.
    for ends, ring in ((frames[0], square), (frames[-1], star)):
        at = np.array([np.flatnonzero((ends == v).all(axis=1))[0] for v in ring])
        at = np.roll(at, -int(np.argmin(at)))
        assert np.all(np.diff(at) > 0)


@pytest.mark.parametrize("thin", [1e-11, 1e-10])
def test_a_convex_ring_whose_short_sides_are_far_below_its_long_ones_is_its_own_convex_level(thin):
    """A rectangle 1e11 by 1 (thinner than the degenerate-edge rule's 1e-9 of the mean
    edge): merging its short sides left two vertices ("collapsed to 2 vertices at step 0");
    it is convex already, and a turned, scaled copy evolves the same way."""
    rectangle = np.array([[0, 0], [1, 0], [1, thin], [0, thin]])
    got = evolution.evolve(rectangle, MorphParams())
    assert got.steps == 0
    np.testing.assert_array_equal(got.levels[0], rectangle)
    c, s = np.cos(0.7), np.sin(0.7)
    turned = evolution.evolve(3.0 * rectangle @ np.array([[c, s], [-s, c]]) + [5.0, -2.0], MorphParams())
    assert turned.steps == 0


@pytest.mark.parametrize("height", [1e-10, 1e-11])
def test_a_thin_triangle_is_its_own_convex_level(height):
    """Its base angles turn by 2e-10, under the convexity margin: the flow shrank it, as
    thin as it was, to a point ("collapsed to a point at step 12")."""
    triangle = np.array([[0, 0], [1, 0], [0.5, height]])
    got = evolution.evolve(triangle, MorphParams())
    assert got.steps == 0
    np.testing.assert_array_equal(got.levels[0], triangle)
    frames = morph(triangle, [[0, 0], [4, 0], [0, 3]], frames=5)
    assert np.isfinite(frames).all() and all(geometry.frame_is_simple(f) for f in frames)
