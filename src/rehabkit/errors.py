"""The exception hierarchy of rehabkit.

Every error names the quantity, its value and the limit it broke, so that the
message alone tells a user what to change. The command line prints the message
on one line and exits with status 2.
"""

from __future__ import annotations

__all__ = [
    "RehabkitError",
    "InvalidParameterError",
    "UnreachablePoseError",
    "SingularConfigurationError",
    "LimitExceededError",
    "ConvergenceError",
]


class RehabkitError(Exception):
    """Base class of every error rehabkit raises on purpose."""


class InvalidParameterError(RehabkitError, ValueError):
    """A parameter is NaN, infinite, out of its domain or inconsistent."""


class UnreachablePoseError(RehabkitError, ValueError):
    """A pose cannot be assembled (for example a negative radicand in the IK)."""


class SingularConfigurationError(RehabkitError, ArithmeticError):
    """A computation needs a matrix that is singular at this configuration."""


class LimitExceededError(RehabkitError, ValueError):
    """A quantity is beyond a configured limit (range of motion, travel, ...)."""


class ConvergenceError(RehabkitError, RuntimeError):
    """An iterative solver did not reach its tolerance."""
