"""Weights of Eq. 5: each against an independent construction, their rates against finite
differences, the scaled-weight bound against eigenvalues on both sides, and bad input."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from numeric import load_model
from numeric.weights import (
    DEFAULT_SCALED_K,
    WEIGHTS,
    IdentityWeight,
    InertiaWeight,
    MatrixWeight,
    ScaledWeight,
    SelectionWeight,
    scaled_weight_bound,
    weight_by_name,
)
from symbolic import WeightError

EPS = np.finfo(float).eps
MODEL = load_model("paper")
NV = MODEL.nv


def states(count: int, seed: int) -> tuple[np.ndarray, np.ndarray]:
    rng = np.random.default_rng(seed)
    q = rng.uniform(-np.pi, np.pi, (count, MODEL.n))
    dq = rng.uniform(-1.0, 1.0, (count, MODEL.n))
    return q, dq


def stack(f, Q, *more):
    return np.array([f(*args) for args in zip(Q, *more)])


def rel_err(a: np.ndarray, b: np.ndarray) -> float:
    return float(np.max(np.abs(a - b)) / max(np.max(np.abs(b)), 1e-300))


def test_every_weight_inverse_matches_an_explicit_inverse_of_its_matrix():
    Q, _ = states(50, 1)
    H = stack(MODEL.H, Q)
    kappa = np.linalg.cond(H).max()
    oracles = {
        "identity": lambda: np.broadcast_to(np.eye(MODEL.n), H.shape),
        "inertia": lambda: np.linalg.inv(H),
        "scaled": lambda: np.linalg.inv(np.block([[H[:, :NV, :NV], H[:, :NV, NV:]], [H[:, NV:, :NV], DEFAULT_SCALED_K * H[:, NV:, NV:]]])),
    }
    for name, oracle in oracles.items():
        got = weight_by_name(name).inverse(H)
        # Two backward-stable inverses of the same matrix agree to ~ε κ.
        assert rel_err(got, oracle()) <= 100 * EPS * kappa, name


def test_selection_weight_inverse_is_the_arm_block_inverse_embedded_by_I_t():
    Q, _ = states(20, 2)
    H = stack(MODEL.H, Q)
    got = SelectionWeight().inverse(H)
    I_t = np.vstack([np.zeros((NV, MODEL.nt)), np.eye(MODEL.nt)])
    expected = I_t @ np.linalg.inv(H[:, NV:, NV:]) @ I_t.T
    assert rel_err(got, expected) <= 100 * EPS * np.linalg.cond(H[:, NV:, NV:]).max()
    assert np.all(got[:, :NV, :] == 0) and np.all(got[:, :, :NV] == 0)


def test_selection_weight_has_no_matrix_and_says_so():
    H = MODEL.H(np.zeros(MODEL.n) + 0.3)
    with pytest.raises(WeightError, match="no W"):
        SelectionWeight().matrix(H)
    with pytest.raises(WeightError, match="no W"):
        SelectionWeight().matrix_dot(H, H)
    # Its stand-in on the range is the pseudo-inverse of W⁻¹.
    W_inv = SelectionWeight().inverse(H)
    assert rel_err(SelectionWeight().pseudo_matrix(H), np.linalg.pinv(W_inv)) < 1e-8


def test_scaled_weight_is_symmetric_with_H_tv_in_the_lower_left_block():
    H = MODEL.H(np.linspace(-1, 1, MODEL.n))
    W = ScaledWeight(3.0).matrix(H)
    assert np.array_equal(W, W.T)
    assert np.array_equal(W[NV:, :NV], H[NV:, :NV])
    assert np.array_equal(W[NV:, NV:], 3.0 * H[NV:, NV:])


@pytest.mark.parametrize("name", list(WEIGHTS))
def test_inverse_rate_matches_central_differences_along_a_trajectory(name):
    weight = weight_by_name(name)
    Q, DQ = states(10, 3)
    h = 1e-5
    for q, dq in zip(Q, DQ):
        H, Hd = MODEL.H(q), MODEL.Hdot(q, dq)
        fd = (weight.inverse(MODEL.H(q + h * dq)) - weight.inverse(MODEL.H(q - h * dq))) / (2 * h)
        got = weight.inverse_dot(H, Hd)
        scale = max(np.abs(fd).max(), np.abs(weight.inverse(H)).max() * np.abs(dq).max())
        # Central differences err by O(h²) of the third derivative, and by ε κ/h of rounding.
        tol = 1e-6 * scale + 10 * EPS * np.linalg.cond(H) / h * np.abs(weight.inverse(H)).max()
        assert np.abs(got - fd).max() <= tol, (name, q, dq)


def test_matrix_rate_is_Hdot_for_inertia_and_scaled_and_zero_for_identity():
    q, dq = states(1, 4)
    H, Hd = MODEL.H(q[0]), MODEL.Hdot(q[0], dq[0])
    assert np.array_equal(InertiaWeight().matrix_dot(H, Hd), Hd)
    S = ScaledWeight(7.0).matrix_dot(H, Hd)
    assert np.array_equal(S[NV:, NV:], 7.0 * Hd[NV:, NV:]) and np.array_equal(S[:NV, :], Hd[:NV, :])
    assert not IdentityWeight().matrix_dot(H, Hd).any()


def test_scaled_bound_separates_definite_from_indefinite_on_both_sides():
    Q, _ = states(200, 5)
    H = stack(MODEL.H, Q)
    bound = scaled_weight_bound(H)
    assert np.all((bound > 0) & (bound < 1)), "H ≻ 0 puts the bound in (0, 1)"
    for factor, sign in ((1 + 1e-6, 1), (1 - 1e-6, -1)):
        W = H.copy()
        W[:, NV:, NV:] *= (factor * bound)[:, None, None]
        lam_min = np.linalg.eigvalsh(W)[:, 0]
        assert np.all(np.sign(lam_min) == sign), factor


def test_scaled_weight_below_its_bound_raises_naming_k_and_the_bound():
    H = MODEL.H(np.linspace(-1, 1, MODEL.n))
    bound = scaled_weight_bound(H)
    with pytest.raises(WeightError, match=r"k=.*bound"):
        ScaledWeight(0.5 * bound).solve(H, np.eye(MODEL.n))
    ScaledWeight(1.01 * bound).solve(H, np.eye(MODEL.n))  # just above: fine


@pytest.mark.parametrize("k", [0.0, -1.0, float("nan"), float("inf"), "10", True])
def test_scaled_weight_rejects_a_k_that_is_not_a_positive_number(k):
    with pytest.raises(WeightError, match="k must be"):
        ScaledWeight(k)


def test_weight_by_name_rejects_unknown_names_and_parameters():
    with pytest.raises(WeightError, match="known weights: identity, inertia, selection, scaled"):
        weight_by_name("kinetic")
    with pytest.raises(WeightError, match="takes no parameters"):
        weight_by_name("inertia", k=2)
    assert weight_by_name("scaled", k=4).k == 4.0


def test_matrix_weight_accepts_spd_and_rejects_every_broken_rule():
    rng = np.random.default_rng(6)
    A = rng.normal(size=(MODEL.n, MODEL.n))
    W = A @ A.T + np.eye(MODEL.n)
    H = MODEL.H(np.zeros(MODEL.n))
    mw = MatrixWeight(W)
    assert rel_err(mw.inverse(H), np.linalg.inv(W)) < 1e-12
    assert not mw.rate(H, H).any()
    bad_sym = W.copy()
    bad_sym[0, 1] += 1.0
    with pytest.raises(WeightError, match=r"symmetric: entry \[0, 1\]|symmetric: entry \[1, 0\]"):
        MatrixWeight(bad_sym)
    with pytest.raises(WeightError, match="positive definite"):
        MatrixWeight(W - 2 * np.linalg.eigvalsh(W)[-1] * np.eye(MODEL.n))
    nan = W.copy()
    nan[2, 2] = np.nan
    with pytest.raises(WeightError, match=r"\[2, 2\] is nan"):
        MatrixWeight(nan)
    with pytest.raises(WeightError, match="square"):
        MatrixWeight(np.ones((3, 4)))
    with pytest.raises(WeightError, match="exactly one"):
        MatrixWeight()
    with pytest.raises(WeightError, match="7 joints"):
        MatrixWeight(np.eye(5)).inverse(H)


def test_matrix_weight_given_as_a_semidefinite_inverse_has_no_matrix():
    H = MODEL.H(np.zeros(MODEL.n))
    W_inv = SelectionWeight().inverse(H)
    mw = MatrixWeight(W_inv=W_inv)
    assert not mw.invertible
    assert np.array_equal(mw.inverse(H), (W_inv + W_inv.T) / 2)
    with pytest.raises(WeightError, match="singular"):
        mw.matrix(H)
    with pytest.raises(WeightError, match="semidefinite"):
        MatrixWeight(W_inv=-np.eye(MODEL.n))


@settings(max_examples=30, deadline=None)
@given(st.integers(1, 8), st.integers(0, 2**32 - 1))
def test_scaled_bound_is_below_one_for_any_positive_definite_inertia(nt, seed):
    # Any SPD H: the bound is λ_max of a matrix similar to I − S, S ≻ 0 the Schur complement.
    rng = np.random.default_rng(seed)
    n = NV + nt
    A = rng.normal(size=(n, n)) * rng.uniform(0.01, 100, n)
    H = A @ A.T + 1e-3 * np.eye(n)
    bound = scaled_weight_bound(H)
    assert 0 <= bound < 1
    Ht_inv = np.linalg.inv(H[NV:, NV:])
    direct = np.max(np.linalg.eigvals(Ht_inv @ H[NV:, :NV] @ np.linalg.inv(H[:NV, :NV]) @ H[:NV, NV:]).real)
    assert abs(bound - direct) <= 1e-8 * max(1.0, np.linalg.cond(H))
