"""Turning raw vertex lists into validated counter-clockwise rings with index maps."""

from __future__ import annotations

import numpy as np

from ..errors import PolygonError
from ..records import record
from ..types import FloatArray, IntArray
from . import geometry

#: Largest coordinate magnitude accepted: the stages form products of up to three
#: coordinates (centroids, areas), which must stay finite.
MAX_COORDINATE = 1e100
#: Smallest bounding-box extent accepted: products of four lengths (correlations) must
#: stay clear of underflow.
MIN_EXTENT = 1e-70


@record(frozen=True, eq=False)
class Ring:
    """A validated simple polygon, oriented counter-clockwise.

    points:
        (n, 2) distinct consecutive vertices, counter-clockwise.
    input_index:
        (n,) index in the input list of each vertex of `points`.
    from_input:
        (n_input,) index in `points` of each input vertex (a run of repeated vertices maps
        to its first vertex).
    reversed:
        True if the input was clockwise and was reversed.
    """

    points: FloatArray
    input_index: IntArray
    from_input: IntArray
    reversed: bool

    @property
    def n(self) -> int:
        return len(self.points)

    def input_position(self, vertex: IntArray, fraction: FloatArray) -> FloatArray:
        """Input positions (see geometry.at_positions) of the points `fraction` of the way
        along the ring's edges from `vertex` to the next: a whole input index for a vertex."""
        n_input = len(self.from_input)
        start = self.input_index[vertex].astype(np.float64)
        inside = fraction > 0
        if not inside.any():
            return start
        # Where each vertex's run of input copies begins, going round the input: vertex 0's
        # at its trailing copies if the input repeats it at the end, else one past the end.
        others = self.input_index[1:]
        trailing = np.flatnonzero((self.from_input == 0) & (np.arange(n_input) > (others.max() if len(others) else 0)))
        begins = self.input_index.copy()
        begins[0] = trailing[0] if len(trailing) else n_input
        v, lam = vertex[inside], fraction[inside]
        # The input edge ends where the later of the two runs (in input order) begins.
        if self.reversed:
            pos = (begins[v] - 1) % n_input + (1.0 - lam)
        else:
            pos = (begins[(v + 1) % self.n] - 1) % n_input + lam
        start[inside] = pos
        return start


def coordinates(vertices: object, name: str = "polygon") -> FloatArray:
    """An (n, 2) vertex list as floats, or PolygonError naming `name` if it is not one, has
    a non-finite coordinate or one beyond MAX_COORDINATE (make_ring's tests of the values
    alone, before any of the geometry)."""
    if np.any(getattr(vertices, "mask", False)):  # a masked array's hidden values are no vertices
        raise PolygonError(f"{name}: vertices must not be masked")
    try:
        # numpy would drop the imaginary parts of complex coordinates
        if np.iscomplexobj(vertices):  # type: ignore[arg-type]
            raise TypeError
        p = np.array(vertices, dtype=np.float64)
    except (TypeError, ValueError):
        raise PolygonError(f"{name}: vertices must be a list of [x, y] number pairs") from None
    except OverflowError:  # an integer too large for a float
        raise PolygonError(
            f"{name}: a coordinate is beyond ±{MAX_COORDINATE:g}; scale the polygon down"
        ) from None
    if p.ndim != 2 or p.shape[1] != 2:
        raise PolygonError(f"{name}: vertices must be a list of [x, y] number pairs")
    if not np.all(np.isfinite(p)):
        bad = int(np.flatnonzero(~np.all(np.isfinite(p), axis=1))[0])
        # (a number written past the float range, 1e400 say, reads as infinite)
        raise PolygonError(f"{name}: vertex {bad} has a non-finite coordinate (NaN, or infinite or past"
                           f" ±1.8e308)")
    if p.size and np.abs(p).max() > MAX_COORDINATE:
        bad = int(np.flatnonzero(np.abs(p).max(axis=1) > MAX_COORDINATE)[0])
        raise PolygonError(
            f"{name}: vertex {bad} has a coordinate beyond ±{MAX_COORDINATE:g}; scale the polygon down"
        )
    return p


def make_ring(vertices: object, name: str = "polygon") -> Ring:
    """Validate an (n, 2) vertex list and orient it counter-clockwise.

    Consecutive repeated vertices are merged, and a last vertex equal to the first (a
    closing repeat) is vertex 0: its input index maps there, as an interior repeat's does.
    Raises PolygonError naming `name` for non-finite values, coordinates beyond
    MAX_COORDINATE, an extent below MIN_EXTENT, fewer than three distinct vertices, zero
    area or self-intersection.
    """
    p = coordinates(vertices, name)
    n_input = len(p)
    if n_input == 0:
        raise PolygonError(f"{name}: no vertices")
    keep = np.ones(n_input, dtype=bool)
    keep[1:] = np.any(p[1:] != p[:-1], axis=1)
    input_index = np.flatnonzero(keep)
    # The wrap-around: trailing copies of vertex 0 belong to vertex 0's run.
    while len(input_index) > 1 and np.array_equal(p[input_index[-1]], p[0]):
        input_index = input_index[:-1]
    from_input = np.searchsorted(input_index, np.arange(n_input), side="right") - 1
    from_input[np.all(p == p[0], axis=1) & (np.arange(n_input) >= input_index[-1])] = 0
    pts = p[input_index]
    if len(pts) < 3:
        raise PolygonError(f"{name}: needs at least 3 distinct vertices, got {len(pts)}")
    extent = float(np.ptp(pts, axis=0).max())
    if extent < MIN_EXTENT:
        raise PolygonError(
            f"{name}: polygon is {extent:.3g} across, below {MIN_EXTENT:g}; scale the polygon up"
        )
    turn = geometry.orientation(pts)
    crossing = np.zeros((0, 2), dtype=np.int64) if geometry.is_simple(pts) else geometry.crossing_edges(pts, limit=1)
    # Zero area: all on a line, or lobes that cancel (a symmetric bow-tie), which crosses.
    if turn == 0 and (not len(crossing) or np.linalg.matrix_rank(pts - pts.mean(axis=0), tol=1e-12 * extent) < 2):
        raise PolygonError(f"{name}: polygon has zero area (or is thinner than 1e-12 of its size)")
    if len(crossing):
        i, j = (int(k) for k in crossing[0])
        m = len(pts)

        def edge(k: int) -> str:
            return f"{int(input_index[k])}-{int(input_index[(k + 1) % m])}"

        raise PolygonError(
            f"{name}: polygon is not simple: edge {edge(i)} meets edge {edge(j)} "
            "(edges named by their input vertex indices)"
        )
    reverse = turn < 0
    if reverse:
        order = (-np.arange(len(pts))) % len(pts)  # keeps vertex 0 first
        pts = pts[order]
        input_index = input_index[order]
        from_input = (-from_input) % len(pts)
    return Ring(points=pts, input_index=input_index, from_input=from_input, reversed=reverse)
