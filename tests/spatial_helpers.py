"""Shared by the spatial-robot tests: the vendored descriptions, a Panda-on-a-base robot file,
random states within the joints' limits, and batch evaluation of a CasADi function."""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import numpy as np

DESCRIPTIONS = Path(__file__).resolve().parent.parent / "symbolic" / "robots" / "descriptions"
ERD = DESCRIPTIONS / "example-robot-data" / "robots"
PANDA = ERD / "panda_description" / "urdf" / "panda.urdf"
UR5 = ERD / "ur_description" / "urdf" / "ur5_robot.urdf"
UR5_MJCF = DESCRIPTIONS / "ur5-mjcf" / "ur5_on_base.xml"


def panda_on_base(name: str = "panda-on-base-test", task: str = "position") -> str:
    """The Panda URDF on a holonomic base (mount rotated, so no axis is special), as robot-file text."""
    return f"""
name = "{name}"
description = "{PANDA}"
tool = "panda_hand"
tool_offset = [0.0, 0.0, 0.1034]
task = "{task}"
velocity = ["base_x", "base_y", "base_yaw"]
[base]
mass = 60.0
inertia = 1.35
mount = [0.1, 0.0, 0.335]
rpy = [0.0, 0.0, 0.3]
"""


def batch(f: Any, Q: np.ndarray, DQ: np.ndarray) -> list[np.ndarray]:
    """f at N states at once (``f.map``): each output as (N, rows) or (N, rows, cols)."""
    N = len(Q)
    out = []
    for k, value in enumerate(f.map(N)(Q.T, DQ.T)):
        rows, cols = f.size1_out(k), f.size2_out(k)
        a = np.array(value)
        out.append(a.T if cols == 1 else a.reshape(rows, N, cols).transpose(1, 0, 2))
    return out


def random_states(spec: Any, N: int, seed: int) -> tuple[np.ndarray, np.ndarray]:
    """q within each joint's limits (else [−π, π] rad, [−1, 1] m), dq in [−2, 2]."""
    rng = np.random.default_rng(seed)
    Q = np.empty((N, spec.n))
    for step, i in zip(spec.reduced.steps, spec.reduced.q_index):
        j = step.joint
        lo, hi = j.limits if j.limits else ((-math.pi, math.pi) if j.type == "revolute" else (-1.0, 1.0))
        Q[:, i] = rng.uniform(lo, hi, N)
    return Q, rng.uniform(-2.0, 2.0, (N, spec.n))
