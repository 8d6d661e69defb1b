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

For "pose" (m = 6), x = [p; φ] with φ = log(R) the rotation vector of the tool's orientation
(:func:`.recursive.rotation_vector`) and J the geometric Jacobian [∂p/∂q; J_ω], J_ω's column i
the world axis of revolute joint i (0 for prismatic), so that J q̇ = [ṗ; ω], not d/dt of x;
J̇ is still Σ_k ∂J/∂q_k q̇_k. With the CasADi backend only: φ needs branches (Shepperd's
quaternion, atan2) that make no closed form worth reading, so ``task = "pose"`` with SymPy
raises NotImplementedError. H, C, g do not depend on the task (derive the same robot with
``task = "position"`` for their closed forms), and x, J, J̇ of a pose come from the CasADi model.
"""

from __future__ import annotations

from typing import Any, Sequence

from ..backend import Backend
from ..lagrangian import Lagrangian, christoffel_matrix
from .chain import _mul, _sum, matvec, spatial_chain
from .recursive import rotation_vector
from .spec import SpatialSpec

__all__ = ["spatial_lagrangian"]

Matrix = list[list[Any]]


def _transpose(M: Matrix) -> Matrix:
    return [list(r) for r in zip(*M)]


def spatial_lagrangian(spec: SpatialSpec, q: Sequence[Any], dq: Sequence[Any], b: Backend) -> Lagrangian:
    """Derive the model of a second-form robot at symbols ``q``, ``dq`` (q order) with backend ``b``.

    Raises:
        NotImplementedError: task "pose" with the SymPy backend (see the module docstring).
    """
    if spec.task == "pose" and b.name != "casadi":
        raise NotImplementedError(
            f"{spec.name}: task 'pose' has no SymPy model (backend {b.name!r}): the rotation vector log(R) has "
            "no closed form worth reading. Derive it with backend='casadi' for x, J, J̇ "
            "(symbolic.model.derive(robot, 'casadi')); H, C and g do not depend on the task, so the same robot "
            "with task = 'position' gives their SymPy closed forms"
        )
    n = spec.n
    red = spec.reduced
    ch = spatial_chain(red, q, b)
    zero = b.const(0.0)
    gvec = [b.const(v) for v in spec.gravity]

    H: Matrix = [[zero] * n for _ in range(n)]
    # dH[l][i][j] = ∂H_ij/∂q_l by the product rule on H = Σ m Jcᵀ Jc + Wᵀ I W (W: the body-frame
    # angular Jacobian): the factors are short sums of products of sines and cosines, cheap to
    # differentiate, while H's entries are long sums that SymPy takes minutes over.
    dH = [[[zero] * n for _ in range(n)] for _ in range(n)]
    g_terms: list[list[Any]] = [[] for _ in range(n)]
    V_terms = []
    revolute = [s.joint.type == "revolute" for s in red.steps]

    def accumulate(scale: Any, cols: dict[int, list[Any]], metric: Matrix | None) -> None:
        """H += scale · Σ colsᵀ M cols (M = ``metric`` or the identity), and its derivatives."""
        keys = sorted(cols)
        dcols = {i: b.jacobian(cols[i], list(q)) for i in keys}  # dcols[i][r][l] = ∂col_i[r]/∂q_l
        Mcol = {i: (matvec(b, metric, cols[i]) if metric is not None else cols[i]) for i in keys}
        for a, i in enumerate(keys):
            for j in keys[a:]:
                e = _sum(b, [_mul(b, cols[i][r], Mcol[j][r]) for r in range(3)])
                if not b.is_zero(e):
                    lo, hi = min(i, j), max(i, j)
                    H[lo][hi] = _sum(b, [H[lo][hi], _mul(b, scale, e)])
                for l in range(n):
                    terms = [_mul(b, dcols[i][r][l], Mcol[j][r]) for r in range(3)]
                    dMj = [dcols[j][r][l] for r in range(3)]
                    if any(not b.is_zero(v) for v in dMj):
                        Md = matvec(b, metric, dMj) if metric is not None else dMj
                        terms += [_mul(b, cols[i][r], Md[r]) for r in range(3)]
                    d = _sum(b, terms)
                    if not b.is_zero(d):
                        lo, hi = min(i, j), max(i, j)
                        dH[l][lo][hi] = _sum(b, [dH[l][lo][hi], _mul(b, scale, d)])

    for k, step in enumerate(red.steps):
        if step.mass == 0 and not any(any(r) for r in step.inertia):
            continue
        m = b.const(step.mass)
        com = [b.const(v) for v in step.com]
        c = [_sum(b, [ch.p[k][i], v]) for i, v in enumerate(matvec(b, ch.R[k], com))]
        Jc = b.jacobian(c, list(q))
        linear = {i: [Jc[r][i] for r in range(3)] for i in range(n) if any(not b.is_zero(Jc[r][i]) for r in range(3))}
        accumulate(m, linear, None)
        for i in range(n):
            gi = _sum(b, [_mul(b, Jc[r][i], gvec[r]) for r in range(3)])
            if not b.is_zero(gi):
                g_terms[i].append(-_mul(b, m, gi))
        V_terms.append(-_mul(b, m, _sum(b, [_mul(b, gvec[r], c[r]) for r in range(3)])))
        # Rotational part in the step's own frame: column i of W is R_kᵀ (world axis of joint i).
        I = [[b.const(v) for v in row] for row in step.inertia]
        RT = [list(r) for r in zip(*ch.R[k])]
        angular = {red.q_index[i]: matvec(b, RT, ch.axes[i]) for i in range(k + 1) if revolute[i]}
        if angular:
            accumulate(b.const(1.0), angular, I)
    for step, i in zip(red.steps, red.q_index):
        if step.joint.armature:
            H[i][i] = _sum(b, [H[i][i], b.const(step.joint.armature)])
    for i in range(n):
        for j in range(i):
            H[i][j] = H[j][i]
            for l in range(n):
                dH[l][i][j] = dH[l][j][i]

    g = [_sum(b, t) for t in g_terms]

    C = christoffel_matrix(b, dH, dq, n)
    Hdot = [[_sum(b, [_mul(b, dH[k][i][j], dq[k]) for k in range(n)]) for j in range(n)] for i in range(n)]
    if spec.task == "pose":
        x = list(ch.tool_p) + rotation_vector(b, ch.tool_R)
        Jw = [[zero] * n for _ in range(3)]
        for k, i in enumerate(red.q_index):
            if revolute[k]:
                for r in range(3):
                    Jw[r][i] = ch.axes[k][r]
        J = b.jacobian(ch.tool_p, list(q)) + Jw
    else:
        x = ch.tool_p[: spec.m]
        J = b.jacobian(x, list(q))
    flatJ = [e for r in J for e in r]
    dJ = b.jacobian(flatJ, list(q))
    Jdot = [[_sum(b, [_mul(b, dJ[r * n + c][k], dq[k]) for k in range(n)]) for c in range(n)] for r in range(len(J))]
    T = _sum(b, [_mul(b, _mul(b, H[i][j], dq[i]), dq[j]) for i in range(n) for j in range(n)]) / 2
    return Lagrangian(T=T, V=_sum(b, V_terms), H=H, C=C, g=g, x=list(x), J=J, Jdot=Jdot, Hdot=Hdot)
