"""The shape layer: normalisation as a renderer fills, ring matching, and morphs of shapes
with holes and several parts."""

import numpy as np
import pytest
import shapely

from polymorph_cli import MorphParams
from polymorph_cli.core import matching, shape
from polymorph_cli.core.shape import frame_geometry, frame_is_valid
from polymorph_cli.core.shape_pipeline import mean_value_weights, prepare_shape
from polymorph_cli.errors import CorrespondenceError, PolygonError


def square(x0, y0, side, clockwise=False):
    p = np.array([[x0, y0], [x0 + side, y0], [x0 + side, y0 + side], [x0, y0 + side]], float)
    return p[::-1].copy() if clockwise else p


def circle(cx, cy, r, n=24, clockwise=False):
    t = np.linspace(0, 2 * np.pi, n, endpoint=False)
    p = np.c_[cx + r * np.cos(t), cy + r * np.sin(t)]
    return p[::-1].copy() if clockwise else p


def area_of(s):
    polys = []
    for r in range(len(s.rings)):
        if not s.hole[r]:
            polys.append(shapely.Polygon(s.rings[r], [s.rings[h] for h in s.holes_of(r)]))
    return shapely.MultiPolygon(polys)


# --- normalisation -------------------------------------------------------------------

def test_nested_rings_of_one_orientation_are_a_hole_by_evenodd_and_filled_by_nonzero():
    rings = [square(0, 0, 10), square(3, 3, 4)]  # both counter-clockwise
    even = shape.from_areas([(rings, "evenodd")])
    assert even.hole == (False, True) and even.part == (0, 0)
    assert area_of(even).area == pytest.approx(100 - 16)
    nonzero = shape.from_areas([(rings, "nonzero")])
    assert nonzero.hole == (False,)
    assert area_of(nonzero).area == pytest.approx(100)


def test_opposite_orientations_make_a_hole_under_either_rule():
    rings = [square(0, 0, 10), square(3, 3, 4, clockwise=True)]
    for rule in ("nonzero", "evenodd"):
        s = shape.from_areas([(rings, rule)])
        assert s.hole == (False, True)


def test_rings_kept_exactly_as_given_when_no_two_meet():
    rings = [square(0, 0, 10), square(3, 3, 4, clockwise=True), square(20, 0, 2)]
    s = shape.from_areas([(rings, "nonzero")])
    assert len(s.rings) == 3 and s.parts == 2
    for got, want in zip(s.rings, rings, strict=True):
        np.testing.assert_array_equal(got, want)


def test_island_in_a_lake_is_a_part_of_its_own():
    rings = [square(0, 0, 10), square(2, 2, 6, clockwise=True), square(4, 4, 2)]
    s = shape.from_areas([(rings, "nonzero")])
    assert s.parts == 2 and s.hole == (False, True, False)
    assert area_of(s).area == pytest.approx(100 - 36 + 4)


def test_near_duplicate_closing_point_is_merged_and_said():
    # Bootstrap's star-fill style: the closing point a rounding step past the first, on the
    # line of the last edge, so the ring doubles back on itself.
    drawn = np.array([[1, 0], [4, 0], [4, 3], [0, 3], [0, 0], [1.0002, 0]])
    with pytest.raises(PolygonError, match="not simple"):
        shape.from_parts([[drawn]])  # data is taken exactly as given ...
    s = shape.from_areas([([drawn], "nonzero")])  # ... a drawing as a renderer fills it
    assert len(s.rings[0]) == 5
    assert any("merged 1 point" in note for note in s.notes)


def test_a_sub_path_with_no_area_at_the_shapes_scale_is_left_out_and_said():
    big, speck = square(0, 0, 1e5), square(2e5, 0, 0.1)
    s = shape.from_areas([([big], "nonzero"), ([speck], "nonzero")])
    assert len(s.rings) == 1
    assert any("left out 1 sub-path too small" in note for note in s.notes)
    line = np.array([[0.0, 0], [5, 0], [10, 0]])  # no area of its own: not worth a note
    assert not any("left out" in note for note in shape.from_areas([([big], "nonzero"), ([line], "nonzero")]).notes)


def test_crossing_sub_paths_are_rebuilt_into_their_union():
    rings = [square(0, 0, 4), square(2, 2, 4)]
    s = shape.from_areas([(rings, "nonzero")])
    assert len(s.rings) == 1
    assert area_of(s).area == pytest.approx(16 + 16 - 4)
    assert any("rebuilt" in note for note in s.notes)
    # evenodd: the overlap is a hole... cut out of a single outline touching itself, which
    # GEOS gives as two parts meeting at corners
    s = shape.from_areas([(rings, "evenodd")])
    assert area_of(s).area == pytest.approx(32 - 8)


