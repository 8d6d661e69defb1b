"""Velocity control (Eq. 23) with per-joint PID velocity loops on every joint (Section 4.1)."""

from __future__ import annotations

from typing import Any

import numpy as np

from symbolic.errors import GainError, SingularityError, StateError

from .control_laws import Gains, Reference, check_reference, task_error, velocity_law
from .controller_base import Array, Command, _AccelerationLaw, _as_weight, _check_options, _positive, _state, _use_generated
from .model import NumericModel
from .projectors import MAX_CONDITION, projection
from .velocity_loops import VelocityLoopGains, VelocityPID
from .weights import DEFAULT_SCALED_K, Weight

__all__ = ["VelocityController"]


class VelocityController:
    """Velocity control (Eq. 23) tracked by per-joint PID velocity loops on every joint.

    .. math::

        \\dot q_c = J^\\# (\\dot x_r + K_p e) + N \\dot\\phi

    Args:
        model, weight, k, damping, max_condition: as for :class:`TorqueController`.
        gains: K_p is used (K_d, K_n are not part of Eq. 23).
        period: the loops' period T (s).
        loops: per-joint PID gains; None: :meth:`VelocityLoopGains.tuned` at the configuration
            given to :meth:`reset`, with ``bandwidth_hz``.
        backend: ``"numpy"`` (default), ``"generated"`` (Eq. 23 in C, :mod:`numeric.law_codegen`)
            or ``"auto"`` (generated where possible), as for :class:`FixedArmController`.
    """

    name = "velocity"

    def __init__(
        self, model: NumericModel, weight: "Weight | str" = "identity", gains: Gains = Gains(), *, period: float = 1e-3,
        k: float | None = None, loops: VelocityLoopGains | None = None, bandwidth_hz: float = 20.0,
        damping: float | None = None, max_condition: float = MAX_CONDITION, backend: str = "numpy",
    ) -> None:
        _check_options(period, "measured")
        self.law = _AccelerationLaw(model, _as_weight(weight, k), gains, damping, max_condition)
        self._gen: Any = None
        if backend != "numpy" and _use_generated(model, self.law.weight, backend, damping, task_sizes=(2,)):
            from .law_codegen import GeneratedVelocityLaw  # written for planar tool points (m = 2)

            w = self.law.weight
            self._gen = GeneratedVelocityLaw(model.spec, w.name, gains, k=getattr(w, "k", DEFAULT_SCALED_K),
                                             max_condition=max_condition)
        self.backend = "numpy" if self._gen is None else "generated"
        if loops is not None and (not isinstance(loops, VelocityLoopGains) or loops.size != model.n):
            raise GainError(f"loops must be VelocityLoopGains with {model.n} joints (every joint has a loop), got {loops!r}")
        self.bandwidth_hz = _positive(bandwidth_hz, "bandwidth_hz, the tuned loops' bandwidth, must be a finite number of Hz > 0")
        self.period, self.loops = float(period), loops
        self.pid: VelocityPID | None = None if loops is None else VelocityPID(loops, period)

    def _evaluate(self, q: Any, ref: Reference) -> tuple[Array, Array, Array]:
        """(q̇_c, x, e) at q."""
        if self._gen is not None:
            try:
                o = self._gen.evaluate(q, ref)
            except (StateError, SingularityError):
                return self._numpy_evaluate(q, ref)  # its own named error (or its decision at κ's limit)
            n, m = self.law.n, self.law.m
            return o[:n], o[n + m : n + 2 * m], o[n : n + m]
        return self._numpy_evaluate(q, ref)

    def _numpy_evaluate(self, q: Any, ref: Reference) -> tuple[Array, Array, Array]:
        law = self.law
        q = _state(q, law.n, "q")
        H, _, _, x, J, _ = law.model.terms(q, np.zeros(law.n))
        P = projection(law.weight, H, J, None, None, law.nv, law.damping, law.max_condition)
        ref = check_reference(ref, law.m, law.n)
        return velocity_law(P.Jpinv, P.N, ref, x, law.Kp), x, task_error(ref.r, x)

    def command(self, q: Any, ref: Reference) -> Array:
        """The joint velocity command q̇_c of Eq. 23 (n,) at configuration q."""
        return self._evaluate(q, ref)[0]

    def reset(self, q: Any, dq: Any) -> None:
        """Zero the loops' integrators; tune them at q if no loop gains were given."""
        if self.loops is None:
            self.pid = VelocityPID(VelocityLoopGains.tuned(self.law.model, q, self.bandwidth_hz, period=self.period), self.period)
        else:
            self.pid = VelocityPID(self.loops, self.period)

    def step(self, q: Any, dq: Any, ref: Reference) -> Command:
        """q̇_c of Eq. 23, and the loops' torques for it (platform velocity: q̇_c's first nv)."""
        if self.pid is None:
            raise StateError("the velocity controller's loops are not started: call reset(q, dq) first")
        dq_c, x, e = self._evaluate(q, ref)
        tau = self.pid.torque(dq_c, _state(dq, self.law.n, "dq"))
        return Command(tau, dq_c[: self.law.nv].copy(), e, x, None, dq_c)
