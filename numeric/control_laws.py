"""The control laws of Section 2.2 and 4.1 as pure array functions, and their gains.

* the task-space law (Eq. 7) and the null-space law (Eq. 8),
* the control acceleration that combines them through J# and N (Eq. 4),
* the kinematic velocity law of the velocity controller (Eq. 23).

Everything here takes the model's values (x, J q̇, J#, N, Ṅ) already evaluated, so the
same laws serve the torque, combined and velocity controllers, the tests and the generated
code's cross-validation. The laws themselves check nothing (they are the inner loop);
:func:`check_reference` checks a reference's sizes, dtypes and finiteness once per step, and
:class:`Gains` checks the gains once.
"""

from __future__ import annotations

import math
import reprlib
from dataclasses import dataclass, field
from typing import Any, NamedTuple

import numpy as np
from numpy.typing import NDArray

from symbolic.errors import GainError, StateError

from .state import REAL_KINDS, as_state

__all__ = [
    "Gains",
    "Reference",
    "control_acceleration",
    "null_space_law",
    "task_error",
    "task_law",
    "velocity_law",
]

Array = NDArray[np.float64]
# Gain matrices are symmetric positive semidefinite; entries are O(1e3), so asymmetry and
# negative eigenvalues below this relative size are rounding, not a wrong gain.
_GAIN_RTOL = 1e-12
_REPR = reprlib.Repr()
_REPR.maxstring, _REPR.maxother, _REPR.maxlist = 40, 40, 6


def _gain(value: Any, name: str) -> Array | float:
    """A validated gain: a float ≥ 0, a 1-D diagonal ≥ 0, or a symmetric PSD square matrix.

    Real numbers only: complex (even with a zero imaginary part), boolean and string gains are
    refused, not converted.
    """
    if isinstance(value, (int, float, np.integer, np.floating)) and not isinstance(value, bool):
        try:
            v = float(value)
        except OverflowError:  # an int beyond float range
            v = math.inf
        if not (math.isfinite(v) and v >= 0):
            raise GainError(f"{name} is {_short(value)}; a scalar gain must be a finite number ≥ 0")
        return v
    try:
        raw = np.asarray(value)
    except (TypeError, ValueError) as exc:
        raise GainError(f"{name} is {_short(value)}; give a number ≥ 0, a diagonal or a square matrix ({exc})") from None
    if raw.dtype.kind not in REAL_KINDS:
        raise GainError(
            f"{name} is {_short(value)} (dtype {raw.dtype}); a gain is a real number ≥ 0, a diagonal or a square "
            "matrix of them (complex, boolean and string gains are refused, not converted)"
        )
    arr = raw.astype(float)  # a copy: the caller's array may change, the checked gain may not
    if arr.ndim == 0:
        return _gain(float(arr), name)
    if arr.size == 0:
        raise GainError(f"{name} is empty (shape {arr.shape}); give a number ≥ 0, a diagonal or a square matrix")
    if not np.isfinite(arr).all():
        raise GainError(f"{name} is {_short(arr.tolist())}; every entry must be finite")
    if arr.ndim == 1:
        if (arr < 0).any():
            i = int(np.flatnonzero(arr < 0)[0])
            raise GainError(f"{name} diagonal entry [{i}] is {float(arr[i])!r}; diagonal gains must be ≥ 0")
        arr.setflags(write=False)
        return arr
    if arr.ndim != 2 or arr.shape[0] != arr.shape[1]:
        raise GainError(f"{name} has shape {arr.shape}; a gain matrix must be square")
    scale = max(float(np.abs(arr).max()), 1e-300)
    if np.abs(arr - arr.T).max() > _GAIN_RTOL * scale:
        raise GainError(f"{name} = {_short(arr.tolist())} is not symmetric; gain matrices must be symmetric positive semidefinite")
    low = float(np.linalg.eigvalsh(arr).min())
    if low < -_GAIN_RTOL * scale:
        raise GainError(f"{name} = {_short(arr.tolist())} has eigenvalue {low:.3g} < 0; it must be positive semidefinite")
    arr.setflags(write=False)
    return arr


def _short(value: Any) -> str:
    """A repr short enough for a message (a gain may be a large array)."""
    return _REPR.repr(value)


def _as_matrix(gain: Array | float, size: int, name: str, what: str) -> Array:
    if isinstance(gain, float):
        return gain * np.eye(size)
    if gain.ndim == 1:
        if gain.shape != (size,):
            raise GainError(f"{name} has {gain.size} diagonal entries but {what} has dimension {size}")
        return np.diag(gain)
    if gain.shape != (size, size):
        raise GainError(f"{name} is {gain.shape[0]}×{gain.shape[1]} but {what} has dimension {size}: give a number, {size} diagonal entries or a {size}×{size} matrix")
    return np.array(gain)


