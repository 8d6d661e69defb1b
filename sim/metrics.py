"""What a run is judged by: the AIAE of Eq. 20 (AIAE), errors, forces, motion, and the null-space Lyapunov function.

The runner accumulates the integrals at every control step (AIAE, platform travel, the largest
error and force); the functions here compute the same quantities from sampled series, for
recorded runs, tests and the report.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from numeric.projectors import MAX_CONDITION, _eig_extremes, projection
from numeric.weights import SelectionWeight, Weight

__all__ = ["LOST_TRACK_M", "Metrics", "aiae", "error_norm", "lost_track_at", "lyapunov_series", "lyapunov_series_by_sample",
           "max_displacement", "path_length"]

Array = NDArray[np.float64]

#: A task error above this (m) counts as having lost track of the reference.
LOST_TRACK_M = 0.05


@dataclass(frozen=True)
class Metrics:
    """The figures of one run (SI units; NaN where a figure does not exist, e.g. after divergence).

    Attributes:
        duration_s: simulated time reached.
        aiae_m: average integral absolute error, Eq. 20 (AIAE): (1/t_f) ∫ ‖e‖ dt.
        max_error_m, final_error_m: largest and last ‖e‖.
        max_force_n: largest environment force on the robot (wall + arm contacts).
        max_wall_force_n, max_contact_force_n: the two parts' largest values.
        contact_time_s: time with the arm in contact with an obstacle.
        platform_travel_m: path length of the platform centre.
        platform_displacement_m: distance from its start to its end.
        platform_max_displacement_m: largest distance from its start (sampled).
        platform_yaw_change_rad: heading change, end minus start.
        arm_displacement_rad: ‖q_t(t_f) − q_t(0)‖ (Euclidean, rad).
        arm_max_displacement_rad: largest ‖q_t(t) − q_t(0)‖ (sampled).
        lyapunov_max, lyapunov_final: of v = ½ ė_nᵀ W ė_n (sampled; NaN for the selection weight).
        min_sonar_range_m: smallest sonar range seen (inf without sonar).
        servo_limited_steps: command samples changed by the platform servo's limits.
        lost_track_at_s: first time ‖e‖ exceeded :data:`LOST_TRACK_M` (None: never; sampled).
    """

    duration_s: float
    aiae_m: float
    max_error_m: float
    final_error_m: float
    max_force_n: float
    max_wall_force_n: float
    max_contact_force_n: float
    contact_time_s: float
    platform_travel_m: float
    platform_displacement_m: float
    platform_max_displacement_m: float
    platform_yaw_change_rad: float
    arm_displacement_rad: float
    arm_max_displacement_rad: float
    lyapunov_max: float
    lyapunov_final: float
    min_sonar_range_m: float
    servo_limited_steps: int
    lost_track_at_s: float | None


def aiae(t: Array, e: Array) -> float:
    """Eq. 20 (AIAE) from samples: (1/t_f) ∫₀^{t_f} ‖e‖ dt by the rectangle rule on the samples' steps.

    .. math:: AIAE = \\frac{1}{t_f}\\int_0^{t_f}\\|e\\|\\,dt

    Each sample's ‖e‖ holds until the next sample, as a controller's error holds over its
    period; the last sample closes the interval. With every control step sampled this is
    exactly the runner's running sum.
    """
    t = np.asarray(t, dtype=float)
    en = error_norm(e)
    if t.size < 2 or t[-1] <= t[0]:
        return math.nan
    return float(np.sum(en[:-1] * np.diff(t)) / (t[-1] - t[0]))


def error_norm(e: Array) -> Array:
    """‖e‖ of each row of a (K, m) error series: x, y of a planar task, x, y, z of a spatial position task,
    the position part of a pose task's [e_p; e_o] (metres; its orientation error is reported apart)."""
    e = np.asarray(e, dtype=float)
    if e.shape[-1] == 6:
        e = e[..., :3]
    # np.hypot for two columns (the planar figures, bit for bit as they always were); its third
    # argument would be its output, so three columns take the norm.
    return np.hypot(*e.T) if e.shape[-1] == 2 else np.linalg.norm(e, axis=-1)  # type: ignore[no-any-return]


def path_length(xy: Array) -> float:
    """Length of the polyline through the sampled points (m)."""
    d = np.diff(np.asarray(xy, dtype=float), axis=0)
    return float(np.hypot(d[:, 0], d[:, 1]).sum()) if len(d) else 0.0


