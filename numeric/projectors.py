"""The weighted generalized inverse J# (Eq. 5), the null-space projector N (Eq. 6) and Ṅ.

.. math::

    J^\\# = W^{-1}J^T\\left(J W^{-1} J^T\\right)^{-1},\\qquad N = I - J^\\# J

Everything is computed by factorisations and solves, never explicit inverses: B = W⁻¹Jᵀ by the
weight's own solve (Cholesky of H, of H_t, of the scaled W), then J# = B M⁻¹ with
M = J W⁻¹ Jᵀ by a solve with the small m × m matrix M.

**Singularity policy.** M is symmetric positive semidefinite; its condition number κ(M) =
λ_max/λ_min (= κ(J W^{-1/2})²) measures how close J is to losing rank under the weight. A
solve with M loses about log10 κ digits, so above :data:`MAX_CONDITION` = 1/√ε ≈ 6.7·10⁷
fewer than half of the 16 digits of J# would be right, and J J# = I would hold only to ~√ε.
There the default raises :class:`SingularityError` with κ. ``max_condition`` moves the limit: a
real number > 1 (κ ≥ 1 always, so a limit of 1 or less would refuse every state), or ``math.inf``
for no limit (the checks sweep through singularities on purpose); anything else — 0, −1, NaN,
a string — is a :class:`GainError`. With ``damping=λ`` the damped
inverse J#_λ = B (M + λ² I)⁻¹ is used instead (λ in the units of √M); the result reports λ and
how far J J#_λ is from I, which in exact arithmetic is ‖λ²(M + λ²I)⁻¹‖₂ = λ²/(λ_min(M) + λ²).
A damped N is no longer a projector (N N ≠ N): that is the price of damping.

**Ṅ.** With B = W⁻¹Jᵀ, M_λ = J B + λ²I and d(W⁻¹)/dt = −W⁻¹ G W⁻¹ (G = Ẇ, see
:mod:`numeric.weights`):

.. math::

    \\dot B = W^{-1}(\\dot J^T - G B),\\qquad
    \\dot M = \\dot J B + J \\dot B,\\qquad
    \\dot J^\\# = (\\dot B - J^\\# \\dot M) M_\\lambda^{-1},\\qquad
    \\dot N = -(\\dot J^\\# J + J^\\# \\dot J).

(J̇# follows from differentiating J# M_λ = B; λ is constant.) Tests compare it with central
differences of N along q(t) = q + t q̇.

Every function accepts a single state or a stack (..., n, n) of states, so the controller's
per-step call and the checks' sweeps share the same code.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, Callable

import numpy as np
from scipy.linalg import lapack as _lapack

from symbolic.errors import GainError, SingularityError, StateError, WeightError

from .state import as_real_array
from .weights import PLATFORM_JOINTS, Weight, weight_by_name

__all__ = [
    "MAX_CONDITION",
    "MAX_DAMPING",
    "check_damping",
    "check_max_condition",
    "Projection",
    "generalized_inverse",
    "null_space_projector",
    "null_space_projector_dot",
    "projection",
    "project",
    "condition_number",
]

Array = np.ndarray
_EPS = float(np.finfo(float).eps)
# 1/√ε: beyond it a solve with M keeps fewer than half the digits of J# (see the module docstring).
MAX_CONDITION = 1.0 / math.sqrt(_EPS)
# λ² must stay finite (λ = 1e300 gives λ² = inf and a NaN condition number); a λ anywhere near
# this bound already makes J# ≈ 0, so it refuses nothing a controller could use.
MAX_DAMPING = 1e150


def _T(A: Array) -> Array:
    return A.swapaxes(-1, -2)


@dataclass(frozen=True)
class Projection:
    """J#, N and Ṅ at one state (or arrays over a stack of states).

    Attributes:
        Jpinv: (n, m) generalized inverse J# (damped if ``damping`` > 0).
        N: (n, n) null-space projector I − J#J.
        Ndot: (n, n) its time derivative, or None when J̇ was not given.
        condition_number: κ(J W⁻¹ Jᵀ), undamped: how close J is to a singularity.
        damping: the damping λ applied (0.0 when none).
        task_error: ‖I − J J#‖₂ in exact arithmetic, λ²/(λ_min(JW⁻¹Jᵀ) + λ²); 0 undamped.
        weight: the weight's name.
    """

    Jpinv: Array
    N: Array
    Ndot: Array | None
    condition_number: Any
    damping: float
    task_error: Any
    weight: str


def check_max_condition(max_condition: Any) -> float:
    """``max_condition`` as a float: a real number > 1, or ``math.inf`` for no limit.

    Raises:
        GainError: anything else (0, −1, NaN, 1, a string, a boolean), naming the value.
    """
    if isinstance(max_condition, (int, float, np.integer, np.floating)) and not isinstance(max_condition, bool):
        try:
            limit = float(max_condition)
        except OverflowError:  # an int beyond float range: no limit
            limit = math.inf
        if limit > 1.0:  # NaN is not
            return limit
    raise GainError(
        f"max_condition must be a number > 1 (a condition number; math.inf for no limit), got {max_condition!r}"
    )


def check_damping(damping: Any) -> float:
    """``damping`` as λ: None → 0.0 (no damping), else a real number in [0, :data:`MAX_DAMPING`].

    Raises:
        GainError: anything else (negative, NaN, inf, above the bound, a string, a boolean, a
            complex number).
    """
    if damping is None:
        return 0.0
    rule = f"damping must be None or a number in [0, {MAX_DAMPING:g}] (λ² is added to J W⁻¹ Jᵀ)"
    if isinstance(damping, bool) or not isinstance(damping, (int, float, np.floating, np.integer)):
        raise GainError(f"{rule}, got {damping!r}")
    try:
        lam = float(damping)
    except OverflowError:  # an int beyond float range
        lam = math.inf
    if not 0.0 <= lam <= MAX_DAMPING:  # also NaN
        raise GainError(f"{rule}, got {damping!r}")
    return lam


def _eig_extremes(M: Array) -> tuple[Array, Array]:
    """Smallest and largest eigenvalue of symmetric M (closed form for 2 × 2: the common case)."""
    if M.shape == (2, 2):
        # One 2 × 2 matrix: Python floats are several times faster than 0-d arrays.
        (a, b), (_, d) = M.tolist()
        mean, rad = 0.5 * (a + d), math.hypot(0.5 * (a - d), b)
        hi_f = mean + rad
        return ((a * d - b * b) / hi_f if hi_f > 0 else mean - rad), hi_f  # type: ignore[return-value]
    if M.shape[-1] == 2:
        a, b, d = M[..., 0, 0], M[..., 0, 1], M[..., 1, 1]
        mean = 0.5 * (a + d)
        rad = np.hypot(0.5 * (a - d), b)
        hi = mean + rad
        # λ_min = det / λ_max keeps its relative accuracy when λ_min ≪ λ_max (no cancellation).
        lo = np.where(hi > 0, (a * d - b * b) / np.where(hi > 0, hi, 1.0), mean - rad)
        return lo, hi
    lam = np.linalg.eigvalsh(M)
    return lam[..., 0], lam[..., -1]


def condition_number(M: Array) -> Any:
    """κ = λ_max/λ_min of symmetric positive semidefinite M (inf where λ_min ≤ 0)."""
    lo, hi = _eig_extremes(M)
    with np.errstate(divide="ignore", invalid="ignore"):
        kappa = np.where(lo > 0, hi / np.where(lo > 0, lo, 1.0), np.inf)
    return float(kappa) if np.ndim(kappa) == 0 else kappa


def _inverse_from_B(
    J: Array, B: Array, lam: float, max_condition: float, label: str
) -> tuple[Array, Callable[[Array], Array], Any, Any]:
    """J# = B (J B + λ²I)⁻¹ with the singularity policy; returns J#, X ↦ M_λ⁻¹X, κ(M), ‖I − J J#‖₂."""
    m = J.shape[-2]
    M = J @ B
    M = 0.5 * (M + _T(M))  # symmetric in exact arithmetic; make the rounding symmetric too
    if m != 2 and not np.isfinite(M).all():  # LAPACK's eigensolver fails on NaN; the 2 × 2 form passes it on
        raise StateError(f"J W⁻¹ Jᵀ under the {label} weight is not finite: J or the weight has a NaN or infinite entry")
    lo_a, hi_a = _eig_extremes(M)
    lo: Any = lo_a
    lam2 = lam * lam
    worst: float
    if M.ndim == 2:
        # One state (the controller's step): plain floats, no array machinery.
        lo, hi = float(lo_a), float(hi_a)
        if not math.isfinite(hi):  # NaN or inf anywhere in J or W⁻¹ reaches λ_max
            raise StateError(f"J W⁻¹ Jᵀ under the {label} weight is not finite: J or the weight has a NaN or infinite entry")
        kappa: Any = hi / lo if lo > 0 else math.inf
        worst = (hi + lam2) / (lo + lam2) if lo + lam2 > 0 else math.inf
        err: Any = lam2 / (lo + lam2) if lam else 0.0
        where = ""
    else:
        if not np.isfinite(hi_a).all():
            where = f" at state {np.unravel_index(int(np.argmax(~np.isfinite(hi_a))), hi_a.shape)}"
            raise StateError(f"J W⁻¹ Jᵀ under the {label} weight is not finite{where}: J or the weight has a NaN or infinite entry")
        with np.errstate(divide="ignore", invalid="ignore"):
            kappa = np.where(lo > 0, hi_a / np.where(lo > 0, lo, 1.0), np.inf)
            kappa_d = np.where(lo + lam2 > 0, (hi_a + lam2) / np.where(lo + lam2 > 0, lo + lam2, 1.0), np.inf)
            err = lam2 / (lo + lam2) if lam else np.zeros_like(lo)
        kappa_d = np.where(np.isnan(kappa_d), np.inf, kappa_d)
        worst = float(np.max(kappa_d))
        where = f" at state {np.unravel_index(int(np.argmax(kappa_d)), kappa_d.shape)}"
    if not worst <= max_condition:  # also catches NaN
        what = f"J W⁻¹ Jᵀ + λ²I (damping λ={lam:g})" if lam else "J W⁻¹ Jᵀ"
        raise SingularityError(
            f"{what} under the {label} weight has condition number {worst:.3g}{where}, above the limit "
            f"{max_condition:.3g}: J is (nearly) singular there. Pass damping=λ > 0 for a damped inverse, "
            f"or a larger max_condition to accept the lost digits",
            condition_number=worst,
        )
    Md = M + lam2 * np.eye(m) if lam else M
    if Md.ndim == 2:
        solve_M = _spd_solver(Md, label)
    else:
        def solve_M(X: Array) -> Array:
            return np.linalg.solve(Md, X)
    Jpinv = _T(solve_M(_T(B)))
    return Jpinv, solve_M, kappa, err


