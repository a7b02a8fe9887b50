import json

import numpy as np
import pytest

from polymorph_cli.errors import InputError
from polymorph_cli.io.geojson import has_3_distinct, read_geojson

SQUARE = [[0, 0], [4, 0], [4, 4], [0, 4], [0, 0]]
HOLE = [[1, 1], [1, 2], [2, 2], [2, 1], [1, 1]]
TRIANGLE = [[10, 0], [12, 0], [11, 2], [10, 0]]


def polygon(*rings):
    return {"type": "Polygon", "coordinates": list(rings)}


def feature(geometry, id=None, name=None):
    out = {"type": "Feature", "properties": {} if name is None else {"name": name}, "geometry": geometry}
    if id is not None:
        out["id"] = id
    return out


def collection(*features):
    return {"type": "FeatureCollection", "features": list(features)}


def write(tmp_path, data, name="a.geojson"):
    path = tmp_path / name
    path.write_text(data if isinstance(data, str) else json.dumps(data))
    return path


def read(tmp_path, data, feature=None):
    return read_geojson(write(tmp_path, data), feature)


def parts(shape):
    return [[ring.tolist() for ring in part] for part in shape.parts]


def test_polygon_with_a_hole_drops_the_closing_repeats(tmp_path):
    shape = read(tmp_path, polygon(SQUARE, HOLE))
    assert parts(shape) == [[SQUARE[:-1], HOLE[:-1]]]
    assert shape.description == "Polygon" and shape.warnings == []
    assert all(ring.dtype == np.float64 and ring.shape[1] == 2 for ring in shape.parts[0])


def test_multipolygon_parts_in_file_order(tmp_path):
    shape = read(tmp_path, {"type": "MultiPolygon", "coordinates": [[SQUARE, HOLE], [TRIANGLE]]})
    assert parts(shape) == [[SQUARE[:-1], HOLE[:-1]], [TRIANGLE[:-1]]]
    assert shape.description == "MultiPolygon (2 parts)"


def test_geometry_collection_skips_points_and_lines_with_one_warning(tmp_path):
    data = {
        "type": "GeometryCollection",
        "geometries": [
            {"type": "Point", "coordinates": [1, 2]},
            polygon(SQUARE),
            {"type": "LineString", "coordinates": [[0, 0], [1, 1]]},
            {"type": "GeometryCollection", "geometries": [polygon(TRIANGLE), {"type": "Point", "coordinates": [0, 0]}]},
        ],
    }
    shape = read(tmp_path, data)
    assert parts(shape) == [[SQUARE[:-1]], [TRIANGLE[:-1]]]
    (warning,) = shape.warnings
    assert warning == f"{tmp_path / 'a.geojson'}: 3 non-polygonal geometries skipped (2 Point, 1 LineString)"


def test_a_feature(tmp_path):
    shape = read(tmp_path, feature(polygon(SQUARE), name="Square"))
    assert parts(shape) == [[SQUARE[:-1]]] and shape.description == "feature 'Square'"


def test_feature_collection_takes_every_polygon_of_every_feature_in_order(tmp_path):
    data = collection(
        feature(polygon(SQUARE), id="a"),
        feature(None, name="nowhere"),
        feature({"type": "MultiPolygon", "coordinates": [[TRIANGLE], [SQUARE, HOLE]]}, name="b"),
        feature({"type": "Point", "coordinates": [0, 0]}, name="town"),
    )
    shape = read(tmp_path, data)
    assert parts(shape) == [[SQUARE[:-1]], [TRIANGLE[:-1]], [SQUARE[:-1], HOLE[:-1]]]
    assert shape.description == "2 features (3 parts)"
    assert any("1 feature without geometry skipped" in w for w in shape.warnings)
    assert any("1 non-polygonal geometry skipped (1 Point)" in w for w in shape.warnings)