@dataclass(frozen=True)
class Gains:
    """Controller gains K_p, K_d (task space, m × m) and K_n (null space, n × n).

    Each may be a number s (meaning s·I), a 1-D array (a diagonal) or a symmetric positive
    semidefinite matrix; sizes are checked against a model by :meth:`matrices`. The defaults
    are the only gains the paper states (Section 5.3: K_p = 1000, K_v = 160, K_n = 1; its K_v is
    the K_d of Eq. 7). The velocity controller (Eq. 23) uses K_p alone.

    Raises:
        GainError: a negative, non-finite, non-symmetric or indefinite gain, naming it.
    """

    kp: Any = 1000.0
    kd: Any = 160.0
    kn: Any = 1.0
    _checked: tuple[Any, Any, Any] = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        object.__setattr__(self, "_checked", (_gain(self.kp, "K_p"), _gain(self.kd, "K_d"), _gain(self.kn, "K_n")))

    def matrices(self, m: int, n: int) -> tuple[Array, Array, Array]:
        """(K_p, K_d, K_n) as (m, m), (m, m), (n, n) arrays.

        Raises:
            GainError: a diagonal or matrix gain of the wrong size for this task or robot.
        """
        kp, kd, kn = self._checked
        return (
            _as_matrix(kp, m, "K_p", "the task"),
            _as_matrix(kd, m, "K_d", "the task"),
            _as_matrix(kn, n, "K_n", "the joint space"),
        )


class Reference(NamedTuple):
    """A reference at one instant: task r, ṙ, r̈ (m,) and null-space φ̇, φ̈ (n,).

    ``dphi`` and ``ddphi`` default to None, meaning zero (no null-space motion asked for:
    the null-space law then damps self-motion, Eq. 8 with φ̇ = 0).
    """

    r: Array
    dr: Array
    ddr: Array
    dphi: Array | None = None
    ddphi: Array | None = None


def check_reference(ref: Any, m: int, n: int) -> Reference:
    """``ref`` with every part a finite float64 vector of the right size (None → zeros).

    Raises:
        StateError: ``ref`` is not a :class:`Reference`, or a part of it has the wrong size,
            is not real (complex, boolean, strings: refused, never converted) or not finite.
    """
    if not isinstance(ref, Reference):
        raise StateError(f"the reference must be a numeric.control_laws.Reference, got {type(ref).__name__}")
    r, dr, ddr, dphi, ddphi = ref
    return Reference(
        as_state(r, m, "reference r", finite=True),
        as_state(dr, m, "reference ṙ", finite=True),
        as_state(ddr, m, "reference r̈", finite=True),
        np.zeros(n) if dphi is None else as_state(dphi, n, "null-space velocity φ̇", finite=True),
        np.zeros(n) if ddphi is None else as_state(ddphi, n, "null-space acceleration φ̈", finite=True),
    )


#: The task dimension of a pose task: x = [p; φ], φ the rotation vector of the tool's orientation.
POSE_TASK = 6


def task_error(r: Array, x: Array) -> Array:
    """The task error e = r − x; for a pose task its orientation part is log(R_d Rᵀ).

    .. math::

        e = r - x \\quad (m = 2, 3), \\qquad
        e = \\begin{bmatrix} r_p - p \\\\ \\log(\\exp([r_\\phi]_\\times)\\exp([\\phi]_\\times)^T) \\end{bmatrix} \\quad (m = 6)

    Rotation vectors do not subtract (:mod:`numeric.orientation`): a pose task's orientation error
    is the world-frame rotation vector that turns the tool's orientation onto the desired one, so
    that with J q̇ = [ṗ; ω] (the geometric Jacobian of a pose task) ė_o = −ω near the reference
    and Eq. 7 drives it to zero as it drives the position error. It is
    :func:`numeric.orientation.orientation_error` of the two rotations, computed here from the
    rotation vectors' quaternions directly (a control step cannot afford two matrices, their
    checks and Shepperd's method; ``tests/test_spatial_simulation.py`` holds the two equal).
    """
    if x.shape[0] != POSE_TASK:
        return r - x
    e = np.empty(POSE_TASK)
    e[:3] = r[:3] - x[:3]
    wd, (ax, ay, az) = _half_angle_quaternion(r[3:].tolist())
    w, (bx, by, bz) = _half_angle_quaternion(x[3:].tolist())
    # q_e = q_d ⊗ q̄, the rotation R_d Rᵀ (q̄ = (w, −b)), in Python floats: a control step cannot
    # afford NumPy's per-scalar cost (np.cross alone is 10 µs).
    qw = wd * w + ax * bx + ay * by + az * bz
    qx = -wd * bx + w * ax - (ay * bz - az * by)
    qy = -wd * by + w * ay - (az * bx - ax * bz)
    qz = -wd * bz + w * az - (ax * by - ay * bx)
    if qw < 0:  # the shorter of the two rotations
        qw, qx, qy, qz = -qw, -qx, -qy, -qz
    norm = math.sqrt(qx * qx + qy * qy + qz * qz)
    # 2 atan2(|v|, w) v / |v|, numeric.orientation's logarithm (2 v at its SMALL_ANGLE).
    scale = 2.0 if norm < 1e-12 else 2.0 * math.atan2(norm, qw) / norm
    e[3], e[4], e[5] = scale * qx, scale * qy, scale * qz
    return e


