"""Shapes of many rings: time end to end against the number of rings.

    python bench/rings.py [--holes 10 20] [--squares 300 1000]

A square with k x k small square holes (even-odd fill) and a row of separate unit squares
are each morphed into samples/svg/blob.svg (21 JSON frames, no cache) in a fresh process.
Time should grow about linearly with the rings (the shape layer tests each ring against
the others at every probe frame).
"""

from __future__ import annotations

import argparse
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
BLOB = ROOT / "samples" / "svg" / "blob.svg"


def svg(body: str) -> str:
    return f'<svg xmlns="http://www.w3.org/2000/svg">{body}</svg>'


def holes(k: int) -> str:
    cuts = " ".join(f"M{10 + 20 * i} {10 + 20 * j} h5 v5 h-5 z" for i in range(k) for j in range(k))
    return svg(f'<path fill-rule="evenodd" d="M0 0 H{20 * k + 10} V{20 * k + 10} H0 Z {cuts}"/>')


def squares(n: int) -> str:
    return svg("".join(f'<rect x="{3 * i}" y="0" width="1" height="1"/>' for i in range(n)))


def seconds(shape: Path, out: Path) -> float:
    t0 = time.perf_counter()
    subprocess.run([sys.executable, "-m", "polymorph_cli", "morph", str(shape), str(BLOB), "-o", str(out),
                    "-q", "--no-cache"], check=True)
    return time.perf_counter() - t0


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--holes", type=int, nargs="+", default=[10, 20], help="k for k x k holes")
    ap.add_argument("--squares", type=int, nargs="+", default=[300, 1000], help="separate squares")
    args = ap.parse_args()
    with tempfile.TemporaryDirectory(prefix="polymorph-rings-") as tmp:
        work = Path(tmp)
        cases = [(f"square with {k * k} holes", holes(k), k * k + 1) for k in args.holes]
        cases += [(f"{n} separate squares", squares(n), n) for n in args.squares]
        print(f"{'shape':28s} {'rings':>6s} {'seconds':>8s} {'ms per ring':>12s}")
        for name, text, rings in cases:
            shape = work / "shape.svg"
            shape.write_text(text)
            took = seconds(shape, work / "out.json")
            print(f"{name:28s} {rings:6d} {took:8.2f} {took / rings * 1e3:12.1f}")


if __name__ == "__main__":
    main()
