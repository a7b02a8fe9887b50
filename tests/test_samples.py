"""Self-intersecting frames out of 21 on the bundled samples (bench/quality.py prints them
all). The default method is clean on every sample; the paper's plain variant on the ones
listed. Both are pinned so a regression shows."""

import numpy as np
import pytest
import shapely

from polymorph_cli import MorphParams, prepare
from polymorph_cli.core.geometry import frame_is_simple
from polymorph_cli.core.shape import frame_geometry, frame_is_valid
from polymorph_cli.core.shape_pipeline import prepare_shape
from polymorph_cli.io.inputs import load
from tests.conftest import SAMPLES, load_sample, sample_names, shape_sample_names

PLAIN_CLEAN = [
    "E-to-F-pairs",
    "F-rotated",
    "L-to-T",
    "circle30-to-flower800",
    "comb-to-hand",
    "star-to-cross",
    "star-to-star-turned",
]


def _bad_frames(name, params):
    case = load_sample(name)
    prepared = prepare(case["source"], case["target"], case.get("correspondence"), params)
    frames = prepared.frames(np.linspace(0, 1, 21))
    return [k for k, f in enumerate(frames) if not frame_is_simple(f)]


@pytest.mark.parametrize("name", sample_names())
def test_default_method_is_clean_on_every_sample(name):
    assert _bad_frames(name, MorphParams()) == []


@pytest.mark.parametrize("name", PLAIN_CLEAN)
def test_plain_method_stays_clean_where_it_was(name):
    case = load_sample(name)
    prepared = prepare(case["source"], case["target"], case.get("correspondence"),
                       MorphParams(method="gg-plain"))
    frames = prepared.frames(np.linspace(0, 1, 21))
    bad = [k for k, f in enumerate(frames) if not frame_is_simple(f)]
    assert bad == []


# --- shapes of several rings ---------------------------------------------------------

SHAPE_INPUTS = [
    *[(name, (SAMPLES / f"{name}.json",)) for name in shape_sample_names()],
    ("padlocks", (SAMPLES / "svg" / "padlock-locked.svg", SAMPLES / "svg" / "padlock-open.svg")),
    ("maps", (SAMPLES / "map-vessary.geojson", SAMPLES / "map-kelmora.geojson")),
]


@pytest.mark.parametrize("name, paths", SHAPE_INPUTS, ids=[s[0] for s in SHAPE_INPUTS])
def test_shape_samples_morph_through_valid_frames_with_every_ring(name, paths):
    loaded = load(paths)
    prepared = prepare_shape(loaded.source, loaded.target, loaded.pairs)
    frames = prepared.frames(np.linspace(0, 1, 21))
    assert [k for k, f in enumerate(frames) if not frame_is_valid(f, prepared.layout)] == []
    # Every ring of both shapes is in the morph, and the ends fill what the inputs fill.
    assert {m.source for m in prepared.matches} - {None} == set(range(len(loaded.source.rings)))
    assert {m.target for m in prepared.matches} - {None} == set(range(len(loaded.target.rings)))
    for end, shape in ((frames[0], loaded.source), (frames[-1], loaded.target)):
        have = shapely.MultiPolygon([shapely.Polygon(r) for r, h in zip(shape.rings, shape.hole, strict=True)
                                     if not h])
        assert frame_geometry(end, prepared.layout).area == pytest.approx(
            have.area - sum(abs(shapely.Polygon(r).area) for r, h in zip(shape.rings, shape.hole, strict=True) if h))
