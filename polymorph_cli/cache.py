"""Content-addressed on-disk store of polygon representations (stage 2, the expensive part).

An entry is a file of plain numeric arrays (io.arrays: read in place, never unpickled)
named by a hash of the ring's vertex bytes, every parameter that changes the result and
the algorithm version. It carries a SHA-256 of its own arrays, so a truncated or corrupt
entry is detected, reported and recomputed. Writes go to a temporary file that is then
renamed, so concurrent runs (make -j) never see half an entry.
"""

from __future__ import annotations

import contextlib
import functools
import io
import os
import re
import stat
import sys
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import TYPE_CHECKING, BinaryIO

import numpy as np

from . import records
from .core.digest import digest
from .core.pipeline import Prepared, Represent, prepare, represent
from .core.representation import Representation
from .core.ring import MAX_COORDINATE
from .io import arrays as arrays_file
from .io import atomic
from .types import ALGORITHM_VERSION, FloatArray, MorphParams

if TYPE_CHECKING:
    import hashlib
    from concurrent.futures import Future, ThreadPoolExecutor

SUFFIX = ".rep.arrays"
#: Rings with fewer vertices are computed, not stored: that takes less time than reading
#: an entry and the imports reading one needs (comb-to-hand's 21 and 39 vertices: 23 ms to
#: prepare, 32 ms stored). Above it reading wins: S-to-2's 148 and 79, 39 ms against 20.
CACHED_FROM = 100
PAIR_SUFFIX = ".pair.arrays"
REPAIR_SUFFIX = ".fold.arrays"
#: Entries of earlier versions (.npz archives): never read, but counted, trimmed and
#: cleared as the cache's own.
LEGACY_SUFFIXES = {".rep.npz": SUFFIX, ".pair.npz": PAIR_SUFFIX, ".fold.npz": REPAIR_SUFFIX}
#: The cache's size limit in megabytes unless $POLYMORPH_CACHE_LIMIT_MB says otherwise: past
#: it, writing an entry removes the least recently used ones, down to TRIM_TO of it.
LIMIT_MB = 4000
TRIM_TO = 0.8
STALE_TEMPORARY = 3600  # seconds after which a temporary file counts as a killed run's
#: Bumped when the entry layout changes, so old entries are misses, not corrupt entries.
FORMAT = 3
# Every field of Representation is stored as "rep_<name>", whatever the fields are, so a
# change of the representation needs no change here.
_REP_FIELDS = tuple(f.name for f in records.fields(Representation))
_FIELDS = (*(f"rep_{name}" for name in _REP_FIELDS), "points", "key")


def default_dir() -> Path:
    env = os.environ.get("POLYMORPH_CACHE_DIR")
    if env:
        return Path(env)
    if sys.platform == "darwin":
        return Path.home() / "Library" / "Caches" / "polymorph"
    if os.name == "nt":
        return Path(os.environ.get("LOCALAPPDATA", Path.home() / "AppData" / "Local")) / "polymorph" / "cache"
    return Path(os.environ.get("XDG_CACHE_HOME", Path.home() / ".cache")) / "polymorph"


def directory_problem(directory: Path) -> str | None:
    """Why `directory` cannot hold the cache (it need not exist yet), or None."""
    try:
        if not stat.S_ISDIR(os.stat(directory).st_mode):
            return "not a directory"
    except FileNotFoundError:
        return None
    except OSError as exc:  # a file on its way there, a name too long
        return (exc.strerror or str(exc)).lower()
    return None


def entry_key(points: FloatArray, params: MorphParams) -> str:
    """A representation's key: the ring's vertices, the parameters of stage 2, the algorithm
    version and the code (`_code_digest`: another version's entries are misses)."""
    import hashlib  # here: loading OpenSSL costs a --no-cache run 5 ms of start-up

    h = hashlib.sha256()
    code = _code_digest() or "no source"
    h.update(f"polymorph-representation/{ALGORITHM_VERSION}/{FORMAT}/{params.representation_key()}/{code}/".encode())
    h.update(np.ascontiguousarray(points, dtype="<f8").tobytes())
    return h.hexdigest()[:32]


