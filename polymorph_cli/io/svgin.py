"""Reading shapes (and optional labelled correspondence markers) from an SVG file.

`read_svg_areas` reads what a renderer fills: every filled element (or the filled elements
of one shape or group, chosen by id) with all its sub-paths and its fill rule.

Parsing is done on a tree built by defusedxml, which refuses entity declarations and
external references (entity-expansion bombs, external entities) before anything is
expanded; svgpathtools then parses path data and transforms.

Correspondence markers: any element carrying ``data-polymorph-label="NAME"`` (typically a
small ``<circle>``) is not a shape; its centre (after transforms) labels the nearest vertex
of the shape read. Labels shared by source and target become correspondence pairs.
"""

from __future__ import annotations

import math
import re
import sys
import warnings
from pathlib import Path
from xml.etree.ElementTree import Element, ParseError

import defusedxml.ElementTree as SafeET
import numpy as np
from defusedxml import DefusedXmlException

from ..errors import InputError
from ..records import field, record
from .geojson import has_3_distinct
from .jsonio import read_input


def _import_svgpathtools() -> None:
    """svgpathtools imports scipy.integrate (about a second, most of an SVG job) only for arc
    lengths, which polymorph never asks for, and works without it: hide it while importing."""
    hidden = "scipy.integrate" not in sys.modules
    if hidden:
        sys.modules["scipy.integrate"] = None  # type: ignore[assignment]
    try:
        import svgpathtools  # noqa: F401
    finally:
        if hidden and sys.modules.get("scipy.integrate", 0) is None:
            del sys.modules["scipy.integrate"]


_import_svgpathtools()
from svgpathtools import Arc, Line, parse_path  # noqa: E402
from svgpathtools import Path as SegmentPath  # noqa: E402
from svgpathtools.parser import parse_transform  # noqa: E402

LABEL = "data-polymorph-label"
SKIP = {"defs", "clipPath", "mask", "symbol", "marker", "pattern", "metadata", "title", "desc"}
MAX_PIECES = 1000  # per curve segment
_PATH_JUNK = re.compile(r"[^\sMmZzLlHhVvCcSsQqTtAa0-9eE.,+\-]")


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
    except RecursionError:  # deep in nested groups: the walk says so
        raise
    except Exception:
        raise InputError(f"{where}: cannot parse transform {attr!r}") from None
    if not np.isfinite(m).all():
        raise InputError(f"{where}: transform {attr!r} is not finite")
    return m


def _describe(element: Element, tag: str) -> str:
    ident = element.get("id")
    return f"<{tag} id={ident!r}>" if ident else f"<{tag}> (no id)"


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
        with np.errstate(over="ignore", divide="ignore"):  # a vanishing tolerance: MAX_PIECES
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


def _apply(m: np.ndarray, p: np.ndarray) -> np.ndarray:
    return p @ m[:2, :2].T + m[:2, 2]


def _read_root(path: Path) -> Element:
    """The root ``<svg>`` element of `path`, parsed without entities or external references."""
    data = read_input(path)
    if data[:2] == b"\x1f\x8b":  # gzip-compressed (.svgz, as Inkscape saves it)
        data = _gunzipped(data, path)
    try:
        root = SafeET.fromstring(data, forbid_dtd=False, forbid_entities=True, forbid_external=True)
    except DefusedXmlException:
        raise InputError(
            f"{path}: refused: the SVG declares entities or external references"
        ) from None
    except ParseError as exc:
        raise InputError(f"{path}: not valid XML: {exc}") from None
    except LookupError as exc:  # an encoding the declaration names that Python does not know
        raise InputError(f"{path}: not readable XML: {exc}") from None
    if _local(root.tag) != "svg":
        raise InputError(f"{path}: not an SVG document (root element <{_local(root.tag)}>)")
    return root


#: A compressed SVG may unpack to at most this many bytes (a small file can unpack to gigabytes).
GUNZIPPED_AT_MOST = 256 * 2**20


