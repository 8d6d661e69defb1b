"""Generated-code import, weights and projectors, checks, stability bounds and controllers.

Import what you use from here; the submodules are the long form (``numeric.projectors`` …).
Nothing here imports MuJoCo or Pinocchio (only ``numeric.oracles`` does, lazily).
"""

from typing import TYPE_CHECKING

from symbolic.lazy import lazy_exports

if TYPE_CHECKING:  # imported on first use: the command line starts without CasADi and SymPy
    from .control_laws import Gains, Reference, control_acceleration, null_space_law, task_law, velocity_law
    from .controllers import (
        CombinedController,
        Command,
        FixedArmController,
        TorqueController,
        VelocityController,
        controller_model,
        make_controller,
    )
    from .model import BACKENDS, NumericModel, load_model
    from .obstacle_avoidance import repulsive_velocity
    from .projectors import Projection, generalized_inverse, null_space_projector, null_space_projector_dot, project
    from .stability import kn_bound_full, kn_bound_null, kn_bounds
    from .weights import (
        IdentityWeight,
        InertiaWeight,
        MatrixWeight,
        ScaledWeight,
        SelectionWeight,
        Weight,
        scaled_weight_bound,
        weight_by_name,
    )

_LAZY = {
    "Gains": "numeric.control_laws",
    "Reference": "numeric.control_laws",
    "control_acceleration": "numeric.control_laws",
    "null_space_law": "numeric.control_laws",
    "task_law": "numeric.control_laws",
    "velocity_law": "numeric.control_laws",
    "CombinedController": "numeric.controllers",
    "Command": "numeric.controllers",
    "FixedArmController": "numeric.controllers",
    "TorqueController": "numeric.controllers",
    "VelocityController": "numeric.controllers",
    "controller_model": "numeric.controllers",
    "make_controller": "numeric.controllers",
    "BACKENDS": "numeric.model",
    "NumericModel": "numeric.model",
    "load_model": "numeric.model",
    "repulsive_velocity": "numeric.obstacle_avoidance",
    "Projection": "numeric.projectors",
    "generalized_inverse": "numeric.projectors",
    "null_space_projector": "numeric.projectors",
    "null_space_projector_dot": "numeric.projectors",
    "project": "numeric.projectors",
    "kn_bound_full": "numeric.stability",
    "kn_bound_null": "numeric.stability",
    "kn_bounds": "numeric.stability",
    "IdentityWeight": "numeric.weights",
    "InertiaWeight": "numeric.weights",
    "MatrixWeight": "numeric.weights",
    "ScaledWeight": "numeric.weights",
    "SelectionWeight": "numeric.weights",
    "Weight": "numeric.weights",
    "scaled_weight_bound": "numeric.weights",
    "weight_by_name": "numeric.weights",
}

__all__ = [
    "BACKENDS",
    "CombinedController",
    "Command",
    "FixedArmController",
    "Gains",
    "IdentityWeight",
    "InertiaWeight",
    "MatrixWeight",
    "NumericModel",
    "Projection",
    "Reference",
    "ScaledWeight",
    "SelectionWeight",
    "TorqueController",
    "VelocityController",
    "Weight",
    "control_acceleration",
    "controller_model",
    "generalized_inverse",
    "kn_bound_full",
    "kn_bound_null",
    "kn_bounds",
    "load_model",
    "make_controller",
    "null_space_law",
    "null_space_projector",
    "null_space_projector_dot",
    "project",
    "repulsive_velocity",
    "scaled_weight_bound",
    "task_law",
    "velocity_law",
    "weight_by_name",
]


__getattr__, __dir__ = lazy_exports("numeric", _LAZY, globals())
