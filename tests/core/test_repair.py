"""The fold repair: local in space, continuous in t, zero at the ends, independent of the
frames asked for."""

import numpy as np
import pytest

from polymorph_cli import MorphParams, prepare
from polymorph_cli.core import geometry, repair
from tests.conftest import load_sample

FOLDING = ["hand-to-turned-comb", "spiral-to-comb", "coast-to-2"]


def _prepared(name, align="features", **kw):
    case = load_sample(name)
    return prepare(case["source"], case["target"], case.get("correspondence"), MorphParams(align=align, **kw))


def _raw(prepared, t):
    return next(iter(prepared.raw_frames(np.array([t]))))


def test_smooth_with_no_amount_is_the_identity():
    ring = np.array([[0, 0], [2, 0], [2, 1], [1, 3], [0, 1]], float)
    assert repair.smooth(ring, np.zeros(5)) is ring


@pytest.mark.parametrize("name", FOLDING)
def test_repair_is_zero_at_the_ends_and_continuous_in_t(name):
    pr = _prepared(name)
    fix = pr.repair
    m = len(pr.source_index)
    assert fix.crossing_probes, "this sample is expected to fold somewhere"
    assert not fix.amount(0.0, m).any() and not fix.amount(1.0, m).any()
    ts = np.linspace(0.0, 1.0, 401)
    amounts = np.array([fix.amount(t, m) for t in ts])
    top = amounts.max()
    assert top > 0
    # Continuous: nearby times give nearby amounts, everywhere, including across probes, and
    # ten times nearer gives about ten times nearer.
    for t in ts[1:-1]:
        far = np.abs(fix.amount(t + 1e-7, m) - fix.amount(t, m)).max()
        near = np.abs(fix.amount(t + 1e-8, m) - fix.amount(t, m)).max()
        assert near <= 0.2 * far + 1e-12 * top
        if name != "spiral-to-comb":  # its amounts ramp steeply between probes 1/128 apart
            assert far <= 1e-4 * top
    # Before the first fold the smoothing only grows (each fade rises towards its probe).
    first = min(need.t for need in fix.crossing_probes)
    before = [fix.amount(t, m).max() for t in ts[ts <= first]]
    assert np.all(np.diff(before) >= 0)
    if name == "spiral-to-comb":
        # It folds from t = 0.19 to 0.91, and its strongest needs fade over half of t: from
        # t = 0, not from its first fold (which made them come within a few frames).
        assert 0 < fix.amount(0.5 * first, m).max() < fix.amount(first, m).max()
        return
    # Local: away from the folds nothing moves, bit for bit (at the crossing probe where
    # most stays still: a strong need fading in or out covers a small ring for a while).
    def still_at(t):
        amount = fix.amount(t, m)
        return (amount == 0) & (np.roll(amount, 1) == 0) & (np.roll(amount, -1) == 0)

    t = max((need.t for need in fix.crossing_probes), key=lambda t: still_at(t).sum())
    raw = _raw(pr, t)
    fixed = pr.repair(raw, t)
    still = still_at(t)
    assert still.sum() >= 0.1 * m
    np.testing.assert_array_equal(fixed[still], raw[still])
    assert geometry.is_simple(fixed)


@pytest.mark.parametrize("name", ["hand-to-turned-comb", "S-to-2", "coast-to-2"])
def test_repaired_frames_move_continuously(name):
    pr = _prepared(name)
    diag = geometry.diameter_bound(np.concatenate(pr.ends))
    for t in np.linspace(0.01, 0.99, 50):
        a, b = pr.frame(float(t)), pr.frame(float(t) + 1e-6)
        assert np.abs(a - b).max() <= 1e-3 * diag
    assert pr.repair.fallbacks == 0


