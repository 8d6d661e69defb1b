"""The checks in exact rational arithmetic, at rational configurations.

Each joint angle is θ = 2 atan t with t a small fraction, so the model is exact there (see
:mod:`numeric.exact`); J#, N and every residual are then computed with fractions, and a claim
that holds leaves a residual of exactly zero. Residuals are max |E| relative to the largest
entries of E's factors (as in the float checks, so the two read alike); rank is |rank − (n − m)|. A claim that fails leaves a nonzero fraction: an
exact counterexample. States where J W⁻¹ Jᵀ is exactly singular (the stretched arm under the
selection weight) are left out of that weight's checks and counted in the note.
"""

from __future__ import annotations

import random
from fractions import Fraction
from typing import Any, Sequence

import numpy as np

from . import exact as X
from .check_float import SCALED_MARGIN
from .check_result import CheckResult, expectation, state_dict
from .weights import ScaledWeight, Weight, scaled_weight_bound

__all__ = ["rational_states", "exact_checks", "exact_projection"]

ExactState = tuple[tuple[Fraction, ...], tuple[Fraction, ...]]


def rational_states(n: int, count: int, seed: int, speed: float) -> list[ExactState]:
    """``count`` seeded rational states (t_i = a/b with |a| ≤ 9, 1 ≤ b ≤ 9; q̇_i = S·c/4,
    |c| ≤ 4) and the stretched arm (every t = 0), which is exactly singular for Eq. 21."""
    rng = random.Random(seed)
    s = Fraction(speed).limit_denominator(1000)
    states: list[ExactState] = []
    for _ in range(count):
        t = tuple(Fraction(rng.randint(-9, 9), rng.randint(1, 9)) for _ in range(n))
        dq = tuple(s * Fraction(rng.randint(-4, 4), 4) for _ in range(n))
        states.append((t, dq))
    t0 = tuple(Fraction(0) for _ in range(n))
    states.append((t0, tuple(s * Fraction(rng.randint(-4, 4), 4) for _ in range(n))))
    return states


def _float_state(state: ExactState) -> dict[str, list[float]]:
    t, dq = state[0], state[1]
    if len(state) == 3:  # a spatial robot's state carries its own float joint values
        return state_dict(list(state[2]), [float(v) for v in dq])  # type: ignore[misc]
    # x, y are lengths, not angles: their t is reported as is (no matrix depends on them).
    q = [float(t[0]), float(t[1])] + [2.0 * float(np.arctan(float(v))) for v in t[2:]]
    return state_dict(q, [float(v) for v in dq])


def _scaled(H: X.FMatrix, nv: int, k: Fraction) -> X.FMatrix:
    return tuple(tuple(h * k if i >= nv and j >= nv else h for j, h in enumerate(row)) for i, row in enumerate(H))


def _weighted_jt(weight: Weight, ev: dict[str, X.FMatrix], shared: dict[str, X.FMatrix], nv: int) -> tuple[X.FMatrix, X.FMatrix | None]:
    """B = W⁻¹Jᵀ of a shipped weight, exactly, and W (None where it does not exist).

    Only the m columns of W⁻¹Jᵀ are solved for, never W⁻¹ itself: solving with n right-hand
    sides would square the cost, and the fractions' sizes grow with every elimination.
    """
    H, J = ev["H"], ev["J"]
    n = len(H)
    if weight.name == "identity":
        return X.transpose(J), X.eye(n)
    if weight.name == "inertia":
        return shared["Hinv_Jt"], H
    if weight.name == "selection":
        return X.embed_rows(shared["Htinv_Jtt"], n, nv), None
    if isinstance(weight, ScaledWeight):
        W = _scaled(H, nv, Fraction(weight.k))
        return X.solve(W, X.transpose(J)), W
    raise ValueError(f"no exact form for the {weight.name} weight")


def exact_projection(J: X.FMatrix, B: X.FMatrix) -> tuple[X.FMatrix, X.FMatrix]:
    """Exact J# = B (J B)⁻¹ and N = I − J#J (Eq. 5, 6) from B = W⁻¹Jᵀ.

    Raises:
        ZeroDivisionError: J W⁻¹ Jᵀ is singular.
    """
    M = X.matmul(J, B)
    Jp = X.transpose(X.solve(M, X.transpose(B)))
    return Jp, X.sub(X.eye(len(B)), X.matmul(Jp, J))


