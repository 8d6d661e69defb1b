"""The controllers against what the paper says they do, with Pinocchio as the plant.

The closed loops are integrated as ODEs (RK4 at 1 kHz) with the controller evaluated at every
stage, so they are the continuous-time laws the paper analyses; the plant's dynamics come from
Pinocchio's ABA / CRBA / RNEA on a model built from the same robot file, not from the
generated model the controllers use. The oracles are the paper's closed forms: Eq. 14's linear
error dynamics (solved by a matrix exponential), ė = −K_p e for velocity control, Eq. 16's
null-space error dynamics (checked by finite differences along the trajectory).
"""

from __future__ import annotations

import math

import numpy as np
import pinocchio as pin
import pytest
import scipy.linalg

from numeric import load_model
from numeric.control_laws import Gains, Reference, control_acceleration, null_space_law, task_law, velocity_law
from numeric.controllers import (
    CombinedController,
    FixedArmController,
    TorqueController,
    VelocityController,
    controller_model,
    make_controller,
)
from numeric.oracles import pinocchio_model
from numeric.projectors import project
from numeric.velocity_loops import VelocityLoopGains, VelocityPID, sampled_spectral_radius
from symbolic.errors import GainError, ScenarioError, SingularityError, StateError, WeightError

MODEL = load_model("paper")
N, NV, M = MODEL.n, MODEL.nv, MODEL.m
EPS = float(np.finfo(float).eps)
WEIGHTS = ("identity", "inertia", "scaled", "selection")
# RK4 at h = 1 ms on loops whose fastest pole is ~30 rad/s: local error (λh)⁵/120 ≈ 2e-10 a step,
# so the error trajectory must match the closed form to well below 1e-6 of the initial error.
ODE_RTOL = 1e-6
H_STEP = 1e-3
# A general SPD pair (coupled axes) so that the test sees matrix gains act as matrices.
GAINS = Gains(kp=[[400.0, 60.0], [60.0, 300.0]], kd=[[40.0, 4.0], [4.0, 35.0]], kn=2.0)
Q0 = np.array([0.1, -0.2, 0.3, 0.4, 0.9, 0.7, 0.5])
DQ0 = np.array([0.05, -0.02, 0.04, 0.2, -0.3, 0.1, 0.25])


class PinocchioPlant:
    """The robot's true dynamics from Pinocchio: q̈ under torques, or the arm under a prescribed platform."""

    def __init__(self) -> None:
        self.model = pinocchio_model("paper")
        self.data = self.model.createData()

    def forward(self, q: np.ndarray, dq: np.ndarray, tau: np.ndarray) -> np.ndarray:
        return np.array(pin.aba(self.model, self.data, q, dq, tau))

    def arm(self, q: np.ndarray, dq: np.ndarray, tau_t: np.ndarray, ddq_v: np.ndarray) -> np.ndarray:
        """q̈ with the platform's acceleration prescribed and the arm driven by τ_t (Eq. 2, arm rows)."""
        Hu = pin.crba(self.model, self.data, q)
        H = np.triu(Hu) + np.triu(Hu, 1).T
        nle = np.array(pin.nonLinearEffects(self.model, self.data, q, dq))
        ddq_t = np.linalg.solve(H[NV:, NV:], tau_t - nle[NV:] - H[NV:, :NV] @ ddq_v)
        return np.concatenate([ddq_v, ddq_t])


PLANT = PinocchioPlant()


def rk4(f, y0: np.ndarray, t_end: float, h: float = H_STEP) -> tuple[np.ndarray, np.ndarray]:
    steps = int(round(t_end / h))
    ys = np.empty((steps + 1, y0.size))
    ys[0] = y = y0
    for k in range(steps):
        t = k * h
        k1 = f(t, y)
        k2 = f(t + h / 2, y + h / 2 * k1)
        k3 = f(t + h / 2, y + h / 2 * k2)
        k4 = f(t + h, y + h * k3)
        ys[k + 1] = y = y + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
    return np.arange(steps + 1) * h, ys