def test_frame_does_not_depend_on_how_many_frames_are_asked_for():
    pr = _prepared("hand-to-turned-comb")
    three = pr.frames(np.linspace(0, 1, 3))[1]
    many = _prepared("hand-to-turned-comb").frames(np.linspace(0, 1, 21))[10]
    one = _prepared("hand-to-turned-comb").frame(0.5)
    diag = geometry.diameter_bound(one)
    # The incremental reconstruction of evenly spaced frames differs from the direct one by
    # round-off only; the repair is the same function of t in all three.
    assert np.abs(three - many).max() <= 1e-12 * diag
    assert np.abs(one - many).max() <= 1e-12 * diag


def test_probes_depend_on_the_pair_only():
    a = _prepared("S-to-2").repair
    b = _prepared("S-to-2").repair
    np.testing.assert_array_equal(a.times, b.times)
    assert [n.strength for n in a.crossing_probes] == [n.strength for n in b.crossing_probes]


def test_a_restored_repair_makes_the_same_frames_and_bad_states_are_refused():
    pr = _prepared("hand-to-turned-comb")
    m = len(pr.source_index)
    state = pr.repair.state()
    again = repair.FoldRepair.restore(state, m)
    assert again.restored and not pr.repair.restored
    for t in np.linspace(0.0, 1.0, 41):
        raw = _raw(pr, float(t))
        np.testing.assert_array_equal(again(raw, float(t)), pr.repair(raw, float(t)))
    bad = [
        {"times": state["times"][::-1]},
        {"support": state["support"] + m},
        {"amounts": -state["amounts"]},
        {"amounts": np.full_like(state["amounts"], np.nan)},
        {"amounts": state["amounts"][:, :-1]},
        {"crossing": np.append(state["crossing"], len(state["times"]) - 1)},
        {"unresolved": np.array([1, 2])},
        {"refined": np.array(2)},
        {"held": np.array(3)},
    ]
    for change in bad:
        with pytest.raises(ValueError):
            repair.FoldRepair.restore({**state, **change}, m)


def test_smoothing_in_steps_needs_no_blob_on_the_spiral():
    # One large masked implicit step is not monotone in its strength: a probe of
    # spiral-to-comb needed 16,384 squared mean edges (a blob) where weaker ones failed.
    # Taken in SUBSTEPS steps, the least strength that untangles it is far smaller.
    needs = [need.strength for need in _prepared("spiral-to-comb").repair.crossing_probes]
    assert needs and max(needs) <= 128


def test_a_smoothed_frame_that_crosses_or_runs_inside_out_is_reported(monkeypatch):
    # A frame smoothed nearly to nothing is a sliver whose round-off a large scaling
    # magnifies into crossings (a fuzz case: a 7-vertex needle, scaled 5 million times);
    # a fold whose reversed loop is the larger smooths into a simple ring that runs the
    # wrong way round (fuzz: a star into a needle, with pairs). Both are recorded with the
    # frames the repair could not untangle.
    from polymorph_cli.core.repair import FoldRepair

    square = np.array([[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0]])
    fix = FoldRepair(lambda times: (square for _ in times))
    assert not fix.crossing_probes
    fix.check_made(square, 0.3, np.array([1.0]))
    fix.check_made(square[[0, 2, 1, 3]], 0.5, np.array([1.0]))  # a bow tie
    fix.check_made(square[::-1], 0.7, np.array([1.0]))  # clockwise, where the ends run anticlockwise
    fix.check_made(square[::-1], 0.9, np.array([-1.0]))
    assert fix.left_crossing == {0.5, 0.7}
    # A notch whose tip a repair drew to 4e-7 of the opposite edge: simple, but not once
    # written with 6 decimals (9 keep it apart). The ladder repairs the rounded copy, which
    # stays simple rounded; where it cannot, the frame is recorded.
    notch = np.array([[0, 0], [2, 0], [2, 1], [1.1, 1], [1.0, 4e-7], [0.9, 1], [0, 1]])
    assert geometry.is_simple(notch) and not geometry.is_simple(np.round(notch, 6))
    assert fix.check_made(notch, 0.2, np.array([1.0]), 9) is notch
    refit = fix.check_made(notch, 0.4, np.array([1.0]), 6)
    assert geometry.is_simple(np.round(refit, 6)) and np.abs(refit - notch).max() < 0.2  # (one rung, all 7)
    assert fix.check_made(notch, 0.6, np.array([1.0]), 6, repaired=False) is notch  # (not re-checked)
    assert fix.refit_rounded == {0.4} and not fix.left_rounded and fix.left_crossing == {0.5, 0.7}
    monkeypatch.setattr(repair, "_ladder", lambda frame, layout: (frame, np.zeros(len(frame)), False))
    assert fix.check_made(notch, 0.8, np.array([1.0]), 6) is notch  # the ladder gives up
    assert fix.left_rounded == {0.8} and fix.refit_rounded == {0.4}


