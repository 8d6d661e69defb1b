"""Robot files and the symbolic model: SymPy closed forms and CasADi graphs from one chain.

The errors are imported at once (they are light); the rest on first use, so that the command
line starts without SymPy and CasADi.
"""

from .errors import (
    CacheEntryError,
    CacheError,
    CombinedControlError,
    CompilerError,
    DescriptionError,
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

from typing import TYPE_CHECKING

from .lazy import lazy_exports

if TYPE_CHECKING:  # the names below are imported on first use (SymPy and CasADi take seconds)
    from .model import SymbolicModel, closed_form, derive
    from .robot import MAX_LINKS, Link, Platform, RobotSpec, load_robot, robot_from_dict, shipped_robots
    from .spatial.spec import SpatialSpec

_LAZY = {
    **dict.fromkeys(("SymbolicModel", "closed_form", "derive"), "symbolic.model"),
    "SpatialSpec": "symbolic.spatial.spec",
    **dict.fromkeys(
        ("MAX_LINKS", "Link", "Platform", "RobotSpec", "load_robot", "robot_from_dict", "shipped_robots"), "symbolic.robot"
    ),
}

__all__ = [
    "CacheEntryError",
    "CacheError",
    "UntrustedCacheError",
    "CombinedControlError",
    "CompilerError",
    "DescriptionError",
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
    "SpatialSpec",
    "StateError",
    "SymbolicModel",
    "WeightError",
    "closed_form",
    "derive",
    "load_robot",
    "robot_from_dict",
    "shipped_robots",
]


__getattr__, __dir__ = lazy_exports("symbolic", _LAZY, globals())
