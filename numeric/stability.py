"""Lyapunov bounds on the null-space gain K_n (Eq. 16–17).

With τ_ext = 0 the null-space error obeys :math:`N(\\ddot e_n + K_n\\dot e_n) = 0` (Eq. 16) and
:math:`\\dot e_n = N\\dot e_n` lies in range(N) = null(J). For :math:`v = \\frac12\\dot e_n^T W\\dot e_n`,
using :math:`\\dot e_n = N\\dot e_n` and :math:`N^T W = W N` (Eq. 17):

.. math::

    \\dot v = -\\dot e_n^T\\left(W K_n - \\tfrac12 \\dot W\\right)\\dot e_n .

Only the symmetric part :math:`S = \\frac12(W K_n + K_n^T W) - \\frac12\\dot W` enters the quadratic
form, so v decreases strictly when S is positive definite (**full** test). Since
:math:`\\dot e_n` never leaves null(J), S need only be positive definite on null(J)
(**null** test): with B an n × (n−m) basis of null(J) that is W-orthonormal
(:math:`B^T W B = I`), :math:`\\dot e_n = B z`, :math:`v = \\frac12|z|^2` and

.. math:: \\dot v = -z^T B^T S B\\, z \\le -2\\lambda_{\\min}(B^T S B)\\, v,

so :math:`v(t) \\le v(0)\\,e^{-2\\lambda t}` with λ the smallest :math:`\\lambda_{\\min}(B^T S B)` along
the way (on all of R^n: :math:`\\lambda_{\\min}(L^{-1} S L^{-T})`, :math:`W = L L^T`).

**K_n = k_n I.** :math:`S = k_n W - \\frac12\\dot W` (symmetric), positive definite iff

.. math:: k_n > \\tfrac12\\lambda_{\\max}(\\dot W, W) = \\tfrac12\\lambda_{\\max}(W^{-1}\\dot W),

the largest eigenvalue of the symmetric-definite pencil :math:`\\dot W u = \\lambda W u`. W⁻¹Ẇ is
not symmetric, but it is similar to :math:`L^{-1}\\dot W L^{-T}`, so its eigenvalues are real and
are the pencil's: the wording "½ λ_max(W⁻¹Ẇ)" holds when λ means an eigenvalue. (Read as the
largest eigenvalue of the symmetric part of W⁻¹Ẇ, or its norm, it is a different, wrong number.)
The null bound is :math:`\\frac12\\lambda_{\\max}(B^T\\dot W B)`; by interlacing it never exceeds
the full one.

**The selection weight (Eq. 21).** W does not exist, so v and Eq. 17 are undefined. The
structure gives a cascade instead. J# has zero platform rows, so N's platform rows are
[I 0]: :math:`\\dot e_{n,v} = \\dot\\phi_v - \\dot q_v` and Eq. 16 gives
:math:`\\ddot e_{n,v} = -k_n\\dot e_{n,v}` — the platform's null error decays as
:math:`e^{-k_n t}` for every k_n > 0, with no bound. The arm's self-motion error
:math:`\\xi = N_{tt}\\dot e_{n,t}` (N_tt = I − J_t#J_t, the arm's H_t-weighted projector) lies in
null(J_t) and, once the platform error has gone (exactly, if it starts at 0), obeys the fixed-base
arm's Eq. 16 with the inertia weight H_t. With :math:`v_t = \\frac12\\xi^T H_t\\xi` the argument
above goes through on the arm alone:

.. math:: \\dot v_t = -\\xi^T\\left(H_t K_{n,t} - \\tfrac12\\dot H_t\\right)\\xi ,

so the bounds are those of the pencil :math:`(\\dot H_t, H_t)`: on null(J_t) ("null") and on the
whole arm space ("full", :math:`\\frac12\\lambda_{\\max}(H_t^{-1}\\dot H_t)`). These are also the
bounds of the Moore–Penrose stand-in :math:`W^+ = I_t H_t I_t^T` on range(W⁻¹), and the
ε → 0 limit of the invertible weights :math:`W_\\epsilon = \\mathrm{diag}(I/\\epsilon, H_t)`
(whose J# tends to Eq. 21's). The argument needs K_n block-diagonal in (v, t).

:func:`kn_bounds` takes the supremum over joint speeds exactly: Ẇ is linear in q̇, and
λ_max of a symmetric matrix is convex, so the largest bound over the box |q̇_i| ≤ q̇_max is at
one of its vertices; each vertex and its negative are evaluated by one eigendecomposition.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from symbolic.errors import SingularityError, StateError, WeightError

from .linear_analysis import as_gain_matrix
from .model import NumericModel
from .projectors import MAX_CONDITION
from .speed_box import box_supremum
from .weights import SelectionWeight, Weight, spd_factor, weight_by_name

__all__ = [
    "LyapunovMetric",
    "lyapunov_metric",
    "null_basis",
    "kn_bound_full",
    "kn_bound_null",
    "kn_decay_rate",
    "lyapunov_value",
    "bounds_at",
    "bounds_along",
    "kn_bounds",
    "configurations",
]

Array = np.ndarray
# States per vectorised block in kn_bounds (bounds memory at ~ block · vertices · n² doubles).
BLOCK = 1024


def _T(A: Array) -> Array:
    return np.swapaxes(A, -1, -2)


@dataclass(frozen=True)
class LyapunovMetric:
    """The metric of the Lyapunov function at a state (or a stack of states).

    Attributes:
        M: W, or H_t for the selection weight (…, k, k).
        Mdot: Ẇ, or Ḣ_t (…, k, k).
        J: the Jacobian whose null space the error lives in: J, or J_t (…, m, k).
        joints: the joint indices the metric acts on (all, or the arm's).
    """

    M: Array
    Mdot: Array
    J: Array
    joints: slice


def _as_weight(weight: "Weight | str") -> Weight:
    return weight if isinstance(weight, Weight) else weight_by_name(weight)


def lyapunov_metric(weight: "Weight | str", H: Array, Hdot: Array, J: Array, nv: int) -> LyapunovMetric:
    """W, Ẇ and J for an invertible weight; H_t, Ḣ_t and J_t for the selection weight.

    Raises:
        WeightError: a singular weight other than Eq. 21's (the argument needs W, see module).
    """
    w = _as_weight(weight)
    if isinstance(w, SelectionWeight):
        t = slice(nv, None)
        if H.shape[-1] - nv < J.shape[-2]:
            raise SingularityError(
                f"the selection weight needs J_t of full row rank, but the arm has {H.shape[-1] - nv} joints "
                f"for a task of dimension {J.shape[-2]}: J_t H_t⁻¹ J_tᵀ is singular at every state",
                condition_number=np.inf,
            )
        return LyapunovMetric(H[..., t, t], Hdot[..., t, t], J[..., :, t], t)
    if not w.invertible:
        raise WeightError(
            f"the {w.name} weight has no W, so v = ½ ė_nᵀ W ė_n (Eq. 17) does not exist; the cascade "
            "argument is derived for the selection weight (Eq. 21) only"
        )
    w.factor(H, nv)  # the weight's own positive-definiteness check, with its own message
    return LyapunovMetric(w.matrix(H, nv), w.rate(H, Hdot, nv), J, slice(None))


def _whitened(L: Array, X: Array) -> Array:
    """L⁻¹ X L⁻ᵀ for lower-triangular L (stacks)."""
    Y = np.linalg.solve(L, X)
    return np.linalg.solve(L, _T(Y))


def null_basis(J: Array, M: Array) -> Array:
    """An M-orthonormal basis B of null(J) (BᵀMB = I), (…, k, k − m).

    null(J) = range(N) for every weight under which J W⁻¹ Jᵀ is invertible, so B does not
    depend on the weight except through the metric M.

    Raises:
        SingularityError: J is (nearly) rank deficient: κ(J Jᵀ) above projectors.MAX_CONDITION.
    """
    m, k = J.shape[-2], J.shape[-1]
    _u, s, vt = np.linalg.svd(J)
    with np.errstate(divide="ignore"):
        kappa = np.where(s[..., -1] > 0, (s[..., 0] / s[..., -1]) ** 2, np.inf)
    if not np.all(kappa <= MAX_CONDITION):
        worst = float(np.max(kappa))
        raise SingularityError(
            f"the task Jacobian is singular (κ(J Jᵀ) = {worst:.3g} > {MAX_CONDITION:.3g}): null(J) has no "
            f"dimension-{k - m} basis there",
            condition_number=worst,
        )
    Z = _T(vt[..., m:, :])
    C = _T(Z) @ M @ Z
    Lc = np.linalg.cholesky(0.5 * (C + _T(C)))
    return _T(np.linalg.solve(Lc, _T(Z)))


def kn_bound_full(M: Array, Mdot: Array) -> Any:
    """½ λ_max of the pencil (Ẇ, W): K_n = k_n I satisfies the full test iff k_n exceeds it.

    .. math:: k_n > \\tfrac12\\lambda_{\\max}(W^{-1}\\dot W)
    """
    L = spd_factor(M, lambda: "the Lyapunov metric W")
    lam = np.linalg.eigvalsh(_whitened(L, Mdot))[..., -1]
    return 0.5 * lam if np.ndim(lam) else 0.5 * float(lam)


def kn_bound_null(M: Array, Mdot: Array, J: Array) -> Any:
    """½ λ_max(BᵀẆB), B a W-orthonormal basis of null(J): the bound on the null space.

    .. math:: k_n > \\tfrac12\\lambda_{\\max}(B^T \\dot W B),\\qquad B^T W B = I,\\ J B = 0

    For an empty null space (k = m) there is nothing to destabilise: −inf.
    """
    if J.shape[-1] == J.shape[-2]:
        return -np.inf if M.ndim == 2 else np.full(M.shape[:-2], -np.inf)
    B = null_basis(J, M)
    lam = np.linalg.eigvalsh(_T(B) @ Mdot @ B)[..., -1]
    return 0.5 * lam if np.ndim(lam) else 0.5 * float(lam)


def kn_decay_rate(M: Array, Mdot: Array, Kn: Array, J: Array | None = None) -> Any:
    """The definiteness test for a matrix K_n: λ_min of the symmetric part of W K_n − ½Ẇ.

    In W-orthonormal coordinates (B on null(J) when J is given, else L⁻ᵀ with W = LLᵀ):

    .. math:: \\lambda = \\lambda_{\\min}\\left(B^T\\left[\\tfrac12(W K_n + K_n^T W) - \\tfrac12\\dot W\\right]B\\right)

    λ > 0 is the test; then v̇ ≤ −2λv. For K_n = k_n I, λ = k_n − (the matching bound).

    Args:
        Kn: (k, k) gain in the metric's joints (for the selection weight, the arm block).
    """
    S = 0.5 * (M @ Kn + _T(Kn) @ M) - 0.5 * Mdot
    if J is None:
        L = spd_factor(M, lambda: "the Lyapunov metric W")
        R = _whitened(L, S)
    elif J.shape[-1] == J.shape[-2]:
        return np.inf if M.ndim == 2 else np.full(M.shape[:-2], np.inf)
    else:
        B = null_basis(J, M)
        R = _T(B) @ S @ B
    lam = np.linalg.eigvalsh(0.5 * (R + _T(R)))[..., 0]
    return lam if np.ndim(lam) else float(lam)


def _kn_block(Kn: Any, n: int, metric: LyapunovMetric) -> Array:
    """K_n (n, n) checked, and its block in the metric's joints (block-diagonal required there)."""
    K = as_gain_matrix(Kn, n, "kn")
    j = metric.joints
    if j != slice(None):
        mask = np.zeros((n, n), dtype=bool)
        mask[j, :] = True
        mask[:, j] = True
        mask[j, j] = False
        if np.any(K[mask] != 0):
            raise StateError(
                "under the selection weight the Lyapunov argument needs K_n block-diagonal in (platform, arm); "
                f"got off-diagonal blocks in {K.tolist()}"
            )
    return K[j, j]


def lyapunov_value(
    weight: "Weight | str", H: Array, Hdot: Array, J: Array, N: Array, e_n_dot: Array, Kn: Any, nv: int
) -> tuple[float, float]:
    """v and its predicted rate at one state for the null-space error ė_n (τ_ext = 0).

    Invertible W: :math:`v = \\frac12\\dot e_n^T W\\dot e_n`,
    :math:`\\dot v = -\\dot e_n^T(W K_n - \\frac12\\dot W)\\dot e_n` (Eq. 17).
    Selection weight: :math:`\\xi = N_{tt}\\dot e_{n,t}`, :math:`v_t = \\frac12\\xi^T H_t\\xi`,
    :math:`\\dot v_t = -\\xi^T(H_t K_{n,t} - \\frac12\\dot H_t)\\xi`, exact while
    :math:`\\dot e_{n,v} = 0` (module docstring).
    """
    metric = lyapunov_metric(weight, H, Hdot, J, nv)
    K = _kn_block(Kn, H.shape[-1], metric)
    j = metric.joints
    x = N[j, j] @ e_n_dot[j] if j != slice(None) else e_n_dot
    v = 0.5 * float(x @ metric.M @ x)
    rate = -float(x @ (metric.M @ K - 0.5 * metric.Mdot) @ x)
    return v, rate


def _states(model: NumericModel, q: Any, dq: Any) -> tuple[Array, Array]:
    Q, DQ = np.asarray(q, dtype=float), np.asarray(dq, dtype=float)
    if Q.ndim != 2 or Q.shape[1] != model.n or DQ.shape != Q.shape:
        raise StateError(f"qs and dqs must both have shape (T, {model.n}); got {Q.shape} and {DQ.shape}")
    return Q, DQ


def bounds_along(model: NumericModel, weight: "Weight | str", qs: Any, dqs: Any) -> dict[str, Any]:
    """The K_n = k_n I bounds at each state of a trajectory, and their suprema.

    Returns:
        ``{"full": (T,), "null": (T,), "sup_full": float, "sup_null": float}``.
    """
    Q, DQ = _states(model, qs, dqs)
    H = np.array([model.H(q) for q in Q])
    Hd = np.array([model.Hdot(q, dq) for q, dq in zip(Q, DQ)])
    J = np.array([model.J(q) for q in Q])
    metric = lyapunov_metric(weight, H, Hd, J, model.nv)
    full = np.asarray(kn_bound_full(metric.M, metric.Mdot))
    null = np.asarray(kn_bound_null(metric.M, metric.Mdot, metric.J))
    return {"full": full, "null": null, "sup_full": float(full.max()), "sup_null": float(null.max())}


def bounds_at(model: NumericModel, weight: "Weight | str", q: Any, dq: Any) -> dict[str, float]:
    """The K_n = k_n I bounds at one state: ``{"full": ..., "null": ...}``."""
    out = bounds_along(model, weight, np.atleast_2d(np.asarray(q, dtype=float)), np.atleast_2d(np.asarray(dq, dtype=float)))
    return {"full": float(out["full"][0]), "null": float(out["null"][0])}


def configurations(model: NumericModel, count: int, seed: int = 0) -> Array:
    """``count`` seeded random configurations, uniform within :func:`numeric.joint_limits.position_ranges`
    (planar: x, y in [−1, 1] m, yaw in [−π, π], arm joints within their limits or [−π, π])."""
    from .joint_limits import position_ranges

    if isinstance(count, bool) or not isinstance(count, (int, np.integer)) or count < 1:
        raise StateError(f"states must be a positive number of configurations or an (S, n) array, got {count!r}")
    rng = np.random.default_rng(seed)
    lo, hi = position_ranges(model.spec)
    return lo + (hi - lo) * rng.random((int(count), model.n))


def _positive_number(value: Any) -> bool:
    """A finite real number > 0 (not a bool, not a string)."""
    if isinstance(value, bool) or not isinstance(value, (int, float, np.integer, np.floating)):
        return False
    return bool(np.isfinite(value) and value > 0)


def _weights(weight: Any) -> list[Weight]:
    if isinstance(weight, (str, Weight)):
        return [_as_weight(weight)]
    try:
        items = list(weight)
    except TypeError:
        raise WeightError(f"weight must be a weight, a weight's name or a sequence of them, got {weight!r}") from None
    return [_as_weight(w) for w in items]


def _block_sup(metric: LyapunovMetric, basis: Array, dq_max: float, rng: np.random.Generator) -> tuple[Any, ...]:
    """Per state: the full and null suprema over the speed box (as λ, not yet halved) and speeds."""
    # Ẇ(q, q̇) = Σ_i q̇_i Ẇ(q, e_i) is linear in q̇, so whiten (or restrict) the per-joint rates
    # once per state; the per-vertex work is then one eigvalsh.
    L = spd_factor(metric.M, lambda: "the Lyapunov metric W")[:, None]
    full = box_supremum(_whitened(L, basis), dq_max, rng)
    if metric.J.shape[-1] > metric.J.shape[-2]:
        B = null_basis(metric.J, metric.M)[:, None]
        null = box_supremum(_T(B) @ basis @ B, dq_max, rng)
    else:  # no null space (J_t square under the selection weight): nothing to bound
        null = (np.full(len(basis), np.nan), np.zeros((len(basis), basis.shape[1])), True)
    return full, null


def kn_bounds(model: NumericModel, weight: Any, states: Any, dq_max: float = 1.0, seed: int = 0) -> dict[str, dict[str, Any]]:
    """The K_n = k_n I bounds, maximised over sampled configurations and the speed box.

    For each configuration the supremum over joint speeds |q̇_i| ≤ dq_max is exact (a vertex of
    the box, see the module docstring) while 2^(a−1) ≤ speed_box.MAX_VERTICES for the a joints H
    depends on; beyond that a seeded vertex search climbs to a local maximum and ``speed_sup_exact`` is
    False (a lower estimate). ``kn_bound_null`` is None when there is no null space to bound.

    Args:
        model: the robot model.
        weight: a weight, a weight's name, or a sequence of them.
        states: a number of seeded random configurations (:func:`configurations`) or an
            (S, n) array of configurations.
        dq_max: the joint-speed bound (rad/s, m/s), > 0, or one bound per joint (a box
            |q̇_i| ≤ dq_max_i, e.g. :func:`numeric.joint_limits.speed_limits`).
        seed: seeds the configurations (and sampled vertices).

    Returns:
        Per weight name: ``kn_bound_full``, ``kn_bound_null`` (floats), ``argmax_full`` and
        ``argmax_null`` (``{"q": [...], "dq": [...]}``, where each maximum is attained),
        ``states`` and ``speed_sup_exact``.

    Raises:
        SingularityError: a configuration where J (or J_t for the selection weight) is singular.
        WeightError: a weight that is not positive definite at some configuration.
    """
    if isinstance(dq_max, (list, tuple, np.ndarray)):
        box = np.asarray(dq_max, dtype=float)
        if box.shape != (model.n,) or not (np.isfinite(box).all() and (box > 0).all()):
            raise StateError(f"dq_max must be a positive finite joint speed or {model.n} of them, got {dq_max!r}")
    elif not _positive_number(dq_max):
        raise StateError(f"dq_max must be a positive finite joint speed, got {dq_max!r}")
    else:
        box = None
    if isinstance(states, (int, np.integer)) and not isinstance(states, bool):
        Q = configurations(model, int(states), seed)
    else:
        Q = np.asarray(states, dtype=float)
        if Q.ndim != 2 or Q.shape[1] != model.n or Q.shape[0] == 0 or not np.isfinite(Q).all():
            raise StateError(f"states must be a positive count or a finite (S, {model.n}) array, got shape {Q.shape}")
    n, nv = model.n, model.nv
    eye = np.eye(n)
    H = np.array([model.H(q) for q in Q])
    J = np.array([model.J(q) for q in Q])
    Hd = np.array([[model.Hdot(q, eye[i]) for i in range(n)] for q in Q])  # (S, n, n, n)
    # Only joints H depends on move Ẇ (x, y never: H is translation-invariant); the others'
    # speeds do not change the bound, so they are left at 0 in the reported maximiser.
    active = np.flatnonzero(np.abs(Hd).max(axis=(0, 2, 3)) > 0)
    out: dict[str, dict[str, Any]] = {}
    for w in _weights(weight):
        rng = np.random.default_rng(seed)
        cols: dict[str, list[Array]] = {k: [] for k in ("full", "dq_full", "null", "dq_null")}
        exact = True
        for s0 in range(0, len(Q), BLOCK):
            blk = slice(s0, s0 + BLOCK)
            metric = lyapunov_metric(w, H[blk], Hd[blk, 0], J[blk], nv)  # validates W and J
            size = len(H[blk])
            if w.constant or active.size == 0:  # Ẇ = 0: v̇ = −k_n ė_nᵀWė_n, no bound
                fr = (np.zeros(size), np.zeros((size, active.size)), True)
                no_null = metric.J.shape[-1] == metric.J.shape[-2]
                nr = (np.full(size, np.nan) if no_null else fr[0], fr[1], True)
            else:
                basis = np.stack([lyapunov_metric(w, H[blk], Hd[blk, i], J[blk], nv).Mdot for i in active], axis=1)
                if box is None:
                    fr, nr = _block_sup(metric, basis, float(dq_max), rng)
                else:  # |q̇_i| ≤ b_i: q̇ = diag(b) u with |u_i| ≤ 1, and Ẇ is linear in q̇
                    basis = basis * box[active][None, :, None, None]
                    fr, nr = _block_sup(metric, basis, 1.0, rng)
                    fr = (fr[0], fr[1] * box[active], fr[2])
                    nr = (nr[0], nr[1] * box[active], nr[2])
            exact = exact and fr[2] and nr[2]
            for key, val in zip(cols, (fr[0], fr[1], nr[0], nr[1])):
                cols[key].append(val)
        c = {k: np.concatenate(v) for k, v in cols.items()}

        def speeds(row: Array) -> list[float]:
            dq = np.zeros(n)
            dq[active] = row
            return (dq + 0.0).tolist()  # + 0.0: no -0.0 in the JSON

        i_f = int(np.argmax(c["full"]))
        has_null = not np.isnan(c["null"]).all()
        i_n = int(np.nanargmax(c["null"])) if has_null else 0
        out[w.name] = {
            "kn_bound_full": 0.5 * float(c["full"][i_f]) + 0.0,
            # None: no null space to bound (the selection weight with as many arm joints as task
            # dimensions); every k_n > 0 then makes the null error decay (module docstring).
            "kn_bound_null": 0.5 * float(c["null"][i_n]) + 0.0 if has_null else None,
            "argmax_full": {"q": Q[i_f].tolist(), "dq": speeds(c["dq_full"][i_f])},
            "argmax_null": {"q": Q[i_n].tolist(), "dq": speeds(c["dq_null"][i_n])},
            "states": int(len(Q)),
            "speed_sup_exact": bool(exact),
        }
    return out
