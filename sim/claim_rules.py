"""The words of the claims as numbers: thresholds with their reasons, and the comparisons.

"About the same", "much larger", "does not move" become the thresholds of :data:`THRESHOLDS`
(each with why it has its value) and the comparisons :func:`same`, :func:`larger` and
:func:`much_larger`; :mod:`sim.claims` judges the paper's claims with them.

Every comparison a judgement makes through :class:`Evidence` (``ev.same``, ``ev.larger``,
``ev.much_larger``, ``ev.below``, ``ev.at_least``) is kept as a :class:`Comparison`: the figure,
the threshold it was held against and the threshold value at which it would come out the other
way. A claim's **margin** is its decisive comparison (:func:`decisive`): for a claim that holds,
the one nearest to flipping; for one that does not, the failing one nearest to passing.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

from .runset import Runs

if TYPE_CHECKING:
    from symbolic.robot import RobotSpec

    from .runner import SimResult

__all__ = [
    "ABOUT_SAME_RATIO", "ERROR_RESOLUTION_M", "MUCH_LARGER_RATIO", "NOTICEABLE_MOTION_M", "RECOVERY_WINDOW_S",
    "RELATION_TOL", "SETTLE_S", "THRESHOLDS", "VERDICTS", "WORKSPACE_BOUNDARY_REACH",
    "Comparison", "Evidence", "Finding", "Threshold", "decisive", "larger", "much_larger", "same",
]

VERDICTS = ("holds", "does not hold", "not comparable")

# ----------------------------------------------------------------------------- thresholds
#: "About the same": the larger of two figures is at most this times the smaller (the paper's widest, Section 5.5).
ABOUT_SAME_RATIO = 1.25
#: "Much larger": at least this times the other (our choice: the paper gives no number).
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
              "the paper's own widest 'approximately the same' (Section 5.5): the AIAEs among obstacles, 6.9, 8.0 and "
              "8.6 mm, are 'approximately same as in undisturbed case' (7.5 mm), so 8.6/6.9 = 1.246 is still the same; "
              "taken as the paper gives it, with no room added for the gains we had to choose (each claim's margin shows "
              "the ratio at which it would flip)"),
    Threshold("MUCH_LARGER_RATIO", MUCH_LARGER_RATIO, "",
              "the paper gives no number for 'much larger/higher'; 3 is our choice, more than twice the widest 'about the "
              "same' ratio (1.25), so no figure is both; each claim's margin shows the ratio at which it would flip"),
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


@dataclass(frozen=True)
class Comparison:
    """One threshold test a verdict rests on.

    Attributes:
        what: the figure, in words ("combined/torque AIAE").
        threshold: the threshold's name (:data:`THRESHOLDS`), or ``"0"`` for an ordering a > b.
        value: the threshold's value.
        figure: the figure held against it, in the threshold's unit: the threshold value at which
            this test would come out the other way (``flips_at``).
        needs: ``"at most"`` or ``"above"`` / ``"at least"``: which side of the threshold the claim needs.
        passed: the figure lies on that side.
        unit: the threshold's unit.
    """

    what: str
    threshold: str
    value: float
    figure: float
    needs: str
    passed: bool
    unit: str = ""

    @property
    def factor(self) -> float:
        """figure / threshold value (1: on the threshold); inf for a zero threshold."""
        return self.figure / self.value if self.value else math.inf

    def _distance(self) -> float:
        if self.value == 0 or not (math.isfinite(self.figure) and self.figure > 0 and self.value > 0):
            return math.inf if self.figure != self.value else 0.0
        return abs(math.log(self.figure / self.value))

    def text(self) -> str:
        """``"flips at ABOUT_SAME_RATIO = 1.32 (threshold 1.25; ratio of combined and torque AIAE)"``; lengths in mm."""
        scale, unit = (1e3, " mm") if self.unit == "m" else (1.0, f" {self.unit}" if self.unit else "")
        if self.threshold == "0":
            return f"{self.what} = {scale * self.figure:.3g}{unit}: flips at 0"
        return (f"flips at {self.threshold} = {scale * self.figure:.3g}{unit} "
                f"(threshold {scale * self.value:.3g}{unit}; {self.what})")

    def to_json(self) -> dict[str, Any]:
        return {"what": self.what, "threshold": self.threshold, "value": self.value, "flips_at": self.figure,
                "factor": self.factor if math.isfinite(self.factor) else None, "needs": self.needs, "passed": self.passed,
                "unit": self.unit}


def decisive(comparisons: list[Comparison], holds: bool | None) -> Comparison | None:
    """The comparison a verdict turns on: nearest to flipping (holds) or, of the failed ones, nearest to passing.

    A claim judged ``not comparable`` after a test (a difference within the noise) is turned by
    the test that failed, as one that does not hold.
    """
    pool = [c for c in comparisons if c.passed == bool(holds)]
    return min(pool, key=Comparison._distance) if pool else None


# ----------------------------------------------------------------------------- records
@dataclass
class Finding:
    """What a claim's function found: figures (name with unit → value), holds (None: not comparable), why."""

    figures: dict[str, Any]
    holds: bool | None
    reason: str


