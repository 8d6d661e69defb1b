"""The spatial chain of a reduced description, written once for any backend.

Step frames F_k = F_{k−1} · X_k · M_k(q_k) (see :mod:`.reduce`): rotations and translations as
3x3 and 3-vectors of backend scalars, with structural zeros and ones kept out of the graph,
so that a joint about z costs one sine and one cosine and the products stay short.

Rotation entries of the fixed transforms within :data:`SNAP` of −1, 0 or 1 are taken as exactly
that: URDF's ``rpy="-1.5707963267948966 0 0"`` has cos = 6.1e-17, a round-off of the file's π/2,
and keeping it would add a term to every product downstream for a change of 1e-16 m.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Sequence

from ..backend import Backend
from ..description.tree import rotation_from_quat
from .reduce import Reduced

__all__ = ["SNAP", "SpatialChain", "spatial_chain"]

SNAP = 1e-15

Vec = list[Any]
Mat = list[list[Any]]


@dataclass(frozen=True)
class SpatialChain:
    """Each step's frame in the world (R, p), each joint's world axis, and the tool's frame."""

    R: tuple[Mat, ...]
    p: tuple[Vec, ...]
    axes: tuple[Vec, ...]  # world axis of each step's joint
    tool_R: Mat
    tool_p: Vec


def _snap(x: float) -> float:
    for v in (-1.0, 0.0, 1.0):
        if abs(x - v) <= SNAP:
            return v
    return float(x)


def _mul(b: Backend, a: Any, c: Any) -> Any:
    if b.is_zero(a) or b.is_zero(c):
        return b.const(0.0)
    if b.is_one(a):
        return c
    if b.is_one(c):
        return a
    return a * c


def _sum(b: Backend, terms: Sequence[Any]) -> Any:
    live = [t for t in terms if not b.is_zero(t)]
    if not live:
        return b.const(0.0)
    total = live[0]
    for t in live[1:]:
        total = total + t
    return total


def matmul(b: Backend, A: Mat, B: Mat) -> Mat:
    """A B of nested lists, skipping structural zeros and ones."""
    return [[_sum(b, [_mul(b, A[i][k], B[k][j]) for k in range(len(B))]) for j in range(len(B[0]))] for i in range(len(A))]


def matvec(b: Backend, A: Mat, v: Vec) -> Vec:
    """A v, skipping structural zeros and ones."""
    return [_sum(b, [_mul(b, A[i][k], v[k]) for k in range(len(v))]) for i in range(len(A))]


def _const_frame(b: Backend, quat: Sequence[float], pos: Sequence[float]) -> tuple[Mat, Vec]:
    """A fixed transform's rotation and translation as backend constants.

    A backend with a ``rotation(quat)`` method (the exact one of :mod:`numeric.exact_spatial`)
    makes the rotation itself, so that it can be exactly orthogonal.
    """
    own = getattr(b, "rotation", None)
    if own is not None:
        return own(quat), [b.const(v) for v in pos]
    R = rotation_from_quat(quat)
    return [[b.const(_snap(R[i, j])) for j in range(3)] for i in range(3)], [b.const(_snap(v)) for v in pos]


def _axis(b: Backend, axis: Sequence[float]) -> tuple[list[Any], Any]:
    """A joint axis's components and a function making backend constants of numbers built from them.

    A backend with a ``unit_axis(axis)`` method returns exactly unit constants itself.
    """
    own = getattr(b, "unit_axis", None)
    if own is not None:
        return list(own(axis)), lambda v: v
    return [_snap(v) for v in axis], lambda v: b.const(_snap(v))


def _joint_motion(b: Backend, axis: Sequence[float], pos: Sequence[float], ref: float, kind: str, qk: Any) -> tuple[Mat, Vec]:
    """M(q) = Tr(p) Rot(a, q − ref) Tr(−p) (revolute) or Tr(a (q − ref)) (prismatic)."""
    a, lift = _axis(b, axis)
    d = qk if ref == 0 else qk - b.const(ref)
    one, zero = b.const(1.0), b.const(0.0)
    if kind == "prismatic":
        eye = [[one if i == j else zero for j in range(3)] for i in range(3)]
        return eye, [_mul(b, lift(a[i]), d) for i in range(3)]
    c, s = b.cos(d), b.sin(d)
    K = [[0.0, -a[2], a[1]], [a[2], 0.0, -a[0]], [-a[1], a[0], 0.0]]
    # R = a aᵀ + (I − a aᵀ) cos + K sin, entry by entry, structural zeros left out.
    R: Mat = []
    for i in range(3):
        row = []
        for j in range(3):
            aa = a[i] * a[j]
            terms = [lift(aa), _mul(b, lift((1 if i == j else 0) - aa), c), _mul(b, lift(K[i][j]), s)]
            row.append(_sum(b, terms))
        R.append(row)
    p = [b.const(_snap(v)) for v in pos]
    if all(b.is_zero(v) for v in p):
        return R, [zero, zero, zero]
    Rp = matvec(b, R, p)
    return R, [_sum(b, [p[i], -Rp[i]]) for i in range(3)]


def spatial_chain(reduced: Reduced, q: Sequence[Any], b: Backend) -> SpatialChain:
    """Evaluate the chain of ``reduced`` at joint positions ``q`` (in q order) with backend ``b``."""
    one, zero = b.const(1.0), b.const(0.0)
    R: Mat = [[one if i == j else zero for j in range(3)] for i in range(3)]
    p: Vec = [zero, zero, zero]
    Rs, ps, axes = [], [], []
    for step, qi in zip(reduced.steps, reduced.q_index):
        RX, pX = _const_frame(b, step.X.quat, step.X.pos)
        p = [_sum(b, [p[i], v]) for i, v in enumerate(matvec(b, R, pX))]
        R = matmul(b, R, RX)
        j = step.joint
        RM, pM = _joint_motion(b, j.axis, j.pos, j.ref, j.type, q[qi])
        a, lift = _axis(b, j.axis)
        axes.append(matvec(b, R, [lift(v) for v in a]))
        p = [_sum(b, [p[i], v]) for i, v in enumerate(matvec(b, R, pM))]
        R = matmul(b, R, RM)
        Rs.append(R)
        ps.append(p)
    RT, pT = _const_frame(b, reduced.tool.quat, reduced.tool.pos)
    tool_p = [_sum(b, [p[i], v]) for i, v in enumerate(matvec(b, R, pT))]
    return SpatialChain(tuple(Rs), tuple(ps), tuple(axes), matmul(b, R, RT), tool_p)
