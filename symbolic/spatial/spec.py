"""Robot files of the second form: a URDF or MJCF description, a tool, a velocity/torque split.

.. code-block:: toml

    name = "panda-on-base"
    description = "descriptions/panda.urdf"   # relative to this file, "example-robot-data:panda",
                                               # or "package://pkg/path"
    tool = "panda_hand"                        # a link, body or site of the description
    tool_offset = [0.0, 0.0, 0.1034]           # m, in the tool frame
    task = "position"                          # "planar" (m = 2), "position" (m = 3), "pose" (m = 6)
    velocity = ["base_x", "base_y", "base_yaw"]
    gravity = [0.0, 0.0, -9.81]                # default: the description's, else this
    [base]                                     # a holonomic base under a fixed-base description
    mass = 60.0
    inertia = 1.35                             # about the vertical axis, or a 3x3 tensor
    mount = [0.0, 0.0, 0.335]                  # the description's root in the base frame; rpy = [...]

q = [q_v; q_t]: the velocity joints in the order listed, then the other joints of the root-to-tool
path from root to tool. Joints off the path are locked at their ``ref`` and their bodies lumped
into the link they hang from (:mod:`.reduce`). Validation of the keys is here; what the
description must satisfy (names, joint types, closed chains) is checked in :mod:`.reduce`.
"""

from __future__ import annotations

import hashlib
import json
import math
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any, Mapping

from ..errors import RobotFileError
from ..robot import MAX_NAME_CHARS, _check_table, _describe, _number
from .reduce import Reduced, reduce_description
from .resolve import resolve_description

__all__ = ["Base", "SpatialSpec", "TASKS", "MAX_PATH_JOINTS", "spatial_from_dict"]

#: task name -> task dimension m
TASKS = {"planar": 2, "position": 3, "pose": 6}
#: The most joints on the root-to-tool path (a 7-DOF arm on a 3-DOF base has 10).
MAX_PATH_JOINTS = 16
BASE_JOINTS = ("base_x", "base_y", "base_yaw")

# key -> (required, rule, quantity), as in symbolic.robot; "names" and "task" and "inertia3"
# are checked here.
_TOP_KEYS: dict[str, tuple[bool, str, str]] = {
    "name": (True, "name", ""),
    "description": (True, "path", ""),
    "tool": (True, "label", ""),
    "tool_offset": (False, "vec3", "gravity"),  # any vector of length ≤ 1e3 m would do; see below
    "task": (False, "task", ""),
    "velocity": (True, "names", ""),
    "gravity": (False, "vec3", "gravity"),
    "base": (False, "table", ""),
    "assumptions": (False, "assumptions", ""),
}
_BASE_KEYS: dict[str, tuple[bool, str, str]] = {
    "mass": (True, "number", "mass"),
    "inertia": (True, "inertia3", "inertia"),
    "mount": (False, "vec3", "gravity"),
    "rpy": (False, "vec3", "gravity"),
    "com": (False, "vec3", "gravity"),
    "radius": (False, "number", "length"),
    "max_speed": (False, "number", "speed"),
    "max_yaw_rate": (False, "number", "yaw_rate"),
    "max_accel": (False, "number", "accel"),
    "max_yaw_accel": (False, "number", "yaw_accel"),
}
_MAX_PATH_CHARS = 1000


@dataclass(frozen=True)
class Base:
    """A holonomic planar base added under a fixed-base description: joints base_x, base_y, base_yaw."""

    mass: float
    inertia: tuple[tuple[float, float, float], ...]
    mount: tuple[float, float, float] = (0.0, 0.0, 0.0)
    rpy: tuple[float, float, float] = (0.0, 0.0, 0.0)
    com: tuple[float, float, float] = (0.0, 0.0, 0.0)
    radius: float = 0.3
    max_speed: float | None = None
    max_yaw_rate: float | None = None
    max_accel: float | None = None
    max_yaw_accel: float | None = None


