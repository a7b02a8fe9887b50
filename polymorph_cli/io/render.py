"""Animated and pictorial outputs: SMIL SVG, GIF/APNG/WebP (Pillow) and contact sheets."""

from __future__ import annotations

import io
import re
from collections.abc import Iterable

import numpy as np

from ..errors import InputError
from ..records import record
from ..types import FloatArray

SUPERSAMPLE = 4

#: The CSS colour keywords: what SVG renderers and Pillow both know.
COLOUR_NAMES = frozenset("""
    aliceblue antiquewhite aqua aquamarine azure beige bisque black blanchedalmond blue
    blueviolet brown burlywood cadetblue chartreuse chocolate coral cornflowerblue
    cornsilk crimson cyan darkblue darkcyan darkgoldenrod darkgray darkgreen darkgrey
    darkkhaki darkmagenta darkolivegreen darkorange darkorchid darkred darksalmon
    darkseagreen darkslateblue darkslategray darkslategrey darkturquoise darkviolet
    deeppink deepskyblue dimgray dimgrey dodgerblue firebrick floralwhite forestgreen
    fuchsia gainsboro ghostwhite gold goldenrod gray green greenyellow grey honeydew
    hotpink indianred indigo ivory khaki lavender lavenderblush lawngreen lemonchiffon
    lightblue lightcoral lightcyan lightgoldenrodyellow lightgray lightgreen lightgrey
    lightpink lightsalmon lightseagreen lightskyblue lightslategray lightslategrey
    lightsteelblue lightyellow lime limegreen linen magenta maroon mediumaquamarine
    mediumblue mediumorchid mediumpurple mediumseagreen mediumslateblue
    mediumspringgreen mediumturquoise mediumvioletred midnightblue mintcream mistyrose
    moccasin navajowhite navy oldlace olive olivedrab orange orangered orchid
    palegoldenrod palegreen paleturquoise palevioletred papayawhip peachpuff peru pink
    plum powderblue purple rebeccapurple red rosybrown royalblue saddlebrown salmon
    sandybrown seagreen seashell sienna silver skyblue slateblue slategray slategrey
    snow springgreen steelblue tan teal thistle tomato turquoise violet wheat white
    whitesmoke yellow yellowgreen
""".split())
_NUMBER = r"\d+(?:\.\d*)?"
#: Colour notations SVG and Pillow read alike: #rgb, #rgba, #rrggbb, #rrggbbaa,
#: rgb() of three integers or three percentages, hsl().
_COLOUR = re.compile(
    r"#(?:[0-9a-f]{3,4}|[0-9a-f]{6}|[0-9a-f]{8})"
    r"|rgb\(\s*\d+\s*,\s*\d+\s*,\s*\d+\s*\)"
    r"|rgb\(\s*\d+%\s*,\s*\d+%\s*,\s*\d+%\s*\)"
    rf"|hsl\(\s*{_NUMBER}\s*,\s*{_NUMBER}%\s*,\s*{_NUMBER}%\s*\)", re.IGNORECASE)


def colour_problem(value: str, none_allowed: bool) -> str | None:
    """Why `value` is not a colour both SVG renderers and Pillow read (None if it is
    one); "none" counts with `none_allowed` (SVG output: no fill, no outline)."""
    text = value.strip()
    if text.lower() in COLOUR_NAMES or _COLOUR.fullmatch(text):
        return None
    if text.lower() == "none":
        return None if none_allowed else "none (no fill or outline) is for --format svg and smil"
    return "not a colour (a CSS name, #rrggbb, #rgb, rgb(r, g, b) or hsl(h, s%, l%))"


@record(frozen=True)
class Style:
    fill: str = "#4a7bd0"
    stroke: str = "#1b2f59"
    background: str = "white"
    y_down: bool = False


DEFAULT_STYLE = Style()


def fmt_number(v: float, precision: int) -> str:
    """A number for SVG attributes: rounded to `precision`, trailing zeros dropped."""
    s = f"{round(float(v), precision) + 0.0:.{precision}f}"
    return s.rstrip("0").rstrip(".") if "." in s else s


_fmt = fmt_number


