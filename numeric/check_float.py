"""The checks in floating point, at thousands of seeded random states and near-singular ones.

Every claim is a residual matrix E that vanishes when it holds (table in :func:`float_checks`);
tolerances follow :mod:`numeric.check_result`: ρ = ‖E‖_F / S against τ = c n ε κ, per state.
All states are evaluated at once: the model through its generated code, the linear algebra on
stacks of matrices.
"""

from __future__ import annotations

from dataclasses import dataclass
from itertools import product
from typing import Any, Callable

import numpy as np

from .check_result import SAFETY, CheckResult, expectation, state_dict, verdict
from .projectors import condition_number, projection
from .weights import ScaledWeight, Weight, cholesky_solve, scaled_weight_bound

__all__ = [
    "FloatSample",
    "random_states",
    "near_singular_states",
    "evaluate_states",
    "float_checks",
    "claim_residuals",
    "kappa_limit",
    "SCALED_MARGIN",
]

Array = np.ndarray
EPS = float(np.finfo(float).eps)
# scaled_weight_spd tests W at k = λ*(1 ± δ): with the Jacobi-scaled W the smallest eigenvalue
# moves by O(δ) there, 10⁹ times the n ε an eigensolver can be wrong by, so the sign is a fact.
SCALED_MARGIN = 1e-6


def _fro(X: Array) -> Array:
    return np.linalg.norm(X, axis=(-2, -1))


def _T(X: Array) -> Array:
    return np.swapaxes(X, -1, -2)


def random_states(model: Any, count: int, seed: int, speed: float) -> tuple[Array, Array]:
    """``count`` seeded states: x, y in [−5, 5] m, every angle in [−π, π], speeds in [−S, S]."""
    rng = np.random.default_rng(seed)
    q = rng.uniform(-np.pi, np.pi, (count, model.n))
    q[:, :2] = rng.uniform(-5.0, 5.0, (count, 2))
    dq = rng.uniform(-speed, speed, (count, model.n))
    return q, dq


def near_singular_states(model: Any, seed: int, speed: float, per_pattern: int = 3) -> tuple[Array, Array]:
    """States near the arm's singularities: every link collinear (q_2 … q_k each 0 or π), then
    perturbed by δ ∈ {0, 10⁻¹, 10⁻², 10⁻³, 10⁻⁴} with random signs; yaw and q_1 random.

    At δ = 0 J_t loses rank, so the selection weight's J W⁻¹ Jᵀ is singular there (those states
    are left out of its checks); the weights that move the platform stay well conditioned.
    """
    rng = np.random.default_rng(seed + 1)
    nt = model.nt
    patterns = list(product((0.0, np.pi), repeat=max(nt - 1, 0)))
    if len(patterns) > 16:
        patterns = [patterns[i] for i in rng.choice(len(patterns), 16, replace=False)]
    rows = []
    for pattern in patterns:
        for delta in (0.0, 1e-1, 1e-2, 1e-3, 1e-4):
            for _ in range(per_pattern):
                q = np.zeros(model.n)
                q[:2] = rng.uniform(-5.0, 5.0, 2)
                q[2:4] = rng.uniform(-np.pi, np.pi, 2)
                q[4:] = np.array(pattern) + delta * rng.choice((-1.0, 1.0), nt - 1)
                rows.append(q)
    Q = np.array(rows)
    return Q, rng.uniform(-speed, speed, Q.shape)


@dataclass(frozen=True)
class FloatSample:
    """The model evaluated at a set of states (stacks over the first axis)."""

    Q: Array
    DQ: Array
    H: Array
    C: Array
    J: Array
    Jdot: Array
    Hdot: Array
    nv: int

    @property
    def n(self) -> int:
        return int(self.H.shape[-1])

    @property
    def m(self) -> int:
        return int(self.J.shape[-2])

    def subset(self, keep: Array) -> "FloatSample":
        return FloatSample(self.Q[keep], self.DQ[keep], self.H[keep], self.C[keep], self.J[keep], self.Jdot[keep], self.Hdot[keep], self.nv)


