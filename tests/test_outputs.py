import io
import json
import re

import numpy as np
import pytest
from click.testing import CliRunner
from PIL import Image

from polymorph_cli.cli import main
from tests.conftest import SAMPLES, GoldenMismatch, compare_golden

CASE = str(SAMPLES / "star-to-cross.json")


def run(*args):
    return CliRunner().invoke(main, list(args), catch_exceptions=False)


GOLDEN_RUNS = [
    ("star-to-cross.json", ["--frames", "5", "--precision", "4"], "json"),
    ("star-to-cross.smil.svg", ["--frames", "5", "--precision", "3", "--format", "smil"], "smil"),
    ("S-to-2.frame-002.svg", ["--frames", "5", "--precision", "3", "--format", "svg"], "svg"),
    ("comb-hand-svg.json", ["--frames", "3", "--precision", "4"], "svgin"),
    ("O-to-Q.json", ["--frames", "5", "--precision", "4"], "shape"),
    ("B-to-8.frame-002.svg", ["--frames", "5", "--precision", "3", "--format", "svg"], "shape-svg"),
    ("padlocks.json", ["--frames", "3", "--precision", "3"], "padlocks"),
]


@pytest.mark.parametrize("name, args, kind", GOLDEN_RUNS, ids=[g[0] for g in GOLDEN_RUNS])
def test_golden_outputs(tmp_path, golden, name, args, kind):
    if kind in ("svg", "shape-svg"):
        out = tmp_path / "frames"
        sample = "S-to-2.json" if kind == "svg" else "B-to-8.json"
        assert run("morph", str(SAMPLES / sample), *args, "-o", str(out)).exit_code == 0
        data = (out / "frame-002.svg").read_bytes()
    elif kind == "shape":
        out = tmp_path / "o.json"
        assert run("morph", str(SAMPLES / name), *args, "-o", str(out)).exit_code == 0
        data = out.read_bytes()
    elif kind == "padlocks":
        out = tmp_path / "o.json"
        res = run("morph", str(SAMPLES / "svg" / "padlock-locked.svg"), str(SAMPLES / "svg" / "padlock-open.svg"),
                  *args, "-o", str(out))
        assert res.exit_code == 0, res.output
        data = out.read_bytes()
    elif kind == "svgin":
        out = tmp_path / "o.json"
        res = run("morph", str(SAMPLES / "svg" / "comb.svg"), str(SAMPLES / "svg" / "hand.svg"),
                  "--source-id", "comb", *args, "-o", str(out))
        assert res.exit_code == 0, res.output
        data = out.read_bytes()
    else:
        out = tmp_path / "o"
        assert run("morph", CASE, *args, "-o", str(out)).exit_code == 0
        data = out.read_bytes()
    golden(name, data)


def test_a_golden_mismatch_fails(tmp_path):
    good = (SAMPLES.parent / "tests" / "golden" / "star-to-cross.json").read_bytes()
    with pytest.raises(GoldenMismatch, match="differs from the golden file at byte"):
        compare_golden("star-to-cross.json", good.replace(b"0.0", b"0.1", 1), update=False)


def test_smil_has_the_same_commands_in_every_value(tmp_path):
    out = tmp_path / "a.svg"
    run("morph", CASE, "--format", "smil", "--frames", "7", "--duration", "3", "--no-loop", "-o", str(out))
    text = out.read_text()
    values = re.search(r'values="([^"]*)"', text).group(1).split(";")
    assert len(values) == 7
    shapes = {re.sub(r"[-0-9.]+", "#", v) for v in values}
    assert len(shapes) == 1
    assert 'dur="3s"' in text and 'repeatCount="1"' in text


def test_pingpong_runs_back(tmp_path):
    out = tmp_path / "a.svg"
    run("morph", CASE, "--format", "smil", "--frames", "5", "--pingpong", "-o", str(out))
    values = re.search(r'values="([^"]*)"', out.read_text()).group(1).split(";")
    assert len(values) == 8 and values[1] == values[-1]


def test_in_out_easing_spaces_t_with_smoothstep(tmp_path):
    res = run("morph", CASE, "--frames", "5", "--ease", "in-out")
    t = json.loads(res.stdout)["t"]
    assert t == pytest.approx([0, 0.15625, 0.5, 0.84375, 1])


