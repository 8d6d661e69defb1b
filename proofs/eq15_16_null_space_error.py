"""Eq. 15–16: the null-space error dynamics, with the Ṅ terms of Eq. 4 and 8 kept exactly."""

from __future__ import annotations

from typing import Any

import sympy as sp

from symbolic.weights import generalized_inverse, null_space_projector, null_space_projector_derivative

from .algebra import Generic, inv, robot_at, standard_states
from .closed_loop import null_space_closed_loop, robot_null_space_loop
from .core import Context, Proof, Recorder


def null_space_residual(*args: Any, **kwargs: Any) -> Any:
    """N(ë_n + K_n ė_n) − N_t H_t⁻¹ τ_ext for the closed loop (see :func:`null_space_closed_loop`)."""
    return null_space_closed_loop(*args, **kwargs)["residual16"]


def _body(rec: Recorder, ctx: Context) -> None:
    nv, nt, m = 1, 2, 1
    n = nv + nt
    r = robot_at(ctx.robot, standard_states(ctx.robot, 1)[0])
    rec.shapes("the unnumbered equation before Eq. 15, N_t q̈_c: N_t has n_t columns, q̈_c has n rows",
               lambda: r.H[:, r.nv :] * sp.zeros(r.n, 1), f"N_t ({r.n}×{r.nt}) times q̈_c ({r.n}×1)",
               correction="N_t q̈_tc = N_t q̈_t + N_t H_t⁻¹ τ_ext (the arm part q̈_tc of q̈_c)")

    g = Generic(N=(n, n), Ht=f"sym{nt}", qddc=(n, 1), qdd=(n, 1), tau=(nt, 1))
    N, H_t, qddc, qdd, tau = (g[k] for k in ("N", "Ht", "qddc", "qdd", "tau"))
    eq11 = H_t * qddc[nv:, :] - H_t * qdd[nv:, :] - tau
    eq_t = N[:, nv:] * qddc[nv:, :] - N[:, nv:] * qdd[nv:, :] - N[:, nv:] * H_t.inv() * tau
    eq15 = N * qddc - N * qdd - N[:, nv:] * H_t.inv() * tau
    rec.zero("N_t H_t⁻¹ times Eq. 11 gives the corrected unnumbered equation, for any N, generic",
             N[:, nv:] * H_t.inv() * eq11 - eq_t, "polynomial identity")
    rec.zero("Eq. 15 = that equation + N_v (q̈_vc − q̈_v): it needs q̈_vc = q̈_v, generic",
             eq15 - eq_t - N[:, :nv] * (qddc[:nv, :] - qdd[:nv, :]), "polynomial identity")

    g = Generic(J=(m, n), A=f"sym{n}", D=(n, n), Ht=f"sym{nt}", xc=(m, 1), pdd=(n, 1), pd=(n, 1), dq=(n, 1),
                Kn=(n, n), tau=(nt, 1), qdd=(n, 1))
    J, A = g["J"], g["A"]
    res = null_space_residual(J, A, g["D"], g["Ht"], nv, g["xc"], g["pdd"], g["pd"], g["dq"], g["Kn"], g["tau"])
    rec.zero("Eq. 16: N(ë_n + K_n ė_n) = N_t H_t⁻¹ τ_ext exactly, with ë_n = d/dt ė_n = Ṅ(φ̇ − q̇) + N(φ̈ − q̈), for "
             "EVERY matrix standing for Ṅ (generic D), generic W⁻¹, J, non-symmetric K_n, φ̇, φ̈, q̇, τ_ext "
             f"(n_v, n_t, m) = ({nv}, {nt}, {m})", res,
             "polynomial identity (uses only N N = N and N J# = 0; no property of Ṅ)")
    Jp = generalized_inverse(J, A)
    rec.zero("the decomposition used: q̈ = J#(ẍ − J̇ q̇) + N q̈ = J# J q̈ + N q̈, generic",
             Jp * (J * g["qdd"]) + null_space_projector(J, Jp) * g["qdd"] - g["qdd"], "polynomial identity")

    # Ṅ itself: the analytic formula is the derivative, and N Ṅ ≠ 0, so the Ṅ terms are needed.
    g = Generic(s=(), J=(1, 3), Jd=(1, 3), A="sym3", Ad="sym3")
    s, J, Jd, A, Ad = g["s"], g["J"], g["Jd"], g["A"], g["Ad"]
    Js, As = J + Jd * s, A + Ad * s
    N_s = null_space_projector(Js, generalized_inverse(Js, As))
    Nd = null_space_projector_derivative(J, Jd, A, Ad)
    rec.zero("Ṅ = −J̇# J − J# J̇ (symbolic.weights) is the derivative: d/ds N(J + s J̇, W⁻¹ + s Ẇ⁻¹) at s = 0, "
             "generic 1×3 J, symmetric W⁻¹", N_s.diff(s).subs(s, 0) - Nd, "polynomial identity")
    N = null_space_projector(J, generalized_inverse(J, A))
    rec.zero("differentiating N N = N: Ṅ N + N Ṅ = Ṅ, so N Ṅ = Ṅ J# J, generic", Nd * N + N * Nd - Nd,
             "polynomial identity")

    A = inv(r.H)
    loop = robot_null_space_loop(r, A, -A * r.Hdot * A)
    rec.zero(f"robot {ctx.robot_name!r}, inertia weight, true Ṅ from Ḣ and J̇, plant Eq. 2 under Eq. 10: Eq. 16 "
             f"exactly at {r.state.describe()}", loop["residual16"], "exact rational arithmetic")
    loop = robot_null_space_loop(r, A, -A * r.Hdot * A, with_ndot=False)
    rec.nonzero(f"robot {ctx.robot_name!r}: a controller without the Ṅ terms of Eq. 4 and 8 leaves the residual "
                "−N Ṅ (φ̇ − q̇) ≠ 0 in Eq. 16 (the Ṅ terms are necessary)", loop["residual16"],
                "exact rational arithmetic")

    rec.note("Eq. 16 holds exactly, not only for constant N: the Ṅ φ̇ term of Φ (Eq. 8) and the −Ṅ q̇ term of "
             "Eq. 4 combine into N Ṅ (φ̇ − q̇), which is exactly N times the Ṅ part of ë_n. Only N N = N is "
             "used, pointwise in time. The condition is that the controller's Ṅ is the true derivative of N.")
    rec.note("ë_n is not N ë_n (N Ṅ ≠ 0); Eq. 16 only involves N ë_n, so this does not matter there.")


PROOF = Proof(
    name="eq15_16_null_space_error_dynamics",
    statement=(
        "From Eq. 11: N_t q̈_tc = N_t q̈_t + N_t H_t⁻¹ τ_ext, N q̈_c = N q̈ + N_t H_t⁻¹ τ_ext (Eq. 15), and with "
        "Eq. 4 and 8, N(ë_n + K_n ė_n) = N_t H_t⁻¹ τ_ext (Eq. 16), ė_n = N(φ̇ − q̇)."
    ),
    assumptions=(
        "Eq. 11 (exact model, q̈_vc = q̈_v, τ_ext on the model side)",
        "the Ṅ in Eq. 4 and 8 is the true time derivative of N",
        "J W⁻¹ Jᵀ and H_t invertible",
    ),
    expected_verdict="holds with correction",
    body=_body,
)
