"""Eq. 20 (dynamic consistency) under Eq. 21: the selection weight makes the combined system dynamically consistent."""

from __future__ import annotations

from typing import Any

import sympy as sp

from symbolic.weights import generalized_inverse, null_space_projector, selection_matrix, selection_weight_inverse

from .algebra import Generic, det, inv, robot_at, standard_states
from .core import Context, Proof, Recorder
from .exact import RationalState


def consistency_residual(J: Any, A: Any, H: Any, nv: int) -> Any:
    """N_t H_t⁻¹ J_tᵀ (Eq. 20, dynamic consistency) for the inverse weight A = W⁻¹."""
    N = null_space_projector(J, generalized_inverse(J, A))
    return N[:, nv:] * inv(H[nv:, nv:]) * J[:, nv:].T


def _body(rec: Recorder, ctx: Context) -> None:
    for nv, nt, m in ((1, 2, 1), (2, 2, 2), (1, 3, 2)):
        n = nv + nt
        g = Generic(J=(m, n), H=f"sym{n}")
        J, H = g["J"], g["H"]
        I_t = g.const(selection_matrix(n, nv))
        if nv == 1 and nt == 2:
            Jp = generalized_inverse(J, H.inv())
            N = null_space_projector(J, Jp)
            rec.zero("J_t = J I_t and N_t = N I_t (the relations the paper uses), generic",
                     type(J).vstack(J * I_t - J[:, nv:], N * I_t - N[:, nv:]), "polynomial identity")
        S = selection_weight_inverse(H, nv)
        Jp = generalized_inverse(J, S)
        H_t_inv = H[nv:, nv:].inv()
        J_t = J[:, nv:]
        rec.zero(f"under Eq. 21, J# = I_t H_t⁻¹ J_tᵀ (J_t H_t⁻¹ J_tᵀ)⁻¹, generic (n_v, n_t, m) = ({nv}, {nt}, {m})",
                 Jp - I_t * H_t_inv * J_t.T * (J_t * H_t_inv * J_t.T).inv(), "polynomial identity")
        rec.zero(f"Eq. 20 (dynamic consistency): N_t H_t⁻¹ J_tᵀ = 0 under Eq. 21, generic H (symmetric) and J, (n_v, n_t, m) = "
                 f"({nv}, {nt}, {m})", consistency_residual(J, S, H, nv),
                 "polynomial identity after clearing det H_t · det(J_t H_t⁻¹ J_tᵀ)")

    r0 = robot_at(ctx.robot, standard_states(ctx.robot, 1)[0])
    if r0.nt < r0.m:
        rec.skip("Eq. 20 (dynamic consistency) under Eq. 21 on the robot", f"n_t = {r0.nt} < m = {r0.m}: J_t never has full row rank, "
                 "so the selection weight of Eq. 21 is undefined for this robot")
        return
    for state in standard_states(ctx.robot, 3):
        r = robot_at(ctx.robot, state)
        rec.zero(f"robot {ctx.robot_name!r}: N_t H_t⁻¹ J_tᵀ = 0 exactly under Eq. 21 at {state.describe()}",
                 consistency_residual(r.J, selection_weight_inverse(r.H, r.nv), r.H, r.nv), "exact rational arithmetic")

    # The price of Eq. 21: it needs the arm alone to be non-singular.
    base = standard_states(ctx.robot, 1)[0]
    stretched = RationalState(xy=base.xy, t=base.t[:2] + (sp.Integer(0),) * (len(base.t) - 2), dq=base.dq)
    r = robot_at(ctx.robot, stretched)
    rec.claim("the selection weight is undefined where the arm alone is singular although the whole robot is not: "
              "with the arm stretched (q2 = … = 0) det(J_t H_t⁻¹ J_tᵀ) = 0 while det(J H⁻¹ Jᵀ) ≠ 0",
              det(r.J_t * inv(r.H_t) * r.J_t.T) == 0 and det(r.J * inv(r.H) * r.J.T) != 0,
              f"exact determinants at {stretched.describe()}")

    rec.note("The proof is one line: J# = I_t H_t⁻¹ J_tᵀ M_t⁻¹ with M_t = J_t H_t⁻¹ J_tᵀ, so "
             "N I_t H_t⁻¹ J_tᵀ = I_t H_t⁻¹ J_tᵀ − J# M_t = 0.")
    rec.note("Domain: Eq. 21 needs rank J_t = m, i.e. the arm alone must be able to move the tool in every task "
             "direction. Where the arm is singular (stretched, the situation Section 5.1.1 complains about) the "
             "controller with Eq. 21 is undefined even though the platform could still help.")


PROOF = Proof(
    name="eq20_dynamic_consistency_under_eq21_selection_weight",
    statement=(
        "With W⁻¹ = I_t H_t⁻¹ I_tᵀ (Eq. 21), J_t = J I_t and N_t = N I_t, the dynamic-consistency condition "
        "N_t H_t⁻¹ J_tᵀ = 0 (Eq. 20, dynamic consistency) holds."
    ),
    assumptions=("H symmetric positive definite", "rank J_t = m (so J_t H_t⁻¹ J_tᵀ is invertible)"),
    expected_verdict="holds",
    body=_body,
)
