"""The checks: expected verdicts on the paper robot and on random robots, planted errors caught,
exact arithmetic against the float model, the rewriting proofs unable to prove false claims,
and NaN never passing."""

from __future__ import annotations

from fractions import Fraction

import numpy as np
import pytest
import sympy as sp
from hypothesis import HealthCheck, given, settings

from numeric import check_float, load_model
from numeric import exact as X
from numeric.check_exact import exact_checks, rational_states
from numeric.check_result import CHECK_NAMES, CheckResult, expectation, verdict
from numeric.check_symbolic import _A, _J, _Jt, _K, generic_results, nc_reduce
from numeric.checks import default_weights, format_table, run_checks
from numeric.weights import InertiaWeight, scaled_weight_bound
from symbolic import StateError

from strategies import robot_specs

MODEL = load_model("paper")
FEW = 400  # float states for the default run; the 10,000 of verify are exercised by test_verify_cli


@pytest.fixture(scope="module")
def paper_results() -> list[CheckResult]:
    return run_checks(MODEL, samples=FEW)


def test_every_check_on_the_paper_robot_has_its_expected_verdict(paper_results):
    failed = [(r.name, r.weight, r.method, r.max_residual, r.tolerance, r.worst_state) for r in paper_results if not r.passed]
    assert not failed


def test_each_claim_is_checked_by_every_method_it_admits(paper_results):
    seen = {(r.name, r.weight, r.method) for r in paper_results}
    for w in ("identity", "inertia", "selection", "scaled"):
        for name in ("jjpinv_identity", "jn_zero", "nn_idempotent", "njpinv_zero", "ntw_eq_wn", "rank_null_space"):
            assert {(name, w, m) for m in ("symbolic", "exact", "float")} <= seen
        for name in ("dynamic_consistency", "torque_dynamic_consistency", "subsystem_separation"):
            assert {(name, w, "exact"), (name, w, "float")} <= seen
    assert {("skew_hdot_2c", "none", m) for m in ("symbolic", "exact", "float")} <= seen
    assert {("scaled_weight_spd", "scaled", m) for m in ("exact", "float")} <= seen
    assert {r.name for r in paper_results} <= set(CHECK_NAMES)


def test_consistency_claims_hold_only_for_their_weight(paper_results):
    by = {(r.name, r.weight, r.method): r for r in paper_results}
    for name, good in (("dynamic_consistency", "selection"), ("torque_dynamic_consistency", "inertia"), ("subsystem_separation", "selection")):
        for w in ("identity", "inertia", "selection", "scaled"):
            r = by[(name, w, "exact")]
            # Exact arithmetic: zero where it holds, a nonzero fraction (a counterexample) where not.
            assert (r.max_residual == 0.0) == (w == good), (name, w, r.max_residual)


def test_inertia_weight_breaks_eq20_but_far_less_than_the_identity_weight(paper_results):
    # Section 4.3: with the inertia weight "the properties ... can be quite similar to a
    # dynamically consistent system": nonzero, yet much smaller than without the inertia.
    by = {(r.name, r.weight): r for r in paper_results if r.method == "float"}
    inertia, identity = by[("dynamic_consistency", "inertia")], by[("dynamic_consistency", "identity")]
    assert inertia.largest_residual > 1e6 * inertia.tolerance
    assert identity.largest_residual > 50 * inertia.largest_residual


def test_a_weight_that_solves_with_a_slightly_wrong_H_is_caught():
    class Skewed(InertiaWeight):
        name = "inertia"

        def factor(self, H, nv=3):
            H2 = H.copy()
            H2[..., 3, 4] *= 1 + 1e-6  # unsymmetric, 1 ppm: W⁻¹ no longer the inverse of W = H
            return lambda X_: np.linalg.solve(H2, X_)

    res = run_checks(MODEL, weights={"inertia": Skewed()}, methods=["float"], samples=FEW)
    ntw = next(r for r in res if r.name == "ntw_eq_wn")
    assert not ntw.passed and ntw.max_residual > ntw.tolerance
    assert next(r for r in res if r.name == "torque_dynamic_consistency").passed is False