def _shared(ev: dict[str, X.FMatrix], nv: int) -> dict[str, X.FMatrix]:
    """Solves every weight's checks reuse: H⁻¹Jᵀ and H_t⁻¹J_tᵀ."""
    H, J = ev["H"], ev["J"]
    n, m = len(H), len(J)
    Ht = X.block(H, slice(nv, n), slice(nv, n))
    Jtt = X.transpose(X.block(J, slice(0, m), slice(nv, n)))
    return {"Hinv_Jt": X.solve(H, X.transpose(J)), "Htinv_Jtt": X.solve(Ht, Jtt), "Ht": Ht}


def _record(name: str, weight: str, residuals: list[Fraction], states: list[ExactState], nt: int, m: int, note: str = "") -> CheckResult:
    expect = expectation(name, weight, nt, m)
    if not residuals:
        return CheckResult(name, weight, "exact", expect, float("nan"), 0.0, 0, False, note=note or "no state to check")
    i = max(range(len(residuals)), key=lambda k: residuals[k])
    nonzero = any(r != 0 for r in residuals)
    passed = (not nonzero) if expect == "holds" else nonzero
    worst = _float_state(states[i])
    return CheckResult(
        name, weight, "exact", expect, max_residual=float(residuals[i]), tolerance=0.0, samples=len(residuals),
        passed=passed, worst_state=worst, largest_residual=float(residuals[i]), largest_state=worst, note=note,
    )


def _weight_records(weight: Weight, evals: list[dict[str, X.FMatrix]], shared: list[dict[str, X.FMatrix]], states: list[ExactState], n: int, nv: int, m: int) -> list[CheckResult]:
    names = ["jjpinv_identity", "jn_zero", "nn_idempotent", "njpinv_zero", "ntw_eq_wn", "rank_null_space",
             "dynamic_consistency", "torque_dynamic_consistency", "subsystem_separation"]
    res: dict[str, list[Fraction]] = {k: [] for k in names}
    kept: list[ExactState] = []
    singular = 0
    for ev, sh, st in zip(evals, shared, states):
        H, J = ev["H"], ev["J"]
        B, W = _weighted_jt(weight, ev, sh, nv)
        try:
            Jp, N = exact_projection(J, B)
        except ZeroDivisionError:
            singular += 1
            continue
        kept.append(st)
        Nt = X.transpose(N)
        nJ, nJp, nN = X.max_abs(J), X.max_abs(Jp), X.max_abs(N)

        def put(name: str, E: X.FMatrix, scale: Fraction) -> None:
            # Relative to the factors' sizes, as the float checks; still exactly 0 when it holds.
            res[name].append(X.max_abs(E) / scale if scale else X.max_abs(E))

        put("jjpinv_identity", X.sub(X.matmul(J, Jp), X.eye(m)), nJ * nJp)
        put("jn_zero", X.matmul(J, N), nJ * nN)
        put("nn_idempotent", X.sub(X.matmul(N, N), N), nN * nN + nN)
        put("njpinv_zero", X.matmul(N, Jp), nN * nJp)
        if W is not None:
            put("ntw_eq_wn", X.sub(X.matmul(Nt, W), X.matmul(W, N)), 2 * nN * X.max_abs(W))
        else:
            A = X.embed(X.solve(sh["Ht"], X.eye(n - nv)), n, nv)  # Eq. 21's W⁻¹, nt × nt solve
            put("ntw_eq_wn", X.sub(X.matmul(A, Nt), X.matmul(N, A)), 2 * nN * X.max_abs(A))
        res["rank_null_space"].append(Fraction(abs(X.rank(N) - (n - m))))
        Xt = sh["Htinv_Jtt"]
        put("dynamic_consistency", X.matmul(X.block(N, slice(0, n), slice(nv, n)), Xt), nN * X.max_abs(Xt))
        # J H⁻¹ Nᵀ = (N H⁻¹ Jᵀ)ᵀ: only m right-hand sides.
        Z = X.matmul(N, sh["Hinv_Jt"])
        put("torque_dynamic_consistency", Z, nJ * nN * X.max_abs(sh["Hinv_Jt"]))
        put("subsystem_separation", X.block(Jp, slice(0, nv), slice(0, m)), nJp)
    note = f"{singular} state(s) where J W⁻¹ Jᵀ is exactly singular left out" if singular else ""
    return [_record(k, weight.name, v, kept, n - nv, m, note) for k, v in res.items()]