def _spd_solver(Md: Array, label: str) -> Callable[[Array], Array]:
    """X ↦ M_λ⁻¹X by a Cholesky factorisation of the small SPD matrix M_λ (LAPACK, one state)."""
    L, info = _lapack.dpotrf(Md, lower=1, clean=1)
    if info != 0:
        raise SingularityError(f"J W⁻¹ Jᵀ under the {label} weight is singular (not positive definite)", condition_number=math.inf)
    return lambda X: _lapack.dpotrs(L, X, lower=1)[0]


def _check_J(J: Any, n: int | None = None, name: str = "J") -> Array:
    """J as a real float array of shape (..., m, n) with 1 <= m <= n; StateError otherwise."""
    if not isinstance(J, np.ndarray) or J.ndim < 2:
        raise StateError(f"{name} must be an (m, n) array or a stack (..., m, n); got {type(J).__name__} {np.shape(J)}")
    J = as_real_array(J, name)
    if n is not None and J.shape[-1] != n:
        raise StateError(f"{name} has {J.shape[-1]} columns but the weight is {n} × {n}")
    if not 0 < J.shape[-2] <= J.shape[-1]:
        raise StateError(f"{name} is {J.shape[-2]} × {J.shape[-1]}: a generalized inverse needs 1 <= m <= n")
    return J


