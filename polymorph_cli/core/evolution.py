"""Stage 2a (paper §3.2): polygon evolution by curvature flow until the polygon is convex.

Two schemes, both moving every input vertex along one path:

``explicit`` — the paper's: each step moves vertex i by a * k_i along its bisector normal,
with k_i from the paper's discrete derivatives and a = 0.2 * (shortest edge)^2 (inside the stable
step), smaller where a spike makes k_i large.

``implicit`` (default) — the same flow (the paper's second difference is exactly its
curvature times the bisector normal) integrated semi-implicitly: each step solves
(I - tau L) p_new = p_old, with L the arc-length Laplacian of the current polygon, a cyclic
tridiagonal system solved in O(n) (symmetric positive definite once each row is
multiplied by its lumped mass). The first step is the explicit stable size at the mean
edge, and every later step is `step_growth` times the previous one, so the time axis is
sampled evenly in log-scale: fine detail (which lives at times ~ h^2) is resolved by the
early small steps and the coarse shape by the late large ones. Convexity arrives after
O(log n) steps instead of O(n^2).

In both, vertices that collapse together (closer than `merge_distance` mean edges: 1e-3
implicit, 0.2 explicit; as the two vertices at the bottom of a notch do) are merged and move as one from then on:
otherwise the explicit stable step shrinks to nothing (the flow stalls) and the implicit
system's weights overflow. Every input vertex keeps its own path.

A ring whose mean edge is dominated by a few long edges (a needle spike on a small body),
or one that collapses (to fewer than three vertices, or to a point: a coarse spiral), is
evolved with its long edges cut to the median edge length (then 1/2, 1/4, 1/8 of it while
it still collapses); the extra vertices move with the flow but are not stored, and
convexity is judged on the input vertices.
"""

from __future__ import annotations

import sys

import numpy as np

from ..errors import ConvergenceError
from ..records import record
from ..types import FloatArray, IntArray, MorphParams
from . import geometry

EXPLICIT_STEP = 0.2  # explicit scheme: step as a fraction of the squared shortest edge
#: Mean edge above this many median edges: long edges are subdivided (largest among the
#: samples 3.9, the hand; a square with a needle fails unsubdivided from about 5.7).
LONG_EDGES = 4.5
#: First step above this many times the ring's area per 2 pi (the flow sweeps area at
#: 2 pi per unit time): too coarse, so long edges are subdivided (largest among the samples
#: 1.8, a 12-vertex star; a square with a needle 3 times its side: 3.2).
COARSE_STEP = 2.5
#: A collapsing ring is retried with its edges cut to 1, 1/2, 1/4 ... of the median edge.
REFINEMENTS = 4
#: Edges shorter than this part of the mean edge are merged before the first step.
DEGENERATE_EDGE = 1e-9

#: Area (of the unit start) below which the flow has collapsed to a point.
COLLAPSED_AREA = 1e-9


@record(frozen=True, eq=False)
class Evolution:
    """Stored levels of one polygon's evolution.

    levels : (d + 1, n, 2) array
        levels[0] is the input, levels[d] the first convex polygon; d is the depth.
    steps : int
        Flow steps actually taken (>= d).
    """

    levels: FloatArray
    steps: int

    @property
    def depth(self) -> int:
        return len(self.levels) - 1


#: Systems up to this size are solved in plain Python (under 2 ms each); larger ones by
#: LAPACK, whose import (scipy.linalg, ~0.2 s) only pays off on big rings ...
PYTHON_SOLVE_UP_TO = 2000
#: ... or once a process has solved this many rows in Python (about a second's work: a fold
#: repair's ladders on an icon's many small rings ran 86,000 solves, 4.5 s of them).
PYTHON_ROWS_AT_MOST = 1_000_000
_python_rows = 0


