"""Generic symbolic matrices: every entry an independent symbol, decided zero exactly and fast.

An identity that comes out zero for generic matrices holds for all matrices of that size (where
the denominators do not vanish). The matrices are kept as a polynomial numerator matrix over a
denominator that is a product of named polynomial factors (:class:`RatMatrix`), multiplied in
SymPy's sparse polynomial rings over ZZ. Deciding zero is "is every numerator polynomial zero":
no ``simplify`` and no ``cancel``, which take minutes on the 4 × 4 identities of Eq. 5–6.
"""

from __future__ import annotations

from typing import Any

import sympy as sp
from sympy.polys.matrices import DomainMatrix
from sympy.polys.matrices.sdm import SDM

__all__ = ["Generic", "RatMatrix", "exact_number"]


def exact_number(value: Any) -> Any:
    """A SymPy number kept exact: a Rational (or int) as it is, anything else through ``nsimplify``.

    ``nsimplify`` runs PSLQ at 15 digits even on a Rational and may round it to a nearby simpler
    fraction (1/3 + 10⁻⁴⁰ becomes 1/3, 10⁻⁴⁰ becomes 0); a value that is already exact must not be
    touched, and skipping the search is also what keeps the proofs' residual reports fast.
    """
    v = sp.sympify(value)
    return v if v.is_Rational else sp.nsimplify(v)


# ---------------------------------------------------------------------------------------------
# Products of polynomial matrices with packed monomials
#
# SymPy multiplies two polynomials term by term, building each product's exponent tuple in
# Python (18 exponents for the generic 2 × 4 J and symmetric 4 × 4 W⁻¹ of Eq. 5–6), and a
# matrix product adds its n products one new polynomial at a time. Here each monomial is one
# integer, its exponents in bytes (exponent i in byte i), so the product of two monomials is the
# sum of their integers -- exact while no exponent of the result reaches 256, which is checked
# first (else SymPy's own product is used) -- and each entry of a matrix product is accumulated
# in one dictionary. Same integers, same polynomials, as SymPy's product (a test compares them).

_BYTE = 256


def _packed(p: Any) -> tuple[dict[int, Any], int]:
    """A polynomial as {monomial integer: coefficient}, and its largest single exponent."""
    top = 0
    for m in p:
        if m and max(m) > top:
            top = max(m)
    return {int.from_bytes(bytes(m), "little"): c for m, c in p.items()}, top


def _unpacked(ring: Any, d: dict[int, Any]) -> Any:
    k = ring.ngens
    return ring.dtype({tuple(m.to_bytes(k, "little")): c for m, c in d.items() if c})


def _accumulate(acc: dict[int, Any], a: dict[int, Any], b: dict[int, Any]) -> None:
    """acc += a · b, polynomials in packed form."""
    get = acc.get
    bi = list(b.items())
    for m1, c1 in a.items():
        for m2, c2 in bi:
            m = m1 + m2
            acc[m] = get(m, 0) + c1 * c2


def _as_domain_matrix(rows: dict[int, dict[int, Any]], shape: tuple[int, int], like: DomainMatrix) -> DomainMatrix:
    out = DomainMatrix.from_rep(SDM({i: r for i, r in rows.items() if r}, shape, like.domain))
    return out if like.rep.fmt == "sparse" else out.to_dense()


def matmul(a: DomainMatrix, b: DomainMatrix) -> DomainMatrix:
    """a · b for DomainMatrices over one polynomial ring ZZ[x…] (SymPy's product, faster)."""
    ring = a.domain.ring
    A, B = a.to_sdm(), b.to_sdm()
    pa = {i: {k: _packed(p) for k, p in row.items()} for i, row in A.items()}
    pb = {k: {j: _packed(p) for j, p in row.items()} for k, row in B.items()}
    top_a = max((t for row in pa.values() for _, t in row.values()), default=0)
    top_b = max((t for row in pb.values() for _, t in row.values()), default=0)
    if top_a + top_b >= _BYTE or a.domain != b.domain or a.shape[1] != b.shape[0]:
        return a * b
    rows: dict[int, dict[int, Any]] = {}
    for i, row in pa.items():
        acc: dict[int, dict[int, Any]] = {}
        for k, (p, _) in row.items():
            for j, (q, _) in pb.get(k, {}).items():
                _accumulate(acc.setdefault(j, {}), p, q)
        rows[i] = {j: e for j, d in acc.items() if (e := _unpacked(ring, d))}
    return _as_domain_matrix(rows, (a.shape[0], b.shape[1]), a)


