"""Robot matrices at rational states, exactly.

Each joint angle is given by its half-angle tangent t: cos = (1 − t²)/(1 + t²), sin = 2t/(1 + t²).
The sine and cosine of every sum of joint angles follow from the addition formulas, so every
entry of H, C, g, J, J̇, Ḣ is an exact fraction and a residual is exactly zero or exactly not.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass
from typing import Any

import sympy as sp
from sympy.polys.matrices import DomainMatrix

from symbolic import SymbolicModel, derive

from .generic import exact_number

__all__ = [
    "RationalState",
    "RobotAt",
    "cis",
    "det",
    "inv",
    "is_positive_definite",
    "largest_eigenvalue",
    "robot_at",
    "standard_states",
    "to_exact",
]


@dataclass(frozen=True)
class RationalState:
    """A platform position, half-angle tangents of [yaw, q1..qk], and optionally joint speeds."""

    xy: tuple[Any, Any]
    t: tuple[Any, ...]
    dq: tuple[Any, ...] | None = None

    def describe(self) -> str:
        angles = ", ".join(str(exact_number(v)) for v in self.t)
        text = f"x, y = {exact_number(self.xy[0])}, {exact_number(self.xy[1])}; tan(q/2) of yaw, q1.. = ({angles})"
        if self.dq is not None:
            text += "; dq = (" + ", ".join(str(exact_number(v)) for v in self.dq) + ")"
        return text


def cis(arg: sp.Expr, values: dict[sp.Symbol, tuple[Any, Any]]) -> tuple[Any, Any]:
    """(cos, sin) of an integer combination of angle symbols, exactly, from the angles' (cos, sin)."""
    c, s = sp.Integer(1), sp.Integer(0)
    for term, k in sp.expand(arg).as_coefficients_dict().items():
        if term not in values or not sp.Integer(k) == k:
            raise ValueError(f"cannot evaluate the trigonometric argument {arg} exactly")
        ct, st = values[term]
        if k < 0:
            st, k = -st, -k
        for _ in range(int(k)):
            c, s = c * ct - s * st, c * st + s * ct
    return c, s


def to_exact(expr: Any, values: dict[sp.Symbol, tuple[Any, Any]], plain: dict[sp.Symbol, Any],
             atoms: Any = None) -> Any:
    """Replace every sin/cos atom by its exact value and the plain symbols by theirs.

    ``atoms``: ``expr.atoms(sp.sin, sp.cos)`` when the caller has it (it does not depend on the state).
    """
    repl: dict[Any, Any] = {}
    for atom in expr.atoms(sp.sin, sp.cos) if atoms is None else atoms:
        c, s = cis(atom.args[0], values)
        repl[atom] = c if isinstance(atom, sp.cos) else s
    out = expr.xreplace(repl).xreplace(plain)
    if isinstance(out, sp.MatrixBase):
        out = out.applyfunc(sp.expand)
    return out


@dataclass(frozen=True)
class RobotAt:
    """The model of a robot evaluated exactly at one rational state (speeds zero if not given)."""

    model: SymbolicModel
    state: RationalState
    H: sp.Matrix
    C: sp.Matrix
    J: sp.Matrix
    Jdot: sp.Matrix
    Hdot: sp.Matrix
    g: sp.Matrix
    dq: sp.Matrix

    @property
    def nv(self) -> int:
        return self.model.nv

    @property
    def n(self) -> int:
        return self.model.n

    @property
    def nt(self) -> int:
        return self.model.nt

    @property
    def m(self) -> int:
        return self.model.m

    @property
    def H_t(self) -> sp.Matrix:
        return self.H[self.nv :, self.nv :]

    @property
    def J_v(self) -> sp.Matrix:
        return self.J[:, : self.nv]

    @property
    def J_t(self) -> sp.Matrix:
        return self.J[:, self.nv :]

    def exact(self, expr: Any) -> Any:
        """Any expression of the model's q, dq at this state, exactly."""
        return to_exact(expr, *_substitutions(self.model, self.state))


def _substitutions(model: SymbolicModel, state: RationalState) -> tuple[dict, dict]:
    q = list(model.q)
    dq = list(model.dq)
    values = {}
    for sym, t in zip(q[2:], state.t):
        t = exact_number(t)
        values[sym] = ((1 - t**2) / (1 + t**2), 2 * t / (1 + t**2))
    plain = {q[0]: exact_number(state.xy[0]), q[1]: exact_number(state.xy[1])}
    speeds = state.dq if state.dq is not None else (0,) * len(dq)
    plain.update({s: exact_number(v) for s, v in zip(dq, speeds)})
    return values, plain


