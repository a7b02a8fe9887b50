import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from click.testing import CliRunner

from polymorph_cli.cli import main
from tests.conftest import SAMPLES

CASE = str(SAMPLES / "star-to-cross.json")


def run(*args):
    return CliRunner().invoke(main, list(args), catch_exceptions=False)


def test_json_output_has_frames_and_correspondence(tmp_path):
    out = tmp_path / "f.json"
    result = run("morph", CASE, "--frames", "5", "-o", str(out))
    assert result.exit_code == 0, result.output
    doc = json.loads(out.read_text())
    assert doc["format"] == "polymorph-frames" and doc["version"] == 1
    assert doc["t"] == [0.0, 0.25, 0.5, 0.75, 1.0]
    assert len(doc["frames"]) == 5
    assert {len(f) for f in doc["frames"]} == {doc["vertices"]} == {len(doc["correspondence"])}
    assert doc["params"]["scheme"] == "implicit"


def test_output_is_deterministic(tmp_path):
    a, b = tmp_path / "a.json", tmp_path / "b.json"
    run("morph", CASE, "-o", str(a))
    run("morph", CASE, "-o", str(b))
    assert a.read_bytes() == b.read_bytes()


def test_svg_frames_share_a_viewbox(tmp_path):
    result = run("morph", CASE, "--frames", "4", "--format", "svg", "-o", str(tmp_path / "svg"))
    assert result.exit_code == 0, result.output
    files = sorted((tmp_path / "svg").iterdir())
    assert [f.name for f in files] == [f"frame-{k:03d}.svg" for k in range(4)]
    boxes = {f.read_text().split('viewBox="')[1].split('"')[0] for f in files}
    assert len(boxes) == 1


def test_two_polygon_files_with_pairs(tmp_path):
    case = json.loads(Path(CASE).read_text())
    (tmp_path / "a.json").write_text(json.dumps({"polygon": case["source"]}))
    (tmp_path / "b.json").write_text(json.dumps(case["target"]))
    result = run("morph", str(tmp_path / "a.json"), str(tmp_path / "b.json"), "--pairs", "0:0,4:6")
    assert result.exit_code == 0, result.output
    doc = json.loads(result.stdout)
    assert [p["source"] for p in doc["pairs"]] == [0, 4]
    for p in doc["pairs"]:
        assert doc["correspondence"][p["frame_vertex"]] == [p["source"], p["target"]]
        assert doc["frames"][-1][p["frame_vertex"]] == pytest.approx(case["target"][p["target"]])


@pytest.mark.parametrize(
    "content, args, code, message",
    [
        ("{", [], 1, "not valid JSON"),
        ('{"source": [[0,0],[1,0]], "target": [[0,0],[1,0],[0,1]]}', [], 1, "at least 3 distinct"),
        ('{"source": [[0,0],[2,2],[2,0],[0,1]], "target": [[0,0],[1,0],[0,1]]}', [], 1, "not simple"),
        ('{"source": [[0,0],[1,0],[1e999,1]], "target": [[0,0],[1,0],[0,1]]}', [], 1, "non-finite"),
        ('{"source": [[0,0],[1,0],[2,0]], "target": [[0,0],[1,0],[0,1]]}', [], 1, "zero area"),
        ('{"target": []}', [], 1, "needs \"source\""),
        ('{"source": [[0,0],[1,0],[0,1]], "target": [[0,0],[1,0],[0,1]]}', ["--pairs", "0:7"], 1, "out of range"),
        ('{"source": [[0,0],[1,0],[0,1]], "target": [[0,0],[1,0],[0,1]]}', ["--pairs", "0:0,0:1"], 1, "more than one pair"),
        ('{"source": [[0,0],[2,0],[2,2],[0,2]], "target": [[0,0],[2,0],[2,2],[0,2]]}', ["--pairs", "0:0,1:2,2:1"], 1, "cross"),
        ('{"source": [[0,0],[1,0],[0,1]], "target": [[0,0],[1,0],[0,1]]}', ["--frames", "1"], 2, "at least 2"),
        ('{"source": [[0,0],[1,0],[0,1]], "target": [[0,0],[1,0],[0,1]]}', ["--pairs", "zero"], 2, "SOURCE:TARGET"),
    ],
)
def test_bad_input_is_one_line_and_leaves_nothing(tmp_path, content, args, code, message):
    case = tmp_path / "case.json"
    case.write_text(content)
    out = tmp_path / "out.json"
    result = CliRunner().invoke(main, ["morph", str(case), "-o", str(out), *args])
    assert result.exit_code == code
    assert message in result.output
    assert "Traceback" not in result.output
    if code == 1:
        line = [ln for ln in result.output.splitlines() if ln.startswith("Error")]
        assert len(line) == 1 and str(case) in line[0] or "pair" in line[0] or "frames" in line[0]
    assert not out.exists()
    assert sorted(p.name for p in tmp_path.iterdir()) == ["case.json"]