def scale(a: DomainMatrix, c: Any) -> DomainMatrix:
    """c · a for a polynomial c of a's ring (SymPy's scalar product, faster)."""
    ring = a.domain.ring
    if c == ring.one:
        return a
    pc, top_c = _packed(c)
    A = a.to_sdm()
    pa = {i: {j: _packed(p) for j, p in row.items()} for i, row in A.items()}
    top_a = max((t for row in pa.values() for _, t in row.values()), default=0)
    if top_a + top_c >= _BYTE:
        return a * c
    rows: dict[int, dict[int, Any]] = {}
    for i, row in pa.items():
        out: dict[int, Any] = {}
        for j, (p, _) in row.items():
            acc: dict[int, Any] = {}
            _accumulate(acc, p, pc)
            if e := _unpacked(ring, acc):
                out[j] = e
        rows[i] = out
    return _as_domain_matrix(rows, a.shape, a)


class _Den:
    """A denominator as a product of polynomial factors with exponents.

    Sums go over the least common multiple of the two factor lists, with no polynomial gcd: the
    denominators met here are products of a few determinants (det(J W⁻¹ Jᵀ), det H_t, ...), and
    multiplying every numerator by the full product of both denominators, as plain
    cross-multiplication does, is what makes nested projector expressions slow.
    """

    __slots__ = ("factors",)

    def __init__(self, factors: tuple[tuple[Any, int], ...] = ()) -> None:
        self.factors = tuple((f, e) for f, e in factors if e and f != 1)

    def _merge(self, other: "_Den", how: Any) -> "_Den":
        out = list(self.factors)
        for f, e in other.factors:
            for i, (g, k) in enumerate(out):
                if g == f:
                    out[i] = (g, how(k, e))
                    break
            else:
                out.append((f, e))
        return _Den(tuple(out))

    def __mul__(self, other: "_Den") -> "_Den":
        return self._merge(other, lambda a, b: a + b)

    def lcm(self, other: "_Den") -> "_Den":
        return self._merge(other, max)

    def over(self, other: "_Den", one: Any) -> Any:
        """self / other as one polynomial, for other dividing self factor by factor."""
        out = one
        for f, e in self.factors:
            k = next((k for g, k in other.factors if g == f), 0)
            out = out * f ** (e - k)
        return out

    def value(self, one: Any) -> Any:
        return self.over(_Den(), one)

    def __eq__(self, other: object) -> bool:
        return isinstance(other, _Den) and self.factors == other.factors


