"""JSON case, polygon and frames files."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import numpy as np

from ..errors import InputError
from ..types import FloatArray

FRAMES_FORMAT = "polymorph-frames"
FRAMES_VERSION = 1
EXACT = "exact"  # --precision: shortest round-trip decimals


def _load(path: Path) -> Any:
    try:
        text = Path(path).read_text(encoding="utf-8")
    except FileNotFoundError:
        raise InputError(f"{path}: no such file") from None
    except (OSError, UnicodeDecodeError) as exc:
        raise InputError(f"{path}: cannot read: {getattr(exc, 'strerror', None) or exc}") from None
    try:
        return json.loads(text)
    except json.JSONDecodeError as exc:
        raise InputError(f"{path}: not valid JSON: {exc.msg} at line {exc.lineno} column {exc.colno}") from None
    except RecursionError:
        raise InputError(f"{path}: not usable JSON: arrays or objects nested too deeply") from None
    except ValueError as exc:  # e.g. an integer literal of more digits than Python converts
        raise InputError(f"{path}: not valid JSON: {' '.join(str(exc).split())[:120]}") from None


def _vertices(value: Any, where: str) -> list:
    ok = isinstance(value, list) and all(
        isinstance(v, list) and len(v) == 2 and all(_is_number(c) for c in v) for v in value
    )
    if not ok:
        raise InputError(f"{where}: expected a list of [x, y] number pairs")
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


def read_case(path: Path) -> tuple[list, list, list[list[int]] | None]:
    """A case file: {"source": [[x, y], ...], "target": [...], "correspondence": [[i, j], ...]}."""
    data = _load(path)
    if not isinstance(data, dict) or "source" not in data or "target" not in data:
        raise InputError(f"{path}: a case file needs \"source\" and \"target\" vertex lists")
    source = _vertices(data["source"], f"{path}: source")
    target = _vertices(data["target"], f"{path}: target")
    pairs = parse_pairs_value(data.get("correspondence"), str(path))
    return source, target, pairs


def read_polygon(path: Path) -> list:
    """A polygon file: {"polygon": [[x, y], ...]} or a bare [[x, y], ...]."""
    data = _load(path)
    if isinstance(data, dict):
        if "polygon" not in data:
            raise InputError(f"{path}: a polygon file needs a \"polygon\" vertex list")
        data = data["polygon"]
    return _vertices(data, str(path))


def rounded(a: FloatArray, precision: int) -> list:
    """Nested lists rounded to `precision` decimals, -0.0 folded into 0.0."""
    return (np.round(np.asarray(a, dtype=np.float64), precision) + 0.0).tolist()


def format_frames(frames: FloatArray, precision: int | str) -> str:
    """(F, M, 2) frames as a JSON array with exactly `precision` decimals per number, or
    with precision EXACT the shortest decimal of each that reads back to the same double.

    One %-format per frame keeps this fast for large frames; rounding first (and adding
    0.0, which turns -0.0 into 0.0) makes the text the same on every machine."""
    if precision == EXACT:
        # Python's float repr is the shortest round-trip decimal, the same everywhere.
        exact = np.asarray(frames, dtype=np.float64) + 0.0
        return json.dumps(exact.tolist(), separators=(",", ":"), allow_nan=False)
    assert isinstance(precision, int)
    frames = np.round(np.asarray(frames, dtype=np.float64), precision) + 0.0
    num = f"%.{precision}f"
    row = "[" + ",".join([f"[{num},{num}]"] * frames.shape[1]) + "]"
    return "[" + ",".join(row % tuple(f.ravel()) for f in frames) + "]"


def frames_document(
    times: FloatArray, frames: FloatArray, precision: int | str, extra: dict[str, Any]
) -> str:
    head = {
        "format": FRAMES_FORMAT,
        "version": FRAMES_VERSION,
        **extra,
        "t": (np.asarray(times, dtype=np.float64) + 0.0).tolist() if precision == EXACT else rounded(times, 12),
    }
    text = json.dumps(head, separators=(",", ":"))
    return text[:-1] + ',"frames":' + format_frames(frames, precision) + "}\n"


def read_frames(path: Path) -> tuple[FloatArray, FloatArray, dict[str, Any]]:
    data = _load(path)
    if not isinstance(data, dict) or data.get("format") != FRAMES_FORMAT:
        raise InputError(f"{path}: not a {FRAMES_FORMAT} file")
    try:
        t = np.array(data["t"], dtype=np.float64)
        frames = np.array(data["frames"], dtype=np.float64)
    except (KeyError, TypeError, ValueError, OverflowError):
        raise InputError(f"{path}: malformed frames file") from None
    if frames.ndim != 3 or frames.shape[2] != 2 or t.ndim != 1 or len(t) != len(frames):
        raise InputError(f"{path}: malformed frames file")
    if not (np.isfinite(frames).all() and np.isfinite(t).all()):
        raise InputError(f"{path}: malformed frames file (a non-finite number)")
    return t, frames, data
