"""Robot files: reading, validating and describing a platform + arm.

A robot file is TOML (see ``DESIGN.md``, the robot-file contract). q = [x, y, yaw, q1 … qk]:
the platform's world position and heading, then the arm's joint angles, each relative to the
previous link (q1 relative to the platform heading). Every field is validated when the file is
read; a wrong, missing or unknown key raises :class:`RobotFileError` naming the file, the table,
the key and the rule it broke.
"""

from __future__ import annotations

import hashlib
import json
import math
import tomllib
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Mapping

from .errors import RobotFileError

__all__ = [
    "MAX_LINKS",
    "Link",
    "Platform",
    "RobotSpec",
    "load_robot",
    "robot_from_dict",
    "shipped_robots",
]

MAX_LINKS = 8
ROBOTS_DIR = Path(__file__).resolve().parent / "robots"

# name -> (required, rule); rule is one of "positive", "nonnegative", "finite", "vec2", "vec3", "range", "str"
_TOP_KEYS: dict[str, tuple[bool, str]] = {
    "name": (True, "str"),
    "description": (False, "str"),
    "gravity": (False, "vec3"),
    "platform": (True, "table"),
    "arm": (True, "tables"),
    "assumptions": (False, "assumptions"),
}
_PLATFORM_KEYS: dict[str, tuple[bool, str]] = {
    "mass": (True, "positive"),
    "inertia": (True, "positive"),
    "mount": (True, "vec2"),
    "radius": (False, "positive"),
    "max_speed": (False, "positive"),
    "max_yaw_rate": (False, "positive"),
    "max_accel": (False, "positive"),
    "max_yaw_accel": (False, "positive"),
}
_LINK_KEYS: dict[str, tuple[bool, str]] = {
    "length": (True, "positive"),
    "mass": (True, "positive"),
    "com": (True, "finite"),
    "inertia": (True, "positive"),
    "armature": (False, "nonnegative"),
    "damping": (False, "nonnegative"),
    "limits": (False, "range"),
    "max_torque": (False, "positive"),
}
_RULES = {
    "positive": "a finite number > 0",
    "nonnegative": "a finite number >= 0",
    "finite": "a finite number",
    "vec2": "a list of 2 finite numbers",
    "vec3": "a list of 3 finite numbers",
    "range": "a list [lo, hi] of finite numbers with lo < hi",
    "str": "a non-empty string",
    "table": "a table",
    "tables": f"an array of 1 to {MAX_LINKS} tables ([[arm]])",
    "assumptions": "a table of 'dotted.key' = 'reason' strings",
}
DEFAULT_GRAVITY = (0.0, 0.0, -9.81)
DEFAULT_RADIUS = 0.3


@dataclass(frozen=True)
class Link:
    """One revolute arm joint and the link it drives (base to tip)."""

    length: float
    mass: float
    com: float
    inertia: float
    armature: float = 0.0
    damping: float = 0.0
    limits: tuple[float, float] | None = None
    max_torque: float | None = None


@dataclass(frozen=True)
class Platform:
    """The velocity-controlled holonomic base: joints x, y, yaw."""

    mass: float
    inertia: float
    mount: tuple[float, float]
    radius: float = DEFAULT_RADIUS
    max_speed: float | None = None
    max_yaw_rate: float | None = None
    max_accel: float | None = None
    max_yaw_accel: float | None = None