def _digest(arrays: dict[str, np.ndarray]) -> str:
    import hashlib

    h = hashlib.sha256()
    for name in _FIELDS:
        _feed(h, name, arrays[name])
    return h.hexdigest()


def _digest_one(name: str, a: np.ndarray) -> str:
    import hashlib

    h = hashlib.sha256()
    _feed(h, name, a)
    return h.hexdigest()


def _feed(h: "hashlib._Hash", name: str, a: np.ndarray) -> None:
    """Hash the name, dtype, shape and bytes of `a`, its buffer read in place (a large
    entry's copies cost as much as the hash). Not core.digest: .rep files written by
    earlier versions carry checksums made this way."""
    a = np.ascontiguousarray(a)
    h.update(name.encode() + str(a.dtype).encode() + str(a.shape).encode())
    h.update(memoryview(a.reshape(-1)).cast("B"))


def encode(rep: Representation, points: FloatArray, key: str, extra: dict | None = None) -> bytes:
    """Entry bytes; `extra` arrays (e.g. the input vertices of a .rep file) ride along,
    covered by the checksum too."""
    buf = io.BytesIO()
    _saver(_entry_arrays(rep, points, key, extra))(buf)
    return buf.getvalue()


def _entry_arrays(rep: Representation, points: FloatArray, key: str, extra: dict | None = None) -> dict[str, np.ndarray]:
    arrays = {f"rep_{name}": np.asarray(getattr(rep, name)) for name in _REP_FIELDS}
    arrays["points"] = np.asarray(points, dtype=np.float64)
    arrays["key"] = np.frombuffer(key.encode(), dtype=np.uint8)
    extras = {f"extra_{k}": np.asarray(v) for k, v in (extra or {}).items()}
    digest = _digest(arrays) + "".join(_digest_one(k, v) for k, v in sorted(extras.items()))
    return {"checksum": np.frombuffer(digest.encode(), dtype=np.uint8), **arrays, **extras}


def _saver(arrays: dict[str, np.ndarray]) -> Callable[[BinaryIO], None]:
    """What writes `arrays` into a file (straight into the entry's temporary file: a
    200k-vertex ring's 160 MB entry made in memory first took 0.2 s more)."""
    return lambda fh: arrays_file.write(fh, arrays)


class CorruptEntry(Exception):
    pass


def _members(data: bytes | bytearray, names: tuple[str, ...] | None = None) -> dict[str, np.ndarray]:
    """The arrays `names` (None: all) of an entry's bytes (or of an .npz archive, as .rep
    files of earlier versions are); CorruptEntry if damaged. Views of `data` if it is a
    bytearray, else of a copy (loaded arrays are writable, as np.load made them)."""
    if not data.startswith(b"PK"):  # (np.load would read it as .npy or a pickle, and say so)
        try:
            return arrays_file.read(data if isinstance(data, bytearray) else bytearray(data), names)
        except arrays_file.BadArrays as exc:
            raise CorruptEntry(str(exc)) from None
    try:
        with np.load(io.BytesIO(data), allow_pickle=False) as npz:
            return {name: npz[name] for name in (npz.files if names is None else names)}
    except Exception as exc:
        # Damaged bytes reach zipfile's and numpy's parsers, which raise far more than
        # BadZipFile and ValueError (one flipped bit: NotImplementedError for an unknown
        # compression, RuntimeError for an "encrypted" member, tokenize.TokenError from
        # an array header); whatever they raise, the entry is corrupt.
        raise CorruptEntry(str(exc) or type(exc).__name__) from None


