"""A robot's closed forms as polynomials in sines and cosines: zero tests and the chain rule.

Every entry of H, C, g, J, J̇, Ḣ and T of a planar robot is a polynomial, with rational
coefficients, in sin a and cos a of integer combinations a of the joint angles, the platform
position and the joint speeds. In the ring QQ[sin a…, cos a…, q…, q̇…] whose generators are all
independent:

* a zero polynomial is a zero function (substitute any q, q̇); a nonzero one may still vanish by
  sin² + cos² = 1, so a nonzero result is no disproof and callers fall back to
  :func:`proofs.core.check_zero`'s full test;
* ∂/∂q_k and d/dt are derivations of the ring by the chain rule, ∂ sin a = cos a ∂a and
  ∂ cos a = −sin a ∂a, a being linear in q.

Converting an entry builds it from its expression tree in SymPy's sparse polynomial ring, which
takes a fraction of ``expand``'s time on these entries, and differentiating in the ring avoids
SymPy's ``diff`` on the nested, unexpanded closed forms (1.4 s for the paper robot's Ḣ check).
"""

from __future__ import annotations

from typing import Any, Iterable, Sequence

import sympy as sp
from sympy.polys.polyerrors import CoercionFailed
from sympy.polys.rings import PolyRing

__all__ = ["TrigPolynomials", "NotPolynomial"]


class NotPolynomial(ValueError):
    """An expression that is not a polynomial in the ring's generators."""


def _canonical(arg: sp.Expr) -> sp.Expr:
    """The argument b = ±a for which sin b is an atom (SymPy writes sin(−b) as −sin b)."""
    return arg if isinstance(sp.sin(arg), sp.sin) else -arg


class TrigPolynomials:
    """The ring of some expressions: sin b and cos b of each angle combination b in them, and symbols.

    Args:
        exprs: the expressions (or matrices) whose atoms the ring must hold.
        symbols: symbols to include even if absent (e.g. every q and q̇ of the model).
    """

    def __init__(self, exprs: Iterable[Any], symbols: Sequence[sp.Symbol] = ()) -> None:
        args: set[sp.Expr] = set()
        free: set[sp.Symbol] = set(symbols)
        for e in exprs:
            for atom in sp.sympify(e).atoms(sp.sin, sp.cos):
                args.add(_canonical(atom.args[0]))
            free |= sp.sympify(e).free_symbols
        self.angles = sorted(args, key=sp.default_sort_key)
        trig: list[sp.Expr] = []
        for b in self.angles:
            trig += [sp.sin(b), sp.cos(b)]
        self.symbols = sorted(free, key=sp.default_sort_key)
        self.ring = PolyRing([*trig, *self.symbols], sp.QQ)
        gens = dict(zip([*trig, *self.symbols], self.ring.gens))
        self._sin = {b: gens[sp.sin(b)] for b in self.angles}
        self._cos = {b: gens[sp.cos(b)] for b in self.angles}
        self._symbol = {s: gens[s] for s in self.symbols}

    def poly(self, expr: Any) -> Any:
        """The expression as a ring element.

        Raises:
            NotPolynomial: it is not a polynomial in the generators (a Float, a quotient, an atom
                that is not in the ring).
        """
        e = sp.sympify(expr)
        if e.has(sp.Float):
            raise NotPolynomial(f"floating point in an exact expression: {e}")
        try:
            return self.ring.from_expr(e)
        except (ValueError, CoercionFailed) as exc:
            raise NotPolynomial(str(exc)) from None

    def partial(self, p: Any, x: sp.Symbol) -> Any:
        """∂p/∂x for a symbol x of the ring (an angle or any other), by the chain rule."""
        out = p.diff(self._symbol[x]) if x in self._symbol else self.ring.zero
        for b in self.angles:
            k = b.diff(x)
            if k == 0:
                continue
            if not k.is_Rational:
                raise NotPolynomial(f"the angle {b} is not linear in {x}")
            s, c = self._sin[b], self._cos[b]
            out += (p.diff(s) * c - p.diff(c) * s) * self.ring.domain.convert(k)
        return out

    def time_derivative(self, p: Any, q: Sequence[sp.Symbol], dq: Sequence[sp.Symbol]) -> Any:
        """dp/dt = Σ_k ∂p/∂q_k q̇_k for p a function of q alone (q̇ does not appear in it)."""
        if any(x in self._symbol and p.degree(self._symbol[x]) > 0 for x in dq):
            raise NotPolynomial("the time derivative of an expression in q̇ needs q̈")
        out = self.ring.zero
        for qk, dqk in zip(q, dq):
            if dqk not in self._symbol:
                raise NotPolynomial(f"the speed {dqk} is not a generator of the ring")
            out += self.partial(p, qk) * self._symbol[dqk]
        return out

    def expr(self, p: Any) -> sp.Expr:
        """A ring element back as a SymPy expression (expanded)."""
        return p.as_expr()