def test_a_finished_hole_that_runs_the_wrong_way_round_is_reported():
    # Each ring of the frame as written is checked against its turn at the ends (not the
    # frame before the area schedule: scaling a sliver far from the origin can turn it by
    # round-off): a hole turned inside out, counter-clockwise like its outer ring, is recorded.
    from polymorph_cli.core.repair import FoldRepair

    outer = np.array([[0.0, 0.0], [4.0, 0.0], [4.0, 4.0], [0.0, 4.0]])
    hole = np.array([[1.0, 1.0], [1.0, 2.0], [2.0, 2.0], [2.0, 1.0]])  # clockwise
    layout = geometry.Layout((4, 4), (0, 0))
    fix = FoldRepair(lambda times: (np.concatenate([outer, hole]) for _ in times), layout)
    turns = np.array([1.0, -1.0])
    fix.check_made(np.concatenate([outer, hole]), 0.25, turns, repaired=False)
    fix.check_made(np.concatenate([outer, hole[::-1]]), 0.5, turns, repaired=False)
    assert fix.left_crossing == {0.5}


@pytest.mark.parametrize("name", ["spiral-to-comb", "coast-to-2"])
def test_repaired_frames_are_the_same_bits_however_many_are_asked_for(name):
    # The repair's flow magnified the incremental reconstruction's round-off a thousandfold
    # (21 against 41 frames differed by 1.6e-7 on spiral-to-comb, enough to change printed
    # digits); folding pairs' frames are made directly.
    pr = _prepared(name)
    assert pr.repair.crossing_probes
    np.testing.assert_array_equal(pr.frames(np.linspace(0, 1, 21)), pr.frames(np.linspace(0, 1, 41))[::2])


def test_runs_of_fold_vertices_near_each_other_climb_as_one():
    from polymorph_cli.core.geometry import Layout
    from polymorph_cli.core.repair import _merged, _Runs

    # Three runs 5 apart round a 30-vertex ring (reach 7 at strength 1): one run, the ring.
    runs, strength = _merged(_Runs(np.array([0, 0, 0]), np.array([0, 10, 20]), np.array([5, 5, 5])),
                             np.array([1.0, 4.0, 1.0]), Layout.single(30))
    assert (runs.length.tolist(), strength.tolist()) == ([30], [4.0])
    # Far apart (95 vertices, reach 4.7): left alone.
    runs, _ = _merged(_Runs(np.array([0, 0]), np.array([0, 100]), np.array([5, 5])),
                      np.array([0.05, 0.05]), Layout.single(300))
    assert runs.first.tolist() == [0, 100] and runs.length.tolist() == [5, 5]


