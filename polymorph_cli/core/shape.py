"""Shapes of several rings: parts, each an outer ring with holes, as icon, font and map files
hold them, and their normalisation to a valid set of parts.

A shape's rings are stored part by part, each part's outer ring first and then its holes.
Vertices are numbered through the rings in that order (`Shape.locate`), so vertex pairs
can name any ring; a single ring is the one-part shape.
"""

from __future__ import annotations

import functools
from collections.abc import Sequence
from typing import Any

import numpy as np

from ..errors import PolygonError
from ..records import field, record
from ..types import FloatArray, IntArray
from . import geometry
from .geometry import Layout
from .ring import MAX_COORDINATE, coordinates, make_ring

FILL_RULES = ("nonzero", "evenodd")
#: Consecutive points of a drawn area closer than this (relative to the shape's bounding
#: box diagonal) are one point: files write closing points a rounding step from the first.
MERGE_RELATIVE = 1e-4
#: ... but never more than this fraction of the ring's median edge (a fine ring keeps its
#: vertices).
MERGE_EDGE = 0.05


@record(frozen=True)
class Shape:
    """Rings (each (n, 2), as given: either orientation, a closing repeat allowed), the part
    each belongs to and whether it is a hole; `notes` says what normalisation did."""

    rings: tuple[FloatArray, ...]
    part: tuple[int, ...]
    hole: tuple[bool, ...]
    notes: tuple[str, ...] = field(default=(), compare=False)

    @functools.cached_property
    def container(self) -> tuple[int, ...]:
        """The ring directly around each ring: a hole's outer ring, an island's hole (the
        innermost hole around it), -1 for a part inside no hole."""
        import shapely

        holes = [r for r in range(len(self.rings)) if self.hole[r]]
        out = [self.outer_of(r) if self.hole[r] else -1 for r in range(len(self.rings))]
        outers = [r for r in range(len(self.rings)) if not self.hole[r]]
        if not holes or len(outers) < 2:
            return tuple(out)
        # A point of each part's own area (a vertex may touch the hole around it).
        firsts = np.array([shapely.get_coordinates(shapely.point_on_surface(shapely.Polygon(
            self.rings[r], [self.rings[h] for h in self.holes_of(r)])))[0] for r in outers])
        best = np.full(len(outers), np.inf)
        for h in holes:
            polygon = shapely.Polygon(self.rings[h])
            inside = shapely.contains_xy(polygon, firsts[:, 0], firsts[:, 1])
            inside &= np.array([self.part[r] != self.part[h] for r in outers])
            for i in np.flatnonzero(inside & (polygon.area < best)).tolist():
                best[i] = polygon.area
                out[outers[i]] = h
        return tuple(out)

    def inside(self, container: int) -> list[int]:
        """The rings directly inside ring `container` (-1: the parts inside no hole)."""
        return [r for r, c in enumerate(self.container) if c == container]

    @property
    def parts(self) -> int:
        return max(self.part) + 1

    @functools.cached_property
    def offsets(self) -> IntArray:
        """First vertex number of each ring."""
        return np.concatenate([[0], np.cumsum([len(r) for r in self.rings])]).astype(np.int64)

    @property
    def vertex_count(self) -> int:
        return int(self.offsets[-1])

    def locate(self, vertex: int) -> tuple[int, int]:
        """(ring, index in that ring) of vertex number `vertex`."""
        ring = int(np.searchsorted(self.offsets, vertex, side="right") - 1)
        return ring, int(vertex - self.offsets[ring])

    def outer_of(self, ring: int) -> int:
        """The outer ring of `ring`'s part."""
        return self.part.index(self.part[ring])

    def holes_of(self, outer: int) -> list[int]:
        return [r for r in range(len(self.rings)) if self.part[r] == self.part[outer] and self.hole[r]]

    def describe_ring(self, ring: int) -> str:
        kind = f"hole {self.holes_of(self.outer_of(ring)).index(ring)} of part" if self.hole[ring] else "part"
        first = int(self.offsets[ring])
        return (f"ring {ring} ({kind} {self.part[ring]}, {len(self.rings[ring])} vertices, "
                f"numbers {first}-{first + len(self.rings[ring]) - 1})")


