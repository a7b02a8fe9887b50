"""Every sample with every method: a markdown table of the quality figures and a PNG
contact sheet per sample (source, target, then t = 0.25, 0.5, 0.75 for each method;
frames that self-intersect are drawn red).

    python bench/quality.py [--out bench/results] [--flubber]

--flubber also runs flubber (npm) on the same samples if Node.js and npm are available;
it is installed into bench/.node (git-ignored) on first use and skipped cleanly otherwise.
"""

from __future__ import annotations

import argparse
import json
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np

from polymorph_cli import MorphParams, prepare
from polymorph_cli.core.metrics import frame_crossings, score
from polymorph_cli.io import render

ROOT = Path(__file__).resolve().parent.parent
SAMPLES = ROOT / "samples"
NODE_DIR = Path(__file__).resolve().parent / ".node"
#: name -> parameters; gg is the default, gg-plain the paper's method as printed.
VARIANTS = {
    "gg": {},
    "gg-closest": {"completion": "closest"},
    "gg-raw": {"untangle": False},
    "gg-plain": {"method": "gg-plain"},
    "linear": {"method": "linear", "untangle": False, "area": "free"},
    "intrinsic": {"method": "intrinsic", "untangle": False, "area": "free"},
}
TIMES = np.linspace(0.0, 1.0, 21)
SHOWN = (5, 10, 15)  # t = 0.25, 0.5, 0.75


def flubber_frames(source: np.ndarray, target: np.ndarray) -> np.ndarray | None:
    """Frames from flubber.interpolate (maxSegmentLength large: its own resampling only where
    needed), or None if Node.js is not available."""
    if not (shutil.which("node") and shutil.which("npm")):
        return None
    if not (NODE_DIR / "node_modules" / "flubber").exists():
        NODE_DIR.mkdir(parents=True, exist_ok=True)
        r = subprocess.run(["npm", "install", "--silent", "--prefix", str(NODE_DIR), "flubber@0.4.2"],
                           capture_output=True, text=True)
        if r.returncode != 0:
            print(f"flubber skipped: npm install failed: {r.stderr.strip()[:200]}", file=sys.stderr)
            return None
    script = """
const flubber = require('flubber');
const data = JSON.parse(require('fs').readFileSync(0, 'utf8'));
const f = flubber.interpolate(data.a, data.b, {string: false, maxSegmentLength: 1e9});
process.stdout.write(JSON.stringify(data.t.map(t => f(t))));
"""
    payload = json.dumps({"a": source.tolist(), "b": target.tolist(), "t": TIMES.tolist()})
    r = subprocess.run(["node", "-e", script], input=payload, capture_output=True, text=True,
                       cwd=NODE_DIR, env={"NODE_PATH": str(NODE_DIR / "node_modules"), "PATH": "/usr/bin:/bin:/usr/local/bin"})
    if r.returncode != 0:
        print(f"flubber failed: {r.stderr.strip()[:200]}", file=sys.stderr)
        return None
    frames = json.loads(r.stdout)
    return np.array(frames, dtype=float)


def run_sample(case: dict, variant: str, base: MorphParams) -> tuple[np.ndarray, dict]:
    params = MorphParams(**{**base.as_dict(), **VARIANTS[variant]})
    pr = prepare(case["source"], case["target"], case.get("correspondence"), params)
    frames = pr.frames(TIMES)
    m = len(frames[0])
    pairs = None
    if case.get("correspondence"):
        pairs = []
        for i, j in case["correspondence"]:
            k = int(np.flatnonzero((pr.source_index == i) & (pr.target_index == j))[0])
            pairs.append((i, j, k))
    s = score(TIMES, frames, pr.ends[0], pr.ends[1], np.arange(m), np.arange(m), pairs).as_dict()
    s["fallbacks"] = pr.repair.fallbacks if params.corrections[1] else 0
    return frames, s


def _ratio(figures: dict) -> float | None:
    own, frames = figures.get("input_similarity_residual"), figures.get("similarity_residual")
    return None if own is None or frames is None else frames / max(own, 1e-300)


def _cell(value) -> str:
    if value is None:
        return "-"
    return f"{value:.3g}" if isinstance(value, float) else str(value)


