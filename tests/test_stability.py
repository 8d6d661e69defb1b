"""Lyapunov bounds of Eq. 17 against independent computations: the eigenvalues of the
non-symmetric W⁻¹Ẇ, SciPy's generalized eigensolver on a non-orthonormal null basis, Cholesky
on both sides of each bound, dense speed sampling against the vertex supremum, the ε → 0 limit
of invertible weights for the selection weight, and bad input."""

from __future__ import annotations

import numpy as np
import pytest
import scipy.linalg
from hypothesis import HealthCheck, given, settings

from numeric import load_model
from numeric.projectors import project
from numeric.stability import (
    bounds_at,
    configurations,
    kn_bound_full,
    kn_bound_null,
    kn_bounds,
    kn_decay_rate,
    lyapunov_metric,
    lyapunov_value,
    null_basis,
)
from numeric.weights import MatrixWeight, SelectionWeight, weight_by_name
from strategies import robot_dicts
from symbolic import GainError, SingularityError, StateError, WeightError, load_robot, robot_from_dict

EPS = np.finfo(float).eps
MODEL = load_model("paper")
N_, M_, NV = MODEL.n, MODEL.m, MODEL.nv
INVERTIBLE = ["identity", "inertia", "scaled"]
ALL = INVERTIBLE + ["selection"]


def states(count: int, seed: int) -> tuple[np.ndarray, np.ndarray]:
    rng = np.random.default_rng(seed)
    return rng.uniform(-np.pi, np.pi, (count, N_)), rng.uniform(-1.0, 1.0, (count, N_))


def metric_at(name: str, q: np.ndarray, dq: np.ndarray):
    return lyapunov_metric(name, MODEL.H(q), MODEL.Hdot(q, dq), MODEL.J(q), NV)


def eig_tol(M: np.ndarray, Mdot: np.ndarray) -> float:
    """Rounding of a generalized eigenvalue: ε κ(M) ‖M⁻¹Ṁ‖, with headroom."""
    return 1e3 * EPS * np.linalg.cond(M) * max(1.0, np.abs(np.linalg.solve(M, Mdot)).max())


@pytest.mark.parametrize("name", ["inertia", "scaled"])
def test_full_bound_is_half_the_largest_eigenvalue_of_the_nonsymmetric_W_inv_Wdot(name):
    for q, dq in zip(*states(40, 1)):
        m = metric_at(name, q, dq)
        lam = np.linalg.eigvals(np.linalg.solve(m.M, m.Mdot))  # general (non-symmetric) eigensolver
        tol = eig_tol(m.M, m.Mdot)
        assert np.abs(lam.imag).max() <= tol, "W⁻¹Ẇ must have real eigenvalues (it is similar to a symmetric matrix)"
        assert abs(kn_bound_full(m.M, m.Mdot) - 0.5 * lam.real.max()) <= tol, (q, dq)


def test_the_symmetric_part_of_W_inv_Wdot_is_not_the_bound():
    # Reading the paper's λ_max(W⁻¹Ẇ) as the eigenvalue of its symmetric part gives another
    # number; the module's docstring says so, this shows it at the paper robot's states.
    gaps = []
    for q, dq in zip(*states(20, 2)):
        m = metric_at("inertia", q, dq)
        A = np.linalg.solve(m.M, m.Mdot)
        gaps.append(abs(0.5 * np.linalg.eigvalsh(0.5 * (A + A.T))[-1] - kn_bound_full(m.M, m.Mdot)))
    assert max(gaps) > 1e3 * eig_tol(m.M, m.Mdot)


@pytest.mark.parametrize("name", ["inertia", "scaled", "selection"])
def test_kn_I_passes_the_definiteness_test_just_above_the_bound_and_fails_just_below(name):
    for q, dq in zip(*states(30, 3)):
        m = metric_at(name, q, dq)
        tol = eig_tol(m.M, m.Mdot)
        for bound, B in ((kn_bound_full(m.M, m.Mdot), np.eye(len(m.M))), (kn_bound_null(m.M, m.Mdot, m.J), scipy.linalg.null_space(m.J))):
            delta = 1e3 * tol + 1e-6 * abs(bound)
            for k, definite in ((bound + delta, True), (bound - delta, False)):
                S = B.T @ (k * m.M - 0.5 * m.Mdot) @ B
                assert (np.linalg.eigvalsh(S)[0] > 0) == definite, (name, q, dq, k, bound)