def decode(data: bytes | bytearray, extra: tuple[str, ...] = ()) -> tuple:
    """Representation, ring points and key from an entry's bytes, then the `extra` arrays
    asked for; CorruptEntry if damaged."""
    found = _members(data, (*_FIELDS, *(f"extra_{k}" for k in extra), "checksum"))
    checksum = found.pop("checksum").tobytes().decode(errors="replace")
    arrays = {name: found[name] for name in _FIELDS}
    extras = {f"extra_{k}": found[f"extra_{k}"] for k in extra}
    want = _digest(arrays) + "".join(_digest_one(k, v) for k, v in sorted(extras.items()))
    if checksum != want:
        raise CorruptEntry("checksum mismatch")
    n = len(arrays["points"])
    values = {}
    for name in _REP_FIELDS:
        a = arrays[f"rep_{name}"]
        # A file with a valid checksum may still be made up: per-vertex arrays must match
        # the ring, and every number be finite, or the core would fail far from here.
        if a.dtype.kind in "biufc" and not np.isfinite(a).all():
            raise CorruptEntry(f"{name} is not finite")
        if a.ndim and len(a) != n:
            raise CorruptEntry(f"{name} has {len(a)} rows for {n} vertices")
        values[name] = a.item() if a.ndim == 0 else a  # scalars back to Python numbers
    vectors, along = np.asarray(values["vectors"]), np.asarray(values["along"])
    if vectors.ndim != 2 or vectors.shape[1] < 1 or along.shape != vectors.shape:
        raise CorruptEntry(f"vectors {vectors.shape} and along {along.shape} do not make levels")
    points = arrays["points"]
    kinds = {"points": (points, "f"), "vectors": (vectors, "c"), "along": (along, "f")}
    if any(a.dtype.kind != kind or a.dtype.itemsize != 8 * (1 + (kind == "c")) for a, kind in kinds.values()):
        raise CorruptEntry("an array is not of double precision numbers")
    if not (isinstance(values["centroid"], complex) and isinstance(values["steps"], int)):
        raise CorruptEntry("the centroid or the step count is not a number of its kind")
    # Every vector is a motion of the ring's evolution, within its extent (a made-up one
    # 1e150 times too long overflows to NaN frames).
    reach = 4.0 * float(np.hypot(*np.ptp(points, axis=0))) if points.ndim == 2 and len(points) else 0.0
    if not (np.abs(points).max(initial=0.0) <= MAX_COORDINATE and np.abs(vectors).max(initial=0.0) <= reach
            and np.abs(along).max(initial=0.0) <= reach and abs(values["centroid"]) <= MAX_COORDINATE):
        raise CorruptEntry("its vectors do not fit its ring")
    if not (isinstance(values["noise"], float) and values["noise"] > 0):
        raise CorruptEntry("noise is not a positive length")  # turns would divide by it
    rep = Representation(**values)
    return (rep, arrays["points"], arrays["key"].tobytes().decode(),
            *(extras[f"extra_{k}"] for k in extra))


def limit_bytes() -> int:
    """The cache's size limit: $POLYMORPH_CACHE_LIMIT_MB megabytes if that is a positive
    number, else LIMIT_MB."""
    return int(_limit_megabytes()[0] * 1e6)


def limit_problem() -> str | None:
    """What is wrong with $POLYMORPH_CACHE_LIMIT_MB, if it is set and not a positive number."""
    return _limit_megabytes()[1]


def _limit_megabytes() -> tuple[float, str | None]:
    text = os.environ.get("POLYMORPH_CACHE_LIMIT_MB", "")
    try:
        megabytes = float(text)
    except ValueError:
        megabytes = float("nan")
    if 0 < megabytes < 1e12:  # (not nan, inf or a negative)
        return megabytes, None
    problem = (f"$POLYMORPH_CACHE_LIMIT_MB={text!r} is not a positive number of megabytes below 1e12;"
               f" the cache's limit is {LIMIT_MB:g} MB") if text.strip() else None
    return LIMIT_MB, problem


