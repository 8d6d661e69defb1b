"""Generalized-inverse weights, the generalized inverse and the null-space projector, exactly.

SymPy twins of the numeric weights, for the proofs and for people. Each function takes and
returns exact matrices: SymPy matrices (rational or symbolic entries), or any exact matrix type
that provides ``.T``, ``*``, ``+``, ``-``, slicing, ``.inv()`` and ``.eye(n)`` (the proofs use a
polynomial-fraction matrix for generic symbolic checks). Nothing here rounds.

The partition is the paper's (Eq. 2): q = [q_v; q_t], the first ``nv`` joints are the
velocity-controlled platform, the rest the torque-controlled arm.
"""

from __future__ import annotations

from typing import Any

import sympy as sp
from sympy.polys.matrices import DomainMatrix

__all__ = [
    "dynamically_consistent_weight_inverse",
    "generalized_inverse",
    "generalized_inverse_derivative",
    "identity_weight",
    "inertia_weight",
    "null_space_projector",
    "null_space_projector_derivative",
    "scaled_weight",
    "selection_matrix",
    "selection_weight_inverse",
]

Matrix = Any  # a SymPy matrix or a duck-typed exact matrix (see the module docstring)


def _inverse(M: Matrix) -> Matrix:
    """The exact inverse; rational SymPy matrices go through a fraction-field LU (fast)."""
    if isinstance(M, sp.MatrixBase):
        if all(e.is_Rational for e in M):
            return DomainMatrix.from_Matrix(M).convert_to(sp.QQ).inv().to_Matrix()
        return M.inv(method="LU")
    return M.inv()


def _eye(n: int, like: Matrix) -> Matrix:
    return like.eye(n)


def identity_weight(n: int) -> sp.Matrix:
    """The identity weight, W = I: J# is the Moore–Penrose pseudo-inverse.

    .. math:: W = I_n
    """
    return sp.eye(n)


def inertia_weight(H: Matrix) -> Matrix:
    """The inertia weight, W = H (Khatib's dynamically consistent inverse for full torque control).

    .. math:: W = H(q)
    """
    return H


def selection_matrix(n: int, nv: int) -> sp.Matrix:
    """The selection matrix I_t of Section 3.2.2: zeros over the platform, identity over the arm.

    .. math:: I_t = \\begin{bmatrix} 0_{n_v \\times n_t} \\\\ I_{n_t} \\end{bmatrix},
        \\qquad J_t = J I_t,\\quad N_t = N I_t
    """
    return sp.eye(n)[:, nv:]


def selection_weight_inverse(H: Matrix, nv: int) -> Matrix:
    """The inverse of the selection weight of Eq. 21 (singular: W itself does not exist).

    .. math:: W^{-1} = I_t H_t^{-1} I_t^T
        = \\begin{bmatrix} 0 & 0 \\\\ 0 & H_t^{-1} \\end{bmatrix}

    Args:
        H: the (n, n) inertia matrix.
        nv: the number of platform (velocity-controlled) joints.
    """
    n = H.shape[0]
    I_t = _eye(n, H)[:, nv:]
    return I_t * _inverse(H[nv:, nv:]) * I_t.T


def scaled_weight(H: Matrix, nv: int, k: Any) -> Matrix:
    """The scaled weight of Section 5.1.1, the arm's kinetic energy weighted k times.

    .. math:: W(k) = \\begin{bmatrix} H_v & H_{vt} \\\\ H_{tv} & k\\,H_t \\end{bmatrix}
        = H + (k - 1)\\, I_t H_t I_t^T

    The paper prints :math:`H_{vt}` in the lower-left block; that block is
    :math:`n_t \\times n_v` and must be :math:`H_{tv} = H_{vt}^T`, or W is neither well-shaped
    (n_v ≠ n_t) nor symmetric. W(k) is positive definite exactly when
    :math:`k > \\lambda_{\\max}(H_t^{-1} H_{tv} H_v^{-1} H_{vt})`, a bound below 1 (the proof
    ``scaled_weight_positive_definite`` derives it from the Schur complement).

    Args:
        H: the (n, n) inertia matrix.
        nv: the number of platform joints.
        k: the arm's scale (the paper uses 10).
    """
    n = H.shape[0]
    I_t = _eye(n, H)[:, nv:]
    return H + I_t * H[nv:, nv:] * I_t.T * (k - 1)


