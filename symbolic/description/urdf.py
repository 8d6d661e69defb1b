"""A strict URDF reader of our own: links, joints, origins and inertials, nothing else.

A URDF is untrusted input, so it is parsed by ``defusedxml`` with DTDs (and so entities)
forbidden, bounded in size and count, and every number is checked before it reaches the model.
Each refusal is a :class:`~symbolic.errors.DescriptionError` that names the file, the link or
joint, the element and the rule broken.

What is read, and how (see :mod:`.tree` for the conventions filled):

* ``<link>``: its name and ``<inertial>``; the inertia is rotated by the inertial's rpy into the
  link frame, :math:`I_{\\text{link}} = R I R^\\top`. A link without ``<inertial>`` has mass 0.
  ``<visual>``, ``<collision>`` and their meshes are never read or opened, so a ``package://``
  URI that cannot be resolved does not matter.
* ``<joint>``: a child link's body hangs from the parent link at the joint's origin, moved by
  that joint (none for ``fixed``); continuous joints are revolute without limits. ``floating``
  and ``planar`` are kept under their own names for the robot-file check to refuse.
* ``<mimic>`` is not modelled: mimic joints are read as independent joints. They are off the
  tool's path in every robot we ship (a gripper's second finger).
* A fixed joint's ``<axis>`` and ``<limit>`` are ignored: real files write ``<axis xyz="0 0 0">``
  on fixed joints, and nothing moves about it.
* ``lower == upper`` other than 0 is refused: the joint cannot move, so it should be a fixed
  joint with the offset in its origin; reading it as unlimited would be wrong.

``<gazebo>``, ``<transmission>``, ``<material>`` and every other element are ignored; only
``<link>`` and ``<joint>`` children of ``<robot>`` are read (a transmission's ``<joint>`` is not
a joint).
"""

from __future__ import annotations

import math
import re
import reprlib
from pathlib import Path
from typing import Sequence
from xml.etree.ElementTree import Element, ParseError

import defusedxml
import defusedxml.ElementTree as safe_xml
import numpy as np

from ..errors import DescriptionError
from .tree import BodyNode, Description, Frame, JointNode, Mat3, Vec3, quat_from_rpy, rotation_from_quat

__all__ = ["URDF_JOINTS", "read_urdf"]

#: The joint types URDF defines.
URDF_JOINTS = ("revolute", "continuous", "prismatic", "fixed", "floating", "planar")
#: At most this many links and this many joints (the largest robots have a few hundred).
MAX_ELEMENTS = 10_000
MAX_NAME_CHARS = 256
MAX_MASS = 1e6
#: Eigenvalues of an inertia may fall below 0, and the triangle inequality of principal moments
#: fail, by this fraction of the trace: rounding of the printed digits, not a non-physical body.
INERTIA_RTOL = 1e-12

_NUMBER = re.compile(r"[+-]?(?:\d+(?:\.\d*)?|\.\d+)(?:[eE][+-]?\d+)?")
_short = reprlib.Repr()
_short.maxstring = 60
#: A joint as read: (parent link, child link, origin, the joint or None when fixed).
_Placed = tuple[str, str, Frame, JointNode | None]