def _read_entry(path: Path, warn: Callable[[str], None]) -> bytearray | None:
    """An entry's bytes, None if there is none; a read entry counts as used (see trim)."""
    try:
        with path.open("rb") as fh:  # into a bytearray: its arrays are views, not copies
            data = bytearray(os.fstat(fh.fileno()).st_size)
            got = fh.readinto(data)
        del data[got:]  # (an entry is never written in place: short only if removed meanwhile)
    except FileNotFoundError:
        return None
    except OSError as exc:
        warn(f"cache entry {path} unreadable ({exc.strerror}); recomputing")
        return None
    try:
        os.utime(path)
    except OSError:  # removed meanwhile, or a read-only cache: the entry is still good
        pass
    return data


class _Behind:
    """Within `writing_behind`: the thread that encodes and writes entries (started by the
    first entry: most small morphs write none) and what it has been given."""

    def __init__(self) -> None:
        import threading

        self.writer: ThreadPoolExecutor | None = None
        self.pending: list[Future] = []
        self.lock = threading.Lock()  # two rings are evolved, and stored, side by side

    def submit(self, *task: object) -> None:
        from .core.parallel import held_back

        with self.lock, held_back():  # (the writer thread starts here: see held_back)
            if self.writer is None:
                from concurrent.futures import ThreadPoolExecutor

                self.writer = ThreadPoolExecutor(max_workers=1)
            self.pending.append(self.writer.submit(*task))  # type: ignore[arg-type]

    def finish(self) -> None:
        for done in self.pending:
            done.result()
        if self.writer is not None:
            self.writer.shutdown()


_behind: list[_Behind] = []


@contextlib.contextmanager
def writing_behind() -> Iterator[None]:
    """Within this block entries are encoded and written by one background thread while the
    morph goes on (a 200k-vertex ring's entry takes 0.3 s to encode, the morph meanwhile a
    core of its own); leaving it waits for them. A run killed meanwhile leaves at most a
    temporary file, which `trim` removes."""
    _behind.append(_Behind())
    try:
        yield
    finally:
        _behind.pop().finish()


def _write_entry(path: Path, make: Callable[[], Callable[[BinaryIO], None]], warn: Callable[[str], None]) -> None:
    """Store the entry whose writer `make` gives, atomically, then keep the cache under its
    limit (in the background within `writing_behind`); a cache that cannot be written must
    not fail the morph. `make` must only read arrays nobody changes."""
    if _behind:
        _behind[-1].submit(_store_entry, path, make, warn)
    else:
        _store_entry(path, make, warn)


def _store_entry(path: Path, make: Callable[[], Callable[[BinaryIO], None]], warn: Callable[[str], None]) -> None:
    try:
        fill = make()
        path.parent.mkdir(parents=True, exist_ok=True)
        atomic.write_with(path, fill)
    except Exception as exc:
        warn(f"cannot write cache entry in {path.parent}: {exc}")
        return
    try:
        trim(path.parent, limit_bytes(), keep=path)
    except OSError as exc:  # e.g. the directory unlistable: the next write tries again
        warn(f"cannot trim the cache in {path.parent}: {exc}")