def generalized_inverse(J: Matrix, W_inv: Matrix) -> Matrix:
    """The weighted generalized inverse of Eq. 5, from W⁻¹ (which may be singular).

    .. math:: J^\\# = W^{-1} J^T \\left(J W^{-1} J^T\\right)^{-1}

    Args:
        J: the (m, n) task Jacobian.
        W_inv: the (n, n) symmetric positive semidefinite inverse weight, with J W⁻¹ Jᵀ invertible.
    """
    return W_inv * J.T * _inverse(J * W_inv * J.T)


def null_space_projector(J: Matrix, Jpinv: Matrix) -> Matrix:
    """The null-space projector of Eq. 6.

    .. math:: N = I - J^\\# J
    """
    return _eye(J.shape[1], J) - Jpinv * J


def generalized_inverse_derivative(J: Matrix, Jdot: Matrix, W_inv: Matrix, W_inv_dot: Matrix) -> Matrix:
    """The time derivative of J# (Eq. 5), from J̇ and the derivative of W⁻¹.

    .. math:: \\dot J^\\# = \\left(\\dot W^{-1} J^T + W^{-1} \\dot J^T\\right) \\Lambda
        - J^\\# \\left(\\dot J W^{-1} J^T + J \\dot W^{-1} J^T + J W^{-1} \\dot J^T\\right) \\Lambda,
        \\qquad \\Lambda = (J W^{-1} J^T)^{-1}

    For W = H, :math:`\\dot W^{-1} = -H^{-1} \\dot H H^{-1}`.
    """
    Lam = _inverse(J * W_inv * J.T)
    Jpinv = W_inv * J.T * Lam
    dM = Jdot * W_inv * J.T + J * W_inv_dot * J.T + J * W_inv * Jdot.T
    return (W_inv_dot * J.T + W_inv * Jdot.T) * Lam - Jpinv * dM * Lam


def null_space_projector_derivative(J: Matrix, Jdot: Matrix, W_inv: Matrix, W_inv_dot: Matrix) -> Matrix:
    """The time derivative of N (Eq. 6), the Ṅ of Eq. 4 and 8.

    .. math:: \\dot N = -\\dot J^\\# J - J^\\# \\dot J
    """
    Jpinv = generalized_inverse(J, W_inv)
    return -(generalized_inverse_derivative(J, Jdot, W_inv, W_inv_dot) * J) - Jpinv * Jdot


def dynamically_consistent_weight_inverse(H: Matrix, J: Matrix, nv: int, G: Matrix, P: Matrix) -> Matrix:
    """A member of the family of inverse weights that satisfy Eq. 20 (dynamic consistency), beyond the paper.

    With :math:`B = I_t H_t^{-1} J_t^T`, :math:`M_t = J_t H_t^{-1} J_t^T` (invertible: rank J_t = m)
    and :math:`N_s = I - B M_t^{-1} J` (the projector of the selection weight, Eq. 21),

    .. math:: W^{-1} = B\\, G\\, B^T + N_s P N_s^T,\\qquad G \\succ 0,\\ P \\succeq 0.

    Every such W⁻¹ satisfies :math:`N_t H_t^{-1} J_t^T = 0` and gives the same generalized inverse
    :math:`J^\\# = B M_t^{-1}` as Eq. 21; conversely every symmetric positive semidefinite W⁻¹ that
    satisfies Eq. 20 (dynamic consistency) has this form (proof ``consistent_weights_family``). W⁻¹ is invertible, so a
    genuine positive definite W exists, when P is positive definite on ker J.

    Args:
        H: the (n, n) inertia matrix.
        J: the (m, n) task Jacobian.
        nv: the number of platform joints.
        G: an (m, m) symmetric positive definite matrix.
        P: an (n, n) symmetric positive semidefinite matrix.
    """
    n = H.shape[0]
    I_t = _eye(n, H)[:, nv:]
    Ht_inv = _inverse(H[nv:, nv:])
    J_t = J * I_t
    B = I_t * Ht_inv * J_t.T
    N_s = _eye(n, H) - B * _inverse(J_t * Ht_inv * J_t.T) * J
    return B * G * B.T + N_s * P * N_s.T
