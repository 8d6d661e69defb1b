"""Options of a scenario: :func:`apply_options` returns the record with values changed.

Every value a :class:`sim.scenarios.Scenario` holds can be changed by name, with checks that name
the option and what would be valid; nothing is clipped or silently ignored. What the run would
cost is checked too (:func:`sim.run_limits.check_size`: physics steps and preallocated memory),
so a value that would hang the machine or exhaust its memory is refused before any work.

Messages name the option as the caller knows it: the Python name (``duration_s``) by default,
or through ``labels`` (the command line passes its flags: ``--duration``).
"""

from __future__ import annotations

import math
from dataclasses import fields, replace
from typing import Any, Callable, Mapping

import numpy as np

from numeric.controllers import CORIOLIS_VELOCITIES
from numeric.weights import WEIGHTS
from symbolic.errors import ScenarioError

from .run_limits import check_size
from .scenarios import Circle, Hold, Scenario
from .servo import PlatformServo, VelocityServo

__all__ = ["ARM_SERVO_OPTIONS", "SERVO_OPTIONS", "apply_options", "option_names"]


#: Options :func:`apply_options` accepts, beyond the Scenario's own top-level fields.
SERVO_OPTIONS = {f"servo_{f.name}": f.name for f in fields(PlatformServo)}
ARM_SERVO_OPTIONS = {"arm_servo_bandwidth_hz": "bandwidth_hz", "arm_servo_integral_ratio": "integral_ratio"}
_REFERENCE_OPTIONS = ("radius", "period", "laps", "ramp_s", "offset")
_ENV_OPTIONS = ("force", "force_point", "wall_stiffness", "sonar_noise")
_UNITS = {"radius": " m", "period": " s", "laps": "", "ramp_s": " s", "duration_s": " s", "rate_hz": " Hz", "k": "",
          "reach": "", "velocity_loop_hz": " Hz", "force": " N", "wall_stiffness": " N/m", "sonar_noise": " m"}


def option_names() -> tuple[str, ...]:
    own = tuple(f.name for f in fields(Scenario) if f.name not in ("name", "section", "paper", "controllers", "choices", "notes", "spatial"))
    return own + _REFERENCE_OPTIONS + tuple(SERVO_OPTIONS) + tuple(ARM_SERVO_OPTIONS) + _ENV_OPTIONS


def _number(label: str, value: Any, *, strict: bool = True, unit: str = "") -> float:
    """``value`` as a finite float > 0 (``strict``) or >= 0; else a ScenarioError naming ``label``."""
    bound = f"{'>' if strict else '>='} 0{unit}"
    if isinstance(value, bool):
        raise ScenarioError(f"option {label} must be a finite number {bound}, got {value!r}")
    try:
        v = float(value)
    except (TypeError, ValueError, OverflowError):
        raise ScenarioError(f"option {label} must be a finite number {bound}, got {value!r}") from None
    if not (math.isfinite(v) and (v > 0 if strict else v >= 0)):
        raise ScenarioError(f"option {label} must be a finite number {bound}, got {value!r}")
    return v


def _integer(label: str, value: Any, low: int) -> int:
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < low:
        raise ScenarioError(f"option {label} must be an integer >= {low}, got {value!r}")
    return int(value)


def _servo(servo: VelocityServo, changes: Mapping[str, Any], fields_of: Mapping[str, str], label: Callable[[str], str]) -> VelocityServo:
    """``servo`` with each option changed in turn, so that an error names the option that broke it."""
    for option, value in changes.items():
        try:
            servo = replace(servo, **{fields_of[option]: value})  # VelocityServo validates
        except ScenarioError as exc:
            raise ScenarioError(f"option {label(option)}: {exc}") from None
    return servo