class RepresentationCache:
    """`represent` with a disk cache in `directory` (None: no disk) and representations
    preloaded from .rep files; `warn` receives one-line warnings."""

    def __init__(self, directory: Path | None, warn: Callable[[str], None] = lambda m: None) -> None:
        self.directory = Path(directory) if directory is not None else None
        self.warn = warn
        # what each ring's lookup came to: "hit", "miss" or "small" (rings computed without
        # the store, fewer than CACHED_FROM vertices); a list, since two rings may be
        # looked up at once from two threads
        self.outcomes: list[str] = []
        self.preloaded: dict[str, Representation] = {}

    @property
    def hits(self) -> int:
        return self.outcomes.count("hit")

    @property
    def misses(self) -> int:
        return self.outcomes.count("miss")

    @property
    def small(self) -> int:
        return self.outcomes.count("small")

    def preload(self, rep: Representation, points: FloatArray, key: str) -> None:
        self.preloaded[key] = rep

    def path_for(self, key: str) -> Path:
        assert self.directory is not None
        return self.directory / f"{key}{SUFFIX}"

    def represent(self, points: FloatArray, params: MorphParams) -> Representation:
        if self.directory is None and not self.preloaded:
            self.outcomes.append("miss")
            return represent(points, params)
        if len(points) < CACHED_FROM and not self.preloaded:
            self.outcomes.append("small")
            return represent(points, params)
        key = entry_key(points, params)
        if key in self.preloaded:
            self.outcomes.append("hit")
            return self.preloaded[key]
        if self.directory is None:
            self.outcomes.append("miss")
            return represent(points, params)
        path = self.path_for(key)
        data = _read_entry(path, self.warn)
        if data is not None:
            try:
                rep, stored, stored_key = decode(data)
                if stored_key == key and np.array_equal(stored, points):
                    self.outcomes.append("hit")
                    return rep
                self.warn(f"cache entry {path} does not match its key; recomputing")
            except CorruptEntry as exc:
                self.warn(f"cache entry {path} is corrupt ({exc}); recomputing")
        self.outcomes.append("miss")
        rep = represent(points, params)
        _write_entry(path, lambda: _saver(_entry_arrays(rep, points, key)), self.warn)
        return rep


#: A pair entry holds the interpolator, 40 bytes per vector (a 20k-vertex pair: 31 MB,
#: read in 60 ms where preparing takes 300). Larger pairs are prepared from their
#: representations' entries (a 200k pair's would be 400 MB); theirs keeps stage 1's choice.
PAIR_VECTORS_UP_TO = 2_500_000


def pair_key(source: FloatArray, target: FloatArray, pairs: object, params: MorphParams,
             rotation: float | None) -> str | None:
    """What a prepared ring pair is made from: both rings' vertices, the vertex pairs, the
    parameters of stages 1-3 (not the corrections, which act on frames), the turn the
    shape's other rings took, the algorithm version and the code; None without the code's
    source (no pair entries then)."""
    code = _code_digest()
    if code is None:
        return None
    pairs_array = None if pairs is None else np.asarray(pairs, dtype=np.int64)
    return digest(f"polymorph-pair/{ALGORITHM_VERSION}/{FORMAT}", code, params.representation_key(),
                  params.completion_used, params.align_used, params.use_in_out, rotation, source, target, pairs_array)[:32]


