"""The combined controller and the combined plant, written once for generic and exact matrices.

The proofs of Eq. 11–19 close the loop the way the paper does: the platform tracks its
commanded acceleration (q̈_v = q̈_vc), the arm receives the torques of Eq. 10 and obeys its rows
of Eq. 2. Every function works with SymPy matrices and with :class:`~proofs.algebra.RatMatrix`.

Sign of τ_ext (the paper's, kept here): the unnumbered equation before Eq. 11 puts τ_ext on the
*model* side, H q̈ + C q̇ + g + τ_ext = τ, so τ_ext is the torque the joints spend on the
environment, the negative of the torque the environment applies (``tau_env = -tau_ext``).
"""

from __future__ import annotations

from typing import Any

import sympy as sp

from symbolic.weights import (
    _inverse,
    generalized_inverse,
    null_space_projector,
    null_space_projector_derivative,
)

__all__ = [
    "arm_torque",
    "combined_plant",
    "control_acceleration",
    "null_space_closed_loop",
    "null_space_law",
    "robot_null_space_loop",
    "robot_task_loop",
    "task_law",
]


def _vstack(a: Any, b: Any) -> Any:
    return type(a).vstack(a, b)


def task_law(r_dd: Any, e_d: Any, e: Any, Kd: Any, Kp: Any) -> Any:
    """Eq. 7: ẍ_c = r̈ + K_d ė + K_p e."""
    return r_dd + Kd * e_d + Kp * e


def null_space_law(N: Any, Ndot: Any, phi_dd: Any, phi_d: Any, dq: Any, Kn: Any) -> tuple[Any, Any]:
    """Eq. 8: Φ = N φ̈ + Ṅ φ̇ + K_n ė_n with ė_n = N (φ̇ − q̇). Returns (Φ, ė_n)."""
    e_n = N * (phi_d - dq)
    return N * phi_dd + Ndot * phi_d + Kn * e_n, e_n


def control_acceleration(Jpinv: Any, N: Any, xdd_c: Any, Jdot_dq: Any, Phi: Any, Ndot_dq: Any) -> Any:
    """Eq. 4: q̈_c = J# (ẍ_c − J̇ q̇) + N (Φ − Ṅ q̇)."""
    return Jpinv * (xdd_c - Jdot_dq) + N * (Phi - Ndot_dq)


def arm_torque(H: Any, Cdq_t: Any, g_t: Any, qdd_c: Any, nv: int) -> Any:
    """Eq. 10 as corrected: τ_tc = [H_tv H_t] q̈_c + (C q̇)_t + g_t, the arm rows of Eq. 3.

    The paper prints [Ĥ_vt Ĥ_t] and [Ĉ_vt Ĉ_t] (shapes that do not fit when n_v ≠ n_t) and the
    commanded q̇_c in the Coriolis term; Eq. 11 needs the arm rows [H_tv H_t] and the measured q̇.
    """
    return H[nv:, :] * qdd_c + Cdq_t + g_t


def combined_plant(H: Any, Cdq_t: Any, g_t: Any, tau_t: Any, tau_ext_t: Any, qdd_vc: Any, nv: int) -> Any:
    """The actual q̈ of the combined system: the platform tracks q̈_vc, the arm obeys Eq. 2.

    .. math:: \\ddot q_v = \\ddot q_{vc},\\qquad
        H_{tv}\\ddot q_v + H_t \\ddot q_t + (C\\dot q)_t + g_t + \\tau_{ext,t} = \\tau_t
    """
    H_tv, H_t = H[nv:, :nv], H[nv:, nv:]
    qdd_t = _inverse(H_t) * (tau_t - tau_ext_t - H_tv * qdd_vc - Cdq_t - g_t)
    return _vstack(qdd_vc, qdd_t)