class RatMatrix:
    """A matrix of rational functions: a polynomial numerator matrix over a factored denominator.

    It offers what :mod:`symbolic.weights` needs (``.T``, ``*``, ``+``, ``-``, slicing, ``inv()``,
    ``eye(n)``), so the weights and projectors proved here are the project's own functions.
    """

    _op_priority = 20.0  # so that SymPy matrices defer to our reflected operators

    def __init__(self, num: DomainMatrix, den: Any = None) -> None:
        self.num = num
        if den is None:
            den = _Den()
        elif not isinstance(den, _Den):
            den = _Den(((den, 1),))
        self._den = den

    # -- construction ---------------------------------------------------------------------------
    @classmethod
    def from_sympy(cls, M: Any, domain: Any) -> "RatMatrix":
        """Entries polynomial in the ring's generators; rational coefficients go into the denominator."""
        M = sp.Matrix(M)
        L = sp.ilcm(1, 1, *[sp.Poly(e, *domain.symbols).clear_denoms()[0] for e in M if e != 0])
        num = DomainMatrix.from_Matrix((M * L).applyfunc(sp.expand)).convert_to(domain)
        return cls(num, domain.from_sympy(sp.Integer(L)))

    def _coerce(self, other: Any) -> "RatMatrix":
        if isinstance(other, RatMatrix):
            return other
        if isinstance(other, sp.MatrixBase):
            return RatMatrix.from_sympy(other, self.domain)
        raise TypeError(f"cannot combine RatMatrix with {type(other).__name__}")

    def eye(self, n: int) -> "RatMatrix":
        return RatMatrix(DomainMatrix.eye(n, self.domain))

    def zeros(self, rows: int, cols: int) -> "RatMatrix":
        return RatMatrix(DomainMatrix.zeros((rows, cols), self.domain))

    # -- shape ------------------------------------------------------------------------------------
    @property
    def domain(self) -> Any:
        return self.num.domain

    @property
    def den(self) -> Any:
        """The denominator as one polynomial."""
        return self._den.value(self.domain.one)

    @property
    def shape(self) -> tuple[int, int]:
        return self.num.shape

    @property
    def T(self) -> "RatMatrix":
        return RatMatrix(self.num.transpose(), self._den)

    def __getitem__(self, key: Any) -> "RatMatrix":
        rows, cols = key
        return RatMatrix(self.num[rows, cols], self._den)

    @staticmethod
    def hstack(*ms: "RatMatrix") -> "RatMatrix":
        return RatMatrix._stack(ms, DomainMatrix.hstack)

    @staticmethod
    def vstack(*ms: "RatMatrix") -> "RatMatrix":
        return RatMatrix._stack(ms, DomainMatrix.vstack)

    @staticmethod
    def _stack(ms: Any, how: Any) -> "RatMatrix":
        den = _Den()
        for m in ms:
            den = den.lcm(m._den)
        one = ms[0].domain.one
        return RatMatrix(how(*[scale(m.num, den.over(m._den, one)) for m in ms]), den)

    # -- arithmetic ---------------------------------------------------------------------------------
    def _times_scalar(self, c: Any) -> "RatMatrix":
        p, q = sp.fraction(exact_number(c))
        return RatMatrix(scale(self.num, self.domain.from_sympy(p)), self._den * _Den(((self.domain.from_sympy(q), 1),)))

    def __mul__(self, other: Any) -> "RatMatrix":
        if isinstance(other, (RatMatrix, sp.MatrixBase)):
            o = self._coerce(other)
            return RatMatrix(matmul(self.num, o.num), self._den * o._den)
        return self._times_scalar(other)

    def __rmul__(self, other: Any) -> "RatMatrix":
        if isinstance(other, sp.MatrixBase):
            return self._coerce(other) * self
        return self._times_scalar(other)

    def __add__(self, other: Any) -> "RatMatrix":
        o = self._coerce(other)
        if self._den == o._den:
            return RatMatrix(self.num + o.num, self._den)
        den = self._den.lcm(o._den)
        one = self.domain.one
        c1, c2 = den.over(self._den, one), den.over(o._den, one)
        a = scale(self.num, c1)
        b = scale(o.num, c2)
        return RatMatrix(a + b, den)

    __radd__ = __add__

    def __neg__(self) -> "RatMatrix":
        return RatMatrix(-self.num, self._den)

    def __sub__(self, other: Any) -> "RatMatrix":
        return self + (-self._coerce(other))

    def __rsub__(self, other: Any) -> "RatMatrix":
        return self._coerce(other) + (-self)

    def inv(self) -> "RatMatrix":
        """(P/d)⁻¹ = d adj(P) / det(P)."""
        adj, det = self.num.adj_det()
        if det == self.domain.zero:
            raise ZeroDivisionError("singular generic matrix")
        return RatMatrix(scale(adj, self.den), det)

    def adjugate(self) -> "RatMatrix":
        """adj(P/d) = adj(P) / d^(n−1)."""
        adj, _ = self.num.adj_det()
        n = self.shape[0]
        return RatMatrix(adj, _Den(tuple((f, e * (n - 1)) for f, e in self._den.factors)))

    def times(self, s: "RatMatrix") -> "RatMatrix":
        """Multiply by a 1 × 1 RatMatrix as by a scalar."""
        return RatMatrix(scale(self.num, s.num[0, 0].element), self._den * s._den)

    def det(self) -> "RatMatrix":
        """The determinant as a 1 × 1 RatMatrix."""
        n = self.shape[0]
        return RatMatrix(DomainMatrix([[self.num.det()]], (1, 1), self.domain), self.den**n)

    def diff(self, x: Any) -> "RatMatrix":
        """∂/∂x of every entry, x a generator of the ring: (P' d − P d') / d²."""
        g = self.domain.from_sympy(x)
        d = self.den
        dnum = self.num.applyfunc(lambda e: e.diff(g), self.domain)
        return RatMatrix(scale(dnum, d) - scale(self.num, d.diff(g)), _Den(((d, 2),)))

    def subs(self, x: Any, value: Any) -> "RatMatrix":
        """Substitute a number for the generator x in every entry (the ring is kept)."""
        g = self.domain.from_sympy(x)
        v = sp.sympify(value)
        num = self.num.applyfunc(lambda e: e.subs(g, v), self.domain)
        return RatMatrix(num, self.den.subs(g, v))

    # -- decisions ------------------------------------------------------------------------------------
    def is_zero(self) -> bool:
        """Exactly zero: every numerator polynomial is the zero polynomial."""
        return bool(self.num.is_zero_matrix)

    def to_sympy(self) -> sp.Matrix:
        return self.num.to_Matrix() / self.domain.to_sympy(self.den)

    def __repr__(self) -> str:
        return f"RatMatrix{self.shape} over {self.domain}"