def _gunzipped(data: bytes, path: Path) -> bytes:
    """The bytes of every gzip member of `data`, one after another (as gzip reads them)."""
    import zlib

    pieces: list[bytes] = []
    rest = data
    while True:
        unpack = zlib.decompressobj(wbits=31)  # (31: a gzip header and trailer)
        room = GUNZIPPED_AT_MOST - sum(map(len, pieces))
        if room <= 0:  # (a max_length of 0 would mean no limit to zlib)
            raise InputError(f"{path}: refused: the compressed SVG unpacks to more than "
                             f"{GUNZIPPED_AT_MOST // 2**20} MB")
        try:
            out = unpack.decompress(rest, room)
            if not unpack.unconsumed_tail:
                out += unpack.flush()
        except zlib.error as exc:
            raise InputError(f"{path}: not a valid gzip-compressed SVG ({exc})") from None
        if unpack.unconsumed_tail or len(out) > room:
            raise InputError(f"{path}: refused: the compressed SVG unpacks to more than "
                             f"{GUNZIPPED_AT_MOST // 2**20} MB")
        if not unpack.eof:
            raise InputError(f"{path}: not a valid gzip-compressed SVG (truncated)")
        pieces.append(out)
        rest = unpack.unused_data
        if not rest:
            return b"".join(pieces)
        if rest[:2] != b"\x1f\x8b":  # (gzip itself warns, and reads on)
            raise InputError(f"{path}: not a valid gzip-compressed SVG ({len(rest)} bytes after its end)")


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


# Fill areas ----------------------------------------------------------------------------

SVG_NS = "http://www.w3.org/2000/svg"
AREA_TAGS = ("path", "polygon", "polyline", "rect", "circle", "ellipse")
CONTAINERS = {"svg", "g", "a", "switch"}
#: Inherited painting properties and their initial values.
INHERITED = {"fill": "black", "fill-rule": "nonzero", "fill-opacity": "1", "visibility": "visible"}
PROPERTIES = (*INHERITED, "display", "opacity")
#: CSS lengths in user units (CSS pixels: 96 per inch).
UNITS = {"": 1.0, "px": 1.0, "in": 96.0, "cm": 96 / 2.54, "mm": 96 / 25.4, "pt": 4 / 3, "pc": 16.0}
MAX_SELECTOR_TESTS = 2_000_000  # rule-against-element tests for one file's <style> sheets
MAX_LISTED_IDS = 20
_NUMBER = r"[-+]?(?:\d+\.?\d*|\.\d+)(?:[eE][-+]?\d+)?"
_POINTS_TOKEN = re.compile(rf"({_NUMBER})|[\s,]+|(.)", re.S)
_LENGTH = re.compile(rf"\s*({_NUMBER})\s*([A-Za-z%]*)\s*")
_COMMENT = re.compile(r"/\*.*?\*/", re.S)
_SELECTOR = re.compile(r"(\*|[A-Za-z][\w-]*)?((?:[.#][A-Za-z_-][\w-]*)*)")


@record
class SvgAreas:
    """The fill areas of an SVG file (or of one element of it).

    Attributes
    ----------
    areas : list of (list of (n, 2) float arrays, str)
        One entry per filled element, in document order: its sub-paths in user units
        after all transforms (y down), each implicitly closed (no repeated closing point),
        and its fill rule, ``"nonzero"`` or ``"evenodd"``. Sub-paths are not validated
        beyond having 3 distinct points: they may cross, touch or repeat points.
    markers : dict of str to (2,) float array
        Centre of each ``data-polymorph-label`` marker in user units, by label.
    warnings : list of str
        One line each, naming the file: what was read but not morphed.
    description : str
        What was read, for messages: ``"<path id='x'>"``,
        ``"<g id='icon'> (3 filled elements)"``, ``"4 filled elements"``.
    """

    areas: list[tuple[list[np.ndarray], str]]
    markers: dict[str, np.ndarray] = field(default_factory=dict)
    warnings: list[str] = field(default_factory=list)
    description: str = ""


def _num(x: float) -> str:
    return repr(float(x))