def sheet(name: str, rows: dict[str, np.ndarray], source, target, out: Path) -> None:
    from PIL import Image, ImageDraw

    cell = 150
    cols = 2 + len(SHOWN)
    img = Image.new("RGB", (cell * cols + 90, cell * len(rows)), "white")
    draw = ImageDraw.Draw(img)
    everything = [np.asarray(source), np.asarray(target)] + [f[k] for f in rows.values() for k in SHOWN]
    for r, (method, frames) in enumerate(rows.items()):
        cells = [np.asarray(source), np.asarray(target)] + [frames[k] for k in SHOWN]
        for c, ring in enumerate(cells):
            bad = c >= 2 and len(frame_crossings(ring)) > 0
            style = render.Style(fill="#d94848" if bad else ("#999999" if c < 2 else "#4a7bd0"))
            # Draw every cell in the common box so sizes compare.
            pics = render.raster_frames([ring] + everything, (cell, cell), style)
            img.paste(pics[0], (90 + c * cell, r * cell))
        draw.text((5, r * cell + cell // 2), method, fill="black")
    img.save(out / f"{name}.png")


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--out", type=Path, default=ROOT / "bench" / "results")
    ap.add_argument("--flubber", action="store_true")
    args = ap.parse_args()
    args.out.mkdir(parents=True, exist_ok=True)
    base = MorphParams()
    columns = ["self_intersecting_frames", "perimeter_deviation", "popping", "similarity_ratio",
               "area_deviation", "distortion", "fallbacks"]
    short = ["bad/21", "perimeter dev", "popping", "sim/input", "area dev", "distortion", "repaired alone"]
    lines = ["| sample | method | " + " | ".join(short) + " |", "|" + "---|" * (len(short) + 2)]
    totals: dict[str, int] = {}
    perimeter: dict[str, list[float]] = {}
    popping: dict[str, list[float]] = {}
    for path in sorted(SAMPLES.glob("*.json")):
        case = json.loads(path.read_text())
        if not all(isinstance(case[k][0][0], (int, float)) for k in ("source", "target")):
            continue  # a shape of several rings: bench/icons.py and the tests check those
        rows = {}
        for method in VARIANTS:
            frames, figures = run_sample(case, method, base)
            figures["similarity_ratio"] = _ratio(figures)
            rows[method] = frames
            totals[method] = totals.get(method, 0) + figures["self_intersecting_frames"]
            cells = [_cell(figures[c]) for c in columns]
            lines.append(f"| {path.stem} | {method} | " + " | ".join(cells) + " |")
            _collect(perimeter, popping, method, figures)
        if args.flubber:
            src = np.asarray(case["source"], float)
            tgt = np.asarray(case["target"], float)
            frames = flubber_frames(src, tgt)
            if frames is not None:
                m = len(frames[0])
                figures = score(TIMES, frames).as_dict()
                figures["similarity_ratio"] = None
                figures["fallbacks"] = "-"
                rows["flubber"] = frames
                totals["flubber"] = totals.get("flubber", 0) + figures["self_intersecting_frames"]
                cells = [_cell(figures[c]) for c in columns]
                lines.append(f"| {path.stem} | flubber | " + " | ".join(cells) + " |")
                _collect(perimeter, popping, "flubber", figures)
                del m
        sheet(path.stem, rows, case["source"], case["target"], args.out)
    lines.append("")
    lines.append("Self-intersecting frames in all: " + ", ".join(f"{k} {v}" for k, v in totals.items()))
    lines.append("")
    lines.append("| method | frames that cross | perimeter deviation, 90th percentile | popping, largest |")
    lines.append("|---|---|---|---|")
    for k in totals:
        lines.append(f"| {k} | {totals[k]} | {np.percentile(perimeter[k], 90):.3g} | {max(popping[k]):.3g} |")
    table = "\n".join(lines) + "\n"
    (args.out / "quality.md").write_text(table)
    print(table)
    print(f"contact sheets in {args.out}/")


def _collect(perimeter: dict[str, list[float]], popping: dict[str, list[float]], method: str, figures: dict) -> None:
    """A sample's figures into the summary's lists (a figure of no number, None, is left out)."""
    if figures["perimeter_deviation"] is not None:
        perimeter.setdefault(method, []).append(figures["perimeter_deviation"])
    popping.setdefault(method, []).append(figures["popping"])


if __name__ == "__main__":
    main()
