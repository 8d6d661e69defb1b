"""Section 5.1.1: the scaled weight W(k), its printed form, and when it is positive definite."""

from __future__ import annotations

import sympy as sp
from sympy.polys.matrices import DomainMatrix

from symbolic.weights import scaled_weight

from .algebra import Generic, det, inv, is_positive_definite, largest_eigenvalue, robot_at, standard_states
from .core import Context, Proof, Recorder

_BLOCK = "W = [[H_v, H_vt], [H_tv, k H_t]]: the lower-left block is H_tv = H_vtᵀ (n_t × n_v), not H_vt"


def _det_in(M: sp.Matrix, x: sp.Symbol) -> sp.Expr:
    """det M for M polynomial in x with rational coefficients, in QQ[x] (SymPy's own det is slow here)."""
    dom = sp.QQ[x]
    return dom.to_sympy(DomainMatrix.from_Matrix(M.applyfunc(sp.expand)).convert_to(dom).det())


def _body(rec: Recorder, ctx: Context) -> None:
    r = robot_at(ctx.robot, standard_states(ctx.robot, 1)[0])
    nv = r.nv
    H_v, H_vt, H_t = r.H[:nv, :nv], r.H[:nv, nv:], r.H[nv:, nv:]
    try:
        printed = sp.Matrix.vstack(sp.Matrix.hstack(H_v, H_vt), sp.Matrix.hstack(H_vt, 10 * H_t))
        same, detail = printed == scaled_weight(r.H, nv, 10), "the blocks fit (n_v = n_t) but H_vt ≠ H_tv"
    except sp.ShapeError as exc:
        same, detail = False, f"ShapeError: {exc}"
    rec.claim(f"Section 5.1.1 as printed, [[H_v, H_vt], [H_vt, k H_t]], for robot {ctx.robot_name!r}: is it the "
              "symmetric W(k)?", same, f"assemble the printed blocks (H_vt is {H_vt.shape[0]}×{H_vt.shape[1]}) and "
              "compare with scaled_weight at k = 10", kind="notation", detail=detail, correction=_BLOCK)
    g = Generic(H="sym4", k=())
    H, k = g["H"], g["k"]
    printed = type(H).vstack(type(H).hstack(H[:2, :2], H[:2, 2:]), type(H).hstack(H[:2, 2:], H[2:, 2:] * k))
    rec.nonzero("even where the printed blocks fit (n_v = n_t = 2, generic H) the printed W is not symmetric",
                printed - printed.T, "polynomial identity: Wᵀ − W ≠ 0")

    for nv_, nt_ in ((1, 2), (2, 2)):
        n = nv_ + nt_
        g = Generic(H=f"sym{n}", k=())
        H, k = g["H"], g["k"]
        W = scaled_weight(H, nv_, k)
        Hv, Hvt, Htv, Ht = H[:nv_, :nv_], H[:nv_, nv_:], H[nv_:, :nv_], H[nv_:, nv_:]
        rec.zero(f"scaled_weight(H, n_v, k) is [[H_v, H_vt], [H_tv, k H_t]], generic (n_v, n_t) = ({nv_}, {nt_})",
                 W - type(H).vstack(type(H).hstack(Hv, Hvt), type(H).hstack(Htv, Ht * k)), "polynomial identity")
        S = Htv * Hv.inv() * Hvt
        L = type(H).vstack(type(H).hstack(g.eye(nv_), g.zeros(nv_, nt_)), type(H).hstack(Htv * Hv.inv(), g.eye(nt_)))
        D = type(H).vstack(type(H).hstack(Hv, g.zeros(nv_, nt_)), type(H).hstack(g.zeros(nt_, nv_), Ht * k - S))
        rec.zero("congruence W(k) = L diag(H_v, k H_t − H_tv H_v⁻¹ H_vt) Lᵀ with L unit lower triangular, so "
                 "(Sylvester's law of inertia) W(k) ≻ 0 ⟺ H_v ≻ 0 and k H_t − H_tv H_v⁻¹ H_vt ≻ 0",
                 W - L * D * L.T, "polynomial identity")
        lam = g.eye(nt_) * k - Ht.inv() * S
        rec.zero("det(k H_t − S) = det H_t · det(k I − H_t⁻¹ S), S = H_tv H_v⁻¹ H_vt: with H_t ≻ 0, k H_t − S ≻ 0 "
                 "⟺ k I − H_t^{-1/2} S H_t^{-1/2} ≻ 0 ⟺ k > λ_max(H_t⁻¹ S) (similar matrices)",
                 (Ht * k - S).det() - Ht.det() * lam.det(), "polynomial identity in k and the entries of H")

    for state in standard_states(ctx.robot, 2):
        r = robot_at(ctx.robot, state)
        H_v, H_vt, H_tv, H_t = r.H[:nv, :nv], r.H[:nv, nv:], r.H[nv:, :nv], r.H[nv:, nv:]
        M = inv(H_t) * H_tv * inv(H_v) * H_vt
        lam, lo, hi = largest_eigenvalue(M)
        where = f"robot {ctx.robot_name!r} at {state.describe()}"
        rec.claim(f"W(k) ≻ 0 just above the bound and not just below (k = λ_max ± {float(hi - lo):.0e}), "
                  f"{where}", is_positive_definite(scaled_weight(r.H, nv, hi))
                  and not is_positive_definite(scaled_weight(r.H, nv, lo)),
                  "Sylvester's criterion, exact, at rational k bracketing λ_max(H_t⁻¹ H_tv H_v⁻¹ H_vt)",
                  detail=f"λ_max ≈ {float(lam):.6g}")
        kk = sp.Symbol("kk")
        p = det(H_v) * _det_in(kk * H_t - H_tv * inv(H_v) * H_vt, kk)
        char = _det_in(kk * sp.eye(r.nt) - M, kk)
        rec.zero("det W(k) = det H_v · det H_t · charpoly(H_t⁻¹ S)(k), whose largest root is λ_max: W(λ_max) is "
                 "singular and the bound is sharp", sp.Matrix([sp.expand(p - det(H_v) * det(H_t) * char)]),
                 "polynomial identity in k with exact rational coefficients")
        rec.claim("the bound is below 1 (H ≻ 0 makes H_t − S ≻ 0), so every k ≥ 1, the paper's k = 10 included, "
                  "gives a positive definite W", bool(lam < 1) and is_positive_definite(scaled_weight(r.H, nv, 10)),
                  "exact comparison and Sylvester's criterion", detail=f"λ_max ≈ {float(lam):.6g} < 1")

    rec.note("The bound k* = λ_max(H_t⁻¹ H_tv H_v⁻¹ H_vt) depends on q (through the yaw and the arm angles); as a "
             "constant for all configurations use its supremum, which is still < 1. At k = k* the matrix W(k) "
             "is singular and below it indefinite: J# from it is then no longer a weighted minimum-norm inverse.")
    rec.note("k = 1 gives W = H; k > 1 makes arm motion more expensive and pushes the task onto the platform, which "
             "is what Section 5.1.1 wants (the heavy platform would otherwise barely move).")


PROOF = Proof(
    name="scaled_weight_positive_definite",
    statement=(
        "The scaled weight of Section 5.1.1, W(k) = [[H_v, H_vt], [H_tv, k H_t]], is symmetric, and it is positive "
        "definite exactly when k > λ_max(H_t⁻¹ H_tv H_v⁻¹ H_vt), a bound below 1."
    ),
    assumptions=("H symmetric positive definite",),
    expected_verdict="holds with correction",
    body=_body,
)
