"""The spatial model by recursions, for fast graphs (CasADi) at 10 joints and more.

The explicit Lagrangian of :mod:`.lagrangian` differentiates H, a long sum of products, for C:
at 10 joints its graph has ~34,000 operations and compiles in over a minute. Here the same
quantities come from the textbook recursions, on spatial vectors in world coordinates taken at
the world origin (Featherstone, *Rigid Body Dynamics Algorithms*, ch. 2, 5, 6): a joint's motion
subspace is S = (w, o × w) for a revolute joint of axis w through o, (0, w) for a prismatic one.

.. math::

    V_k = V_{k-1} + S_k \\dot q_k,\\qquad
    A_k = A_{k-1} + (V_k \\times S_k)\\, \\dot q_k \\quad (\\ddot q = 0),

    C\\dot q = \\Big[S_i^T \\sum_{k \\ge i} I_k A_k + V_k \\times^* I_k V_k\\Big]_i \\ \\text{(RNEA)},\\qquad
    H_{ij} = S_i^T \\Big(\\sum_{k \\ge j} I_k\\Big) S_j \\ (i \\le j) \\ \\text{(CRBA)},

    g_i = -S_i^T \\sum_{k \\ge i} (c_k \\times m_k \\mathbf g,\\ m_k \\mathbf g),\\qquad
    J_{:,i} = w_i \\times (x - o_i) \\text{ or } w_i,\\qquad
    \\dot J \\dot q = a_x + \\dot\\omega \\times x + \\omega \\times v_x .

For the task "pose" (m = 6) the task is x = [p; φ], p the tool point and φ = log(R) the
rotation vector of the tool's orientation R in the world (:func:`rotation_vector`, |φ| ≤ π),
and J is the geometric Jacobian, not ∂x/∂q:

.. math::

    J = \\begin{bmatrix} J_p \\\\ J_\\omega \\end{bmatrix},\\qquad
    J_{\\omega,:,i} = w_i \\text{ (revolute) or } 0 \\text{ (prismatic)},\\qquad
    J\\dot q = \\begin{bmatrix} \\dot p \\\\ \\omega \\end{bmatrix},\\qquad
    \\dot J\\dot q = \\begin{bmatrix} a_x + \\dot\\omega \\times x + \\omega \\times v_x \\\\ \\dot\\omega \\end{bmatrix},

ω the tool's angular velocity (world frame) and ω̇ its angular acceleration at q̈ = 0, the
angular part of the last step's A. The angular rows of J q̇ are ω, not dφ/dt: φ̇ = J_l(φ)⁻¹ ω
with J_l the left Jacobian of SO(3), so controllers feed back an orientation error
(:func:`numeric.orientation.orientation_error`) rather than differences of φ.
Every robot also has the tool's orientation R itself (``R``, all tasks).

In world coordinates a chain's composite inertia is a plain sum, so CRBA needs no transforms.
C (Christoffel) and Ḣ, J̇ are derived from these graphs by automatic differentiation:
C = ½(Ḣ + A − Aᵀ) with A = ∂(H q̇)/∂q, which is the Christoffel matrix (C_ij = Σ_k Γ_ijk q̇_k);
H q̇ is the generalized momentum, p_i = S_iᵀ Σ_{k ≥ i} I_k V_k, an O(n) recursion of its own.
"""

from __future__ import annotations

from typing import Any, Sequence

from ..backend import Backend
from .chain import _mul, _sum, matmul, matvec, spatial_chain
from .spec import SpatialSpec

__all__ = ["SMALL_ANGLE", "RecursiveModel", "casadi_terms", "recursive_model", "rotation_vector"]

#: Below this |v| (the sine of half the angle), φ = 2 v: the limit's error is O(|v|³) = 1e-36.
SMALL_ANGLE = 1e-12

Vec = list[Any]


def _cross(b: Backend, u: Vec, v: Vec) -> Vec:
    return [
        _sum(b, [_mul(b, u[1], v[2]), -_mul(b, u[2], v[1])]),
        _sum(b, [_mul(b, u[2], v[0]), -_mul(b, u[0], v[2])]),
        _sum(b, [_mul(b, u[0], v[1]), -_mul(b, u[1], v[0])]),
    ]


def _dot(b: Backend, u: Vec, v: Vec) -> Any:
    return _sum(b, [_mul(b, a, c) for a, c in zip(u, v)])


def _add(b: Backend, *vs: Vec) -> Vec:
    return [_sum(b, list(col)) for col in zip(*vs)]


