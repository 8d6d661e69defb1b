"""Independent implementations of the model, used as numeric oracles by tests and benchmarks.

Pinocchio (spatial-algebra recursions on a model built here, joint by joint, from the robot
file) and MuJoCo (its own recursions on the MJCF that :mod:`sim.mjcf` writes from the robot
file) compute H, C q̇, g, x, J and J̇ q̇ without the project's symbolic model, so agreement with
the generated code is evidence, not an echo. Both libraries are imported inside the classes:
``import numeric`` stays light.

.. math::

    H(q)\\ddot q + C(q, \\dot q)\\dot q + g(q) = \\tau,\\qquad
    x = f(q),\\quad J = \\partial f/\\partial q,\\quad \\ddot x = J\\ddot q + \\dot J\\dot q
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any, NamedTuple

import numpy as np
from numpy.typing import ArrayLike, NDArray

from symbolic.errors import StateError
from symbolic.robot import RobotSpec, load_robot

from .state import as_state

if TYPE_CHECKING:
    import mujoco
    import pinocchio

__all__ = ["MujocoOracle", "ModelTerms", "PinocchioOracle", "pinocchio_model"]

Array = NDArray[np.float64]


class ModelTerms(NamedTuple):
    """The model at one state (q, q̇): H (n, n), C q̇ (n,), g (n,), x (2,), J (2, n), J̇ q̇ (2,)."""

    H: Array
    Cdq: Array
    g: Array
    x: Array
    J: Array
    Jdotdq: Array


def _state(value: ArrayLike, n: int, what: str) -> Array:
    return as_state(value, n, what, finite=True)


def pinocchio_model(robot: "RobotSpec | str") -> "pinocchio.Model":
    """A ``pinocchio.Model`` of the robot, built joint by joint (no URDF).

    Joints: ``x`` (JointModelPX) and ``y`` (JointModelPY), massless, then ``yaw`` (JointModelRZ)
    carrying the platform's mass and yaw inertia at its origin, then ``q1`` … ``qk``
    (JointModelRZ), the first at ``mount`` in the yaw joint's frame and each next one at the
    previous link's ``length`` along its x axis. Link inertia: mass at ``com`` along x, rotational
    inertia diag(I/2, I/2, I) about the centre of mass (only I acts in the plane). Armature goes
    to ``model.armature``, gravity to ``model.gravity``; frame ``tool`` sits at the last link's end.
    """
    import pinocchio as pin

    spec = load_robot(robot)
    model = pin.Model()
    model.name = spec.name
    identity = pin.SE3.Identity()
    jx = model.addJoint(0, pin.JointModelPX(), identity, "x")
    jy = model.addJoint(jx, pin.JointModelPY(), identity, "y")
    parent = model.addJoint(jy, pin.JointModelRZ(), identity, "yaw")
    plat = spec.platform
    model.appendBodyToJoint(
        parent, pin.Inertia(plat.mass, np.zeros(3), np.diag([plat.inertia / 2, plat.inertia / 2, plat.inertia])), identity
    )
    offset = np.array([plat.mount[0], plat.mount[1], 0.0])
    for i, link in enumerate(spec.arm, start=1):
        parent = model.addJoint(parent, pin.JointModelRZ(), pin.SE3(np.eye(3), offset), f"q{i}")
        inertia = pin.Inertia(
            link.mass, np.array([link.com, 0.0, 0.0]), np.diag([link.inertia / 2, link.inertia / 2, link.inertia])
        )
        model.appendBodyToJoint(parent, inertia, identity)
        offset = np.array([link.length, 0.0, 0.0])
    model.addFrame(pin.Frame("tool", parent, pin.SE3(np.eye(3), offset), pin.FrameType.OP_FRAME))
    armature = np.zeros(model.nv)
    armature[3:] = [link.armature for link in spec.arm]
    model.armature = armature
    model.gravity = pin.Motion(np.array(spec.gravity, dtype=float), np.zeros(3))
    return model


class PinocchioOracle:
    """H, C, C q̇, g, x, J, J̇ q̇ of a robot from Pinocchio's recursive algorithms.

    Args:
        robot: a :class:`RobotSpec`, a shipped robot's name or a robot file's path.
    """

    def __init__(self, robot: "RobotSpec | str") -> None:
        import pinocchio as pin

        self._pin = pin
        self.spec = load_robot(robot)
        self.model = pinocchio_model(self.spec)
        self.data = self.model.createData()
        self.tool = self.model.getFrameId("tool")
        self.n = self.spec.n

    def terms(self, q: ArrayLike, dq: ArrayLike) -> ModelTerms:
        """The model at (q, q̇) (see :class:`ModelTerms`).

        Raises:
            StateError: q or dq not a finite 1-D array of n entries.
        """
        pin, model, data = self._pin, self.model, self.data
        q, dq = _state(q, self.n, "q"), _state(dq, self.n, "dq")
        # crba fills the upper triangle only (armature included on the diagonal).
        M = pin.crba(model, data, q).copy()
        H = np.triu(M) + np.triu(M, 1).T
        nle = pin.nonLinearEffects(model, data, q, dq).copy()
        g = pin.computeGeneralizedGravity(model, data, q).copy()
        # Zero joint acceleration: the frame's classical (not spatial) acceleration is then the
        # tool point's J̇ q̇; the spatial one would miss the ω × v term.
        pin.forwardKinematics(model, data, q, dq, np.zeros(self.n))
        pin.updateFramePlacements(model, data)
        x = data.oMf[self.tool].translation[:2].copy()
        acc = pin.getFrameClassicalAcceleration(model, data, self.tool, pin.ReferenceFrame.LOCAL_WORLD_ALIGNED)
        J = pin.computeFrameJacobian(model, data, q, self.tool, pin.ReferenceFrame.LOCAL_WORLD_ALIGNED)[:2].copy()
        return ModelTerms(H=H, Cdq=nle - g, g=g, x=x, J=J, Jdotdq=acc.linear[:2].copy())

    def C(self, q: ArrayLike, dq: ArrayLike) -> Array:
        """Pinocchio's Coriolis matrix (``computeCoriolisMatrix``), with Ḣ − 2C skew-symmetric."""
        q, dq = _state(q, self.n, "q"), _state(dq, self.n, "dq")
        return np.array(self._pin.computeCoriolisMatrix(self.model, self.data, q, dq), copy=True)

    def Hdot(self, q: ArrayLike, dq: ArrayLike) -> Array:
        """Ḣ = C + Cᵀ, which holds for every factorisation C with Ḣ − 2C skew-symmetric.

        .. math:: \\dot H = C + C^T \\iff (\\dot H - 2C) + (\\dot H - 2C)^T = 0
        """
        C = self.C(q, dq)
        return C + C.T

    def Jdot(self, q: ArrayLike, dq: ArrayLike) -> Array:
        """(2, n) time derivative of the tool Jacobian (``getFrameJacobianTimeVariation``)."""
        pin, model, data = self._pin, self.model, self.data
        q, dq = _state(q, self.n, "q"), _state(dq, self.n, "dq")
        pin.computeJointJacobiansTimeVariation(model, data, q, dq)
        pin.updateFramePlacements(model, data)
        dJ = pin.getFrameJacobianTimeVariation(model, data, self.tool, pin.ReferenceFrame.LOCAL_WORLD_ALIGNED)
        return np.array(dJ[:2], copy=True)