def max_displacement(samples: Array) -> float:
    """Largest Euclidean distance of any sample from the first (NaN rows are skipped)."""
    s = np.asarray(samples, dtype=float)
    if not len(s):
        return math.nan
    d = np.linalg.norm(s - s[0], axis=1)
    return float(np.nanmax(d)) if np.isfinite(d).any() else math.nan


def lost_track_at(t: Array, e: Array, threshold: float = LOST_TRACK_M) -> float | None:
    """First sampled time with ‖e‖ > threshold, or None."""
    en = error_norm(e) if len(e) else np.zeros(0)
    over = np.flatnonzero(en > threshold)
    return float(t[over[0]]) if over.size else None


def lyapunov_series(model: Any, weight: Weight, q: Array, dq: Array, dphi: Array) -> Array:
    """The null-space Lyapunov function of Section 3.1.1 at every sample.

    .. math:: v = \\tfrac12 \\dot e_n^T W \\dot e_n, \\qquad \\dot e_n = N(\\dot\\phi - \\dot q)

    with N = I − J#J under the controller's weight and model. For the selection weight (Eq. 21)
    W does not exist; its pseudo-inverse I_t H_t I_tᵀ stands in (the form the weight offers).
    Samples where the state is not finite, or J# is singular (κ(J W⁻¹ Jᵀ) above the projectors'
    :data:`~numeric.projectors.MAX_CONDITION`), give NaN.

    Every sample at once: H and J one sample at a time (the generated model), the weight's
    factor, J#, N and v over the stack (:mod:`numeric.projectors` and :mod:`numeric.weights` take
    stacks). A run records up to 20,000 samples, and one projector call a sample cost ten times
    the run's own loop; :func:`lyapunov_series_by_sample` is the same one sample at a time
    (``tests/test_metrics.py`` holds the two to 1e-9).
    """
    q, dq, dphi = (np.asarray(a, dtype=float) for a in (q, dq, dphi))
    out = np.full(len(q), np.nan)
    rows = np.flatnonzero(np.isfinite(q).all(axis=1) & np.isfinite(dq).all(axis=1))
    if not rows.size:
        return out
    nv = model.nv
    H = np.array([model.H(q[i]) for i in rows])
    J = np.array([model.J(q[i]) for i in rows])
    try:
        solve = weight.factor(H, nv)
    except ValueError:  # a weight not positive definite at some sample: the per-sample path names it
        return lyapunov_series_by_sample(model, weight, q, dq, dphi)
    B = solve(J.swapaxes(-1, -2))
    M = J @ B
    M = 0.5 * (M + M.swapaxes(-1, -2))
    if not np.isfinite(M).all():  # the per-sample path raises the projector's own error
        return lyapunov_series_by_sample(model, weight, q, dq, dphi)
    lo, hi = _eig_extremes(M)
    with np.errstate(divide="ignore", invalid="ignore"):
        ok = (lo > 0) & (hi / np.where(lo > 0, lo, 1.0) <= MAX_CONDITION)  # the projector's singularity policy
    if not ok.any():
        return out
    J, B, H, M = J[ok], B[ok], H[ok], M[ok]
    Jpinv = np.linalg.solve(M, B.swapaxes(-1, -2)).swapaxes(-1, -2)
    N = np.eye(model.n) - Jpinv @ J
    W = weight.pseudo_matrix(H, nv) if isinstance(weight, SelectionWeight) else weight.matrix(H, nv)
    good = rows[ok]
    e_n = (N @ (dphi[good] - dq[good])[:, :, None])[:, :, 0]
    out[good] = 0.5 * np.einsum("ki,kij,kj->k", e_n, W, e_n)
    return out


def lyapunov_series_by_sample(model: Any, weight: Weight, q: Array, dq: Array, dphi: Array) -> Array:
    """:func:`lyapunov_series` one sample at a time through :func:`numeric.projectors.projection` (the reference)."""
    q, dq, dphi = (np.asarray(a, dtype=float) for a in (q, dq, dphi))
    out = np.full(len(q), np.nan)
    nv = model.nv
    for i in range(len(q)):
        if not (np.isfinite(q[i]).all() and np.isfinite(dq[i]).all()):
            continue
        H = model.H(q[i])
        J = model.J(q[i])
        try:
            P = projection(weight, H, J, None, None, nv)
        except ArithmeticError:  # SingularityError: no null space to speak of there
            continue
        W = weight.pseudo_matrix(H, nv) if isinstance(weight, SelectionWeight) else weight.matrix(H, nv)
        e_n = P.N @ (dphi[i] - dq[i])
        out[i] = 0.5 * float(e_n @ W @ e_n)
    return out
