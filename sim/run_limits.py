"""What one run may cost, checked before it starts: :data:`MAX_PHYSICS_STEPS` and :data:`MAX_RUN_BYTES`.

A run of ``duration_s`` T at ``rate_hz`` f with ``substeps`` s takes N = round(T f) control
steps of s physics steps each, and preallocates before its first step

* its reference: t, r, ṙ, r̈ at every control step and their stacked copy for the generated
  loop, :data:`REFERENCE_FLOATS` floats a control step (:func:`sim.runner.run_scenario`);
* its recorded series, :func:`sample_floats` (11 + 4n) floats a sample
  (:class:`sim.loops.Recorder`), one sample every :func:`record_every` control steps;
* the platform command's delay line, one 3-vector a delayed command sample
  (:class:`sim.servo.CommandPath`), :data:`DELAY_SAMPLE_BYTES` each.

Both limits are far above what the paper's runs use (the longest, ``segment-force``, takes
1.01·10⁵ steps and ~40 MB) and far below what would hang a machine or exhaust its memory:
a value that would pass them is refused with a message naming the option, the cost and the
limit, before any model is loaded or compiled.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING, Any, Mapping

import numpy as np

from symbolic.errors import ScenarioError

if TYPE_CHECKING:  # pragma: no cover
    from symbolic.robot import RobotSpec

    from .scenarios import Scenario

__all__ = [
    "DELAY_SAMPLE_BYTES",
    "MAX_PHYSICS_STEPS",
    "MAX_RUN_BYTES",
    "REFERENCE_FLOATS",
    "check_run",
    "check_size",
    "control_steps",
    "record_every",
    "run_bytes",
    "sample_floats",
]

#: Physics steps one run may take (control steps × substeps): a MuJoCo step of the paper's robot
#: takes ~20 µs, so 10⁸ steps are about half an hour; the paper's longest run takes 1.01·10⁵.
MAX_PHYSICS_STEPS = 10**8

#: Bytes one run may preallocate (reference, recorded series, delay line): 1 GiB. At 1 kHz and
#: the default recording that is ~10⁷ control steps (~3 h simulated).
MAX_RUN_BYTES = 2**30

#: Floats of reference a control step: its time, r, ṙ, r̈ (2 each) and their (N, 6) stacked copy.
REFERENCE_FLOATS = 13

#: Bytes of one delayed platform command: a NumPy 3-vector (its 24 bytes of data and its header).
DELAY_SAMPLE_BYTES = 128

#: Runs of up to this many control steps record every step by default; longer ones at 200 Hz.
RECORD_EVERY_STEP_UP_TO = 10_000
DEFAULT_RECORD_HZ = 200.0

#: Options whose values :func:`check_run` checks (the run options of :func:`sim.runner.run_scenario`).
_BACKENDS = ("auto", "generated", "numpy")
_LOOPS = ("auto", "native", "python")


def _name(labels: Mapping[str, str] | None, key: str) -> str:
    return labels.get(key, key) if labels else key


def sample_floats(n: int, m: int = 2, nv: int = 3) -> int:
    """Floats of one recorded sample on a robot of n joints (:data:`sim.loops.Recorder.KEYS`).

    t and the force (1 each), x, r, e (m each: 2 on the planar robot), the platform command (nv:
    3), and q, q̇, the actuation and φ̇ (n each).
    """
    return 2 + 3 * m + nv + 4 * n


def control_steps(scenario: Scenario) -> int:
    """N = round(duration_s × rate_hz), the run's control steps (call :func:`check_size` first)."""
    return int(round(scenario.duration_s * scenario.rate_hz))


def _command_every(scenario: Scenario) -> float:
    rate = scenario.servo.command_rate_hz
    return 1.0 if rate is None else scenario.rate_hz / rate