@pytest.mark.parametrize("layer", ["ring", "shape"])
def test_a_repair_that_loses_area_is_not_scaled_past_the_morphs_extent(layer, monkeypatch):
    # A repair that smooths or closes away most of a frame's area (a pair of icons, most of
    # whose probes fold) was scaled back to the scheduled area: up to 7 times the icons.
    from polymorph_cli.core.repair import FoldRepair
    from polymorph_cli.core.shape import from_parts
    from polymorph_cli.core.shape_pipeline import prepare_shape

    case = load_sample("spiral-to-comb")
    if layer == "ring":
        pr = prepare(case["source"], case["target"], case.get("correspondence"), MorphParams())
    else:
        pr = prepare_shape(from_parts([[case["source"]]]), from_parts([[case["target"]]]),
                           case.get("correspondence"), MorphParams())
    raw = next(iter(pr.raw_frames(np.array([0.5]), direct=True)))
    a0, a1 = (abs(geometry.signed_area(end)) for end in pr.ends)
    as_scheduled = np.sqrt(0.5 * (a0 + a1) / abs(geometry.signed_area(raw)))  # the raw frame's factor
    monkeypatch.setattr(FoldRepair, "__call__", lambda self, frame, t: frame * [1.0, 1e-3])  # a sliver
    frame = pr.frame(0.5)
    limit = max(as_scheduled * geometry.diameter_bound(raw), *(geometry.diameter_bound(p) for p in pr.ends))
    assert geometry.diameter_bound(frame) == pytest.approx(limit, rel=1e-12)
    assert abs(geometry.signed_area(frame)) < 0.1 * (a0 + a1) / 2  # the schedule's area is not forced


def test_the_extent_cap_sets_in_continuously():
    # The cap once applied at the raw frame's own extent as soon as the repair moved
    # anything: spiral-to-comb's first barely repaired frame shrank by 6 units of 167 within
    # 0.0005 of t (its area schedule, which inflates the raw frames there, was cut off).
    pr = _prepared("spiral-to-comb")
    times = np.linspace(0.0, 0.04, 81)  # the repair fades in from t = 0
    assert pr.repair.amount(0.04, len(pr.source_index)).max() > 0
    steps = np.abs(np.diff([geometry.diameter_bound(pr.frame(float(t))) for t in times]))
    assert steps.max() <= 3 * np.median(steps)
    areas = [geometry.signed_area(pr.frame(float(t))) for t in (0.0, 0.12, 1.0)]
    assert areas[1] == pytest.approx(0.88 * areas[0] + 0.12 * areas[2], rel=1e-12)


@pytest.mark.parametrize(("name", "most"), [("hand-to-turned-comb", 0.05), ("coast-to-2", 0.05),
                                            ("spiral-to-comb", 0.05)])
def test_repaired_frames_do_not_pop(name, most):
    # The largest second difference of a vertex path over 21 frames, in diagonals: the
    # target is 0.05. spiral-to-comb, whose whole spiral tangles, pops 0.021 (0.044 before
    # its first level was held at the ends; 0.088 when fades were cut off at its first and
    # last folds; 0.18 with its ends matched to the comb's corners, which swung it round).
    from polymorph_cli.core.metrics import score

    pr = _prepared(name)
    times = np.linspace(0, 1, 21)
    assert score(times, pr.frames(times)).popping <= most


@pytest.mark.parametrize("seed", range(6))
def test_smoothing_all_rings_at_once_gives_the_bits_of_ring_by_ring(seed, monkeypatch):
    # One system for every ring's moving vertices (an icon's ladders made 64,000 per-ring
    # steps); the per-ring step is the reference, and the fallback.
    rng = np.random.default_rng(seed)
    rings, amounts = [], []
    for size, kind in [(10, "all"), (200, "all"), (50, "some"), (7, "point"), (30, "none"), (128, "all"),
                       (129, "all"), (3, "some")]:
        a = np.sort(rng.uniform(0, 2 * np.pi, size))
        ring = np.stack([np.cos(a), np.sin(a)], axis=1) * rng.uniform(0.5, 2) + rng.uniform(-5, 5, 2)
        ring *= 1 + 0.1 * rng.random((size, 1))
        if kind == "point":
            ring[:] = ring[0]
        amount = rng.uniform(0.1, 40, size) * (rng.random(size) < 0.3 if kind == "some" else kind != "none")
        rings.append(ring)
        amounts.append(amount)
    layout = geometry.Layout(tuple(len(r) for r in rings), tuple(range(len(rings))))
    frame, amount = np.concatenate(rings), np.concatenate(amounts)
    want = frame
    for _ in range(repair.SUBSTEPS):
        want = repair._step(want, amount / repair.SUBSTEPS, layout)
    def ring_by_ring(*args):
        raise AssertionError("the joint step fell back to ring by ring")

    monkeypatch.setattr(repair, "_step", ring_by_ring)
    np.testing.assert_array_equal(repair.smooth(frame, amount, layout), want)
    assert repair.smooth(frame, amount * 0, layout) is frame


