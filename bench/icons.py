"""Icon bench: morph pairs of real icons through the CLI and check every frame.

    python bench/icons.py [--set bootstrap|mdi|both] [--pairs 300] [--seed 1] [--jobs 2]
                          [--sheets 12] [--out bench/results] [--parts apart|overlap]

Icons come from npm (Bootstrap Icons or Material Design Icons), installed into bench/.node
(git-ignored) on first use. Pairs are drawn from the sorted file list with a seeded
generator, so a run is repeatable. Each pair runs as

    polymorph morph A.svg B.svg --format json -o OUT.json --no-cache

(without -q, which would hide the warnings counted here; without the cache, so every run
does the whole work). For each pair the bench records the exit code, the first error line
and the wall time, then reads the frames file (version 1: one ring; version 2: "rings" and
a list of rings per frame) and checks that every frame is a valid shapely (Multi)Polygon;
with `--parts overlap` (passed on to polymorph) that each part is, with its holes.

A pair has dropped rings when the icon's filled area (every filled element, fill-rule
honoured, stroke-only elements ignored, as shapely sees it) has more rings than the first
or last frame, or when polymorph warns that it morphs the outer ring only.

The turn figure is, for pairs with two matched rings or more, how far a matched ring's
global rotation (from the file's metadata) lies from the largest matched ring's: the
rings of a shape should turn together.

Writes OUT/icons.md (a section per icon set) and contact sheets of a few pairs per set in
OUT/icons/ (PNG next to SVG): pairs with invalid frames or rings dropped without a warning first.
"""

from __future__ import annotations

import argparse
import json
import re
import shutil
import subprocess
import sys
import tempfile
import time
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass, field
from pathlib import Path
from xml.etree import ElementTree

import numpy as np
import shapely
from shapely.geometry import LinearRing, MultiPolygon, Polygon
from shapely.ops import polygonize, unary_union
from shapely.validation import explain_validity
from svgpathtools import Line, parse_path
from svgpathtools.parser import parse_transform
from svgpathtools.svg_to_paths import ellipse2pathd, path2pathd, polygon2pathd, rect2pathd

ROOT = Path(__file__).resolve().parent.parent
NODE_DIR = Path(__file__).resolve().parent / ".node" / "icons"
#: name -> (npm package pinned, folder of SVG files inside it)
SETS = {
    "bootstrap": ("bootstrap-icons@1.13.1", "bootstrap-icons/icons"),
    "mdi": ("@mdi/svg@7.4.47", "@mdi/svg/svg"),
}
SHAPES = {"path": path2pathd, "polygon": polygon2pathd, "rect": rect2pathd,
          "circle": ellipse2pathd, "ellipse": ellipse2pathd}
SKIP = {"defs", "clipPath", "mask", "symbol", "marker", "pattern", "metadata", "title", "desc", "style"}
DEGENERATE = 1e-9  # a ring whose extent is below this fraction of its frame's does not exist
TIMEOUT = 300.0
OPTIONS: list[str] = []  # more options for every `polymorph morph` (--parts)


# --- the icon's filled area --------------------------------------------------------------

def _local(tag: str) -> str:
    return tag.rsplit("}", 1)[-1]


def _presentation(element: ElementTree.Element, inherited: dict[str, str]) -> dict[str, str]:
    """fill, fill-rule and display after attributes and style, inherited from the parent."""
    out = dict(inherited)
    out.pop("display", None)  # display is not inherited, but display:none hides the subtree
    for key in ("fill", "fill-rule", "display"):
        if element.get(key) is not None:
            out[key] = element.get(key, "").strip()
    for item in (element.get("style") or "").split(";"):
        key, _, value = item.partition(":")
        if key.strip() in ("fill", "fill-rule", "display"):
            out[key.strip()] = value.strip()
    return out


def _rings(d: str, m: np.ndarray, samples: int = 16) -> list[np.ndarray]:
    """Sub-paths of path data `d` as closed (k, 2) rings after the transform `m`; curves
    sampled at `samples` points each, open sub-paths closed."""
    rings = []
    for sub in parse_path(d).continuous_subpaths():
        pts: list[complex] = []
        for seg in sub:
            if isinstance(seg, Line):
                pts.append(seg.start)
            else:
                pts.extend(np.asarray(seg.point(np.arange(samples) / samples)).tolist())
        if len(sub) and abs(sub[-1].end - pts[0]) > 1e-12:
            pts.append(sub[-1].end)  # an open sub-path: its end is a vertex too
        if len(pts) >= 3:
            p = np.array([[z.real, z.imag] for z in pts])
            rings.append(p @ m[:2, :2].T + m[:2, 2])
    return rings


