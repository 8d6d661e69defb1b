"""The spatial model H, C, g and the task kinematics x, J, J̇, Ḣ, written once for any backend.

.. math::

    H = \\sum_k m_k J_{c,k}^T J_{c,k} + J_{\\omega,k}^T R_k I_k R_k^T J_{\\omega,k} + \\mathrm{diag}(a),
    \\qquad g = -\\sum_k m_k J_{c,k}^T \\mathbf g,

with J_{c,k} = ∂c_k/∂q the Jacobian of step k's lumped centre of mass and J_{ω,k} its angular
velocity Jacobian (column i: the world axis of revolute joint i if i is at or before k). C is
the Christoffel form,

.. math::

    C_{ij} = \\sum_k \\tfrac12 \\left(\\frac{\\partial H_{ij}}{\\partial q_k}
    + \\frac{\\partial H_{ik}}{\\partial q_j} - \\frac{\\partial H_{jk}}{\\partial q_i}\\right)\\dot q_k,

so that Ḣ − 2C is skew-symmetric. The task x is the tool point (x, y for "planar", x, y, z for
"position"), J = ∂x/∂q and J̇ = Σ_k ∂J/∂q_k q̇_k.
"""

from __future__ import annotations

from typing import Any, Sequence

from ..backend import Backend
from ..lagrangian import Lagrangian
from .chain import _mul, _sum, matvec, spatial_chain
from .spec import SpatialSpec

__all__ = ["spatial_lagrangian"]

Matrix = list[list[Any]]


def _transpose(M: Matrix) -> Matrix:
    return [list(r) for r in zip(*M)]


def spatial_lagrangian(spec: SpatialSpec, q: Sequence[Any], dq: Sequence[Any], b: Backend) -> Lagrangian:
    """Derive the model of a second-form robot at symbols ``q``, ``dq`` (q order) with backend ``b``."""
    if spec.task == "pose":
        raise NotImplementedError("task 'pose' is not modelled yet; use 'position' or 'planar'")
    n = spec.n
    red = spec.reduced
    ch = spatial_chain(red, q, b)
    zero = b.const(0.0)
    gvec = [b.const(v) for v in spec.gravity]

    H: Matrix = [[zero] * n for _ in range(n)]
    g_terms: list[list[Any]] = [[] for _ in range(n)]
    V_terms = []
    revolute = [s.joint.type == "revolute" for s in red.steps]
    for k, step in enumerate(red.steps):
        if step.mass == 0 and not any(any(r) for r in step.inertia):
            continue
        m = b.const(step.mass)
        com = [b.const(v) for v in step.com]
        c = [_sum(b, [ch.p[k][i], v]) for i, v in enumerate(matvec(b, ch.R[k], com))]
        Jc = b.jacobian(c, list(q))
        for i in range(n):
            for j in range(i, n):
                terms = [_mul(b, Jc[r][i], Jc[r][j]) for r in range(3)]
                s = _sum(b, terms)
                if not b.is_zero(s):
                    H[i][j] = _sum(b, [H[i][j], _mul(b, m, s)])
            gi = _sum(b, [_mul(b, Jc[r][i], gvec[r]) for r in range(3)])
            if not b.is_zero(gi):
                g_terms[i].append(-_mul(b, m, gi))
        V_terms.append(-_mul(b, m, _sum(b, [_mul(b, gvec[r], c[r]) for r in range(3)])))
        # Rotational part in the step's own frame: column i of R_kᵀ J_ω,k is R_kᵀ (world axis of joint i).
        I = [[b.const(v) for v in row] for row in step.inertia]
        RT = [list(r) for r in zip(*ch.R[k])]
        cols: dict[int, list[Any]] = {}
        for i in range(k + 1):
            if revolute[i]:
                cols[red.q_index[i]] = matvec(b, RT, ch.axes[i])
        for i, wi in cols.items():
            Iw = matvec(b, I, wi)
            for j, wj in cols.items():
                if j < i:
                    continue
                s = _sum(b, [_mul(b, wj[r], Iw[r]) for r in range(3)])
                if not b.is_zero(s):
                    H[i][j] = _sum(b, [H[i][j], s])
    for step, i in zip(red.steps, red.q_index):
        if step.joint.armature:
            H[i][i] = _sum(b, [H[i][i], b.const(step.joint.armature)])
    for i in range(n):
        for j in range(i):
            H[i][j] = H[j][i]

    g = [_sum(b, t) for t in g_terms]
    flat = [H[i][j] for i in range(n) for j in range(i, n)]
    dflat = b.jacobian(flat, list(q))
    dH = [[[zero] * n for _ in range(n)] for _ in range(n)]  # dH[k][i][j] = ∂H_ij/∂q_k
    pos = 0
    for i in range(n):
        for j in range(i, n):
            for k in range(n):
                dH[k][i][j] = dH[k][j][i] = dflat[pos][k]
            pos += 1

    def christoffel(i: int, j: int, k: int) -> Any:
        total = _sum(b, [dH[k][i][j], dH[j][i][k]])
        if not b.is_zero(dH[i][j][k]):
            total = total - dH[i][j][k]
        return None if b.is_zero(total) else total / 2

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
    Hdot = [[_sum(b, [_mul(b, dH[k][i][j], dq[k]) for k in range(n)]) for j in range(n)] for i in range(n)]
    x = ch.tool_p[: spec.m]
    J = b.jacobian(x, list(q))
    flatJ = [e for r in J for e in r]
    dJ = b.jacobian(flatJ, list(q))
    Jdot = [[_sum(b, [_mul(b, dJ[r * n + c][k], dq[k]) for k in range(n)]) for c in range(n)] for r in range(len(x))]
    T = _sum(b, [_mul(b, _mul(b, H[i][j], dq[i]), dq[j]) for i in range(n) for j in range(n)]) / 2
    return Lagrangian(T=T, V=_sum(b, V_terms), H=H, C=C, g=g, x=list(x), J=J, Jdot=Jdot, Hdot=Hdot)