def test_missing_file_and_unwritable_output(tmp_path):
    result = CliRunner().invoke(main, ["morph", str(tmp_path / "nope.json")])
    assert result.exit_code == 1 and "no such file" in result.output
    blocker = tmp_path / "file"
    blocker.write_text("x")
    result = CliRunner().invoke(main, ["morph", CASE, "--format", "svg", "-o", str(blocker / "d")])
    assert result.exit_code == 1 and "Traceback" not in result.output


def test_help_lists_defaults():
    result = run("morph", "--help")
    assert "[default: 21]" in result.output and "[default: json]" in result.output


def test_core_imports_no_cli_or_svg_modules():
    code = (
        "import sys, polymorph_cli.core.pipeline as p, polymorph_cli; "
        "bad = [m for m in ('click', 'svgwrite', 'svgpathtools') if m in sys.modules]; "
        "print(bad); sys.exit(1 if bad else 0)"
    )
    # The package root re-exports the API only, so importing it must stay light too.
    assert subprocess.run([sys.executable, "-c", code]).returncode == 0


@pytest.mark.parametrize(
    "svg_body, extra, message",
    [
        ('<rect id="a" width="5" height="5"/>', ["--source-id", "nope"], "no drawn shape or group with id 'nope'"),
        ('<path d="M0 0 L5 0"/>', [], "fewer than 3 distinct points"),
        ('<path d="M0 0 L5 0 L 5 5 # Z"/>', [], "unparsable path"),
    ],
)
def test_bad_svg_input_is_one_line(tmp_path, svg_body, extra, message):
    bad = tmp_path / "bad.svg"
    bad.write_text(f'<svg xmlns="http://www.w3.org/2000/svg">{svg_body}</svg>')
    out = tmp_path / "out.json"
    result = CliRunner().invoke(main, ["morph", str(bad), str(SAMPLES / "svg" / "blob.svg"), *extra,
                                       "-o", str(out)])
    assert result.exit_code == 1
    assert message in result.output and str(bad) in result.output
    assert len(result.output.strip().splitlines()) == 1 and "Traceback" not in result.output
    assert not out.exists()


def test_prepare_and_svg_frames_may_not_overwrite_an_input(tmp_path):
    # prepare's default output of a file named x.rep is x.rep itself; a frame of an svg
    # directory may carry an input's name.
    shape = tmp_path / "s.rep"
    shape.write_text('{"polygon": [[0, 0], [4, 0], [4, 4], [0, 4]]}')
    for args in (["prepare", str(shape)], ["prepare", str(shape), "-o", str(shape)]):
        result = CliRunner().invoke(main, args)
        assert result.exit_code == 2 and "is an input file" in result.output
    source = tmp_path / "frame-000.svg"
    source.write_text((SAMPLES / "svg" / "blob.svg").read_text())
    before = source.read_text()
    result = CliRunner().invoke(main, ["morph", str(source), str(SAMPLES / "svg" / "hand.svg"), "--format", "svg",
                                       "-o", str(tmp_path), "--frames", "3"])
    assert result.exit_code == 2 and "is an input file" in result.output
    assert source.read_text() == before


