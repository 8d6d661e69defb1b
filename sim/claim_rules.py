"""The words of the claims as numbers: thresholds with their reasons, and the comparisons.

"About the same", "much larger", "does not move" become the thresholds of :data:`THRESHOLDS`
(each with why it has its value) and the comparisons :func:`same`, :func:`larger` and
:func:`much_larger`; :mod:`sim.claims` judges the paper's claims with them.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

from .runset import Runs

if TYPE_CHECKING:
    from symbolic.robot import RobotSpec

    from .runner import SimResult

__all__ = [
    "ABOUT_SAME_RATIO", "ERROR_RESOLUTION_M", "MUCH_LARGER_RATIO", "NOTICEABLE_MOTION_M", "RECOVERY_WINDOW_S",
    "RELATION_TOL", "SETTLE_S", "THRESHOLDS", "VERDICTS", "WORKSPACE_BOUNDARY_REACH",
    "Evidence", "Finding", "Threshold", "larger", "much_larger", "same",
]

VERDICTS = ("holds", "does not hold", "not comparable")

# ----------------------------------------------------------------------------- thresholds
#: "About the same": the larger of two figures is at most this times the smaller.
ABOUT_SAME_RATIO = 1.5
#: "Much larger": at least this times the other (twice the widest ratio still called "about the same").
MUCH_LARGER_RATIO = 3.0
#: Two task errors closer than this (m) are the same whatever their ratio.
ERROR_RESOLUTION_M = 1e-4
#: A robot "moves" / its configuration "changes" when some drawn point moves more than this (m).
NOTICEABLE_MOTION_M = 1e-3
#: A fixed arm is "at its workspace boundary" when the tool is this fraction of the arm's length from its base.
WORKSPACE_BOUNDARY_REACH = 0.95
#: The largest error is "at a collision" when it comes at most this long (s) after a contact began or ended.
RECOVERY_WINDOW_S = 1.0
#: A relation "explains" a measured quantity when its median relative discrepancy is at most this.
RELATION_TOL = 0.1
#: Transients of the Section 4 hold scenarios are over this long (s) after the reference or force settles.
SETTLE_S = 2.0


@dataclass(frozen=True)
class Threshold:
    """A named number that turns a comparison word of the paper into a test, and why it has its value."""

    name: str
    value: float
    unit: str
    why: str


THRESHOLDS: tuple[Threshold, ...] = (
    Threshold("ABOUT_SAME_RATIO", ABOUT_SAME_RATIO, "",
              "the paper calls AIAEs of 6.9, 8.0 and 8.6 mm against 7.5 mm (ratio up to 1.25) 'approximately the same'; "
              "1.5 leaves room for the Section 4 gains, which the paper does not give and we had to choose"),
    Threshold("MUCH_LARGER_RATIO", MUCH_LARGER_RATIO, "",
              "twice the widest ratio still counted as 'about the same' (1.5), so no figure is both"),
    Threshold("ERROR_RESOLUTION_M", ERROR_RESOLUTION_M, "m",
              "the paper reports task errors to 0.1 mm (AIAE 7.5, 8.5, 6.9 mm): closer errors cannot be told apart at its "
              "precision; applies to 'about the same' and to 'larger' alike"),
    Threshold("NOTICEABLE_MOTION_M", NOTICEABLE_MOTION_M, "m",
              "1 mm is the order of a mobile platform's positioning repeatability and 0.1 % of the ~1.3 m robot the top views "
              "draw (a line there is ~0.5 % wide); it is also > 1000x the platform servo's static give under 10 N "
              "(F/k_i ~ 0.7 um at 100 Hz), so motion above it was commanded, not yielded"),
    Threshold("WORKSPACE_BOUNDARY_REACH", WORKSPACE_BOUNDARY_REACH, "",
              "the planar arm's Jacobian loses rank at full reach (1.0); within 5 % of it the smallest singular value of J_t "
              "has collapsed for any even bend"),
    Threshold("RECOVERY_WINDOW_S", RECOVERY_WINDOW_S, "s",
              "the paper's manipulator moved away from the obstacle 0.8 s after the collision (Section 5.5), rounded up"),
    Threshold("RELATION_TOL", RELATION_TOL, "",
              "Eq. 19's frozen-configuration prediction is itself ~5 % off at 0.5 N (see the analysis), so a relation that "
              "explains a force to 10 % is as good as the linear theory gets"),
    Threshold("SETTLE_S", SETTLE_S, "s",
              "the slowest task-error pole of s^2 + 160 s + 1000 is 6.5 1/s: 2 s after a step is 13 time constants"),
)


def _ratio(a: float, b: float) -> float:
    lo, hi = sorted((abs(a), abs(b)))
    return float("inf") if lo == 0 else hi / lo


def same(a: float, b: float, resolution: float = 0.0) -> bool:
    """Two figures are about the same: within ``resolution`` of each other or within ABOUT_SAME_RATIO."""
    return abs(a - b) <= resolution or _ratio(a, b) <= ABOUT_SAME_RATIO


def larger(a: float, b: float, resolution: float = 0.0) -> bool:
    """``a`` is larger than ``b`` and not about the same."""
    return a > b and not same(a, b, resolution)


def much_larger(a: float, b: float, resolution: float = 0.0) -> bool:
    """``a`` is at least MUCH_LARGER_RATIO times ``b`` and more than ``resolution`` above it."""
    return a - b > resolution and (b <= 0 or a >= MUCH_LARGER_RATIO * b)


# ----------------------------------------------------------------------------- records
@dataclass
class Finding:
    """What a claim's function found: figures (name with unit → value), holds (None: not comparable), why."""

    figures: dict[str, Any]
    holds: bool | None
    reason: str


@dataclass
class Evidence:
    """The runs a claim is judged on, the robot, and its model (for figures the theory gives)."""

    runs: Runs
    spec: "RobotSpec"
    model: Any
    quick: bool = False
    cache: dict[str, Any] = field(default_factory=dict)

    def __getitem__(self, key: str) -> "SimResult":
        return self.runs[key]  # type: ignore[return-value]