@pytest.mark.parametrize(
    "wanted, expected, description",
    [
        ("France", [[TRIANGLE[:-1]]], "feature 'France'"),
        ("7", [[TRIANGLE[:-1]]], "feature 'France'"),  # a numeric id, compared as a string
        ("x1", [[SQUARE[:-1]], [SQUARE[:-1], HOLE[:-1]]], "feature 'x1' (2 parts)"),
    ],
)
def test_choose_a_feature_by_id_or_name(tmp_path, wanted, expected, description):
    data = collection(
        feature({"type": "MultiPolygon", "coordinates": [[SQUARE], [SQUARE, HOLE]]}, id="x1"),
        feature(polygon(TRIANGLE), id=7, name="France"),
    )
    shape = read(tmp_path, data, wanted)
    assert parts(shape) == expected and shape.description == description


def test_the_first_of_several_features_of_one_name_with_a_warning(tmp_path):
    shape = read(tmp_path, collection(feature(polygon(SQUARE), name="a"), feature(polygon(TRIANGLE), name="a")), "a")
    assert parts(shape) == [[SQUARE[:-1]]]
    assert any("2 features have id or name 'a'; using the first (features[0])" in w for w in shape.warnings)


def test_unknown_feature_lists_up_to_ten_names(tmp_path):
    data = collection(*(feature(polygon(SQUARE), name=f"n{k:02}") for k in range(14)))
    with pytest.raises(InputError, match=r"no feature with id or name 'zz' \(features: n00, .*, n09, and 4 more\)$"):
        read(tmp_path, data, "zz")
    with pytest.raises(InputError, match="the features have neither id nor name"):
        read(tmp_path, collection(feature(polygon(SQUARE))), "zz")
    with pytest.raises(InputError, match="a bare Polygon geometry has no features to choose 'zz' from"):
        read(tmp_path, polygon(SQUARE), "zz")


def test_a_chosen_feature_without_polygons(tmp_path):
    data = collection(feature({"type": "Point", "coordinates": [0, 0]}, name="town"), feature(polygon(SQUARE)))
    with pytest.raises(InputError, match=r"a\.geojson: feature 'town': no Polygon or MultiPolygon geometry"):
        read(tmp_path, data, "town")


def test_altitude_is_ignored_and_an_unclosed_ring_is_taken_as_closed(tmp_path):
    shape = read(tmp_path, polygon([[0, 0, 100], [4, 0, 101], [4, 4, 102], [0, 0, 100]], [[1, 1], [2, 1], [2, 2]]))
    assert parts(shape) == [[[[0, 0], [4, 0], [4, 4]], [[1, 1], [2, 1], [2, 2]]]]


def test_near_duplicate_positions_and_crossing_rings_are_left_to_the_core(tmp_path):
    bow_tie = [[0, 0], [2, 2], [2, 0], [0, 2], [0, 1e-12], [0, 0]]
    assert parts(read(tmp_path, polygon(bow_tie))) == [[bow_tie[:-1]]]


