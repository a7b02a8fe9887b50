"""Which levels make the plain method's frames cross?

For every self-intersecting frame of gg-plain, frames are rebuilt with the paper's polar
interpolation on the K coarsest levels and plain linear interpolation of the vectors on
the finer ones (K = 0: linear vertex interpolation, K = all: the paper's morph), and the
level from which on the frame crosses for every larger K is reported (0: even linear
interpolation crosses), with how many of the crossing edges touch a copy of a duplicated
vertex.

    python bench/diagnose.py
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from polymorph_cli import MorphParams, prepare
from polymorph_cli.core.metrics import frame_crossings

SAMPLES = Path(__file__).resolve().parent.parent / "samples"


def partial(it, order, t: float, k: int) -> np.ndarray:
    polar = ((1 - t) * it.A + t * it.B) * np.exp(1j * t * it.omega)
    v0 = it.A
    v1 = it.B * np.exp(1j * it.omega)
    lin = (1 - t) * v0 + t * v1
    z = it.centroid(t) + polar[:, :k].sum(axis=1) + lin[:, k:].sum(axis=1)
    return np.stack([z.real, z.imag], axis=1)[order]


def main() -> None:
    for path in sorted(SAMPLES.glob("*.json")):
        case = json.loads(path.read_text())
        if not all(isinstance(case[k][0][0], (int, float)) for k in ("source", "target")):
            continue  # a shape of several rings: bench/icons.py and the tests check those
        pr = prepare(case["source"], case["target"], case.get("correspondence"), MorphParams(method="gg-plain"))
        times = np.linspace(0, 1, 21)
        frames = pr.frames(times)
        bad = [i for i, f in enumerate(frames) if len(frame_crossings(f))]
        if not bad:
            continue
        src, tgt = pr.source_index, pr.target_index
        dup = (np.roll(src, 1) == src) | (np.roll(src, -1) == src) | (np.roll(tgt, 1) == tgt) | (np.roll(tgt, -1) == tgt)
        levels = pr.interpolator.depth + 1
        first_levels, dup_share = [], []
        for i in bad:
            t = float(times[i])
            simple = [k for k in range(levels + 1)
                      if not len(frame_crossings(partial(pr.interpolator, pr._output_order, t, k)))]
            first_levels.append(max(simple) + 1 if simple else 0)
            hits = frame_crossings(frames[i])
            near_dup = [bool(dup[[a, (a + 1) % len(dup), b, (b + 1) % len(dup)]].any()) for a, b in hits]
            dup_share.append(np.mean(near_dup))
        print(f"{path.stem:24s} bad frames {len(bad):2d}; crossing for good from level (of {levels}, "
              f"0 = coarsest): {sorted(set(first_levels))}; crossings at a duplicated vertex "
              f"{np.mean(dup_share):.0%} (such vertices: {dup.mean():.0%})")


if __name__ == "__main__":
    main()