class PairCache:
    """`pipeline.prepare` with a disk cache of prepared ring pairs (stages 1-3) in
    `directory`: a rerun reads the pair's interpolator instead of its representations and
    skips completing, correlating and setting up the interpolation. Entries carry their key
    and the pair's `digest`, which loading checks; `warn` receives one-line warnings.

    For representations made by `represent` (or a cache of it) only: the key does not
    cover `represent_fn` (the command does not use pair entries with .rep files)."""

    def __init__(self, directory: Path, warn: Callable[[str], None] = lambda m: None) -> None:
        self.directory = Path(directory)
        self.warn = warn
        self.outcomes: list[str] = []  # "hit", "miss" or "not stored" (small or large pairs)

    def path_for(self, key: str) -> Path:
        return self.directory / f"{key}{PAIR_SUFFIX}"

    def prepare(self, source: object, target: object, pairs: object = None, params: MorphParams | None = None,
                *, names: tuple[str, str] = ("source", "target"), represent_fn: Represent = represent,
                rotation: float | None = None) -> Prepared:
        params = params or MorphParams()
        try:
            p, q = (np.ascontiguousarray(r, dtype="<f8") for r in (source, target))
            # (small pairs take less time to prepare than an entry to read, and no hashlib)
            key = pair_key(p, q, pairs, params, rotation) if max(len(p), len(q)) >= CACHED_FROM else None
        except (TypeError, ValueError, OverflowError):  # not arrays: prepare says what is wrong
            key = None
        if key is None:
            self.outcomes.append("not stored")
            return prepare(source, target, pairs, params, names=names, represent_fn=represent_fn, rotation=rotation)
        path = self.path_for(key)
        stored = self._load(path, key)
        features = None  # stage 1's choice, kept for a pair too large to store
        if stored is not None and set(stored) == _CHOICE_MEMBERS:
            choice = stored["features"]
            if choice.dtype == np.bool_ and choice.shape == (1,):
                features = bool(choice[0])
            else:
                self.warn(f"cache entry {path} is corrupt (a choice of the wrong shape); recomputing")
            stored = None
        if stored is not None:
            try:
                pair = Prepared.restore(p, q, params, stored, names)
                if pair.digest == stored["digest"].tobytes().decode():
                    self.outcomes.append("hit")
                    return pair
                self.warn(f"cache entry {path} is corrupt (checksum mismatch); recomputing")
            except (ValueError, TypeError, IndexError) as exc:
                self.warn(f"cache entry {path} is corrupt ({exc}); recomputing")
        pair = prepare(p, q, pairs, params, names=names, represent_fn=represent_fn, rotation=rotation,
                       features=features)
        if pair.interpolator.A.size > PAIR_VECTORS_UP_TO:
            self.outcomes.append("not stored")
            if features is None:
                kept = {"key": np.frombuffer(key.encode(), dtype=np.uint8),
                        "features": np.array([pair.features_matched > 0])}
                _write_entry(path, functools.partial(_saver, kept), self.warn)
            return pair
        self.outcomes.append("miss")
        arrays = {k: np.asarray(v) for k, v in pair.values().items() if k not in Prepared.DERIVED}
        arrays["key"] = np.frombuffer(key.encode(), dtype=np.uint8)
        arrays["digest"] = np.frombuffer(pair.digest.encode(), dtype=np.uint8)  # here: a cached property
        _write_entry(path, functools.partial(_saver, arrays), self.warn)
        return pair

    def _load(self, path: Path, key: str) -> dict[str, np.ndarray] | None:
        data = _read_entry(path, self.warn)
        if data is None:
            return None
        try:
            stored = _members(data)
        except CorruptEntry as exc:
            self.warn(f"cache entry {path} is corrupt ({exc}); recomputing")
            return None
        if "key" not in stored or stored["key"].tobytes() != key.encode():
            self.warn(f"cache entry {path} does not match its key; recomputing")
            return None
        if set(stored) == _CHOICE_MEMBERS:
            return stored
        missing = _PAIR_MEMBERS - set(stored)
        if missing:
            self.warn(f"cache entry {path} is corrupt (no {', '.join(sorted(missing))}); recomputing")
            return None
        return stored


# What a pair entry holds: its key, its digest and the pair's values less those the input gives.
_PAIR_MEMBERS = {"key", "digest", "A", "B", "omega", "centroids", "global_rotation", "source_index",
                 "target_index", "levels", "start"}
#: ... and that of a pair too large to store (PAIR_VECTORS_UP_TO): its key and whether
#: stage 1 kept the matched features, so a rerun does not test their folding again (a 200k
#: pair's 19 probe frames: 0.3-0.7 s of a 5 s rerun).
_CHOICE_MEMBERS = {"key", "features"}
_REPAIR_FIELDS = ("times", "crossing", "support", "amounts", "unresolved")


@functools.cache
def _code_digest() -> str | None:
    """Digest of the core's source and of the numerical libraries' versions, part of every
    entry's key: any change of that code (not only a bumped version) makes old entries
    misses, so a rerun is never another version's morph. None where the source cannot be
    read (an installation without .py files): no pair or fold entries then, and
    representations keyed by the algorithm version alone."""
    import hashlib

    import shapely

    versions = f"{np.__version__}/{_scipy_version()}/{shapely.__version__}/{shapely.geos_version_string}/"
    h = hashlib.sha256(versions.encode())
    here = Path(__file__).resolve().parent
    try:
        for path in sorted([*(here / "core").glob("*.py"), here / "types.py", here / "records.py"]):
            h.update(path.name.encode() + path.read_bytes())
    except OSError:
        return None
    return h.hexdigest()


