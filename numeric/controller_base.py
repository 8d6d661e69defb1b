"""What the controllers share: the Command they return, Eq. 4 on a NumPy model, option checks.

See :mod:`numeric.controllers` for the controllers themselves and how a Command is applied.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from symbolic.errors import GainError, ScenarioError, StateError, WeightError

from . import build
from .control_laws import Gains, Reference, check_reference, control_acceleration, null_space_law, task_error, task_law
from .model import NumericModel
from .projectors import check_damping, check_max_condition, projection
from .state import as_state as _state
from .weights import DEFAULT_SCALED_K, Weight, weight_by_name

__all__ = ["BACKENDS", "CONTROLLERS", "CORIOLIS_VELOCITIES", "Command"]

Array = NDArray[np.float64]
CONTROLLERS = ("velocity", "torque", "combined", "fixed")
# Order matters: the generated law takes the index (0, 1, 2) as its C-velocity flag.
CORIOLIS_VELOCITIES = ("commanded", "measured", "commanded_platform")
BACKENDS = ("auto", "numpy", "generated")


@dataclass(slots=True)
class Command:
    """What a controller asks of the plant for one control period.

    A plain (slotted, not frozen) record: it is built every control period, and a frozen
    dataclass costs four times as much to build. Its arrays may share memory with each other
    (``platform_velocity`` is a view of ``dq_c``) and with the controller's integrator state:
    read them, copy before modifying.

    Attributes:
        tau: (n,) joint torques (see the module docstring for which rows apply).
        platform_velocity: (nv,) velocity command q̇_vc for the platform's servo, or None
            when the platform is torque controlled.
        e: (m,) task error r − x at the measured state.
        x: (m,) task position at the measured state.
        ddq_c: (n,) control acceleration of Eq. 4 (None for the velocity controller).
        dq_c: (n,) joint velocity command: Eq. 23's for the velocity controller, the next
            integrator state for the combined controller, None otherwise.
    """

    tau: Array
    platform_velocity: Array | None
    e: Array
    x: Array
    ddq_c: Array | None = None
    dq_c: Array | None = None


def _positive(value: Any, rule: str) -> float:
    """``value`` as a float if it is a finite real number > 0 (not a bool); GainError otherwise."""
    if isinstance(value, (int, float, np.integer, np.floating)) and not isinstance(value, bool):
        try:
            x = float(value)
        except OverflowError:  # an int beyond float range
            x = math.inf
        if math.isfinite(x) and x > 0:
            return x
    raise GainError(f"{rule}, got {value!r}")


def _check_options(period: float, coriolis_velocity: str, resync: bool = False) -> None:
    _positive(period, "the control period must be a finite number of seconds > 0")
    if coriolis_velocity not in CORIOLIS_VELOCITIES:
        raise ScenarioError(f"coriolis_velocity is {coriolis_velocity!r}; choose one of {CORIOLIS_VELOCITIES}")
    # A flag: True/False (0/1 from a table are taken too); anything else is a mistake, not truthy.
    if not (isinstance(resync, (bool, np.bool_)) or (isinstance(resync, (int, np.integer)) and resync in (0, 1))):
        raise ScenarioError(f"resync is {resync!r}; it must be True or False")


def _as_weight(weight: "Weight | str", k: float | None) -> Weight:
    if isinstance(weight, Weight):
        if k is not None:
            raise WeightError("k is a parameter of the weight's name ('scaled'); a Weight object carries its own")
        return weight
    if weight == "scaled":
        return weight_by_name("scaled", k=DEFAULT_SCALED_K if k is None else k)
    if k is not None:
        raise WeightError(f"k is the scaled weight's parameter; weight {weight!r} takes none")
    return weight_by_name(weight)


class _AccelerationLaw:
    """Eq. 4 with Eqs. 7 and 8 on a NumPy model: the part every model-based controller shares."""

    def __init__(self, model: NumericModel, weight: Weight, gains: Gains, damping: float | None, max_condition: float) -> None:
        if not isinstance(model, NumericModel):
            raise StateError(f"model must be a numeric.NumericModel (see numeric.load_model), got {type(model).__name__}")
        if not isinstance(gains, Gains):
            raise GainError(f"gains must be numeric.control_laws.Gains, got {type(gains).__name__}")
        self.model, self.weight, self.gains = model, weight, gains
        self.n, self.nv, self.m = model.n, model.nv, model.m
        self.Kp, self.Kd, self.Kn = gains.matrices(model.m, model.n)
        check_damping(damping)  # refused here, not at the first step
        self.damping, self.max_condition = damping, check_max_condition(max_condition)

    def evaluate(self, q: Array, dq: Array, ref: Reference) -> tuple[Array, Array, Array, Array, Array, Array]:
        """(q̈_c, H, C q̇, g, x, e) at the measured state."""
        model = self.model
        H, Cdq, g, x, J, Jdotdq = model.terms(q, dq)
        Jdot = model.Jdot(q, dq)
        Hdot = None if self.weight.constant else model.Hdot(q, dq)
        P = projection(self.weight, H, J, Jdot, Hdot, self.nv, self.damping, self.max_condition)
        ref = check_reference(ref, self.m, self.n)
        e = task_error(ref.r, x)
        ddx_c = task_law(ref, x, J @ dq, self.Kp, self.Kd, e)
        Phi = null_space_law(P.N, P.Ndot, ref.dphi, ref.ddphi, dq, self.Kn)  # type: ignore[arg-type]
        ddq_c = control_acceleration(P.Jpinv, P.N, P.Ndot, ddx_c, Jdotdq, Phi, dq)  # type: ignore[arg-type]
        return ddq_c, H, Cdq, g, x, e


def _why_not_generated(model: NumericModel, weight: Weight, damping: float | None,
                       task_sizes: "tuple[int, ...] | None" = None) -> str | None:
    """Why no generated law serves this configuration (None: one does).

    ``task_sizes``: the task dimensions m the law is written for (default the combined law's,
    :data:`numeric.controller_codegen.GENERATED_TASK_SIZES`).
    """
    from .controller_codegen import GENERATED_TASK_SIZES, GENERATED_WEIGHTS

    sizes = GENERATED_TASK_SIZES if task_sizes is None else task_sizes
    if weight.name not in GENERATED_WEIGHTS:
        return f"the {weight.name} weight has no generated law (generated: {', '.join(GENERATED_WEIGHTS)})"
    if model.m not in sizes:
        # Its κ(J W⁻¹ Jᵀ) is a closed form of a 2 × 2 or 3 × 3 matrix, and its error r − x (numeric.controller_codegen).
        return f"the generated law is written for tool-point tasks (m = {' or '.join(map(str, sizes))}); this robot's task has m = {model.m}"
    if damping is not None:
        return "the generated law has no damped inverse"
    if build.find_compiler() is None:
        return "no C compiler was found"
    return None


def _use_generated(model: NumericModel, weight: Weight, backend: str, damping: float | None,
                   task_sizes: "tuple[int, ...] | None" = None) -> bool:
    """Whether ``backend`` asks for a generated law that can be had; ScenarioError if asked for and impossible."""
    if backend not in BACKENDS:
        raise ScenarioError(f"backend is {backend!r}; choose one of {BACKENDS}")
    why = _why_not_generated(model, weight, damping, task_sizes)
    if backend == "numpy" or (backend == "auto" and why is not None):
        return False
    if why is not None:
        raise ScenarioError(f"backend='generated' is not possible: {why}; use backend='numpy'")
    return True


def _generated(model: NumericModel, weight: Weight, gains: Gains, period: float, backend: str, damping: float | None, **options: Any) -> Any:
    """The generated law for this configuration, None for NumPy, or an error if asked for and impossible."""
    from .controller_codegen import GeneratedCombinedLaw

    if not _use_generated(model, weight, backend, damping):
        return None
    k = getattr(weight, "k", DEFAULT_SCALED_K)
    return GeneratedCombinedLaw(model.spec, weight.name, gains, period, k=k, **options)
