"""The repulsive velocity of Section 5.2.1: its sign, its continuity, and what it does in the loop."""

from __future__ import annotations

import numpy as np
import pytest

from numeric import load_model
from numeric.control_laws import Gains, Reference
from numeric.controllers import CombinedController
from numeric.obstacle_avoidance import null_space_velocity, repulsive_velocity, sonar_obstacle_vectors
from symbolic.errors import GainError, StateError

K_S, D_SO = 0.4, 0.8


def closest_only(d0: np.ndarray) -> np.ndarray:
    """What the paper warns against: the repulsion of the closest obstacle alone."""
    i = int(np.argmin(np.hypot(d0[:, 0], d0[:, 1])))
    return repulsive_velocity(d0[i : i + 1], D_SO, K_S)


def test_repulsion_points_from_the_obstacle_to_the_platform_with_the_papers_magnitude() -> None:
    rng = np.random.default_rng(1)
    for _ in range(50):
        d = rng.uniform(0.05, D_SO) * (lambda a: np.array([np.cos(a), np.sin(a)]))(rng.uniform(-np.pi, np.pi))
        v = repulsive_velocity(d[None, :], D_SO, K_S)
        dist = np.linalg.norm(d)
        # Anti-parallel to d_0 (which points at the obstacle): the minus sign repels.
        assert np.dot(v, d) < 0 and abs(v[0] * d[1] - v[1] * d[0]) <= 1e-14 * np.linalg.norm(v) * dist
        assert np.linalg.norm(v) == pytest.approx(K_S * (D_SO / dist - 1), rel=1e-14)


def test_obstacles_outside_the_sphere_or_unseen_contribute_nothing() -> None:
    d0 = np.array([[D_SO, 0.0], [0.0, 2.0], [np.inf, np.inf]])
    assert np.array_equal(repulsive_velocity(d0, D_SO, K_S), np.zeros(2))
    assert np.array_equal(repulsive_velocity(np.zeros((0, 2)), D_SO, K_S), np.zeros(2))


def test_repulsion_is_the_weighted_sum_over_every_obstacle_inside() -> None:
    rng = np.random.default_rng(2)
    d0 = rng.uniform(-0.7, 0.7, (6, 2))
    w = rng.uniform(0, 2, 6)
    singles = sum(w[i] * repulsive_velocity(d0[i : i + 1], D_SO, K_S) for i in range(6))
    assert np.allclose(repulsive_velocity(d0, D_SO, K_S, weights=w), singles, rtol=1e-13, atol=0)
    radii = rng.uniform(0.3, 1.0, 6)
    per_obstacle = sum(repulsive_velocity(d0[i : i + 1], radii[i], K_S) for i in range(6))
    assert np.allclose(repulsive_velocity(d0, radii, K_S), per_obstacle, rtol=1e-13, atol=0)


def _largest_jump(path: np.ndarray, field) -> float:
    values = np.array([field(d0) for d0 in path])
    return float(np.abs(np.diff(values, axis=0)).max())


def test_repulsion_is_continuous_when_obstacles_enter_leave_and_swap_closeness() -> None:
    """Along a path where one obstacle crosses the sphere's boundary both ways and two obstacles
    swap which is closer, successive values differ by O(step); the closest-only repulsion jumps."""
    s = np.linspace(0.0, 1.0, 20001)
    step = s[1] - s[0]
    a = np.stack([0.3 + 0.2 * np.cos(2 * np.pi * s), 0.15 + 0.0 * s], axis=1)  # distance 0.1 … 0.5
    b = np.stack([-0.35 + 0.0 * s, -0.2 + 0.2 * np.sin(2 * np.pi * s)], axis=1)
    c = np.stack([0.9 - 0.3 * np.sin(np.pi * s), 0.1 + 0.0 * s], axis=1)  # in and out of the sphere
    path = np.stack([a, b, c], axis=1)
    da = np.hypot(a[:, 0], a[:, 1])
    db = np.hypot(b[:, 0], b[:, 1])
    dc = np.hypot(c[:, 0], c[:, 1])
    assert np.any(np.diff(np.sign(da - db)) != 0), "the path must swap the two obstacles' closeness"
    assert dc.min() < D_SO < dc.max(), "the path must take an obstacle across the sphere's boundary"
    # |∂v/∂d| ≤ K_s d_so / d_min² per obstacle, and each moves at most 2π·0.2 per unit s.
    lipschitz = 3 * K_S * D_SO / min(da.min(), db.min(), dc.min()) ** 2 * 2 * np.pi * 0.2
    assert _largest_jump(path, lambda d0: repulsive_velocity(d0, D_SO, K_S)) <= lipschitz * step
    assert _largest_jump(path, closest_only) > 100 * lipschitz * step, "the closest-only field should jump"


def test_repulsion_vanishes_linearly_at_the_sphere_of_influence() -> None:
    for delta in (1e-3, 1e-6, 1e-9):
        inside = repulsive_velocity(np.array([[D_SO - delta, 0.0]]), D_SO, K_S)
        assert np.linalg.norm(inside) == pytest.approx(K_S * delta / (D_SO - delta), rel=1e-6)
        assert np.array_equal(repulsive_velocity(np.array([[D_SO + delta, 0.0]]), D_SO, K_S), np.zeros(2))


