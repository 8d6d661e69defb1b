"""The generic starting configuration of a robot: platform at the origin, arm in an even arc."""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

from symbolic.errors import ScenarioError
from symbolic.robot import RobotSpec

__all__ = ["initial_configuration"]


def _arc_tool(spec: RobotSpec, bend: float) -> tuple[NDArray[np.float64], float]:
    """Arm angles of an even arc with relative bend ``bend`` and the tool's distance from the base."""
    k = spec.nt
    q = np.full(k, bend)
    phi = np.cumsum(q)
    lengths = np.array([link.length for link in spec.arm])
    tip = np.array([lengths @ np.cos(phi), lengths @ np.sin(phi)])
    q[0] -= math.atan2(tip[1], tip[0])  # turn the arc so the tool lies straight ahead
    return q, float(np.hypot(*tip))


def initial_configuration(spec: RobotSpec, reach: float = 0.5) -> NDArray[np.float64]:
    """The starting q: platform at the origin heading +x, the arm an even arc, tool straight ahead.

    Every arm joint after the first bends by the same angle β ∈ [0, π], the first turns the arc
    so that the tool lies on the platform's heading through the arm base, and β is the smallest
    bend (found by a scan and bisection) that puts the tool at

    .. math:: d = d_{min} + \\rho\\,(L - d_{min}),\\qquad d_{min} = \\max(0,\\ 2 l_{max} - L)

    from the base: ``reach`` ρ of the way from the chain's shortest possible tool distance to its
    full length L (for equal links d_min = 0: the paper robot's tool starts at half its reach).
    One link cannot bend: it points straight ahead. Joint limits are respected where the arc or
    its mirror image allows; otherwise a :class:`ScenarioError` says so.

    Raises:
        ScenarioError: ``reach`` outside (0, 1), a distance no even arc reaches, or joint limits
            that exclude the arc.
    """
    if not 0 < reach < 1:
        raise ScenarioError(f"reach must be a fraction in (0, 1), got {reach!r}")
    lengths = [link.length for link in spec.arm]
    total = sum(lengths)
    d_min = max(0.0, 2 * max(lengths) - total)
    target = d_min + reach * (total - d_min)
    if spec.nt == 1:
        arm = np.zeros(1)
    else:
        betas = np.linspace(0.0, math.pi, 721)
        chords = np.array([_arc_tool(spec, b)[1] for b in betas])
        below = np.flatnonzero(chords <= target)
        if not below.size:
            raise ScenarioError(
                f"no even arc of robot {spec.name!r} puts its tool {target:.4g} m from the base (arcs reach "
                f"{chords.min():.4g} to {total:.4g} m); choose a larger reach or pass q0"
            )
        lo, hi = betas[below[0] - 1], betas[below[0]]
        for _ in range(80):
            mid = 0.5 * (lo + hi)
            if _arc_tool(spec, mid)[1] > target:
                lo = mid
            else:
                hi = mid
        arm = _arc_tool(spec, 0.5 * (lo + hi))[0]
    for i, link in enumerate(spec.arm):
        if link.limits is not None and not (link.limits[0] <= arm[i] <= link.limits[1]):
            flipped = -arm  # the mirror-image arc
            if all(l.limits is None or l.limits[0] <= flipped[j] <= l.limits[1] for j, l in enumerate(spec.arm)):
                arm = flipped
                break
            raise ScenarioError(
                f"the initial arc puts q{i + 1} at {arm[i]:.3f} rad, outside its limits {link.limits}; "
                "pass q0 or a different reach"
            )
    return np.concatenate([np.zeros(3), arm])
