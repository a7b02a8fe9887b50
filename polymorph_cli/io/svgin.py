"""Reading one closed shape (and optional labelled correspondence markers) from an SVG file.

Parsing is done on a tree built by defusedxml, which refuses entity declarations and
external references (entity-expansion bombs, external entities) before anything is
expanded; svgpathtools then parses path data and transforms.

Correspondence markers: any element carrying ``data-polymorph-label="NAME"`` (typically a
small ``<circle>``) is not a shape; its centre (after transforms) labels the nearest vertex
of the chosen shape. Labels shared by source and target become correspondence pairs.
"""

from __future__ import annotations

import re
import warnings
from dataclasses import dataclass, field
from pathlib import Path
from xml.etree.ElementTree import Element, ParseError

import defusedxml.ElementTree as SafeET
import numpy as np
from defusedxml import DefusedXmlException
from svgpathtools import Arc, Line, parse_path
from svgpathtools.parser import parse_transform
from svgpathtools.svg_to_paths import (
    ellipse2pathd,
    path2pathd,
    polygon2pathd,
    rect2pathd,
)

from ..errors import InputError

LABEL = "data-polymorph-label"
SHAPES = {
    "path": path2pathd,
    "polygon": polygon2pathd,
    "polyline": polygon2pathd,  # taken as closed
    "rect": rect2pathd,
    "circle": ellipse2pathd,
    "ellipse": ellipse2pathd,
}
SKIP = {"defs", "clipPath", "mask", "symbol", "marker", "pattern", "metadata", "title", "desc"}
MAX_PIECES = 1000  # per curve segment
_PATH_JUNK = re.compile(r"[^\sMmZzLlHhVvCcSsQqTtAa0-9eE.,+\-]")


@dataclass
class SvgShape:
    """vertices: (n, 2) in the file's user units (y down); labels: vertex index by name."""

    vertices: np.ndarray
    labels: dict[str, int] = field(default_factory=dict)
    warnings: list[str] = field(default_factory=list)
    element: str = ""


def _local(tag: str) -> str:
    return tag.rsplit("}", 1)[-1]


def _matrix(attr: str | None, where: str) -> np.ndarray:
    if not attr:
        return np.eye(3)
    try:
        # Strict and with warnings as errors: by default svgpathtools skips what it cannot
        # read (an unknown or malformed transform would silently become the identity).
        with warnings.catch_warnings():
            warnings.simplefilter("error")
            m = np.asarray(parse_transform(attr, strict=True), dtype=float)
    except Exception:
        raise InputError(f"{where}: cannot parse transform {attr!r}") from None
    if not np.isfinite(m).all():
        raise InputError(f"{where}: transform {attr!r} is not finite")
    return m


def _walk(node: Element, m: np.ndarray, path: Path, out: list, markers: list) -> None:
    for child in node:
        if not isinstance(child.tag, str):
            continue
        tag = _local(child.tag)
        if tag in SKIP:
            continue
        cm = m @ _matrix(child.get("transform"), f"{path}: <{tag}>")
        if child.get(LABEL) is not None:
            markers.append((child, tag, cm))
        elif tag in SHAPES:
            out.append((child, tag, cm))
        _walk(child, cm, path, out, markers)


def _describe(element: Element, tag: str) -> str:
    ident = element.get("id")
    return f"<{tag} id={ident!r}>" if ident else f"<{tag}> (no id)"


def _path_data(element: Element, tag: str, path: Path) -> str:
    try:
        return SHAPES[tag](element.attrib)
    except (ValueError, TypeError, IndexError, KeyError) as exc:
        raise InputError(f"{path}: {_describe(element, tag)}: bad attribute ({exc})") from None


def _is_closed(tag: str, d: str) -> bool:
    if tag != "path":
        return True
    return bool(re.search(r"[zZ]", d))


def _parse_d(d: str, where: str):
    """Path data parsed by svgpathtools, with junk and parser failures as one-line errors."""
    bad = _PATH_JUNK.search(d)
    if bad:
        raise InputError(f"{where}: unparsable path data (unexpected {bad.group()!r} at {bad.start()})")
    try:
        with np.errstate(all="ignore"):  # absurd arcs are caught in _segment_points, not warned about
            return parse_path(d)
    except Exception as exc:
        raise InputError(f"{where}: unparsable path data ({exc})") from None


def _segment_points(segments, tolerance: float, where: str) -> np.ndarray:
    """(k, 2) vertices of one continuous run of segments: every on-curve point, curves
    subdivided so the chord stays within `tolerance`, straight segments left whole; the
    end is left out when it returns to the start."""
    pts: list[complex] = []
    for seg in segments:
        pts.append(seg.start)
        if isinstance(seg, Line):
            continue
        with np.errstate(all="ignore"):
            probe = np.asarray(seg.point(np.linspace(0.0, 1.0, 33)))
            second = np.abs(probe[2:] - 2 * probe[1:-1] + probe[:-2]).max() * 32**2
        if not np.isfinite(second):
            kind = "arc (absurd radius?)" if isinstance(seg, Arc) else "curve"
            raise InputError(f"{where}: {kind} from {seg.start:g} to {seg.end:g} has non-finite points")
        pieces = int(np.clip(np.ceil(np.sqrt(second / (8 * tolerance))), 1, MAX_PIECES))
        if isinstance(seg, Arc):
            pieces = max(pieces, 2)
        if pieces > 1:
            pts.extend(np.asarray(seg.point(np.arange(1, pieces) / pieces)).tolist())
    if len(segments):
        end = segments[-1].end
        if abs(end - pts[0]) > 1e-12 * max(1.0, abs(end)):
            pts.append(end)
    ring = np.array([[p.real, p.imag] for p in pts], dtype=float).reshape(-1, 2)
    if not np.isfinite(ring).all():
        raise InputError(f"{where}: a coordinate is not finite (too large for a float?)")
    return ring


