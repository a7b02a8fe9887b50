"""Turned, scaled copies rounded as files round them: every frame should stay within 10x
the input pair's own similarity residual.

    python bench/similar.py

A detailed star-shaped outline (78 Fourier modes, 200 units across, away from the origin)
against its copy turned by 135 degrees and scaled by 1.3, both rounded to 2 (and 3)
decimals; 21 frames of the default method and of the paper's plain method.
"""

from __future__ import annotations

import sys
import time
from pathlib import Path

import numpy as np

from polymorph_cli import MorphParams, prepare
from polymorph_cli.core.metrics import score

sys.path.insert(0, str(Path(__file__).resolve().parent.parent / "samples"))
from make_samples import detailed_outline as outline  # noqa: E402  (the sample's shape)


def turned(p: np.ndarray, degrees: float, scale: float) -> np.ndarray:
    c, s = np.cos(np.radians(degrees)), np.sin(np.radians(degrees))
    return scale * p @ np.array([[c, s], [-s, c]]) + [40.0, -25.0]


def main() -> None:
    times = np.linspace(0, 1, 21)
    print(f"{'n':>6s} {'decimals':>8s} {'method':>8s} {'input residual':>15s} {'frames':>10s} "
          f"{'ratio':>6s} {'seconds':>8s}")
    for n in (150, 800, 20000):
        for decimals in (2, 3):
            p = np.round(outline(n), decimals)
            q = np.round(turned(outline(n), 135.0, 1.3), decimals)
            for name, params in (("default", MorphParams()), ("plain", MorphParams(method="gg-plain"))):
                t0 = time.perf_counter()
                pr = prepare(p, q, None, params)
                frames = pr.frames(times)
                took = time.perf_counter() - t0
                s = score(times, frames, p, q, pr.source_index, pr.target_index)
                own, got = s.input_similarity_residual, s.similarity_residual
                if own is None or got is None:
                    print(f"{n:6d} {decimals:8d} {name:>8s} {'not similar under its correspondence':>33s}")
                    continue
                print(f"{n:6d} {decimals:8d} {name:>8s} {own:15.2e} {got:10.2e} {got / own:6.2f} {took:8.2f}")


if __name__ == "__main__":
    main()