@dataclass(frozen=True)
class SpatialSpec:
    """A validated robot file of the second form, with its description reduced to the tool's path.

    Attributes:
        name: the robot's name.
        description: the description as the file gives it.
        description_path: the file that was read.
        tool, tool_offset, task, velocity, gravity, base: as in the robot file (gravity resolved).
        reduced: the root-to-tool chain with lumped inertias (:class:`.reduce.Reduced`).
        mass_scale: every mass and inertia of the robot scaled by this (model-error studies).
    """

    name: str
    description: str
    description_path: str
    tool: str
    tool_offset: tuple[float, float, float]
    task: str
    velocity: tuple[str, ...]
    gravity: tuple[float, float, float]
    base: Base | None
    reduced: Reduced = field(compare=False, repr=False)
    description_sha256: str = ""
    mass_scale: float = 1.0
    source: str = field(default="<dict>", compare=False)
    assumptions: Mapping[str, str] = field(default_factory=dict, hash=False, compare=False)

    kind = "spatial"

    @property
    def nv(self) -> int:
        """Number of velocity-controlled joints."""
        return len(self.velocity)

    @property
    def nt(self) -> int:
        """Number of torque-controlled joints."""
        return self.n - self.nv

    @property
    def n(self) -> int:
        """Number of joints on the root-to-tool path."""
        return len(self.reduced.steps)

    @property
    def m(self) -> int:
        """Task dimension (2, 3 or 6)."""
        return TASKS[self.task]

    @property
    def joint_names(self) -> tuple[str, ...]:
        """The joints in q order: velocity joints as listed, then torque joints root to tool."""
        return self.reduced.q_names

    def physical_dict(self) -> dict[str, Any]:
        """Everything that determines the model, in a canonical, JSON-able form."""
        base = None
        if self.base is not None:
            b = self.base
            base = {"mass": b.mass, "inertia": [list(r) for r in b.inertia], "mount": list(b.mount),
                    "rpy": list(b.rpy), "com": list(b.com)}
        return {
            "form": "spatial",
            "description_sha256": self.description_sha256,
            "tool": self.tool,
            "tool_offset": list(self.tool_offset),
            "task": self.task,
            "velocity": list(self.velocity),
            "gravity": list(self.gravity),
            "base": base,
            "mass_scale": self.mass_scale,
        }

    @property
    def content_hash(self) -> str:
        """SHA-256 of what reaches generated code: the model-defining fields, the description's bytes, the name."""
        text = json.dumps({**self.physical_dict(), "name": self.name}, sort_keys=True, separators=(",", ":"))
        return hashlib.sha256(text.encode()).hexdigest()

    def to_dict(self) -> dict[str, Any]:
        """The robot as a robot-file table (round-trips through :func:`symbolic.robot.robot_from_dict`).

        ``description`` is the resolved file's absolute path, so that the table reads the same
        file from anywhere; ``mass_scale`` is not a robot-file key (use :meth:`with_scaled_masses`).
        """
        d: dict[str, Any] = {
            "name": self.name,
            "description": self.description_path,
            "tool": self.tool,
            "tool_offset": list(self.tool_offset),
            "task": self.task,
            "velocity": list(self.velocity),
            "gravity": list(self.gravity),
        }
        if self.base is not None:
            b = self.base
            base: dict[str, Any] = {"mass": b.mass, "inertia": [list(r) for r in b.inertia], "mount": list(b.mount),
                                    "rpy": list(b.rpy), "com": list(b.com), "radius": b.radius}
            for key in ("max_speed", "max_yaw_rate", "max_accel", "max_yaw_accel"):
                if getattr(b, key) is not None:
                    base[key] = getattr(b, key)
            d["base"] = base
        if self.assumptions:
            d["assumptions"] = dict(self.assumptions)
        return d

    def with_scaled_masses(self, factor: float) -> "SpatialSpec":
        """The same robot with every mass and inertia scaled by ``factor`` (model mismatch studies)."""
        x = _number(factor)
        if x is None or not x > 0:
            raise RobotFileError(f"mass scale factor must be a finite number > 0, got {_describe(factor)}")
        name = f"{self.name[: MAX_NAME_CHARS - 20]}-mass-x{x:g}"
        return replace(self, name=name, mass_scale=self.mass_scale * x, reduced=self.reduced.scaled(x),
                       source=f"{self.source} (masses x{x:g})")


def _check_spatial_value(value: Any, rule: str, source: str, where: str, key: str) -> Any:
    def fail(what: str) -> RobotFileError:
        return RobotFileError(f"{source}: {where} key {key!r} must be {what}, got {_describe(value)}")

    if rule == "path":
        if not isinstance(value, str) or not value.strip() or len(value) > _MAX_PATH_CHARS or "\x00" in value:
            raise fail(
                f"a URDF (.urdf) or MJCF (.xml) path relative to the robot file, 'example-robot-data:NAME' "
                f"or 'package://PKG/PATH' (at most {_MAX_PATH_CHARS} characters)"
            )
        return value
    if rule == "label":
        if not isinstance(value, str) or not value.strip() or len(value) > 256:
            raise fail("the name of a link, body, site or frame of the description (at most 256 characters)")
        return value
    if rule == "task":
        if value not in TASKS:
            raise fail(f"one of {sorted(TASKS)} ('planar': x, y, m = 2; 'position': m = 3; 'pose': m = 6)")
        return value
    if rule == "names":
        if (
            not isinstance(value, list)
            or not 1 <= len(value) <= MAX_PATH_JOINTS
            or not all(isinstance(v, str) and v.strip() and len(v) <= 256 for v in value)
        ):
            raise fail(f"a list of 1 to {MAX_PATH_JOINTS} joint names of the description")
        dupes = sorted({v for v in value if value.count(v) > 1})
        if dupes:
            raise fail(f"a list of distinct joint names (repeated: {dupes})")
        return tuple(value)
    if rule == "inertia3":
        x = _number(value)
        if x is not None:
            if not 1e-9 <= x <= 1e8:
                raise fail("a number in [1e-09, 1e+08] kg m² (about the vertical axis) or a 3x3 tensor")
            return ((x, 0.0, 0.0), (0.0, x, 0.0), (0.0, 0.0, x))
        rows = value if isinstance(value, list) and len(value) == 3 else None
        if rows is None or not all(isinstance(r, list) and len(r) == 3 for r in rows):
            raise fail("a number (kg m² about the vertical axis) or a 3x3 symmetric positive definite tensor")
        xs = [[_number(v) for v in r] for r in rows]
        if any(v is None for r in xs for v in r):
            raise fail("a 3x3 tensor of finite numbers")
        M = tuple(tuple(float(v) for v in r) for r in xs)  # type: ignore[arg-type]
        if any(abs(M[i][j] - M[j][i]) > 1e-12 * (1 + abs(M[i][j])) for i in range(3) for j in range(3)):
            raise fail("a symmetric 3x3 tensor")
        import numpy as np

        if not np.linalg.eigvalsh(np.array(M)).min() > 0:
            raise fail("a positive definite 3x3 tensor")
        return M
    raise AssertionError(rule)


