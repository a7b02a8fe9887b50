"""JSON case, polygon and frames files."""

from __future__ import annotations

import itertools
import json
from collections.abc import Iterable, Iterator
from pathlib import Path
from typing import Any

import numpy as np

from ..errors import InputError
from ..types import FloatArray

FRAMES_FORMAT = "polymorph-frames"
FRAMES_VERSION = 1  # one ring: "frames" is [frame][vertex][x, y]
RINGS_VERSION = 2  # several rings: "frames" is [frame][ring][vertex][x, y], described by "rings"
EXACT = "exact"  # --precision: shortest round-trip decimals


#: Input files larger than this are refused: a device such as /dev/zero never ends.
READ_AT_MOST = 2**30


def read_input(path: Path) -> bytes:
    """The bytes of the input file `path`, or one InputError naming it."""
    try:
        with open(path, "rb") as fh:
            data = fh.read(READ_AT_MOST + 1)
    except FileNotFoundError:
        raise InputError(f"{path}: no such file") from None
    except OSError as exc:  # a directory, no permission
        raise InputError(f"{path}: cannot read: {exc.strerror or exc}") from None
    if len(data) > READ_AT_MOST:
        raise InputError(f"{path}: refused: larger than {READ_AT_MOST // 2**20} MB")
    return data


def _load(path: Path) -> Any:
    try:
        text = read_input(path).decode("utf-8-sig")  # (a byte-order mark, as some editors write)
    except UnicodeDecodeError as exc:
        raise InputError(f"{path}: cannot read: {exc}") from None
    try:
        return json.loads(text)
    except json.JSONDecodeError as exc:
        raise InputError(f"{path}: not valid JSON: {exc.msg} at line {exc.lineno} column {exc.colno}") from None
    except RecursionError:
        raise InputError(f"{path}: not usable JSON: arrays or objects nested too deeply") from None
    except ValueError as exc:  # e.g. an integer literal of more digits than Python converts
        raise InputError(f"{path}: not valid JSON: {' '.join(str(exc).split())[:120]}") from None


_NUMBER_TYPES = {int, float}


def _vertices(value: Any, where: str) -> list:
    # Exact types first (all a JSON parser makes), by maps that run in C: ten times faster
    # than a loop over the pairs on a large ring; the general test only where that fails.
    ok = isinstance(value, list) and (
        (set(map(type, value)) <= {list} and set(map(len, value)) <= {2}
         and set(map(type, itertools.chain.from_iterable(value))) <= _NUMBER_TYPES)
        or all(isinstance(v, list) and len(v) == 2 and all(_is_number(c) for c in v) for v in value)
    )
    if not ok:
        raise InputError(f"{where}: expected a list of [x, y] number pairs")
    if not value:
        raise InputError(f"{where}: no vertices (a ring needs at least 3)")
    return value


def _is_number(c: Any) -> bool:
    return isinstance(c, (int, float)) and not isinstance(c, bool)


def parse_pairs_value(value: Any, where: str) -> list[list[int]] | None:
    if value is None:
        return None
    ok = isinstance(value, list) and all(
        isinstance(p, list) and len(p) == 2 and all(isinstance(i, int) and not isinstance(i, bool) for i in p)
        for p in value
    )
    if not ok:
        raise InputError(f"{where}: correspondence must be a list of [source, target] index pairs")
    check_index_size(value, where)
    return value or None


def check_index_size(pairs: list[list[int]], where: str) -> None:
    """Refuse indices no polygon can have (they would overflow the integer arrays)."""
    for pair in pairs:
        for i in pair:
            if abs(i) > 2**62:
                raise InputError(f"{where}: correspondence index {i:.3g} is out of range")


def _depth(value: Any) -> int:
    """Nesting depth of the first elements: 1 for [x, y], 2 for a ring, 3 for a polygon with
    holes, 4 for a list of polygons."""
    depth = 0
    while isinstance(value, list) and value:
        value, depth = value[0], depth + 1
    return depth if _is_number(value) else 0


def shape_value(value: Any, where: str) -> list | list[list[list]]:
    """A ring [[x, y], ...] (returned as is), or the parts of a shape as GeoJSON nests
    Polygon and MultiPolygon coordinates: a polygon [[outer], [hole], ...] or a list of
    polygons, returned as a list of parts, each a list of rings."""
    depth = _depth(value)
    if depth == 3:
        value = [value]
    elif depth != 4:
        return _vertices(value, where)
    if not all(isinstance(part, list) and part for part in value):
        raise InputError(f"{where}: a shape is a list of polygons, each a list of rings")
    return [[_vertices(ring, f"{where}: part {p} ring {r}") for r, ring in enumerate(part)]
            for p, part in enumerate(value)]


#: The "type" of a GeoJSON document's top-level object.
_GEOJSON_TYPES = {"FeatureCollection", "Feature", "GeometryCollection", "Polygon", "MultiPolygon"}


