"""Eq. 20 (dynamic consistency) fails under the inertia weight W = H in the combined system: an exact counterexample."""

from __future__ import annotations

import sympy as sp

from symbolic.weights import generalized_inverse, inertia_weight, null_space_projector, selection_weight_inverse

from .algebra import inv, robot_at, standard_states
from .core import Context, Proof, Recorder, max_abs
from .eq20_21_selection_weight import consistency_residual


def _body(rec: Recorder, ctx: Context) -> None:
    worst = sp.Integer(0)
    for state in standard_states(ctx.robot, 3):
        r = robot_at(ctx.robot, state)
        A = inv(inertia_weight(r.H))
        res = consistency_residual(r.J, A, r.H, r.nv)
        rec.nonzero(f"robot {ctx.robot_name!r}, W = H: N_t H_t⁻¹ J_tᵀ ≠ 0 exactly at {state.describe()} "
                    "(an end-effector force accelerates the null space)", res, "exact rational arithmetic")
        ratio = max_abs(res) / max_abs(inv(r.H_t) * r.J_t.T)
        worst = max(worst, ratio)
        Jp = generalized_inverse(r.J, A)
        rec.nonzero("the reason: the inertia-weighted J# has nonzero platform rows (the task is shared with the "
                    "platform), while every consistent J# equals the selection one, whose platform rows are 0",
                    Jp[: r.nv, :], "exact rational arithmetic")
        N = null_space_projector(r.J, Jp)
        rec.zero("at the same state W = H is consistent for FULL torque control (Khatib): J H⁻¹ Nᵀ = 0; what "
                 "fails is only the combined-system condition", r.J * A * N.T, "exact rational arithmetic")
        if r.nt >= r.m:
            rec.zero("and at the same state the selection weight of Eq. 21 gives an exact zero residual",
                     consistency_residual(r.J, selection_weight_inverse(r.H, r.nv), r.H, r.nv),
                     "exact rational arithmetic")
    rec.note(f"Size of the failure on {ctx.robot_name!r}: max |N_t H_t⁻¹ J_tᵀ| / max |H_t⁻¹ J_tᵀ| up to "
             f"{float(worst):.3g} at these states. It is small because the platform is heavy (W = H puts almost "
             "all of the task on the arm), which is why Section 4.3 finds the inertia weight 'quite similar to a "
             "dynamically consistent system'. It would vanish only if the inertia-weighted J# coincided with the "
             "selection one of Eq. 21 (proof consistent_weights_family), in particular had no platform rows.")


PROOF = Proof(
    name="eq20_dynamic_consistency_fails_under_inertia_weight",
    statement=(
        "With the inertia weight W = H, the combined system is not dynamically consistent: N_t H_t⁻¹ J_tᵀ ≠ 0 "
        "(Sections 3.2.2 and 5.1.1)."
    ),
    assumptions=("the robot's own H and J at rational configurations", "rank J = m"),
    expected_verdict="holds",
    body=_body,
)