def _check_square(A: Any, name: str, error: type[Exception], like: Array | None = None) -> Array:
    """A as a real float (..., n, n) array (of ``like``'s shape when given); ``error`` otherwise."""
    A = as_real_array(A, name, error)
    if A.ndim < 2 or A.shape[-1] != A.shape[-2] or A.shape[-1] == 0:
        raise error(f"{name} must be an (n, n) matrix or a stack (..., n, n); got shape {A.shape}")
    if like is not None and A.shape != like.shape:
        raise error(f"{name} has shape {A.shape} but must have shape {like.shape}")
    return A


def generalized_inverse(
    J: Array, W_inv: Array, damping: float | None = None, max_condition: float = MAX_CONDITION
) -> Array:
    """Eq. 5: J# = W⁻¹Jᵀ(JW⁻¹Jᵀ)⁻¹ for an explicit W⁻¹ (damped: (JW⁻¹Jᵀ + λ²I)⁻¹).

    .. math::

        J^\\# = W^{-1}J^T\\left(J W^{-1} J^T\\right)^{-1}

    Args:
        J: (m, n) task Jacobian (or a stack).
        W_inv: (n, n) symmetric positive semidefinite W⁻¹ (e.g. ``weight.inverse(H)``).
        damping: None for the exact inverse; λ >= 0 for the damped one.
        max_condition: the condition number of J W⁻¹ Jᵀ above which to raise.

    Raises:
        SingularityError: κ(J W⁻¹ Jᵀ + λ²I) > max_condition; it carries the condition number.
        GainError: damping negative or not finite; max_condition not a number > 1.
        StateError, WeightError: J or W⁻¹ not real arrays of matching shapes, or not finite.
    """
    W_inv = _check_square(W_inv, "W_inv", WeightError)
    J = _check_J(J, W_inv.shape[-1])
    lam = check_damping(damping)
    limit = check_max_condition(max_condition)
    B = W_inv @ _T(J)
    return _inverse_from_B(J, B, lam, limit, "given")[0]


