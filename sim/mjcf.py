"""The MuJoCo plant of a robot file: MJCF written from a :class:`~symbolic.RobotSpec`.

One body carries the platform and its three joints (slide ``x`` along world x, slide ``y``
along world y, hinge ``yaw`` about z, in that order, so MuJoCo's qpos is the project's
q = [x, y, yaw, q1 … qk] entry for entry); each arm link is a child body at the previous
link's end (the first at ``mount``) with a hinge ``q<i>`` about z. Every body has an explicit
``<inertial>``: mass at ``com`` along the link, and a diagonal inertia whose z entry is the
robot file's ``inertia`` (about the centre of mass); the x and y entries never enter planar
motion and are set to I/2 so MuJoCo's triangle inequality (A + B ≥ C) holds exactly.

With these joint types and axes MuJoCo's ``qM``, ``qfrc_bias`` and the ``tool`` site's Jacobian
are the Lagrangian model's H, C q̇ + g and J (checked against Pinocchio and the CasADi model in
``tests/test_cross_validation_oracles.py``).

Names in the model (for actuators, sensors and scenarios):

- joints ``x``, ``y``, ``yaw``, ``q1`` … ``qk`` (see :func:`joint_names`);
- bodies ``platform``, ``link1`` … ``linkk``; geoms ``platform``, ``link1`` … ``linkk``;
- sites ``platform_center``, ``seg1_end`` … ``segk_end`` and ``tool`` (= ``segk_end``).
"""

from __future__ import annotations

import math
import xml.etree.ElementTree as ET
from dataclasses import dataclass, fields
from pathlib import Path
from typing import TYPE_CHECKING, Any, Sequence

import numpy as np
from numpy.typing import ArrayLike, NDArray

from symbolic.codegen import safe_label
from symbolic.errors import ScenarioError, StateError
from symbolic.robot import RobotSpec, load_robot
from numeric.state import as_state

if TYPE_CHECKING:  # MuJoCo is imported only by the functions that need it.
    import mujoco

__all__ = [
    "ARM_COLLISION_BIT",
    "MjcfExtras",
    "build_model",
    "get_state",
    "joint_names",
    "mjcf_xml",
    "set_state",
    "site_names",
    "warning_counts",
]

#: contype bit the arm's collision geoms carry when ``arm_collisions=True``. An obstacle
#: touches the arm when its ``conaffinity`` has this bit set (``contype="0" conaffinity="1"``).
#: The arm geoms' own conaffinity is 0, so links never collide with each other: a planar arm's
#: links sit at different heights in reality and pass over one another.
ARM_COLLISION_BIT = 1

_LINK_RADIUS = 0.02  # m, drawing and collision radius of the link capsules
_PLATFORM_HALF_HEIGHT = 0.1  # m, drawing only: motion is planar


@dataclass(frozen=True)
class MjcfExtras:
    """XML snippets that a scenario adds to the robot's model.

    Each field is a tuple of MJCF snippets (one or more elements each) appended to the section
    of that name, after the robot's own elements. Names the robot uses (joints, bodies, sites;
    see the module docstring) may be referred to; do not reuse them.

    Example, a wall the arm may hit and a torque motor on q1::

        extras = MjcfExtras(
            worldbody=('<geom name="wall" type="box" pos="1 0 0" size="0.05 1 0.3" '
                       'contype="0" conaffinity="1"/>',),
            actuator=('<motor name="tau1" joint="q1"/>',),
        )
        model = build_model(spec, extras=extras, arm_collisions=True)

    Attributes:
        worldbody: bodies, geoms, sites, lights placed in the world (walls, obstacles, targets).
        asset: textures, materials, meshes.
        contact: ``<pair>`` / ``<exclude>`` elements.
        equality: equality constraints.
        actuator: actuators (the robot file's ``max_torque`` is not written: ``ctrlrange`` is
            the scenario's decision).
        sensor: sensors.
    """

    worldbody: tuple[str, ...] = ()
    asset: tuple[str, ...] = ()
    contact: tuple[str, ...] = ()
    equality: tuple[str, ...] = ()
    actuator: tuple[str, ...] = ()
    sensor: tuple[str, ...] = ()

    @classmethod
    def coerce(cls, extras: "MjcfExtras | str | Sequence[str] | None") -> "MjcfExtras":
        """An :class:`MjcfExtras` from itself, a worldbody snippet, or a sequence of them."""
        if extras is None:
            return cls()
        if isinstance(extras, MjcfExtras):
            return extras
        if isinstance(extras, str):
            return cls(worldbody=(extras,) if extras.strip() else ())
        items = tuple(extras)
        if not all(isinstance(s, str) for s in items):
            raise ScenarioError(
                "extras must be an MjcfExtras, an XML snippet (str) or a sequence of snippets; "
                f"got a sequence holding {sorted({type(s).__name__ for s in items})}"
            )
        return cls(worldbody=items)


