"""A description reduced to the root-to-tool chain the model is built on.

Every joint on the path from the world to the tool's body becomes a :class:`Step` (in path
order); every other joint is locked at its ``ref``, and every body is lumped, by the
parallel-axis theorem, into the step frame it is rigidly attached to. A ``[base]`` is added as a
body ``holonomic_base`` with joints base_x (slide x), base_y (slide y) and base_yaw (hinge z) under the
tool's root body.

The step frames satisfy F_k = F_{k−1} · X_k · M_k(q_k) with F_{−1} the world, X_k fixed and
M_k the joint's motion (:func:`symbolic.description.tree.joint_motion`); the tool is the fixed
transform ``tool`` in the last step's frame.
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from typing import TYPE_CHECKING, Sequence

import numpy as np

from ..description.tree import (
    MODELLED_JOINTS,
    BodyNode,
    Description,
    Frame,
    JointNode,
    quat_from_matrix,
    quat_from_rpy,
)
from ..errors import DescriptionError

if TYPE_CHECKING:
    from .spec import Base

__all__ = ["BASE_BODY", "Reduced", "Step", "reduce_description"]

#: The body a [base] adds (joints base_x, base_y, base_yaw); URDFs often have a link "base".
BASE_BODY = "holonomic_base"

Vec3 = tuple[float, float, float]
Mat3 = tuple[Vec3, Vec3, Vec3]


@dataclass(frozen=True)
class Step:
    """One joint of the path, its fixed transform from the previous step's frame, and the inertia it carries.

    ``mass``, ``com`` and ``inertia`` (about the centre of mass, in this step's frame F_k) are
    the lumped totals of every body rigidly attached to F_k.
    """

    joint: JointNode
    X: Frame
    mass: float
    com: Vec3
    inertia: Mat3
    bodies: tuple[str, ...]


@dataclass(frozen=True)
class Reduced:
    """The root-to-tool chain: steps in path order, the q order, the tool frame, what was locked."""

    steps: tuple[Step, ...]
    q_index: tuple[int, ...]  # q position of each step
    tool: Frame  # in the last step's frame
    locked: tuple[str, ...]
    description: Description  # with the [base] added, if any

    @property
    def q_names(self) -> tuple[str, ...]:
        names = [""] * len(self.steps)
        for step, i in zip(self.steps, self.q_index):
            names[i] = step.joint.name
        return tuple(names)

    def scaled(self, factor: float) -> "Reduced":
        """Every mass and inertia scaled by ``factor``."""
        steps = tuple(
            replace(s, mass=s.mass * factor, inertia=tuple(tuple(v * factor for v in r) for r in s.inertia))  # type: ignore[arg-type]
            for s in self.steps
        )
        return replace(self, steps=steps)

    def with_tool_offset(self, offset: Sequence[float]) -> "Reduced":
        """The tool moved by ``offset`` in its own frame."""
        T = self.tool.matrix() @ _translation(offset)
        return replace(self, tool=_frame(T))


def _translation(p: Sequence[float]) -> np.ndarray:
    T = np.eye(4)
    T[:3, 3] = [float(v) for v in p]
    return T


def _frame(T: np.ndarray) -> Frame:
    return Frame(tuple(float(v) for v in T[:3, 3]), quat_from_matrix(T[:3, :3]))  # type: ignore[arg-type]


def _listing(names: Sequence[str], limit: int = 25) -> str:
    shown = ", ".join(repr(n) for n in names[:limit])
    return f"[{shown}{', ...' if len(names) > limit else ''}] ({len(names)})"


def with_base(desc: Description, root: str, base: "Base", source: str) -> Description:
    """``desc`` with a holonomic base body under its body ``root`` (see the module docstring)."""
    taken = sorted({"base_x", "base_y", "base_yaw"} & set(desc.joints))
    if taken:
        raise DescriptionError(
            f"{source}: the description already has the joints {taken}; a description with its own base joints "
            "needs no [base] (remove the [base] table and list its joints under velocity)"
        )
    if any(b.name == BASE_BODY for b in desc.bodies):
        raise DescriptionError(
            f"{source}: the description already has a body named {BASE_BODY!r}, the name [base] gives the base it adds"
        )
    joints = (
        JointNode("base_x", "prismatic", (1.0, 0.0, 0.0), limits=None),
        JointNode("base_y", "prismatic", (0.0, 1.0, 0.0), limits=None),
        JointNode("base_yaw", "revolute", (0.0, 0.0, 1.0), limits=None),
    )
    node = BodyNode(BASE_BODY, None, Frame(), joints, base.mass, base.com, base.inertia)  # type: ignore[arg-type]
    mount = Frame(base.mount, quat_from_rpy(*base.rpy)).matrix()
    bodies = [node]
    for b in desc.bodies:
        if b.name == root:
            b = replace(b, parent=BASE_BODY, origin=_frame(mount @ b.origin.matrix()))
        bodies.append(b)
    return replace(desc, bodies=tuple(bodies))


def _tool_body(desc: Description, tool: str, source: str) -> tuple[str, np.ndarray]:
    """The body the tool is fixed to and the tool frame in that body's frame."""
    for b in desc.bodies:
        if b.name == tool:
            return b.name, np.eye(4)
    for b in desc.bodies:
        if tool in b.frames:
            return b.name, b.frames[tool].matrix()
    sites = [f for b in desc.bodies for f in b.frames]
    raise DescriptionError(
        f"{source}: tool {tool!r} is not a body, link or site of {desc.path}; bodies are "
        f"{_listing([b.name for b in desc.bodies])}" + (f", sites are {_listing(sites)}" if sites else "")
    )


def reduce_description(
    desc: Description, tool: str, velocity: Sequence[str], base: "Base | None", source: str
) -> Reduced:
    """Reduce ``desc`` to the chain from the world to ``tool`` (see the module docstring).

    Raises:
        DescriptionError: an unknown tool or joint, a velocity joint off the path, a joint type
            that is not modelled on the path, a closed chain, a chain with no joint or with a
            joint that moves no mass (H singular).
    """
    from .spec import MAX_PATH_JOINTS

    parents = {b.name: b.parent for b in desc.bodies}
    tool_body, tool_in_body = _tool_body(desc, tool, source)
    path_bodies = [tool_body]
    while parents[path_bodies[-1]] is not None:
        path_bodies.append(parents[path_bodies[-1]])  # type: ignore[arg-type]
    path_bodies.reverse()
    if base is not None:
        desc = with_base(desc, path_bodies[0], base, source)
        parents = {b.name: b.parent for b in desc.bodies}
        path_bodies.insert(0, BASE_BODY)
    on_path = set(path_bodies)
    steps: list[dict] = []
    attach: dict[str, tuple[int, np.ndarray]] = {}
    locked: list[str] = []
    for b in desc.bodies:
        k, T = attach[b.parent] if b.parent is not None else (-1, np.eye(4))
        T = T @ b.origin.matrix()
        if b.name in on_path:
            for j in b.joints:
                if j.type not in MODELLED_JOINTS:
                    raise DescriptionError(
                        f"{source}: joint {j.name!r} on the path to the tool is of type {j.type!r}; the model covers "
                        "revolute (URDF revolute, continuous; MJCF hinge) and prismatic (slide) joints. Floating, "
                        "free, planar, ball and spherical joints are refused: describe a mobile base as slide x, "
                        "slide y, hinge z, or add a [base] to a fixed-base arm"
                    )
                steps.append({"joint": j, "X": T, "mass": 0.0, "mc": np.zeros(3), "I": np.zeros((3, 3)), "bodies": []})
                T = np.eye(4)
                k = len(steps) - 1
        else:
            locked += [j.name for j in b.joints]
        attach[b.name] = (k, T)
        if b.mass > 0 or np.any(np.asarray(b.inertia)):
            if k < 0:
                continue  # fixed to the world: no joint moves it
            R, p = T[:3, :3], T[:3, 3]
            s = steps[k]
            c = p + R @ np.asarray(b.com, dtype=float)
            s["mass"] += b.mass
            s["mc"] += b.mass * c
            s["I"] += R @ np.asarray(b.inertia, dtype=float) @ R.T + b.mass * (c @ c * np.eye(3) - np.outer(c, c))
            s["bodies"].append(b.name)
    if not steps:
        raise DescriptionError(f"{source}: no joint moves the tool {tool!r} (every body on its path is fixed)")
    _check_constraints(desc, attach, [s["joint"].name for s in steps], source)
    if attach[tool_body][0] != len(steps) - 1:
        raise AssertionError("the tool's body must be attached to the last step")
    if len(steps) > MAX_PATH_JOINTS:
        raise DescriptionError(
            f"{source}: the path to the tool has {len(steps)} joints; the model covers at most {MAX_PATH_JOINTS}"
        )
    path_names = [s["joint"].name for s in steps]
    all_joints = desc.joints
    for name in velocity:
        if name not in all_joints:
            raise DescriptionError(
                f"{source}: velocity joint {name!r} is not a joint of {desc.path}; joints are {_listing(list(all_joints))}"
            )
        if name not in path_names:
            raise DescriptionError(
                f"{source}: velocity joint {name!r} is not on the path from the root to the tool {tool!r}; "
                f"the path's joints are {_listing(path_names)}"
            )
    if len(velocity) == len(path_names):
        raise DescriptionError(
            f"{source}: every joint on the path is a velocity joint; the combined scheme needs at least one "
            f"torque-controlled joint (path: {_listing(path_names)})"
        )
    order = list(velocity) + [n for n in path_names if n not in velocity]
    q_index = tuple(order.index(n) for n in path_names)
    out = []
    for s in steps:
        m = s["mass"]
        if m > 0:
            c = s["mc"] / m
            I = s["I"] - m * (c @ c * np.eye(3) - np.outer(c, c))
        else:
            c, I = np.zeros(3), s["I"]
        I = (I + I.T) / 2
        out.append(
            Step(
                joint=s["joint"],
                X=_frame(s["X"]),
                mass=float(m),
                com=tuple(float(v) for v in c),  # type: ignore[arg-type]
                inertia=tuple(tuple(float(v) for v in r) for r in I),  # type: ignore[arg-type]
                bodies=tuple(s["bodies"]),
            )
        )
    reduced = Reduced(tuple(out), q_index, _frame(attach[tool_body][1] @ tool_in_body), tuple(locked), desc)
    _check_every_joint_moves_mass(reduced, source)
    return reduced


def _check_constraints(desc: Description, attach: dict[str, tuple[int, np.ndarray]], path_joints: list[str], source: str) -> None:
    """Refuse a constraint that closes a loop through the path; allow one among locked bodies.

    After locking, every body is rigid with one step frame (or the world). A connect or weld
    between bodies rigid with the same frame changes nothing (a gripper's four-bar linkage, its
    joints locked); between different frames it closes a loop through the path's joints. A
    joint equality that couples a path joint is refused too.
    """
    known = {c[0] for c in desc.constraints}
    unknown = [name for name in desc.closed if name not in known]
    bad = list(unknown)
    for name, bodies, joints in desc.constraints:
        if not bodies and not joints:
            bad.append(name)
        elif joints and any(j in path_joints for j in joints):
            bad.append(name)
        elif bodies and len({attach[b][0] if b in attach else -1 for b in bodies}) > 1:
            bad.append(name)
    if bad:
        raise DescriptionError(
            f"{source}: {desc.path} has constraints that close a loop through the path to the tool "
            f"({', '.join(bad)}); the model covers open chains only (remove those <equality> elements or make them "
            "inactive; constraints among locked, off-path bodies are allowed)"
        )


def _check_every_joint_moves_mass(reduced: Reduced, source: str) -> None:
    """Refuse a joint beyond which nothing has mass or inertia about its axis (H singular), at ref."""
    steps = reduced.steps
    # Composite inertia of everything beyond each step, in the step's frame, at the joints' ref.
    M, mc, I = 0.0, np.zeros(3), np.zeros((3, 3))  # about the step frame's origin
    for k in range(len(steps) - 1, -1, -1):
        s = steps[k]
        c = np.asarray(s.com)
        M_k = M + s.mass
        mc_k = mc + s.mass * c
        I_k = I + np.asarray(s.inertia) + s.mass * (c @ c * np.eye(3) - np.outer(c, c))
        a = np.asarray(s.joint.axis, dtype=float)
        p = np.asarray(s.joint.pos, dtype=float)
        scale = max(1.0, M_k, float(np.trace(I_k)))
        if s.joint.type == "prismatic":
            moved = M_k
        else:  # inertia about the joint axis through its anchor p
            c_k = mc_k / M_k if M_k > 0 else np.zeros(3)
            d = c_k - p
            I_p = I_k - M_k * (c_k @ c_k * np.eye(3) - np.outer(c_k, c_k)) + M_k * (d @ d * np.eye(3) - np.outer(d, d))
            moved = float(a @ I_p @ a)
        if not moved > 1e-12 * scale:
            raise DescriptionError(
                f"{source}: joint {s.joint.name!r} moves no mass{'' if s.joint.type == 'prismatic' else ' or inertia about its axis'} "
                "(every body beyond it is massless), so H is singular; give the bodies beyond it an <inertial>"
            )
        if k == 0:
            break
        # Move the composite into the previous step's frame: F_{k-1} -> F_k is X_k · M_k(ref) = X_k.
        T = steps[k].X.matrix()
        R, t = T[:3, :3], T[:3, 3]
        c_k = mc_k / M_k if M_k > 0 else np.zeros(3)
        Ic = I_k - M_k * (c_k @ c_k * np.eye(3) - np.outer(c_k, c_k))  # about the composite COM
        c_new = t + R @ c_k
        M, mc = M_k, M_k * c_new
        I = R @ Ic @ R.T + M_k * (c_new @ c_new * np.eye(3) - np.outer(c_new, c_new))