def _reference(scenario: Scenario, ref_changes: dict[str, Any], opts: dict[str, Any], label: Callable[[str], str]) -> tuple[Circle | Hold, bool]:
    """The new reference, and whether it sets the duration (a changed period or laps, no duration)."""
    ref = scenario.reference
    if isinstance(ref, Circle):
        if "offset" in ref_changes:
            raise ScenarioError(f"option {label('offset')} applies to point references; {scenario.name!r} follows a circle")
        new = {k: _number(label(k), v, strict=k != "ramp_s", unit=_UNITS[k]) for k, v in ref_changes.items()}
        if "period" in new and "ramp_s" not in new:
            new["ramp_s"] = ref.ramp_s * new["period"] / ref.period
            if not math.isfinite(new["ramp_s"]):
                raise ScenarioError(f"option {label('period')} {new['period']:g} s rescales the ramp to {new['ramp_s']} s; "
                                    f"give a smaller period or a ramp ({label('ramp_s')})")
        circle = replace(ref, **new)
        sets_duration = "duration_s" not in opts and ("period" in new or "laps" in new)
        if sets_duration:
            opts["duration_s"] = circle.laps * circle.period + circle.ramp_s / 2
        return circle, sets_duration
    bad = sorted(set(ref_changes) - {"offset", "ramp_s"})
    if bad:
        raise ScenarioError(f"option {label(bad[0])} applies to circles; {scenario.name!r} holds a point")
    offset = ref.offset
    if "offset" in ref_changes:
        try:
            ox, oy = (float(v) for v in ref_changes["offset"])
        except (TypeError, ValueError, OverflowError):
            ox = oy = math.nan
        if not (math.isfinite(ox) and math.isfinite(oy)):
            raise ScenarioError(f"option {label('offset')} must be two finite numbers (dx, dy) in m, got {ref_changes['offset']!r}")
        offset = (ox, oy)
    ramp = _number(label("ramp_s"), ref_changes["ramp_s"], strict=False, unit=" s") if "ramp_s" in ref_changes else ref.ramp_s
    return Hold(offset, ramp), False


