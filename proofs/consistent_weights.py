"""Beyond the paper: every weight that makes the combined system dynamically consistent (Eq. 20 (dynamic consistency)).

With B = I_t H_t⁻¹ J_tᵀ, M_t = J_t H_t⁻¹ J_tᵀ = J B (invertible when rank J_t = m) and any inverse
weight A = W⁻¹ (symmetric positive semidefinite, J A Jᵀ invertible):

1. N B = B − J# M_t for every A, so Eq. 20 (dynamic consistency), N B = 0, holds ⟺ J# = B M_t⁻¹, the J# of Eq. 21.
2. J# = B M_t⁻¹ ⟺ A Jᵀ = B C for an invertible C.
3. With T = [B | Z], Z a basis of ker J (T is invertible because J T = [M_t | 0]), every symmetric
   A is T G Tᵀ and A Jᵀ = T [G₁₁ M_t; G₂₁ M_t]; so A Jᵀ = B C ⟺ G₂₁ = 0, G₁₁ invertible.
4. Hence the family: W⁻¹ = B G Bᵀ + Z G₂ Zᵀ = B G Bᵀ + N_s P N_sᵀ with G ≻ 0 (m × m), G₂ ⪰ 0 / P ⪰ 0;
   invertible (a genuine SPD W) exactly when G₂ ≻ 0. Eq. 21 is the member G = M_t⁻¹, P = I_t H_t⁻¹ I_tᵀ.
"""

from __future__ import annotations

from typing import Any

import sympy as sp

from symbolic.weights import (
    dynamically_consistent_weight_inverse,
    generalized_inverse,
    null_space_projector,
    selection_weight_inverse,
)

from .algebra import Generic, det, inv, is_positive_definite, robot_at, standard_states
from .core import Context, Proof, Recorder
from .eq20_21_selection_weight import consistency_residual


def _blocks(J: Any, H: Any, nv: int) -> tuple[Any, Any]:
    I_t = J.eye(J.shape[1])[:, nv:]
    Ht_inv = inv(H[nv:, nv:])
    B = I_t * Ht_inv * J[:, nv:].T
    return B, J * B


