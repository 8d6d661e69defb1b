"""The ODE of ideal combined control against the analysis it validates: the Lyapunov rate of
Eq. 17 against finite differences of v along the integration, v monotone above the trajectory's
bound and rising where the bound is not met, the task error against the linear Eq. 14, the
force response of Eq. 19 against the nonlinear run, and the selection weight's cascade."""

from __future__ import annotations

import numpy as np
import pytest
import scipy.linalg

from numeric import load_model
from numeric.closed_loop import ClosedLoop, Reference, end_effector_force, simulate
from numeric.linear_analysis import force_response, task_error_system
from numeric.stability import bounds_along, lyapunov_metric, null_basis
from symbolic import GainError, StateError

EPS = np.finfo(float).eps
MODEL = load_model("paper")
N_, M_, NV = MODEL.n, MODEL.m, MODEL.nv
KP, KD = 1000.0, 160.0
Q0 = np.array([0.0, 0.0, 0.3, 0.8, -1.1, 0.9, 0.6])
DQ0 = np.array([0.2, -0.1, 0.5, 1.0, -1.0, 1.0, -1.0])
INVERTIBLE = ["identity", "inertia", "scaled"]


def fd_rate(v: np.ndarray, t: np.ndarray) -> np.ndarray:
    """Fourth-order central differences of v on a uniform grid (interior points)."""
    h = t[1] - t[0]
    return (v[:-4] - 8 * v[1:-3] + 8 * v[3:-1] - v[4:]) / (12 * h)


@pytest.mark.parametrize("name", INVERTIBLE + ["selection"])
def test_lyapunov_rate_of_eq17_matches_finite_differences_of_v_along_the_integration(name):
    t = np.linspace(0.0, 0.4, 1601)  # h = 0.25 ms: the task error's fast pole (-153/s) is resolved
    # Selection weight: start with no platform null error, so the cascade's coupling is 0.
    phi = np.concatenate([DQ0[:NV], np.zeros(N_ - NV)]) if name == "selection" else None
    ref = Reference.hold(MODEL.x(Q0), N_, phi_dot=phi)
    tr = simulate(MODEL, name, Q0, DQ0, t, KP, KD, 0.7, reference=ref)
    fd = fd_rate(tr.v, t)
    # Truncation O(h⁴ v⁽⁵⁾) plus the integrator's error (rtol 1e-10) amplified by 1/h.
    h = t[1] - t[0]
    scale = max(np.abs(tr.v_dot).max(), 1e-300)
    tol = 1e-6 * scale + 1e-10 * np.abs(tr.v).max() / h
    assert np.abs(fd - tr.v_dot[2:-2]).max() <= tol, name


@pytest.mark.parametrize("name", INVERTIBLE + ["selection"])
def test_v_never_increases_when_kn_exceeds_the_trajectorys_bound(name):
    t = np.linspace(0.0, 1.0, 501)
    phi = np.concatenate([DQ0[:NV], np.zeros(N_ - NV)]) if name == "selection" else None
    ref = Reference.hold(MODEL.x(Q0), N_, phi_dot=phi)
    kn = 3.0
    tr = simulate(MODEL, name, Q0, DQ0, t, KP, KD, kn, reference=ref)
    sup = bounds_along(MODEL, name, tr.q, tr.dq)["sup_null"]
    assert kn > sup, f"precondition: kn = {kn} must exceed the trajectory's bound {sup}"
    assert np.all(tr.v_dot <= 0)
    # v is sampled from the integration: allow the integrator's relative error only.
    assert np.all(np.diff(tr.v) <= 1e-9 * tr.v[0]), name


@pytest.mark.parametrize("name", ["inertia", "scaled", "selection"])
def test_v_rises_where_kn_is_below_the_bound_along_the_most_unstable_direction(name):
    # At (q0, q̇0) the null bound is ½ λ_max(BᵀẆB); put ė_n(0) along its eigenvector (through
    # φ̇, since ė_n = N(φ̇ − q̇)) and pick k_n between 0 and the bound: v̇(0) > 0.
    H, Hd, J = MODEL.H(Q0), MODEL.Hdot(Q0, DQ0), MODEL.J(Q0)
    metric = lyapunov_metric(name, H, Hd, J, NV)
    B = null_basis(metric.J, metric.M)
    lam, vec = np.linalg.eigh(B.T @ metric.Mdot @ B)
    bound = 0.5 * lam[-1]
    assert bound > 0.1
    u = np.zeros(N_)
    u[metric.joints] = 0.5 * B @ vec[:, -1]
    phi = DQ0 + u  # N u = u: u lies in null(J) (in null(J_t) on the arm for the selection weight)
    kn = 0.5 * bound
    t = np.linspace(0.0, 0.02, 41)
    tr = simulate(MODEL, name, Q0, DQ0, t, KP, KD, kn, reference=Reference.hold(MODEL.x(Q0), N_, phi_dot=phi))
    assert tr.v_dot[0] > 0
    assert np.isclose(tr.v_dot[0], 2 * (bound - kn) * tr.v[0], rtol=1e-6)  # v̇ = −(k_n − bound)|z|²
    assert tr.v[1] > tr.v[0]


def test_below_the_bound_v_rises_somewhere_on_an_ordinary_trajectory():
    t = np.linspace(0.0, 1.0, 501)
    tr = simulate(MODEL, "inertia", Q0, DQ0, t, KP, KD, 0.0)
    sup = bounds_along(MODEL, "inertia", tr.q, tr.dq)["sup_null"]
    assert sup > 0
    rising = tr.v_dot > 0
    assert rising.any()
    assert np.any(np.diff(tr.v)[rising[:-1] & rising[1:]] > 0)


