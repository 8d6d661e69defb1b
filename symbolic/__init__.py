"""Robot files and the symbolic model: SymPy closed forms and CasADi graphs from one chain."""

from .errors import (
    CacheEntryError,
    CacheError,
    CombinedControlError,
    CompilerError,
    DivergenceError,
    GainError,
    GeneratedCodeMismatchError,
    RobotFileError,
    ScenarioError,
    SingularityError,
    StateError,
    UntrustedCacheError,
    WeightError,
)
from .model import SymbolicModel, closed_form, derive
from .robot import MAX_LINKS, Link, Platform, RobotSpec, load_robot, robot_from_dict, shipped_robots

__all__ = [
    "CacheEntryError",
    "CacheError",
    "UntrustedCacheError",
    "CombinedControlError",
    "CompilerError",
    "DivergenceError",
    "GainError",
    "GeneratedCodeMismatchError",
    "Link",
    "MAX_LINKS",
    "Platform",
    "RobotFileError",
    "RobotSpec",
    "ScenarioError",
    "SingularityError",
    "StateError",
    "SymbolicModel",
    "WeightError",
    "closed_form",
    "derive",
    "load_robot",
    "robot_from_dict",
    "shipped_robots",
]
