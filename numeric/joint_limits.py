"""The ranges the checks sample joint positions from, and the speed box of the K_n bounds.

Planar robots keep the ranges their checks always used: x, y in [−1, 1] m, yaw in [−π, π],
arm joints within their limits (else [−π, π]), one speed bound for every joint. A spatial
robot's come from its description: each path joint's limits (URDF ``<limit>``, MJCF ``range``;
else [−π, π] for a revolute joint and [−1, 1] m for a prismatic one) and, for the speed box,
each joint's velocity limit (URDF ``<limit velocity>``; the ``[base]`` table's ``max_speed`` and
``max_yaw_rate`` for its joints), falling back to the common bound where the file has none.
"""

from __future__ import annotations

from typing import Any

import numpy as np

__all__ = ["position_ranges", "speed_limits"]


def position_ranges(spec: Any) -> tuple[np.ndarray, np.ndarray]:
    """Lower and upper sampling bounds of each joint position, in q order."""
    if spec.kind != "spatial":
        lo = [-1.0, -1.0, -np.pi] + [(link.limits or (-np.pi, np.pi))[0] for link in spec.arm]
        hi = [1.0, 1.0, np.pi] + [(link.limits or (-np.pi, np.pi))[1] for link in spec.arm]
        return np.array(lo), np.array(hi)
    low, high = np.zeros(spec.n), np.zeros(spec.n)
    for step, i in zip(spec.reduced.steps, spec.reduced.q_index):
        j = step.joint
        default = (-np.pi, np.pi) if j.type == "revolute" else (-1.0, 1.0)
        low[i], high[i] = j.limits if j.limits is not None else default
    return low, high


def speed_limits(spec: Any, default: float) -> np.ndarray:
    """Each joint's speed bound (rad/s, m/s), in q order: the description's, else ``default``."""
    out = np.full(spec.n, float(default))
    if spec.kind != "spatial":
        return out
    base = spec.base
    for step, i in zip(spec.reduced.steps, spec.reduced.q_index):
        j = step.joint
        limit = j.velocity_limit
        if base is not None and j.name in ("base_x", "base_y"):
            limit = base.max_speed
        elif base is not None and j.name == "base_yaw":
            limit = base.max_yaw_rate
        if limit is not None and limit > 0:
            out[i] = float(limit)
    return out