def test_a_ring_whose_flow_time_overflows_leaves_the_other_rings_as_ring_by_ring():
    # Joined by zeros in one system, an infinite step of one ring would make NaN of all.
    a = np.linspace(0, 2 * np.pi, 8, endpoint=False)
    circle = np.stack([np.cos(a), np.sin(a)], axis=1)
    layout = geometry.Layout((8, 8), (0, 1))
    frame, amount = np.concatenate([circle * 1e160, circle + 3.0]), np.ones(16)
    want = frame
    with np.errstate(all="ignore"):
        for _ in range(repair.SUBSTEPS):
            want = repair._step(want, amount / repair.SUBSTEPS, layout)
        got = repair.smooth(frame, amount, layout)
    assert np.isfinite(got[8:]).all()
    np.testing.assert_array_equal(got[8:], want[8:])


def test_between_two_folding_probes_each_vertex_keeps_the_lesser_need():
    # The fades of two similar needs dip between their probes (coast-to-2's fold in between
    # crossed in the dip); a probe that does not fold between them ends the bridge.
    needs = np.array([[4.0, 4.0, 0.5, 0.0], [4.0, 0.5, 4.0, 0.0]])
    state = {"times": np.array([0.0, 0.3, 0.5, 1.0]), "crossing": np.array([1, 2]), "support": np.arange(4),
             "amounts": needs, "unresolved": np.array(0)}
    fix = repair.FoldRepair.restore(state, 6)
    for t in np.linspace(0.3, 0.5, 21):
        assert np.all(fix.amount(float(t), 6)[:4] >= needs.min(axis=0))
    for t in (0.3, 0.5):  # continuous where a bridge begins or ends
        assert np.abs(fix.amount(t + 1e-9, 6) - fix.amount(t, 6)).max() < 1e-6
        assert np.abs(fix.amount(t - 1e-9, 6) - fix.amount(t, 6)).max() < 1e-6
    apart = repair.FoldRepair.restore({**state, "times": np.array([0.0, 0.3, 0.4, 0.5, 1.0]),
                                       "crossing": np.array([1, 3])}, 6)
    assert apart.amount(0.4, 6)[0] < 4.0  # nothing held across a probe that does not fold


def test_small_folding_frames_are_scanned_more_finely():
    assert repair.probe_count(200_000) == repair.probe_count(20_000) == repair.PROBES
    assert repair.probe_count(100) == 8 * repair.PROBES
    sizes = (10, 300, 1000, 3000, 10_000)
    counts = [repair.probe_count(n) for n in sizes]
    assert counts == sorted(counts, reverse=True)
    assert all(c * n <= repair.SCAN_BUDGET or c == repair.PROBES for c, n in zip(counts, sizes, strict=True))


def test_crossing_sites_leave_parts_that_may_overlap_alone():
    from polymorph_cli.core.geometry import Layout
    from polymorph_cli.core.repair import _Crossings

    square = np.array([[0, 0], [4, 0], [4, 4], [0, 4]], float)
    two = np.concatenate([square, square + 2])
    moved = np.ones(8, dtype=bool)
    assert len(_Crossings(two, Layout((4, 4), (0, 1))).sites(two, moved)) > 0
    assert len(_Crossings(two, Layout((4, 4), (0, 1), overlap=True)).sites(two, moved)) == 0


