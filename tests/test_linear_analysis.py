"""Eq. 14/19 as linear systems and the sampled loop's region, against closed forms (the
characteristic roots, the overdamped step response, the Jury conditions for d = 0), against
python-control's own discretisation, and against direct simulation of the difference equation."""

from __future__ import annotations

import numpy as np
import pytest

from numeric import load_model
from numeric.linear_analysis import (
    as_gain_matrix,
    force_response,
    inverse_task_inertia,
    static_compliance,
    task_error_modes,
    task_error_system,
    tracking_step_response,
)
from numeric.sampled_loop import (
    assess_gains,
    characteristic_polynomial,
    sampled_closed_loop,
    spectral_radius,
    stability_region,
)
from symbolic import GainError, StateError

EPS = np.finfo(float).eps
MODEL = load_model("paper")
Q0 = np.array([0.1, -0.2, 0.3, 0.8, -1.1, 0.9, 0.6])
KP, KD = 1000.0, 160.0  # Section 5.3


def unit_step(kp: float, kd: float, t: np.ndarray) -> np.ndarray:
    """Closed-form unit step response of 1/(s² + k_d s + k_p), distinct real roots."""
    s1, s2 = np.roots([1.0, kd, kp]).real
    return (1.0 - (s2 * np.exp(s1 * t) - s1 * np.exp(s2 * t)) / (s2 - s1)) / kp


def test_task_error_poles_are_the_roots_of_s2_plus_kd_s_plus_kp_on_every_axis():
    for kp, kd in ((KP, KD), (400.0, 10.0), (25.0, 10.0)):
        modes = task_error_modes(kp, kd, m=2)
        roots = np.roots([1.0, kd, kp])
        got = np.sort_complex(modes["poles"])
        want = np.sort_complex(np.repeat(roots, 2))
        assert np.abs(got - want).max() <= 1e-9 * abs(roots).max()
        zeta = kd / (2 * np.sqrt(kp))
        if zeta < 1:  # underdamped: the textbook ω_n = √k_p and ζ on every pole
            assert np.allclose(modes["wn"], np.sqrt(kp), rtol=1e-9)
            assert np.allclose(modes["zeta"], zeta, rtol=1e-9)
        else:  # real poles: ω = |p|, ζ = 1 each, and their product is k_p
            assert np.allclose(modes["zeta"], 1.0)
            wn = np.sort(modes["wn"])
            assert np.isclose(wn[0] * wn[-1], kp, rtol=1e-9)


def test_the_papers_gains_are_overdamped_with_a_slow_pole_near_minus_6_5():
    modes = task_error_modes(KP, KD)
    # ζ = k_d / (2 √k_p) = 2.53 > 1: two real poles, −80 ± √(80² − 1000).
    assert np.all(np.abs(modes["poles"].imag) == 0)
    slow = -80 + np.sqrt(80**2 - 1000)
    assert np.abs(modes["poles"].real.max() - slow) <= 1e-9 * 80


def test_inverse_task_inertia_and_static_compliance_match_explicit_inverses():
    rng = np.random.default_rng(1)
    for q in rng.uniform(-np.pi, np.pi, (20, MODEL.n)):
        H, J = MODEL.H(q), MODEL.J(q)
        Jt, Ht = J[:, 3:], H[3:, 3:]
        want = Jt @ np.linalg.inv(Ht) @ Jt.T
        tol = 100 * EPS * np.linalg.cond(Ht) * np.abs(want).max()
        assert np.abs(inverse_task_inertia(MODEL, q) - want).max() <= tol
        Kp = np.array([[900.0, 100.0], [100.0, 500.0]])
        assert np.abs(static_compliance(MODEL, q, Kp) - np.linalg.inv(Kp) @ want).max() <= tol


def test_force_response_is_the_closed_form_step_response_through_the_inverse_task_inertia():
    t = np.linspace(0.0, 1.0, 201)
    F0 = np.array([2.0, -1.0])
    got = force_response(MODEL, Q0, F0, KP, KD, t)
    want = unit_step(KP, KD, t)[:, None] * (inverse_task_inertia(MODEL, Q0) @ F0)[None, :]
    assert np.abs(got - want).max() <= 1e-9 * np.abs(want).max()


def test_force_response_settles_at_the_static_compliance():
    t = np.linspace(0.0, 3.0, 301)  # 20 time constants of the slow pole (1/6.5 s)
    F0 = np.array([-0.5, 1.5])
    e = force_response(MODEL, Q0, F0, KP, KD, t)
    e_inf = static_compliance(MODEL, Q0, KP) @ F0
    assert np.abs(e[-1] - e_inf).max() <= np.exp(-6.5 * 3.0) * 10 * np.abs(e_inf).max()


def test_force_response_sampled_from_a_later_start_time_is_the_same_curve():
    t = np.linspace(0.0, 0.5, 101)
    F0 = np.array([1.0, 1.0])
    full = force_response(MODEL, Q0, F0, KP, KD, t)
    late = force_response(MODEL, Q0, F0, KP, KD, t[40:])
    assert np.abs(late - full[40:]).max() <= 1e-10 * np.abs(full).max()