def test_matrix_kn_with_positive_decay_rate_makes_v_decay_at_least_that_fast():
    from numeric.stability import kn_decay_rate

    Kn = np.diag(np.linspace(2.0, 2.6, N_))  # a diagonal gain, not a multiple of I
    t = np.linspace(0.0, 0.5, 251)
    tr = simulate(MODEL, "inertia", Q0, DQ0, t, KP, KD, Kn)
    for q, dq, v, vd in zip(tr.q, tr.dq, tr.v, tr.v_dot):
        m = lyapunov_metric("inertia", MODEL.H(q), MODEL.Hdot(q, dq), MODEL.J(q), NV)
        lam = kn_decay_rate(m.M, m.Mdot, Kn, m.J)
        assert lam > 0, "precondition: the definiteness test passes along the run"
        # v̇ ≤ −2λ v, λ = λ_min of the restricted symmetric part of W K_n − ½Ẇ.
        assert vd <= -2 * lam * v * (1 - 1e-9)
    assert np.all(np.diff(tr.v) <= 1e-9 * tr.v[0])


@pytest.mark.parametrize("name", ["inertia", "selection"])
def test_task_error_follows_the_linear_eq14_whatever_the_null_space_does(name):
    t = np.linspace(0.0, 0.5, 101)
    ref = Reference.circle(MODEL.x(Q0) + np.array([-0.05, 0.0]), 0.05, 2.0, N_)
    tr = simulate(MODEL, name, Q0, DQ0, t, KP, KD, 0.5, reference=ref)
    sys = task_error_system(KP, KD, M_)
    x0 = np.concatenate([tr.e[0], ref.r_dot(0.0) - MODEL.J(Q0) @ DQ0])
    want = np.array([np.asarray(sys.C) @ scipy.linalg.expm(np.asarray(sys.A) * ti) @ x0 for ti in t])
    assert np.abs(tr.e - want).max() <= 1e-7 * np.abs(x0).max()


def test_end_effector_force_response_of_eq19_is_the_small_force_limit_of_the_nonlinear_run():
    t = np.linspace(0.0, 1.0, 101)
    mismatch = []
    for scale in (1e-2, 5e-3):
        F0 = scale * np.array([1.0, -0.5])
        tr = simulate(MODEL, "inertia", Q0, np.zeros(N_), t, KP, KD, 5.0, tau_ext=end_effector_force(MODEL, F0))
        pred = force_response(MODEL, Q0, F0, KP, KD, t)
        rel = np.abs(tr.e - pred).max() / np.abs(pred).max()
        drift = np.abs(tr.q - Q0).max()
        # Eq. 19 freezes J_t, H_t at q0: the mismatch is first order in how far q moved.
        assert rel <= 2 * drift, (scale, rel, drift)
        mismatch.append(rel)
    assert 1.6 < mismatch[0] / mismatch[1] < 2.4  # halving the force halves the mismatch


def test_selection_weight_platform_null_error_decays_exactly_at_rate_kn():
    t = np.linspace(0.0, 0.5, 51)
    k = 2.0
    tr = simulate(MODEL, "selection", Q0, DQ0, t, KP, KD, k)
    want = np.exp(-k * t)[:, None] * tr.en_dot[0, :NV]
    assert np.abs(tr.en_dot[:, :NV] - want).max() <= 1e-8 * np.abs(tr.en_dot[0, :NV]).max()


def test_the_plant_reproduces_eq11_the_arm_acceleration_is_the_command_minus_Ht_inv_tau_ext():
    F0 = np.array([3.0, -2.0])
    tau = end_effector_force(MODEL, F0)
    loop = ClosedLoop(MODEL, "inertia", KP, KD, 1.0, Reference.hold(MODEL.x(Q0), N_), tau)
    d = loop.evaluate(0.0, Q0, DQ0)
    Ht = MODEL.H(Q0)[NV:, NV:]
    want = d["qc_ddot"][NV:] - np.linalg.solve(Ht, tau(0.0, Q0, DQ0))
    assert np.abs(d["ddq"][NV:] - want).max() <= 1e3 * EPS * np.linalg.cond(MODEL.H(Q0)) * np.abs(want).max()
    assert np.array_equal(d["ddq"][:NV], d["qc_ddot"][:NV])


def test_bad_input_raises_toolkit_errors():
    t = np.linspace(0.0, 0.1, 5)
    with pytest.raises(GainError, match="kn = -1"):
        simulate(MODEL, "inertia", Q0, DQ0, t, KP, KD, -1.0)
    with pytest.raises(GainError, match="kp"):
        simulate(MODEL, "inertia", Q0, DQ0, t, -KP, KD, 1.0)
    with pytest.raises(StateError, match="q0"):
        simulate(MODEL, "inertia", Q0[:3], DQ0, t, KP, KD, 1.0)
    with pytest.raises(StateError, match="t must"):
        simulate(MODEL, "inertia", Q0, DQ0, t[::-1], KP, KD, 1.0)
    with pytest.raises(StateError, match="phi_dot"):
        Reference.hold(MODEL.x(Q0), N_, phi_dot=np.zeros(3))
    with pytest.raises(StateError, match="F0"):
        end_effector_force(MODEL, [1.0, 2.0, 3.0])