def eq14_response(e0: np.ndarray, de0: np.ndarray, gains: Gains, t: np.ndarray) -> np.ndarray:
    """e(t) of ë + K_d ė + K_p e = 0 (Eq. 14 without external force), by the matrix exponential."""
    Kp, Kd, _ = gains.matrices(M, N)
    A = np.block([[np.zeros((M, M)), np.eye(M)], [-Kp, -Kd]])
    h = float(t[1] - t[0])
    assert np.allclose(np.diff(t), h, rtol=1e-9, atol=0), "uniform samples expected"
    step = scipy.linalg.expm(A * h)  # e(t + h) = expm(A h) e(t): exact, one exponential
    y = np.concatenate([e0, de0])
    out = np.empty((t.size, M))
    for k in range(t.size):
        if k == 0 and t[0] != 0.0:
            y = scipy.linalg.expm(A * t[0]) @ y
        out[k] = y[:M]
        y = step @ y
    return out


def step_reference(q0: np.ndarray, offset=(0.05, -0.03)) -> Reference:
    return Reference(MODEL.x(q0) + np.array(offset), np.zeros(M), np.zeros(M))


def check_task_error_follows_eq14(t, q_traj, dq0, ref, gains) -> None:
    e = ref.r - np.array([MODEL.x(q) for q in q_traj])
    e0 = e[0]
    expected = eq14_response(e0, -MODEL.J(q_traj[0]) @ dq0, gains, t)
    worst = float(np.abs(e - expected).max())
    assert worst <= ODE_RTOL * np.linalg.norm(e0), f"task error departs from Eq. 14 by {worst:.3g} m"
    assert np.linalg.norm(e[-1]) < 0.05 * np.linalg.norm(e0), "the step was not tracked"


# ----------------------------------------------------------------------------- the laws
@pytest.mark.parametrize("weight", WEIGHTS)
def test_control_acceleration_realises_the_task_acceleration_exactly(weight: str) -> None:
    """J q̈_c = ẍ_c − J̇ q̇ at random states, references and null-space inputs (Eq. 4 with JJ# = I, JN = 0)."""
    rng = np.random.default_rng(4)
    Kp, Kd, Kn = GAINS.matrices(M, N)
    for _ in range(25):
        q = np.concatenate([rng.uniform(-2, 2, 3), rng.uniform(0.3, 1.3, 4) * rng.choice([-1, 1], 4)])
        dq = rng.normal(size=N)
        ref = Reference(rng.normal(size=M), rng.normal(size=M), rng.normal(size=M), rng.normal(size=N), rng.normal(size=N))
        P = project(MODEL, weight, q, dq)
        H, Cdq, g, x, J, Jdotdq = MODEL.terms(q, dq)
        ddx_c = task_law(ref, x, J @ dq, Kp, Kd)
        # Eq. 7 written out here, independently of task_law:
        assert np.allclose(ddx_c, ref.ddr + Kd @ (ref.dr - J @ dq) + Kp @ (ref.r - x), rtol=1e-14, atol=0)
        Phi = null_space_law(P.N, P.Ndot, ref.dphi, ref.ddphi, dq, Kn)
        ddq_c = control_acceleration(P.Jpinv, P.N, P.Ndot, ddx_c, Jdotdq, Phi, dq)
        scale = EPS * P.condition_number * np.linalg.norm(J) * np.linalg.norm(ddq_c) * 100
        assert np.abs(J @ ddq_c - (ddx_c - Jdotdq)).max() <= scale


