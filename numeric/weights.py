"""Generalized-inverse weights W of Eq. 5, evaluated at a state through the inertia matrix H.

A weight is an object that, given H(q) (and Ḣ for the rates), gives W⁻¹ applied to a matrix,
W⁻¹ itself, W where it exists, and the time derivatives the null-space projector Ṅ and the
Lyapunov bound of Eq. 17 need. Every method accepts a single (n, n) matrix or a stack
(..., n, n), so the controller's per-step call and the checks' 10,000-state sweeps share one
implementation.

The shipped weights (:data:`WEIGHTS`, by name through :func:`weight_by_name`):

* ``identity``: W = I.
* ``inertia``: W = H (Khatib's dynamically consistent inverse for full torque control).
* ``selection``: Eq. 21, W⁻¹ = I_t H_t⁻¹ I_tᵀ. Singular: W does not exist and is never formed.
* ``scaled``: Section 5.1.1, W = [[H_v, H_vt], [H_tv, k H_t]], default k = 10. The paper prints
  H_vt in the lower-left block; that W would not be symmetric (H_vt is nv × nt, the block is
  nt × nv), so the block is H_tv = H_vtᵀ, as for H itself.

and :class:`MatrixWeight` for a user's constant symmetric positive definite W (or symmetric
positive semidefinite W⁻¹).

The rate convention: :meth:`Weight.rate` returns a matrix G with

.. math::

    \\frac{d}{dt} W^{-1} = -W^{-1} G\\, W^{-1},

which is G = Ẇ wherever W exists. For the selection weight G = I_t Ḣ_t I_tᵀ, because
d(H_t⁻¹)/dt = −H_t⁻¹ Ḣ_t H_t⁻¹. One formula for Ṅ then serves every weight.
"""

from __future__ import annotations

import math
from abc import ABC, abstractmethod
from typing import Any, Callable

import numpy as np
from scipy.linalg import lapack as _lapack

from symbolic.errors import WeightError

from .state import REAL_KINDS

__all__ = [
    "PLATFORM_JOINTS",
    "DEFAULT_SCALED_K",
    "Weight",
    "IdentityWeight",
    "InertiaWeight",
    "SelectionWeight",
    "ScaledWeight",
    "MatrixWeight",
    "WEIGHTS",
    "weight_by_name",
    "scaled_weight_bound",
    "spd_factor",
    "spd_solve",
    "cholesky_solve",
]

Array = np.ndarray
# The robot-file contract: the platform joints are x, y, yaw (block v), the arm follows (block t).
PLATFORM_JOINTS = 3
# Section 5.1.1: "the value of the parameter k was defined empirically and set to 10".
DEFAULT_SCALED_K = 10.0
_EPS = float(np.finfo(float).eps)


def _check_H(H: Array, nv: int, name: str = "H") -> int:
    """n of a (…, n, n) real inertia matrix with at least one joint beyond the nv platform joints.

    Complex, boolean, string and object arrays (and anything not an array) are refused: LAPACK
    would silently drop an imaginary part.
    """
    if not isinstance(H, np.ndarray) or H.dtype.kind not in REAL_KINDS:
        what = f"dtype {H.dtype}" if isinstance(H, np.ndarray) else type(H).__name__
        raise WeightError(f"{name} must be a NumPy array of real floats, got {what}")
    if H.ndim < 2 or H.shape[-1] != H.shape[-2]:
        raise WeightError(f"{name} must be an (n, n) matrix or a stack (..., n, n); got shape {H.shape}")
    n = H.shape[-1]
    if isinstance(nv, bool) or not isinstance(nv, (int, np.integer)):
        raise WeightError(f"nv must be an integer number of platform joints, got {nv!r}")
    if not 0 < nv < n:
        raise WeightError(f"nv={nv} platform joints must satisfy 0 < nv < n={n} (the arm needs a joint)")
    return n


