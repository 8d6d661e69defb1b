"""The scenario's world: external forces at named points, walls, static obstacles.

Heights: the arm moves in the plane z = 0 (its capsules span |z| ≤ 0.02 m, see :mod:`sim.mjcf`),
the platform body lies below it, the sonar rings on its side (:mod:`sim.sonar`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Sequence

from symbolic.errors import ScenarioError

__all__ = ["ExternalForce", "Obstacle", "Wall"]


@dataclass(frozen=True)
class ExternalForce:
    """A constant world-frame force on a named point, on for ``start_s <= t < stop_s``.

    Attributes:
        point: ``"platform"`` (its centre), ``"seg<k>"`` (the end of arm segment k, 1-based) or
            ``"tool"``.
        force: (F_x, F_y) in newtons, world frame.
    """

    point: str
    force: tuple[float, float]
    start_s: float = 0.0
    stop_s: float = math.inf


@dataclass(frozen=True)
class Wall:
    """A plane the tool point presses into: force k · penetration along the normal.

    Attributes:
        point: a point of the surface (x, y), m.
        normal: the surface normal (x, y) pointing out of the object, into free space (unit).
        stiffness: k, N/m.
        damping: N s/m, acting only while in contact and only against penetration speed.
    """

    point: tuple[float, float]
    normal: tuple[float, float]
    stiffness: float
    damping: float = 0.0

    def __post_init__(self) -> None:
        if not abs(math.hypot(*self.normal) - 1.0) < 1e-9:
            raise ScenarioError(f"wall normal must be a unit vector, got {self.normal} (norm {math.hypot(*self.normal)})")
        if not (math.isfinite(self.stiffness) and self.stiffness > 0):
            raise ScenarioError(f"wall stiffness must be a finite number > 0 N/m, got {self.stiffness!r}")
        if not (math.isfinite(self.damping) and self.damping >= 0):
            raise ScenarioError(f"wall damping must be a finite number >= 0 N s/m, got {self.damping!r}")

    def mjcf(self, name: str) -> str:
        """The wall drawn as a slab behind its surface (contype 0: the force is the plant's spring)."""
        nx, ny = self.normal
        cx, cy = self.point[0] - 0.05 * nx, self.point[1] - 0.05 * ny
        return (f'<geom name="{name}" type="box" pos="{cx!r} {cy!r} 0" size="0.05 2 0.4" '
                f'euler="0 0 {math.atan2(ny, nx)!r}" rgba="0.6 0.6 0.6 0.5" contype="0" conaffinity="0"/>')

    def penetration(self, p: Sequence[float]) -> float:
        """Depth of ``p`` inside the object (m, negative outside)."""
        return (self.point[0] - p[0]) * self.normal[0] + (self.point[1] - p[1]) * self.normal[1]


@dataclass(frozen=True)
class Obstacle:
    """A static vertical cylinder.

    Attributes:
        name: geom name in the MuJoCo model (unique within a scenario).
        center: (x, y) in m, world frame.
        radius: m.
        z_range: (bottom, top) in m; the arm's plane is z = 0, the sonar rings lie below it.
        collides_with_arm: write it as a geom the arm's capsules collide with. It must then
            reach the arm's plane (bottom < 0.02 < ... or top > −0.02).
    """

    name: str
    center: tuple[float, float]
    radius: float
    z_range: tuple[float, float]
    collides_with_arm: bool = False

    def __post_init__(self) -> None:
        if not (math.isfinite(self.radius) and self.radius > 0):
            raise ScenarioError(f"obstacle {self.name!r}: radius must be a finite number > 0 m, got {self.radius!r}")
        lo, hi = self.z_range
        if not lo < hi:
            raise ScenarioError(f"obstacle {self.name!r}: z_range must be (bottom, top) with bottom < top, got {self.z_range}")
        if self.collides_with_arm and not (lo < 0.02 and hi > -0.02):
            raise ScenarioError(
                f"obstacle {self.name!r} collides with the arm but its z_range {self.z_range} misses the arm's plane |z| <= 0.02 m"
            )

    def mjcf(self) -> str:
        """The obstacle as an MJCF geom (contact bit 1 = the arm's, when it collides with the arm)."""
        lo, hi = self.z_range
        aff = "1" if self.collides_with_arm else "0"
        rgba = "0.85 0.2 0.2 0.8" if self.collides_with_arm else "0.2 0.7 0.3 0.8"
        return (f'<geom name="{self.name}" type="cylinder" pos="{self.center[0]!r} {self.center[1]!r} {(lo + hi) / 2!r}" '
                f'size="{self.radius!r} {(hi - lo) / 2!r}" contype="0" conaffinity="{aff}" rgba="{rgba}"/>')