@pytest.mark.parametrize("weight", WEIGHTS)
def test_null_space_law_leaves_the_task_unchanged(weight: str) -> None:
    """Changing φ̇, φ̈ and K_n changes q̈_c but not J q̈_c."""
    rng = np.random.default_rng(5)
    q, dq = Q0 + rng.normal(scale=0.1, size=N), rng.normal(size=N)
    quiet = TorqueController(MODEL, weight, Gains(kp=100, kd=20, kn=0.0), backend="numpy")
    busy = TorqueController(MODEL, weight, Gains(kp=100, kd=20, kn=[[5.0 if i == j else 0.5 for j in range(N)] for i in range(N)]), backend="numpy")
    ref0 = Reference(np.array([0.9, 0.3]), np.array([0.1, 0.0]), np.array([0.0, 0.2]))
    ref1 = ref0._replace(dphi=rng.normal(size=N), ddphi=rng.normal(size=N))
    a, b = quiet.command(q, dq, ref0).ddq_c, busy.command(q, dq, ref1).ddq_c
    J = MODEL.J(q)
    assert np.linalg.norm(a - b) > 1e-2 * np.linalg.norm(a), "the null-space inputs had no effect at all"
    assert np.abs(J @ a - J @ b).max() <= 1e-10 * np.linalg.norm(J) * np.linalg.norm(b)


def test_velocity_law_maps_into_the_task_velocity() -> None:
    """J q̇_c = ẋ_r + K_p e for any φ̇ (Eq. 23)."""
    rng = np.random.default_rng(6)
    Kp = np.array([[3.0, 0.5], [0.5, 2.0]])
    for weight in WEIGHTS:
        q = Q0 + rng.normal(scale=0.2, size=N)
        ref = Reference(rng.normal(size=M), rng.normal(size=M), np.zeros(M), rng.normal(size=N))
        P = project(MODEL, weight, q, np.zeros(N))
        x = MODEL.x(q)
        dq_c = velocity_law(P.Jpinv, P.N, ref, x, Kp)
        assert np.allclose(MODEL.J(q) @ dq_c, ref.dr + Kp @ (ref.r - x), rtol=0, atol=1e-12 * np.linalg.norm(dq_c))


# ----------------------------------------------------------------------------- closed loops
@pytest.mark.parametrize(("weight", "backend"), [
    ("identity", "numpy"), ("inertia", "numpy"), ("scaled", "generated"), ("selection", "generated"),
])
def test_torque_control_task_error_obeys_eq14_for_a_step(weight: str, backend: str) -> None:
    """Eq. 24 on the true model, a step reference: ë + K_d ė + K_p e = 0 (Eq. 14, τ_ext = 0)."""
    ctrl = TorqueController(MODEL, weight, GAINS, backend=backend)
    ref = step_reference(Q0)

    def f(t: float, y: np.ndarray) -> np.ndarray:
        q, dq = y[:N], y[N:]
        return np.concatenate([dq, PLANT.forward(q, dq, ctrl.command(q, dq, ref).tau)])

    t, ys = rk4(f, np.concatenate([Q0, DQ0]), 0.6)
    check_task_error_follows_eq14(t, ys[:, :N], DQ0, ref, GAINS)


@pytest.mark.parametrize(("weight", "coriolis_velocity", "backend"), [
    ("scaled", "commanded", "numpy"), ("scaled", "measured", "numpy"), ("identity", "commanded_platform", "numpy"),
    ("inertia", "commanded", "generated"), ("selection", "measured", "generated"),
])
def test_combined_control_with_an_ideal_platform_obeys_eq14(weight: str, coriolis_velocity: str, backend: str) -> None:
    """q̈_v = q̈_vc (the paper's assumption): Eq. 10 then gives the same error dynamics as torque control."""
    ctrl = CombinedController(MODEL, weight, GAINS, coriolis_velocity=coriolis_velocity, backend=backend)
    ref = step_reference(Q0)

    def f(t: float, y: np.ndarray) -> np.ndarray:
        q, dq, dq_c = y[:N], y[N : 2 * N], y[2 * N :]
        cmd = ctrl.command(q, dq, dq_c, ref)
        assert np.all(cmd.tau[:NV] == 0.0)
        ddq = PLANT.arm(q, dq, cmd.tau[NV:], cmd.ddq_c[:NV])
        return np.concatenate([dq, ddq, cmd.ddq_c])

    # The integrator starts at the measured velocity, as reset() does.
    t, ys = rk4(f, np.concatenate([Q0, DQ0, DQ0]), 0.6)
    check_task_error_follows_eq14(t, ys[:, :N], DQ0, ref, GAINS)
    assert np.abs(ys[:, N : N + NV] - ys[:, 2 * N : 2 * N + NV]).max() < 1e-9, "the platform left its integrated command"


