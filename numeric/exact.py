"""Exact rational evaluation of the model and exact linear algebra over the rationals.

At a rational configuration every joint angle is given by t = tan(θ/2) ∈ ℚ, so

.. math::

    \\cos\\theta = \\frac{1 - t^2}{1 + t^2},\\qquad \\sin\\theta = \\frac{2t}{1 + t^2}

are exact fractions. The model's SymPy entries contain cos and sin of integer combinations of
joint angles (cos(q1 + q2 + yaw), ...); those are exact too, as the real and imaginary parts of
the product :math:`\\prod_k (\\cos\\theta_k + i\\sin\\theta_k)^{a_k}`. The robot's parameters are
SymPy Rationals (the robot file's decimals read as the fractions they denote), joint speeds are
fractions, so every entry of H, C, J, J̇, Ḣ evaluates to an exact :class:`fractions.Fraction`,
and an identity that holds has a residual of exactly zero — no tolerance.

Matrices here are tuples of rows of Fractions; the few operations the checks need (products,
solves by Gaussian elimination, rank, a positive-definiteness test by exact LDLᵀ pivots) are
written out, because they are short and a general computer-algebra matrix would be slower.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass
from fractions import Fraction
from typing import Any, Mapping, Sequence

import sympy as sp

from symbolic.model import SymbolicModel, derive
from symbolic.robot import RobotSpec

__all__ = [
    "FMatrix",
    "rational_angle",
    "angle_from_t",
    "ExactModel",
    "exact_model",
    "matmul",
    "transpose",
    "sub",
    "add",
    "eye",
    "zeros",
    "scale",
    "solve",
    "rank",
    "is_positive_definite",
    "max_abs",
    "block",
    "embed",
    "embed_rows",
    "to_float",
]

FMatrix = tuple[tuple[Fraction, ...], ...]
_ZERO = Fraction(0)
_ONE = Fraction(1)


def rational_angle(t: Fraction) -> tuple[Fraction, Fraction]:
    """(cos θ, sin θ) of θ = 2 atan t, exactly: ((1 − t²)/(1 + t²), 2t/(1 + t²))."""
    t = Fraction(t)
    d = 1 + t * t
    return (1 - t * t) / d, 2 * t / d


def angle_from_t(t: Fraction) -> float:
    """The angle θ = 2 atan t (as a float, for reporting the state)."""
    import math

    return 2.0 * math.atan(float(t))


class _Evaluator:
    """Evaluates SymPy expressions of the model at one rational state, memoised by node."""

    def __init__(self, angles: Mapping[sp.Symbol, tuple[Fraction, Fraction]], values: Mapping[sp.Symbol, Fraction]) -> None:
        self.angles = angles
        self.values = values
        self.memo: dict[sp.Basic, Fraction] = {}

    def unit(self, arg: sp.Expr) -> tuple[Fraction, Fraction]:
        """(cos, sin) of an integer combination of joint angles, via unit complex products."""
        re, im = _ONE, _ZERO
        for sym, coeff in arg.as_coefficients_dict().items():
            if sym not in self.angles or not (coeff.is_Integer):
                raise ValueError(f"cannot evaluate trig of {arg} exactly: it must be an integer combination of joint angles")
            c, s = self.angles[sym]
            k = int(coeff)
            if k < 0:
                s, k = -s, -k
            for _ in range(k):
                re, im = re * c - im * s, re * s + im * c
        return re, im

    def __call__(self, e: sp.Basic) -> Fraction:
        memo = self.memo
        hit = memo.get(e)
        if hit is not None:
            return hit
        if e.is_Rational:
            v = Fraction(int(e.p), int(e.q))
        elif e.is_Symbol:
            if e not in self.values:
                raise ValueError(f"symbol {e} occurs outside sin/cos: it cannot be given an exact value")
            v = self.values[e]
        elif e.is_Add:
            v = sum((self(a) for a in e.args), _ZERO)
        elif e.is_Mul:
            v = _ONE
            for a in e.args:
                v *= self(a)
        elif e.is_Pow and e.exp.is_Integer:
            v = self(e.base) ** int(e.exp)
        elif isinstance(e, sp.cos):
            v = self.unit(e.args[0])[0]
        elif isinstance(e, sp.sin):
            v = self.unit(e.args[0])[1]
        else:
            raise ValueError(f"no exact rule for {type(e).__name__}: {e}")
        memo[e] = v
        return v


@dataclass(frozen=True)
class ExactModel:
    """The symbolic model of a robot, ready to be evaluated exactly at rational states."""

    symbolic: SymbolicModel

    @property
    def n(self) -> int:
        return self.symbolic.n

    @property
    def nv(self) -> int:
        return self.symbolic.nv

    @property
    def m(self) -> int:
        return self.symbolic.m

    def evaluate(
        self, t: Sequence[Fraction], dq: Sequence[Fraction], names: Sequence[str] = ("H", "C", "J", "Jdot", "Hdot")
    ) -> dict[str, FMatrix]:
        """H, C, J, J̇, Ḣ (or the listed ones) at the state with tan(q_i/2) = t_i, q̇ = dq.

        The platform position (q_0, q_1) enters none of these matrices; its t is ignored.

        Raises:
            ValueError: len(t) or len(dq) is not n, or an entry the exact rules do not cover.
        """
        sm = self.symbolic
        n = sm.n
        if len(t) != n or len(dq) != n:
            raise ValueError(f"an exact state needs n={n} values of t and of dq, got {len(t)} and {len(dq)}")
        q_syms = list(sm.q)
        angles = {q_syms[i]: rational_angle(Fraction(t[i])) for i in range(2, n)}
        values = {s: Fraction(v) for s, v in zip(list(sm.dq), dq)}
        ev = _Evaluator(angles, values)
        out = {}
        for name in names:
            M = getattr(sm, name)
            out[name] = tuple(tuple(ev(M[i, j]) for j in range(M.shape[1])) for i in range(M.shape[0]))
        return out


@functools.lru_cache(maxsize=16)
def exact_model(spec: RobotSpec) -> ExactModel:
    """The exact evaluator of a robot (derives its SymPy model once)."""
    return ExactModel(derive(spec, "sympy"))


# --- exact linear algebra on tuples of Fraction rows -------------------------------------------


def zeros(r: int, c: int) -> FMatrix:
    return tuple(tuple(_ZERO for _ in range(c)) for _ in range(r))


def eye(n: int) -> FMatrix:
    return tuple(tuple(_ONE if i == j else _ZERO for j in range(n)) for i in range(n))


def transpose(A: FMatrix) -> FMatrix:
    return tuple(zip(*A)) if A else ()


def _integers(rows: Sequence[Sequence[Fraction]]) -> tuple[list[list[int]], int]:
    """Integer numerators over one common denominator D: rows = ints / D."""
    D = 1
    for row in rows:
        for a in row:
            d = a.denominator
            if D % d:
                D = D * d // math.gcd(D, d)
    return [[a.numerator * (D // a.denominator) for a in row] for row in rows], D


def matmul(A: FMatrix, B: FMatrix) -> FMatrix:
    """AB. Products of integers over common denominators: Fraction arithmetic entry by entry
    would reduce every partial sum by a gcd of ever larger integers (most of the run time)."""
    Ai, Da = _integers(A)
    Bi, Db = _integers(transpose(B))
    D = Da * Db
    return tuple(tuple(Fraction(sum(a * b for a, b in zip(row, col)), D) for col in Bi) for row in Ai)


def add(A: FMatrix, B: FMatrix) -> FMatrix:
    return tuple(tuple(a + b for a, b in zip(ra, rb)) for ra, rb in zip(A, B))


def sub(A: FMatrix, B: FMatrix) -> FMatrix:
    return tuple(tuple(a - b for a, b in zip(ra, rb)) for ra, rb in zip(A, B))


def scale(k: Fraction, A: FMatrix) -> FMatrix:
    return tuple(tuple(k * a for a in row) for row in A)


def block(A: FMatrix, rows: slice, cols: slice) -> FMatrix:
    return tuple(tuple(row[cols]) for row in A[rows])


def embed(A: FMatrix, n: int, offset: int) -> FMatrix:
    """The n × n matrix with A in the lower-right corner starting at (offset, offset), zeros elsewhere."""
    out = [[_ZERO] * n for _ in range(n)]
    for i, row in enumerate(A):
        for j, a in enumerate(row):
            out[offset + i][offset + j] = a
    return tuple(tuple(r) for r in out)


def embed_rows(A: FMatrix, n: int, offset: int) -> FMatrix:
    """The n-row matrix with A's rows at offset, offset + 1, …, zero rows elsewhere (I_t A)."""
    c = len(A[0]) if A else 0
    zero = tuple(_ZERO for _ in range(c))
    return tuple(A[i - offset] if offset <= i < offset + len(A) else zero for i in range(n))