def _winding(rings: list[np.ndarray], x: float, y: float) -> int:
    w = 0
    for r in rings:
        a, b = r, np.roll(r, -1, axis=0)
        cross = (b[:, 0] - a[:, 0]) * (y - a[:, 1]) - (x - a[:, 0]) * (b[:, 1] - a[:, 1])
        up = (a[:, 1] <= y) & (b[:, 1] > y) & (cross > 0)
        down = (a[:, 1] > y) & (b[:, 1] <= y) & (cross < 0)
        w += int(up.sum()) - int(down.sum())
    return w


def _fill(rings: list[np.ndarray], rule: str) -> shapely.Geometry:
    """The area one element paints: faces of its noded outlines whose winding number is
    non-zero (or odd, for evenodd)."""
    lines = [LinearRing(r) for r in rings if len(np.unique(r, axis=0)) >= 3]
    if not lines:
        return Polygon()
    kept = []
    for face in polygonize(unary_union(lines)):
        p = face.representative_point()
        w = _winding(rings, p.x, p.y)
        if (w % 2 != 0) if rule == "evenodd" else (w != 0):
            kept.append(face)
    return unary_union(kept) if kept else Polygon()


def filled_area(path: Path) -> shapely.Geometry:
    """Union of what every filled element of an SVG file paints (y down, user units)."""
    root = ElementTree.parse(path).getroot()
    painted = []

    def walk(node: ElementTree.Element, m: np.ndarray, style: dict[str, str]) -> None:
        for child in node:
            if not isinstance(child.tag, str) or _local(child.tag) in SKIP:
                continue
            cm = m @ (np.asarray(parse_transform(child.get("transform")), float)
                      if child.get("transform") else np.eye(3))
            cs = _presentation(child, style)
            if cs.get("display") == "none":
                continue
            tag = _local(child.tag)
            if tag in SHAPES and cs.get("fill", "black") != "none":
                painted.append(_fill(_rings(SHAPES[tag](child.attrib), cm), cs.get("fill-rule", "nonzero")))
            walk(child, cm, cs)

    walk(root, np.eye(3), _presentation(root, {}))
    return unary_union(painted) if painted else Polygon()


SLIVER = 1e-6  # rings enclosing less than this fraction of the area are not counted


def ring_count(geometry: shapely.Geometry) -> int:
    """Rings of the area, slivers left out: a closing point written a rounding step from the
    first makes a sliver no renderer shows (and polymorph merges such points)."""
    polygons = [p for p in getattr(geometry, "geoms", [geometry]) if isinstance(p, Polygon) and not p.is_empty]
    total = sum(p.area for p in polygons) or 1.0
    return sum(1 + sum(Polygon(h).area > SLIVER * total for h in p.interiors)
               for p in polygons if Polygon(p.exterior).area > SLIVER * total)


# --- frames files ------------------------------------------------------------------------

def read_document(path: Path) -> tuple[list[dict], list[list[np.ndarray]], dict]:
    """(ring descriptions, frames as lists of (k, 2) rings, parameters) of a version 1 or
    2 file."""
    rings, frames = _read(path)
    return rings, frames, json.loads(path.read_text()).get("params", {})


def _read(path: Path) -> tuple[list[dict], list[list[np.ndarray]]]:
    data = json.loads(path.read_text())
    if data.get("format") != "polymorph-frames":
        raise ValueError(f"{path}: not a frames file")
    if data["version"] == 1:
        rings = [{"part": 0, "hole": False, "source": 0, "target": 0}]
        return rings, [[np.asarray(f, float)] for f in data["frames"]]
    if data["version"] == 2:
        return data["rings"], [[np.asarray(r, float) for r in f] for f in data["frames"]]
    raise ValueError(f"{path}: frames version {data['version']} is not known here")


def turn_spread(rings: list[dict], first: list[np.ndarray]) -> float | None:
    """How far the matched rings' global rotations lie from the largest matched ring's
    (degrees, the largest difference; None below two matched rings): the rings of a shape
    should turn together."""
    matched = [(abs(float(shapely.Polygon(first[i]).area)), ring["global_rotation_degrees"])
               for i, ring in enumerate(rings) if "global_rotation_degrees" in ring and len(first[i]) >= 3]
    if len(matched) < 2:
        return None
    largest = max(matched)[1]
    return max(abs((turn - largest + 180.0) % 360.0 - 180.0) for _, turn in matched)