_EVALUATED = ("H", "C", "J", "Jdot", "Hdot", "g")


_ATOMS: dict[int, tuple[SymbolicModel, dict[str, Any]]] = {}


def _model_atoms(model: SymbolicModel) -> dict[str, Any]:
    """The sin/cos atoms of each evaluated matrix: found once a model, not once a state."""
    kept = _ATOMS.get(id(model))
    if kept is None or kept[0] is not model:
        if len(_ATOMS) >= 16:
            _ATOMS.clear()
        kept = _ATOMS[id(model)] = (model, {name: getattr(model, name).atoms(sp.sin, sp.cos) for name in _EVALUATED})
    return kept[1]


@functools.lru_cache(maxsize=64)
def _robot_at(robot: Any, state: RationalState) -> RobotAt:
    model = derive(robot)
    if len(state.t) != model.n - 2:
        raise ValueError(f"state has {len(state.t)} angles; robot {model.spec.name!r} has {model.n - 2}")
    values, plain = _substitutions(model, state)
    atoms = _model_atoms(model)
    ev = {name: to_exact(getattr(model, name), values, plain, atoms[name]) for name in _EVALUATED}
    return RobotAt(model=model, state=state, dq=to_exact(model.dq, values, plain), **ev)


def robot_at(robot: Any, state: RationalState) -> RobotAt:
    """H, C, J, J̇, Ḣ, g of a robot (name, path or RobotSpec) at a rational state, exactly."""
    return _robot_at(robot, state)


# Half-angle tangents the standard states are drawn from: small fractions, no two equal, none
# 0 or ±1, so no joint sits at 0 or ±π/2 and the arm is away from its stretched singularity.
_TANGENTS = ("1/2", "1/3", "-2/5", "3/4", "-1/5", "2/7", "-3/8", "1/6", "5/9", "-4/7", "2/3")
_SPEEDS = ("1/4", "-1/3", "1/5", "2/3", "-1/2", "3/5", "-1/7", "1/3", "-2/9", "1/2", "-3/4")


def standard_states(robot: Any, count: int = 2) -> list[RationalState]:
    """``count`` fixed rational states (with rational speeds) for a robot with any number of links."""
    model = derive(robot)
    k = model.n - 2
    out = []
    for i in range(count):
        t = tuple(sp.Rational(_TANGENTS[(3 * i + j) % len(_TANGENTS)]) for j in range(k))
        dq = tuple(sp.Rational(_SPEEDS[(2 * i + j) % len(_SPEEDS)]) for j in range(model.n))
        out.append(RationalState(xy=(sp.Rational(1, 3) + i, sp.Rational(-2, 5)), t=t, dq=dq))
    return out


def is_positive_definite(M: sp.Matrix) -> bool:
    """Sylvester's criterion, exactly: every leading principal minor of a symmetric M is positive."""
    if M != M.T:
        return False
    return all(_det(M[:k, :k]) > 0 for k in range(1, M.shape[0] + 1))


def _det(M: sp.Matrix) -> Any:
    return DomainMatrix.from_Matrix(M).convert_to(sp.QQ).det()


def det(M: sp.Matrix) -> Any:
    """The exact determinant of a rational matrix."""
    return sp.Rational(_det(M))


def inv(M: Any) -> Any:
    """The exact inverse of a rational SymPy matrix or a RatMatrix."""
    from symbolic.weights import _inverse

    return _inverse(M)


def largest_eigenvalue(M: sp.Matrix, eps: Any = sp.Rational(1, 10**12)) -> tuple[Any, Any, Any]:
    """The largest real eigenvalue of a rational matrix, exactly, with a rational bracket.

    Returns ``(root, lo, hi)``: ``root`` a SymPy algebraic number (CRootOf or Rational) and
    rationals ``lo < root < hi`` with no other eigenvalue in [lo, hi].
    """
    lam = sp.Dummy("lam")
    coeffs = DomainMatrix.from_Matrix(M).convert_to(sp.QQ).charpoly()
    poly = sp.Poly([sp.Rational(c) for c in coeffs], lam)
    intervals = poly.intervals(eps=eps)
    (a, b), _ = intervals[-1]
    a, b = sp.Rational(a), sp.Rational(b)
    if a == b:  # an exact rational root: widen inside the gap to the next root
        gap = eps if len(intervals) == 1 else min(eps, (a - sp.Rational(intervals[-2][0][1])) / 2)
        a, b = a - gap, b + gap
    return sp.CRootOf(poly, poly.count_roots() - 1), a, b