def _flatten(d: str, tolerance: float, where: str) -> list[np.ndarray]:
    """Closed sub-paths as (k, 2) vertex arrays (see `_segment_points`)."""
    rings = []
    for sub in _parse_d(d, where).continuous_subpaths():
        ring = _segment_points(sub, tolerance, where)
        if len(ring) >= 3:
            rings.append(ring)
    return rings


def _apply(m: np.ndarray, p: np.ndarray) -> np.ndarray:
    return p @ m[:2, :2].T + m[:2, 2]


def _area(p: np.ndarray) -> float:
    x, y = p[:, 0], p[:, 1]
    return 0.5 * float(np.dot(x, np.roll(y, -1)) - np.dot(np.roll(x, -1), y))


def _read_root(path: Path) -> Element:
    """The root ``<svg>`` element of `path`, parsed without entities or external references."""
    try:
        data = path.read_bytes()
    except FileNotFoundError:
        raise InputError(f"{path}: no such file") from None
    except OSError as exc:
        raise InputError(f"{path}: cannot read: {exc.strerror}") from None
    try:
        root = SafeET.fromstring(data, forbid_dtd=False, forbid_entities=True, forbid_external=True)
    except DefusedXmlException:
        raise InputError(
            f"{path}: refused: the SVG declares entities or external references"
        ) from None
    except ParseError as exc:
        raise InputError(f"{path}: not valid XML: {exc}") from None
    if _local(root.tag) != "svg":
        raise InputError(f"{path}: not an SVG document (root element <{_local(root.tag)}>)")
    return root


def read_svg(path: Path, element_id: str | None = None, tolerance: float = 0.1) -> SvgShape:
    """The shape in `path` (the element `element_id`, or the only closed shape)."""
    if not tolerance > 0:
        raise InputError(f"{path}: flattening tolerance must be positive")
    root = _read_root(Path(path))
    shapes: list = []
    markers: list = []
    try:
        _walk(root, np.eye(3), Path(path), shapes, markers)
    except RecursionError:
        raise InputError(f"{path}: elements nested too deeply") from None
    if element_id is not None:
        chosen = [s for s in shapes if s[0].get("id") == element_id]
        if not chosen:
            ids = sorted(s[0].get("id") for s in shapes if s[0].get("id"))
            found = ", ".join(ids) if ids else "none"
            raise InputError(f"{path}: no shape with id {element_id!r} (shape ids: {found})")
    else:
        chosen = [s for s in shapes if _is_closed(s[1], _path_data(s[0], s[1], path))]
        if not chosen:
            raise InputError(f"{path}: no closed shape (path, polygon, polyline, rect, circle, ellipse)")
        if len(chosen) > 1:
            names = ", ".join(_describe(e, t) for e, t, _ in chosen)
            raise InputError(f"{path}: {len(chosen)} closed shapes, choose one by id: {names}")
    element, tag, m = chosen[0]
    where = f"{path}: {_describe(element, tag)}"
    d = _path_data(element, tag, path)
    # Flatten in local units with the tolerance scaled back from user units.
    stretch = float(np.linalg.svd(m[:2, :2], compute_uv=False).max()) or 1.0
    rings = _flatten(d, tolerance / stretch, where)
    if not rings:
        raise InputError(f"{where}: shape has fewer than 3 vertices")
    warnings = []
    if len(rings) > 1:
        warnings.append(f"{where}: {len(rings)} sub-paths; morphing the outer ring only (holes are not morphed yet)")
    ring = _apply(m, max(rings, key=lambda r: abs(_area(r))))
    labels: dict[str, int] = {}
    for marker, mtag, mm in markers:
        name = marker.get(LABEL, "").strip()
        centre = _marker_centre(marker, mtag)
        if not name or centre is None:
            continue
        at = _apply(mm, centre[None])[0]
        labels[name] = int(np.argmin(np.hypot(*(ring - at).T)))
    return SvgShape(vertices=ring, labels=labels, warnings=warnings, element=_describe(element, tag))


def _marker_centre(element: Element, tag: str) -> np.ndarray | None:
    try:
        if tag in ("circle", "ellipse"):
            return np.array([float(element.get("cx", 0)), float(element.get("cy", 0))])
        if tag in ("use", "g", "text"):
            return np.array([float(element.get("x", 0)), float(element.get("y", 0))])
        if tag == "rect":
            x, y = float(element.get("x", 0)), float(element.get("y", 0))
            return np.array([x + float(element.get("width", 0)) / 2, y + float(element.get("height", 0)) / 2])
    except ValueError:
        return None
    return None