def joint_names(robot: "RobotSpec | str") -> tuple[str, ...]:
    """The model's joint names in qpos/qvel order: the project's q order, ``x, y, yaw, q1 … qk``."""
    return load_robot(robot).joint_names


def site_names(robot: "RobotSpec | str") -> tuple[str, ...]:
    """The model's sites: ``platform_center``, ``seg1_end`` … ``segk_end``, ``tool``."""
    spec = load_robot(robot)
    return ("platform_center",) + tuple(f"seg{i + 1}_end" for i in range(spec.nt)) + ("tool",)


def _f(x: float) -> str:
    # repr is the shortest text that reads back as the same double, so MuJoCo's model holds
    # exactly the robot file's numbers (the cross-validation asks for 1e-9 relative agreement).
    return repr(float(x))


def _v(*xs: float) -> str:
    return " ".join(_f(x) for x in xs)


def _append_snippets(parent: ET.Element, snippets: Sequence[str], section: str) -> None:
    for k, snippet in enumerate(snippets):
        try:
            wrapper = ET.fromstring(f"<extras>{snippet}</extras>")
        except ET.ParseError as exc:
            raise ScenarioError(
                f"extras.{section}[{k}] is not well-formed XML ({exc}): {snippet[:80]!r}"
            ) from None
        parent.extend(list(wrapper))