@pytest.mark.parametrize("coriolis_velocity", ["measured", "commanded", "commanded_platform"])
def test_combined_control_under_an_arm_torque_obeys_eq11(coriolis_velocity: str) -> None:
    """Ideal platform, a torque τ_a applied to the arm from outside: H_t q̈_tc = H_t q̈_t + τ_ext
    (Eq. 11), where the paper's τ_ext is the load the motors must overcome, τ_ext = −τ_a (its
    first equation of Section 3.1 puts τ_ext beside the plant's dynamics). So the arm's part of
    the integral drifts from the arm's real velocity at the rate −H_t⁻¹ τ_a."""
    rng = np.random.default_rng(8)
    ctrl = CombinedController(MODEL, "scaled", GAINS, coriolis_velocity=coriolis_velocity, backend="numpy")
    for _ in range(10):
        q, dq = Q0 + rng.normal(scale=0.3, size=N), rng.normal(size=N)
        tau_applied = rng.normal(size=N - NV)
        ref = Reference(rng.normal(size=M), rng.normal(size=M), rng.normal(size=M), rng.normal(size=N))
        cmd = ctrl.command(q, dq, dq, ref)  # q̇_c = q̇: the integrator has not drifted yet
        ddq = PLANT.arm(q, dq, cmd.tau[NV:] + tau_applied, cmd.ddq_c[:NV])
        H_t = MODEL.H(q)[NV:, NV:]
        lhs, rhs = H_t @ cmd.ddq_c[NV:], H_t @ ddq[NV:] - tau_applied
        assert np.abs(lhs - rhs).max() <= 1e-9 * max(1.0, np.abs(rhs).max())


def test_fixed_arm_torque_control_obeys_eq14_with_the_platform_held() -> None:
    ctrl = FixedArmController(MODEL, "inertia", GAINS)
    ref = step_reference(Q0)
    dq0 = DQ0.copy()
    dq0[:NV] = 0.0

    def f(t: float, y: np.ndarray) -> np.ndarray:
        q, dq = y[:N], y[N:]
        cmd = ctrl.command(q, dq, ref)
        assert np.all(cmd.platform_velocity == 0.0) and np.all(cmd.tau[:NV] == 0.0)
        return np.concatenate([dq, PLANT.arm(q, dq, cmd.tau[NV:], np.zeros(NV))])

    t, ys = rk4(f, np.concatenate([Q0, dq0]), 0.6)
    assert np.all(ys[:, :NV] == Q0[:NV])
    check_task_error_follows_eq14(t, ys[:, :N], dq0, ref, GAINS)


def test_torque_control_null_space_error_obeys_eq16() -> None:
    """N(ë_n + K_n ė_n) = 0 along the closed loop, with ë_n by central differences of ė_n = N(φ̇ − q̇)."""
    kn = 3.0
    ctrl = TorqueController(MODEL, "inertia", Gains(kp=100, kd=20, kn=kn), backend="generated")
    dphi = np.array([0.0, 0.0, 0.3, -0.2, 0.1, 0.0, 0.2])
    r0 = MODEL.x(Q0)
    ref = Reference(r0, np.zeros(M), np.zeros(M), dphi, np.zeros(N))

    def f(t: float, y: np.ndarray) -> np.ndarray:
        q, dq = y[:N], y[N:]
        return np.concatenate([dq, PLANT.forward(q, dq, ctrl.command(q, dq, ref).tau)])

    h = 1e-3
    t, ys = rk4(f, np.concatenate([Q0, DQ0]), 0.3, h)
    den = np.array([project(MODEL, "inertia", y[:N], y[N:]).N @ (dphi - y[N:]) for y in ys])
    worst, scale = 0.0, 0.0
    for k in range(1, len(t) - 1):
        Nk = project(MODEL, "inertia", ys[k, :N], ys[k, N:]).N
        dden = (den[k + 1] - den[k - 1]) / (2 * h)
        worst = max(worst, float(np.abs(Nk @ (dden + kn * den[k])).max()))
        scale = max(scale, float(np.abs(kn * den[k]).max()))
    # Central differences are second order: ~h² · |d³ė_n/dt³|, far below 1e-4 of the terms.
    assert scale > 0.1 and worst <= 1e-4 * scale, f"N(ë_n + K_n ė_n) reached {worst:.3g} against terms of {scale:.3g}"


