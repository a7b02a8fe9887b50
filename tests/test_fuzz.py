"""Property tests on awkward polygons (a short, deterministic run; bench/fuzz.py runs
long): only PolymorphError escapes, frames are finite, the ends are the input points
exactly, pairs are held, and every frame is simple (GEOS) unless the fold repair reports it
could not untangle it."""

import json
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, event, given, reject, settings
from hypothesis import strategies as st

from polymorph_cli import prepare
from polymorph_cli.errors import PolygonError
from tests.strategies import check_morph, pairs_for, polygons, same_orientation

# A numpy warning would be a stray line on a user's stderr.
pytestmark = pytest.mark.filterwarnings("error::RuntimeWarning")

SHORT = settings(max_examples=60, deadline=None, derandomize=True,
                 suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large])


@SHORT
@given(polygons(max_vertices=40), polygons(max_vertices=40))
def test_automatic_correspondence(a, b):
    event(f"{a.kind} -> {b.kind}: {check_morph(a.vertices, b.vertices, None).split(':')[0]}")


@SHORT
@given(polygons(max_vertices=40), polygons(max_vertices=40), st.data())
def test_with_pairs(a, b, data):
    target = same_orientation(a.vertices, b.vertices)
    pairs = data.draw(pairs_for(len(a.vertices), len(target)))
    event(f"{len(pairs or [])} pairs: {check_morph(a.vertices, target, pairs).split(':')[0]}")


@settings(max_examples=25, deadline=None, derandomize=True)
@given(polygons(max_vertices=30))
def test_a_polygon_into_itself_stands_still(a):
    result = check_morph(a.vertices, a.vertices.copy(), [[0, 0]])
    event(result.split(":")[0])
    if result == "ok":
        frames = prepare(a.vertices, a.vertices.copy(), [[0, 0]]).frames(np.linspace(0, 1, 5))
        size = np.ptp(a.vertices, axis=0).max()
        assert np.abs(frames - frames[0]).max() <= 1e-9 * size


@st.composite
def shapes(draw: st.DrawFn):
    """1-3 star-shaped parts side by side, each with 0-2 star-shaped holes, some with an
    island in a hole: a valid core Shape."""
    from polymorph_cli.core import shape as shapes_mod

    seed = draw(st.integers(0, 2**32 - 1))
    rng = np.random.default_rng(seed)
    parts = []
    for p in range(draw(st.integers(1, 3))):
        def star(n, radius, centre, clockwise):
            angles = 2 * np.pi * (np.arange(n) + rng.uniform(0.1, 0.9, n)) / n
            radii = radius * (1.0 + 0.25 * rng.uniform(-1, 1, n))
            ring = np.c_[centre[0] + radii * np.cos(angles), centre[1] + radii * np.sin(angles)]
            return ring[::-1] if clockwise else ring

        centre = (3.0 * p, rng.uniform(-0.3, 0.3))
        holes = draw(st.integers(0, 2))
        rings = [star(int(rng.integers(5, 25)), 1.0, centre, False)]
        for h in range(holes):
            offset = (0.0, 0.0) if holes == 1 else ((-1) ** h * 0.38, 0.0)
            rings.append(star(int(rng.integers(4, 12)), 0.2 if holes == 2 else 0.35,
                              (centre[0] + offset[0], centre[1] + offset[1]), True))
        parts.append(rings)
        if holes == 1 and draw(st.booleans()):
            parts.append([star(int(rng.integers(4, 10)), 0.12, centre, False)])  # an island
    try:
        return shapes_mod.from_parts(parts)
    except PolygonError:  # two holes' jagged stars can meet: not a shape to morph
        reject()


@pytest.mark.parametrize("parts", ["apart", "overlap"])
@settings(max_examples=20, deadline=None, derandomize=True,
          suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large])
@given(shapes(), shapes())
def test_shapes_morph_through_valid_frames(parts, a, b):
    from polymorph_cli import MorphParams
    from polymorph_cli.core.shape import frame_is_valid
    from polymorph_cli.core.shape_pipeline import prepare_shape

    prepared = prepare_shape(a, b, params=MorphParams(parts=parts))
    frames = prepared.frames(np.linspace(0, 1, 9))
    assert np.isfinite(frames).all()
    assert [k for k, f in enumerate(frames) if not frame_is_valid(f, prepared.layout)] == []
    np.testing.assert_array_equal(frames[0], prepared.ends[0])
    np.testing.assert_array_equal(frames[-1], prepared.ends[1])
    event(f"{len(a.rings)} -> {len(b.rings)} rings")


def test_a_needle_smoothed_to_a_sliver_never_crosses_silently():
    # Found by bench/fuzz.py: a 7-vertex needle 1e-15 across into one 1e-22 across, with
    # pairs. The repair smoothed the frames to slivers that GEOS called simple, and the area
    # schedule scaled them up into crossings that nothing reported.
    source = np.array([[0.0, 0.0], [9.99999995e-16, 9.999999983333335e-20],
                       [9.999504950000826e-16, 4.950999975248334e-16], [3.1780469614305824e-14, 5.031780494720241e-16],
                       [9.999494950000843e-16, 5.050999974748334e-16], [9.998999950001668e-16, 1.0000999949998334e-15],
                       [-9.999999983333335e-20, 9.99999995e-16]])
    target = np.array([[3.1131114793094097e-22, -9.503080390978072e-22], [-6.389968911668663e-22, -1.2616191870287483e-21],
                       [-7.9309590939268205e-22, -7.912167076753336e-22], [-4.862258850561515e-20, -1.645440551876408e-20],
                       [-7.962090208719915e-22, -7.817136272843556e-22], [-9.503080390978072e-22, -3.1131114793094097e-22],
                       [0.0, 0.0]])
    for frames in (7, 21):
        outcome = check_morph(source, same_orientation(source, target), [[2, 2], [5, 5], [6, 6]], frames=frames)
        assert outcome == "ok" or outcome.startswith("CrossingReported")


def test_frames_the_repair_turns_inside_out_are_reported():
    # Found by bench/fuzz.py: a 91-vertex star 4e-6 across into a 7-vertex needle, with
    # pairs. The raw frames fold with the reversed loop the larger; the repair smoothed them
    # into simple rings running clockwise between two anticlockwise ends, and nothing said so.
    case = json.loads((Path(__file__).parent / "cases" / "star-into-needle-inside-out.json").read_text())
    source, target = np.array(case["source"]), np.array(case["target"])
    assert check_morph(source, target, case["correspondence"]).startswith("CrossingReported")
