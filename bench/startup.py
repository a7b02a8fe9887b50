"""Start-up: `polymorph --help` and small morphs end to end against the interpreter floor
(`python -c "import numpy, click"`), all measured in the same run as the median of
several fresh subprocesses, interleaved so drifting machine load hits all alike.

    python bench/startup.py [--runs 15]

Prints the floor, each command's median and its ratio to the floor (target: <= 1.5),
and which heavy modules each command imported.
"""

from __future__ import annotations

import argparse
import os
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
SAMPLES = ROOT / "samples"
HEAVY = ("scipy", "shapely", "PIL", "svgpathtools", "svgwrite", "defusedxml")


def polymorph() -> list[str]:
    """The installed console script beside this interpreter, else `python -m`."""
    script = Path(sys.executable).with_name("polymorph")
    return [str(script)] if script.exists() else [sys.executable, "-m", "polymorph_cli"]


def seconds(argv: list[str], env: dict[str, str]) -> float:
    started = time.perf_counter()
    proc = subprocess.run(argv, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, env=env)
    took = time.perf_counter() - started
    if proc.returncode != 0:
        raise SystemExit(f"{' '.join(argv)} failed: {proc.stderr.decode().strip()}")
    return took


def imported(argv: list[str], env: dict[str, str]) -> list[str]:
    """Heavy top-level modules a command loads (from -X importtime)."""
    cmd = [sys.executable, "-X", "importtime", *(argv[1:] if argv[0] == sys.executable else
                                                 [argv[0], *argv[1:]])]
    proc = subprocess.run(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, env=env, text=True)
    names = {line.rsplit("|", 1)[-1].strip() for line in proc.stderr.splitlines() if "|" in line}
    return sorted(h for h in HEAVY if h in names)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--runs", type=int, default=15, help="subprocesses per command (median)")
    args = ap.parse_args()
    work = Path(tempfile.mkdtemp(prefix="polymorph-startup-"))
    try:
        # Bytecode caches as in a normal installation (pip compiles them; an environment
        # that forbids writing them would time the compiler, not polymorph).
        env = {k: v for k, v in os.environ.items() if k != "PYTHONDONTWRITEBYTECODE"}
        env["POLYMORPH_CACHE_DIR"] = str(work / "cache")
        out = str(work / "out.json")
        pm = polymorph()
        case = str(SAMPLES / "star-to-cross.json")
        commands = {
            "floor: import numpy, click": [sys.executable, "-c", "import numpy, click"],
            "polymorph --help": [*pm, "--help"],
            "morph --help": [*pm, "morph", "--help"],
            "morph star-to-cross (warm cache)": [*pm, "morph", case, "-o", out, "-q"],
            "morph star-to-cross (--no-cache)": [*pm, "morph", case, "-o", out, "-q", "--no-cache"],
            "morph S-to-2 (warm cache)": [*pm, "morph", str(SAMPLES / "S-to-2.json"), "-o", out, "-q"],
        }
        for argv in commands.values():  # warm the file cache and the representation cache
            seconds(argv, env)
        times: dict[str, list[float]] = {name: [] for name in commands}
        for _ in range(args.runs):
            for name, argv in commands.items():
                times[name].append(seconds(argv, env))
        floor = statistics.median(times["floor: import numpy, click"])
        print(f"{'command':36s} {'median':>9s} {'ratio':>6s}  heavy imports")
        for name, argv in commands.items():
            med = statistics.median(times[name])
            heavy = [] if name.startswith("floor") else imported(argv, env)
            print(f"{name:36s} {med * 1e3:7.1f} ms {med / floor:6.2f}  {', '.join(heavy) or '-'}")
        print(f"(median of {args.runs} runs each, interleaved; target ratio <= 1.5)")
    finally:
        shutil.rmtree(work, ignore_errors=True)


if __name__ == "__main__":
    main()
