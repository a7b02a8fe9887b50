"""A corpus of bad inputs: each gives one line on stderr naming the file, the right exit
code, no traceback and no internal error, and writes or replaces nothing."""

import gzip
import os
import stat
from pathlib import Path

import numpy as np
import pytest
from click.testing import CliRunner

from polymorph_cli import MorphParams, cache, cli, records
from polymorph_cli.cli import main
from polymorph_cli.core.pipeline import represent
from polymorph_cli.core.ring import make_ring
from tests.conftest import SAMPLES

TRI = "[[0,0],[4,0],[0,3]]"
GOOD = '{"source": [[0,0],[4,0],[4,4],[0,4]], "target": [[0,0],[4,0],[0,3]]}'
BLOB = str(SAMPLES / "svg" / "blob.svg")
GOOD_CASE = str(SAMPLES / "star-to-cross.json")

# A warning printed on the way would be a second line on stderr.
pytestmark = pytest.mark.filterwarnings("error")


def case(source: str, target: str = TRI, extra: str = "") -> str:
    return f'{{"source": {source}, "target": {target}{extra}}}'


def svg(body: str, head: str = "") -> str:
    return f'{head}<svg xmlns="http://www.w3.org/2000/svg">{body}</svg>'


LAUGHS = (
    '<?xml version="1.0"?><!DOCTYPE svg [<!ENTITY a "aaaaaaaaaa">'
    '<!ENTITY b "&a;&a;&a;&a;&a;&a;&a;&a;&a;&a;"><!ENTITY c "&b;&b;&b;&b;&b;&b;&b;&b;&b;&b;">]>'
)
EXTERNAL = '<?xml version="1.0"?><!DOCTYPE svg [<!ENTITY x SYSTEM "file:///etc/passwd">]>'

# (id, input text or bytes, extra arguments, exit code, part of the message).
# One input: a JSON case file named bad.json; SVG input (named bad.svg) is morphed into a
# sample blob. The message must name bad.json / bad.svg unless the code is 2.
JSON_CASES = [
    ("empty-file", "", [], 1, "not valid JSON"),
    ("truncated", '{"source": [[0,0],', [], 1, "not valid JSON"),
    ("not-utf8", b"\xff\xfe\x00{\x00", [], 1, "cannot read"),
    ("nested-arrays", "[" * 100_000 + "]" * 100_000, [], 1, "nested too deeply"),
    ("nested-objects", '{"a":' * 50_000 + "1" + "}" * 50_000, [], 1, "nested too deeply"),
    ("5000-digit-integer", case(f"[[0,0],[{'9' * 5000},0],[0,1]]"), [], 1, "not valid JSON"),
    ("int-beyond-float", case(f"[[0,0],[{10**400},0],[0,1]]"), [], 1, "beyond"),
    ("float-overflow-literal", case("[[0,0],[1e999,0],[0,1]]"), [], 1, "non-finite"),
    ("nan-literal", case("[[0,0],[NaN,0],[0,1]]"), [], 1, "non-finite"),
    ("infinity-literal", case("[[0,0],[1,0],[0,-Infinity]]"), [], 1, "non-finite"),
    ("near-float-max", case("[[0,0],[1.7976931348623157e308,0],[0,1.7e308]]"), [], 1, "beyond"),
    ("square-1e154", case("[[0,0],[1e154,0],[1e154,1e154],[0,1e154]]"), [], 1, "beyond"),
    ("negative-huge", case("[[-1e300,-1e300],[1,0],[0,1]]"), [], 1, "beyond"),
    ("subnormal-polygon", case("[[0,0],[5e-324,0],[0,5e-324]]"), [], 1, "scale the polygon up"),
    ("tiny-polygon", case("[[0,0],[1e-150,0],[0,1e-150]]"), [], 1, "scale the polygon up"),
    ("far-and-small", case("[[1e50,1e50],[1.00000000000000001e50,1e50],[1e50,1.00000000000000001e50]]"), [], 1,
     "distinct vertices"),
    ("strings", case('[["0","0"],["1","0"],["0","1"]]'), [], 1, "number pairs"),
    ("booleans", case("[[true,false],[1,0],[0,1]]"), [], 1, "number pairs"),
    ("triples", case("[[0,0,0],[1,0,0],[0,1,0]]"), [], 1, "number pairs"),
    ("source-object", case('{"x": 1}'), [], 1, "number pairs"),
    ("top-level-list", "[[0,0],[1,0],[0,1]]", [], 1, 'needs "source"'),
    ("geojson-named-json", '{"type": "Polygon", "coordinates": [[[0,0],[1,0],[0,1],[0,0]]]}', [], 1,
     "name the file .geojson"),
    ("duration-huge", GOOD, ["--format", "smil", "--duration", "1e300"], 2, "--duration"),
    ("output-empty", GOOD, ["--format", "svg", "-o", ""], 2, "is empty"),
    ("source-id-empty", GOOD, ["--source-id", " "], 2, "is empty"),
    ("null", "null", [], 1, 'needs "source"'),
    ("one-point", case("[[1,1],[1,1],[1,1]]"), [], 1, "at least 3 distinct"),
    ("collinear", case("[[0,0],[1,1],[2,2],[3,3]]"), [], 1, "zero area"),
    ("bow-tie", case("[[0,0],[2,2],[2,0],[0,1]]"), [], 1, "not simple"),
    ("symmetric-bow-tie", case("[[0,0],[4,0],[0,4],[4,4]]"), [], 1, "not simple"),  # (its area is zero)
    ("pairs-floats", case(TRI, extra=', "correspondence": [[0.5, 1]]'), [], 1, "index pairs"),
    ("pairs-huge-index", case(TRI, extra=f', "correspondence": [[{10**30}, 0]]'), [], 1, "out of range"),
    ("pairs-negative", case(TRI, extra=', "correspondence": [[-1, 0]]'), [], 1, "out of range"),
    ("pairs-crossing", case("[[0,0],[2,0],[2,2],[0,2]]", "[[0,0],[2,0],[2,2],[0,2]]",
                            ', "correspondence": [[0,0],[1,2],[2,1]]'), [], 1, "cross"),
    ("cli-pairs-huge", GOOD, ["--pairs", f"{10**30}:0"], 1, "out of range"),
    ("cli-pairs-garbage", GOOD, ["--pairs", "1:2:3"], 2, "SOURCE:TARGET"),
    ("cli-pairs-underscore", GOOD, ["--pairs", "1_0:0"], 2, "SOURCE:TARGET"),
    ("cli-pairs-other-digits", GOOD, ["--pairs", "\u0661:0"], 2, "SOURCE:TARGET"),
    ("frames-huge", GOOD, ["--frames", "100000000"], 2, "at most"),
    ("frames-negative", GOOD, ["--frames", "-5"], 2, "at least 2"),
    ("precision-99", GOOD, ["--precision", "99"], 2, "--precision"),
    ("size-huge", GOOD, ["--format", "gif", "--size", "100000"], 2, "at most"),
    ("size-zero", GOOD, ["--format", "gif", "--size", "0x0"], 2, "positive"),
    ("fps-nan", GOOD, ["--format", "gif", "--fps", "nan"], 2, "finite"),
    ("duration-inf", GOOD, ["--format", "smil", "--duration", "inf"], 2, "--duration"),
    ("bad-colour", GOOD, ["--format", "gif", "--fill", "#zz"], 2, "not a colour"),
    ("empty-source", case("[]"), [], 1, "no vertices"),
    ("empty-parts", case("[[[]]]"), [], 1, "number pairs"),
    ("stdout-for-gif", GOOD, ["--format", "gif", "-o", "-"], 2, "standard output"),
]

