"""The separation remark of Section 3.2.2: under Eq. 21 the task never reaches the platform."""

from __future__ import annotations

from symbolic.weights import (
    generalized_inverse,
    inertia_weight,
    null_space_projector,
    null_space_projector_derivative,
    scaled_weight,
    selection_weight_inverse,
)

from .algebra import Generic, inv, robot_at, standard_states
from .core import Context, Proof, Recorder


def _body(rec: Recorder, ctx: Context) -> None:
    for nv, nt, m in ((1, 2, 1), (1, 3, 2)):
        n = nv + nt
        g = Generic(J=(m, n), Jd=(m, n), H=f"sym{n}", Hd=f"sym{n}")
        J, Jd, H, Hd = g["J"], g["Jd"], g["H"], g["Hd"]
        S = selection_weight_inverse(H, nv)
        Jp = generalized_inverse(J, S)
        N = null_space_projector(J, Jp)
        dims = f"generic (n_v, n_t, m) = ({nv}, {nt}, {m})"
        rec.zero(f"J# has zero platform rows under Eq. 21, {dims}", Jp[:nv, :], "polynomial identity")
        rec.zero(f"the platform rows of N are [I 0], constant, {dims}",
                 N[:nv, :] - g.eye(n)[:nv, :], "polynomial identity")
        if m == 1:  # Ṅ for m = 2 costs a minute generically; the robot states below cover m = 2
            Ht_inv = H[nv:, nv:].inv()
            S_dot = type(S).vstack(g.zeros(nv, n), type(S).hstack(g.zeros(nt, nv), -Ht_inv * Hd[nv:, nv:] * Ht_inv))
            Nd = null_space_projector_derivative(J, Jd, S, S_dot)
            rec.zero(f"so the platform rows of Ṅ vanish (Ṅ from J̇ and Ḣ_t), and q̈_vc = Φ_v: the platform is "
                     f"driven by the null-space law alone, {dims}", Nd[:nv, :], "polynomial identity")
        rec.zero(f"the arm part J#_t of J# is a right inverse of J_t (J_t J#_t = I): the arm alone executes the "
                 f"task, {dims}", J[:, nv:] * Jp[nv:, :] - g.eye(m), "polynomial identity")
        rec.zero(f"and the arm cancels the platform's task-space motion: J_t N_tv = −J_v (N_tv the arm rows of "
                 f"N's platform columns), {dims}", J[:, nv:] * N[nv:, :nv] + J[:, :nv], "polynomial identity")

    for state in standard_states(ctx.robot, 2):
        r = robot_at(ctx.robot, state)
        if r.nt >= r.m:
            S = selection_weight_inverse(r.H, r.nv)
            rec.zero(f"robot {ctx.robot_name!r}: J# has zero platform rows under Eq. 21 exactly at {state.describe()}",
                     generalized_inverse(r.J, S)[: r.nv, :], "exact rational arithmetic")
            Ht_inv = inv(r.H_t)
            S_dot = selection_weight_inverse(r.H, r.nv) * 0
            S_dot[r.nv :, r.nv :] = -Ht_inv * r.Hdot[r.nv :, r.nv :] * Ht_inv
            rec.zero("and the platform rows of Ṅ vanish there (Ṅ from the model's J̇ and Ḣ)",
                     null_space_projector_derivative(r.J, r.Jdot, S, S_dot)[: r.nv, :], "exact rational arithmetic")
        for wname, A in (("inertia", inv(inertia_weight(r.H))), ("scaled k=10", inv(scaled_weight(r.H, r.nv, 10)))):
            rec.nonzero(f"contrast: with the {wname} weight J# has nonzero platform rows (the platform takes part "
                        "in the task)", generalized_inverse(r.J, A)[: r.nv, :], "exact rational arithmetic")

    rec.note("Meaning: with Eq. 21, q̈_c = J#(ẍ_c − J̇q̇) + N(Φ − Ṅq̇) has platform rows q̈_vc = Φ_v exactly. The "
             "task acceleration never reaches the platform; the arm alone tracks the task (J_t J#_t = I) and also "
             "cancels whatever the platform does (J_t N_tv = −J_v). The platform is a free secondary-task device "
             "(obstacle avoidance, Section 5.2.1); the reachable task is the arm's workspace around the moving base, "
             "and the controller breaks down where the arm alone is singular. This is why the paper calls the "
             "separation 'not desired' and uses the scaled weight instead.")


PROOF = Proof(
    name="selection_weight_separates_subsystems",
    statement=(
        "Under the selection weight (Eq. 21) both subsystems are separated: J# has zero platform rows, the platform "
        "rows of N are [I 0] (so those of Ṅ vanish), and the platform's commanded acceleration is the null-space "
        "law's alone, q̈_vc = Φ_v."
    ),
    assumptions=("H symmetric positive definite", "rank J_t = m"),
    expected_verdict="holds",
    body=_body,
)
