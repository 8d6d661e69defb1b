"""Eq. 11 from Eq. 2 and Eq. 10: the arm's closed loop under the combined controller."""

from __future__ import annotations

import sympy as sp

from .algebra import Generic, robot_at, standard_states
from .closed_loop import arm_torque, combined_plant
from .core import Context, Proof, Recorder

_CORIOLIS = (
    "evaluate the Coriolis term of Eq. 10 at the measured q̇ (as Eq. 3 and the unnumbered equation "
    "before Eq. 11 do): τ_tc = [Ĥ_tv Ĥ_t] q̈_c + [Ĉ_tv Ĉ_t] q̇ + ĝ_t; or add the assumption q̇_tc = q̇_t, "
    "which fails as soon as τ_ext ≠ 0"
)


def _body(rec: Recorder, ctx: Context) -> None:
    nv, nt = 1, 2
    n = nv + nt
    g = Generic(H=f"sym{n}", C=(n, n), G=(n, 1), dq=(n, 1), dqc=(n, 1), qddc=(n, 1), qddt=(nt, 1), tau=(nt, 1))
    H, C, gv, dq, dqc, qddc, qddt, tau = (g[k] for k in ("H", "C", "G", "dq", "dqc", "qddc", "qddt", "tau"))
    H_t, H_tv = H[nv:, nv:], H[nv:, :nv]
    qdd_vc, qdd_tc = qddc[:nv, :], qddc[nv:, :]
    eq11 = H_t * qdd_tc - H_t * qddt - tau  # Eq. 11 as printed, moved to one side

    # The plant's arm rows with q̈_v = q̈_vc and the paper's sign: τ_ext on the model side.
    tau_c = arm_torque(H, (C * dq)[nv:, :], gv[nv:, :], qddc, nv)
    plant = H_tv * qdd_vc + H_t * qddt + (C * dq)[nv:, :] + gv[nv:, :] + tau - tau_c
    rec.zero("Eq. 2 (arm rows, τ_ext on the model side) with Eq. 10 (arm rows [H_tv H_t], measured q̇), "
             "Ĥ = H, Ĉ = C, ĝ = g and q̈_v = q̈_vc is the same equation as Eq. 11: plant + Eq. 11 residual ≡ 0, "
             f"generic H, C, g, q̇, q̈_c, q̈_t, τ_ext (n_v = {nv}, n_t = {nt})", plant + eq11,
             "polynomial identity in every entry")

    plant_env = H_tv * qdd_vc + H_t * qddt + (C * dq)[nv:, :] + gv[nv:, :] - tau - tau_c
    rec.zero("with the physical convention H q̈ + C q̇ + g = τ + τ_env (τ_env: the torque the environment "
             "applies), the plant gives H_t q̈_tc = H_t q̈_t − τ_env", plant_env + (H_t * qdd_tc - H_t * qddt + tau),
             "polynomial identity")
    rec.nonzero("so Eq. 11 as printed comes out only with τ_ext = −τ_env: with τ_env in its place the residual "
                "is −2 τ_env ≠ 0", plant_env + (H_t * qdd_tc - H_t * qddt - tau), "numerator not the zero polynomial")

    # Eq. 10 exactly as printed: the Coriolis term multiplies the commanded speeds q̇_c.
    dq_c = type(dq).vstack(dq[:nv, :], dqc[nv:, :])  # q̇_vc = q̇_v (velocity tracking), q̇_tc free
    tau_printed = H[nv:, :] * qddc + (C * dq_c)[nv:, :] + gv[nv:, :]
    plant_printed = H_tv * qdd_vc + H_t * qddt + (C * dq)[nv:, :] + gv[nv:, :] + tau - tau_printed
    rec.zero("Eq. 10 as printed, with q̇_c in the Coriolis term (q̇_vc = q̇_v granted by the velocity loop, "
             "q̇_tc free), and only the paper's assumptions Ĥ = H, q̈_vc = q̈_v: does Eq. 11 follow?",
             plant_printed + eq11, "polynomial identity (fails: residual C_t (q̇_tc − q̇_t))",
             kind="scope", correction=_CORIOLIS)

    state = standard_states(ctx.robot, 1)[0]
    r = robot_at(ctx.robot, state)
    H_vt, H_tv_r, H_v = r.H[: r.nv, r.nv :], r.H[r.nv :, : r.nv], r.H[: r.nv, : r.nv]
    rec.claim("Eq. 10 as printed uses the block [Ĥ_vt Ĥ_t] (and [Ĉ_vt Ĉ_t]) in the arm's row: is Ĥ_vt the "
              "arm–platform block H_tv it must be?", H_vt.shape == H_tv_r.shape and H_vt == H_tv_r,
              "shape and exact value of H_vt against H_tv for the robot",
              kind="notation", detail=f"H_vt is {H_vt.shape[0]}×{H_vt.shape[1]}, H_tv is "
              f"{H_tv_r.shape[0]}×{H_tv_r.shape[1]}", correction="[Ĥ_tv Ĥ_t] and [Ĉ_tv Ĉ_t] in Eq. 10")
    rec.claim("the unnumbered equation before Eq. 11 writes [Ĥ_v Ĥ_t] and [Ĉ_v Ĉ_t]: is H_v the block H_tv?",
              H_v.shape == H_tv_r.shape and H_v == H_tv_r, "shape and exact value of H_v against H_tv",
              kind="notation", detail=f"H_v is {H_v.shape[0]}×{H_v.shape[1]}",
              correction="[Ĥ_tv Ĥ_t] and [Ĉ_tv Ĉ_t], as in the corrected Eq. 10")

    qdd_c = sp.Matrix([sp.Rational(k, 7) - 1 for k in range(r.n)])
    tau_ext = sp.Matrix([sp.Rational(1 + k, 5) for k in range(r.nt)])
    Cdq_t = (r.C * r.dq)[r.nv :, :]
    tau_t = arm_torque(r.H, Cdq_t, r.g[r.nv :, :], qdd_c, r.nv)
    qdd = combined_plant(r.H, Cdq_t, r.g[r.nv :, :], tau_t, tau_ext, qdd_c[: r.nv, :], r.nv)
    rec.zero(f"robot {ctx.robot_name!r}: the arm's acceleration from Eq. 2 under Eq. 10 satisfies Eq. 11 exactly "
             f"at {state.describe()}", r.H_t * qdd_c[r.nv :, :] - r.H_t * qdd[r.nv :, :] - tau_ext,
             "exact rational arithmetic")
    dq_tc = r.dq[r.nv :, :] + sp.Matrix([sp.Rational(1, 3)] * r.nt)
    tau_lit = tau_t + (r.C[r.nv :, r.nv :] * (dq_tc - r.dq[r.nv :, :]))
    qdd_lit = combined_plant(r.H, Cdq_t, r.g[r.nv :, :], tau_lit, tau_ext, qdd_c[: r.nv, :], r.nv)
    rec.zero(f"robot {ctx.robot_name!r}: Eq. 10 as printed with q̇_tc = q̇_t + 1/3 at the same state: does Eq. 11 "
             "still hold? (it does only if C_t vanishes, e.g. for a one-link arm)",
             r.H_t * qdd_c[r.nv :, :] - r.H_t * qdd_lit[r.nv :, :] - tau_ext, "exact rational arithmetic",
             kind="scope", correction=_CORIOLIS)

    rec.note("Sign of τ_ext: the paper adds τ_ext on the model side (H q̈ + C q̇ + g + τ_ext = τ), so its τ_ext is "
             "the torque the joints exert on the environment, the negative of the torque the environment "
             "exerts on the robot. With that reading Eq. 11 and everything after it (Eq. 12–19) are right; "
             "with the physical convention (τ_env added to τ) every τ_ext term of Eq. 11–19 changes sign.")
    rec.note("Eq. 11 is exact: it needs Ĥ = H, Ĉ = C, ĝ = g and perfect platform acceleration tracking "
             "(q̈_vc = q̈_v, which implies q̇_vc = q̇_v), plus the measured q̇ in the Coriolis term of Eq. 10.")


PROOF = Proof(
    name="eq11_combined_closed_loop",
    statement=(
        "Combining the arm rows of Eq. 2 with the torque controller Eq. 10, under Ĥ = H, Ĉ = C, ĝ = g and "
        "q̈_vc = q̈_v, gives H_t q̈_tc = H_t q̈_t + τ_ext,t (Eq. 11)."
    ),
    assumptions=(
        "exact model: Ĥ = H, Ĉ = C, ĝ = g",
        "ideal platform velocity loop: q̈_vc = q̈_v (hence q̇_vc = q̇_v)",
        "τ_ext on the model side: H q̈ + C q̇ + g + τ_ext = τ (the paper's placement)",
    ),
    expected_verdict="does not hold as written",
    body=_body,
)
