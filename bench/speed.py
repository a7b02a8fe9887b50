"""Preparation + 21 frames against n, with linear vertex interpolation as the yardstick.

    python bench/speed.py [--repeat 5]

Pairs are a wavy flower (7 petals) into a star-shaped blob with n vertices each. Times are
the best of --repeat runs; the ratio to linear interpolation on the same full
correspondence is measured in the same run, so machine noise mostly cancels.
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from polymorph_cli import MorphParams, prepare


def flower(n: int, petals: int = 7, depth: float = 0.3) -> np.ndarray:
    a = np.linspace(0, 2 * np.pi, n, endpoint=False)
    r = 1 + depth * np.cos(petals * a)
    return np.stack([r * np.cos(a), r * np.sin(a)], axis=1)


def blob(n: int) -> np.ndarray:
    a = np.linspace(0, 2 * np.pi, n, endpoint=False)
    r = 1 + 0.25 * np.sin(3 * a) + 0.1 * np.cos(11 * a)
    return np.stack([1.5 * r * np.cos(a), r * np.sin(a)], axis=1) + [0.3, -0.2]


def best_result(fn, repeat: int):
    """(best time, the last result) of `repeat` calls."""
    times = []
    result = None
    for _ in range(repeat):
        t0 = time.perf_counter()
        result = fn()
        times.append(time.perf_counter() - t0)
    return min(times), result


def best(fn, repeat: int) -> float:
    return best_result(fn, repeat)[0]


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--repeat", type=int, default=5)
    args = ap.parse_args()
    ts = np.linspace(0, 1, 21)
    for label, params in (("default (untangle guard, area schedule)", MorphParams()),
                          ("plain (gg-plain, the paper's method)", MorphParams(method="gg-plain"))):
        print(f"{label}: {params.as_dict()}")
        table(params, ts, args.repeat)


def table(params: MorphParams, ts: np.ndarray, repeat: int) -> None:
    print(f"{'n':>6s} {'prepare ms':>11s} {'21 frames ms':>13s} {'total ms':>9s} "
          f"{'linear ms':>10s} {'ratio':>7s} {'depth':>6s} {'steps':>11s}")
    for n in (150, 1000, 5000, 20000):
        p, q = flower(n), blob(n)
        t_prep, pr = best_result(lambda p=p, q=q: prepare(p, q, [[0, 0]], params), repeat)
        t_frames = best(lambda pr=pr: pr.frames(ts), repeat)
        f0, f1 = pr.frames([0.0, 1.0])
        t_linear = best(lambda f0=f0, f1=f1: [(1 - t) * f0 + t * f1 for t in ts], repeat)
        total = t_prep + t_frames
        print(f"{n:6d} {t_prep * 1e3:11.1f} {t_frames * 1e3:13.1f} {total * 1e3:9.1f} "
              f"{t_linear * 1e3:10.2f} {total / t_linear:7.0f} {pr.depth:6d} "
              f"{pr.steps_source:5d}/{pr.steps_target:<5d}")


if __name__ == "__main__":
    main()