@dataclass(frozen=True)
class RobotSpec:
    """A validated robot file.

    Attributes:
        name: the robot's name.
        platform: the base.
        arm: the links, base to tip.
        gravity: world-frame gravity (m/s²); only its in-plane part does work.
        source: where it was read from (a path, or a label such as ``<dict>``).
        assumptions: dotted key -> reason, for values the robot file marks as assumed.
    """

    name: str
    platform: Platform
    arm: tuple[Link, ...]
    gravity: tuple[float, float, float] = DEFAULT_GRAVITY
    source: str = field(default="<dict>", compare=False)
    description: str = ""
    assumptions: Mapping[str, str] = field(default_factory=dict, hash=False, compare=False)

    @property
    def nv(self) -> int:
        """Number of velocity-controlled (platform) joints: x, y, yaw."""
        return 3

    @property
    def nt(self) -> int:
        """Number of torque-controlled (arm) joints."""
        return len(self.arm)

    @property
    def n(self) -> int:
        """Number of joints."""
        return self.nv + self.nt

    @property
    def m(self) -> int:
        """Task dimension: the tool point's x-y position."""
        return 2

    @property
    def joint_names(self) -> tuple[str, ...]:
        return ("x", "y", "yaw") + tuple(f"q{i + 1}" for i in range(self.nt))

    def physical_dict(self) -> dict[str, Any]:
        """Everything that determines the model, in a canonical, JSON-able form."""
        p = self.platform
        return {
            "gravity": list(self.gravity),
            "platform": {"mass": p.mass, "inertia": p.inertia, "mount": list(p.mount)},
            "arm": [
                {"length": k.length, "mass": k.mass, "com": k.com, "inertia": k.inertia, "armature": k.armature}
                for k in self.arm
            ],
        }

    @property
    def content_hash(self) -> str:
        """SHA-256 of the model-defining content (comments, layout and limits do not count)."""
        text = json.dumps(self.physical_dict(), sort_keys=True, separators=(",", ":"))
        return hashlib.sha256(text.encode()).hexdigest()

    def to_dict(self) -> dict[str, Any]:
        """The robot as a robot-file table (round-trips through :func:`robot_from_dict`)."""
        p = self.platform
        plat: dict[str, Any] = {"mass": p.mass, "inertia": p.inertia, "mount": list(p.mount), "radius": p.radius}
        for key in ("max_speed", "max_yaw_rate", "max_accel", "max_yaw_accel"):
            if getattr(p, key) is not None:
                plat[key] = getattr(p, key)
        arm = []
        for k in self.arm:
            link: dict[str, Any] = {"length": k.length, "mass": k.mass, "com": k.com, "inertia": k.inertia}
            if k.armature:
                link["armature"] = k.armature
            if k.damping:
                link["damping"] = k.damping
            if k.limits is not None:
                link["limits"] = list(k.limits)
            if k.max_torque is not None:
                link["max_torque"] = k.max_torque
            arm.append(link)
        out: dict[str, Any] = {"name": self.name, "gravity": list(self.gravity), "platform": plat, "arm": arm}
        if self.description:
            out["description"] = self.description
        if self.assumptions:
            out["assumptions"] = dict(self.assumptions)
        return out

    def to_toml(self) -> str:
        """The robot as robot-file text."""
        d = self.to_dict()
        lines = [f"name = {_toml_value(d['name'])}"]
        if "description" in d:
            lines.append(f"description = {_toml_value(d['description'])}")
        lines.append(f"gravity = {_toml_value(d['gravity'])}")
        lines += ["", "[platform]"] + [f"{k} = {_toml_value(v)}" for k, v in d["platform"].items()]
        for link in d["arm"]:
            lines += ["", "[[arm]]"] + [f"{k} = {_toml_value(v)}" for k, v in link.items()]
        if "assumptions" in d:
            lines += ["", "[assumptions]"] + [f"{_toml_value(k)} = {_toml_value(v)}" for k, v in d["assumptions"].items()]
        return "\n".join(lines) + "\n"

    def with_scaled_masses(self, factor: float) -> "RobotSpec":
        """The same robot with every mass and inertia scaled by ``factor`` (model mismatch studies)."""
        if not (math.isfinite(factor) and factor > 0):
            raise RobotFileError(f"mass scale factor must be a finite number > 0, got {factor!r}")
        d = self.to_dict()
        d["platform"]["mass"] *= factor
        d["platform"]["inertia"] *= factor
        for link in d["arm"]:
            link["mass"] *= factor
            link["inertia"] *= factor
        d["name"] = f"{self.name}-mass-x{factor:g}"
        return robot_from_dict(d, source=f"{self.source} (masses x{factor:g})")


def _toml_value(v: Any) -> str:
    if isinstance(v, str):
        return json.dumps(v, ensure_ascii=False)
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, (int, float)):
        return repr(float(v))
    if isinstance(v, (list, tuple)):
        return "[" + ", ".join(_toml_value(x) for x in v) + "]"
    raise TypeError(f"cannot write {v!r} as TOML")


def shipped_robots() -> list[str]:
    """Names of the robot files that ship with the toolkit."""
    return sorted(p.stem for p in ROBOTS_DIR.glob("*.toml"))


def _resolve(robot: str | Path) -> Path:
    text = str(robot)
    if isinstance(robot, str) and "/" not in text and not text.endswith(".toml"):
        path = ROBOTS_DIR / f"{text}.toml"
        if path.is_file():
            return path
        raise RobotFileError(
            f"no shipped robot named {text!r}; shipped robots are {shipped_robots()}, "
            "or pass the path of a robot file (*.toml)"
        )
    path = Path(robot)
    if not path.is_file():
        raise RobotFileError(f"robot file {str(path)!r} does not exist (or is not a file)")
    return path


def load_robot(robot: "str | Path | RobotSpec") -> RobotSpec:
    """Read and validate a robot file.

    Args:
        robot: a shipped robot's name (``"paper"``), a path to a robot file, or a
            :class:`RobotSpec` (returned as it is).

    Raises:
        RobotFileError: naming the file, table and key, and the rule broken.
    """
    if isinstance(robot, RobotSpec):
        return robot
    path = _resolve(robot)
    try:
        raw = path.read_bytes()
    except OSError as exc:
        raise RobotFileError(f"{path}: cannot be read: {exc}") from None
    try:
        data = tomllib.loads(raw.decode("utf-8"))
    except UnicodeDecodeError as exc:
        raise RobotFileError(f"{path}: not UTF-8 text ({exc.reason} at byte {exc.start})") from None
    except tomllib.TOMLDecodeError as exc:
        raise RobotFileError(f"{path}: not valid TOML: {exc}") from None
    return robot_from_dict(data, source=str(path))


