"""Robot files: reading, validating and describing a platform + arm.

A robot file is TOML (see ``DESIGN.md``, the robot-file contract). q = [x, y, yaw, q1 … qk]:
the platform's world position and heading, then the arm's joint angles, each relative to the
previous link (q1 relative to the platform heading). Every field is validated when the file is
read; a wrong, missing or unknown key raises :class:`RobotFileError` naming the file, the table,
the key and the rule it broke (every stale ``[assumptions]`` key at once).

Every number must be finite and lie in a physical range (SI units; see ``_BOUNDS`` for why):

==============================================  ====================================
``length`` (link), ``radius``                   1e-3 … 100 m
``com`` (link), each entry of ``mount``         −100 … 100 m
``mass`` (platform, link)                       1e-3 … 1e6 kg
``inertia`` (platform, link)                    1e-9 … 1e8 kg m²
``armature``                                    0 … 1e3 kg m²
``damping``                                     0 … 1e6 N m s/rad
``max_torque``                                  > 0, ≤ 1e6 N m
``limits`` = [lo, hi]                           −1e3 … 1e3 rad, lo < hi
``max_speed``, ``max_yaw_rate``, ``max_accel``  > 0, ≤ 1e3 (m/s, rad/s, m/s²)
``max_yaw_accel``                               > 0, ≤ 1e4 rad/s²
``gravity`` = [gx, gy, gz]                      magnitude ≤ 1e3 m/s²
==============================================  ====================================

``com`` is the centre of mass's distance along the link from its joint. It need not lie in
[0, length]: a counterweight puts it behind the joint (com < 0), a loaded or bent link beyond
its end; both are physical and accepted.

``name`` is at most 100 characters and ``description`` at most 1000, neither with control
characters. A robot file is at most :data:`MAX_FILE_BYTES` (1 MiB) and is refused unparsed
when larger. (These limits are defence in depth: generated code never trusts a name.)
"""

from __future__ import annotations

import hashlib
import json
import math
import numbers
import reprlib
import tomllib
import unicodedata
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Mapping

from .errors import RobotFileError

__all__ = [
    "MAX_FILE_BYTES",
    "MAX_LINKS",
    "Link",
    "Platform",
    "RobotSpec",
    "load_robot",
    "robot_from_dict",
    "shipped_robots",
]

MAX_LINKS = 8
# A robot file is a few kilobytes (the paper's is 3 KB). tomllib parses about 1 MB a second
# on a shared machine, so a 50 MB file would keep the reader busy for a minute before any rule
# is checked: anything larger than this is refused unread.
MAX_FILE_BYTES = 1 << 20
# Names and descriptions are copied into messages, banners and reports; none needs more.
MAX_NAME_CHARS = 100
MAX_DESCRIPTION_CHARS = 1000
ROBOTS_DIR = Path(__file__).resolve().parent / "robots"

# The physical ranges (SI units). Each spans far more than any mobile manipulator needs (a
# gram to a thousand tonnes, a millimetre to a hundred metres) while keeping every entry of
# H, C q̇ and g below ~1e13 for any state of unit size, so that no product in the model or the
# checks can approach float overflow (1.8e308). The lower bounds stop denormal-sized values
# (1e-300 kg) that would make H singular in floating point though positive on paper. The
# ranges do not promise a well-conditioned H for every mix of extremes (a 1e6 kg platform
# with a 1e-9 kg m² link): that is measured where it matters, as WeightError or
# SingularityError at run time and as scaled tolerances in the checks.
# quantity -> (low, high, low is exclusive, unit)
_BOUNDS: dict[str, tuple[float, float, bool, str]] = {
    "length": (1e-3, 100.0, False, "m"),
    "position": (-100.0, 100.0, False, "m"),
    "mass": (1e-3, 1e6, False, "kg"),
    "inertia": (1e-9, 1e8, False, "kg m²"),
    "armature": (0.0, 1e3, False, "kg m²"),
    "damping": (0.0, 1e6, False, "N m s/rad"),
    "torque": (0.0, 1e6, True, "N m"),
    "angle": (-1e3, 1e3, False, "rad"),
    "speed": (0.0, 1e3, True, "m/s"),
    "yaw_rate": (0.0, 1e3, True, "rad/s"),
    "accel": (0.0, 1e3, True, "m/s²"),
    "yaw_accel": (0.0, 1e4, True, "rad/s²"),
    "gravity": (0.0, 1e3, False, "m/s²"),  # the vector's magnitude
}

