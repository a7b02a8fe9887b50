"""Frozen parameter objects and array aliases; validation only."""

from __future__ import annotations

import json
from typing import Literal

import numpy as np
import numpy.typing as npt

from .errors import InputError
from .records import asdict, record

FloatArray = npt.NDArray[np.float64]
IntArray = npt.NDArray[np.int64]
BoolArray = npt.NDArray[np.bool_]

SCHEMES = ("implicit", "explicit")
Scheme = Literal["implicit", "explicit"]
METHODS = ("gg", "gg-plain", "linear", "intrinsic")
Method = Literal["gg", "gg-plain", "linear", "intrinsic"]
AREAS = ("free", "linear")
Area = Literal["free", "linear"]
COMPLETIONS = ("insert", "closest")
Completion = Literal["insert", "closest"]
ALIGNMENTS = ("features", "arc")
Alignment = Literal["features", "arc"]
PARTS = ("apart", "overlap")
Parts = Literal["apart", "overlap"]

#: The most frames one morph makes, whatever the memory: more is never a sensible animation.
MAX_FRAMES = 100_000

#: Bumped whenever a change alters representations, so caches keyed on it go stale.
ALGORITHM_VERSION = 2


@record(frozen=True, kw_only=True)
class MorphParams:
    """Every parameter that changes a morph.

    method:
        ``"gg"``: the paper's multiresolution morph with the `area` and `untangle`
        corrections; ``"gg-plain"``: the paper's morph as printed (both corrections off
        whatever they say); ``"linear"``: vertex interpolation and ``"intrinsic"``:
        Sederberg et al. 1993, both on the same full correspondence.
    scheme:
        ``"implicit"`` (default): semi-implicit curvature flow with time steps growing
        geometrically from the finest scale. ``"explicit"``: the paper's explicit scheme,
        vertices moved by ``a * k`` along the bisector normal with a stable step and
        collapsing vertices merged.
    max_levels:
        Upper bound on the stored levels of one representation (the paper's depth).
    first_step:
        First time step in units of the squared mean edge length.
    step_growth:
        Ratio between consecutive implicit time steps (>= 1; 1 keeps the first step).
    max_steps:
        Evolution step budget before giving up with ConvergenceError.
    merge_distance:
        Vertices closer than this many mean edge lengths are merged during evolution;
        None: 1e-3 for the implicit scheme, 0.2 for the explicit one (whose stable step
        shrinks with the shortest edge, so it stalls unless collapsing vertices merge early).
    completion:
        ``"insert"`` (default): no vertex is duplicated; a vertex without a partner is matched
        to a point inserted on the other polygon's edge. ``"closest"``: the paper's
        closest-vertex rule, duplicating vertices (always used by ``gg-plain``).
    align:
        ``"features"`` (default): between the given (or automatic) pairs, the corners of
        both outlines are matched by least cost (see core.correspondence.align), then the
        rest by arc length; ``"arc"``: by arc length alone, as the paper (always used by
        ``gg-plain``, and for shapes the start choice finds similar).
    use_in_out:
        The paper's in/out heuristic; off interpolates every vector pair by rotation.
    area:
        ``"free"``: areas as the method gives them; ``"linear"``: every frame scaled about
        its centroid so its area is the linear interpolation of the end areas (a repaired
        frame no larger than its raw frame so scaled, or either end: see core.schedule).
    untangle:
        Repair folds locally, by an amount continuous in t and zero at both ends (see
        core.repair).
    parts:
        Shapes of several parts: ``"apart"`` (default): every frame is a valid
        MultiPolygon, so parts that the morph moves across each other are repaired apart
        (they can shrink to blobs); ``"overlap"``: parts may overlap on their way, each part
        with its holes staying valid, and a frame is drawn as their union.
    """

    method: Method = "gg"
    scheme: Scheme = "implicit"
    max_levels: int = 32
    first_step: float = 0.25
    step_growth: float = 1.25
    max_steps: int = 20000
    merge_distance: float | None = None
    completion: Completion = "insert"
    align: Alignment = "features"
    use_in_out: bool = True
    area: Area = "linear"
    untangle: bool = True
    parts: Parts = "apart"

    def __post_init__(self) -> None:
        # Numbers as plain Python numbers (numpy's would not go into the cache key's JSON);
        # no bool where a number is meant, no string for a number or a flag.
        for name, kind in (("max_levels", int), ("max_steps", int), ("first_step", float), ("step_growth", float),
                           ("merge_distance", float), ("use_in_out", bool), ("untangle", bool)):
            value = getattr(self, name)
            if value is None and name == "merge_distance":
                continue
            if kind is bool:
                ok = isinstance(value, (bool, np.bool_))
            elif kind is int:
                ok = isinstance(value, (int, np.integer)) and not isinstance(value, (bool, np.bool_))
            else:
                ok = isinstance(value, (int, float, np.integer, np.floating)) and not isinstance(value, (bool, np.bool_))
            if not ok:
                raise InputError(f"{name} must be {'True or False' if kind is bool else 'a number'}, got {value!r}")
            object.__setattr__(self, name, kind(value))
        if self.method not in METHODS:
            raise InputError(f"unknown method {self.method!r}; choose one of {', '.join(METHODS)}")
        if self.area not in AREAS:
            raise InputError(f"unknown area schedule {self.area!r}; choose one of {', '.join(AREAS)}")
        if self.completion not in COMPLETIONS:
            raise InputError(f"unknown completion {self.completion!r}; choose one of {', '.join(COMPLETIONS)}")
        if self.align not in ALIGNMENTS:
            raise InputError(f"unknown alignment {self.align!r}; choose one of {', '.join(ALIGNMENTS)}")
        if self.parts not in PARTS:
            raise InputError(f"unknown parts rule {self.parts!r}; choose one of {', '.join(PARTS)}")
        if self.scheme not in SCHEMES:
            raise InputError(f"unknown scheme {self.scheme!r}; choose one of {', '.join(SCHEMES)}")
        if not (isinstance(self.max_levels, int) and self.max_levels >= 1):
            raise InputError(f"max_levels must be an integer >= 1, got {self.max_levels!r}")
        if not (self.first_step > 0 and np.isfinite(self.first_step)):
            raise InputError(f"first_step must be positive, got {self.first_step!r}")
        if not (self.step_growth >= 1 and np.isfinite(self.step_growth)):
            raise InputError(f"step_growth must be >= 1, got {self.step_growth!r}")
        if self.merge_distance is not None and not (0 <= self.merge_distance < 1):
            raise InputError(f"merge_distance must be in [0, 1), got {self.merge_distance!r}")
        if not (isinstance(self.max_steps, int) and self.max_steps >= 1):
            raise InputError(f"max_steps must be an integer >= 1, got {self.max_steps!r}")

    @property
    def merge_below(self) -> float:
        if self.merge_distance is not None:
            return self.merge_distance
        return 1e-3 if self.scheme == "implicit" else 0.2

    @property
    def completion_used(self) -> str:
        return "closest" if self.method == "gg-plain" else self.completion

    @property
    def align_used(self) -> str:
        return "arc" if self.method == "gg-plain" else self.align

    @property
    def corrections(self) -> tuple[str, bool]:
        """(area schedule, untangle) actually applied: none for the plain method."""
        if self.method == "gg-plain":
            return "free", False
        return self.area, self.untangle

    def as_dict(self) -> dict[str, object]:
        return asdict(self)

    def cache_key(self) -> str:
        """Hash of every field and the algorithm version."""
        import hashlib  # here: loading OpenSSL costs ~5 ms, and --help needs no hash

        blob = json.dumps({"v": ALGORITHM_VERSION, **self.as_dict()}, sort_keys=True)
        return hashlib.sha256(blob.encode()).hexdigest()[:16]

    def representation_key(self) -> str:
        """Hash of the fields that change a polygon's representation (stage 2) and the
        algorithm version: what a cached representation is keyed on."""
        import hashlib

        fields = ("scheme", "max_levels", "first_step", "step_growth", "max_steps")
        blob = json.dumps({"v": ALGORITHM_VERSION, "merge": self.merge_below,
                           **{k: getattr(self, k) for k in fields}}, sort_keys=True)
        return hashlib.sha256(blob.encode()).hexdigest()[:16]