def test_unwritable_output_file(tmp_path):
    blocker = tmp_path / "file"
    blocker.write_text("x")
    result = CliRunner().invoke(main, ["morph", CASE, "-o", str(blocker / "out.json")])
    assert result.exit_code == 1 and "cannot write" in result.output


def test_output_may_not_overwrite_an_input(tmp_path):
    case = tmp_path / "case.json"
    case.write_text(Path(CASE).read_text())
    result = CliRunner().invoke(main, ["morph", str(case), "-o", str(case)])
    assert result.exit_code == 2 and "is an input file" in result.output
    assert case.read_text() == Path(CASE).read_text()


def test_frame_at_half_is_the_same_for_3_and_21_frames(tmp_path):
    import json

    case = str(SAMPLES / "coast-to-2.json")  # a pair whose frames get repaired
    runner = CliRunner()
    out3, out21 = tmp_path / "3.json", tmp_path / "21.json"
    assert runner.invoke(main, ["morph", case, "--frames", "3", "-o", str(out3)]).exit_code == 0
    assert runner.invoke(main, ["morph", case, "--frames", "21", "-o", str(out21)]).exit_code == 0
    a, b = json.loads(out3.read_text()), json.loads(out21.read_text())
    assert a["t"][1] == b["t"][10] == 0.5
    assert a["frames"][1] == b["frames"][10]


def test_start_up_loads_only_what_a_command_needs():
    # --help needs neither the core nor scipy; a small morph needs no scipy (its solves
    # run in Python below PYTHON_SOLVE_UP_TO vertices), nor numpy.ma (np.median loads it),
    # hashlib (no cache) or the thread pools large rings use.
    code = (
        "import sys; from polymorph_cli.cli import main\n"
        "try: main(sys.argv[1:])\n"
        "except SystemExit: pass\n"
        "print(' '.join(m for m in ('scipy', 'polymorph_cli.core.pipeline', 'PIL', 'svgpathtools', 'numpy.ma', "
        "'hashlib', 'concurrent.futures') if m in sys.modules))"
    )
    def loaded(*args):
        proc = subprocess.run([sys.executable, "-c", code, *args], capture_output=True, text=True, timeout=120)
        return proc.stdout.split("\n")[-2].split()

    assert loaded("--help") == []
    assert loaded("morph", CASE, "-q", "--no-cache") == ["polymorph_cli.core.pipeline"]


# --- shapes of several rings ---------------------------------------------------------

OQ = str(SAMPLES / "O-to-Q.json")


def test_verbose_lists_the_ring_matching_and_match_overrides_it(tmp_path):
    res = CliRunner().invoke(main, ["morph", str(SAMPLES / "B-to-8.json"), "-v", "-o", str(tmp_path / "a.json")])
    assert res.exit_code == 0, res.output
    lines = [x for x in res.stderr.splitlines() if x.startswith("match:")]
    assert len(lines) == 3 and "source ring 1 (hole 0 of part 0" in lines[1]
    auto = json.loads((tmp_path / "a.json").read_text())["rings"]
    assert [(r["source"], r["target"]) for r in auto] == [(0, 0), (1, 1), (2, 2)]
    res = run("morph", str(SAMPLES / "B-to-8.json"), "--match", "1:2", "-o", str(tmp_path / "b.json"))
    assert res.exit_code == 0, res.output
    forced = json.loads((tmp_path / "b.json").read_text())["rings"]
    assert {(r["source"], r["target"]) for r in forced} == {(0, 0), (1, 2), (2, 1)}
    bad = run("morph", str(SAMPLES / "B-to-8.json"), "--match", "0:1", "-o", str(tmp_path / "c.json"))
    assert bad.exit_code == 1 and "a hole can only match a hole" in bad.output
    assert not (tmp_path / "c.json").exists()


