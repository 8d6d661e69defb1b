"""Khatib's dynamic consistency for full torque control: J H⁻¹ Nᵀ = 0 exactly for W = H."""

from __future__ import annotations

import sympy as sp

from symbolic.weights import generalized_inverse, identity_weight, inertia_weight, null_space_projector

from .algebra import Generic, inv, robot_at, standard_states
from .core import Context, Proof, Recorder


def _body(rec: Recorder, ctx: Context) -> None:
    for n, m in ((3, 1), (4, 2)):
        g = Generic(J=(m, n), Hi=f"sym{n}", B=f"sym{n}")
        J, Hi, B = g["J"], g["Hi"], g["B"]  # Hi stands for H⁻¹ (generic symmetric)
        N = null_space_projector(J, generalized_inverse(J, Hi))
        rec.zero(f"W = H: J H⁻¹ Nᵀ = 0 (null-space torques Nᵀτ₀ cause no task acceleration), generic {m}×{n} J "
                 f"and symmetric H⁻¹", J * Hi * N.T, "polynomial identity")
        if n == 3:
            Jp = generalized_inverse(J, B)
            NB = null_space_projector(J, Jp)
            rec.zero("uniqueness: for any weight W⁻¹ = B, N H⁻¹ Jᵀ = H⁻¹Jᵀ − J# (J H⁻¹ Jᵀ), so J H⁻¹ Nᵀ = 0 ⟺ "
                     "J# = H⁻¹Jᵀ(J H⁻¹ Jᵀ)⁻¹, the inertia-weighted inverse; generic",
                     NB * Hi * J.T - (Hi * J.T - Jp * (J * Hi * J.T)), "polynomial identity")

    for state in standard_states(ctx.robot, 2):
        r = robot_at(ctx.robot, state)
        Hi = inv(inertia_weight(r.H))
        N = null_space_projector(r.J, generalized_inverse(r.J, Hi))
        rec.zero(f"robot {ctx.robot_name!r}, W = H: J H⁻¹ Nᵀ = 0 exactly at {state.describe()}", r.J * Hi * N.T,
                 "exact rational arithmetic")
        N_I = null_space_projector(r.J, generalized_inverse(r.J, identity_weight(r.n)))
        rec.nonzero("and with W = I (the pseudo-inverse) J H⁻¹ Nᵀ ≠ 0: consistency needs the inertia weight's J#",
                    r.J * Hi * N_I.T, "exact rational arithmetic")
        q = sp.Rational
        G = sp.Matrix([[2, q(1, 3)], [q(1, 3), 1]])
        P = sp.diag(*[q(k + 1, 5) for k in range(r.n)])
        A = Hi * r.J.T * G * r.J * Hi + N * P * N.T  # Dietrich et al.: infinitely many weights, one J#
        rec.zero("but not the inertia weight itself: W⁻¹ = H⁻¹JᵀGJH⁻¹ + N P Nᵀ (G ≻ 0, P ⪰ 0) gives the same J# "
                 "(the family of Dietrich et al.), checked with rational G, P", generalized_inverse(r.J, A)
                 - generalized_inverse(r.J, Hi), "exact rational arithmetic")

    rec.note("Full torque control: the closed loop is q̈ = H⁻¹(τ − …); a null-space torque Nᵀτ₀ gives the task "
             "acceleration J H⁻¹ Nᵀ τ₀, zero for all τ₀ exactly when J H⁻¹ Nᵀ = 0, i.e. when J# is the "
             "inertia-weighted inverse. The inverse is unique; the weight is not (Dietrich et al., IJRR 2015): every "
             "W⁻¹ = H⁻¹JᵀGJH⁻¹ + N P Nᵀ gives it. The combined-system analogue is proof consistent_weights_family.")


PROOF = Proof(
    name="khatib_full_torque_consistency",
    statement=(
        "For full torque control with the inertia weight W = H, J H⁻¹ Nᵀ = 0 (Khatib 1995): null-space torques "
        "produce no task accelerations; and J# = H⁻¹Jᵀ(JH⁻¹Jᵀ)⁻¹ is the only generalized inverse with this property."
    ),
    assumptions=("H symmetric positive definite", "rank J = m"),
    expected_verdict="holds",
    body=_body,
)