def _subpaths(d: str, where: str) -> list[SegmentPath]:
    """The sub-paths of path data `d`, each parsed on its own.

    A sub-path starts at every moveto, and at a drawing command that follows a closepath
    (it starts where the closed one started). svgpathtools' own split joins sub-paths
    that happen to meet end to start, which changes what is filled."""
    if not d.strip(" \t\r\n,"):
        return []
    if not re.match(r"[\s,]*[Mm]", d):
        raise InputError(f"{where}: unparsable path data (it must start with M)")
    runs = []
    pos = 0j
    for chunk in re.split(r"(?=[Mm])", d):
        if not chunk.strip(" \t\r\n,"):
            continue
        pieces = re.split(r"(?<=[Zz])", chunk)
        parsed = _parse_d_at(pieces[0], pos, where)
        if len(parsed):
            start = parsed[0].start
        else:  # a lone moveto: it only moves the current point
            m = re.match(rf"[Mm][\s,]*({_NUMBER})[\s,]*({_NUMBER})", pieces[0])
            if not m:
                raise InputError(f"{where}: unparsable path data (a moveto needs 2 numbers)")
            start = complex(float(m.group(1)), float(m.group(2))) + (pos if chunk[0] == "m" else 0j)
        runs.append(parsed)
        pos = start if pieces[0].rstrip().endswith(("Z", "z")) or not len(parsed) else parsed[-1].end
        for piece in pieces[1:]:
            text = piece.strip(" \t\r\n,")
            if not text:
                continue
            if not text[0].isalpha():
                raise InputError(f"{where}: unparsable path data (number {text.split()[0]!r} after Z)")
            parsed = _parse_d_at(f"M{_num(start.real)} {_num(start.imag)} {text}", 0j, where)
            runs.append(parsed)
            pos = start if text.endswith(("Z", "z")) or not len(parsed) else parsed[-1].end
    return runs


def _parse_d_at(d: str, pos: complex, where: str) -> SegmentPath:
    """Path data (checked for junk by the caller) with a leading relative moveto taken
    from `pos`."""
    if not (math.isfinite(pos.real) and math.isfinite(pos.imag)):
        raise InputError(f"{where}: a coordinate is not finite (too large for a float?)")
    try:
        # Zero-radius arcs are straight lines in SVG too: svgpathtools' warning says so.
        with np.errstate(all="ignore"), warnings.catch_warnings():
            warnings.simplefilter("ignore")
            return parse_path(d, current_pos=pos)
    except AssertionError:  # svgpathtools' Arc refuses to end where it starts
        raise InputError(
            f"{where}: unparsable path data (an arc ends where it starts; SVG draws nothing for it: remove it)"
        ) from None
    except Exception as exc:
        # svgpathtools reads a command letter as a number when a command lacks numbers.
        short = re.fullmatch(r"could not convert string to float: '([A-Za-z])'", str(exc))
        problem = f"a command before {short.group(1)!r} lacks numbers" if short else exc or type(exc).__name__
        raise InputError(f"{where}: unparsable path data ({problem})") from None


def _length(element: Element, name: str, where: str) -> float | None:
    """The attribute `name` in user units, or None when it is absent."""
    value = element.get(name)
    if value is None:
        return None
    m = _LENGTH.fullmatch(value)
    if not m:
        raise InputError(f"{where}: bad attribute {name}={value!r}")
    unit = m.group(2).lower()
    if unit not in UNITS:
        raise InputError(
            f"{where}: {name}={value!r}: unit {m.group(2)!r} not supported "
            "(use user units, px, mm, cm, in, pt or pc)"
        )
    number = float(m.group(1)) * UNITS[unit]
    if not math.isfinite(number):
        raise InputError(f"{where}: {name}={value!r} is not finite")
    return number


def _radius(element: Element, name: str, where: str) -> float | None:
    """A corner or ellipse radius, None for ``auto`` or absent (or negative, which SVG 2
    treats as ``auto``)."""
    if (element.get(name) or "").strip().lower() == "auto":
        return None
    r = _length(element, name, where)
    return None if r is None or r < 0 else r


def _points(text: str, where: str) -> np.ndarray:
    numbers = []
    for m in _POINTS_TOKEN.finditer(text):
        number, bad = m.groups()
        if bad is not None:
            raise InputError(f"{where}: bad points (unexpected {bad!r} at {m.start()})")
        if number:
            numbers.append(float(number))
    if len(numbers) % 2:
        raise InputError(f"{where}: points has an odd number of coordinates ({len(numbers)})")
    return np.array(numbers, dtype=float).reshape(-1, 2)


def _curved(d: str, tolerance: float, where: str) -> list[np.ndarray]:
    bad = _PATH_JUNK.search(d)
    if bad:
        raise InputError(f"{where}: unparsable path data (unexpected {bad.group()!r} at {bad.start()})")
    return [_segment_points(run, tolerance, where) for run in _subpaths(d, where)]


