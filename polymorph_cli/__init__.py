"""polymorph: morph one simple polygon into another (Goldstein & Gotsman 1995)."""

from .core.pipeline import Prepared, morph, prepare
from .errors import (
    ConvergenceError,
    CorrespondenceError,
    InputError,
    PolygonError,
    PolymorphError,
)
from .types import MorphParams

__version__ = "0.1.0"

__all__ = [
    "ConvergenceError",
    "CorrespondenceError",
    "InputError",
    "MorphParams",
    "PolygonError",
    "PolymorphError",
    "Prepared",
    "morph",
    "prepare",
    "__version__",
]