def mjcf_xml(
    robot: "RobotSpec | str",
    *,
    timestep: float = 0.001,
    extras: "MjcfExtras | str | Sequence[str] | None" = None,
    damping: bool = True,
    limits: bool = True,
    arm_collisions: bool = False,
) -> str:
    """Write the MJCF of a robot file.

    Args:
        robot: a :class:`RobotSpec`, a shipped robot's name or a robot file's path.
        timestep: integration step in seconds (> 0).
        extras: scenario elements: an :class:`MjcfExtras`, or worldbody snippet(s) as a string
            or a sequence of strings (walls, obstacles, targets).
        damping: write each link's ``damping`` as joint damping. ``False`` gives the
            conservative model that H, C, g describe (the oracles use it); damping never
            enters ``qM`` or ``qfrc_bias``, only ``qfrc_passive``.
        limits: write the links' ``limits`` as joint ranges (soft limit constraints).
        arm_collisions: give the link capsules contype :data:`ARM_COLLISION_BIT` so obstacles
            with that conaffinity bit collide with them. Off: no geom of the robot collides.

    Returns:
        The MJCF text.

    Raises:
        ScenarioError: a non-positive timestep or an extras snippet that is not XML.
    """
    spec = load_robot(robot)
    if not (math.isfinite(timestep) and timestep > 0):
        raise ScenarioError(f"timestep must be a finite number of seconds > 0, got {timestep!r}")
    more = MjcfExtras.coerce(extras)

    # Attribute values are escaped by ElementTree; comments are not (a "-->" in a path would end
    # one, and XML forbids "--" in them), so the comment names the file only by its safe label
    # with no "--", and the content hash.
    source_label = safe_label(Path(spec.source).name).replace("-", "_")
    root = ET.Element("mujoco", model=spec.name)
    root.append(
        ET.Comment(
            f" written by sim.mjcf from {source_label} (content hash {spec.content_hash[:16]}); "
            "regenerate rather than edit "
        )
    )
    # Every robot body has an explicit <inertial>, which "auto" uses and the drawing geoms
    # never add to; bodies that scenarios add without one still get mass from their geoms.
    # Radians, as in the robot file.
    ET.SubElement(root, "compiler", angle="radian", inertiafromgeom="auto", autolimits="true")
    # implicitfast integrates joint damping and actuator velocity gains (the platform's stiff
    # velocity servos) implicitly, so they stay stable at a 1 ms step where Euler would need a
    # far smaller one; it drops only the Coriolis part of the velocity derivative, which keeps
    # the cost of Euler and is MuJoCo's recommended default for this reason.
    option = ET.SubElement(
        root, "option", timestep=_f(timestep), gravity=_v(*spec.gravity), integrator="implicitfast"
    )
    # No flag has to be changed for a warning-free run (tests step the model and check
    # data.warning); the element is written so scenarios can see where flags live. Energy is
    # enabled because it is free here and lets simulations report energy drift.
    ET.SubElement(option, "flag", energy="enable")

    visual = ET.SubElement(root, "visual")
    ET.SubElement(visual, "global", offwidth="1280", offheight="960")
    asset = ET.SubElement(root, "asset")
    ET.SubElement(asset, "texture", name="grid", type="2d", builtin="checker", width="512", height="512",
                  rgb1="0.85 0.85 0.85", rgb2="0.75 0.75 0.75")
    ET.SubElement(asset, "material", name="grid", texture="grid", texrepeat="8 8", reflectance="0.05")
    _append_snippets(asset, more.asset, "asset")

    world = ET.SubElement(root, "worldbody")
    ET.SubElement(world, "light", name="sun", pos="0 0 4", dir="0 0 -1", directional="true")
    floor_z = -(2 * _PLATFORM_HALF_HEIGHT + _LINK_RADIUS)
    # The floor is drawn only: the platform moves on its joints, not on wheels.
    ET.SubElement(world, "geom", name="floor", type="plane", size="10 10 0.1", pos=_v(0, 0, floor_z),
                  material="grid", contype="0", conaffinity="0")

    plat = spec.platform
    body = ET.SubElement(world, "body", name="platform", pos="0 0 0")
    # Slides first: the body frame is still unrotated when they are applied, so their axes
    # are the world's x and y and the yaw hinge turns about the moved platform centre.
    ET.SubElement(body, "joint", name="x", type="slide", axis="1 0 0")
    ET.SubElement(body, "joint", name="y", type="slide", axis="0 1 0")
    ET.SubElement(body, "joint", name="yaw", type="hinge", axis="0 0 1")
    ET.SubElement(body, "inertial", pos="0 0 0", mass=_f(plat.mass),
                  diaginertia=_v(plat.inertia / 2, plat.inertia / 2, plat.inertia))
    ET.SubElement(body, "geom", name="platform", type="cylinder",
                  size=_v(plat.radius, _PLATFORM_HALF_HEIGHT),
                  pos=_v(0, 0, -(_PLATFORM_HALF_HEIGHT + _LINK_RADIUS)),
                  rgba="0.3 0.4 0.6 1", contype="0", conaffinity="0")
    # A mark at the front shows the heading when the model is drawn.
    ET.SubElement(body, "geom", name="heading", type="box", size=_v(0.04, 0.02, 0.01),
                  pos=_v(0.8 * plat.radius, 0, -_LINK_RADIUS + 0.01),
                  rgba="0.9 0.9 0.2 1", contype="0", conaffinity="0")
    ET.SubElement(body, "site", name="platform_center", pos="0 0 0", size="0.015")

    parent, pos = body, plat.mount
    arm_contype = str(ARM_COLLISION_BIT) if arm_collisions else "0"
    for i, link in enumerate(spec.arm, start=1):
        child = ET.SubElement(parent, "body", name=f"link{i}", pos=_v(pos[0], pos[1], 0.0))
        joint = ET.SubElement(child, "joint", name=f"q{i}", type="hinge", axis="0 0 1",
                              armature=_f(link.armature))
        if damping and link.damping:
            joint.set("damping", _f(link.damping))
        if limits and link.limits is not None:
            joint.set("range", _v(*link.limits))
        ET.SubElement(child, "inertial", pos=_v(link.com, 0, 0), mass=_f(link.mass),
                      diaginertia=_v(link.inertia / 2, link.inertia / 2, link.inertia))
        ET.SubElement(child, "geom", name=f"link{i}", type="capsule",
                      fromto=_v(0, 0, 0, link.length, 0, 0), size=_f(_LINK_RADIUS),
                      rgba="0.8 0.35 0.2 1", contype=arm_contype, conaffinity="0")
        ET.SubElement(child, "site", name=f"seg{i}_end", pos=_v(link.length, 0, 0), size="0.012")
        if i == spec.nt:
            ET.SubElement(child, "site", name="tool", pos=_v(link.length, 0, 0), size="0.018",
                          rgba="0.1 0.8 0.1 1")
        parent, pos = child, (link.length, 0.0)
    _append_snippets(world, more.worldbody, "worldbody")

    for section in ("contact", "equality", "actuator", "sensor"):
        snippets = getattr(more, section)
        if snippets:
            _append_snippets(ET.SubElement(root, section), snippets, section)

    ET.indent(root)
    return ET.tostring(root, encoding="unicode") + "\n"


