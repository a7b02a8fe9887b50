"""Beyond the paper: optional corrections applied to each interpolated frame.

* Area schedule: scale the frame uniformly about its centroid so its area follows the
  linear interpolation of the two end areas. A uniform scaling cannot create a crossing
  and keeps a similar copy similar.
* Untangling guard: a frame that self-intersects is moved along the paper's own scale
  axis, by the fewest implicit curvature-flow steps (starting far below the finest
  detail, each four times the last) that make it simple; curvature flow removes small loops
  and folds first and never creates a crossing in the continuous case. Simple frames,
  hence both ends and every frame of a similar pair, are untouched.
"""

from __future__ import annotations

import numpy as np

from ..types import FloatArray
from . import geometry
from .evolution import implicit_step

UNTANGLE_FIRST_STEP = 1e-2  # squared mean edge lengths
UNTANGLE_GROWTH = 4.0  # each step this many times the last: few steps, few simplicity tests
UNTANGLE_MAX_STEPS = 25


def scale_to_area(frame: FloatArray, area: float, orientation: float) -> FloatArray:
    """`frame` scaled about its centroid so that its signed area (times `orientation`)
    equals `area`; unchanged if either is not positive."""
    current = orientation * geometry.signed_area(frame)
    if current <= 0 or area <= 0:
        return frame
    centre = geometry.area_centroid(frame)
    return centre + (frame - centre) * np.sqrt(area / current)


def untangle(frame: FloatArray) -> tuple[FloatArray, int]:
    """The frame after the fewest flow steps that make it simple, and the step count
    (0 if it was simple; UNTANGLE_MAX_STEPS + 1 if the budget ran out)."""
    if geometry.frame_is_simple(frame):
        return frame, 0
    orientation = 1.0 if geometry.signed_area(frame) >= 0 else -1.0
    # The flow runs on counter-clockwise rings.
    ring = frame if orientation > 0 else frame[::-1]
    lengths = geometry.edge_lengths(ring)
    mean = float(lengths.mean())
    tau = UNTANGLE_FIRST_STEP * mean * mean
    steps = UNTANGLE_MAX_STEPS + 1
    for taken in range(1, UNTANGLE_MAX_STEPS + 1):
        lengths = np.maximum(geometry.edge_lengths(ring), 1e-9 * mean)
        ring = implicit_step(ring, tau, lengths)
        tau *= UNTANGLE_GROWTH
        if geometry.frame_is_simple(ring):
            steps = taken
            break
    return (ring if orientation > 0 else ring[::-1]), steps
