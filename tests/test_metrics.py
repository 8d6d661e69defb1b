"""Metrics against closed forms, an independent projector, and the runner's running sums."""

from __future__ import annotations

import math

import numpy as np
import pytest

from numeric import load_model
from numeric.weights import weight_by_name
from sim.metrics import Metrics, aiae, lost_track_at, lyapunov_series, lyapunov_series_by_sample, max_displacement, path_length
from sim.runner import run_scenario

JSON_FIELDS = ("scenario", "controller", "robot", "duration_s", "aiae_m", "max_error_m", "final_error_m", "max_force_n",
               "platform_travel_m", "platform_displacement_m", "arm_displacement_rad", "diverged", "wall_s", "realtime_factor")


def test_aiae_of_a_constant_error_is_that_error() -> None:
    t = np.linspace(0.0, 4.0, 401)
    e = np.tile([0.003, -0.004], (t.size, 1))  # ‖e‖ = 5 mm
    assert aiae(t, e) == pytest.approx(0.005, rel=1e-12)


def test_aiae_of_a_linear_ramp_converges_to_half_its_end_value() -> None:
    # (1/t_f) ∫ a t dt = a t_f / 2; the rectangle rule is low by a t_f / (2K) with K intervals.
    for K in (10, 100, 1000):
        t = np.linspace(0.0, 2.0, K + 1)
        e = np.stack([0.01 * t, np.zeros_like(t)], axis=1)
        exact = 0.01 * 2.0 / 2
        assert aiae(t, e) == pytest.approx(exact - 0.01 * 2.0 / (2 * K), rel=1e-9)


def test_path_length_of_a_sampled_circle_is_its_chord_sum() -> None:
    R, K = 0.5, 64
    a = np.linspace(0, 2 * np.pi, K + 1)
    xy = R * np.stack([np.cos(a), np.sin(a)], axis=1)
    assert path_length(xy) == pytest.approx(2 * K * R * math.sin(math.pi / K), rel=1e-12)
    assert max_displacement(xy) == pytest.approx(2 * R, rel=1e-3)


def test_lost_track_is_the_first_sample_beyond_the_threshold() -> None:
    t = np.arange(10) * 0.1
    e = np.zeros((10, 2))
    e[6:, 0] = 0.06
    assert lost_track_at(t, e) == pytest.approx(0.6)
    assert lost_track_at(t, np.zeros((10, 2))) is None


def test_lyapunov_function_with_the_identity_weight_matches_numpys_pseudo_inverse() -> None:
    # W = I: N = I − J⁺J with the Moore–Penrose J⁺ (numpy.linalg.pinv, an independent SVD), so
    # v = ½ ‖N(φ̇ − q̇)‖².
    model = load_model("paper")
    rng = np.random.default_rng(3)
    q = rng.uniform(-2, 2, (20, model.n))
    dq = rng.uniform(-1, 1, (20, model.n))
    dphi = rng.uniform(-0.5, 0.5, (20, model.n))
    v = lyapunov_series(model, weight_by_name("identity"), q, dq, dphi)
    for i in range(20):
        J = model.J(q[i])
        N = np.eye(model.n) - np.linalg.pinv(J) @ J
        assert v[i] == pytest.approx(0.5 * float(np.sum((N @ (dphi[i] - dq[i])) ** 2)), rel=1e-9)


def test_lyapunov_function_is_nan_where_the_state_is_not_finite() -> None:
    model = load_model("paper")
    q = np.zeros((2, model.n))
    q[0, 3:] = 0.5
    q[1, 0] = np.nan
    v = lyapunov_series(model, weight_by_name("inertia"), q, np.ones((2, model.n)), np.zeros((2, model.n)))
    assert math.isfinite(v[0]) and v[0] > 0 and math.isnan(v[1])


def _agree(stacked: np.ndarray, by_sample: np.ndarray) -> None:
    """Same NaNs; elsewhere to 1e-9 of the series' largest value (samples at rounding level, v ~ ε² of
    its peak, differ as rounding does: the two orders of operations are equally right there)."""
    assert np.array_equal(np.isnan(stacked), np.isnan(by_sample))
    ok = ~np.isnan(by_sample)
    scale = float(np.max(np.abs(by_sample[ok]))) if ok.any() else 0.0
    assert np.all(np.abs(stacked[ok] - by_sample[ok]) <= 1e-9 * scale), float(np.max(np.abs(stacked[ok] - by_sample[ok])) / scale)