def read_urdf(path: Path, data: bytes, digest: str) -> Description:
    """Read a URDF's bytes into its kinematic tree.

    Args:
        path: where the bytes were read from (for messages and the description's ``path``).
        data: the file's bytes.
        digest: their SHA-256, hex.

    Returns:
        The tree, bodies ordered depth first from the single root link, parents first.

    Raises:
        DescriptionError: the bytes are not well-formed XML, hold a DTD, are not a ``<robot>``,
            or break a rule above (the message names the link or joint and the rule).
    """
    where = f"URDF {str(path)!r}"
    try:
        root = safe_xml.fromstring(data, forbid_dtd=True)
    except ParseError as exc:
        raise DescriptionError(f"{where} is not well-formed XML: {exc}") from None
    except defusedxml.DefusedXmlException as exc:
        raise DescriptionError(
            f"{where} declares a DTD or an entity ({exc!r}); untrusted XML may have neither"
        ) from None
    if root.tag != "robot":
        raise DescriptionError(
            f"{where}: the root element is <{_short.repr(root.tag)[1:-1]}>; a URDF's root is <robot> "
            "(an MJCF has <mujoco> and must be named .xml)"
        )
    link_elems, joint_elems = root.findall("link"), root.findall("joint")
    for kind, elems in (("link", link_elems), ("joint", joint_elems)):
        if len(elems) > MAX_ELEMENTS:
            raise DescriptionError(
                f"{where} has {len(elems)} <{kind}> elements; at most {MAX_ELEMENTS} are read"
            )
    links: dict[str, BodyNode] = {}
    for elem in link_elems:
        link = _link(elem, where)
        if link.name in links:
            raise DescriptionError(f"{where}: two links are named {link.name!r}; link names must be unique")
        links[link.name] = link
    joints: dict[str, _Placed] = {}
    for elem in joint_elems:
        name, joint = _joint(elem, links, where)
        if name in joints:
            raise DescriptionError(f"{where}: two joints are named {name!r}; joint names must be unique")
        joints[name] = joint
    bodies = _tree(links, joints, where)
    return Description(kind="urdf", path=str(path), sha256=digest, bodies=bodies, gravity=None)


def _link(elem: Element, where: str) -> BodyNode:
    """A link as a root body (parent None): its name and inertial."""
    name = _name(elem, "link", where)
    inertial = elem.find("inertial")
    if inertial is None:
        return BodyNode(name=name, parent=None)
    at = f"{where}: link {name!r} <inertial>"
    xyz, rpy = _origin(inertial.find("origin"), at)
    mass = _floats(_child(inertial, "mass", at), "value", 1, at)[0]
    if not 0.0 <= mass <= MAX_MASS:
        raise DescriptionError(f"{at}: <mass value> is {mass!r} kg; a link's mass is in [0, {MAX_MASS:g}] kg")
    inertia_elem = _child(inertial, "inertia", at)
    ixx, ixy, ixz, iyy, iyz, izz = (
        _floats(inertia_elem, key, 1, at)[0] for key in ("ixx", "ixy", "ixz", "iyy", "iyz", "izz")
    )
    inertia = np.array([[ixx, ixy, ixz], [ixy, iyy, iyz], [ixz, iyz, izz]])
    _check_inertia(inertia, at)
    R = rotation_from_quat(quat_from_rpy(*rpy))
    rotated = R @ inertia @ R.T
    rotated = (rotated + rotated.T) / 2  # exactly symmetric, as the tensor it stands for
    return BodyNode(name=name, parent=None, mass=mass, com=xyz, inertia=_mat3(rotated))


def _check_inertia(inertia: np.ndarray, at: str) -> None:
    """Refuse an inertia that is not positive semi-definite or breaks the triangle inequality.

    (Symmetric it is by construction: a URDF writes each off-diagonal entry once.)
    """
    moments = np.linalg.eigvalsh(inertia)  # ascending
    tol = INERTIA_RTOL * abs(float(np.trace(inertia)))
    if moments[0] < -tol:
        raise DescriptionError(
            f"{at}: <inertia> is not positive semi-definite (principal moments {moments.tolist()}); "
            "a rigid body's inertia has no negative principal moment"
        )
    if moments[0] + moments[1] < moments[2] - tol:
        raise DescriptionError(
            f"{at}: <inertia> breaks the triangle inequality of principal moments "
            f"({moments[0]:g} + {moments[1]:g} < {moments[2]:g}); no rigid body has this inertia"
        )


