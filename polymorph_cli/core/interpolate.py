"""Stage 4 (paper §5.3): interpolate two correlated representations, coarse to fine.

Each pair of path vectors (v0, v1) is interpolated in polar form:

* same in/out flags:   |v_t| = (1-t)|v0| + t|v1|,  ang(v0, v_t) = t * w,  w ≡ ang(v0, v1);
* different flags:     |v_t| = (1-t)|v0| - t|v1|,  ang(v0, v_t) = t * w,  w ≡ ang(v0, v1) - pi.

The rotation w is only fixed modulo 2 pi by the vectors. The paper interpolates "after
accumulating the effects of all interpolating transformations on earlier path vector
pairs". We read this as: every level is interpolated in the frame already rotated by the
coarser level's rotation, so its own rotation is the coarser one plus a relative turn in
(-pi, pi]; equivalently w is the branch nearest the coarser level's w. The coarsest level
(centroid to convex vertex) takes the branch nearest the global rotation, the
length-weighted mean angle between the low-resolution vectors of all paths. This is what
unwraps the angles: without it a path whose fine vectors turn by a little more than pi
relative to its coarse ones would spin the wrong way round.

Noise (beyond the paper). A vector or an in/out component shorter than its
representation's noise floor (`Representation.noise`) carries no trustworthy direction:
rounded coordinates decide it. So:

* a flag is decided only where the in/out component clears the floor; the second option is
  taken where both flags are decided and differ (and for a large turn without decided,
  agreeing flags, below);
* a vector pair with a vector below the floor is interpolated linearly in the frame turned by
  the coarser level (v_t = e^{i t w}((1-t) v0 + t v1 e^{-i w}), w the coarser turn): exact at
  both ends, and a similarity where the pair is one, whatever its angle says;
* only vectors with a trusted direction and no second option pass their turn on to the
  finer levels, in full up to an eighth of a turn relative to the coarser level, fading to
  nothing at a quarter turn; a larger turn without decided, agreeing flags takes the
  second option. So neither noise nor a second-option turn of -t pi nor a stray half turn
  spins the levels below, and neighbours either side of a threshold pass nearly the same;
* a vector much shorter than its partner (each in its own shape's scale) does not decide
  their turn: between SHORT_PARTNER's bounds the turn fades smoothly towards the coarser
  level's, and the pair is interpolated linearly in that turned frame;
* that frame (the turn an untrusted vector, or one below the noise floor, takes) is the
  coarser levels' turn averaged over the vector's neighbours along the ring
  (UNTRUSTED_FRAME): neighbours whose coarser
  levels took different options hold nearly the same untrusted detail, and turned one by
  one it would shoot spikes;
* a vector's turn varies along the ring no faster than its length allows: each level's
  turns are averaged over TURN_SCALE of that level's typical vector length either side.
  Where a flag switches options between neighbours their turns differ by up to pi, and a
  vector tens of edges long turned so differently from its neighbour is a spike; averaged,
  the switch is spread over an arc as long as the vectors.
"""

from __future__ import annotations

import functools

import numpy as np

from ..records import record
from ..types import FloatArray
from . import geometry, parallel
from .representation import Representation

#: A level passes its turn on to the finer levels only if it turns by less than this
#: relative to the coarser level: a larger relative turn is an accident of that level (a
#: motion along the boundary, an undecided flag) and passed on it spins the whole detail
#: below it, one vertex differently from its neighbour. Without decided, agreeing flags such
#: a turn is not believed at all: the pair takes the second option.
PASSED_TURN = 0.5 * np.pi


#: ... and it passes its full turn only up to this, fading to nothing at PASSED_TURN, so
#: neighbouring vertices whose turns lie either side of a threshold pass nearly the same.
FADE_FROM = 0.25 * np.pi


