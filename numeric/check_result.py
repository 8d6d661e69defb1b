"""One verified claim: the record every check produces, and what each claim is expected to do.

A check evaluates a residual E (a matrix that is zero when the claim holds) at many states and
compares it with a tolerance:

* ``symbolic``: E simplified by SymPy to exactly 0 for all states (no samples, tolerance 0);
* ``exact``: E evaluated in rational arithmetic at rational states, exactly 0 (tolerance 0);
* ``float``: at every state q the relative residual ρ(q) = ‖E‖_F / S(q), S the product of the
  norms of the factors of E, is compared with the rounding it can carry,

  .. math:: \\tau(q) = c\\, n\\, \\varepsilon\\, \\kappa(q),

  κ the sum of the condition numbers of the matrices the computation solves with (first-order
  rounding errors add, each amplified by its own condition number), c = :data:`SAFETY`.

``expect="holds"`` passes when ρ ≤ τ at every state; ``expect="fails"`` when ρ ≥
:data:`WITNESS_RATIO` · τ at some state (the claim is refuted by a witness well above the noise:
a residual just over its rounding bound could be a bound that is slightly too tight or a broken
computation, not a refutation). ``max_residual`` and ``tolerance`` are ρ and τ at the deciding
state, the one with the largest ρ/τ: for a claim that holds, the state closest to breaking it;
for one that fails, the clearest witness; ``ratio`` is their quotient, reported so that a
failure shows how far above its noise it is. ``largest_residual`` is max ρ and ``largest_state``
where it occurs. A NaN residual never passes.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

__all__ = ["CheckResult", "SAFETY", "WITNESS_RATIO", "CHECK_NAMES", "WEIGHT_LABELS", "METHODS", "expectation", "state_dict",
           "verdict"]

# Rounding-error bounds of backward-stable factorisations carry modest constants (a few n for
# Cholesky and LU); 10 more covers them and the norm inequalities, and is still 10^8 below the
# O(1e-6 … 1) relative residual a wrong term leaves (see the tests that plant one).
SAFETY = 10.0
# A check expected to fail needs a witness this many times its tolerance. The claims that hold
# stay below 0.02 τ at 10,000 states (rounding reaches a few percent of its bound), and the
# wrong terms the tests plant leave 10⁶ τ and more, as every refuted claim of the paper does
# (≥ 7·10⁷ τ); 10³ τ is 5·10⁴ times the noise seen and still 10³ below the weakest refutation.
WITNESS_RATIO = 1e3

CHECK_NAMES = (
    "jjpinv_identity",
    "jn_zero",
    "nn_idempotent",
    "njpinv_zero",
    "ntw_eq_wn",
    "rank_null_space",
    "skew_hdot_2c",
    "dynamic_consistency",
    "torque_dynamic_consistency",
    "subsystem_separation",
    "scaled_weight_spd",
    "selection_weight_rank",
)
WEIGHT_LABELS = ("identity", "inertia", "selection", "scaled", "none")
METHODS = ("symbolic", "exact", "float")

# Which weight makes which consistency claim hold; under every other weight it fails.
_HOLDS_ONLY_FOR = {
    "dynamic_consistency": "selection",  # Eq. 20 (dynamic consistency) under Eq. 21 (Section 3.2.2)
    "torque_dynamic_consistency": "inertia",  # Khatib 1995: full torque control
    "subsystem_separation": "selection",  # "both subsystems are separated"
}


def expectation(name: str, weight: str, nt: int = 2, m: int = 2) -> str:
    """``holds`` or ``fails``: what the paper (and linear algebra) predicts for this check.

    The identities of Eq. 5–6 hold for every weight; the consistency claims hold only for the
    weight in ``_HOLDS_ONLY_FOR``; J_t H_t⁻¹ J_tᵀ has full rank m only if the arm has nt ≥ m joints.
    """
    if name in _HOLDS_ONLY_FOR:
        return "holds" if weight == _HOLDS_ONLY_FOR[name] else "fails"
    if name == "selection_weight_rank":
        return "holds" if nt >= m else "fails"
    return "holds"


def state_dict(q: Any, dq: Any) -> dict[str, list[float]]:
    return {"q": [float(v) for v in q], "dq": [float(v) for v in dq]}


def _json_number(x: float) -> float | None:
    return float(x) if math.isfinite(x) else None


@dataclass(frozen=True)
class CheckResult:
    """The outcome of one check (see the module docstring for the fields' meaning)."""

    name: str
    weight: str
    method: str
    expect: str
    max_residual: float
    tolerance: float
    samples: int
    passed: bool
    worst_state: dict[str, list[float]] | None = None
    largest_residual: float | None = None
    largest_state: dict[str, list[float]] | None = None
    note: str = ""
    extra: dict[str, Any] = field(default_factory=dict)

    @property
    def ratio(self) -> float:
        """ρ/τ at the deciding state (inf for a nonzero residual against tolerance 0, NaN when unknown)."""
        if math.isnan(self.max_residual) or math.isnan(self.tolerance):
            return math.nan
        if self.tolerance > 0:
            return self.max_residual / self.tolerance
        return math.inf if self.max_residual > 0 else 0.0

    def to_dict(self, states: bool = False) -> dict[str, Any]:
        """The JSON object of ``combined-control verify`` (non-finite numbers become null).

        Args:
            states: also include ``ratio`` (ρ/τ at the deciding state), ``worst_state``,
                ``largest_residual``, ``largest_state`` and ``note``.
        """
        out: dict[str, Any] = {
            "name": self.name,
            "weight": self.weight,
            "method": self.method,
            "expect": self.expect,
            "max_residual": _json_number(self.max_residual),
            "tolerance": _json_number(self.tolerance),
            "samples": int(self.samples),
            "passed": bool(self.passed),
        }
        if states:
            out["ratio"] = _json_number(self.ratio)
            out["worst_state"] = self.worst_state
            out["largest_residual"] = None if self.largest_residual is None else _json_number(self.largest_residual)
            out["largest_state"] = self.largest_state
            out["note"] = self.note
        return out


def verdict(expect: str, ratios: Any) -> bool:
    """Whether per-state ratios ρ/τ (NaN: unknown) give the expected outcome.

    ``holds``: every ratio ≤ 1. ``fails``: some ratio ≥ :data:`WITNESS_RATIO` (a witness well
    above the noise; a ratio between 1 and it refutes nothing and passes neither way). Any NaN
    fails either way.
    """
    import numpy as np

    r = np.asarray(ratios, dtype=float)
    if r.size == 0 or np.isnan(r).any():
        return False
    return bool(np.all(r <= 1.0)) if expect == "holds" else bool(np.any(r >= WITNESS_RATIO))
