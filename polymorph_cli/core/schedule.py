"""Beyond the paper: the area schedule, applied to each interpolated frame after the fold
repair (core.repair): scale the frame uniformly about its centroid so its area follows
the linear interpolation of the two end areas. A uniform scaling cannot create a crossing
(of a ring, or between the rings of a shape) and keeps a similar copy similar. A frame
the repair changed is scaled no larger than the schedule makes its raw frame, or than
either end (`extent_limit`).
"""

from __future__ import annotations

from typing import cast

import numpy as np

from ..types import FloatArray
from . import geometry
from .geometry import Layout


def scale_to_area(frame: FloatArray, area: float, orientation: float, max_extent: float = np.inf) -> FloatArray:
    """`frame` scaled about its centroid so that its signed area (times `orientation`)
    equals `area`, or less where its bounding-box diagonal would pass `max_extent`;
    unchanged if either area is not positive. (Area and centroid from one centred pass.)"""
    signed, centre = geometry.moments(frame)
    current = orientation * signed
    if current <= 0 or area <= 0:
        return frame
    return _scaled(frame, centre, _factor(frame, area / current, max_extent))


def filled_area(frame: FloatArray, layout: Layout, weights: FloatArray) -> float:
    """Sum over rings of weight times signed area: with weights +-1 (outer rings counted
    positive in their own orientation, holes negative) the area the shape fills."""
    return float(sum(w * geometry.centred_area(layout.ring(frame, r)) for r, w in enumerate(weights.tolist())))


def scale_shape_to_area(frame: FloatArray, layout: Layout, weights: FloatArray, area: float,
                        max_extent: float = np.inf) -> FloatArray:
    """The frame of several rings scaled about its centroid so that its `filled_area`
    equals `area` (one ring: `scale_to_area`), within `max_extent` as there; unchanged if
    either area is not positive."""
    if len(layout.sizes) == 1:
        return scale_to_area(frame, area, float(weights[0]), max_extent)
    parts = [(w, *geometry.moments(layout.ring(frame, r))) for r, w in enumerate(weights.tolist())]
    current = sum(w * a for w, a, _ in parts)
    if current <= 0 or area <= 0:
        return frame
    centre = cast(FloatArray, sum(w * a * c for w, a, c in parts if a != 0) / current)
    return _scaled(frame, centre, _factor(frame, area / current, max_extent))


def extent_limit(raw: FloatArray, raw_area: float, area: float, ends: tuple[FloatArray, FloatArray]) -> float:
    """How large a repaired frame may be scaled: as large as the schedule makes its raw
    frame (of area `raw_area`, scaled to `area`), or either end. A frame whose repair
    smoothed or closed much of its area away is otherwise scaled up past anything the morph
    shows (a pair of icons went 7 times their size); a weak repair is capped where its raw
    frame would be, so the cap sets in continuously."""
    factor = float(np.sqrt(area / raw_area)) if raw_area > 0 and area > 0 else 1.0
    return max(factor * geometry.diameter_bound(raw), *(geometry.diameter_bound(p) for p in ends))


def _factor(frame: FloatArray, area_ratio: float, max_extent: float) -> float:
    factor = float(np.sqrt(area_ratio))
    if np.isfinite(max_extent):
        factor = min(factor, max_extent / geometry.diameter_bound(frame))
    return factor


def _scaled(frame: FloatArray, centre: FloatArray, factor: float) -> FloatArray:
    """centre + (frame - centre) * factor, each (x, y) row as a complex number (the same
    bits as column by column: a complex times a real scales both parts alone; numpy runs
    the (n, 2) broadcast as inner loops of length 2, several times slower)."""
    rows = np.ascontiguousarray(frame).view(np.complex128)
    about = complex(centre[0], centre[1])
    out = rows - about
    out *= factor
    out += about
    return out.view(np.float64).reshape(frame.shape)
