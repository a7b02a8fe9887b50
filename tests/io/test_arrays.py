import io
import json

import numpy as np
import pytest

from polymorph_cli.io import arrays

SOME = {
    "points": np.arange(12.0).reshape(6, 2),
    "vectors": (np.arange(6) + 1j * np.arange(6)).reshape(2, 3),
    "count": np.asarray(7),  # 0-d stays 0-d
    "centroid": np.asarray(1.5 - 2j),
    "none": np.empty((0, 3)),
    "key": np.frombuffer(b"abc", dtype=np.uint8),
    "flags": np.array([True, False, True]),
    "levels": np.array([3, -1], dtype=np.int64),
}


def written(values=SOME) -> bytes:
    buf = io.BytesIO()
    arrays.write(buf, values)
    return buf.getvalue()


def test_arrays_come_back_as_they_went_in_aligned_and_writable():
    data = bytearray(written())
    got = arrays.read(data)
    assert list(got) == list(SOME)
    for name, want in SOME.items():
        assert got[name].dtype == want.dtype and got[name].shape == want.shape, name
        np.testing.assert_array_equal(got[name], want)
    base = np.frombuffer(data, dtype=np.uint8).ctypes.data
    assert all((a.ctypes.data - base) % arrays.ALIGN == 0 for a in got.values() if a.size)
    got["points"][0, 0] = 99.0  # a view of the bytes, writable as np.load's arrays were
    assert arrays.read(data)["points"][0, 0] == 99.0
    assert arrays.read(data, ("key",)).keys() == {"key"}


def test_only_plain_numbers_are_written():
    for bad in (np.array(["text"]), np.array([object()]), np.zeros(2, dtype=[("x", "f8")]), np.zeros(2, np.longdouble)):
        with pytest.raises(ValueError, match="not plain numbers"):
            written({"bad": bad})


def test_a_missing_array_is_named():
    with pytest.raises(arrays.BadArrays, match="no start, end"):
        arrays.read(written(), ("points", "start", "end"))


def test_every_truncation_and_every_flipped_bit_is_bad_arrays_or_reads():
    """Nothing but BadArrays escapes, and what reads has the very names (a flipped byte
    order or value is the caller's checksum's to find)."""
    data = written()
    for n in range(len(data)):
        with pytest.raises(arrays.BadArrays):
            arrays.read(data[:n])
    with pytest.raises(arrays.BadArrays, match="past its arrays"):
        arrays.read(data + b"\0")
    for i in range(len(data)):
        for bit in (0, 5, 7):
            damaged = bytearray(data)
            damaged[i] ^= 1 << bit
            try:
                got = arrays.read(damaged)
            except arrays.BadArrays:
                continue
            assert len(got) == len(SOME)


def header(items) -> bytes:
    text = items if isinstance(items, bytes) else json.dumps(items).encode()
    return arrays.MAGIC + len(text).to_bytes(8, "little") + text


def whole(head: bytes, nbytes: int) -> bytes:
    """`head` and one array's `nbytes` after its padding: lengths that add up."""
    return head + bytes(-len(head) % arrays.ALIGN + nbytes)


def test_a_header_and_its_bytes_that_add_up_read():
    assert arrays.read(whole(header([["a", "|u1", [1, 1]]]), 1))["a"].shape == (1, 1)


@pytest.mark.parametrize("data", [
    b"",
    b"PK\x03\x04",
    arrays.MAGIC,
    arrays.MAGIC + (2**63).to_bytes(8, "little"),
    header(b"not json"),
    header(b"\xff\xfe"),
    header(b"[" * 100_000),
    header({"a": 1}),
    header([["a", "|O8", [1]]]),  # objects: would be pickles elsewhere
    header([["a", "<U64", [1]]]),
    header([["a", "<f8", [-1]]]),
    header([["a", "<f8", [1.5]]]),
    header([["a", "<f8", [True]]]),
    header([["a", "<f8", [2**40, 2**40]]]),  # claims far more than it holds
    header([["a", "<f8", []], ["a", "<f8", []]]),
    header([["a", "<f8", [4]]]),  # truncated
    header([["a", "<f8", [], "extra"]]),
    whole(header([["a", "|u1", [1] * 65]]), 1),  # numpy's reshape refused it: an internal error
    header([["a", "<f16", [1]]]),  # a type no entry holds
])
def test_hostile_headers_are_bad_arrays(data):
    with pytest.raises(arrays.BadArrays):
        arrays.read(data)
