"""SHA-256 digests of arrays and plain values: cache keys, entry checksums and the identity
of what a pair's frames are made from."""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:
    import hashlib


def digest(*values: object) -> str:
    """Hex digest of `values`: arrays by dtype, shape and bytes; sequences item by item;
    None, bools, numbers and strings by type and repr. Equal values, equal digests."""
    import hashlib  # here: loading OpenSSL costs 5 ms of start-up, and a --no-cache morph needs none

    h = hashlib.sha256()
    _feed(h, list(values))
    return h.hexdigest()


def _feed(h: hashlib._Hash, value: object) -> None:
    if isinstance(value, np.ndarray):
        a = np.ascontiguousarray(value)
        h.update(f"a{a.dtype.str}{a.shape}".encode())
        h.update(a.reshape(-1).view(np.uint8).data)  # the buffer in place: a copy costs as much as the hash
    elif isinstance(value, (tuple, list)):
        h.update(f"s{len(value)}".encode())
        for item in value:
            _feed(h, item)
    elif isinstance(value, np.generic):
        _feed(h, value.item())
    elif value is None or isinstance(value, (bool, int, float, complex, str)):
        h.update(f"v{type(value).__name__}:{value!r}".encode())
    else:
        raise TypeError(f"cannot digest {type(value).__name__}")