def _check_X(X: Any, shape: tuple[int, ...]) -> None:
    """X, the right-hand side of W⁻¹X: a real array with as many rows as W (a complex X would
    lose its imaginary part in LAPACK)."""
    if not isinstance(X, np.ndarray) or X.dtype.kind not in REAL_KINDS:
        what = f"dtype {X.dtype}" if isinstance(X, np.ndarray) else type(X).__name__
        raise WeightError(f"the right-hand side X of W⁻¹X must be a NumPy array of real floats, got {what}")
    if X.ndim < 2 or X.shape[-2] != shape[-1]:
        raise WeightError(f"the right-hand side X of W⁻¹X must be (..., {shape[-1]}, k), got shape {X.shape}")


def _check_rate(H: Array, Hdot: Any, nv: int) -> None:
    _check_H(H, nv)
    _check_H(Hdot, nv, "Hdot")
    if Hdot.shape != H.shape:
        raise WeightError(f"Hdot has shape {Hdot.shape} but H has shape {H.shape}")


def _T(A: Array) -> Array:
    return A.swapaxes(-1, -2)


def spd_factor(A: Array, what: Callable[[], str]) -> Array:
    """The Cholesky factor L (A = LLᵀ, lower) of a symmetric positive definite A (or a stack).

    One matrix goes straight to LAPACK's ``dpotrf`` (~1 µs; ``np.linalg.cholesky`` spends
    ~4 µs in its wrapper, which matters at one call per control step); a stack to NumPy.

    Raises:
        WeightError: A is not positive definite; ``what()`` names A in the message.
    """
    if A.ndim == 2:
        L, info = _lapack.dpotrf(A, lower=1, clean=1)
        # dpotrf may return info = 0 for a NaN input; any NaN or inf in A's lower triangle
        # reaches the last diagonal entry of L, so one float says whether L is usable.
        if info == 0 and math.isfinite(L[-1, -1]):
            return L  # type: ignore[no-any-return]
    else:
        try:
            L = np.linalg.cholesky(A)
            if np.isfinite(L[..., -1, -1]).all():
                return L  # type: ignore[no-any-return]
        except np.linalg.LinAlgError:
            pass
    if not np.isfinite(A).all():
        raise WeightError(f"{what()} has a NaN or infinite entry; it must be finite and positive definite")
    lam = np.linalg.eigvalsh(A).min()
    raise WeightError(f"{what()} is not positive definite (smallest eigenvalue {lam:.3g}); it must be")


def cholesky_solve(L: Array, X: Array) -> Array:
    """A⁻¹X from the Cholesky factor L of A: two triangular solves, Ly = X then Lᵀz = y."""
    _check_X(X, L.shape)
    if L.ndim == 2 and X.ndim == 2:
        Z, _ = _lapack.dpotrs(L, X, lower=1)
        return Z  # type: ignore[no-any-return]
    return np.linalg.solve(_T(L), np.linalg.solve(L, X))


def spd_solve(A: Array, X: Array, what: Callable[[], str]) -> Array:
    """A⁻¹X for symmetric positive definite A (or a stack), by Cholesky A = LLᵀ and two solves.

    Args:
        A: (..., k, k) symmetric positive definite.
        X: (..., k, r).
        what: names A for the error message (called only on failure).

    Raises:
        WeightError: A is not positive definite (its Cholesky factorisation fails).
    """
    return cholesky_solve(spd_factor(A, what), X)