def evaluate_states(model: Any, Q: Array, DQ: Array) -> FloatSample:
    """H, C, J, J̇, Ḣ at every state, through the generated code."""
    H = np.array([model.H(q) for q in Q])
    C = np.array([model.C(q, d) for q, d in zip(Q, DQ)])
    J = np.array([model.J(q) for q in Q])
    Jd = np.array([model.Jdot(q, d) for q, d in zip(Q, DQ)])
    Hd = np.array([model.Hdot(q, d) for q, d in zip(Q, DQ)])
    return FloatSample(Q, DQ, H, C, J, Jd, Hd, model.nv)


def _record(
    name: str, weight: str, rho: Array, tau: Array, s: FloatSample, note: str = "", expect: str | None = None
) -> CheckResult:
    expect = expect or expectation(name, weight, s.n - s.nv, s.m)
    with np.errstate(divide="ignore", invalid="ignore"):
        ratio = np.where(tau > 0, rho / np.where(tau > 0, tau, 1.0), np.where(rho > 0, np.inf, 0.0))
    ratio = np.where(np.isnan(rho), np.nan, ratio)
    passed = verdict(expect, ratio)
    if ratio.size == 0:
        return CheckResult(name, weight, "float", expect, float("nan"), float("nan"), 0, False, note=note or "no state to check")
    nan = np.flatnonzero(np.isnan(ratio))
    i = int(nan[0]) if nan.size else int(np.argmax(ratio))
    j = int(nan[0]) if nan.size else int(np.argmax(rho))
    return CheckResult(
        name, weight, "float", expect,
        max_residual=float(rho[i]), tolerance=float(tau[i]), samples=int(rho.size), passed=passed,
        worst_state=state_dict(s.Q[i], s.DQ[i]), largest_residual=float(rho[j]),
        largest_state=state_dict(s.Q[j], s.DQ[j]), note=note,
    )


def _frame(weight: Weight, s: FloatSample) -> Array:
    """D (per state, (S, n)) that equilibrates the weight: diag(D W D) = 1 (Eq. 21: its H_t block).

    Every claim keeps its form under the change of joint coordinates q = D q̃ (J̃ = J D,
    J̃# = D⁻¹J#, Ñ = D⁻¹ N D, W̃ = D W D, H̃ = D H D), and Cholesky's rounding is governed by the
    condition number of the equilibrated matrix (van der Sluis), not by the ratio of a 150 kg
    platform's inertia to a 50 g link's. Residuals and condition numbers are taken in that frame.
    """
    nv = s.nv
    if weight.invertible:
        d = np.diagonal(weight.matrix(s.H, nv), axis1=-2, axis2=-1)
    else:
        d = np.ones(s.H.shape[:-1])
        d[:, nv:] = np.diagonal(s.H[:, nv:, nv:], axis1=-2, axis2=-1)
    return 1.0 / np.sqrt(d)


def kappa_limit(n: int) -> float:
    """The largest κ(J W⁻¹ Jᵀ) at which a check is still meaningful: τ ≤ 10⁻³ relative."""
    return 1e-3 / (SAFETY * n * EPS)


