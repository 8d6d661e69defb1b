"""The two symbol systems the kinematic chain is evaluated with: SymPy and CasADi.

The chain and the Lagrangian are written once against this small interface, so the SymPy
model (closed forms for people, proofs) and the CasADi model (graphs for code generation)
cannot drift apart.
"""

from __future__ import annotations

from fractions import Fraction
from typing import Any, Protocol, Sequence

import casadi as ca
import sympy as sp

__all__ = ["Backend", "SympyBackend", "CasadiBackend", "backend", "exact_rational"]


def exact_rational(x: float, max_denominator: int = 10**9) -> Fraction:
    """The simplest fraction that is the same double as ``x``.

    Robot files hold decimals (9.81, 0.0046875, 0.05 * 0.25**2 / 12); reading them as the
    shortest fraction that rounds to the same float keeps SymPy's closed forms free of
    round-off terms such as ``2.7e-20*cos(q3)`` while evaluating to exactly the same doubles.
    """
    exact = Fraction(x)
    simple = exact.limit_denominator(max_denominator)
    return simple if float(simple) == x else exact


class Backend(Protocol):
    """What the chain needs from a symbol system."""

    name: str

    def symbols(self, names: Sequence[str]) -> list[Any]: ...
    def const(self, x: float) -> Any: ...
    def sin(self, e: Any) -> Any: ...
    def cos(self, e: Any) -> Any: ...
    def jacobian(self, exprs: Sequence[Any], variables: Sequence[Any]) -> list[list[Any]]: ...
    def is_zero(self, e: Any) -> bool: ...
    def is_one(self, e: Any) -> bool: ...
    def matrix(self, rows: Sequence[Sequence[Any]]) -> Any: ...
    def vector(self, items: Sequence[Any]) -> Any: ...


class SympyBackend:
    """Exact SymPy expressions with rational parameters."""

    name = "sympy"

    def symbols(self, names: Sequence[str]) -> list[Any]:
        return [sp.Symbol(name, real=True) for name in names]

    def const(self, x: float) -> Any:
        f = exact_rational(float(x))
        return sp.Rational(f.numerator, f.denominator)

    def sin(self, e: Any) -> Any:
        return sp.sin(e)

    def cos(self, e: Any) -> Any:
        return sp.cos(e)

    def jacobian(self, exprs: Sequence[Any], variables: Sequence[Any]) -> list[list[Any]]:
        return [[sp.diff(e, v) for v in variables] for e in exprs]

    def is_zero(self, e: Any) -> bool:
        return e == 0

    def is_one(self, e: Any) -> bool:
        return e == 1

    def matrix(self, rows: Sequence[Sequence[Any]]) -> Any:
        return sp.Matrix([list(r) for r in rows])

    def vector(self, items: Sequence[Any]) -> Any:
        return sp.Matrix(list(items))


class CasadiBackend:
    """CasADi SX scalar graphs with double parameters."""

    name = "casadi"

    def symbols(self, names: Sequence[str]) -> list[Any]:
        return [ca.SX.sym(name) for name in names]

    def const(self, x: float) -> Any:
        return ca.SX(float(x))

    def sin(self, e: Any) -> Any:
        return ca.sin(e)

    def cos(self, e: Any) -> Any:
        return ca.cos(e)

    def jacobian(self, exprs: Sequence[Any], variables: Sequence[Any]) -> list[list[Any]]:
        jac = ca.jacobian(ca.vertcat(*exprs), ca.vertcat(*variables))
        return [[jac[i, j] for j in range(len(variables))] for i in range(len(exprs))]

    def is_zero(self, e: Any) -> bool:
        # Wrapping an SX in a new SX costs ~0.1 ms; the spatial recursions ask ~15,000 times.
        return bool(e.is_zero() if isinstance(e, ca.SX) else ca.SX(e).is_zero())

    def is_one(self, e: Any) -> bool:
        return bool(e.is_one() if isinstance(e, ca.SX) else ca.SX(e).is_one())

    def matrix(self, rows: Sequence[Sequence[Any]]) -> Any:
        return ca.densify(ca.vertcat(*[ca.horzcat(*r) for r in rows]))

    def vector(self, items: Sequence[Any]) -> Any:
        return ca.densify(ca.vertcat(*items))


_BACKENDS: dict[str, Backend] = {"sympy": SympyBackend(), "casadi": CasadiBackend()}


def backend(name: str) -> Backend:
    """The backend called ``name`` (``"sympy"`` or ``"casadi"``)."""
    try:
        return _BACKENDS[name]
    except KeyError:
        raise ValueError(f"unknown symbolic backend {name!r}; known: {sorted(_BACKENDS)}") from None