class Weight(ABC):
    """A generalized-inverse weight W(q), evaluated through H(q) and Ḣ(q, q̇).

    Attributes:
        name: ``identity``, ``inertia``, ``selection``, ``scaled`` or ``matrix`` (a user's).
        invertible: whether W itself exists (False: only W⁻¹, e.g. Eq. 21).
        constant: whether W is independent of the state (then Ẇ = 0 and Ḣ is not needed).
    """

    name: str = "weight"
    invertible: bool = True
    constant: bool = False

    @abstractmethod
    def solve(self, H: Array, X: Array, nv: int = PLATFORM_JOINTS) -> Array:
        """W⁻¹ X at the state whose inertia matrix is H, by factorisation and solves."""

    @abstractmethod
    def rate(self, H: Array, Hdot: Array, nv: int = PLATFORM_JOINTS) -> Array:
        """G with d(W⁻¹)/dt = −W⁻¹ G W⁻¹ (G = Ẇ where W exists; see the module docstring)."""

    def factor(self, H: Array, nv: int = PLATFORM_JOINTS) -> Callable[[Array], Array]:
        """X ↦ W⁻¹X at this state, factorising once for several solves (what Ṅ needs)."""
        return lambda X: self.solve(H, X, nv)

    def matrix(self, H: Array, nv: int = PLATFORM_JOINTS) -> Array:
        """W at the state (raises :class:`WeightError` for a weight without W)."""
        raise WeightError(f"the {self.name} weight has no W; use its inverse")

    def inverse(self, H: Array, nv: int = PLATFORM_JOINTS) -> Array:
        """W⁻¹ as a matrix (for checks and display; the hot path uses :meth:`solve`)."""
        n = _check_H(H, nv)
        eye = np.broadcast_to(np.eye(n), H.shape)
        return self.solve(H, eye, nv)

    def matrix_dot(self, H: Array, Hdot: Array, nv: int = PLATFORM_JOINTS) -> Array:
        """Ẇ at the state (raises :class:`WeightError` for a weight without W)."""
        if not self.invertible:
            raise WeightError(f"the {self.name} weight has no W, hence no Ẇ; use inverse_dot for d(W⁻¹)/dt")
        return self.rate(H, Hdot, nv)

    def inverse_dot(self, H: Array, Hdot: Array, nv: int = PLATFORM_JOINTS) -> Array:
        """d(W⁻¹)/dt = −W⁻¹ G W⁻¹ with G from :meth:`rate`.

        .. math::

            \\frac{d}{dt}W^{-1} = -W^{-1}\\dot W W^{-1}
        """
        G = self.rate(H, Hdot, nv)
        A = self.inverse(H, nv)
        return -A @ G @ A

    def at(self, model: Any, q: Any, nv: int | None = None) -> Array:
        """W⁻¹ at joint positions q of a :class:`numeric.NumericModel`."""
        return self.inverse(model.H(q), model.nv if nv is None else nv)

    def __repr__(self) -> str:
        return f"{type(self).__name__}()"


class IdentityWeight(Weight):
    """W = I: the minimum-norm (Moore–Penrose) inverse of J."""

    name = "identity"
    constant = True

    def solve(self, H: Array, X: Array, nv: int = PLATFORM_JOINTS) -> Array:
        _check_H(H, nv)
        _check_X(X, H.shape)
        return np.array(X, dtype=float, copy=True)

    def matrix(self, H: Array, nv: int = PLATFORM_JOINTS) -> Array:
        n = _check_H(H, nv)
        return np.broadcast_to(np.eye(n), H.shape).copy()

    def inverse(self, H: Array, nv: int = PLATFORM_JOINTS) -> Array:
        return self.matrix(H, nv)

    def rate(self, H: Array, Hdot: Array, nv: int = PLATFORM_JOINTS) -> Array:
        _check_rate(H, Hdot, nv)
        return np.zeros(H.shape)


class InertiaWeight(Weight):
    """W = H: minimises kinetic energy; Khatib's dynamically consistent inverse (torque control)."""

    name = "inertia"

    def solve(self, H: Array, X: Array, nv: int = PLATFORM_JOINTS) -> Array:
        _check_H(H, nv)
        return self.factor(H, nv)(X)

    def factor(self, H: Array, nv: int = PLATFORM_JOINTS) -> Callable[[Array], Array]:
        _check_H(H, nv)
        L = spd_factor(H, lambda: "the inertia matrix H (the inertia weight)")
        return lambda X: cholesky_solve(L, X)

    def matrix(self, H: Array, nv: int = PLATFORM_JOINTS) -> Array:
        _check_H(H, nv)
        return np.array(H, dtype=float, copy=True)

    def rate(self, H: Array, Hdot: Array, nv: int = PLATFORM_JOINTS) -> Array:
        _check_rate(H, Hdot, nv)
        return np.array(Hdot, dtype=float, copy=True)


