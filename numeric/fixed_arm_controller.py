"""The fixed-base arm: torque control (Eq. 24 with Eq. 4) of the arm alone, the platform held."""

from __future__ import annotations

from typing import Any

import numpy as np

from symbolic.errors import SingularityError, StateError

from .control_laws import Gains, Reference, check_reference, control_acceleration, null_space_law, task_error, task_law
from .controller_base import Array, Command, _AccelerationLaw, _as_weight, _state, _use_generated
from .model import NumericModel
from .projectors import MAX_CONDITION, generalized_inverse, null_space_projector_dot
from .weights import MatrixWeight, Weight

__all__ = ["FixedArmController"]


class FixedArmController:
    """The arm alone under torque control (Eq. 24 with Eq. 4) on a platform held still.

    The model is restricted to the arm: q_v is taken as fixed and q̇_v as zero, so the
    controller sees H_t, C_t q̇_t, g_t, J_t and J̇_t q̇_t. The weight is the arm block of W:
    identity → I; inertia, scaled and selection → H_t (k H_t for the scaled weight gives the
    same J#, and the selection weight's W⁻¹ is H_t⁻¹ on the arm); a MatrixWeight → its arm block.

    Args:
        model, gains, damping, max_condition: as for :class:`TorqueController`.
        weight: a Weight or a weight's name.
        backend: ``"numpy"`` (default), ``"generated"`` (the C law of :mod:`numeric.law_codegen`,
            ~90× faster a step) or ``"auto"`` (generated where possible: a named weight, m = 2, no
            damping, a C compiler). A step the generated law cannot take (an input that is not a
            finite float64 vector, κ above the limit) is taken by the NumPy law, which raises its
            own named error.
    """

    name = "fixed"

    def __init__(
        self, model: NumericModel, weight: "Weight | str" = "inertia", gains: Gains = Gains(), *, k: float | None = None,
        damping: float | None = None, max_condition: float = MAX_CONDITION, backend: str = "numpy",
    ) -> None:
        self.law = _AccelerationLaw(model, _as_weight(weight, k), gains, damping, max_condition)
        self._gen: Any = None
        if backend != "numpy" and _use_generated(model, self.law.weight, backend, damping, task_sizes=(2,)):
            from .law_codegen import GeneratedFixedArmLaw  # written for planar tool points (m = 2)

            self._gen = GeneratedFixedArmLaw(model.spec, self.law.weight.name, gains, max_condition=max_condition)
        self.backend = "numpy" if self._gen is None else "generated"
        w = self.law.weight
        nv = model.nv
        if isinstance(w, MatrixWeight):
            W = w.matrix(np.eye(model.n), nv)[nv:, nv:]
            self._winv_const: Array | None = np.linalg.inv(W)
        elif w.name == "identity":
            self._winv_const = np.eye(model.nt)
        else:
            self._winv_const = None  # H_t
        self._Kn_t = self.law.Kn[nv:, nv:]

    def command(self, q: Any, dq: Any, ref: Reference) -> Command:
        """Arm torques (platform rows zero) and a zero platform velocity."""
        if self._gen is not None:
            try:
                o = self._gen.evaluate(q, dq, ref)
            except (StateError, SingularityError):
                return self._numpy_command(q, dq, ref)  # its own named error (or its decision at κ's limit)
            n, nv, m = self.law.n, self.law.nv, self.law.m
            nt = n - nv
            tau = np.zeros(n)
            tau[nv:] = o[:nt]
            ddq_c = np.zeros(n)
            ddq_c[nv:] = o[nt : 2 * nt]
            return Command(tau, np.zeros(nv), o[2 * nt : 2 * nt + m], o[2 * nt + m : 2 * nt + 2 * m], ddq_c)
        return self._numpy_command(q, dq, ref)

    def _numpy_command(self, q: Any, dq: Any, ref: Reference) -> Command:
        law, model = self.law, self.law.model
        n, nv = law.n, law.nv
        q = _state(q, n, "q")
        dq0 = np.array(_state(dq, n, "dq"), dtype=float)
        dq0[:nv] = 0.0  # the platform does not move: the restricted model
        H, Cdq, g, x, J, Jdotdq = model.terms(q, dq0)
        Jt, Jdot_t, Ht = J[:, nv:], model.Jdot(q, dq0)[:, nv:], H[nv:, nv:]
        if self._winv_const is None:
            Winv = np.linalg.inv(Ht)
            Hdot_t = model.Hdot(q, dq0)[nv:, nv:]
            Winv_dot = -Winv @ Hdot_t @ Winv
        else:
            Winv, Winv_dot = self._winv_const, np.zeros_like(self._winv_const)
        Jpinv = generalized_inverse(Jt, Winv, law.damping, law.max_condition)
        N = np.eye(model.nt) - Jpinv @ Jt
        Ndot = null_space_projector_dot(Jt, Jdot_t, Jpinv, Winv, Winv_dot, law.damping)
        ref = check_reference(ref, law.m, n)
        dqt = dq0[nv:]
        assert ref.dphi is not None and ref.ddphi is not None
        e = task_error(ref.r, x)
        ddx_c = task_law(ref, x, Jt @ dqt, law.Kp, law.Kd, e)
        Phi = null_space_law(N, Ndot, ref.dphi[nv:], ref.ddphi[nv:], dqt, self._Kn_t)
        ddq_t = control_acceleration(Jpinv, N, Ndot, ddx_c, Jdotdq, Phi, dqt)
        tau = np.zeros(n)
        tau[nv:] = Ht @ ddq_t + Cdq[nv:] + g[nv:]
        ddq_c = np.zeros(n)
        ddq_c[nv:] = ddq_t
        return Command(tau, np.zeros(nv), e, x, ddq_c)

    def reset(self, q: Any, dq: Any) -> None:
        """Nothing to reset: the fixed arm's torque control has no state."""

    def step(self, q: Any, dq: Any, ref: Reference) -> Command:
        return self.command(q, dq, ref)