@pytest.mark.parametrize("name", ALL)
def test_null_bound_matches_scipys_generalized_eigensolver_on_an_unnormalised_null_basis(name):
    for q, dq in zip(*states(30, 4)):
        m = metric_at(name, q, dq)
        Z = scipy.linalg.null_space(m.J) @ np.random.default_rng(5).normal(size=(m.J.shape[1] - M_,) * 2)
        lam = scipy.linalg.eigh(Z.T @ m.Mdot @ Z, Z.T @ m.M @ Z, eigvals_only=True)
        assert abs(kn_bound_null(m.M, m.Mdot, m.J) - 0.5 * lam[-1]) <= 10 * eig_tol(m.M, m.Mdot) * np.linalg.cond(Z), (q, dq)


@pytest.mark.parametrize("name", ALL)
def test_null_bound_never_exceeds_the_full_bound(name):
    for q, dq in zip(*states(200, 6)):
        m = metric_at(name, q, dq)
        assert kn_bound_null(m.M, m.Mdot, m.J) <= kn_bound_full(m.M, m.Mdot) + eig_tol(m.M, m.Mdot)


@pytest.mark.parametrize("name", ALL)
def test_the_null_basis_spans_the_range_of_N_and_is_W_orthonormal(name):
    for q, dq in zip(*states(20, 7)):
        m = metric_at(name, q, dq)
        B = null_basis(m.J, m.M)
        N = project(MODEL, name, q, dq).N
        tol = 1e3 * EPS * np.linalg.cond(MODEL.H(q))
        assert np.abs(B.T @ m.M @ B - np.eye(B.shape[1])).max() <= tol
        # N leaves every basis vector alone (in the metric's joints), and rank N = n − m.
        assert np.abs(N[m.joints, m.joints] @ B - B).max() <= tol * np.abs(B).max()
        assert np.linalg.matrix_rank(N) == N_ - M_


def test_matrix_gain_decay_rate_is_kn_minus_the_bound_for_kn_times_identity():
    for q, dq in zip(*states(20, 8)):
        m = metric_at("inertia", q, dq)
        tol = eig_tol(m.M, m.Mdot)
        assert abs(kn_decay_rate(m.M, m.Mdot, 2.5 * np.eye(N_)) - (2.5 - kn_bound_full(m.M, m.Mdot))) <= tol
        assert abs(kn_decay_rate(m.M, m.Mdot, 2.5 * np.eye(N_), m.J) - (2.5 - kn_bound_null(m.M, m.Mdot, m.J))) <= tol


def test_matrix_gain_decay_rate_bounds_the_lyapunov_rate_of_every_null_space_error():
    rng = np.random.default_rng(9)
    A = rng.normal(size=(N_, N_))
    Kn = A @ A.T / N_ + 0.2 * np.eye(N_)
    for q, dq in zip(*states(20, 10)):
        H, Hd, J = MODEL.H(q), MODEL.Hdot(q, dq), MODEL.J(q)
        m = lyapunov_metric("inertia", H, Hd, J, NV)
        lam = kn_decay_rate(m.M, m.Mdot, Kn, J)
        N = project(MODEL, "inertia", q, dq).N
        for e in (N @ rng.normal(size=(N_, 200))).T:
            v, vdot = lyapunov_value("inertia", H, Hd, J, N, e, Kn, NV)
            assert vdot <= -2 * lam * v + 1e3 * EPS * np.linalg.cond(H) * abs(vdot), (q, dq)


def test_a_positive_definite_matrix_kn_can_fail_the_test_at_every_scale():
    # sym(W K_n) need not be definite for SPD W and K_n that do not commute: then no scale of
    # K_n passes, because the test's λ_min is positively homogeneous in K_n's scale plus −½Ẇ.
    rng = np.random.default_rng(18)
    A = rng.normal(size=(N_, N_))
    Kn = A @ A.T / N_ + 0.1 * np.eye(N_)
    assert np.linalg.eigvalsh(Kn)[0] > 0
    q = states(1, 19)[0][0]
    m = metric_at("inertia", q, np.zeros(N_))  # Ẇ = 0: only sym(W K_n) is left
    rates = [kn_decay_rate(m.M, m.Mdot, c * Kn, m.J) for c in (1.0, 10.0, 100.0)]
    assert rates[0] < 0
    assert np.allclose(rates, [rates[0], 10 * rates[0], 100 * rates[0]], rtol=1e-9)