def _local_rings(element: Element, tag: str, tolerance: float, where: str) -> list[np.ndarray]:
    """The sub-paths of a shape element in its own units, each implicitly closed."""
    if tag == "path":
        return _curved(element.get("d", ""), tolerance, where)
    if tag in ("polygon", "polyline"):
        return [_points(element.get("points", ""), where)]
    if tag == "rect":
        x, y = _length(element, "x", where) or 0.0, _length(element, "y", where) or 0.0
        w, h = _length(element, "width", where) or 0.0, _length(element, "height", where) or 0.0
        if w < 0 or h < 0:
            raise InputError(f"{where}: negative width or height")
        if w == 0 or h == 0:
            return []  # SVG draws nothing
        rx, ry = _radius(element, "rx", where), _radius(element, "ry", where)
        rx = (ry or 0.0) if rx is None else rx
        ry = rx if ry is None else ry
        rx, ry = min(rx, w / 2), min(ry, h / 2)
        if rx == 0 or ry == 0:
            return [np.array([[x, y], [x + w, y], [x + w, y + h], [x, y + h]], dtype=float)]
        arc = f"A{_num(rx)} {_num(ry)} 0 0 1"
        commands = [f"M{_num(x + rx)} {_num(y)}"]
        for run, corner in (
            (w - 2 * rx, f"H{_num(x + w - rx)} {arc} {_num(x + w)} {_num(y + ry)}"),
            (h - 2 * ry, f"V{_num(y + h - ry)} {arc} {_num(x + w - rx)} {_num(y + h)}"),
            (w - 2 * rx, f"H{_num(x + rx)} {arc} {_num(x)} {_num(y + h - ry)}"),
            (h - 2 * ry, f"V{_num(y + ry)} {arc} {_num(x + rx)} {_num(y)}"),
        ):
            commands.append(corner if run > 0 else corner.split(" ", 1)[1])  # no zero-length sides
        return _curved(" ".join(commands) + " Z", tolerance, where)
    if tag == "circle":
        rx = ry = _length(element, "r", where) or 0.0
    else:
        rx, ry = _radius(element, "rx", where), _radius(element, "ry", where)
        rx = (ry or 0.0) if rx is None else rx
        ry = rx if ry is None else ry
    if rx < 0:
        raise InputError(f"{where}: negative radius")
    if rx == 0 or ry == 0:
        return []
    cx, cy = _length(element, "cx", where) or 0.0, _length(element, "cy", where) or 0.0
    # SVG 2's order: from 3 o'clock through 6 o'clock (y down), in quarter arcs.
    arc = f"A{_num(rx)} {_num(ry)} 0 0 1"
    d = f"M{_num(cx + rx)} {_num(cy)}"
    for px, py in ((cx, cy + ry), (cx - rx, cy), (cx, cy - ry), (cx + rx, cy)):
        d += f" {arc} {_num(px)} {_num(py)}"
    return _curved(d + " Z", tolerance, where)


def _element_rings(
    element: Element, tag: str, m: np.ndarray, tolerance: float, where: str
) -> list[np.ndarray]:
    """The element's sub-paths in user units: closing repeats dropped, sub-paths of fewer
    than 3 distinct points left out."""
    if not np.isfinite(m).all():
        raise InputError(f"{where}: the transforms multiply beyond the float range")
    # Flatten in local units with the tolerance scaled back from user units.
    stretch = float(np.linalg.svd(m[:2, :2], compute_uv=False).max()) or 1.0
    rings = []
    for local in _local_rings(element, tag, tolerance / stretch, where):
        with np.errstate(all="ignore"):
            ring = _apply(m, local)
        if not np.isfinite(ring).all():
            raise InputError(f"{where}: a coordinate is not finite after transforms (too large for a float?)")
        if len(ring) > 1 and (ring[-1] == ring[0]).all():
            ring = ring[:-1]
        if has_3_distinct(ring):
            rings.append(ring)
    return rings


# Styles: presentation attributes < <style> rules (simple selectors) < style attribute.


