"""Mathematics with no mechanism in it: screws, rotations, polynomials."""

from rehabkit.core import polynomials, rotations, screws

__all__ = ["polynomials", "rotations", "screws"]
