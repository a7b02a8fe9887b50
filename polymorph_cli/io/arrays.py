"""A flat file of named numeric arrays, read in place: what cache entries and .rep files
are made of.

    MAGIC, header length (8 bytes, little-endian), header (JSON: [name, dtype, shape] per
    array), then each array's bytes in order, each starting at a multiple of ALIGN

Reading one is a few `np.frombuffer` views of the bytes, with nothing to import: the .npz
archives it replaces cost a warm small morph 12 ms (zipfile and its compressors' modules,
numpy's archive parsing), 5% of its whole run. Only plain numbers are stored (no object
arrays, nothing unpickled), and every length is checked against the file's, so damaged
bytes are a BadArrays, never an array read past the end. (Integrity of the values is the
caller's: entries carry checksums of their own.)
"""

from __future__ import annotations

import json
import re
from collections.abc import Mapping
from typing import BinaryIO

import numpy as np

MAGIC = b"\x93POLYMORPH-ARRAYS\n"
ALIGN = 64
#: Byte order, kind and size of what is stored: bool, integers, floats, complex numbers.
_DTYPE = re.compile(r"[<>|](b1|[iu][1248]|f[248]|c8|c16)")
_LARGEST = 1 << 48  # bytes an array may claim
_MOST_DIMENSIONS = 32  # (numpy 1's limit; numpy 2's is 64)


class BadArrays(ValueError):
    pass


def _padding(offset: int) -> int:
    return -offset % ALIGN


def write(fh: BinaryIO, arrays: Mapping[str, np.ndarray]) -> None:
    """Write `arrays` (names to numeric arrays) to `fh`, each array's buffer as it is."""
    # (not np.ascontiguousarray, which makes a 0-d array 1-d)
    parts = {name: np.asarray(a, order="C") for name, a in arrays.items()}
    for name, a in parts.items():
        if not _DTYPE.fullmatch(a.dtype.str):
            raise ValueError(f"array {name!r} is of type {a.dtype}, not plain numbers")
    header = json.dumps([[name, a.dtype.str, list(a.shape)] for name, a in parts.items()]).encode()
    fh.write(MAGIC + len(header).to_bytes(8, "little") + header)
    offset = len(MAGIC) + 8 + len(header)
    for a in parts.values():
        fh.write(bytes(_padding(offset)))
        offset += _padding(offset)
        if a.nbytes:
            fh.write(a.reshape(-1).data)
        offset += a.nbytes


def read(data: bytes | bytearray, names: tuple[str, ...] | None = None) -> dict[str, np.ndarray]:
    """The arrays `names` (None: all) of `data`, as views of it (writable if `data` is a
    bytearray); BadArrays if `data` is not such a file, or not whole."""
    layout = _layout(data)
    if names is None:
        names = tuple(layout)
    missing = [name for name in names if name not in layout]
    if missing:
        raise BadArrays(f"no {', '.join(missing)}")
    out = {}
    for name in names:
        dtype, shape, offset, count = layout[name]
        try:
            out[name] = np.frombuffer(data, dtype=dtype, count=count, offset=offset).reshape(shape)
        except ValueError as exc:  # (nothing _layout lets through should get here)
            raise BadArrays(f"array {name!r}: {exc}") from None
    return out


def _layout(data: bytes | bytearray) -> dict[str, tuple[np.dtype, tuple[int, ...], int, int]]:
    """name -> (dtype, shape, offset, count) of every array, checked against len(data)."""
    if not data.startswith(MAGIC):
        raise BadArrays("not an arrays file")
    start = len(MAGIC) + 8
    size = int.from_bytes(data[len(MAGIC):start], "little")
    if len(data) < start or size > len(data) - start:
        raise BadArrays("truncated header")
    try:
        header = json.loads(bytes(data[start:start + size]).decode("utf-8"))
    except (UnicodeDecodeError, ValueError, RecursionError) as exc:
        raise BadArrays(f"unreadable header ({exc})") from None
    if not isinstance(header, list):
        raise BadArrays("unreadable header")
    layout = {}
    offset = start + size
    for item in header:
        if not (isinstance(item, list) and len(item) == 3 and isinstance(item[0], str)
                and isinstance(item[1], str) and _DTYPE.fullmatch(item[1]) and isinstance(item[2], list)
                and len(item[2]) <= _MOST_DIMENSIONS and all(type(k) is int and 0 <= k < _LARGEST for k in item[2])):
            raise BadArrays("unreadable header")
        name, dtype_text, shape = item
        try:
            dtype = np.dtype(dtype_text)
        except TypeError:
            raise BadArrays(f"array {name!r} has no type {dtype_text!r}") from None
        count = 1
        for k in shape:
            count *= k
        if name in layout or count * dtype.itemsize > _LARGEST:
            raise BadArrays("unreadable header")
        offset += _padding(offset)
        layout[name] = (dtype, tuple(shape), offset, count)
        offset += count * dtype.itemsize
    if offset != len(data):
        raise BadArrays("truncated" if offset > len(data) else "bytes past its arrays")
    return layout