def test_tracking_step_response_is_the_free_decay_from_the_step():
    t = np.linspace(0.0, 1.0, 101)
    step = np.array([0.01, -0.02])
    got = tracking_step_response(KP, KD, step, t)
    s1, s2 = np.roots([1.0, KD, KP]).real
    # e(0) = step, ė(0) = 0: e = step (s2 e^{s1 t} − s1 e^{s2 t}) / (s2 − s1).
    want = ((s2 * np.exp(s1 * t) - s1 * np.exp(s2 * t)) / (s2 - s1))[:, None] * step[None, :]
    assert np.abs(got - want).max() <= 1e-9 * np.abs(step).max()


# --- the sampled loop -------------------------------------------------------------------


@pytest.mark.parametrize("delay", [0, 1, 2, 3])
def test_characteristic_polynomial_roots_are_python_controls_closed_loop_poles(delay):
    rng = np.random.default_rng(2 + delay)
    for Ts in (1e-3, 1e-2):
        for _ in range(5):
            kp, kd = rng.uniform(0, 2 / Ts**2), rng.uniform(0, 2 / Ts)
            mine = np.sort_complex(np.roots(characteristic_polynomial(kp, kd, Ts, delay)))
            theirs = np.sort_complex(sampled_closed_loop(kp, kd, Ts, delay).poles())
            # c2d and the z^-d block may add poles at 0 that cancel; compare moduli's maxima
            # and every root of ours being one of theirs.
            for r in mine:
                assert np.abs(theirs - r).min() <= 1e-6 * max(1.0, abs(r)), (kp, kd, Ts, delay)
            radius = spectral_radius(np.array([kp]), np.array([kd]), Ts, delay)[0]
            assert abs(radius - np.abs(theirs).max()) <= 1e-6


@pytest.mark.parametrize("Ts", [1e-3, 1e-2])
def test_region_for_no_delay_is_the_jury_closed_form(Ts):
    # Jury for z² + a1 z + a0 (a1 = kpTs²/2 + kdTs − 2, a0 = 1 − kdTs + kpTs²/2):
    # p(1) = kpTs² > 0, p(−1) = 4 − 2kdTs > 0, |a0| < 1 ⇔ kp < 2kd/Ts.
    kd = np.linspace(0.01, 2.5, 60) / Ts
    region = stability_region(Ts, 0, kd)
    for kdi, spans, kp_max in zip(kd, region.intervals, region.kp_max):
        if kdi * Ts < 2:
            assert len(spans) == 1 and spans[0][0] == region.kp_floor
            assert abs(kp_max - 2 * kdi / Ts) <= 1e-9 * kp_max
        else:
            assert spans == () and np.isnan(kp_max)


def simulate_difference_equation(kp: float, kd: float, Ts: float, d: int, steps: int) -> np.ndarray:
    """|x_k| of x_{k+1} = A x_k + B u_k, u_k = −(kp y_{k−d} + kd ẏ_{k−d}), written out by hand."""
    A = np.array([[1.0, Ts], [0.0, 1.0]])
    B = np.array([Ts**2 / 2, Ts])
    xs = [np.array([1.0, 0.0])] * (d + 1)
    norms = []
    for _ in range(steps):
        u = -(kp * xs[-1 - d][0] + kd * xs[-1 - d][1])
        xs.append(A @ xs[-1] + B * u)
        norms.append(np.linalg.norm(xs[-1]))
    return np.array(norms)


@pytest.mark.parametrize("Ts,delay", [(1e-3, 1), (1e-2, 2), (1e-2, 3)])
def test_region_boundary_separates_decaying_from_growing_difference_equations(Ts, delay):
    kd = np.array([0.2, 0.4]) / Ts
    region = stability_region(Ts, delay, kd)
    for kdi, kp_max in zip(kd, region.kp_max):
        assert np.isfinite(kp_max)
        for factor, grows in ((0.9, False), (1.1, True)):
            rho = spectral_radius(np.array([factor * kp_max]), np.array([kdi]), Ts, delay)[0]
            steps = int(min(200_000, 30 / abs(1 - rho)))
            norms = simulate_difference_equation(factor * kp_max, kdi, Ts, delay, steps)
            tail = norms[-50:].max() / norms[:50].max()
            assert (tail > 1) == grows, (kdi, factor, rho, tail)


def test_region_scales_as_one_over_Ts_squared_in_kp_and_one_over_Ts_in_kd():
    kd_fast = np.linspace(10.0, 600.0, 25)
    fast = stability_region(1e-3, 1, kd_fast)
    slow = stability_region(1e-2, 1, kd_fast / 10)
    both = np.isfinite(fast.kp_max)
    assert np.array_equal(both, np.isfinite(slow.kp_max))
    assert np.abs(slow.kp_max[both] * 100 / fast.kp_max[both] - 1).max() <= 1e-9


