"""The measurements the claims are judged by, computed from recorded runs.

Each function takes a :class:`sim.runner.SimResult` (and the robot) and returns a number in SI
units; :mod:`sim.claims` turns them into figures and verdicts. Everything here is computed
from the run's time series, so a claim can only hold if the simulation shows it.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray

from symbolic.robot import RobotSpec

from .plotting import arm_points

if TYPE_CHECKING:
    from .runner import SimResult

__all__ = [
    "aiae_between",
    "arm_reach",
    "configuration_change",
    "consistency_residual",
    "contact_episodes",
    "index_at",
    "max_error_between",
    "platform_shift",
]

Array = NDArray[np.float64]


def index_at(result: "SimResult", t: float) -> int:
    """The index of the first recorded sample at or after ``t`` (the last one if none is)."""
    return min(int(np.searchsorted(result.t, t - 1e-12)), len(result.t) - 1)


def _points(spec: RobotSpec, q: Array, hold_platform: Array | None = None) -> Array:
    if getattr(spec, "kind", None) == "spatial":  # the platform, every torque joint's anchor, the tool (3D)
        from .spatial_robot import kinematics

        return kinematics(spec).points(q, hold_platform)  # type: ignore[arg-type]
    qq = np.array(q, dtype=float)
    if hold_platform is not None:
        qq[:3] = hold_platform
    return arm_points(spec, qq)


def configuration_change(result: "SimResult", spec: RobotSpec, t0: float, t1: float, arm_only: bool = False) -> float:
    """The largest distance any drawn point of the robot moved between ``t0`` and ``t1`` (m).

    The points are those of the paper's top views: the platform centre, the arm base and
    every segment's end (the tool last); on a spatial robot the platform body, every torque
    joint's anchor and the tool, in 3D. With ``arm_only`` the platform is held at its pose at
    ``t0`` (its velocity joints at their values there), so only what the arm's joints did counts
    ("the arm gives way").
    """
    i0, i1 = index_at(result, t0), index_at(result, t1)
    q0, q1 = result.q[i0], result.q[i1]
    if not (np.isfinite(q0).all() and np.isfinite(q1).all()):
        return math.nan
    hold = q0[: spec.nv] if arm_only else None
    return float(np.max(np.linalg.norm(_points(spec, q1, hold) - _points(spec, q0, hold), axis=1)))


def platform_shift(result: "SimResult", t0: float, t1: float) -> Array:
    """The platform centre's displacement (x, y) between ``t0`` and ``t1`` (m)."""
    i0, i1 = index_at(result, t0), index_at(result, t1)
    pose = result.q if result.platform_pose is None else result.platform_pose
    return np.asarray(pose[i1, :2] - pose[i0, :2], dtype=float)


def arm_reach(result: "SimResult", spec: RobotSpec, i: int) -> float:
    """The tool's distance from the arm base at sample ``i`` as a fraction of the arm's length.

    On a spatial robot: from the arm's root (its first torque joint's anchor) as a fraction of
    the arm's longest such distance within its joint limits (:attr:`sim.spatial_robot.SpatialKinematics.reach`).
    """
    if getattr(spec, "kind", None) == "spatial":
        from .spatial_robot import kinematics

        return kinematics(spec).reach_fraction(result.q[i])  # type: ignore[arg-type]
    p = arm_points(spec, result.q[i])
    return float(np.linalg.norm(p[-1] - p[1]) / sum(link.length for link in spec.arm))


def _window(result: "SimResult", t0: float, t1: float) -> NDArray[np.bool_]:
    return (result.t >= t0 - 1e-12) & (result.t <= t1 + 1e-12)


def max_error_between(result: "SimResult", t0: float, t1: float) -> float:
    """The largest recorded ‖e‖ with t0 ≤ t ≤ t1 (m)."""
    from .metrics import error_norm

    mask = _window(result, t0, t1)
    return float(np.max(error_norm(result.e[mask]))) if mask.any() else math.nan


def aiae_between(result: "SimResult", t0: float, t1: float) -> float:
    """Eq. 20 (AIAE) over [t0, t1] from the recorded samples (rectangle rule, as :func:`sim.metrics.aiae`)."""
    from .metrics import aiae

    mask = _window(result, t0, t1)
    return aiae(result.t[mask], result.e[mask]) if mask.sum() >= 2 else math.nan


def contact_episodes(result: "SimResult") -> list[tuple[float, float]]:
    """The time intervals (start, end) with a non-zero environment force on the robot (s)."""
    on = np.asarray(result.force, dtype=float) > 0.0
    if not on.any():
        return []
    edges = np.flatnonzero(np.diff(np.concatenate([[0], on.astype(np.int8), [0]])))
    t = result.t
    return [(float(t[a]), float(t[min(b, len(t)) - 1])) for a, b in zip(edges[::2], edges[1::2])]


def consistency_residual(model: Any, weight_name: str, q: Array, k: float = 10.0) -> float:
    """The residual of Eq. 20 (dynamic consistency) of Section 3.2.2 for combined control at q.

    .. math:: \\rho = \\frac{\\|N_t H_t^{-1} J_t^T\\|}{\\|H_t^{-1} J_t^T\\|}

    Zero when an end-effector force causes no null-space acceleration (the system is
    dynamically consistent); the paper shows it is zero for the weight of Eq. 21.
    """
    from numeric.projectors import projection
    from numeric.weights import weight_by_name

    weight = weight_by_name(weight_name, k=k) if weight_name == "scaled" else weight_by_name(weight_name)
    nv = model.nv
    H, J = model.H(q), model.J(q)
    N = projection(weight, H, J, None, None, nv).N
    X = np.linalg.solve(H[nv:, nv:], J[:, nv:].T)
    return float(np.linalg.norm(N[:, nv:] @ X) / np.linalg.norm(X))
