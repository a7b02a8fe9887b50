import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from polymorph_cli import MorphParams, morph, prepare
from polymorph_cli.core.geometry import at_positions, diameter_bound, drop_repeats, signed_area
from polymorph_cli.core.representation import correlate, correlated_depth
from polymorph_cli.errors import InputError
from tests.conftest import load_sample, sample_names, similarity, star_polygon


def _is_cyclic_rotation(frame, vertices, tol):
    got = drop_repeats(frame, 1e-12)
    want = np.asarray(vertices, float)
    if len(got) != len(want):
        return False
    return any(np.abs(np.roll(got, k, axis=0) - want).max() <= tol for k in range(len(want)))


def _input_ring(vertices):
    """The input list as the morph sees it: closing vertex and repeats dropped."""
    p = np.asarray(vertices, float)
    if len(p) > 1 and np.array_equal(p[0], p[-1]):
        p = p[:-1]
    keep = np.any(p != np.roll(p, 1, axis=0), axis=1)
    return p[keep]


@pytest.mark.parametrize("name", sample_names())
def test_raw_frames_run_into_the_ends(name):
    # The ends are the inputs copied; the raw frames next to them must reach the same
    # points, whatever the turns were averaged to (B is v1 turned back by its own turn).
    case = load_sample(name)
    prepared = prepare(case["source"], case["target"], case.get("correspondence"), MorphParams(untangle=False))
    near0, near1 = prepared.raw_frames(np.array([0.0, 1.0]))
    size = diameter_bound(np.concatenate(prepared.ends))
    assert np.abs(near0 - prepared.ends[0]).max() <= 1e-12 * size
    assert np.abs(near1 - prepared.ends[1]).max() <= 1e-12 * size


@pytest.mark.parametrize("name", sample_names())
def test_endpoints_are_the_inputs(name):
    case = load_sample(name)
    prepared = prepare(case["source"], case["target"], case.get("correspondence"))
    f0, f1 = prepared.frames([0.0, 1.0])
    # Bit for bit: the input vertices and the points inserted on their edges.
    np.testing.assert_array_equal(f0, prepared.ends[0])
    np.testing.assert_array_equal(f1, prepared.ends[1])
    src, tgt = np.asarray(case["source"], float), np.asarray(case["target"], float)
    np.testing.assert_array_equal(f0, at_positions(src, prepared.source_index))
    np.testing.assert_array_equal(f1, at_positions(tgt, prepared.target_index))
    src, tgt = _input_ring(case["source"]), _input_ring(case["target"])
    real0 = prepared.source_index == np.floor(prepared.source_index)
    real1 = prepared.target_index == np.floor(prepared.target_index)
    assert _is_cyclic_rotation(f0[real0], src, 0.0)
    same_orientation = (signed_area(src) > 0) == (signed_area(tgt) > 0)
    want = tgt if same_orientation else tgt[::-1]
    assert _is_cyclic_rotation(f1[real1], want, 0.0)


def _similarity_residual(frame, p):
    """Largest residual of the best similarity mapping p onto frame (relative)."""
    a = p[:, 0] + 1j * p[:, 1]
    b = frame[:, 0] + 1j * frame[:, 1]
    a0, b0 = a - a.mean(), b - b.mean()
    s = np.vdot(a0, b0) / np.vdot(a0, a0)
    return np.abs(b0 - s * a0).max() / np.abs(b0).max()


@pytest.mark.parametrize("degrees", [30, 90, 170, -135])
@pytest.mark.parametrize("scale", [0.5, 1.0, 2.0])
@pytest.mark.parametrize("with_pairs", [True, False])
def test_frames_of_a_similar_pair_are_similar(degrees, scale, with_pairs):
    p = np.asarray(_input_ring(load_sample("S-to-2")["source"]))
    shift = 17
    q = np.roll(similarity(p, degrees, scale, (30.0, -7.0)), -shift, axis=0)
    n = len(p)
    pairs = [[i, (i - shift) % n] for i in range(n)] if with_pairs else None
    prepared = prepare(p, q, pairs)
    frames = prepared.frames(np.linspace(0, 1, 11))
    for frame in frames:
        # Frames follow the completed correspondence, which for a similar pair is 1:1.
        assert len(frame) == n
        start = int(prepared.source_index[0])
        assert _similarity_residual(frame, np.roll(p, -start, axis=0)) <= 1e-9
    # Areas follow (1 - t) + t s^2 (the default area schedule), and without the schedule the
    # paper's sizes follow (1 - t) + t s: linear vertex interpolation shrinks a turned copy
    # instead (to |0.5 + 0.5 s e^(i 170 deg)| ~ 0.1 at t = 0.5 for 170 degrees).
    t = np.linspace(0, 1, 11)
    size = np.array([np.hypot(*(f - f.mean(axis=0)).T).max() for f in frames])
    np.testing.assert_allclose((size / size[0]) ** 2, (1 - t) + t * scale**2, rtol=1e-9)
    plain = prepare(p, q, pairs, MorphParams(area="free", untangle=False)).frames(t)
    size = np.array([np.hypot(*(f - f.mean(axis=0)).T).max() for f in plain])
    np.testing.assert_allclose(size / size[0], (1 - t) + t * scale, rtol=1e-9)