def test_delay_margin_of_the_undelayed_loop_predicts_the_first_unstable_delay():
    # One gain crossover, so an extra delay is tolerated exactly while it is below the phase
    # margin's delay: d < dm stable, d > dm unstable.
    for Ts, kp, kd in ((1e-3, KP, KD), (1e-3, 4000.0, 100.0), (2e-3, KP, KD)):
        dm = assess_gains(kp, kd, Ts, 0).delay_margin_samples
        for d in range(1, int(dm) + 3):
            stable = assess_gains(kp, kd, Ts, d).stable
            if d < dm - 0.05:
                assert stable, (Ts, kp, kd, d, dm)
            elif d > dm + 0.05:
                assert not stable, (Ts, kp, kd, d, dm)


def test_phase_margin_matches_the_loop_transfer_evaluated_on_the_unit_circle_by_hand():
    # L(z) = z^-d [κp (z+1)/2 + κd (z−1)] / (z−1)², κp = kp Ts², κd = kd Ts (module docstring).
    for Ts, d, kp, kd in ((1e-3, 0, KP, KD), (1e-3, 2, KP, KD), (1e-2, 0, KP, KD), (1e-3, 1, 4000.0, 100.0)):
        w = np.geomspace(1e-2, np.pi / Ts * (1 - 1e-9), 400_000)
        z = np.exp(1j * w * Ts)
        L = z ** (-d) * (kp * Ts**2 * (z + 1) / 2 + kd * Ts * (z - 1)) / (z - 1) ** 2
        i = np.flatnonzero(np.diff(np.sign(np.abs(L) - 1)))[0]  # the (single) gain crossover
        pm = 180 + np.degrees(np.angle(L[i]))
        v = assess_gains(kp, kd, Ts, d)
        assert abs(v.phase_margin_deg - pm) <= 0.01, (Ts, d, v.phase_margin_deg, pm)


def test_gain_margin_is_where_python_controls_closed_loop_poles_leave_the_unit_circle():
    for Ts, d in ((1e-3, 0), (1e-3, 2), (1e-2, 0)):
        v = assess_gains(KP, KD, Ts, d)
        for factor, stable in ((0.99, True), (1.01, False)):
            g = factor * v.gain_margin
            poles = sampled_closed_loop(g * KP, g * KD, Ts, d).poles()
            assert (np.abs(poles).max() < 1) == stable, (Ts, d, g)


def test_assessment_is_consistent_with_its_own_region_and_kd_interval():
    for Ts in (1e-3, 1e-2):
        for d in (0, 1, 2):
            v = assess_gains(KP, KD, Ts, d)
            assert v.stable == (v.spectral_radius < 1)
            assert v.stable == (np.isfinite(v.kp_max) and KP < v.kp_max)
            lo, hi = v.kd_interval
            assert v.stable == (np.isfinite(lo) and lo < KD < hi)


def test_bad_gains_and_sampling_raise_gain_errors_naming_the_value():
    with pytest.raises(GainError, match="-3"):
        task_error_system(-3.0, 10.0)
    with pytest.raises(GainError, match="kd = -0.5"):
        force_response(MODEL, Q0, np.ones(2), 10.0, -0.5, np.linspace(0, 1, 5))
    with pytest.raises(GainError, match="positive"):
        static_compliance(MODEL, Q0, 0.0)
    with pytest.raises(GainError, match="symmetric"):
        as_gain_matrix([[1.0, 2.0], [0.0, 1.0]], 2, "kp")
    with pytest.raises(GainError, match="semidefinite"):
        as_gain_matrix([[1.0, 0.0], [0.0, -1.0]], 2, "kd")
    with pytest.raises(GainError, match=r"\(2, 2\)"):
        as_gain_matrix(np.eye(3), 2, "kp")
    with pytest.raises(GainError, match="nan"):
        as_gain_matrix(float("nan"), 2, "kp")
    with pytest.raises(GainError, match="Ts"):
        assess_gains(KP, KD, 0.0, 0)
    with pytest.raises(GainError, match="delay"):
        assess_gains(KP, KD, 1e-3, 1.5)
    with pytest.raises(GainError, match="delay"):
        stability_region(1e-3, -1, [1.0])
    with pytest.raises(GainError, match="kp = -1"):
        characteristic_polynomial(-1.0, 1.0, 1e-3, 0)
    with pytest.raises(GainError, match="kd"):
        stability_region(1e-3, 0, [[1.0, 2.0]])
    with pytest.raises(GainError, match="same shape"):
        spectral_radius(np.ones(3), np.ones(2), 1e-3, 0)
    with pytest.raises(StateError, match="F0"):
        force_response(MODEL, Q0, np.ones(3), KP, KD, np.linspace(0, 1, 5))
    with pytest.raises(StateError, match="t must"):
        force_response(MODEL, Q0, np.ones(2), KP, KD, np.array([0.0, 0.2, 0.1]))
