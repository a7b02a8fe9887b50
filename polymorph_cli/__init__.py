"""polymorph: morph one simple polygon into another (Goldstein & Gotsman 1995)."""

from typing import TYPE_CHECKING, Any

from .errors import (
    ConvergenceError,
    CorrespondenceError,
    InputError,
    PolygonError,
    PolymorphError,
)
from .types import MorphParams

__version__ = "0.1.0"

if TYPE_CHECKING:
    from .core.pipeline import Prepared, morph, prepare


def __getattr__(name: str) -> Any:
    # The core is loaded on first use, so `polymorph --help` and the cache commands start
    # without it.
    if name in ("Prepared", "morph", "prepare"):
        from .core import pipeline

        return getattr(pipeline, name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")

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
