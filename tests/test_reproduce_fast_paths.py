"""What makes ``reproduce`` quicker gives what the slow way gave: runs made once for two keys, the
post-processing side by side in forked processes, Eq. 19 only where it is compared."""

from __future__ import annotations

import numpy as np
import pytest

import sim.runset as runset
from numeric import load_model
from sim.analysis import force_from_error
from sim.reproduce import _side_by_side
from sim.runset import RunFailure, RunSpec, run_all
from sim.scenarios import get_scenario


def test_a_run_asked_for_under_two_keys_is_made_once_and_each_key_gets_it_with_its_own_options(monkeypatch):
    made = []
    real = runset.run_one

    def counting(spec):  # type: ignore[no-untyped-def]
        made.append(spec.key)
        return real(spec)

    monkeypatch.setattr(runset, "run_one", counting)
    default_hz = get_scenario("slow-circle").servo.bandwidth_hz
    specs = [
        RunSpec.make("a", "slow-circle", "combined", duration_s=0.05),
        # The same run: the true model's mass scale and the scenario's own servo bandwidth.
        RunSpec.make("b", "slow-circle", "combined", duration_s=0.05, mass_scale=1.0, servo_bandwidth_hz=default_hz),
        RunSpec.make("c", "slow-circle", "combined", duration_s=0.05, mass_scale=1.1),  # another run
        RunSpec.make("d", "slow-circle", "torque", duration_s=0.05),  # another controller
    ]
    results, walls = run_all(specs, workers=1)
    assert sorted(made) == ["a", "c", "d"] and list(results) == ["a", "b", "c", "d"]
    a, b, c = results["a"], results["b"], results["c"]
    for name in ("t", "q", "dq", "e", "v", "platform_command"):
        assert np.array_equal(getattr(a, name), getattr(b, name))
    assert a.metrics == b.metrics and walls["a"] == walls["b"]
    assert b.options == {"duration_s": 0.05, "mass_scale": 1.0, "servo_bandwidth_hz": default_hz} and a.options == {"duration_s": 0.05}
    assert not np.array_equal(a.q, c.q)


def test_a_failed_run_made_for_two_keys_fails_under_each_key(monkeypatch):
    monkeypatch.setattr(runset, "run_one", lambda spec: (spec.key, RunFailure(spec.key, "boom"), 0.0))
    specs = [RunSpec.make("x", "wall", "combined"), RunSpec.make("y", "wall", "combined", mass_scale=1.0)]
    results, _ = run_all(specs, workers=1)
    assert results["x"] == RunFailure("x", "boom") and results["y"] == RunFailure("y", "boom")


def test_runs_on_another_robot_or_with_refused_options_are_never_merged(monkeypatch):
    made = []
    monkeypatch.setattr(runset, "run_one", lambda spec: (made.append(spec.key), (spec.key, RunFailure(spec.key, "x"), 0.0))[1])
    run_all([RunSpec.make("p", "wall", "combined"), RunSpec.make("s", "wall", "combined").on("panda"),
             RunSpec.make("bad1", "wall", "combined", kp=-1.0), RunSpec.make("bad2", "wall", "combined", kp=-1.0)], workers=1)
    assert sorted(made) == ["bad1", "bad2", "p", "s"]


def _square(x: int) -> int:
    return x * x


def _fail() -> None:
    raise ValueError("a job's own error")


def test_side_by_side_gives_what_one_after_another_gives_and_raises_what_a_job_raises():
    import functools

    jobs = [functools.partial(_square, i) for i in range(5)]
    assert _side_by_side(jobs, 2, lambda: "here") == ["here", 0, 1, 4, 9, 16]
    assert _side_by_side(jobs, 1, lambda: "here") == ["here", 0, 1, 4, 9, 16]
    with pytest.raises(ValueError, match="a job's own error"):
        _side_by_side([_fail, functools.partial(_square, 2)], 2, lambda: None)


def test_eq19_at_chosen_samples_is_the_full_series_at_them():
    model = load_model("paper")
    rng = np.random.default_rng(5)
    t = np.arange(200) * 1e-3
    q = np.tile([0.0, 0.0, 0.0, 0.5, 0.6, 0.4, 0.3], (200, 1)) + rng.normal(scale=1e-3, size=(200, 7))
    e = np.cumsum(rng.normal(scale=1e-5, size=(200, 2)), axis=0)
    idx = np.flatnonzero(rng.uniform(size=200) > 0.7)
    full = force_from_error(model, t, q, e, 1000.0, 160.0)
    assert np.array_equal(force_from_error(model, t, q, e, 1000.0, 160.0, at=idx), full[idx])