def _scale(b: Backend, s: Any, v: Vec) -> Vec:
    return [_mul(b, s, x) for x in v]


class RecursiveModel:
    """H, C q̇, g, x, J, J̇ q̇ and the tool's R of a second-form robot as backend expressions (module docstring)."""

    def __init__(self, spec: SpatialSpec, q: Sequence[Any], dq: Sequence[Any], b: Backend) -> None:
        red = spec.reduced
        n = spec.n
        ch = spatial_chain(red, q, b)
        zero = b.const(0.0)
        z3 = [zero, zero, zero]
        gvec = [b.const(v) for v in spec.gravity]
        idx = red.q_index
        # Motion subspaces at the world origin.
        S: list[tuple[Vec, Vec]] = []
        for k, step in enumerate(red.steps):
            w = ch.axes[k]
            if step.joint.type == "prismatic":
                S.append((z3, w))
            else:
                o = _add(b, ch.p[k], matvec(b, ch.R[k], [b.const(v) for v in step.joint.pos]))
                S.append((w, _cross(b, o, w)))
        # Each step's lumped body: mass, world COM, world rotational inertia about the COM.
        bodies: list[Any] = []  # (mass, world COM, world inertia), or None for a massless step
        for k, step in enumerate(red.steps):
            if step.mass == 0 and not any(any(r) for r in step.inertia):
                bodies.append(None)
                continue
            m = b.const(step.mass)
            c = _add(b, ch.p[k], matvec(b, ch.R[k], [b.const(v) for v in step.com]))
            Ib = [[b.const(v) for v in row] for row in step.inertia]
            RT = [list(r) for r in zip(*ch.R[k])]
            Iw = matmul(b, matmul(b, ch.R[k], Ib), RT)
            bodies.append((m, c, Iw))

        def inertia_times(body: Any, ang: Vec, lin: Vec) -> tuple[Vec, Vec]:
            """The spatial inertia (at the world origin) of ``body`` times the motion (ang, lin)."""
            m, c, Iw = body
            # v_c = lin + ang × c is the COM's velocity; h = m v_c; L_c = Iw ang; L_O = L_c + c × h.
            vc = _add(b, lin, _cross(b, ang, c))
            h = _scale(b, m, vc)
            return _add(b, matvec(b, Iw, ang), _cross(b, c, h)), h

        # Forward: velocities and velocity-product accelerations (q̈ = 0, no gravity).
        V: list[tuple[Vec, Vec]] = []
        A: list[tuple[Vec, Vec]] = []
        vw, vl, aw, al = z3, z3, z3, z3
        for k in range(n):
            qd = dq[idx[k]]
            sw, sl = S[k]
            vw = _add(b, vw, _scale(b, qd, sw))
            vl = _add(b, vl, _scale(b, qd, sl))
            # V × S (spatial motion cross product): (ω × s_w, ω × s_l + v × s_w)
            cw = _cross(b, vw, sw)
            cl = _add(b, _cross(b, vw, sl), _cross(b, vl, sw))
            aw = _add(b, aw, _scale(b, qd, cw))
            al = _add(b, al, _scale(b, qd, cl))
            V.append((vw, vl))
            A.append((aw, al))
        # Backward: RNEA forces (C q̇), gravity wrenches (g), composite inertias (H).
        Cdq: list[Any] = [zero] * n
        g: list[Any] = [zero] * n
        Fn, Ff = z3, z3  # accumulated RNEA force (moment at O, force)
        Gn, Gf = z3, z3  # accumulated gravity wrench
        Pn, Pf = z3, z3  # accumulated momentum, for p = H q̇
        p: list[Any] = [zero] * n
        H: list[list[Any]] = [[zero] * n for _ in range(n)]
        composite: list[Any] = []  # bodies at and beyond k, for H
        for k in range(n - 1, -1, -1):
            body = bodies[k]
            if body is not None:
                m, c, _ = body
                (vw, vl), (aw, al) = V[k], A[k]
                In, If = inertia_times(body, aw, al)
                Ln, Lf = inertia_times(body, vw, vl)
                # f = I A + V ×* (I V), with V ×* (n, f) = (ω × n + v × f, ω × f)
                Fn = _add(b, Fn, In, _cross(b, vw, Ln), _cross(b, vl, Lf))
                Ff = _add(b, Ff, If, _cross(b, vw, Lf))
                mg = _scale(b, m, gvec)
                Gn = _add(b, Gn, _cross(b, c, mg))
                Gf = _add(b, Gf, mg)
                Pn, Pf = _add(b, Pn, Ln), _add(b, Pf, Lf)
                composite.append(body)
            sw, sl = S[k]
            Cdq[idx[k]] = _sum(b, [_dot(b, sw, Fn), _dot(b, sl, Ff)])
            g[idx[k]] = -_sum(b, [_dot(b, sw, Gn), _dot(b, sl, Gf)])
            p[idx[k]] = _sum(b, [_dot(b, sw, Pn), _dot(b, sl, Pf)])
            # Column k of H: F = (Σ_{j ≥ k} I_j) S_k, then H_ik = S_iᵀ F for i ≤ k.
            Fk_n, Fk_f = z3, z3
            for body_j in composite:
                a, f = inertia_times(body_j, sw, sl)
                Fk_n, Fk_f = _add(b, Fk_n, a), _add(b, Fk_f, f)
            for i in range(k + 1):
                si_w, si_l = S[i]
                hik = _sum(b, [_dot(b, si_w, Fk_n), _dot(b, si_l, Fk_f)])
                H[idx[i]][idx[k]] = H[idx[k]][idx[i]] = hik
        for step, i in zip(red.steps, idx):
            if step.joint.armature:
                H[i][i] = _sum(b, [H[i][i], b.const(step.joint.armature)])
        # The tool point: x, J, J̇ q̇.
        x = ch.tool_p
        J: list[list[Any]] = [[zero] * n for _ in range(3)]
        for k in range(n):
            sw, sl = S[k]
            # Velocity of the point x due to S_k: s_l + s_w × x.
            col = _add(b, sl, _cross(b, sw, x))
            for r in range(3):
                J[r][idx[k]] = col[r]
        (vw, vl), (aw, al) = V[-1], A[-1]
        vx = _add(b, vl, _cross(b, vw, x))
        Jdq = _add(b, al, _cross(b, aw, x), _cross(b, vw, vx))
        m_task = spec.m
        for step, i in zip(red.steps, idx):
            if step.joint.armature:
                p[i] = _sum(b, [p[i], _mul(b, b.const(step.joint.armature), dq[i])])
        self.H, self.Cdq, self.g, self.momentum = H, Cdq, g, p
        self.R = ch.tool_R
        if spec.task == "pose":
            # Geometric Jacobian: the angular rows are the joints' world axes (S_k's angular part,
            # 0 for a prismatic joint), and ω̇ at q̈ = 0 is the angular part of the last A.
            Jw: list[list[Any]] = [[zero] * n for _ in range(3)]
            for k in range(n):
                for r in range(3):
                    Jw[r][idx[k]] = S[k][0][r]
            self.x = list(x) + rotation_vector(b, ch.tool_R)
            self.J, self.Jdotdq = J + Jw, list(Jdq) + list(aw)
        else:
            self.x, self.J, self.Jdotdq = list(x[:m_task]), J[:m_task], Jdq[:m_task]
        self.V = -_sum(b, [_dot(b, gvec, _scale(b, bd[0], bd[1])) for bd in bodies if bd is not None])


