"""Self-intersecting frames out of 21 on the bundled samples (bench/quality.py prints them
all). The default method is clean on every sample; the paper's plain variant on the ones
listed. Both are pinned so a regression shows."""

import numpy as np
import pytest

from polymorph_cli import MorphParams, prepare
from polymorph_cli.core.geometry import frame_is_simple
from tests.conftest import load_sample, sample_names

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
