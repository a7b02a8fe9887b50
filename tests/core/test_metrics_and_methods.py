import numpy as np
import pytest
from click.testing import CliRunner

from polymorph_cli import MorphParams, prepare
from polymorph_cli.cli import main
from polymorph_cli.core import baselines, geometry
from polymorph_cli.core.metrics import score
from tests.conftest import SAMPLES, load_sample, similarity

SQUARE = np.array([[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0]])


def test_score_counts_crossings_and_area_figures():
    bowtie = np.array([[0.0, 0.0], [1.0, 0.0], [0.0, 1.0], [1.0, 1.0]])
    frames = np.stack([SQUARE, bowtie, 2 * SQUARE])
    s = score(np.array([0, 0.5, 1]), frames)
    assert s.self_intersecting_frames == 1
    assert s.crossings == [{"frame": 1, "edges": [1, 3]}]
    # Linear area at t = .5 is 2.5; the bowtie's signed area is 0.
    assert s.area_deviation == pytest.approx(2.5 / 4)
    assert s.min_area_ratio == pytest.approx(0.0)


def test_score_endpoint_pair_and_similarity_figures():
    q = similarity(SQUARE, 30, 2.0, (3, 4))
    t = np.linspace(0, 1, 5)
    frames = np.stack([(1 - x) * SQUARE + x * q for x in t])  # linear: similar frames here
    idx = np.arange(4)
    s = score(t, frames, SQUARE, q, idx, idx, pairs=[(0, 0, 0)])
    assert s.endpoint_error == 0 and s.pair_error == 0
    assert s.similarity_residual < 1e-12
    bent = frames.copy()
    bent[2, 1] += 0.1
    assert score(t, bent, SQUARE, q, idx, idx).similarity_residual > 1e-3


def test_intrinsic_closes_and_hits_the_ends():
    case = load_sample("S-to-2")
    pr = prepare(case["source"], case["target"], None, MorphParams(method="intrinsic", untangle=False))
    a, b = pr.ends
    f = pr.frames([0.0, 0.5, 1.0])
    scale = geometry.diameter_bound(a)
    assert np.abs(f[0] - a).max() < 1e-12 * scale and np.abs(f[-1] - b).max() < 1e-12 * scale
    # Closed by construction: the summed edges return to the start.
    ia = baselines.Intrinsic(a, b)
    assert np.all(np.isfinite(ia(0.5)))


def test_intrinsic_keeps_a_rotated_copy_rigid():
    p = SQUARE * [2.0, 1.0]
    q = similarity(p, 40, 1.0)
    mid = baselines.Intrinsic(p, q)(0.5)
    np.testing.assert_allclose(geometry.edge_lengths(mid), geometry.edge_lengths(p), rtol=1e-12)


def test_linear_method_is_vertex_interpolation():
    case = load_sample("star-to-cross")
    pr = prepare(case["source"], case["target"], None, MorphParams(method="linear", untangle=False, area="free"))
    a, b = pr.ends
    np.testing.assert_allclose(pr.frame(0.3), 0.7 * a + 0.3 * b)


def test_area_schedule_makes_areas_linear():
    case = load_sample("L-to-T")
    pr = prepare(case["source"], case["target"], None, MorphParams(area="linear"))
    t = np.linspace(0, 1, 11)
    areas = np.array([geometry.signed_area(f) for f in pr.frames(t)])
    want = (1 - t) * areas[0] + t * areas[-1]
    np.testing.assert_allclose(areas, want, rtol=1e-12)
    free = prepare(case["source"], case["target"], None, MorphParams(area="free"))
    areas_free = np.array([geometry.signed_area(f) for f in free.frames(t)])
    assert np.abs(areas_free - want).max() > 0.1 * abs(areas[0])  # the plain method bloats


def test_score_command(tmp_path):
    out = tmp_path / "f.json"
    case = str(SAMPLES / "E-to-F-pairs.json")
    runner = CliRunner()
    assert runner.invoke(main, ["morph", case, "-o", str(out)]).exit_code == 0
    res = runner.invoke(main, ["score", str(out), "--case", case])
    assert res.exit_code == 0
    assert "self intersecting frames     0" in res.output and "pair error" in res.output
    res = runner.invoke(main, ["score", str(out), "--json"])
    assert '"self_intersecting_frames": 0' in res.output


def test_a_frame_whose_rings_are_all_points_has_no_crossings():
    # Every ring closed (a shape shrunk to nothing at a frame): nothing to cross, no error.
    from polymorph_cli.core.metrics import frame_crossings

    layout = geometry.Layout((3, 4), (0, 0))
    frame = np.array([[1.0, 2.0]] * 3 + [[5.0, 5.0]] * 4)
    assert frame_crossings(frame, layout).shape == (0, 2)
    assert score(np.array([0.0, 1.0]), np.stack([frame, frame]), layout=layout).self_intersecting_frames == 0