def single(vertices: object, name: str = "polygon") -> Shape:
    """The one-ring shape, validated (PolygonError naming `name`)."""
    try:  # converted once (a list of 200k pairs takes 35 ms)
        vertices = np.asarray(vertices, dtype=np.float64)
    except (TypeError, ValueError, OverflowError):
        pass  # make_ring says what is wrong
    make_ring(vertices, name)
    return Shape((np.array(vertices, dtype=np.float64),), (0,), (False,))  # (a copy: the caller's may change)


def from_parts(parts: Sequence[Sequence[object]], name: str = "shape", lenient: bool = False) -> Shape:
    """A shape given as data (JSON, GeoJSON): parts, each [outer ring, hole, ...]. Rings
    are kept exactly as given, and must form a valid shape: every ring simple, holes inside
    their part, no two rings crossing (PolygonError naming the first problem). `lenient`:
    instead of that error, the area each part's outer ring encloses less its holes, all
    parts together (files in the wild break the rules), said in the shape's notes."""
    try:
        parts = [list(rings_of_part) for rings_of_part in parts]
    except TypeError:
        raise PolygonError(f"{name}: a shape is a list of parts, each a list of rings") from None
    if lenient:
        try:
            return from_parts(parts, name)
        except PolygonError as exc:
            if not parts or not all(parts):
                raise
            # Only the geometry is mended: values no shape may have are refused as they are.
            for p, rings_of_part in enumerate(parts):
                for h, ring in enumerate(rings_of_part):
                    coordinates(ring, _ring_name(name, p, h))
            import shapely

            def area(ring: object) -> Any:
                return shapely.make_valid(shapely.Polygon(np.asarray(ring, dtype=np.float64)))

            try:
                region = shapely.unary_union([shapely.difference(area(part[0]), shapely.unary_union([area(h) for h in part[1:]]))
                                              for part in parts])
            except (ValueError, shapely.errors.GEOSException):  # a ring of two points: no area to take
                raise exc from None
            shape = from_geometry(region, name)
            return Shape(shape.rings, shape.part, shape.hole,
                         (f"{exc}; taking each part's area less its holes instead",))
    import shapely

    if len(parts) == 0:
        raise PolygonError(f"{name}: no rings")
    rings, part, hole = [], [], []
    polygons = []
    for p, rings_of_part in enumerate(parts):
        if len(rings_of_part) == 0:
            raise PolygonError(f"{name}: part {p} has no rings")
        checked = []
        for h, ring in enumerate(rings_of_part):
            checked.append(make_ring(ring, _ring_name(name, p, h)).points)
            rings.append(np.array(ring, dtype=np.float64))  # (a copy: the caller's may change)
            part.append(p)
            hole.append(h > 0)
        polygons.append(shapely.Polygon(checked[0], checked[1:]))
    if len(rings) > 1:
        geometry_ = shapely.MultiPolygon(polygons) if len(polygons) > 1 else polygons[0]
        if not shapely.is_valid(geometry_):
            reason = shapely.is_valid_reason(geometry_)
            raise PolygonError(f"{name}: rings do not form a valid shape: {reason}")
    return Shape(tuple(rings), tuple(part), tuple(hole))


def _ring_name(name: str, part: int, index: int) -> str:
    """How errors name ring `index` of part `part` (0: its outer ring, then its holes)."""
    return f"{name}: part {part}" + (f" hole {index - 1}" if index else "")


