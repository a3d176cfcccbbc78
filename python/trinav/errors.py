"""The exceptions TriNav raises, defined once.

Every error the package raises derives from :class:`TrinavError`. Bad input values derive
from :class:`InvalidInputError`, which is also a :class:`ValueError`, so ``except ValueError``
keeps working. The Rust core's errors are mapped to these classes in one place
(``rust/trinav-py/src/errors.rs``).
"""

from __future__ import annotations

__all__ = [
    "TrinavError",
    "InvalidInputError",
    "OutOfGridError",
    "OccupiedCellError",
    "NoPathError",
]


class TrinavError(Exception):
    """Base class of every error raised by TriNav."""


class InvalidInputError(TrinavError, ValueError):
    """A bad argument value: NaN or infinite, negative, wrong shape or dtype, empty."""


class OutOfGridError(InvalidInputError):
    """A world point that lies outside the occupancy grid."""


class OccupiedCellError(InvalidInputError):
    """A start or goal that falls in an occupied (inflated) cell."""


class NoPathError(TrinavError):
    """The goal cannot be reached from the start on the grid."""


class ScenarioError(InvalidInputError):
    """A malformed or infeasible scenario or scenario file; the message names the field
    (``start``, ``world.circles[3][2]``, ...) and, for a file, its path."""


__all__.append("ScenarioError")


class RunFileError(InvalidInputError):
    """A file that is not a saved run (:meth:`trinav.NavResult.save`) of the format version
    this TriNav reads, or a damaged one; the message names the file and the problem."""


__all__.append("RunFileError")