def _declarations(text: str) -> dict[str, str]:
    """The painting properties of a CSS declaration list (``fill: none; ...``)."""
    out = {}
    for item in _COMMENT.sub("", text).split(";"):
        name, colon, value = item.partition(":")
        name = name.strip().lower()
        value = re.sub(r"\s*!\s*important\s*$", "", value.strip(), flags=re.I)
        if colon and name in PROPERTIES and value:
            out[name] = value
    return out


@record(frozen=True)
class _Rule:
    tag: str | None
    classes: frozenset[str]
    ids: frozenset[str]
    rank: tuple[int, int, int, int]  # specificity, then order in the document
    declarations: dict[str, str]

    def key(self) -> tuple[str, str]:
        if self.ids:
            return ("#", next(iter(self.ids)))
        if self.classes:
            return (".", min(self.classes))
        return ("", self.tag or "*")

    def matches(self, element: Element, tag: str) -> bool:
        if self.tag not in (None, tag):
            return False
        if self.ids and self.ids != {element.get("id")}:
            return False
        return self.classes <= set((element.get("class") or "").split())


def _css_blocks(text: str) -> list[tuple[str, str]]:
    """(prelude, body) of each top-level block; at-rule statements (``@import ...;``) dropped."""
    blocks = []
    depth, start, body = 0, 0, 0
    for m in re.finditer(r"[{};]", text):
        ch = m.group()
        if ch == "{":
            if depth == 0:
                prelude, body = text[start : m.start()].strip(), m.end()
            depth += 1
        elif ch == "}" and depth:
            depth -= 1
            if depth == 0:
                blocks.append((prelude, text[body : m.start()]))
                start = m.end()
        elif ch == ";" and depth == 0:
            start = m.end()
    return blocks


def _stylesheet(root: Element, path: Path, warnings: list[str]) -> dict[tuple[str, str], list[_Rule]]:
    """The rules of every ``<style>`` element, indexed by their most selective part."""
    index: dict[tuple[str, str], list[_Rule]] = {}
    ignored: list[str] = []
    order = 0
    for element in root.iter():
        if not isinstance(element.tag, str) or _local(element.tag) != "style":
            continue
        if (element.get("type") or "text/css").strip().lower() != "text/css":
            continue
        for prelude, body in _css_blocks(_COMMENT.sub("", "".join(element.itertext()))):
            if prelude.startswith("@"):
                ignored.append(prelude.split()[0])
                continue
            declarations = _declarations(body)
            for selector in prelude.split(","):
                selector = selector.strip()
                m = _SELECTOR.fullmatch(selector)
                if not selector or not m:
                    ignored.append(selector)
                    continue
                if not declarations:
                    continue
                parts = re.findall(r"([.#])([\w-]+)", m.group(2))
                ids = frozenset(n for kind, n in parts if kind == "#")
                classes = frozenset(n for kind, n in parts if kind == ".")
                tag = None if m.group(1) in (None, "*") else m.group(1)
                order += 1
                rule = _Rule(tag, classes, ids, (len(ids), len(classes), tag is not None, order), declarations)
                index.setdefault(rule.key(), []).append(rule)
    if ignored:
        shown = ", ".join(sorted(set(ignored))[:5])
        warnings.append(
            f"{path}: <style>: {len(ignored)} selector(s) ignored ({shown}); "
            "only tag, .class and #id selectors are applied"
        )
    return index


def _opacity(value: str | None) -> float | None:
    """A CSS opacity (number or percentage) clamped to [0, 1]; None if absent or invalid."""
    if value is None:
        return None
    text = value.strip()
    scale = 100.0 if text.endswith("%") else 1.0
    try:
        number = float(text.rstrip("%")) / scale
    except ValueError:
        return None
    return min(max(number, 0.0), 1.0) if math.isfinite(number) else None


def _inherit(parent: dict[str, str], declared: dict[str, str]) -> dict[str, str]:
    """The inherited properties of an element; invalid values are ignored, as in CSS."""
    state = dict(parent)
    for name, initial in INHERITED.items():
        value = declared.get(name)
        if value is None:
            continue
        low = value.strip().lower()
        if low in ("inherit", "unset"):
            continue
        if low == "initial":
            state[name] = initial
        elif name == "fill-rule" and low not in ("nonzero", "evenodd"):
            continue
        elif name == "visibility" and low not in ("visible", "hidden", "collapse"):
            continue
        elif name == "fill-opacity" and _opacity(low) is None:
            continue
        else:
            state[name] = low
    return state


