import gzip

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from polymorph_cli.errors import InputError
from polymorph_cli.io import svgin
from polymorph_cli.io.inputs import load, load_shape
from polymorph_cli.io.svgin import read_svg_areas
from tests.conftest import SAMPLES


def svg(tmp_path, body, name="a.svg"):
    path = tmp_path / name
    path.write_text(f'<svg xmlns="http://www.w3.org/2000/svg" viewBox="0 0 100 100">{body}</svg>')
    return path


def outer(path, element_id=None, **kwargs):
    """The first sub-path of the first filled element."""
    return read_svg_areas(path, element_id, **kwargs).areas[0][0][0]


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
    assert len(outer(svg(tmp_path, element))) == count


def test_rect_and_transforms_of_element_and_ancestors(tmp_path):
    body = (
        '<g transform="translate(100,0)"><g transform="scale(2)">'
        '<rect x="1" y="2" width="3" height="4" transform="translate(1,1)"/></g></g>'
    )
    np.testing.assert_allclose(outer(svg(tmp_path, body)), [[104, 6], [110, 6], [110, 14], [104, 14]])


@pytest.mark.parametrize("tolerance", [1.0, 0.1, 0.01])
def test_curves_are_flattened_within_the_tolerance(tmp_path, tolerance):
    v = outer(svg(tmp_path, '<circle cx="50" cy="50" r="40"/>'), tolerance=tolerance)
    # Chord midpoints stay within the tolerance of the circle.
    mid = 0.5 * (v + np.roll(v, -1, axis=0))
    sag = 40 - np.hypot(*(mid - 50).T)
    assert sag.max() <= tolerance * 1.05
    assert np.abs(np.hypot(*(v - 50).T) - 40).max() < 1e-9  # vertices on the curve


def test_every_path_command_parses_and_on_curve_points_stay(tmp_path):
    d = ("M10 10 L30 10 l10 0 H60 h10 V20 v10 C70 40 60 50 50 50 c-5 0 -10 -5 -10 -10 "
         "S30 30 20 30 s-5 5 -10 0 Q5 25 5 20 q0 -5 2 -5 T8 12 t1 -1 A5 5 0 0 1 10 10 Z")
    ((sub_paths, _),) = read_svg_areas(svg(tmp_path, f'<path d="{d}"/>'), tolerance=0.05).areas
    (v,) = sub_paths
    for corner in ([10, 10], [30, 10], [40, 10], [60, 10], [70, 10], [70, 20], [70, 30], [50, 50], [40, 40]):
        assert np.min(np.hypot(*(v - corner).T)) < 1e-9, corner
    # Straight runs were not subdivided: nothing strictly between (10,10) and (30,10).
    between = (v[:, 1] == 10) & (v[:, 0] > 10) & (v[:, 0] < 30)
    assert not between.any()


def test_ellipse_with_rotation(tmp_path):
    v = outer(svg(tmp_path, '<ellipse cx="0" cy="0" rx="20" ry="10" transform="rotate(90)"/>'))
    assert np.ptp(v[:, 1]) == pytest.approx(40, abs=0.2) and np.ptp(v[:, 0]) == pytest.approx(20, abs=0.2)


def test_several_shapes_are_taken_together_or_one_by_id(tmp_path):
    body = '<rect id="a" width="5" height="5"/><circle id="b" cx="50" cy="50" r="5"/>'
    path = svg(tmp_path, body)
    both = read_svg_areas(path)
    assert both.description == "2 filled elements" and len(both.areas) == 2
    loaded = load_shape(path)
    assert loaded.shape.part == (0, 1) and loaded.shape.hole == (False, False)
    one = read_svg_areas(path, "a")
    assert one.description == "<rect id='a'>" and len(one.areas[0][0][0]) == 4
    assert len(load_shape(path, "a").shape.rings) == 1
    with pytest.raises(InputError, match="no drawn shape or group with id 'zz' \\(ids: a, b\\)"):
        read_svg_areas(path, "zz")


