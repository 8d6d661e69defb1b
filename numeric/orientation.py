"""Orientations for pose tasks: rotation vectors, their exponential, and the orientation error.

A robot file with ``task = "pose"`` has x = [p; φ], φ = log(R) the rotation vector of the tool's
orientation R (:meth:`numeric.model.NumericModel.x`), and the geometric Jacobian J = [J_p; J_ω]
with J q̇ = [ṗ; ω]. Rotation vectors do not subtract: φ_d − φ is not the rotation from R to
R_d (and jumps where |φ| passes π), so a controller feeds back

.. math::

    e_o = \\log(R_d R^T),\\qquad R_d = \\exp([e_o]_\\times)\\, R,\\qquad |e_o| \\le \\pi,

the world-frame rotation vector that turns R onto R_d. With R_d still and Ṙ = [ω]× R,

.. math::

    \\dot e_o = -J_r(e_o)^{-1}\\,\\omega \\quad (\\approx -\\omega \\text{ near } R_d),

J_r the right Jacobian of SO(3), so a command ω = K_o e_o drives e_o to 0. Everything here goes through unit
quaternions (w, v), the representation in which the error is well defined at every angle:
:func:`quaternion_from_rotation` is Shepperd's method, as the generated model's φ
(:func:`symbolic.spatial.recursive.rotation_vector`) is, and

.. math::

    \\log(w, v) = 2\\,\\operatorname{atan2}(|v|, w)\\,\\frac{v}{|v|} \\quad (w \\ge 0),
    \\qquad 2v \\text{ when } |v| < 10^{-12}.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from numpy.typing import NDArray

from symbolic.errors import StateError

__all__ = [
    "ORTHOGONALITY_TOLERANCE",
    "SMALL_ANGLE",
    "orientation_error",
    "quaternion_from_rotation",
    "rotation_from_vector",
    "rotation_vector",
]

Array = NDArray[np.float64]

#: ‖RᵀR − I‖ (Frobenius) above which a matrix is refused as a rotation: a model's R is
#: orthogonal to ~1e-15; a desired orientation typed in with 6 digits passes, a scaled or
#: sheared one (a bug upstream) does not.
ORTHOGONALITY_TOLERANCE = 1e-6
#: Below this |v| (the sine of half the angle) the logarithm is 2 v, its limit: error O(|v|³).
SMALL_ANGLE = 1e-12


def _rotation(R: Any, what: str) -> Array:
    M = np.asarray(R, dtype=float)
    if M.shape != (3, 3):
        raise StateError(f"{what} must be a 3x3 rotation matrix, got shape {M.shape}")
    if not np.isfinite(M).all():
        raise StateError(f"{what} has non-finite entries: {M.tolist()}")
    off = float(np.linalg.norm(M.T @ M - np.eye(3)))
    if off > ORTHOGONALITY_TOLERANCE or np.linalg.det(M) <= 0:
        raise StateError(
            f"{what} is not a rotation matrix: ‖RᵀR − I‖ = {off:.3g} (at most {ORTHOGONALITY_TOLERANCE:g}) "
            f"and det R = {np.linalg.det(M):.6g} (must be +1)"
        )
    return M


def quaternion_from_rotation(R: Any) -> Array:
    """The unit quaternion (w, x, y, z) of a rotation matrix, with w ≥ 0, by Shepperd's method.

    Of 4w² = 1 + tr R and 4v_i² = 1 + 2R_ii − tr R the largest (at least 1: they sum to 4)
    gives its component by a square root, the others come from off-diagonal sums and differences
    divided by it, so no branch divides by a small number. At exactly π (w = 0) the sign of v is
    the selected branch's (the quaternions (0, v) and (0, −v) are the same rotation).

    Raises:
        StateError: ``R`` is not a 3x3 rotation matrix (see :data:`ORTHOGONALITY_TOLERANCE`).
    """
    M = _rotation(R, "R")
    t = M[0, 0] + M[1, 1] + M[2, 2]
    d = (1 + t, 1 + M[0, 0] - M[1, 1] - M[2, 2], 1 - M[0, 0] + M[1, 1] - M[2, 2], 1 - M[0, 0] - M[1, 1] + M[2, 2])
    k = int(np.argmax(d))  # the first largest, as the generated model's branches choose
    s = 2 * math.sqrt(d[k])  # 4 × the component k
    wx, wy, wz = M[2, 1] - M[1, 2], M[0, 2] - M[2, 0], M[1, 0] - M[0, 1]
    xy, xz, yz = M[0, 1] + M[1, 0], M[0, 2] + M[2, 0], M[1, 2] + M[2, 1]
    quat = (
        (s / 4, wx / s, wy / s, wz / s),
        (wx / s, s / 4, xy / s, xz / s),
        (wy / s, xy / s, s / 4, yz / s),
        (wz / s, xz / s, yz / s, s / 4),
    )[k]
    out = np.array(quat, dtype=float)
    return -out if out[0] < 0 else out


def _log_quaternion(quat: Array) -> Array:
    """2 atan2(|v|, w) v / |v| of a unit quaternion with w ≥ 0 (2 v at |v| < SMALL_ANGLE)."""
    w, v = float(quat[0]), quat[1:]
    norm = math.sqrt(float(v @ v))
    if norm < SMALL_ANGLE:
        return 2.0 * v
    return (2.0 * math.atan2(norm, w) / norm) * v


def rotation_vector(R: Any) -> Array:
    """φ = log(R): the rotation vector with R = exp([φ]×), |φ| ≤ π.

    The same formulas as the generated model's x of a pose task (Shepperd's quaternion, then
    2 atan2(|v|, w) v/|v|): accurate to a few ulps at every angle, near 0 and near π included.
    At exactly π either of ±φ is returned (both are R).

    Raises:
        StateError: ``R`` is not a 3x3 rotation matrix.
    """
    return _log_quaternion(quaternion_from_rotation(R))


def rotation_from_vector(phi: Any) -> Array:
    """R = exp([φ]×) by Rodrigues' formula.

    .. math::

        R = I + \\frac{\\sin\\theta}{\\theta} [\\varphi]_\\times
        + 2\\left(\\frac{\\sin(\\theta/2)}{\\theta}\\right)^2 [\\varphi]_\\times^2,\\qquad \\theta = |\\varphi|,

    (1 − cos θ)/θ² written as 2 (sin(θ/2)/θ)², which does not cancel at small θ.

    Raises:
        StateError: ``phi`` is not 3 finite numbers.
    """
    p = np.asarray(phi, dtype=float)
    if p.shape != (3,) or not np.isfinite(p).all():
        raise StateError(f"a rotation vector must be 3 finite numbers, got {np.asarray(phi).tolist()!r}")
    theta = math.sqrt(float(p @ p))
    K = np.array([[0.0, -p[2], p[1]], [p[2], 0.0, -p[0]], [-p[1], p[0], 0.0]])
    if theta < SMALL_ANGLE:  # the limits 1 and ½: error O(θ²) < 1e-24
        a, b = 1.0, 0.5
    else:
        a, b = math.sin(theta) / theta, 2.0 * (math.sin(theta / 2) / theta) ** 2
    return np.eye(3) + a * K + b * (K @ K)


def orientation_error(R_desired: Any, R: Any) -> Array:
    """e_o = log(R_d Rᵀ): the world-frame rotation vector that turns R onto R_d, |e_o| ≤ π.

    Computed from the error quaternion q_e = q_d ⊗ q̄ (q_d, q the quaternions of R_d and R), with
    its sign chosen so that w_e ≥ 0: the shortest of the two rotations that take R to R_d, and
    defined at every pair of orientations (a difference of rotation vectors φ_d − φ is not).

    At exactly π (w_e = 0) e_o and −e_o are both shortest; which one is returned depends on
    the signs of q_d and q (deterministic, but a rotation of π about the other direction is as
    good). Around π the error's direction flips as w_e changes sign, as every shortest-rotation
    error must; its magnitude stays continuous (near π), so a controller is not stalled there.

    Raises:
        StateError: either matrix is not a rotation.
    """
    qd = quaternion_from_rotation(_rotation(R_desired, "R_desired"))
    q = quaternion_from_rotation(R)
    w1, v1 = qd[0], qd[1:]
    w2, v2 = q[0], -q[1:]  # the conjugate of q: the rotation Rᵀ
    quat = np.concatenate([[w1 * w2 - v1 @ v2], w1 * v2 + w2 * v1 + np.cross(v1, v2)])
    return _log_quaternion(-quat if quat[0] < 0 else quat)