def from_areas(areas: Sequence[tuple[Sequence[FloatArray], str]], name: str = "shape") -> Shape:
    """The area a renderer fills: every (sub-paths, fill rule) area filled by its rule, the
    union of all of them, as valid parts with holes.

    Sub-paths are closed implicitly; consecutive points closer than the merge tolerance
    are merged. Where no two rings meet, the rings are kept as given (their nesting and the
    fill rules decide which bound the area, and which of those are holes); otherwise the
    area is rebuilt from the faces of the arrangement (GEOS).
    """
    for _, rule in areas:
        if rule not in FILL_RULES:
            raise PolygonError(f"{name}: unknown fill rule {rule!r}; choose one of {', '.join(FILL_RULES)}")
    pts = [np.asarray(r, dtype=np.float64) for rs, _ in areas for r in rs]
    if not pts:
        raise PolygonError(f"{name}: no rings")
    everything = np.concatenate(pts)
    if not np.isfinite(everything).all():
        raise PolygonError(f"{name}: a coordinate is not finite")
    if np.abs(everything).max() > MAX_COORDINATE:
        raise PolygonError(f"{name}: a coordinate is beyond ±{MAX_COORDINATE:g}; scale the shape down")
    diagonal = geometry.diameter_bound(everything)
    notes: list[str] = []
    rings: list[FloatArray] = []
    owner: list[int] = []
    merged = tiny = 0
    for a, (subpaths, _) in enumerate(areas):
        for ring in subpaths:
            kept = _merge_close(np.asarray(ring, dtype=np.float64), diagonal)
            merged += len(ring) - len(kept)
            if _encloses(kept, diagonal):
                rings.append(kept)
                owner.append(a)
            elif len(kept) >= 3 and _encloses(kept, geometry.diameter_bound(kept)):
                tiny += 1  # an area of its own, but none at the shape's scale
    if tiny:
        notes.append(f"{name}: left out {tiny} sub-path{'s' if tiny != 1 else ''} too small to bound any area "
                     f"at the shape's size (under 1e-12 of its diagonal squared)")
    if merged:
        notes.append(f"{name}: merged {merged} point{'s' if merged != 1 else ''} closer than "
                     f"{MERGE_RELATIVE:g} of the shape's size to their neighbour")
    if not rings:
        raise PolygonError(f"{name}: no area: every sub-path has fewer than 3 distinct points or no area")
    snapped = _snap_close(rings, [_merge_tolerance(r, diagonal) for r in rings])
    kept_rings = [(_merge_close(r, 0.0), o) for r, o in zip(rings, owner, strict=True)]
    kept_rings = [(r, o) for r, o in kept_rings if _encloses(r, diagonal)]
    if not kept_rings:
        raise PolygonError(f"{name}: no area: every sub-path has fewer than 3 distinct points or no area")
    rings, owner = [r for r, _ in kept_rings], [o for _, o in kept_rings]
    if snapped:
        notes.append(f"{name}: snapped {snapped} point{'s' if snapped != 1 else ''} onto others of the shape "
                     f"closer than {MERGE_RELATIVE:g} of its size (slits and touching rings)")
    rules = [rule for _, rule in areas]
    shape = _nested(rings, owner, rules)
    if shape is None:
        notes.append(f"{name}: sub-paths cross or touch; the filled area was rebuilt from its faces")
        shape = _rebuilt(rings, owner, rules, name)
    return Shape(shape.rings, shape.part, shape.hole, tuple(notes))


def _merge_close(ring: FloatArray, diagonal: float) -> FloatArray:
    """The ring without points within the merge tolerance of the point kept before them
    (the closing point counts as a neighbour of the first)."""
    if len(ring) >= 2 and np.array_equal(ring[0], ring[-1]):
        ring = ring[:-1]
    if len(ring) < 2:
        return ring
    edges = geometry.edge_lengths(ring)
    tol = min(MERGE_RELATIVE * diagonal, MERGE_EDGE * float(geometry.median(edges)))
    keep = [0]
    for k in range(1, len(ring)):
        if np.hypot(*(ring[k] - ring[keep[-1]])) > tol:
            keep.append(k)
    while len(keep) > 1 and np.hypot(*(ring[keep[-1]] - ring[0])) <= tol:
        keep.pop()
    return ring[keep]


def _encloses(ring: FloatArray, diagonal: float) -> bool:
    """Whether a drawn ring bounds any area (a figure eight has zero net signed area but
    fills both lobes)."""
    import shapely

    if len(ring) < 3:
        return False
    if abs(geometry.signed_area(ring - ring.mean(axis=0))) > 1e-12 * diagonal**2:
        return True
    return float(shapely.area(shapely.make_valid(shapely.Polygon(ring)))) > 1e-12 * diagonal**2