# key -> (required, rule, quantity); rule is one of "number", "vec2", "vec3", "range",
# "name", "text", "table", "tables", "assumptions"; quantity is a key of _BOUNDS (or "").
_TOP_KEYS: dict[str, tuple[bool, str, str]] = {
    "name": (True, "name", ""),
    "description": (False, "text", ""),
    "gravity": (False, "vec3", "gravity"),
    "platform": (True, "table", ""),
    "arm": (True, "tables", ""),
    "assumptions": (False, "assumptions", ""),
}
_PLATFORM_KEYS: dict[str, tuple[bool, str, str]] = {
    "mass": (True, "number", "mass"),
    "inertia": (True, "number", "inertia"),
    "mount": (True, "vec2", "position"),
    "radius": (False, "number", "length"),
    "max_speed": (False, "number", "speed"),
    "max_yaw_rate": (False, "number", "yaw_rate"),
    "max_accel": (False, "number", "accel"),
    "max_yaw_accel": (False, "number", "yaw_accel"),
}
_LINK_KEYS: dict[str, tuple[bool, str, str]] = {
    "length": (True, "number", "length"),
    "mass": (True, "number", "mass"),
    # Legal anywhere in the position range, not only in [0, length]: a counterweight puts the
    # centre of mass behind the joint, a bent or loaded link beyond its end.
    "com": (True, "number", "position"),
    "inertia": (True, "number", "inertia"),
    "armature": (False, "number", "armature"),
    "damping": (False, "number", "damping"),
    "limits": (False, "range", "angle"),
    "max_torque": (False, "number", "torque"),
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

    kind = "planar"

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
        """SHA-256 of everything that reaches generated code: the model-defining numbers and the name.

        Comments, layout, limits and assumptions do not count (they never reach the code); the
        name does, as the banner's label, so two files that differ only in their name never
        share generated code.
        """
        text = json.dumps({**self.physical_dict(), "name": self.name}, sort_keys=True, separators=(",", ":"))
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
        x = _number(factor)
        if x is None or not x > 0:
            raise RobotFileError(f"mass scale factor must be a finite number > 0, got {_describe(factor)}")
        factor = x
        d = self.to_dict()
        d["platform"]["mass"] *= factor
        d["platform"]["inertia"] *= factor
        for link in d["arm"]:
            link["mass"] *= factor
            link["inertia"] *= factor
        d["name"] = f"{self.name[: MAX_NAME_CHARS - 20]}-mass-x{factor:g}"  # within the name limit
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
    if not isinstance(robot, (str, Path)):
        raise RobotFileError(
            f"a robot is a shipped robot's name, a robot file's path or a RobotSpec, got {_describe(robot)}"
        )
    text = str(robot)
    if isinstance(robot, str) and "/" not in text and not text.endswith(".toml"):
        path = ROBOTS_DIR / f"{text}.toml"
        if text in shipped_robots():
            return path
        raise RobotFileError(
            f"no shipped robot named {_describe(text, with_type=False)}; shipped robots are {shipped_robots()}, "
            "or pass the path of a robot file (*.toml)"
        )
    path = Path(robot)
    try:
        is_file = path.is_file()
    except (OSError, ValueError) as exc:  # a name too long, an embedded NUL byte
        raise RobotFileError(f"robot file {_describe(text, with_type=False)} cannot be opened: {exc}") from None
    if not is_file:
        raise RobotFileError(f"robot file {_describe(text, with_type=False)} does not exist (or is not a file)")
    return path


def load_robot(robot: "str | Path | RobotSpec") -> RobotSpec:  # or a SpatialSpec (second form)
    """Read and validate a robot file.

    A file larger than :data:`MAX_FILE_BYTES` (1 MiB; a robot file is a few kilobytes) is
    refused before it is parsed, and so is TOML nested too deeply for the parser.

    Args:
        robot: a shipped robot's name (``"paper"``), a path to a robot file, or a
            :class:`RobotSpec` (returned as it is).

    Raises:
        RobotFileError: naming the file, table and key, and the rule broken.
    """
    if isinstance(robot, RobotSpec) or getattr(robot, "kind", None) == "spatial":
        return robot  # type: ignore[return-value]
    path = _resolve(robot)
    try:
        with path.open("rb") as f:
            raw = f.read(MAX_FILE_BYTES + 1)  # never more: the size limit holds for pipes too
    except OSError as exc:
        raise RobotFileError(f"{path}: cannot be read: {exc}") from None
    if len(raw) > MAX_FILE_BYTES:
        raise RobotFileError(
            f"{path}: larger than {MAX_FILE_BYTES} bytes (1 MiB); a robot file is a few kilobytes, "
            "so this is not one (refused unparsed)"
        )
    try:
        data = tomllib.loads(raw.decode("utf-8"))
    except UnicodeDecodeError as exc:
        raise RobotFileError(f"{path}: not UTF-8 text ({exc.reason} at byte {exc.start})") from None
    except tomllib.TOMLDecodeError as exc:
        raise RobotFileError(f"{path}: not valid TOML: {exc}") from None
    except RecursionError:
        raise RobotFileError(
            f"{path}: arrays or inline tables nested too deeply to parse; a robot file nests at most three levels"
        ) from None
    return robot_from_dict(data, source=str(path))


def robot_from_dict(data: Mapping[str, Any], source: str = "<dict>") -> RobotSpec:
    """Validate a robot-file table (as TOML would parse it) and build the :class:`RobotSpec`."""
    if not isinstance(data, Mapping):
        raise RobotFileError(f"{source}: the robot file must be a table, got {type(data).__name__}")
    if is_second_form(data):
        from .spatial.spec import spatial_from_dict

        return spatial_from_dict(data, source)  # type: ignore[return-value]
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


def is_second_form(data: Mapping[str, Any]) -> bool:
    """A robot table of the second form: a URDF/MJCF ``description`` with a ``tool`` (no [platform], [[arm]])."""
    return "platform" not in data and "arm" not in data and ("tool" in data or "velocity" in data or "base" in data)


def _rule_text(rule: str, quantity: str) -> str:
    """What a value under ``rule`` must be, in words, with its physical range."""
    if rule == "name":
        return f"a non-empty string of at most {MAX_NAME_CHARS} characters without control characters"
    if rule == "text":
        return f"a string of at most {MAX_DESCRIPTION_CHARS} characters without control characters"
    if rule == "table":
        return "a table"
    if rule == "tables":
        return f"an array of 1 to {MAX_LINKS} tables ([[arm]])"
    if rule == "assumptions":
        return "a table of 'dotted.key' = 'reason' strings"
    lo, hi, open_lo, unit = _BOUNDS[quantity]
    span = f"{'(' if open_lo else '['}{lo:g}, {hi:g}] {unit}"
    if rule == "number":
        return f"a finite number in {span}"
    if rule == "vec2":
        return f"a list of 2 finite numbers, each in {span}"
    if rule == "vec3":
        return f"a list of 3 finite numbers of magnitude at most {hi:g} {unit}"
    return f"a list [lo, hi] of finite numbers in {span} with lo < hi"


def _check_table(
    table: Any, keys: Mapping[str, tuple[bool, str, str]], source: str, where: str
) -> dict[str, Any]:
    if not isinstance(table, Mapping):
        raise RobotFileError(f"{source}: {where} must be a table, got {_describe(table)}")
    unknown = sorted(set(map(str, table)) - set(keys))
    if unknown:
        listed = ", ".join(_describe(k, with_type=False) for k in unknown[:10]) + (", ..." if len(unknown) > 10 else "")
        raise RobotFileError(
            f"{source}: {where} has unknown key{'s' if len(unknown) > 1 else ''} {listed}; allowed keys are {sorted(keys)}"
        )
    out: dict[str, Any] = {}
    for key, (required, rule, quantity) in keys.items():
        if key not in table:
            if required:
                raise RobotFileError(
                    f"{source}: {where} is missing the required key {key!r} ({_rule_text(rule, quantity)})"
                )
            continue
        out[key] = _check_value(table[key], rule, quantity, source, where, key)
    return out


# Short, bounded reprs for messages: a 50 MB string or a list nested a thousand deep in a
# robot table must not make the error itself slow or raise RecursionError.
_REPR = reprlib.Repr()
_REPR.maxlevel, _REPR.maxstring, _REPR.maxother, _REPR.maxlist, _REPR.maxdict = 3, 60, 60, 6, 4


def _describe(value: Any, with_type: bool = True) -> str:
    text = _REPR.repr(value)
    return f"{type(value).__name__} {text}" if with_type else text


def _number(value: Any) -> float | None:
    """``value`` as a finite float if it is a real number (not a bool, string or complex), else None."""
    if isinstance(value, bool) or not isinstance(value, numbers.Real):
        return None
    try:
        x = float(value)
    except OverflowError:
        return None
    return x if math.isfinite(x) else None


def _in_bounds(x: float, quantity: str) -> bool:
    lo, hi, open_lo, _ = _BOUNDS[quantity]
    return (x > lo if open_lo else x >= lo) and x <= hi


def _plain_text(value: Any, limit: int) -> bool:
    """A string of at most ``limit`` characters with no control, format or unassigned code points."""
    return (
        isinstance(value, str)
        and len(value) <= limit
        and not any(unicodedata.category(c)[0] == "C" for c in value)
    )


def _check_value(value: Any, rule: str, quantity: str, source: str, where: str, key: str) -> Any:
    def fail() -> RobotFileError:
        return RobotFileError(
            f"{source}: {where} key {key!r} must be {_rule_text(rule, quantity)}, got {_describe(value)}"
        )

    if rule == "name":
        if not _plain_text(value, MAX_NAME_CHARS) or not value.strip():
            raise fail()
        return value
    if rule == "text":
        if not _plain_text(value, MAX_DESCRIPTION_CHARS):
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
    if rule == "number":
        x = _number(value)
        if x is None or not _in_bounds(x, quantity):
            raise fail()
        return x
    size = {"vec2": 2, "vec3": 3, "range": 2}[rule]
    if not isinstance(value, list) or len(value) != size:
        raise fail()
    xs = [_number(v) for v in value]
    if any(x is None for x in xs):
        raise fail()
    vec = [float(x) for x in xs]  # type: ignore[arg-type]
    if rule == "vec3":
        if not math.hypot(*vec) <= _BOUNDS[quantity][1]:
            raise fail()
    elif not all(_in_bounds(x, quantity) for x in vec) or (rule == "range" and not vec[0] < vec[1]):
        raise fail()
    return vec


def _check_assumptions(spec: RobotSpec, source: str) -> None:
    """Every key named in [assumptions] must be a field that the file really sets.

    All stale keys are named at once (removing a link leaves several behind).
    """
    d = spec.to_dict()
    bad = []
    for dotted in spec.assumptions:
        node: Any = d
        for part in dotted.split("."):
            if isinstance(node, list) and part.isdigit() and 1 <= int(part) <= len(node):
                node = node[int(part) - 1]
            elif isinstance(node, Mapping) and part in node:
                node = node[part]
            else:
                bad.append(dotted)
                break
    if bad:
        listed = ", ".join(_describe(k, with_type=False) for k in bad)
        raise RobotFileError(
            f"{source}: [assumptions] key{'s' if len(bad) > 1 else ''} {listed} name{'' if len(bad) > 1 else 's'} "
            "no field of this robot file; use dotted keys such as 'platform.inertia' or 'arm.2.mass' "
            "(links counted from 1)"
        )