def test_velocity_control_with_perfect_velocity_tracking_gives_first_order_error_decay() -> None:
    """q̇ = q̇_c of Eq. 23 along a moving circle reference: e(t) = exp(−K_p t) e(0)."""
    Kp = np.array([[6.0, 1.0], [1.0, 4.0]])
    ctrl = VelocityController(MODEL, "scaled", Gains(kp=Kp))
    c, rho, w = MODEL.x(Q0) + np.array([0.1, 0.05]), 0.2, 2 * np.pi / 2.0

    def reference(t: float) -> Reference:
        r = c + rho * np.array([np.cos(w * t), np.sin(w * t)])
        dr = rho * w * np.array([-np.sin(w * t), np.cos(w * t)])
        return Reference(r, dr, np.zeros(M))

    def f(t: float, y: np.ndarray) -> np.ndarray:
        return ctrl.command(y, reference(t))

    t, qs = rk4(f, Q0.copy(), 1.0)
    e = np.array([reference(tk).r - MODEL.x(q) for tk, q in zip(t, qs)])
    expected = np.array([scipy.linalg.expm(-Kp * tk) @ e[0] for tk in t])
    assert np.abs(e - expected).max() <= ODE_RTOL * np.linalg.norm(e[0])


def test_sampled_combined_loop_with_ideal_servo_converges_to_eq14_at_first_order() -> None:
    """The discrete controller (integrator, held torques, platform sent the updated q̇_vc) approaches
    the continuous law as T → 0, the error halving with T; the platform's measured velocity at each
    sample is the command sent a period before."""

    def run(T: float) -> tuple[float, float]:
        ctrl = CombinedController(MODEL, "scaled", Gains(kp=100, kd=20, kn=1), period=T, backend="generated")
        ref = step_reference(Q0)
        q, dq = Q0.copy(), DQ0.copy()
        ctrl.reset(q, dq)
        steps = int(round(0.4 / T))
        errors, lag = [], 0.0
        for _ in range(steps):
            cmd = ctrl.step(q, dq, ref)
            ddq_v = (cmd.platform_velocity - dq[:NV]) / T  # the ideal servo: there at the period's end
            y = np.concatenate([q, dq])

            def f(t: float, y: np.ndarray, cmd=cmd, ddq_v=ddq_v) -> np.ndarray:
                return np.concatenate([y[N:], PLANT.arm(y[:N], y[N:], cmd.tau[NV:], ddq_v)])

            _, ys = rk4(f, y, T, T)
            q, dq = ys[-1, :N], ys[-1, N:]
            lag = max(lag, float(np.abs(dq[:NV] - cmd.platform_velocity).max()))
            errors.append(ref.r - MODEL.x(q))
        t = T * np.arange(1, steps + 1)
        expected = eq14_response(ref.r - MODEL.x(Q0), -MODEL.J(Q0) @ DQ0, Gains(kp=100, kd=20), t)
        return float(np.abs(np.array(errors) - expected).max()), lag

    coarse, lag = run(2e-3)
    fine, _ = run(1e-3)
    assert lag < 1e-12
    assert 1.6 < coarse / fine < 2.4, f"discretisation error {coarse:.3g} → {fine:.3g} is not first order"


