"""Per-joint PID velocity loops: the inner loops of the velocity controller (Section 4.1).

Each joint i gets a torque from its own velocity error ε_i = q̇_c,i − q̇_i,

.. math::

    \\tau_i = K_{P,i}\\,\\varepsilon_i + K_{I,i} \\int \\varepsilon_i\\,dt + K_{D,i}\\,\\dot\\varepsilon_i,

run at the control period T: the integral by the rectangle rule (ε_k T, accumulated after use,
so τ_k depends on ε_0 … ε_{k−1} and ε_k only through K_P), the derivative by a backward
difference through a first-order low-pass of time constant τ_D (a bare difference of a
measured velocity amplifies noise by 1/T).

**The "optimal parameters" of Section 4.1.** The paper gives none. :meth:`VelocityLoopGains.tuned`
places the poles of each joint's loop as if the joint were a lone inertia m_i: with PI control
the loop :math:`m_i\\dot v = K_P (v_c - v) + K_I\\int(v_c - v)` has the characteristic polynomial
:math:`m_i s^2 + K_P s + K_I`, so

.. math:: K_{P,i} = 2\\zeta\\omega m_i,\\qquad K_{I,i} = \\omega^2 m_i,\\qquad K_D = 0

gives a double pole at −ω for ζ = 1 (fastest response without overshoot: "good joint
trajectory tracking"). The inertia is the *effective* one, :math:`m_i = 1/(H^{-1})_{ii}`, what
joint i feels when every other joint is free, not the diagonal entry H_ii (what it feels when the
others are locked). The coupled loops obey H v̇ = −D v − K∫v with D = diag(K_P), and their
fastest mode is 2ζω·λ_max(H⁻¹ D / 2ζω): with H_ii that factor reaches 17 on the paper robot's
arm (its distal links are light and strongly coupled), which puts the 1 kHz sampled loop far
past its stability limit (T λ_max > 2: it diverged in MuJoCo); with 1/(H⁻¹)_ii the factor is
below n (diag(m)^{1/2} H⁻¹ diag(m)^{1/2} is positive definite with unit diagonal, so its
eigenvalues are positive and sum to n), and below 3 at random configurations of the paper robot. Each
tuning is checked: the sampled coupled loop at the configuration must have spectral radius
< 1, else :class:`GainError` names the bandwidth.

The default bandwidth ω = 2π·20 Hz sits well below the paper's 1 kHz control rate. K_D = 0
because on a rigid inertia a derivative of the velocity error only adds apparent inertia
(m_i + K_D); it is kept for users whose joints are not rigid. The integral action makes each
loop infinitely stiff to a constant external force, which is what Section 4.3 means by "the
velocity controlled system is usually very stiff to external force".
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from symbolic.errors import GainError, StateError

__all__ = ["DEFAULT_BANDWIDTH_HZ", "VelocityLoopGains", "VelocityPID", "sampled_spectral_radius"]

Array = NDArray[np.float64]
DEFAULT_BANDWIDTH_HZ = 20.0
# ωT above this and the sampled PI loop is no longer close to the continuous design (at
# ωT = 0.5 the discrete poles already sit 20 % off the continuous ones).
_MAX_OMEGA_T = 0.5


def _gain_vector(value: Any, name: str) -> Array:
    arr = np.array(value, dtype=float)
    if arr.ndim != 1 or arr.size == 0:
        raise GainError(f"{name} must be a 1-D array with one gain per joint, got shape {arr.shape}")
    bad = ~np.isfinite(arr) | (arr < 0)
    if bad.any():
        i = int(np.flatnonzero(bad)[0])
        raise GainError(f"{name}[{i}] is {float(arr[i])!r}; velocity-loop gains must be finite and ≥ 0")
    arr.setflags(write=False)
    return arr


@dataclass(frozen=True)
class VelocityLoopGains:
    """Per-joint PID gains of the velocity loops (one entry per joint, ≥ 0).

    Attributes:
        kp: proportional gains (N m s/rad, N s/m).
        ki: integral gains (N m/rad, N/m).
        kd: derivative gains (N m s²/rad, N s²/m).
        derivative_filter: time constant τ_D (s) of the derivative's low-pass, ≥ 0.
    """

    kp: Any
    ki: Any
    kd: Any
    derivative_filter: float = 0.002

    def __post_init__(self) -> None:
        kp, ki, kd = (_gain_vector(v, s) for v, s in ((self.kp, "kp"), (self.ki, "ki"), (self.kd, "kd")))
        if not (kp.shape == ki.shape == kd.shape):
            raise GainError(f"kp, ki, kd must have one entry per joint each; got {kp.size}, {ki.size}, {kd.size}")
        if not (math.isfinite(self.derivative_filter) and self.derivative_filter >= 0):
            raise GainError(f"derivative_filter is {self.derivative_filter!r}; it must be a time constant ≥ 0 (s)")
        object.__setattr__(self, "kp", kp)
        object.__setattr__(self, "ki", ki)
        object.__setattr__(self, "kd", kd)

    @property
    def size(self) -> int:
        """The number of joints."""
        return int(self.kp.size)

    @classmethod
    def tuned(
        cls,
        model: Any,
        q: Any,
        bandwidth_hz: float = DEFAULT_BANDWIDTH_HZ,
        damping_ratio: float = 1.0,
        period: float = 1e-3,
    ) -> "VelocityLoopGains":
        """Pole-placement PI gains on each joint's effective inertia (see the module docstring).

        .. math:: K_{P,i} = 2\\zeta\\omega m_i,\\qquad K_{I,i} = \\omega^2 m_i,\\qquad m_i = 1/(H^{-1}(q))_{ii}

        Args:
            model: a :class:`numeric.NumericModel` (the controller's own).
            q: the configuration whose inertia is used (e.g. the initial one).
            bandwidth_hz: ω/2π (Hz), > 0, with ω T ≤ 0.5.
            damping_ratio: ζ > 0.
            period: the control period T (s) the loops will run at.

        Raises:
            GainError: a non-positive bandwidth or ζ, or a bandwidth too high for the period
                (alone, or once the joints' coupling is counted).
        """
        if not (math.isfinite(bandwidth_hz) and bandwidth_hz > 0):
            raise GainError(f"bandwidth_hz is {bandwidth_hz!r}; it must be a finite number > 0")
        if not (math.isfinite(damping_ratio) and damping_ratio > 0):
            raise GainError(f"damping_ratio is {damping_ratio!r}; it must be a finite number > 0")
        if not (math.isfinite(period) and period > 0):
            raise GainError(f"period is {period!r}; it must be a finite number of seconds > 0")
        omega = 2 * math.pi * bandwidth_hz
        if omega * period > _MAX_OMEGA_T:
            raise GainError(
                f"bandwidth {bandwidth_hz:g} Hz is too high for a {period:g} s control period "
                f"(ωT = {omega * period:.3g}); keep it ≤ {_MAX_OMEGA_T / (2 * math.pi * period):.4g} Hz"
            )
        H = model.H(q)
        Hinv = np.linalg.inv(H)
        inertia = 1.0 / np.diag(Hinv)
        gains = cls(kp=2 * damping_ratio * omega * inertia, ki=omega**2 * inertia, kd=np.zeros_like(inertia))
        rho = sampled_spectral_radius(H, gains, period)
        if not rho < 1.0:
            raise GainError(
                f"velocity loops of {bandwidth_hz:g} Hz are unstable at {period:g} s once the joints' coupling "
                f"is counted (spectral radius {rho:.4g} ≥ 1 at q = {np.asarray(q).tolist()}); lower bandwidth_hz"
            )
        return gains


def sampled_spectral_radius(H: Array, gains: VelocityLoopGains, period: float) -> float:
    """Spectral radius of the sampled PI loops on the inertia H (ZOH torque, rigid joints, K_D = 0).

    .. math::

        v_{k+1} = v_k + T H^{-1}\\tau_k,\\quad \\tau_k = -K_P v_k - z_k,\\quad z_{k+1} = z_k + T K_I v_k

    (the loops' own update for a zero command): < 1 means the coupled loops are stable.
    """
    n = H.shape[0]
    A = np.linalg.solve(H, np.eye(n)) * period
    top = np.hstack([np.eye(n) - A @ np.diag(gains.kp), -A])
    bottom = np.hstack([period * np.diag(gains.ki), np.eye(n)])
    return float(np.abs(np.linalg.eigvals(np.vstack([top, bottom]))).max())


class VelocityPID:
    """The stateful per-joint PID velocity loops (integral and derivative-filter state).

    Args:
        gains: the loops' gains (its size is the number of joints served).
        period: the control period T (s).
    """

    def __init__(self, gains: VelocityLoopGains, period: float) -> None:
        if not (isinstance(gains, VelocityLoopGains)):
            raise GainError(f"gains must be VelocityLoopGains, got {type(gains).__name__}")
        if not (math.isfinite(period) and period > 0):
            raise GainError(f"period is {period!r}; it must be a finite number of seconds > 0")
        self.gains, self.period = gains, float(period)
        self._kp, self._ki, self._kd = gains.kp, gains.ki * period, gains.kd
        tf = gains.derivative_filter
        # Backward-difference derivative through 1/(τ_D s + 1), discretised by backward Euler.
        self._alpha = tf / (tf + period)
        self._beta = 1.0 / (tf + period)
        self._use_d = bool(self._kd.any())
        self.reset()

    def reset(self, error: Any = None) -> None:
        """Zero the integral; start the derivative from ``error`` (default 0: no kick at start)."""
        size = self.gains.size
        self.integral = np.zeros(size)
        self._last = np.zeros(size) if error is None else np.array(error, dtype=float)
        self._deriv = np.zeros(size)

    def torque(self, dq_c: Array, dq: Array) -> Array:
        """Joint torques from the velocity error q̇_c − q̇; advances the loops by one period."""
        err = dq_c - dq
        if err.shape != self.integral.shape:
            raise StateError(f"dq_c and dq must have {self.integral.size} entries (one per loop), got shape {err.shape}")
        tau = self._kp * err + self.integral
        if self._use_d:
            self._deriv = self._alpha * self._deriv + self._beta * (err - self._last)
            tau = tau + self._kd * self._deriv
        self._last = err
        self.integral = self.integral + self._ki * err
        return tau  # type: ignore[no-any-return]