class Generic:
    """Generic matrices with independent symbol entries, all in one polynomial ring.

    Example::

        g = Generic(J=(2, 4), A="sym4")      # a 2 × 4 matrix and a 4 × 4 symmetric one
        J, A = g["J"], g["A"]

    A shape is ``(rows, cols)``, ``"symN"`` for a symmetric N × N matrix, or ``()`` for a scalar
    symbol (returned as a sympy Symbol, usable as a ring generator in :meth:`RatMatrix.diff`).
    """

    def __init__(self, **shapes: Any) -> None:
        mats: dict[str, sp.Matrix] = {}
        self.scalars: dict[str, sp.Symbol] = {}
        for name, shape in shapes.items():
            if shape == ():
                self.scalars[name] = sp.Symbol(name, real=True)
            elif isinstance(shape, str) and shape.startswith("sym"):
                n = int(shape[3:])
                mats[name] = sp.Matrix(n, n, lambda i, j: sp.Symbol(f"{name}_{min(i, j)}{max(i, j)}", real=True))
            else:
                r, c = shape
                mats[name] = sp.Matrix(r, c, lambda i, j: sp.Symbol(f"{name}_{i}{j}", real=True))
        gens: list[sp.Symbol] = list(self.scalars.values())
        for M in mats.values():
            gens.extend(s for s in M if s not in gens)
        self.domain = sp.ZZ[tuple(gens)]
        self.mats = {k: RatMatrix.from_sympy(M, self.domain) for k, M in mats.items()}

    def __getitem__(self, name: str) -> Any:
        return self.scalars[name] if name in self.scalars else self.mats[name]

    def eye(self, n: int) -> RatMatrix:
        return RatMatrix(DomainMatrix.eye(n, self.domain))

    def zeros(self, rows: int, cols: int) -> RatMatrix:
        return RatMatrix(DomainMatrix.zeros((rows, cols), self.domain))

    def const(self, M: Any) -> RatMatrix:
        """A constant (or symbol-valued) SymPy matrix as a RatMatrix of this ring."""
        return RatMatrix.from_sympy(sp.Matrix(M), self.domain)


