"""The task references of the scenarios, sampled at every control step.

Precomputed once per run: the control loop then only picks the row of its step (the
generated law's inputs r, ṙ, r̈ lie side by side, so one row is one copy).
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

from symbolic.errors import ScenarioError

from .scenarios import Circle, Hold, Scenario

__all__ = ["reference_trajectory", "smoothstep"]

Array = NDArray[np.float64]


def smoothstep(u: Array) -> tuple[Array, Array, Array]:
    """Quintic s(u) = 10u³ − 15u⁴ + 6u⁵ on [0, 1] (0 before, 1 beyond), with s' and s''.

    .. math:: s(u) = 10u^3 - 15u^4 + 6u^5,\\quad s'(u) = 30u^2(1-u)^2,\\quad s''(u) = 60u(1-u)(1-2u)
    """
    u = np.clip(np.asarray(u, dtype=float), 0.0, 1.0)
    s = u**3 * (10 - 15 * u + 6 * u**2)
    ds = 30 * u**2 * (1 - u) ** 2
    dds = 60 * u * (1 - u) * (1 - 2 * u)
    return s, ds, dds


def reference_trajectory(scenario: Scenario, tool0: Array, t: Array) -> tuple[Array, Array, Array]:
    """r, ṙ, r̈ (each (len(t), m)) of the scenario's reference for an initial tool point (m = 2, 3 or 6).

    A circle's phase θ(t) has θ̇ = ω s(t / T_r) (ω = 2π/period, s the quintic smoothstep, T_r
    the ramp), so θ = ω T_r (2.5u⁴ − 3u⁵ + u⁶) during the ramp (u = t/T_r) and ω (t − T_r/2)
    after it; then

    .. math::

        r = c + R\\,(\\cos(\\theta + \\pi), \\sin(\\theta + \\pi)),\\quad
        \\dot r = R\\dot\\theta\\,(-\\sin, \\cos),\\quad
        \\ddot r = R\\ddot\\theta\\,(-\\sin, \\cos) - R\\dot\\theta^2(\\cos, \\sin)

    with the centre c one radius ahead (+x) of the tool, so the circle starts at the tool.
    A hold moves from the tool by ``offset`` along the smoothstep over its ramp.

    A spatial tool point (x, y, z) gets the same reference in the horizontal plane at its start
    height: the circle lies in that plane, a hold's offset is horizontal, z stays put. A pose
    task's x = [p; φ] holds its start orientation φ (ṙ, r̈: zero angular velocity and acceleration).
    """
    tool0 = np.asarray(tool0, dtype=float)
    t = np.asarray(t, dtype=float)
    if tool0.shape == (6,):
        point = reference_trajectory(scenario, tool0[:3], t)
        held = (np.tile(tool0[3:], (len(t), 1)), np.zeros((len(t), 3)), np.zeros((len(t), 3)))
        r, dr, ddr = (np.hstack([a, b]) for a, b in zip(point, held))
        return r, dr, ddr
    if tool0.shape == (3,):
        flat = reference_trajectory(scenario, tool0[:2], t)
        height = (np.full(len(t), tool0[2]), np.zeros(len(t)), np.zeros(len(t)))
        r, dr, ddr = (np.column_stack([a, z]) for a, z in zip(flat, height))
        return r, dr, ddr
    ref = scenario.reference
    if isinstance(ref, Circle):
        omega = 2 * math.pi / ref.period
        R = ref.radius
        if ref.ramp_s > 0:
            u = np.clip(t / ref.ramp_s, 0.0, 1.0)
            s, ds, _ = smoothstep(u)
            ramp = omega * ref.ramp_s * (2.5 * u**4 - 3 * u**5 + u**6)
            theta = np.where(t < ref.ramp_s, ramp, omega * (t - ref.ramp_s / 2))
            dtheta = omega * s
            ddtheta = omega * ds / ref.ramp_s
        else:
            theta, dtheta, ddtheta = omega * t, np.full_like(t, omega), np.zeros_like(t)
        c, sn = np.cos(theta + math.pi), np.sin(theta + math.pi)
        centre = tool0 + np.array([R, 0.0])
        radial = np.stack([c, sn], axis=1)
        tangent = np.stack([-sn, c], axis=1)
        r = centre + R * radial
        dr = R * dtheta[:, None] * tangent
        ddr = R * ddtheta[:, None] * tangent - R * (dtheta**2)[:, None] * radial
        return r, dr, ddr
    if isinstance(ref, Hold):
        off = np.asarray(ref.offset, dtype=float)
        if ref.ramp_s > 0:
            s, ds, dds = smoothstep(t / ref.ramp_s)
            return tool0 + s[:, None] * off, (ds / ref.ramp_s)[:, None] * off, (dds / ref.ramp_s**2)[:, None] * off
        return tool0 + np.zeros((len(t), 1)) + off, np.zeros((len(t), 2)), np.zeros((len(t), 2))
    raise ScenarioError(f"unknown reference type {type(ref).__name__}; use sim.scenarios.Circle or Hold")
