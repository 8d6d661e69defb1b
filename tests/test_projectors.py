"""J#, N and Ṅ against independent oracles: the constrained least-norm problem J# solves
(a KKT system), NumPy's pseudo-inverse, finite differences, and the singularity policy."""

from __future__ import annotations

import numpy as np
import pytest

from numeric import load_model
from numeric.projectors import (
    MAX_CONDITION,
    generalized_inverse,
    null_space_projector,
    null_space_projector_dot,
    project,
    projection,
)
from numeric.weights import WEIGHTS, IdentityWeight, InertiaWeight, MatrixWeight, SelectionWeight, weight_by_name
from symbolic import GainError, SingularityError, StateError, robot_from_dict

EPS = np.finfo(float).eps
MODEL = load_model("paper")
N_, M_, NV = MODEL.n, MODEL.m, MODEL.nv


def states(count: int, seed: int) -> tuple[np.ndarray, np.ndarray]:
    rng = np.random.default_rng(seed)
    return rng.uniform(-np.pi, np.pi, (count, N_)), rng.uniform(-1.0, 1.0, (count, N_))


def kkt_least_norm(J: np.ndarray, W: np.ndarray, xdot: np.ndarray) -> np.ndarray:
    """argmin ½ q̇ᵀWq̇ subject to J q̇ = ẋ, from its KKT system: what J# ẋ must equal."""
    n, m = J.shape[1], J.shape[0]
    K = np.block([[W, J.T], [J, np.zeros((m, m))]])
    return np.linalg.solve(K, np.concatenate([np.zeros(n), xdot]))[:n]


@pytest.mark.parametrize("name", ["identity", "inertia", "scaled"])
def test_generalized_inverse_gives_the_weighted_least_norm_solution(name):
    weight = weight_by_name(name)
    Q, DQ = states(30, 10)
    for q in Q:
        H, J = MODEL.H(q), MODEL.J(q)
        W = weight.matrix(H)
        xdot = np.array([0.3, -0.7])
        got = projection(weight, H, J).Jpinv @ xdot
        expected = kkt_least_norm(J, W, xdot)
        tol = 1e3 * EPS * np.linalg.cond(np.block([[W, J.T], [J, np.zeros((2, 2))]])) * np.abs(expected).max()
        assert np.abs(got - expected).max() <= tol, (name, q)


def test_selection_weight_solution_moves_only_the_arm_at_least_arm_kinetic_energy():
    for q in states(20, 11)[0]:
        H, J = MODEL.H(q), MODEL.J(q)
        xdot = np.array([-0.2, 0.5])
        got = projection(SelectionWeight(), H, J).Jpinv @ xdot
        assert np.all(got[:NV] == 0)
        expected = kkt_least_norm(J[:, NV:], H[NV:, NV:], xdot)
        assert np.abs(got[NV:] - expected).max() <= 1e-9 * np.abs(expected).max()


def test_identity_weight_is_the_moore_penrose_inverse():
    for q in states(20, 12)[0]:
        J = MODEL.J(q)
        got = generalized_inverse(J, np.eye(N_))
        assert np.abs(got - np.linalg.pinv(J)).max() <= 100 * EPS * np.linalg.cond(J) ** 2


@pytest.mark.parametrize("name", list(WEIGHTS))
def test_Ndot_matches_central_differences_of_N_along_the_motion(name):
    weight = weight_by_name(name)
    h = 1e-5
    Q, DQ = states(15, 13)
    for q, dq in zip(Q, DQ):
        p = project(MODEL, weight, q, dq)
        fd = (project(MODEL, weight, q + h * dq, dq).N - project(MODEL, weight, q - h * dq, dq).N) / (2 * h)
        # O(h²) truncation plus rounding of N (ε κ(H) ‖N‖) amplified by 1/h.
        tol = 1e-6 * max(1.0, np.abs(p.Ndot).max()) + 10 * EPS * np.linalg.cond(MODEL.H(q)) / h
        assert np.abs(p.Ndot - fd).max() <= tol, (name, q, dq)


def test_explicit_Ndot_agrees_with_the_weight_path():
    weight = InertiaWeight()
    q, dq = (a[0] for a in states(1, 14))
    H, Hd, J, Jd = MODEL.H(q), MODEL.Hdot(q, dq), MODEL.J(q), MODEL.Jdot(q, dq)
    p = projection(weight, H, J, Jd, Hd)
    Ndot = null_space_projector_dot(J, Jd, p.Jpinv, weight.inverse(H), weight.inverse_dot(H, Hd))
    assert np.abs(Ndot - p.Ndot).max() <= 1e-9 * np.abs(p.Ndot).max()
    assert np.abs(null_space_projector(J, p.Jpinv) - p.N).max() == 0