def null_space_projector(J: Array, Jpinv: Array) -> Array:
    """Eq. 6: N = I − J#J, the projector onto the null space of J along the range of J#.

    .. math::

        N = I - J^\\# J
    """
    J = _check_J(J)
    Jpinv = as_real_array(Jpinv, "J#")
    if Jpinv.shape != _T(J).shape:
        raise StateError(f"J# has shape {Jpinv.shape} but J is {J.shape}: J# must be its transpose's shape")
    n = J.shape[-1]
    return np.eye(n) - Jpinv @ J


def _ndot(J: Array, Jdot: Array, Jpinv: Array, B: Array, Bdot: Array, solve_M: Callable[[Array], Array]) -> Array:
    """Ṅ = −(J̇#J + J#J̇) with J̇# = (Ḃ − J#(J̇B + JḂ)) M_λ⁻¹ (module docstring)."""
    Mdot = Jdot @ B + J @ Bdot
    Jpinv_dot = _T(solve_M(_T(Bdot - Jpinv @ Mdot)))
    return -(Jpinv_dot @ J + Jpinv @ Jdot)


def null_space_projector_dot(
    J: Array,
    Jdot: Array,
    Jpinv: Array,
    W_inv: Array,
    W_inv_dot: Array,
    damping: float | None = None,
) -> Array:
    """Ṅ from J, J̇, J# and an explicit W⁻¹ with its derivative d(W⁻¹)/dt.

    .. math::

        \\dot N = -(\\dot J^\\# J + J^\\# \\dot J),\\qquad
        \\dot J^\\# = (\\dot B - J^\\#(\\dot J B + J\\dot B))(J B + \\lambda^2 I)^{-1},\\quad
        B = W^{-1}J^T,\\ \\dot B = \\tfrac{d}{dt}(W^{-1})J^T + W^{-1}\\dot J^T

    Args:
        J, Jdot: (m, n) task Jacobian and its time derivative.
        Jpinv: the (damped) J# that goes with them (same ``damping``).
        W_inv, W_inv_dot: W⁻¹ and d(W⁻¹)/dt (e.g. ``weight.inverse_dot(H, Hdot)``).
        damping: the λ J# was computed with (None or 0 for none).
    """
    lam = check_damping(damping)
    W_inv = _check_square(W_inv, "W_inv", WeightError)
    W_inv_dot = _check_square(W_inv_dot, "W_inv_dot", WeightError, like=W_inv)
    J = _check_J(J, W_inv.shape[-1])
    Jdot = _check_J(Jdot, W_inv.shape[-1], "Jdot")
    Jpinv = as_real_array(Jpinv, "J#")
    if Jdot.shape != J.shape or Jpinv.shape != _T(J).shape:
        raise StateError(f"J {J.shape}, J̇ {Jdot.shape} and J# {Jpinv.shape} do not match: J̇ is J's shape, J# its transpose's")
    B = W_inv @ _T(J)
    Bdot = W_inv_dot @ _T(J) + W_inv @ _T(Jdot)
    Md = J @ B
    Md = 0.5 * (Md + _T(Md))
    if lam:
        Md = Md + lam * lam * np.eye(J.shape[-2])
    return _ndot(J, Jdot, Jpinv, B, Bdot, lambda X: np.linalg.solve(Md, X))


