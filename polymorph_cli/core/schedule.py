"""Beyond the paper: the area schedule, applied to each interpolated frame after the fold
repair (core.repair): scale the frame uniformly about its centroid so its area follows
the linear interpolation of the two end areas. A uniform scaling cannot create a crossing
(of a ring, or between the rings of a shape) and keeps a similar copy similar.
"""

from __future__ import annotations

import numpy as np

from ..types import FloatArray
from . import geometry
from .geometry import Layout


def scale_to_area(frame: FloatArray, area: float, orientation: float) -> FloatArray:
    """`frame` scaled about its centroid so that its signed area (times `orientation`)
    equals `area`; unchanged if either is not positive."""
    current = orientation * geometry.signed_area(frame)
    if current <= 0 or area <= 0:
        return frame
    return _scaled(frame, geometry.area_centroid(frame), np.sqrt(area / current))


def filled_area(frame: FloatArray, layout: Layout, weights: FloatArray) -> float:
    """Sum over rings of weight times signed area: with weights +-1 (outer rings counted
    positive in their own orientation, holes negative) the area the shape fills."""
    return float(sum(w * geometry.signed_area(layout.ring(frame, r)) for r, w in enumerate(weights.tolist())))


def scale_shape_to_area(frame: FloatArray, layout: Layout, weights: FloatArray, area: float) -> FloatArray:
    """The frame of several rings scaled about its centroid so that its `filled_area`
    equals `area` (one ring: `scale_to_area`); unchanged if either is not positive."""
    if len(layout.sizes) == 1:
        return scale_to_area(frame, area, float(weights[0]))
    parts = [(w, geometry.signed_area(layout.ring(frame, r)), layout.ring(frame, r))
             for r, w in enumerate(weights.tolist())]
    current = sum(w * a for w, a, _ in parts)
    if current <= 0 or area <= 0:
        return frame
    centre = sum(w * a * geometry.area_centroid(ring) for w, a, ring in parts if a != 0) / current
    return _scaled(frame, centre, np.sqrt(area / current))


def _scaled(frame: FloatArray, centre: FloatArray, factor: float) -> FloatArray:
    """centre + (frame - centre) * factor, column by column (the same bits; numpy runs the
    (n, 2) broadcast as inner loops of length 2, several times slower)."""
    out = np.empty_like(frame)
    for j in range(frame.shape[1]):
        out[:, j] = centre[j] + (frame[:, j] - centre[j]) * factor
    return out
