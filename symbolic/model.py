"""The symbolic model of a robot file, whole and partitioned as in Eq. 2.

.. math::

    \\begin{bmatrix} H_v & H_{vt} \\\\ H_{tv} & H_t \\end{bmatrix}
    \\begin{bmatrix} \\ddot q_v \\\\ \\ddot q_t \\end{bmatrix}
    + \\begin{bmatrix} C_v & C_{vt} \\\\ C_{tv} & C_t \\end{bmatrix}
    \\begin{bmatrix} \\dot q_v \\\\ \\dot q_t \\end{bmatrix}
    + \\begin{bmatrix} g_v \\\\ g_t \\end{bmatrix}
    = \\begin{bmatrix} \\tau_v \\\\ \\tau_t \\end{bmatrix}

The velocity block ``v`` is the platform (x, y, yaw), the torque block ``t`` the arm.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass
from typing import Any

import casadi as ca
import sympy as sp

from .backend import backend
from .lagrangian import Lagrangian, lagrangian
from .robot import RobotSpec, load_robot

__all__ = ["SymbolicModel", "closed_form", "derive"]

OUTPUTS = ("H", "C", "g", "x", "J", "Jdot", "Hdot")


@dataclass(frozen=True)
class SymbolicModel:
    """H, C, g, x, J, J̇, Ḣ of a robot as SymPy matrices or CasADi SX, with the Eq. 2 blocks.

    For a robot file of the second form with ``task = "pose"`` (m = 6), x = [p; φ]: p the tool
    point and φ = log(R) the rotation vector of the tool's orientation R (|φ| ≤ π), and J is the
    geometric Jacobian [J_p; J_ω] (J_ω's column i the world axis of revolute joint i, 0 for a
    prismatic one), so that J q̇ = [ṗ; ω], **not** d/dt of x; J̇ is d/dt of that J and J̇ q̇ =
    [the point's acceleration; the angular acceleration] at q̈ = 0 (:mod:`.spatial.recursive`).
    CasADi only: SymPy has no model of a pose task (:mod:`.spatial.lagrangian`).

    Attributes:
        spec: the robot.
        backend: ``"sympy"`` or ``"casadi"``.
        q, dq: the joint position and speed symbols, as column matrices.
        R: the tool's orientation (3x3) of a spatial robot, whatever its task; None for the first form.
    """

    spec: RobotSpec
    backend: str
    q: Any
    dq: Any
    T: Any
    V: Any
    H: Any
    C: Any
    g: Any
    x: Any
    J: Any
    Jdot: Any
    Hdot: Any
    # Computed directly where the model has them (the recursions of a spatial robot); else None
    # and read as C q̇ and J̇ q̇.
    Cdq: Any = None
    Jdotdq: Any = None
    # The tool's orientation in the world (3x3) of a spatial robot, every task; None for the
    # first form (the planar robot's generated code has no R).
    R: Any = None

    @property
    def n(self) -> int:
        return self.spec.n

    @property
    def nv(self) -> int:
        return self.spec.nv

    @property
    def nt(self) -> int:
        return self.spec.nt

    @property
    def m(self) -> int:
        return self.spec.m

    def _block(self, M: Any, rows: str, cols: str) -> Any:
        nv, n = self.nv, self.n
        r = slice(0, nv) if rows == "v" else slice(nv, n)
        c = slice(0, nv) if cols == "v" else slice(nv, n)
        return M[r, c]

    # Eq. 2 blocks, named as in the paper.
    @property
    def H_v(self) -> Any:
        return self._block(self.H, "v", "v")

    @property
    def H_vt(self) -> Any:
        return self._block(self.H, "v", "t")

    @property
    def H_tv(self) -> Any:
        return self._block(self.H, "t", "v")

    @property
    def H_t(self) -> Any:
        return self._block(self.H, "t", "t")

    @property
    def C_v(self) -> Any:
        return self._block(self.C, "v", "v")

    @property
    def C_vt(self) -> Any:
        return self._block(self.C, "v", "t")

    @property
    def C_tv(self) -> Any:
        return self._block(self.C, "t", "v")

    @property
    def C_t(self) -> Any:
        return self._block(self.C, "t", "t")

    @property
    def g_v(self) -> Any:
        return self.g[0 : self.nv, 0]

    @property
    def g_t(self) -> Any:
        return self.g[self.nv : self.n, 0]

    @property
    def J_v(self) -> Any:
        return self.J[:, 0 : self.nv]

    @property
    def J_t(self) -> Any:
        return self.J[:, self.nv : self.n]

    def blocks(self) -> dict[str, Any]:
        """Every named block of Eq. 2 and of J = [J_v | J_t]."""
        names = ["H_v", "H_vt", "H_tv", "H_t", "C_v", "C_vt", "C_tv", "C_t", "g_v", "g_t", "J_v", "J_t"]
        return {name: getattr(self, name) for name in names}

    def casadi_function(self, name: str) -> ca.Function:
        """A CasADi Function of (q) or (q, dq) for one of H, C, g, x, J, Jdot, Hdot (and R, spatial robots)."""
        if self.backend != "casadi":
            raise ValueError("casadi_function needs the model derived with backend='casadi'")
        expr = getattr(self, name)
        if expr is None:
            only = " (the tool rotation R is generated for robot files of the second form)" if name == "R" else ""
            raise ValueError(f"the model of robot {self.spec.name!r} has no {name!r}{only}")
        inputs = [self.q] if name in ("H", "g", "x", "J", "R") else [self.q, self.dq]
        names = ["q"] if len(inputs) == 1 else ["q", "dq"]
        return ca.Function(name, inputs, [expr], names, [name])


def _assemble(spec: RobotSpec, name: str) -> SymbolicModel:
    b = backend(name)
    q = b.symbols(spec.joint_names)
    dq = b.symbols([f"d{j}" for j in spec.joint_names])
    if spec.kind == "spatial" and name == "casadi":
        from .spatial.recursive import casadi_terms

        qv, dqv = b.vector(q), b.vector(dq)
        t = casadi_terms(spec, qv, dqv)  # type: ignore[arg-type]
        return SymbolicModel(spec=spec, backend=name, q=qv, dq=dqv, **t)
    R = None
    if spec.kind == "spatial":
        from .spatial.chain import spatial_chain
        from .spatial.lagrangian import spatial_lagrangian

        lg: Lagrangian = spatial_lagrangian(spec, q, dq, b)  # type: ignore[arg-type]
        R = b.matrix(spatial_chain(spec.reduced, q, b).tool_R)  # type: ignore[attr-defined]
    else:
        lg = lagrangian(spec, q, dq, b)
    return SymbolicModel(
        spec=spec,
        backend=name,
        q=b.vector(q),
        dq=b.vector(dq),
        T=lg.T,
        V=lg.V,
        H=b.matrix(lg.H),
        C=b.matrix(lg.C),
        g=b.vector(lg.g),
        x=b.vector(lg.x),
        J=b.matrix(lg.J),
        Jdot=b.matrix(lg.Jdot),
        Hdot=b.matrix(lg.Hdot),
        R=R,
    )


@functools.lru_cache(maxsize=32)
def _derive_cached(spec: RobotSpec, name: str) -> SymbolicModel:
    return _assemble(spec, name)


def derive(robot: "str | RobotSpec", backend: str = "sympy", *, cache: bool = True) -> SymbolicModel:
    """Derive the Lagrangian model and task kinematics of a robot.

    Args:
        robot: a shipped robot's name, a robot file's path, or a :class:`RobotSpec`.
        backend: ``"sympy"`` for exact closed forms (rational parameters, no simplification;
            use :func:`sympy.cse` or simplify single entries for display), ``"casadi"`` for SX
            graphs that code is generated from.
        cache: reuse an earlier derivation of the same robot (False: derive from nothing,
            as ``combined-control derive`` and its benchmark do).
    """
    if backend not in ("sympy", "casadi"):
        raise ValueError(f"unknown backend {backend!r}; use 'sympy' or 'casadi'")
    spec = load_robot(robot)
    return _derive_cached(spec, backend) if cache else _assemble(spec, backend)


def closed_form(expr: sp.Expr) -> sp.Expr:
    """A readable closed form of a model entry, in milliseconds.

    Every entry of H, C, g, J, J̇ is a polynomial in sines and cosines of the absolute link
    angles, at most quadratic in them. Expanding and turning products into sums
    (``fu.TR8``: sin a sin b = (cos(a−b) − cos(a+b))/2, …) leaves the textbook form with the
    heading cancelled, e.g. ``13*cos(q2)/160 + … + 59/480`` for H[q1, q1]; ``trigsimp`` gets
    there too but takes 5–20 s an entry. Display only: the generated code keeps the CSE form,
    which needs fewer sin/cos.
    """
    from sympy.simplify.fu import TR8

    return sp.expand(TR8(sp.expand(expr)))