def _bow_tie(centre, size):
    # (not mirror-symmetric: smoothing a symmetric one collapses it onto a segment, which
    # is "simple" or not by a rounding error)
    return np.asarray(centre) + size * np.array([[0, 0], [1, 1], [1.2, 0.1], [0.1, 1.3]], float)


def test_a_ring_the_repair_has_collapsed_to_a_speck_climbs_no_further():
    # A speck (1e-8 of the frame) that still crosses itself is the last resort's at once:
    # more flow only collapses it further onto itself. A ring of its own shape but of a
    # size climbs the ladder.
    from polymorph_cli.core.geometry import Layout

    square = np.array([[0, 0], [10, 0], [10, 10], [0, 10]], float)
    layout = Layout((4, 4), (0, 1))
    for size, climbs in ((1e-7, False), (2.0, True)):
        frame = np.concatenate([square, _bow_tie([20.0, 5.0], size)])
        assert not geometry.is_simple(frame, layout)
        _, amount, resolved = repair._ladder(frame, layout)
        assert resolved == climbs and (amount.max() > repair.FIRST_STRENGTH) == climbs, size


def test_rings_that_are_points_are_no_part_of_a_frames_crossings():
    # A ring without a partner at its point may lie on another ring's edge: the frame's
    # geometry leaves it out, and so do the simplicity test and the repair's fold sites.
    from polymorph_cli.core.geometry import Layout
    from polymorph_cli.core.shape import frame_is_valid

    square = np.array([[0, 0], [10, 0], [10, 10], [0, 10]], float)
    point = np.repeat([[10.0, 5.0]], 5, axis=0)  # on the square's right edge
    frame, layout = np.concatenate([square, point]), Layout((4, 5), (0, 1))
    assert frame_is_valid(frame, layout) and geometry.is_simple(frame, layout)
    assert len(repair._fold_sites(frame, layout)) == 0
    assert not geometry.is_simple(np.concatenate([square, _bow_tie([5.0, 5.0], 1.0) + [4.5, 0]]), Layout((4, 4), (0, 1)))


def test_held_ends_are_the_strongest_needs_whose_fades_an_end_cuts_short():
    at = np.array([0.1, 0.25, 0.4, 0.6, 0.9])
    top = np.array([1.0, 300.0, 50.0, 80.0, 2.0])
    fade = np.array([0.08, 0.7, 0.5, 0.05, 0.08])  # 0.25 and 0.4 reach past t = 0; none past 1
    assert repair._held_ends(at, top, fade) == (0.25, 1.0)
    assert repair._held_ends(at, top, np.full(5, 0.05)) == (0.0, 1.0)
    assert repair._held_ends(at, top, np.full(5, 2.0)) == (0.25, 0.6)


