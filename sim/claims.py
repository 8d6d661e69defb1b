"""The paper's claims as data, and the one evaluator that judges them against the simulation.

A :class:`Claim` is a record: an id, the paper's section and words, the runs it needs, the
function from those runs to our figures and a verdict (:mod:`sim.claim_judges`), and the
thresholds it uses. :func:`evaluate` is the only judge: it refuses (``not comparable``) a claim
whose runs are missing, failed or stopped early unless the claim is about exactly that, and
otherwise calls the claim's function. Nothing here knows a verdict in advance: each is
computed from the runs.

The words "about the same", "much larger", "does not move" are the numbers of
:data:`THRESHOLDS` (:mod:`sim.claim_rules`, re-exported here), each with its reason; the report
prints them beside the table.
"""

from __future__ import annotations

import math
import traceback
from dataclasses import dataclass, field
from typing import Any, Callable

from . import claim_judges as J
from .claim_rules import (ABOUT_SAME_RATIO, ERROR_RESOLUTION_M, MUCH_LARGER_RATIO, NOTICEABLE_MOTION_M, RECOVERY_WINDOW_S,
                          RELATION_TOL, SETTLE_S, THRESHOLDS, VERDICTS, WORKSPACE_BOUNDARY_REACH, Comparison, Evidence,
                          Finding, Threshold, decisive, larger, much_larger, same)
from .runset import RunFailure, RunSpec, Runs

__all__ = [
    "ABOUT_SAME_RATIO", "CLAIMS", "ERROR_RESOLUTION_M", "EXTRA_RUNS", "MUCH_LARGER_RATIO", "NOTICEABLE_MOTION_M",
    "RECOVERY_WINDOW_S", "RELATION_TOL", "SETTLE_S", "THRESHOLDS", "VERDICTS", "WORKSPACE_BOUNDARY_REACH",
    "Claim", "ClaimResult", "Comparison", "Evidence", "Finding", "Threshold", "evaluate", "larger", "much_larger",
    "paper_runs", "same",
]


@dataclass(frozen=True)
class Claim:
    """One claim of the paper.

    Attributes:
        id: a stable name, ``<scenario>/<what>``.
        section: the paper's section.
        paper: the paper's words (quoted or closely paraphrased).
        needs: the run keys it is judged on (``"<scenario>/<controller>"``, or an extra run of :data:`EXTRA_RUNS`).
        judge: Evidence → Finding.
        thresholds: the names of the thresholds the judgement uses.
        may_stop: runs allowed to stop early or diverge (the claim is about that).
    """

    id: str
    section: str
    paper: str
    needs: tuple[str, ...]
    judge: Callable[["Evidence"], Finding]
    thresholds: tuple[str, ...] = ()
    may_stop: tuple[str, ...] = ()


@dataclass
class ClaimResult:
    """A judged claim, as ``claims.json`` and the report hold it.

    ``comparisons`` are every threshold test the judgement made (:class:`Comparison`);
    ``margin`` says in words at which threshold value the verdict would flip, from the decisive
    one (:func:`sim.claim_rules.decisive`); ``threshold``, ``threshold_value``, ``flips_at`` and
    ``factor`` (flips_at / threshold value) are its numbers (None when not comparable).
    """

    id: str
    section: str
    paper: str
    verdict: str
    reason: str
    figures: dict[str, Any]
    runs: list[str]
    thresholds: list[str]
    error: str | None = None
    comparisons: list[Comparison] = field(default_factory=list)
    decisive: Comparison | None = None

    @property
    def margin(self) -> str:
        """The verdict's margin in words: ``"flips at ABOUT_SAME_RATIO = 1.32 (threshold 1.25; ...)"``."""
        if self.decisive is None:
            return "none: no verdict to flip" if self.verdict == VERDICTS[2] else "no threshold decides it"
        failing = sum(not c.passed for c in self.comparisons)
        more = f"; {failing - 1} more test(s) fail too" if self.verdict == VERDICTS[1] and failing > 1 else ""
        return self.decisive.text() + more

    def to_json(self) -> dict[str, Any]:
        out = {k: getattr(self, k) for k in ("id", "section", "paper", "verdict", "reason", "figures", "runs", "thresholds", "error")}
        d = self.decisive
        out.update({
            "margin": self.margin,
            "threshold": None if d is None else d.threshold,
            "threshold_value": None if d is None else d.value,
            "flips_at": None if d is None else d.figure,
            "factor": None if d is None or not math.isfinite(d.factor) else d.factor,
            "comparisons": [c.to_json() for c in self.comparisons],
        })
        return out