def claim_residuals(weight: Weight, s: FloatSample) -> dict[str, tuple[Array, Array]]:
    """Per state, each claim's relative residual ρ and the condition number κ its tolerance uses.

    Evaluated in the weight's equilibrated frame (:func:`_frame`). States where J W⁻¹ Jᵀ is
    singular must have been removed (see :func:`kappa_limit`).

    Returns:
        claim name -> (ρ, κ), arrays over the states; the tolerance is c n ε κ (c = SAFETY).
    """
    n, m, nv = s.n, s.m, s.nv
    p = projection(weight, s.H, s.J, nv=nv, max_condition=np.inf)
    D = _frame(weight, s)
    Dr, Dc = D[:, :, None], D[:, None, :]  # scale rows, scale columns
    Dt = D[:, nv:]
    # The equilibrated frame (see _frame): J̃ = J D, J̃# = D⁻¹J#, Ñ = D⁻¹ N D.
    J, Jp, N = s.J * Dc, p.Jpinv / Dr, p.N / Dr * Dc
    H = s.H * Dr * Dc
    kM = np.asarray(p.condition_number)
    nJ, nJp, nN = _fro(J), _fro(Jp), _fro(N)
    eye_m = np.eye(m)
    if weight.invertible:
        W = weight.matrix(s.H, nv) * Dr * Dc
        k = kM + (1.0 if weight.constant and weight.name == "identity" else np.asarray(condition_number(W)))
        ntw = _fro(_T(N) @ W - W @ N) / (2 * nN * _fro(W))
    else:
        A = weight.inverse(s.H, nv) / Dr / Dc
        k = kM + np.asarray(condition_number(H[:, nv:, nv:]))
        ntw = _fro(A @ _T(N) - N @ A) / (2 * nN * _fro(A))
    rows: list[tuple[str, Array, Array]] = [
        ("jjpinv_identity", _fro(J @ Jp - eye_m) / (nJ * nJp), k),
        ("jn_zero", _fro(J @ N) / (nJ * nN), k),
        ("nn_idempotent", _fro(N @ N - N) / (nN * nN + nN), k),
        ("njpinv_zero", _fro(N @ Jp) / (nN * nJp), k),
        ("ntw_eq_wn", ntw, k),
    ]
    # A projector's nonzero singular values are >= 1 (it is the identity on its range), so rank
    # n − m means: σ_{n−m} ≥ 1 and σ_{n−m+1} ≈ 0 relative to σ_1 (Ñ is a projector too).
    sv = np.linalg.svd(N, compute_uv=False)
    rank_res = np.maximum(sv[:, n - m] / sv[:, 0], np.maximum(0.0, 1.0 - sv[:, n - m - 1]))
    rows.append(("rank_null_space", rank_res, k))
    # Eq. 20 (dynamic consistency): N_t H_t⁻¹ J_tᵀ (N_t = N I_t), H_t⁻¹J_tᵀ by Cholesky solves; X̃ = D_t⁻¹ X.
    Ht = s.H[:, nv:, nv:]
    X = cholesky_solve(np.linalg.cholesky(Ht), _T(s.J[:, :, nv:])) / Dt[:, :, None]
    kHt = np.asarray(condition_number(H[:, nv:, nv:]))
    rows.append(("dynamic_consistency", _fro(N[:, :, nv:] @ X) / (nN * _fro(X)), k + kHt))
    # Khatib: J H⁻¹ Nᵀ = 0 (task forces do not accelerate the null space under full torque
    # control); Ỹ = H̃⁻¹Ñᵀ = D⁻¹ (H⁻¹Nᵀ) D⁻¹.
    Y = cholesky_solve(np.linalg.cholesky(s.H), _T(p.N)) / Dr / Dc
    kH = np.asarray(condition_number(H))
    rows.append(("torque_dynamic_consistency", _fro(J @ Y) / (nJ * _fro(Y)), k + kH))
    # J# has zero platform rows: the arm alone does the task.
    rows.append(("subsystem_separation", _fro(Jp[:, :nv, :]) / nJp, k))
    return {name: (rho, kap) for name, rho, kap in rows}


def _weight_records(weight: Weight, s: FloatSample) -> list[CheckResult]:
    n = s.n
    B = weight.solve(s.H, _T(s.J), s.nv)
    kM_all = np.asarray(condition_number(0.5 * (s.J @ B + _T(s.J @ B))))
    keep = kM_all <= kappa_limit(n)
    dropped = int((~keep).sum())
    note = f"{dropped} state(s) with κ(J W⁻¹ Jᵀ) > {kappa_limit(n):.2g} (J singular under this weight) left out" if dropped else ""
    s = s.subset(keep)
    if len(s.Q) == 0:
        return []
    c = SAFETY * n * EPS
    return [_record(name, weight.name, rho, c * kap, s, note) for name, (rho, kap) in claim_residuals(weight, s).items()]


