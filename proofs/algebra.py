"""The exact algebra of the proofs, in one import: generic matrices and robots at rational states."""

from .exact import (
    RationalState,
    RobotAt,
    cis,
    det,
    inv,
    is_positive_definite,
    largest_eigenvalue,
    robot_at,
    standard_states,
    to_exact,
)
from .generic import Generic, RatMatrix

__all__ = [
    "Generic",
    "RatMatrix",
    "RationalState",
    "RobotAt",
    "cis",
    "det",
    "inv",
    "is_positive_definite",
    "largest_eigenvalue",
    "robot_at",
    "standard_states",
    "to_exact",
]