def solve_tridiagonal_spd(d: FloatArray, e: FloatArray, rhs: FloatArray) -> FloatArray:
    """Solve the symmetric positive definite tridiagonal system with diagonal d (n,) and
    off-diagonal e (n - 1,) for rhs (n, k)."""
    # LAPACK for large systems, and for small ones once a large ring has imported it (the
    # corner solves of a big ring) or many have been solved; both give the same bits.
    global _python_rows
    if len(d) > PYTHON_SOLVE_UP_TO or "scipy.linalg" in sys.modules or _python_rows > PYTHON_ROWS_AT_MOST:
        from scipy.linalg import lapack  # here, so small jobs never import scipy

        _, _, y, info = lapack.dptsv(d, e, np.asfortranarray(rhs))
        if info != 0:  # cannot happen for the diagonally dominant systems built here
            raise ConvergenceError(f"tridiagonal solve failed (LAPACK info {info})")
        return y
    _python_rows += len(d) * (1 + rhs.shape[1])
    try:
        return _ldlt_solve(d, e, rhs)
    except ZeroDivisionError:  # a zero pivot: only for a degenerate ring
        raise ConvergenceError("tridiagonal solve failed (zero pivot)") from None


def _ldlt_solve(d: FloatArray, e: FloatArray, rhs: FloatArray) -> FloatArray:
    """LAPACK's dptsv (L D L^T factorisation, dpttrf, then dptts2) operation for operation
    on Python floats, so the result is the same to the last bit."""
    dd, ee = d.tolist(), e.tolist()
    n = len(dd)
    for i in range(n - 1):
        ei = ee[i]
        ee[i] = ei / dd[i]
        dd[i + 1] = dd[i + 1] - ee[i] * ei
    out = np.empty(rhs.shape)
    for j in range(rhs.shape[1]):
        b = rhs[:, j].tolist()
        for i in range(1, n):
            b[i] = b[i] - b[i - 1] * ee[i - 1]
        b[n - 1] = b[n - 1] / dd[n - 1]
        for i in range(n - 2, -1, -1):
            b[i] = b[i] / dd[i] - b[i + 1] * ee[i]
        out[:, j] = b
    return out


def _solve_cyclic_spd(diag: FloatArray, off: FloatArray, rhs: FloatArray) -> FloatArray:
    """Solve the symmetric cyclic tridiagonal system with diagonal `diag` and off-diagonal
    off[i] joining unknowns i and i + 1 (off[-1] joins n - 1 and 0); rhs is (n, k).

    Sherman-Morrison around the symmetric positive definite tridiagonal solver: with
    gamma = -diag[0] the rank-one correction keeps the reduced system positive definite.
    """
    gamma = -diag[0]
    corner = off[-1]
    d = diag.copy()
    d[0] -= gamma
    d[-1] -= corner * corner / gamma
    e = off[:-1]
    z = _corner_response(d, e, gamma, corner)
    if z is None:  # needs a full solve: as one more column of the main one (same bits)
        u = np.zeros((len(d), 1))
        u[0, 0], u[-1, 0] = gamma, corner
        y = solve_tridiagonal_spd(d, e, np.concatenate([rhs, u], axis=1))
        y, z = y[:, :-1], y[:, -1]
    else:
        y = solve_tridiagonal_spd(d, e, rhs)
    scale = corner / gamma
    factor = (y[0] + y[-1] * scale) / (1.0 + z[0] + z[-1] * scale)
    # Column by column: numpy broadcasts (n, 1) against (n, k) in inner loops of length k.
    for j in range(y.shape[1]):
        y[:, j] -= z * factor[j]
    return y


def _corner_response(d: FloatArray, e: FloatArray, top: float, bottom: float) -> FloatArray | None:
    """T^-1 (top e_0 + bottom e_{n-1}) for the tridiagonal SPD matrix T = (d, e), or None
    where it has to be solved in full.

    The answer decays geometrically away from both ends; solving it in full would run
    through thousands of subnormal numbers (several times slower), so each end is solved
    over a growing number of rows until the truncated answer has decayed below 1e-18 of
    its end value half-way in (the rows beyond are then negligible).
    """
    n = len(d)
    z = np.zeros(n)
    rows = 64
    while 2 * rows < n:
        head = np.zeros((rows, 1))
        head[0, 0] = top
        near = solve_tridiagonal_spd(d[:rows], e[: rows - 1], head)[:, 0]
        tail = np.zeros((rows, 1))
        tail[-1, 0] = bottom
        far = solve_tridiagonal_spd(d[-rows:], e[-(rows - 1):], tail)[:, 0]
        mid = rows // 2
        if abs(near[mid]) <= 1e-18 * abs(near[0]) and abs(far[-mid - 1]) <= 1e-18 * abs(far[-1]):
            z[:rows] = near
            z[-rows:] += far
            return z
        rows *= 4
    return None