def test_a_held_first_level_ramps_in_and_a_second_level_repairs_what_it_leaves():
    # spiral-to-comb folds from t = 0.19 to 0.91, and its strongest needs' fades reach past
    # both ends: faded in from t = 0 they turned each vertex's path (a weak smoothing moves
    # a vertex across its outline, a strong one along it). Held, the strong smoothing's
    # frame is moved a growing part of the way; what still folds is the second level's.
    from polymorph_cli.core.geometry import Layout
    from polymorph_cli.core.metrics import score

    pr = _prepared("spiral-to-comb")
    fix = pr.repair
    first, last = fix.ends
    folds = [need.t for need in fix.crossing_probes]
    assert min(folds) < first <= last < max(folds)
    assert fix.refined and fix.fine is not None and fix.fine.fine is None
    diag = geometry.diameter_bound(np.concatenate(pr.ends))
    for t in (0.0, 1.0):
        raw = _raw(pr, t)
        np.testing.assert_array_equal(fix.blend(raw, t), raw)
    for t in (first, last):  # continuous where the hold begins, each level and both
        for near in (t - 1e-9, t + 1e-9):
            assert np.abs(fix._coarse(_raw(pr, near), near) - fix._coarse(_raw(pr, t), t)).max() < 1e-6 * diag
            assert np.abs(fix.blend(_raw(pr, near), near) - fix.blend(_raw(pr, t), t)).max() < 1e-6 * diag
    for t in np.linspace(0.01, 0.99, 25):  # and everywhere else
        t = float(t)
        assert np.abs(fix.blend(_raw(pr, t + 1e-7), t + 1e-7) - fix.blend(_raw(pr, t), t)).max() < 1e-3 * diag
    times = np.linspace(0, 1, 21)
    raws = [r.copy() for r in pr.raw_frames(times)]
    one = repair.FoldRepair(pr.raw_frames, Layout.single(len(pr.source_index)), levels=1)
    one.held = False  # the first level alone, as it was before it was held
    assert one.fine is None and one.ends == (0.0, 1.0)
    two_frames = np.array([fix(r, float(t)) for r, t in zip(raws, times, strict=True)])
    one_frames = np.array([one(r, float(t)) for r, t in zip(raws, times, strict=True)])
    assert all(geometry.is_simple(f) for f in two_frames) and fix.fallbacks == 0
    assert score(times, two_frames).popping <= 0.6 * score(times, one_frames).popping
    # Both levels' findings are kept and restored: the same frames, bit for bit.
    m = len(pr.source_index)
    state = fix.state()
    again = repair.FoldRepair.restore(state, m)
    assert again.fine is not None and again.ends == fix.ends
    for r, t in zip(raws, times, strict=True):
        np.testing.assert_array_equal(again(r, float(t)), two_frames[int(round(t * 20))])
    assert state["fine_held"] == 0  # (a second level is never held)
    with pytest.raises(ValueError):
        repair.FoldRepair.restore({**state, "fine_amounts": -state["fine_amounts"]}, m)
    with pytest.raises(ValueError):  # a second level's findings in part
        repair.FoldRepair.restore({k: v for k, v in state.items() if k != "fine_crossing"}, m)


def test_a_hold_whose_frames_fold_where_the_raw_frames_do_not_is_dropped():
    # Held, a ring smoothed part of the way early on can run into others (MDI's
    # emoticon-remove-outline -> car-light-alert folded from t = 0.04, its raw frames from
    # 0.19): then the first level is held nowhere and there is no second.
    from polymorph_cli.core.geometry import Layout

    pr = _prepared("spiral-to-comb")
    m = len(pr.source_index)
    fix = repair.FoldRepair(pr.raw_frames, Layout.single(m), levels=1)
    assert not fix.refined and fix.ends != (0.0, 1.0)
    first = min(need.t for need in fix.crossing_probes)

    def tangled(times):  # two vertices swapped around t = 0.05, long before the first fold
        for t, frame in zip(times.tolist(), pr.raw_frames(times), strict=True):
            frame = frame.copy()
            if 0.03 <= t <= 0.07:
                frame[[40, 41]] = frame[[41, 40]]
            yield frame

    assert not geometry.is_simple(next(tangled(np.array([0.05])))) and first > 0.07
    fix.refine(tangled)
    assert fix.refined and not fix.held and fix.fine is None and fix.ends == (0.0, 1.0)
    raw = _raw(pr, 0.1)
    np.testing.assert_array_equal(fix.blend(raw, 0.1), fix.unheld(raw, 0.1))
    again = repair.FoldRepair.restore(fix.state(), m)
    assert again.ends == (0.0, 1.0) and again.fine is None
    held = _prepared("spiral-to-comb").repair  # refined on its own frames: held
    assert held.held and held.ends != (0.0, 1.0)