def frame_box(frames: FloatArray | Iterable[FloatArray]) -> tuple[float, float, float, float]:
    """(x, y, width, height) of the union of the frames ((F, M, 2), or frames one by one),
    padded by 3 %."""
    if isinstance(frames, np.ndarray):
        pts = frames.reshape(-1, 2)
        lo, hi = pts.min(axis=0), pts.max(axis=0)
    else:
        boxes = np.array([(f.min(axis=0), f.max(axis=0)) for f in frames])
        lo, hi = boxes[:, 0].min(axis=0), boxes[:, 1].max(axis=0)
    pad = 0.03 * float(max((hi - lo).max(), 1e-12))
    return float(lo[0] - pad), float(lo[1] - pad), float(hi[0] - lo[0] + 2 * pad), float(hi[1] - lo[1] + 2 * pad)


Sizes = tuple[int, ...] | None  # ring sizes of a frame of several rings; None: one ring
Parts = tuple[int, ...] | None  # each ring's part, where parts may overlap; None: they do not


def split_rings(frame: FloatArray, sizes: Sizes) -> list[FloatArray]:
    """A frame's rings (one ring if `sizes` is None)."""
    if sizes is None:
        return [frame]
    return np.split(frame, np.cumsum(sizes)[:-1])


def drawn_paths(frame: FloatArray, precision: int, sizes: Sizes, parts: Parts = None) -> list[str]:
    """Path data of each path a frame is drawn with: one (a sub-path per ring, filled
    even-odd), or with `parts` (each ring's part, where parts may overlap) one per part, so
    that overlapping parts show as their union."""
    if parts is None or sizes is None:
        return [path_d(frame, precision, sizes)]
    rings = split_rings(frame, sizes)
    return [path_d(np.concatenate([rings[r] for r in group]), precision, tuple(sizes[r] for r in group))
            for group in _groups(parts)]


def _groups(parts: tuple[int, ...]) -> list[list[int]]:
    """Ring indices by part, parts in order of their first ring."""
    out: dict[int, list[int]] = {}
    for r, part in enumerate(parts):
        out.setdefault(part, []).append(r)
    return list(out.values())


def fill_rule(sizes: Sizes) -> str:
    """The attribute that makes holes render as holes (nothing for one ring)."""
    return ' fill-rule="evenodd"' if sizes is not None and len(sizes) > 1 else ""


def path_d(frame: FloatArray, precision: int, sizes: Sizes = None) -> str:
    """Path data, one sub-path per ring, with exactly `precision` decimals, so every frame
    has the same commands and the text is the same on every machine."""
    fixed = np.round(frame, precision) + 0.0
    subpaths = []
    for ring in split_rings(fixed, sizes):
        pts = [f"{x:.{precision}f} {y:.{precision}f}" for x, y in ring.tolist()]
        subpaths.append("M " + " L ".join(pts) + " Z")
    return " ".join(subpaths)



def _svg_open(frames: FloatArray, precision: int, style: Style, width_px: float = 400.0) -> tuple[str, str]:
    x0, y0, w, h = frame_box(frames)
    if style.y_down:
        view, transform = (x0, y0, w, h), ""
    else:
        view, transform = (x0, -(y0 + h), w, h), ' transform="scale(1,-1)"'
    vb = " ".join(_fmt(v, precision) for v in view)
    head = (
        f'<svg xmlns="http://www.w3.org/2000/svg" version="1.1" width="{_fmt(width_px, 1)}" '
        f'height="{_fmt(width_px * h / w, 1)}" viewBox="{vb}">\n'
        f'<rect x="{_fmt(view[0], precision)}" y="{_fmt(view[1], precision)}" width="{_fmt(w, precision)}" '
        f'height="{_fmt(h, precision)}" fill="{style.background}"/>\n'
    )
    return head, transform


