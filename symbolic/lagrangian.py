"""The Lagrangian model H, C, g and the task kinematics x, J, J̇, written once for any backend.

.. math::

    T = \\tfrac12 \\dot q^T H(q) \\dot q,\\qquad
    H = \\sum_b m_b J_{c,b}^T J_{c,b} + I_b J_{\\omega,b}^T J_{\\omega,b} + \\mathrm{diag}(a),

which is :math:`\\partial^2 T / \\partial \\dot q^2` of the bodies' kinetic energy, with the
armature :math:`a` on the diagonal. C is built from the Christoffel symbols of the first kind,

.. math::

    C_{ij} = \\sum_k \\tfrac12 \\left(\\frac{\\partial H_{ij}}{\\partial q_k}
    + \\frac{\\partial H_{ik}}{\\partial q_j} - \\frac{\\partial H_{jk}}{\\partial q_i}\\right)\\dot q_k,

so that :math:`\\dot H - 2C` is skew-symmetric, and :math:`g = \\partial V/\\partial q` with
:math:`V = -\\sum_b m_b\\, \\mathbf g \\cdot p_b` (only gravity's in-plane part does work).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Sequence

from .backend import Backend
from .chain import chain
from .robot import RobotSpec

__all__ = ["Lagrangian", "christoffel_matrix", "lagrangian"]

Matrix = list[list[Any]]


@dataclass(frozen=True)
class Lagrangian:
    """The model as nested lists of backend scalars (rows of matrices)."""

    T: Any
    V: Any
    H: Matrix
    C: Matrix
    g: list[Any]
    x: list[Any]
    J: Matrix
    Jdot: Matrix
    Hdot: Matrix


def _time_derivative(b: Backend, rows: Matrix, q: Sequence[Any], dq: Sequence[Any], active: Sequence[int]) -> Matrix:
    """d/dt of a matrix that depends on q only through the joints in ``active``."""
    flat = [e for r in rows for e in r]
    jac = b.jacobian(flat, [q[k] for k in active])
    ncol = len(rows[0])
    out: Matrix = []
    for i in range(len(rows)):
        row = []
        for j in range(ncol):
            terms = [jac[i * ncol + j][a] * dq[k] for a, k in enumerate(active) if not b.is_zero(jac[i * ncol + j][a])]
            row.append(_sum(b, terms))
        out.append(row)
    return out


def _sum(b: Backend, terms: Sequence[Any]) -> Any:
    if not terms:
        return b.const(0.0)
    total = terms[0]
    for t in terms[1:]:
        total = total + t
    return total


def christoffel_matrix(b: Backend, dH: Any, dq: Sequence[Any], n: int) -> Matrix:
    """C_ij = Σ_k ½(∂H_ij/∂q_k + ∂H_ik/∂q_j − ∂H_jk/∂q_i) q̇_k from dH[k][i][j] = ∂H_ij/∂q_k.

    ``dH`` maps each k to an (n, n) nested list (a dict of only the k H depends on is fine, as
    long as every k in range(n) is present); structural zeros are left out of the sums.
    """

    def christoffel(i: int, j: int, k: int) -> Any:
        parts = [dH[k][i][j], dH[j][i][k]]
        pos = [p for p in parts if not b.is_zero(p)]
        neg = dH[i][j][k]
        total = _sum(b, pos) if pos else None
        if not b.is_zero(neg):
            total = -neg if total is None else total - neg
        return None if total is None else total / 2

    C: Matrix = []
    for i in range(n):
        row = []
        for j in range(n):
            terms = []
            for k in range(n):
                gam = christoffel(i, j, k)
                if gam is not None:
                    terms.append(gam * dq[k])
            row.append(_sum(b, terms))
        C.append(row)
    return C


def lagrangian(spec: RobotSpec, q: Sequence[Any], dq: Sequence[Any], b: Backend) -> Lagrangian:
    """Derive the model of ``spec`` at symbols ``q``, ``dq`` with backend ``b``."""
    n = spec.n
    ch = chain(spec, q, b)
    zero = b.const(0.0)
    # Nothing depends on the platform position x, y: derivatives with respect to them vanish.
    active = list(range(2, n))

    # Centre-of-mass Jacobians of every body, in one call.
    coms = [c for body in ch.bodies for c in body.com]
    jc = b.jacobian(coms, list(q))

    H: Matrix = [[zero] * n for _ in range(n)]
    T_terms = []
    V_terms = []
    gx, gy = (b.const(v) for v in spec.gravity[:2])
    for k, body in enumerate(ch.bodies):
        jx, jy = jc[2 * k], jc[2 * k + 1]
        for i in range(n):
            for j in range(i, n):
                term = None
                if not (b.is_zero(jx[i]) or b.is_zero(jx[j])):
                    term = jx[i] * jx[j]
                if not (b.is_zero(jy[i]) or b.is_zero(jy[j])):
                    term = jy[i] * jy[j] if term is None else term + jy[i] * jy[j]
                rot = body.inertia if (i in body.angle_joints and j in body.angle_joints) else None
                if term is None and rot is None:
                    continue
                entry = body.mass * term if term is not None else zero
                if rot is not None:
                    entry = entry + rot
                H[i][j] = H[i][j] + entry
        vx = _sum(b, [jx[i] * dq[i] for i in range(n) if not b.is_zero(jx[i])])
        vy = _sum(b, [jy[i] * dq[i] for i in range(n) if not b.is_zero(jy[i])])
        w = _sum(b, [dq[i] for i in body.angle_joints])
        T_terms.append(body.mass * (vx * vx + vy * vy) / 2 + body.inertia * w * w / 2)
        V_terms.append(-body.mass * (gx * body.com[0] + gy * body.com[1]))
    for i, link in enumerate(spec.arm):
        if link.armature:
            a = b.const(link.armature)
            H[3 + i][3 + i] = H[3 + i][3 + i] + a
            T_terms.append(a * dq[3 + i] * dq[3 + i] / 2)
    for i in range(n):
        for j in range(i):
            H[i][j] = H[j][i]

    # ∂H/∂q_k by the product rule on H = Σ m Jcᵀ Jc: ∂H_ij/∂q_k = Σ m (∂Jc_iᵀ/∂q_k Jc_j + Jc_iᵀ ∂Jc_j/∂q_k).
    # Differentiating the assembled H instead costs SymPy ~90 % of the derivation on an 8-link
    # arm (its entries are long sums of products); the COM Jacobians are short sums of sines and
    # cosines, so their derivatives are cheap. The rotational and armature terms are constant.
    dH = {k: [[zero] * n for _ in range(n)] for k in range(n)}
    for kb, body in enumerate(ch.bodies):
        cols = (jc[2 * kb], jc[2 * kb + 1])
        dcols = [b.jacobian(col, [q[k] for k in active]) for col in cols]
        for a, k in enumerate(active):
            for i in range(n):
                for j in range(i, n):
                    terms = []
                    for col, dcol in zip(cols, dcols):
                        if not (b.is_zero(dcol[i][a]) or b.is_zero(col[j])):
                            terms.append(dcol[i][a] * col[j])
                        if not (b.is_zero(col[i]) or b.is_zero(dcol[j][a])):
                            terms.append(col[i] * dcol[j][a])
                    if terms:
                        dH[k][i][j] = dH[k][i][j] + body.mass * _sum(b, terms)
        for k in active:
            for i in range(n):
                for j in range(i):
                    dH[k][i][j] = dH[k][j][i]

    C = christoffel_matrix(b, dH, dq, n)
    Hdot: Matrix = [
        [_sum(b, [dH[k][i][j] * dq[k] for k in active if not b.is_zero(dH[k][i][j])]) for j in range(n)]
        for i in range(n)
    ]

    V = _sum(b, V_terms)
    g = b.jacobian([V], list(q))[0]
    x = list(ch.tool)
    J = b.jacobian(x, list(q))
    Jdot = _time_derivative(b, J, q, dq, active)
    return Lagrangian(T=_sum(b, T_terms), V=V, H=H, C=C, g=g, x=x, J=J, Jdot=Jdot, Hdot=Hdot)