class MujocoOracle:
    """H, C q̇, g, x, J, J̇ q̇ of a robot from MuJoCo, on the conservative MJCF of :mod:`sim.mjcf`.

    Args:
        robot: a :class:`RobotSpec`, a shipped robot's name or a robot file's path.
    """

    def __init__(self, robot: "RobotSpec | str") -> None:
        import mujoco

        from sim.mjcf import build_model

        self._mj = mujoco
        self.spec = load_robot(robot)
        # Damping and limits do not enter qM or qfrc_bias, but leaving them out makes the
        # oracle's model exactly the conservative one that H, C, g describe.
        self.model: mujoco.MjModel = build_model(self.spec, damping=False, limits=False)
        self.data: mujoco.MjData = mujoco.MjData(self.model)
        self.tool = mujoco.mj_name2id(self.model, mujoco.mjtObj.mjOBJ_SITE, "tool")
        self.n = self.spec.n
        if self.model.nv != self.n:
            raise RuntimeError(f"MJCF of {self.spec.name!r} has nv={self.model.nv}, expected {self.n}")

    def _forward(self, q: Array, dq: Array) -> None:
        self.data.qpos[:] = q
        self.data.qvel[:] = dq
        self._mj.mj_forward(self.model, self.data)

    def terms(self, q: ArrayLike, dq: ArrayLike) -> ModelTerms:
        """The model at (q, q̇) (see :class:`ModelTerms`).

        Raises:
            StateError: q or dq not a finite 1-D array of n entries.
        """
        mj, model, data, n = self._mj, self.model, self.data, self.n
        q, dq = _state(q, n, "q"), _state(dq, n, "dq")
        # qfrc_bias is C q̇ + g; at q̇ = 0 it is g alone.
        self._forward(q, np.zeros(n))
        g = data.qfrc_bias.copy()
        self._forward(q, dq)
        H = np.zeros((n, n))
        mj.mj_fullM(model, data, H)
        Cdq = data.qfrc_bias - g
        x = data.site_xpos[self.tool, :2].copy()
        jacp = np.zeros((3, n))
        mj.mj_jacSite(model, data, jacp, None, self.tool)
        return ModelTerms(H=H, Cdq=Cdq, g=g, x=x, J=jacp[:2].copy(), Jdotdq=self._jac_dot() @ dq)

    def Jdot(self, q: ArrayLike, dq: ArrayLike) -> Array:
        """(2, n) time derivative of the tool Jacobian (``mj_jacDot``)."""
        self._forward(_state(q, self.n, "q"), _state(dq, self.n, "dq"))
        return self._jac_dot()

    def _jac_dot(self) -> Array:
        # mj_jacDot reads the body velocities (cvel) that mj_forward left at the current qvel.
        mj, model, data = self._mj, self.model, self.data
        out = np.zeros((3, self.n))
        mj.mj_jacDot(model, data, out, None, data.site_xpos[self.tool], int(model.site_bodyid[self.tool]))
        return out[:2].copy()