def null_space_closed_loop(J: Any, A: Any, Ndot: Any, H_t: Any, nv: int, xc: Any, phi_dd: Any, phi_d: Any,
                           dq: Any, Kn: Any, tau: Any, plant: Any = None, with_ndot: bool = True) -> dict:
    """The loop of Eq. 4, 8 and 11 and the null-space quantities of Eq. 16–17.

    ``xc`` stands for ẍ_c − J̇ q̇ (the task part, which N removes). ``plant`` maps q̈_c to the actual
    q̈ (default: Eq. 11 with q̈_v = q̈_vc). ë_n is the true time derivative of ė_n = N(φ̇ − q̇),
    Ṅ(φ̇ − q̇) + N(φ̈ − q̈). With ``with_ndot=False`` the controller drops its Ṅ terms (Φ without
    Ṅ φ̇, Eq. 4 without −Ṅ q̇) while ë_n keeps the true Ṅ.

    Returns a dict with ``N``, ``e_n`` (ė_n), ``e_n_dd`` (ë_n), ``qdd`` and ``residual16``,
    N(ë_n + K_n ė_n) − N_t H_t⁻¹ τ_ext.
    """
    Jp = generalized_inverse(J, A)
    N = null_space_projector(J, Jp)
    Nd_ctrl = Ndot if with_ndot else Ndot * 0
    Phi, e_n = null_space_law(N, Nd_ctrl, phi_dd, phi_d, dq, Kn)
    qdd_c = control_acceleration(Jp, N, xc, xc * 0, Phi, Nd_ctrl * dq)
    if plant is None:
        qdd = _vstack(qdd_c[:nv, :], qdd_c[nv:, :] - _inverse(H_t) * tau)
    else:
        qdd = plant(qdd_c)
    e_n_dd = Ndot * (phi_d - dq) + N * (phi_dd - qdd)
    residual = N * (e_n_dd + Kn * e_n) - N[:, nv:] * _inverse(H_t) * tau
    return {"N": N, "e_n": e_n, "e_n_dd": e_n_dd, "qdd": qdd, "residual16": residual}


def robot_null_space_loop(r: Any, A: Any, A_dot: Any, with_ndot: bool = True) -> dict:
    """The loop of Eq. 4, 8, 10 and the full plant Eq. 2 for a robot at an exact state.

    Fixed rational references and gains (φ̇, φ̈, a task term, a non-symmetric K_n, τ_ext); Ṅ is
    the true derivative, from J̇ and the derivative ``A_dot`` of the inverse weight ``A``.
    The result of :func:`null_space_closed_loop` plus ``Ndot``, ``Kn`` and ``tau``.
    """
    q = sp.Rational
    n, nv, nt = r.n, r.nv, r.nt
    Ndot = null_space_projector_derivative(r.J, r.Jdot, A, A_dot)
    phi_d = sp.Matrix([q(1, k + 2) for k in range(n)])
    phi_dd, xc = sp.Matrix([q(-1, k + 3) for k in range(n)]), sp.Matrix([q(1, 2), q(1, 3)])
    Kn = sp.eye(n) + sp.Matrix(n, n, lambda i, j: q(i - j, 10))
    tau = sp.Matrix([q(k + 1, 4) for k in range(nt)])
    Cdq_t, g_t = (r.C * r.dq)[nv:, :], r.g[nv:, :]

    def plant(qdd_c: Any) -> Any:
        return combined_plant(r.H, Cdq_t, g_t, arm_torque(r.H, Cdq_t, g_t, qdd_c, nv), tau, qdd_c[:nv, :], nv)

    out = null_space_closed_loop(r.J, A, Ndot, r.H_t, nv, xc, phi_dd, phi_d, r.dq, Kn, tau, plant, with_ndot)
    out.update(Ndot=Ndot, Kn=Kn, tau=tau)
    return out


def robot_task_loop(r: Any, A: Any, tau_ext_t: Any) -> dict:
    """The loop of Eq. 4, 7, 10 and the full plant Eq. 2 for a robot at an exact state.

    Fixed rational reference, errors, gains (non-diagonal K_d, K_p), Φ and Ṅ q̇ (the task error
    must not depend on them); τ_ext,t on the model side, as in the paper. Returns ``e_dd`` (ë from
    the plant's q̈, with ẍ = J q̈ + J̇ q̇), ``ed``, ``e``, ``Kd``, ``Kp``.
    """
    q = sp.Rational
    n, nv = r.n, r.nv
    Jp = generalized_inverse(r.J, A)
    N = null_space_projector(r.J, Jp)
    rdd, ed, e = sp.Matrix([q(1, 2), q(-1, 3)]), sp.Matrix([q(1, 5), q(2, 7)]), sp.Matrix([q(-1, 9), q(1, 4)])
    Kd, Kp = sp.Matrix([[160, q(1, 2)], [q(-1, 3), 150]]), sp.Matrix([[1000, 3], [-2, 900]])
    Phi = sp.Matrix([q(k + 1, 11) for k in range(n)])
    Ndq = sp.Matrix([q(-k, 13) for k in range(n)])
    Jddq = r.Jdot * r.dq
    qdd_c = control_acceleration(Jp, N, task_law(rdd, ed, e, Kd, Kp), Jddq, Phi, Ndq)
    Cdq_t, g_t = (r.C * r.dq)[nv:, :], r.g[nv:, :]
    qdd = combined_plant(r.H, Cdq_t, g_t, arm_torque(r.H, Cdq_t, g_t, qdd_c, nv), tau_ext_t, qdd_c[:nv, :], nv)
    return {"e_dd": rdd - (r.J * qdd + Jddq), "ed": ed, "e": e, "Kd": Kd, "Kp": Kp}