def test_sonar_ranges_become_world_frame_vectors_along_each_beam() -> None:
    angles = np.deg2rad([0.0, 90.0, 180.0])
    d0 = sonar_obstacle_vectors(np.array([0.5, np.inf, 0.2]), angles, np.deg2rad(30.0))
    assert np.allclose(d0[0], 0.5 * np.array([np.cos(np.pi / 6), np.sin(np.pi / 6)]), rtol=0, atol=1e-15)
    assert np.all(np.isinf(d0[1]))
    assert np.allclose(d0[2], 0.2 * np.array([np.cos(7 * np.pi / 6), np.sin(7 * np.pi / 6)]), rtol=0, atol=1e-15)
    v = repulsive_velocity(d0, D_SO, K_S)
    assert np.isfinite(v).all()


def test_null_space_velocity_sets_the_platform_translation_only() -> None:
    base = np.arange(7.0)
    phi = null_space_velocity(7, [0.5, -0.25], base)
    assert np.array_equal(phi, base + np.array([0.5, -0.25, 0, 0, 0, 0, 0]))
    assert np.array_equal(base, np.arange(7.0)), "the base must not be modified in place"


@pytest.mark.parametrize(("call", "error", "needle"), [
    (lambda: repulsive_velocity(np.zeros((2, 3)), D_SO, K_S), StateError, "(k, 2)"),
    (lambda: repulsive_velocity(np.array([[np.nan, 0.1]]), D_SO, K_S), StateError, "NaN"),
    (lambda: repulsive_velocity(np.array([[0.0, 0.0]]), D_SO, K_S), StateError, "zero distance"),
    (lambda: repulsive_velocity(np.array([[0.1, 0.0]]), 0.0, K_S), StateError, "influence"),
    (lambda: repulsive_velocity(np.array([[0.1, 0.0]]), [1.0, 2.0], K_S), StateError, "one per obstacle"),
    (lambda: repulsive_velocity(np.array([[0.1, 0.0]]), D_SO, -1.0), GainError, "K_s"),
    (lambda: repulsive_velocity(np.array([[0.1, 0.0]]), D_SO, K_S, weights=[-1.0]), GainError, "weights"),
    (lambda: sonar_obstacle_vectors([-0.1], [0.0], 0.0), StateError, "ranges"),
    (lambda: sonar_obstacle_vectors([0.1, 0.2], [0.0], 0.0), StateError, "one length"),
    (lambda: null_space_velocity(7, [0.1, 0.2, 0.3]), StateError, "platform_xy"),
])
def test_bad_inputs_raise_naming_what_is_wrong(call, error, needle: str) -> None:
    with pytest.raises(error, match=__import__("re").escape(needle)):
        call()


def test_sensed_obstacle_pushes_the_platform_away_without_disturbing_the_task() -> None:
    """Combined control, ideal platform, a static obstacle 0.3 m from the platform: the repulsion
    feeds φ̇ (Eq. 8) and the platform retreats, while the tool holds its point (J N = 0)."""
    import scipy.linalg

    from numeric.oracles import PinocchioOracle

    model = load_model("paper")
    n, nv = model.n, model.nv
    oracle = PinocchioOracle("paper")
    q0 = np.array([0.0, 0.0, 0.0, 0.5, 0.8, 0.6, 0.4])
    obstacle = np.array([0.0, 0.3])
    gains = Gains(kp=400.0, kd=40.0, kn=5.0)
    ctrl = CombinedController(model, "scaled", gains, backend="generated")
    r = model.x(q0)

    def f(t: float, y: np.ndarray) -> np.ndarray:
        q, dq, dq_c = y[:n], y[n : 2 * n], y[2 * n :]
        dphi = null_space_velocity(n, repulsive_velocity((obstacle - q[:2])[None, :], D_SO, K_S))
        cmd = ctrl.command(q, dq, dq_c, Reference(r, np.zeros(2), np.zeros(2), dphi))
        H, Cdq, g, *_ = oracle.terms(q, dq)
        ddq_t = np.linalg.solve(H[nv:, nv:], cmd.tau[nv:] - Cdq[nv:] - g[nv:] - H[nv:, :nv] @ cmd.ddq_c[:nv])
        return np.concatenate([dq, cmd.ddq_c[:nv], ddq_t, cmd.ddq_c])

    h, y = 1e-3, np.zeros(3 * n)
    y[:n] = q0
    for k in range(800):
        k1 = f(k * h, y)
        k2 = f(k * h, y + h / 2 * k1)
        k3 = f(k * h, y + h / 2 * k2)
        k4 = f(k * h, y + h * k3)
        y = y + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
    gap0 = np.linalg.norm(obstacle - q0[:2])
    gap = np.linalg.norm(obstacle - y[:2])
    assert gap > gap0 + 0.01, f"the platform did not retreat (gap {gap0:.3f} → {gap:.3f} m)"
    assert np.linalg.norm(model.x(y[:n]) - r) < 1e-9, "the null-space motion moved the tool"
    assert scipy.linalg.norm(y[n : n + nv] - y[2 * n : 2 * n + nv]) < 1e-9
