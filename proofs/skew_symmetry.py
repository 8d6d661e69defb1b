"""Ḣ − 2C is skew-symmetric for the Christoffel C: in general, for the robot symbolically, and exactly."""

from __future__ import annotations

from typing import Any

import sympy as sp

from symbolic import derive

from .algebra import robot_at, standard_states
from .core import Context, Proof, Recorder
from .trig_polynomials import NotPolynomial, TrigPolynomials


# Beyond this many arm links the symbolic expansion of Ḣ − 2C takes tens of seconds (1 s at 4 links).
SYMBOLIC_MAX_LINKS = 5


def christoffel_coriolis(H: sp.Matrix, q: list, dq: list) -> sp.Matrix:
    """C_ij = Σ_k ½(∂H_ij/∂q_k + ∂H_ik/∂q_j − ∂H_jk/∂q_i) q̇_k, written here independently of the model."""
    n = len(q)
    return sp.Matrix(n, n, lambda i, j: sum(
        sp.Rational(1, 2) * (sp.diff(H[i, j], q[k]) + sp.diff(H[i, k], q[j]) - sp.diff(H[j, k], q[i])) * dq[k]
        for k in range(n)))


def rate_residual(model: Any) -> tuple[sp.Matrix, str]:
    """Ḣ − Σ_k ∂H/∂q_k q̇_k for a derived model, and how it was computed.

    By the chain rule in the ring of sines and cosines (:mod:`proofs.trig_polynomials`) where
    the entries are polynomials there, else by SymPy's ``diff``.
    """
    q, dq = list(model.q), list(model.dq)
    try:
        R = TrigPolynomials([*model.H, *model.Hdot], [*q, *dq])
        res = [R.expr(R.poly(hd) - R.time_derivative(R.poly(h), q, dq)) for h, hd in zip(model.H, model.Hdot)]
        return sp.Matrix(model.n, model.n, res), "the chain rule in QQ[sin, cos, q, q̇]: every entry's difference is the zero polynomial"
    except NotPolynomial:
        rate = sum((sp.diff(model.H, q[k]) * dq[k] for k in range(model.n)), sp.zeros(model.n))
        return model.Hdot - rate, "expand of each entry"


def kinetic_energy_gradient(model: Any) -> sp.Matrix:
    """∂T/∂q of a derived model (the chain rule in the ring, else SymPy's ``diff``)."""
    q = list(model.q)
    try:
        R = TrigPolynomials([model.T], [*q, *model.dq])
        T = R.poly(model.T)
        return sp.Matrix([R.expr(R.partial(T, qk)) for qk in q])
    except NotPolynomial:
        return sp.Matrix([sp.diff(model.T, qk) for qk in q])


def _body(rec: Recorder, ctx: Context) -> None:
    n = 3
    q = list(sp.symbols(f"q1:{n + 1}", real=True))
    dq = list(sp.symbols(f"dq1:{n + 1}", real=True))
    H = sp.Matrix(n, n, lambda i, j: sp.Function(f"h{min(i, j)}{max(i, j)}")(*q))
    Hdot = sp.Matrix(n, n, lambda i, j: sum(sp.diff(H[i, j], q[k]) * dq[k] for k in range(n)))
    S = Hdot - 2 * christoffel_coriolis(H, q, dq)
    rec.zero("for ANY symmetric H(q) (generic functions h_ij(q1, q2, q3)), Ḣ − 2C with the Christoffel C is "
             "skew-symmetric: (Ḣ − 2C) + (Ḣ − 2C)ᵀ = 0", S + S.T, "expand; the derivative terms cancel pairwise")

    model = derive(ctx.robot)
    if model.nt <= SYMBOLIC_MAX_LINKS:
        S = model.Hdot - 2 * model.C
        rec.zero(f"robot {ctx.robot_name!r}, the project's own C and Ḣ (symbolic.derive): Ḣ − 2C + (Ḣ − 2C)ᵀ = 0 "
                 "symbolically, for all q and q̇", S + S.T, "expand of each entry (sin/cos of joint sums as atoms)")
        residual, how = rate_residual(model)
        rec.zero("and its Ḣ is the time derivative of H: Ḣ − Σ_k ∂H/∂q_k q̇_k = 0, symbolically", residual, how)
    else:
        rec.skip(f"robot {ctx.robot_name!r}: Ḣ − 2C skew-symmetric symbolically",
                 f"{model.nt} arm links: the symbolic expansion takes tens of seconds beyond {SYMBOLIC_MAX_LINKS}; "
                 "the exact rational states below check the robot instead")
    dT = kinetic_energy_gradient(model)
    for state in standard_states(ctx.robot, 2):
        r = robot_at(ctx.robot, state)
        skew = r.Hdot - 2 * r.C
        rec.zero(f"exactly at {state.describe()}: Ḣ − 2C + (Ḣ − 2C)ᵀ = 0 and q̇ᵀ(Ḣ − 2C)q̇ = 0",
                 sp.Matrix.vstack(skew + skew.T, (r.dq.T * skew * r.dq) * sp.ones(1, r.n)), "exact rational arithmetic")
        rec.zero("C q̇ is the Coriolis/centrifugal vector of the Lagrangian: C q̇ = Ḣ q̇ − ∂T/∂q (from "
                 "d/dt ∂T/∂q̇ − ∂T/∂q = H q̈ + Ḣ q̇ − ∂T/∂q)", r.C * r.dq - (r.Hdot * r.dq - r.exact(dT)),
                 "exact rational arithmetic, T from symbolic.derive")

    rec.note("Skew-symmetry depends on the choice of C (only C q̇ is unique); the Christoffel form makes it hold. "
             "It is what makes ½ q̇ᵀ H q̇ a passive storage function and Ẇ appear in Eq. 17 for W = H.")


PROOF = Proof(
    name="skew_symmetry_hdot_minus_2c",
    statement="Ḣ − 2C is skew-symmetric for the Christoffel-symbol C of Eq. 1, and C q̇ is the Coriolis vector.",
    assumptions=("C built from the Christoffel symbols of the first kind of H",),
    expected_verdict="holds",
    body=_body,
)