def robot_from_dict(data: Mapping[str, Any], source: str = "<dict>") -> RobotSpec:
    """Validate a robot-file table (as TOML would parse it) and build the :class:`RobotSpec`."""
    if not isinstance(data, Mapping):
        raise RobotFileError(f"{source}: the robot file must be a table, got {type(data).__name__}")
    top = _check_table(data, _TOP_KEYS, source, "top level")
    plat = _check_table(top["platform"], _PLATFORM_KEYS, source, "[platform]")
    arm_raw = top["arm"]
    if len(arm_raw) == 0 or len(arm_raw) > MAX_LINKS:
        raise RobotFileError(
            f"{source}: [[arm]] has {len(arm_raw)} links; a robot needs 1 to {MAX_LINKS} arm links"
        )
    links = []
    for i, raw in enumerate(arm_raw):
        k = _check_table(raw, _LINK_KEYS, source, f"[[arm]] #{i + 1}")
        links.append(
            Link(
                length=k["length"],
                mass=k["mass"],
                com=k["com"],
                inertia=k["inertia"],
                armature=k.get("armature", 0.0),
                damping=k.get("damping", 0.0),
                limits=tuple(k["limits"]) if "limits" in k else None,  # type: ignore[arg-type]
                max_torque=k.get("max_torque"),
            )
        )
    spec = RobotSpec(
        name=top["name"],
        description=top.get("description", ""),
        gravity=tuple(top.get("gravity", DEFAULT_GRAVITY)),  # type: ignore[arg-type]
        platform=Platform(
            mass=plat["mass"],
            inertia=plat["inertia"],
            mount=tuple(plat["mount"]),  # type: ignore[arg-type]
            radius=plat.get("radius", DEFAULT_RADIUS),
            max_speed=plat.get("max_speed"),
            max_yaw_rate=plat.get("max_yaw_rate"),
            max_accel=plat.get("max_accel"),
            max_yaw_accel=plat.get("max_yaw_accel"),
        ),
        arm=tuple(links),
        source=source,
        assumptions=top.get("assumptions", {}),
    )
    _check_assumptions(spec, source)
    return spec


def _check_table(
    table: Any, keys: Mapping[str, tuple[bool, str]], source: str, where: str
) -> dict[str, Any]:
    if not isinstance(table, Mapping):
        raise RobotFileError(f"{source}: {where} must be a table, got {_describe(table)}")
    unknown = sorted(set(map(str, table)) - set(keys))
    if unknown:
        raise RobotFileError(
            f"{source}: {where} has unknown key {unknown[0]!r}; allowed keys are {sorted(keys)}"
        )
    out: dict[str, Any] = {}
    for key, (required, rule) in keys.items():
        if key not in table:
            if required:
                raise RobotFileError(f"{source}: {where} is missing the required key {key!r} ({_RULES[rule]})")
            continue
        out[key] = _check_value(table[key], rule, source, where, key)
    return out


def _describe(value: Any) -> str:
    text = repr(value)
    if len(text) > 60:
        text = text[:57] + "..."
    return f"{type(value).__name__} {text}"


def _number(value: Any) -> float | None:
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        return None
    try:
        x = float(value)
    except OverflowError:
        return None
    return x if math.isfinite(x) else None


def _check_value(value: Any, rule: str, source: str, where: str, key: str) -> Any:
    def fail() -> RobotFileError:
        return RobotFileError(f"{source}: {where} key {key!r} must be {_RULES[rule]}, got {_describe(value)}")

    if rule == "str":
        if not isinstance(value, str) or not value.strip():
            raise fail()
        return value
    if rule == "table":
        if not isinstance(value, Mapping):
            raise fail()
        return value
    if rule == "tables":
        if not isinstance(value, list) or not all(isinstance(v, Mapping) for v in value):
            raise fail()
        return value
    if rule == "assumptions":
        if not isinstance(value, Mapping) or not all(
            isinstance(k, str) and isinstance(v, str) and v.strip() for k, v in value.items()
        ):
            raise fail()
        return dict(value)
    if rule in ("positive", "nonnegative", "finite"):
        x = _number(value)
        if x is None or (rule == "positive" and not x > 0) or (rule == "nonnegative" and not x >= 0):
            raise fail()
        return x
    size = {"vec2": 2, "vec3": 3, "range": 2}[rule]
    if not isinstance(value, list) or len(value) != size:
        raise fail()
    xs = [_number(v) for v in value]
    if any(x is None for x in xs):
        raise fail()
    if rule == "range" and not xs[0] < xs[1]:  # type: ignore[operator]
        raise fail()
    return [float(x) for x in xs]  # type: ignore[arg-type]


def _check_assumptions(spec: RobotSpec, source: str) -> None:
    """Every key named in [assumptions] must be a field that the file really sets."""
    d = spec.to_dict()
    for dotted in spec.assumptions:
        node: Any = d
        for part in dotted.split("."):
            if isinstance(node, list) and part.isdigit() and 1 <= int(part) <= len(node):
                node = node[int(part) - 1]
            elif isinstance(node, Mapping) and part in node:
                node = node[part]
            else:
                raise RobotFileError(
                    f"{source}: [assumptions] key {dotted!r} names no field of this robot file; "
                    "use dotted keys such as 'platform.inertia' or 'arm.2.mass' (links counted from 1)"
                )