def test_separate_elements_are_united():
    a = ([square(0, 0, 4)], "nonzero")
    b = ([square(2, 0, 4)], "evenodd")
    s = shape.from_areas([a, b])
    assert len(s.rings) == 1 and area_of(s).area == pytest.approx(24)


def test_a_self_crossing_sub_path_is_filled_by_its_rule():
    # A pentagram: nonzero fills the centre, evenodd leaves it empty.
    t = np.pi / 2 + np.arange(5) * 4 * np.pi / 5
    star = np.c_[np.cos(t), np.sin(t)]
    filled = shape.from_areas([([star], "nonzero")])
    hollow = shape.from_areas([([star], "evenodd")])
    assert area_of(filled).area > area_of(hollow).area > 0
    assert area_of(filled).is_valid and area_of(hollow).is_valid


def test_data_shapes_must_be_valid():
    with pytest.raises(PolygonError, match="valid shape"):
        shape.from_parts([[square(0, 0, 4), square(3, 3, 4, clockwise=True)]])  # hole sticks out
    with pytest.raises(PolygonError, match="part 0 hole 0"):
        shape.from_parts([[square(0, 0, 4), [[1, 1], [2, 2], [1, 2], [2, 1]]]])  # a bow tie


def test_vertices_are_numbered_through_the_rings():
    s = shape.from_parts([[square(0, 0, 10), square(3, 3, 2, clockwise=True)], [square(20, 0, 2)]])
    assert s.locate(0) == (0, 0) and s.locate(5) == (1, 1) and s.locate(8) == (2, 0)
    assert s.vertex_count == 12


# --- matching --------------------------------------------------------------------------

def test_parts_match_by_place_whatever_their_order():
    a = shape.from_parts([[square(0, 0, 2)], [square(10, 0, 2)], [square(20, 0, 4)]])
    b = shape.from_parts([[square(21, 1, 3)], [square(0, 0, 2)], [square(10, 1, 2)]])
    got = {(m.source, m.target) for m in matching.match(a, b)}
    assert got == {(0, 1), (1, 2), (2, 0)}


def test_matching_by_hand_wins_and_binds_holes_with_their_parts():
    a = shape.from_parts([[square(0, 0, 10), square(2, 2, 2, clockwise=True), square(6, 6, 2, clockwise=True)]])
    b = shape.from_parts([[square(0, 0, 10), square(2, 2, 2, clockwise=True), square(6, 6, 2, clockwise=True)]])
    auto = {(m.source, m.target) for m in matching.match(a, b)}
    assert auto == {(0, 0), (1, 1), (2, 2)}
    forced = {(m.source, m.target) for m in matching.match(a, b, [(1, 2)])}
    assert forced == {(0, 0), (1, 2), (2, 1)}
    with pytest.raises(CorrespondenceError, match="a hole can only match a hole"):
        matching.match(a, b, [(0, 1)])
    with pytest.raises(CorrespondenceError, match="one ring only"):
        matching.match(a, b, [(1, 1), (1, 2)])


def test_unmatched_rings_appear_and_vanish():
    a = shape.from_parts([[square(0, 0, 4)], [square(10, 0, 1)]])
    b = shape.from_parts([[square(10, 0, 4)]])
    got = matching.match(a, b)
    assert {(m.source, m.target) for m in got} == {(0, 0), (1, None)}


# --- morphs ----------------------------------------------------------------------------

def frames_of(a, b, count=21, **kw):
    pr = prepare_shape(a, b, **kw)
    return pr, pr.frames(np.linspace(0, 1, count))


def assert_valid(pr, frames):
    bad = [k for k, f in enumerate(frames) if not frame_is_valid(f, pr.layout)]
    assert bad == [], f"invalid frames {bad}"


def test_a_part_that_vanishes_shrinks_to_a_point_and_the_ends_are_exact():
    # "i" into "l": the dot shrinks away.
    i = shape.from_parts([[square(0, 0, 1) * [1, 4]], [circle(0.5, 5.5, 0.6)]])
    l_ = shape.from_parts([[square(0, 0, 1) * [1, 7]]])
    pr, frames = frames_of(i, l_)
    assert len(pr.layout.sizes) == 2
    assert_valid(pr, frames)
    dot = pr.layout.ring(frames[-1], 1)
    assert np.ptp(dot, axis=0).max() == 0  # a point at the end
    np.testing.assert_array_equal(pr.layout.ring(frames[0], 1), i.rings[1])
    sizes = [np.ptp(pr.layout.ring(f, 1), axis=0).max() for f in frames]
    gone = sizes.index(0.0)
    assert 0 < gone < len(frames) - 1  # the stem grows into its place, so it goes early
    assert all(a > b for a, b in zip(sizes[:gone], sizes[1:gone + 1], strict=True))  # shrinking steadily
    back, frames_back = frames_of(l_, i)  # and grows the other way
    assert_valid(back, frames_back)
    np.testing.assert_array_equal(back.layout.ring(frames_back[-1], 1), i.rings[1])