def projection(
    weight: Weight,
    H: Array,
    J: Array,
    Jdot: Array | None = None,
    Hdot: Array | None = None,
    nv: int = PLATFORM_JOINTS,
    damping: float | None = None,
    max_condition: float = MAX_CONDITION,
) -> Projection:
    """J#, N (and Ṅ when J̇ is given) from model terms already evaluated.

    Args:
        weight: the generalized-inverse weight.
        H: (n, n) inertia matrix (or a stack).
        J: (m, n) task Jacobian.
        Jdot: (m, n) J̇, for Ṅ; None to skip Ṅ.
        Hdot: (n, n) Ḣ, needed for Ṅ unless the weight is constant.
        nv: platform joints (block v).
        damping: None (raise near a singularity) or λ >= 0 (damped inverse).
        max_condition: see the module's singularity policy.

    Raises:
        SingularityError: κ(J W⁻¹ Jᵀ + λ²I) > max_condition.
        WeightError: the weight is not positive definite at this state, or H is not a real
            (n, n) array.
        StateError: J, J̇ not real arrays of the right shapes, or not finite.
        GainError: damping or max_condition out of range.
    """
    if not isinstance(weight, Weight):
        raise WeightError(f"weight must be a numeric.weights.Weight, got {type(weight).__name__}")
    H = _check_square(H, "H", WeightError)
    J = _check_J(J, H.shape[-1])
    lam = check_damping(damping)
    limit = check_max_condition(max_condition)
    solve: Callable[[Array], Array] = weight.factor(H, nv)
    B = solve(_T(J))
    Jpinv, solve_M, kappa, err = _inverse_from_B(J, B, lam, limit, weight.name)
    N = np.eye(J.shape[-1]) - Jpinv @ J
    Ndot = None
    if Jdot is not None:
        Jdot = _check_J(Jdot, H.shape[-1], "Jdot")
        if Jdot.shape != J.shape:
            raise StateError(f"Jdot has shape {Jdot.shape} but J has shape {J.shape}")
        if Hdot is not None:
            Hdot = _check_square(Hdot, "Hdot", WeightError, like=H)
        if weight.constant:
            Bdot = solve(_T(Jdot))
        else:
            if Hdot is None:
                raise StateError(f"Ṅ under the {weight.name} weight needs Ḣ: pass Hdot")
            Bdot = solve(_T(Jdot) - weight.rate(H, Hdot, nv) @ B)
        Ndot = _ndot(J, Jdot, Jpinv, B, Bdot, solve_M)
    return Projection(Jpinv=Jpinv, N=N, Ndot=Ndot, condition_number=kappa, damping=lam, task_error=err, weight=weight.name)


