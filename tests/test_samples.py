"""Self-intersecting frames out of 21 on the bundled samples (bench/intersections.py prints
them all). The clean ones are pinned so a regression shows."""

import numpy as np
import pytest

from polymorph_cli import prepare
from polymorph_cli.core.geometry import frame_is_simple
from tests.conftest import load_sample

CLEAN = [
    "E-to-F-pairs",
    "F-rotated",
    "L-to-T",
    "circle30-to-flower800",
    "comb-to-hand",
    "star-to-cross",
    "star-to-star-turned",
]


@pytest.mark.parametrize("name", CLEAN)
def test_clean_samples_stay_clean(name):
    case = load_sample(name)
    prepared = prepare(case["source"], case["target"], case.get("correspondence"))
    frames = prepared.frames(np.linspace(0, 1, 21))
    bad = [k for k, f in enumerate(frames) if not frame_is_simple(f)]
    assert bad == []
