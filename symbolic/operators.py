"""H, x, J, J̇, C(q, q̇) v and Ḣ(q, q̇) p of a planar robot by sweeps along its chain.

:mod:`.lagrangian` writes the model as matrices, entry by entry, for people and for the model's
generated code. The generated law (:mod:`numeric.controller_codegen`) only ever applies C and Ḣ
to vectors, and needs H, J and J̇ once per step: this module computes the same quantities by
sweeps over the chain's segments (the platform's mount vector, then each link), and the whole
law takes 29 % fewer operations (the paper robot's combined law, scaled weight: 2,547 → 1,811).

The planar model's inertia is :math:`H = \\sum_b m_b J_{c,b}^T J_{c,b} + \\text{const}` (the
rotational and armature terms do not depend on q), and each COM Jacobian is the Jacobian of a
point, so its second derivatives are symmetric. With those two facts the Christoffel matrix of
:mod:`.lagrangian` collapses to

.. math::

    C(q, \\dot q) = \\sum_b m_b J_{c,b}^T \\dot J_{c,b},
    \\qquad
    \\dot H = \\sum_b m_b \\left(\\dot J_{c,b}^T J_{c,b} + J_{c,b}^T \\dot J_{c,b}\\right)

(expand Γ_ijk = ½(∂_k H_ij + ∂_j H_ik − ∂_i H_jk) and use ∂(J_c u)/∂q = J̇_c u), for *every* v,
not only v = q̇: Eq. 10's Ĉ q̇_c needs exactly the Christoffel factorisation. The sweeps:

* :math:`\\dot J_c u = -\\sum_s \\Omega_s(\\dot q)\\, \\Omega_s(u)\\, r_s` at each COM, the sum over
  the segments r_s up to it, each turning at its absolute angular speed Ω_s;
* :math:`\\sum_b J_{c,b}^T f_b` for forces at the COMs: the sums of f and, by suffix sums, the
  moments about the platform centre and each pivot; :math:`\\sum_b \\dot J_{c,b}^T g_b` the
  same with every lever arm replaced by its rate;
* H by composite bodies: arm joint j's subchain j … k as its mass M_j, first moment S_j and
  second moment Q_j about pivot j, shifted link by link from the tip.

Positions are relative to the platform centre, so the platform's (x, y) never enters a lever
arm. Written once for any backend; the tests hold every product to :mod:`.lagrangian`'s
matrices on random robots and states.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Sequence

from .backend import Backend
from .chain import chain
from .robot import RobotSpec

__all__ = ["ChainOperators", "chain_operators"]

Vec2 = tuple[Any, Any]
Matrix = list[list[Any]]


def _add(a: Vec2, b: Vec2) -> Vec2:
    return (a[0] + b[0], a[1] + b[1])


def _scale(s: Any, a: Vec2) -> Vec2:
    return (s * a[0], s * a[1])


def _cross(a: Vec2, b: Vec2) -> Any:
    return a[0] * b[1] - a[1] * b[0]


def _dot(a: Vec2, b: Vec2) -> Any:
    return a[0] * b[0] + a[1] * b[1]


def _turn(w: Any, r: Vec2) -> Vec2:
    """The velocity of r's tip turning at angular speed w: w r⊥."""
    return (-w * r[1], w * r[0])


@dataclass(frozen=True)
class _Link:
    """Link j's constants and its vectors at q (relative to the platform centre) and their rates at q̇."""

    mass: Any
    tail_mass: Any  # M_j: link j and every link beyond it
    own_moment: Any  # link j's and the tail's constant part of Q_j (see ChainOperators.inertia)
    armature: Any
    segment: Vec2  # pivot j to pivot j + 1
    com: Vec2  # pivot j to link j's centre of mass
    pivot: Vec2
    centre: Vec2  # link j's centre of mass
    omega: Any  # absolute angular speed
    pivot_rate: Vec2
    centre_rate: Vec2


