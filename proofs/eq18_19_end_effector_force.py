"""Eq. 18–19: the task error under a force at the end-effector, and the sign of that force."""

from __future__ import annotations

import sympy as sp

from symbolic.weights import inertia_weight

from .algebra import Generic, inv, is_positive_definite, robot_at, standard_states
from .closed_loop import robot_task_loop
from .core import Context, Proof, Recorder

_SIGN = (
    "in Eq. 18–19 F_0 must be the force the end-effector exerts on the environment (the paper's τ_ext sits on the "
    "model side); for the force F that acts on the end-effector, as the text says, τ_ext,t = −J_tᵀ F and "
    "ë + K_d ė + K_p e = −J_t H_t⁻¹ J_tᵀ F"
)


def _body(rec: Recorder, ctx: Context) -> None:
    g = Generic(J=(2, 5), F=(2, 1))
    J, F = g["J"], g["F"]
    nv = 3
    rec.zero("the joint torques of an end-effector force are Jᵀ F_0; their arm part is I_tᵀ Jᵀ F_0 = J_tᵀ F_0 "
             "(Eq. 18), generic 2×5 J with n_v = 3", (J.T * F)[nv:, :] - J[:, nv:].T * F, "polynomial identity")

    for state in standard_states(ctx.robot, 2):
        r = robot_at(ctx.robot, state)
        A = inv(inertia_weight(r.H))
        F0 = sp.Matrix([sp.Rational(3, 2), sp.Rational(-5, 4)])
        Lam_t = r.J_t * inv(r.H_t) * r.J_t.T
        lp = robot_task_loop(r, A, r.J_t.T * F0)
        lhs = lp["e_dd"] + lp["Kd"] * lp["ed"] + lp["Kp"] * lp["e"]
        rec.zero(f"robot {ctx.robot_name!r}: with τ_ext,t = J_tᵀ F_0 on the model side (the paper's convention), "
                 f"the full closed loop gives Eq. 19 exactly at {state.describe()}", lhs - Lam_t * F0,
                 "exact rational arithmetic")
        F = F0
        lp = robot_task_loop(r, A, -(r.J_t.T * F))  # the environment pushes the tool with F
        lhs = lp["e_dd"] + lp["Kd"] * lp["ed"] + lp["Kp"] * lp["e"]
        rec.zero("physical convention: a force F acting on the end-effector (H q̈ + C q̇ + g = τ + Jᵀ F, the "
                 "platform's share J_vᵀ F rejected by its velocity loop) gives ë + K_d ė + K_p e = −J_t H_t⁻¹ J_tᵀ F",
                 lhs + Lam_t * F, "exact rational arithmetic")
        rec.zero("Eq. 19 as printed, with F_0 'the external force that acts on the robot end-effector' (text of "
                 "Section 3.2.1)", lhs - Lam_t * F, "exact rational arithmetic: residual −2 J_t H_t⁻¹ J_tᵀ F",
                 kind="notation", correction=_SIGN)
        if r.nt >= r.m:
            rec.claim("the compliance J_t H_t⁻¹ J_tᵀ is symmetric positive definite (rank J_t = m), so a constant "
                      "force gives the bounded static error e = K_p⁻¹ J_t H_t⁻¹ J_tᵀ F_0 (paper's sign)",
                      is_positive_definite(Lam_t), "Sylvester's criterion, exact")

    rec.note("Read with the paper's own convention (τ_ext = torque the robot exerts, on the model side), F_0 is the "
             "force the robot exerts on the environment, e.g. on the wall of Section 5.6; then Eq. 18–19 are "
             "right. The text calls F_0 the force acting on the end-effector, which flips the sign: a robot pushed "
             "in +x yields in +x, so e = r − x must come out negative along the push, as −J_t H_t⁻¹ J_tᵀ F says.")
    rec.note("Only the arm's inertia H_t and Jacobian J_t appear: the platform is stiff (velocity-controlled), and "
             "Eq. 19 is the same for every weight W.")


PROOF = Proof(
    name="eq18_19_end_effector_force",
    statement=(
        "An end-effector force F_0 produces τ_ext,t = J_tᵀ F_0 on the arm (Eq. 18), and with Eq. 14 the task error "
        "obeys ë + K_d ė + K_p e = J_t H_t⁻¹ J_tᵀ F_0 (Eq. 19)."
    ),
    assumptions=(
        "Eq. 14 (exact model, q̈_vc = q̈_v)",
        "the platform's share J_vᵀ F_0 is rejected by the velocity loop",
        "τ_ext on the model side (the paper's Eq. 11 convention)",
    ),
    expected_verdict="holds with correction",
    body=_body,
)
