"""Turning the command line's input files into a source, a target and pairs."""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

from ..errors import InputError
from . import jsonio


@dataclass
class Inputs:
    source: list
    target: list
    pairs: list[list[int]] | None
    names: tuple[str, str]
    y_down: bool = False  # SVG input: keep the file's y-down system in SVG output
    warnings: list[str] = field(default_factory=list)
    representations: list = field(default_factory=list)  # (rep, ring points, key) from .rep files


def _is_svg(path: Path) -> bool:
    return path.suffix.lower() in (".svg", ".svgz")


def load(
    paths: tuple[Path, ...],
    source_id: str | None = None,
    target_id: str | None = None,
    tolerance: float = 0.1,
) -> Inputs:
    """One JSON case file, or two shape files (JSON polygon, SVG or a .rep file written by
    `polymorph prepare`, mixed freely)."""
    if len(paths) == 1:
        if _is_svg(paths[0]):
            raise InputError(f"{paths[0]}: an SVG holds one shape; give a source and a target file")
        source, target, pairs = jsonio.read_case(paths[0])
        return Inputs(source, target, pairs, (f"{paths[0]}: source", f"{paths[0]}: target"))
    shapes = []
    labels = []
    warnings: list[str] = []
    representations = []
    for path, element_id in zip(paths, (source_id, target_id), strict=True):
        if path.suffix.lower() == ".rep":
            from ..cache import read_rep

            vertices, rep, points, key = read_rep(path)
            shapes.append(vertices.tolist())
            labels.append({})
            representations.append((rep, points, key))
        elif _is_svg(path):
            from .svgin import read_svg  # svgpathtools is slow to import; only for SVG

            shape = read_svg(path, element_id, tolerance)
            shapes.append(shape.vertices.tolist())
            labels.append(shape.labels)
            warnings += shape.warnings
        else:
            if element_id is not None:
                raise InputError(f"{path}: element ids only apply to SVG files")
            shapes.append(jsonio.read_polygon(path))
            labels.append({})
    common = sorted(set(labels[0]) & set(labels[1]))
    pairs = [[labels[0][k], labels[1][k]] for k in common] or None
    return Inputs(
        shapes[0],
        shapes[1],
        pairs,
        (str(paths[0]), str(paths[1])),
        y_down=any(_is_svg(p) for p in paths),
        warnings=warnings,
        representations=representations,
    )