SVG_CASES = [
    ("not-xml", "this is not <svg", [], 1, "not valid XML"),
    ("not-svg", "<html><body/></html>", [], 1, "not an SVG"),
    ("billion-laughs", LAUGHS + svg('<text>&c;</text><rect width="5" height="5"/>'), [], 1, "refused"),
    ("external-entity", EXTERNAL + svg('<text>&x;</text><rect width="5" height="5"/>'), [], 1, "refused"),
    ("deep-groups", svg("<g>" * 50_000 + '<rect width="5" height="5"/>' + "</g>" * 50_000), [], 1,
     "nested too deeply"),
    ("deep-transformed-groups", svg('<g transform="scale(1)">' * 990 + '<rect width="5" height="5"/>' + "</g>" * 990),
     [], 1, "nested too deeply"),  # (the recursion ran out in a transform: "cannot parse transform")
    ("absurd-arc", svg('<path d="M0 0 A 1e308 1e308 0 0 1 10 0 L 10 10 L 0 10 Z"/>'), [], 1, "arc"),
    ("flat-arc", svg('<path d="M0 0 A 1e200 1e-200 0 0 1 10 0 L 10 10 L 0 10 Z"/>'), [], 1, "arc"),
    ("huge-coordinate", svg('<path d="M0 0 L 1e400 0 L 0 10 Z"/>'), [], 1, "bad.svg"),
    ("huge-transform", svg('<rect width="5" height="5" transform="scale(1e300)"/>'), [], 1, "beyond"),
    ("nan-transform", svg('<rect width="5" height="5" transform="rotate(nan)"/>'), [], 1, "bad.svg"),
    ("singular-transform", svg('<rect width="5" height="5" transform="matrix(0 0 0 0 0 0)"/>'), [], 1,
     "bad.svg"),
    ("garbage-transform", svg('<rect width="5" height="5" transform="skewQ(3)"/>'), [], 1, "transform"),
    ("rect-bad-number", svg('<rect width="abc" height="5"/>'), [], 1, "bad.svg"),
    ("circle-huge-radius", svg('<circle r="1e400"/>'), [], 1, "bad.svg"),
    ("polygon-odd-points", svg('<polygon points="0,0 5,0 5"/>'), [], 1, "bad.svg"),
    ("closed-point", svg('<path d="M 0 0 Z"/>'), [], 1, "fewer than 3"),
    ("empty-svg", svg(""), [], 1, "no shape to morph"),
    ("stroke-only", svg('<rect width="5" height="5" fill="none" stroke="black"/>'), [], 1, "stroke-only"),
    ("path-junk", svg('<path d="M0 0 L5 0 L 5 5 # Z"/>'), [], 1, "unparsable"),
    ("path-no-numbers", svg('<path d="M L Z"/>'), [], 1, "bad.svg"),
    ("tolerance-zero", svg('<circle r="3"/>'), ["--tolerance", "0"], 1, "tolerance"),
    ("tolerance-nan", svg('<circle r="3"/>'), ["--tolerance", "nan"], 2, "finite"),
    ("gzip-truncated", gzip.compress(svg('<rect width="5" height="5"/>').encode())[:25], [], 1, "truncated"),
    ("gzip-garbage", b"\x1f\x8b not gzip", [], 1, "not a valid gzip-compressed SVG"),
    ("gzip-trailing-garbage", gzip.compress(svg('<rect width="5" height="5"/>').encode()) + b"junk", [], 1,
     "4 bytes after its end"),  # (read as its first member alone)
    ("unknown-encoding", '<?xml version="1.0" encoding="bogus-enc"?>' + svg('<rect width="5" height="5"/>'), [], 1,
     "unknown encoding"),
]