#: A vector pair turns (and passes its turn on) in full only where the shorter vector, each
#: measured in its own shape's scale, is at least the upper part of the longer one, and not
#: at all below the lower part: the direction of a vector much shorter than its partner is
#: an accident of its level (a motion about to change sign), yet the polar form would turn
#: their whole interpolation, as long as the longer one, by it. Such a pair is interpolated
#: linearly in the frame turned by the coarser level, and neighbours whose short vectors
#: point every which way no longer shoot spikes (a 20k-vertex flower into a blob: 153
#: crossing edge pairs at t = 0.5 before, 4 after).
SHORT_PARTNER = (0.05, 0.25)


#: An untrusted vector (short against its partner, or below the noise floor) takes the turn
#: its coarser levels pass down averaged round the ring: two box passes of this fraction of
#: the ring either side, a triangle window reaching twice as far. The passed turn jumps
#: where a coarser level's flags switch options between neighbours, and the long partner of
#: a short vector then points its neighbours apart (20k-vertex flower into a blob: 27 of 39
#: raw frames crossed, now none).
UNTRUSTED_FRAME = 0.01


#: ... and every level's turns are averaged along the ring by two box passes of this part of
#: the level's median vector length (in mean edges, the longer of each pair) either side
#: (a triangle reaching half a vector length). A constant turn (a similarity) stays bit
#: for bit. 200k-vertex flower into a blob: 22 of 39 raw frames
#: crossed, now none; 5k: 4 to 0.
TURN_SCALE = 0.25


#: Frames are summed block by block, each of about this many runs (whole paths), so a
#: block's terms stay in the processor's cache between the passes over them (a 200k-vertex
#: frame, 5.7 million runs: 49 ms in one piece, 36 ms by blocks, on one core).
BLOCK_RUNS = 1 << 15


def _ring_average(x: FloatArray, half: int) -> FloatArray:
    """x averaged round the ring by a triangle window (two box passes of 2 half + 1), with
    constants kept bit for bit (the average is taken of x - x[0])."""
    if half < 1:
        return x
    base = x[0]
    y = x - base
    for _ in range(2):
        c = np.concatenate([[0.0], np.cumsum(np.concatenate([y[-half:], y, y[:half]]))])
        y = (c[2 * half + 1:] - c[:-2 * half - 1]) / (2 * half + 1)
    return y + base


def _ramp(x: np.ndarray, lo: float, hi: float) -> np.ndarray:
    """0 up to lo, rising smoothly to 1 at hi."""
    y = np.clip((x - lo) / (hi - lo), 0.0, 1.0)
    return y * y * (3.0 - 2.0 * y)


def _fade(size: np.ndarray) -> np.ndarray:
    """1 up to FADE_FROM, falling smoothly to 0 at PASSED_TURN."""
    x = np.clip((size - FADE_FROM) / (PASSED_TURN - FADE_FROM), 0.0, 1.0)
    return 1.0 - x * x * (3.0 - 2.0 * x)


def _wrap(angle: np.ndarray) -> np.ndarray:
    """Into (-pi, pi]: pi - ((pi - angle) mod 2 pi), with numpy's float mod written as fmod
    and a shift (the same bits at a sixth of the time)."""
    rest = np.fmod(np.pi - angle, 2 * np.pi)
    rest += (rest < 0) * (2 * np.pi)
    return np.pi - rest