def popping(frames: list[list[np.ndarray]]) -> float | None:
    """The largest second difference of a vertex path over consecutive frames, relative to
    the diagonal of all frames' box (as `polymorph score`), or None below three frames."""
    if len(frames) < 3:
        return None
    points = np.vstack([np.vstack(f) for f in frames])
    diagonal = float(np.hypot(*np.ptp(points, axis=0))) or 1.0
    paths = np.stack([np.vstack(f) for f in frames])  # (F, N, 2): a ring keeps its vertices
    second = paths[2:] - 2.0 * paths[1:-1] + paths[:-2]
    return float(np.hypot(second[..., 0], second[..., 1]).max()) / diagonal


def frame_parts(rings: list[dict], frame: list[np.ndarray]) -> tuple[list[Polygon], int]:
    """(the frame's parts, each a Polygon with its holes, how many rings exist in it)."""
    extent = float(np.ptp(np.vstack(frame), axis=0).max()) or 1.0
    alive = [float(np.ptp(r, axis=0).max()) >= DEGENERATE * extent and len(np.unique(r, axis=0)) >= 3
             for r in frame]
    polygons = []
    for i, ring in enumerate(rings):
        if ring["hole"] or not alive[i]:
            continue
        holes = [frame[j] for j, h in enumerate(rings) if h["hole"] and h["part"] == ring["part"] and alive[j]]
        polygons.append(Polygon(frame[i], holes))
    return polygons, sum(alive)


# --- running pairs -----------------------------------------------------------------------

@dataclass
class Result:
    icon_set: str
    index: int
    a: Path
    b: Path
    code: int = 0
    error: str = ""
    seconds: float = 0.0
    outer_only: bool = False
    rings_in: tuple[int, int] = (0, 0)
    rings_out: tuple[int, int] | None = None
    frames: int = 0
    invalid: int = 0
    invalid_ends: int = 0  # of `invalid`, at t = 0 or 1: usually the input's own ring
    reasons: dict[str, int] = field(default_factory=dict)
    turn_spread: float | None = None  # degrees, see `turn_spread`
    popping: float | None = None  # see `popping`

    @property
    def name(self) -> str:
        return f"{self.icon_set}-{self.index:03d}-{self.a.stem}-to-{self.b.stem}"

    @property
    def silent_drop(self) -> bool:
        """Fewer rings out than in at either end (only for a pair that ran)."""
        return self.rings_out is not None and any(o < i for i, o in zip(self.rings_in, self.rings_out, strict=True))

    @property
    def dropped(self) -> bool:
        return self.code == 0 and (self.outer_only or self.silent_drop)


def polymorph() -> str:
    beside = Path(sys.executable).parent / "polymorph"
    found = str(beside) if beside.exists() else shutil.which("polymorph")
    if not found:
        sys.exit("polymorph not found: run this with the project's virtual environment")
    return found


def install(icon_set: str) -> Path:
    package, folder = SETS[icon_set]
    where = NODE_DIR / "node_modules" / folder
    if not where.exists():
        if not shutil.which("npm"):
            sys.exit("npm not found: the icon bench needs Node.js and npm to fetch the icons")
        NODE_DIR.mkdir(parents=True, exist_ok=True)
        r = subprocess.run(["npm", "install", "--silent", "--prefix", str(NODE_DIR), package],
                           capture_output=True, text=True)
        if r.returncode != 0:
            sys.exit(f"npm install {package} failed: {r.stderr.strip()[:300]}")
    return where


def choose_pairs(files: list[Path], n: int, seed: int) -> list[tuple[Path, Path]]:
    rng = np.random.default_rng(seed)
    pairs = []
    while len(pairs) < n:
        i, j = rng.integers(0, len(files), 2)
        if i != j:
            pairs.append((files[i], files[j]))
    return pairs


def error_line(stderr: str) -> str:
    """The first line that is neither a warning nor the 'wrote' note."""
    for line in stderr.splitlines():
        if line.strip() and not line.startswith(("warning:", "wrote ")):
            return line.strip()
    return ""


def error_kind(line: str) -> str:
    """An error line with file names, numbers and element lists taken out, to group by."""
    line = re.sub(r"\S+\.svg,?", "FILE", line)
    line = re.sub(r"choose one by id: .*", "choose one by id: ...", line)
    line = re.sub(r"<(\w+) id='[^']*'>|<(\w+)> \(no id\)", r"<\1\2>", line)
    return re.sub(r"\d+(\.\d+)?", "N", line)[:120]


