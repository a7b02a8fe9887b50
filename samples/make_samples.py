"""Regenerate the sample pairs in this folder.

Glyph outlines come from DejaVu Sans Bold (Bitstream Vera licence, free to redistribute);
regenerating them needs fontTools and the font, which polymorph itself does not need:

    pip install fonttools && python samples/make_samples.py [path/to/DejaVuSans-Bold.ttf]

The multi-ring samples (glyphs with all their contours, the GeoJSON maps) are checked with
shapely, which polymorph installs.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
FONT = "/usr/share/fonts/truetype/dejavu/DejaVuSans-Bold.ttf"


def signed_area(p: np.ndarray) -> float:
    x, y = p[:, 0], p[:, 1]
    return 0.5 * float(np.dot(x, np.roll(y, -1)) - np.dot(np.roll(x, -1), y))


def _contours(char: str, font_path: str, per_curve: int) -> list[np.ndarray]:
    """Every contour of a glyph in font units, quadratic curves flattened."""
    from fontTools.pens.recordingPen import DecomposingRecordingPen
    from fontTools.ttLib import TTFont

    font = TTFont(font_path)
    gs = font.getGlyphSet()
    pen = DecomposingRecordingPen(gs)
    gs[font.getBestCmap()[ord(char)]].draw(pen)
    contours, cur = [], []
    for op, args in pen.value:
        if op == "moveTo":
            cur = [np.array(args[0], float)]
        elif op == "lineTo":
            cur.append(np.array(args[0], float))
        elif op == "qCurveTo":
            pts = [np.array(a, float) for a in args]
            on = pts[-1]
            offs = pts[:-1]
            start = cur[-1]
            for k, c in enumerate(offs):
                end = on if k == len(offs) - 1 else 0.5 * (c + offs[k + 1])
                for s in np.arange(1, per_curve + 1) / per_curve:
                    cur.append((1 - s) ** 2 * start + 2 * s * (1 - s) * c + s**2 * end)
                start = end
        elif op in ("closePath", "endPath"):
            ring = np.array(cur)
            if np.allclose(ring[0], ring[-1]):
                ring = ring[:-1]
            contours.append(ring)
    return contours


def glyph(char: str, font_path: str, per_curve: int = 6) -> np.ndarray:
    """Outer contour of a glyph, quadratic curves flattened, scaled to height 100."""
    contours = _contours(char, font_path, per_curve)
    outer = max(contours, key=lambda r: abs(signed_area(r)))
    outer = outer - outer.min(axis=0)
    return np.round(outer * (100.0 / outer[:, 1].max()), 3)


def glyph_parts(char: str, font_path: str, per_curve: int = 6) -> list[list[np.ndarray]]:
    """All contours of a glyph as parts with holes: [[outer, hole, ...], ...], outer rings
    counter-clockwise and holes clockwise (y up), the whole glyph scaled to height 100.

    A contour inside an even number of others is an outer ring; one inside an odd number is
    a hole of the smallest contour that holds it. Parts are ordered by area, largest first,
    and holes within a part likewise; the result is checked to be a valid (Multi)Polygon."""
    from shapely.geometry import MultiPolygon, Polygon

    contours = _contours(char, font_path, per_curve)
    low = np.vstack(contours).min(axis=0)
    scale = 100.0 / (np.vstack(contours)[:, 1].max() - low[1])
    rings = [np.round((r - low) * scale, 3) for r in contours]
    shapes = [Polygon(r) for r in rings]
    holders = [[j for j, s in enumerate(shapes) if j != i and s.contains(shapes[i])] for i in range(len(rings))]
    parts: dict[int, list[int]] = {}
    for i, held in enumerate(holders):
        if len(held) % 2 == 0:
            parts.setdefault(i, [])
    for i, held in enumerate(holders):
        if len(held) % 2 == 1:
            parts[min(held, key=lambda j: shapes[j].area)].append(i)

    def oriented(ring: np.ndarray, ccw: bool) -> np.ndarray:
        return ring if (signed_area(ring) > 0) == ccw else np.roll(ring[::-1], 1, axis=0)

    result = []
    for outer in sorted(parts, key=lambda i: -shapes[i].area):
        holes = sorted(parts[outer], key=lambda i: -shapes[i].area)
        result.append([oriented(rings[outer], True)] + [oriented(rings[h], False) for h in holes])
    check = MultiPolygon([Polygon(p[0], p[1:]) for p in result])
    if not check.is_valid:
        raise ValueError(f"glyph {char!r}: parts do not make a valid MultiPolygon")
    return result


def nested(parts: list[list[np.ndarray]]) -> list:
    """GeoJSON nesting: one part as a Polygon [[outer], [hole], ...], several as a
    MultiPolygon [[[outer], ...], ...]."""
    lists = [[ring.tolist() for ring in part] for part in parts]
    return lists[0] if len(lists) == 1 else lists


def star(points: int, r_out: float, r_in: float, turn: float = 0.0) -> np.ndarray:
    a = np.arange(2 * points) * np.pi / points + turn
    r = np.where(np.arange(2 * points) % 2 == 0, r_out, r_in)
    return np.stack([r * np.cos(a), r * np.sin(a)], axis=1)


def cross(arm: float = 1.0, half: float = 0.3) -> np.ndarray:
    h, a = half, arm
    return np.array(
        [[h, -h], [a, -h], [a, h], [h, h], [h, a], [-h, a], [-h, h], [-a, h], [-a, -h],
         [-h, -h], [-h, -a], [h, -a]]
    )


def comb_outline(teeth: int, width: float, tooth: float, base: float) -> list[list[float]]:
    pitch = width / teeth
    gap = 0.45 * pitch
    pts = [[0.0, 0.0], [width, 0.0]]
    for k in reversed(range(teeth)):
        right = (k + 1) * pitch - (gap if k != teeth - 1 else 0.0)
        left = k * pitch
        if k != teeth - 1:
            pts.append([right + gap, base])
            pts.append([right, base])
        pts.append([right, base + tooth])
        pts.append([left, base + tooth])
    pts.append([0.0, base])
    return pts[:-1] if pts[-1] == pts[-2] else pts


def hand() -> np.ndarray:
    """Palm with four fingers and a thumb, fingertips rounded."""
    def finger(x: float, y: float, w: float, length: float, angle: float, k: int = 5) -> list:
        d = np.array([np.sin(angle), np.cos(angle)])
        n = np.array([d[1], -d[0]])
        base_l = np.array([x, y]) - n * w / 2
        base_r = np.array([x, y]) + n * w / 2
        tip_c = np.array([x, y]) + d * length
        arc = [tip_c + (w / 2) * (np.cos(a) * n + np.sin(a) * d) for a in np.linspace(0, np.pi, k)]
        return [base_r, base_r + d * length] + arc[1:-1] + [base_l + d * length, base_l]

    pts: list = [np.array([10.0, 0.0]), np.array([60.0, 0.0]), np.array([64.0, 40.0])]
    xs = [(57.0, 8.0, 36.0, 0.2), (45.0, 8.5, 46.0, 0.07), (32.0, 8.5, 50.0, -0.07),
          (19.0, 8.0, 42.0, -0.2)]
    for x, w, length, ang in xs:
        pts += finger(x, 50.0, w, length, ang)
    pts.append(np.array([8.0, 45.0]))
    pts += finger(5.0, 25.0, 11.0, 30.0, -1.1)
    return np.round(np.array(pts), 3)


def spiral(turns: float = 1.75, width: float = 0.22, k: int = 60) -> np.ndarray:
    s = np.linspace(0.0, 1.0, k)
    a = 2 * np.pi * turns * s
    r_out = 0.35 + s * 1.0
    r_in = r_out - width
    outer = np.stack([r_out * np.cos(a), r_out * np.sin(a)], axis=1)
    inner = np.stack([r_in * np.cos(a), r_in * np.sin(a)], axis=1)
    return np.round(np.vstack([outer, inner[::-1]]) * 50.0, 3)


def notch(depth: float = 0.85, k: int = 8) -> np.ndarray:
    """A square block with a deep narrow notch cut from the top."""
    pts = [[0, 0], [1, 0], [1, 1], [0.56, 1]]
    pts += [[0.56, 1 - depth], [0.44, 1 - depth]]
    pts += [[0.44, 1], [0, 1]]
    return np.array(pts, float) * 100.0


def bulge(k: int = 40) -> np.ndarray:
    a = np.linspace(0, 2 * np.pi, k, endpoint=False)
    r = 1.0 + 0.35 * np.exp(-(((a - np.pi / 2 + np.pi) % (2 * np.pi) - np.pi) ** 2) / 0.3)
    return np.round(np.stack([r * np.cos(a), r * np.sin(a)], axis=1) * 50.0 + 50.0, 3)


def circle(k: int) -> np.ndarray:
    a = np.linspace(0, 2 * np.pi, k, endpoint=False)
    return np.round(np.stack([np.cos(a), np.sin(a)], axis=1) * 50.0, 4)


def flower(k: int, petals: int = 7) -> np.ndarray:
    a = np.linspace(0, 2 * np.pi, k, endpoint=False)
    r = 1.0 + 0.3 * np.cos(petals * a)
    return np.round(np.stack([r * np.cos(a), r * np.sin(a)], axis=1) * 50.0, 4)


def rotate(p: np.ndarray, degrees: float, scale: float = 1.0, shift=(0.0, 0.0)) -> np.ndarray:
    t = np.deg2rad(degrees)
    m = np.array([[np.cos(t), -np.sin(t)], [np.sin(t), np.cos(t)]])
    return np.round(scale * p @ m.T + np.asarray(shift), 6)


def detailed_outline(n: int, seed: int = 3) -> np.ndarray:
    """A detailed star-shaped outline (78 Fourier modes), 400 units across, off the origin."""
    rng = np.random.default_rng(seed)
    a = np.linspace(0, 2 * np.pi, n, endpoint=False)
    k = np.arange(2, 80)
    r = 1 + (0.3 * k[:, None] ** -1.1 * np.cos(k[:, None] * a + rng.uniform(0, 6.3, (len(k), 1)))).sum(0)
    return 200 * np.stack([r * np.cos(a), r * np.sin(a)], axis=1) + [300, 200]


def coastline(n: int = 640, seed: int = 7) -> np.ndarray:
    """A map-like outline: a blob whose radius carries 1/f noise down to the vertex spacing,
    with a few bays, 100 units across."""
    rng = np.random.default_rng(seed)
    a = np.linspace(0, 2 * np.pi, n, endpoint=False)
    k = np.arange(1, n // 4)
    amp = 0.12 * k**-0.9
    r = 1 + (amp[:, None] * np.cos(k[:, None] * a + rng.uniform(0, 2 * np.pi, (len(k), 1)))).sum(0)
    r -= 0.25 * np.exp(-(((a - 2.0 + np.pi) % (2 * np.pi) - np.pi) / 0.12) ** 2)  # a bay
    r -= 0.2 * np.exp(-(((a - 4.4 + np.pi) % (2 * np.pi) - np.pi) / 0.08) ** 2)
    return np.round(50 * np.stack([1.3 * r * np.cos(a), r * np.sin(a)], axis=1) + [60, 50], 3)


def blob(centre, radius: float, n: int, seed: int, aspect: float = 1.0, turn: float = 0.0) -> np.ndarray:
    """A noisy radial outline (1/f noise like `coastline`, milder), counter-clockwise."""
    rng = np.random.default_rng(seed)
    a = np.linspace(0, 2 * np.pi, n, endpoint=False)
    k = np.arange(1, n // 4)
    r = 1 + (0.13 * k[:, None] ** -0.9 * np.cos(k[:, None] * a + rng.uniform(0, 2 * np.pi, (len(k), 1)))).sum(0)
    r = np.maximum(r, 0.4)
    p = radius * np.stack([aspect * r * np.cos(a), r * np.sin(a)], axis=1)
    c, s = np.cos(turn), np.sin(turn)
    return p @ np.array([[c, -s], [s, c]]).T + np.asarray(centre, float)


#: Two invented island countries in lon/lat degrees: islands as (centre, radius, vertices,
#: seed, aspect, turn), and lakes as the same inside island 0.
COUNTRIES = {
    "vessary": {
        "islands": [((-31.2, -52.1), 0.62, 240, 11, 1.5, 0.3), ((-29.9, -51.5), 0.26, 120, 12, 1.2, -0.5),
                    ((-30.35, -52.75), 0.14, 60, 13, 1.0, 0.0)],
        "lakes": [((-31.35, -52.05), 0.12, 48, 14, 1.4, 0.3)],
    },
    "kelmora": {
        "islands": [((-30.9, -52.2), 0.5, 220, 21, 1.1, -0.2), ((-31.85, -51.8), 0.22, 100, 22, 1.6, 0.8),
                    ((-29.95, -51.75), 0.18, 80, 23, 1.0, 0.0), ((-30.1, -52.8), 0.1, 48, 24, 1.3, 0.4)],
        "lakes": [((-30.8, -52.15), 0.14, 48, 25, 1.2, -0.2)],
    },
}


def country(name: str) -> list[list[np.ndarray]]:
    """Parts with holes, rounded to 4 decimals (about 10 m), checked a valid MultiPolygon
    with no repeated consecutive vertex."""
    from shapely.geometry import MultiPolygon, Polygon

    spec = COUNTRIES[name]
    parts = [[np.round(blob(*island), 4)] for island in spec["islands"]]
    parts[0] += [np.round(blob(*lake), 4)[::-1] for lake in spec["lakes"]]
    for part in parts:
        for ring in part:
            if (np.abs(ring - np.roll(ring, 1, axis=0)).sum(axis=1) == 0).any():
                raise ValueError(f"{name}: rounding repeats a vertex")
    if not MultiPolygon([Polygon(p[0], p[1:]) for p in parts]).is_valid:
        raise ValueError(f"{name}: not a valid MultiPolygon")
    return parts


def write_geojson(path: Path, name: str, parts: list[list[np.ndarray]], collection: bool) -> None:
    """A GeoJSON MultiPolygon Feature (in a FeatureCollection if `collection`), rings closed
    as RFC 7946 asks, one ring a line."""
    rings = [[json.dumps(np.vstack([r, r[:1]]).tolist(), separators=(",", ":")) for r in part] for part in parts]
    coords = "[\n" + ",\n".join("[" + ",\n".join(part) + "]" for part in rings) + "\n]"
    feature = json.dumps({"type": "Feature", "properties": {"name": name.title()},
                          "geometry": {"type": "MultiPolygon", "coordinates": "@"}})
    text = feature.replace('"@"', coords)
    if collection:
        text = '{"type": "FeatureCollection", "features": [\n' + text + "\n]}"
    path.write_text(text + "\n")


def write(name: str, source, target, pairs=None, note: str = "") -> None:
    """A case file; source and target are (n, 2) arrays (one ring) or nested lists."""
    def plain(shape):
        return shape.tolist() if isinstance(shape, np.ndarray) else shape

    case = {"note": note, "source": plain(source), "target": plain(target)}
    if pairs:
        case["correspondence"] = pairs
    (HERE / f"{name}.json").write_text(json.dumps(case, indent=1) + "\n")


def main() -> None:
    font = sys.argv[1] if len(sys.argv) > 1 else FONT
    write("star-to-cross", np.round(star(5, 50, 20, np.pi / 2), 4), cross(50, 15),
          note="five-pointed star into a plus sign, automatic correspondence")
    write("S-to-2", glyph("S", font), glyph("2", font),
          note="glyphs S and 2 (DejaVu Sans Bold), upright: no spin expected")
    write("L-to-T", glyph("L", font), glyph("T", font), note="glyphs L and T (DejaVu Sans Bold)")
    write("comb-to-hand", np.array(comb_outline(5, 100.0, 60.0, 20.0)), hand(),
          note="a five-tooth comb into a hand")
    write("spiral-to-comb", spiral(), np.array(comb_outline(6, 100.0, 60.0, 20.0)),
          note="a spiral band into a comb: hard")
    write("notch-to-bulge", notch(), bulge(), note="a deep notch against a bulge")
    write("circle30-to-flower800", circle(30), flower(800),
          note="very different vertex counts: 30 against 800")
    f = glyph("F", font)
    write("F-rotated", f, rotate(np.roll(f, 7, axis=0), 135.0, 0.6, (40.0, -20.0)),
          note="F into a rotated, scaled copy with shifted vertex order: a rigid morph")
    e = glyph("E", font)
    write("E-to-F-pairs", e, f, pairs=[[0, 0], [3, 3]],
          note="E into F with two user correspondence pairs")
    serif = font.replace("DejaVuSans-Bold", "DejaVuSerif")
    write("G-to-turned-serif-G", glyph("G", font), rotate(glyph("G", serif), 120.0, 0.8, (30.0, 10.0)),
          note="bold sans G into a serif G turned by 120 degrees: a large rotation")
    write("hand-to-turned-comb", hand(), rotate(np.array(comb_outline(4, 100.0, 60.0, 20.0)), -150.0),
          note="hand into a comb turned upside down")
    big = detailed_outline(3000)
    write("outline3000-turned", np.round(big, 3), np.round(rotate(big, 135.0, 1.3, (40.0, -25.0)), 3),
          note="a detailed 3,000-vertex outline and its copy turned by 135 degrees, both rounded to 3 decimals")
    write("coast-to-2", coastline(), glyph("2", font),
          note="a map-like outline (1/f noise, bays) into the glyph 2 (DejaVu Sans Bold)")
    write("star-to-star-turned", np.round(star(6, 50, 25), 4), np.round(star(6, 50, 10, 0.4), 4),
          note="six-pointed star into a thinner, turned one")
    glyphs = {c: glyph_parts(c, font) for c in "B8OQAR@aice"}
    write("B-to-8", nested(glyphs["B"]), nested(glyphs["8"]),
          note="glyphs B and 8 (DejaVu Sans Bold), all contours: one part with two holes each")
    write("O-to-Q", nested(glyphs["O"]), nested(glyphs["Q"]),
          note="glyphs O and Q, all contours: one hole each, the tail grows out of the outer ring")
    write("A-to-R", nested(glyphs["A"]), nested(glyphs["R"]),
          note="glyphs A and R, all contours: a small triangular hole into a round one, 11 vertices into 83")
    write("at-to-a", nested(glyphs["@"]), nested(glyphs["a"]),
          note="glyphs @ and a, all contours: a long curling outer ring with one hole into a compact one")
    write("i-to-l", nested(glyphs["i"]), nested(glyph_parts("l", font)),
          note="glyphs i and l: two parts into one, the dot of the i must vanish")
    write("c-to-e", glyphs["c"][0][0], nested(glyphs["e"]),
          note="glyphs c (a plain ring) and e (a ring with a hole): the hole must appear")
    write_geojson(HERE / "map-vessary.geojson", "vessary", country("vessary"), collection=False)
    write_geojson(HERE / "map-kelmora.geojson", "kelmora", country("kelmora"), collection=True)


if __name__ == "__main__":
    main()
