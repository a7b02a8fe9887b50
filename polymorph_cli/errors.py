"""One exception hierarchy for the whole package.

The core raises these; the CLI maps them to one-line messages and exit codes.
"""


class PolymorphError(Exception):
    """Base class of every error polymorph raises on purpose."""


class InputError(PolymorphError):
    """A polygon, file or option value that cannot be used."""


class PolygonError(InputError):
    """A polygon that is not a usable simple polygon."""


class CorrespondenceError(InputError):
    """Correspondence pairs that are out of range, repeated or crossing."""


class ConvergenceError(PolymorphError):
    """Polygon evolution did not reach a convex polygon within its step budget."""