def _joint(elem: Element, links: dict[str, BodyNode], where: str) -> tuple[str, _Placed]:
    """A joint: its name, and (parent link, child link, origin, the joint or None when fixed)."""
    name = _name(elem, "joint", where)
    at = f"{where}: joint {name!r}"
    kind = elem.get("type")
    if kind not in URDF_JOINTS:
        raise DescriptionError(
            f"{at} has type {_short.repr(kind)}; a URDF joint's type is one of {', '.join(URDF_JOINTS)}"
        )
    parent, child = (_link_ref(elem, role, links, at) for role in ("parent", "child"))
    xyz, rpy = _origin(elem.find("origin"), at)
    origin = Frame(xyz, quat_from_rpy(*rpy))
    if kind == "fixed":
        return name, (parent, child, origin, None)
    axis: Vec3 = (1.0, 0.0, 0.0)
    if kind != "floating":
        axis_elem = elem.find("axis")
        if axis_elem is not None:
            a = _floats(axis_elem, "xyz", 3, at)
            norm = math.sqrt(sum(v * v for v in a))
            if norm == 0.0:
                raise DescriptionError(f"{at}: <axis xyz> is zero; a {kind} joint needs a direction")
            axis = (a[0] / norm, a[1] / norm, a[2] / norm)
    limits: tuple[float, float] | None = None
    effort = velocity = 0.0
    limit = elem.find("limit")
    if limit is not None:
        lower, upper, effort, velocity = (
            _floats(limit, key, 1, at, default=(0.0,))[0] for key in ("lower", "upper", "effort", "velocity")
        )
        if effort < 0 or velocity < 0:
            raise DescriptionError(f"{at}: <limit> effort {effort!r} and velocity {velocity!r} must be ≥ 0")
        if kind in ("revolute", "prismatic"):
            if lower > upper:
                raise DescriptionError(f"{at}: <limit> lower {lower!r} is above upper {upper!r}")
            if lower == upper != 0.0:
                raise DescriptionError(
                    f"{at}: <limit> lower == upper == {lower!r}: the joint cannot move; "
                    "make it fixed with the offset in its <origin>"
                )
            limits = (lower, upper) if lower < upper else None
    damping = 0.0
    dynamics = elem.find("dynamics")
    if dynamics is not None:
        damping = _floats(dynamics, "damping", 1, at, default=(0.0,))[0]
        if damping < 0:
            raise DescriptionError(f"{at}: <dynamics> damping {damping!r} must be ≥ 0")
    node = JointNode(
        name=name,
        type="revolute" if kind == "continuous" else kind,
        axis=axis,
        limits=limits,
        velocity_limit=velocity if velocity > 0 else None,
        effort_limit=effort if effort > 0 else None,
        damping=damping,
    )
    return name, (parent, child, origin, node)


def _tree(links: dict[str, BodyNode], joints: dict[str, _Placed], where: str) -> tuple[BodyNode, ...]:
    """The bodies depth first from the one root link, each child placed by its joint."""
    if not links:
        raise DescriptionError(f"{where} has no <link>; a URDF has at least one")
    parent_joint: dict[str, str] = {}
    children: dict[str, list[str]] = {name: [] for name in links}
    for jname, (parent, child, _, _) in joints.items():
        if child in parent_joint:
            raise DescriptionError(
                f"{where}: link {child!r} is the child of joints {parent_joint[child]!r} and {jname!r}: "
                "a closed chain, which URDF (a tree) cannot describe"
            )
        parent_joint[child] = jname
        children[parent].append(jname)
    roots = [name for name in links if name not in parent_joint]
    if len(roots) > 1:
        raise DescriptionError(
            f"{where} has {len(roots)} root links (no parent joint): {_few(roots)}; a URDF has exactly one"
        )
    bodies: list[BodyNode] = []
    stack: list[tuple[str, str | None]] = [(roots[0], None)] if roots else []
    while stack:
        name, by = stack.pop()
        link = links[name]
        if by is None:
            bodies.append(link)
        else:
            parent, _, origin, node = joints[by]
            joint_nodes = () if node is None else (node,)
            bodies.append(BodyNode(link.name, parent, origin, joint_nodes, link.mass, link.com, link.inertia))
        stack.extend((joints[j][1], j) for j in reversed(children[name]))
    if len(bodies) < len(links):
        reached = {b.name for b in bodies}
        at = next(name for name in links if name not in reached)
        loop: dict[str, None] = {}  # ordered set
        while at not in loop:  # an unreached link has a parent, so following them goes round
            loop[at] = None
            at = joints[parent_joint[at]][0]
        cycle = [*loop][[*loop].index(at) :] + [at]
        chain = " <- ".join(_short.repr(n) for n in cycle)
        raise DescriptionError(f"{where}: the joints form a cycle (child <- parent): {chain}")
    return tuple(bodies)


