"""Exact rational evaluation of a spatial robot's model at rational configurations.

The spatial model's recursions (:mod:`symbolic.spatial.recursive`) need only sums, products,
and each joint's cos and sin, never a derivative, for H, C q̇, g, x, J and J̇ q̇. So they are
run here on :class:`fractions.Fraction` with an exact backend, and every identity that holds
leaves a residual of exactly zero. Three things make the chain exactly rational:

* **Joint angles** are given by half-angle tangents, d = 2 atan t (d = q − ref, the joint's
  motion from its reference): cos d = (1 − t²)/(1 + t²), sin d = 2t/(1 + t²).
* **Joint axes** are replaced by the nearest exactly unit rational vector found by inverse
  stereographic projection, (2u, 2v, 1 − u² − v²)/(1 + u² + v²) with u, v fractions of
  denominator :data:`DENOMINATOR`: within 1e-12 of the file's axis.
* **Fixed rotations** (joint origins, the tool frame) come from rational quaternions q (each
  component the nearest fraction of denominator :data:`DENOMINATOR`), R = R(q)/|q|², an
  exactly orthogonal matrix within 1e-12 of the file's rotation.

So the exact model is that of a robot within 1e-12 (rad, and m × 1e-12) of the description:
an exact identity check of it is a check of the formulas, not of the file's last digits.
Lengths, masses and inertias are the file's decimals read as the fractions they denote
(:func:`symbolic.backend.exact_rational`).
"""

from __future__ import annotations

import math
from fractions import Fraction
from typing import Any, Sequence

from symbolic.backend import exact_rational

__all__ = ["DENOMINATOR", "ExactAngle", "ExactBackend", "SpatialExactModel", "rational_quaternion", "rational_unit_vector"]

#: The denominator the rational axes' and quaternions' parameters are rounded to: 2⁻⁴¹ ≈ 4.5e-13
#: is the largest rounding error, so the axes and rotations are within 1e-12 of the file's.
DENOMINATOR = 2**40
_ZERO, _ONE = Fraction(0), Fraction(1)


class ExactAngle:
    """A revolute joint's value, ref + d with tan(d/2) = t: its motion d has exact cos and sin."""

    def __init__(self, t: Fraction, ref: float) -> None:
        d = 1 + t * t
        self.cos, self.sin = (1 - t * t) / d, 2 * t / d
        self.ref = ref

    def __sub__(self, other: Any) -> "ExactAngle":
        # The chain asks for cos and sin of q − ref only: subtracting the joint's own ref
        # leaves the motion d, whose cos and sin are exact.
        if not (isinstance(other, Fraction) and float(other) == float(exact_rational(self.ref))):
            raise ValueError("an exact joint angle can only have its own ref subtracted")
        out = object.__new__(ExactAngle)
        out.cos, out.sin, out.ref = self.cos, self.sin, 0.0
        return out


def _near(x: float) -> Fraction:
    return Fraction(round(x * DENOMINATOR), DENOMINATOR)


def rational_unit_vector(a: Sequence[float]) -> tuple[Fraction, Fraction, Fraction]:
    """An exactly unit rational vector close to the unit vector ``a`` (inverse stereographic projection)."""
    x, y, z = (float(v) for v in a)
    norm = math.sqrt(x * x + y * y + z * z)
    x, y, z = x / norm, y / norm, z / norm
    flip = z < 0  # project from the pole opposite the vector, for accuracy
    if flip:
        z = -z
    u, v = _near(x / (1 + z)), _near(y / (1 + z))
    d = 1 + u * u + v * v
    out = (2 * u / d, 2 * v / d, (1 - u * u - v * v) / d)
    return (out[0], out[1], -out[2]) if flip else out


def rational_quaternion(quat: Sequence[float]) -> list[list[Fraction]]:
    """The exactly orthogonal rational rotation of a rational quaternion close to ``quat``."""
    w, x, y, z = (_near(float(v)) for v in quat)
    s = w * w + x * x + y * y + z * z
    return [
        [(w * w + x * x - y * y - z * z) / s, 2 * (x * y - w * z) / s, 2 * (x * z + w * y) / s],
        [2 * (x * y + w * z) / s, (w * w - x * x + y * y - z * z) / s, 2 * (y * z - w * x) / s],
        [2 * (x * z - w * y) / s, 2 * (y * z + w * x) / s, (w * w - x * x - y * y + z * z) / s],
    ]


