"""The proofs: every verdict pinned, the exact machinery tested against independent oracles, and
wrong claims caught (a wrong weight, a broken projector, a sign flip, a misprinted block)."""

from __future__ import annotations

import json
import math

import pytest
import sympy as sp

import proofs
from proofs.__main__ import main as proofs_main
from proofs.algebra import Generic, RationalState, cis, inv, is_positive_definite, largest_eigenvalue, robot_at
from proofs.closed_loop import robot_task_loop
from proofs.core import Proof, Recorder, Step, check_zero, decide
from proofs.eq05_06_identities import identities
from proofs.eq20_21_selection_weight import consistency_residual
from symbolic import derive
from symbolic.weights import (
    dynamically_consistent_weight_inverse,
    generalized_inverse,
    identity_weight,
    inertia_weight,
    null_space_projector,
    scaled_weight,
    selection_matrix,
    selection_weight_inverse,
)

# The verdicts, pinned here as well as in the modules: changing one is a visible, reviewed decision.
EXPECTED = {
    "eq05_06_projector_identities": "holds",
    "eq11_combined_closed_loop": "does not hold as written",
    "eq12_14_task_error_dynamics": "holds with correction",
    "eq15_16_null_space_error_dynamics": "holds with correction",
    "eq17_lyapunov_derivative": "holds",
    "eq18_19_end_effector_force": "holds with correction",
    "eq20_dynamic_consistency_under_eq21_selection_weight": "holds",
    "eq20_dynamic_consistency_fails_under_inertia_weight": "holds",
    "selection_weight_separates_subsystems": "holds",
    "scaled_weight_positive_definite": "holds with correction",
    "khatib_full_torque_consistency": "holds",
    "skew_symmetry_hdot_minus_2c": "holds",
    "consistent_weights_family": "holds",
    "consistent_weights_separate_subsystems": "does not hold as written",
}
STATE = RationalState(xy=(sp.Rational(1, 3), sp.Rational(-2, 5)),
                      t=tuple(sp.Rational(v) for v in ("1/2", "1/3", "-2/5", "3/4", "-1/5")),
                      dq=tuple(sp.Rational(v) for v in ("1/4", "-1/3", "1/5", "2/3", "-1/2", "3/5", "-1/7")))


@pytest.fixture(scope="module")
def results() -> dict[str, proofs.ProofResult]:
    return {r.name: r for r in proofs.run_all()}


def test_every_registered_proof_has_a_pinned_verdict(results):
    assert set(results) == set(EXPECTED)


@pytest.mark.parametrize("name", sorted(EXPECTED))
def test_each_proof_reaches_its_pinned_verdict(results, name):
    r = results[name]
    failed = [f"[{s.kind}] {s.description}: {s.detail}" for s in r.steps if not s.passed]
    assert r.verdict == EXPECTED[name] == r.expected_verdict, failed
    assert r.ok


@pytest.mark.parametrize("name", sorted(EXPECTED))
def test_a_proof_that_holds_has_no_failed_step_and_a_correction_names_what_to_change(results, name):
    r = results[name]
    assert r.statement and r.assumptions and r.steps
    assert all(s.passed for s in r.steps if s.kind == "core")
    for s in r.steps:
        if not s.passed:
            assert s.kind in ("scope", "notation") and s.correction, s.description
    if r.verdict == "holds":
        assert all(s.passed for s in r.steps)


def test_results_serialise_to_json_with_the_public_fields(results):
    doc = json.loads(json.dumps([r.to_dict() for r in results.values()], ensure_ascii=False))
    assert {"name", "verdict", "expected_verdict", "ok", "statement", "steps", "notes"} <= set(doc[0])
    assert {"description", "check", "passed", "kind"} <= set(doc[0]["steps"][0])


def test_the_command_line_prints_every_verdict_and_exits_1_on_an_unexpected_one(results, monkeypatch, capsys):
    monkeypatch.setattr("proofs.__main__.run_all", lambda robot: list(results.values()))
    assert proofs_main(["--json"]) == 0
    doc = json.loads(capsys.readouterr().out)
    assert doc["passed"] and len(doc["proofs"]) == len(EXPECTED)
    broken = _proof_with(lambda rec, ctx: rec.zero("1 = 0", sp.Matrix([1]), "exact")).prove()
    monkeypatch.setattr("proofs.__main__.run_all", lambda robot: [*results.values(), broken])
    assert proofs_main([]) == 1
    assert "UNEXPECTED" in capsys.readouterr().out