def test_a_wrong_scaled_bound_is_caught_on_one_side(monkeypatch):
    for factor in (1.001, 0.999):
        monkeypatch.setattr(check_float, "scaled_weight_bound", lambda H, nv=3, f=factor: f * scaled_weight_bound(H, nv))
        res = run_checks(MODEL, weights={"scaled": default_weights()["scaled"]}, methods=["float"], samples=200)
        assert not next(r for r in res if r.name == "scaled_weight_spd").passed, factor


def test_a_nan_residual_never_passes():
    assert verdict("holds", [0.0, np.nan]) is False
    assert verdict("fails", [2.0, np.nan]) is False
    assert verdict("holds", []) is False
    s = check_float.evaluate_states(MODEL, *check_float.random_states(MODEL, 3, 0, 1.0))
    r = check_float._record("jn_zero", "identity", np.array([0.0, np.nan, 0.0]), np.ones(3), s)
    assert not r.passed and np.isnan(r.max_residual)
    assert r.to_dict()["max_residual"] is None


def test_exact_model_equals_the_generated_code_at_rational_states():
    em = X.exact_model(MODEL.spec)
    for t, dq in rational_states(MODEL.n, 5, seed=3, speed=1.0):
        ex = em.evaluate(t, dq)
        q = np.array([float(t[0]), float(t[1])] + [2 * np.arctan(float(v)) for v in t[2:]])
        d = np.array([float(v) for v in dq])
        for name, f in (("H", MODEL.H(q)), ("C", MODEL.C(q, d)), ("J", MODEL.J(q)), ("Jdot", MODEL.Jdot(q, d)), ("Hdot", MODEL.Hdot(q, d))):
            assert np.abs(X.to_float(ex[name]) - f).max() <= 1e-13 * max(1.0, np.abs(f).max()), name


def test_rational_angles_lie_on_the_unit_circle_and_match_atan():
    for t in (Fraction(0), Fraction(1, 3), Fraction(-7, 2), Fraction(9)):
        c, s = X.rational_angle(t)
        assert c * c + s * s == 1
        assert float(c) == pytest.approx(np.cos(2 * np.arctan(float(t))), abs=1e-15)


def test_exact_linear_algebra_agrees_with_numpy():
    rng = np.random.default_rng(4)
    for n in (2, 5, 8):
        A = tuple(tuple(Fraction(int(v), int(rng.integers(1, 9))) for v in row) for row in rng.integers(-9, 9, (n, n)))
        B = tuple(tuple(Fraction(int(v)) for v in row) for row in rng.integers(-5, 5, (n, 2)))
        Af = X.to_float(A)
        if abs(np.linalg.det(Af)) > 1e-9:
            assert np.allclose(X.to_float(X.solve(A, B)), np.linalg.solve(Af, X.to_float(B)), rtol=1e-10)
            assert X.matmul(A, X.solve(A, B)) == B
        S = X.matmul(A, X.transpose(A))
        assert X.is_positive_definite(S) == (np.linalg.eigvalsh(X.to_float(S))[0] > 0)
        assert not X.is_positive_definite(X.sub(S, X.scale(Fraction(int(np.linalg.eigvalsh(X.to_float(S))[-1]) + 1), X.eye(n))))
        low = X.matmul(X.block(A, slice(0, n), slice(0, 1)), X.block(A, slice(0, 1), slice(0, n)))
        assert X.rank(low) == 1 and X.rank(X.eye(n)) == n
    with pytest.raises(ZeroDivisionError):
        X.solve(X.zeros(2, 2), X.eye(2))


def test_rewriting_proves_the_identities_and_cannot_prove_false_claims():
    assert all(v == 0 for v in generic_results().values())
    rules = [(_J * _A * _Jt * _K, sp.Integer(1)), (_K * _J * _A * _Jt, sp.Integer(1))]
    N = 1 - _A * _Jt * _K * _J
    assert nc_reduce(_J * N, rules) == 0
    assert nc_reduce(N * N - 1, rules) != 0  # N is not the identity
    assert nc_reduce(_Jt * N, rules) != 0  # Jᵀ is not annihilated
    assert nc_reduce(N * _Jt, rules) != 0  # only N A Jᵀ = 0, not N Jᵀ (Eq. 20 (dynamic consistency) needs the weight)
    assert nc_reduce(_J * (1 - _Jt * _K * _J), rules) != 0  # a J# missing its weight