def _scipy_version() -> str:
    """scipy's version (LAPACK's solves move the repair's vertices), read from its version
    file without importing it: a rerun from the pair cache needs no scipy (20-40 ms)."""
    import importlib.util

    spec = importlib.util.find_spec("scipy")
    for where in (spec.submodule_search_locations or []) if spec is not None else []:
        try:
            return (Path(where) / "version.py").read_text(errors="replace")
        except OSError:
            pass
    import scipy

    return scipy.__version__


class RepairCache:
    """A pair's fold-repair findings (FoldRepair.state, and what a shape settles with
    them) on disk in `directory`, keyed by the pair's identity (a digest of what its raw
    frames are made from) and the core's code: a rerun of a folding pair skips the
    probing, most of its cost. An entry holds the arrays it was given (FoldRepair.state's
    at least), its identity and a checksum, and is written atomically, as representations
    are; `warn` receives one-line warnings."""

    def __init__(self, directory: Path, warn: Callable[[str], None] = lambda m: None) -> None:
        self.directory = Path(directory)
        self.warn = warn

    def path_for(self, identity: str) -> Path | None:
        code = _code_digest()
        if code is None:
            return None
        import hashlib

        key = hashlib.sha256(f"polymorph-repair/{code}/{identity}".encode()).hexdigest()[:32]
        return self.directory / f"{key}{REPAIR_SUFFIX}"

    def load(self, identity: str) -> dict[str, np.ndarray] | None:
        path = self.path_for(identity)
        if path is None:
            return None
        data = _read_entry(path, self.warn)
        if data is None:
            return None
        try:
            arrays = _members(data)
            if not {*_REPAIR_FIELDS, "identity", "checksum"} <= arrays.keys():
                raise CorruptEntry("members missing")
            checksum = arrays.pop("checksum").tobytes().decode(errors="replace")
            if checksum != "".join(_digest_one(k, arrays[k]) for k in sorted(arrays)):
                raise CorruptEntry("checksum mismatch")
        except CorruptEntry as exc:
            self.warn(f"cache entry {path} is corrupt ({exc}); recomputing")
            return None
        if arrays.pop("identity").tobytes().decode(errors="replace") != identity:
            self.warn(f"cache entry {path} does not match its key; recomputing")
            return None
        return arrays

    def save(self, identity: str, state: dict[str, np.ndarray]) -> None:
        path = self.path_for(identity)
        if path is None:
            return
        if not set(_REPAIR_FIELDS) <= state.keys():
            raise ValueError("a fold repair entry needs FoldRepair.state's arrays")
        arrays = {k: np.asarray(v) for k, v in state.items() if k not in ("identity", "checksum")}
        arrays["identity"] = np.frombuffer(identity.encode(), dtype=np.uint8)
        checksum = "".join(_digest_one(k, arrays[k]) for k in sorted(arrays))
        arrays["checksum"] = np.frombuffer(checksum.encode(), dtype=np.uint8)
        _write_entry(path, functools.partial(_saver, arrays), self.warn)


#: What each kind of entry holds, as `cache info` names it.
KINDS = {SUFFIX: "representations", PAIR_SUFFIX: "ring pairs", REPAIR_SUFFIX: "fold findings"}
_KIND_OF = {**KINDS, **{old: KINDS[new] for old, new in LEGACY_SUFFIXES.items()}}


#: The names this cache gives files: an entry is its key (hex) and its kind's suffix; a
#: temporary file (atomic.write_bytes) is ".", the entry's name, "." 12 hex digits, ".tmp".
#: Nothing else in the directory is the cache's to count, trim or clear.
_ENTRY_NAME = r"[0-9a-f]{32,64}(?:" + "|".join(re.escape(suffix) for suffix in _KIND_OF) + ")"