class SelectionWeight(Weight):
    """Eq. 21: W⁻¹ = I_t H_t⁻¹ I_tᵀ with the selection matrix I_t = [0; I].

    .. math::

        W^{-1} = I_t H_t^{-1} I_t^T,\\qquad I_t = \\begin{bmatrix} 0 \\\\ I \\end{bmatrix}

    W⁻¹ has rank n_t, so W does not exist: this weight is only ever applied as W⁻¹, and J W⁻¹ Jᵀ =
    J_t H_t⁻¹ J_tᵀ is invertible only where J_t has full row rank (never when n_t < m).
    """

    name = "selection"
    invertible = False

    def solve(self, H: Array, X: Array, nv: int = PLATFORM_JOINTS) -> Array:
        return self.factor(H, nv)(X)

    def factor(self, H: Array, nv: int = PLATFORM_JOINTS) -> Callable[[Array], Array]:
        n = _check_H(H, nv)
        Lt = spd_factor(H[..., nv:, nv:], lambda: "the arm block H_t of H (the selection weight)")

        def apply(X: Array) -> Array:
            # I_t H_t⁻¹ I_tᵀ X: only the arm rows of X are read, only the arm rows are written.
            _check_X(X, H.shape)
            out = np.zeros(X.shape[:-2] + (n, X.shape[-1]))
            out[..., nv:, :] = cholesky_solve(Lt, X[..., nv:, :])
            return out

        return apply

    def rate(self, H: Array, Hdot: Array, nv: int = PLATFORM_JOINTS) -> Array:
        _check_rate(H, Hdot, nv)
        G = np.zeros(H.shape)
        G[..., nv:, nv:] = Hdot[..., nv:, nv:]
        return G

    def pseudo_matrix(self, H: Array, nv: int = PLATFORM_JOINTS) -> Array:
        """I_t H_t I_tᵀ, the Moore–Penrose inverse of W⁻¹ (what stands in for W on its range)."""
        _check_H(H, nv)
        out = np.zeros(H.shape)
        out[..., nv:, nv:] = H[..., nv:, nv:]
        return out


def scaled_weight_bound(H: Array, nv: int = PLATFORM_JOINTS) -> Any:
    """The k above which the scaled weight is positive definite: λ_max(H_t⁻¹ H_tv H_v⁻¹ H_vt).

    By the Schur complement, W = [[H_v, H_vt], [H_tv, k H_t]] with H_v ≻ 0 is positive definite
    exactly when k H_t − H_tv H_v⁻¹ H_vt ≻ 0, i.e. (congruence by H_t^{-1/2}) when

    .. math::

        k > \\lambda_{\\max}\\left(H_t^{-1} H_{tv} H_v^{-1} H_{vt}\\right)
          = \\sigma_{\\max}\\left(L_t^{-1} H_{tv} L_v^{-T}\\right)^2,

    with H_v = L_v L_vᵀ, H_t = L_t L_tᵀ. Because H itself is positive definite (the case k = 1),
    the bound is always below 1: every k ≥ 1 is valid at every state.

    Returns:
        The bound (a float, or an array over a stack of H).
    """
    _check_H(H, nv)
    Lv = spd_factor(H[..., :nv, :nv], lambda: "the platform block H_v of H")
    Lt = spd_factor(H[..., nv:, nv:], lambda: "the arm block H_t of H")
    P = np.linalg.solve(Lt, _T(np.linalg.solve(Lv, H[..., :nv, nv:])))
    lam = np.linalg.eigvalsh(P @ _T(P))[..., -1]
    return lam if lam.ndim else float(lam)