def _oq_frames(tmp_path, count):
    """O-to-Q morphed into `count` frames: the file and its document."""
    out = tmp_path / "oq.json"
    assert run("morph", OQ, "--frames", str(count), "-o", str(out)).exit_code == 0
    return out, json.loads(out.read_text())


def test_score_and_check_read_frames_of_several_rings(tmp_path):
    out, doc = _oq_frames(tmp_path, 7)
    assert doc["version"] == 2 and len(doc["frames"][0]) == len(doc["rings"]) == 2
    res = run("score", str(out), "--json")
    figures = json.loads(res.stdout)
    assert figures["invalid_frames"] == 0 and figures["self_intersecting_frames"] == 0
    assert run("check", str(out), str(out)).exit_code == 0
    moved = json.loads(out.read_text())
    moved["frames"][3][1][0][0] += 1.0  # a hole's vertex
    other = tmp_path / "moved.json"
    other.write_text(json.dumps(moved))
    res = CliRunner().invoke(main, ["check", str(other), str(out)])
    assert res.exit_code == 1 and "frame 3" in res.stderr


def test_a_pair_binds_the_rings_it_touches(tmp_path):
    out = tmp_path / "p.json"
    # O-to-Q (each one polygon with a hole): the first vertex of the O's hole (ring 1) with
    # vertex 0 of the Q's outer ring cannot be; with the Q's hole it binds the holes.
    case = json.loads(Path(OQ).read_text())
    o_hole, q_hole = len(case["source"][0]), len(case["target"][0])
    res = run("morph", OQ, "--pairs", f"{o_hole}:0", "-o", str(out))
    assert res.exit_code == 1 and "a hole can only match a hole" in res.output
    res = run("morph", OQ, "--pairs", f"{o_hole}:{q_hole + 5}", "--frames", "3", "-o", str(out))
    assert res.exit_code == 0, res.output
    doc = json.loads(out.read_text())
    hole = doc["rings"][1]
    assert (hole["source"], hole["target"]) == (1, 1)
    k = hole["correspondence"].index([0, 5])  # the pair, as positions in the two holes
    assert doc["frames"][-1][1][k] == pytest.approx(case["target"][1][5], abs=1e-6)


def test_geojson_and_svg_shapes_morph_into_each_other(tmp_path):
    out = tmp_path / "m.json"
    res = run("morph", str(SAMPLES / "map-vessary.geojson"), str(SAMPLES / "svg" / "padlock-open.svg"),
              "--frames", "5", "-o", str(out))
    assert res.exit_code == 0, res.output
    doc = json.loads(out.read_text())
    assert doc["version"] == 2
    assert json.loads(run("score", str(out), "--json").stdout)["invalid_frames"] == 0


def test_prepare_refuses_a_shape_of_several_rings(tmp_path):
    res = run("prepare", str(SAMPLES / "svg" / "padlock-open.svg"), "-o", str(tmp_path / "p.rep"))
    assert res.exit_code == 1 and "holds one ring" in res.output
    assert not (tmp_path / "p.rep").exists()


def test_version_2_files_that_do_not_describe_their_rings_are_one_line_errors(tmp_path):
    out, doc = _oq_frames(tmp_path, 3)
    doc["rings"][0]["around"], doc["rings"][1]["around"] = 1, 0  # nested in a cycle
    bad = tmp_path / "bad.json"
    bad.write_text(json.dumps(doc))
    res = run("score", str(bad))
    assert res.exit_code == 1 and "malformed frames file" in res.output and str(bad) in res.output
    res = run("score", str(out), "--case", OQ)
    assert res.exit_code == 1 and "one-ring" in res.output


