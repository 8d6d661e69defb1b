"""The kinematic tree read from a URDF or an MJCF: what both readers produce, and nothing more.

A :class:`Description` is the file's bodies, parents before children, each with the frame it
sits at in its parent's frame, the joints that move it, and its inertia. Both readers
(:mod:`.urdf`, our own strict parser; :mod:`.mjcf`, MuJoCo's compiler) fill the same records,
so everything downstream (the robot's chain, the oracles, the MuJoCo plant) is written once.

Conventions (the same as MuJoCo's, which include URDF's as a special case):

* A body's pose in its parent's frame at configuration q is

  .. math::

      T(q) = T_{\\text{origin}} \\prod_j M_j(q_j),\\qquad
      M_j = \\begin{cases}
        \\mathrm{Tr}(p_j)\\,\\mathrm{Rot}(a_j, q_j - r_j)\\,\\mathrm{Tr}(-p_j) & \\text{revolute}\\\\
        \\mathrm{Tr}(a_j (q_j - r_j)) & \\text{prismatic}
      \\end{cases}

  with the body's joints j in the order the file lists them, each axis :math:`a_j` and anchor
  :math:`p_j` in the frame the previous joints left (a URDF joint: p = 0, r = 0, one joint).
* ``ref`` (r) is the joint value at which the body sits at ``origin``: MJCF's ``ref``, 0 for
  URDF. Joints off the root-to-tool path are locked there.
* Inertia is about the centre of mass, in the body frame's axes (a URDF ``<inertial>`` rotation
  and MuJoCo's ``iquat`` are applied by the readers).
* Quaternions are (w, x, y, z) and unit.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Mapping, Sequence

import numpy as np

__all__ = [
    "BodyNode",
    "Description",
    "Frame",
    "JointNode",
    "MODELLED_JOINTS",
    "joint_motion",
    "quat_from_matrix",
    "quat_from_rpy",
    "rotation_from_quat",
]

Vec3 = tuple[float, float, float]
Quat = tuple[float, float, float, float]
Mat3 = tuple[Vec3, Vec3, Vec3]

#: Joint types the model covers. The readers keep every other type under its file's name
#: ("floating", "planar", "free", "ball", ...) so that the robot-file check can name it.
MODELLED_JOINTS = ("revolute", "prismatic")


@dataclass(frozen=True)
class Frame:
    """A rigid transform: a child frame's origin and orientation in its parent's frame."""

    pos: Vec3 = (0.0, 0.0, 0.0)
    quat: Quat = (1.0, 0.0, 0.0, 0.0)

    def matrix(self) -> np.ndarray:
        """The 4x4 homogeneous transform."""
        T = np.eye(4)
        T[:3, :3] = rotation_from_quat(self.quat)
        T[:3, 3] = self.pos
        return T


@dataclass(frozen=True)
class JointNode:
    """One joint of a body.

    Attributes:
        name: the joint's name in the file.
        type: ``"revolute"`` (URDF revolute and continuous, MJCF hinge), ``"prismatic"``
            (URDF prismatic, MJCF slide), or the file's own word for a type the model does not
            cover (``"floating"``, ``"planar"``, ``"free"``, ``"ball"``).
        axis: unit axis in the body frame (after the body's earlier joints).
        pos: the axis's anchor point in the body frame (MJCF ``pos``; URDF: 0).
        ref: the joint value at which the body sits at its origin (MJCF ``ref``; URDF: 0).
        limits: (lower, upper) in rad or m, or None (continuous, unlimited).
        velocity_limit: rad/s or m/s (URDF ``<limit velocity>``), or None.
        effort_limit: N m or N (URDF ``<limit effort>``, MJCF actuator force range), or None.
        damping: viscous damping (N m s/rad or N s/m).
        armature: reflected rotor inertia (kg m² or kg), MJCF only.
    """

    name: str
    type: str
    axis: Vec3 = (0.0, 0.0, 1.0)
    pos: Vec3 = (0.0, 0.0, 0.0)
    ref: float = 0.0
    limits: tuple[float, float] | None = None
    velocity_limit: float | None = None
    effort_limit: float | None = None
    damping: float = 0.0
    armature: float = 0.0


@dataclass(frozen=True)
class BodyNode:
    """A rigid body (a URDF link, an MJCF body).

    Attributes:
        name: the body's name.
        parent: the parent body's name, or None when it hangs from the world.
        origin: the body frame in the parent's frame, with its joints at ``ref``.
        joints: the joints between the parent and this body, in the file's order (none: fixed).
        mass: kg (0 for a massless frame).
        com: the centre of mass in the body frame.
        inertia: the rotational inertia about the centre of mass, body-frame axes, 3x3.
        frames: named frames fixed to the body (MJCF sites), each in the body frame.
    """

    name: str
    parent: str | None
    origin: Frame = Frame()
    joints: tuple[JointNode, ...] = ()
    mass: float = 0.0
    com: Vec3 = (0.0, 0.0, 0.0)
    inertia: Mat3 = ((0.0, 0.0, 0.0), (0.0, 0.0, 0.0), (0.0, 0.0, 0.0))
    frames: Mapping[str, Frame] = field(default_factory=dict)


@dataclass(frozen=True)
class Description:
    """A URDF's or an MJCF's kinematic tree.

    Attributes:
        kind: ``"urdf"`` or ``"mjcf"``.
        path: where it was read from.
        sha256: the SHA-256 of the file's bytes (the cache key covers it).
        bodies: every body, each after its parent.
        gravity: the file's gravity (MJCF ``<option gravity>``), or None (URDF has none).
        closed: names of constraints that close a loop (MJCF ``<equality>`` connect/weld/joint
            between bodies), for the robot-file check to refuse when they touch the path.
        constraints: each of those constraints as (name, the bodies it ties, the joints it
            couples); an empty body and joint list means "unknown: treat as touching the path".
    """

    kind: str
    path: str
    sha256: str
    bodies: tuple[BodyNode, ...]
    gravity: Vec3 | None = None
    closed: tuple[str, ...] = ()
    constraints: tuple[tuple[str, tuple[str, ...], tuple[str, ...]], ...] = ()

    def body(self, name: str) -> BodyNode:
        """The body called ``name`` (KeyError naming the bodies there are)."""
        for b in self.bodies:
            if b.name == name:
                return b
        raise KeyError(f"no body {name!r}; bodies are {[b.name for b in self.bodies]}")

    @property
    def joints(self) -> dict[str, tuple[str, JointNode]]:
        """Joint name -> (its body's name, the joint)."""
        return {j.name: (b.name, j) for b in self.bodies for j in b.joints}

    def world_poses(self, q: Mapping[str, float] | None = None) -> dict[str, np.ndarray]:
        """Every body's 4x4 pose in the world at joint values ``q`` (missing joints at ``ref``).

        The plain-NumPy reading of the convention above, for tests and tools (the model itself
        is built by :mod:`symbolic.spatial`).
        """
        q = dict(q or {})
        poses: dict[str, np.ndarray] = {}
        for b in self.bodies:
            T = (poses[b.parent] if b.parent is not None else np.eye(4)) @ b.origin.matrix()
            for j in b.joints:
                T = T @ joint_motion(j, q.get(j.name, j.ref))
            poses[b.name] = T
        return poses


def joint_motion(joint: JointNode, value: float) -> np.ndarray:
    """The 4x4 motion M_j of a revolute or prismatic joint at ``value`` (see the module docstring)."""
    a = np.asarray(joint.axis, dtype=float)
    d = float(value) - joint.ref
    M = np.eye(4)
    if joint.type == "prismatic":
        M[:3, 3] = a * d
        return M
    if joint.type != "revolute":
        raise ValueError(f"joint {joint.name!r} of type {joint.type!r} has no motion in the model")
    K = np.array([[0.0, -a[2], a[1]], [a[2], 0.0, -a[0]], [-a[1], a[0], 0.0]])
    R = np.eye(3) + math.sin(d) * K + (1 - math.cos(d)) * (K @ K)
    p = np.asarray(joint.pos, dtype=float)
    M[:3, :3] = R
    M[:3, 3] = p - R @ p
    return M


def rotation_from_quat(quat: Sequence[float]) -> np.ndarray:
    """The rotation matrix of a (w, x, y, z) quaternion, normalised first."""
    w, x, y, z = (float(v) for v in quat)
    s = w * w + x * x + y * y + z * z
    if not s > 0 or not math.isfinite(s):
        raise ValueError(f"quaternion {tuple(quat)} has no direction")
    w, x, y, z = (v / math.sqrt(s) for v in (w, x, y, z))
    return np.array(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
            [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
            [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)],
        ]
    )


def quat_from_rpy(roll: float, pitch: float, yaw: float) -> Quat:
    """URDF's rpy (fixed axes x, then y, then z: R = Rz(yaw) Ry(pitch) Rx(roll)) as a quaternion."""
    cr, sr = math.cos(roll / 2), math.sin(roll / 2)
    cp, sp = math.cos(pitch / 2), math.sin(pitch / 2)
    cy, sy = math.cos(yaw / 2), math.sin(yaw / 2)
    return (
        cr * cp * cy + sr * sp * sy,
        sr * cp * cy - cr * sp * sy,
        cr * sp * cy + sr * cp * sy,
        cr * cp * sy - sr * sp * cy,
    )


def quat_from_matrix(R: np.ndarray) -> Quat:
    """A unit (w, x, y, z) quaternion of a rotation matrix, w ≥ 0 (Shepperd's method)."""
    R = np.asarray(R, dtype=float)
    tr = R[0, 0] + R[1, 1] + R[2, 2]
    if tr > 0:
        s = 2 * math.sqrt(1 + tr)
        q = (s / 4, (R[2, 1] - R[1, 2]) / s, (R[0, 2] - R[2, 0]) / s, (R[1, 0] - R[0, 1]) / s)
    elif R[0, 0] > R[1, 1] and R[0, 0] > R[2, 2]:
        s = 2 * math.sqrt(1 + R[0, 0] - R[1, 1] - R[2, 2])
        q = ((R[2, 1] - R[1, 2]) / s, s / 4, (R[0, 1] + R[1, 0]) / s, (R[0, 2] + R[2, 0]) / s)
    elif R[1, 1] > R[2, 2]:
        s = 2 * math.sqrt(1 + R[1, 1] - R[0, 0] - R[2, 2])
        q = ((R[0, 2] - R[2, 0]) / s, (R[0, 1] + R[1, 0]) / s, s / 4, (R[1, 2] + R[2, 1]) / s)
    else:
        s = 2 * math.sqrt(1 + R[2, 2] - R[0, 0] - R[1, 1])
        q = ((R[1, 0] - R[0, 1]) / s, (R[0, 2] + R[2, 0]) / s, (R[1, 2] + R[2, 1]) / s, s / 4)
    n = math.sqrt(sum(v * v for v in q))
    sign = -1.0 if q[0] < 0 else 1.0
    return tuple(float(sign * v / n) for v in q)  # type: ignore[return-value]
