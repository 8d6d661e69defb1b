"""The task PD loop run at a sample time T_s with a delay of d samples: its stability region.

Section 3.2.1 warns that a large K_p "can cause instability of the real system, because real
system often has time delays". Under ideal computed-torque control each task axis is a double
integrator driven by the commanded task acceleration (Eq. 14 with the error's sign folded in):
:math:`\\ddot y = u`. A digital controller samples position and velocity every T_s, computes
:math:`u_k = -(k_p y_{k-d} + k_d \\dot y_{k-d})` (d samples of computation and communication
delay) and holds it (zero-order hold). The ZOH discretisation is

.. math::

    x_{k+1} = \\begin{bmatrix} 1 & T_s \\\\ 0 & 1 \\end{bmatrix} x_k
            + \\begin{bmatrix} T_s^2/2 \\\\ T_s \\end{bmatrix} u_k,

and the loop's characteristic polynomial (from :math:`K(zI-A)^{-1}B = \\frac{k_p T_s^2 (z+1)/2 +
k_d T_s (z-1)}{(z-1)^2}`) is

.. math:: p(z) = z^d (z-1)^2 + \\tfrac{1}{2}k_p T_s^2 (z+1) + k_d T_s (z-1).

The loop is stable when every root lies inside the unit circle. p depends on the gains only
through :math:`\\kappa_p = k_p T_s^2` and :math:`\\kappa_d = k_d T_s`, so the region in
(K_p, K_d) of a 100 Hz loop is that of a 1 kHz loop scaled by 1/100 in K_p and 1/10 in K_d.
Unlike the continuous Eq. 14 (stable for every k_p, k_d > 0), the sampled loop has an upper
bound on K_d too: for d = 0 the Jury conditions give :math:`0 < k_d T_s < 2` and
:math:`0 < k_p T_s < 2 k_d`.

Scalar gains (K = k I) only: the axes then decouple and each is the loop above.
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass
from typing import Any

import control
import numpy as np

from symbolic.errors import GainError

from .linear_analysis import as_gain_matrix

__all__ = [
    "characteristic_polynomial",
    "spectral_radius",
    "sampled_plant",
    "sampled_loop",
    "sampled_closed_loop",
    "StabilityRegion",
    "stability_region",
    "GainVerdict",
    "assess_gains",
]

Array = np.ndarray

# Lowest kappa_p = kp Ts² scanned. As kp -> 0+ a root approaches z = 1 from inside, so an
# interval that reaches this floor extends to 0+ (kp = 0 itself is marginal).
KAPPA_P_FLOOR = 1e-9
# Bisection on log kp: 60 halvings of a 1e10 ratio leave a relative error ~ 2e-17.
BISECTION_STEPS = 60


def _check_sampling(Ts: Any, delay: Any) -> tuple[float, int]:
    if isinstance(Ts, bool) or not isinstance(Ts, (int, float, np.integer, np.floating)) or not (np.isfinite(Ts) and Ts > 0):
        raise GainError(f"sample time Ts must be a positive finite number of seconds, got {Ts!r}")
    if isinstance(delay, bool) or not isinstance(delay, (int, np.integer)) or delay < 0:
        raise GainError(f"delay must be a non-negative integer number of samples, got {delay!r}")
    return float(Ts), int(delay)


def _scalar_gain(value: Any, name: str) -> float:
    return float(as_gain_matrix(value, 1, name)[0, 0])


def characteristic_polynomial(kp: float, kd: float, Ts: float, delay: int) -> Array:
    """Coefficients of :math:`p(z) = z^d (z-1)^2 + \\tfrac12 k_p T_s^2 (z+1) + k_d T_s (z-1)`, highest first."""
    Ts, d = _check_sampling(Ts, delay)
    kp, kd = _scalar_gain(kp, "kp"), _scalar_gain(kd, "kd")
    return _coefficients(np.array([kp * Ts**2]), np.array([kd * Ts]), d)[0]


def _coefficients(kappa_p: Array, kappa_d: Array, d: int) -> Array:
    """(..., d + 3) coefficients of p for arrays of kappa_p = kp Ts², kappa_d = kd Ts."""
    coeffs = np.zeros(kappa_p.shape + (d + 3,))
    coeffs[..., :3] = [1.0, -2.0, 1.0]
    coeffs[..., -2] += 0.5 * kappa_p + kappa_d
    coeffs[..., -1] += 0.5 * kappa_p - kappa_d
    return coeffs


def _radius(kappa_p: Array, kappa_d: Array, d: int) -> Array:
    """Largest root modulus of p, batched through companion matrices."""
    coeffs = _coefficients(kappa_p, kappa_d, d)
    deg = d + 2
    comp = np.zeros(kappa_p.shape + (deg, deg))
    comp[..., 0, :] = -coeffs[..., 1:]
    comp[..., np.arange(1, deg), np.arange(deg - 1)] = 1.0
    return np.abs(np.linalg.eigvals(comp)).max(axis=-1)


def spectral_radius(kp: Any, kd: Any, Ts: float, delay: int) -> Array:
    """The closed loop's largest pole modulus, for arrays of gains of one shape (stable when < 1).

    Args:
        kp, kd: arrays of the same shape (build a grid with ``np.meshgrid``), non-negative.
    """
    Ts, d = _check_sampling(Ts, delay)
    kp_arr, kd_arr = np.asarray(kp, dtype=float), np.asarray(kd, dtype=float)
    if kp_arr.shape != kd_arr.shape:
        raise GainError(f"kp and kd must have the same shape, got {kp_arr.shape} and {kd_arr.shape}")
    for name, arr in (("kp", kp_arr), ("kd", kd_arr)):
        bad = ~np.isfinite(arr) | (arr < 0)
        if bad.any():
            raise GainError(f"{name} must be finite and non-negative; got {arr[bad].ravel()[0]!r}")
    return _radius(kp_arr * Ts**2, kd_arr * Ts, d)


def sampled_plant(Ts: float, delay: int) -> control.StateSpace:
    """The double integrator ÿ = u behind a ZOH at Ts, with d samples of input delay (python-control).

    Outputs y and ẏ (the controller reads both).
    """
    Ts, d = _check_sampling(Ts, delay)
    plant = control.c2d(control.ss([[0.0, 1.0], [0.0, 0.0]], [[0.0], [1.0]], np.eye(2), np.zeros((2, 1))), Ts, "zoh")
    lag = control.ss(control.tf([1.0], [1.0] + [0.0] * d, Ts))  # z^-d
    return control.series(lag, plant)


def sampled_loop(kp: float, kd: float, Ts: float, delay: int) -> control.StateSpace:
    """The open loop L(z) = [k_p  k_d] P(z) z^{-d}, cut at the plant input (for margins)."""
    plant = sampled_plant(Ts, delay)
    gain = control.ss([], [], [], [[_scalar_gain(kp, "kp"), _scalar_gain(kd, "kd")]], dt=plant.dt)
    return control.series(plant, gain)


def sampled_closed_loop(kp: float, kd: float, Ts: float, delay: int) -> control.StateSpace:
    """The closed loop u = r − [k_p  k_d] y (python-control's ``feedback``), input r, outputs y, ẏ."""
    plant = sampled_plant(Ts, delay)
    gain = control.ss([], [], [], [[_scalar_gain(kp, "kp"), _scalar_gain(kd, "kd")]], dt=plant.dt)
    return control.feedback(plant, gain)


@dataclass(frozen=True)
class StabilityRegion:
    """Stable K_p intervals for each K_d of a grid.

    Attributes:
        Ts: sample time (s).
        delay: samples of delay.
        kd: the K_d grid (K,).
        intervals: per K_d, the stable K_p intervals (lo, hi); empty when none.
        kp_max: per K_d, the largest stable K_p (NaN when none).
        kp_floor, kp_ceiling: the scanned K_p range; an interval starting at kp_floor extends
            down to 0⁺, and no stable K_p exists above kp_ceiling (the product of the roots
            exceeds 1 there, see :func:`stability_region`).
    """

    Ts: float
    delay: int
    kd: Array
    intervals: tuple[tuple[tuple[float, float], ...], ...]
    kp_max: Array
    kp_floor: float
    kp_ceiling: float


def _bisect(lo: Array, hi: Array, kappa_d: Array, d: int, lo_stable: Array) -> Array:
    """Log-space bisection of the boundary between lo and hi (lo_stable tells which side is stable)."""
    for _ in range(BISECTION_STEPS):
        mid = np.sqrt(lo * hi)
        stable = _radius(mid, kappa_d, d) < 1.0
        move_lo = stable == lo_stable
        lo, hi = np.where(move_lo, mid, lo), np.where(move_lo, hi, mid)
    return np.where(lo_stable, lo, hi)


def stability_region(Ts: float, delay: int, kd: Any, samples: int = 400) -> StabilityRegion:
    """The stable (K_p, K_d) set of the sampled loop, as K_p intervals on a K_d grid.

    For each K_d, K_p is scanned on a log grid (``samples`` points) and every stable/unstable
    change is refined by bisection. The scan's top is proven: the product of p's roots has
    modulus :math:`|1 + \\kappa_p/2 - \\kappa_d|` (d = 0) or :math:`|\\kappa_p/2 - \\kappa_d|`
    (d ≥ 1), which must be < 1, so every stable point has
    :math:`\\kappa_p < 2(1 + \\kappa_d)` (d ≥ 1) or :math:`\\kappa_p < 2\\kappa_d` (d = 0).

    Args:
        Ts: sample time (s); delay: samples of delay.
        kd: 1-D grid of non-negative K_d values.
        samples: K_p scan points per K_d (≥ 10).
    """
    Ts, d = _check_sampling(Ts, delay)
    kd_arr = np.asarray(kd, dtype=float)
    if kd_arr.ndim != 1 or kd_arr.size == 0 or not np.isfinite(kd_arr).all() or (kd_arr < 0).any():
        raise GainError(f"kd must be a non-empty 1-D grid of finite non-negative values, got {kd!r}")
    if not isinstance(samples, (int, np.integer)) or samples < 10:
        raise GainError(f"samples must be an integer ≥ 10, got {samples!r}")
    kappa_d = kd_arr * Ts
    ceiling = 2.0 * (1.0 + float(kappa_d.max())) * 1.01  # 1 % above the proven bound
    grid = np.geomspace(KAPPA_P_FLOOR, ceiling, samples)
    KP, KD = np.meshgrid(grid, kappa_d)  # (K, samples)
    stable = _radius(KP, KD, d) < 1.0
    rows, cols = np.nonzero(stable[:, 1:] != stable[:, :-1])
    edges = _bisect(grid[cols], grid[cols + 1], kappa_d[rows], d, stable[rows, cols])
    intervals: list[tuple[tuple[float, float], ...]] = []
    kp_max = np.full(kd_arr.size, np.nan)
    for i in range(kd_arr.size):
        row_edges = iter(edges[rows == i] / Ts**2)
        spans = []
        start = KAPPA_P_FLOOR / Ts**2 if stable[i, 0] else None
        for c in cols[rows == i]:
            edge = next(row_edges)
            if stable[i, c]:  # stable → unstable
                spans.append((float(start), float(edge)))  # type: ignore[arg-type]
                start = None
            else:
                start = edge
        if start is not None:  # cannot happen (above the ceiling nothing is stable); kept honest
            spans.append((float(start), float(ceiling / Ts**2)))
        intervals.append(tuple(spans))
        if spans:
            kp_max[i] = spans[-1][1]
    return StabilityRegion(Ts, d, kd_arr, tuple(intervals), kp_max, KAPPA_P_FLOOR / Ts**2, ceiling / Ts**2)


@dataclass(frozen=True)
class GainVerdict:
    """Where one (K_p, K_d) sits in the sampled loop's region.

    Attributes:
        stable: every closed-loop pole inside the unit circle.
        spectral_radius: largest pole modulus (python-control's closed loop).
        kp_max: largest stable K_p at this K_d (NaN when none).
        kp_margin: kp_max / K_p (> 1 when stable).
        kd_interval: the stable K_d interval at this K_p (NaN, NaN when none).
        gain_margin: largest factor by which K_p and K_d together may grow (NaN when unstable).
        phase_margin_deg: phase margin in degrees.
        delay_margin_samples: extra delay (in samples) the loop tolerates, phase margin / (ω T_s).
    """

    kp: float
    kd: float
    Ts: float
    delay: int
    stable: bool
    spectral_radius: float
    kp_max: float
    kp_margin: float
    kd_interval: tuple[float, float]
    gain_margin: float
    phase_margin_deg: float
    delay_margin_samples: float


def _edge(stable_x: float, unstable_x: float, is_stable: Any) -> float:
    """Bisect the boundary between a stable and an unstable point of one parameter."""
    for _ in range(BISECTION_STEPS):
        mid = 0.5 * (stable_x + unstable_x)
        if is_stable(mid):
            stable_x = mid
        else:
            unstable_x = mid
    return stable_x


def _kd_interval(kp: float, Ts: float, d: int, samples: int = 2000) -> tuple[float, float]:
    """The stable K_d interval around the most stable K_d at this K_p (scan + bisection)."""
    kappa_p = kp * Ts**2
    # Proven top of the scan: Jury's (-1)^N p(-1) > 0 gives kappa_d < 2 for d = 0, and the
    # product of the roots, |kappa_p/2 - kappa_d| < 1, gives kappa_d < 1 + kappa_p/2 for d >= 1.
    top = 1.01 * (2.0 if d == 0 else 1.0 + 0.5 * kappa_p)
    grid = np.linspace(0.0, top, samples)
    rad = _radius(np.full(grid.shape, kappa_p), grid, d)
    if not (rad < 1.0).any():
        return (float("nan"), float("nan"))

    def is_stable(kappa_d: float) -> bool:
        return bool(_radius(np.array([kappa_p]), np.array([kappa_d]), d)[0] < 1.0)

    lo_i = hi_i = int(np.argmin(rad))
    while lo_i > 0 and rad[lo_i - 1] < 1.0:
        lo_i -= 1
    while hi_i < grid.size - 1 and rad[hi_i + 1] < 1.0:
        hi_i += 1
    lo = _edge(grid[lo_i], grid[lo_i - 1], is_stable) if lo_i > 0 else 0.0
    hi = _edge(grid[hi_i], grid[hi_i + 1], is_stable)
    return (lo / Ts, hi / Ts)


def _gain_margin(kappa_p: float, kappa_d: float, d: int) -> float:
    """Largest factor g such that (g K_p, g K_d) stays stable (the poles' own gain margin)."""

    def is_stable(g: float) -> bool:
        return bool(_radius(np.array([g * kappa_p]), np.array([g * kappa_d]), d)[0] < 1.0)

    if not is_stable(1.0):
        return float("nan")
    g = 2.0
    while is_stable(g):  # terminates: kappa_d < 1 + kappa_p/2 (or < 2) fails for large g
        g *= 2.0
    return _edge(g / 2.0, g, is_stable)


def assess_gains(kp: float, kd: float, Ts: float, delay: int) -> GainVerdict:
    """Place (K_p, K_d) in the region of the loop sampled at Ts with ``delay`` samples of delay."""
    Ts, d = _check_sampling(Ts, delay)
    kp, kd = _scalar_gain(kp, "kp"), _scalar_gain(kd, "kd")
    poles = sampled_closed_loop(kp, kd, Ts, d).poles()
    radius = float(np.abs(poles).max())
    region = stability_region(Ts, d, [kd])
    kp_max = float(region.kp_max[0])
    # Phase margin from python-control. Its gain margins include "gain reduction" crossings
    # near ω = 0 (the double integrator's -180°) and can miss z = -1, so the upward gain
    # margin comes from the poles instead.
    with warnings.catch_warnings():
        # Its crossover search differences NaNs near the poles at z = 1 and says so; the
        # margins it returns are unaffected.
        warnings.simplefilter("ignore", RuntimeWarning)
        _gm, pm, _sm, _wg, wp, _ws = control.stability_margins(sampled_loop(kp, kd, Ts, d))
    delay_margin = float(np.deg2rad(pm) / (wp * Ts)) if np.isfinite(pm) and np.isfinite(wp) and wp > 0 else float("inf")
    return GainVerdict(
        kp=kp,
        kd=kd,
        Ts=Ts,
        delay=d,
        stable=radius < 1.0,
        spectral_radius=radius,
        kp_max=kp_max,
        kp_margin=kp_max / kp if kp > 0 else float("inf"),
        kd_interval=_kd_interval(kp, Ts, d),
        gain_margin=_gain_margin(kp * Ts**2, kd * Ts, d),
        phase_margin_deg=float(pm),
        delay_margin_samples=delay_margin,
    )