def _unfilled(state: dict[str, str]) -> bool:
    """Whether a renderer paints no fill: none, transparent, or a zero fill or colour alpha."""
    fill = state["fill"]
    if fill in ("none", "transparent") or _opacity(state["fill-opacity"]) == 0:
        return True
    hex_alpha = re.fullmatch(r"#(?:[0-9a-f]{3}([0-9a-f])|[0-9a-f]{6}([0-9a-f]{2}))", fill)
    if hex_alpha:
        return int(hex_alpha.group(1) or hex_alpha.group(2), 16) == 0
    colour = re.fullmatch(r"(?:rgba?|hsla?)\((.*)\)", fill)
    if colour:
        parts = re.split(r"[\s,/]+", colour.group(1).strip())
        return len(parts) == 4 and _opacity(parts[3]) == 0
    return False


def _hidden(declared: dict[str, str]) -> str | None:
    """Why an element and everything in it is not drawn, or None."""
    if (declared.get("display") or "").strip().lower() == "none":
        return 'display="none"'
    if _opacity(declared.get("opacity")) == 0:
        return 'opacity="0"'
    return None


@record
class _Item:
    """A drawn shape element; `state` is None for a <line>, which never has a fill area."""

    element: Element
    tag: str
    matrix: np.ndarray
    state: dict[str, str] | None