def _scaled_record(weight: ScaledWeight, evals: list[dict[str, X.FMatrix]], states: list[ExactState], nv: int, m: int) -> CheckResult:
    """Exactly: W(k) positive definite at rational k just above k* and at k; not just below."""
    wrong: list[Fraction] = []
    for ev in evals:
        H = ev["H"]
        bound = float(scaled_weight_bound(X.to_float(H), nv))
        hi = Fraction(bound * (1 + SCALED_MARGIN))
        lo = Fraction(bound * (1 - SCALED_MARGIN))
        ok = [X.is_positive_definite(_scaled(H, nv, hi)), not X.is_positive_definite(_scaled(H, nv, lo)),
              X.is_positive_definite(_scaled(H, nv, Fraction(weight.k)))]
        wrong.append(Fraction(ok.count(False)))
    note = f"residual = how many of: PD at k*(1+{SCALED_MARGIN:g}), not PD at k*(1−{SCALED_MARGIN:g}), PD at k={weight.k:g} are wrong (exact LDLᵀ pivots)"
    return _record("scaled_weight_spd", "scaled", wrong, states, len(evals[0]["H"]) - nv, m, note)


def exact_checks(model: Any, weights: dict[str, Weight], count: int = 6, seed: int = 0, speed: float = 1.0) -> list[CheckResult]:
    """Every exact check at ``count`` seeded rational states plus the stretched arm.

    Args:
        model: a :class:`numeric.NumericModel` (its robot file is derived with SymPy once).
        weights: label -> weight (user matrix weights have no exact form and are skipped).
    """
    spatial = model.spec.kind == "spatial"
    if spatial:
        # The recursions on fractions, with rational axes and rotations within ~1e-12 of the
        # file's (numeric.exact_spatial). They give H and J exactly but no derivative, so Ḣ − 2C
        # is left to the float check (and is skew by construction: C = ½(Ḣ + A − Aᵀ)).
        from .exact_spatial import SpatialExactModel

        em: Any = SpatialExactModel(model.spec)
    else:
        em = X.exact_model(model.spec)
    n, nv, m = em.n, em.nv, em.m
    states: list[Any] = rational_states(n, count, seed, speed)
    if spatial:
        states = [(t, dq, em.float_state(t)) for t, dq in states]
    evals = [em.evaluate(st[0], st[1]) for st in states]
    shared = [_shared(ev, nv) for ev in evals]
    out = []
    if not spatial:
        skew = []
        for ev in evals:
            K = X.sub(ev["Hdot"], X.scale(Fraction(2), ev["C"]))
            skew.append(X.max_abs(X.add(K, X.transpose(K))))
        out.append(_record("skew_hdot_2c", "none", skew, states, n - nv, m))
    for label, weight in weights.items():
        if label == "selection" and n - nv < m:
            ranks = []
            for ev, sh in zip(evals, shared):
                B, _ = _weighted_jt(weight, ev, sh, nv)
                ranks.append(Fraction(m - X.rank(X.matmul(ev["J"], B))))
            out.append(_record("selection_weight_rank", "selection", ranks, states, n - nv, m,
                               "residual = m − rank(J_t H_t⁻¹ J_tᵀ): the arm has fewer joints than the task"))
            continue
        if weight.name not in ("identity", "inertia", "selection", "scaled"):
            continue
        out.extend(_weight_records(weight, evals, shared, states, n, nv, m))
        if isinstance(weight, ScaledWeight):
            out.append(_scaled_record(weight, evals, states, nv, m))
    return out
