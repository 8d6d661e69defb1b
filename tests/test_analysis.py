"""The linear analysis against MuJoCo: Eq. 19 under a step force, v(t) against the K_n bound, the force relation."""

from __future__ import annotations

import math

import numpy as np
import pytest

from numeric import load_model
from numeric.linear_analysis import force_response
from sim import analysis
from sim.runner import run_scenario
from sim.runset import RunFailure
from sim.scenarios import ForceSpec, get_scenario, initial_configuration

KP, KD = 1000.0, 160.0


@pytest.fixture(scope="module")
def model():
    return load_model("paper")


def _step(force, controller="combined", **options):
    forces = (ForceSpec("tool", force, analysis.STEP_DIRECTION_DEG, analysis.STEP_AT_S, math.inf),)
    return run_scenario(analysis.BASE_SCENARIO, controller, forces=forces, duration_s=analysis.STEP_DURATION_S, **options)


def test_force_from_error_inverts_eq19_on_its_own_exact_response(model):
    """Oracle: the exact (matrix-exponential) response of Eq. 19 to a known F_0, fed back through the inversion."""
    spec = load_model("paper").spec
    q = initial_configuration(spec)
    dt = 1e-3
    t = np.arange(0.0, 0.6, dt)
    F0 = np.array([0.3, -0.4])
    e = force_response(model, q, F0, KP, KD, t)  # matrix exponential at every sample: exact
    got = analysis.force_from_error(model, t, np.tile(q, (len(t), 1)), e, KP, KD)
    # Central differences of ë are second order: error ~ (dt ω)² with ω the fastest pole, |p| = 153.5 1/s.
    omega = KD / 2 + math.sqrt(KD**2 / 4 - KP)
    tol = 2 * (dt * omega) ** 2 * np.linalg.norm(F0)
    inner = slice(3, -3)  # one-sided differences at the ends and the step's kink at t = 0
    assert np.max(np.linalg.norm(got[inner] - F0, axis=1)) < tol


@pytest.mark.parametrize("controller", ["torque", "combined"])
def test_small_step_force_follows_eq19_to_within_one_control_period(model, controller):
    """At 0.05 N the arm hardly moves, so what is left is the discrete loop's one-period delay."""
    row = analysis.step_check(_step(0.05, controller), model)
    assert row["discrepancy"] < 2 * row["period_floor"], row
    # The static compliance at the configuration the arm ends in is Eq. 19's, to the linearisation error.
    assert abs(row["steady_ratio_final_q"] - 1) < 0.01, row


def test_eq19_discrepancy_grows_with_the_force_as_the_configuration_leaves_q0(model):
    d = [analysis.step_check(_step(f), model)["discrepancy"] for f in (0.05, 0.5, 2.0)]
    assert d[0] < d[1] < d[2]
    # Roughly linear in the force beyond the period floor: a frozen-configuration error.
    assert 3 < d[2] / d[1] < 5


def test_a_stiff_servo_and_a_high_kn_keep_v_under_the_bounds_envelope(model):
    pulse = (ForceSpec("seg2", analysis.PULSE_N, "normal", analysis.PULSE_ON_S, analysis.PULSE_OFF_S),)
    r = run_scenario(analysis.BASE_SCENARIO, "combined", forces=pulse, duration_s=1.2, kn=10.0,
                     servo_bandwidth_hz=analysis.STIFF_SERVO_HZ)
    row = analysis.lyapunov_check(r, model)
    assert row["above_bound"] and row["within_envelope"], row
    # The measured decay lies between the guaranteed 2(k_n - b) and a little above the ideal 2 k_n.
    assert row["guaranteed_rate"] <= row["measured_rate"] <= 1.05 * row["ideal_rate"], row


def test_a_soft_platform_servo_breaks_the_envelope(model):
    """q̈_vc ≠ q̈_v: the platform lags its null-space command and v decays slower than Eq. 17 guarantees."""
    pulse = (ForceSpec("seg2", analysis.PULSE_N, "normal", analysis.PULSE_ON_S, analysis.PULSE_OFF_S),)
    r = run_scenario(analysis.BASE_SCENARIO, "combined", forces=pulse, duration_s=1.2, kn=10.0, servo_bandwidth_hz=1.0)
    row = analysis.lyapunov_check(r, model)
    assert row["within_envelope"] is False and row["measured_rate"] < row["guaranteed_rate"], row


def test_tasks_name_unique_runs_and_quick_ones_are_short():
    full, quick = analysis.tasks(False), analysis.tasks(True)
    assert len({s.key for s in full}) == len(full)
    assert {s.key for s in quick} <= {s.key for s in full}
    assert all(dict(s.options)["duration_s"] <= 2.0 for s in quick)
    assert get_scenario(analysis.BASE_SCENARIO).reference.offset == (0.0, 0.0)  # a held point


def test_analyse_lists_failed_runs_as_notes_and_keeps_the_rest(model):
    runs = {"analysis/step/torque": _step(0.05, "torque"),
            "analysis/step/combined/1Hz": RunFailure("analysis/step/combined/1Hz", "ScenarioError: bad")}
    out = analysis.analyse(runs, model)
    assert [r["run"] for r in out["force_step"]] == ["analysis/step/torque"]
    assert any("bad" in n for n in out["notes"])