def implicit_step(p: FloatArray, tau: float | FloatArray, lengths: FloatArray | None = None) -> FloatArray:
    """One backward-Euler step of curve shortening flow with lumped arc-length mass m:
    (M + tau K) p_new = M p_old, K the stiffness matrix with weights 1 / edge length; tau
    may be one value per edge (edge i joins vertex i and i + 1)."""
    lengths = geometry.edge_lengths(p) if lengths is None else lengths
    stiffness = tau / lengths
    mass = 0.5 * (geometry.roll(lengths, 1) + lengths)
    diag = mass + stiffness + geometry.roll(stiffness, 1)
    rhs = np.empty(p.shape, order="F")  # LAPACK's layout, and contiguous columns (see above)
    for j in range(p.shape[1]):
        np.multiply(p[:, j], mass, out=rhs[:, j])
    return _solve_cyclic_spd(diag, -stiffness, rhs)


def explicit_displacement(p: FloatArray) -> tuple[FloatArray, float]:
    """The paper's step direction k_i * n_i and the stable step factor."""
    lengths = geometry.edge_lengths(p)
    prev = geometry.roll(lengths, 1)
    nxt_p, prv_p = geometry.roll(p, -1, axis=0), geometry.roll(p, 1, axis=0)
    span = (prev + lengths)[:, None]
    first = (nxt_p - prv_p) / span
    second = ((nxt_p - p) / lengths[:, None] - (p - prv_p) / prev[:, None]) / span
    k = (first[:, 0] * second[:, 1] - second[:, 0] * first[:, 1]) / np.maximum(
        np.hypot(*first.T) ** 3, 1e-300
    )
    # Signed curvature times the left normal: inward at convex vertices, outward at concave.
    move = k[:, None] * geometry.inward_normals(p)
    # Stable step: ~ shortest edge squared, and no vertex moves more than a fraction of its
    # shorter edge (the paper's k blows up at spikes, where |first derivative| -> 0).
    short = np.minimum(prev, lengths)
    reach = np.minimum(short, 1.0 / np.maximum(np.abs(k), 1e-300))
    return move, EXPLICIT_STEP * float((short * reach).min())


def _rows(a: FloatArray, index: IntArray) -> FloatArray:
    """a[index] for an (n, k) array, gathered column by column (fancy indexing copies
    rows of k numbers one at a time, ten times slower)."""
    out = np.empty((len(index), a.shape[1]), order="F")
    for j in range(a.shape[1]):
        np.take(a[:, j], index, out=out[:, j])
    return out


class _LevelBuffer:
    """Keeps evenly spaced snapshots (every `stride` steps, stride doubling when full), so
    memory stays O(n * max_levels) however many steps the flow takes. A snapshot is kept
    as it is given (the flow makes a new array every step, never changing an old one)."""

    def __init__(self, capacity: int) -> None:
        self.capacity = max(2 * capacity, 2)
        self.stride = 1
        self.steps: list[int] = []
        self.states: list[FloatArray] = []

    def wants(self, step: int) -> bool:
        return step % self.stride == 0

    def offer(self, step: int, state: FloatArray) -> None:
        if not self.wants(step):
            return
        self.steps.append(step)
        self.states.append(state)
        if len(self.states) > self.capacity:
            self.stride *= 2
            kept = [(s, x) for s, x in zip(self.steps, self.states, strict=True) if s % self.stride == 0]
            self.steps = [s for s, _ in kept]
            self.states = [x for _, x in kept]

    def levels(self, final_step: int, final: FloatArray, max_levels: int) -> FloatArray:
        """At most max_levels + 1 snapshots, evenly spaced in step index, ending at final
        (a new (levels, n, 2) array)."""
        steps = np.array(self.steps + [final_step])
        states = self.states + [final]
        depth = min(final_step, max_levels)
        if depth == 0:
            return final[None].copy()
        want = np.round(np.arange(depth + 1) * (final_step / depth))
        pick = geometry.sorted_unique(np.abs(steps[None, :] - want[:, None]).argmin(axis=1))
        out = np.empty((len(pick), *final.shape))
        for i, k in enumerate(pick.tolist()):
            for j in range(final.shape[1]):
                out[i, :, j] = states[k][:, j]
        return out