def test_selection_bounds_are_the_limit_of_invertible_weights_with_an_infinitely_heavy_platform():
    # W_ε = diag(I/ε, H_t) is invertible and its J# tends to Eq. 21's as ε → 0: its bounds,
    # computed with the general formulas, must tend to what the selection weight reports.
    for q, dq in zip(*states(10, 11)):
        H, Hd, J = MODEL.H(q), MODEL.Hdot(q, dq), MODEL.J(q)
        sel = lyapunov_metric("selection", H, Hd, J, NV)
        want_full, want_null = kn_bound_full(sel.M, sel.Mdot), kn_bound_null(sel.M, sel.Mdot, sel.J)
        for eps in (1e-4, 1e-6):
            W = scipy.linalg.block_diag(np.eye(NV) / eps, H[NV:, NV:])
            Wd = scipy.linalg.block_diag(np.zeros((NV, NV)), Hd[NV:, NV:])
            # The full bound of W_ε is max(0, the arm's), exactly, for every ε.
            assert abs(kn_bound_full(W, Wd) - max(0.0, want_full)) <= 1e3 * EPS * max(1.0, abs(want_full))
            # The null bound converges at O(ε) (the platform directions' weight is 1/ε).
            err = abs(kn_bound_null(W, Wd, J) - want_null)
            assert err <= 1e3 * eps * max(1.0, abs(want_null)), (q, dq, eps, err)


def test_kn_bounds_speed_supremum_is_attained_and_dense_sampling_never_beats_it():
    rng = np.random.default_rng(12)
    Q = configurations(MODEL, 3, seed=13)
    for name in ["inertia", "selection"]:
        for q in Q:
            got = kn_bounds(MODEL, name, q[None, :])[name]
            assert got["speed_sup_exact"]
            for kind in ("full", "null"):
                at = got[f"argmax_{kind}"]
                assert np.abs(at["dq"]).max() <= 1.0
                reached = bounds_at(MODEL, name, np.array(at["q"]), np.array(at["dq"]))[kind]
                assert abs(reached - got[f"kn_bound_{kind}"]) <= 1e-12 * max(1.0, reached)
            dense = rng.uniform(-1.0, 1.0, (300, N_))
            for dq in dense:
                b = bounds_at(MODEL, name, q, dq)
                assert b["full"] <= got["kn_bound_full"] + 1e-12 and b["null"] <= got["kn_bound_null"] + 1e-12, (q, dq)


def test_kn_bounds_scale_linearly_with_the_speed_bound():
    one = kn_bounds(MODEL, ["inertia", "scaled", "selection"], 50, dq_max=1.0, seed=14)
    three = kn_bounds(MODEL, ["inertia", "scaled", "selection"], 50, dq_max=3.0, seed=14)
    for name in one:
        for key in ("kn_bound_full", "kn_bound_null"):
            assert abs(three[name][key] - 3 * one[name][key]) <= 1e-12 * three[name][key]


def test_kn_bounds_for_the_four_weights_of_the_paper_robot_are_finite_ordered_and_seeded():
    a = kn_bounds(MODEL, ALL, 200, seed=15)
    b = kn_bounds(MODEL, ALL, 200, seed=15)
    assert a == b
    assert a["identity"]["kn_bound_full"] == 0.0 and a["identity"]["kn_bound_null"] == 0.0
    for name in ALL:
        assert 0.0 <= a[name]["kn_bound_null"] <= a[name]["kn_bound_full"] < np.inf


def test_kn_bounds_vertex_search_beyond_the_enumeration_limit_is_attained_and_says_so(monkeypatch):
    import numeric.speed_box as speed_box

    exact = kn_bounds(MODEL, "inertia", 20, seed=16)["inertia"]
    monkeypatch.setattr(speed_box, "MAX_VERTICES", 4)  # the paper robot's 16 pairs now exceed it
    searched = kn_bounds(MODEL, "inertia", 20, seed=16)["inertia"]
    assert exact["speed_sup_exact"] and not searched["speed_sup_exact"]
    for kind in ("full", "null"):
        # A lower estimate of the exhaustive supremum, attained at the vertex it reports.
        assert searched[f"kn_bound_{kind}"] <= exact[f"kn_bound_{kind}"] * (1 + 1e-12)
        at = searched[f"argmax_{kind}"]
        assert np.abs(np.abs(at["dq"]) - 1.0)[2:].max() == 0.0  # a vertex (x, y speeds do not act)
        reached = bounds_at(MODEL, "inertia", np.array(at["q"]), np.array(at["dq"]))[kind]
        assert abs(reached - searched[f"kn_bound_{kind}"]) <= 1e-12 * reached