@dataclass(frozen=True)
class ChainOperators:
    """The model's quantities of one planar robot at symbols q, q̇ (see the module's docstring)."""

    n: int
    origin: Vec2  # the platform centre (x, y)
    mount: Vec2  # platform centre to the first pivot
    yaw_rate: Any
    links: tuple[_Link, ...]
    platform_mass: Any
    platform_inertia: Any
    mount_squared: Any
    zero: Any

    def _speeds(self, u: Sequence[Any]) -> list[Any]:
        """Ω_s(u): the platform's yaw rate, then each link's absolute angular speed, along u."""
        out = [u[2]]
        for j in range(len(self.links)):
            out.append(out[-1] + u[3 + j])
        return out

    def _bias(self, u: Sequence[Any]) -> list[Vec2]:
        """J̇_c u at each link's centre of mass."""
        w = self._speeds(u)
        acc = _scale(-(self.yaw_rate * w[0]), self.mount)
        out = []
        for link, wj in zip(self.links, w[1:]):
            s = -(link.omega * wj)
            out.append(_add(acc, _scale(s, link.com)))
            acc = _add(acc, _scale(s, link.segment))
        return out

    def _joint_forces(self, forces: Sequence[Vec2], levers: Sequence[Vec2], pivots: Sequence[Vec2],
                      with_xy: bool) -> list[Any]:
        """x, y: Σ f (or 0); yaw: Σ lever_b × f_b; arm joint j: Σ_{b≥j} (lever_b − pivot_j) × f_b."""
        F: Vec2 = (self.zero, self.zero)
        M = self.zero
        arm: list[Any] = [None] * len(self.links)
        for j in reversed(range(len(self.links))):
            F = _add(F, forces[j])
            M = M + _cross(levers[j], forces[j])
            arm[j] = M - _cross(pivots[j], F)
        return [*(F if with_xy else (self.zero, self.zero)), M, *arm]

    def inertia(self) -> Matrix:
        """H(q), n × n, by composite bodies.

        S_j = m_j c_j + S_{j+1} + M_{j+1} L_j and Q_j = const_j + Q_{j+1} + 2 L_j · S_{j+1} (c_j
        link j's COM vector, L_j its segment); then H_jj = Q_j + a_j, H_ij = H_{i+1,j} + L_i · S_j
        for i < j (the yaw's lever is the mount), H_{x,j} = −S_{j,y} and H_{y,j} = S_{j,x}.
        """
        n, links = self.n, self.links
        k = len(links)
        S: list[Vec2] = [(self.zero, self.zero)] * k
        Q: list[Any] = [self.zero] * k
        for j in reversed(range(k)):
            mc = _scale(links[j].mass, links[j].com)
            if j == k - 1:
                S[j], Q[j] = mc, links[j].own_moment
            else:
                S[j] = _add(_add(mc, S[j + 1]), _scale(links[j + 1].tail_mass, links[j].segment))
                Q[j] = links[j].own_moment + Q[j + 1] + 2 * _dot(links[j].segment, S[j + 1])
        H: Matrix = [[self.zero] * n for _ in range(n)]
        for j in range(k):
            H[3 + j][3 + j] = Q[j] + links[j].armature
            acc = Q[j]
            for i in reversed(range(j)):
                acc = acc + _dot(links[i].segment, S[j])
                H[3 + i][3 + j] = acc
            H[2][3 + j] = acc + _dot(self.mount, S[j])
            H[0][3 + j], H[1][3 + j] = -S[j][1], S[j][0]
        total = links[0].tail_mass
        S0 = _add(S[0], _scale(total, self.mount))
        H[2][2] = self.platform_inertia + Q[0] + 2 * _dot(self.mount, S[0]) + total * self.mount_squared
        H[0][0] = H[1][1] = self.platform_mass + total
        H[0][2], H[1][2] = -S0[1], S0[0]
        for i in range(n):
            for j in range(i):
                H[i][j] = H[j][i]
        return H

    def tool(self) -> tuple[list[Any], Matrix, Matrix]:
        """The tool point x (2), J and J̇ (2 × n): J's yaw column r⊥ and arm column j (r − P_j)⊥
        for the tool's lever r from the platform centre, J̇'s the same with each lever's rate."""
        lever: Vec2 = (self.zero, self.zero)
        rate: Vec2 = (self.zero, self.zero)
        cols: list[tuple[Vec2, Vec2]] = []
        for link in reversed(self.links):
            lever = _add(lever, link.segment)
            rate = _add(rate, _turn(link.omega, link.segment))
            cols.append(((-lever[1], lever[0]), (-rate[1], rate[0])))
        lever = _add(lever, self.mount)
        rate = _add(rate, _turn(self.yaw_rate, self.mount))
        one = self.zero + 1
        J = [[one, self.zero, -lever[1]], [self.zero, one, lever[0]]]
        Jdot = [[self.zero, self.zero, -rate[1]], [self.zero, self.zero, rate[0]]]
        for col, dcol in reversed(cols):
            for row in range(2):
                J[row].append(col[row])
                Jdot[row].append(dcol[row])
        return [self.origin[0] + lever[0], self.origin[1] + lever[1]], J, Jdot

    def coriolis(self, v: Sequence[Any]) -> list[Any]:
        """C(q, q̇) v, C the Christoffel matrix of :mod:`.lagrangian`, for any v."""
        forces = [_scale(link.mass, a) for link, a in zip(self.links, self._bias(v))]
        return self._joint_forces(forces, [link.centre for link in self.links], [link.pivot for link in self.links], True)

    def inertia_rate(self, p: Sequence[Any]) -> list[Any]:
        """Ḣ(q, q̇) p."""
        w = self._speeds(p)
        # m_b J_c p at each COM: the platform's (p_x, p_y) plus the segments turning along p.
        at = _turn(w[0], self.mount)
        momenta = []
        for link, wj in zip(self.links, w[1:]):
            momenta.append(_scale(link.mass, _add((p[0], p[1]), _add(at, _turn(wj, link.com)))))
            at = _add(at, _turn(wj, link.segment))
        rates = self._joint_forces(momenta, [link.centre_rate for link in self.links],
                                   [link.pivot_rate for link in self.links], False)
        return [a + b for a, b in zip(rates, self.coriolis(p))]


