"""Eq. 17: the Lyapunov derivative of v = ½ ė_nᵀ W ė_n, each equality checked."""

from __future__ import annotations

import sympy as sp

from symbolic.weights import (
    generalized_inverse,
    null_space_projector,
    selection_weight_inverse,
)

from .algebra import Generic, det, inv, is_positive_definite, largest_eigenvalue, robot_at, standard_states
from .closed_loop import robot_null_space_loop
from .core import Context, Proof, Recorder


def _body(rec: Recorder, ctx: Context) -> None:
    half = sp.Rational(1, 2)
    g = Generic(s=(), a=(3, 1), b=(3, 1), W="sym3", Wd="sym3")
    s, a, b, W, Wd = g["s"], g["a"], g["b"], g["W"], g["Wd"]
    e_s, W_s = a + b * s, W + Wd * s
    v = e_s.T * W_s * e_s * half
    rec.zero("first equality: d/dt ½ ė_nᵀ W ė_n = ė_nᵀ W ë_n + ½ ė_nᵀ Ẇ ė_n for symmetric W (ė_n(s) = a + s b, "
             "W(s) = W + s Ẇ, derivative at s = 0), generic 3×3",
             v.diff(s).subs(s, 0) - (a.T * W * b + a.T * Wd * a * half), "polynomial identity")

    # W = A⁻¹ with A generic symmetric: the same set of weights as a generic W, and much cheaper
    # (the determinant of A then appears once, not inside J W⁻¹ Jᵀ).
    g = Generic(J=(1, 3), A="sym3", y=(3, 1), z=(3, 1), K=(3, 3))
    J, A, y, z, K = g["J"], g["A"], g["y"], g["z"], g["K"]
    W = A.inv()
    N = null_space_projector(J, generalized_inverse(J, A))
    e = N * y  # ė_n = N (φ̇ − q̇), y = φ̇ − q̇
    rec.zero("ė_n = N ė_n (so ė_nᵀ = ė_nᵀ Nᵀ): needs only N N = N at the same instant, not a constant N; generic",
             N * e - e, "polynomial identity")
    rec.zero("ė_nᵀ W N = ė_nᵀ W, from ė_nᵀ = ė_nᵀ Nᵀ and Nᵀ W = W N, where W is the weight of J#; generic",
             e.T * W * N - e.T * W, "polynomial identity after clearing det W⁻¹ · det(J W⁻¹ Jᵀ)")
    rec.zero("second equality: ė_nᵀ W ë_n = ė_nᵀ W N ë_n for every ë_n (generic z), so Eq. 16 may be used "
             "for N ë_n although ë_n ≠ N ë_n", e.T * W * z - e.T * W * (N * z), "polynomial identity")
    rec.zero("third equality: ė_nᵀ W N K_n ė_n = ė_nᵀ W K_n ė_n for EVERY K_n (generic, non-symmetric); "
             "K_n = k_n I is not needed", e.T * W * N * K * e - e.T * W * K * e, "polynomial identity")

    for state in standard_states(ctx.robot, 2):
        r = robot_at(ctx.robot, state)
        A = inv(r.H)
        loop = robot_null_space_loop(r, A, -A * r.Hdot * A)
        en, endd, Kn, tau = loop["e_n"], loop["e_n_dd"], loop["Kn"], loop["tau"]
        v1 = en.T * r.H * endd + en.T * r.Hdot * en * half
        v3 = -en.T * (r.H * Kn - r.Hdot * half) * en + en.T * r.H * loop["N"][:, r.nv :] * inv(r.H_t) * tau
        rec.zero(f"robot {ctx.robot_name!r}, W = H, closed loop Eq. 2/4/8/10 with true Ṅ, non-symmetric K_n, "
                 f"τ_ext ≠ 0: first and last lines of Eq. 17 agree exactly at {state.describe()}", v1 - v3,
                 "exact rational arithmetic")

    r = robot_at(ctx.robot, standard_states(ctx.robot, 1)[0])
    A, Wd = inv(r.H), r.Hdot
    full, _, _ = largest_eigenvalue(A * Wd)
    Z = sp.Matrix.hstack(*r.J.nullspace())
    restricted, _, _ = largest_eigenvalue(inv(Z.T * r.H * Z) * (Z.T * Wd * Z))
    rec.claim("for K_n = k_n I the bound only has to hold on range N = ker J (where ė_n lives): "
              "½ λ_max((ZᵀWZ)⁻¹ZᵀẆZ) ≤ ½ λ_max(W⁻¹Ẇ), Z a basis of ker J; W = H on the robot",
              bool(restricted <= full), "exact algebraic eigenvalues of the rational matrices",
              detail=f"½λ restricted = {float(restricted) / 2:.6g}, ½λ full = {float(full) / 2:.6g}")
    _, lo, hi = largest_eigenvalue(A * Wd)
    rec.claim("k_n W − ½ Ẇ ≻ 0 exactly when k_n > ½ λ_max(W⁻¹ Ẇ): positive definite just above the bound, "
              "not just below (W = H on the robot)",
              is_positive_definite(r.H * hi / 2 - Wd / 2) and not is_positive_definite(r.H * lo / 2 - Wd / 2),
              "Sylvester's criterion at rational k_n bracketing the exact bound",
              detail=f"bound ≈ {float(hi) / 2:.6g}")

    if r.nt >= r.m:
        S = selection_weight_inverse(r.H, r.nv)
        N_s = null_space_projector(r.J, generalized_inverse(r.J, S))
        Ac = S + N_s * N_s.T  # the family member G = M_t⁻¹, P = I_t H_t⁻¹ I_tᵀ + I
        ok = det(Ac) != 0 and generalized_inverse(r.J, Ac) == generalized_inverse(r.J, S)
        Wc = inv(Ac) if ok else None
        ok = ok and is_positive_definite(Wc) and null_space_projector(r.J, generalized_inverse(r.J, Ac)).T * Wc == Wc * N_s
        rec.claim("the selection weight of Eq. 21 has no W, so v is undefined for it; but W = (I_t H_t⁻¹ I_tᵀ + "
                  "N Nᵀ)⁻¹ exists, is positive definite, gives the same J# and N, and satisfies NᵀW = W N, so "
                  "Eq. 17 applies to the selection-weight controller with that W", ok,
                  "exact: det ≠ 0, J# equal entry by entry, Sylvester, NᵀW − W N == 0")

    rec.note("Every equality of Eq. 17 holds exactly, for any K_n: the paper's reasons (ė_nᵀ = ė_nᵀNᵀ and NᵀW = WN) "
             "are enough, and no Ṅ term appears, because ė_nᵀ W ë_n = ė_nᵀ W N ë_n and only N ë_n is known "
             "from Eq. 16. The W of v must be the weight of J#.")
    rec.note("From v̇ to stability: v̇ = −ė_nᵀ Q ė_n with Q = W K_n − ½Ẇ sees only the symmetric part of Q and only "
             "ė_n ∈ range N. If c₁I ⪯ W ⪯ c₂I and sym(Q) ⪰ c₃ W on range N along the motion, then ė_n → 0 "
             "exponentially (rate c₃). Ẇ depends on q̇, so the bound is along a trajectory, not a constant.")


PROOF = Proof(
    name="eq17_lyapunov_derivative",
    statement=(
        "For v = ½ ė_nᵀ W ė_n: v̇ = ė_nᵀ W ë_n + ½ ė_nᵀẆė_n = −ė_nᵀ W N K_n ė_n + ė_nᵀ W N_t H_t⁻¹ τ_ext + "
        "½ ė_nᵀẆė_n = −ė_nᵀ (W K_n − ½Ẇ) ė_n + ė_nᵀ W N_t H_t⁻¹ τ_ext (Eq. 17); with τ_ext = 0 the null-space "
        "motion is asymptotically stable if W K_n − ½Ẇ is positive definite."
    ),
    assumptions=(
        "W symmetric positive definite and the weight of J# (so NᵀW = W N)",
        "Eq. 16 with the true Ṅ",
        "for stability: uniform bounds on W and on the definiteness of W K_n − ½Ẇ along the motion",
    ),
    expected_verdict="holds",
    body=_body,
)