@pytest.mark.parametrize("weight", ["identity", "inertia", "scaled", "selection"])
def test_the_stacked_lyapunov_series_is_the_projectors_sample_by_sample(weight: str) -> None:
    # Random states, a NaN row, and the arm stretched straight (J_t singular: NaN under the
    # selection weight, whose W⁻¹ sees only the arm).
    model = load_model("paper")
    rng = np.random.default_rng(11)
    q = rng.uniform(-3, 3, (400, model.n))
    dq = rng.uniform(-2, 2, (400, model.n))
    dphi = rng.uniform(-1, 1, (400, model.n))
    q[5, 1] = np.nan
    q[7, 3:] = 0.0
    w = weight_by_name(weight)
    stacked, by_sample = lyapunov_series(model, w, q, dq, dphi), lyapunov_series_by_sample(model, w, q, dq, dphi)
    _agree(stacked, by_sample)
    assert np.isnan(stacked[5]) and np.isnan(stacked[7]) == (weight == "selection")
    assert np.all(np.abs(stacked - by_sample)[np.isfinite(by_sample)] <= 1e-9 * np.abs(by_sample)[np.isfinite(by_sample)])


@pytest.mark.parametrize(("scenario", "controller", "options"), [
    ("wall", "torque", {}),                        # self-motion at rounding level: v ~ 1e-14 J
    ("wall", "combined", {"weight": "selection"}),
    ("small-circle", "combined", {}),             # the scaled weight
])
def test_a_runs_lyapunov_series_is_the_projectors_sample_by_sample(scenario: str, controller: str, options: dict) -> None:
    r = run_scenario(scenario, controller, duration_s=1.0, **options)
    sc = r.scenario_record
    w = weight_by_name(sc.weight, **({"k": sc.k} if sc.weight == "scaled" else {}))
    _agree(r.v, lyapunov_series_by_sample(load_model("paper"), w, r.q, r.dq, r.dphi))


def test_the_lyapunov_series_names_a_weight_that_is_not_positive_definite_as_the_projector_does() -> None:
    model = load_model("paper")
    q = np.zeros((3, model.n))
    q[:, 3:] = 0.5
    with pytest.raises(Exception) as stacked:
        lyapunov_series(model, weight_by_name("scaled", k=1e-9), q, np.ones((3, model.n)), np.zeros((3, model.n)))
    with pytest.raises(Exception) as by_sample:
        lyapunov_series_by_sample(model, weight_by_name("scaled", k=1e-9), q, np.ones((3, model.n)), np.zeros((3, model.n)))
    assert type(stacked.value) is type(by_sample.value) and str(stacked.value) == str(by_sample.value)


def test_the_runners_running_sums_equal_the_metrics_of_its_full_rate_series() -> None:
    result = run_scenario("small-circle", "combined", duration_s=2.0, record_hz=1000.0)
    m = result.metrics
    assert len(result.t) == 2001  # every step, and the state after the last one
    assert m.aiae_m == pytest.approx(aiae(result.t, result.e), rel=1e-12)
    assert m.max_error_m == pytest.approx(float(np.max(np.hypot(*result.e.T))), rel=1e-12)
    assert m.final_error_m == pytest.approx(float(np.hypot(*result.e[-1])), rel=1e-12)
    assert m.platform_travel_m == pytest.approx(path_length(result.q[:, :2]), rel=1e-12)
    assert m.arm_displacement_rad == pytest.approx(float(np.linalg.norm(result.q[-1, 3:] - result.q[0, 3:])), rel=1e-12)


def test_the_wall_force_metric_is_the_largest_spring_force() -> None:
    result = run_scenario("wall", "velocity", duration_s=2.0, record_hz=1000.0)
    assert result.metrics.max_force_n == pytest.approx(float(np.max(result.force)), rel=0.01)
    assert result.metrics.max_force_n == result.metrics.max_wall_force_n > 10.0


def test_the_json_object_has_every_contract_field_in_order() -> None:
    out = run_scenario("large-circle", "combined", duration_s=0.5).to_json()
    assert tuple(out)[: len(JSON_FIELDS)] == JSON_FIELDS
    assert set(out) >= {name for name in Metrics.__dataclass_fields__}