@record(frozen=True, eq=False)
class Interpolator:
    """Precomputed per-vector coefficients: v_t = ((1-t) A + t B) * exp(i t w).

    A, B : (M, D+1) complex; omega : (M, D+1) float; centroids complex.
    """

    A: np.ndarray
    B: np.ndarray
    omega: FloatArray
    centroid0: complex
    centroid1: complex
    global_rotation: float

    @property
    def depth(self) -> int:
        return self.A.shape[1] - 1

    @functools.cached_property
    def grouped(self) -> tuple[np.ndarray, np.ndarray, FloatArray, np.ndarray, np.ndarray]:
        """The paths with each run of consecutive levels that turn alike summed before it is
        turned (the finer levels of a path often all take the coarser turn): A, B - A and
        omega per run, flat, the first run of each path, and the first path of each block
        of about BLOCK_RUNS runs (then the path count). Frames are sums over runs, not
        levels: a 20k-vertex flower into a blob has 0.79 as many runs as vectors."""
        m, d = self.omega.shape
        first = np.ones((m, d), dtype=bool)
        first[:, 1:] = self.omega[:, 1:] != self.omega[:, :-1]
        starts = np.flatnonzero(first.ravel())
        a = np.add.reduceat(self.A.ravel(), starts)
        path_first = np.searchsorted(starts, np.arange(m) * d)
        blocks = geometry.sorted_unique(np.append(np.searchsorted(path_first, np.arange(0, len(a), BLOCK_RUNS)), m))
        return (a, np.add.reduceat(self.B.ravel(), starts) - a,
                self.omega.ravel()[starts], path_first, blocks)

    def centroid(self, t: float) -> complex:
        return (1.0 - t) * self.centroid0 + t * self.centroid1


def _put(x: FloatArray, where: np.ndarray, values: FloatArray) -> None:
    """x[where] = values[where], in place (a sparse `where` is cheap)."""
    at = np.flatnonzero(where)
    x[at] = values[at]


def _where_wrap(x: FloatArray, where: np.ndarray, shift: float) -> None:
    """x[where] = _wrap(x[where] + shift), in place."""
    at = np.flatnonzero(where)
    x[at] = _wrap(x[at] + shift)


def _mean_edge(z: np.ndarray) -> float:
    """Mean edge length of the ring z (complex), at least 1e-300."""
    return max(float(np.abs(np.diff(z, append=z[:1])).mean()), 1e-300)


def global_turn(root0: np.ndarray, root1: np.ndarray) -> float:
    """The global rotation of two sequences of root vectors (centroid to the convex level):
    the angle of sum root1 conj(root0), 0 if that vanishes."""
    cross = (root1 * np.conj(root0)).sum()
    return float(np.angle(cross)) if abs(cross) > 0 else 0.0


