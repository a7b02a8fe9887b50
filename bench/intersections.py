"""Self-intersecting frames out of 21 for every sample pair (and depths, times).

    python bench/intersections.py [--scheme implicit|explicit] [--no-in-out]
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

import numpy as np

from polymorph_cli import MorphParams, prepare
from polymorph_cli.core.geometry import frame_is_simple

SAMPLES = Path(__file__).resolve().parent.parent / "samples"


def count_bad(case: dict, params: MorphParams, frames: int = 21) -> tuple[int, object, float]:
    t0 = time.perf_counter()
    prepared = prepare(case["source"], case["target"], case.get("correspondence"), params)
    out = prepared.frames(np.linspace(0.0, 1.0, frames))
    elapsed = time.perf_counter() - t0
    bad = sum(not frame_is_simple(f) for f in out)
    return bad, prepared, elapsed


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--scheme", default="implicit")
    ap.add_argument("--no-in-out", action="store_true")
    ap.add_argument("--max-levels", type=int, default=MorphParams().max_levels)
    ap.add_argument("--first-step", type=float, default=MorphParams().first_step)
    ap.add_argument("--growth", type=float, default=MorphParams().step_growth)
    args = ap.parse_args()
    params = MorphParams(
        scheme=args.scheme,
        use_in_out=not args.no_in_out,
        max_levels=args.max_levels,
        first_step=args.first_step,
        step_growth=args.growth,
        max_steps=200000,
    )
    print(f"params: {params.as_dict()}")
    print(f"{'sample':28s} {'bad/21':>6s} {'depth':>11s} {'steps':>11s} {'ms':>8s}")
    total = 0
    for path in sorted(SAMPLES.glob("*.json")):
        case = json.loads(path.read_text())
        bad, pr, elapsed = count_bad(case, params)
        total += bad
        print(
            f"{path.stem:28s} {bad:6d} {pr.depth_source:5d}/{pr.depth_target:<5d} "
            f"{pr.steps_source:5d}/{pr.steps_target:<5d} {elapsed * 1e3:8.1f}"
        )
    print(f"total self-intersecting frames: {total}")


if __name__ == "__main__":
    main()