def _name(elem: Element, kind: str, where: str) -> str:
    """An element's ``name``: present, not empty, at most :data:`MAX_NAME_CHARS` characters."""
    name = elem.get("name")
    if not name:
        raise DescriptionError(f"{where}: a <{kind}> has no name")
    if len(name) > MAX_NAME_CHARS:
        raise DescriptionError(
            f"{where}: <{kind} name={_short.repr(name)}> is {len(name)} characters long; "
            f"at most {MAX_NAME_CHARS} are allowed"
        )
    return name


def _link_ref(elem: Element, role: str, links: dict[str, BodyNode], at: str) -> str:
    """The link a joint's ``<parent>`` or ``<child>`` names, which must exist."""
    ref = elem.find(role)
    name = None if ref is None else ref.get("link")
    if name is None:
        raise DescriptionError(f"{at} has no <{role} link=...>")
    if name not in links:
        raise DescriptionError(
            f"{at}: <{role} link={_short.repr(name)}> is not a link; links are {_few(list(links))}"
        )
    return name


def _child(elem: Element, tag: str, at: str) -> Element:
    """The required child ``<tag>`` of ``elem``."""
    found = elem.find(tag)
    if found is None:
        raise DescriptionError(f"{at} has no <{tag}>")
    return found


def _origin(elem: Element | None, at: str) -> tuple[Vec3, Vec3]:
    """An ``<origin xyz rpy>`` (each 0 when absent)."""
    if elem is None:
        return (0.0, 0.0, 0.0), (0.0, 0.0, 0.0)
    xyz = _floats(elem, "xyz", 3, at, default=(0.0, 0.0, 0.0))
    rpy = _floats(elem, "rpy", 3, at, default=(0.0, 0.0, 0.0))
    return (xyz[0], xyz[1], xyz[2]), (rpy[0], rpy[1], rpy[2])


def _floats(
    elem: Element, key: str, count: int, at: str, default: Sequence[float] | None = None
) -> tuple[float, ...]:
    """``count`` finite decimal numbers from attribute ``key`` of ``elem``, space separated."""
    text = elem.get(key)
    if text is None:
        if default is None:
            raise DescriptionError(f"{at}: <{elem.tag}> has no {key}=")
        return tuple(default)
    words = text.split()
    bad = [w for w in words if not _NUMBER.fullmatch(w)]
    if bad or len(words) != count:
        what = f"{_short.repr(bad[0])} is not a decimal number" if bad else f"it has {len(words)}"
        plural = "s" if count > 1 else ""
        raise DescriptionError(
            f"{at}: <{elem.tag} {key}={_short.repr(text)}>: {what}; {count} number{plural} expected"
        )
    values = tuple(float(w) for w in words)
    if not all(math.isfinite(v) for v in values):
        raise DescriptionError(f"{at}: <{elem.tag} {key}={_short.repr(text)}> is not finite")
    return values


def _few(names: list[str], shown: int = 8) -> str:
    """The first few names, and how many there are in all."""
    head = ", ".join(_short.repr(n) for n in names[:shown])
    return head if len(names) <= shown else f"{head}, ... ({len(names)} in all)"


def _mat3(m: np.ndarray) -> Mat3:
    """A 3x3 array as a tuple of row tuples of floats."""
    (a, b, c), (d, e, f), (g, h, i) = (tuple(float(v) for v in row) for row in m)
    return ((a, b, c), (d, e, f), (g, h, i))