@pytest.mark.parametrize(
    "data, message",
    [
        ({"type": "Point", "coordinates": [0, 0]}, r"a\.geojson: no Polygon or MultiPolygon geometry \(found 1 Point\)$"),
        (collection(), "no Polygon or MultiPolygon geometry$"),
        (collection(feature(None)), r"no Polygon or MultiPolygon geometry \(found 1 feature without geometry\)"),
        (polygon(), r"no Polygon or MultiPolygon geometry \(found 1 empty polygon\)"),
        ([SQUARE], "not a GeoJSON object"),
        ({"coordinates": [SQUARE]}, 'top level: no "type" member'),
        ({"type": "Circle"}, "top level: unknown geometry type 'Circle'"),
        ({"type": "Polygon"}, "coordinates: expected a list of linear rings"),
        ({"type": "Polygon", "coordinates": [[0, 0], [1, 0], [1, 1]]}, r"coordinates\[0\]\[0\]: expected \[x, y\] numbers"),
        ({"type": "MultiPolygon", "coordinates": SQUARE}, r"coordinates\[0\]\[0\]: expected a list of \[x, y\] positions"),
        ({"type": "MultiPolygon", "coordinates": {}}, "coordinates: expected a list of polygons"),
        ({"type": "GeometryCollection"}, "geometries: expected a list of geometries"),
        ({"type": "FeatureCollection", "features": {}}, "features: expected a list of Features"),
        (collection(polygon(SQUARE)), r"features\[0\]: expected a Feature"),
        (collection(feature(collection())), r"features\[0\]\.geometry: a FeatureCollection where a geometry belongs"),
        (collection(feature(polygon(SQUARE)), feature(polygon([[0, 0], [1, 0], [1, 1], [0, "1"]]))),
         r"features\[1\]\.geometry\.coordinates\[0\]\[3\]: expected \[x, y\] numbers"),
        (polygon([[0, 0], [1, 0], [1, True]]), r"coordinates\[0\]\[2\]: expected \[x, y\] numbers"),
        (polygon([[0, 0], [1, 0], [1]]), r"coordinates\[0\]\[2\]: expected \[x, y\] numbers"),
        (polygon([[0, 0], [1, 0], None]), r"coordinates\[0\]\[2\]: expected \[x, y\] numbers"),
        (polygon(SQUARE, [[0, 0], [1, 1], [0, 0]]), r"coordinates\[1\]: ring has fewer than 3 distinct positions"),
        (polygon([[5, 5], [5, 5], [5, 5], [5, 5]]), r"coordinates\[0\]: ring has fewer than 3 distinct positions"),
        ({"type": "MultiPolygon", "coordinates": [[SQUARE], [[[0, 0], [1, 0], [0, 0]]]]},
         r"coordinates\[1\]\[0\]: ring has fewer than 3 distinct positions"),
        ('{"type": "Polygon", "coordinates": [[[0, 0], [1, 0], [1, NaN]]]}', r"coordinates\[0\]\[2\]: not a finite number"),
        ('{"type": "Polygon", "coordinates": [[[0, 0], [1, 0], [1e999, 1]]]}', r"coordinates\[0\]\[2\]: not a finite number"),
        ('{"type": "Polygon", "coordinates": [[[0, 0], [-Infinity, 0], [1, 1]]]}', r"coordinates\[0\]\[1\]: not a finite"),
        ('{"type": "Polygon", "coordinates": [[[0, 0], [1, 0], [1, %s]]]}' % ("9" * 400),
         r"coordinates\[0\]\[2\]: a number beyond the float range"),
        ('{"type": "Polygon", "coordinates": [[[0, 0], [1, 0]', "not valid JSON"),
        ("[" * 100_000 + "]" * 100_000, "nested too deeply"),
    ],
)
def test_bad_geojson_is_one_line_naming_the_file_and_the_place(tmp_path, data, message):
    with pytest.raises(InputError, match=message) as caught:
        read(tmp_path, data)
    text = str(caught.value)
    assert text.startswith(str(tmp_path / "a.geojson")) and "\n" not in text


def test_missing_file(tmp_path):
    with pytest.raises(InputError, match="no such file"):
        read_geojson(tmp_path / "missing.geojson")


def test_nested_geometry_collections(tmp_path):
    data: dict = polygon(SQUARE)
    for _ in range(200):
        data = {"type": "GeometryCollection", "geometries": [data]}
    assert parts(read(tmp_path, data)) == [[SQUARE[:-1]]]


@pytest.mark.parametrize(
    "ring, expected",
    [
        ([[0, 0], [1, 0], [0, 1]], True),
        ([[0, 0], [0, 0], [1, 0], [1, 0]], False),
        ([[0, 0], [0, 0], [1, 0], [1, 0], [0, 0], [2, 2]], True),
        ([[3, 3]] * 5, False),
        ([[0, 0], [1, 0]], False),
        (np.zeros((0, 2)), False),
    ],
)
def test_has_3_distinct(ring, expected):
    assert has_3_distinct(np.asarray(ring, dtype=float)) is expected