def _geojson_hint(data: Any) -> str:
    """A hint for GeoJSON given a name that is read as polymorph's JSON."""
    if isinstance(data, dict) and data.get("type") in _GEOJSON_TYPES:
        return " (this looks like GeoJSON: name the file .geojson)"
    return ""


def is_ring(value: list) -> bool:
    """Whether a `shape_value` result is a single ring (not a list of parts)."""
    return _depth(value) == 2


def read_case(path: Path) -> tuple[list, list, list[list[int]] | None]:
    """A case file: {"source": S, "target": T, "correspondence": [[i, j], ...]}, S and T
    each a ring or the parts of a shape (see `shape_value`)."""
    data = _load(path)
    if not isinstance(data, dict) or "source" not in data or "target" not in data:
        raise InputError(f"{path}: a case file needs \"source\" and \"target\" vertex lists{_geojson_hint(data)}")
    source = shape_value(data["source"], f"{path}: source")
    target = shape_value(data["target"], f"{path}: target")
    pairs = parse_pairs_value(data.get("correspondence"), str(path))
    return source, target, pairs


def read_polygon(path: Path) -> list:
    """A polygon file: {"polygon": S} or a bare S, S a ring or the parts of a shape."""
    data = _load(path)
    if isinstance(data, dict):
        if "polygon" not in data:
            raise InputError(f"{path}: a polygon file needs a \"polygon\" vertex list{_geojson_hint(data)}")
        data = data["polygon"]
    return shape_value(data, str(path))


def rounded(a: FloatArray, precision: int) -> list:
    """Nested lists rounded to `precision` decimals, -0.0 folded into 0.0."""
    return (np.round(np.asarray(a, dtype=np.float64), precision) + 0.0).tolist()


def _frame_text(frame: FloatArray, precision: int | str, sizes: tuple[int, ...] | None) -> str:
    """One (M, 2) frame as JSON text: a list of [x, y], or of rings with `sizes`."""
    if precision == EXACT:
        # Python's float repr is the shortest round-trip decimal, the same everywhere.
        exact = np.asarray(frame, dtype=np.float64) + 0.0
        nested = exact.tolist() if sizes is None else [r.tolist() for r in np.split(exact, np.cumsum(sizes)[:-1])]
        return json.dumps(nested, separators=(",", ":"), allow_nan=False)
    assert isinstance(precision, int)
    fixed = np.round(np.asarray(frame, dtype=np.float64), precision) + 0.0
    if sizes is None:
        return _points_text(fixed, precision)
    return "[" + ",".join(_points_text(ring, precision) for ring in np.split(fixed, np.cumsum(sizes)[:-1])) + "]"


#: Scaled values below this are whole numbers a double holds exactly, with room to spare:
#: their digits are exactly what %-formatting prints.
_EXACT_SCALED = 2.0**50
#: Frames of fewer points are %-formatted: below about this many the array's set-up costs more.
_FORMATTED_BELOW = 128


def _points_text(fixed: FloatArray, precision: int) -> str:
    """(n, 2) values already rounded to `precision` decimals as "[[x,y],...]", the same
    text as "%.{precision}f" of each, built as one character array: %-formatting takes a
    quarter of a microsecond per number, a seventh of a 200k-vertex morph's time."""
    scaled = np.rint(fixed.reshape(-1) * 10.0**precision)
    if len(fixed) < _FORMATTED_BELOW or not np.abs(scaled).max() < _EXACT_SCALED:
        num = f"%.{precision}f"
        return ("[" + ",".join([f"[{num},{num}]"] * len(fixed)) + "]") % tuple(fixed.reshape(-1).tolist())
    top = int(np.abs(scaled).max())
    places = max(len(str(top)), precision + 1)  # the units digit and the decimals always
    point = 1 if precision else 0
    width = 1 + places + point  # sign, digits, decimal point
    # Columns of characters, one per number (x0, y0, x1, ...), right-aligned; what a
    # number does not use (leading zeros, a positive sign) is NUL, dropped at the end in
    # one pass (a third of the time of a mask).
    chars = np.empty((width, len(scaled)), dtype=np.uint8)
    kind = np.uint32 if top < 2**32 else np.uint64  # (a division in 32 bits is twice as fast)
    rest = np.abs(scaled).astype(kind)
    ten = kind(10)
    digit = np.empty_like(rest)
    for k in range(places):  # by ten: numpy divides by a scalar with a multiplication
        above = rest // ten
        np.multiply(above, ten, out=digit)
        np.subtract(rest, digit, out=digit)
        digit += kind(ord("0"))
        if k > precision:
            digit *= rest != 0  # a leading zero
        chars[width - 1 - k - (point if k >= precision else 0)] = digit
        rest = above
    if precision:
        chars[width - 1 - precision] = ord(".")
    np.multiply(scaled < 0, np.uint8(ord("-")), out=chars[0])
    # "[", then per point "[" x "," y "]" "," with the last "," a "]"
    buffer = np.empty(1 + len(fixed) * (2 * width + 4), dtype=np.uint8)
    buffer[0] = ord("[")
    line = buffer[1:].reshape(len(fixed), 2 * width + 4)
    line[:, 0], line[:, width + 1], line[:, -2], line[:, -1] = ord("["), ord(","), ord("]"), ord(",")
    line[:, 1:width + 1] = chars[:, 0::2].T
    line[:, width + 2:-2] = chars[:, 1::2].T
    line[-1, -1] = ord("]")
    return buffer.tobytes().translate(None, b"\0").decode("ascii")