def test_a_hole_that_appears_grows_inside_its_part():
    c = shape.from_parts([[circle(0, 0, 4, 40)]])
    o = shape.from_parts([[circle(0, 0, 4, 40), circle(1.0, 0.5, 2, 30, clockwise=True)]])
    pr, frames = frames_of(c, o)
    assert pr.layout.parents == (0, 0)
    assert_valid(pr, frames)
    hole = [shapely.Polygon(pr.layout.ring(f, 1)) for f in frames[1:]]
    part = [shapely.Polygon(pr.layout.ring(f, 0)) for f in frames[1:]]
    assert all(p.contains(h) for p, h in zip(part, hole, strict=True))
    np.testing.assert_array_equal(frames[-1], pr.ends[1])


def test_mean_value_weights_reproduce_the_point():
    ring = np.array([[0, 0], [4, 0], [4, 3], [2, 1], [0, 3]], float)  # not convex
    point = np.array([1.0, 0.8])
    w = mean_value_weights(point, ring)
    assert w.sum() == pytest.approx(1.0)
    np.testing.assert_allclose(w @ ring, point, atol=1e-12)


def test_a_hole_pushed_through_its_part_is_held_inside_by_the_repair():
    # A notch grows into the square from the right while the hole moves up past it: without
    # the repair the notch runs through the hole; the repair moves the hole, not the outer
    # ring, and only near the crossing.
    outer_a = square(0, 0, 10)
    outer_b = np.array([[0, 0], [10, 0], [10, 4], [2, 4], [2, 6], [10, 6], [10, 10], [0, 10]], float)
    a = shape.from_parts([[outer_a, circle(7, 5, 1, 30, clockwise=True)]])
    b = shape.from_parts([[outer_b, circle(7, 8, 1, 30, clockwise=True)]])
    raw, raw_frames = frames_of(a, b, params=MorphParams(untangle=False, area="free"))
    assert sum(not frame_is_valid(f, raw.layout) for f in raw_frames) >= 5, "the case must cross without repair"
    assert_valid(*frames_of(a, b))  # the default
    pr, frames = frames_of(a, b, params=MorphParams(area="free"))  # the repair alone
    assert_valid(pr, frames)
    assert pr.repair.fallbacks == 0
    # (raw frames made as the repaired ones are: directly, for a pair that folds)
    inner = np.linspace(0, 1, 21)[1:-1]
    for f, g in zip(frames[1:-1], pr.raw_frames(inner, direct=True), strict=True):
        np.testing.assert_array_equal(pr.layout.ring(f, 0), pr.layout.ring(g, 0))


def test_vertex_pairs_bind_rings_and_are_held():
    a = shape.from_parts([[square(0, 0, 2)], [square(10, 0, 2)]])
    b = shape.from_parts([[square(0, 0, 2)], [square(10, 0, 2)]])
    # Source vertex 1 (ring 0) to target vertex 6 (ring 1, vertex 2): crosses the parts over.
    pr = prepare_shape(a, b, [[1, 6]])
    assert {(m.source, m.target) for m in pr.matches} == {(0, 1), (1, 0)}
    k = [m.source for m in pr.matches].index(0)
    ring = pr.rings[k]
    end = pr.layout.ring(pr.ends[1], k)
    frame_vertex = int(np.flatnonzero(ring.source_index == 1)[0])
    np.testing.assert_array_equal(end[frame_vertex], b.rings[1][2])
    with pytest.raises(CorrespondenceError, match="out of range"):
        prepare_shape(a, b, [[0, 8]])


def test_frame_geometry_leaves_out_rings_shrunk_to_a_point():
    layout_frame = np.concatenate([square(0, 0, 4), np.zeros((4, 2)) + 1.0])
    from polymorph_cli.core.geometry import Layout
    g = frame_geometry(layout_frame, Layout((4, 4), (0, 0)))
    assert g.area == pytest.approx(16)


def test_a_slit_written_with_rounding_noise_is_snapped_shut():
    # A square with a zero-width slit cut in from the bottom: its two sides 1e-15 apart, as
    # a file rounding both sides of one line writes them. Rounded again on output the two
    # sides would coincide and the ring would touch itself.
    slit = np.array([[0, 0], [5, 0], [5, 3], [5 + 1e-14, 1e-15], [10, 0], [10, 10], [0, 10]], float)
    assert shapely.Polygon(slit).is_valid and not shapely.Polygon(np.round(slit, 6)).is_valid
    s = shape.from_areas([([slit], "nonzero")])
    geometry_ = area_of(s)
    assert geometry_.is_valid and geometry_.area == pytest.approx(100)
    assert any("snapped" in note for note in s.notes)
    assert all(shapely.Polygon(np.round(r, 6)).is_valid for r in s.rings)


