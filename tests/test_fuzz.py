"""Property tests on awkward polygons (a short, deterministic run; bench/fuzz.py runs
long): only PolymorphError escapes, frames are finite, the ends are the input points
exactly, pairs are held. Simplicity of the frames is not asserted yet."""

import numpy as np
import pytest
from hypothesis import HealthCheck, event, given, settings
from hypothesis import strategies as st

from polymorph_cli import prepare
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