def _scaled_record(weight: ScaledWeight, s: FloatSample) -> CheckResult:
    """W(k) is positive definite just above k* = λ_max(H_t⁻¹H_tvH_v⁻¹H_vt), not just below, and at k.

    Residual: the largest eigenvalue on the wrong side of zero of the Jacobi-scaled W (unit
    diagonal, so eigenvalues are O(1)), over the three values of k; tolerance 0 (a sign test, see
    :data:`SCALED_MARGIN`).
    """
    nv = s.nv
    bound = np.asarray(scaled_weight_bound(s.H, nv))

    def lam_min(k: Array) -> Array:
        W = s.H.copy()
        W[:, nv:, nv:] *= k[:, None, None]
        d = 1.0 / np.sqrt(np.diagonal(W, axis1=-2, axis2=-1))
        return np.linalg.eigvalsh(W * d[:, :, None] * d[:, None, :])[:, 0]

    above = lam_min(bound * (1 + SCALED_MARGIN))
    below = lam_min(bound * (1 - SCALED_MARGIN))
    at_k = lam_min(np.full(len(bound), weight.k))
    rho = np.maximum.reduce([np.zeros_like(above), -above, below, -at_k])
    rho = np.where(np.isfinite(bound), rho, np.nan)
    note = f"k* = λ_max(H_t⁻¹H_tvH_v⁻¹H_vt) ranges over [{bound.min():.4g}, {bound.max():.4g}]; W tested at k*(1 ± {SCALED_MARGIN:g}) and k = {weight.k:g}"
    return _record("scaled_weight_spd", "scaled", rho, np.zeros_like(rho), s, note)


def _skew_record(s: FloatSample) -> CheckResult:
    K = s.Hdot - 2 * s.C
    rho = _fro(K + _T(K)) / np.maximum(_fro(s.Hdot) + 2 * _fro(s.C), np.finfo(float).tiny)
    return _record("skew_hdot_2c", "none", rho, np.full(len(rho), SAFETY * s.n * EPS), s)


def _selection_rank_record(s: FloatSample, weight: Weight) -> CheckResult:
    """rank J_t H_t⁻¹ J_tᵀ = m, as λ_min/λ_max against n ε (fails when the arm has < m joints)."""
    B = weight.solve(s.H, _T(s.J), s.nv)
    kM = np.asarray(condition_number(0.5 * (s.J @ B + _T(s.J @ B))))
    # Residual of "full rank": how far below κ_limit the matrix stays; > 1 means rank-deficient.
    rho = np.where(np.isfinite(kM), kM, 1e300) * (SAFETY * s.n * EPS) / 1e-3
    return _record("selection_weight_rank", "selection", rho, np.ones_like(rho), s,
                   "residual = κ(J_t H_t⁻¹ J_tᵀ) / κ_limit: above 1, J W⁻¹ Jᵀ is numerically singular")


def float_checks(model: Any, weights: dict[str, Weight], count: int = 10_000, seed: int = 0, speed: float = 1.0) -> list[CheckResult]:
    """Every float check of every weight, at ``count`` random and the near-singular states.

    Args:
        model: the robot model.
        weights: label -> weight (labels ``identity``, ``inertia``, ``selection``, ``scaled``).
        count: random states; the near-singular ones come on top.
        seed: seeds every state.
        speed: joint speeds are drawn from [−speed, speed].
    """
    Q1, D1 = random_states(model, count, seed, speed)
    Q2, D2 = near_singular_states(model, seed, speed) if model.nt >= 2 else (np.empty((0, model.n)),) * 2
    s = evaluate_states(model, np.vstack([Q1, Q2]), np.vstack([D1, D2]))
    out = [_skew_record(s)]
    for label, weight in weights.items():
        if label == "selection" and model.nt < model.m:
            out.append(_selection_rank_record(s, weight))
            continue
        out.extend(_weight_records(weight, s))
        if isinstance(weight, ScaledWeight):
            out.append(_scaled_record(weight, s))
    return out