class ExactBackend:
    """The backend of :mod:`symbolic.spatial` on fractions (see the module docstring)."""

    name = "exact"

    def const(self, x: float) -> Fraction:
        return exact_rational(float(x))

    def sin(self, e: Any) -> Fraction:
        return e.sin if isinstance(e, ExactAngle) else _fail("sin", e)

    def cos(self, e: Any) -> Fraction:
        return e.cos if isinstance(e, ExactAngle) else _fail("cos", e)

    def is_zero(self, e: Any) -> bool:
        return isinstance(e, Fraction) and e == 0

    def is_one(self, e: Any) -> bool:
        return isinstance(e, Fraction) and e == 1

    def rotation(self, quat: Sequence[float]) -> list[list[Fraction]]:
        return rational_quaternion(quat)

    def unit_axis(self, axis: Sequence[float]) -> tuple[Fraction, Fraction, Fraction]:
        return rational_unit_vector(axis)

    def jacobian(self, exprs: Sequence[Any], variables: Sequence[Any]) -> list[list[Any]]:
        raise NotImplementedError("the exact backend evaluates at a point; it has no derivatives")

    def symbols(self, names: Sequence[str]) -> list[Any]:
        raise NotImplementedError("the exact backend has values, not symbols")

    def matrix(self, rows: Sequence[Sequence[Any]]) -> Any:
        return tuple(tuple(r) for r in rows)

    def vector(self, items: Sequence[Any]) -> Any:
        return tuple(items)


def _fail(what: str, e: Any) -> Fraction:
    raise ValueError(f"{what} of {e!r}: only joint angles have exact {what}")


class SpatialExactModel:
    """H, J (and C q̇, g, x, J̇ q̇) of a spatial robot at rational states (see the module docstring)."""

    def __init__(self, spec: Any) -> None:
        self.spec = spec
        self.n, self.nv, self.m = spec.n, spec.nv, spec.m
        self._steps = {i: s for s, i in zip(spec.reduced.steps, spec.reduced.q_index)}
        self.backend = ExactBackend()

    def values(self, t: Sequence[Fraction]) -> list[Any]:
        """The joint values of a state: ExactAngle for revolute joints, t itself (m) for prismatic."""
        out: list[Any] = []
        for i in range(self.n):
            j = self._steps[i].joint
            out.append(ExactAngle(Fraction(t[i]), j.ref) if j.type == "revolute" else Fraction(t[i]) + exact_rational(j.ref))
        return out

    def float_state(self, t: Sequence[Fraction]) -> list[float]:
        """The state's joint values as floats (q = ref + 2 atan t for revolute joints), for reports."""
        out = []
        for i in range(self.n):
            j = self._steps[i].joint
            out.append(j.ref + 2.0 * math.atan(float(t[i])) if j.type == "revolute" else float(t[i]) + j.ref)
        return out

    def evaluate(self, t: Sequence[Fraction], dq: Sequence[Fraction], names: Sequence[str] = ("H", "J")) -> dict[str, Any]:
        """The listed matrices (of H, J, Cdq, g, x, Jdotdq) at tan(d_i/2) = t_i, q̇ = dq, as tuples of rows."""
        from symbolic.spatial.recursive import recursive_model

        if len(t) != self.n or len(dq) != self.n:
            raise ValueError(f"an exact state needs n={self.n} values of t and of dq, got {len(t)} and {len(dq)}")
        rm = recursive_model(self.spec, self.values(t), [Fraction(v) for v in dq], self.backend)  # type: ignore[arg-type]
        table = {"H": rm.H, "J": rm.J, "Cdq": [[v] for v in rm.Cdq], "g": [[v] for v in rm.g],
                 "x": [[v] for v in rm.x], "Jdotdq": [[v] for v in rm.Jdotdq]}
        return {name: tuple(tuple(Fraction(v) for v in row) for row in table[name]) for name in names}