class _AreaWalk:
    """One pass over the drawn tree: shapes with their transforms and computed fill,
    containers with the range of shapes inside them, markers, ids."""

    def __init__(self, path: Path, root: Element) -> None:
        self.path = path
        self.warnings: list[str] = []
        self.rules = _stylesheet(root, path, self.warnings)
        self.tests = 0
        self.items: list[_Item] = []
        self.markers: list[tuple[Element, str, np.ndarray]] = []
        # id -> ("item", index) | ("group", element, tag, start, end) | ("marker" | "other",
        # element, tag) | ("hidden", element, tag, reason); the first element with an id wins.
        self.ids: dict[str, list] = {}
        self.hidden = 0
        self.ignored: dict[str, int] = {}  # <text>, <image>: drawn, but not shapes
        declared = self.declared(root, "svg")
        self.walk(root, np.eye(3), _inherit(INHERITED, declared), _hidden(declared))

    def declared(self, element: Element, tag: str) -> dict[str, str]:
        out = {name: element.get(name, "") for name in PROPERTIES if element.get(name) is not None}
        if self.rules:
            keys = [("", "*"), ("", tag), ("#", element.get("id") or "")]
            keys += [(".", c) for c in (element.get("class") or "").split()]
            candidates = sorted(
                (r for k in dict.fromkeys(keys) for r in self.rules.get(k, ())), key=lambda r: r.rank
            )
            self.tests += len(candidates)
            if self.tests > MAX_SELECTOR_TESTS:
                raise InputError(
                    f"{self.path}: <style> rules too costly to apply (more than {MAX_SELECTOR_TESTS} tests)"
                )
            for rule in candidates:
                if rule.matches(element, tag):
                    out.update(rule.declarations)
        out.update(_declarations(element.get("style") or ""))
        return out

    def note_id(self, element: Element, entry: list) -> None:
        ident = element.get("id")
        if ident is not None and ident not in self.ids:
            self.ids[ident] = entry

    def walk(self, node: Element, m: np.ndarray, state: dict[str, str], hidden: str | None) -> None:
        children = [c for c in node if isinstance(c.tag, str)]
        if _local(node.tag) == "switch":  # a renderer draws the first child it supports
            children = [c for c in children if c.get("requiredExtensions") is None][:1]
        for child in children:
            namespace = child.tag[1:].split("}", 1)[0] if child.tag.startswith("{") else None
            tag = _local(child.tag)
            if namespace not in (None, SVG_NS) or tag in SKIP:
                continue
            declared = self.declared(child, tag)
            reason = hidden or _hidden(declared)
            with np.errstate(over="ignore", invalid="ignore"):  # caught where the matrix is used
                cm = m @ _matrix(child.get("transform"), f"{self.path}: <{tag}>")
            if child.get(LABEL) is not None:  # markers count even when hidden
                self.markers.append((child, tag, cm))
                self.note_id(child, ["marker", child, tag])
                continue
            cs = _inherit(state, declared)
            if reason is None and cs["visibility"] != "visible" and tag not in CONTAINERS:
                reason = f'visibility="{cs["visibility"]}"'
            if reason is not None and (tag in AREA_TAGS or tag == "line"):
                self.hidden += 1
                self.note_id(child, ["hidden", child, tag, reason])
            elif tag in AREA_TAGS or tag == "line":
                self.note_id(child, ["item", len(self.items)])
                self.items.append(_Item(child, tag, cm, None if tag == "line" else cs))
            elif tag in CONTAINERS:
                if tag == "svg" and reason is None and any(child.get(a) for a in ("x", "y", "viewBox")):
                    self.warnings.append(
                        f"{self.path}: {_describe(child, tag)}: the viewport of a nested <svg> "
                        "(x, y, viewBox) is not applied"
                    )
                start = len(self.items)
                entry = ["hidden", child, tag, reason] if reason else ["group", child, tag, start, start]
                self.note_id(child, entry)
                self.walk(child, cm, cs, reason)
                if not reason:
                    entry[4] = len(self.items)
            elif reason is not None:
                self.note_id(child, ["hidden", child, tag, reason])
            else:
                self.note_id(child, ["other", child, tag])
                if tag == "use":
                    href = child.get("href") or child.get("{http://www.w3.org/1999/xlink}href") or ""
                    self.warnings.append(
                        f"{self.path}: {_describe(child, tag)} (href={href!r}) is not followed: what it "
                        "shows is not morphed (unlink the clone to morph it)"
                    )
                elif tag in ("text", "image"):
                    self.ignored[tag] = self.ignored.get(tag, 0) + 1

    def select(self, element_id: str | None) -> tuple[list[_Item], str | None, str | None]:
        """The items in scope, and the chosen element's description and tag (None, None
        for the whole file)."""
        if element_id is None:
            return self.items, None, None
        entry = self.ids.get(element_id)
        if entry is None:
            known = sorted(i for i, e in self.ids.items() if e[0] in ("item", "group"))
            shown = ", ".join(known[:MAX_LISTED_IDS]) or "none"
            if len(known) > MAX_LISTED_IDS:
                shown += f", and {len(known) - MAX_LISTED_IDS} more"
            raise InputError(f"{self.path}: no drawn shape or group with id {element_id!r} (ids: {shown})")
        kind = entry[0]
        if kind == "item":
            item = self.items[entry[1]]
            return [item], _describe(item.element, item.tag), item.tag
        element, tag = entry[1], entry[2]
        where = f"{self.path}: {_describe(element, tag)}"
        if kind == "group":
            return self.items[entry[3] : entry[4]], _describe(element, tag), tag
        if kind == "marker":
            raise InputError(f"{where} is a correspondence marker ({LABEL}), not a shape")
        if kind == "hidden":
            raise InputError(f"{where} is hidden ({entry[3]}): nothing of it is drawn")
        raise InputError(f"{where} is not a shape or group (path, polygon, polyline, rect, circle, ellipse, g)")

    def marker_centres(self) -> dict[str, np.ndarray]:
        out: dict[str, np.ndarray] = {}
        for element, tag, m in self.markers:
            name = element.get(LABEL, "").strip()
            where = f"{self.path}: {_describe(element, tag)}"
            centre = _marker_centre(element, tag)
            if not name:
                self.warnings.append(f"{where}: empty {LABEL}; marker ignored")
                continue
            if centre is None:
                self.warnings.append(
                    f"{where}: marker {name!r}: no centre known for <{tag}> (use a circle); ignored"
                )
                continue
            with np.errstate(all="ignore"):
                at = _apply(m, centre[None])[0]
            if not np.isfinite(at).all():
                raise InputError(f"{where}: marker {name!r}: centre is not finite after transforms")
            if name in out:
                self.warnings.append(f"{where}: marker {name!r} appears more than once; the last one counts")
            out[name] = at
        return out


def _plural(n: int, word: str) -> str:
    return f"{n} {word}" + ("" if n == 1 else "s")


