"""Beyond the paper: does every dynamically consistent weight separate the subsystems?

Yes wherever the arm alone has full task rank (rank J_t = m): every consistent weight gives the J#
of Eq. 21 (proof ``consistent_weights_family``), whose platform rows are zero. No in general: at a
configuration where the arm is singular but the robot is not (the stretched arm), a positive
definite weight exists that satisfies Eq. 20 (dynamic consistency) and still moves the platform from the task.

The construction at the stretched arm: J_t has rank 1, its columns all along d; u ⊥ d is the task
direction the arm cannot move (K = ker J_tᵀ = span u). Pick a with J_v a = u and
W⁻¹ = diag(a aᵀ, H_t⁻¹) + Z Zᵀ (Z a basis of ker J). Then J W⁻¹ Jᵀ = u uᵀ + M_t is invertible,
W⁻¹ Jᵀ = [a uᵀ; H_t⁻¹ J_tᵀ], and (J W⁻¹ Jᵀ)⁻¹ M_t is the projector onto K^⊥, so J# M_t = B: Eq. 20 (dynamic consistency)
holds, while the platform rows of J# are a uᵀ (J W⁻¹ Jᵀ)⁻¹ ≠ 0.
"""

from __future__ import annotations

import sympy as sp

from symbolic.weights import dynamically_consistent_weight_inverse, generalized_inverse

from .algebra import Generic, det, inv, is_positive_definite, robot_at, standard_states
from .core import Context, Proof, Recorder
from .eq20_21_selection_weight import consistency_residual
from .exact import RationalState

_CORRECTION = (
    "every weight satisfying Eq. 20 (dynamic consistency) separates the subsystems wherever rank J_t = m (the set where Eq. 21 is "
    "defined); at configurations where the arm alone is singular (rank J_t < m = rank J) consistent weights exist "
    "that move the platform along the task directions the arm cannot reach"
)


def _body(rec: Recorder, ctx: Context) -> None:
    nv, nt, m = 1, 2, 1
    n = nv + nt
    g = Generic(J=(m, n), H=f"sym{n}", G="sym1", P=f"sym{n}")
    J, H = g["J"], g["H"]
    A = dynamically_consistent_weight_inverse(H, J, nv, g["G"], g["P"])
    rec.zero(f"rank J_t = m: every consistent weight (the family, generic G, P) gives J# with zero platform rows, "
             f"generic (n_v, n_t, m) = ({nv}, {nt}, {m})", generalized_inverse(J, A)[:nv, :], "polynomial identity")

    base = standard_states(ctx.robot, 1)[0]
    r = robot_at(ctx.robot, base)
    if r.nt >= r.m:
        q = sp.Rational
        Ar = dynamically_consistent_weight_inverse(r.H, r.J, r.nv, sp.Matrix([[2, q(1, 3)], [q(1, 3), 1]]), sp.eye(r.n))
        rec.zero(f"robot {ctx.robot_name!r}, rank J_t = m: a family member's J# has zero platform rows exactly at "
                 f"{base.describe()}", generalized_inverse(r.J, Ar)[: r.nv, :], "exact rational arithmetic")

    # An arm-singular configuration: the arm stretched (a one-link arm is singular everywhere, n_t < m).
    stretched = RationalState(xy=base.xy, t=base.t[:2] + (sp.Integer(0),) * (len(base.t) - 2), dq=base.dq)
    r = robot_at(ctx.robot, stretched)
    J_v, J_t, H_t = r.J_v, r.J_t, r.H_t
    rank_ok = J_t.rank() == r.m - 1 and r.J.rank() == r.m
    rec.claim(f"with the arm stretched ({stretched.describe()}) rank J_t = m − 1 < m = rank J",
              rank_ok, "exact ranks")
    if not rank_ok:
        return
    K = J_t.T.nullspace()[0]  # the task direction the arm cannot move
    a = J_v.pinv() * K  # J_v has full row rank: J_v a = u
    Z = sp.Matrix.hstack(*r.J.nullspace())
    A = sp.diag(a * a.T, inv(H_t)) + Z * Z.T
    rec.claim("the weight W⁻¹ = diag(a aᵀ, H_t⁻¹) + Z Zᵀ (J_v a = u ⊥ range J_t) is invertible, W is positive "
              "definite, and J W⁻¹ Jᵀ is invertible", det(A) != 0 and is_positive_definite(inv(A))
              and det(r.J * A * r.J.T) != 0, "exact determinants and Sylvester's criterion")
    rec.zero("it satisfies Eq. 20 (dynamic consistency) exactly: N_t H_t⁻¹ J_tᵀ = 0", consistency_residual(r.J, A, r.H, r.nv),
             "exact rational arithmetic")
    rec.zero("does it separate the subsystems (J# with zero platform rows)?", generalized_inverse(r.J, A)[: r.nv, :],
             "exact rational arithmetic: the platform rows are a uᵀ (J W⁻¹ Jᵀ)⁻¹ ≠ 0", kind="scope",
             correction=_CORRECTION)
    rec.claim("and Eq. 21 itself is undefined there: det(J_t H_t⁻¹ J_tᵀ) = 0", det(J_t * inv(H_t) * J_t.T) == 0,
              "exact determinant")
    rec.claim("worse: there NO generalized inverse has zero platform rows (that would need J_t X = I with rank "
              "J_t < m), so every consistent weight moves the platform; consistency and separation part ways",
              J_t.rank() < r.m, "exact rank of J_t")

    rec.note("So 'dynamically consistent ⇒ separated' is a theorem on the set rank J_t = m and false off it. The "
             "exception is a measure-zero set, but it is the one Section 5.1.1 worries about (the arm stretched). "
             "There a consistent controller may let the platform carry the task exactly along the direction the "
             "stretched arm cannot move; end-effector forces still cause no null-space acceleration.")
    rec.note("In general (any rank of J_t): Eq. 20 (dynamic consistency) ⟺ J# M_t = B, which fixes J# on range J_t to B M_t⁺ (zero "
             "platform rows) and leaves J# free on ker J_tᵀ, where J J# = I forces the platform to move. So the "
             "consistent J# separate the subsystems exactly when rank J_t = m.")


PROOF = Proof(
    name="consistent_weights_separate_subsystems",
    statement=(
        "Every weight W (or singular W⁻¹) that satisfies Eq. 20 (dynamic consistency) in the combined system separates the subsystems: "
        "its J# has zero platform rows."
    ),
    assumptions=("H symmetric positive definite", "J W⁻¹ Jᵀ invertible", "rank J = m"),
    expected_verdict="does not hold as written",
    body=_body,
)