class ScaledWeight(Weight):
    """Section 5.1.1: the inertia weight with the arm block scaled by k.

    .. math::

        W = \\begin{bmatrix} H_v & H_{vt} \\\\ H_{tv} & k H_t \\end{bmatrix}

    (the paper prints H_vt in the lower-left block; symmetry requires H_tv = H_vtᵀ). Positive
    definite exactly when k > λ_max(H_t⁻¹ H_tv H_v⁻¹ H_vt) (see :func:`scaled_weight_bound`),
    which is below 1 at every state, so any k ≥ 1 is safe. A k below 1 is accepted and checked
    at each state; where it is not above the bound, :class:`WeightError` names k and the bound.

    Args:
        k: the arm-block factor, a finite number > 0 (default 10, the paper's).
    """

    name = "scaled"

    def __init__(self, k: float = DEFAULT_SCALED_K) -> None:
        if isinstance(k, bool) or not isinstance(k, (int, float, np.floating, np.integer)):
            raise WeightError(f"scaled weight: k must be a finite number > 0, got {k!r}")
        try:
            finite = math.isfinite(float(k))
        except OverflowError:  # an int beyond float range
            finite = False
        if not (finite and k > 0):
            raise WeightError(f"scaled weight: k must be a finite number > 0 (and above the state's bound λ_max(H_t⁻¹H_tvH_v⁻¹H_vt) < 1), got k={k!r}")
        self.k = float(k)

    def __repr__(self) -> str:
        return f"ScaledWeight(k={self.k!r})"

    def matrix(self, H: Array, nv: int = PLATFORM_JOINTS) -> Array:
        _check_H(H, nv)
        W = np.array(H, dtype=float, copy=True)
        W[..., nv:, nv:] *= self.k
        return W

    def _what(self, H: Array, nv: int) -> str:
        try:
            bound = np.max(scaled_weight_bound(H, nv))
            return f"the scaled weight with k={self.k!r} (the bound at this state is k > {bound:.6g})"
        except (np.linalg.LinAlgError, WeightError):
            return f"the scaled weight with k={self.k!r} (H itself is not positive definite)"

    def solve(self, H: Array, X: Array, nv: int = PLATFORM_JOINTS) -> Array:
        return self.factor(H, nv)(X)

    def factor(self, H: Array, nv: int = PLATFORM_JOINTS) -> Callable[[Array], Array]:
        L = spd_factor(self.matrix(H, nv), lambda: self._what(H, nv))
        return lambda X: cholesky_solve(L, X)

    def rate(self, H: Array, Hdot: Array, nv: int = PLATFORM_JOINTS) -> Array:
        _check_rate(H, Hdot, nv)
        G = np.array(Hdot, dtype=float, copy=True)
        G[..., nv:, nv:] *= self.k
        return G


def _symmetric_finite(M: Any, label: str) -> Array:
    try:
        raw = np.asarray(M)
    except (TypeError, ValueError) as exc:
        raise WeightError(f"{label} must be a square matrix of finite floats, got {type(M).__name__} ({exc})") from None
    if raw.dtype.kind not in REAL_KINDS:
        raise WeightError(
            f"{label} must be a square matrix of finite real floats, got dtype {raw.dtype} "
            "(complex, boolean, string and object entries are refused, not converted)"
        )
    A = raw.astype(float)
    if A.ndim != 2 or A.shape[0] != A.shape[1] or A.shape[0] == 0:
        raise WeightError(f"{label} must be a square (n, n) matrix, got shape {A.shape}")
    bad = np.argwhere(~np.isfinite(A))
    if bad.size:
        i, j = bad[0]
        raise WeightError(f"{label}[{i}, {j}] is {float(A[i, j])!r}; every entry must be finite")
    # Symmetric up to the rounding a user's own computation (e.g. AᵀA) leaves behind.
    asym = np.abs(A - A.T).max()
    scale = np.abs(A).max()
    if asym > 64 * _EPS * scale:
        i, j = np.unravel_index(np.argmax(np.abs(A - A.T)), A.shape)
        raise WeightError(
            f"{label} must be symmetric: entry [{i}, {j}] = {float(A[i, j])!r} but [{j}, {i}] = {float(A[j, i])!r}"
        )
    return (A + A.T) / 2