def invoke(args: list[str], env: dict | None = None):
    return CliRunner().invoke(main, args, env=env)


def assert_one_clean_line(result, code: int, message: str, name: str | None) -> None:
    # An exception that reached click's runner would be in result.exception.
    assert result.exception is None or isinstance(result.exception, SystemExit), repr(result.exception)
    assert result.exit_code == code, (result.exit_code, result.stderr)
    assert "Traceback" not in result.output + result.stderr
    assert "internal error" not in result.stderr
    lines = [ln for ln in result.stderr.splitlines() if ln.strip()]
    if code == 2:  # click's usage errors: a usage line, a hint, then the error
        assert lines and lines[-1].startswith("Error:"), result.stderr
    else:
        assert len(lines) == 1, result.stderr
        if name is not None:
            assert name in lines[0], lines[0]
    assert message in result.stderr, result.stderr


def _write(path: Path, content: str | bytes) -> None:
    if isinstance(content, bytes):
        path.write_bytes(content)
    else:
        path.write_text(content, encoding="utf-8")


@pytest.mark.parametrize("content, args, code, message", [c[1:] for c in JSON_CASES],
                         ids=[c[0] for c in JSON_CASES])
def test_bad_json_case(tmp_path, content, args, code, message):
    bad = tmp_path / "bad.json"
    _write(bad, content)
    out = tmp_path / "out.json"
    result = invoke(["morph", str(bad), "-o", str(out), *args])
    assert_one_clean_line(result, code, message, str(bad))
    assert sorted(p.name for p in tmp_path.iterdir()) == ["bad.json"]


@pytest.mark.parametrize("content, args, code, message", [c[1:] for c in SVG_CASES],
                         ids=[c[0] for c in SVG_CASES])
def test_bad_svg_shape(tmp_path, content, args, code, message):
    bad = tmp_path / "bad.svg"
    _write(bad, content)
    out = tmp_path / "out.json"
    result = invoke(["morph", str(bad), BLOB, "-o", str(out), *args])
    assert_one_clean_line(result, code, message, str(bad))
    assert sorted(p.name for p in tmp_path.iterdir()) == ["bad.svg"]


@pytest.mark.parametrize("name", ["big.json", "big.svg", "big.geojson", "big.rep", "/dev/zero"])
def test_an_input_too_large_is_refused_without_reading_it_all(tmp_path, monkeypatch, name):
    from polymorph_cli.io import jsonio

    monkeypatch.setattr(jsonio, "READ_AT_MOST", 1000)
    big = Path(name) if name.startswith("/") else tmp_path / name
    if not big.exists():
        if name.startswith("/"):
            pytest.skip(f"no {name} here")
        big.write_bytes(b" " * 1001)
    result = invoke(["morph", str(big), BLOB, "-o", str(tmp_path / "out.json")])
    assert_one_clean_line(result, 1, "refused: larger than", str(big))
    assert not (tmp_path / "out.json").exists()


def test_a_json_file_with_a_byte_order_mark_is_read(tmp_path):
    good = tmp_path / "case.json"
    good.write_bytes(b"\xef\xbb\xbf" + GOOD.encode())  # as some editors save UTF-8
    result = invoke(["morph", str(good), "--no-cache", "-o", str(tmp_path / "out.json")])
    assert result.exit_code == 0, result.stderr


@pytest.mark.parametrize("scale", [1e-60, 1e77, 1e99])
def test_shapes_at_the_ends_of_the_allowed_scales_morph_without_warnings(tmp_path, scale):
    # (the module turns warnings into errors: numpy's overflow warnings were extra lines;
    # exact decimals, as 6 would write the 1e-60 shapes as points, and say so)
    good = tmp_path / "case.json"
    good.write_text(case(f"[[0,0],[{scale},0],[{scale},{scale}],[0,{scale}]]", f"[[0,0],[{4 * scale},0],[0,{3 * scale}]]"))
    result = invoke(["morph", str(good), "--no-cache", "--precision", "exact", "-o", str(tmp_path / "out.json")])
    assert result.exit_code == 0 and result.stderr.splitlines() == [f"wrote {tmp_path / 'out.json'}"]