#: Runs some claims need beyond the paper's own comparisons.
EXTRA_RUNS: dict[str, RunSpec] = {
    # The counterfactual of "the platform moves to cut the task error": the same force with the platform held.
    "segment-force/fixed": RunSpec.make("segment-force/fixed", "segment-force", "fixed", cost=25.0),
    # Section 3.2.2: combined control with the weight of Eq. 21, claimed dynamically consistent.
    "wall/combined/selection": RunSpec.make("wall/combined/selection", "wall", "combined", cost=2.0, weight="selection"),
    # The small circle's numerical noise floor: both controllers again at half the physics step.
    "small-circle/fixed/fine": RunSpec.make("small-circle/fixed/fine", "small-circle", "fixed", cost=30.0, substeps=2),
    "small-circle/combined/fine": RunSpec.make("small-circle/combined/fine", "small-circle", "combined", cost=6.0,
                                               substeps=2),
}


# ----------------------------------------------------------------------------- the claims
CLAIMS: tuple[Claim, ...] = (
    Claim("slow-circle/errors-alike", "4.2", "For slower motion the tracking errors are approximately the same",
        J.runs_of("slow-circle"), J.slow_circle_same, ("ABOUT_SAME_RATIO", "ERROR_RESOLUTION_M")),
    Claim("fast-circle/velocity-much-worse", "4.2", "the tracking error of the velocity controller is much higher than in the case of other two controllers",
        J.runs_of("fast-circle"), J.fast_circle_velocity, ("MUCH_LARGER_RATIO", "ERROR_RESOLUTION_M")),
    Claim("fast-circle/torque-like-combined", "4.2", "When considering the trajectory tracking the combined control is comparable to the torque control",
        J.runs_of("fast-circle", ("torque", "combined")), J.fast_circle_torque_combined, ("ABOUT_SAME_RATIO", "ERROR_RESOLUTION_M")),
    Claim("wall/velocity-stiff", "4.3", "The velocity controlled system is usually very stiff ... The error is small, and consequently the force of the contact is large",
        J.runs_of("wall"), J.wall_velocity_stiff, ("MUCH_LARGER_RATIO", "ABOUT_SAME_RATIO", "ERROR_RESOLUTION_M")),
    Claim("wall/torque-combined-compliant", "4.3", "The external force is significantly lower than with the velocity controller ... In the case of combined control the response of the system is similar as in the case of the torque controller",
        J.runs_of("wall"), J.wall_compliant, ("MUCH_LARGER_RATIO", "ABOUT_SAME_RATIO", "ERROR_RESOLUTION_M")),
    Claim("wall/inertia-weight-self-motion-small", "4.3", "the dynamic consistency is not feasible ... However, using the inertia matrix as a weight ... The self motion is very low ... and is noticeable after longer time",
        J.runs_of("wall", ("torque", "combined")), J.wall_self_motion, ("SETTLE_S", "NOTICEABLE_MOTION_M", "ERROR_RESOLUTION_M")),
    Claim("wall/selection-weight-consistent", "3.2.2", "using the weight (21) the external force F0 does not produce any null space accelerations ... the system is dynamically consistent",
        ("wall/combined/selection", "wall/torque", "wall/combined"), J.selection_consistent, ("SETTLE_S", "ERROR_RESOLUTION_M", "MUCH_LARGER_RATIO")),
    Claim("segment-force/velocity-unchanged", "4.4.1", "In the case of velocity controlled system the external force did not cause any noticeable configuration changes",
        ("segment-force/velocity",), J.segment_velocity, ("NOTICEABLE_MOTION_M",)),
    Claim("segment-force/combined-arm-gives-platform-moves", "4.4.1", "the external force causes a displacement of the manipulator ... and the platform moves in order to decrease the task space error",
        ("segment-force/combined", "segment-force/fixed"), J.segment_combined, ("NOTICEABLE_MOTION_M", "ABOUT_SAME_RATIO", "ERROR_RESOLUTION_M")),
    Claim("segment-force/torque-whole-system-gives", "4.4.1", "The external force causes a displacement of the entire system (including the platform)",
        ("segment-force/torque",), J.segment_torque, ("NOTICEABLE_MOTION_M",)),
    Claim("segment-force/torque-error-like-combined", "4.4.1", "The task space error is approximately the same as with the combined control",
        J.runs_of("segment-force", ("torque", "combined")), J.segment_errors, ("ABOUT_SAME_RATIO", "ERROR_RESOLUTION_M")),
    Claim("platform-force/velocity-combined-stay", "4.4.2", "The configuration remains the same in both cases despite of the external force ... The task space error is negligible",
        J.runs_of("platform-force", ("velocity", "combined")), J.platform_still, ("NOTICEABLE_MOTION_M", "ERROR_RESOLUTION_M")),
    Claim("platform-force/torque-moves-away", "4.4.2", "In the case of the torque controller the platform moves in the direction away from the force",
        ("platform-force/torque",), J.platform_torque_moves, ("NOTICEABLE_MOTION_M",)),
    Claim("platform-force/torque-larger-error", "4.4.2", "The task space error is consequently higher",
        J.runs_of("platform-force"), J.platform_torque_error, ("ABOUT_SAME_RATIO", "ERROR_RESOLUTION_M")),
    Claim("small-circle/fixed-like-mobile", "5.4", "The AIAE of the fixed manipulator was 7.5 mm and of mobile manipulator was 8.5 mm",
        J.runs_of("small-circle", ("fixed", "combined")), J.small_same, ("ABOUT_SAME_RATIO", "ERROR_RESOLUTION_M")),
    Claim("small-circle/mobile-slightly-worse", "5.4", "The accuracy of the mobile manipulator was slightly smaller",
        J.runs_of("small-circle", ("fixed", "combined")) + ("small-circle/fixed/fine", "small-circle/combined/fine"),
        J.small_slightly_worse, ("ABOUT_SAME_RATIO", "ERROR_RESOLUTION_M")),
    Claim("small-circle/real-robot-figures", "5.4", "AIAE 7.5 mm (fixed) and 8.5 mm (mobile) on the real robot",
        J.runs_of("small-circle", ("fixed", "combined")), J.small_real_robot, ("ABOUT_SAME_RATIO", "MUCH_LARGER_RATIO", "ERROR_RESOLUTION_M")),
    Claim("large-circle/fixed-fails-at-boundary", "5.4", "the motion of the fixed manipulator before reaching the end of its workspace, after that point the tracking error started to increase",
        ("large-circle/fixed",), J.large_fixed_fails, ("WORKSPACE_BOUNDARY_REACH",), may_stop=("large-circle/fixed",)),
    Claim("large-circle/mobile-tracks-whole-circle", "5.4", "The mobile manipulator tracked the whole trajectory ... The AIAE of the larger circle was 7.5 mm and was approximately the same as the AIAE of the smaller circle",
        ("large-circle/combined", "small-circle/combined"), J.large_mobile, ("ABOUT_SAME_RATIO", "ERROR_RESOLUTION_M")),
    Claim("obstacles/circle-completed", "5.5", "The mobile manipulator moved in space with obstacles ... The trajectory reference was the larger circle",
        ("obstacles/combined",), J.obstacles_completed, ()),
    Claim("obstacles/aiae-like-undisturbed", "5.5", "The AIAEs were approximately same as in undisturbed case",
        ("obstacles/combined", "large-circle/combined"), J.obstacles_aiae, ("ABOUT_SAME_RATIO", "ERROR_RESOLUTION_M")),
    Claim("obstacles/error-peaks-at-collisions", "5.5", "The maximal tracking error was larger when the obstacles collided the manipulator ... But after the contact the error decreased",
        ("obstacles/combined", "large-circle/combined"), J.obstacles_peak, ("RECOVERY_WINDOW_S", "ABOUT_SAME_RATIO", "ERROR_RESOLUTION_M")),
    Claim("obstacles/platform-moves-more", "5.5", "In this case the platform motion was much larger than in free motion case",
        ("obstacles/combined", "large-circle/combined"), J.obstacles_platform, ("MUCH_LARGER_RATIO",)),
    Claim("wall-contact/tracks-then-presses", "5.6", "The mobile manipulator end-effector was tracking the trajectory to the wall and then it was pressing to the wall",
        ("wall-contact/combined", "large-circle/combined"), J.wall_contact_presses, ("ABOUT_SAME_RATIO", "ERROR_RESOLUTION_M")),
    Claim("wall-contact/force-from-error", "5.6", "The force of the contact is not controlled directly. It is dependent on the tracking error and the manipulator configuration",
        ("wall-contact/combined",), J.wall_contact_force_model, ("RELATION_TOL",)),
)


