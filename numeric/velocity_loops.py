"""Per-joint PID velocity loops: the inner loops of the velocity controller (Section 4.1).

Each joint i gets a torque from its own velocity error ε_i = q̇_c,i − q̇_i,

.. math::

    \\tau_i = K_{P,i}\\,\\varepsilon_i + K_{I,i} \\int \\varepsilon_i\\,dt + K_{D,i}\\,\\dot\\varepsilon_i,

run at the control period T: the integral by the rectangle rule (ε_k T, accumulated after use,
so τ_k depends on ε_0 … ε_{k−1} and ε_k only through K_P), the derivative by a backward
difference through a first-order low-pass of time constant τ_D (a bare difference of a
measured velocity amplifies noise by 1/T).

**The "optimal parameters" of Section 4.1.** The paper gives none. :meth:`VelocityLoopGains.tuned`
places the poles of each joint's loop as if the joint were a lone inertia H_ii (the diagonal of
the inertia matrix at a configuration, every other joint held): with PI control the loop
:math:`H_{ii}\\dot v = K_P (v_c - v) + K_I\\int(v_c - v)` has the characteristic polynomial
:math:`H_{ii}s^2 + K_P s + K_I`, so

.. math:: K_P = 2\\zeta\\omega H_{ii},\\qquad K_I = \\omega^2 H_{ii},\\qquad K_D = 0

gives a double pole at −ω for ζ = 1 (fastest response without overshoot: "good joint
trajectory tracking"). The default bandwidth ω = 2π·20 Hz sits a decade below the paper's 1 kHz
control rate, where the sampled loop still behaves like the continuous one (ωT = 0.13). K_D = 0
because on a rigid inertia a derivative of the velocity error only adds apparent inertia
(H_ii + K_D); it is kept for users whose joints are not rigid. The integral action makes each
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

__all__ = ["DEFAULT_BANDWIDTH_HZ", "VelocityLoopGains", "VelocityPID"]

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
        """Pole-placement PI gains from the diagonal of H(q) (see the module docstring).

        .. math:: K_{P,i} = 2\\zeta\\omega H_{ii}(q),\\qquad K_{I,i} = \\omega^2 H_{ii}(q)

        Args:
            model: a :class:`numeric.NumericModel` (the controller's own).
            q: the configuration whose H_ii are used (e.g. the initial one).
            bandwidth_hz: ω/2π (Hz), > 0, with ω T ≤ 0.5.
            damping_ratio: ζ > 0.
            period: the control period T (s) the loops will run at.

        Raises:
            GainError: a non-positive bandwidth or ζ, or a bandwidth too high for the period.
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
        inertia = np.diag(model.H(q)).copy()
        return cls(kp=2 * damping_ratio * omega * inertia, ki=omega**2 * inertia, kd=np.zeros_like(inertia))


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
