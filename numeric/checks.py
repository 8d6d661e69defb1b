"""The identity, consistency and definiteness checks of the paper, three ways, for any robot.

Claims checked (names are the JSON contract of ``combined-control verify``):

================================  ==============================================  ==================
name                              claim                                           expected
================================  ==============================================  ==================
``jjpinv_identity``               J J# = I (Eq. 5)                                holds, every weight
``jn_zero``                       J N = 0 (Eq. 6)                                 holds, every weight
``nn_idempotent``                 N N = N                                         holds, every weight
``njpinv_zero``                   N J# = 0                                        holds, every weight
``ntw_eq_wn``                     Nᵀ W = W N (singular W: W⁻¹Nᵀ = N W⁻¹)          holds, every weight
``rank_null_space``               rank N = n − m                                  holds, every weight
``skew_hdot_2c``                  Ḣ − 2C skew-symmetric                           holds (weight none)
``dynamic_consistency``           N_t H_t⁻¹ J_tᵀ = 0 (Eq. 20, dyn. consistency)    holds for selection only
``torque_dynamic_consistency``    J H⁻¹ Nᵀ = 0 (Khatib, full torque control)      holds for inertia only
``subsystem_separation``          J# has zero platform rows                       holds for selection only
``scaled_weight_spd``             W(k) ≻ 0 ⇔ k > λ_max(H_t⁻¹H_tvH_v⁻¹H_vt)        holds
``selection_weight_rank``         rank J_t H_t⁻¹ J_tᵀ = m (only when n_t < m)      fails then
================================  ==============================================  ==================

Methods, strongest first: ``symbolic`` (:mod:`numeric.check_symbolic`), ``exact``
(:mod:`numeric.check_exact`), ``float`` (:mod:`numeric.check_float`); records and tolerances in
:mod:`numeric.check_result`.
"""

from __future__ import annotations

from typing import Any, Iterable, Sequence

from symbolic.errors import StateError

from .check_exact import exact_checks
from .check_float import float_checks
from .check_result import CHECK_NAMES, METHODS, CheckResult
from .check_symbolic import symbolic_checks
from .weights import WEIGHTS, Weight, weight_by_name

__all__ = ["CheckResult", "run_checks", "default_weights", "format_table", "DEFAULT_SAMPLES", "DEFAULT_EXACT_STATES"]

# The issue asks for 10,000 seeded random states (near-singular ones come on top).
DEFAULT_SAMPLES = 10_000
# Rational states: each costs ~50 ms of fraction arithmetic for the paper robot; 6 random ones
# and the stretched arm make a counterexample certain for every claim that fails.
DEFAULT_EXACT_STATES = 6


def default_weights() -> dict[str, Weight]:
    """The four shipped weights with their default parameters (scaled: k = 10)."""
    return {name: weight_by_name(name) for name in WEIGHTS}


def _positive(value: Any, name: str, integer: bool = False) -> None:
    ok = isinstance(value, (int, float)) and not isinstance(value, bool) and value > 0 and value == value and value != float("inf")
    if integer:
        ok = ok and isinstance(value, int)
    if not ok:
        kind = "a positive integer" if integer else "a positive finite number"
        raise StateError(f"{name} must be {kind}, got {value!r}")


def run_checks(
    model: Any,
    weights: dict[str, Weight] | None = None,
    methods: Sequence[str] = METHODS,
    samples: int = DEFAULT_SAMPLES,
    exact_states: int = DEFAULT_EXACT_STATES,
    seed: int = 0,
    speed: float = 1.0,
) -> list[CheckResult]:
    """Every check of every weight by every method, ordered by claim, weight, then method.

    Args:
        model: a :class:`numeric.NumericModel` (any robot file).
        weights: label -> weight; default :func:`default_weights`.
        methods: a subset of ``("symbolic", "exact", "float")``.
        samples: random float states (near-singular ones are added).
        exact_states: random rational states (the stretched arm is added).
        seed: seeds every sampled state.
        speed: joint speeds are drawn from [−speed, speed] (rad/s, m/s).

    Raises:
        StateError: a non-positive count or speed, or an unknown method.
    """
    unknown = [m for m in methods if m not in METHODS]
    if unknown:
        raise StateError(f"unknown check method(s) {unknown}; choose from {list(METHODS)}")
    _positive(samples, "samples", integer=True)
    _positive(exact_states, "exact_states", integer=True)
    _positive(speed, "speed")
    weights = default_weights() if weights is None else weights
    out: list[CheckResult] = []
    if "symbolic" in methods:
        out += symbolic_checks(model, weights)
    if "exact" in methods:
        out += exact_checks(model, weights, exact_states, seed, speed)
    if "float" in methods:
        out += float_checks(model, weights, samples, seed, speed)
    order = {name: i for i, name in enumerate(CHECK_NAMES)}
    labels = list(weights) + ["none"]
    return sorted(out, key=lambda r: (order.get(r.name, len(order)), labels.index(r.weight) if r.weight in labels else len(labels), METHODS.index(r.method)))


def format_table(results: Iterable[CheckResult]) -> str:
    """A readable table: one line per check, the deciding state of each float check below it."""
    rows = [("check", "weight", "method", "expect", "residual", "tolerance", "states", "verdict")]
    notes = []
    for r in results:
        verdict = "ok" if r.passed else "FAILED"
        if r.passed and r.expect == "fails":
            # How far above its noise the witness is (ρ/τ ≥ WITNESS_RATIO to count; inf: exact arithmetic).
            verdict = f"ok (fails as expected, ρ/τ = {r.ratio:.2g})" if r.method == "float" else "ok (fails as expected)"
        rows.append((r.name, r.weight, r.method, r.expect, f"{r.max_residual:.3g}", f"{r.tolerance:.3g}", str(r.samples), verdict))
        if r.name == "dynamic_consistency" and r.method == "float" and r.largest_state is not None:
            q = ", ".join(f"{v:.3f}" for v in r.largest_state["q"])
            notes.append(f"dynamic_consistency ({r.weight}): largest residual {r.largest_residual:.3g} at q = [{q}]")
        if not r.passed and r.note:
            notes.append(f"{r.name} ({r.weight}, {r.method}): {r.note}")
    widths = [max(len(row[i]) for row in rows) for i in range(len(rows[0]))]
    lines = ["  ".join(cell.ljust(w) for cell, w in zip(row, widths)).rstrip() for row in rows]
    lines.insert(1, "  ".join("-" * w for w in widths))
    return "\n".join(lines + ([""] + notes if notes else []))
