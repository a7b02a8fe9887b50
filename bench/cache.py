"""A rerun on a large pair with a warm cache against a cold one, for the default method
and for gg-plain (no fold repair), the representation of one ring (stage 2), and stages
1-3 of the pair in process with the representation cache alone and with the pair cache
(which a rerun reads instead of the representations).

    python bench/cache.py [--n 20000] [--repeat 3]
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from speed import blob, flower  # noqa: E402


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--n", type=int, default=20000)
    ap.add_argument("--repeat", type=int, default=3)
    args = ap.parse_args()
    # Bytecode caches as in a normal installation (pip compiles them; an environment that
    # forbids writing them would time the compiler in every child, not polymorph).
    os.environ.pop("PYTHONDONTWRITEBYTECODE", None)
    with tempfile.TemporaryDirectory() as tmp:
        case = Path(tmp) / "case.json"
        case.write_text(json.dumps({"source": flower(args.n).tolist(), "target": blob(args.n).tolist(),
                                    "correspondence": [[0, 0]]}))
        cache = Path(tmp) / "cache"
        for method in ("gg", "gg-plain"):
            cmd = [sys.executable, "-m", "polymorph_cli", "morph", str(case), "-q", "--cache-dir", str(cache),
                   "--method", method, "-o", str(Path(tmp) / "out.json")]
            cold, warm = [], []
            for _ in range(args.repeat):
                subprocess.run([sys.executable, "-m", "polymorph_cli", "cache", "clear", "--cache-dir", str(cache)],
                               check=True, capture_output=True)
                t0 = time.perf_counter()
                subprocess.run(cmd, check=True)
                cold.append(time.perf_counter() - t0)
                t0 = time.perf_counter()
                subprocess.run(cmd, check=True)
                warm.append(time.perf_counter() - t0)
            print(f"n = {args.n}: whole command --method {method}, cold cache {min(cold) * 1e3:.0f} ms, "
                  f"warm cache {min(warm) * 1e3:.0f} ms, ratio {min(cold) / min(warm):.2f}")
        # In process: stages 1-3 alone.
        from polymorph_cli import MorphParams, prepare
        from polymorph_cli.cache import PairCache, RepresentationCache, clear
        from polymorph_cli.core.pipeline import represent
        from polymorph_cli.core.ring import make_ring

        p, q = flower(args.n), blob(args.n)
        for name, ring in (("flower", p), ("blob", q)):
            points = make_ring(ring).points
            took = []
            for _ in range(max(args.repeat, 5)):
                t0 = time.perf_counter()
                represent(points, MorphParams())
                took.append(time.perf_counter() - t0)
            print(f"n = {args.n}: representation of the {name} ring (stage 2) {min(took) * 1e3:.0f} ms")
        for label, prepare_fn in (("representation cache", lambda: prepare),
                                  ("pair cache", lambda: PairCache(cache).prepare)):
            cold_p, warm_p = [], []
            for _ in range(args.repeat):
                clear(cache)
                for times in (cold_p, warm_p):
                    t0 = time.perf_counter()
                    prepare_fn()(p, q, [[0, 0]], MorphParams(), represent_fn=RepresentationCache(cache).represent)
                    times.append(time.perf_counter() - t0)
            print(f"n = {args.n}: prepare with the {label}, cold {min(cold_p) * 1e3:.0f} ms, "
                  f"warm {min(warm_p) * 1e3:.0f} ms, ratio {min(cold_p) / min(warm_p):.2f}")


if __name__ == "__main__":
    main()