# -- the verdict is computed, never typed ------------------------------------------------------

def _proof_with(body, expected="holds"):
    return Proof(name="probe", statement="probe", assumptions=("none",), expected_verdict=expected, body=body)


def test_verdicts_follow_from_the_kinds_of_the_failed_steps():
    core_ok = Step("a", "c", True)
    assert decide([core_ok]) == "holds"
    assert decide([core_ok, Step("b", "c", False, "notation")]) == "holds with correction"
    assert decide([core_ok, Step("b", "c", False, "notation"), Step("c", "c", False, "scope")]) == "does not hold as written"
    assert decide([core_ok, Step("b", "c", False, "core")]) == "refuted"
    assert decide([Step("s", "not run", True, skipped=True)]) == "refuted"  # nothing established


def test_a_false_identity_refutes_the_proof_and_makes_it_not_ok():
    r = _proof_with(lambda rec, ctx: rec.zero("x = x + 1", sp.Matrix([sp.Symbol("x") - sp.Symbol("x") - 1]),
                                              "expand")).prove()
    assert r.verdict == "refuted" and not r.ok


def test_a_misprinted_shape_is_a_notation_failure():
    rec = Recorder()
    rec.shapes("J_t q̈_c", lambda: sp.ones(2, 4) * sp.ones(7, 1), "multiply", correction="q̈_tc")
    assert not rec.steps[0].passed and rec.steps[0].kind == "notation" and "ShapeError" in rec.steps[0].detail


# -- check_zero decides exactly -----------------------------------------------------------------

def test_check_zero_proves_trigonometric_identities_and_rejects_near_misses():
    a, b = sp.symbols("a b", real=True)
    assert check_zero(sp.sin(a) ** 2 + sp.cos(a) ** 2 - 1)
    assert check_zero(sp.sin(a + b) - sp.sin(a) * sp.cos(b) - sp.cos(a) * sp.sin(b))
    assert check_zero(sp.Matrix([sp.cos(2 * a - b) - sp.cos(a) ** 2 * sp.cos(b) + sp.sin(a) ** 2 * sp.cos(b)
                                 - 2 * sp.sin(a) * sp.cos(a) * sp.sin(b)]))
    assert not check_zero(sp.sin(a) ** 2 + sp.cos(a) ** 2 - 1 + sp.Rational(1, 10**30))
    assert not check_zero(sp.sin(a + b) - sp.sin(a) * sp.cos(b))


def test_check_zero_refuses_floating_point_rather_than_guess():
    with pytest.raises(ValueError, match="floating point"):
        check_zero(sp.Matrix([sp.Float(1e-30)]))


def test_generic_matrices_decide_rational_identities_exactly():
    g = Generic(A="sym3", B=(3, 3))
    A, B = g["A"], g["B"]
    assert check_zero(A * A.inv() - g.eye(3))
    assert check_zero((A * B).T - B.T * A.T)
    assert not check_zero(A * B - B * A)
    assert not check_zero(A.inv() - g.eye(3))


def test_exact_state_values_agree_with_floating_point_evaluation_of_the_model():
    """Oracle for the rational substitution: the same H, C, J as SymPy's own float evaluation."""
    model = derive("paper")
    r = robot_at("paper", STATE)
    angles = [2 * math.atan(float(t)) for t in STATE.t]
    subs = dict(zip(model.q, [float(STATE.xy[0]), float(STATE.xy[1]), *angles]))
    subs.update(dict(zip(model.dq, [float(v) for v in STATE.dq])))
    for name in ("H", "C", "J", "Jdot", "Hdot"):
        exact = getattr(r, name)
        approx = getattr(model, name).evalf(subs=subs)
        assert max(abs(float(exact[i]) - float(approx[i])) for i in range(len(exact))) < 1e-12, name
    c, s = cis(3 * sp.Symbol("u") - sp.Symbol("w"), {sp.Symbol("u"): (sp.Rational(3, 5), sp.Rational(4, 5)),
                                                       sp.Symbol("w"): (0, 1)})
    th = 3 * math.atan2(4, 3) - math.pi / 2
    assert (float(c), float(s)) == pytest.approx((math.cos(th), math.sin(th)), abs=1e-15)


# -- wrong claims are caught ----------------------------------------------------------------------