class MatrixWeight(Weight):
    """A user's constant weight: a symmetric positive definite W, or a symmetric PSD W⁻¹.

    Give exactly one of ``W`` (positive definite: Cholesky must succeed and the condition number
    stay below 1/(n ε), so that W⁻¹ carries at least one correct digit) or ``W_inv`` (positive
    semidefinite, as Eq. 21 is; then J W⁻¹ Jᵀ may be singular, which the projector reports).

    Raises:
        WeightError: not square, not finite, not symmetric, not (semi)definite.
    """

    name = "matrix"
    constant = True

    def __init__(self, W: Any = None, W_inv: Any = None) -> None:
        if (W is None) == (W_inv is None):
            raise WeightError("MatrixWeight takes exactly one of W (positive definite) or W_inv (positive semidefinite)")
        if W is not None:
            A = _symmetric_finite(W, "weight W")
            n = A.shape[0]
            lam = np.linalg.eigvalsh(A)
            if lam[0] <= n * _EPS * lam[-1] or lam[-1] <= 0:
                raise WeightError(
                    f"weight W must be positive definite: its eigenvalues span {lam[0]:.3g} … {lam[-1]:.3g}; "
                    f"the smallest must exceed n·ε·λ_max = {n * _EPS * max(lam[-1], 0):.3g}"
                )
            self._W: Array | None = A
            self._L = np.linalg.cholesky(A)
            self._A = spd_solve(A, np.eye(n), lambda: "weight W")
            self.invertible = True
        else:
            A = _symmetric_finite(W_inv, "weight W_inv")
            n = A.shape[0]
            lam = np.linalg.eigvalsh(A)
            if lam[-1] <= 0 or lam[0] < -n * _EPS * lam[-1]:
                raise WeightError(
                    f"weight W_inv must be positive semidefinite and nonzero: its eigenvalues span {lam[0]:.3g} … {lam[-1]:.3g}"
                )
            self._W = None
            self._A = A
            self.invertible = bool(lam[0] > n * _EPS * lam[-1])
        self.n = n

    def __repr__(self) -> str:
        return f"MatrixWeight(n={self.n}, invertible={self.invertible})"

    def _check_n(self, H: Array, nv: int) -> None:
        n = _check_H(H, nv)
        if n != self.n:
            raise WeightError(f"the matrix weight is {self.n} × {self.n} but the robot has n={n} joints")

    def solve(self, H: Array, X: Array, nv: int = PLATFORM_JOINTS) -> Array:
        self._check_n(H, nv)
        _check_X(X, H.shape)
        return np.matmul(self._A, X)

    def inverse(self, H: Array, nv: int = PLATFORM_JOINTS) -> Array:
        self._check_n(H, nv)
        return np.broadcast_to(self._A, H.shape).copy()

    def matrix(self, H: Array, nv: int = PLATFORM_JOINTS) -> Array:
        self._check_n(H, nv)
        if self._W is None:
            if not self.invertible:
                raise WeightError("this matrix weight was given as a singular W_inv: W does not exist")
            self._W = spd_solve(self._A, np.eye(self.n), lambda: "weight W_inv")
        return np.broadcast_to(self._W, H.shape).copy()

    def rate(self, H: Array, Hdot: Array, nv: int = PLATFORM_JOINTS) -> Array:
        self._check_n(H, nv)
        _check_rate(H, Hdot, nv)
        return np.zeros(H.shape)


WEIGHTS: dict[str, type[Weight]] = {
    "identity": IdentityWeight,
    "inertia": InertiaWeight,
    "selection": SelectionWeight,
    "scaled": ScaledWeight,
}


def weight_by_name(name: str, **kwargs: Any) -> Weight:
    """The weight called ``name`` (``identity``, ``inertia``, ``selection``, ``scaled``).

    Args:
        name: a key of :data:`WEIGHTS`.
        **kwargs: the weight's parameters (``k`` for ``scaled``; the others take none).

    Raises:
        WeightError: an unknown name, or a parameter the weight does not take.
    """
    try:
        cls = WEIGHTS[name]
    except (KeyError, TypeError):
        raise WeightError(f"unknown weight {name!r}; known weights: {', '.join(WEIGHTS)}") from None
    try:
        return cls(**kwargs)
    except TypeError:
        allowed = {"scaled": "k"}.get(name, "no parameters")
        raise WeightError(f"weight {name!r} takes {allowed}; got {sorted(kwargs)}") from None