def chain_operators(spec: RobotSpec, q: Sequence[Any], dq: Sequence[Any], b: Backend) -> ChainOperators:
    """The chain sweeps of ``spec`` (a robot file of the first form) at symbols ``q``, ``dq``."""
    if spec.kind != "planar":
        raise ValueError(f"chain_operators sweeps a planar chain; robot {spec.name!r} is {spec.kind}")
    ch = chain(spec, q, b)
    c, s = b.cos(q[2]), b.sin(q[2])
    mx, my = spec.platform.mount
    mount = (c * b.const(mx) - s * b.const(my), s * b.const(mx) + c * b.const(my))
    arm = spec.arm
    tails = [sum(link.mass for link in arm[j:]) for j in range(len(arm))]
    links = []
    at, rate, omega = mount, _turn(dq[2], mount), dq[2]
    for j, link in enumerate(arm):
        cp, sp = b.cos(ch.angles[j]), b.sin(ch.angles[j])
        segment = (b.const(link.length) * cp, b.const(link.length) * sp)
        com = (b.const(link.com) * cp, b.const(link.com) * sp)
        omega = omega + dq[3 + j]
        # Q_j's constant part: link j about its pivot, and the tail beyond it moved by link j's length.
        own = link.mass * link.com**2 + link.inertia + (tails[j + 1] * link.length**2 if j + 1 < len(arm) else 0.0)
        links.append(_Link(
            mass=b.const(link.mass), tail_mass=b.const(tails[j]), own_moment=b.const(own),
            armature=b.const(link.armature), segment=segment, com=com, pivot=at, centre=_add(at, com),
            omega=omega, pivot_rate=rate, centre_rate=_add(rate, _turn(omega, com)),
        ))
        at, rate = _add(at, segment), _add(rate, _turn(omega, segment))
    return ChainOperators(
        n=spec.n, origin=(q[0], q[1]), mount=mount, yaw_rate=dq[2], links=tuple(links),
        platform_mass=b.const(spec.platform.mass), platform_inertia=b.const(spec.platform.inertia),
        mount_squared=b.const(mx * mx + my * my), zero=b.const(0.0),
    )