def apply_options(scenario: Scenario, *, labels: Mapping[str, str] | None = None, **options: Any) -> Scenario:
    """The scenario with options changed (``None`` values are ignored: "keep the default").

    Top-level fields by name (``duration_s``, ``kp``, ``weight``, ``rate_hz`` ...), the
    reference's ``radius``, ``period``, ``laps``, ``ramp_s`` (circles) or ``offset`` (holds),
    the servo's fields as ``servo_<field>`` (``servo_bandwidth_hz``, ``servo_delay_steps``,
    ``servo_limits`` ...), ``arm_servo_bandwidth_hz``, ``force`` (N, every external force),
    ``force_point`` (``platform``, ``tool``, ``seg<k>``; checked against the robot by
    :func:`sim.run_limits.check_run`), ``wall_stiffness`` (N/m, every wall), ``sonar_noise``
    (m). A changed period rescales a circle's default duration and ramp unless those are given
    too. The result is checked against :mod:`sim.run_limits` (physics steps, memory, the
    platform command's rate and delay).

    Args:
        scenario: the scenario to change.
        labels: option name → the name messages give it (e.g. ``{"duration_s": "--duration"}``);
            default the option names.
        **options: the options.

    Raises:
        ScenarioError: an unknown option (listing the valid ones) or a bad value, naming the
            option and what would be valid.
    """
    def label(key: str) -> str:
        return labels.get(key, key) if labels else key

    opts = {k: v for k, v in options.items() if v is not None}
    unknown = sorted(set(opts) - set(option_names()))
    if unknown:
        raise ScenarioError(f"unknown option {unknown[0]!r} for scenario {scenario.name!r}; options: {', '.join(option_names())}")
    changes: dict[str, Any] = {}
    duration_label = None
    ref_changes = {k: opts.pop(k) for k in _REFERENCE_OPTIONS if k in opts}
    if ref_changes:
        changes["reference"], derived = _reference(scenario, ref_changes, opts, label)
        if derived:
            duration_label = f"{label('duration_s')} (not given: {label('laps')} × {label('period')} + {label('ramp_s')} / 2)"
    servo_changes = {k: opts.pop(k) for k in list(opts) if k in SERVO_OPTIONS}
    if servo_changes:
        changes["servo"] = _servo(scenario.servo, servo_changes, SERVO_OPTIONS, label)
    arm_changes = {k: opts.pop(k) for k in list(opts) if k in ARM_SERVO_OPTIONS}
    if arm_changes:
        changes["arm_servo"] = _servo(scenario.arm_servo or VelocityServo(bandwidth_hz=50.0), arm_changes, ARM_SERVO_OPTIONS, label)
    if "force" in opts:
        f = _number(label("force"), opts.pop("force"), unit=" N")
        if not scenario.forces:  # never silently ignored
            raise ScenarioError(f"option {label('force')}: scenario {scenario.name!r} has no external force")
        changes["forces"] = tuple(replace(s, magnitude=f) for s in scenario.forces)
    if "force_point" in opts:
        point = str(opts.pop("force_point"))
        if not scenario.forces:
            raise ScenarioError(f"option {label('force_point')}: scenario {scenario.name!r} has no external force")
        changes["forces"] = tuple(replace(s, point=point) for s in changes.get("forces", scenario.forces))
    if "wall_stiffness" in opts:
        k = _number(label("wall_stiffness"), opts.pop("wall_stiffness"), unit=" N/m")
        if not scenario.walls:
            raise ScenarioError(f"option {label('wall_stiffness')}: scenario {scenario.name!r} has no wall")
        changes["walls"] = tuple(replace(w, stiffness=k) for w in scenario.walls)
    if "sonar_noise" in opts:
        noise = _number(label("sonar_noise"), opts.pop("sonar_noise"), strict=False, unit=" m")
        if scenario.sonar is None:
            raise ScenarioError(f"option {label('sonar_noise')}: scenario {scenario.name!r} has no sonar")
        changes["sonar"] = replace(scenario.sonar, noise_std=noise)
    if "velocity_loops" in opts:
        vl = opts.pop("velocity_loops")
        if vl not in ("servo", "controller"):
            raise ScenarioError(f"option {label('velocity_loops')} must be 'servo' or 'controller', got {vl!r}")
        changes["velocity_loops"] = vl
    if "coriolis_velocity" in opts:
        cv = opts.pop("coriolis_velocity")
        if cv not in CORIOLIS_VELOCITIES:
            raise ScenarioError(f"option {label('coriolis_velocity')} must be one of {CORIOLIS_VELOCITIES}, got {cv!r}")
        changes["coriolis_velocity"] = cv
    for key in ("duration_s", "rate_hz", "k", "reach", "velocity_loop_hz"):
        if key in opts:
            name = duration_label if key == "duration_s" and duration_label else label(key)
            changes[key] = _number(name, opts.pop(key), unit=_UNITS[key])
    if "reach" in changes and not changes["reach"] < 1:
        raise ScenarioError(f"option {label('reach')} must be a fraction in (0, 1), got {changes['reach']}")
    for key in ("kp", "kd", "kn", "velocity_kp", "repulsion_gain", "repulsion_range"):
        if key in opts:
            changes[key] = _number(label(key), opts.pop(key), strict=False)
    for key, low in (("substeps", 1), ("seed", 0)):
        if key in opts:
            changes[key] = _integer(label(key), opts.pop(key), low)
    if isinstance(opts.get("weight"), str) and opts["weight"] not in WEIGHTS:
        raise ScenarioError(f"option {label('weight')} must be one of {', '.join(WEIGHTS)}, got {opts['weight']!r}")
    for key in ("weight", "walls", "obstacles", "forces", "sonar", "servo", "arm_servo", "reference"):
        if key in opts:
            changes[key] = opts.pop(key)
    assert not opts, opts
    result = replace(scenario, **changes)
    check_size(result, labels, duration_label)
    return result
