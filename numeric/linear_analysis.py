"""The task error dynamics as linear systems (Eq. 14, 19) and the sampled PD loop's stability region.

Under ideal combined control the task error obeys a linear, configuration-frozen ODE:

* Eq. 14, :math:`\\ddot e + K_d\\dot e + K_p e = J_t H_t^{-1}\\tau_{ext}`: a mass-free
  second-order system per task axis, whose input is the task-space acceleration the external
  torque causes;
* Eq. 19, with :math:`\\tau_{ext} = J_t^T F_0` (Eq. 18): the same system driven by the
  end-effector force through the arm's inverse task inertia :math:`J_t H_t^{-1} J_t^T`. Its
  steady state under a constant force is the static compliance
  :math:`e_\\infty = K_p^{-1} J_t H_t^{-1} J_t^T F_0`.

Sign convention (the paper's, Eq. 11): :math:`\\tau_{ext}` enters the model as
:math:`H\\ddot q + C\\dot q + g = \\tau - \\tau_{ext}`, so :math:`F_0` is the force the tool exerts
on the environment; a force ``f`` *acting on* the tool is ``F0 = -f``. With ``e = r - x``, a
positive ``F0`` makes ``e`` positive (the tool is pushed back along ``-F0``).

The sampled loop is in :mod:`numeric.sampled_loop`. Gains are checked here for every module:
a gain is a non-negative number (``k I``) or a symmetric positive semidefinite (m, m) matrix.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

import numpy as np

from symbolic.errors import GainError, StateError

from .model import NumericModel

if TYPE_CHECKING:
    import control

__all__ = [
    "as_gain_matrix",
    "task_error_system",
    "force_error_system",
    "task_error_modes",
    "inverse_task_inertia",
    "static_compliance",
    "force_response",
    "tracking_step_response",
]

Array = np.ndarray

# Relative tolerance for "symmetric" and "semidefinite" of a gain matrix the user passes: a
# matrix typed from decimals is symmetric to rounding, not bit for bit.
GAIN_SYMMETRY_RTOL = 1e-12


def as_gain_matrix(value: Any, size: int, name: str, *, positive: bool = False) -> Array:
    """A gain as a (size, size) matrix, checked.

    Args:
        value: a number ``k`` (meaning ``k I``) or a (size, size) symmetric matrix.
        size: the gain's dimension (m for K_p, K_d; n for K_n).
        name: the gain's name in messages (``"kp"``, ``"kn"``, ...).
        positive: require positive (definite) instead of non-negative (semidefinite).

    Raises:
        GainError: a negative, non-finite or wrongly shaped gain, naming the value and the rule.
    """
    rule = "positive" if positive else "non-negative"
    if isinstance(value, bool):
        raise GainError(f"{name} must be a {rule} number or a ({size}, {size}) matrix, got {value!r}")
    if np.isscalar(value):
        try:
            k = float(value)  # type: ignore[arg-type]
        except (TypeError, ValueError):
            raise GainError(f"{name} must be a {rule} number or a ({size}, {size}) matrix, got {value!r}") from None
        if not np.isfinite(k) or k < 0 or (positive and k == 0):
            raise GainError(f"{name} = {k!r} is not allowed: {name} must be a finite {rule} number")
        return k * np.eye(size)
    try:
        mat = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        raise GainError(f"{name} must be a {rule} number or a ({size}, {size}) matrix, got {value!r}") from None
    if mat.shape != (size, size):
        raise GainError(f"{name} must be a number or a ({size}, {size}) matrix, got shape {mat.shape}")
    if not np.isfinite(mat).all():
        raise GainError(f"{name} has non-finite entries: {mat.tolist()}")
    scale = max(float(np.abs(mat).max()), np.finfo(float).tiny)
    if np.abs(mat - mat.T).max() > GAIN_SYMMETRY_RTOL * scale:
        raise GainError(f"{name} must be symmetric, got {mat.tolist()}")
    lam_min = float(np.linalg.eigvalsh(0.5 * (mat + mat.T)).min())
    if lam_min < -GAIN_SYMMETRY_RTOL * scale or (positive and lam_min <= GAIN_SYMMETRY_RTOL * scale):
        definite = "positive definite" if positive else "positive semidefinite"
        raise GainError(f"{name} must be {definite}; its smallest eigenvalue is {lam_min!r} ({mat.tolist()})")
    return 0.5 * (mat + mat.T)


def task_error_system(kp: Any, kd: Any, m: int = 2, input_matrix: Array | None = None) -> control.StateSpace:
    """The task error dynamics of Eq. 14 as a state-space system.

    .. math::

        \\frac{d}{dt}\\begin{bmatrix} e \\\\ \\dot e \\end{bmatrix}
        = \\begin{bmatrix} 0 & I \\\\ -K_p & -K_d \\end{bmatrix}
          \\begin{bmatrix} e \\\\ \\dot e \\end{bmatrix}
        + \\begin{bmatrix} 0 \\\\ B \\end{bmatrix} u, \\qquad y = e,

    with :math:`u = J_t H_t^{-1}\\tau_{ext}` and ``B = I`` (Eq. 14), or ``u = F_0`` and
    ``B = J_t H_t^{-1} J_t^T`` (Eq. 19, see :func:`force_error_system`).

    Args:
        kp, kd: K_p (non-negative) and K_d (non-negative), numbers or (m, m) matrices.
        m: task dimension.
        input_matrix: B, (m, m); the identity when None.
    """
    if not isinstance(m, (int, np.integer)) or isinstance(m, bool) or m < 1:
        raise StateError(f"task dimension m must be a positive integer, got {m!r}")
    Kp = as_gain_matrix(kp, m, "kp")
    Kd = as_gain_matrix(kd, m, "kd")
    B = np.eye(m) if input_matrix is None else np.asarray(input_matrix, dtype=float)
    if B.shape != (m, m):
        raise StateError(f"input_matrix must have shape ({m}, {m}), got {B.shape}")
    A = np.block([[np.zeros((m, m)), np.eye(m)], [-Kp, -Kd]])
    # Imported here, not at the top: python-control pulls in SciPy's signal and Matplotlib
    # (~3 s), and as_gain_matrix, which numeric.stability and the closed loops import, needs none.
    import control

    return control.ss(A, np.vstack([np.zeros((m, m)), B]), np.hstack([np.eye(m), np.zeros((m, m))]), np.zeros((m, m)))


def inverse_task_inertia(model: NumericModel, q: Any) -> Array:
    """The arm's inverse task inertia :math:`J_t H_t^{-1} J_t^T` at q (Eq. 19's input matrix).

    Solved with a Cholesky factor of :math:`H_t` (symmetric positive definite), not an inverse.
    """
    import scipy.linalg

    H, J = model.H(q), model.J(q)
    nv = model.nv
    Jt = J[:, nv:]
    X = scipy.linalg.cho_solve(scipy.linalg.cho_factor(H[nv:, nv:]), Jt.T)
    M = Jt @ X
    return 0.5 * (M + M.T)


def force_error_system(model: NumericModel, q: Any, kp: Any, kd: Any) -> control.StateSpace:
    """Eq. 19 at a frozen configuration q: input F_0 (m,), output the task error e (m,).

    .. math:: \\ddot e + K_d\\dot e + K_p e = J_t H_t^{-1} J_t^T F_0
    """
    return task_error_system(kp, kd, model.m, inverse_task_inertia(model, q))


def task_error_modes(kp: Any, kd: Any, m: int = 2) -> dict[str, Array]:
    """Poles, natural frequencies and damping ratios of Eq. 14 (python-control's ``damp``).

    Per pole p, python-control's convention: :math:`\\omega = |p|`, :math:`\\zeta = -\\mathrm{Re}(p)/|p|`.
    For scalar gains each axis has :math:`s^2 + k_d s + k_p`; when underdamped
    (:math:`k_d < 2\\sqrt{k_p}`) that is :math:`\\omega_n = \\sqrt{k_p}`,
    :math:`\\zeta = k_d / (2\\sqrt{k_p})`; when overdamped the poles are real (ζ = 1 each) at
    :math:`-k_d/2 \\pm \\sqrt{k_d^2/4 - k_p}`.

    Returns:
        ``{"poles", "wn", "zeta"}`` arrays (2m each, python-control's order).
    """
    import control

    wn, zeta, poles = control.damp(task_error_system(kp, kd, m), doprint=False)
    return {"poles": np.asarray(poles), "wn": np.asarray(wn), "zeta": np.asarray(zeta)}


def static_compliance(model: NumericModel, q: Any, kp: Any) -> Array:
    """The static compliance of the task error to an end-effector force at q (Eq. 19, steady state).

    .. math:: e_\\infty = K_p^{-1} J_t H_t^{-1} J_t^T F_0

    Args:
        kp: K_p, positive (definite): with K_p singular there is no static equilibrium.

    Returns:
        (m, m) matrix in m/N (``e_inf = static_compliance(...) @ F0``).
    """
    Kp = as_gain_matrix(kp, model.m, "kp", positive=True)
    return np.linalg.solve(Kp, inverse_task_inertia(model, q))


def _times(t: Any) -> Array:
    try:
        arr = np.asarray(t, dtype=float)
    except (TypeError, ValueError):
        raise StateError(f"t must be a 1-D array of increasing times, got {t!r}") from None
    if arr.ndim != 1 or arr.size < 2:
        raise StateError(f"t must be a 1-D array of at least 2 times, got shape {arr.shape}")
    if not np.isfinite(arr).all() or arr[0] < 0 or np.any(np.diff(arr) <= 0):
        raise StateError("t must be finite, start at or after 0 (the step) and strictly increase")
    return arr


def _response(sys: control.StateSpace, x0: Array, u: Array, times: Array) -> Array:
    """Outputs at ``times`` of ẋ = Ax + Bu from x(0) = x0 under a constant u, exactly.

    One matrix exponential of the augmented matrix [[A, Bu], [0, 0]] per time, exact at any
    sample times (python-control's simulators want equally spaced times).
    """
    import scipy.linalg

    A, B, C = np.asarray(sys.A), np.asarray(sys.B), np.asarray(sys.C)
    k = A.shape[0]
    aug = np.zeros((k + 1, k + 1))
    aug[:k, :k] = A
    aug[:k, k] = B @ u
    E = scipy.linalg.expm(aug[None] * times[:, None, None])  # batched: ~50x faster than a loop
    return (E[:, :k, :k] @ x0 + E[:, :k, k]) @ C.T


def force_response(model: NumericModel, q: Any, F0: Any, kp: Any, kd: Any, t: Any) -> Array:
    """The task error after a step end-effector force F_0 applied at t = 0 (Eq. 19).

    The system starts at rest with zero error, J_t and H_t frozen at q (the prediction holds
    while the configuration moves little). See the module docstring for the sign of F_0.

    .. math:: \\ddot e + K_d\\dot e + K_p e = J_t H_t^{-1} J_t^T F_0\\,\\mathbb{1}(t)

    Args:
        q: configuration (n,).
        F0: force (m,) in N, the paper's sign (the tool's force on the environment).
        kp, kd: K_p, K_d (non-negative numbers or (m, m) matrices).
        t: sample times (s), strictly increasing, t[0] ≥ 0 (any spacing).

    Returns:
        (len(t), m) task error in m.
    """
    times = _times(t)
    F = np.asarray(F0, dtype=float)
    if F.shape != (model.m,) or not np.isfinite(F).all():
        raise StateError(f"F0 must be {model.m} finite floats, got {F0!r}")
    sys = force_error_system(model, q, kp, kd)
    return _response(sys, np.zeros(2 * model.m), F, times)


def tracking_step_response(kp: Any, kd: Any, step: Any, t: Any) -> Array:
    """The task error after a step of the reference r by ``step`` at t = 0 (Eq. 14, τ_ext = 0).

    A reference that jumps by ``step`` at t = 0 and is constant after it (ṙ = r̈ = 0 for
    t > 0) leaves the robot at rest with e(0⁺) = step, ė(0⁺) = 0, after which the error decays
    freely:
    :math:`\\ddot e + K_d\\dot e + K_p e = 0`.

    Returns:
        (len(t), m) task error.
    """
    times = _times(t)
    e0 = np.asarray(step, dtype=float)
    if e0.ndim != 1 or not np.isfinite(e0).all():
        raise StateError(f"step must be a 1-D array of finite floats, got {step!r}")
    m = e0.size
    sys = task_error_system(kp, kd, m)
    return _response(sys, np.concatenate([e0, np.zeros(m)]), np.zeros(m), times)
