import numpy as np
import pytest

from polymorph_cli.core.ring import make_ring
from polymorph_cli.errors import PolygonError

SQUARE = [[0, 0], [1, 0], [1, 1], [0, 1]]


def test_closing_vertex_and_repeats_are_dropped_with_index_maps():
    ring = make_ring([[0, 0], [1, 0], [1, 0], [1, 1], [0, 1], [0, 0]])
    assert ring.n == 4
    assert ring.input_index.tolist() == [0, 1, 3, 4]
    assert ring.from_input.tolist() == [0, 1, 1, 2, 3, 0]  # the closing repeat is vertex 0, as a pair names it
    assert not ring.reversed


def test_clockwise_input_is_reversed_keeping_vertex_zero():
    ring = make_ring(SQUARE[::-1])
    assert ring.reversed
    assert ring.input_index.tolist() == [0, 3, 2, 1]
    assert ring.points[ring.from_input].tolist() == np.array(SQUARE[::-1], float).tolist()


@pytest.mark.parametrize(
    "vertices, message",
    [
        ([[0, 0], [1, 0], [float("nan"), 1]], "vertex 2 has a non-finite coordinate"),
        ([[0, 0], [1, 0], [0, 0]], "at least 3 distinct vertices"),
        ([[0, 0], [1, 0], [2, 0]], "zero area"),
        ([[0, 0], [2, 2], [2, 0], [0, 1]], "edge 0-1 meets edge 2-3"),
        ([[0, 0], [1]], "list of [x, y]"),
    ],
)
def test_bad_polygons_are_named(vertices, message):
    with pytest.raises(PolygonError, match="^shape: .*" + message.replace("[", r"\[").replace("]", r"\]")):
        make_ring(vertices, "shape")


# Found by bench/fuzz.py: a sliver 1e-13 across, 1e5 of its size from the origin, where the
# uncentred shoelace sum is rounding noise (it said zero area one way round).
FAR_SLIVER = [[-2.3502806320544997e-08, 3.771142189711842e-09],
              [-2.3502868553349852e-08, 3.770979874339751e-09],
              [-2.3502791761616042e-08, 3.771180162885153e-09]]


def test_a_far_sliver_has_one_orientation_whichever_way_round():
    forward, backward = make_ring(FAR_SLIVER), make_ring(FAR_SLIVER[::-1])
    assert forward.reversed != backward.reversed


@pytest.mark.parametrize(
    "vertices, message",
    [
        ([[0, 0], [1e101, 0], [0, 1]], "vertex 1 has a coordinate beyond"),
        ([[0, 0], [10**400, 0], [0, 1]], "a coordinate is beyond"),
        ([[0, 0], [1e-80, 0], [0, 1e-80]], "polygon is 1e-80 across, below 1e-70"),
    ],
)
def test_numeric_extremes_are_refused(vertices, message):
    with pytest.raises(PolygonError, match="^shape: " + message):
        make_ring(vertices, "shape")
