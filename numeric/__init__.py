"""Generated-code import, weights and projectors, checks and controllers."""

from .model import BACKENDS, NumericModel, load_model

__all__ = ["BACKENDS", "NumericModel", "load_model"]
