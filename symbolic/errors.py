"""The toolkit's exceptions: one root, each subclass also the matching builtin.

Callers may catch :class:`CombinedControlError` for everything the toolkit raises on
purpose, or the builtin (``ValueError``, ``RuntimeError``, ...) they already handle.
"""

from __future__ import annotations

__all__ = [
    "CombinedControlError",
    "RobotFileError",
    "DescriptionError",
    "StateError",
    "GeneratedCodeMismatchError",
    "CompilerError",
    "WeightError",
    "SingularityError",
    "GainError",
    "ScenarioError",
    "DivergenceError",
    "CacheError",
    "UntrustedCacheError",
    "CacheEntryError",
    "OutputPathError",
    "SweepError",
]


class CombinedControlError(Exception):
    """Root of every error the toolkit raises on purpose."""


class RobotFileError(CombinedControlError, ValueError):
    """A robot file is missing, malformed, or breaks a rule of the robot-file contract."""


class DescriptionError(RobotFileError):
    """A robot file's URDF or MJCF description is malformed, or uses what the model does not cover.

    Raised for malformed XML, a name that is not in the file (the message lists those that are),
    a joint type that is not modelled, a closed chain on the tool's path, a missing mesh that an
    inertia depends on, an unresolvable ``package://`` URI. A :class:`RobotFileError`, so callers
    and the command line (exit code 2) treat it as any other bad robot file.
    """


class StateError(CombinedControlError, ValueError):
    """A state (q, dq, ...) passed to a model function has the wrong shape, type or values."""


class GeneratedCodeMismatchError(CombinedControlError, RuntimeError):
    """Generated code does not belong to the robot file it is being loaded for."""


class CompilerError(CombinedControlError, RuntimeError):
    """The C compiler is missing or failed on generated code."""


class WeightError(CombinedControlError, ValueError):
    """A generalized-inverse weight is not of the required shape or definiteness."""


class SingularityError(CombinedControlError, ArithmeticError):
    """The task Jacobian is (nearly) rank deficient under the chosen weight.

    Attributes:
        condition_number: the condition number of J W⁻¹ Jᵀ that triggered the error.
    """

    def __init__(self, message: str, condition_number: float) -> None:
        super().__init__(message)
        self.condition_number = condition_number


class GainError(CombinedControlError, ValueError):
    """A controller gain is negative, of the wrong shape, or outside a stability bound."""


class ScenarioError(CombinedControlError, ValueError):
    """An unknown scenario or controller name, or an option out of its range."""


class DivergenceError(CombinedControlError, RuntimeError):
    """A simulation diverged (NaN, simulator warning, or time that stopped advancing)."""


class CacheError(CombinedControlError, OSError):
    """The generated-code cache cannot be used: not creatable, not writable, a file in the way."""


class UntrustedCacheError(CacheError, PermissionError):
    """The cache folder is another user's, writable by group or others, or a symlink: never used."""


class CacheEntryError(CacheError):
    """A cache entry failed a check (owner, mode, symlink, digest, shape); it is discarded and rebuilt."""


class OutputPathError(CombinedControlError, OSError):
    """An output path a command cannot write: a file in the way, a missing or read-only folder."""


class SweepError(CombinedControlError, ValueError):
    """A sweep's dimensions, values or table are not usable (checked before any run)."""