def test_a_compressed_svg_that_unpacks_too_far_is_refused(tmp_path, monkeypatch):
    from polymorph_cli.io import svgin

    monkeypatch.setattr(svgin, "GUNZIPPED_AT_MOST", 4096)
    bad = tmp_path / "bad.svgz"
    bad.write_bytes(gzip.compress(svg(" " * 5000 + '<rect width="5" height="5"/>').encode()))
    result = invoke(["morph", str(bad), BLOB, "-o", str(tmp_path / "out.json")])
    assert_one_clean_line(result, 1, "unpacks to more than", str(bad))
    assert sorted(p.name for p in tmp_path.iterdir()) == ["bad.svgz"]


@pytest.mark.parametrize(
    "content, message",
    [
        ("[" * 100_000, "nested too deeply"),
        ('{"format": "polymorph-frames", "t": [0, 1], "frames": [[[0, 0]], [[1e400, 0]]]}', "malformed"),
        ('{"format": "polymorph-frames", "t": [0, 1], "frames": [[[0, 0]], [[0]]]}', "malformed"),
        (f'{{"format": "polymorph-frames", "t": [0, 1], "frames": [[[0, {10**400}]], [[0, 0]]]}}', "malformed"),
        ('{"format": "polymorph-frames", "t": {}, "frames": []}', "malformed"),
        ('{"format": "other"}', "not a polymorph-frames"),
        ('{"format": "polymorph-frames", "t": [0, 1], "frames": [[[0, 0], [1e308, 0], [0, 1]], '
         '[[0, 0], [1, 0], [0, 1]]]}', "beyond"),
        ('{"format": "polymorph-frames", "t": [0, 1], "frames": [[["0", 0], [1, 0], [0, 1]], '
         '[[0, 0], [1, 0], [0, 1]]]}', "malformed"),
        ('{"format": "polymorph-frames", "t": ["0", 1], "frames": [[[0, 0], [1, 0], [0, 1]], '
         '[[0, 0], [1, 0], [0, 1]]]}', "malformed"),
        ('{"format": "polymorph-frames", "t": [0, 1], "frames": [[[true, 0], [1, 0], [0, 1]], '
         '[[0, 0], [1, 0], [0, 1]]]}', "malformed"),
        ('{"format": "polymorph-frames", "t": [0, 1], "frames": [[[0, 0], [1, 0]], [[0, 0], [1, 0]]]}', "malformed"),
        ('{"format": "polymorph-frames", "version": 3, "t": [0], "frames": [[[0, 0], [1, 0], [0, 1]]]}', "version 3"),
        ('{"format": "polymorph-frames", "t": [0, 1e308], "frames": [[[0, 0], [1, 0], [0, 1]], '
         '[[0, 0], [2, 0], [0, 1]]]}', "a t outside 0 to 1"),  # NaN figures, numpy's warnings
    ],
    ids=["nested", "inf", "ragged", "huge-int", "t-object", "wrong-format", "huge", "string-xy", "string-t",
         "bool-xy", "two-vertices", "version-3", "t-beyond-1"],
)
@pytest.mark.parametrize("command", ["check", "score"])
def test_bad_frames_files(tmp_path, command, content, message):
    bad = tmp_path / "bad.json"
    _write(bad, content)
    args = ["check", str(bad), str(bad)] if command == "check" else ["score", str(bad)]
    assert_one_clean_line(invoke(args), 1, message, str(bad))


@pytest.mark.parametrize("part", ["1e400", "0.5", "true", '"0"'])
def test_score_refuses_ring_numbers_that_are_not_whole(tmp_path, part):
    tri = "[[0,0],[1,0],[0,1]]"
    bad = tmp_path / "f.json"
    bad.write_text(f'{{"format": "polymorph-frames", "version": 2, "t": [0, 1], '
                   f'"rings": [{{"part": {part}, "hole": false}}], "frames": [[{tri}], [{tri}]]}}')
    result = invoke(["score", str(bad)])
    assert_one_clean_line(result, 1, "malformed frames file", str(bad))


@pytest.mark.parametrize("change, message", [
    ({"pairs": [[0, 0]]}, '"pairs"'), ({"pairs": "x"}, '"pairs"'), ({"pairs": [{"source": 0, "target": 0}]}, '"pairs"'),
    ({"pairs": [{"source": 0, "target": 0, "frame_vertex": 10**30}]}, '"pairs"'),
    ({"correspondence": "x"}, '"correspondence"'), ({"correspondence": [[0, 1], [2]]}, '"correspondence"'),
    ({"correspondence": [[2, 1e400]]}, '"correspondence"'), ({"correspondence": [[2, float("nan")]]}, '"correspondence"'),
], ids=["pairs-lists", "pairs-string", "pair-no-frame-vertex", "pair-huge", "corr-string", "corr-ragged",
        "corr-inf", "corr-nan"])
def test_score_with_a_case_checks_the_frames_file(tmp_path, change, message):
    import json

    good = tmp_path / "good.json"
    assert invoke(["morph", str(SAMPLES / "star-to-cross.json"), "--frames", "3", "-o", str(good), "-q"]).exit_code == 0
    doc = json.loads(good.read_text())
    if isinstance(change.get("correspondence"), list):  # the changed pairs, then the file's own
        change = {"correspondence": change["correspondence"] + doc["correspondence"][len(change["correspondence"]):]}
    bad = tmp_path / "bad.json"
    bad.write_text(json.dumps({**doc, **change}).replace("Infinity", "1e400"))
    result = invoke(["score", str(bad), "--case", str(SAMPLES / "star-to-cross.json")])
    assert_one_clean_line(result, 1, message, str(bad))