def project(
    model: Any,
    weight: "Weight | str",
    q: Any,
    dq: Any,
    damping: float | None = None,
    max_condition: float = MAX_CONDITION,
) -> Projection:
    """J#, N and Ṅ of a robot model at (q, q̇): the controllers' per-step call.

    Args:
        model: a :class:`numeric.NumericModel`.
        weight: a :class:`~numeric.weights.Weight` or a weight's name.
        q, dq: joint positions and speeds, 1-D arrays of n floats.
        damping: None (raise :class:`SingularityError` near a singularity) or λ >= 0.
        max_condition: see the module's singularity policy.
    """
    if not isinstance(weight, Weight):
        weight = weight_by_name(weight)
    H = model.H(q)
    J = model.J(q)
    Jdot = model.Jdot(q, dq)
    Hdot = None if weight.constant else model.Hdot(q, dq)
    return projection(weight, H, J, Jdot, Hdot, model.nv, damping, max_condition)


def _explicit_baseline(model: Any, weight: Weight, q: Array, dq: Array, h: float = 1e-6) -> tuple[Array, Array, Array]:
    """The textbook way, for the bench only: explicit inverses, Ṅ by central differences."""

    def n_at(x: Array) -> tuple[Array, Array]:
        H, J = model.H(x), model.J(x)
        A = weight.inverse(H, model.nv) if not weight.invertible else np.linalg.inv(weight.matrix(H, model.nv))
        Jp = A @ J.T @ np.linalg.inv(J @ A @ J.T)
        return Jp, np.eye(model.n) - Jp @ J

    Jp, N = n_at(q)
    Ndot = (n_at(q + h * dq)[1] - n_at(q - h * dq)[1]) / (2 * h)
    return Jp, N, Ndot


def bench_project(robot: Any = "paper", calls: int = 2000, seed: int = 0) -> dict[str, Any]:
    """Median µs of :func:`project` (J#, N, analytic Ṅ) per weight, beside the textbook baseline
    (explicit inverses, Ṅ by central differences), measured in the same run at the same states."""
    import time

    from .model import load_model
    from .weights import WEIGHTS

    model = load_model(robot)
    rng = np.random.default_rng(seed)
    Q = rng.uniform(-np.pi, np.pi, (calls, model.n))
    DQ = rng.uniform(-1.0, 1.0, (calls, model.n))
    out: dict[str, Any] = {}
    for name in WEIGHTS:
        w = weight_by_name(name)
        ours, base = np.empty(calls), np.empty(calls)
        for i in range(calls):
            t0 = time.perf_counter_ns()
            project(model, w, Q[i], DQ[i], max_condition=np.inf)
            t1 = time.perf_counter_ns()
            _explicit_baseline(model, w, Q[i], DQ[i])
            t2 = time.perf_counter_ns()
            ours[i], base[i] = (t1 - t0) / 1e3, (t2 - t1) / 1e3
        out[name] = {"project_us": float(np.median(ours)), "baseline_us": float(np.median(base)),
                     "ratio": float(np.median(base) / np.median(ours))}
    return out
