"""Eq. 5–6: the identities of the weighted generalized inverse and its null-space projector."""

from __future__ import annotations

from typing import Any

from symbolic.weights import (
    generalized_inverse,
    identity_weight,
    inertia_weight,
    null_space_projector,
    scaled_weight,
    selection_weight_inverse,
)

from .algebra import Generic, inv, robot_at, standard_states
from .core import Context, Proof, Recorder


def identities(J: Any, A: Any) -> dict[str, Any]:
    """The residuals of the five identities for J and the inverse weight A = W⁻¹."""
    Jp = generalized_inverse(J, A)
    N = null_space_projector(J, Jp)
    n, m = J.shape[1], J.shape[0]
    return {
        "J J# = I": J * Jp - J.eye(m),
        "J N = 0": J * N,
        "N N = N": N * N - N,
        "N J# = 0": N * Jp,
        "W⁻¹Nᵀ = N W⁻¹": A * N.T - N * A,
        "_N": N,
        "_n-m": n - m,
    }


def _check_all(rec: Recorder, where: str, J: Any, A: Any, check: str) -> dict[str, Any]:
    """Record the five identities' steps; returns the residuals (and N) for further steps."""
    res = identities(J, A)
    for name, r in res.items():
        if not name.startswith("_"):
            rec.zero(f"{name} {where}", r, check)
    return res


def _trace(N: Any) -> Any:
    return sum((N[i : i + 1, i : i + 1] for i in range(1, N.shape[0])), N[0:1, 0:1])


def _body(rec: Recorder, ctx: Context) -> None:
    for n, m in ((3, 1), (4, 2)):
        g = Generic(J=(m, n), A=f"sym{n}")
        J, A = g["J"], g["A"]
        res = _check_all(rec, f"for a generic {m}×{n} J and generic symmetric {n}×{n} W⁻¹", J, A,
                         "polynomial identity over ZZ[entries] after clearing the common denominator det(J W⁻¹ Jᵀ)")
        rec.zero(f"trace N = n − m = {n - m} (N is idempotent, so rank N = n − m and range N = ker J), "
                 f"generic {m}×{n}", _trace(res["_N"]) - g.const([[n - m]]), "polynomial identity")

    g = Generic(J=(1, 3), W="sym3")
    J, W = g["J"], g["W"]
    Jp = generalized_inverse(J, W.inv())
    N = null_space_projector(J, Jp)
    rec.zero("Nᵀ W = W N with W itself generic symmetric 3×3 (W⁻¹ its adjugate over its determinant)",
             N.T * W - W * N, "polynomial identity after clearing det(W)·(J W⁻¹ Jᵀ)")

    for nv, nt, m in ((1, 2, 1), (2, 2, 2)):
        g = Generic(J=(m, nv + nt), H=f"sym{nv + nt}")
        J, H = g["J"], g["H"]
        _check_all(rec, f"for the singular selection weight W⁻¹ = I_t H_t⁻¹ I_tᵀ of Eq. 21, generic "
                   f"H ({nv}+{nt} joints), J {m}×{nv + nt}", J, selection_weight_inverse(H, nv),
                   "polynomial identity; W⁻¹ has rank n_t < n, so only the W⁻¹ form exists")

    for state in standard_states(ctx.robot, 2):
        r = robot_at(ctx.robot, state)
        weights = {
            "identity": identity_weight(r.n),
            "inertia": inv(inertia_weight(r.H)),
            "scaled k=10": inv(scaled_weight(r.H, r.nv, 10)),
        }
        if r.nt >= r.m:
            weights["selection"] = selection_weight_inverse(r.H, r.nv)
        for wname, A in weights.items():
            res = identities(r.J, A)
            bad = [k for k, v in res.items() if not k.startswith("_") and any(e != 0 for e in v)]
            rank = r.n - (r.J * generalized_inverse(r.J, A)).trace()
            rec.claim(f"all five identities and trace N = n − m for the {wname} weight of robot "
                      f"{ctx.robot_name!r}, exactly at {state.describe()}", not bad and rank == r.n - r.m,
                      "exact rational arithmetic, every residual entry == 0",
                      detail="all residuals exactly 0" if not bad else f"nonzero: {bad}")

    rec.note("Nᵀ W = W N is checked in its W⁻¹ form W⁻¹Nᵀ = N W⁻¹ (multiply by W⁻¹ on both sides); the "
             "two are equivalent when W exists, and only the second makes sense for the singular weight of "
             "Eq. 21.")
    rec.note("Wording: the paper calls Nᵀ 'the projection into the null space of Jᵀ'. Jᵀ maps task forces "
             "to joint torques, so its null space lies in task space and is {0}; what holds is that N "
             "projects onto ker J (along range J#) and Nᵀ projects onto ker J#ᵀ along range Jᵀ, so Nᵀ removes "
             "every torque Jᵀ F that a task force produces.")
    rec.note("Only J W⁻¹ Jᵀ invertible is needed (not W): the same identities hold for the singular "
             "selection weight, wherever J_t H_t⁻¹ J_tᵀ is invertible.")


PROOF = Proof(
    name="eq05_06_projector_identities",
    statement=(
        "For J# = W⁻¹Jᵀ(JW⁻¹Jᵀ)⁻¹ (Eq. 5) and N = I − J#J (Eq. 6): J J# = I, J N = 0, N N = N, "
        "N J# = 0 and NᵀW = W N (for a singular W⁻¹: W⁻¹Nᵀ = N W⁻¹), and rank N = n − m."
    ),
    assumptions=(
        "W⁻¹ symmetric (positive definite, or positive semidefinite as in Eq. 21)",
        "J W⁻¹ Jᵀ invertible (J full row rank m, and for Eq. 21 J_t full row rank)",
    ),
    expected_verdict="holds",
    body=_body,
)