def max_abs(A: FMatrix) -> Fraction:
    return max((abs(a) for row in A for a in row), default=_ZERO)


def solve(A: FMatrix, B: FMatrix) -> FMatrix:
    """A⁻¹B by exact Gaussian elimination.

    Raises:
        ZeroDivisionError: A is singular (exactly).
    """
    n = len(A)
    aug = [list(A[i]) + list(B[i]) for i in range(n)]
    for col in range(n):
        pivot = next((r for r in range(col, n) if aug[r][col] != 0), None)
        if pivot is None:
            raise ZeroDivisionError(f"the {n} × {n} matrix is singular (column {col} has no pivot)")
        aug[col], aug[pivot] = aug[pivot], aug[col]
        p = aug[col][col]
        prow = [v / p for v in aug[col]]
        aug[col] = prow
        for r in range(n):
            if r != col and aug[r][col] != 0:
                f = aug[r][col]
                aug[r] = [v - f * w for v, w in zip(aug[r], prow)]
    return tuple(tuple(row[n:]) for row in aug)


def rank(A: FMatrix) -> int:
    """The exact rank, by Gaussian elimination."""
    rows = [list(r) for r in A]
    if not rows:
        return 0
    r = 0
    for col in range(len(rows[0])):
        pivot = next((i for i in range(r, len(rows)) if rows[i][col] != 0), None)
        if pivot is None:
            continue
        rows[r], rows[pivot] = rows[pivot], rows[r]
        for i in range(r + 1, len(rows)):
            if rows[i][col] != 0:
                f = rows[i][col] / rows[r][col]
                rows[i] = [v - f * w for v, w in zip(rows[i], rows[r])]
        r += 1
        if r == len(rows):
            break
    return r


def is_positive_definite(A: FMatrix) -> bool:
    """Exact test of a symmetric matrix: every pivot of its LDLᵀ elimination is > 0.

    (Sylvester's criterion: the pivots are ratios of successive leading principal minors.)
    """
    rows = [list(r) for r in A]
    n = len(rows)
    for k in range(n):
        p = rows[k][k]
        if p <= 0:
            return False
        for i in range(k + 1, n):
            if rows[i][k] != 0:
                f = rows[i][k] / p
                rows[i] = [v - f * w for v, w in zip(rows[i], rows[k])]
    return True


def to_float(A: FMatrix) -> Any:
    """A as a NumPy float array (for comparing with the float path)."""
    import numpy as np

    return np.array([[float(a) for a in row] for row in A])