def test_expectations_follow_the_paper():
    assert expectation("dynamic_consistency", "selection") == "holds"
    assert expectation("dynamic_consistency", "inertia") == "fails"
    assert expectation("torque_dynamic_consistency", "inertia") == "holds"
    assert expectation("jn_zero", "scaled") == "holds"
    assert expectation("selection_weight_rank", "selection", nt=1, m=2) == "fails"


def test_bad_arguments_are_state_errors():
    with pytest.raises(StateError, match="samples"):
        run_checks(MODEL, samples=0)
    with pytest.raises(StateError, match="speed"):
        run_checks(MODEL, speed=float("nan"))
    with pytest.raises(StateError, match="method"):
        run_checks(MODEL, methods=["numerical"])


def test_table_names_every_check_and_the_dynamic_consistency_state(paper_results):
    table = format_table(paper_results)
    assert table.count("\n") >= len(paper_results)
    assert "dynamic_consistency (inertia): largest residual" in table


@settings(max_examples=4, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(robot_specs(max_links=4))
def test_every_check_has_its_expected_verdict_on_random_robots(spec):
    model = load_model(spec, backend="numpy")
    res = run_checks(model, methods=["exact", "float"], samples=300, exact_states=2)
    failed = [(r.name, r.weight, r.method, r.max_residual, r.tolerance, r.note, r.worst_state) for r in res if not r.passed]
    assert not failed, (spec.to_dict(), failed)


def test_one_link_arm_reports_the_selection_weight_unusable():
    from symbolic import robot_from_dict

    spec = robot_from_dict({"name": "one", "platform": {"mass": 10.0, "inertia": 1.0, "mount": [0.1, 0.0]},
                            "arm": [{"length": 0.5, "mass": 1.0, "com": 0.25, "inertia": 0.02}]})
    res = run_checks(load_model(spec, backend="numpy"), samples=200, exact_states=2)
    assert all(r.passed for r in res)
    sel = [r for r in res if r.weight == "selection"]
    assert {r.name for r in sel} == {"selection_weight_rank"} and all(r.expect == "fails" for r in sel)


@pytest.mark.slow
@settings(max_examples=20, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(robot_specs())
def test_every_check_has_its_expected_verdict_on_random_robots_up_to_eight_links(spec):
    model = load_model(spec, backend="numpy")
    res = run_checks(model, samples=2000)
    assert all(r.passed for r in res), [(r.name, r.weight, r.method, r.max_residual, r.tolerance) for r in res if not r.passed]


def test_an_expected_failure_needs_a_witness_far_above_its_noise():
    from numeric.check_result import WITNESS_RATIO

    # A residual just over its rounding bound refutes nothing: before, any ratio > 1 passed as the failure.
    assert verdict("fails", [0.01, 2.0]) is False
    assert verdict("fails", [0.01, 0.999 * WITNESS_RATIO]) is False
    assert verdict("fails", [0.01, WITNESS_RATIO]) is True
    # And it does not pass as a claim that holds either.
    assert verdict("holds", [0.01, 2.0]) is False


def test_garbage_just_above_the_tolerance_cannot_pass_as_the_expected_inconsistency():
    s = check_float.evaluate_states(MODEL, *check_float.random_states(MODEL, 4, 0, 1.0))
    tau = np.full(4, 1e-13)
    garbage = check_float._record("dynamic_consistency", "inertia", np.full(4, 3e-13), tau, s)
    assert garbage.expect == "fails" and not garbage.passed and garbage.ratio == pytest.approx(3.0)
    real = check_float._record("dynamic_consistency", "inertia", np.array([3e-13, 3e-3, 0.0, 0.0]), tau, s)
    assert real.passed and real.ratio == pytest.approx(3e10) and real.to_dict(states=True)["ratio"] == pytest.approx(3e10)


def test_every_expected_failure_of_the_paper_robot_is_a_witness_far_above_the_noise(paper_results):
    from numeric.check_result import WITNESS_RATIO

    fails = [r for r in paper_results if r.expect == "fails" and r.method == "float"]
    assert fails and all(r.passed and r.ratio >= WITNESS_RATIO for r in fails)
    assert "fails as expected, ρ/τ = " in format_table(paper_results)
