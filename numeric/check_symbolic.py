"""The checks SymPy can settle for every state and every size.

**Generic (any n, m, any weight of the given structure).** The identities of Eq. 5–6 use
nothing of J and W⁻¹ but their shapes, Aᵀ = A for A = W⁻¹, and that M = J A Jᵀ is invertible.
So they are proved with non-commutative symbols J, Jᵀ, A, K (K = M⁻¹) and, where W exists, W
with A W = W A = I: expand the residual into words and rewrite with

.. math:: J A J^T K \\to I,\\qquad K J A J^T \\to I,\\qquad A W \\to I,\\qquad W A \\to I

until nothing changes. A residual that reduces to 0 holds for every matrix of those shapes
(every state of every robot, every size). For the selection weight A = I_t B I_tᵀ with B = H_t⁻¹
and I_vᵀ I_t = 0, which adds the rewriting I_v^T I_t → 0 and, for Eq. 20 (dynamic consistency), the definition
I_t B I_tᵀ → A. rank N = n − m follows from N N = N (so rank N = tr N) and the cyclic trace
tr(A Jᵀ K J) = tr(J A Jᵀ K) = tr I_m = m.

**Concrete (the robot's own closed forms).** Ḣ − 2C skew-symmetric: the SymPy entries of
(Ḣ − 2C) + (Ḣ − 2C)ᵀ are the zero polynomial in their sines, cosines and symbols, i.e. expand
to 0 (they cancel without any trigonometric identity, because C is built from the Christoffel
symbols of the same ∂H/∂q); ``expand`` itself decides where the polynomial ring cannot.

Claims expected to *fail* are not proved symbolically (a failure needs one witness, which the
exact checks give).
"""

from __future__ import annotations

import functools
import time
from typing import Any

import sympy as sp

from .check_result import CheckResult, expectation

__all__ = ["SYMPY_SPATIAL_JOINTS", "generic_results", "symbolic_checks", "nc_reduce"]

#: Spatial robots up to this many joints get the concrete Ḣ − 2C check from SymPy's closed forms.
SYMPY_SPATIAL_JOINTS = 3

_J, _Jt, _A, _K, _W = sp.symbols("J Jt A K W", commutative=False)
_It, _Itt, _Ivt, _B = sp.symbols("I_t I_tT I_vT B", commutative=False)
_ONE = sp.Integer(1)
# Transposes of the symbols: J ↔ Jᵀ; A, K, W, B symmetric; I_t ↔ I_tᵀ.
_TRANSPOSE = {_J: _Jt, _Jt: _J, _A: _A, _K: _K, _W: _W, _B: _B, _It: _Itt, _Itt: _It}


def nc_transpose(e: sp.Expr) -> sp.Expr:
    """The transpose of an expanded non-commutative polynomial in the symbols above."""
    e = sp.expand(e)
    terms = e.args if e.is_Add else (e,)
    out = sp.Integer(0)
    for term in terms:
        coeff, factors = term.args_cnc()
        word: list[sp.Expr] = []
        for f in reversed(factors):
            base, exp = (f.base, f.exp) if f.is_Pow else (f, 1)
            word.extend([_TRANSPOSE[base]] * int(exp))
        out += sp.Mul(*coeff) * sp.Mul(*word)
    return out


def nc_reduce(e: sp.Expr, rules: list[tuple[sp.Expr, sp.Expr]], max_rounds: int = 50) -> sp.Expr:
    """Expand and rewrite with ``rules`` (word -> replacement) until a fixed point."""
    e = sp.expand(e)
    for _ in range(max_rounds):
        new = sp.expand(e.subs(rules))
        if new == e:
            return e
        e = new
    return e


def _structures() -> dict[str, dict[str, Any]]:
    inverse = [(_J * _A * _Jt * _K, _ONE), (_K * _J * _A * _Jt, _ONE)]
    with_W = inverse + [(_A * _W, _ONE), (_W * _A, _ONE)]
    selection = inverse + [(_Ivt * _It, sp.Integer(0)), (_It * _B * _Itt, _A)]
    return {
        # W = I: A is the identity, so the rewriting needs only M's inverse with A -> 1.
        "identity": {"A": _ONE, "rules": [(_J * _Jt * _K, _ONE), (_K * _J * _Jt, _ONE)], "W": _ONE},
        # Any symmetric invertible W (covers H and the scaled weight, both symmetric).
        "inertia": {"A": _A, "rules": with_W, "W": _W},
        "scaled": {"A": _A, "rules": with_W, "W": _W},
        # Eq. 21: A = I_t B I_tᵀ, no W.
        "selection": {"A": _It * _B * _Itt, "rules": selection, "W": None},
    }


