"""The sensitivity sweeps: the q̈_vc = q̈_v mismatch measure and where the summary says the assumption fails."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from sim import sensitivity
from sim.runner import run_scenario


@pytest.fixture(scope="module")
def base():
    return run_scenario("slow-circle", "combined", duration_s=0.3)


def _with_platform(result, factor):
    """The run with the platform's velocity replaced by ``factor`` × its command (accelerations alike)."""
    dq = result.dq.copy()
    dq[:, :2] = factor * result.platform_command[:, :2]
    return dataclasses.replace(result, dq=dq)


def test_mismatch_is_zero_when_the_platform_follows_its_command_exactly(base):
    assert sensitivity.acceleration_mismatch(_with_platform(base, 1.0)) == 0.0
    assert sensitivity.velocity_mismatch(_with_platform(base, 1.0)) == 0.0


def test_mismatch_of_a_platform_that_does_90_percent_of_its_command_is_a_tenth(base):
    # q̈_v = 0.9 q̈_vc  =>  |q̈_v − q̈_vc| / |q̈_vc| = 0.1 at every sample, so also in the rms.
    assert sensitivity.acceleration_mismatch(_with_platform(base, 0.9)) == pytest.approx(0.1, rel=1e-9)
    assert sensitivity.velocity_mismatch(_with_platform(base, 0.9)) == pytest.approx(0.1, rel=1e-9)


def test_the_real_platform_lags_its_command_a_little(base):
    mu = sensitivity.acceleration_mismatch(base)
    assert 0 < mu < sensitivity.ASSUMPTION_TOL


def test_summary_names_the_stiffest_bandwidth_where_the_assumption_fails(base):
    runs = {f"sensitivity/bandwidth/slow-circle/{bw:g}Hz": _with_platform(base, f)
            for bw, f in ((100.0, 0.99), (10.0, 0.95), (3.0, 0.8), (1.0, 0.5))}
    runs.update({f"sensitivity/delay/slow-circle/{d}": _with_platform(base, f) for d, f in ((0, 0.99), (5, 0.85))})
    s = sensitivity.summarise(runs)
    lim = s["limits"]["slow-circle"]
    assert lim["assumption_first_fails_hz"] == 3.0
    assert lim["assumption_first_fails_delay_steps"] == 5
    assert [r["servo_hz"] for r in s["bandwidth"]["slow-circle"]] == [1.0, 3.0, 10.0, 100.0]


def test_mass_rows_are_relative_to_the_true_model(base):
    runs = {f"sensitivity/mass/slow-circle/combined/{s:g}": base for s in (0.8, 1.0)}
    rows = sensitivity.summarise(runs)["mass"]["slow-circle/combined"]
    assert [r["aiae_vs_true_model"] for r in rows] == [1.0, 1.0]


def test_quick_sweeps_are_a_subset_and_short():
    full, quick = sensitivity.tasks(False), sensitivity.tasks(True)
    assert {s.key for s in quick} <= {s.key for s in full}
    assert all(dict(s.options)["duration_s"] <= 2.0 for s in quick)
    assert np.all(np.diff(sensitivity.SERVO_BANDWIDTHS_HZ) > 0)