def test_resync_integrates_from_the_measured_velocity() -> None:
    ctrl = CombinedController(MODEL, "scaled", GAINS, period=1e-3, resync=True, backend="numpy")
    plain = CombinedController(MODEL, "scaled", GAINS, period=1e-3, backend="numpy")
    ref = step_reference(Q0)
    lagging = DQ0 + 0.3  # an integrator that has run ahead of the platform
    a, b = ctrl.command(Q0, DQ0, lagging, ref), plain.command(Q0, DQ0, lagging, ref)
    assert np.allclose(a.dq_c, DQ0 + 1e-3 * a.ddq_c, rtol=1e-15, atol=0)
    assert np.allclose(b.dq_c, lagging + 1e-3 * b.ddq_c, rtol=1e-15, atol=0)


def test_velocity_loops_track_a_velocity_step_as_designed_and_reject_a_constant_load() -> None:
    """A lone inertia under the tuned PI loop: v(t) = 1 − e^{−ωt} + ωt e^{−ωt} to within the sampling
    error, and no steady-state error under a constant disturbing torque (integral action)."""
    inertia, T, hz = 2.5, 1e-3, 20.0
    w = 2 * np.pi * hz

    class Lone:
        def H(self, q):
            return np.array([[inertia]])

    loops = VelocityPID(VelocityLoopGains.tuned(Lone(), np.zeros(1), hz, 1.0, T), T)
    v, load = 0.0, 0.0
    vs = []
    for k in range(1500):
        if k == 1000:
            load = -30.0
        tau = loops.torque(np.array([1.0]), np.array([v]))[0]
        v += T * (tau + load) / inertia
        vs.append(v)
    t = T * np.arange(1, 1001)
    design = 1 - np.exp(-w * t) + w * t * np.exp(-w * t)
    assert np.abs(np.array(vs[:1000]) - design).max() < 2 * w * T
    assert abs(vs[-1] - 1.0) < 1e-3, "the integral did not remove the load's steady-state error"


def test_velocity_loops_tuned_on_the_effective_inertia_are_stable_where_the_diagonal_tuning_is_not() -> None:
    """The coupling of the arm's light links: PI loops tuned on H_ii are unstable at 1 kHz (the
    fastest coupled mode is 17× the design bandwidth), tuned on 1/(H⁻¹)_ii they are stable, and the
    coupled-mode factor λ_max(H⁻¹ diag(m)) stays below n (and below 3 on this robot)."""
    T, hz = 1e-3, 20.0
    w = 2 * np.pi * hz
    q = np.array([0.0, 0.0, 0.0, 0.5, 0.8, 0.6, 0.4])
    H = MODEL.H(q)
    diagonal = VelocityLoopGains(kp=2 * w * np.diag(H), ki=w**2 * np.diag(H), kd=np.zeros(N))
    assert sampled_spectral_radius(H, diagonal, T) > 1.0
    assert sampled_spectral_radius(H, VelocityLoopGains.tuned(MODEL, q, hz, 1.0, T), T) < 1.0
    rng = np.random.default_rng(9)
    worst = 0.0
    for _ in range(500):
        qr = np.concatenate([rng.uniform(-3, 3, 3), rng.uniform(-np.pi, np.pi, N - NV)])
        Hinv = np.linalg.inv(MODEL.H(qr))
        worst = max(worst, float(np.linalg.eigvals(Hinv @ np.diag(1 / np.diag(Hinv))).real.max()))
    assert worst < 3.0 < N
    with pytest.raises(GainError, match="too high"):
        VelocityLoopGains.tuned(MODEL, q, 200.0, 1.0, T)