def read_svg_areas(path: Path, element_id: str | None = None, tolerance: float = 0.1) -> SvgAreas:
    """The fill areas of `path`: of every filled element, or of the element `element_id`
    (a shape, or a group whose filled shapes are taken together).

    Parameters
    ----------
    path : Path
        The SVG file.
    element_id : str, optional
        The id of a shape or container element (``<g>``, ``<svg>``, ``<a>``).
    tolerance : float
        Greatest distance, in user units after transforms, of a flattened curve's chords
        from the curve.

    Returns
    -------
    SvgAreas

    Notes
    -----
    An element is filled as a renderer fills it: its ``fill`` (presentation attribute,
    ``<style>`` rules with tag, class or id selectors, ``style`` attribute, in rising
    priority; inherited; black by default) is not ``none``, ``transparent`` or of zero
    opacity. Every sub-path of a filled path, polygon, polyline, rect, circle or ellipse
    is an area boundary, closed implicitly; ``<line>`` never is. Elements under
    ``display="none"``, ``opacity="0"`` or ``visibility="hidden"``, inside ``<defs>`` and
    other non-drawn containers, or in foreign namespaces are left out; ``<use>`` is not
    followed (a warning names it). Markers count even when hidden.

    Raises
    ------
    InputError
        One line naming the file (and element) and the problem.
    """
    path = Path(path)
    if not tolerance > 0:
        raise InputError(f"{path}: flattening tolerance must be positive")
    root = _read_root(path)
    try:
        walk = _AreaWalk(path, root)
    except RecursionError:
        raise InputError(f"{path}: elements nested too deeply") from None
    chosen, label, tag = walk.select(element_id)
    scope = f"{path}: {label}" if label is not None else str(path)
    filled = [item for item in chosen if item.state is not None and not _unfilled(item.state)]
    if not filled:
        raise InputError(_nothing_filled(scope, chosen, tag, walk.hidden if label is None else 0))
    warnings = walk.warnings
    areas: list[tuple[list[np.ndarray], str]] = []
    kept: list[_Item] = []
    for item in filled:
        where = f"{path}: {_describe(item.element, item.tag)}"
        rings = _element_rings(item.element, item.tag, item.matrix, tolerance, where)
        if rings:
            assert item.state is not None
            areas.append((rings, item.state["fill-rule"]))
            kept.append(item)
        elif len(filled) == 1:
            raise InputError(f"{where}: fewer than 3 distinct points")
        else:
            warnings.append(f"{where}: no sub-path with 3 or more distinct points; skipped")
    if not areas:
        raise InputError(f"{scope}: no filled shape has 3 or more distinct points")
    if len(chosen) > len(filled):
        warnings.append(
            f"{scope}: {_plural(len(chosen) - len(filled), 'stroke-only element')} ignored "
            "(polymorph morphs fill areas)"
        )
    for what, count in walk.ignored.items():
        advice = "convert text to paths to morph it" if what == "text" else "only vector shapes are morphed"
        warnings.append(f"{path}: {_plural(count, f'<{what}> element')} ignored ({advice})")
    if label is not None and tag in AREA_TAGS:
        description = label
    elif label is not None:
        description = f"{label} ({_plural(len(areas), 'filled element')})"
    elif len(kept) == 1:
        description = _describe(kept[0].element, kept[0].tag)
    else:
        description = _plural(len(areas), "filled element")
    return SvgAreas(areas=areas, markers=walk.marker_centres(), warnings=warnings, description=description)


def _nothing_filled(scope: str, chosen: list[_Item], tag: str | None, hidden: int) -> str:
    """The message for a scope without a filled shape."""
    lines = sum(item.state is None for item in chosen)
    unfilled = len(chosen) - lines
    if tag in AREA_TAGS:
        return f'{scope} is stroke-only (fill="none"); polymorph morphs fill areas'
    if tag == "line":
        return f"{scope} is a <line>, which has no fill area; polymorph morphs fill areas"
    if not chosen:
        inside = " inside" if tag is not None else ""
        also = f"; {hidden} hidden" if hidden else ""
        return f"{scope}: no shape{inside} to morph (path, polygon, polyline, rect, circle or ellipse){also}"
    parts = []
    if unfilled:
        verb = "is" if unfilled == 1 else "are"
        parts.append(f'{_plural(unfilled, "element")} {verb} stroke-only (fill="none")')
    if lines:
        parts.append(f"{_plural(lines, '<line>')} (no fill area)")
    return f"{scope}: no filled shape: {' and '.join(parts)}; polymorph morphs fill areas"