def test_geojson_with_overlapping_holes_takes_the_part_less_its_holes(tmp_path):
    path = tmp_path / "ov.geojson"
    path.write_text(json.dumps({"type": "Polygon", "coordinates": [
        [[0, 0], [10, 0], [10, 10], [0, 10], [0, 0]],
        [[1, 1], [1, 5], [5, 5], [5, 1], [1, 1]], [[3, 3], [3, 7], [7, 7], [7, 3], [3, 3]]]}))
    from polymorph_cli.io.inputs import load_shape
    one = load_shape(path)
    assert one.shape.hole == (False, True) and any("less its holes" in w for w in one.warnings)


def test_frames_that_wind_twice_are_untangled_and_keep_the_area_schedule(tmp_path):
    # The winding spirals (found by bench/fuzz.py): eight-step smoothing untangles every
    # frame, and the schedule's areas are met (a bound on its factor once broke them).
    from polymorph_cli.core import geometry

    case = Path(__file__).parent / "cases" / "winding-spirals.json"
    res = run("morph", str(case), "--no-cache", "--precision", "exact", "-o", str(tmp_path / "f.json"))
    assert res.exit_code == 0 and "self-intersect" not in res.output
    frames = np.array(json.loads((tmp_path / "f.json").read_text())["frames"])
    assert all(geometry.is_simple(f) for f in frames)
    areas = np.array([geometry.signed_area(f) for f in frames])
    times = np.linspace(0, 1, len(frames))
    np.testing.assert_allclose(areas, (1 - times) * areas[0] + times * areas[-1], rtol=1e-9, atol=0)


def test_repaired_frames_that_cross_once_rounded_are_reported(tmp_path, monkeypatch):
    # The repair's flow can draw detail finer than the written decimals (a rounded corner
    # into edges of 3e-8: two icon pairs did, each in one frame, until the correspondence
    # changed). The check itself is tested in tests/core/test_repair.py; here what the
    # command says when it finds such frames, each repaired frame taken to cross.
    from polymorph_cli.core.repair import FoldRepair

    check = FoldRepair.check_made
    repaired = set()

    def rounded_crossing(self, frame, t, orientation, decimals=None, repaired_frame=True):
        made = check(self, frame, t, orientation, decimals, repaired_frame)
        if repaired_frame and decimals == 6:
            self.left_rounded.add(t)
            repaired.add(t)
        return made

    monkeypatch.setattr(FoldRepair, "check_made", rounded_crossing)
    res = run("morph", str(SAMPLES / "coast-to-2.json"), "--no-cache", "--precision", "6", "-o", str(tmp_path / "a.json"))
    assert res.exit_code == 0 and repaired
    said = [line for line in res.output.splitlines() if "cross once rounded" in line]
    assert said == [f"warning: {len(repaired)} of 21 frames cross once rounded to 6 decimals: the fold repair left "
                    "detail finer than that (a higher --precision, or exact, keeps them simple)"]


def test_frames_the_repair_cannot_untangle_are_reported(tmp_path, monkeypatch):
    # A 12-vertex spiral into one 10^7 times smaller, vertex 1 paired with the last vertex
    # (found by bench/fuzz.py): the middle frames wind twice. Eight-step smoothing now
    # untangles them, so here no repair succeeds (the ladder gives up at once). The command
    # still writes its frames, and says how many cross.
    from polymorph_cli.core import geometry, repair

    monkeypatch.setattr(repair, "_ladder",
                        lambda frame, layout, raw=None: (frame, np.full(len(frame), repair.FIRST_STRENGTH), False))
    case = Path(__file__).parent / "cases" / "winding-spirals.json"
    for fmt, out in (("json", tmp_path / "f.json"), ("svg", tmp_path / "frames")):
        res = run("morph", str(case), "--frames", "21", "--format", fmt, "-o", str(out), "--no-cache",
                  "--precision", "exact" if fmt == "json" else "15")  # (6 decimals flatten the 1e-7 target)
        assert res.exit_code == 0
        said = [line for line in res.output.splitlines() if "still self-intersect" in line]
        assert len(said) == 1 and said[0].startswith("warning: ")
    frames = np.array(json.loads((tmp_path / "f.json").read_text())["frames"])
    crossing = sum(not geometry.is_simple(f) for f in frames)
    assert f"warning: {crossing} of 21 frames still self-intersect" in said[0]
    assert 0 < crossing < 21
    quiet = run("morph", str(case), "-q", "-o", str(tmp_path / "q.json"), "--no-cache")
    assert quiet.exit_code == 0 and quiet.output == ""


