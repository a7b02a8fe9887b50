"""Reading polygonal areas (outer rings with their holes) from a GeoJSON file (RFC 7946).

Only the structure is checked here: rings are not tested for orientation, crossings or
holes lying inside their outer ring (the core normalises what it is given).
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from ..errors import InputError
from ..records import field, record
from .jsonio import _load

POLYGONAL = ("Polygon", "MultiPolygon")
OTHER_GEOMETRIES = ("Point", "MultiPoint", "LineString", "MultiLineString")
MAX_LISTED = 10


@record
class GeoShape:
    """The polygons of a GeoJSON file (or of one feature of it).

    Attributes
    ----------
    parts : list of list of (n, 2) float arrays
        One entry per polygon, in file order: its outer ring, then its holes, as read
        (coordinates ``[x, y]``, an altitude dropped; the closing repeat of the first
        position dropped).
    warnings : list of str
        One line each, naming the file: what was read but not used.
    description : str
        What was read, for messages: ``"Polygon"``, ``"feature 'France' (3 parts)"``,
        ``"12 features (40 parts)"``.
    """

    parts: list[list[np.ndarray]]
    warnings: list[str] = field(default_factory=list)
    description: str = ""


def has_3_distinct(ring: np.ndarray) -> bool:
    """Whether the (n, 2) `ring` has 3 or more distinct points (in O(n), no sort)."""
    if len(ring) < 3:
        return False
    other = (ring != ring[0]).any(axis=1)
    if not other.any():
        return False
    second = ring[int(np.argmax(other))]
    return bool((other & (ring != second).any(axis=1)).any())


def _plural(n: int, word: str) -> str:
    return f"{n} {word}" + ("" if n == 1 else "s")


def _at(where: str, key: str) -> str:
    return f"{where}.{key}" if where else key


def _is_number(value: Any) -> bool:
    return type(value) in (int, float)  # not bool, which json reads for true and false


class _Reader:
    """Collects the polygons of geometries, counting what it skips."""

    def __init__(self, path: Path) -> None:
        self.path = path
        self.parts: list[list[np.ndarray]] = []
        self.skipped: dict[str, int] = {}
        self.empty = 0

    def fail(self, where: str, problem: str) -> InputError:
        return InputError(f"{self.path}: {where or 'top level'}: {problem}")

    def members(self, value: dict, key: str, where: str, what: str) -> list[tuple[Any, str]]:
        """The items of the list at `key`, each with where it is; a one-line error if none."""
        items, at = value.get(key), _at(where, key)
        if not isinstance(items, list):
            raise self.fail(at, f"expected a list of {what}")
        return [(item, f"{at}[{k}]") for k, item in enumerate(items)]

    def geometry(self, geometry: Any, where: str) -> None:
        if not isinstance(geometry, dict):
            raise self.fail(where, "expected a geometry object")
        kind = geometry.get("type")
        if kind == "Polygon":
            self.polygon(geometry.get("coordinates"), _at(where, "coordinates"))
        elif kind == "MultiPolygon":
            for polygon, at in self.members(geometry, "coordinates", where, "polygons"):
                self.polygon(polygon, at)
        elif kind == "GeometryCollection":
            for member, at in self.members(geometry, "geometries", where, "geometries"):
                self.geometry(member, at)
        elif kind in OTHER_GEOMETRIES:
            self.skipped[kind] = self.skipped.get(kind, 0) + 1
        elif kind in ("Feature", "FeatureCollection"):
            raise self.fail(where, f"a {kind} where a geometry belongs")
        elif kind is None:
            raise self.fail(where, 'no "type" member')
        else:
            raise self.fail(where, f"unknown geometry type {kind!r}")

    def polygon(self, rings: Any, where: str) -> None:
        if not isinstance(rings, list):
            raise self.fail(where, "expected a list of linear rings")
        if not rings:
            self.empty += 1
            return
        self.parts.append([self.ring(ring, f"{where}[{k}]") for k, ring in enumerate(rings)])

    def ring(self, positions: Any, where: str) -> np.ndarray:
        if not isinstance(positions, list):
            raise self.fail(where, "expected a list of [x, y] positions")
        for k, p in enumerate(positions):
            if not (isinstance(p, list) and len(p) >= 2 and _is_number(p[0]) and _is_number(p[1])):
                raise self.fail(f"{where}[{k}]", "expected [x, y] numbers")
        try:
            ring = np.array([p[:2] for p in positions], dtype=float).reshape(-1, 2)
        except OverflowError:
            k = next(k for k, p in enumerate(positions) if not _fits_float(p[0]) or not _fits_float(p[1]))
            raise self.fail(f"{where}[{k}]", "a number beyond the float range") from None
        finite = np.isfinite(ring).all(axis=1)
        if not finite.all():
            raise self.fail(f"{where}[{int(np.argmin(finite))}]", "not a finite number")
        if len(ring) > 1 and (ring[-1] == ring[0]).all():
            ring = ring[:-1]
        if not has_3_distinct(ring):
            raise self.fail(where, "ring has fewer than 3 distinct positions")
        return ring

    def warnings(self) -> list[str]:
        out = []
        if self.skipped:
            counts = ", ".join(f"{n} {kind}" for kind, n in self.skipped.items())
            total = sum(self.skipped.values())
            noun = "geometry" if total == 1 else "geometries"
            out.append(f"{self.path}: {total} non-polygonal {noun} skipped ({counts})")
        if self.empty:
            out.append(f"{self.path}: {_plural(self.empty, 'empty polygon')} skipped")
        return out


def _fits_float(value: int | float) -> bool:
    try:
        float(value)
    except OverflowError:
        return False
    return True


def _names(feature: dict) -> list[str]:
    """The strings a feature can be chosen by: its id, its ``properties.name``."""
    out = []
    properties = feature.get("properties")
    name = properties.get("name") if isinstance(properties, dict) else None
    for value in (feature.get("id"), name):
        if isinstance(value, str) or _is_number(value):
            out.append(str(value))
    return out


def _label(feature: dict, k: int | None) -> str:
    names = _names(feature)
    if names:
        return f"feature {names[-1]!r}"  # the name when there is one
    return f"features[{k}]" if k is not None else "the feature"


def _choose(path: Path, features: list, wanted: str, warnings: list[str]) -> int:
    matches = [k for k, f in enumerate(features) if isinstance(f, dict) and wanted in _names(f)]
    if not matches:
        known = list(dict.fromkeys(n for f in features if isinstance(f, dict) for n in _names(f)[-1:]))
        shown = ", ".join(known[:MAX_LISTED])
        if len(known) > MAX_LISTED:
            shown += f", and {len(known) - MAX_LISTED} more"
        listing = f"features: {shown}" if known else "the features have neither id nor name"
        raise InputError(f"{path}: no feature with id or name {wanted!r} ({listing})")
    if len(matches) > 1:
        warnings.append(
            f"{path}: {len(matches)} features have id or name {wanted!r}; using the first (features[{matches[0]}])"
        )
    return matches[0]


def read_geojson(path: Path, feature: str | None = None) -> GeoShape:
    """The polygons of the GeoJSON file `path`.

    Parameters
    ----------
    path : Path
        A GeoJSON file holding a Polygon, MultiPolygon, GeometryCollection, Feature or
        FeatureCollection.
    feature : str, optional
        Take only the Feature whose ``id`` or ``properties.name`` is this string (as a
        string: ``"3"`` chooses ``"id": 3``); by default every polygon of every feature.

    Returns
    -------
    GeoShape

    Notes
    -----
    Points and lines are skipped with one warning. Positions are ``[x, y]`` numbers (an
    altitude or further values are ignored); a ring need not repeat its first position
    at the end, and must have 3 distinct positions.

    Raises
    ------
    InputError
        One line naming the file, where in it (``features[3].geometry.coordinates[0][5]``)
        and the problem.
    """
    path = Path(path)
    data = _load(path)
    if not isinstance(data, dict):
        raise InputError(f"{path}: not a GeoJSON object (expected a Feature, FeatureCollection or geometry)")
    reader = _Reader(path)
    warnings: list[str] = []
    kind = data.get("type")
    no_geometry = 0
    try:
        if kind in ("Feature", "FeatureCollection"):
            if kind == "FeatureCollection":
                features = data.get("features")
                if not isinstance(features, list):
                    raise reader.fail("features", "expected a list of Features")
                wheres = [f"features[{k}]" for k in range(len(features))]
            else:
                features, wheres = [data], [""]
            if feature is None:
                chosen = list(range(len(features)))
            else:
                chosen = [_choose(path, features, feature, warnings)]
            contributing = []
            for k in chosen:
                item, where = features[k], wheres[k]
                if not isinstance(item, dict) or item.get("type") != "Feature":
                    raise reader.fail(where, "expected a Feature")
                before = len(reader.parts)
                if item.get("geometry") is None:
                    no_geometry += 1
                else:
                    reader.geometry(item["geometry"], _at(where, "geometry"))
                if len(reader.parts) > before:
                    contributing.append(k)
            if feature is not None or len(features) == 1:
                what = _label(features[chosen[0]], chosen[0] if kind == "FeatureCollection" else None)
            elif len(contributing) == 1:
                what = _label(features[contributing[0]], contributing[0])
            else:
                what = _plural(len(contributing), "feature")
        elif feature is not None:
            raise InputError(f"{path}: a bare {kind} geometry has no features to choose {feature!r} from")
        else:
            reader.geometry(data, "")
            what = str(kind)
    except RecursionError:
        raise InputError(f"{path}: geometries nested too deeply") from None
    if no_geometry:
        warnings.append(f"{path}: {_plural(no_geometry, 'feature')} without geometry skipped")
    warnings += reader.warnings()
    if not reader.parts:
        scope = f"{path}: {what}" if feature is not None else str(path)
        found = [f"{n} {t}" for t, n in reader.skipped.items()]
        if reader.empty:
            found.append(_plural(reader.empty, "empty polygon"))
        if no_geometry:
            found.append(_plural(no_geometry, "feature") + " without geometry")
        detail = f" (found {', '.join(found)})" if found else ""
        raise InputError(f"{scope}: no Polygon or MultiPolygon geometry{detail}")
    n = len(reader.parts)
    description = f"{what} ({_plural(n, 'part')})" if n > 1 else what
    return GeoShape(parts=reader.parts, warnings=warnings, description=description)