def test_a_small_ring_beside_a_big_one_keeps_its_vertices():
    tiny = np.array([[500.0, 500.0], [500.05, 500.0], [500.0, 500.05]])
    s = shape.from_areas([([square(0, 0, 1000)], "nonzero"), ([tiny + [600, 0]], "nonzero")])
    assert [len(r) for r in s.rings] == [4, 3]


def test_a_figure_eight_fills_both_lobes():
    eight = np.array([[0, 0], [10, 10], [10, 0], [0, 10]], float)
    for rule in ("nonzero", "evenodd"):
        s = shape.from_areas([([eight], rule)])
        assert area_of(s).area == pytest.approx(50)


def test_a_hole_passing_a_bigger_hole_of_its_part_is_never_inside_it():
    a = shape.from_parts([[square(0, 0, 10), square(3, 1, 4, clockwise=True) * [1, 2] - [0, 1],
                           square(1, 4.5, 1, clockwise=True)]])
    b = shape.from_parts([[square(0, 0, 10), square(3, 1, 4, clockwise=True) * [1, 2] - [0, 1],
                           square(8, 4.5, 1, clockwise=True)]])
    pr, frames = frames_of(a, b, 41)
    assert_valid(pr, frames)


def test_island_touching_its_hole_at_a_vertex_is_an_island_either_way():
    outer, lake = square(0, 0, 10), square(2, 2, 6, clockwise=True)
    island = np.array([[2, 5], [5, 3], [6, 5], [5, 7]], float)  # vertex 0 on the lake's shore
    for ring in (island, np.roll(island, 1, axis=0)):
        s = shape.from_parts([[outer, lake], [ring]])
        assert s.container == (-1, 0, 1)


def test_the_small_assignment_is_as_cheap_as_scipys():
    from scipy.optimize import linear_sum_assignment

    rng = np.random.default_rng(1)
    for _ in range(200):
        n, m = (int(x) for x in rng.integers(1, matching.SMALL_ASSIGNMENT + 1, 2))
        cost = rng.uniform(0, 3, (n, m))
        rows, cols = linear_sum_assignment(cost)
        mine = matching._assign_small(cost)
        assert len(mine) == min(n, m) and len({j for _, j in mine}) == len({i for i, _ in mine}) == len(mine)
        assert sum(cost[i, j] for i, j in mine) == pytest.approx(cost[rows, cols].sum(), abs=1e-12)


def test_the_rings_of_a_shape_turn_together():
    """The largest ring's actual turn (its matched features included) is what the others
    are started for: A-to-R's hole turned 24 degrees against its outline, when it was
    started for the outline's start pair's turn instead."""
    from polymorph_cli.core.pipeline import Prepared
    from polymorph_cli.io import inputs
    from tests.conftest import SAMPLES

    loaded = inputs.load((SAMPLES / "A-to-R.json",))
    pr = prepare_shape(loaded.source, loaded.target, loaded.pairs, MorphParams(), names=loaded.names)
    turns = [ring.global_rotation for ring in pr.rings if isinstance(ring, Prepared)]
    assert len(turns) == 2
    assert abs(np.degrees(np.angle(np.exp(1j * (turns[0] - turns[1]))))) < 10.0


def test_a_shapes_repair_has_both_levels_whenever_it_is_asked_for():
    # The second level is probed on the frames as settled: asked for before any frame, the
    # repair settles the rings' lives first, and is the one the frames are made with.
    from polymorph_cli.io import inputs
    from tests.conftest import SAMPLES

    loaded = inputs.load((SAMPLES / "at-to-a.json",))
    pr = prepare_shape(loaded.source, loaded.target, loaded.pairs, MorphParams(), names=loaded.names)
    fix = pr.repair
    assert fix.refined and fix.held and fix.fine is not None and fix.ends[0] > 0.0
    again = prepare_shape(loaded.source, loaded.target, loaded.pairs, MorphParams(), names=loaded.names)
    times = np.linspace(0, 1, 11)
    np.testing.assert_array_equal(pr.frames(times), again.frames(times))
    assert again.repair.fine is not None and pr.repair is fix