def recursive_model(spec: SpatialSpec, q: Sequence[Any], dq: Sequence[Any], b: Backend) -> RecursiveModel:
    """The recursions of the module docstring at symbols ``q``, ``dq`` (q order) with backend ``b``.

    Raises:
        NotImplementedError: task "pose" with a backend other than CasADi (:func:`rotation_vector`).
    """
    return RecursiveModel(spec, q, dq, b)


def casadi_terms(spec: SpatialSpec, q: Any, dq: Any) -> dict[str, Any]:
    """The CasADi SX model of a second-form robot: the recursions, and C, Ḣ, J̇ by differentiating them.

    Returns H, C, g, x, J, Jdot, Hdot, Cdq, Jdotdq, T, V and R (the tool's orientation, 3x3) as
    SX (matrices, column vectors). For the task "pose", x = [p; φ] and J is the geometric
    Jacobian (J q̇ = [ṗ; ω], see the module docstring); Jdot = d/dt of that J, by AD.
    """
    import casadi as ca

    from ..backend import backend

    b = backend("casadi")
    n = spec.n
    qs = [q[i] for i in range(n)]
    dqs = [dq[i] for i in range(n)]
    rm = recursive_model(spec, qs, dqs, b)
    H = b.matrix(rm.H)
    # A = ∂(H q̇)/∂q from the momentum recursion (O(n) graph), not from H (O(n²)): the
    # Christoffel matrix then costs O(n²) operations instead of O(n³).
    Hdq = b.vector(rm.momentum)
    Hdot = ca.reshape(ca.jtimes(ca.reshape(H, n * n, 1), q, dq), n, n)
    A = ca.jacobian(Hdq, q)
    C = (Hdot + A - A.T) / 2
    J = b.matrix(rm.J)
    Jdot = ca.reshape(ca.jtimes(ca.reshape(J, J.shape[0] * n, 1), q, dq), J.shape[0], n)
    return {
        "H": H,
        "C": C,
        "g": b.vector(rm.g),
        "x": b.vector(rm.x),
        "J": J,
        "Jdot": Jdot,
        "Hdot": Hdot,
        "Cdq": b.vector(rm.Cdq),
        "Jdotdq": b.vector(rm.Jdotdq),
        "T": ca.dot(dq, Hdq) / 2,
        "V": rm.V,
        "R": b.matrix(rm.R),
    }