@pytest.mark.parametrize("fmt, pil_format", [("gif", "GIF"), ("apng", "PNG"), ("webp", "WEBP")])
def test_raster_animations_are_decodable_and_deterministic(tmp_path, fmt, pil_format):
    a, b = tmp_path / f"a.{fmt}", tmp_path / f"b.{fmt}"
    for out in (a, b):
        res = run("morph", CASE, "--format", fmt, "--frames", "6", "--size", "120x80", "--fps", "10",
                  "--fill", "orange", "-o", str(out))
        assert res.exit_code == 0, res.output
    assert a.read_bytes() == b.read_bytes()
    img = Image.open(io.BytesIO(a.read_bytes()))
    assert img.format == pil_format and img.size == (120, 80)
    assert getattr(img, "n_frames", 1) == 6


def test_raster_is_antialiased(tmp_path):
    out = tmp_path / "a.png"
    run("morph", CASE, "--format", "apng", "--frames", "2", "--size", "100", "--stroke", "#4a7bd0", "-o", str(out))
    img = np.asarray(Image.open(out).convert("RGB"))
    colours = {tuple(c) for c in img.reshape(-1, 3)}
    assert len(colours) > 10  # edge pixels blend fill and background


def test_sheet_writes_svg_and_png(tmp_path):
    out = tmp_path / "sheet.svg"
    res = run("morph", CASE, "--format", "sheet", "-o", str(out))
    assert res.exit_code == 0
    assert out.read_text().count("<polygon") == 7  # source, target, five frames
    assert Image.open(tmp_path / "sheet.png").size[0] == 7 * 160


def test_sheet_named_by_its_png_writes_both(tmp_path):
    # -o x.png once wrote the PNG and then the SVG over it, under the one name
    for name in ("x.png", "y.PNG"):
        res = run("morph", CASE, "--format", "sheet", "-o", str(tmp_path / name))
        assert res.exit_code == 0
        assert Image.open(tmp_path / name).format == "PNG"
        assert (tmp_path / name).with_suffix(".svg").read_text().count("<polygon") == 7
    assert sorted(p.name for p in tmp_path.iterdir()) == ["x.png", "x.svg", "y.PNG", "y.svg"]


@pytest.mark.parametrize("fmt, option, value", [
    ("gif", "--fill", "notacolour"),
    ("smil", "--stroke", 'red" onload="alert(1)'),  # was written into the file as is
    ("smil", "--background", "black&white"),
    ("svg", "--fill", "url(#x)"),
    ("svg", "--fill", "#zz"),
    ("sheet", "--stroke", "none"),  # its PNG cannot draw none
])
def test_a_bad_colour_is_refused_before_the_morph(tmp_path, fmt, option, value):
    res = CliRunner().invoke(main, ["morph", CASE, "--format", fmt, option, value, "-o", str(tmp_path / "out")])
    assert res.exit_code == 2 and option in res.stderr and ("not a colour" in res.stderr or "none" in res.stderr)
    assert list(tmp_path.iterdir()) == []


def test_every_colour_taken_is_one_pillow_and_svg_read(tmp_path):
    from PIL import ImageColor

    from polymorph_cli.io.render import COLOUR_NAMES, colour_problem

    forms = [*COLOUR_NAMES, "RebeccaPurple", "#abc", "#abcd", "#A1B2C3", "#a1b2c3d4", "rgb(1, 2, 3)",
             "rgb(999,0,0)", "rgb(10%, 20%, 100%)", "hsl(120, 50%, 25.5%)", " white "]
    for value in forms:
        assert colour_problem(value, none_allowed=False) is None, value
        ImageColor.getrgb(value.strip())  # raises for what Pillow cannot read
    for value in ["#ab", "#abcde", "rgb(1,2)", "rgba(1,2,3,0.5)", "hsla(1,2%,3%,0.5)", "url(#x)", "nonecolour",
                  "currentColor", "red;", "'red'"]:
        assert colour_problem(value, none_allowed=True) is not None, value
    assert colour_problem("none", none_allowed=True) is None and colour_problem("none", none_allowed=False)
    res = CliRunner().invoke(main, ["morph", CASE, "--format", "smil", "--stroke", "none", "--fill", " #ABC ",
                                    "-o", str(tmp_path / "a.svg")])
    assert res.exit_code == 0 and 'stroke="none"' in (tmp_path / "a.svg").read_text()
    assert 'fill="#ABC"' in (tmp_path / "a.svg").read_text()


def test_unknown_format_is_a_usage_error():
    res = CliRunner().invoke(main, ["morph", CASE, "--format", "mp4"])
    assert res.exit_code == 2 and "mp4" in res.output