def test_selection_weight_with_a_square_arm_jacobian_has_no_null_bound():
    d = load_robot("paper").to_dict()
    d.pop("assumptions", None)
    d["arm"] = d["arm"][:2]
    model = load_model(robot_from_dict(d), backend="c")
    got = kn_bounds(model, ["selection", "inertia"], 20)
    assert got["selection"]["kn_bound_null"] is None
    assert got["inertia"]["kn_bound_null"] is not None


def test_bad_input_raises_toolkit_errors_naming_the_value():
    q, dq = states(1, 17)
    H, Hd, J = MODEL.H(q[0]), MODEL.Hdot(q[0], dq[0]), MODEL.J(q[0])
    N = project(MODEL, "inertia", q[0], dq[0]).N
    with pytest.raises(GainError, match="-1.5"):
        lyapunov_value("inertia", H, Hd, J, N, N @ dq[0], -1.5, NV)
    with pytest.raises(GainError, match="symmetric"):
        lyapunov_value("inertia", H, Hd, J, N, N @ dq[0], np.triu(np.ones((N_, N_))), NV)
    with pytest.raises(StateError, match="block-diagonal"):
        lyapunov_value("selection", H, Hd, J, N, N @ dq[0], np.ones((N_, N_)) + N_ * np.eye(N_), NV)
    with pytest.raises(WeightError, match="no W"):
        lyapunov_metric(MatrixWeight(W_inv=scipy.linalg.block_diag(np.zeros((NV, NV)), np.eye(N_ - NV))), H, Hd, J, NV)
    with pytest.raises(WeightError, match="unknown weight"):
        kn_bounds(MODEL, "heavy", 5)
    with pytest.raises(StateError, match="dq_max"):
        kn_bounds(MODEL, "inertia", 5, dq_max=0.0)
    with pytest.raises(StateError, match="states"):
        kn_bounds(MODEL, "inertia", np.zeros((4, N_ - 1)))
    with pytest.raises(StateError, match="states"):
        kn_bounds(MODEL, "inertia", 0)
    with pytest.raises(WeightError, match="k=0.01"):
        kn_bounds(MODEL, weight_by_name("scaled", k=0.01), 50)


def test_a_singular_configuration_raises_a_singularity_error_with_its_condition_number():
    q = np.zeros(N_)  # arm stretched straight: J's two rows are dependent in the arm block
    H, Hd, J = MODEL.H(q), MODEL.Hdot(q, np.ones(N_)), MODEL.J(q)
    with pytest.raises(SingularityError) as info:
        m = lyapunov_metric(SelectionWeight(), H, Hd, J, NV)
        kn_bound_null(m.M, m.Mdot, m.J)
    assert info.value.condition_number > 1e7


@settings(max_examples=4, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(robot_dicts(min_links=1, max_links=3))
def test_kn_bounds_on_random_robot_files_are_ordered_and_attained(d):
    model = load_model(robot_from_dict(d, source="<hypothesis>"), backend="c")
    for name in ALL:
        try:
            got = kn_bounds(model, name, 20, seed=20)[name]
        except SingularityError:
            # Only the selection weight may fail everywhere: with one arm link J_t has rank 1 < m.
            assert name == "selection" and model.nt < model.m
            continue
        assert got["speed_sup_exact"]
        full, null = got["kn_bound_full"], got["kn_bound_null"]
        if null is None:
            assert name == "selection" and model.nt == model.m
        else:
            assert 0.0 <= null <= full * (1 + 1e-9) + 1e-12, (name, full, null)
        at = got["argmax_full"]
        reached = bounds_at(model, name, np.array(at["q"]), np.array(at["dq"]))["full"]
        assert abs(reached - full) <= 1e-9 * max(1.0, full), (name, d)