def test_velocity_controller_with_its_loops_tracks_a_slow_circle_on_the_true_dynamics() -> None:
    """Eq. 23 at 1 kHz with the tuned PID loops on every joint, Pinocchio as the plant (ZOH torques):
    stable, and within a millimetre of the circle once the start-up transient has decayed."""
    T = 1e-3
    ctrl = VelocityController(MODEL, "identity", Gains(kp=6.5), period=T)
    c, rho, w = MODEL.x(Q0) + np.array([-0.15, 0.0]), 0.15, 2 * np.pi / 20.0
    q, dq = Q0.copy(), np.zeros(N)
    ctrl.reset(q, dq)
    worst_late = 0.0
    for k in range(2000):
        t = k * T
        ref = Reference(c + rho * np.array([np.cos(w * t), np.sin(w * t)]), rho * w * np.array([-np.sin(w * t), np.cos(w * t)]), np.zeros(M))
        tau = ctrl.step(q, dq, ref).tau

        def f(t: float, y: np.ndarray, tau=tau) -> np.ndarray:
            return np.concatenate([y[N:], PLANT.forward(y[:N], y[N:], tau)])

        _, ys = rk4(f, np.concatenate([q, dq]), T, T)
        q, dq = ys[-1, :N], ys[-1, N:]
        assert np.isfinite(q).all() and np.abs(dq).max() < 10.0
        if t > 1.0:
            worst_late = max(worst_late, float(np.linalg.norm(ref.r - MODEL.x(q))))
    assert worst_late < 1e-3


# ----------------------------------------------------------------------------- model mismatch
def test_mismatched_model_scales_the_torques_and_not_the_accelerations() -> None:
    """Every mass ×1.2 (the paper robot: no armature, level floor) makes Ĥ, Ĉ exactly 1.2×: J# under
    the inertia weight is scale invariant, so q̈_c is unchanged and τ is 1.2× — the controller uses
    its own model, not the plant's."""
    heavy = controller_model("paper", mass_scale=1.2, backend="c")
    ref = step_reference(Q0)
    for cls in (TorqueController, CombinedController):
        true_ctrl = cls(MODEL, "inertia", GAINS, backend="numpy")
        heavy_ctrl = cls(heavy, "inertia", GAINS, backend="numpy")
        args = (Q0, DQ0, ref) if cls is TorqueController else (Q0, DQ0, DQ0, ref)
        a, b = true_ctrl.command(*args), heavy_ctrl.command(*args)
        assert np.allclose(b.ddq_c, a.ddq_c, rtol=1e-10, atol=1e-12)
        assert np.allclose(b.tau, 1.2 * a.tau, rtol=1e-10, atol=1e-12)
        assert np.abs(b.tau - a.tau).max() > 1e-3 * np.abs(a.tau).max()


# ----------------------------------------------------------------------------- bad input
@pytest.mark.parametrize(("kwargs", "needle"), [
    ({"kp": -1.0}, "K_p"),
    ({"kd": [1.0, -2.0]}, "K_d diagonal entry [1]"),
    ({"kn": float("nan")}, "K_n"),
    ({"kp": [[1.0, 2.0], [0.0, 1.0]]}, "not symmetric"),
    ({"kp": [[1.0, 2.0], [2.0, 1.0]]}, "eigenvalue"),
    ({"kd": [[1.0, 0.0, 0.0]]}, "square"),
    ({"kp": "stiff"}, "K_p"),
])
def test_bad_gains_raise_naming_the_gain(kwargs: dict, needle: str) -> None:
    with pytest.raises(GainError, match=needle.replace("[", r"\[").replace("]", r"\]")):
        Gains(**kwargs)


def test_gains_of_the_wrong_size_for_the_robot_raise() -> None:
    with pytest.raises(GainError, match="K_p is 3×3 but the task has dimension 2"):
        TorqueController(MODEL, "inertia", Gains(kp=np.eye(3)))
    with pytest.raises(GainError, match="K_n has 2 diagonal entries"):
        CombinedController(MODEL, "scaled", Gains(kn=[1.0, 1.0]))
    assert np.array_equal(Gains(kp=3.0).matrices(M, N)[0], 3.0 * np.eye(M))


