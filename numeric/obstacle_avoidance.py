"""The platform's repulsive velocity from sensed obstacles (Section 5.2.1).

Every obstacle inside its sphere of influence contributes, weighted, to one repulsive
velocity of the platform's x-y joints:

.. math::

    \\dot q_{n_{xy}} = -\\sum_{i:\\ \\|d_{0i}\\| < d_{so i}} w_i K_s
        \\left(\\frac{d_{so i}}{\\|d_{0i}\\|} - 1\\right) \\frac{d_{0i}}{\\|d_{0i}\\|}

**The sign.** Here :math:`d_{0i}` is the vector *from the platform to obstacle i*. Inside the
sphere :math:`d_{so i}/\\|d_{0i}\\| - 1 > 0`, so each term is a positive multiple of
:math:`-d_{0i}/\\|d_{0i}\\|`, the unit vector pointing from the obstacle back to the platform:
the minus sign of the paper is right for this orientation of :math:`d_{0i}` (and would attract the
platform to the obstacle if :math:`d_{0i}` pointed from the obstacle to the platform).

**Continuity.** A term's magnitude :math:`K_s (d_{so}/d - 1)` is zero at :math:`d = d_{so}`, so an
obstacle entering or leaving the sphere changes the velocity continuously; and because every
obstacle inside is summed (not only the closest, which is the paper's reason for the sum), two
obstacles swapping which is closer change nothing at the swap. The weights :math:`w_i` are fixed
per sensor or obstacle (the paper leaves them open). A state-dependent normalisation such as
:math:`w_i = 1/(\\text{number inside})` is deliberately not offered: it jumps whenever an obstacle
enters, which is the discontinuity the sum is there to avoid.

The result is the platform's part of the desired null-space velocity :math:`\\dot\\phi` of the
null-space law (Eq. 8); :func:`null_space_velocity` places it there.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from numpy.typing import NDArray

from symbolic.errors import GainError, StateError

__all__ = ["null_space_velocity", "repulsive_velocity", "sonar_obstacle_vectors"]

Array = NDArray[np.float64]


def _positive(value: Any, name: str, count: int, allow_zero: bool) -> Array:
    """``value`` as ``count`` finite numbers > 0 (or ≥ 0), from a scalar or a (count,) array."""
    arr = np.asarray(value, dtype=float)
    if arr.ndim == 0:
        arr = np.full(count, float(arr))
    elif arr.shape != (count,):
        raise StateError(f"{name} must be a number or an array of {count} numbers (one per obstacle), got shape {arr.shape}")
    bad = ~np.isfinite(arr) | ((arr < 0) if allow_zero else (arr <= 0))
    if bad.any():
        i = int(np.flatnonzero(bad)[0])
        rule = "finite and ≥ 0" if allow_zero else "finite and > 0"
        raise (GainError if name in ("K_s", "weights") else StateError)(f"{name}[{i}] is {float(arr[i])!r}; it must be {rule}")
    return arr


def repulsive_velocity(
    d0: Any, influence: Any, gain: float, weights: Any = None
) -> Array:
    """The platform's x-y repulsive velocity of Section 5.2.1, summed over every obstacle inside.

    .. math::

        \\dot q_{n_{xy}} = -\\sum_{i:\\ \\|d_{0i}\\| < d_{so i}} w_i K_s
            \\left(\\frac{d_{so i}}{\\|d_{0i}\\|} - 1\\right) \\frac{d_{0i}}{\\|d_{0i}\\|}

    Args:
        d0: (k, 2) vectors from the platform to each obstacle, world frame (m); k may be 0.
            Rows with infinite entries (a sensor that saw nothing) are outside every sphere.
        influence: d_so, the radius of the sphere of influence (m), one for all or (k,).
        gain: K_s (m/s), ≥ 0.
        weights: w_i ≥ 0, one for all or (k,); default 1.

    Returns:
        (2,) velocity (m/s) in the world frame, pointing away from the obstacles.

    Raises:
        StateError: wrong shapes, NaN, a non-positive sphere of influence, or an obstacle at
            zero distance (its direction is undefined).
        GainError: a negative or non-finite K_s or weight.
    """
    d = np.asarray(d0, dtype=float)
    if d.ndim != 2 or d.shape[1] != 2:
        raise StateError(f"d0 must be a (k, 2) array of platform-to-obstacle vectors, got shape {d.shape}")
    if np.isnan(d).any():
        i = int(np.flatnonzero(np.isnan(d).any(axis=1))[0])
        raise StateError(f"d0[{i}] is {d[i].tolist()}; obstacle vectors must not be NaN (use inf for 'nothing seen')")
    if not (isinstance(gain, (int, float, np.floating, np.integer)) and math.isfinite(gain) and gain >= 0):
        raise GainError(f"K_s is {gain!r}; it must be a finite number ≥ 0 (m/s)")
    k = d.shape[0]
    d_so = _positive(influence, "influence", k, allow_zero=False)
    w = np.ones(k) if weights is None else _positive(weights, "weights", k, allow_zero=True)
    seen = np.isfinite(d).all(axis=1)
    dist = np.full(k, np.inf)
    dist[seen] = np.hypot(d[seen, 0], d[seen, 1])
    if (dist == 0).any():
        i = int(np.flatnonzero(dist == 0)[0])
        raise StateError(f"obstacle {i} is at zero distance from the platform; its repulsion direction is undefined")
    inside = dist < d_so
    if not inside.any():
        return np.zeros(2)
    di, ri = d[inside], dist[inside]
    magnitude = w[inside] * gain * (d_so[inside] / ri - 1.0)
    return -(magnitude / ri) @ di  # type: ignore[no-any-return]


def sonar_obstacle_vectors(ranges: Any, beam_angles: Any, yaw: float) -> Array:
    """Platform-to-obstacle vectors (world frame) from a sonar ring's ranges.

    Each beam j looks along ``yaw + beam_angles[j]`` and reports the distance from the ring
    to the echo; the vector is that distance along the beam. The distance is measured from the
    ring (the platform's skin), not its centre, so the repulsion of a term grows without bound
    as an obstacle approaches the platform, not only as it approaches the centre.

    Args:
        ranges: (k,) distances (m) ≥ 0; ``inf`` where a beam saw nothing.
        beam_angles: (k,) beam directions in the platform frame (rad).
        yaw: the platform heading (rad).

    Returns:
        (k, 2) vectors for :func:`repulsive_velocity` (rows of ``inf`` for beams that saw nothing).
    """
    r = np.asarray(ranges, dtype=float)
    a = np.asarray(beam_angles, dtype=float)
    if r.ndim != 1 or a.shape != r.shape:
        raise StateError(f"ranges and beam_angles must be 1-D arrays of one length, got shapes {r.shape} and {a.shape}")
    if np.isnan(r).any() or (r < 0).any():
        i = int(np.flatnonzero(np.isnan(r) | (r < 0))[0])
        raise StateError(f"ranges[{i}] is {float(r[i])!r}; a sonar range is a distance ≥ 0, or inf for no echo")
    if not np.isfinite(a).all() or not math.isfinite(yaw):
        raise StateError("beam_angles and yaw must be finite (rad)")
    out = np.full((r.size, 2), np.inf)
    seen = np.isfinite(r)
    heading = yaw + a[seen]
    out[seen, 0] = r[seen] * np.cos(heading)
    out[seen, 1] = r[seen] * np.sin(heading)
    return out


def null_space_velocity(n: int, platform_xy: Any, base: Any = None) -> Array:
    """The desired null-space velocity φ̇ (n,) of Eq. 8 with the platform's x-y part set.

    Args:
        n: number of joints.
        platform_xy: (2,) repulsive velocity (from :func:`repulsive_velocity`).
        base: (n,) φ̇ to add it to (default zeros: no other null-space motion asked for).
    """
    v = np.asarray(platform_xy, dtype=float)
    if v.shape != (2,) or not np.isfinite(v).all():
        raise StateError(f"platform_xy must be 2 finite numbers (m/s), got {v!r}")
    phi = np.zeros(n) if base is None else np.array(base, dtype=float)
    if phi.shape != (n,) or not np.isfinite(phi).all():
        raise StateError(f"base must be {n} finite numbers (the null-space velocity φ̇), got shape {phi.shape}")
    phi[:2] += v
    return phi