def smil_svg(
    frames: FloatArray,
    duration: float,
    loop: bool,
    precision: int = 3,
    style: Style = DEFAULT_STYLE,
    sizes: Sizes = None,
    parts: Parts = None,
) -> str:
    """One SVG whose path's `d` is animated through all frames (same commands in each);
    a path per part with `parts` (see `drawn_paths`)."""
    head, transform = _svg_open(frames, precision, style)
    x0, y0, w, h = frame_box(frames)
    stroke_w = _fmt(0.004 * max(w, h), precision)
    drawn = [drawn_paths(f, precision, sizes, parts) for f in frames]
    repeat = "indefinite" if loop else "1"
    paths = [
        f'<path d="{drawn[0][k]}" fill="{style.fill}"{fill_rule(sizes)} stroke="{style.stroke}" '
        f'stroke-width="{stroke_w}" stroke-linejoin="round"{transform}>\n'
        f'<animate attributeName="d" dur="{_fmt(duration, 3)}s" repeatCount="{repeat}" '
        f'calcMode="linear" fill="freeze" values="{";".join(d[k] for d in drawn)}"/>\n'
        "</path>\n"
        for k in range(len(drawn[0]))
    ]
    return head + "".join(paths) + "</svg>\n"


def sheet_svg(source: FloatArray, target: FloatArray, frames: FloatArray, precision: int = 3,
              style: Style = DEFAULT_STYLE, sizes: Sizes = None, parts: Parts = None) -> str:
    """Source, target and a row of frames side by side, each in its own cell (a path per
    part with `parts`, see `drawn_paths`)."""
    cells = [source, target, *frames]
    x0, y0, w, h = frame_box(np.concatenate([c.reshape(-1, 2) for c in cells])[None])
    gap = 0.1 * w
    total_w = len(cells) * (w + gap)
    body = []
    for k, cell in enumerate(cells):
        dx = k * (w + gap) - x0
        moved = cell + [dx, 0.0]
        fill = "#999999" if k < 2 else style.fill
        common = f'fill="{fill}" stroke="{style.stroke}" stroke-width="{_fmt(0.006 * w, precision)}" stroke-linejoin="round"'
        if sizes is None:
            pts = " ".join(f"{_fmt(x, precision)},{_fmt(y, precision)}" for x, y in moved)
            body.append(f'<polygon points="{pts}" {common}/>')
        else:
            body += [f'<path d="{d}"{fill_rule(sizes)} {common}/>' for d in drawn_paths(moved, precision, sizes, parts)]
    if style.y_down:
        vb, tr = (0.0, y0, total_w, h), ""
    else:
        vb, tr = (0.0, -(y0 + h), total_w, h), ' transform="scale(1,-1)"'
    return (
        f'<svg xmlns="http://www.w3.org/2000/svg" version="1.1" width="{_fmt(100 * len(cells), 1)}" '
        f'height="{_fmt(100 * len(cells) * h / total_w, 1)}" viewBox="{" ".join(_fmt(v, precision) for v in vb)}">\n'
        f'<rect x="{_fmt(vb[0], precision)}" y="{_fmt(vb[1], precision)}" width="{_fmt(vb[2], precision)}" '
        f'height="{_fmt(vb[3], precision)}" fill="{style.background}"/>\n'
        f"<g{tr}>\n" + "\n".join(body) + "\n</g>\n</svg>\n"
    )


def _pil():
    try:
        from PIL import Image, ImageDraw
    except ImportError:  # pragma: no cover - Pillow is a dependency
        raise InputError("raster output needs Pillow (pip install pillow)") from None
    return Image, ImageDraw


def raster_frames(frames, size: tuple[int, int | None], style: Style, progress=None,
                  sizes: Sizes = None, parts: Parts = None) -> list:
    """Antialiased (supersampled) Pillow images, one per frame ((F, M, 2) or a list of
    rings), all in one box; with several rings (`sizes`) filled even-odd, so holes show,
    and with `parts` each part so, their union filled."""
    image_mod, draw_mod = _pil()
    x0, y0, w, h = frame_box(np.concatenate([np.asarray(f).reshape(-1, 2) for f in frames])[None])
    width = int(size[0])
    height = int(size[1]) if size[1] else max(1, int(round(width * h / w)))
    scale = min(width / w, height / h) * SUPERSAMPLE
    ox = (width * SUPERSAMPLE - w * scale) / 2
    oy = (height * SUPERSAMPLE - h * scale) / 2
    big = (width * SUPERSAMPLE, height * SUPERSAMPLE)
    line = max(1, int(round(0.004 * max(big))))
    images = []
    try:
        for frame in frames:
            px = (frame[:, 0] - x0) * scale + ox
            py = (frame[:, 1] - y0) * scale + oy
            if not style.y_down:
                py = big[1] - py
            img = image_mod.new("RGB", big, style.background)
            xy = np.stack([px, py], axis=1)
            if sizes is None or len(sizes) == 1:
                draw_mod.Draw(img).polygon(list(map(tuple, xy.tolist())), fill=style.fill,
                                           outline=style.stroke, width=line)
            else:
                _draw_rings(img, split_rings(xy, sizes), style, line, parts)
            images.append(img.resize((width, height), image_mod.Resampling.LANCZOS))
            if progress:
                progress()
    except ValueError as exc:
        raise InputError(f"bad colour: {exc}") from None
    return images


