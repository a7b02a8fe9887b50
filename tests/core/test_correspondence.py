import numpy as np
import pytest

from polymorph_cli import prepare
from polymorph_cli.core import correspondence
from polymorph_cli.core.ring import make_ring
from polymorph_cli.errors import CorrespondenceError
from tests.conftest import load_sample, similarity, star_polygon


def _monotone_cover(idx: np.ndarray, n: int) -> bool:
    steps = (np.roll(idx, -1) - idx) % n
    return set(idx.tolist()) == set(range(n)) and np.all(steps <= 1) and steps.sum() == n


@pytest.mark.parametrize("m, n", [(4, 3), (10, 10), (7, 40), (40, 7)])
def test_completion_covers_both_rings_in_order(rng, m, n):
    p, q = star_polygon(rng, m), star_polygon(rng, n)
    pairs = np.array([[0, 0], [m // 2, n // 3]])
    src, tgt = correspondence.complete(p, q, pairs)
    assert _monotone_cover(src, m) and _monotone_cover(tgt, n)
    assert max(m, n) <= len(src) <= m + n
    # The given pairs are matched.
    assert any((src == m // 2) & (tgt == n // 3))


def test_one_pair_is_one_segment_round_the_boundary(rng):
    p = star_polygon(rng, 12)
    src, tgt = correspondence.complete(p, p, np.array([[3, 3]]))
    assert src.tolist() == tgt.tolist() == [(3 + k) % 12 for k in range(12)]


def test_paper_figure_6_duplicates_a_vertex():
    # Segment with 4 vertices on P and 3 on Q: one vertex of Q is duplicated.
    p = np.array([[0, 0], [1, 0], [2, 0], [3, 0], [3, 3], [0, 3]], float)
    q = np.array([[0, 0], [1.5, 0], [3, 0], [3, 3], [0, 3]], float)
    src, tgt = correspondence.complete(p, q, np.array([[0, 0], [3, 2]]))
    first = [(int(a), int(b)) for a, b in zip(src, tgt, strict=True)][:3]
    assert first == [(0, 0), (1, 1), (2, 1)]


@pytest.mark.parametrize(
    "pairs, message",
    [
        ([[0, 0], [0, 1]], "source vertex 0 appears in more than one pair"),
        ([[0, 0], [1, 0]], "target vertex 0 appears in more than one pair"),
        ([[0, 0], [1, 2], [2, 1]], "cross"),
        ([[9, 0]], "out of range"),
    ],
)
def test_bad_pairs(pairs, message):
    with pytest.raises(CorrespondenceError, match=message):
        correspondence.check_pairs(np.array(pairs), 5, 5)


def test_pairs_in_cyclic_order_starting_anywhere_are_fine():
    out = correspondence.check_pairs(np.array([[3, 0], [0, 2], [1, 3]]), 5, 5)
    assert out[:, 0].tolist() == [0, 1, 3]


@pytest.mark.parametrize("degrees", [30, 90, 170, -135])
@pytest.mark.parametrize("shift", [0, 1, 7])
def test_start_pair_recognises_a_turned_copy(degrees, shift):
    f = make_ring(load_sample("F-rotated")["source"]).points
    q = np.roll(similarity(f, degrees, 1.7, (5, -2)), -shift, axis=0)
    start = correspondence.choose_start(f, q)
    assert start.rotation_aware
    assert start.target_vertex == (-shift) % len(f)
    assert np.degrees(start.rotation) == pytest.approx(degrees, abs=1e-6)


def test_start_pair_on_dense_equal_counts_is_exact(rng):
    p = star_polygon(rng, 5000, 0.2)
    q = np.roll(similarity(p, 77, 0.3), -1234, axis=0)
    assert correspondence.choose_start(p, q).target_vertex == 5000 - 1234


@pytest.mark.parametrize("name", ["S-to-2", "L-to-T"])
def test_upright_pairs_of_different_shapes_do_not_spin(name):
    case = load_sample(name)
    prepared = prepare(case["source"], case["target"])
    assert not prepared.start.rotation_aware
    assert abs(np.degrees(prepared.global_rotation)) < 10.0
