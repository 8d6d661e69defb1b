"""Hypothesis strategies for random robot files, shared by the property tests.

``robot_dicts()`` draws robot-file tables (what TOML would parse); ``robot_specs()`` passes
them through :func:`symbolic.robot_from_dict`, so every drawn robot has been validated by the
same reader as a user's file. The ranges span the physically plausible and then some, so that
scale-dependent mistakes (a term missing a mass, a length squared once too often) show up:

* platform mass 1–500 kg, yaw inertia 0.01–50 kg m², mount within 0.5 m of the centre;
* 1–8 links of 0.02–1.5 m and 0.01–20 kg, the centre of mass anywhere from a quarter link
  behind the joint to a quarter link beyond the end (``com`` is any finite number in the file);
* link inertia 1e-5–5 kg m² about the centre of mass, optional armature 0–1 kg m² and damping;
* gravity level, absent, or tilted by up to 60° in any direction (a tilted floor, so its
  in-plane part does work), magnitude 0–20 m/s².
"""

from __future__ import annotations

import math
from typing import Any

from hypothesis import strategies as st

from symbolic import MAX_LINKS, RobotSpec, robot_from_dict

__all__ = ["gravities", "link_dicts", "robot_dicts", "robot_specs"]


def _floats(lo: float, hi: float) -> st.SearchStrategy[float]:
    return st.floats(min_value=lo, max_value=hi, allow_nan=False, allow_infinity=False)


@st.composite
def gravities(draw: st.DrawFn, tilted: bool = True) -> list[float]:
    """A world gravity vector: level floor, no gravity, or (``tilted``) a tilted floor."""
    kinds = ["level", "none"] + (["tilted"] if tilted else [])
    kind = draw(st.sampled_from(kinds))
    if kind == "level":
        return [0.0, 0.0, -9.81]
    if kind == "none":
        return [0.0, 0.0, 0.0]
    magnitude = draw(_floats(0.0, 20.0))
    tilt = draw(_floats(0.0, math.pi / 3))
    azimuth = draw(_floats(-math.pi, math.pi))
    return [
        magnitude * math.sin(tilt) * math.cos(azimuth),
        magnitude * math.sin(tilt) * math.sin(azimuth),
        -magnitude * math.cos(tilt),
    ]


@st.composite
def link_dicts(draw: st.DrawFn, armature: bool = True, extras: bool = True) -> dict[str, Any]:
    """One ``[[arm]]`` table; ``armature`` and ``extras`` (damping, limits, max_torque) optional."""
    length = draw(_floats(0.02, 1.5))
    link: dict[str, Any] = {
        "length": length,
        "mass": draw(_floats(0.01, 20.0)),
        "com": draw(_floats(-0.25, 1.25)) * length,
        "inertia": draw(_floats(1e-5, 5.0)),
    }
    if armature and draw(st.booleans()):
        link["armature"] = draw(_floats(0.0, 1.0))
    if extras and draw(st.booleans()):
        link["damping"] = draw(_floats(0.0, 5.0))
    if extras and draw(st.booleans()):
        lo = draw(_floats(-3.0, 0.0))
        link["limits"] = [lo, lo + draw(_floats(0.1, 3.0))]
    if extras and draw(st.booleans()):
        link["max_torque"] = draw(_floats(0.1, 200.0))
    return link


@st.composite
def robot_dicts(
    draw: st.DrawFn,
    min_links: int = 1,
    max_links: int = MAX_LINKS,
    tilted: bool = True,
    armature: bool = True,
) -> dict[str, Any]:
    """A robot-file table (as TOML would parse it) with ``min_links``–``max_links`` links.

    Args:
        min_links, max_links: the range of arm links (within 1 … MAX_LINKS).
        tilted: allow gravity with an in-plane part.
        armature: allow per-link armature.
    """
    k = draw(st.integers(min_value=min_links, max_value=max_links))
    return {
        "name": "random",
        "gravity": draw(gravities(tilted=tilted)),
        "platform": {
            "mass": draw(_floats(1.0, 500.0)),
            "inertia": draw(_floats(0.01, 50.0)),
            "mount": [draw(_floats(-0.5, 0.5)), draw(_floats(-0.5, 0.5))],
            "radius": draw(_floats(0.1, 1.0)),
        },
        "arm": [draw(link_dicts(armature=armature)) for _ in range(k)],
    }


def robot_specs(
    min_links: int = 1,
    max_links: int = MAX_LINKS,
    tilted: bool = True,
    armature: bool = True,
) -> st.SearchStrategy[RobotSpec]:
    """Random validated robots (see :func:`robot_dicts` for the arguments and ranges)."""
    return robot_dicts(min_links, max_links, tilted, armature).map(
        lambda d: robot_from_dict(d, source="<hypothesis>")
    )