def test_a_ring_the_repair_would_leave_outside_closes_over_a_span_of_t():
    """at-to-a's @ is smoothed hard where it folds, and its hole fell outside it: the last
    resort closed the hole in single frames (popping 0.32 of the diagonal). Now the repair's
    blend is probed for that, and the hole closes over a span of t around it instead."""
    from polymorph_cli.core.metrics import frame_crossings
    from polymorph_cli.io import inputs
    from tests.conftest import SAMPLES

    loaded = inputs.load((SAMPLES / "at-to-a.json",))
    pr = prepare_shape(loaded.source, loaded.target, loaded.pairs, MorphParams(), names=loaded.names)
    assert pr.closures != pr._raw_closures  # (the raw frames alone miss it)
    frames = pr.frames(np.linspace(0, 1, 21))
    assert pr.repair.fallbacks == 0
    assert all(frame_is_valid(f, pr.layout) and not len(frame_crossings(f, pr.layout)) for f in frames)
    hole = slice(int(pr.layout.starts[1]), int(pr.layout.starts[1]) + pr.layout.sizes[1])
    second = frames[:-2, hole] - 2 * frames[1:-1, hole] + frames[2:, hole]
    diag = float(np.hypot(*np.ptp(np.concatenate(pr.ends), axis=0)))
    assert np.hypot(second[..., 0], second[..., 1]).max() <= 0.05 * diag
    # Frames near the span still close the hole by the last resort, to its own point (to a
    # point of the @, it jumped 0.29 of the diagonal), but only a speck of it, left just
    # outside the @ at t = 0.26 - 0.31 (measured: at most 1e-4 of the diagonal).
    times = np.linspace(0, 1, 101)
    frames, closed, closed_before = [], [], pr.closed_rings
    for t, frame in zip(times, pr.iter_frames(times), strict=True):
        if pr.closed_rings > closed_before:
            closed.append(t)
        closed_before = pr.closed_rings
        frames.append(frame)
    assert closed
    for t in closed:
        repaired = pr.repair(next(iter(pr.raw_frames(np.array([t])))), float(t))
        assert np.ptp(repaired[hole], axis=0).max() <= 1e-3 * diag
    frames = np.stack(frames)
    second = frames[:-2, hole] - 2 * frames[1:-1, hole] + frames[2:, hole]
    assert np.hypot(second[..., 0], second[..., 1]).max() <= 0.01 * diag


def test_a_closed_ring_opens_with_bounded_bend_and_fully_by_the_ends():
    """Openness over t: 0 in a span, 1 beyond OPEN_EASE of it, its second derivative at most
    4 / OPEN_EASE^2 (the linear rise over one probe interval bent by 1 / step there), and
    back to 1 at t = 0 and 1 even for a span close to them."""
    from polymorph_cli.core.shape_pipeline import OPEN_EASE, _openness

    spans = [(0.05, 0.1), (0.5, 0.5)]
    t = np.linspace(0.0, 1.0, 20001)
    dt = t[1] - t[0]
    s = np.array([_openness(float(v), spans) for v in t])
    assert s[0] == 1.0 and s[-1] == 1.0 and _openness(0.5, spans) == 0.0 and _openness(0.07, spans) == 0.0
    assert _openness(0.5 + OPEN_EASE, spans) == 1.0 and 0.0 < _openness(0.5 - 0.5 * OPEN_EASE, spans) < 1.0
    bend = np.abs(np.diff(s, 2)).max() / dt ** 2
    assert bend <= 1.001 * 4.0 / 0.05 ** 2  # (the span at 0.05 opens towards t = 0 over 0.05)
    far = (t > 0.1 + OPEN_EASE)
    assert np.abs(np.diff(s[far], 2)).max() / dt ** 2 <= 1.001 * 4.0 / OPEN_EASE ** 2


def test_a_ring_without_a_partner_eases_out_of_its_life():
    """It shrank at a steady rate and stopped dead as a point, a kink its size times the
    frame step over its life: i-to-l's dot popped 0.015 of the diagonal."""
    from polymorph_cli.core.metrics import score
    from polymorph_cli.core.shape_pipeline import VANISH_EASE, _shrunk
    from polymorph_cli.io import inputs
    from tests.conftest import SAMPLES

    x = np.linspace(0.0, 1.0, 100001)
    s = np.array([_shrunk(float(v)) for v in x])
    assert s[0] == 1.0 and s[-1] == 0.0 and np.all(np.diff(s) < 0) and _shrunk(1.5) == 0.0
    slope = np.diff(s) / np.diff(x)
    assert abs(slope[-1]) < 1e-3 and np.abs(np.diff(slope)).max() < 1e-3  # no kink anywhere
    assert _shrunk(1.0 - VANISH_EASE) == pytest.approx(VANISH_EASE / (2.0 - VANISH_EASE))

    loaded = inputs.load((SAMPLES / "i-to-l.json",))
    pr = prepare_shape(loaded.source, loaded.target, loaded.pairs, MorphParams(), names=loaded.names)
    times = np.linspace(0, 1, 21)
    frames = pr.frames(times)
    assert len(pr.lifetimes) == 1 and pr.closed_rings == 0
    assert score(times, frames, layout=pr.layout).popping <= 0.005