def test_align_chooses_how_the_outlines_are_matched(tmp_path):
    outs = {}
    for align in ("features", "arc"):
        out = tmp_path / f"{align}.json"
        res = run("morph", CASE, "--align", align, "--no-cache", "-o", str(out))
        assert res.exit_code == 0
        outs[align] = json.loads(out.read_text())
        assert outs[align]["params"]["align"] == align
    # the star's tips meet the cross's corners only with features matched
    assert outs["features"]["correspondence"] != outs["arc"]["correspondence"]
    assert outs["features"]["frames"][10] != outs["arc"]["frames"][10]
    res = run("morph", CASE, "--align", "corners", "-o", str(tmp_path / "x.json"))
    assert res.exit_code == 2 and "corners" in res.output and not (tmp_path / "x.json").exists()


def test_verbose_says_how_many_features_were_matched(tmp_path):
    said = {}
    for name in ("star-to-cross", "spiral-to-comb"):
        res = run("morph", str(SAMPLES / f"{name}.json"), "--no-cache", "-v", "-o", str(tmp_path / f"{name}.json"))
        assert res.exit_code == 0
        said[name] = [line for line in res.output.splitlines() if line.startswith("features matched:")]
    assert said["star-to-cross"] == ["features matched: 8"]  # the star's ten corners, the cross's twelve
    # the spiral's matched ends would swing it round: arc length is kept, and -v says so
    assert said["spiral-to-comb"] == ["features matched: 0 (by arc length: none found, a similar pair, or they "
                                      "would turn the morph or fold it more)"]
    res = run("morph", CASE, "--no-cache", "-v", "--align", "arc", "-o", str(tmp_path / "arc.json"))
    assert "features matched" not in res.output


def test_big_jobs_keep_freed_memory_with_the_same_output(tmp_path):
    """A job of REUSE_MEMORY_FROM vertices tunes the allocator (glibc): the output is the
    same bytes as a fresh process that does not."""
    from polymorph_cli.cli import REUSE_MEMORY_FROM

    a = np.linspace(0, 2 * np.pi, REUSE_MEMORY_FROM, endpoint=False)
    r = 1 + 0.3 * np.cos(7 * a)
    source = np.stack([r * np.cos(a), r * np.sin(a)], axis=1)
    target = np.stack([1.5 * np.cos(a), np.sin(a) + 0.2 * np.sin(3 * a)], axis=1)
    case = tmp_path / "big.json"
    case.write_text(json.dumps({"source": source.round(6).tolist(), "target": target.round(6).tolist()}))
    outputs = []
    for limit in (REUSE_MEMORY_FROM, 10**9):
        out = tmp_path / f"out-{limit}.json"
        code = ("import sys, polymorph_cli.cli as c; c.REUSE_MEMORY_FROM = int(sys.argv[1]); "
                "c.main(sys.argv[2:])")
        proc = subprocess.run([sys.executable, "-c", code, str(limit), "morph", str(case), "--frames", "5",
                               "--no-cache", "-o", str(out)], capture_output=True, text=True, timeout=120)
        assert proc.returncode == 0, proc.stderr
        outputs.append(out.read_bytes())
    assert outputs[0] == outputs[1]


