"""The methods the paper compares with, on the same full correspondence.

Both take the two ends in output order: A, B : (M, 2) rings, vertex k of A morphing into
vertex k of B (duplicated vertices repeat, so some edges have zero length).
"""

from __future__ import annotations

import numpy as np

from ..types import FloatArray
from . import geometry


def linear(a: FloatArray, b: FloatArray, t: float) -> FloatArray:
    """Vertex interpolation: each vertex on its straight line."""
    return (1.0 - t) * a + t * b


def _edge_angles(p: FloatArray) -> tuple[FloatArray, FloatArray]:
    """Edge lengths and directions; a zero-length edge takes the previous edge's direction
    (so its turning angles are 0), the ring's first ones the last real edge's."""
    e = geometry.roll(p, -1, axis=0) - p
    length = np.hypot(e[:, 0], e[:, 1])
    real = length > 1e-12 * max(float(length.max()), 1e-300)
    angle = np.arctan2(e[:, 1], e[:, 0])
    idx = np.where(real, np.arange(len(p)), -1)
    idx = np.maximum.accumulate(idx)
    idx[idx < 0] = np.flatnonzero(real)[-1]
    return length, angle[idx]


class Intrinsic:
    """Sederberg, Gao, Wang & Mu (1993), "2D shape blending: an intrinsic solution to the
    vertex path problem": interpolate the first edge's direction and the turning angles,
    interpolate edge lengths, then correct the lengths by the least change
    sum S_i^2 / L_AB,i^2 (L_AB,i = max(|L_A,i - L_B,i|, L_tol)) that closes the polygon.
    The centroid moves linearly.
    """

    def __init__(self, a: FloatArray, b: FloatArray) -> None:
        self.la, th_a = _edge_angles(a)
        self.lb, th_b = _edge_angles(b)
        self.turn_a = geometry.wrap_angle(np.diff(th_a))
        self.turn_b = geometry.wrap_angle(np.diff(th_b))
        self.first_a = float(th_a[0])
        self.first_b = float(th_a[0] + geometry.wrap_angle(th_b[0] - th_a[0]))
        spread = np.abs(self.la - self.lb)
        tol = 1e-4 * max(float(spread.max()), 1e-9 * float(np.mean(self.la + self.lb)))
        self.weight = np.maximum(spread, tol) ** 2
        self.ca = geometry.area_centroid(a)
        self.cb = geometry.area_centroid(b)

    def __call__(self, t: float) -> FloatArray:
        turn = (1 - t) * self.turn_a + t * self.turn_b
        theta = (1 - t) * self.first_a + t * self.first_b + np.concatenate([[0.0], np.cumsum(turn)])
        c, s = np.cos(theta), np.sin(theta)
        l0 = (1 - t) * self.la + t * self.lb
        w = self.weight
        e, f, g = (w * c * c).sum(), (w * s * c).sum(), (w * s * s).sum()
        u, v = 2 * (l0 * c).sum(), 2 * (l0 * s).sum()
        det = e * g - f * f
        if abs(det) <= 1e-300:
            lam1 = lam2 = 0.0
        else:
            lam1, lam2 = (u * g - f * v) / det, (e * v - f * u) / det
        length = l0 - 0.5 * w * (lam1 * c + lam2 * s)
        edges = np.stack([length * c, length * s], axis=1)
        pts = np.concatenate([[[0.0, 0.0]], np.cumsum(edges, axis=0)[:-1]])
        centre = (1 - t) * self.ca + t * self.cb
        return pts - geometry.area_centroid(pts) + centre