def evolve(p: FloatArray, params: MorphParams) -> Evolution:
    """Evolve a counter-clockwise simple ring until it is strictly convex.

    The work is done in normalised coordinates (centroid at 0, unit area), so every
    threshold is relative and a similar copy evolves into the similar copy.
    """
    # The centroid's sums are cubic in the coordinates and overflow above ~1e102; scaling
    # by a power of two first is exact, so ordinary inputs give bit-identical results.
    big = float(np.abs(p).max())
    unit = 2.0 ** -np.frexp(big)[1] if big > 0 else 1.0
    centre = geometry.area_centroid(p * unit) / unit
    # The area about the centre: uncentred shoelace sums cancel far from the origin.
    scale = np.sqrt(abs(geometry.signed_area((p - centre) * unit))) / unit
    if not scale > 0:  # make_ring refuses such rings; evolve may be called directly
        raise ConvergenceError("polygon evolution: the polygon has no area")
    q = np.empty_like(p)
    for j in range(2):  # by column, as everywhere here: (n, 2) broadcasts run 2-long loops
        q[:, j] = (p[:, j] - centre[j]) / scale
    # A few long edges (a needle spike on a small body) make the mean edge, and with it the
    # first step and the merge distance, far too large for the rest: the body vanishes in
    # one step and the polygon collapses. Such rings, and any ring that collapses (a coarse
    # spiral shrinks to a point first), are evolved with their long edges cut to the median
    # edge; if even that collapses, the cut is halved, up to REFINEMENTS times.
    lengths = geometry.edge_lengths(q)
    median = float(geometry.median(lengths))
    # ... or a first step that alone would sweep COARSE_STEP times the (unit) area.
    coarse = 2 * np.pi * params.first_step * float(lengths.mean()) ** 2 > COARSE_STEP
    long_edges = float(lengths.mean()) > LONG_EDGES * median or coarse
    perimeter = float(lengths.sum())
    finer = [median / 2**k for k in range(REFINEMENTS)
             if k == 0 or perimeter * 2**k / median <= 20 * len(q) + 1000]  # bounded work
    spacings: list[float | None] = finer if long_edges else [None, *finer]
    collapsed = ""
    for spacing in spacings:
        try:
            levels, steps = _flow(q, params, spacing)
            break
        except _Collapsed as exc:
            collapsed = str(exc)
    else:
        raise ConvergenceError(
            f"{collapsed}, even with its edges cut to 1/{2 ** (len(finer) - 1)} of the median edge"
        )
    levels *= scale
    for j in range(2):
        levels[..., j] += centre[j]
    levels[0] = p  # exactly, so the paths telescope back to the input
    return Evolution(levels=levels, steps=steps)


def _merge_short_edges(
    active: FloatArray, owner: IntArray, lengths: FloatArray, below: float
) -> tuple[FloatArray, IntArray]:
    """Merge every run of vertices joined by edges shorter than `below` into one vertex at
    the run's mean; `owner` maps input vertices to active ones."""
    short = lengths < below
    if not short.any():
        return active, owner
    n = len(active)
    if short.all():
        short[np.argmax(lengths)] = False
    # Runs start after a long edge; rotate so index 0 starts a run.
    first = int(np.flatnonzero(~short)[0]) + 1
    order = (np.arange(n) + first) % n
    starts = np.concatenate([[True], ~short[order][:-1]])
    run = np.cumsum(starts) - 1
    count = np.bincount(run)
    merged = np.stack(
        [np.bincount(run, weights=active[order, k]) / count for k in range(2)], axis=1
    )
    run_of = np.empty(n, dtype=np.int64)
    run_of[order] = run
    return merged, run_of[owner]


class _Collapsed(ConvergenceError):
    """The flow merged the polygon into fewer than three vertices before it was convex."""


def _subdivide(q: FloatArray, spacing: float) -> tuple[FloatArray, IntArray]:
    """`q` with every edge longer than `spacing` cut into equal pieces no longer than it,
    and the index of each input vertex in the result."""
    e = geometry.roll(q, -1, axis=0) - q
    pieces = np.maximum(1, np.ceil(np.hypot(e[:, 0], e[:, 1]) / spacing)).astype(np.int64)
    owner = np.concatenate([[0], np.cumsum(pieces)[:-1]])
    along = np.arange(int(pieces.sum())) - np.repeat(owner, pieces)
    frac = (along / np.repeat(pieces, pieces))[:, None]
    return np.repeat(q, pieces, axis=0) + frac * np.repeat(e, pieces, axis=0), owner