def test_parts_may_overlap_and_are_drawn_as_their_union(tmp_path):
    """--parts overlap: parts moved across each other overlap on their way; `score` reads
    the rule from the file and finds every frame valid (each part with its holes), and the
    drawings fill the union (a path per part), not the overlap's even-odd hole."""
    a = np.linspace(0, 2 * np.pi, 32, endpoint=False)
    circle = lambda cx: np.stack([cx + 2 * np.cos(a), 2 + 2 * np.sin(a)], axis=1).round(6).tolist()  # noqa: E731
    square = lambda x0: [[x0, 0], [x0 + 4, 0], [x0 + 4, 4], [x0, 4]]  # noqa: E731
    case = tmp_path / "swap.json"
    case.write_text(json.dumps({"source": [[square(0)], [circle(9)]], "target": [[circle(1)], [square(6)]]}))
    out = tmp_path / "f.json"
    res = run("morph", str(case), "--match", "0:1,1:0", "--parts", "overlap", "--frames", "11", "-o", str(out))
    assert res.exit_code == 0, res.output
    doc = json.loads(out.read_text())
    assert doc["params"]["parts"] == "overlap"
    figures = json.loads(run("score", str(out), "--json").stdout)
    assert figures["invalid_frames"] == 0 and figures["self_intersecting_frames"] == 0
    doc["params"]["parts"] = "apart"  # the same frames read under the other rule
    (tmp_path / "as-apart.json").write_text(json.dumps(doc))
    figures = json.loads(run("score", str(tmp_path / "as-apart.json"), "--json").stdout)
    assert figures["invalid_frames"] > 0 and figures["self_intersecting_frames"] > 0
    sheet = tmp_path / "s.svg"
    assert run("morph", str(case), "--match", "0:1,1:0", "--parts", "overlap", "--format", "sheet",
               "-o", str(sheet)).exit_code == 0
    assert sheet.read_text().count("<path") == 2 * 7  # source, target and 5 frames, a path per part
    apart = tmp_path / "apart.svg"
    assert run("morph", str(case), "--match", "0:1,1:0", "--format", "sheet", "-o", str(apart)).exit_code == 0
    assert apart.read_text().count("<path") == 7


def test_raster_frames_fill_the_union_of_parts_that_overlap():
    from polymorph_cli.io import render

    two = np.array([[0, 0], [4, 0], [4, 4], [0, 4], [2, 2], [6, 2], [6, 6], [2, 6]], float)
    style = render.Style(fill="#000000", stroke="#000000", background="#ffffff")
    centre = (50, 50)  # of the 100 px picture of the box (0, 0)-(6, 6): inside both squares
    xor = render.raster_frames([two], (100, 100), style, sizes=(4, 4))[0]
    union = render.raster_frames([two], (100, 100), style, sizes=(4, 4), parts=(0, 1))[0]
    assert xor.getpixel(centre) == (255, 255, 255) and union.getpixel(centre) == (0, 0, 0)


def test_a_group_run_bare_shows_its_help_as_lines():
    """click 8.2+ raises the help as a usage error; escaping line breaks in messages made
    it one line of literal \\n."""
    result = CliRunner().invoke(main, ["cache"])
    text = result.output + (result.stderr if result.stderr_bytes is not None else "")
    assert "Commands:" in text and "\\n" not in text and len(text.splitlines()) > 3


def test_verbose_says_where_the_fold_repair_is_held_and_what_its_second_level_found(tmp_path):
    res = run("morph", str(SAMPLES / "spiral-to-comb.json"), "--no-cache", "-v", "-o", str(tmp_path / "a.json"))
    assert res.exit_code == 0
    said = [line for line in res.output.splitlines() if line.startswith("fold repair, first level")]
    assert len(said) == 1 and "held before t = 0.5, after t = 0.65" in said[0]
    assert "second level: probe frames folding" in said[0] and "probes left unresolved 0" in said[0]
    res = run("morph", str(SAMPLES / "star-to-cross.json"), "--no-cache", "-v", "-o", str(tmp_path / "b.json"))
    assert res.exit_code == 0 and "first level" not in res.output  # (nothing folds: nothing to say)
