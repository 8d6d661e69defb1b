"""The one check of a state vector that every public function of the toolkit applies."""

from __future__ import annotations

from typing import Any

import numpy as np

from symbolic.errors import StateError

__all__ = ["as_state"]

_F64 = np.dtype(np.float64)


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
        if raw.dtype.kind not in "fiu":
            raise StateError(f"{name} must be a 1-D array of {n} floats, got dtype {raw.dtype}")
        if raw.shape != (n,):
            raise StateError(f"{name} must be a 1-D array of {n} floats (shape ({n},)), got shape {raw.shape}")
        arr = np.ascontiguousarray(raw, dtype=np.float64)
    if finite and not np.isfinite(arr).all():
        i = int(np.flatnonzero(~np.isfinite(arr))[0])
        raise StateError(f"{name}[{i}] is {arr[i]!r}; every entry of {name} must be finite")
    return arr