def test_out_of_range_geojson_is_refused_before_any_repair(tmp_path):
    # The lenient reading of GeoJSON mends rings that break the rules; values no shape may
    # have are refused first (GEOS warned of overflows on the way).
    bad = tmp_path / "bad.geojson"
    bad.write_text('{"type": "Polygon", "coordinates": [[[0, 0], [1e200, 0], [0, 1e200]]]}')
    result = invoke(["morph", str(bad), BLOB, "-o", str(tmp_path / "out.json")])
    assert_one_clean_line(result, 1, "beyond", str(bad))


def test_a_rep_file_alone_or_prepared_again(tmp_path):
    rep = tmp_path / "blob.rep"
    assert invoke(["prepare", BLOB, "-o", str(rep), "-q"]).exit_code == 0
    assert_one_clean_line(invoke(["morph", str(rep), "-o", str(tmp_path / "out.json")]), 1, "give a source and a target",
                          str(rep))
    assert_one_clean_line(invoke(["prepare", str(rep), "-o", str(tmp_path / "again.rep")]), 1,
                          "a representation file already", str(rep))
    assert sorted(p.name for p in tmp_path.iterdir()) == ["blob.rep"]


def test_a_cache_directory_that_is_a_file(tmp_path):
    blocker = tmp_path / "cache"
    blocker.write_text("x")
    for command in ("info", "clear"):
        assert_one_clean_line(invoke(["cache", command, "--cache-dir", str(blocker)]), 1, "not a directory", str(blocker))
    result = invoke(["morph", GOOD_CASE, "-o", str(tmp_path / "out.json"), "--cache-dir", str(blocker)])
    assert result.exit_code == 0, result.stderr
    assert result.stderr.splitlines() == [f"warning: cache directory {blocker}: not a directory; running without "
                                          "the cache", f"wrote {tmp_path / 'out.json'}"]
    assert blocker.read_text() == "x"


def test_a_rep_path_that_is_a_directory(tmp_path):
    bad = tmp_path / "d.rep"
    bad.mkdir()
    result = invoke(["morph", str(bad), BLOB, "-o", str(tmp_path / "out.json")])
    assert_one_clean_line(result, 1, "cannot read", str(bad))


@pytest.mark.parametrize("content", [b"PK\x03\x04 not really a zip", b"just text", b"\x93NUMPY not a zip",
                                     b"\x93POLYMORPH-ARRAYS\n\x05\0\0\0\0\0\0\0[[]]]"])
def test_bad_rep_file(tmp_path, content):
    bad = tmp_path / "bad.rep"
    bad.write_bytes(content)
    result = invoke(["morph", str(bad), BLOB, "-o", str(tmp_path / "out.json")])
    assert_one_clean_line(result, 1, "not a valid representation file", str(bad))
    assert "pickle" not in result.stderr  # numpy's advice to load it unsafely


@pytest.mark.parametrize("damage, message", [
    (lambda v: v[:2], "vectors has 2 rows for 5 vertices"),
    (lambda v: np.full_like(v, np.nan), "vectors is not finite"),
    (lambda v: v * 1e150, "do not fit its ring"),  # NaN frames, exit 0
    (lambda v: v.astype(str), "not of double precision"),  # an internal error (an .npz .rep file)
    (lambda v: v.real, "not of double precision"),
])
def test_made_up_rep_file_with_a_valid_checksum(tmp_path, damage, message):
    # A hostile .rep can carry a correct checksum; its arrays are checked against the ring.
    import io

    shape = np.array([[0, 0], [4, 0], [4, 4], [0, 4], [2, 2.5]], float)
    ring = make_ring(shape)
    rep = represent(ring.points, MorphParams())
    bad_rep = records.replace(rep, vectors=damage(rep.vectors))
    bad = tmp_path / "bad.rep"
    key = cache.entry_key(ring.points, MorphParams())
    if bad_rep.vectors.dtype.kind in "fc":
        bad.write_bytes(cache.encode(bad_rep, ring.points, key, {"input": shape}))
    else:  # not plain numbers: only an .npz archive (an earlier version's .rep file) holds them
        buf = io.BytesIO()
        np.savez(buf, **cache._entry_arrays(bad_rep, ring.points, key, {"input": shape}))
        bad.write_bytes(buf.getvalue())
    result = invoke(["morph", str(bad), BLOB, "-o", str(tmp_path / "out.json")])
    assert_one_clean_line(result, 1, message, str(bad))
    assert not (tmp_path / "out.json").exists()


@pytest.mark.parametrize(
    "content, out, message",
    [
        ('{"polygon": [[0, 0], [1, 0]]}', None, "at least 3 distinct"),
        ("[" * 100_000, None, "nested too deeply"),
        ('{"polygon": [[0, 0], [1, 0], [0, 1]]}', ".", "is a directory"),
    ],
    ids=["two-vertices", "nested", "output-dir"],
)
def test_prepare_names_the_shape(tmp_path, monkeypatch, content, out, message):
    monkeypatch.chdir(tmp_path)
    Path("shape.json").write_text(content)
    result = invoke(["prepare", "shape.json", *(["-o", out] if out else [])])
    assert_one_clean_line(result, 1, message, None if out else "shape.json")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["shape.json"]