def test_inertia_weight_in_the_eq20_check_gives_a_nonzero_exact_residual():
    r = robot_at("paper", STATE)
    residual = consistency_residual(r.J, inv(inertia_weight(r.H)), r.H, r.nv)
    assert not check_zero(residual) and all(e.is_Rational for e in residual)
    assert check_zero(consistency_residual(r.J, selection_weight_inverse(r.H, r.nv), r.H, r.nv))


def test_a_broken_projector_fails_the_identity_checks():
    r = robot_at("paper", STATE)
    A = inv(inertia_weight(r.H))
    Jp = generalized_inverse(r.J, A)
    good = identities(r.J, A)
    assert all(check_zero(v) for k, v in good.items() if not k.startswith("_"))
    N_pinv = null_space_projector(r.J, generalized_inverse(r.J, identity_weight(r.n)))  # N of another weight
    assert check_zero(r.J * N_pinv) and check_zero(N_pinv * N_pinv - N_pinv)  # still a projector onto ker J ...
    assert not check_zero(N_pinv * Jp)  # ... but not along range J#
    assert not check_zero(A * N_pinv.T - N_pinv * A)
    E = sp.zeros(r.n, r.n)
    E[0, 0] = sp.Rational(1, 10**9)
    tilted = null_space_projector(r.J, Jp) + E
    assert not check_zero(r.J * tilted) and not check_zero(tilted * tilted - tilted)


def test_a_generalized_inverse_that_forgets_the_weight_is_not_a_right_inverse_generically():
    g = Generic(J=(2, 4), A="sym4")
    J, A = g["J"], g["A"]
    wrong = A * J.T * (J * J.T).inv()
    assert not check_zero(J * wrong - g.eye(2))
    assert check_zero(J * generalized_inverse(J, A) - g.eye(2))


def test_an_end_effector_force_with_the_wrong_sign_convention_violates_eq19():
    r = robot_at("paper", STATE)
    F = sp.Matrix([1, 0])
    Lam_t = r.J_t * inv(r.H_t) * r.J_t.T
    for tau_ext, sign in ((r.J_t.T * F, 1), (-(r.J_t.T * F), -1)):
        lp = robot_task_loop(r, inv(r.H), tau_ext)
        lhs = lp["e_dd"] + lp["Kd"] * lp["ed"] + lp["Kp"] * lp["e"]
        assert check_zero(lhs - sign * Lam_t * F)
        assert not check_zero(lhs + sign * Lam_t * F)


# -- the symbolic weights ---------------------------------------------------------------------------

def test_scaled_weight_is_the_corrected_block_matrix_and_its_bound_is_sharp():
    r = robot_at("paper", STATE)
    nv = r.nv
    W = scaled_weight(r.H, nv, 10)
    assert W == W.T and W[:nv, nv:] == r.H[:nv, nv:] and W[nv:, :nv] == r.H[nv:, :nv] and W[nv:, nv:] == 10 * r.H_t
    assert scaled_weight(r.H, nv, 1) == r.H
    M = inv(r.H_t) * r.H[nv:, :nv] * inv(r.H[:nv, :nv]) * r.H[:nv, nv:]
    lam, lo, hi = largest_eigenvalue(M)
    assert 0 < lam < 1
    assert is_positive_definite(scaled_weight(r.H, nv, hi)) and not is_positive_definite(scaled_weight(r.H, nv, lo))


def test_selection_weight_inverse_is_singular_with_the_arm_inertia_inverse_in_its_corner():
    r = robot_at("paper", STATE)
    S = selection_weight_inverse(r.H, r.nv)
    assert S.rank() == r.nt and S[r.nv :, r.nv :] == inv(r.H_t) and S[: r.nv, :].is_zero_matrix
    assert selection_matrix(r.n, r.nv).T * selection_matrix(r.n, r.nv) == sp.eye(r.nt)


def test_every_family_member_is_consistent_and_a_weight_outside_is_not():
    r = robot_at("paper", STATE)
    G = sp.Matrix([[2, 1], [1, 3]])
    A = dynamically_consistent_weight_inverse(r.H, r.J, r.nv, G, sp.eye(r.n))
    assert is_positive_definite(inv(A))
    assert check_zero(consistency_residual(r.J, A, r.H, r.nv))
    assert generalized_inverse(r.J, A)[: r.nv, :].is_zero_matrix
    assert not check_zero(consistency_residual(r.J, A + sp.eye(r.n) / 100, r.H, r.nv))
