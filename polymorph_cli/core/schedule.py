"""Beyond the paper: the area schedule, applied to each interpolated frame after the fold
repair (core.repair): scale the frame uniformly about its centroid so its area follows
the linear interpolation of the two end areas. A uniform scaling cannot create a crossing
and keeps a similar copy similar.
"""

from __future__ import annotations

import numpy as np

from ..types import FloatArray
from . import geometry


def scale_to_area(frame: FloatArray, area: float, orientation: float) -> FloatArray:
    """`frame` scaled about its centroid so that its signed area (times `orientation`)
    equals `area`; unchanged if either is not positive."""
    current = orientation * geometry.signed_area(frame)
    if current <= 0 or area <= 0:
        return frame
    centre = geometry.area_centroid(frame)
    return centre + (frame - centre) * np.sqrt(area / current)