def _turns_too_little(p: FloatArray, i: int) -> bool:
    """Whether vertex i fails geometry.is_strictly_convex's turning test (margin 1e-9)."""
    return bool(geometry.turning_cross(p[[i - 1, i, (i + 1) % len(p)]])[1] <= 1e-9)


def _flow(q: FloatArray, params: MorphParams, spacing: float | None = None) -> tuple[FloatArray, int]:
    """The evolution loop shared by both schemes: step, merge collapsing vertices, stop at
    convexity, keep evenly spaced snapshots.

    With `spacing`, long edges are first subdivided (see evolve): the extra vertices
    evolve like the others but are not stored, and convexity is that of the input
    vertices' polygon."""
    n = len(q)
    if spacing is None:
        active, owner = q, np.arange(n)  # owner: active vertex each input vertex follows
    else:
        active, owner = _subdivide(q, spacing)
    mean_edge = float(geometry.edge_lengths(active).mean())
    tau = params.first_step * mean_edge**2
    buffer = _LevelBuffer(params.max_levels)
    unmerged = spacing is None  # owner is the identity
    concave_at: int | None = None
    step = 0
    edges = geometry.edge_vectors(active)
    # An edge far below rounding of the others (a vertex 1e-17 from a corner of a unit
    # square) makes the first step singular: such vertices move as one from the start.
    # (Unless that would leave no polygon of the input vertices: such short edges are a
    # thin ring's sides, 1e-11 of its length, say, not rounding.)
    if edges[1].min() < DEGENERATE_EDGE * mean_edge:
        merged, merged_owner = _merge_short_edges(active, owner, edges[1], DEGENERATE_EDGE * mean_edge)
        if len(geometry.sorted_unique(merged_owner)) >= 3:
            unmerged, active, owner = False, merged, merged_owner
            edges = geometry.edge_vectors(active)
    while True:
        kept = active if spacing is None else active[geometry.sorted_unique(owner)]
        if len(kept) < 3:
            raise _Collapsed(
                f"polygon evolution ({params.scheme}) collapsed to {len(kept)} vertices at step "
                f"{step} before becoming convex"
            )
        # A vertex that turned too little last time usually still does: testing it alone
        # settles most steps (the same arithmetic as the full test, so the same answer).
        if concave_at is None or concave_at >= len(kept) or not _turns_too_little(kept, concave_at):
            known = edges if spacing is None else None
            # (a triangle is convex, however thin: the margin, there to keep near-collinear
            # vertices' decisions away from rounding, would have the flow shrink it, as thin
            # as it is, to a point)
            if (len(kept) == 3 and geometry.signed_area(kept) > 0) or geometry.is_strictly_convex(kept, edges=known):
                break
            concave_at = int(np.argmin(geometry.turning_cross(kept, edges=known)))
        if step >= params.max_steps:
            raise ConvergenceError(
                f"polygon evolution ({params.scheme}) did not become convex within {params.max_steps} steps"
            )
        if buffer.wants(step):
            buffer.offer(step, active if unmerged else _rows(active, owner))
        with np.errstate(all="ignore"):  # a breakdown is caught just below, not warned about
            if params.scheme == "implicit":
                active = implicit_step(active, tau, edges[1])
                tau *= params.step_growth
            else:
                move, a = explicit_displacement(active)
                active = active + a * move
        step += 1
        # Shrunk to a point without becoming convex (large steps on a coarse ring can do
        # that; the area starts at 1 here): a collapse, which a finer ring may avoid.
        if not (np.isfinite(active).all() and geometry.signed_area(active) > COLLAPSED_AREA):
            raise _Collapsed(
                f"polygon evolution ({params.scheme}) collapsed to a point at step {step} before becoming convex"
            )
        edges = geometry.edge_vectors(active)
        below = params.merge_below * float(edges[1].mean())
        merged, owner = _merge_short_edges(active, owner, edges[1], below)
        if merged is not active:
            unmerged = False
            active = merged
            edges = geometry.edge_vectors(active)
    return buffer.levels(step, active if unmerged else _rows(active, owner), params.max_levels), step
