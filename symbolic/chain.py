"""The planar kinematic chain of platform + arm, written once for any backend.

q = [x, y, yaw, q1 … qk]. The platform centre is at (x, y) with heading yaw; the arm base
sits at ``mount`` in the platform frame; link i points along the absolute angle
φ_i = yaw + q1 + … + qi, its centre of mass at ``com`` along it and its end ``length`` away.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Sequence

from .backend import Backend
from .robot import RobotSpec

__all__ = ["Body", "Chain", "chain"]


@dataclass(frozen=True)
class Body:
    """A rigid body of the chain: its centre of mass in the world plane and its absolute angle.

    ``angle_joints`` lists the joints whose angles add up to the body's absolute angle,
    so its angular velocity is the sum of those joint speeds.
    """

    name: str
    mass: Any
    inertia: Any
    com: tuple[Any, Any]
    angle_joints: tuple[int, ...]


@dataclass(frozen=True)
class Chain:
    """Bodies, joint positions and the tool point of a robot, as backend expressions."""

    bodies: tuple[Body, ...]
    joints: tuple[tuple[Any, Any], ...]  # arm joint axes in the world plane, base to tip
    tool: tuple[Any, Any]
    angles: tuple[Any, ...]  # absolute link angles φ_i


def chain(spec: RobotSpec, q: Sequence[Any], b: Backend) -> Chain:
    """Evaluate the chain of ``spec`` at joint positions ``q`` with backend ``b``."""
    if len(q) != spec.n:
        raise ValueError(f"chain of {spec.name!r} needs {spec.n} joint positions, got {len(q)}")
    x, y, yaw = q[0], q[1], q[2]
    c, s = b.cos(yaw), b.sin(yaw)
    mx, my = (b.const(v) for v in spec.platform.mount)
    bodies = [
        Body("platform", b.const(spec.platform.mass), b.const(spec.platform.inertia), (x, y), (2,))
    ]
    px, py = x + c * mx - s * my, y + s * mx + c * my
    joints = []
    angles = []
    phi = yaw
    for i, link in enumerate(spec.arm):
        phi = phi + q[3 + i]
        cp, sp = b.cos(phi), b.sin(phi)
        joints.append((px, py))
        angles.append(phi)
        com = b.const(link.com)
        bodies.append(
            Body(
                f"link{i + 1}",
                b.const(link.mass),
                b.const(link.inertia),
                (px + com * cp, py + com * sp),
                tuple(range(2, 4 + i)),
            )
        )
        length = b.const(link.length)
        px, py = px + length * cp, py + length * sp
    return Chain(tuple(bodies), tuple(joints), (px, py), tuple(angles))
