"""``combined-control simulate``: run one scenario with one controller in MuJoCo.

Exit codes: 0 the run completed; 2 bad input (unknown scenario, controller, option; printed by
the dispatcher); 3 the simulation diverged (:class:`DivergenceError`: NaN, a MuJoCo warning, or
time that stopped advancing; the state is on stderr); 4 the controller stopped the run (its
Jacobian became singular). With ``--json`` the JSON object is printed in cases 0, 3 and 4.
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
    "mass_scale": "mass_scale", "backend": "backend", "damping": "damping", "max_condition": "max_condition",
    "record_hz": "record_hz",
}


def add_arguments(p: argparse.ArgumentParser) -> None:
    from sim.scenarios import CONTROLLERS, SCENARIOS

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
    g.add_argument("--force-point", help="where the external force acts: platform, tool, seg<k>")
    g.add_argument("--wall-stiffness", type=float, help="stiffness of the scenario's walls (N/m)")
    g.add_argument("--sonar-noise", type=float, help="sonar range noise, standard deviation (m)")
    r = p.add_argument_group("run options")
    r.add_argument("--mass-scale", type=float, help="the controller's model has every mass × this (model mismatch)")
    r.add_argument("--backend", choices=("auto", "generated", "numpy"), help="torque/combined law: generated C or NumPy")
    r.add_argument("--damping", type=float, help="damped generalized inverse with this λ")
    r.add_argument(
        "--max-condition", type=float,
        help="stop (exit 4) when J W⁻¹ Jᵀ's condition number exceeds this (default 1/√ε ≈ 6.7e7)",
    )
    r.add_argument("--record-hz", type=float, help="time-series sampling rate (Hz)")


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


def run(args: argparse.Namespace) -> int:
    from sim.runner import run_scenario

    options = {dest: getattr(args, flag) for flag, dest in _OPTIONS.items() if getattr(args, flag, None) is not None}
    if args.limits:
        options["servo_limits"] = True
    result = run_scenario(args.scenario, args.controller, args.robot, **options)
    if args.plot:
        from sim.plotting import plot_result

        plot_result(result, args.plot, args.robot)
    out = _clean(result.to_json())
    if args.json:
        print(json.dumps(out))
    else:
        width = max(len(k) for k in out)
        for key, value in out.items():
            print(f"{key:<{width}}  {value}")
    if result.diverged:
        print(f"combined-control simulate: {result.stop_reason}", file=sys.stderr)
        return EXIT_DIVERGED
    if result.stop_reason:
        print(f"combined-control simulate: {result.stop_reason}", file=sys.stderr)
        return EXIT_STOPPED
    return 0
