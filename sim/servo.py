"""The inner velocity servo of a velocity-controlled joint: f in Eq. 9, τ_v = f(q̇_vc).

A PI loop on each servoed joint, written as two MuJoCo actuators that share the command u,

.. math::

    \\tau = k_v\\,(u - \\dot q) + k_i \\int (u - \\dot q)\\,dt,
    \\qquad k_v = M\\,\\omega_b,\\quad k_i = \\rho\\,M\\,\\omega_b^2,

a ``velocity`` actuator (the proportional part, which ``implicitfast`` integrates implicitly, so
any bandwidth is stable at a 1 ms step) and an ``intvelocity`` actuator (the integral part: its
activation integrates u and it pulls q towards it). M is what the joint carries (the robot's mass
for the platform's x and y, its yaw inertia, or H_ii for an arm joint), ω_b the bandwidth, ρ the
integral ratio (0.25: a double closed-loop pole at ω_b / 2). A constant push F moves the joint by
F / k_i and no more: at 20 Hz the 10 N of ``platform-force`` moves the 150 kg platform ~17 µm.

The servo runs at the physics rate, so the outer controller sees it only through q and q̇. The
platform's command reaches it at the command rate, after a delay of whole command samples and
through optional XR4000 speed/acceleration limits (a reference slew limiter, as a base's motion
controller has); force limits are MuJoCo's joint ``actuatorfrcrange`` (set by the plant).
"""

from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass
from typing import TYPE_CHECKING, Sequence

import numpy as np
from numpy.typing import NDArray

from symbolic.errors import ScenarioError
from symbolic.robot import RobotSpec

if TYPE_CHECKING:
    from symbolic.spatial.spec import SpatialSpec

__all__ = ["CommandPath", "PlatformServo", "VelocityServo", "servo_actuators"]

Array = NDArray[np.float64]


@dataclass(frozen=True)
class VelocityServo:
    """A joint velocity servo (see the module docstring).

    Attributes:
        bandwidth_hz: ω_b / 2π; the proportional gain is M ω_b.
        integral_ratio: ρ; the integral gain is ρ M ω_b² (0 removes the integral part).
        command_rate_hz: how often a new command reaches the servo (zero-order hold between);
            ``None``: every control period. Platform only.
        delay_steps: whole command samples between the controller and the servo. Platform only.
        limits: apply the limits below. Platform only.
        max_speed, max_yaw_rate, max_accel, max_yaw_accel: XR4000-style limits of the command
            (m/s, rad/s, m/s², rad/s²; the translational ones on the norm of (ẋ, ẏ)); ``None``
            takes the robot file's value; a limit still unknown is not applied.
        max_force, max_yaw_torque: limits of the servo's force per translational joint (N) and
            its yaw torque (N m); ``None``: unlimited.
    """

    bandwidth_hz: float = 20.0
    integral_ratio: float = 0.25
    command_rate_hz: float | None = None
    delay_steps: int = 0
    limits: bool = False
    max_speed: float | None = None
    max_yaw_rate: float | None = None
    max_accel: float | None = None
    max_yaw_accel: float | None = None
    max_force: float | None = None
    max_yaw_torque: float | None = None

    def __post_init__(self) -> None:
        if not (isinstance(self.bandwidth_hz, (int, float)) and math.isfinite(self.bandwidth_hz) and self.bandwidth_hz > 0):
            raise ScenarioError(f"servo bandwidth_hz must be a finite number > 0, got {self.bandwidth_hz!r}")
        if not (isinstance(self.integral_ratio, (int, float)) and math.isfinite(self.integral_ratio) and self.integral_ratio >= 0):
            raise ScenarioError(f"servo integral_ratio must be a finite number >= 0, got {self.integral_ratio!r}")
        if isinstance(self.delay_steps, bool) or not (isinstance(self.delay_steps, int) and self.delay_steps >= 0):
            raise ScenarioError(f"servo delay_steps must be an integer >= 0, got {self.delay_steps!r}")
        if not isinstance(self.limits, bool):
            raise ScenarioError(f"servo limits must be true or false, got {self.limits!r}")
        for name in ("command_rate_hz", "max_speed", "max_yaw_rate", "max_accel", "max_yaw_accel", "max_force", "max_yaw_torque"):
            value = getattr(self, name)
            if value is not None and not (isinstance(value, (int, float)) and math.isfinite(value) and value > 0):
                raise ScenarioError(f"servo {name} must be None or a finite number > 0, got {value!r}")

    @property
    def omega(self) -> float:
        return 2 * math.pi * self.bandwidth_hz

    def gains(self, mass: float) -> tuple[float, float]:
        """(k_v, k_i) of the loop on a joint that carries ``mass`` (kg, or kg m² for a hinge)."""
        return mass * self.omega, self.integral_ratio * mass * self.omega**2

    def check_step(self, physics_dt: float, coupling: float = 1.0, what: str = "servo") -> None:
        """Raise if the explicitly integrated integral part is too fast for the physics step.

        The proportional part is implicit; the integral part is a position spring k_i integrated
        by semi-implicit Euler. On coupled joints with gains ∝ the diagonal of H the stiffest
        mode is ρ ω_b² λ_max(H⁻¹ diag H) (``coupling`` = that λ_max), stable below 4/dt² with
        a margin of 4 kept here: ω_b √(ρ λ) dt ≤ 1.
        """
        value = self.omega * math.sqrt(self.integral_ratio * coupling) * physics_dt
        if value > 1.0:
            raise ScenarioError(
                f"{what} bandwidth {self.bandwidth_hz:g} Hz with integral ratio {self.integral_ratio:g} is too fast for a "
                f"{physics_dt * 1e3:g} ms physics step (ω_b·√(ρ·λ)·dt = {value:.2f} > 1, λ = {coupling:.3g}); lower the "
                "bandwidth or raise the rate or the substeps"
            )