def make_interpolator(r0: Representation, r1: Representation, use_in_out: bool = True) -> Interpolator:
    """Coefficients for interpolating two representations of equal shape (M, D+1)."""
    v0, v1 = r0.vectors, r1.vectors
    assert v0.shape == v1.shape
    m, levels = v0.shape
    a, b = np.empty(v0.shape), np.empty(v0.shape)
    # Level-major (D+1, M) copies, as the level loop below reads them.
    trust_t, turn = np.empty((levels, m)), np.empty((levels, m))
    vague_t, flip_t, loose_t = (np.empty((levels, m), dtype=bool) for _ in range(3))

    ends = np.empty((2, m), dtype=np.complex128)  # the rings both representations sum to

    def elementwise(lo: int, hi: int) -> None:  # paths lo to hi
        rows = slice(lo, hi)
        ends[0, rows], ends[1, rows] = v0[rows].sum(axis=1), v1[rows].sum(axis=1)
        a[rows], b[rows] = np.abs(v0[rows]), np.abs(v1[rows])
        vague = (a[rows] <= r0.noise) | (b[rows] <= r1.noise)
        if use_in_out:
            in0, out0 = r0.along[rows] > r0.noise, r0.along[rows] < -r0.noise
            in1, out1 = r1.along[rows] > r1.noise, r1.along[rows] < -r1.noise
            flip = ((in0 & out1) | (out0 & in1)) & ~vague
            loose = ~((in0 & in1) | (out0 & out1)) & ~flip & ~vague
        else:
            flip = loose = np.zeros_like(vague)
        size0, size1 = a[rows] / r0.noise, b[rows] / r1.noise  # each in its own shape's scale
        ratio = np.minimum(size0, size1) / np.maximum(np.maximum(size0, size1), 1e-300)
        trust = np.ones_like(ratio)
        short = ratio < SHORT_PARTNER[1]
        trust[short] = _ramp(ratio[short], *SHORT_PARTNER)
        # Turn from v0 to v1 modulo 2 pi, unwrapped level by level below. The product in
        # this order always: numpy computes x * y(temporary) as y * x in y's memory when y is
        # large, and complex products round differently in the two orders (fused
        # multiply-adds), so parts of another size would give other bits.
        product = np.multiply(np.conj(v0[rows]), v1[rows], out=np.empty((hi - lo, levels), dtype=np.complex128))
        turn[:, rows] = np.angle(product).T
        trust_t[:, rows], vague_t[:, rows], flip_t[:, rows], loose_t[:, rows] = trust.T, vague.T, flip.T, loose.T

    piece = max(1, parallel.CHUNK // levels)  # paths
    parallel.in_parts(elementwise, m, v0.size, piece)
    global_rotation = global_turn(v0[:, 0], v1[:, 0])
    widest = (m - 1) // 2
    half = min(int(UNTRUSTED_FRAME * m), widest)
    every = max(1, m // 8192)  # a level's median length: of 8k paths or more, evenly spread
    typical = geometry.median(np.maximum(a[::every] / _mean_edge(ends[0]), b[::every] / _mean_edge(ends[1])))
    reach = np.minimum(TURN_SCALE * typical, widest).astype(int)
    # Unwrapped level by level next to the coarser turn that trusted, agreeing vectors pass
    # down (less pi where the flags differ).
    omega_t = np.empty_like(turn)
    previous = np.full(m, global_rotation)
    for k in range(levels):
        delta = _wrap(turn[k] - previous)
        # Without decided, agreeing flags a large turn is not believed: the pair takes
        # the second option, as its neighbours whose flags differ do.
        flip_t[k] |= loose_t[k] & (np.abs(delta) > PASSED_TURN)
        _where_wrap(delta, flip_t[k], -np.pi)
        own = previous + delta
        untrusted = np.flatnonzero(trust_t[k] < 1.0)
        frame = _ring_average(previous, half) if len(untrusted) or vague_t[k].any() else previous
        own[untrusted] = frame[untrusted] + trust_t[k, untrusted] * (own[untrusted] - frame[untrusted])
        _put(own, vague_t[k], frame)
        omega_t[k] = own  # averaged along the ring below, all levels side by side
        passed = previous + trust_t[k] * delta * _fade(np.abs(delta))
        _put(passed, vague_t[k] | flip_t[k], previous)
        previous = passed

    def averaged(lo: int, hi: int) -> None:  # levels lo to hi
        for k in range(lo, hi):
            omega_t[k] = _ring_average(omega_t[k], reach[k])

    parallel.in_parts(averaged, levels, v0.size)
    omega = np.empty((m, levels))
    B = np.empty(v0.shape, dtype=np.complex128)

    def coefficients(lo: int, hi: int) -> None:  # B for paths lo to hi
        rows = slice(lo, hi)
        omega[rows] = omega_t[:, rows].T
        linear = vague_t[:, rows].T | (trust_t[:, rows].T < 1.0) | (reach >= 1)  # in the turned frame: exact at t = 1 too
        back = np.empty((hi - lo, levels), dtype=np.complex128)  # exp(-i omega)
        back.real = np.cos(omega[rows])
        back.imag = -np.sin(omega[rows])
        part = v1[rows] * back
        polar = ~linear  # |v1| along v0 (or against it, for the second option)
        ar, br, flip = a[rows][polar], b[rows][polar], flip_t[:, rows].T[polar]
        part[polar] = np.where(flip, -br, br) * (v0[rows][polar] / np.where(ar > 0, ar, 1.0))
        B[rows] = part

    parallel.in_parts(coefficients, m, v0.size, piece)
    return Interpolator(v0, B, omega, r0.centroid, r1.centroid, global_rotation)
