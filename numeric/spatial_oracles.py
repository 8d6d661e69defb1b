"""Pinocchio and MuJoCo as oracles for robots of the second form (a URDF or MJCF description).

Each library reads the description file itself (Pinocchio's URDF and MJCF parsers; MuJoCo
through :mod:`symbolic.spatial.mujoco_model`), is edited into the toolkit's robot (joints off
the tool's path locked at ``ref``, the ``[base]``, gravity, armature, the tool point) and
computes, in the toolkit's q order,

.. math::

    H(q)\\ddot q + C(q, \\dot q)\\dot q + g(q) = \\tau,\\qquad
    x = f(q),\\quad J = \\partial f/\\partial q,\\quad \\ddot x = J\\ddot q + \\dot J\\dot q.

Conventions met on the way:

* Pinocchio reads a URDF ``continuous`` joint as (cos q, sin q) (nq = 2, nv = 1); q is mapped.
* Pinocchio's MJCF reader makes the joints of a body with several into one composite joint
  named ``Composite_<first joint>``, and honours ``ref`` for every joint but the first of a
  composite (its placement is not updated): that joint's configuration is shifted by −ref here.
* MuJoCo: H from ``mj_fullM`` (armature included), C q̇ + g from ``qfrc_bias``, g alone at
  q̇ = 0, J̇ q̇ from ``mj_jacDot`` (exact, not a difference quotient).
* Pinocchio's MJCF reader drops the pose of a root body without joints (the arm is then placed
  at the world origin); it is put back here. It reads only the first ``<body>`` of
  ``<worldbody>`` and skips bodies inside ``<frame>``: such files are refused.
* J̇ q̇ is the tool point's classical acceleration at q̈ = 0 (Pinocchio's spatial acceleration
  would miss ω × v), the time derivative of the point Jacobian J = ∂x/∂q.
* Task "pose" (m = 6): x = [p; φ] with φ = log(R) the tool's rotation vector (Pinocchio's
  ``log3``; MuJoCo's ``mju_mat2Quat`` then ``mju_quat2Vel`` over a unit time), J the geometric
  Jacobian [J_p; J_ω] (Pinocchio's frame Jacobian in LOCAL_WORLD_ALIGNED, MuJoCo's
  ``mj_jacSite`` rotational rows) and J̇ q̇ = [the point's classical acceleration; the angular
  acceleration] at q̈ = 0 (Pinocchio's frame acceleration, MuJoCo's ``mj_jacDot`` rows).

Both libraries are imported inside the classes: importing this module costs NumPy only.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any, NamedTuple

import numpy as np
from numpy.typing import ArrayLike, NDArray

if TYPE_CHECKING:
    from symbolic.spatial.spec import SpatialSpec

__all__ = ["MujocoSpatialOracle", "PinocchioSpatialOracle", "SpatialTerms"]

Array = NDArray[np.float64]
BASE_JOINTS = ("base_x", "base_y", "base_yaw")


class SpatialTerms(NamedTuple):
    """The model at one state: H (n, n), C q̇ (n,), g (n,), x (m,), J (m, n), J̇ q̇ (m,).

    For m = 6, x = [p; φ], J = [J_p; J_ω] and J̇ q̇ = [p̈; ω̇] at q̈ = 0 (the module docstring).
    """

    H: Array
    Cdq: Array
    g: Array
    x: Array
    J: Array
    Jdotdq: Array


def _vector(value: ArrayLike, n: int, what: str) -> Array:
    v = np.asarray(value, dtype=float).reshape(-1)
    if v.shape != (n,) or not np.all(np.isfinite(v)):
        raise ValueError(f"{what} must be {n} finite numbers, got shape {np.shape(value)}")
    return v


class PinocchioSpatialOracle:
    """The model of a second-form robot from Pinocchio's recursions on Pinocchio's reading of the file.

    Args:
        spec: the robot (:func:`symbolic.robot.load_robot`).

    Raises:
        RuntimeError: Pinocchio cannot read the description, or reads it into other joints.
    """

    def __init__(self, spec: "SpatialSpec") -> None:
        import pinocchio as pin

        from symbolic.spatial.reduce import BASE_BODY

        self._pin, self.spec, self.n, self.m = pin, spec, spec.n, spec.m
        desc = spec.reduced.description
        path = spec.description_path
        try:
            arm = pin.buildModelFromUrdf(path) if desc.kind == "urdf" else pin.buildModelFromMJCF(path)
        except Exception as exc:  # Pinocchio raises ValueError, RuntimeError or its own
            raise RuntimeError(f"Pinocchio cannot read {path!r}: {exc}") from exc
        # Each description joint -> (Pinocchio joint name, index within it, shift of its value).
        where: dict[str, tuple[str, int, float]] = {}
        for body in desc.bodies:
            if body.name == BASE_BODY and spec.base is not None:
                continue
            for k, j in enumerate(body.joints):
                if len(body.joints) == 1:
                    where[j.name] = (j.name, 0, 0.0)
                else:  # composite; its first joint's ref is not honoured (see the module docstring)
                    where[j.name] = (f"Composite_{body.joints[0].name}", k, j.ref if k == 0 else 0.0)
        self._where = where
        missing = sorted(n for n, (jname, _, _) in where.items() if not arm.existJointName(jname))
        if missing:
            raise RuntimeError(
                f"Pinocchio's reading of {path!r} lacks joints {missing}" + (
                    " (its MJCF reader reads only the first <body> under <worldbody> and skips bodies in <frame>)"
                    if desc.kind == "mjcf" else ""
                )
            )
        if desc.kind == "mjcf":
            self._place_fixed_root(arm)
        q_lock = self._reference(arm)
        locked = sorted({self._joint_id(arm, where[name][0]) for name in spec.reduced.locked})
        arm = pin.buildReducedModel(arm, locked, q_lock) if locked else arm
        model = self._with_base(arm) if spec.base is not None else arm
        model.gravity = pin.Motion(np.array(spec.gravity, dtype=float), np.zeros(3))
        if model.nv != self.n:
            raise RuntimeError(f"Pinocchio's model of {path!r} has nv={model.nv}, expected {self.n}")
        self._iq, self._nq, self._shift, self._iv = [], [], [], []
        armature = np.array(model.armature, dtype=float)
        joints = {s.joint.name: s.joint for s in spec.reduced.steps}
        for name in spec.joint_names:
            jname, k, shift = where.get(name, (name, 0, 0.0))
            jm = model.joints[self._joint_id(model, jname)]
            nq = 2 if jm.nq == 2 * jm.nv else 1  # (cos, sin) of an unbounded revolute
            self._iq.append(jm.idx_q + k * nq)
            self._nq.append(nq)
            self._shift.append(shift)
            self._iv.append(jm.idx_v + k)
            armature[jm.idx_v + k] = joints[name].armature
        model.armature = armature
        self._iv_arr = np.array(self._iv)
        self.tool = self._tool_frame(model)
        self.model, self.data = model, model.createData()

    def _place_fixed_root(self, arm: Any) -> None:
        """Put back the pose of a joint-less root body, which Pinocchio's MJCF reader drops.

        Everything hanging from the universe is moved by the root body's pose in the file (as
        MuJoCo compiled it) times the inverse of where Pinocchio put it (the identity).
        """
        pin = self._pin
        from symbolic.spatial.reduce import BASE_BODY

        root = next(b for b in self.spec.reduced.description.bodies if b.parent in (None, BASE_BODY) and b.name != BASE_BODY)
        if root.joints or not arm.existFrame(root.name, pin.FrameType.BODY):
            return
        frame = arm.frames[arm.getFrameId(root.name, pin.FrameType.BODY)]
        if frame.parentJoint != 0:
            return
        T = root.origin.matrix()
        if self.spec.base is not None:  # the tree has the root at mount · origin
            from symbolic.description.tree import Frame, quat_from_rpy

            b = self.spec.base
            T = np.linalg.inv(Frame(b.mount, quat_from_rpy(*b.rpy)).matrix()) @ T
        X = pin.SE3(T[:3, :3], T[:3, 3]) * frame.placement.inverse()
        for j in range(1, arm.njoints):
            if arm.parents[j] == 0:
                arm.jointPlacements[j] = X * arm.jointPlacements[j]
        for i in range(1, len(arm.frames)):
            f = arm.frames[i]
            if f.parentJoint == 0:
                f.placement = X * f.placement
                arm.frames[i] = f

    @staticmethod
    def _joint_id(model: Any, name: str) -> int:
        if not model.existJointName(name):
            raise RuntimeError(f"Pinocchio's model has no joint {name!r} (joints: {list(model.names)[1:]})")
        return int(model.getJointId(name))

    def _reference(self, arm: Any) -> Array:
        """Pinocchio's configuration with every joint of the description at its ``ref``."""
        pin = self._pin
        q = np.array(pin.neutral(arm), dtype=float)
        if "qpos0" in arm.referenceConfigurations:
            q = np.array(arm.referenceConfigurations["qpos0"], dtype=float)
        for _, j in self.spec.reduced.description.joints.values():
            if j.name not in self._where or j.type not in ("revolute", "prismatic"):
                continue
            jname, k, shift = self._where[j.name]
            jm = arm.joints[self._joint_id(arm, jname)]
            value = j.ref - shift
            if jm.nq == 2 * jm.nv:
                q[jm.idx_q + 2 * k: jm.idx_q + 2 * k + 2] = np.cos(value), np.sin(value)
            else:
                q[jm.idx_q + k] = value
        return q

    def _with_base(self, arm: Any) -> Any:
        """The arm appended to Pinocchio joints base_x (PX), base_y (PY), base_yaw (RZ) at the mount."""
        pin, b = self._pin, self.spec.base
        assert b is not None
        base = pin.Model()
        parent = 0
        for name, joint in zip(BASE_JOINTS, (pin.JointModelPX(), pin.JointModelPY(), pin.JointModelRZ())):
            parent = base.addJoint(parent, joint, pin.SE3.Identity(), name)
        base.appendBodyToJoint(parent, pin.Inertia(b.mass, np.array(b.com), np.array(b.inertia)), pin.SE3.Identity())
        mount = pin.SE3(pin.rpy.rpyToMatrix(*b.rpy), np.array(b.mount, dtype=float))
        frame = base.addFrame(pin.Frame("mount", parent, 0, mount, pin.FrameType.OP_FRAME))
        return pin.appendModel(base, arm, frame, pin.SE3.Identity())

    def _tool_frame(self, model: Any) -> int:
        """A frame ``cc_tool`` at the tool (a link, body or site) moved by ``tool_offset``."""
        pin, tool = self._pin, self.spec.tool
        found = [t for t in (pin.FrameType.BODY, pin.FrameType.OP_FRAME) if model.existFrame(tool, t)]
        if not found:
            raise RuntimeError(f"Pinocchio's model has no link, body or site {tool!r}")
        f = model.frames[model.getFrameId(tool, found[0])]
        offset = pin.SE3(np.eye(3), np.array(self.spec.tool_offset, dtype=float))
        return int(model.addFrame(pin.Frame("cc_tool", f.parentJoint, f.placement * offset, pin.FrameType.OP_FRAME)))

    def configuration(self, q: ArrayLike) -> Array:
        """Pinocchio's configuration vector of toolkit joint values ``q``."""
        q = _vector(q, self.n, "q")
        out = np.array(self._pin.neutral(self.model), dtype=float)
        for value, i, nq, shift in zip(q, self._iq, self._nq, self._shift):
            if nq == 2:
                out[i: i + 2] = np.cos(value - shift), np.sin(value - shift)
            else:
                out[i] = value - shift
        return out

    def terms(self, q: ArrayLike, dq: ArrayLike) -> SpatialTerms:
        """H, C q̇, g, x, J, J̇ q̇ at (q, q̇), in the toolkit's q order."""
        pin, model, data, iv, m = self._pin, self.model, self.data, self._iv_arr, self.m
        qp = self.configuration(q)
        v = np.zeros(model.nv)
        v[iv] = _vector(dq, self.n, "dq")
        M = np.array(pin.crba(model, data, qp))
        H = (np.triu(M) + np.triu(M, 1).T)[np.ix_(iv, iv)]
        g = np.array(pin.computeGeneralizedGravity(model, data, qp))
        nle = np.array(pin.nonLinearEffects(model, data, qp, v))
        J6 = np.array(pin.computeFrameJacobian(model, data, qp, self.tool, pin.LOCAL_WORLD_ALIGNED))[:, iv]
        pin.forwardKinematics(model, data, qp, v, np.zeros(model.nv))
        pin.updateFramePlacements(model, data)
        placement = data.oMf[self.tool]
        acc = pin.getFrameClassicalAcceleration(model, data, self.tool, pin.LOCAL_WORLD_ALIGNED)
        if m == 6:  # linear rows first, as Pinocchio orders a Motion
            x = np.concatenate([placement.translation, pin.log3(placement.rotation)])
            return SpatialTerms(H, (nle - g)[iv], g[iv], x, J6, np.concatenate([acc.linear, acc.angular]))
        x = np.array(placement.translation)[:m]
        return SpatialTerms(H, (nle - g)[iv], g[iv], x, J6[:m], np.array(acc.linear)[:m])

    def tool_rotation(self, q: ArrayLike) -> Array:
        """The tool frame's orientation in the world (3x3)."""
        pin = self._pin
        pin.framesForwardKinematics(self.model, self.data, self.configuration(q))
        return np.array(self.data.oMf[self.tool].rotation)