def check_size(scenario: Scenario, labels: Mapping[str, str] | None = None, duration: str | None = None) -> None:
    """Refuse a scenario whose run would take more than :data:`MAX_PHYSICS_STEPS` or preallocate
    more than :data:`MAX_RUN_BYTES` for its reference and delay line, or that takes no step.

    Also refuses a platform command rate that does not divide the control rate a whole number
    of times, and a command delay longer than the run's command samples (it would never end).

    Args:
        scenario: the scenario with its options applied (its values each already valid).
        labels: option name → the name to print (the command line's flags); default the names.
        duration: how to name the duration when it was not given but derived (by apply_options).

    Raises:
        ScenarioError: naming the options, the cost and the limit.
    """
    d_name = duration or _name(labels, "duration_s")
    r_name, s_name = _name(labels, "rate_hz"), _name(labels, "substeps")
    T, f, s = scenario.duration_s, scenario.rate_hz, scenario.substeps
    if s > MAX_PHYSICS_STEPS:
        raise ScenarioError(f"option {s_name} must be an integer from 1 to {MAX_PHYSICS_STEPS:.0e} "
                            f"(the physics steps one run may take), got {s}")
    control = T * f  # a float, inf when the product overflows: compared before any int()
    if not control * s <= MAX_PHYSICS_STEPS:
        raise ScenarioError(
            f"options {d_name} {T:g} s × {r_name} {f:g} Hz × {s_name} {s} = {control * s:.3g} physics steps; a run may "
            f"take at most {MAX_PHYSICS_STEPS:.0e} (about half an hour of MuJoCo); shorten the run or lower the rate"
        )
    steps = control_steps(scenario)
    if steps < 1:
        raise ScenarioError(f"option {d_name}: {T:g} s is shorter than one control period at {f:g} Hz "
                            f"({1 / f:g} s; options {d_name} and {r_name}); a run takes at least one step")
    every = _command_every(scenario)
    rate_name = _name(labels, "servo_command_rate_hz")
    if not (math.isfinite(every) and every >= 0.5 and abs(every - round(every)) <= 1e-9):
        raise ScenarioError(f"option {rate_name} {scenario.servo.command_rate_hz:g} Hz must divide the control rate "
                            f"{f:g} Hz a whole number of times (e.g. {f:g}, {f / 2:g}, {f / 10:g} Hz)")
    samples = steps // int(round(every))
    delay = scenario.servo.delay_steps
    if delay > samples:
        raise ScenarioError(f"option {_name(labels, 'servo_delay_steps')} must be an integer from 0 to {samples} "
                            f"(the run's command samples: the platform would never get a command), got {delay}")
    need = run_bytes(scenario)
    if need > MAX_RUN_BYTES:
        raise ScenarioError(
            f"options {d_name} {T:g} s × {r_name} {f:g} Hz = {steps} control steps, whose reference alone takes "
            f"{need / 2**30:.3g} GiB; a run may preallocate at most {MAX_RUN_BYTES / 2**30:g} GiB "
            f"(about {MAX_RUN_BYTES // (8 * REFERENCE_FLOATS):.2e} control steps)"
        )


def record_every(scenario: Scenario, record_hz: float | None = None) -> int:
    """Control steps between recorded samples: ``rate_hz / record_hz``, rounded.

    ``record_hz`` None: every step for runs of up to :data:`RECORD_EVERY_STEP_UP_TO` steps,
    else :data:`DEFAULT_RECORD_HZ` (or the control rate, if lower). Call :func:`check_run`
    first: it checks that ``record_hz`` lies between 1 / duration_s and rate_hz.
    """
    if record_hz is None:
        if control_steps(scenario) <= RECORD_EVERY_STEP_UP_TO:
            return 1
        record_hz = min(DEFAULT_RECORD_HZ, scenario.rate_hz)
    return max(1, int(round(scenario.rate_hz / float(record_hz))))