def rotation_vector(b: Backend, R: list[Vec]) -> Vec:
    """φ = log(R), the rotation vector of a rotation matrix of CasADi scalars: R = exp([φ]×), |φ| ≤ π.

    Through the unit quaternion (w, v) of R by Shepperd's method: of the four squares

    .. math::

        4w^2 = 1 + t,\\quad 4v_i^2 = 1 + 2R_{ii} - t \\qquad (t = \\operatorname{tr} R)

    the largest (which is at least 1, since they sum to 4) gives its component by a square root
    and the other three come from sums and differences of off-diagonal entries divided by it,
    so no branch divides by a small number (a plain w = ½√(1 + t) loses everything near π).
    Then w ≥ 0 is chosen (the shortest rotation) and

    .. math::

        \\varphi = 2\\,\\operatorname{atan2}(|v|, w)\\, \\frac{v}{|v|}
        \\quad (|v| \\ge 10^{-12}),\\qquad \\varphi = 2v \\quad (|v| < 10^{-12}),

    accurate at every angle (acos of the trace would lose half the digits near 0 and π). At
    exactly π (w = 0) φ and −φ are the same rotation; the selected branch's sign decides which.

    The branches are selected with ``if_else``, which in an SX graph evaluates them all: the
    square roots' arguments are floored at ½ and |v| at 10⁻¹² so that the unselected branches
    stay finite (the selected one is never floored), and the generated Python, which raises on
    a division by zero where C returns inf, computes what C does.

    Raises:
        NotImplementedError: ``b`` is not the CasADi backend (SymPy has no closed form worth
            reading; derive the model with backend "casadi").
    """
    if b.name != "casadi":
        raise NotImplementedError(
            f"the rotation vector log(R) of a 'pose' task is built with CasADi only, not with backend {b.name!r}; "
            "derive the model with backend='casadi'"
        )
    import casadi as ca

    (r00, r01, r02), (r10, r11, r12), (r20, r21, r22) = R
    t = r00 + r11 + r22
    d = [1 + t, 1 + r00 - r11 - r22, 1 - r00 + r11 - r22, 1 - r00 - r11 + r22]  # 4 (w², x², y², z²)
    s = [2 * ca.sqrt(ca.fmax(dk, 0.5)) for dk in d]  # 4 |w|, 4 |x|, 4 |y|, 4 |z| where d_k is largest
    wx, wy, wz = r21 - r12, r02 - r20, r10 - r01  # 4 w (x, y, z)
    xy, xz, yz = r01 + r10, r02 + r20, r12 + r21  # 4 (xy, xz, yz)
    branches = [
        [s[0] / 4, wx / s[0], wy / s[0], wz / s[0]],
        [wx / s[1], s[1] / 4, xy / s[1], xz / s[1]],
        [wy / s[2], xy / s[2], s[2] / 4, yz / s[2]],
        [wz / s[3], xz / s[3], yz / s[3], s[3] / 4],
    ]
    # Branch k where d_k is the first largest: d_k ≥ d_j for every later j (earlier ones lost).
    quat = ca.vertcat(*branches[3])
    for k in (2, 1, 0):
        largest = d[k] >= d[3]
        for j in range(k + 1, 3):
            largest = ca.logic_and(d[k] >= d[j], largest)
        quat = ca.if_else(largest, ca.vertcat(*branches[k]), quat)
    sign = 1 - 2 * (quat[0] < 0)  # w ≥ 0: the rotation by at most π
    w = sign * quat[0]
    v = [sign * quat[i] for i in (1, 2, 3)]
    norm = ca.sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2])
    factor = ca.if_else(norm < SMALL_ANGLE, 2.0, 2 * ca.atan2(norm, w) / ca.fmax(norm, SMALL_ANGLE))
    return [factor * vi for vi in v]
