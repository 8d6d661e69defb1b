"""Options of a scenario: :func:`apply_options` returns the record with values changed.

Every value a :class:`sim.scenarios.Scenario` holds can be changed by name, with checks that name
the option and what would be valid; nothing is clipped or silently ignored.
"""

from __future__ import annotations

import math
from dataclasses import fields, replace
from typing import Any

import numpy as np

from numeric.controllers import CORIOLIS_VELOCITIES
from symbolic.errors import ScenarioError

from .scenarios import Circle, Hold, Scenario
from .servo import PlatformServo, VelocityServo

__all__ = ["ARM_SERVO_OPTIONS", "SERVO_OPTIONS", "apply_options", "option_names"]


#: Options :func:`apply_options` accepts, beyond the Scenario's own top-level fields.
SERVO_OPTIONS = {f"servo_{f.name}": f.name for f in fields(PlatformServo)}
ARM_SERVO_OPTIONS = {"arm_servo_bandwidth_hz": "bandwidth_hz", "arm_servo_integral_ratio": "integral_ratio"}
_REFERENCE_OPTIONS = ("radius", "period", "laps", "ramp_s", "offset")
_ENV_OPTIONS = ("force", "force_point", "wall_stiffness", "sonar_noise")


def option_names() -> tuple[str, ...]:
    own = tuple(f.name for f in fields(Scenario) if f.name not in ("name", "section", "paper", "controllers", "choices", "notes"))
    return own + _REFERENCE_OPTIONS + tuple(SERVO_OPTIONS) + tuple(ARM_SERVO_OPTIONS) + _ENV_OPTIONS


def _positive(name: str, value: Any) -> float:
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise ScenarioError(f"option {name} must be a number, got {value!r}") from None
    if not (math.isfinite(v) and v > 0):
        raise ScenarioError(f"option {name} must be a finite number > 0, got {value!r}")
    return v