def _claims(label: str, st: dict[str, Any]) -> dict[str, sp.Expr]:
    A, rules, W = st["A"], st["rules"], st["W"]
    Jp = A * _Jt * _K
    N = _ONE - Jp * _J
    Nt = nc_transpose(N)
    red = functools.partial(nc_reduce, rules=rules)
    claims = {
        "jjpinv_identity": red(_J * Jp) - _ONE,
        "jn_zero": red(_J * N),
        "nn_idempotent": red(N * N - N),
        "njpinv_zero": red(N * Jp),
        "ntw_eq_wn": red(Nt * W - W * N) if W is not None else red(A * Nt - N * A),
        # tr N = n − tr(A Jᵀ K J) and tr(A Jᵀ K J) = tr(J A Jᵀ K) (cyclic), which must reduce to tr I_m.
        "rank_null_space": red(_J * A * _Jt * _K) - _ONE,
    }
    if label == "selection":
        # Eq. 20 (dynamic consistency) with N_t = N I_t, H_t⁻¹ = B, J_tᵀ = I_tᵀ Jᵀ; and zero platform rows I_vᵀ J#.
        claims["dynamic_consistency"] = red(N * _It * _B * _Itt * _Jt)
        claims["subsystem_separation"] = red(_Ivt * Jp)
    if label == "inertia":
        claims["torque_dynamic_consistency"] = red(_J * A * Nt)
    return claims


@functools.lru_cache(maxsize=1)
def generic_results() -> dict[tuple[str, str], sp.Expr]:
    """(check, weight) -> the fully rewritten residual (0 where the claim is proved)."""
    out: dict[tuple[str, str], sp.Expr] = {}
    for label, st in _structures().items():
        for name, residual in _claims(label, st).items():
            out[(name, label)] = sp.expand(residual)
    return out


def _zero_as_polynomials(entries: list[sp.Expr]) -> bool:
    """Every entry is the zero polynomial in its sines, cosines and symbols (rational coefficients).

    Each entry is built from its expression tree in SymPy's sparse polynomial ring, a fraction of
    ``expand``'s time on a robot's closed forms. True proves the entries zero; False decides
    nothing (a Float, or an entry that is not such a polynomial or not the zero one).
    """
    from sympy.polys.polyerrors import CoercionFailed
    from sympy.polys.rings import PolyRing

    if any(e.has(sp.Float) for e in entries):
        return False
    atoms = set().union(*(e.atoms(sp.sin, sp.cos) for e in entries))
    symbols = set().union(*(e.free_symbols for e in entries))
    try:
        R = PolyRing([*sorted(atoms, key=sp.default_sort_key), *sorted(symbols, key=sp.default_sort_key)], sp.QQ)
        return all(not R.from_expr(e) for e in entries)
    except (ValueError, CoercionFailed):
        return False


def _skew_concrete(spec: Any) -> tuple[bool, int]:
    from symbolic.model import derive

    sm = derive(spec, "sympy")
    K = sm.Hdot - 2 * sm.C
    S = K + K.T
    n = S.shape[0]
    upper = [S[i, j] for i in range(n) for j in range(i, n)]
    return _zero_as_polynomials(upper) or all(sp.expand(e) == 0 for e in upper), len(upper)


def symbolic_checks(model: Any, weights: dict[str, Any]) -> list[CheckResult]:
    """The generic proofs for the weights present, and the concrete Ḣ − 2C check of the robot.

    ``samples`` is 0 for a symbolic check: it covers all states.
    """
    nt, m = model.nt, model.m
    out: list[CheckResult] = []
    t0 = time.perf_counter()
    # A spatial robot's closed forms are SymPy's only up to a few joints (minutes beyond); its
    # generated code comes from the recursions, whose C = ½(Ḣ + A − Aᵀ) is checked in floats.
    if model.spec.kind != "spatial" or model.n <= SYMPY_SPATIAL_JOINTS:
        ok, entries = _skew_concrete(model.spec)
        out.append(CheckResult("skew_hdot_2c", "none", "symbolic", "holds", 0.0 if ok else float("nan"), 0.0, 0, ok,
                               note=f"the robot's own closed forms: {entries} entries of (Ḣ−2C)+(Ḣ−2C)ᵀ expand to 0 "
                                    f"({time.perf_counter() - t0:.2f} s)"))
    results = generic_results()
    for label in weights:
        if label == "selection" and nt < m:
            continue  # J W⁻¹ Jᵀ is never invertible: the generic proofs' premise fails
        for (name, w), residual in results.items():
            if w != label:
                continue
            expect = expectation(name, label, nt, m)
            proved = residual == 0
            out.append(CheckResult(
                name, label, "symbolic", expect, 0.0 if proved else float("nan"), 0.0, 0,
                passed=proved and expect == "holds",
                note="generic: any J, any n ≥ m, W⁻¹ of this weight's structure; non-commutative rewriting"
                     if proved else f"did not reduce to 0: {residual}",
            ))
    return out
