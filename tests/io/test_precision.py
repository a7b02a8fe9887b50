"""--precision exact: JSON frames that read back to the very doubles computed."""

import json

import numpy as np
import pytest
from click.testing import CliRunner

from polymorph_cli import MorphParams, prepare
from polymorph_cli.cli import main
from polymorph_cli.io import jsonio
from tests.conftest import load_sample, star_polygon


def run(*args):
    return CliRunner().invoke(main, list(args))


def test_exact_frames_read_back_to_the_same_doubles(tmp_path, rng):
    source = star_polygon(rng, 40) * 1e-7 + [3.0, -2.0]  # 1e-7 across: 6 decimals lose it
    target = star_polygon(rng, 30) * 1e-7 + [3.0, -2.0]
    case = tmp_path / "tiny.json"
    case.write_text(json.dumps({"source": source.tolist(), "target": target.tolist()}))
    out = tmp_path / "exact.json"
    assert run("morph", str(case), "--frames", "5", "--precision", "exact", "-o", str(out)).exit_code == 0
    doc = json.loads(out.read_text())
    frames = np.array(doc["frames"])
    want = prepare(source, target, None, MorphParams()).frames(np.array(doc["t"]))
    np.testing.assert_array_equal(frames, want + 0.0)
    corr = np.array(doc["correspondence"])
    at = np.all(corr == np.floor(corr), axis=1)  # input vertices on both sides (not inserted points)
    assert at.sum() >= 20
    s, t = corr[at].astype(int).T
    np.testing.assert_array_equal(frames[0][at], source[s])  # the ends exactly
    np.testing.assert_array_equal(frames[-1][at], target[t])
    rounded = tmp_path / "six.json"
    run("morph", str(case), "--frames", "5", "-o", str(rounded))
    six = np.array(json.loads(rounded.read_text())["frames"])
    assert not np.array_equal(six[0][at], source[s])


def test_exact_text_is_shortest_repr_and_folds_negative_zero():
    frames = np.array([[[0.1, -0.0], [1e-300, 2.0 / 3.0]]])
    assert jsonio.format_frames(frames, "exact") == "[[[0.1,0.0],[1e-300,0.6666666666666666]]]"


def test_default_precision_is_unchanged(tmp_path):
    case = load_sample("star-to-cross")
    path = tmp_path / "c.json"
    path.write_text(json.dumps(case))
    a = run("morph", str(path), "--frames", "3")
    b = run("morph", str(path), "--frames", "3", "--precision", "6")
    assert a.exit_code == 0 and a.stdout == b.stdout


@pytest.mark.parametrize(
    "args, message",
    [
        (["--precision", "exact", "--format", "svg"], "'exact' is for --format json"),
        (["--precision", "16"], "not in the range 0..15"),
        (["--precision", "many"], "neither a number of decimals nor 'exact'"),
    ],
)
def test_bad_precision_is_a_usage_error(tmp_path, args, message):
    path = tmp_path / "c.json"
    path.write_text(json.dumps(load_sample("star-to-cross")))
    result = run("morph", str(path), "-o", str(tmp_path / "out"), *args)
    assert result.exit_code == 2 and message in result.stderr
    assert not (tmp_path / "out").exists()


@pytest.mark.parametrize("precision", [0, 1, 3, 6, 9, 15])
def test_fixed_decimals_are_what_percent_formatting_prints(precision):
    # Frames are written as one character array; every number must read exactly as
    # "%.{precision}f" of the rounded value: signs, zeros, -0.0, ties, all magnitudes, and
    # values too large for the array (written the old way).
    rng = np.random.default_rng(precision)
    for scale in (1e-12, 1e-3, 1.0, 7e2, 1e6, 3e9, 1e17):
        x = rng.normal(size=(200, 2)) * scale
        x[rng.random(x.shape) < 0.1] = 0.0
        x[rng.random(x.shape) < 0.1] = -0.0
        x[:20] = np.round(x[:20], precision) + 0.5 * 10.0**-precision  # ties
        x[20:40] = -np.abs(x[20:40]) * 1e-9  # negatives that round to zero
        fixed = np.round(x, precision) + 0.0
        want = "[" + ",".join(f"[{a:.{precision}f},{b:.{precision}f}]" for a, b in fixed.tolist()) + "]"
        assert jsonio.format_frames(x[None], precision) == "[" + want + "]"
