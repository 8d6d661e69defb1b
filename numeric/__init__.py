"""Generated-code import, weights and projectors, checks, stability bounds and controllers.

Import what you use from here; the submodules are the long form (``numeric.projectors`` …).
Nothing here imports MuJoCo or Pinocchio (only ``numeric.oracles`` does, lazily).
"""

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