def test_bad_states_references_and_options_raise() -> None:
    ctrl = CombinedController(MODEL, "scaled", GAINS, backend="numpy")
    ref = step_reference(Q0)
    with pytest.raises(StateError, match="integrator is not started"):
        ctrl.step(Q0, DQ0, ref)
    with pytest.raises(StateError, match="q must be a 1-D array of 7"):
        ctrl.command(Q0[:6], DQ0, DQ0, ref)
    with pytest.raises(StateError, match="reference r must be a 1-D array of 2"):
        ctrl.command(Q0, DQ0, DQ0, Reference(np.array([1.0]), np.zeros(M), np.zeros(M)))
    with pytest.raises(StateError, match="Reference"):
        ctrl.command(Q0, DQ0, DQ0, (ref.r, ref.dr, ref.ddr))
    with pytest.raises(StateError, match="finite"):
        ctrl.command(np.r_[np.nan, Q0[1:]], DQ0, DQ0, ref)
    with pytest.raises(ScenarioError, match="unknown controller 'impedance'"):
        make_controller("impedance", MODEL)
    with pytest.raises(ScenarioError, match="coriolis_velocity"):
        CombinedController(MODEL, coriolis_velocity="predicted")
    with pytest.raises(GainError, match="period"):
        CombinedController(MODEL, period=0.0)
    with pytest.raises(WeightError, match="unknown weight"):
        TorqueController(MODEL, "kinetic")
    with pytest.raises(WeightError, match="k is the scaled weight's parameter"):
        TorqueController(MODEL, "inertia", k=3.0)
    with pytest.raises(ScenarioError, match="damped inverse"):
        TorqueController(MODEL, "inertia", damping=0.01, backend="generated")
    with pytest.raises(StateError, match="not started"):
        VelocityController(MODEL).step(Q0, DQ0, ref)


@pytest.mark.parametrize("backend", ["numpy", "generated"])
def test_a_stretched_arm_under_the_selection_weight_raises_singularity_error(backend: str) -> None:
    """Eq. 21 inverts J_t H_t⁻¹ J_tᵀ, singular for a straight arm: an error with κ, never garbage."""
    q = np.array([0.0, 0.0, 0.2, 0.0, 0.0, 0.0, 0.0])
    ctrl = CombinedController(MODEL, "selection", GAINS, backend=backend)
    with pytest.raises(SingularityError) as info:
        ctrl.command(q, DQ0, DQ0, step_reference(q))
    assert info.value.condition_number > 1e7


def test_fixed_arm_at_its_workspace_boundary_raises_unless_damped() -> None:
    q = np.array([0.0, 0.0, 0.0, 1e-9, 0.0, 0.0, 0.0])
    ref = step_reference(q, (0.2, 0.0))
    with pytest.raises(SingularityError):
        FixedArmController(MODEL, "inertia", GAINS).command(q, np.zeros(N), ref)
    cmd = FixedArmController(MODEL, "inertia", GAINS, damping=0.05).command(q, np.zeros(N), ref)
    assert np.isfinite(cmd.tau).all()


def test_make_controller_builds_each_named_controller() -> None:
    kinds = {"velocity": VelocityController, "torque": TorqueController, "combined": CombinedController, "fixed": FixedArmController}
    ref = step_reference(Q0)
    for name, cls in kinds.items():
        ctrl = make_controller(name, MODEL, gains=GAINS)
        assert isinstance(ctrl, cls) and ctrl.name == name
        ctrl.reset(Q0, DQ0)
        cmd = ctrl.step(Q0, DQ0, ref)
        assert cmd.tau.shape == (N,) and np.allclose(cmd.e, ref.r - MODEL.x(Q0), rtol=1e-14, atol=0)
        assert (cmd.platform_velocity is None) == (name == "torque")
    with pytest.raises(ScenarioError, match="bandwidth_hz"):
        make_controller("torque", MODEL, bandwidth_hz=3.0)