def run_pair(exe: str, icon_set: str, k: int, a: Path, b: Path, work: Path) -> Result:
    res = Result(icon_set, k, a, b)
    res.rings_in = (ring_count(filled_area(a)), ring_count(filled_area(b)))
    out = work / f"{res.name}.json"
    t0 = time.perf_counter()
    try:
        r = subprocess.run([exe, "morph", str(a), str(b), "--format", "json", "-o", str(out), "--no-cache", *OPTIONS],
                           capture_output=True, text=True, timeout=TIMEOUT)
        res.code, stderr = r.returncode, r.stderr
    except subprocess.TimeoutExpired:
        res.code, stderr = -1, f"timeout after {TIMEOUT:g} s"
    res.seconds = time.perf_counter() - t0
    res.outer_only = "outer ring only" in stderr
    if res.code != 0:
        res.error = (error_line(stderr) or f"exit {res.code}, no message").replace(f"{a.parent}/", "")
        return res
    rings, frames, params = read_document(out)
    res.frames = len(frames)
    counts = []
    for k, frame in enumerate(frames):
        parts, alive = frame_parts(rings, frame)
        counts.append(alive)
        # parts that may overlap are each valid with their holes; else the whole frame is
        shapes = parts if params.get("parts") == "overlap" else [MultiPolygon(parts)]
        bad = [shape for shape in shapes if not shape.is_valid]
        if bad:
            res.invalid += 1
            res.invalid_ends += k in (0, len(frames) - 1)
            reason = explain_validity(bad[0]).split("[")[0].strip()
            res.reasons[reason] = res.reasons.get(reason, 0) + 1
    res.rings_out = (counts[0], counts[-1])
    res.turn_spread = turn_spread(rings, frames[0])
    res.popping = popping(frames)
    out.unlink()
    return res


def sheet(exe: str, res: Result, where: Path) -> Path | None:
    where.mkdir(parents=True, exist_ok=True)
    svg = where / f"{res.name}-sheet.svg"
    r = subprocess.run([exe, "morph", str(res.a), str(res.b), "--format", "sheet", "-o", str(svg), "-q",
                        "--no-cache", *OPTIONS], capture_output=True, text=True, timeout=TIMEOUT)
    return svg.with_suffix(".png") if r.returncode == 0 else None


# --- report ------------------------------------------------------------------------------

def report(results: list[Result], icon_set: str, args: argparse.Namespace, sheets: list[Path]) -> str:
    ok = [r for r in results if r.code == 0]
    failed = [r for r in results if r.code != 0]
    kinds: dict[str, int] = {}
    for r in failed:
        kinds[error_kind(r.error)] = kinds.get(error_kind(r.error), 0) + 1
    reasons: dict[str, int] = {}
    for r in ok:
        for k, v in r.reasons.items():
            reasons[k] = reasons.get(k, 0) + v
    t_all = np.array([r.seconds for r in results])
    t_ok = np.array([r.seconds for r in ok]) if ok else np.zeros(1)
    frames = sum(r.frames for r in ok)
    extra = [r for r in ok if r.rings_out and any(o > i for i, o in zip(r.rings_in, r.rings_out, strict=True))]
    multi = sum(1 for r in results if max(r.rings_in) > 1)
    spreads = np.array([r.turn_spread for r in ok if r.turn_spread is not None])
    pops = np.array([r.popping for r in ok if r.popping is not None])
    pop = (f"{np.median(pops):.4f} / {np.percentile(pops, 90):.3f} / {pops.max():.3f}; over 0.05: "
           f"{int((pops > 0.05).sum())} pairs, over 0.1: {int((pops > 0.1).sum())}" if len(pops) else "-")
    spread = (f"{np.median(spreads):.1f} / {np.percentile(spreads, 90):.1f} / {spreads.max():.1f} deg, "
              f"{len(spreads)} pairs" if len(spreads) else "-")
    package = SETS[icon_set][0]
    lines = [
        f"## {package}",
        "",
        f"{len(results)} pairs (seed {args.seed}), `polymorph morph A.svg B.svg --format json --no-cache "
        f"--parts {args.parts}`, "
        f"{args.jobs} at a time.",
        "",
        "| figure | value |",
        "|---|---|",
        f"| pairs run | {len(results)} |",
        f"| pairs where an icon has more than one ring | {multi} |",
        f"| succeeded | {len(ok)} |",
        f"| failed (exit != 0) | {len(failed)} |",
        f"| invalid frames | {sum(r.invalid for r in ok)} of {frames}, in {sum(1 for r in ok if r.invalid)} pairs |",
        f"| invalid frames at t = 0 or 1 (the input itself) | {sum(r.invalid_ends for r in ok)} |",
        f"| pairs with dropped rings (of those that ran) | {sum(1 for r in ok if r.dropped)} |",
        f"| ... warned 'outer ring only' | {sum(1 for r in ok if r.outer_only)} |",
        f"| ... fewer rings in the first or last frame than in the icon | {sum(1 for r in ok if r.silent_drop)} |",
        f"| ... of those, without a warning | {sum(1 for r in ok if r.silent_drop and not r.outer_only)} |",
        f"| pairs with more rings out than in | {len(extra)} |",
        f"| turn of the matched rings against the largest's, median / p90 / max | {spread} |",
        f"| popping (largest second difference of a vertex path / diagonal), median / p90 / max | {pop} |",
        f"| wall time, median / p90, all pairs | {np.median(t_all):.2f} s / {np.percentile(t_all, 90):.2f} s |",
        f"| wall time, median / p90, succeeded | {np.median(t_ok):.2f} s / {np.percentile(t_ok, 90):.2f} s |",
        "",
    ]
    if kinds:
        lines += ["| failures | first error line |", "|---|---|"]
        lines += [f"| {v} | `{k}` |" for k, v in sorted(kinds.items(), key=lambda kv: -kv[1])]
        lines.append("")
    if reasons:
        lines += ["| invalid frames | why (shapely) |", "|---|---|"]
        lines += [f"| {v} | {k} |" for k, v in sorted(reasons.items(), key=lambda kv: -kv[1])]
        lines.append("")
    if sheets:
        lines += ["Contact sheets: " + ", ".join(f"`icons/{p.name}`" for p in sheets), ""]
    lines += ["| pair | exit | s | rings in | rings out | invalid | error |", "|---|---|---|---|---|---|---|"]
    for r in results:
        out = "-" if r.rings_out is None else f"{r.rings_out[0]}, {r.rings_out[1]}"
        warn = " (outer ring only)" if r.outer_only else ""
        lines.append(f"| {r.a.stem}-to-{r.b.stem} | {r.code} | {r.seconds:.2f} | {r.rings_in[0]}, {r.rings_in[1]} | {out}{warn} "
                     f"| {r.invalid}/{r.frames} | {r.error.replace('|', '/')[:160]} |")
    return "\n".join(lines) + "\n"