def test_a_closed_output_pipe_is_exit_1_without_a_traceback(tmp_path, monkeypatch):
    def closed(text):
        raise BrokenPipeError(32, "Broken pipe")

    monkeypatch.setattr(cli, "_to_stdout", closed)
    good = tmp_path / "case.json"
    good.write_text(GOOD)
    result = invoke(["morph", str(good)])
    assert result.exit_code == 1 and isinstance(result.exception, SystemExit)
    assert "Traceback" not in result.stderr


def test_input_is_a_directory(tmp_path):
    (tmp_path / "d.json").mkdir()
    result = invoke(["morph", str(tmp_path / "d.json"), "-o", str(tmp_path / "out.json")])
    assert_one_clean_line(result, 1, "cannot read", str(tmp_path / "d.json"))


# Output paths: the case is good, the place to write is not.
@pytest.mark.parametrize(
    "setup, out, args, message",
    [
        (lambda d: (d / "dir.json").mkdir(), "dir.json", [], "is a directory"),
        (lambda d: None, "missing/out.json", [], "cannot write"),
        (lambda d: None, "x" * 300 + ".json", [], "cannot write"),
        (lambda d: (d / "file").write_text("x"), "file/out.json", [], "cannot write"),
        (lambda d: (d / "file").write_text("x"), "file", ["--format", "svg"], "not a directory"),
        (lambda d: (d / "s.svg").mkdir(), "s.svg", ["--format", "sheet"], "is a directory"),
        (lambda d: (d / "s.png").mkdir(), "s.svg", ["--format", "sheet"], "is a directory"),
        (lambda d: (d / "a.gif").mkdir(), "a.gif", ["--format", "gif", "--size", "20"], "is a directory"),
        (lambda d: None, ".", [], "is a directory"),
    ],
    ids=["dir", "missing-parent", "name-too-long", "parent-is-file", "svg-into-file", "sheet-svg-dir",
         "sheet-png-dir", "gif-dir", "dot"],
)
def test_bad_output_paths_write_nothing(tmp_path, monkeypatch, setup, out, args, message):
    monkeypatch.chdir(tmp_path)
    (tmp_path / "case.json").write_text(GOOD)
    setup(tmp_path)
    before = sorted(str(p.relative_to(tmp_path)) for p in tmp_path.rglob("*"))
    result = invoke(["morph", "case.json", "-o", out, *args])
    assert_one_clean_line(result, 1, message, None)
    assert sorted(str(p.relative_to(tmp_path)) for p in tmp_path.rglob("*")) == before


@pytest.mark.parametrize("args", [
    ["morph", "case.json", "-o", "out.json/"],
    ["morph", "case.json", "--format", "gif", "-o", "a.gif/"],
    ["prepare", str(SAMPLES / "svg" / "hand.svg"), "-o", "hand.rep/"],
], ids=["json", "gif", "prepare"])
def test_an_output_file_written_as_a_directory_is_refused(tmp_path, monkeypatch, args):
    monkeypatch.chdir(tmp_path)
    (tmp_path / "case.json").write_text(GOOD)
    result = invoke(args)
    assert_one_clean_line(result, 2, "names a directory", None)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["case.json"]
    frames = invoke(["morph", "case.json", "--format", "svg", "-o", "frames/", "--frames", "3"])
    assert frames.exit_code == 0 and len(list((tmp_path / "frames").iterdir())) == 3


@pytest.mark.skipif(os.geteuid() == 0, reason="root may write anywhere")
def test_read_only_directory(tmp_path):
    (tmp_path / "case.json").write_text(GOOD)
    locked = tmp_path / "locked"
    locked.mkdir()
    locked.chmod(stat.S_IRUSR | stat.S_IXUSR)
    try:
        result = invoke(["morph", str(tmp_path / "case.json"), "-o", str(locked / "out.json")])
        assert_one_clean_line(result, 1, "cannot write", str(locked / "out.json"))
    finally:
        locked.chmod(0o700)


def test_frames_that_cannot_fit_in_memory_are_refused_with_the_estimate(tmp_path, monkeypatch):
    monkeypatch.setattr(cli, "available_memory", lambda: 1_000_000)
    bad = tmp_path / "case.json"
    bad.write_text(GOOD)
    # Standard output and SVG frames hold every frame (a JSON file is written frame by frame).
    result = invoke(["morph", str(bad), "--frames", "50000"])
    assert_one_clean_line(result, 1, "GiB, more than the 0.00 GiB available", str(bad))
    result = invoke(["morph", str(bad), "--frames", "50000", "--format", "svg", "-o", str(tmp_path / "out")])
    assert_one_clean_line(result, 1, "GiB, more than the 0.00 GiB available", str(bad))
    assert not (tmp_path / "out").exists()
    assert invoke(["morph", str(bad), "--frames", "20", "-o", str(tmp_path / "out.json")]).exit_code == 0
    # One large animation frame: the supersampled image being drawn counts (8192 pixels
    # square is 3.2 GB of RGB at 4x; it ran out of memory, or for minutes, unrefused).
    monkeypatch.setattr(cli, "available_memory", lambda: 2 * 2**30)
    result = invoke(["morph", str(bad), "--frames", "2", "--format", "gif", "--size", "8192",
                     "-o", str(tmp_path / "a.gif")])
    assert_one_clean_line(result, 1, "at 8192x8192 pixels need about", str(bad))
    assert "or a smaller --size" in result.stderr and not (tmp_path / "a.gif").exists()