def _body(rec: Recorder, ctx: Context) -> None:
    nv, nt, m = 1, 2, 1
    n = nv + nt
    dims = f"generic (n_v, n_t, m) = ({nv}, {nt}, {m})"
    g = Generic(J=(m, n), H=f"sym{n}", A=f"sym{n}", C=(m, m), G="sym1", P=f"sym{n}", Gfull=f"sym{n}")
    J, H, A = g["J"], g["H"], g["A"]
    B, M_t = _blocks(J, H, nv)
    Jp = generalized_inverse(J, A)
    N = null_space_projector(J, Jp)
    rec.zero(f"1. for EVERY inverse weight A: N_t H_t⁻¹ J_tᵀ = N B = B − J# M_t, so Eq. 20 (dynamic consistency) ⟺ J# = B M_t⁻¹, {dims}",
             N * B - (B - Jp * M_t), "polynomial identity")
    J_sel = generalized_inverse(J, selection_weight_inverse(H, nv))
    rec.zero("   and B M_t⁻¹ is exactly the J# of Eq. 21", J_sel - B * M_t.inv(), "polynomial identity")
    C = g["C"]
    rec.zero("2. if A Jᵀ = B C with C invertible then J# = (B C)(J B C)⁻¹ = B M_t⁻¹ (conversely J# = B M_t⁻¹ gives "
             "A Jᵀ = B M_t⁻¹ (J A Jᵀ)), generic C", (B * C) * (J * B * C).inv() - B * M_t.inv(), "polynomial identity")

    Ja, Jb = J[:, :m], J[:, m:]
    Z = type(J).vstack(-(Ja.adjugate() * Jb), g.eye(n - m).times(Ja.det()))
    T = type(J).hstack(B, Z)
    rec.zero("3. Z = [−adj(J_a) J_b; det(J_a) I] spans ker J and J T = [M_t | 0] for T = [B | Z]",
             J * T - type(J).hstack(M_t, g.zeros(m, n - m)), "polynomial identity")
    rec.nonzero("   T is invertible (det T is not the zero polynomial)", T.det(), "polynomial, nonzero")
    Gf = g["Gfull"]
    AT = T * Gf * T.T
    rec.zero("   every symmetric A = T G Tᵀ has A Jᵀ = B (G₁₁ M_t) + Z (G₂₁ M_t): A Jᵀ ∈ B·C ⟺ G₂₁ = 0, generic G",
             AT * J.T - (B * Gf[:m, :m] * M_t + Z * Gf[m:, :m] * M_t), "polynomial identity")

    G, P = g["G"], g["P"]
    A_fam = dynamically_consistent_weight_inverse(H, J, nv, G, P)
    rec.zero(f"4. every member W⁻¹ = B G Bᵀ + N_s P N_sᵀ (generic symmetric G, P) satisfies Eq. 20 (dynamic consistency), {dims}",
             consistency_residual(J, A_fam, H, nv), "polynomial identity")
    rec.zero("   and gives the J# of Eq. 21", generalized_inverse(J, A_fam) - J_sel, "polynomial identity")
    S = selection_weight_inverse(H, nv)
    N_s = null_space_projector(J, J_sel)
    rec.zero("   Eq. 21 itself is the member G = M_t⁻¹, P = I_t H_t⁻¹ I_tᵀ", S - (B * M_t.inv() * B.T + N_s * S * N_s.T),
             "polynomial identity")

    for state in standard_states(ctx.robot, 2):
        r = robot_at(ctx.robot, state)
        if r.nt < r.m:
            rec.skip("family on the robot", f"n_t = {r.nt} < m = {r.m}: rank J_t < m everywhere")
            break
        q = sp.Rational
        Gr = sp.Matrix([[3, q(1, 2)], [q(1, 2), 1]])
        Pr = sp.eye(r.n) + sp.Matrix(r.n, r.n, lambda i, j: q(1, 10 + i + j))
        Ar = dynamically_consistent_weight_inverse(r.H, r.J, r.nv, Gr, Pr)
        Wr = inv(Ar) if det(Ar) != 0 else None
        rec.claim(f"robot {ctx.robot_name!r}: a member with rational G ≻ 0, P ≻ 0 is invertible and W = A⁻¹ is "
                  f"positive definite at {state.describe()}", Wr is not None and is_positive_definite(Wr),
                  "exact determinant and Sylvester's criterion")
        rec.zero("   its W satisfies Eq. 20 (dynamic consistency) exactly and gives the J# of Eq. 21",
                 sp.Matrix.vstack(consistency_residual(r.J, Ar, r.H, r.nv),
                                  generalized_inverse(r.J, Ar) - generalized_inverse(r.J, selection_weight_inverse(r.H, r.nv))),
                 "exact rational arithmetic")
        Br, _ = _blocks(r.J, r.H, r.nv)
        Zr = sp.Matrix.hstack(*r.J.nullspace())
        E = sp.Matrix(r.m, Zr.shape[1], lambda i, j: q(1, 50 + i + j))
        Ax = Ar + Br * E * Zr.T + Zr * E.T * Br.T  # G₂₁ ≠ 0
        rec.nonzero("   a weight outside the family (cross term G₂₁ ≠ 0, still positive definite) violates Eq. 20 (dynamic consistency)",
                    consistency_residual(r.J, Ax, r.H, r.nv) if is_positive_definite(Ax) else sp.zeros(1),
                    "exact rational arithmetic, Sylvester on the perturbed W⁻¹")

    rec.note("All consistent weights give one and the same J# (that of Eq. 21), hence the same N, the same "
             "closed loop, and the same separation of the subsystems wherever rank J_t = m. The choice inside the "
             "family only changes the W in the Lyapunov function of Eq. 17 — useful, because Eq. 21 has no W, while "
             "e.g. W = (I_t H_t⁻¹ I_tᵀ + N_s N_sᵀ)⁻¹ is positive definite and consistent.")
    rec.note("This is the combined-system counterpart of Dietrich et al. (IJRR 2015): infinitely many weights, one "
             "dynamically consistent inverse; for full torque control that inverse is H⁻¹Jᵀ(JH⁻¹Jᵀ)⁻¹ "
             "(proof khatib_full_torque_consistency), here it is I_t H_t⁻¹ J_tᵀ (J_t H_t⁻¹ J_tᵀ)⁻¹.")


PROOF = Proof(
    name="consistent_weights_family",
    statement=(
        "When rank J_t = m, a symmetric positive semidefinite W⁻¹ (J W⁻¹ Jᵀ invertible) satisfies Eq. 20 (dynamic consistency) exactly "
        "when W⁻¹ = B G Bᵀ + N_s P N_sᵀ, B = I_t H_t⁻¹ J_tᵀ, G ≻ 0, P ⪰ 0, N_s the projector of Eq. 21; all of "
        "them give J# = I_t H_t⁻¹ J_tᵀ (J_t H_t⁻¹ J_tᵀ)⁻¹, and infinitely many are invertible (P ≻ 0)."
    ),
    assumptions=("H symmetric positive definite", "rank J_t = m", "J W⁻¹ Jᵀ invertible"),
    expected_verdict="holds",
    body=_body,
)
