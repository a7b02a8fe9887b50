"""Preparation + 21 frames against n, with linear vertex interpolation as the yardstick.

    python bench/speed.py [--repeat 5]

Pairs are a wavy flower (7 petals) into a star-shaped blob with n vertices each. Times are
the best of --repeat runs; the ratio to linear interpolation on the same full
correspondence is measured in the same run, so machine noise mostly cancels. Then 21
frames of a prepared pair alone, and one ring's representation (evolution and build) at
1k, 20k and 200k vertices.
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


def best_interleaved(fns: dict, repeat: int) -> dict:
    """name -> (best time, the last result) of `repeat` calls of each, taken in turns, so a
    drift of the machine's speed reaches every variant alike (the ratios are the figures)."""
    times: dict = {name: [] for name in fns}
    results: dict = {}
    for _ in range(repeat):
        for name, fn in fns.items():
            t0 = time.perf_counter()
            results[name] = fn()
            times[name].append(time.perf_counter() - t0)
    return {name: (min(times[name]), results[name]) for name in fns}


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--repeat", type=int, default=5)
    args = ap.parse_args()
    # LAPACK from the start, as in any process past its first million rows of small solves
    # (evolution.PYTHON_ROWS_AT_MOST): else the variant timed first pays Python-level solves
    # and the import (n = 1000: default 250 ms, plain 90 ms, just for coming first).
    import scipy.linalg  # noqa: F401
    ts = np.linspace(0, 1, 21)
    variants = {"default": MorphParams(), "plain": MorphParams(method="gg-plain")}
    print("prepare + 21 frames (the fold repair's probes included: a fresh pair every run)")
    print(f"{'n':>6s} " + " ".join(f"{k + ' ms':>12s}" for k in variants)
          + f" {'default/plain':>14s} {'plain/linear':>13s} {'M':>7s} {'fold probes':>12s}")
    for n in (150, 1000, 5000, 20000):
        p, q = flower(n), blob(n)
        def run(params, p=p, q=q):
            pr = prepare(p, q, [[0, 0]], params)
            return pr, pr.frames(ts)

        measured = best_interleaved({name: (lambda params=params: run(params)) for name, params in variants.items()},
                                    args.repeat)
        times = {name: measured[name][0] for name in variants}
        pr = measured["default"][1][0]
        folds = len(pr.repair.crossing_probes)
        m = len(pr.source_index)
        f0, f1 = measured["plain"][1][0].ends
        t_linear = best(lambda f0=f0, f1=f1: [(1 - t) * f0 + t * f1 for t in ts], args.repeat)
        print(f"{n:6d} " + " ".join(f"{times[k] * 1e3:12.1f}" for k in variants)
              + f" {times['default'] / times['plain']:14.2f} {times['plain'] / t_linear:13.0f}"
              f" {m:7d} {folds:12d}")
    frames_alone(args.repeat)
    rings_alone(args.repeat)


def rings_alone(repeat: int) -> None:
    """Stage 2 of one ring, as a cold run pays for it: the evolution to convexity and the
    representation built from its levels (best of `repeat`, of 2 at 200k)."""
    from polymorph_cli.core import evolution, representation

    print("one ring's representation (evolution + build)")
    print(f"{'n':>7s} {'ring':>7s} {'steps':>6s} {'evolve ms':>10s} {'build ms':>9s} {'total ms':>9s}")
    for n in (1000, 20000, 200000):
        for name, ring in (("flower", flower(n)), ("blob", blob(n))):
            evolve_s = build_s = float("inf")
            for _ in range(repeat if n < 100_000 else 2):
                t0 = time.perf_counter()
                evolved = evolution.evolve(ring, MorphParams())
                t1 = time.perf_counter()
                representation.build(evolved)
                evolve_s, build_s = min(evolve_s, t1 - t0), min(build_s, time.perf_counter() - t1)
            print(f"{n:7d} {name:>7s} {evolved.steps:6d} {evolve_s * 1e3:10.1f} {build_s * 1e3:9.1f}"
                  f" {(evolve_s + build_s) * 1e3:9.1f}")


def frames_alone(repeat: int) -> None:
    """21 frames of a pair already prepared (its fold repair probed), through the shape
    layer as the command makes them: what a warm rerun pays for frames."""
    from polymorph_cli.core.shape import from_parts
    from polymorph_cli.core.shape_pipeline import prepare_shape

    ts = np.linspace(0, 1, 21)
    print("21 frames of a prepared pair (shape layer, as `polymorph morph`)")
    print(f"{'n':>6s} {'default ms':>12s} {'plain ms':>12s}")
    for n in (1000, 20000):
        prepared = {}
        for name, params in (("default", MorphParams()), ("plain", MorphParams(method="gg-plain"))):
            pr = prepare_shape(from_parts([[flower(n)]]), from_parts([[blob(n)]]), [[0, 0]], params)
            if params.corrections[1]:
                pr.repair  # noqa: B018 - probed before the timing
            pr.frames(ts)  # the interpolator's runs, grouped once
            prepared[name] = pr
        measured = best_interleaved({name: (lambda pr=pr: pr.frames(ts)) for name, pr in prepared.items()}, repeat)
        print(f"{n:6d} " + " ".join(f"{measured[name][0] * 1e3:12.1f}" for name in prepared))


if __name__ == "__main__":
    main()