def run_set(exe: str, icon_set: str, args: argparse.Namespace) -> str:
    files = sorted(install(icon_set).glob("*.svg"))
    pairs = choose_pairs(files, args.pairs, args.seed)
    with tempfile.TemporaryDirectory() as tmp, ThreadPoolExecutor(args.jobs) as pool:
        futures = [pool.submit(run_pair, exe, icon_set, k, a, b, Path(tmp)) for k, (a, b) in enumerate(pairs)]
        results = []
        for f in futures:
            results.append(f.result())
            if len(results) % 50 == 0:
                print(f"{icon_set}: {len(results)}/{len(pairs)} pairs", file=sys.stderr)
    # Sheets: pairs with invalid frames, then rings dropped without a warning, then in order.
    ran = [r for r in results if r.code == 0]
    first = [r for r in ran if r.invalid] + [r for r in ran if r.silent_drop and not r.outer_only and not r.invalid]
    chosen = (first[: args.sheets // 2] + [r for r in ran if r not in first])[: args.sheets]
    with ThreadPoolExecutor(args.jobs) as pool:
        sheets = [p for p in pool.map(lambda r: sheet(exe, r, args.out / "icons"), chosen) if p]
    return report(results, icon_set, args, sheets)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--set", dest="icon_set", choices=[*sorted(SETS), "both"], default="bootstrap")
    ap.add_argument("--pairs", type=int, default=300)
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--jobs", type=int, default=2)
    ap.add_argument("--sheets", type=int, default=12, help="contact sheets of this many pairs per set")
    ap.add_argument("--out", type=Path, default=ROOT / "bench" / "results")
    ap.add_argument("--parts", choices=["apart", "overlap"], default="apart",
                    help="passed to polymorph morph; with overlap a frame is valid when each part is")
    args = ap.parse_args()
    OPTIONS[:] = ["--parts", args.parts]
    exe = polymorph()
    args.out.mkdir(parents=True, exist_ok=True)
    sections = []
    for icon_set in sorted(SETS) if args.icon_set == "both" else [args.icon_set]:
        sections.append(run_set(exe, icon_set, args))
        print(sections[-1].split("\n| pair |")[0])
    (args.out / "icons.md").write_text("# Icon bench\n\n" + "\n".join(sections))
    print(f"written {args.out / 'icons.md'}, contact sheets in {args.out / 'icons'}/")


if __name__ == "__main__":
    main()