def _draw_rings(img, rings: list[FloatArray], style: Style, line: int, parts: Parts = None) -> None:
    """Rings filled even-odd (each ring's fill toggles the pixels it covers), each part so
    with `parts` and their union filled, then outlined."""
    image_mod, draw_mod = _pil()
    inside = np.zeros((img.size[1], img.size[0]), dtype=bool)
    for group in _groups(parts) if parts is not None else [list(range(len(rings)))]:
        part = np.zeros_like(inside)
        for ring in (rings[r] for r in group):
            if len(ring) < 3 or np.ptp(ring, axis=0).max() < 0.5:  # a ring shrunk to a point
                continue
            mask = image_mod.new("1", img.size, 0)
            draw_mod.Draw(mask).polygon(list(map(tuple, ring.tolist())), fill=1)
            part ^= np.asarray(mask, dtype=bool)
        inside |= part
    img.paste(style.fill, mask=image_mod.fromarray(inside.astype(np.uint8) * 255, mode="L"))
    draw = draw_mod.Draw(img)
    for ring in rings:
        if len(ring) >= 3 and np.ptp(ring, axis=0).max() >= 0.5:
            draw.line([*map(tuple, ring.tolist()), tuple(ring[0].tolist())], fill=style.stroke, width=line,
                      joint="curve")


def encode_animation(images: list, fmt: str, fps: float, loop: bool) -> bytes:
    """GIF, APNG or WebP bytes (deterministic: no timestamps, fixed encoder settings)."""
    buf = io.BytesIO()
    duration = int(round(1000.0 / fps))
    first, rest = images[0], images[1:]
    if fmt == "gif":
        kwargs = {"loop": 0} if loop else {}
        first.save(buf, format="GIF", save_all=True, append_images=rest, duration=duration,
                   disposal=2, optimize=False, **kwargs)
    elif fmt == "apng":
        first.save(buf, format="PNG", save_all=True, append_images=rest, duration=duration,
                   loop=0 if loop else 1)
    elif fmt == "webp":
        first.save(buf, format="WEBP", save_all=True, append_images=rest, duration=duration,
                   loop=0 if loop else 1, lossless=True, method=4)
    else:  # pragma: no cover - the CLI restricts the choice
        raise InputError(f"unknown animation format {fmt!r}")
    return buf.getvalue()


def png_bytes(image) -> bytes:
    buf = io.BytesIO()
    image.save(buf, format="PNG")
    return buf.getvalue()


def sheet_png(source: FloatArray, target: FloatArray, frames: FloatArray, style: Style,
              cell: int = 160, sizes: Sizes = None, parts: Parts = None) -> bytes:
    """The contact sheet as a PNG: source and target (grey), then the frames."""
    image_mod, _ = _pil()
    grey = Style(fill="#999999", stroke=style.stroke, background=style.background, y_down=style.y_down)
    cells = [source, target, *frames]
    ends = raster_frames(cells, (cell, cell), grey, sizes=sizes, parts=parts)[:2]
    middle = raster_frames(cells, (cell, cell), style, sizes=sizes, parts=parts)[2:]
    sheet = image_mod.new("RGB", (cell * len(cells), cell), style.background)
    for k, img in enumerate(ends + middle):
        sheet.paste(img, (k * cell, 0))
    return png_bytes(sheet)