@dataclass
class Evidence:
    """The runs a claim is judged on, the robot, its model, and the comparisons the judgement made.

    The comparison methods return what :func:`same`, :func:`larger`, :func:`much_larger` and
    the plain threshold tests return, and keep a :class:`Comparison` of each in
    ``comparisons`` (:func:`sim.claims.evaluate` empties it before each claim).
    """

    runs: Runs
    spec: "RobotSpec"
    model: Any
    quick: bool = False
    cache: dict[str, Any] = field(default_factory=dict)
    comparisons: list[Comparison] = field(default_factory=list)

    def __getitem__(self, key: str) -> "SimResult":
        return self.runs[key]  # type: ignore[return-value]

    def _keep(self, c: Comparison) -> bool:
        self.comparisons.append(c)
        return c.passed

    def _alike(self, what: str, a: float, b: float, resolution: float, claim_needs_same: bool) -> bool:
        is_same = same(a, b, resolution)
        passed = is_same if claim_needs_same else not is_same
        needs = "at most" if claim_needs_same else "above"
        diff, ratio = abs(a - b), _ratio(a, b)
        if diff <= resolution:
            # Decided by the resolution: the ratio does not matter until the resolution drops below |a − b|.
            return self._keep(Comparison(f"|difference| of {what}", "ERROR_RESOLUTION_M", resolution, diff, needs,
                                         passed, "m"))
        return self._keep(Comparison(f"ratio of {what}", "ABOUT_SAME_RATIO", ABOUT_SAME_RATIO, ratio, needs, passed))

    def same(self, what: str, a: float, b: float, resolution: float = 0.0) -> bool:
        """:func:`same`, kept."""
        return self._alike(what, a, b, resolution, True)

    def larger(self, what: str, a: float, b: float, resolution: float = 0.0) -> bool:
        """:func:`larger`, kept (an ``a`` not above ``b`` is kept as the ordering that failed)."""
        if not a > b:
            return self._keep(Comparison(f"{what}: first minus second", "0", 0.0, a - b, "above", False))
        return self._alike(what, a, b, resolution, False)

    def much_larger(self, what: str, a: float, b: float, resolution: float = 0.0) -> bool:
        """:func:`much_larger`, kept."""
        ok = much_larger(a, b, resolution)
        if not a - b > resolution:
            return self._keep(Comparison(f"difference of {what}", "ERROR_RESOLUTION_M", resolution, a - b, "above", ok, "m"))
        ratio = math.inf if b <= 0 else a / b
        return self._keep(Comparison(f"ratio of {what}", "MUCH_LARGER_RATIO", MUCH_LARGER_RATIO, ratio, "at least", ok))

    def below(self, what: str, figure: float, threshold: str, value: float, unit: str = "", strict: bool = True) -> bool:
        """``figure < value`` (``<=`` unless ``strict``), kept against the named threshold."""
        ok = figure < value if strict else figure <= value
        return self._keep(Comparison(what, threshold, value, figure, "at most", ok, unit))

    def at_least(self, what: str, figure: float, threshold: str, value: float, unit: str = "", strict: bool = False) -> bool:
        """``figure >= value`` (``>`` if ``strict``), kept against the named threshold."""
        ok = figure > value if strict else figure >= value
        return self._keep(Comparison(what, threshold, value, figure, "above" if strict else "at least", ok, unit))