@pytest.mark.parametrize("name", ["E-to-F-pairs", "S-to-2", "comb-to-hand"])
def test_given_pairs_hold_in_every_frame(name):
    case = load_sample(name)
    n_p = len(_input_ring(case["source"]))
    n_q = len(_input_ring(case["target"]))
    pairs = case.get("correspondence") or [[0, 0], [n_p // 3, n_q // 2], [2 * n_p // 3, 3 * n_q // 4]]
    prepared = prepare(case["source"], case["target"], pairs)
    frames = prepared.frames(np.linspace(0, 1, 5))
    src = np.asarray(case["source"], float)
    tgt = np.asarray(case["target"], float)
    for i, j in pairs:
        hit = np.flatnonzero((prepared.source_index == i) & (prepared.target_index == j))
        assert len(hit) == 1
        k = hit[0]
        np.testing.assert_allclose(frames[0, k], src[i], atol=1e-12 * diameter_bound(src))
        np.testing.assert_allclose(frames[-1, k], tgt[j], atol=1e-12 * diameter_bound(tgt))


def test_convex_source_of_depth_zero_morphs():
    square = [[0, 0], [1, 0], [1, 1], [0, 1]]
    case = load_sample("notch-to-bulge")
    prepared = prepare(square, case["source"])
    assert prepared.depth_source == 0 and prepared.depth == prepared.depth_target > 0
    assert np.all(np.isfinite(prepared.frames(np.linspace(0, 1, 5))))


@pytest.mark.parametrize("d1, d2, want", [(50, 100, 100), (3, 2, 4), (4, 6, 8), (0, 7, 7), (5, 5, 5)])
def test_correlated_depth_is_the_papers(d1, d2, want):
    assert correlated_depth(d1, d2) == want


def test_correlation_splits_vectors_collinearly(rng):
    from polymorph_cli.core.pipeline import represent
    a = represent(star_polygon(rng, 30), MorphParams(max_levels=3))
    b = represent(star_polygon(rng, 30, 0.9), MorphParams(max_levels=5))
    a2, b2 = correlate(a, b)
    assert a2.depth == b2.depth == correlated_depth(a.depth, b.depth)
    np.testing.assert_allclose(a2.vectors.sum(axis=1), a.vectors.sum(axis=1), atol=1e-12)
    np.testing.assert_allclose(b2.vectors.sum(axis=1), b.vectors.sum(axis=1), atol=1e-12)


def test_morph_rejects_fewer_than_two_frames():
    with pytest.raises(InputError, match="from 2 to 100000, got 1"):
        morph([[0, 0], [1, 0], [0, 1]], [[0, 0], [1, 0], [0, 1]], frames=1)


@st.composite
def polygons(draw):
    n = draw(st.integers(3, 500))
    seed = draw(st.integers(0, 2**32 - 1))
    rng = np.random.default_rng(seed)
    p = star_polygon(rng, n, draw(st.floats(0.0, 0.8)))
    p = p * draw(st.floats(1e-3, 1e3)) + draw(st.floats(-1e3, 1e3))
    if draw(st.booleans()):  # near-duplicate vertex, yet some ulps away (or the ring is not simple)
        k = int(rng.integers(n))
        edge = p[(k + 1) % n] - p[k]
        part = max(1e-9, 1e3 * np.spacing(np.abs(p).max()) / np.abs(edge).max())
        p = np.insert(p, k + 1, p[k] + part * edge, axis=0)
    if draw(st.booleans()):  # collinear vertex: an edge midpoint
        k = int(rng.integers(len(p)))
        p = np.insert(p, k + 1, 0.5 * (p[k] + p[(k + 1) % len(p)]), axis=0)
    if draw(st.booleans()):
        p = p[::-1]
    return p


@settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(polygons(), polygons(), st.booleans())
def test_random_pairs_prepare_and_hit_the_endpoints(p, q, auto):
    pairs = None if auto else [[0, 0]]
    prepared = prepare(p, q, pairs)
    frames = prepared.frames(np.linspace(0, 1, 5))
    assert np.all(np.isfinite(frames))
    real0 = prepared.source_index == np.floor(prepared.source_index)
    real1 = prepared.target_index == np.floor(prepared.target_index)
    assert _is_cyclic_rotation(frames[0][real0], _input_ring(p), 0.0)
    same = (signed_area(p) > 0) == (signed_area(q) > 0)
    want = _input_ring(q) if same else _input_ring(q)[::-1]
    assert _is_cyclic_rotation(frames[-1][real1], want, 0.0)


def test_evenly_spaced_frames_match_frames_computed_one_by_one():
    # The reconstruction paths only (the untangling guard amplifies round-off a little).
    case = load_sample("S-to-2")
    prepared = prepare(case["source"], case["target"], None, MorphParams(untangle=False))
    times = np.linspace(0, 1, 40)
    together = prepared.frames(times)
    one_by_one = np.stack([prepared.frame(float(t)) for t in times])
    assert np.abs(together - one_by_one).max() <= 1e-12 * diameter_bound(one_by_one[0])


def _rounded_turned_pair(n, decimals, seed=3):
    """A detailed star-shaped outline and its copy turned by 135 degrees and scaled by 1.3,
    both rounded as files round them."""
    rng = np.random.default_rng(seed)
    a = np.linspace(0, 2 * np.pi, n, endpoint=False)
    k = np.arange(2, 80)
    r = 1 + (0.3 * k[:, None] ** -1.1 * np.cos(k[:, None] * a + rng.uniform(0, 6.3, (len(k), 1)))).sum(0)
    p = 200 * np.stack([r * np.cos(a), r * np.sin(a)], axis=1) + [300, 200]
    return np.round(p, decimals), np.round(similarity(p, 135.0, 1.3, (40.0, -25.0)), decimals)


@pytest.mark.parametrize("n, decimals", [(150, 1), (150, 2), (800, 2), (800, 3), (5000, 2)])
def test_rounded_turned_copy_morphs_as_a_similarity(n, decimals):
    from polymorph_cli.core.metrics import score

    p, q = _rounded_turned_pair(n, decimals)
    prepared = prepare(p, q)
    times = np.linspace(0, 1, 21)
    result = score(times, prepared.frames(times), p, q, prepared.source_index, prepared.target_index)
    own = result.input_similarity_residual
    assert own is not None and 0 < own < 1e-3
    assert result.similarity_residual <= 10 * own


def test_noisy_similar_pair_flags_agree():
    # Wherever both flags of a rounded turned copy are decided, they agree; without the
    # noise floor, rounding makes some of them disagree.
    from polymorph_cli.core import correspondence, representation
    from polymorph_cli.core.pipeline import represent
    from polymorph_cli.core.ring import make_ring

    p, q = (make_ring(x).points for x in _rounded_turned_pair(800, 2))
    rp, rq = represent(p, MorphParams()), represent(q, MorphParams())
    full = correspondence.complete(p, q, np.array([[0, 0]]))
    r0, r1 = representation.correlate(rp.take(full.source), rq.take(full.target))
    assert r0.depth == r1.depth
    trusted = (np.abs(r0.vectors) > r0.noise) & (np.abs(r1.vectors) > r1.noise)

    def disagree(floor0, floor1):
        in0, out0 = r0.along > floor0, r0.along < -floor0
        in1, out1 = r1.along > floor1, r1.along < -floor1
        return (in0 & out1) | (out0 & in1)

    assert not (disagree(r0.noise, r1.noise) & trusted).any()
    assert disagree(0.0, 0.0).any()  # the paper's flags, decided by rounding


@pytest.mark.parametrize("source", [
    [[0, 0], [2, 0], [2, 2], [0, 2], [0, 0], [0, 0]],  # two trailing copies of vertex 0
    [[0, 0], [0, 2], [2, 2], [2, 0], [0, 0], [0, 0]],  # the same, clockwise
])
def test_inserted_points_lie_on_real_input_edges(source):
    target = [[0, 0], [1, 0], [2, 0], [2, 1], [2, 2], [1, 2], [0, 2], [0, 1]]
    prepared = prepare(source, target)
    inserted = prepared.source_index != np.floor(prepared.source_index)
    assert inserted.any()
    src = np.asarray(source, float)
    # Never on the zero-length edge between two copies of a vertex: the ends move on.
    base = np.floor(prepared.source_index[inserted]).astype(int)
    assert np.all(np.abs(src[(base + 1) % len(src)] - src[base]).sum(axis=1) > 0)
    diag = diameter_bound(src)
    assert np.abs(prepared.frame(1e-9) - prepared.frame(0.0)).max() <= 1e-6 * diag


def test_a_short_vector_does_not_turn_its_long_partner():
    # Three neighbours with the same long target vector; their short source vectors point
    # every which way (a motion about to change sign). The polar form turned each long
    # interpolated vector by its short partner's direction: neighbours a spike apart.
    from polymorph_cli.core.interpolate import make_interpolator
    from polymorph_cli.core.reconstruct import reconstruct
    from polymorph_cli.core.representation import Representation

    root = np.array([1.0, 1.0 + 0.01j, 1.0 + 0.02j])
    short = 0.002 * np.exp(1j * np.array([-1.5, 0.0, 1.5]))
    long_ = np.full(3, 0.3j)
    along = np.ones((3, 2))
    r0 = Representation(0j, np.stack([root, short], axis=1), along, noise=1e-5, steps=1)
    r1 = Representation(0j, np.stack([root, long_], axis=1), along, noise=1e-5, steps=1)
    frame = reconstruct(make_interpolator(r0, r1), 0.5)
    spread = np.ptp(frame - np.stack([root.real, root.imag], axis=1), axis=0).max()
    assert spread <= 0.01  # the long halves, 0.15, agree; the short ones differ by 0.002


@pytest.mark.parametrize("n, frames", [(1000, 21), (5000, 41)])
def test_turns_switching_between_neighbours_do_not_shoot_spikes(n, frames):
    # A wavy flower into a blob, without any repair. Where a level's flags switch options
    # between neighbours, their turns (and the turn passed to the finer levels) differ by up
    # to pi; vectors tens of edges long turned that differently shot spikes. Before the
    # untrusted frame was averaged, 1000 vertices crossed at t = 0.35, 0.5 and 0.55; before
    # the turns were averaged at their level's scale, 5000 vertices crossed in 4 of 39.
    from polymorph_cli.core import geometry

    a = np.linspace(0, 2 * np.pi, n, endpoint=False)
    r_flower = 1 + 0.3 * np.cos(7 * a)
    r_blob = 1 + 0.25 * np.sin(3 * a) + 0.1 * np.cos(11 * a)
    flower = np.stack([r_flower * np.cos(a), r_flower * np.sin(a)], axis=1)
    blob = np.stack([1.5 * r_blob * np.cos(a), r_blob * np.sin(a)], axis=1) + [0.3, -0.2]
    prepared = prepare(flower, blob, [[0, 0]], MorphParams(untangle=False))
    times = np.linspace(0, 1, frames)
    crossing = [round(float(t), 3) for t, frame in zip(times, prepared.frames(times), strict=True)
                if not geometry.is_simple(frame)]
    assert crossing == []


@pytest.mark.parametrize("name", ["S-to-2", "star-to-cross"])
def test_the_probes_frames_handed_on_are_the_frames_made_again(name):
    # A pair that folds nowhere keeps its repair's probe frames (t = k / PROBES, the inner
    # frames of np.linspace(0, 1, PROBES + 1)) and hands them on once as those frames: the
    # same bits as made again, and made again for any other times.
    from polymorph_cli.core.repair import PROBES, probe_times

    case = load_sample(name)
    prepared = prepare(case["source"], case["target"], case.get("correspondence"), MorphParams())
    times = np.linspace(0, 1, PROBES + 1)
    assert not prepared.repair.crossing_probes
    handed = prepared.frames(times)
    assert prepared.repair.take_frames(probe_times()) is None  # handed on once
    np.testing.assert_array_equal(prepared.frames(times), handed)
    fresh = prepare(case["source"], case["target"], case.get("correspondence"), MorphParams())
    kept = fresh.repair.take_frames(probe_times())
    assert kept is not None
    np.testing.assert_array_equal(np.stack(list(kept)), np.stack(list(fresh.raw_frames(probe_times()))))
    other = prepare(case["source"], case["target"], case.get("correspondence"), MorphParams())
    assert other.repair.take_frames(probe_times()[1:]) is None  # other times: dropped
    assert other.repair.take_frames(probe_times()) is None


def test_a_shapes_probe_frames_handed_on_are_the_frames_made_again():
    # The same through the shape layer (rings side by side, a hole carried by its part).
    from polymorph_cli.core import shape
    from polymorph_cli.core.repair import PROBES
    from polymorph_cli.core.shape_pipeline import prepare_shape

    ring = star_polygon(np.random.default_rng(5), 40, 0.3)
    source = shape.from_parts([[ring * 3, ring[::-1]]])
    target = shape.from_parts([[ring * 3.3 + 1, ring[::-1] * 1.2 + 1]])
    times = np.linspace(0, 1, PROBES + 1)
    prepared = prepare_shape(source, target)
    assert not prepared.repair.crossing_probes and prepared.repair._made is not None
    handed = prepared.frames(times)
    assert prepared.repair._made is None
    np.testing.assert_array_equal(prepared.frames(times), handed)


def test_frames_summed_in_parallel_parts_are_the_same_bits(monkeypatch):
    # Large frames are summed by several threads, each over blocks of whole paths: the
    # frames must not depend on how many there are (blocks of 64 runs: dozens here).
    from polymorph_cli.core import interpolate, parallel

    monkeypatch.setattr(interpolate, "BLOCK_RUNS", 64)
    case = load_sample("hand-to-turned-comb")
    prepared = prepare(case["source"], case["target"], case.get("correspondence"), MorphParams(untangle=False))
    even, uneven = np.linspace(0, 1, 21), np.array([0.0, 0.13, 0.5, 0.77, 1.0])
    alone = prepared.frames(even), prepared.frames(uneven)
    monkeypatch.setattr(parallel, "PARALLEL_FROM", 1)
    for workers in (2, 3):
        monkeypatch.setattr(parallel, "workers", lambda workers=workers: workers)
        parallel.pool.cache_clear()
        np.testing.assert_array_equal(prepared.frames(even), alone[0])
        np.testing.assert_array_equal(prepared.frames(uneven), alone[1])
    parallel.pool.cache_clear()
    assert len(prepared.interpolator.grouped[4]) > 2 * 3


def test_frames_summed_several_at_a_time_are_the_same_bits(monkeypatch):
    # Evenly spaced frames are summed BATCH at a time, block by block; a batch never spans
    # a re-anchoring of the turns. Each frame must be the bits of the frames made one at a
    # time, and the direct frames (turns made block by block) those of whole-ring turns.
    from polymorph_cli.core import interpolate, reconstruct

    monkeypatch.setattr(interpolate, "BLOCK_RUNS", 64)
    case = load_sample("hand-to-turned-comb")
    prepared = prepare(case["source"], case["target"], case.get("correspondence"), MorphParams(untangle=False))
    it = prepared.interpolator
    monkeypatch.setattr(reconstruct, "BATCH", 1)
    alone = [f.copy() for f in reconstruct.reconstruct_even(it, 0.01, 0.0125, 79)]
    for batch in (3, 8, 40):
        monkeypatch.setattr(reconstruct, "BATCH", batch)
        together = list(reconstruct.reconstruct_even(it, 0.01, 0.0125, 79))
        assert len(together) == 79
        for a, b in zip(alone, together, strict=True):
            np.testing.assert_array_equal(a, b)
    size = np.ptp(alone[0], axis=0).max()
    for k, frame in enumerate(alone):  # and they are the frames at their times
        np.testing.assert_allclose(frame, reconstruct.reconstruct(it, 0.01 + k * 0.0125), rtol=0, atol=1e-12 * size)
    a, d, omega = it.grouped[:3]
    for t in (0.0, 0.3, 0.9):
        whole = np.add.reduceat((a + t * d) * np.exp(1j * t * omega), it.grouped[3]) + it.centroid(t)
        np.testing.assert_allclose(reconstruct.reconstruct(it, t), whole.view(np.float64).reshape(-1, 2),
                                   rtol=0, atol=1e-12 * np.abs(whole).max())
        turned = reconstruct._turn(omega, t)
        np.testing.assert_array_equal(reconstruct.reconstruct(it, t),
                                      reconstruct._frame(it, t, reconstruct._sum_paths(it, [t], turned)[0]))


def test_coefficients_made_in_parallel_parts_are_the_same_bits(monkeypatch):
    # The interpolator's elementwise work and its per-level averages are split between
    # threads for large pairs, and pieces that stay in cache: the coefficients must not
    # depend on how many there are.
    from polymorph_cli.core import parallel

    case = load_sample("coast-to-2")
    alone = prepare(case["source"], case["target"], case.get("correspondence")).interpolator
    monkeypatch.setattr(parallel, "PARALLEL_FROM", 1)
    monkeypatch.setattr(parallel, "CHUNK", 200)  # and piece by piece: a few paths each
    for workers in (1, 2, 3, 4):
        monkeypatch.setattr(parallel, "workers", lambda workers=workers: workers)
        parallel.pool.cache_clear()
        split = prepare(case["source"], case["target"], case.get("correspondence")).interpolator
        for name in ("A", "B", "omega"):
            np.testing.assert_array_equal(getattr(split, name), getattr(alone, name))
        assert split.global_rotation == alone.global_rotation
    parallel.pool.cache_clear()


def test_paths_taken_in_parallel_pieces_are_the_same_bits(monkeypatch):
    # Points inside edges (the default completion) get blended paths and in/out components,
    # piece by piece and on every core for large rings: the same bits however split.
    from polymorph_cli.core import correspondence, parallel
    from polymorph_cli.core.pipeline import represent
    from polymorph_cli.core.ring import make_ring

    a = np.linspace(0, 2 * np.pi, 4000, endpoint=False)
    flower = (1 + 0.3 * np.cos(7 * a))[:, None] * np.c_[np.cos(a), np.sin(a)]
    blob = (1 + 0.25 * np.sin(3 * a + 0.1))[:, None] * np.c_[1.5 * np.cos(a), np.sin(a)]
    source, target = make_ring(flower).points, make_ring(blob).points
    rep = represent(target, MorphParams())
    full = correspondence.complete(source, target, np.array([[0, 0]]), "insert")
    # enough that numpy's temporaries are reused in whole-ring products (256 KB)
    assert np.count_nonzero(full.target_fraction > 0) * rep.depth * 16 > 1 << 18
    monkeypatch.setattr(parallel, "CHUNK", 1 << 30)
    alone = rep.take(full.target, full.target_fraction)  # in one piece
    monkeypatch.setattr(parallel, "PARALLEL_FROM", 1)
    monkeypatch.setattr(parallel, "CHUNK", 100)
    for workers in (1, 3):
        monkeypatch.setattr(parallel, "workers", lambda workers=workers: workers)
        parallel.pool.cache_clear()
        split = rep.take(full.target, full.target_fraction)
        np.testing.assert_array_equal(split.vectors, alone.vectors)
        np.testing.assert_array_equal(split.along, alone.along)
    parallel.pool.cache_clear()


def test_rings_evolved_side_by_side_are_the_same(monkeypatch):
    # Two large rings are evolved in two threads; the representations, and so the frames,
    # must be those of one after the other.
    from polymorph_cli.core import pipeline

    case = load_sample("circle30-to-flower800")
    times = np.linspace(0, 1, 9)
    one_by_one = prepare(case["source"], case["target"], case.get("correspondence")).frames(times)
    monkeypatch.setattr(pipeline, "SIDE_BY_SIDE_FROM", 3)
    seen = []

    def recording(points, params):
        import threading

        seen.append(threading.current_thread().name)
        return pipeline.represent(points, params)

    side_by_side = prepare(case["source"], case["target"], case.get("correspondence"), represent_fn=recording)
    assert len(set(seen)) == 2  # it did run in two threads
    np.testing.assert_array_equal(side_by_side.frames(times), one_by_one)


def test_a_vague_pairs_turn_does_not_depend_on_a_far_short_pair():
    # A pair below the noise floor takes the averaged coarser turn, whether or not another
    # pair on its level, far along the ring, happens to be short against its partner.
    from polymorph_cli.core.interpolate import make_interpolator
    from polymorph_cli.core.representation import Representation

    m = 400
    ang = np.linspace(0, 2 * np.pi, m, endpoint=False)
    v0 = np.stack([np.exp(1j * ang), 0.5 * np.exp(1j * (ang + 0.3))], axis=1)
    v1 = np.stack([np.exp(1j * (ang + 0.4 * np.sin(5 * ang))), 0.5 * np.exp(1j * (ang + 0.5))], axis=1)
    v0[10, 1], v1[10, 1] = 0.01 * np.exp(0.5j), 0.012 * np.exp(-1.5j)  # both below the floor
    turns = []
    for far_short in (False, True):
        a0 = v0.copy()
        if far_short:  # vertex 300 at the same place, its level-1 vector short against its partner
            short = 0.05 * np.exp(1j * (ang[300] + 0.3))
            a0[300, 0] += a0[300, 1] - short
            a0[300, 1] = short
        it = make_interpolator(Representation(0j, a0, np.zeros(a0.shape), 0.05, 1),
                               Representation(0j, v1, np.zeros(v1.shape), 0.05, 1), use_in_out=False)
        turns.append(it.omega[10, 1])
    assert turns[1] == pytest.approx(turns[0], abs=1e-12)  # (was 1.3e-3 apart; the running sums round)


def test_a_forked_child_sums_large_frames_too(monkeypatch):
    # The frame-summing threads do not survive a fork; a child must make its own, not wait
    # for the parent's for ever.
    import multiprocessing

    from polymorph_cli.core import parallel

    monkeypatch.setattr(parallel, "PARALLEL_FROM", 1)
    monkeypatch.setattr(parallel, "workers", lambda: 2)
    parallel.pool.cache_clear()
    case = load_sample("star-to-cross")
    prepared = prepare(case["source"], case["target"], case.get("correspondence"), MorphParams(untangle=False))
    want = prepared.frames(np.linspace(0, 1, 5))  # the pool exists now
    ctx = multiprocessing.get_context("fork")
    with ctx.Pool(1) as child:
        got = child.apply_async(prepared.frames, (np.linspace(0, 1, 5),)).get(timeout=60)
    np.testing.assert_array_equal(got, want)
    parallel.pool.cache_clear()


def test_ctrl_c_as_the_pool_starts_its_threads_does_not_hang_the_exit():
    # An interrupt between a pool thread's start and its registration once left a thread
    # that nothing stopped: the process hung at exit. Ctrl-C is now held back while the
    # parts are handed out, and arrives just after.
    import subprocess
    import sys

    script = """
import signal, sys, threading
from polymorph_cli.core import parallel
real_start = threading.Thread.start
def start(self):
    real_start(self)
    if "ThreadPoolExecutor" in self.name:
        threading.Thread.start = real_start
        signal.raise_signal(signal.SIGINT)  # Ctrl-C just after the thread started
threading.Thread.start = start
parallel.PARALLEL_FROM = 1
parallel.pool.cache_clear()
try:
    parallel.in_parts(lambda lo, hi: None, 100, 100)
except KeyboardInterrupt:
    sys.exit(3)
"""
    done = subprocess.run([sys.executable, "-c", script], timeout=60)
    assert done.returncode == 3


def test_items_made_ahead_come_in_order_from_another_thread_and_errors_pass_through():
    import threading

    from polymorph_cli.core import parallel

    made_in = []

    def items(n, fail_at=None):
        for k in range(n):
            made_in.append(threading.get_ident())
            if k == fail_at:
                raise ValueError(f"item {k}")
            yield k

    assert list(parallel.ahead(items(5), parallel.PARALLEL_FROM)) == [0, 1, 2, 3, 4]
    assert len(set(made_in)) == 1 and made_in[0] != threading.get_ident()
    made_in.clear()
    assert list(parallel.ahead(items(3), 1)) == [0, 1, 2] and set(made_in) == {threading.get_ident()}
    with pytest.raises(ValueError, match="item 2"):
        list(parallel.ahead(items(5, fail_at=2), parallel.PARALLEL_FROM))
    import time

    finished = []

    def slow():
        yield 0
        time.sleep(0.2)
        finished.append(1)
        yield 1

    some = parallel.ahead(slow(), parallel.PARALLEL_FROM)
    assert next(some) == 0
    time.sleep(0.05)  # item 1 under way now
    some.close()  # a caller that stops early waits for the item under way (one not begun is cancelled)
    assert finished == [1]
    assert parallel._ahead_pool().submit(lambda: 7).result(timeout=5) == 7


def test_frames_made_ahead_of_the_writer_are_the_same_file(tmp_path, monkeypatch):
    from click.testing import CliRunner

    from polymorph_cli.cli import main
    from polymorph_cli.core import parallel
    from tests.conftest import SAMPLES

    case = str(SAMPLES / "hand-to-turned-comb.json")
    outs = []
    for threshold in (parallel.PARALLEL_FROM, 1):  # 1: every frame made ahead
        monkeypatch.setattr(parallel, "PARALLEL_FROM", threshold)
        out = tmp_path / f"f{threshold}.json"
        assert CliRunner().invoke(main, ["morph", case, "--no-cache", "-o", str(out)]).exit_code == 0
        outs.append(out.read_bytes())
    parallel.pool.cache_clear()
    assert outs[0] == outs[1]


_SQ = np.array([[0, 0], [1, 0], [1, 1], [0, 1]], float)
_STAR = np.array([[np.cos(a) * (1 if k % 2 == 0 else 0.4), np.sin(a) * (1 if k % 2 == 0 else 0.4)]
                  for k, a in enumerate(np.linspace(0, 2 * np.pi, 11)[:-1])])


@pytest.mark.parametrize("call, message", [
    (lambda p: p.frame(float("nan")), "finite"),  # was the target's frame
    (lambda p: p.frame(None), "finite"),
    (lambda p: p.frames([0.2, np.nan]), "finite"),
    (lambda p: p.frame([]), "frame takes one t"),  # was StopIteration
    (lambda p: p.frame(np.array([0.3, 0.6])), "frame takes one t"),  # was the frame at 0.3 alone
    (lambda p: p.frames([0.5 + 1j]), "flat list of numbers"),
    (lambda p: p.frames([[0.1], [0.2, 0.3]]), "flat list of numbers"),
    (lambda p: p.frames(np.zeros((2, 2))), r"not of shape \(2, 2\)"),
    (lambda p: p.frame(10**400), "flat list of numbers"),
    (lambda p: list(p.iter_frames([0.5], decimals=400)), "decimals"),
], ids=["nan", "none", "nan-in-list", "empty", "two-for-one", "complex", "ragged", "2-d", "huge", "decimals"])
def test_bad_times_are_input_errors(call, message):
    from polymorph_cli.core.shape import from_parts
    from polymorph_cli.core.shape_pipeline import prepare_shape

    for prepared in (prepare(_SQ, _STAR), prepare_shape(from_parts([[_SQ * 4, _SQ + 1]]), from_parts([[_STAR]]))):
        with pytest.raises(InputError, match=message):
            call(prepared)
    p = prepare(_SQ, _STAR)
    assert np.array_equal(p.frames(t for t in [0.25, 0.5]), p.frames([0.25, 0.5]))  # an iterator of times


@pytest.mark.parametrize("pairs", [[[1.7, 3.2]], [[-0.9, 0]], [[True, False]], [[0], [1, 2]], [[np.inf, 0]],
                                   np.array([[np.nan, 0]]), [[1e20, 0]], [[2**63, 0]], 5],
                         ids=["fraction", "negative-fraction", "bools", "ragged", "inf", "nan", "1e20", "2^63", "int"])
def test_pairs_that_are_not_whole_numbers_are_refused_not_truncated(pairs):
    from polymorph_cli.core.shape import from_parts
    from polymorph_cli.core.shape_pipeline import prepare_shape
    from polymorph_cli.errors import CorrespondenceError

    with pytest.raises(CorrespondenceError, match="whole numbers|out of range"):
        prepare(_SQ, _STAR, pairs)
    with pytest.raises(CorrespondenceError, match="whole numbers|out of range"):
        prepare_shape(from_parts([[_SQ]]), from_parts([[_STAR]]), pairs)


def test_whole_number_pairs_of_any_kind_are_the_same_pairs():
    frames = [prepare(_SQ, _STAR, pairs).frame(0.5) for pairs in
              ([[1, 3]], [[1.0, 3.0]], np.array([[1, 3]]), np.array([[1, 3]], dtype=np.uint16), ((1, 3),))]
    assert all(np.array_equal(f, frames[0]) for f in frames)


@pytest.mark.parametrize("call, message", [
    (lambda: MorphParams(first_step="0.1"), "first_step must be a number"),
    (lambda: MorphParams(max_levels=True), "max_levels must be a number"),
    (lambda: MorphParams(use_in_out="no"), "use_in_out must be True or False"),
    (lambda: prepare(_SQ, _STAR, params={"method": "gg"}), "must be a MorphParams"),
    (lambda: prepare(_SQ, _STAR, rotation=float("nan")), "rotation must be a finite number"),
    (lambda: prepare(_SQ, _STAR, features=1), "features must be True, False or None"),
    (lambda: morph(_SQ, _STAR, frames="5"), "frames must be a whole number"),
    (lambda: morph(_SQ, _STAR, frames=10**12), "frames must be a whole number"),  # was a MemoryError
    (lambda: morph(_SQ.astype(complex) + 1j, _STAR), "number pairs"),  # the imaginary parts were dropped
    (lambda: morph(np.ma.masked_array(_SQ, mask=[[0, 0], [1, 1], [0, 0], [0, 0]]), _STAR), "masked"),
], ids=["string-step", "bool-levels", "string-flag", "dict-params", "nan-rotation", "int-features", "string-frames",
        "huge-frames", "complex", "masked"])
def test_bad_arguments_are_the_packages_errors(call, message):
    from polymorph_cli import PolymorphError

    with pytest.raises(PolymorphError, match=message):
        call()


def test_numpy_numbers_in_params_are_plain_numbers():
    params = MorphParams(max_levels=np.int64(12), first_step=np.float32(0.25))
    assert type(params.max_levels) is int and type(params.first_step) is float
    assert params.cache_key() == MorphParams(max_levels=12, first_step=0.25).cache_key()


def test_crossing_pairs_are_named_as_given_whatever_the_orientation():
    from polymorph_cli.errors import CorrespondenceError

    pairs = [[1, 1], [2, 6], [3, 3]]  # 2:6 lies outside the run of 1:1 and 3:3 on the star
    for source, target in ((_SQ, _STAR), (_SQ[::-1], _STAR[::-1])):
        with pytest.raises(CorrespondenceError, match=r"pairs (1:1 and 3:3|3:3 and 1:1) cross"):
            prepare(source, target, pairs)


@pytest.mark.parametrize("name", ["coast-to-2", "hand-to-turned-comb"])
def test_stage_ones_probe_frames_are_handed_on_once_with_the_same_bits(name):
    # Stage 1 makes the raw frames at the probe times to see how much matched features fold
    # (`pipeline._folded`); the repair's first probing takes them instead of making them again.
    from polymorph_cli.core.reconstruct import reconstruct_even
    from polymorph_cli.core.repair import probe_times

    case = load_sample(name)
    prepared = prepare(case["source"], case["target"], case.get("correspondence"), MorphParams())
    assert prepared.features_matched > 0 and len(prepared._made_ahead) == len(probe_times())
    handed = np.stack(list(prepared.raw_frames(probe_times())))
    assert not prepared._made_ahead  # handed on once
    times = probe_times()
    made = np.stack(list(reconstruct_even(prepared.interpolator, float(times[0]), float(times[1] - times[0]),
                                          len(times))))
    np.testing.assert_array_equal(handed, made[:, prepared._output_order] if prepared.source.reversed else made)
    np.testing.assert_array_equal(np.stack(list(prepared.raw_frames(probe_times()))), handed)
    again = prepare(case["source"], case["target"], case.get("correspondence"), MorphParams())
    np.testing.assert_array_equal(again.frames(np.linspace(0, 1, 41)), prepared.frames(np.linspace(0, 1, 41)))
    assert not again._made_ahead  # (dropped once the repair is made, whatever it asked for)
    for params in (MorphParams(untangle=False), MorphParams(method="linear")):  # (no repair to hand them to)
        assert not prepare(case["source"], case["target"], case.get("correspondence"), params)._made_ahead