@pytest.mark.parametrize(
    "d, rule, hole",
    [
        ("M0 0 H100 V100 H0 Z M40 40 V60 H60 V40 Z", "nonzero", True),  # inner ring reversed
        ("M0 0 H100 V100 H0 Z M40 40 H60 V60 H40 Z", "evenodd", True),
        ("M0 0 H100 V100 H0 Z M40 40 H60 V60 H40 Z", "nonzero", False),  # same turn: filled over
    ],
)
def test_sub_paths_are_kept_and_become_holes_by_the_fill_rule(tmp_path, d, rule, hole):
    path = svg(tmp_path, f'<path d="{d}" fill-rule="{rule}"/>')
    ((sub_paths, read_rule),) = read_svg_areas(path).areas
    assert len(sub_paths) == 2 and read_rule == rule
    loaded = load_shape(path)
    assert loaded.warnings == []
    assert loaded.shape.hole == ((False, True) if hole else (False,))
    assert np.ptp(loaded.shape.rings[0][:, 0]) == 100


@pytest.mark.parametrize(
    "content, message",
    [
        ('<svg xmlns="http://www.w3.org/2000/svg"><path d="M0 0 L10 0"/></svg>',
         "<path> \\(no id\\): fewer than 3 distinct points"),
        ('<svg xmlns="http://www.w3.org/2000/svg"><path d="M0 0 L10 0" fill="none"/></svg>',
         "is stroke-only"),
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
        read_svg_areas(path)


def test_labelled_markers_become_pairs():
    loaded = load((SAMPLES / "svg" / "comb.svg", SAMPLES / "svg" / "hand.svg"), "comb", None)
    assert loaded.y_down
    assert len(loaded.pairs) == 2
    src, tgt = np.concatenate(loaded.source.rings), np.concatenate(loaded.target.rings)
    (i, j), (k, m) = loaded.pairs  # sorted by label: little-finger, wrist
    np.testing.assert_allclose(src[i], [100, 10])
    np.testing.assert_allclose(src[k], [0, 90])
    np.testing.assert_allclose(tgt[m], [10, 100])  # wrist (10, 0) flipped by the group


# read_svg_areas: what a renderer fills --------------------------------------------------


def areas(tmp_path, body, element_id=None, **kwargs):
    return read_svg_areas(svg(tmp_path, body), element_id, **kwargs)


def rings(result):
    return [[ring.tolist() for ring in sub_paths] for sub_paths, _ in result.areas]


def test_an_open_sub_path_is_closed_implicitly(tmp_path):
    result = areas(tmp_path, '<path id="t" d="M1 3H23L12 22"/>')
    assert rings(result) == [[[[1, 3], [23, 3], [12, 22]]]]
    assert result.areas[0][1] == "nonzero"
    assert result.description == "<path id='t'>"
    assert result.warnings == []


@pytest.mark.parametrize(
    "element",
    [
        '<path d="M0 0 L10 0 L10 10 L0 0 Z"/>',  # explicit return to the start, then Z
        '<path d="M0 0 L10 0 L10 10 L0 0"/>',  # the same without Z
        '<polygon points="0,0 10,0 10,10 0,0"/>',
        '<polyline points="0,0 10,0 10,10"/>',  # filled as if closed
    ],
)
def test_the_closing_point_is_not_repeated(tmp_path, element):
    assert rings(areas(tmp_path, element)) == [[[[0, 0], [10, 0], [10, 10]]]]


def test_every_sub_path_is_a_boundary_even_where_sub_paths_meet(tmp_path):
    # The second square starts where the first one closes; the "l" after the second Z
    # starts a third sub-path at that square's start; "m" is relative to it.
    d = "M0 0 H10 V10 H0 Z M0 0 h5 v5 h-5 Z l2 0 l0 2 z m1 1 h1 v1 h-1"
    (sub_paths,) = rings(areas(tmp_path, f'<path d="{d}"/>'))
    assert sub_paths == [
        [[0, 0], [10, 0], [10, 10], [0, 10]],
        [[0, 0], [5, 0], [5, 5], [0, 5]],
        [[0, 0], [2, 0], [2, 2]],
        [[1, 1], [2, 1], [2, 2], [1, 2]],
    ]


def test_open_sub_paths_that_touch_end_to_start_stay_apart(tmp_path):
    (sub_paths,) = rings(areas(tmp_path, '<path d="M0 0 L10 0 L10 10 M10 10 L20 10 L20 20"/>'))
    assert sub_paths == [[[0, 0], [10, 0], [10, 10]], [[10, 10], [20, 10], [20, 20]]]


def test_near_duplicate_points_are_kept(tmp_path):
    (sub_paths,) = rings(areas(tmp_path, '<path d="M0 0 L10 0 L10 1e-9 L10 10 Z"/>'))
    assert sub_paths == [[[0, 0], [10, 0], [10, 1e-9], [10, 10]]]


def test_sub_paths_of_fewer_than_3_distinct_points_are_dropped(tmp_path):
    d = "M0 0 H10 V10 Z M5 5 L6 6 Z M20 20 L20 20 L20 20 M 1 1"
    assert rings(areas(tmp_path, f'<path d="{d}"/>')) == [[[[0, 0], [10, 0], [10, 10]]]]
    with pytest.raises(InputError, match=r"a\.svg: <path id='p'>: fewer than 3 distinct points"):
        areas(tmp_path, '<path id="p" d="M0 0 L5 5 Z M 1 1"/>')
    result = areas(tmp_path, '<rect width="0" height="5"/><rect id="r" width="5" height="5"/>')
    assert result.description == "<rect id='r'>"
    assert any("no sub-path with 3 or more distinct points; skipped" in w for w in result.warnings)


@pytest.mark.parametrize(
    "body, expected",
    [
        ('<path d="M0 0 H9 V9 Z"/>', ["nonzero"]),
        ('<path d="M0 0 H9 V9 Z" fill-rule="evenodd"/>', ["evenodd"]),
        ('<path d="M0 0 H9 V9 Z" style="fill-rule: evenodd"/>', ["evenodd"]),
        ('<path d="M0 0 H9 V9 Z" fill-rule="nonzero" style="fill-rule:evenodd"/>', ["evenodd"]),  # style wins
        ('<path d="M0 0 H9 V9 Z" fill-rule="evenodd" style="fill-rule:nonzero"/>', ["nonzero"]),
        ('<g fill-rule="evenodd"><path d="M0 0 H9 V9 Z"/><path d="M0 0 H9 V9 Z" fill-rule="nonzero"/></g>',
         ["evenodd", "nonzero"]),
        ('<g style="fill-rule:evenodd"><g><path d="M0 0 H9 V9 Z"/></g></g>', ["evenodd"]),
        ('<g fill-rule="evenodd"><path d="M0 0 H9 V9 Z" fill-rule="inherit"/></g>', ["evenodd"]),
        ('<g fill-rule="evenodd"><path d="M0 0 H9 V9 Z" fill-rule="bogus"/></g>', ["evenodd"]),  # ignored
        ('<style>.e { fill-rule: evenodd }</style><path class="x e" d="M0 0 H9 V9 Z"/>', ["evenodd"]),
    ],
)
def test_fill_rule_from_attribute_style_and_ancestors(tmp_path, body, expected):
    assert [rule for _, rule in areas(tmp_path, body).areas] == expected


@pytest.mark.parametrize(
    "unfilled",
    [
        '<rect width="5" height="5" fill="none"/>',
        '<rect width="5" height="5" fill="transparent"/>',
        '<rect width="5" height="5" fill="NONE"/>',
        '<rect width="5" height="5" fill-opacity="0"/>',
        '<rect width="5" height="5" style="fill-opacity: 0%"/>',
        '<rect width="5" height="5" fill="rgba(10, 20, 30, 0)"/>',
        '<rect width="5" height="5" fill="#12345600"/>',
        '<rect width="5" height="5" fill="red" style="fill:none"/>',  # style wins
        '<g fill="none"><rect width="5" height="5"/></g>',  # inherited
        '<g style="fill:none"><g><rect width="5" height="5"/></g></g>',
        '<style>.outline { fill: none }</style><rect class="outline" width="5" height="5"/>',
        '<style>rect { fill: none }</style><rect width="5" height="5"/>',
    ],
)
def test_stroke_only_elements_are_not_areas(tmp_path, unfilled):
    result = areas(tmp_path, unfilled + '<circle id="c" cx="50" cy="50" r="5"/>')
    assert result.description == "<circle id='c'>" and len(result.areas) == 1
    assert any("1 stroke-only element ignored" in w for w in result.warnings)


@pytest.mark.parametrize(
    "filled",
    [
        '<rect width="5" height="5"/>',  # black by default
        '<rect width="5" height="5" fill="url(#gradient)"/>',
        '<rect width="5" height="5" fill="none" style="fill:red"/>',
        '<g fill="none"><rect width="5" height="5" fill="#000"/></g>',
        '<g fill="none"><rect width="5" height="5" fill="initial"/></g>',
        '<style>.a { fill: none } #r { fill: red }</style><rect id="r" class="a" width="5" height="5"/>',
        '<style>.a { fill: none }</style><rect class="a" style="fill:blue" width="5" height="5"/>',
        '<rect width="5" height="5" fill-opacity="0.01"/>',
    ],
)
def test_filled_elements(tmp_path, filled):
    assert len(areas(tmp_path, filled).areas) == 1


def test_no_filled_shape_says_the_elements_are_stroke_only(tmp_path):
    body = '<g fill="none" stroke="black"><path d="M0 0 H9 V9"/><circle r="4"/></g>'
    message = 'a\\.svg: no filled shape: 2 elements are stroke-only \\(fill="none"\\); polymorph morphs fill areas'
    with pytest.raises(InputError, match=message):
        areas(tmp_path, body)
    with pytest.raises(InputError, match="1 element is stroke-only .* and 1 <line> \\(no fill area\\)"):
        areas(tmp_path, '<rect width="5" height="5" fill="none"/><line x2="5" y2="5"/>')


@pytest.mark.parametrize(
    "body, message",
    [
        ("", "no shape to morph"),
        ('<text>hello</text><image href="x.png"/>', "no shape to morph"),
        ('<defs><rect width="5" height="5"/></defs><clipPath><circle r="3"/></clipPath>', "no shape to morph"),
        ('<rect width="5" height="5" display="none"/>', "no shape to morph .*; 1 hidden"),
        ('<line x2="5" y2="5"/>', "1 <line> \\(no fill area\\)"),
    ],
)
def test_no_shape_at_all(tmp_path, body, message):
    with pytest.raises(InputError, match=message):
        areas(tmp_path, body)


def test_without_an_id_every_filled_element_in_document_order(tmp_path):
    body = (
        '<rect id="a" width="5" height="5"/>'
        '<g fill="none"><circle r="3"/><path id="b" fill="red" d="M0 0 H9 V9 Z"/></g>'
        '<polygon id="c" points="0,0 1,0 1,1"/>'
    )
    result = areas(tmp_path, body)
    assert result.description == "3 filled elements"
    assert [len(sub_paths[0]) for sub_paths, _ in result.areas] == [4, 3, 3]
    assert rings(result)[1] == [[[0, 0], [9, 0], [9, 9]]]


def test_a_group_id_takes_its_filled_shapes_with_the_group_transforms(tmp_path):
    body = (
        '<rect id="outside" width="1" height="1"/>'
        '<g id="icon" transform="translate(100,0)">'
        '  <g transform="scale(2)"><rect x="1" y="2" width="3" height="4" transform="translate(1,1)"/></g>'
        '  <path d="M0 0 H9" fill="none" stroke="black"/>'
        '  <path d="M0 0 H1 V1 Z"/>'
        "</g>"
    )
    result = areas(tmp_path, body, "icon")
    assert result.description == "<g id='icon'> (2 filled elements)"
    assert rings(result) == [
        [[[104, 6], [110, 6], [110, 14], [104, 14]]],
        [[[100, 0], [101, 0], [101, 1]]],
    ]
    assert any("<g id='icon'>: 1 stroke-only element ignored" in w for w in result.warnings)
    assert len(areas(tmp_path, body).areas) == 3


def test_a_shape_id_takes_that_shape_after_its_ancestors_transforms(tmp_path):
    body = '<g transform="rotate(90)"><g transform="translate(10 0)"><rect id="r" width="2" height="1"/></g></g>'
    (sub_paths,) = rings(areas(tmp_path, body, "r"))
    np.testing.assert_allclose(sub_paths, [[[0, 10], [0, 12], [-1, 12], [-1, 10]]], atol=1e-12)


def test_a_nested_svg_and_a_link_are_containers(tmp_path):
    body = '<svg id="inner"><a id="link"><rect width="5" height="5"/></a><circle r="2"/></svg>'
    assert areas(tmp_path, body, "inner").description == "<svg id='inner'> (2 filled elements)"
    assert areas(tmp_path, body, "link").description == "<a id='link'> (1 filled element)"


@pytest.mark.parametrize(
    "element_id, message",
    [
        ("zz", "a\\.svg: no drawn shape or group with id 'zz' \\(ids: empty, g, line, r, stroke\\)"),
        ("stroke", "<rect id='stroke'> is stroke-only \\(fill=\"none\"\\); polymorph morphs fill areas"),
        ("line", "<line id='line'> is a <line>, which has no fill area"),
        ("m", "<circle id='m'> is a correspondence marker"),
        ("off", "<rect id='off'> is hidden \\(display=\"none\"\\)"),
        ("layer", "<g id='layer'> is hidden"),
        ("words", "<text id='words'> is not a shape or group"),
        ("d", "no drawn shape or group with id 'd'"),  # inside <defs>: never drawn
        ("empty", "<g id='empty'>: no shape inside to morph"),
    ],
)
def test_element_id_errors(tmp_path, element_id, message):
    body = (
        '<g id="g"><rect id="r" width="5" height="5"/><rect id="stroke" width="5" height="5" fill="none"/></g>'
        '<line id="line" x2="5"/><circle id="m" r="1" data-polymorph-label="wrist"/>'
        '<rect id="off" width="5" height="5" display="none"/><g id="layer" style="display:none"><rect/></g>'
        '<text id="words">x</text><defs><rect id="d" width="5" height="5"/></defs><g id="empty"/>'
    )
    with pytest.raises(InputError, match=message):
        areas(tmp_path, body, element_id)


def test_unknown_id_lists_a_bounded_number_of_ids(tmp_path):
    body = "".join(f'<rect id="r{k:02}" width="5" height="5"/>' for k in range(30))
    with pytest.raises(InputError, match="r19, and 10 more\\)$"):
        areas(tmp_path, body, "nope")


@pytest.mark.parametrize(
    "hidden",
    [
        '<rect width="5" height="5" display="none"/>',
        '<rect width="5" height="5" style="display: none"/>',
        '<g display="none"><g><rect width="5" height="5"/></g></g>',
        '<g opacity="0"><rect width="5" height="5"/></g>',
        '<rect width="5" height="5" visibility="hidden"/>',
        '<style>.off { display: none }</style><rect class="off" width="5" height="5"/>',
        '<defs><rect width="5" height="5"/></defs>',
        '<mask><rect width="5" height="5"/></mask>',
        '<symbol><rect width="5" height="5"/></symbol>',
        '<foreign:shape xmlns:foreign="urn:x"><rect width="5" height="5"/></foreign:shape>',
        '<switch><g/><rect width="5" height="5"/></switch>',  # only the first child is drawn
    ],
)
def test_hidden_and_never_drawn_elements_are_skipped(tmp_path, hidden):
    result = areas(tmp_path, hidden + '<circle id="c" cx="50" cy="50" r="5"/>')
    assert len(result.areas) == 1 and result.description == "<circle id='c'>"
    assert not any("stroke-only" in w for w in result.warnings)


def test_visible_inside_hidden_visibility_is_drawn(tmp_path):
    body = '<g visibility="hidden"><rect width="5" height="5" visibility="visible"/><circle r="3"/></g>'
    assert [len(r[0]) for r, _ in areas(tmp_path, body).areas] == [4]


def test_switch_draws_its_first_supported_child(tmp_path):
    body = (
        '<switch><foreignObject requiredExtensions="http://ns.adobe.com/AdobeIllustrator/10.0/"/>'
        '<g id="art"><rect width="5" height="5"/></g><circle r="3"/></switch>'
    )
    assert areas(tmp_path, body).description == "<rect> (no id)"


def test_markers_are_not_areas_and_report_their_centres(tmp_path):
    body = (
        '<g transform="translate(100,0)"><rect width="5" height="5"/>'
        '<circle cx="1" cy="2" r="1" data-polymorph-label="tip" transform="scale(2)"/>'
        '<rect x="2" y="2" width="2" height="4" data-polymorph-label=" corner "/></g>'
        '<g display="none"><ellipse cx="7" cy="8" rx="1" ry="1" data-polymorph-label="hidden-layer"/></g>'
        '<path d="M0 0 H1 V1 Z" data-polymorph-label="odd"/>'
    )
    result = areas(tmp_path, body)
    assert len(result.areas) == 1
    assert sorted(result.markers) == ["corner", "hidden-layer", "tip"]
    np.testing.assert_allclose(result.markers["tip"], [102, 4])
    np.testing.assert_allclose(result.markers["corner"], [103, 4])
    np.testing.assert_allclose(result.markers["hidden-layer"], [7, 8])
    assert any("marker 'odd': no centre known for <path>" in w for w in result.warnings)


def test_the_samples_markers(tmp_path):
    comb = read_svg_areas(SAMPLES / "svg" / "comb.svg")
    assert comb.description == "<polygon id='comb'>"  # the frame rect is stroke-only
    np.testing.assert_allclose(comb.markers["little-finger"], [100, 10])
    hand = read_svg_areas(SAMPLES / "svg" / "hand.svg", "hand")
    np.testing.assert_allclose(hand.markers["wrist"], [10, 100])  # flipped by the group
    loaded = load_shape(SAMPLES / "svg" / "hand.svg", "hand")
    (ring,) = loaded.shape.rings
    assert len(ring) == len(hand.areas[0][0][0]) == 39  # straight segments: the path's own points
    np.testing.assert_allclose(ring[loaded.labels["wrist"]], [10, 100])


def test_use_is_not_followed_and_says_so(tmp_path):
    body = '<defs><rect id="sq" width="5" height="5"/></defs><use id="u" href="#sq" x="10"/><circle r="3"/>'
    result = areas(tmp_path, body)
    assert len(result.areas) == 1
    assert any("<use id='u'> (href='#sq') is not followed" in w for w in result.warnings)
    with pytest.raises(InputError, match="no shape to morph"):
        areas(tmp_path, '<defs><rect id="sq" width="5" height="5"/></defs><use href="#sq"/>')


def test_text_is_ignored_with_a_warning(tmp_path):
    result = areas(tmp_path, "<text>hi</text><text>there</text><circle r='3'/>")
    assert any("2 <text> elements ignored (convert text to paths" in w for w in result.warnings)


def test_rect_circle_and_ellipse_areas(tmp_path):
    (rect,) = rings(areas(tmp_path, '<rect x="1" y="2" width="3" height="4"/>'))
    assert rect == [[[1, 2], [4, 2], [4, 6], [1, 6]]]
    rounded = areas(tmp_path, '<rect width="10" height="4" rx="20"/>', tolerance=0.01).areas[0][0][0]
    # rx and ry are clamped to half the sides: a stadium, no zero-length side.
    assert np.ptp(rounded[:, 0]) == pytest.approx(10) and np.ptp(rounded[:, 1]) == pytest.approx(4)
    assert len(np.unique(rounded, axis=0)) == len(rounded)
    for body in ('<circle cx="50" cy="50" r="40"/>', '<ellipse cx="50" cy="50" rx="40"/>'):
        v = areas(tmp_path, body, tolerance=0.1).areas[0][0][0]
        sag = 40 - np.hypot(*(0.5 * (v + np.roll(v, -1, axis=0)) - 50).T)
        assert sag.max() <= 0.105 and np.abs(np.hypot(*(v - 50).T) - 40).max() < 1e-9
        np.testing.assert_allclose(v[0], [90, 50])  # SVG's start: 3 o'clock


def test_lengths_with_units(tmp_path):
    (rect,) = rings(areas(tmp_path, '<rect width="1in" height="72pt" x="25.4mm"/>'))
    np.testing.assert_allclose(rect, [[[96, 0], [192, 0], [192, 96], [96, 96]]])
    with pytest.raises(InputError, match="unit '%' not supported"):
        areas(tmp_path, '<rect width="50%" height="5"/>')


def test_curves_are_flattened_within_the_tolerance_after_a_group_scale(tmp_path):
    body = '<g transform="scale(10)"><circle cx="5" cy="5" r="4"/></g>'
    v = areas(tmp_path, body, tolerance=0.1).areas[0][0][0]
    sag = 40 - np.hypot(*(0.5 * (v + np.roll(v, -1, axis=0)) - 50).T)
    assert 0.05 < sag.max() <= 0.105


def test_style_sheet_selectors_it_does_not_understand_are_named(tmp_path):
    sheet = "g > .a, rect:hover { fill: none } @media print { rect { fill: none } }"
    body = f'<style>{sheet}</style><rect width="5" height="5"/>'
    result = areas(tmp_path, body)
    assert len(result.areas) == 1
    (warning,) = result.warnings
    assert "3 selector(s) ignored (@media, g > .a, rect:hover)" in warning


def test_style_sheets_too_costly_to_apply(tmp_path, monkeypatch):
    monkeypatch.setattr(svgin, "MAX_SELECTOR_TESTS", 50)
    body = "<style>" + "* { fill: red } " * 20 + "</style>" + '<rect width="5" height="5"/>' * 3
    with pytest.raises(InputError, match="<style> rules too costly"):
        areas(tmp_path, body)


@pytest.mark.parametrize(
    "body, message",
    [
        ('<path d="M0 0 L10 0 X Z"/>', "unparsable path data"),
        ('<path d="L10 0 L10 10 Z"/>', "must start with M"),
        ('<path d="M0 0 L10 0 L10 10 Z 5 5"/>', "number '5' after Z"),
        ('<path d="M0 0 L10 0 A 5 5 0 0 1 10 0 L10 10 Z"/>', "an arc ends where it starts"),
        ('<path d="M0 0 A 1e308 1e308 0 0 1 10 0 L 10 10 L 0 10 Z"/>', "arc \\(absurd radius\\?\\)"),
        ('<path d="M0 0 L 1e400 0 L 0 10 Z"/>', "not finite"),
        ('<rect width="5" height="5" transform="skewQ(3)"/>', "cannot parse transform"),
        ('<rect width="abc" height="5"/>', "bad attribute width='abc'"),
        ('<rect width="-5" height="5"/>', "negative width"),
        ('<circle r="1e400"/>', "not finite"),
        ('<polygon points="0,0 5,0 5"/>', "odd number of coordinates"),
        ('<polygon points="0,0 5,0 5,x"/>', "bad points"),
        ('<g transform="scale(1e200)"><rect width="5" height="5" transform="scale(1e200)"/></g>',
         "beyond the float range"),
        ("<g>" * 5000 + '<rect width="5" height="5"/>' + "</g>" * 5000, "nested too deeply"),
    ],
)
def test_bad_areas_are_one_line_errors_naming_the_file(tmp_path, body, message):
    with pytest.raises(InputError, match=message) as caught:
        areas(tmp_path, body)
    assert str(caught.value).startswith(str(tmp_path / "a.svg")) and "\n" not in str(caught.value)


def test_refused_and_broken_documents(tmp_path):
    path = tmp_path / "bad.svg"
    path.write_text('<?xml version="1.0"?><!DOCTYPE svg [<!ENTITY x SYSTEM "file:///etc/passwd">]>'
                    '<svg xmlns="http://www.w3.org/2000/svg"><text>&x;</text></svg>')
    with pytest.raises(InputError, match="refused"):
        read_svg_areas(path)
    path.write_text("<svg")
    with pytest.raises(InputError, match="not valid XML"):
        read_svg_areas(path)
    with pytest.raises(InputError, match="no such file"):
        read_svg_areas(tmp_path / "missing.svg")
    with pytest.raises(InputError, match="tolerance must be positive"):
        read_svg_areas(svg(tmp_path, '<circle r="3"/>'), tolerance=0)


NUMBERS = st.sampled_from(["0", "1", "-2", ".5", "10", "3", "-7", "1e-9", "1e308", "1e400", "00", "1.5.5"])
ARGUMENTS = {"M": 2, "L": 2, "H": 1, "V": 1, "C": 6, "S": 4, "Q": 4, "T": 2, "A": 7, "Z": 0}
COMMAND = st.sampled_from("MmLlHhVvCcSsQqTtAaZz").flatmap(
    lambda c: st.lists(NUMBERS, min_size=ARGUMENTS[c.upper()], max_size=ARGUMENTS[c.upper()]).map(
        lambda numbers: c + " ".join(numbers)
    )
)
ATTRIBUTES = ['fill="none"', 'fill-rule="evenodd"', 'transform="scale(0)"', 'transform="rotate(30)"', ""]


@settings(max_examples=200, deadline=None, derandomize=True)
@given(
    st.lists(
        st.tuples(
            st.lists(COMMAND, max_size=12).map(lambda commands: "M 1 2 " + " ".join(commands)),
            st.sampled_from(ATTRIBUTES),
        ),
        min_size=1,
        max_size=3,
    )
)
@pytest.mark.filterwarnings("error")
def test_any_path_data_gives_areas_or_one_input_error(tmp_path_factory, paths):
    body = "".join(f'<path d="{d}" {attribute}/>' for d, attribute in paths)
    path = svg(tmp_path_factory.mktemp("fuzz"), body)
    try:
        result = read_svg_areas(path)
    except InputError as exc:
        assert str(exc).startswith(str(path)) and "\n" not in str(exc)
        return
    assert result.areas
    for sub_paths, rule in result.areas:
        assert rule in ("nonzero", "evenodd") and sub_paths
        for ring in sub_paths:
            assert ring.ndim == 2 and ring.shape[1] == 2 and len(ring) >= 3
            assert np.isfinite(ring).all() and not (ring[-1] == ring[0]).all()


def test_a_gzip_compressed_svg_reads_as_the_svg_it_holds(tmp_path):
    plain = SAMPLES / "svg" / "hand.svg"
    packed = tmp_path / "hand.svgz"
    packed.write_bytes(gzip.compress(plain.read_bytes()))
    a, b = read_svg_areas(plain), read_svg_areas(packed)
    assert len(a.areas) == len(b.areas)
    for (rings_a, _), (rings_b, _) in zip(a.areas, b.areas, strict=True):
        for ring_a, ring_b in zip(rings_a, rings_b, strict=True):
            np.testing.assert_array_equal(ring_a, ring_b)


def test_two_labels_nearest_one_vertex_are_named(tmp_path):
    from polymorph_cli.io.inputs import load

    marks = '<circle cx="1" cy="1" r="0.5" data-polymorph-label="a"/><circle cx="1" cy="2" r="0.5" data-polymorph-label="b"/>'
    source = svg(tmp_path, '<polygon points="0,0 50,0 50,50 0,50"/>' + marks, "s.svg")
    target = svg(tmp_path, '<polygon points="0,0 60,0 30,50"/>' + marks.replace('cx="1" cy="2"', 'cx="60" cy="0"'),
                 "t.svg")
    with pytest.raises(InputError, match=r"s.svg: labels 'a' and 'b' both mark vertex 0"):
        load([source, target])