#: The platform's servo is a :class:`VelocityServo`; the name says which one a field means.
PlatformServo = VelocityServo


def servo_actuators(joints: Sequence[str], masses: Sequence[float], servo: VelocityServo) -> tuple[list[str], list[str]]:
    """The MJCF ``velocity`` (proportional) and ``intvelocity`` (integral) actuators of a servo."""
    prop, integ = [], []
    for joint, mass in zip(joints, masses):
        kv, ki = servo.gains(float(mass))
        prop.append(f'<velocity name="servo_p_{joint}" joint="{joint}" kv="{kv!r}"/>')
        # actrange only bounds the integrator state (anti-windup far beyond any scenario).
        integ.append(f'<intvelocity name="servo_i_{joint}" joint="{joint}" kp="{ki!r}" actrange="-1e6 1e6"/>')
    return prop, integ


class CommandPath:
    """The platform command on its way to the servo: held, rate-/speed-limited, delayed.

    Args:
        servo: the platform servo.
        spec: the robot (its file's limits fill the servo's ``None`` limits: the planar platform's, a
            spatial robot's ``[base]``); one command entry per velocity joint.
        control_rate_hz: the outer controller's rate.

    Attributes:
        plain: True when the command passes unchanged every period (no hold, limits, delay).
        limited: command samples the limits changed.
    """

    def __init__(self, servo: VelocityServo, spec: "RobotSpec | SpatialSpec", control_rate_hz: float) -> None:
        self.servo = servo
        self.size = spec.nv  # the planar platform's x, y, yaw; a spatial robot's velocity joints
        every = 1.0 if servo.command_rate_hz is None else control_rate_hz / servo.command_rate_hz
        if abs(every - round(every)) > 1e-9 or round(every) < 1:
            raise ScenarioError(
                f"servo command rate {servo.command_rate_hz} Hz must divide the control rate {control_rate_hz} Hz "
                "a whole number of times"
            )
        self.every = int(round(every))
        self.period = self.every / control_rate_hz
        # A spatial robot's [base] carries the platform's limits (none without a [base]).
        p = spec.platform if hasattr(spec, "platform") else getattr(spec, "base", None)

        def pick(mine: float | None, robot: float | None) -> float:
            value = mine if mine is not None else robot
            return math.inf if value is None else float(value)

        self.bounds = tuple(pick(getattr(servo, key), getattr(p, key, None))
                            for key in ("max_speed", "max_yaw_rate", "max_accel", "max_yaw_accel"))
        self.plain = self.every == 1 and not servo.limits and servo.delay_steps == 0
        self.reset()

    def reset(self) -> None:
        self.k = 0
        self.held = np.zeros(self.size)
        self.last = np.zeros(self.size)  # the last command that left the limiter
        # A deque: each command sample moves the line by one in O(1) (a list's pop(0) moves all of
        # it, hours for the longest delays sim.run_limits admits).
        self.fifo: deque[Array] = deque(np.zeros(self.size) for _ in range(self.servo.delay_steps))
        self.limited = 0

    def __call__(self, u: Array) -> Array:
        """The command the servo acts on this period, given the controller's ``u``."""
        k = self.k
        self.k = k + 1
        if k % self.every:
            return self.held
        cmd = np.array(u, dtype=float)
        if self.servo.limits:
            cmd = self._limit(cmd)
        if self.fifo:
            self.fifo.append(cmd)
            cmd = self.fifo.popleft()
        self.held = cmd
        return cmd

    def _limit(self, cmd: Array) -> Array:
        vmax, wmax, amax, alpha_max = self.bounds
        prev, T = self.last, self.period
        out = cmd.copy()
        dv = out[:2] - prev[:2]
        step = math.hypot(dv[0], dv[1])
        if step > amax * T:
            out[:2] = prev[:2] + dv * (amax * T / step)
        out[2] = prev[2] + max(-alpha_max * T, min(alpha_max * T, out[2] - prev[2]))
        speed = math.hypot(out[0], out[1])
        if speed > vmax:
            out[:2] *= vmax / speed
        out[2] = max(-wmax, min(wmax, out[2]))
        if not np.array_equal(out, cmd):
            self.limited += 1
        self.last = out
        return out