def _cost(scenario: Any, controller: str) -> float:
    # NumPy controllers (velocity, fixed) run ~10x slower than the generated law.
    return scenario.duration_s * (0.2 if controller in ("velocity", "fixed") else 0.04)


def paper_runs(scenarios: tuple[str, ...] | None = None, robot: str = "paper") -> list[RunSpec]:
    """Every scenario with every controller the paper compares in it, and the extra runs the claims need, on ``robot``."""
    from .scenarios import SCENARIOS

    names = tuple(SCENARIOS) if scenarios is None else scenarios
    out = [RunSpec.make(f"{n}/{c}", n, c, cost=_cost(SCENARIOS[n], c)) for n in names for c in SCENARIOS[n].controllers]
    needed = {k for cl in CLAIMS for k in cl.needs}
    out += [s for k, s in EXTRA_RUNS.items() if k in needed and s.scenario in names]
    out = out if robot == "paper" else [s.on(robot) for s in out]
    return out


# ----------------------------------------------------------------------------- evaluation
def _unusable(claim: Claim, runs: Runs, left_out: "dict[str, str] | None" = None) -> str | None:
    for key in claim.needs:
        r = runs.get(key)
        if r is None and left_out and key.split("/")[0] in left_out:
            return f"run {key} was not made: {left_out[key.split('/')[0]]}"
        if r is None:
            return f"run {key} was not part of this reproduce"
        if isinstance(r, RunFailure):
            return f"run {key} failed: {r.error}"
        if r.stop_reason and key not in claim.may_stop:
            return f"run {key} stopped at t = {r.metrics.duration_s:.4g} s: {r.stop_reason[:300]}"
    return None