def _files(directory: Path) -> Iterator[tuple[Path, os.stat_result, str | None]]:
    """Each regular file of the cache: (path, stat, its kind in KINDS, or None for a
    temporary file a run is writing or a killed run left)."""
    entry, temporary = re.compile(_ENTRY_NAME), re.compile(rf"\.{_ENTRY_NAME}\.[0-9a-f]{{12}}\.tmp")
    try:
        names = sorted(os.listdir(directory))
    except OSError:  # not there, or not a directory
        return
    for name in names:
        if entry.fullmatch(name):
            kind: str | None = _KIND_OF[next(s for s in _KIND_OF if name.endswith(s))]
        elif temporary.fullmatch(name):
            kind = None
        else:
            continue
        p = Path(directory) / name
        try:
            st = p.stat()
        except OSError:  # removed meanwhile (a `cache clear` running at once)
            continue
        if stat.S_ISREG(st.st_mode):  # not a directory, whatever its name
            yield p, st, kind


def info(directory: Path) -> tuple[int, int, dict[str, int]]:
    """(entries, bytes, entries of each kind in KINDS) in the cache directory."""
    kinds = dict.fromkeys(KINDS.values(), 0)
    size = 0
    for _, st, kind in _files(directory):
        if kind is not None:
            size += st.st_size
            kinds[kind] += 1
    return sum(kinds.values()), size, kinds


def trim(directory: Path, limit: int, keep: Path | None = None) -> int:
    """Remove the least recently used entries (by modification time, which reading an
    entry renews) until the cache holds at most `limit` bytes, down to TRIM_TO of it, so
    that not every write trims; never `keep`. Temporary files older than STALE_TEMPORARY
    seconds (left by killed runs) go first. The number of files removed."""
    import time

    found = []
    for p, st, kind in _files(directory):
        stale = kind is None
        if stale and st.st_mtime > time.time() - STALE_TEMPORARY:
            continue  # another run may be writing it
        found.append((not stale, st.st_mtime_ns, p.name, st.st_size, p))
    total = sum(size for *_, size, _ in found)
    if total <= limit:
        return 0
    removed = 0
    for *_, size, p in sorted(found):  # stale temporaries, then the oldest entries (by name if tied)
        if total <= TRIM_TO * limit:
            break
        if keep is not None and p == keep:
            continue
        try:
            p.unlink(missing_ok=True)
        except OSError:  # not ours to remove (a shared cache): leave it
            continue
        total -= size
        removed += 1
    return removed


def clear(directory: Path) -> int:
    """Remove every entry (and stray temporary files); the number of entries removed."""
    removed = 0
    for p, _, kind in list(_files(directory)):
        try:
            p.unlink(missing_ok=True)
        except OSError as exc:
            from .errors import InputError

            raise InputError(f"{directory}: cannot remove {p.name} ({exc.strerror})") from None
        removed += kind is not None
    return removed


def write_rep(path: Path, vertices: FloatArray, params: MorphParams, name: str | None = None) -> Representation:
    """A .rep file for Makefiles: the input vertices and their representation; errors
    name the polygon `name` (its file)."""
    from .core.ring import make_ring

    ring = make_ring(vertices, name or str(path))
    rep = represent(ring.points, params)
    atomic.write_bytes(path, encode(rep, ring.points, entry_key(ring.points, params),
                                    {"input": np.asarray(vertices, dtype=np.float64)}))
    return rep


def read_rep(path: Path) -> tuple[FloatArray, Representation, FloatArray, str]:
    """(input vertices, representation, ring points, key) of a .rep file."""
    from .errors import InputError
    from .io.jsonio import read_input

    data = read_input(path)
    try:
        rep, points, key, vertices = decode(data, ("input",))
    except CorruptEntry as exc:
        raise InputError(f"{path}: not a valid representation file ({exc})") from None
    return vertices, rep, points, key