def apply_options(scenario: Scenario, **options: Any) -> Scenario:
    """The scenario with options changed (``None`` values are ignored: "keep the default").

    Top-level fields by name (``duration_s``, ``kp``, ``weight``, ``rate_hz`` ...), the
    reference's ``radius``, ``period``, ``laps``, ``ramp_s`` (circles) or ``offset`` (holds),
    the servo's fields as ``servo_<field>`` (``servo_bandwidth_hz``, ``servo_delay_steps``,
    ``servo_limits`` ...), ``arm_servo_bandwidth_hz``, ``force`` (N, every external force),
    ``force_point`` (``platform``, ``tool``, ``seg<k>``), ``wall_stiffness`` (N/m,
    every wall), ``sonar_noise`` (m). A changed period rescales a circle's default duration
    and ramp unless those are given too.

    Raises:
        ScenarioError: an unknown option (listing the valid ones) or a bad value.
    """
    opts = {k: v for k, v in options.items() if v is not None}
    unknown = sorted(set(opts) - set(option_names()))
    if unknown:
        raise ScenarioError(f"unknown option {unknown[0]!r} for scenario {scenario.name!r}; options: {', '.join(option_names())}")
    changes: dict[str, Any] = {}
    ref = scenario.reference
    ref_changes = {k: opts.pop(k) for k in _REFERENCE_OPTIONS if k in opts}
    if ref_changes:
        if isinstance(ref, Circle):
            if "offset" in ref_changes:
                raise ScenarioError(f"option offset applies to point references; {scenario.name!r} follows a circle")
            new = {k: _positive(k, v) if k != "ramp_s" else float(v) for k, v in ref_changes.items()}
            if "period" in new and "ramp_s" not in new:
                new["ramp_s"] = ref.ramp_s * new["period"] / ref.period
            circle = replace(ref, **new)
            if circle.ramp_s < 0:
                raise ScenarioError(f"option ramp_s must be >= 0 s, got {circle.ramp_s}")
            changes["reference"] = circle
            if "duration_s" not in opts and ("period" in new or "laps" in new):
                opts["duration_s"] = circle.laps * circle.period + circle.ramp_s / 2
        else:
            bad = sorted(set(ref_changes) - {"offset", "ramp_s"})
            if bad:
                raise ScenarioError(f"option {bad[0]} applies to circles; {scenario.name!r} holds a point")
            offset = ref.offset
            if "offset" in ref_changes:
                try:
                    ox, oy = (float(v) for v in ref_changes["offset"])
                except (TypeError, ValueError):
                    raise ScenarioError(f"option offset must be two numbers (dx, dy) in m, got {ref_changes['offset']!r}") from None
                offset = (ox, oy)
            ramp = float(ref_changes.get("ramp_s", ref.ramp_s))
            if not (math.isfinite(ramp) and ramp >= 0):
                raise ScenarioError(f"option ramp_s must be a finite number >= 0 s, got {ramp!r}")
            changes["reference"] = Hold(offset, ramp)
    servo_changes = {SERVO_OPTIONS[k]: opts.pop(k) for k in list(opts) if k in SERVO_OPTIONS}
    if servo_changes:
        changes["servo"] = replace(scenario.servo, **servo_changes)  # VelocityServo validates
    arm_changes = {ARM_SERVO_OPTIONS[k]: opts.pop(k) for k in list(opts) if k in ARM_SERVO_OPTIONS}
    if arm_changes:
        changes["arm_servo"] = replace(scenario.arm_servo or VelocityServo(bandwidth_hz=50.0), **arm_changes)
    if "force" in opts:
        f = _positive("force", opts.pop("force"))
        changes["forces"] = tuple(replace(s, magnitude=f) for s in scenario.forces)
    if "force_point" in opts:
        point = str(opts.pop("force_point"))
        if not scenario.forces:
            raise ScenarioError(f"option force_point: scenario {scenario.name!r} has no external force")
        changes["forces"] = tuple(replace(s, point=point) for s in changes.get("forces", scenario.forces))
    if "wall_stiffness" in opts:
        k = _positive("wall_stiffness", opts.pop("wall_stiffness"))
        changes["walls"] = tuple(replace(w, stiffness=k) for w in scenario.walls)
    if "sonar_noise" in opts:
        noise = float(opts.pop("sonar_noise"))
        if scenario.sonar is None:
            raise ScenarioError(f"option sonar_noise: scenario {scenario.name!r} has no sonar")
        changes["sonar"] = replace(scenario.sonar, noise_std=noise)
    if "velocity_loops" in opts:
        vl = opts.pop("velocity_loops")
        if vl not in ("servo", "controller"):
            raise ScenarioError(f"option velocity_loops must be 'servo' or 'controller', got {vl!r}")
        changes["velocity_loops"] = vl
    if "coriolis_velocity" in opts:
        cv = opts.pop("coriolis_velocity")
        if cv not in CORIOLIS_VELOCITIES:
            raise ScenarioError(f"option coriolis_velocity must be one of {CORIOLIS_VELOCITIES}, got {cv!r}")
        changes["coriolis_velocity"] = cv
    for key in ("duration_s", "rate_hz", "k", "reach", "velocity_loop_hz"):
        if key in opts:
            changes[key] = _positive(key, opts.pop(key))
    if "reach" in changes and not changes["reach"] < 1:
        raise ScenarioError(f"option reach must be a fraction in (0, 1), got {changes['reach']}")
    for key in ("kp", "kd", "kn", "velocity_kp", "repulsion_gain", "repulsion_range"):
        if key in opts:
            v = float(opts.pop(key))
            if not (math.isfinite(v) and v >= 0):
                raise ScenarioError(f"option {key} must be a finite number >= 0, got {v!r}")
            changes[key] = v
    if "substeps" in opts or "seed" in opts:
        for key in ("substeps", "seed"):
            if key in opts:
                v = opts.pop(key)
                if isinstance(v, bool) or not isinstance(v, (int, np.integer)) or (key == "substeps" and v < 1) or v < 0:
                    raise ScenarioError(f"option {key} must be an integer >= {1 if key == 'substeps' else 0}, got {v!r}")
                changes[key] = int(v)
    for key in ("weight", "walls", "obstacles", "forces", "sonar", "servo", "arm_servo", "reference"):
        if key in opts:
            changes[key] = opts.pop(key)
    assert not opts, opts
    return replace(scenario, **changes)