def spatial_from_dict(data: Mapping[str, Any], source: str = "<dict>") -> SpatialSpec:
    """Validate a second-form robot table (as TOML parses it), read its description, reduce it."""
    rules = {k: v for k, v in _TOP_KEYS.items() if v[1] not in ("path", "label", "task", "names")}
    special = {k: v for k, v in _TOP_KEYS.items() if k not in rules}
    unknown = sorted(set(map(str, data)) - set(_TOP_KEYS))
    if unknown:
        raise RobotFileError(
            f"{source}: top level has unknown key{'s' if len(unknown) > 1 else ''} "
            f"{', '.join(_describe(k, with_type=False) for k in unknown[:10])}; allowed keys of a robot file "
            f"with a description are {sorted(_TOP_KEYS)}"
        )
    top = _check_table({k: v for k, v in data.items() if k in rules}, rules, source, "top level")
    for key, (required, rule, _) in special.items():
        if key not in data:
            if required:
                raise RobotFileError(f"{source}: top level is missing the required key {key!r}")
            continue
        top[key] = _check_spatial_value(data[key], rule, source, "top level", key)
    offset = tuple(top.get("tool_offset", (0.0, 0.0, 0.0)))
    if not all(abs(v) <= 100 for v in offset):
        raise RobotFileError(f"{source}: top level key 'tool_offset' must have entries in [-100, 100] m, got {list(offset)}")
    base = None
    if "base" in top:
        raw = top["base"]
        brules = {k: v for k, v in _BASE_KEYS.items() if v[1] != "inertia3"}
        b = _check_table({k: v for k, v in raw.items() if k != "inertia"}, brules, source, "[base]")
        if "inertia" not in raw:
            raise RobotFileError(f"{source}: [base] is missing the required key 'inertia'")
        inertia = _check_spatial_value(raw["inertia"], "inertia3", source, "[base]", "inertia")
        for key in ("mount", "com"):
            if key in b and not all(abs(v) <= 100 for v in b[key]):
                raise RobotFileError(f"{source}: [base] key {key!r} must have entries in [-100, 100] m, got {b[key]}")
        if "rpy" in b and not all(abs(v) <= 2 * math.pi for v in b["rpy"]):
            raise RobotFileError(f"{source}: [base] key 'rpy' must have entries in [-2π, 2π] rad, got {b['rpy']}")
        base = Base(
            mass=b["mass"],
            inertia=inertia,
            mount=tuple(b.get("mount", (0.0, 0.0, 0.0))),  # type: ignore[arg-type]
            rpy=tuple(b.get("rpy", (0.0, 0.0, 0.0))),  # type: ignore[arg-type]
            com=tuple(b.get("com", (0.0, 0.0, 0.0))),  # type: ignore[arg-type]
            radius=b.get("radius", 0.3),
            max_speed=b.get("max_speed"),
            max_yaw_rate=b.get("max_yaw_rate"),
            max_accel=b.get("max_accel"),
            max_yaw_accel=b.get("max_yaw_accel"),
        )
    path = resolve_description(top["description"], source)
    from ..description import read_description

    desc = read_description(path)
    task = top.get("task", "position")
    reduced = reduce_description(desc, top["tool"], top["velocity"], base, source)
    if "gravity" in top:
        gravity = tuple(top["gravity"])
    elif desc.gravity is not None:
        gravity = tuple(float(v) for v in desc.gravity)
    else:
        gravity = (0.0, 0.0, -9.81)
    return SpatialSpec(
        name=top["name"],
        description=top["description"],
        description_path=str(path),
        tool=top["tool"],
        tool_offset=offset,  # type: ignore[arg-type]
        task=task,
        velocity=top["velocity"],
        gravity=gravity,  # type: ignore[arg-type]
        base=base,
        reduced=reduced.with_tool_offset(offset),
        description_sha256=desc.sha256,
        source=source,
        assumptions=top.get("assumptions", {}),
    )