def evaluate(runs: Runs, claims: "tuple[Claim, ...] | None" = None, quick: bool = False, spec: Any = None,
             left_out: "dict[str, str] | None" = None) -> list[ClaimResult]:
    """Judge every claim on the runs.

    Args:
        runs: ``{run key: SimResult or RunFailure}``.
        claims: the claims (default :data:`CLAIMS`).
        quick: the runs were shortened (``--quick``): every reason says so.
        spec: the robot the runs used (default: the paper's).
        left_out: scenario → why the robot cannot run it (a claim on it is not comparable, saying so).

    Returns:
        One :class:`ClaimResult` a claim, in order. A claim whose function raised is
        ``not comparable`` with the traceback in ``error``.
    """
    from numeric import load_model
    from symbolic.robot import load_robot

    spec = load_robot("paper") if spec is None else spec
    ev = Evidence(runs, spec, load_model(spec), quick)
    out = []
    for claim in CLAIMS if claims is None else claims:
        error = None
        ev.comparisons = []
        refusal = _unusable(claim, runs, left_out)
        if refusal is not None:
            finding = Finding({}, None, refusal)
        else:
            try:
                finding = claim.judge(ev)
            except Exception as exc:  # noqa: BLE001 -- one broken judgement must not lose the table
                finding = Finding({}, None, f"evaluation failed: {type(exc).__name__}: {exc}")
                error = traceback.format_exc()
        verdict = VERDICTS[2] if finding.holds is None else VERDICTS[0] if finding.holds else VERDICTS[1]
        result = ClaimResult(claim.id, claim.section, claim.paper, verdict, finding.reason, finding.figures,
                             list(claim.needs), list(claim.thresholds), error, list(ev.comparisons),
                             decisive(ev.comparisons, finding.holds))
        result.reason += f" Margin: {result.margin}." if result.decisive is not None else ""
        result.reason += " [quick run: durations shortened, not the paper's]" if quick else ""
        out.append(result)
    return out
