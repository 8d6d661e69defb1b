"""The four controllers of Sections 2.2, 4 and 5: torque, combined, velocity and fixed-base.

Each controller is configured once (its own model, a weight, gains) and then maps a measured
state and a reference to a :class:`Command`. The ``command`` methods are pure functions of
their arguments; ``step`` adds the controller's explicit state (the combined controller's
integrator, the velocity loops) for a caller that runs it period after period.

**How to apply a Command.** If ``platform_velocity`` is None (torque control) the whole system
is torque controlled: apply ``tau`` to every joint. Otherwise send ``platform_velocity`` to the
platform's velocity servo and apply ``tau[nv:]`` to the arm; ``tau[:nv]`` is then not a platform
command (zero, except for the velocity controller, where it holds the platform joints' own PID
loop torques for a plant that has no servo of its own). The fixed controller sends zero to the
platform: it holds still.

**Model mismatch.** A controller's Ĥ, Ĉ, ĝ come from the model it is given, never from the
plant: pass :func:`controller_model` ``(robot, mass_scale=1.2)`` for a 20 % heavier belief.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from symbolic.errors import ScenarioError, StateError
from symbolic.robot import RobotSpec, load_robot

from .control_laws import Gains, Reference
from .controller_base import CONTROLLERS, CORIOLIS_VELOCITIES, Array, Command, _AccelerationLaw, _as_weight, _check_options, _generated, _state
from .fixed_arm_controller import FixedArmController
from .model import NumericModel, load_model
from .projectors import MAX_CONDITION
from .velocity_controller import VelocityController
from .weights import Weight

__all__ = [
    "CONTROLLERS",
    "CORIOLIS_VELOCITIES",
    "CombinedController",
    "Command",
    "FixedArmController",
    "TorqueController",
    "VelocityController",
    "controller_model",
    "make_controller",
]


def controller_model(robot: "str | RobotSpec | Any", mass_scale: float = 1.0, backend: str = "auto") -> NumericModel:
    """The controller's own model of a robot, optionally with every mass and inertia scaled.

    Args:
        robot: a shipped robot's name, a robot file's path or a RobotSpec.
        mass_scale: the factor f of :meth:`RobotSpec.with_scaled_masses` (1: the true model).
        backend: passed to :func:`numeric.load_model`.
    """
    spec = load_robot(robot)
    if isinstance(mass_scale, (int, float)) and not isinstance(mass_scale, bool) and mass_scale == 1.0:
        return load_model(spec, backend)  # anything else is checked by with_scaled_masses
    scaled = spec.with_scaled_masses(mass_scale)
    return load_model(scaled, backend)


class TorqueController:
    """Resolved-acceleration torque control of the whole system (Eq. 24 with Eq. 4).

    .. math::

        \\tau = \\hat H(q)\\ddot q_c + \\hat C(q, \\dot q)\\dot q + \\hat g(q)

    Args:
        model: the controller's own model (Ĥ, Ĉ, ĝ).
        weight: a Weight or a weight's name; ``k`` sets the scaled weight's factor.
        gains: K_p, K_d, K_n.
        damping: None (raise SingularityError near singularities) or λ ≥ 0 (damped inverse).
        backend: ``"numpy"``, ``"generated"`` (the C law of :mod:`numeric.controller_codegen`,
            ~20× faster) or ``"auto"`` (generated where possible).
    """

    name = "torque"

    def __init__(
        self, model: NumericModel, weight: "Weight | str" = "inertia", gains: Gains = Gains(), *, k: float | None = None,
        damping: float | None = None, max_condition: float = MAX_CONDITION, backend: str = "auto",
    ) -> None:
        self.law = _AccelerationLaw(model, _as_weight(weight, k), gains, damping, max_condition)
        self._gen = _generated(model, self.law.weight, gains, 1.0, backend, damping, coriolis_velocity="measured", max_condition=max_condition)
        self.backend = "numpy" if self._gen is None else "generated"
        self._n, self._m = model.n, model.m

    def command(self, q: Any, dq: Any, ref: Reference) -> Command:
        """The torques of Eq. 24 for the measured (q, q̇)."""
        if self._gen is not None:
            n, m = self._n, self._m
            o = self._gen.evaluate(q, dq, dq, ref)
            return Command(o[n : 2 * n], None, o[3 * n : 3 * n + m], o[3 * n + m : 3 * n + 2 * m], o[:n])
        n = self.law.n
        q, dq = _state(q, n, "q"), _state(dq, n, "dq")
        ddq_c, H, Cdq, g, x, e = self.law.evaluate(q, dq, ref)
        return Command(H @ ddq_c + Cdq + g, None, e, x, ddq_c)

    def reset(self, q: Any, dq: Any) -> None:
        """Nothing to reset: torque control has no state."""

    def step(self, q: Any, dq: Any, ref: Reference) -> Command:
        return self.command(q, dq, ref)


class CombinedController:
    """Combined control (Eqs. 9–10): platform by integrated velocity, arm by torque.

    .. math::

        \\dot q_{vc} = \\int \\ddot q_{vc}\\,dt, \\qquad
        \\tau_t = [\\hat H_{tv}\\ \\hat H_t]\\begin{bmatrix}\\ddot q_{vc}\\\\ \\ddot q_{tc}\\end{bmatrix}
                + [\\hat C_{tv}\\ \\hat C_t]\\begin{bmatrix}\\dot q_{vc}\\\\ \\dot q_{tc}\\end{bmatrix} + \\hat g_t

    with q̈_c from Eq. 4. Eq. 10 as printed has Ĥ_vt and Ĉ_vt in the arm's row; those are the
    platform rows (and of the wrong shape, n_v × n_t): the arm's rows are Ĥ_tv, Ĉ_tv, used here.

    **Integrator state.** The paper integrates control accelerations: the state is the
    commanded joint velocity q̇_c (all n joints; the platform's command is its first n_v). It
    starts at the measured q̇ (:meth:`reset`), so there is no velocity jump at t = 0. Each period
    q̇_c ← q̇_c + T q̈_c, and the platform is sent the *updated* q̇_vc, the velocity it should
    have at the end of the period. It is not re-synchronised with the measured velocity unless
    ``resync=True``, which integrates from the measured q̇ instead (q̇_c ← q̇ + T q̈_c): that
    stops a lagging platform's command from running ahead, at the price of no longer being the
    paper's integral.

    **The C term.** ``coriolis_velocity="commanded"`` (default) multiplies Ĉ(q, q̇) by the
    commanded [q̇_vc; q̇_tc] as Eq. 10 is printed (q̇_tc: the arm's part of the same integral);
    ``"measured"`` multiplies by the measured q̇, as Eq. 3 does and as the derivation of Eq. 11
    from Eq. 10 assumes; ``"commanded_platform"`` by [q̇_vc; q̇_t], the platform's command and
    the arm's measured velocity. With an ideal platform and no disturbance all three coincide.
    They part under a sustained force on the arm: the arm gives way (q̈_t ≠ q̈_tc, Eq. 11), so
    the integral q̇_tc runs away from the arm's real velocity at the rate −H_t⁻¹τ_a (τ_a the
    torque the force applies to the arm joints) and keeps
    the offset it gathered after the arm comes to rest; at rest Ĉ(q, 0) = 0 hides it, but the next
    motion meets a wrong Ĉ term.
    ``"commanded_platform"`` keeps the paper's q̇_vc without that drift.

    Args:
        model, weight, gains, k, damping, max_condition, backend: as for :class:`TorqueController`
            (the default weight is the scaled one of Section 5.1.1, k = 10).
        period: the control period T (s).
        coriolis_velocity: ``"commanded"``, ``"measured"`` or ``"commanded_platform"``.
        resync: integrate from the measured q̇ each period.
    """

    name = "combined"

    def __init__(
        self, model: NumericModel, weight: "Weight | str" = "scaled", gains: Gains = Gains(), *, period: float = 1e-3,
        k: float | None = None, coriolis_velocity: str = "commanded", resync: bool = False,
        damping: float | None = None, max_condition: float = MAX_CONDITION, backend: str = "auto",
    ) -> None:
        _check_options(period, coriolis_velocity, resync)
        self.law = _AccelerationLaw(model, _as_weight(weight, k), gains, damping, max_condition)
        self.period, self.coriolis_velocity, self.resync = float(period), coriolis_velocity, bool(resync)
        self._gen = _generated(
            model, self.law.weight, gains, period, backend, damping,
            coriolis_velocity=coriolis_velocity, resync=resync, max_condition=max_condition,
        )
        self.backend = "numpy" if self._gen is None else "generated"
        self._n, self._m = model.n, model.m
        self.dq_c: Array | None = None

    def command(self, q: Any, dq: Any, dq_c: Any, ref: Reference) -> Command:
        """Eq. 10's arm torques and the next integrator state, from the current one ``dq_c``."""
        nv = self.law.nv
        if self._gen is not None:
            n, m = self._n, self._m
            o = self._gen.evaluate(q, dq, dq_c, ref)
            o[n : n + nv] = 0.0  # the platform rows of τ: the platform takes q̇_vc instead
            return Command(o[n : 2 * n], o[2 * n : 2 * n + nv], o[3 * n : 3 * n + m], o[3 * n + m : 3 * n + 2 * m], o[:n], o[2 * n : 3 * n])
        n = self.law.n
        q, dq, dq_c = _state(q, n, "q"), _state(dq, n, "dq"), _state(dq_c, n, "dq_c")
        ddq_c, H, Cdq, g, x, e = self.law.evaluate(q, dq, ref)
        tau = np.zeros(n)
        if self.coriolis_velocity != "measured":
            v = dq_c if self.coriolis_velocity == "commanded" else np.concatenate([dq_c[:nv], dq[nv:]])
            tau[nv:] = H[nv:] @ ddq_c + self.law.model.C(q, dq)[nv:] @ v + g[nv:]
        else:
            tau[nv:] = H[nv:] @ ddq_c + Cdq[nv:] + g[nv:]
        nxt = (dq if self.resync else dq_c) + self.period * ddq_c
        return Command(tau, nxt[:nv], e, x, ddq_c, nxt)

    def reset(self, q: Any, dq: Any) -> None:
        """Start the integrator at the measured joint velocity."""
        self.dq_c = np.array(_state(dq, self.law.n, "dq"), dtype=float)

    def step(self, q: Any, dq: Any, ref: Reference) -> Command:
        """:meth:`command` from the held integrator state, which it then advances."""
        if self.dq_c is None:
            raise StateError("the combined controller's integrator is not started: call reset(q, dq) first")
        cmd = self.command(q, dq, self.dq_c, ref)
        self.dq_c = cmd.dq_c
        return cmd


Controller = TorqueController | CombinedController | VelocityController | FixedArmController


def make_controller(name: str, model: NumericModel, **options: Any) -> Controller:
    """The controller called ``name`` (``velocity``, ``torque``, ``combined``, ``fixed``).

    Args:
        name: one of :data:`CONTROLLERS`.
        model: the controller's own model.
        **options: the controller class's keyword arguments.

    Raises:
        ScenarioError: an unknown controller name, or an option that controller does not take.
    """
    classes = {"velocity": VelocityController, "torque": TorqueController, "combined": CombinedController, "fixed": FixedArmController}
    if not isinstance(name, str) or name not in classes:
        raise ScenarioError(f"unknown controller {name!r}; known controllers: {', '.join(CONTROLLERS)}")
    try:
        return classes[name](model, **options)  # type: ignore[no-any-return]
    except TypeError as exc:
        raise ScenarioError(f"controller {name!r}: {exc}") from None