def test_a_ring_without_a_partner_shrinks_within_itself_where_it_can():
    """It shrank about its centroid (a point inside it for a hole): an L-shaped strip round
    another part's corner then swept over that part at once, lived 0.094 of the morph and
    popped 0.17 of the diagonal (Bootstrap's bookmarks, the back card of images: 0.47 and
    0.57). Now it shrinks about a point of its kernel, so every smaller copy lies in it."""
    from polymorph_cli.core.metrics import score
    from polymorph_cli.core.shape_pipeline import _shrink_centre

    card = np.array([[0, 0], [10, 0], [10, 10], [0, 10]], float)
    strip = np.array([[2, -3], [13, -3], [13, 8], [12, 8], [12, -2], [2, -2]], float)  # round its corner
    centroid = np.array(shapely.Polygon(strip).centroid.coords[0])
    centre = _shrink_centre(strip, centroid)
    assert not np.array_equal(centre, centroid)
    far = _shrink_centre(strip + 1e9, centroid + 1e9)  # (orientation and kernel taken about the anchor)
    assert np.abs(far - 1e9 - centre).max() < 1e-6
    poly = shapely.Polygon(strip)
    for s in (0.9, 0.5, 0.1):
        assert poly.buffer(1e-9).contains(shapely.Polygon(centre + s * (strip - centre)))
        assert not poly.contains(shapely.Polygon(centroid + s * (strip - centroid)))
    # a ring star-shaped about its anchor keeps it bit for bit; one with no kernel (a U) too
    ring = circle(0, 0, 1, 16)
    anchor = np.array([0.1, 0.2])
    assert _shrink_centre(ring, anchor) is anchor
    u = np.array([[0, 0], [5, 0], [5, 5], [4, 5], [4, 1], [1, 1], [1, 5], [0, 5]], float)
    assert _shrink_centre(u, np.array([2.5, 0.5])) is None

    pr = prepare_shape(shape.from_parts([[card], [strip]]), shape.from_parts([[card * 1.1 + 1]]), None,
                       MorphParams())
    times = np.linspace(0, 1, 21)
    frames = pr.frames(times)
    assert pr.lifetimes[0] > 0.5 and pr.closed_rings == 0
    assert all(frame_is_valid(f, pr.layout) for f in frames)
    assert score(times, frames, layout=pr.layout).popping <= 0.02


def test_a_stroke_without_a_partner_retracts_into_itself(monkeypatch):
    """A C bracket round a square has no point to shrink about: its smaller copies swept
    over the square, so it lived 1/16 of the morph and vanished within a frame, popping 0.63
    of the diagonal (Bootstrap's box-arrow-in-left: 0.51). Now both its ends close in along
    the stroke, which stays within itself: it lives nearly all of the morph."""
    from polymorph_cli.core import geometry, shape_pipeline
    from polymorph_cli.core.metrics import score
    from polymorph_cli.core.shape_pipeline import _Grown

    path = shapely.LineString([(9.5, 3), (9.5, 0.5), (0.5, 0.5), (0.5, 9.5), (9.5, 9.5), (9.5, 7)])
    bracket = np.array(path.buffer(0.5, quad_segs=4).exterior.coords)[:-1]  # drawn as icons are
    two = shape.from_parts([[bracket], [square(4, 4, 2)]])
    one = shape.from_parts([[square(4.5, 4, 2)]])
    times = np.linspace(0, 1, 21)

    def made():
        pr = prepare_shape(two, one, ring_pairs=[(1, 0)])
        k = next(k for k, r in enumerate(pr.rings) if isinstance(r, _Grown))
        return pr, k, pr.frames(times)

    pr, k, frames = made()
    assert pr.rings[k].stroke is not None and pr.lifetimes[0] >= 0.5
    assert all(frame_is_valid(f, pr.layout) for f in frames) and pr.closed_rings == 0
    region = shapely.Polygon(bracket).buffer(0.3)  # (a quarter of its width: an end cuts a bend)
    stroke = pr.rings[k].stroke
    assert all(region.covers(shapely.Polygon(stroke.ring(q))) for q in np.linspace(0, 0.99, 50))
    assert np.array_equal(stroke.ring(0.0), bracket)
    assert all(geometry.is_simple(stroke.ring(q)) for q in np.linspace(0, 1, 1001)[1:-1])  # between its checks too
    retracting = score(times, frames, layout=pr.layout).popping
    monkeypatch.setattr(shape_pipeline, "STROKE_WHEN", 0.0)  # never: it shrinks about a point
    pr, k, frames = made()
    assert pr.rings[k].stroke is None and pr.lifetimes[0] <= 1 / 16
    # (The ends slide round the bracket's corners at speed: 0.126 at 21 frames, 0.059 at 41.)
    assert retracting <= 0.15 and score(times, frames, layout=pr.layout).popping >= 0.4