def test_unexpected_errors_are_one_line_unless_debugging(tmp_path, monkeypatch):
    def broken(*args, **kwargs):
        raise ZeroDivisionError("an unforeseen bug")

    monkeypatch.setattr("polymorph_cli.core.shape_pipeline.prepare_shape", broken)
    good = tmp_path / "case.json"
    good.write_text(GOOD)
    result = invoke(["morph", str(good), "-o", str(tmp_path / "out.json")])
    assert result.exit_code == 1 and isinstance(result.exception, SystemExit)
    (line,) = result.stderr.splitlines()
    assert "internal error (ZeroDivisionError: an unforeseen bug)" in line and str(good) in line
    assert "POLYMORPH_DEBUG=1" in line
    debug = invoke(["morph", str(good)], env={"POLYMORPH_DEBUG": "1"})
    assert isinstance(debug.exception, ZeroDivisionError)  # the real exception, traceback and all
    assert not (tmp_path / "out.json").exists()
    existing = tmp_path / "old.json"  # an output that exists is no input to name
    existing.write_text("old")
    (line,) = invoke(["morph", str(good), "-o", str(existing), "--cache-dir", str(tmp_path)]).stderr.splitlines()
    assert line.startswith(f"Error: {good}: internal error") and str(existing) not in line


def test_output_names_up_to_the_file_systems_limit_are_written(tmp_path):
    """A temporary name adds 18 bytes to the output's: it is cut to fit NAME_MAX, so a
    250-byte name (legal) is written, JSON file and SVG frame folder alike."""
    (tmp_path / "good.json").write_text(GOOD)
    for fmt, name in (("json", "c" * 245 + ".json"), ("svg", "d" * 250)):
        out = tmp_path / name
        result = invoke(["morph", str(tmp_path / "good.json"), "--format", fmt, "--frames", "3", "-o", str(out),
                         "-q", "--no-cache"])
        assert result.exit_code == 0, result.stderr
        assert out.exists() and {p.name for p in tmp_path.iterdir()} >= {name}
    assert {p.name for p in tmp_path.iterdir()} == {"good.json", "c" * 245 + ".json", "d" * 250}
    assert len(list((tmp_path / ("d" * 250)).iterdir())) == 3


def test_names_too_long_are_one_line_or_a_warning(tmp_path):
    (tmp_path / "good.json").write_text(GOOD)
    too_long = tmp_path / ("a" * 256)
    out = tmp_path / "out.json"
    result = invoke(["morph", str(tmp_path / "good.json"), "-o", str(out)], env={"POLYMORPH_CACHE_DIR": str(too_long)})
    assert result.exit_code == 0 and out.exists()
    assert "file name too long; running without the cache" in result.stderr
    for args in (["cache", "info"], ["cache", "clear", "--cache-dir", str(too_long)]):
        result = invoke(args, env={"POLYMORPH_CACHE_DIR": str(too_long)})
        assert_one_clean_line(result, 1, "file name too long", str(too_long))
    result = invoke(["morph", str(tmp_path / "good.json"), "--format", "svg", "-o", str(tmp_path / ("b" * 300))])
    assert_one_clean_line(result, 1, "File name too long", "b" * 300)
    for name in ("c" * 256 + ".json", "é" * 127 + ".json"):
        result = invoke(["morph", str(tmp_path / "good.json"), "-o", str(tmp_path / name), "--no-cache"])
        assert_one_clean_line(result, 1, "File name too long", name)
    assert {p.name for p in tmp_path.iterdir()} == {"good.json", "out.json"}


def test_a_cache_directory_below_a_file_is_one_warning(tmp_path):
    (tmp_path / "file").write_text("")
    out = tmp_path / "out.json"
    result = invoke(["morph", str(SAMPLES / "circle30-to-flower800.json"), "-o", str(out)],
                    env={"POLYMORPH_CACHE_DIR": str(tmp_path / "file" / "sub")})
    assert result.exit_code == 0 and out.exists()
    assert [ln for ln in result.stderr.splitlines() if "warning" in ln] == [
        f"warning: cache directory {tmp_path / 'file' / 'sub'}: not a directory; running without the cache"]


def test_figures_of_ends_with_no_area_are_null_not_infinity(tmp_path):
    """Ends shrunk to a point: figures relative to their area or length are no number, and
    --json stays JSON (it printed Infinity, with numpy's overflow warnings)."""
    import json

    bad = tmp_path / "f.json"
    bad.write_text('{"format": "polymorph-frames", "t": [0, 0.5, 1], "frames": [[[0, 0], [0, 0], [0, 0]], '
                   '[[0, 0], [0, 1e10], [1e10, 0]], [[0, 0], [0, 0], [0, 0]]]}')
    result = invoke(["score", str(bad), "--json"])
    assert result.exit_code == 0 and not result.stderr
    figures = json.loads(result.stdout, parse_constant=lambda name: pytest.fail(f"{name} in JSON"))
    assert figures["area_deviation"] is None and figures["perimeter_deviation"] is None
    assert figures["distortion"] is None and figures["self_intersecting_frames"] == 2


