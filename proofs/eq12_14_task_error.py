"""Eq. 12–14: the task-space error dynamics of the combined controller."""

from __future__ import annotations

import sympy as sp

from symbolic.weights import generalized_inverse, inertia_weight, null_space_projector

from .algebra import Generic, inv, robot_at, standard_states
from .closed_loop import control_acceleration, robot_task_loop, task_law
from .core import Context, Proof, Recorder


def _body(rec: Recorder, ctx: Context) -> None:
    nv, nt, m = 1, 2, 1
    n = nv + nt
    g = Generic(J=(m, n), A=f"sym{n}", Ht=f"sym{nt}", qddc=(n, 1), qdd=(n, 1), tau=(nt, 1))
    J, A, H_t, qddc, qdd, tau = (g[k] for k in ("J", "A", "Ht", "qddc", "qdd", "tau"))
    J_v, J_t = J[:, :nv], J[:, nv:]
    eq11 = H_t * qddc[nv:, :] - H_t * qdd[nv:, :] - tau

    r = robot_at(ctx.robot, standard_states(ctx.robot, 1)[0])
    rec.shapes("Eq. 12 as printed, J_t q̈_c: J_t has n_t columns, q̈_c has n rows",
               lambda: r.J_t * sp.zeros(r.n, 1), f"J_t ({r.m}×{r.nt}) times q̈_c ({r.n}×1) for robot {ctx.robot_name!r}",
               correction="J_t q̈_tc = J_t q̈_t + J_t H_t⁻¹ τ_ext (the arm part q̈_tc of q̈_c)")

    eq12 = J_t * qddc[nv:, :] - J_t * qdd[nv:, :] - J_t * H_t.inv() * tau
    rec.zero("Eq. 12 (corrected) is J_t H_t⁻¹ times Eq. 11: J_t H_t⁻¹ (Eq. 11) − (Eq. 12) ≡ 0, generic",
             J_t * H_t.inv() * eq11 - eq12, "polynomial identity after clearing det H_t")
    eq13 = J * qddc - J * qdd - J_t * H_t.inv() * tau
    rec.zero("Eq. 13 = Eq. 12 + J_v q̈_vc on the left and J_v q̈_v on the right, which needs q̈_vc = q̈_v: "
             "(Eq. 13) − (Eq. 12) = J_v (q̈_vc − q̈_v), generic", eq13 - eq12 - J_v * (qddc[:nv, :] - qdd[:nv, :]),
             "polynomial identity")

    # Eq. 14 end to end: Eq. 4 and 7 in Eq. 13, with q̈ the plant's answer to Eq. 11 (q̈_v = q̈_vc).
    nv, nt, m = 1, 3, 2
    n = nv + nt
    g = Generic(J=(m, n), A=f"sym{n}", Ht=f"sym{nt}", Phi=(n, 1), Nddq=(n, 1), Jddq=(m, 1), rdd=(m, 1),
                ed=(m, 1), e=(m, 1), Kd=(m, m), Kp=(m, m), tau=(nt, 1))
    J, A, H_t, tau = g["J"], g["A"], g["Ht"], g["tau"]
    Jp = generalized_inverse(J, A)
    N = null_space_projector(J, Jp)
    xdd_c = task_law(g["rdd"], g["ed"], g["e"], g["Kd"], g["Kp"])
    qdd_c = control_acceleration(Jp, N, xdd_c, g["Jddq"], g["Phi"], g["Nddq"])
    qdd = type(qdd_c).vstack(qdd_c[:nv, :], qdd_c[nv:, :] - H_t.inv() * tau)
    e_dd = g["rdd"] - (J * qdd + g["Jddq"])  # ẍ = J q̈ + J̇ q̇, e = r − x
    rec.zero("Eq. 14: ë + K_d ė + K_p e = J_t H_t⁻¹ τ_ext for any weight W⁻¹, any Φ and Ṅ q̇, generic "
             f"(n_v, n_t, m) = ({nv}, {nt}, {m}), W⁻¹ generic symmetric, K_d, K_p generic",
             e_dd + g["Kd"] * g["ed"] + g["Kp"] * g["e"] - J[:, nv:] * H_t.inv() * tau,
             "polynomial identity after clearing det(J W⁻¹ Jᵀ)·det H_t (uses J J# = I and J N = 0)")

    # The same on the robot, with the full plant of Eq. 2 under Eq. 10.
    tau = sp.Matrix([sp.Rational(k - 1, 3) for k in range(r.nt)])
    lp = robot_task_loop(r, inv(inertia_weight(r.H)), tau)
    rec.zero(f"robot {ctx.robot_name!r}, inertia weight, plant Eq. 2 under Eq. 10 with J̇ q̇ from the model: "
             f"Eq. 14 holds exactly at {r.state.describe()}",
             lp["e_dd"] + lp["Kd"] * lp["ed"] + lp["Kp"] * lp["e"] - r.J_t * inv(r.H_t) * tau,
             "exact rational arithmetic")

    rec.note("Eq. 14 holds for every weight and every null-space law: the task error never sees W, Φ or Ṅ, "
             "because J J# = I and J N = 0, and its right-hand side J_t H_t⁻¹ τ_ext does not depend on W.")
    rec.note("Sign: with the physical convention (τ_env = −τ_ext) the right-hand side is −J_t H_t⁻¹ τ_env.")


PROOF = Proof(
    name="eq12_14_task_error_dynamics",
    statement=(
        "From Eq. 11: J_t q̈_tc = J_t q̈_t + J_t H_t⁻¹ τ_ext (Eq. 12), J q̈_c = J q̈ + J_t H_t⁻¹ τ_ext (Eq. 13), "
        "and with Eq. 4 and 7, ë + K_d ė + K_p e = J_t H_t⁻¹ τ_ext (Eq. 14)."
    ),
    assumptions=(
        "Eq. 11 (exact model, q̈_vc = q̈_v, τ_ext on the model side)",
        "J W⁻¹ Jᵀ and H_t invertible",
        "ẍ = J q̈ + J̇ q̇ and e = r − x",
    ),
    expected_verdict="holds with correction",
    body=_body,
)
