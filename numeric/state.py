"""The checks of numeric inputs that every public function of the toolkit applies.

One rule for every state, reference and matrix a caller passes in: real numbers only.
Complex (even with a zero imaginary part), boolean, string and object values are refused with a
named error, never converted: NumPy would silently drop an imaginary part, parse ``'1'`` as
1.0 or read ``True`` as 1.0.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from symbolic.errors import StateError

__all__ = ["REAL_KINDS", "as_real_array", "as_state"]

_F64 = np.dtype(np.float64)
# dtype kinds of real numbers: float, signed and unsigned integer (bool is "b", complex "c").
REAL_KINDS = "fiu"


def as_state(value: Any, n: int, name: str, *, finite: bool = False) -> np.ndarray:
    """``value`` as a float64 vector of length ``n``, or a :class:`StateError` saying what is wrong.

    Sequences of numbers are accepted; other shapes are refused, never broadcast, and
    strings, booleans and complex numbers are refused rather than converted.

    Args:
        value: the state (q, dq, a reference, ...).
        n: the required length.
        name: the argument's name, for the message.
        finite: also refuse NaN and infinities (the generated C checks them itself, so the
            hot paths of :mod:`numeric.model` leave this off).
    """
    if type(value) is np.ndarray and value.dtype == _F64 and value.shape == (n,):
        arr = value
    else:
        try:
            raw = np.asarray(value)
        except Exception as exc:  # ragged lists and the like
            raise StateError(f"{name} must be a 1-D array of {n} floats, got {type(value).__name__} ({exc})") from None
        if raw.dtype.kind not in REAL_KINDS:
            raise StateError(
                f"{name} must be a 1-D array of {n} real floats, got dtype {raw.dtype} "
                "(complex, boolean, string and object values are refused, not converted)"
            )
        if raw.shape != (n,):
            raise StateError(f"{name} must be a 1-D array of {n} floats (shape ({n},)), got shape {raw.shape}")
        arr = np.ascontiguousarray(raw, dtype=np.float64)
    # math.isfinite over the few entries of a state is ~8× faster than np.isfinite(arr).all().
    if finite and not all(map(math.isfinite, arr.tolist())):
        i = int(np.flatnonzero(~np.isfinite(arr))[0])
        raise StateError(f"{name}[{i}] is {arr[i]!r}; every entry of {name} must be finite")
    return arr


def as_real_array(value: Any, name: str, error: type[Exception] = StateError) -> np.ndarray:
    """``value`` if it is a NumPy array of real numbers (as float64), else ``error`` naming it.

    The matrix counterpart of :func:`as_state` for the projectors and weights, which take
    arrays of any stack shape: shapes are theirs to check. A float64 array is returned as it
    is (the hot path); an integer array is converted; anything else is refused.

    Args:
        value: the array (H, J, W⁻¹, ...).
        name: its name, for the message.
        error: the toolkit error to raise (:class:`StateError`, :class:`WeightError`, ...).
    """
    if type(value) is np.ndarray and value.dtype == _F64:
        return value
    if not isinstance(value, np.ndarray):
        raise error(f"{name} must be a NumPy array of real floats, got {type(value).__name__}")
    if value.dtype.kind not in REAL_KINDS:
        raise error(
            f"{name} must be an array of real floats, got dtype {value.dtype} "
            "(complex, boolean, string and object arrays are refused, not converted)"
        )
    return value.astype(np.float64)
