"""The platform's sonar ring (XR4000: 48 beams, two rings of 24, 15° apart).

The sonar sees an obstacle (:class:`sim.environment.Obstacle`) when a beam's height lies within
the obstacle's height range: posts below the arm's plane are seen, shelves above the rings at the
arm's height are not (the paper's Section 5.5: obstacles near the platform detected, others hit
the arm undetected).

The sonar is modelled as rays (a real transducer has a ~25° cone; rays are the idealisation the
paper's repulsion law needs: a distance and a direction per beam), intersected analytically with
the cylinders and with walls (planes). ``tests/test_plant.py`` checks the intersection against
MuJoCo's own ``mj_ray``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Sequence

import numpy as np
from numpy.typing import ArrayLike, NDArray

from symbolic.errors import ScenarioError

from .environment import Obstacle, Wall

__all__ = ["SonarRing", "echo_vectors"]


@dataclass(frozen=True)
class SonarRing:
    """Rings of range sensors on the platform's rim.

    Attributes:
        beams_per_ring: beams in one ring, evenly spaced in azimuth (XR4000: 24, 15° apart).
        heights: height (m) of each ring (XR4000: two rings).
        radius: distance of the transducers from the platform centre (XR4000: 0.30 m).
        ring_offsets_deg: azimuth of each ring's first beam relative to the heading.
        max_range: beyond this a beam reports ``max_range`` (no echo), m.
        min_range: nearer echoes report ``min_range`` (the transducer's blind zone), m.
        rate_hz: sweeps per second (the runner holds a sweep until the next).
        noise_std: standard deviation of Gaussian range noise (m), drawn from the run's seeded
            generator; 0 for exact ranges.
    """

    beams_per_ring: int = 24
    heights: tuple[float, ...] = (-0.07, -0.17)
    radius: float = 0.30
    ring_offsets_deg: tuple[float, ...] = (0.0, 0.0)
    max_range: float = 3.0
    min_range: float = 0.05
    rate_hz: float = 25.0
    noise_std: float = 0.0

    def __post_init__(self) -> None:
        if not (isinstance(self.beams_per_ring, int) and self.beams_per_ring >= 1):
            raise ScenarioError(f"sonar beams_per_ring must be an integer >= 1, got {self.beams_per_ring!r}")
        if len(self.heights) != len(self.ring_offsets_deg) or not self.heights:
            raise ScenarioError(
                f"sonar needs one azimuth offset per ring: {len(self.heights)} heights, {len(self.ring_offsets_deg)} offsets"
            )
        if not (0 <= self.min_range < self.max_range and math.isfinite(self.max_range)):
            raise ScenarioError(f"sonar ranges must satisfy 0 <= min_range < max_range < inf, got {self.min_range}, {self.max_range}")
        if not (math.isfinite(self.rate_hz) and self.rate_hz > 0):
            raise ScenarioError(f"sonar rate_hz must be a finite number > 0, got {self.rate_hz!r}")
        if not (math.isfinite(self.noise_std) and self.noise_std >= 0):
            raise ScenarioError(f"sonar noise_std must be a finite number >= 0 m, got {self.noise_std!r}")

    @property
    def n_beams(self) -> int:
        return self.beams_per_ring * len(self.heights)

    def beam_angles(self) -> NDArray[np.float64]:
        """Beam azimuths in the platform frame (rad), ring by ring."""
        step = 2 * math.pi / self.beams_per_ring
        return np.concatenate([math.radians(off) + step * np.arange(self.beams_per_ring) for off in self.ring_offsets_deg])

    def beam_heights(self) -> NDArray[np.float64]:
        return np.repeat(np.asarray(self.heights, dtype=float), self.beams_per_ring)

    def beams(self, pose: ArrayLike) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """World-frame origins (N, 2) and unit directions (N, 2) of the beams at ``pose`` = (x, y, yaw)."""
        x, y, yaw = (float(v) for v in np.asarray(pose, dtype=float)[:3])
        a = yaw + self.beam_angles()
        u = np.stack([np.cos(a), np.sin(a)], axis=1)
        return np.array([x, y]) + self.radius * u, u

    def measure(
        self,
        pose: ArrayLike,
        obstacles: Sequence[Obstacle],
        walls: Sequence[Wall] = (),
        rng: np.random.Generator | None = None,
    ) -> NDArray[np.float64]:
        """Ranges (m) of every beam from the transducer to the nearest echo.

        A ray o + s u meets a cylinder of centre c and radius ρ where
        ``s = b − sqrt(b² − (|o − c|² − ρ²))``, ``b = u·(c − o)``; a wall with surface point p
        and outward normal n where ``s = n·(p − o) / (n·u)`` for ``n·u < 0``.

        Args:
            pose: platform (x, y, yaw).
            obstacles: cylinders; only those whose height range holds a beam's height echo it.
            walls: planes, seen at every height.
            rng: generator for the range noise (needed when ``noise_std > 0``).
        """
        origins, dirs = self.beams(pose)
        heights = self.beam_heights()
        ranges = np.full(len(origins), self.max_range)
        for ob in obstacles:
            seen = (heights >= ob.z_range[0]) & (heights <= ob.z_range[1])
            if not seen.any():
                continue
            rel = np.asarray(ob.center) - origins
            b = np.einsum("ij,ij->i", rel, dirs)
            disc = b * b - (np.einsum("ij,ij->i", rel, rel) - ob.radius**2)
            root = np.sqrt(np.maximum(disc, 0.0))
            near = b - root
            # A transducer inside the obstacle echoes at once (s = 0 via the far root test).
            s = np.where(near >= 0, near, np.where(b + root >= 0, 0.0, np.inf))
            hit = seen & (disc >= 0)
            ranges = np.where(hit & (s < ranges), s, ranges)
        for w in walls:
            n = np.asarray(w.normal)
            cosang = dirs @ n
            dist = (np.asarray(w.point) - origins) @ n
            with np.errstate(divide="ignore", invalid="ignore"):
                s = np.where(cosang < 0, dist / cosang, np.inf)
            s = np.where(dist >= 0, 0.0, s)  # transducer behind the surface: inside the object
            ranges = np.minimum(ranges, np.where(s >= 0, s, np.inf))
        if self.noise_std > 0:
            if rng is None:
                raise ScenarioError("sonar noise_std > 0 needs a seeded generator (rng) for reproducible runs")
            echo = ranges < self.max_range
            ranges = np.where(echo, ranges + rng.normal(0.0, self.noise_std, size=ranges.shape), ranges)
        return np.clip(ranges, self.min_range, self.max_range)


def echo_vectors(ring: SonarRing, pose: ArrayLike, ranges: ArrayLike) -> NDArray[np.float64]:
    """The vectors d_0i from the platform's rim to each echo (world frame), one row per beam with an echo.

    These are the d_0i of Section 5.2.1's repulsive velocity: direction and distance of an
    obstacle point as the platform sees it. Beams that report ``max_range`` (no echo) are left out.
    """
    r = np.asarray(ranges, dtype=float)
    _, dirs = ring.beams(pose)
    echo = r < ring.max_range
    return dirs[echo] * r[echo, None]