def test_a_ring_without_a_partner_that_the_repair_would_swallow_is_gone_before():
    """Lifetimes were decided on the raw frames alone; a ring the repair's smoothing then
    swallowed was closed by the last resort in single frames (13 of 27 such closures on
    100 Bootstrap pairs remain, between probes). A stand-in repair moves the big square
    over the small one from t = 1/4 on: the small one is gone by then."""
    from polymorph_cli.core.shape_pipeline import _Grown

    two = shape.from_parts([[square(0, 0, 4)], [square(6, 0, 1)]])
    one = shape.from_parts([[square(0, 0, 4)]])
    pr = prepare_shape(two, one, ring_pairs=[(0, 0)])
    grown = [k for k, r in enumerate(pr.rings) if isinstance(r, _Grown)]
    assert len(grown) == 1 and pr._raw_lifetimes == (1.0,)
    big = slice(int(pr.layout.starts[1 - grown[0]]), int(pr.layout.starts[1 - grown[0]]) + 4)

    class Shove:
        crossing_probes = [object()]
        refined = True  # (no second level to make)

        def blend(self, frame, t):
            out = frame.copy()
            out[big] += [5.0 * (t >= 0.25), 0.0]
            return out

        __call__ = unheld = blend

        def check_made(self, frame, *args, **kwargs):
            return frame

    pr.__dict__["_repair"] = Shove()
    assert pr.lifetimes[0] <= 0.25
    frames = pr.frames(np.linspace(0, 1, 21))
    assert pr.closed_rings == 0 and np.isfinite(frames).all()
    assert all(frame_is_valid(f, pr.layout) for f in frames)
    # A matched ring the smoothing would push into a larger ring without a partner: the
    # smaller of two closes, but it stays, and the one that goes anyway goes sooner.
    small = shape.from_parts([[square(6, 0, 1)]])
    pr = prepare_shape(two, small, ring_pairs=[(1, 0)])
    grown = [k for k, r in enumerate(pr.rings) if isinstance(r, _Grown)]
    assert len(grown) == 1 and pr.layout.sizes[grown[0]] == 4
    big = slice(int(pr.layout.starts[grown[0]]), int(pr.layout.starts[grown[0]]) + 4)
    pr.__dict__["_repair"] = Shove()
    assert pr.lifetimes[0] <= 0.25 and pr.closures == {}
    frames = pr.frames(np.linspace(0, 1, 21))
    assert pr.closed_rings == 0 and all(frame_is_valid(f, pr.layout) for f in frames)


def test_a_ring_smoothed_to_a_speck_or_a_needle_is_closed_to_a_point():
    """The repair can smooth a ring down to a millionth of the frame, where round-off
    tangles it (pause-btn into truck-flatbed: a speck at t = 0.5, a needle 3e-7 wide at
    0.65 that crossed once written): such a ring is closed, counted, and the frame valid."""
    two = shape.from_parts([[square(0, 0, 10)], [square(20, 0, 5)]])
    pr = prepare_shape(two, two)
    frame = pr.ends[0].copy()
    bowtie = np.array([[0, 0], [1, 1], [1, 0], [0, 1]], float)  # crosses itself
    start = int(pr.layout.starts[1])
    frame[start:start + 4] = [22, 2] + 1e-9 * bowtie
    assert not frame_is_valid(frame, pr.layout)
    out = pr._contained(frame)
    assert np.ptp(pr.layout.ring(out, 1), axis=0).max() == 0
    assert pr.closed_rings == 1 and frame_is_valid(out, pr.layout)
    np.testing.assert_array_equal(pr.layout.ring(out, 0), pr.layout.ring(frame, 0))
    frame[start:start + 4] = [22, 2] + square(0, 0, 1) * [1e-8, 1]  # a needle, simple
    needle = pr._contained(frame)
    assert np.ptp(pr.layout.ring(needle, 1), axis=0).max() == 0 and pr.closed_rings == 2
    # small rings that are neither stay as they are: a square, a thin rectangle
    for ring in (1e-3 * square(0, 0, 1), square(0, 0, 1) * [1e-3, 1]):
        frame[start:start + 4] = [22, 2] + ring
        assert pr._contained(frame) is frame


# --- parts that may overlap ------------------------------------------------------------

def test_parts_that_swap_places_overlap_on_their_way_without_shrinking():
    """Two parts moved across each other: kept apart, they are repaired into each other's
    way (shrunk, or closed); with parts="overlap" each stays whole and valid, and the
    frame is valid as their union."""
    left_right = shape.from_parts([[square(0, 0, 4)], [circle(9, 2, 2, 32)]])
    right_left = shape.from_parts([[circle(1, 2, 2, 32)], [square(6, 0, 4)]])
    swap = [(0, 1), (1, 0)]  # the square goes right, the circle left: they must cross
    apart, frames_apart = frames_of(left_right, right_left, ring_pairs=swap)
    assert_valid(apart, frames_apart)
    # the circle, the smaller, closes over a span of t and the square stays whole (the
    # repair shrank the square to 0.11 of its area while the circle closed within a frame)
    area = [[shapely.Polygon(apart.layout.ring(f, r)).area for f in frames_apart] for r in range(2)]
    assert min(area[1]) < 0.1 * area[1][0] and min(area[0]) > 0.9 * 16
    overlap, frames = frames_of(left_right, right_left, ring_pairs=swap, params=MorphParams(parts="overlap"))
    assert overlap.layout.overlap and not apart.layout.overlap
    assert_valid(overlap, frames)
    assert overlap.closed_rings == 0 and overlap.repair.fallbacks == 0
    parts = [[shapely.Polygon(overlap.layout.ring(f, r)) for r in range(2)] for f in frames]
    assert all(p.is_valid for row in parts for p in row)
    assert any(a.intersects(b) for a, b in parts[1:-1])  # they do overlap on the way
    square_area = [row[0].area for row in parts]
    assert min(square_area) > 0.9 * 16  # and keep their size
    np.testing.assert_array_equal(frames[0], overlap.ends[0])
    np.testing.assert_array_equal(frames[-1], overlap.ends[1])