def _half_angle_quaternion(phi: list[float]) -> tuple[float, tuple[float, float, float]]:
    """exp(φ) as a unit quaternion (cos(θ/2), sin(θ/2) φ/θ), θ = |φ| (the series below 1e-8)."""
    x, y, z = phi
    theta = math.sqrt(x * x + y * y + z * z)
    if theta < 1e-8:  # sin(θ/2)/θ = 1/2 − θ²/48: the quadratic term is below rounding
        return 1.0 - theta * theta / 8.0, (0.5 * x, 0.5 * y, 0.5 * z)
    k = math.sin(0.5 * theta) / theta
    return math.cos(0.5 * theta), (k * x, k * y, k * z)


def task_law(ref: Reference, x: Array, dx: Array, Kp: Array, Kd: Array, e: Array | None = None) -> Array:
    """The task-space control acceleration (Eq. 7).

    .. math::

        \\ddot x_c = \\ddot r + K_d \\dot e + K_p e, \\qquad e = r - x

    (e of :func:`task_error`, or ``e`` if the caller has it: a pose task's orientation part is
    log(R_d Rᵀ), its ṙ, r̈ the desired angular velocity and acceleration.)

    Args:
        ref: the task reference (r, ṙ, r̈); its null-space part is not used.
        x, dx: task position and velocity J q̇ (m,).
        Kp, Kd: (m, m) gains.

    Returns:
        ẍ_c (m,).
    """
    return ref.ddr + Kd @ (ref.dr - dx) + Kp @ (task_error(ref.r, x) if e is None else e)  # type: ignore[no-any-return]


def null_space_law(N: Array, Ndot: Array, dphi: Array, ddphi: Array, dq: Array, Kn: Array) -> Array:
    """The null-space control law (Eq. 8).

    .. math::

        \\Phi = N \\ddot\\phi + \\dot N \\dot\\phi + K_n \\dot e_n, \\qquad
        \\dot e_n = N (\\dot\\phi - \\dot q)

    Returns:
        Φ (n,).
    """
    return N @ ddphi + Ndot @ dphi + Kn @ (N @ (dphi - dq))  # type: ignore[no-any-return]


def control_acceleration(Jpinv: Array, N: Array, Ndot: Array, ddx_c: Array, Jdotdq: Array, Phi: Array, dq: Array) -> Array:
    """The control acceleration (Eq. 4).

    .. math::

        \\ddot q_c = J^\\# (\\ddot x_c - \\dot J \\dot q) + N (\\Phi - \\dot N \\dot q)

    With J J# = I and J N = 0 this gives J q̈_c = ẍ_c − J̇ q̇ for every Φ: the null-space law
    cannot disturb the task.

    Returns:
        q̈_c (n,).
    """
    return Jpinv @ (ddx_c - Jdotdq) + N @ (Phi - Ndot @ dq)  # type: ignore[no-any-return]


def velocity_law(Jpinv: Array, N: Array, ref: Reference, x: Array, Kp: Array) -> Array:
    """The velocity controller's joint velocity command (Eq. 23).

    .. math::

        \\dot q_c = J^\\# (\\dot x_r + K_p e) + N \\dot\\phi, \\qquad e = r - x

    With perfect joint velocity tracking (q̇ = q̇_c) the task error obeys ė = −K_p e (e of
    :func:`task_error`; a pose task's ṙ is the desired [ṗ; ω]).

    Returns:
        q̇_c (n,).
    """
    dphi = ref.dphi if ref.dphi is not None else np.zeros(N.shape[0])
    return Jpinv @ (ref.dr + Kp @ task_error(ref.r, x)) + N @ dphi  # type: ignore[no-any-return]