def test_check_passes_and_fails_with_a_summary(tmp_path):
    ref = tmp_path / "ref.json"
    run("morph", CASE, "--frames", "4", "-o", str(ref))
    assert run("check", str(ref), str(ref)).exit_code == 0
    doc = json.loads(ref.read_text())
    doc["frames"][2][3][0] += 1.0
    moved = tmp_path / "moved.json"
    moved.write_text(json.dumps(doc))
    res = CliRunner().invoke(main, ["check", str(moved), str(ref)])
    assert res.exit_code == 1
    assert "1 vertices in 1 of 4 frames" in res.output and "frame 2, vertex 3" in res.output
    assert CliRunner().invoke(main, ["check", str(moved), str(ref), "--tolerance", "0.1"]).exit_code == 0


def test_a_json_file_is_written_frame_by_frame_and_whole_or_not_at_all(tmp_path, monkeypatch):
    out = tmp_path / "f.json"
    assert run("morph", CASE, "--frames", "9", "-o", str(out)).exit_code == 0
    assert out.read_bytes() == run("morph", CASE, "--frames", "9").stdout_bytes  # the same text

    from polymorph_cli.core import shape_pipeline

    made = []
    real = shape_pipeline.PreparedShape.iter_frames

    def failing(self, times, decimals=None):
        for k, frame in enumerate(real(self, times, decimals)):
            if k == 4:
                raise shape_pipeline.CorrespondenceError("made up failure half way")
            made.append(k)
            yield frame

    monkeypatch.setattr(shape_pipeline.PreparedShape, "iter_frames", failing)
    before = out.read_bytes()
    res = CliRunner().invoke(main, ["morph", CASE, "--frames", "9", "-o", str(out)])
    assert res.exit_code == 1 and "made up failure" in res.stderr
    assert made == [0, 1, 2, 3]  # frames were being written when it failed ...
    assert out.read_bytes() == before  # ... yet the old file is untouched
    assert [p.name for p in tmp_path.iterdir()] == ["f.json"]  # and no temporary file is left


def test_svg_frames_made_twice_rather_than_held_are_the_same_files(tmp_path, monkeypatch):
    from polymorph_cli import cli

    held, twice = tmp_path / "held", tmp_path / "twice"
    assert run("morph", str(SAMPLES / "B-to-8.json"), "--frames", "6", "--format", "svg", "-o", str(held)).exit_code == 0
    monkeypatch.setattr(cli, "SVG_HELD_POINTS", 0)
    assert run("morph", str(SAMPLES / "B-to-8.json"), "--frames", "6", "--format", "svg", "-o", str(twice)).exit_code == 0
    names = sorted(p.name for p in held.iterdir())
    assert len(names) == 6 and names == sorted(p.name for p in twice.iterdir())
    assert all((held / n).read_bytes() == (twice / n).read_bytes() for n in names)


@pytest.mark.parametrize("sample", ["B-to-8.json", "i-to-l.json", "c-to-e.json"])
def test_a_shapes_frame_does_not_depend_on_how_many_are_asked_for(sample):
    few = json.loads(run("morph", str(SAMPLES / sample), "--frames", "3").stdout)
    many = json.loads(run("morph", str(SAMPLES / sample), "--frames", "21").stdout)
    assert few["t"][1] == many["t"][10] == 0.5
    assert few["frames"][1] == many["frames"][10]


def test_svg_frames_into_a_folder_replace_an_earlier_runs_frames(tmp_path):
    """A rerun with fewer frames left the earlier run's last frames beside its own (and
    frame-000.svg beside frame-0000.svg after one of 1001 frames): the folder holds this
    run's frames, and whatever else was there that is not a frame of ours, or an input."""
    out = tmp_path / "frames"
    assert run("morph", CASE, "--format", "svg", "--frames", "5", "-o", str(out)).exit_code == 0
    (out / "notes.txt").write_text("mine")
    (out / "frame-1.svg").write_text("not our name")  # fewer than three digits
    (out / "frame-0999.svg").mkdir()
    assert run("morph", CASE, "--format", "svg", "--frames", "3", "-o", str(out)).exit_code == 0
    source = out / "frame-0500.svg"  # named as a frame of ours, but an input now
    source.write_text((SAMPLES / "svg" / "blob.svg").read_text())
    assert run("morph", str(source), str(SAMPLES / "svg" / "hand.svg"), "--format", "svg", "--frames", "3",
               "-o", str(out)).exit_code == 0
    assert {p.name for p in out.iterdir()} == {"frame-000.svg", "frame-001.svg", "frame-002.svg", "frame-0500.svg",
                                                "frame-0999.svg", "frame-1.svg", "notes.txt"}
    assert "<svg" in (out / "frame-002.svg").read_text() and (out / "notes.txt").read_text() == "mine"
