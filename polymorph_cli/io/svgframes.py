"""One SVG file per frame, all sharing the viewBox of the union of the frames."""

from __future__ import annotations

from collections.abc import Iterable, Iterator

import numpy as np
import svgwrite

from ..types import FloatArray
from .render import Parts, Sizes, drawn_paths, frame_box
from .render import fmt_number as _fmt


def frame_svgs(
    frames: FloatArray | Iterable[FloatArray],
    precision: int = 3,
    fill: str = "#4a7bd0",
    stroke: str = "#1b2f59",
    y_down: bool = False,
    sizes: Sizes = None,
    box: tuple[float, float, float, float] | None = None,
    parts: Parts = None,
) -> Iterator[str]:
    """SVG documents for (F, M, 2) frames, one by one; with `box` (the union's, see
    render.frame_box) the frames may come one by one too.

    Coordinates keep the input's system; with y_down False (JSON input is taken as y-up)
    a transform flips the picture so it does not show upside down.
    """
    x0, y0, w, h = frame_box(frames) if box is None else box
    if y_down:
        view = (x0, y0, w, h)
        transform = None
    else:
        view = (x0, -(y0 + h), w, h)
        transform = "scale(1,-1)"
    width = 400.0
    height = width * h / w
    stroke_width = 0.004 * float(max(w, h))
    for frame in frames:
        dwg = svgwrite.Drawing(
            size=(_fmt(width, 1), _fmt(height, 1)),
            viewBox=" ".join(_fmt(v, precision) for v in view),
            profile="tiny",
            debug=False,
        )
        attrs = dict(
            fill=fill,
            stroke=stroke,
            stroke_width=_fmt(stroke_width, precision),
            stroke_linejoin="round",
        )
        if transform:
            attrs["transform"] = transform
        if sizes is None or len(sizes) == 1:
            # Exactly `precision` decimals, -0 folded into 0, like the JSON frames.
            fixed = np.round(frame, precision) + 0.0
            points = [(f"{x:.{precision}f}", f"{y:.{precision}f}") for x, y in fixed.tolist()]
            dwg.add(dwg.polygon(points=points, **attrs))
        else:  # holes render as holes: a sub-path per ring, even-odd; a path per part with `parts`
            for d in drawn_paths(frame, precision, sizes, parts):
                dwg.add(dwg.path(d=d, fill_rule="evenodd", **attrs))
        yield dwg.tostring() + "\n"