def format_frames(frames: FloatArray, precision: int | str, sizes: tuple[int, ...] | None = None) -> str:
    """(F, M, 2) frames as a JSON array with exactly `precision` decimals per number, or
    with precision EXACT the shortest decimal of each that reads back to the same double.

    One %-format per frame keeps this fast for large frames; rounding first (and adding
    0.0, which turns -0.0 into 0.0) makes the text the same on every machine."""
    return "[" + ",".join(_frame_text(f, precision, sizes) for f in frames) + "]"


def frames_chunks(
    times: FloatArray, frames: Iterable[FloatArray], precision: int | str, extra: dict[str, Any],
    sizes: tuple[int, ...] | None = None,
) -> Iterator[str]:
    """The frames file piece by piece, a frame at a time (so it can be written while the
    frames are made): version 1 for one ring, version 2 (rings nested) with `sizes`."""
    head = {
        "format": FRAMES_FORMAT,
        "version": FRAMES_VERSION if sizes is None else RINGS_VERSION,
        **extra,
        "t": (np.asarray(times, dtype=np.float64) + 0.0).tolist() if precision == EXACT else rounded(times, 12),
    }
    yield json.dumps(head, separators=(",", ":"))[:-1] + ',"frames":['
    for k, frame in enumerate(frames):
        yield ("," if k else "") + _frame_text(frame, precision, sizes)
    yield "]}\n"


def frames_document(
    times: FloatArray, frames: Iterable[FloatArray], precision: int | str, extra: dict[str, Any],
    sizes: tuple[int, ...] | None = None,
) -> str:
    """The whole frames file (see `frames_chunks`)."""
    return "".join(frames_chunks(times, frames, precision, extra, sizes))


def read_frames(path: Path) -> tuple[FloatArray, FloatArray, dict[str, Any]]:
    """(t, frames (F, N, 2), the document); a version 2 file's rings are stored one after
    another, their sizes in the document's "ring_sizes"."""
    data = _load(path)
    if not isinstance(data, dict) or data.get("format") != FRAMES_FORMAT:
        raise InputError(f"{path}: not a {FRAMES_FORMAT} file")
    version = data.get("version", FRAMES_VERSION)
    if version not in (FRAMES_VERSION, RINGS_VERSION):
        raise InputError(f"{path}: a frames file of version {version!r}; this reads versions 1 and 2")
    try:
        # Numbers only: numpy would read "0" and true as numbers too.
        if not (isinstance(data["t"], list) and all(map(_is_number, data["t"]))):
            raise ValueError("t")
        t = np.array(data["t"], dtype=np.float64)
        raw = data["frames"]
        if not isinstance(raw, list):
            raise ValueError("frames")
        if version == RINGS_VERSION:
            sizes = [len(r) for r in raw[0]] if raw else []
            if any([len(r) for r in f] != sizes for f in raw):
                raise ValueError("rings differ between frames")
            points = [[xy for ring in f for xy in _vertices(ring, "")] for f in raw]
            data["ring_sizes"] = sizes
        else:
            points = [_vertices(f, "") for f in raw]
        frames = np.array(points, dtype=np.float64)
    except (KeyError, TypeError, ValueError, OverflowError, InputError):
        raise InputError(f"{path}: malformed frames file") from None
    if frames.ndim != 3 or frames.shape[2] != 2 or frames.shape[1] < 3 or t.ndim != 1 or len(t) != len(frames):
        raise InputError(f"{path}: malformed frames file")
    if not (np.isfinite(frames).all() and np.isfinite(t).all()):
        raise InputError(f"{path}: malformed frames file (a non-finite number)")
    if not ((t >= 0.0) & (t <= 1.0)).all():
        raise InputError(f"{path}: malformed frames file (a t outside 0 to 1)")
    from ..core.ring import MAX_COORDINATE

    if frames.size and not np.abs(frames).max() <= MAX_COORDINATE:  # (the figures would overflow)
        raise InputError(f"{path}: malformed frames file (a coordinate beyond ±{MAX_COORDINATE:g})")
    return t, frames, data