def run_bytes(scenario: Scenario, n: int | None = None, every: int | None = None, m: int = 2, nv: int = 3) -> int:
    """Bytes a run preallocates: its reference, delay line and (given n and every) recording.

    ``m`` and ``nv`` are the task's and the velocity joints' counts (the planar robot's 2 and 3 by
    default): a task of m entries takes 1 + 6 m reference floats a step (:data:`REFERENCE_FLOATS` at m = 2).
    """
    steps = control_steps(scenario)
    reference = REFERENCE_FLOATS + 6 * (m - 2)
    out = (steps + 1) * 8 * reference + scenario.servo.delay_steps * (DELAY_SAMPLE_BYTES + 8 * (nv - 3))
    if n is not None and every is not None:
        out += (steps // every + 2) * 8 * sample_floats(n, m, nv)
    return out


def _finite(value: Any) -> bool:
    return isinstance(value, (int, float, np.integer, np.floating)) and not isinstance(value, bool) and math.isfinite(value)


def check_run(scenario: Scenario, spec: RobotSpec, run: Mapping[str, Any], labels: Mapping[str, str] | None = None) -> None:
    """Check the run options of :func:`sim.runner.run_scenario` and the run's whole memory.

    ``record_hz`` in [1 / duration_s, rate_hz] (no sample between control steps, at least one
    after the first), ``mass_scale`` finite > 0, ``damping`` finite >= 0, ``max_condition``
    finite > 1, ``backend`` one of auto, generated, numpy, ``loop`` one of auto, native, python, ``q0`` n finite numbers, the
    scenario's force points on the robot; then reference, recording and delay line within
    :data:`MAX_RUN_BYTES`.

    Args:
        scenario: the scenario with its options applied (:func:`sim.scenarios.apply_options`).
        spec: the robot it runs on.
        run: the run options (None values mean the default).
        labels: option name → the name to print (the command line's flags); default the names.

    Raises:
        ScenarioError: the first bad value, naming the option and what would be valid.
    """
    name = {key: _name(labels, key) for key in ("record_hz", "mass_scale", "damping", "max_condition", "backend", "loop",
                                                 "q0", "force_point", "duration_s", "rate_hz")}
    T, f = scenario.duration_s, scenario.rate_hz
    record_hz = run.get("record_hz")
    if record_hz is not None and not (_finite(record_hz) and 1.0 / T <= record_hz <= f):
        raise ScenarioError(
            f"option {name['record_hz']} must be a number from 1 / {name['duration_s']} = {1.0 / T:.3g} Hz "
            f"to {name['rate_hz']} = {f:g} Hz (a sample at most every control step, one at least after the first), "
            f"got {record_hz!r}"
        )
    mass_scale = run.get("mass_scale")
    if mass_scale is not None and not (_finite(mass_scale) and mass_scale > 0):
        raise ScenarioError(f"option {name['mass_scale']} must be a finite number > 0 (1 = the true model), got {mass_scale!r}")
    damping = run.get("damping")
    if damping is not None and not (_finite(damping) and damping >= 0):
        raise ScenarioError(f"option {name['damping']} must be a finite number >= 0 (the damped inverse's λ), got {damping!r}")
    limit = run.get("max_condition")
    if limit is not None and not (_finite(limit) and limit > 1):
        raise ScenarioError(f"option {name['max_condition']} must be a finite number > 1 (a condition number), got {limit!r}")
    backend = run.get("backend")
    if backend is not None and backend not in _BACKENDS:
        raise ScenarioError(f"option {name['backend']} must be one of {', '.join(_BACKENDS)}, got {backend!r}")
    loop = run.get("loop")
    if loop is not None and loop not in _LOOPS:
        raise ScenarioError(f"option {name['loop']} must be one of {', '.join(_LOOPS)}, got {loop!r}")
    q0 = run.get("q0")
    if q0 is not None:
        try:
            q = np.asarray(q0, dtype=float)
        except (TypeError, ValueError):
            q = np.full(0, np.nan)
        if q.shape != (spec.n,) or not np.isfinite(q).all():
            raise ScenarioError(f"option {name['q0']} must be {spec.n} finite numbers (robot {spec.name!r}), got {q0!r}")
    points: tuple[str, ...] = ("platform", "tool") + tuple(f"seg{i}" for i in range(1, spec.nt + 1))
    spatial = getattr(spec, "kind", None) == "spatial"
    if spatial and scenario.forces:
        from .spatial_robot import force_points

        points = tuple(force_points(spec))  # type: ignore[arg-type]
    for force in scenario.forces:
        if force.point not in points:
            if spatial:
                raise ScenarioError(f"option {name['force_point']}: {force.point[:40]!r} is not on robot {spec.name!r}; "
                                    f"valid: platform, tool, seg1 ... seg{spec.nt} or a body of its description "
                                    f"({', '.join(points[2 + spec.nt:][:20])})")
            shown = force.point if len(force.point) <= 40 else force.point[:40] + "…"
            raise ScenarioError(f"option {name['force_point']}: {shown!r} is not on robot {spec.name!r} "
                                f"({spec.nt} arm links); valid: {', '.join(points)}")
    every = record_every(scenario, None if record_hz is None else float(record_hz))
    need = run_bytes(scenario, spec.n, every, spec.m, spec.nv)
    if need > MAX_RUN_BYTES:
        raise ScenarioError(
            f"the run would preallocate {need / 2**30:.3g} GiB ({control_steps(scenario)} control steps, a sample "
            f"every {every} on a robot of {spec.n} joints); a run may preallocate at most {MAX_RUN_BYTES / 2**30:g} GiB: "
            f"shorten it ({name['duration_s']}) or record less often ({name['record_hz']})"
        )