class MujocoSpatialOracle:
    """The model of a second-form robot from MuJoCo on :func:`symbolic.spatial.mujoco_model.mujoco_model`.

    Args:
        spec: the robot (:func:`symbolic.robot.load_robot`).
    """

    def __init__(self, spec: "SpatialSpec") -> None:
        import mujoco

        from symbolic.spatial.mujoco_model import TOOL_SITE, mujoco_model, qpos_index

        self._mj, self.spec, self.n, self.m = mujoco, spec, spec.n, spec.m
        self.model = mujoco_model(spec)
        self.data = mujoco.MjData(self.model)
        self._qadr, self._dadr = qpos_index(self.model, spec)
        self.site = mujoco.mj_name2id(self.model, mujoco.mjtObj.mjOBJ_SITE, TOOL_SITE)

    def _forward(self, q: Array, dq: Array) -> None:
        self.data.qpos[self._qadr] = q
        self.data.qvel[self._dadr] = dq
        self._mj.mj_forward(self.model, self.data)

    def terms(self, q: ArrayLike, dq: ArrayLike) -> SpatialTerms:
        """H, C q̇, g, x, J, J̇ q̇ at (q, q̇), in the toolkit's q order."""
        mj, model, data, d, m = self._mj, self.model, self.data, self._dadr, self.m
        q, dq = _vector(q, self.n, "q"), _vector(dq, self.n, "dq")
        self._forward(q, np.zeros(self.n))
        g = data.qfrc_bias[d].copy()
        self._forward(q, dq)
        M = np.zeros((model.nv, model.nv))
        mj.mj_fullM(model, data, M)
        jacp, jacr = np.zeros((3, model.nv)), np.zeros((3, model.nv))
        jdotp, jdotr = np.zeros((3, model.nv)), np.zeros((3, model.nv))
        mj.mj_jacSite(model, data, jacp, jacr, self.site)
        body = int(model.site_bodyid[self.site])
        mj.mj_jacDot(model, data, jdotp, jdotr, data.site_xpos[self.site], body)
        H, Cdq = M[np.ix_(d, d)], data.qfrc_bias[d] - g
        if m == 6:
            quat, phi = np.zeros(4), np.zeros(3)
            mj.mju_mat2Quat(quat, data.site_xmat[self.site])
            mj.mju_quat2Vel(phi, quat, 1.0)  # the rotation over unit time: log of the quaternion, |φ| ≤ π
            x = np.concatenate([data.site_xpos[self.site], phi])
            J = np.vstack([jacp, jacr])[:, d]
            return SpatialTerms(H, Cdq, g, x, J, np.concatenate([jdotp @ data.qvel, jdotr @ data.qvel]))
        return SpatialTerms(H, Cdq, g, data.site_xpos[self.site][:m].copy(), jacp[:m][:, d], (jdotp @ data.qvel)[:m])

    def tool_rotation(self, q: ArrayLike) -> Array:
        """The tool frame's orientation in the world (3x3)."""
        self.data.qpos[self._qadr] = _vector(q, self.n, "q")
        self._mj.mj_kinematics(self.model, self.data)
        return self.data.site_xmat[self.site].reshape(3, 3).copy()
