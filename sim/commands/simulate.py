"""``combined-control simulate``: run one scenario with one controller in MuJoCo.

Exit codes: 0 the run completed; 1 the run completed but ``--plot`` could not be written after
all (its metrics were printed); 2 bad input (unknown scenario, controller, a bad option value or
one whose run would exceed :mod:`sim.run_limits`, an output path that cannot be written; printed
by the dispatcher before any run, naming the flag); 3 the simulation diverged
(:class:`DivergenceError`: NaN, a MuJoCo warning, or time that stopped advancing; the state is on
stderr); 4 the controller stopped the run (its Jacobian became singular). With ``--json`` the
JSON object is printed in cases 0, 1, 3 and 4, and nothing else goes to stdout; without it the
metrics are printed in units a person reads (errors in mm, forces in N).
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from typing import Any

HELP = "run a scenario (slow-circle, wall, large-circle, ...) with a controller in MuJoCo; print its metrics"

EXIT_DIVERGED = 3
EXIT_STOPPED = 4

# CLI flag -> run_scenario option
_OPTIONS = {
    "duration": "duration_s", "radius": "radius", "period": "period", "kp": "kp", "kd": "kd", "kn": "kn",
    "weight": "weight", "k": "k", "rate": "rate_hz", "seed": "seed", "substeps": "substeps", "reach": "reach",
    "laps": "laps", "ramp": "ramp_s", "velocity_kp": "velocity_kp", "velocity_loops": "velocity_loops",
    "coriolis_velocity": "coriolis_velocity", "servo_bandwidth": "servo_bandwidth_hz",
    "servo_integral_ratio": "servo_integral_ratio", "servo_delay": "servo_delay_steps",
    "servo_command_rate": "servo_command_rate_hz", "arm_servo_bandwidth": "arm_servo_bandwidth_hz",
    "force": "force", "force_point": "force_point", "wall_stiffness": "wall_stiffness", "sonar_noise": "sonar_noise",
    "mass_scale": "mass_scale", "backend": "backend", "loop": "loop", "damping": "damping", "max_condition": "max_condition",
    "record_hz": "record_hz",
}


def add_arguments(p: argparse.ArgumentParser) -> None:
    from sim.run_limits import MAX_PHYSICS_STEPS, MAX_RUN_BYTES
    from sim.scenarios import CONTROLLERS, SCENARIOS

    p.epilog = (f"Every value is checked before the run (exit 2, naming the flag): a run may take at most "
                f"{MAX_PHYSICS_STEPS:.0e} physics steps (--duration × --rate × --substeps) and preallocate "
                f"{MAX_RUN_BYTES / 2**30:g} GiB (see sim.run_limits).")

    p.add_argument("--scenario", required=True, metavar="S", help=f"one of: {', '.join(SCENARIOS)}")
    p.add_argument("--controller", required=True, metavar="C", help=f"one of: {', '.join(CONTROLLERS)}")
    p.add_argument("--robot", default="paper", help="a shipped robot's name or a robot file's path (default: paper)")
    p.add_argument("--json", action="store_true", help="print one JSON object on stdout and nothing else there")
    p.add_argument("--plot", metavar="FILE", help="write a PNG: task error against time and a top view")
    g = p.add_argument_group("scenario options (defaults: the scenario's own, see its 'choices')")
    g.add_argument("--duration", type=float, help="simulated time (s)")
    g.add_argument("--radius", type=float, help="circle radius (m)")
    g.add_argument("--period", type=float, help="circle period (s)")
    g.add_argument("--laps", type=float, help="circle laps")
    g.add_argument("--ramp", type=float, help="time over which the reference starts up (s)")
    g.add_argument("--kp", type=float, help="task stiffness K_p of Eq. 7 (1/s²)")
    g.add_argument("--kd", type=float, help="task damping K_d of Eq. 7 (1/s)")
    g.add_argument("--kn", type=float, help="null-space damping K_n of Eq. 8 (1/s)")
    g.add_argument("--velocity-kp", type=float, help="K_p of the velocity controller's Eq. 23 (1/s)")
    g.add_argument("--weight", help="generalized-inverse weight: identity, inertia, scaled, selection")
    g.add_argument("--k", type=float, help="the scaled weight's k (Section 5.1.1)")
    g.add_argument("--rate", type=float, help="control rate (Hz)")
    g.add_argument("--substeps", type=int, help="physics steps per control period")
    g.add_argument("--seed", type=int, help="seed of the run's random generator (sonar noise)")
    g.add_argument("--reach", type=float, help="initial tool distance from the arm base, fraction of the arm's length")
    g.add_argument("--coriolis-velocity", choices=("measured", "commanded"), help="velocity in Eq. 10's C term")
    g.add_argument("--velocity-loops", choices=("servo", "controller"), help="where the velocity controller's arm loops run")
    g.add_argument("--servo-bandwidth", type=float, help="platform velocity servo bandwidth (Hz)")
    g.add_argument("--servo-integral-ratio", type=float, help="platform servo integral ratio ρ")
    g.add_argument("--servo-delay", type=int, help="platform command delay (command samples)")
    g.add_argument("--servo-command-rate", type=float, help="platform command rate (Hz)")
    g.add_argument("--limits", action="store_true", default=None, help="apply the XR4000 speed/acceleration limits")
    g.add_argument("--arm-servo-bandwidth", type=float, help="arm joint servo bandwidth under velocity control (Hz)")
    g.add_argument("--force", type=float, help="magnitude of the scenario's external forces (N)")
    g.add_argument("--force-point", help="where the external force acts: platform, tool, seg<k> (or, on a spatial robot, "
                                         "a body of its description)")
    g.add_argument("--wall-stiffness", type=float, help="stiffness of the scenario's walls (N/m)")
    g.add_argument("--sonar-noise", type=float, help="sonar range noise, standard deviation (m)")
    r = p.add_argument_group("run options")
    r.add_argument("--mass-scale", type=float, help="the controller's model has every mass × this (model mismatch)")
    r.add_argument("--backend", choices=("auto", "generated", "numpy"), help="every controller's law: generated C or NumPy (auto: C where it can be had)")
    r.add_argument("--loop", choices=("auto", "native", "python"),
                   help="generated law's periods in C (native, the default where it can) or in the reference Python loop")
    r.add_argument("--damping", type=float, help="damped generalized inverse with this λ")
    r.add_argument(
        "--max-condition", type=float,
        help="stop (exit 4) when J W⁻¹ Jᵀ's condition number exceeds this (default 1e4: 1 %% dexterity, see sim.runner.RUN_MAX_CONDITION)",
    )
    r.add_argument("--record-hz", type=float, help="time-series sampling rate (Hz)")


#: run_scenario option -> the flag that sets it, for messages that name what the user typed.
LABELS = {**{dest: "--" + flag.replace("_", "-") for flag, dest in _OPTIONS.items()}, "servo_limits": "--limits"}

# JSON fields shown in mm in the plain output (tracking errors are millimetres); the other
# lengths (platform travel, sonar range) stay in metres.
_MILLIMETRES = ("aiae_m", "max_error_m", "final_error_m")
# JSON name suffix -> the unit the plain output prints after the value (the suffix is dropped).
_UNITS = (("_rad", "rad"), ("_hz", "Hz"), ("_m", "m"), ("_n", "N"), ("_s", "s"))
# Fields whose name has no unit suffix, or a name that reads wrong without it.
_NAMED = {"wall_s": ("wall_clock", "s"), "kp": ("kp", "1/s²"), "kd": ("kd", "1/s"), "kn": ("kn", "1/s")}


def _clean(value: Any) -> Any:
    """JSON-safe: NaN and ±inf become null (JSON has no such numbers), numpy scalars Python ones."""
    if isinstance(value, dict):
        return {k: _clean(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_clean(v) for v in value]
    if hasattr(value, "item") and not isinstance(value, (str, bytes)):
        value = value.item()
    if isinstance(value, float) and not math.isfinite(value):
        return None
    return value


def _shown(value: Any) -> str:
    if value is None:
        return "n/a"
    if isinstance(value, bool):
        return "yes" if value else "no"
    if isinstance(value, float):
        return f"{value:.4g}"
    if isinstance(value, dict):
        return ", ".join(f"{k} {v}" for k, v in value.items()) or "none"
    if isinstance(value, list):
        return "; ".join(str(v) for v in value) or "none"
    return str(value)


def plain_lines(out: dict[str, Any]) -> list[str]:
    """The JSON object as ``name  value unit`` lines: errors in mm, forces in N, times in s."""
    rows = []
    for key, value in out.items():
        name, unit = _NAMED.get(key, (key, ""))
        for suffix, label in _UNITS:
            if key not in _NAMED and key.endswith(suffix):
                name, unit = key[: -len(suffix)], label
                break
        if key in _MILLIMETRES:
            unit = "mm"
            value = None if value is None else 1e3 * value
        text = _shown(value)
        rows.append((name, f"{text} {unit}" if unit and value is not None else text))
    width = max(len(name) for name, _ in rows)
    return [f"{name:<{width}}  {text}" for name, text in rows]


def _plot_suffixes() -> set[str]:
    from matplotlib.backend_bases import FigureCanvasBase

    return {"", *(f".{ext}" for ext in FigureCanvasBase.get_supported_filetypes())}


def _check(args: argparse.Namespace, options: dict[str, Any]) -> None:
    """Every check that needs no run, with messages naming the flags (ScenarioError, exit 2)."""
    from sim.run_limits import check_run
    from sim.runner import RUN_OPTIONS
    from sim.scenarios import apply_options, check_controller, get_scenario
    from symbolic.robot import load_robot

    scenario = apply_options(get_scenario(args.scenario), labels=LABELS,
                             **{k: v for k, v in options.items() if k not in RUN_OPTIONS})
    check_controller(args.controller)
    check_run(scenario, load_robot(args.robot), {k: v for k, v in options.items() if k in RUN_OPTIONS}, labels=LABELS)


def run(args: argparse.Namespace) -> int:
    from sim.runner import run_scenario

    from sim.paths import output_file

    plot = None if args.plot is None else output_file(args.plot, "--plot", _plot_suffixes())
    options = {dest: getattr(args, flag) for flag, dest in _OPTIONS.items() if getattr(args, flag, None) is not None}
    if args.limits:
        options["servo_limits"] = True
    _check(args, options)
    result = run_scenario(args.scenario, args.controller, args.robot, **options)
    out = _clean(result.to_json())
    # The metrics first: a plot that fails after all must not lose them.
    if args.json:
        print(json.dumps(out), flush=True)
    else:
        print("\n".join(plain_lines(out)), flush=True)
    code = 0
    if plot is not None:
        from sim.plotting import plot_result

        try:
            written = plot_result(result, plot, args.robot)
        except OSError as exc:
            print(f"combined-control simulate: error: could not write the plot {plot}: {exc}", file=sys.stderr)
            code = 1
        else:
            print(f"wrote the plot {written}", file=sys.stderr if args.json else sys.stdout)
    if result.diverged:
        print(f"combined-control simulate: {result.stop_reason}", file=sys.stderr)
        return EXIT_DIVERGED
    if result.stop_reason:
        print(f"combined-control simulate: {result.stop_reason}", file=sys.stderr)
        return EXIT_STOPPED
    return code
