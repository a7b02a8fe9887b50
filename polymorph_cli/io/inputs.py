"""Turning the command line's input files into a source shape, a target shape and pairs."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ..core import shape as shapes
from ..core.shape import Shape
from ..errors import InputError
from ..records import field, record
from . import jsonio


@record
class Inputs:
    source: Shape
    target: Shape
    pairs: list[list[int]] | None
    names: tuple[str, str]
    y_down: bool = False  # SVG input: keep the file's y-down system in SVG output
    warnings: list[str] = field(default_factory=list)
    notes: list[str] = field(default_factory=list)  # what normalisation did (shown with -v)
    representations: list = field(default_factory=list)  # (rep, ring points, key) from .rep files


def _is_svg(path: Path) -> bool:
    return path.suffix.lower() in (".svg", ".svgz")


def _is_geojson(path: Path) -> bool:
    return path.suffix.lower() == ".geojson"


def shape_from_json(value: list, name: str) -> Shape:
    """A ring or the parts of a shape, as `jsonio.shape_value` reads them."""
    if jsonio.is_ring(value):
        return shapes.single(value, name)
    return shapes.from_parts(value, name)


def _geojson_shape(path: Path, feature: str | None, warnings: list[str]) -> Shape:
    from .geojson import read_geojson

    geo = read_geojson(path, feature)
    warnings += geo.warnings
    shape = shapes.from_parts(geo.parts, str(path), lenient=True)
    warnings += shape.notes
    return shape


def load(
    paths: tuple[Path, ...],
    source_id: str | None = None,
    target_id: str | None = None,
    tolerance: float = 0.1,
) -> Inputs:
    """One JSON case file, or two shape files (JSON polygon or shape, SVG, GeoJSON or a .rep
    file written by `polymorph prepare`, mixed freely)."""
    if len(paths) == 1:
        if _is_svg(paths[0]) or _is_geojson(paths[0]) or paths[0].suffix.lower() == ".rep":
            raise InputError(f"{paths[0]}: this file holds one shape; give a source and a target file")
        source, target, pairs = jsonio.read_case(paths[0])
        names = (f"{paths[0]}: source", f"{paths[0]}: target")
        return Inputs(shape_from_json(source, names[0]), shape_from_json(target, names[1]), pairs, names)
    found: list[Shape] = []
    labels: list[dict[str, int]] = []
    warnings: list[str] = []
    notes: list[str] = []
    representations = []
    for path, element_id in zip(paths, (source_id, target_id), strict=True):
        if path.suffix.lower() == ".rep":
            from ..cache import read_rep

            _no_element_id(path, element_id)
            vertices, rep, points, key = read_rep(path)
            found.append(shapes.single(vertices, str(path)))
            labels.append({})
            representations.append((rep, points, key))
            continue
        one = load_shape(path, element_id, tolerance)
        found.append(one.shape)
        labels.append(one.labels)
        warnings += one.warnings
        notes += [n for n in one.shape.notes if n not in one.warnings]  # a warning says it already
    common = sorted(set(labels[0]) & set(labels[1]))
    for path, marked in zip(paths, labels, strict=True):
        at: dict[int, str] = {}
        for name in common:  # two labels nearest one vertex would pair it twice
            if marked[name] in at:
                raise InputError(f"{path}: labels {at[marked[name]]!r} and {name!r} both mark vertex "
                                 f"{marked[name]} (the vertex nearest each); move one")
            at[marked[name]] = name
    pairs = [[labels[0][k], labels[1][k]] for k in common] or None
    return Inputs(
        found[0],
        found[1],
        pairs,
        (str(paths[0]), str(paths[1])),
        y_down=any(_is_svg(p) for p in paths),
        warnings=warnings,
        notes=notes,
        representations=representations,
    )


@record
class OneShape:
    shape: Shape
    labels: dict[str, int] = field(default_factory=dict)  # marker name -> vertex number
    warnings: list[str] = field(default_factory=list)


def _no_element_id(path: Path, element_id: str | None) -> None:
    if element_id is not None:
        raise InputError(f"{path}: element ids only apply to SVG and GeoJSON files")


def load_shape(path: Path, element_id: str | None = None, tolerance: float = 0.1) -> OneShape:
    """The shape in one file: a JSON polygon or shape, SVG (the element or group
    `element_id`, else all filled elements) or GeoJSON (the feature `element_id`, else all)."""
    if _is_svg(path):
        from .svgin import read_svg_areas  # svgpathtools is slow to import; only for SVG

        svg = read_svg_areas(path, element_id, tolerance)
        shape = shapes.from_areas(svg.areas, f"{path}: {svg.description}")
        return OneShape(shape, _nearest_vertices(shape, svg.markers), list(svg.warnings))
    if _is_geojson(path):
        warnings: list[str] = []
        return OneShape(_geojson_shape(path, element_id, warnings), {}, warnings)
    if path.suffix.lower() == ".rep":
        raise InputError(f"{path}: a representation file already (what `polymorph prepare` writes); "
                         "give the shape it was made from")
    _no_element_id(path, element_id)
    return OneShape(shape_from_json(jsonio.read_polygon(path), str(path)))


def _nearest_vertices(shape: Shape, markers: dict[str, np.ndarray]) -> dict[str, int]:
    """Each marker's nearest vertex, numbered through the shape's rings."""
    if not markers:
        return {}
    everything = np.concatenate(shape.rings)
    return {name: int(np.argmin(np.hypot(*(everything - np.asarray(at, dtype=np.float64)).T)))
            for name, at in markers.items()}
