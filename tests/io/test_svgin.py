import numpy as np
import pytest

from polymorph_cli.errors import InputError
from polymorph_cli.io.inputs import load
from polymorph_cli.io.svgin import read_svg
from tests.conftest import SAMPLES


def svg(tmp_path, body, name="a.svg"):
    path = tmp_path / name
    path.write_text(f'<svg xmlns="http://www.w3.org/2000/svg" viewBox="0 0 100 100">{body}</svg>')
    return path


@pytest.mark.parametrize(
    "element, count",
    [
        ('<polygon points="0,0 10,0 10,10"/>', 3),
        ('<polyline points="0,0 10,0 10,10 0,10"/>', 4),
        ('<rect x="1" y="2" width="3" height="4"/>', 4),
        ('<path d="M0 0 H10 V10 h-10 z"/>', 4),
        ('<path d="m0 0 l10 0 l0 10 l-10 0 Z"/>', 4),
    ],
)
def test_straight_shapes_keep_exactly_their_corners(tmp_path, element, count):
    shape = read_svg(svg(tmp_path, element))
    assert len(shape.vertices) == count


def test_rect_and_transforms_of_element_and_ancestors(tmp_path):
    body = '<g transform="translate(100,0)"><g transform="scale(2)"><rect x="1" y="2" width="3" height="4" transform="translate(1,1)"/></g></g>'
    v = read_svg(svg(tmp_path, body)).vertices
    np.testing.assert_allclose(v, [[104, 6], [110, 6], [110, 14], [104, 14]])


@pytest.mark.parametrize("tolerance", [1.0, 0.1, 0.01])
def test_curves_are_flattened_within_the_tolerance(tmp_path, tolerance):
    v = read_svg(svg(tmp_path, '<circle cx="50" cy="50" r="40"/>'), tolerance=tolerance).vertices
    # Chord midpoints stay within the tolerance of the circle.
    mid = 0.5 * (v + np.roll(v, -1, axis=0))
    sag = 40 - np.hypot(*(mid - 50).T)
    assert sag.max() <= tolerance * 1.05
    assert np.abs(np.hypot(*(v - 50).T) - 40).max() < 1e-9  # vertices on the curve


def test_every_path_command_parses_and_on_curve_points_stay(tmp_path):
    d = ("M10 10 L30 10 l10 0 H60 h10 V20 v10 C70 40 60 50 50 50 c-5 0 -10 -5 -10 -10 "
         "S30 30 20 30 s-5 5 -10 0 Q5 25 5 20 q0 -5 2 -5 T8 12 t1 -1 A5 5 0 0 1 10 10 Z")
    v = read_svg(svg(tmp_path, f'<path d="{d}"/>'), tolerance=0.05).vertices
    for corner in ([10, 10], [30, 10], [40, 10], [60, 10], [70, 10], [70, 20], [70, 30], [50, 50], [40, 40]):
        assert np.min(np.hypot(*(v - corner).T)) < 1e-9, corner
    # Straight runs were not subdivided: nothing strictly between (10,10) and (30,10).
    between = (v[:, 1] == 10) & (v[:, 0] > 10) & (v[:, 0] < 30)
    assert not between.any()


def test_ellipse_with_rotation(tmp_path):
    v = read_svg(svg(tmp_path, '<ellipse cx="0" cy="0" rx="20" ry="10" transform="rotate(90)"/>')).vertices
    assert np.ptp(v[:, 1]) == pytest.approx(40, abs=0.2) and np.ptp(v[:, 0]) == pytest.approx(20, abs=0.2)


def test_choose_by_id_and_errors_list_the_ids(tmp_path):
    body = '<rect id="a" width="5" height="5"/><circle id="b" cx="50" cy="50" r="5"/>'
    path = svg(tmp_path, body)
    with pytest.raises(InputError, match="2 closed shapes, choose one by id: <rect id='a'>, <circle id='b'>"):
        read_svg(path)
    assert len(read_svg(path, "a").vertices) == 4
    with pytest.raises(InputError, match="no shape with id 'zz' \\(shape ids: a, b\\)"):
        read_svg(path, "zz")


def test_sub_paths_take_the_outer_ring_and_warn(tmp_path):
    shape = read_svg(svg(tmp_path, '<path d="M0 0 H100 V100 H0 Z M40 40 H60 V60 H40 Z"/>'))
    assert np.ptp(shape.vertices[:, 0]) == 100
    assert any("holes are not morphed" in w for w in shape.warnings)


@pytest.mark.parametrize(
    "content, message",
    [
        ('<svg xmlns="http://www.w3.org/2000/svg"><path d="M0 0 L10 0"/></svg>', "no closed shape"),
        ('<svg xmlns="http://www.w3.org/2000/svg"><path d="M0 0 L10 0 X Z"/></svg>', "unparsable path"),
        ("<svg", "not valid XML"),
        ('<html/>', "not an SVG"),
        ('<?xml version="1.0"?><!DOCTYPE svg [<!ENTITY a "aaaaaaaaaa"><!ENTITY b "&a;&a;&a;&a;">]>'
         '<svg xmlns="http://www.w3.org/2000/svg"><text>&b;</text></svg>', "refused"),
        ('<?xml version="1.0"?><!DOCTYPE svg [<!ENTITY x SYSTEM "file:///etc/passwd">]>'
         '<svg xmlns="http://www.w3.org/2000/svg"><text>&x;</text></svg>', "refused"),
    ],
)
def test_bad_svg(tmp_path, content, message):
    path = tmp_path / "bad.svg"
    path.write_text(content)
    with pytest.raises(InputError, match=message):
        read_svg(path)


def test_labelled_markers_become_pairs():
    loaded = load((SAMPLES / "svg" / "comb.svg", SAMPLES / "svg" / "hand.svg"), "comb", None)
    assert loaded.y_down
    assert len(loaded.pairs) == 2
    src, tgt = np.array(loaded.source), np.array(loaded.target)
    (i, j), (k, m) = loaded.pairs  # sorted by label: little-finger, wrist
    np.testing.assert_allclose(src[i], [100, 10])
    np.testing.assert_allclose(src[k], [0, 90])
    np.testing.assert_allclose(tgt[m], [10, 100])  # wrist (10, 0) flipped by the group
