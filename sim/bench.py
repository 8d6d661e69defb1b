"""Speed figures of the simulation issue, each beside its baseline in one run.

Not tests: timings on a shared machine are noisy, so the runs are interleaved (load falls on
every side alike) and medians are reported. ``combined-control bench`` prints them.
"""

from __future__ import annotations

import statistics
import time
from typing import Any

import mujoco

__all__ = ["bench_sim_realtime"]

#: The issue's target for ``sim_realtime_factor``.
TARGET_REALTIME_FACTOR = 100.0


def _physics_only(plant: Any, steps: int) -> float:
    """Wall seconds of the same number of bare physics steps (mj_step2 + mj_step1) on the plant."""
    model, data = plant.model, plant.data
    step1, step2 = mujoco.mj_step1, mujoco.mj_step2
    start = time.perf_counter()
    for _ in range(steps):
        step2(model, data)
        step1(model, data)
    return time.perf_counter() - start


def bench_sim_realtime(robot: str = "paper", duration_s: float = 10.0, repeats: int = 5) -> dict[str, Any]:
    """``sim_realtime_factor``: simulated seconds per wall second, ``large-circle`` with combined control at 1 kHz.

    Side by side in one run, interleaved, medians over ``repeats``:

    * ``generated``: the runner's loop with the whole combined law as generated C (the default);
    * ``numpy``: the same run with the controller's NumPy law;
    * ``physics_only``: bare MuJoCo steps of the same plant, no controller, no Python glue:
      the ceiling any loop could reach;
    * ``loop_us_per_step`` and ``physics_us_per_step``: what one control period costs.

    Args:
        robot: a shipped robot's name or a robot file's path.
        duration_s: simulated seconds per run.
        repeats: runs per side.
    """
    from symbolic.robot import load_robot

    from .plant import Plant
    from .runner import run_scenario
    from .scenarios import initial_configuration

    spec = load_robot(robot)
    q0 = initial_configuration(spec)
    plant = Plant(spec, q0=q0)  # the combined controller's plant: servoed platform, torque arm
    steps = int(round(duration_s * 1000))
    gen: list[float] = []
    num: list[float] = []
    phys: list[float] = []
    for _ in range(repeats):
        r = run_scenario("large-circle", "combined", robot, duration_s=duration_s, rate_hz=1000.0, record_hz=50.0)
        gen.append(r.realtime_factor)
        r_np = run_scenario("large-circle", "combined", robot, duration_s=duration_s / 5, rate_hz=1000.0, record_hz=50.0,
                            backend="numpy")
        num.append(r_np.realtime_factor)
        plant.reset(q0)
        phys.append(duration_s / _physics_only(plant, steps))
    g, n, p = statistics.median(gen), statistics.median(num), statistics.median(phys)
    return {
        "generated": g,
        "numpy": n,
        "physics_only": p,
        "loop_us_per_step": 1e3 / g,
        "physics_us_per_step": 1e3 / p,
        "generated_over_physics": g / p,
        "target": f"generated >= {TARGET_REALTIME_FACTOR:g}",
        "meets_target": bool(g >= TARGET_REALTIME_FACTOR),
        "runs": {"generated": gen, "numpy": num, "physics_only": phys},
        "duration_s": duration_s,
        "repeats": repeats,
    }


if __name__ == "__main__":  # pragma: no cover
    import json

    print(json.dumps(bench_sim_realtime(), indent=1))