def _merge_tolerance(ring: FloatArray, diagonal: float) -> float:
    return min(MERGE_RELATIVE * diagonal, MERGE_EDGE * float(geometry.median(geometry.edge_lengths(ring))))


def _snap_close(rings: list[FloatArray], tolerances: list[float]) -> int:
    """Vertices of different places in the outline (other rings, or far along the same
    ring) closer than both their rings' merge tolerances are moved, in place, onto the
    first of them: a zero-width slit written with rounding noise either side becomes a
    touch, which the face rebuild removes. Returns how many vertices moved."""
    import shapely

    points = np.concatenate(rings)
    tol = np.repeat(tolerances, [len(r) for r in rings])
    tree = shapely.STRtree(shapely.points(points))
    i, j = tree.query(shapely.points(points), predicate="dwithin", distance=float(tol.max()))
    close = np.hypot(*(points[i] - points[j]).T) <= np.minimum(tol[i], tol[j])
    keep = (i < j) & close & np.any(points[i] != points[j], axis=1)
    if not keep.any():
        return 0
    # Consecutive neighbours within tol were merged already; what is left is far apart
    # along the outline. Every vertex goes to the smallest index it is close to, through
    # chains of close vertices.
    target = np.arange(len(points))
    np.minimum.at(target, j[keep], i[keep])
    while not np.array_equal(target[target], target):
        target = target[target]
    moved = int(np.count_nonzero(np.any(points[target] != points, axis=1)))
    points = points[target]
    start = 0
    for k, ring in enumerate(rings):
        rings[k] = points[start:start + len(ring)]
        start += len(ring)
    return moved


def _filled(winding: IntArray, rule: str) -> np.ndarray:
    return (winding % 2 == 1) if rule == "evenodd" else (winding != 0)


def _nested(rings: list[FloatArray], owner: list[int], rules: list[str]) -> Shape | None:
    """The shape if no two rings meet (None otherwise): ring i bounds the area where the
    regions just inside and just outside it differ in being filled."""
    import shapely

    closed = [shapely.linestrings(np.concatenate([r, r[:1]])) for r in rings]
    if not shapely.is_simple(shapely.multilinestrings(closed)):
        return None
    count = len(rings)
    sign = np.array([1 if geometry.signed_area(r - r.mean(axis=0)) > 0 else -1 for r in rings])
    firsts = np.array([r[0] for r in rings])
    # inside[i, j]: ring i lies inside ring j (boundaries are disjoint, so one vertex tells).
    inside = np.zeros((count, count), dtype=bool)
    for j, ring in enumerate(rings):
        inside[:, j] = shapely.contains_xy(shapely.Polygon(ring), firsts[:, 0], firsts[:, 1])
    np.fill_diagonal(inside, False)
    areas = np.arange(len(rules))
    owners = np.array(owner)
    # winding[i, a]: winding number of area a just outside ring i.
    signed_owner = sign[:, None] * (owners[:, None] == areas[None, :])  # (rings, areas)
    outside_winding = inside.astype(np.int64) @ signed_owner
    inside_winding = outside_winding + signed_owner
    fill_in = np.zeros(count, dtype=bool)
    fill_out = np.zeros(count, dtype=bool)
    for a, rule in enumerate(rules):
        fill_in |= _filled(inside_winding[:, a], rule)
        fill_out |= _filled(outside_winding[:, a], rule)
    bounding = np.flatnonzero(fill_in != fill_out)
    outers = [int(i) for i in bounding if fill_in[i]]
    depth = inside.sum(axis=1)
    out_rings, part, hole = [], [], []
    for p, o in enumerate(outers):
        out_rings.append(rings[o])
        part.append(p)
        hole.append(False)
        for h in bounding.tolist():
            if fill_in[h] or not inside[h, o]:
                continue
            # The hole's own part is the innermost bounding outer ring around it.
            around = [k for k in outers if inside[h, k]]
            if max(around, key=lambda k: depth[k]) == o:
                out_rings.append(rings[h])
                part.append(p)
                hole.append(True)
    return Shape(tuple(out_rings), tuple(part), tuple(hole))


