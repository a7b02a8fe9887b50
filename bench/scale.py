"""The whole command at scale: wall time, preparation and frame time, and peak memory.

    python bench/scale.py [--sizes 1000 20000 200000] [--methods gg gg-plain]

For each size, a 7-petal flower into a blob (bench/speed.py's pair, n vertices each) is
morphed into 21 JSON frames by `polymorph morph` in a fresh process: once with an empty
cache (cold) and once again with the cache that run left (warm). Peak memory is the
child's own maximum resident set size (os.wait4), preparation and frame times are what
`-v` reports.
"""

from __future__ import annotations

import argparse
import json
import os
import re
import subprocess
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from speed import blob, flower  # noqa: E402


def run(cmd: list[str]) -> tuple[float, float, str]:
    """(seconds, peak resident MB, stderr) of one child process."""
    t0 = time.perf_counter()
    with tempfile.TemporaryFile() as err:
        child = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=err)
        _, status, usage = os.wait4(child.pid, 0)
        child.returncode = os.waitstatus_to_exitcode(status)
        err.seek(0)
        text = err.read().decode(errors="replace")
    seconds = time.perf_counter() - t0
    if child.returncode != 0:
        raise SystemExit(f"{' '.join(cmd)} failed: {text.strip()[-300:]}")
    peak = usage.ru_maxrss / 1024 if sys.platform != "darwin" else usage.ru_maxrss / 2**20
    return seconds, peak, text


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--sizes", type=int, nargs="+", default=[1000, 20000, 200000])
    ap.add_argument("--methods", nargs="+", default=["gg", "gg-plain"])
    args = ap.parse_args()
    # Bytecode caches as in a normal installation (pip compiles them; an environment that
    # forbids writing them would time the compiler in every child, not polymorph).
    os.environ.pop("PYTHONDONTWRITEBYTECODE", None)
    print(f"{'n':>7s} {'method':>9s} {'run':>5s} {'wall s':>8s} {'prepare s':>10s} {'frames s':>9s} {'peak MB':>8s}")
    with tempfile.TemporaryDirectory() as tmp:
        for n in args.sizes:
            case = Path(tmp) / f"case-{n}.json"
            case.write_text(json.dumps({"source": flower(n).tolist(), "target": blob(n).tolist(),
                                        "correspondence": [[0, 0]]}))
            for method in args.methods:
                cache = Path(tmp) / f"cache-{n}-{method}"
                for label in ("cold", "warm"):
                    cmd = [sys.executable, "-m", "polymorph_cli", "morph", str(case), "-v", "--method", method,
                           "--cache-dir", str(cache), "-o", str(Path(tmp) / "out.json")]
                    seconds, peak, said = run(cmd)
                    found = re.search(r"time: prepare ([\d.]+) ms, frames ([\d.]+) ms", said)
                    prep, frames = (float(x) / 1e3 for x in found.groups()) if found else (float("nan"),) * 2
                    print(f"{n:7d} {method:>9s} {label:>5s} {seconds:8.2f} {prep:10.2f} {frames:9.2f} {peak:8.0f}",
                          flush=True)


if __name__ == "__main__":
    main()