def test_overlapping_parts_are_simple_but_a_hole_across_its_part_is_not():
    from polymorph_cli.core import geometry
    from polymorph_cli.core.geometry import Layout

    two = np.concatenate([square(0, 0, 4), square(2, 2, 4)])
    apart, overlap = Layout((4, 4), (0, 1)), Layout((4, 4), (0, 1), overlap=True)
    assert not geometry.is_simple(two, apart) and geometry.is_simple(two, overlap)
    assert len(geometry.crossing_edges(two, layout=apart)) > 0
    assert len(geometry.crossing_edges(two, layout=overlap)) == 0
    holed = np.concatenate([square(0, 0, 4), square(3, 1, 2, clockwise=True)])  # a hole sticking out
    assert not geometry.is_simple(holed, Layout((4, 4), (0, 0), overlap=True))
    assert len(geometry.crossing_edges(holed, layout=Layout((4, 4), (0, 0), overlap=True))) > 0
    assert frame_is_valid(two, overlap) and not frame_is_valid(two, apart)
    # an island goes with the part around its hole: it may not cross the hole, but another
    # part may cross them all
    nested = Layout((4, 4, 4, 4), (0, 0, 1, 3), overlap=True)
    assert nested.part_of.tolist() == [0, 0, 0, 3]
    island_out = np.concatenate([square(0, 0, 10), square(2, 2, 6, clockwise=True), square(6, 3, 3),
                                 square(8, 8, 5)])
    assert not geometry.is_simple(island_out, nested)
    island_in = island_out.copy()
    island_in[8:12] = square(4, 4, 2)
    assert geometry.is_simple(island_in, nested) and frame_is_valid(island_in, nested)


def test_unknown_parts_rule_is_refused():
    from polymorph_cli.errors import InputError

    with pytest.raises(InputError, match="parts"):
        MorphParams(parts="mixed")


def test_a_shape_keeps_copies_of_the_callers_rings():
    # The caller reusing its array after validation got an invalid shape through.
    outer, hole = square(0, 0, 10), square(3, 3, 2)
    s = shape.from_parts([[outer, hole]])
    hole += 100
    assert s.rings[1].max() < 10 and not np.shares_memory(s.rings[0], outer)
    one = shape.single(outer)
    outer *= 2
    assert one.rings[0].max() == 10


@pytest.mark.parametrize("parts", [None, 3, [[]], [[[[0, 0], [1, 1]]]]])
def test_shape_data_that_is_not_parts_of_rings_is_a_polygon_error(parts):
    for lenient in (False, True):
        with pytest.raises(PolygonError):
            shape.from_parts(parts, lenient=lenient)


def test_a_repeated_vertex_in_the_pairs_is_named_in_the_shapes_numbers():
    # (it was named in its ring's own numbers, 0 for the hole's first vertex 4)
    outer = np.array([[0, 0], [10, 0], [10, 10], [0, 10]], float)
    hole = np.array([[3, 3], [3, 5], [5, 5], [5, 3]], float)
    with pytest.raises(CorrespondenceError, match="source vertex 4 appears in more than one pair"):
        prepare_shape(shape.from_parts([[outer, hole]]), shape.from_parts([[outer * 2, hole * 2]]), [[4, 4], [4, 5]])


@pytest.mark.parametrize("params", [MorphParams(method="gg-plain"), MorphParams(untangle=False)])
def test_a_morph_without_the_fold_repair_never_probes_it(params):
    # Settling the rings' lives asked for the repair before asking whether there is one: a
    # 20k gg-plain run probed it for 7 s and used nothing of it.
    from tests.conftest import load_sample

    case = load_sample("spiral-to-comb")
    prepared = prepare_shape(shape.single(case["source"]), shape.single(case["target"]), None, params)
    prepared.frames(np.linspace(0, 1, 5))
    assert "_repair" not in vars(prepared)
    assert prepare_shape(shape.single(case["source"]), shape.single(case["target"])).repair.crossing_probes
