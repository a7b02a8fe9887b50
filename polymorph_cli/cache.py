"""Content-addressed on-disk store of polygon representations (stage 2, the expensive part).

An entry is an .npz file (loaded with allow_pickle=False: plain arrays, never unpickled)
named by a hash of the ring's vertex bytes, every parameter that changes the result and
the algorithm version. It carries a SHA-256 of its own arrays, so a truncated or corrupt
entry is detected, reported and recomputed. Writes go to a temporary file that is then
renamed, so concurrent runs (make -j) never see half an entry.
"""

from __future__ import annotations

import hashlib
import io
import os
import sys
import zipfile
from collections.abc import Callable
from pathlib import Path

import numpy as np

from .core.pipeline import represent
from .core.representation import Representation
from .io import atomic
from .types import ALGORITHM_VERSION, FloatArray, MorphParams

SUFFIX = ".rep.npz"
_FIELDS = ("vectors", "inward", "centroid", "steps", "points", "key")


def default_dir() -> Path:
    env = os.environ.get("POLYMORPH_CACHE_DIR")
    if env:
        return Path(env)
    if sys.platform == "darwin":
        return Path.home() / "Library" / "Caches" / "polymorph"
    if os.name == "nt":
        return Path(os.environ.get("LOCALAPPDATA", Path.home() / "AppData" / "Local")) / "polymorph" / "cache"
    return Path(os.environ.get("XDG_CACHE_HOME", Path.home() / ".cache")) / "polymorph"


def entry_key(points: FloatArray, params: MorphParams) -> str:
    h = hashlib.sha256()
    h.update(f"polymorph-representation/{ALGORITHM_VERSION}/{params.cache_key()}/".encode())
    h.update(np.ascontiguousarray(points, dtype="<f8").tobytes())
    return h.hexdigest()[:32]


def _digest(arrays: dict[str, np.ndarray]) -> str:
    h = hashlib.sha256()
    for name in _FIELDS:
        a = np.ascontiguousarray(arrays[name])
        h.update(name.encode() + str(a.dtype).encode() + str(a.shape).encode() + a.tobytes())
    return h.hexdigest()


def encode(rep: Representation, points: FloatArray, key: str) -> bytes:
    arrays = {
        "vectors": rep.vectors,
        "inward": rep.inward,
        "centroid": np.array(rep.centroid, dtype=np.complex128),
        "steps": np.array(rep.steps, dtype=np.int64),
        "points": np.asarray(points, dtype=np.float64),
        "key": np.frombuffer(key.encode(), dtype=np.uint8),
    }
    buf = io.BytesIO()
    np.savez(buf, checksum=np.frombuffer(_digest(arrays).encode(), dtype=np.uint8), **arrays)
    return buf.getvalue()


class CorruptEntry(Exception):
    pass


def decode(data: bytes) -> tuple[Representation, FloatArray, str]:
    """Representation, ring points and key from an entry's bytes; CorruptEntry if damaged."""
    try:
        with np.load(io.BytesIO(data), allow_pickle=False) as npz:
            arrays = {name: npz[name] for name in _FIELDS}
            checksum = npz["checksum"].tobytes().decode()
    except (zipfile.BadZipFile, KeyError, ValueError, OSError, EOFError, UnicodeDecodeError) as exc:
        raise CorruptEntry(str(exc) or type(exc).__name__) from None
    if checksum != _digest(arrays):
        raise CorruptEntry("checksum mismatch")
    rep = Representation(
        centroid=complex(arrays["centroid"]),
        vectors=arrays["vectors"],
        inward=arrays["inward"],
        steps=int(arrays["steps"]),
    )
    return rep, arrays["points"], arrays["key"].tobytes().decode()


class RepresentationCache:
    """`represent` with a disk cache in `directory`; `warn` receives one-line warnings."""

    def __init__(self, directory: Path, warn: Callable[[str], None] = lambda m: None) -> None:
        self.directory = Path(directory)
        self.warn = warn
        self.hits = 0
        self.misses = 0

    def path_for(self, key: str) -> Path:
        return self.directory / f"{key}{SUFFIX}"

    def represent(self, points: FloatArray, params: MorphParams) -> Representation:
        key = entry_key(points, params)
        path = self.path_for(key)
        try:
            data = path.read_bytes()
        except FileNotFoundError:
            data = None
        except OSError as exc:
            self.warn(f"cache entry {path} unreadable ({exc.strerror}); recomputing")
            data = None
        if data is not None:
            try:
                rep, stored, stored_key = decode(data)
                if stored_key == key and np.array_equal(stored, points):
                    self.hits += 1
                    return rep
                self.warn(f"cache entry {path} does not match its key; recomputing")
            except CorruptEntry as exc:
                self.warn(f"cache entry {path} is corrupt ({exc}); recomputing")
        self.misses += 1
        rep = represent(points, params)
        try:
            self.directory.mkdir(parents=True, exist_ok=True)
            atomic.write_bytes(path, encode(rep, points, key))
        except Exception as exc:  # a cache that cannot be written must not fail the morph
            self.warn(f"cannot write cache entry in {self.directory}: {exc}")
        return rep


def info(directory: Path) -> tuple[int, int]:
    """(entries, bytes) in the cache directory."""
    entries = list(Path(directory).glob(f"*{SUFFIX}")) if Path(directory).is_dir() else []
    return len(entries), sum(p.stat().st_size for p in entries)


def clear(directory: Path) -> int:
    """Remove every entry (and stray temporary files); the number of entries removed."""
    if not Path(directory).is_dir():
        return 0
    removed = 0
    for p in Path(directory).glob(f"*{SUFFIX}"):
        p.unlink(missing_ok=True)
        removed += 1
    for p in Path(directory).glob(".*.tmp"):
        p.unlink(missing_ok=True)
    return removed
