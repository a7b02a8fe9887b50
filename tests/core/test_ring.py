import numpy as np
import pytest

from polymorph_cli.core.ring import make_ring
from polymorph_cli.errors import PolygonError

SQUARE = [[0, 0], [1, 0], [1, 1], [0, 1]]


def test_closing_vertex_and_repeats_are_dropped_with_index_maps():
    ring = make_ring([[0, 0], [1, 0], [1, 0], [1, 1], [0, 1], [0, 0]])
    assert ring.n == 4
    assert ring.input_index.tolist() == [0, 1, 3, 4]
    assert ring.from_input.tolist() == [0, 1, 1, 2, 3]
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