def test_stack_of_states_gives_the_same_as_one_state_at_a_time():
    Q, DQ = states(8, 15)
    H = np.array([MODEL.H(q) for q in Q])
    Hd = np.array([MODEL.Hdot(q, d) for q, d in zip(Q, DQ)])
    J = np.array([MODEL.J(q) for q in Q])
    Jd = np.array([MODEL.Jdot(q, d) for q, d in zip(Q, DQ)])
    batch = projection(InertiaWeight(), H, J, Jd, Hd)
    for i in range(len(Q)):
        one = projection(InertiaWeight(), H[i], J[i], Jd[i], Hd[i])
        assert np.allclose(batch.Ndot[i], one.Ndot, rtol=1e-12, atol=1e-12 * np.abs(one.Ndot).max())
        assert batch.condition_number[i] == pytest.approx(one.condition_number, rel=1e-12)


def stretched(model) -> np.ndarray:
    q = np.zeros(model.n)
    q[2] = 0.4
    return q  # every arm angle 0: J_t has rank 1


def test_stretched_arm_under_selection_weight_raises_with_the_condition_number():
    with pytest.raises(SingularityError, match="condition number") as info:
        project(MODEL, "selection", stretched(MODEL), np.zeros(N_))
    assert info.value.condition_number > MAX_CONDITION
    # The inertia weight uses the platform too, so J W⁻¹ Jᵀ stays well conditioned there.
    assert project(MODEL, "inertia", stretched(MODEL), np.zeros(N_)).condition_number < 1e6


def test_damping_is_applied_reported_and_matches_the_push_through_form():
    q = stretched(MODEL)
    q[4] = 1e-7  # almost stretched
    lam = 0.05
    p = project(MODEL, "selection", q, np.zeros(N_), damping=lam)
    assert p.damping == lam
    H, J = MODEL.H(q), MODEL.J(q)
    Jt, Ht = J[:, NV:], H[NV:, NV:]
    # (J_tᵀJ_t + λ²H_t)⁻¹J_tᵀ = H_t⁻¹J_tᵀ(J_tH_t⁻¹J_tᵀ + λ²I)⁻¹: an independent formula.
    expected = np.linalg.solve(Jt.T @ Jt + lam**2 * Ht, Jt.T)
    assert np.abs(p.Jpinv[NV:] - expected).max() <= 1e-8 * np.abs(expected).max()
    measured = np.linalg.norm(np.eye(M_) - J @ p.Jpinv, 2)
    assert p.task_error == pytest.approx(measured, rel=1e-6)
    assert 0 < p.task_error < 1


def test_undamped_inverse_reports_zero_task_error_and_J_Jpinv_is_identity():
    q = states(1, 16)[0][0]
    p = project(MODEL, "inertia", q, np.zeros(N_))
    assert p.damping == 0.0 and p.task_error == 0.0
    assert np.abs(MODEL.J(q) @ p.Jpinv - np.eye(M_)).max() <= 100 * EPS * p.condition_number


@pytest.mark.parametrize("damping", [-0.1, float("nan"), float("inf"), "0.1"])
def test_bad_damping_is_a_gain_error(damping):
    with pytest.raises(GainError, match="damping"):
        project(MODEL, "identity", np.zeros(N_), np.zeros(N_), damping=damping)


def test_shape_mismatches_are_named():
    with pytest.raises(StateError, match="columns"):
        generalized_inverse(np.ones((2, 5)), np.eye(7))
    with pytest.raises(StateError, match="m <= n"):
        generalized_inverse(np.ones((3, 2)), np.eye(2))
    with pytest.raises(StateError, match="Hdot"):
        projection(InertiaWeight(), MODEL.H(np.zeros(N_)), MODEL.J(np.zeros(N_)), MODEL.Jdot(np.zeros(N_), np.zeros(N_)))


def test_one_link_arm_cannot_use_the_selection_weight():
    spec = robot_from_dict(
        {"name": "one", "platform": {"mass": 10.0, "inertia": 1.0, "mount": [0.0, 0.0]},
         "arm": [{"length": 0.5, "mass": 1.0, "com": 0.25, "inertia": 0.02}]}
    )
    model = load_model(spec, backend="numpy")
    q = np.array([0.0, 0.0, 0.1, 0.7])
    with pytest.raises(SingularityError):
        project(model, "selection", q, np.zeros(4))
    p = project(model, "identity", q, np.zeros(4))
    assert np.abs(model.J(q) @ p.Jpinv - np.eye(2)).max() < 1e-14


def test_user_matrix_weight_projects_like_the_kkt_solution():
    rng = np.random.default_rng(17)
    A = rng.normal(size=(N_, N_))
    W = A @ A.T + N_ * np.eye(N_)
    q = states(1, 18)[0][0]
    p = project(MODEL, MatrixWeight(W), q, np.zeros(N_))
    xdot = np.array([1.0, 2.0])
    assert np.abs(p.Jpinv @ xdot - kkt_least_norm(MODEL.J(q), W, xdot)).max() < 1e-10
    assert isinstance(IdentityWeight(), type(weight_by_name("identity")))