def build_model(robot: "RobotSpec | str", **kw: Any) -> "mujoco.MjModel":
    """Compile :func:`mjcf_xml` (same keywords) into a ``mujoco.MjModel``.

    Compile through this function rather than from the XML text: MuJoCo's compiler takes an
    inertial frame within 1e-6 m of its body frame to be the body frame itself
    (``body_sameframe``) and then ignores ``ipos``, so a link whose ``com`` is, say, 1e-7 m
    would lose its offset. Here every link body whose ``com`` is not exactly 0 is marked as
    sharing only the body's orientation, so its ``ipos`` is always used and the plant is
    exactly the robot file.
    """
    import mujoco

    spec = load_robot(robot)
    model = mujoco.MjModel.from_xml_string(mjcf_xml(spec, **kw))
    for i in range(1, spec.nt + 1):
        b = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, f"link{i}")
        if model.body_ipos[b].any():
            # The inertial frame's axes are the body's (diaginertia, no iquat); only its origin differs.
            model.body_sameframe[b] = mujoco.mjtSameFrame.mjSAMEFRAME_BODYROT
    return model


def _robot_addresses(model: "mujoco.MjModel") -> tuple[NDArray[np.intp], NDArray[np.intp]]:
    """qpos and qvel addresses of x, y, yaw, q1 … (extras may add joints after them)."""
    import mujoco

    names = ["x", "y", "yaw"]
    while mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, f"q{len(names) - 2}") >= 0:
        names.append(f"q{len(names) - 2}")
    ids = [mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, name) for name in names]
    if min(ids) < 0 or len(names) == 3:
        raise StateError("this MuJoCo model has no robot joints x, y, yaw, q1 …; build it with sim.mjcf")
    return model.jnt_qposadr[ids], model.jnt_dofadr[ids]


def _state_vector(value: ArrayLike, n: int, what: str) -> NDArray[np.float64]:
    return as_state(value, n, what, finite=True)


def set_state(
    model: "mujoco.MjModel",
    data: "mujoco.MjData",
    q: ArrayLike,
    dq: ArrayLike | None = None,
    *,
    forward: bool = True,
) -> None:
    """Put the project's state into MuJoCo's ``qpos`` / ``qvel``.

    The robot's joints are found by name, so models with extra joints (free obstacles added
    through :class:`MjcfExtras`) work too; their entries are left as they are.

    Args:
        model, data: a model from :func:`build_model` and its data.
        q: joint positions [x, y, yaw, q1 … qk] (m, m, rad, rad …).
        dq: joint speeds in the same order; ``None`` leaves ``qvel`` unchanged.
        forward: run ``mj_forward`` afterwards, so positions, ``qM`` and ``qfrc_bias`` match.

    Raises:
        StateError: q or dq not a finite 1-D array of the robot's n entries.
    """
    import mujoco

    qadr, vadr = _robot_addresses(model)
    data.qpos[qadr] = _state_vector(q, len(qadr), "q")
    if dq is not None:
        data.qvel[vadr] = _state_vector(dq, len(vadr), "dq")
    if forward:
        mujoco.mj_forward(model, data)


def get_state(model: "mujoco.MjModel", data: "mujoco.MjData") -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """The robot's (q, dq) from MuJoCo's ``qpos`` / ``qvel``, in the project's order (copies)."""
    qadr, vadr = _robot_addresses(model)
    return data.qpos[qadr].copy(), data.qvel[vadr].copy()


def warning_counts(data: "mujoco.MjData") -> dict[str, int]:
    """MuJoCo's warnings that have fired since the data was made or reset, by name (nonzero only)."""
    import mujoco

    out = {}
    for name, w in mujoco.mjtWarning.__members__.items():
        if name == "mjNWARNING":
            continue
        count = int(data.warning[int(w)].number)
        if count:
            out[name] = count
    return out