def test_decimals_too_few_for_the_shapes_are_said(tmp_path):
    """A shape 1e-7 across at the default 6 decimals was written as a point, silently."""
    tiny = tmp_path / "tiny.json"
    tiny.write_text('{"source": [[0,0],[1e-7,0],[1e-7,1e-7],[0,1e-7]], "target": [[0,0],[4e-7,0],[0,3e-7]]}')
    for extra, said in (([], True), (["--precision", "12"], False), (["--precision", "exact"], False)):
        out = tmp_path / "out.json"
        result = invoke(["morph", str(tiny), "--frames", "3", "-o", str(out), "--no-cache", *extra])
        assert result.exit_code == 0 and out.exists(), result.stderr
        assert ("at 6 decimals their frames are written with fewer than 2 digits across" in result.stderr) == said


def test_a_file_name_with_a_line_break_stays_one_line(tmp_path):
    bad = tmp_path / "bad\nname.json"
    bad.write_text(case("[[0,0],[1,0]]"))
    for args in (["morph", str(bad), "-o", str(tmp_path / "out.json")], ["score", str(tmp_path / "no\rsuch.json")]):
        result = invoke(args)
        assert result.exit_code in (1, 2)
        lines = [ln for ln in result.stderr.splitlines() if ln.startswith("Error:")]
        assert len(lines) == 1 and ("bad\\nname.json" in lines[0] or "no\\rsuch.json" in lines[0]), result.stderr


def test_an_element_id_for_a_rep_file_is_refused_as_for_json(tmp_path):
    rep = tmp_path / "square.rep"
    cache.write_rep(rep, np.array([[0, 0], [4, 0], [4, 4], [0, 4]], float), MorphParams())
    for option in ("--source-id", "--target-id"):
        inputs = [str(rep), BLOB] if option == "--source-id" else [BLOB, str(rep)]
        result = invoke(["morph", *inputs, option, "part", "-o", str(tmp_path / "out.json")])
        assert_one_clean_line(result, 1, "element ids only apply to SVG and GeoJSON files", str(rep))
    assert not (tmp_path / "out.json").exists()


def test_a_pair_on_a_closing_repeat_pairs_vertex_zero(tmp_path):
    """A pair on the closing repeat was "out of range"; on an interior repeat it pairs the
    vertex repeated. Both now pair that vertex."""
    import json

    frames = {}
    for name, source, pair in (("closed", "[[0,0],[4,0],[4,4],[0,4],[0,0]]", "[[4,1]]"),
                               ("open", "[[0,0],[4,0],[4,4],[0,4]]", "[[0,1]]")):
        good = tmp_path / f"{name}.json"
        good.write_text(case(source, extra=f', "correspondence": {pair}'))
        out = tmp_path / f"{name}-frames.json"
        result = invoke(["morph", str(good), "--no-cache", "-o", str(out)])
        assert result.exit_code == 0, result.stderr
        frames[name] = json.loads(out.read_text())["frames"]
    assert frames["closed"] == frames["open"]


def test_a_compressed_svg_of_several_gzip_members_is_read_whole(tmp_path):
    """gzip reads concatenated members as one stream; only the first was read."""
    text = svg('<rect width="5" height="5"/><rect x="10" width="5" height="5"/>').encode()
    whole, split = tmp_path / "whole.svgz", tmp_path / "split.svgz"
    whole.write_bytes(gzip.compress(text))
    split.write_bytes(gzip.compress(text[:60]) + gzip.compress(text[60:]))
    outs = []
    for source in (whole, split):
        out = tmp_path / f"{source.stem}.json"
        result = invoke(["morph", str(source), BLOB, "--no-cache", "-o", str(out), "-q"])
        assert result.exit_code == 0, result.stderr
        outs.append(out.read_bytes())
    assert outs[0] == outs[1]


def test_gzip_members_past_a_budget_filled_exactly_are_refused(tmp_path, monkeypatch):
    """A first member of exactly the budget left no room, and zlib takes a max_length of 0
    as no limit: the next member was unpacked whole (a bomb's gigabytes) before the size
    check refused it."""
    import zlib

    from polymorph_cli.io import svgin

    limits: list[int] = []
    real = zlib.decompressobj

    class Recording:
        def __init__(self, *args, **kwargs):
            self.inner = real(*args, **kwargs)

        def decompress(self, data, max_length=0):
            limits.append(max_length)
            return self.inner.decompress(data, max_length)

        def __getattr__(self, name):
            return getattr(self.inner, name)

    monkeypatch.setattr(zlib, "decompressobj", Recording)
    monkeypatch.setattr(svgin, "GUNZIPPED_AT_MOST", 4096)
    bad = tmp_path / "bad.svgz"
    bad.write_bytes(gzip.compress(b" " * 4096) + gzip.compress(b" " * 100_000))
    result = invoke(["morph", str(bad), BLOB, "-o", str(tmp_path / "out.json")])
    assert_one_clean_line(result, 1, "unpacks to more than", str(bad))
    assert limits and all(limit > 0 for limit in limits)