def winding_numbers(points: FloatArray, ring: FloatArray) -> IntArray:
    """(P,) winding number of the closed ring around each point (points on it: either side)."""
    a = ring[None, :, :]
    b = geometry.roll(ring, -1, axis=0)[None, :, :]
    x, y = points[:, None, 0], points[:, None, 1]
    cross = (b[..., 0] - a[..., 0]) * (y - a[..., 1]) - (x - a[..., 0]) * (b[..., 1] - a[..., 1])
    up = (a[..., 1] <= y) & (b[..., 1] > y) & (cross > 0)
    down = (a[..., 1] > y) & (b[..., 1] <= y) & (cross < 0)
    return (up.sum(axis=1) - down.sum(axis=1)).astype(np.int64)


def _rebuilt(rings: list[FloatArray], owner: list[int], rules: list[str], name: str) -> Shape:
    """The filled area from the faces of the noded arrangement of every ring: a face is
    filled when some area's rule fills a point inside it."""
    import shapely

    lines = shapely.unary_union([shapely.linestrings(np.concatenate([r, r[:1]])) for r in rings])
    faces = list(shapely.get_parts(shapely.polygonize(shapely.get_parts(lines))))
    if not faces:
        raise PolygonError(f"{name}: no area")
    probes = np.array([shapely.get_coordinates(shapely.point_on_surface(f))[0] for f in faces])
    filled = np.zeros(len(faces), dtype=bool)
    for a, rule in enumerate(rules):
        winding = sum((winding_numbers(probes, r) for r, o in zip(rings, owner, strict=True) if o == a),
                      np.zeros(len(faces), dtype=np.int64))
        filled |= _filled(winding, rule)
    return from_geometry(shapely.unary_union([f for f, keep in zip(faces, filled, strict=True) if keep]), name)


def from_geometry(area: Any, name: str = "shape") -> Shape:
    """The shape of a shapely (Multi)Polygon area (its polygons' rings, GEOS's order)."""
    import shapely

    polygons = [g for g in shapely.get_parts(area) if isinstance(g, shapely.Polygon) and g.area > 0]
    if not polygons:
        raise PolygonError(f"{name}: the fill rule leaves no area")
    out_rings, part, hole = [], [], []
    for p, polygon in enumerate(polygons):
        for h, ring in enumerate([polygon.exterior, *polygon.interiors]):
            coords = np.asarray(ring.coords)[:-1]
            out_rings.append(coords)
            part.append(p)
            hole.append(h > 0)
    return Shape(tuple(out_rings), tuple(part), tuple(hole))


def frame_geometry(frame: FloatArray, layout: Layout):
    """The frame as a shapely (Multi)Polygon: each outer ring with its holes; rings shrunk
    to a point (where a ring appears or vanishes) are left out. Parts that may overlap
    (`layout.overlap`) are united where all are valid."""
    import shapely

    rings = [layout.ring(frame, r) for r in range(len(layout.sizes))]
    real = (~geometry.point_rings(frame, layout)).tolist()
    polygons = []
    for r, ring in enumerate(rings):
        if not layout.holes[r] and real[r]:
            holes = [rings[h] for h in layout.children[r] if layout.holes[h] and real[h]]
            polygons.append(shapely.Polygon(ring, holes))
    if layout.overlap and len(polygons) > 1 and bool(np.all(shapely.is_valid(polygons))):
        return shapely.union_all(polygons)
    return shapely.MultiPolygon(polygons) if len(polygons) != 1 else polygons[0]


def frame_is_valid(frame: FloatArray, layout: Layout) -> bool:
    """Whether the frame is a valid shape: no ring crosses itself or another, holes lie in
    their part, parts do not overlap (GEOS `is_valid`); with `layout.overlap`, each part
    (with its holes) is valid and parts may overlap."""
    import shapely

    return bool(shapely.is_valid(frame_geometry(frame, layout)))
