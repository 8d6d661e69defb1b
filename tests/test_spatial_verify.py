"""Verify on spatial robots: exact rational checks with rational axes and rotations, the speed
box from the description's velocity limits, and the command line."""

from __future__ import annotations

import json
import random
import subprocess
import sys
from fractions import Fraction

import numpy as np
import pytest

from numeric import load_model
from numeric.checks import run_checks
from numeric.exact_spatial import SpatialExactModel, rational_quaternion, rational_unit_vector
from numeric.joint_limits import position_ranges, speed_limits
from symbolic import load_robot
from symbolic.description.tree import quat_from_rpy, rotation_from_quat


def test_rational_axes_are_exactly_unit_and_close_to_the_file() -> None:
    rng = np.random.default_rng(2)
    for a in [*rng.normal(size=(200, 3)), (0.0, 0.0, 1.0), (0.0, 0.0, -1.0), (1.0, 0.0, 0.0), (0.0, -1.0, 0.0)]:
        u = np.asarray(a) / np.linalg.norm(a)
        r = rational_unit_vector(u)
        assert sum(v * v for v in r) == 1
        assert np.abs(np.array([float(v) for v in r]) - u).max() < 2e-12


def test_rational_rotations_are_exactly_orthogonal_and_close_to_the_file() -> None:
    rng = np.random.default_rng(3)
    for rpy in [*rng.uniform(-np.pi, np.pi, (200, 3)), (0.0, 0.0, 0.0), (-np.pi / 2, 0.0, 0.0), (np.pi, 0.0, np.pi / 2)]:
        quat = quat_from_rpy(*rpy)
        R = rational_quaternion(quat)
        for i in range(3):
            for j in range(3):
                assert sum(R[k][i] * R[k][j] for k in range(3)) == (1 if i == j else 0)
        assert np.abs(np.array(R, dtype=float) - rotation_from_quat(quat)).max() < 2e-12


@pytest.mark.parametrize("robot", ["panda-on-base", "ur5-on-base", "kinova-on-base"])
def test_exact_model_is_within_the_rationalisation_of_the_generated_code(robot: str) -> None:
    spec = load_robot(robot)
    em, model = SpatialExactModel(spec), load_model(robot)
    rng = random.Random(1)
    for _ in range(3):
        t = [Fraction(rng.randint(-9, 9), rng.randint(1, 9)) for _ in range(spec.n)]
        dq = [Fraction(rng.randint(-4, 4), 4) for _ in range(spec.n)]
        ev = em.evaluate(t, dq, ("H", "J", "Cdq", "g", "x", "Jdotdq"))
        terms = model.terms(np.array(em.float_state(t)), np.array([float(v) for v in dq]))
        for name, value in zip(("H", "Cdq", "g", "x", "J", "Jdotdq"), terms):
            exact = np.array(ev[name], dtype=float).reshape(value.shape)
            assert np.abs(exact - value).max() <= 1e-10 * max(1.0, np.abs(value).max()), name


def test_exact_checks_of_a_spatial_robot_hold_exactly_and_fail_with_exact_witnesses() -> None:
    results = run_checks(load_model("ur5-on-base"), methods=("exact",), exact_states=3)
    assert results and all(r.passed for r in results), [r.name for r in results if not r.passed]
    holds = [r for r in results if r.expect == "holds"]
    fails = [r for r in results if r.expect == "fails"]
    assert holds and all(r.max_residual == 0 for r in holds)
    assert fails and all(r.max_residual > 0 for r in fails)
    assert {r.name for r in holds if r.weight == "selection"} >= {"dynamic_consistency", "subsystem_separation"}


def test_speed_box_and_ranges_come_from_the_description() -> None:
    spec = load_robot("panda-on-base")
    box = speed_limits(spec, 1.0)
    names = spec.joint_names
    assert box[names.index("base_x")] == 1.1 and box[names.index("base_yaw")] == 2.0  # [base] max_speed, max_yaw_rate
    assert box[names.index("panda_joint1")] == pytest.approx(2.175)  # the URDF's <limit velocity>
    lo, hi = position_ranges(spec)
    assert (lo[names.index("panda_joint4")], hi[names.index("panda_joint4")]) == pytest.approx((-3.0718, -0.0698))


def test_verify_command_on_a_spatial_robot_passes_with_json() -> None:
    done = subprocess.run(
        [sys.executable, "-m", "sim.cli", "verify", "--robot", "ur5-on-base", "--json", "--samples", "300",
         "--lyapunov-states", "50"],
        capture_output=True, text=True, timeout=600,
    )
    assert done.returncode == 0, done.stderr[-3000:]
    doc = json.loads(done.stdout)
    assert doc["robot"] == "ur5-on-base" and doc["passed"] is True
    methods = {c["method"] for c in doc["checks"]}
    assert methods == {"symbolic", "exact", "float"}
    assert doc["lyapunov"]["inertia"]["kn_bound_full"] > 0
    assert doc["proofs"] == [] and "proofs run on planar robots" in done.stderr
