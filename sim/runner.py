"""One runner for every scenario: :func:`run_scenario` → :class:`SimResult`.

The loop, one control period at a time (default 1 kHz)::

    reference at t_k ──► controller.step(q, q̇, ref) ──► Command ──► Plant.step ──► q, q̇ at t_k+1

The controller is one of :mod:`numeric.controllers` with its own model (optionally with scaled
masses: model mismatch); the plant is :class:`sim.plant.Plant`, whose platform is servoed in
velocity for the velocity, combined and fixed controllers and torque-driven for the torque
controller. The velocity controller's platform part of q̇_c goes to the platform's own servo
(its PID loop in the paper's words) and its arm loops' torques to the arm.

Metrics that integrate over time (AIAE, platform travel, the largest error and force) are
accumulated at every control step; the time series are recorded at ``record_hz`` for plots
and for the null-space Lyapunov function, which :mod:`sim.metrics` evaluates afterwards.

A run that diverges (:class:`DivergenceError` from the plant) or whose controller gives up
(:class:`SingularityError`: the Jacobian lost rank, as a fixed arm at its workspace boundary
does) stops there; the result says so (``diverged``, ``stop_reason``) with metrics and time
series up to that time, and ``raise_on_divergence=True`` re-raises instead. By default every
controller, the generated law included, stops at :data:`RUN_MAX_CONDITION`, so a run that
reaches a singularity ends cleanly there rather than diverging after it. MuJoCo's warning text
is caught into ``SimResult.warning_messages``, not printed.
"""

from __future__ import annotations

import math
import time
from dataclasses import asdict, dataclass, field, replace
from typing import Any

import numpy as np
from numpy.typing import NDArray

from numeric.control_laws import Gains, task_error
from numeric.controllers import controller_model, make_controller
from symbolic.errors import ScenarioError
from symbolic.robot import RobotSpec, load_robot

from . import metrics as _metrics
from .loops import GeneratedDriver, Recorder, Repulsion, generated_loop, generic_loop
from .native import native_loop
from .environment import ExternalForce, Obstacle, Wall
from .plant import Plant
from .reference import reference_trajectory
from .run_limits import check_run, record_every
from .servo import VelocityServo
from .scenarios import (Scenario, apply_options, check_controller, check_robot, get_scenario, initial_configuration,
                        spatial_scenario)
from .spatial_plant import SpatialPlant
from .spatial_robot import initial_configuration as spatial_initial_configuration
from .spatial_robot import is_spatial, kinematics, limit_remarks, normal_direction

__all__ = ["RUN_MAX_CONDITION", "RUN_OPTIONS", "SimResult", "arm_servo_for", "build_plant", "run_scenario"]

Array = NDArray[np.float64]

#: The default singularity stop of a run: κ(J W⁻¹ Jᵀ) of the controller's own law above this ends it.
#:
#: Why this value. κ(J W⁻¹ Jᵀ) = (σ_max/σ_min)² of J W^-1/2, so at κ = 10⁴ the hardest task
#: direction costs √κ = 100 times the joint motion (in the weight's metric) of the easiest: an
#: inverse condition number (Salisbury and Craig's dexterity) of 1 %, where a configuration has
#: stopped being usable for the task rather than for the arithmetic (numeric.projectors'
#: 1/√ε ≈ 6.7·10⁷ only guards the digits of J#). Near a planar arm's boundary κ grows as
#: 1/(L − reach): on the paper's arm κ (1 − reach/L) ≈ 6, so 10⁴ is the tool ~0.6 mm from full
#: stretch. There (t = 12.98 s) the fixed arm of the large circle has torques ~450 times those of
#: a second earlier and 10 ms later the circle leaves its reach; without the stop the arm folds
#: through the singularity, κ falls back below 50 and the torques pass 10⁵ N m before MuJoCo gives
#: up at 13.02 s, so the 1/√ε limit never fires. Measured along the runs of every paper scenario
#: and controller, the healthy ones stay below 10³ (the largest, 949, is combined control's on the
#: large circle and at the wall, whose arm stretches ahead of the platform while J keeps full
#: rank), so the stop is met only where a law is singular. A run's ``max_condition`` overrides it
#: (e.g. the projectors' 1/√ε to follow a singular approach further).
RUN_MAX_CONDITION = 1e4

#: Options of the run itself (the rest go to :func:`sim.scenarios.apply_options`).
RUN_OPTIONS = ("mass_scale", "backend", "loop", "resync", "damping", "max_condition", "record_hz", "q0", "raise_on_divergence")


@dataclass
class SimResult:
    """What one run produced.

    Attributes:
        scenario, controller, robot: names (the robot's file name or path as given).
        scenario_record: the scenario as run (options applied).
        options: the options passed to :func:`run_scenario`.
        metrics: :class:`sim.metrics.Metrics`.
        t: (K,) recorded times (s); q, dq: (K, n); x, r, e: (K, m) tool, reference, error;
        force: (K,) wall + contact force magnitude (N); platform_command: (K, nv) q̇_vc as sent
        (zeros for torque control); actuation: (K, n) the generalized actuator forces MuJoCo
        applied over the period before each sample (servo forces included); dphi: (K, n) the
        null-space velocity asked for; v: (K,) the null-space Lyapunov function ½ ė_nᵀ W ė_n.
        diverged: the plant diverged; stop_reason: why the run ended early (None: it did not).
        warnings: MuJoCo warnings by name (empty in a healthy run); warning_messages: their text, as
        MuJoCo wrote it (caught, not printed).
        wall_s: wall-clock time of the loop; realtime_factor: simulated seconds per wall second.
        circle_centre: the reference circle's centre (None for point references).
        platform_pose: (K, 3) the platform's x, y and (unwrapped) heading at each sample: q's first
            three entries on a planar robot, the platform body's pose on a spatial one (None: q's).
        walls, obstacles, forces: the world the run had, placed (for plots and reports).
        plausibility: remarks on what is physically implausible in the scenario as written.
    """

    scenario: str
    controller: str
    robot: str
    scenario_record: Scenario
    options: dict[str, Any]
    metrics: _metrics.Metrics
    t: Array
    q: Array
    dq: Array
    x: Array
    r: Array
    e: Array
    force: Array
    platform_command: Array
    actuation: Array
    dphi: Array
    v: Array
    diverged: bool
    stop_reason: str | None
    warnings: dict[str, int]
    wall_s: float
    realtime_factor: float
    backend: str
    circle_centre: Array | None
    plausibility: list[str] = field(default_factory=list)
    walls: tuple[Wall, ...] = ()
    obstacles: tuple[Obstacle, ...] = ()
    forces: tuple[ExternalForce, ...] = ()
    warning_messages: list[str] = field(default_factory=list)
    max_condition: float = RUN_MAX_CONDITION
    platform_pose: Array | None = None
    loop: str = "python"

    def to_json(self) -> dict[str, Any]:
        """The ``simulate --json`` object: the contract fields first, then the extra ones."""
        m = self.metrics
        sc = self.scenario_record
        out: dict[str, Any] = {
            "scenario": self.scenario,
            "controller": self.controller,
            "robot": self.robot,
            "duration_s": m.duration_s,
            "aiae_m": m.aiae_m,
            "max_error_m": m.max_error_m,
            "final_error_m": m.final_error_m,
            "max_force_n": m.max_force_n,
            "platform_travel_m": m.platform_travel_m,
            "platform_displacement_m": m.platform_displacement_m,
            "arm_displacement_rad": m.arm_displacement_rad,
            "diverged": self.diverged,
            "wall_s": self.wall_s,
            "realtime_factor": self.realtime_factor,
        }
        extra = {k: v for k, v in asdict(m).items() if k not in out}
        out.update(extra)
        out.update({
            "completed": self.stop_reason is None,
            "stop_reason": self.stop_reason,
            "requested_duration_s": sc.duration_s,
            "rate_hz": sc.rate_hz,
            "weight": sc.weight,
            "coriolis_velocity": sc.coriolis_velocity,
            "servo_bandwidth_hz": sc.servo.bandwidth_hz,
            "applied_force_n": max((math.hypot(*f.force) for f in self.forces), default=0.0),
            "k": sc.k,
            "kp": sc.kp, "kd": sc.kd, "kn": sc.kn,
            "seed": sc.seed,
            "backend": self.backend,
            "loop": self.loop,
            "warnings": self.warnings,
            "warning_messages": self.warning_messages,
            "max_condition": self.max_condition,
            "plausibility": self.plausibility,
        })
        if self.e.shape[1] == 6:  # a pose task: the errors above are of the position; the orientation's here
            norms = np.linalg.norm(self.e[:, 3:], axis=1)
            out["max_orientation_error_rad"] = float(np.nanmax(norms)) if np.isfinite(norms).any() else math.nan
        if self.controller == "velocity":
            out["velocity_loops"] = sc.velocity_loops
            out["velocity_loop_hz"] = (sc.arm_servo.bandwidth_hz if sc.arm_servo is not None else None) \
                if sc.velocity_loops == "servo" else sc.velocity_loop_hz
        return out


# ----------------------------------------------------------------------------- building
def _anchor(name: str, anchor: str, tool0: Array, centre: Array | None) -> Array:
    if anchor == "tool":
        return tool0
    if anchor == "platform":
        return np.zeros(2)
    if anchor == "centre":
        if centre is None:
            raise ScenarioError(f"{name} is placed relative to the circle's centre, but the reference is not a circle")
        return centre
    raise ScenarioError(f"{name}: unknown anchor {anchor!r}; anchors are 'tool', 'platform', 'centre'")


def _force_direction(spec: RobotSpec, q0: Array, point: str, direction: float | str) -> Array:
    if direction != "normal":
        a = math.radians(float(direction))
        return np.array([math.cos(a), math.sin(a)])
    if is_spatial(spec):
        return normal_direction(spec, q0, point)  # type: ignore[arg-type]
    if point == "platform":
        phi = float(q0[2])
    elif point == "tool":
        phi = float(np.sum(q0[2:]))
    else:
        k = int(point[3:]) if point.startswith("seg") and point[3:].isdigit() else 0
        if not 1 <= k <= spec.nt:
            raise ScenarioError(
                f"force point {point!r} is not on robot {spec.name!r} ({spec.nt} arm links); "
                f"valid: platform, tool, {', '.join(f'seg{i}' for i in range(1, spec.nt + 1))} (option force_point)"
            )
        phi = float(np.sum(q0[2 : 3 + k]))
    return np.array([-math.sin(phi), math.cos(phi)])


def build_plant(scenario: Scenario, spec: RobotSpec, platform: str, q0: Array, tool0: Array, arm: str = "torque") -> tuple[Plant, Array | None]:
    """The scenario's plant for a robot started at q0 (tool at tool0), and the circle's centre.

    Walls, obstacles and forces are placed in the horizontal plane (x, y) of the world; a spatial
    robot's tool0 and centre have a height too, which they ignore.
    """
    centre = scenario.circle_centre(tool0)
    walls = []
    for w in scenario.walls:
        at = _anchor("a wall", w.anchor, tool0, centre)[:2] + np.asarray(w.offset)
        walls.append(Wall((float(at[0]), float(at[1])), w.normal, w.stiffness, w.damping))
    obstacles = []
    for o in scenario.obstacles:
        at = _anchor(f"obstacle {o.name!r}", o.anchor, tool0, centre)[:2] + np.asarray(o.offset)
        obstacles.append(Obstacle(o.name, (float(at[0]), float(at[1])), o.radius, o.z_range, o.collides_with_arm))
    forces = []
    for f in scenario.forces:
        d = f.magnitude * _force_direction(spec, q0, f.point, f.direction)
        forces.append(ExternalForce(f.point, (float(d[0]), float(d[1])), f.start_s, f.stop_s))
    arm_servo = scenario.arm_servo if scenario.arm_servo is not None else DEFAULT_ARM_SERVO
    plant_class = SpatialPlant if is_spatial(spec) else Plant
    plant = plant_class(spec, control_rate_hz=scenario.rate_hz, substeps=scenario.substeps, platform=platform, arm=arm,  # type: ignore[arg-type]
                        servo=scenario.servo, arm_servo=arm_servo, walls=walls, obstacles=obstacles, forces=forces,
                        sonar=scenario.sonar, q0=q0)
    return plant, centre


#: The arm joints' drive servo under velocity control, unless the robot's coupling needs less.
DEFAULT_ARM_SERVO = VelocityServo(bandwidth_hz=50.0, integral_ratio=0.25)


def arm_servo_for(model: Any, q0: Array, physics_dt: float, servo: VelocityServo = DEFAULT_ARM_SERVO) -> VelocityServo:
    """``servo``, its bandwidth lowered to what the robot's coupled arm allows at this physics step.

    Gains ∝ diag(H_t) on the coupled H_t put the stiffest integral mode at ρ ω_b² λ_max(H_t⁻¹ diag
    H_t); :meth:`VelocityServo.check_step` accepts ω_b √(ρ λ) dt ≤ 1.
    """
    nv = model.nv
    Ht = model.H(q0)[nv:, nv:]
    lam = float(np.max(np.linalg.eigvals(np.linalg.solve(Ht, np.diag(np.diag(Ht)))).real))
    limit_hz = 1.0 / (physics_dt * math.sqrt(max(servo.integral_ratio, 1e-12) * lam)) / (2 * math.pi)
    return servo if servo.bandwidth_hz <= 0.95 * limit_hz else replace(servo, bandwidth_hz=0.95 * limit_hz)


def _controller_options(scenario: Scenario, controller: str, run: dict[str, Any]) -> dict[str, Any]:
    gains = Gains(kp=scenario.velocity_kp if controller == "velocity" else scenario.kp, kd=scenario.kd, kn=scenario.kn)
    opts: dict[str, Any] = {"weight": scenario.weight, "gains": gains}
    if scenario.weight == "scaled":
        opts["k"] = scenario.k
    if run.get("damping") is not None:
        opts["damping"] = run["damping"]
    opts["max_condition"] = _max_condition(run)
    if controller in ("combined", "velocity"):
        opts["period"] = 1.0 / scenario.rate_hz
    if controller == "velocity" and scenario.velocity_loop_hz is not None:
        opts["bandwidth_hz"] = scenario.velocity_loop_hz
    # Every controller's law is generated where it can be: the combined and torque laws run by the
    # GeneratedDriver (numeric.controller_codegen), the velocity and fixed-arm laws inside their
    # controllers (numeric.law_codegen), which take the NumPy law where theirs cannot serve.
    opts["backend"] = run.get("backend", "auto")
    if controller == "combined":
        opts["coriolis_velocity"] = scenario.coriolis_velocity
        if run.get("resync") is not None:
            opts["resync"] = run["resync"]
    return opts


def _max_condition(run: dict[str, Any]) -> float:
    """The run's singularity stop: its ``max_condition`` (a finite number > 1) or RUN_MAX_CONDITION."""
    limit = run.get("max_condition")
    if limit is None:
        return RUN_MAX_CONDITION
    if isinstance(limit, bool) or not (isinstance(limit, (int, float)) and math.isfinite(limit) and limit > 1):
        raise ScenarioError(f"max_condition must be a finite number > 1 (a condition number), got {limit!r}")
    return float(limit)


# ----------------------------------------------------------------------------- running
def _use_generated(controller: str, scenario: Scenario, run: dict[str, Any], m: int = 2) -> bool:
    from numeric import build
    from numeric.controller_codegen import GENERATED_TASK_SIZES, GENERATED_WEIGHTS

    backend = run.get("backend", "auto")
    if backend not in ("auto", "generated", "numpy"):
        raise ScenarioError(f"backend {backend!r} is not one of auto, generated, numpy")
    if controller in ("velocity", "fixed"):
        return False  # no GeneratedDriver: their generated law is the controller's own (it refuses what it cannot do)
    possible = (controller in ("combined", "torque") and scenario.weight in GENERATED_WEIGHTS
                and run.get("damping") is None and m in GENERATED_TASK_SIZES and build.find_compiler() is not None)
    if backend == "generated" and not possible:
        raise ScenarioError(
            f"backend 'generated' needs the combined or torque controller, a weight in {GENERATED_WEIGHTS}, "
            f"no damping, a task of m = 2 or 3 (a tool point) and a C compiler; got controller {controller!r}, weight {scenario.weight!r}, "
            f"m = {m}"
        )
    return possible and backend != "numpy"


def _loop(run: dict[str, Any], plant: Plant, drv: GeneratedDriver | None) -> str:
    """Which loop runs: ``native`` (:mod:`sim.native`, the default wherever it can) or ``python``.

    ``loop='native'`` where the native loop cannot run (the NumPy law, a velocity-servoed arm,
    no C compiler) is refused, naming why; ``auto`` takes the Python loop there.
    """
    from . import native

    choice = run.get("loop") or "auto"
    why = "the law runs in NumPy (only the generated law runs natively)" if drv is None else native.unsupported(plant, drv)
    if why is None and not native.available():
        why = "no C compiler, or the mujoco wheel ships no headers and library"
    if choice == "native" and why is not None:
        raise ScenarioError(f"loop 'native' cannot run this run: {why}; use loop 'auto' or 'python'")
    return "python" if choice == "python" or why is not None else "native"


def run_scenario(scenario: "str | Scenario", controller: str, robot: "str | RobotSpec" = "paper", **options: Any) -> SimResult:
    """Run a scenario with a controller on a robot.

    Example::

        from sim.runner import run_scenario
        result = run_scenario("large-circle", "combined")          # the paper's defaults
        result.metrics.aiae_m, result.to_json()["platform_travel_m"]
        run_scenario("slow-circle", "torque", kn=20.0, mass_scale=1.2, servo_bandwidth_hz=5.0)

    Args:
        scenario: a scenario's name (see :data:`sim.scenarios.SCENARIOS`) or a Scenario record.
        controller: ``velocity``, ``torque``, ``combined`` or ``fixed``.
        robot: a shipped robot's name, a robot file's path or a RobotSpec.
        **options: scenario options (:func:`sim.scenarios.apply_options`: ``duration_s``,
            ``radius``, ``period``, ``kp``, ``kd``, ``kn``, ``weight``, ``k``, ``rate_hz``,
            ``seed``, ``servo_bandwidth_hz``, ``servo_delay_steps``, ...) and run options
            (:data:`RUN_OPTIONS`): ``mass_scale`` (the controller's model has every mass × this:
            model mismatch), ``backend`` (``auto``/``generated``/``numpy``: the controller's law in
            generated C or in NumPy), ``loop`` (``auto``/``native``/``python``: the generated law's periods
            in C, :mod:`sim.native`, or in the reference Python loop), ``coriolis_velocity``, ``resync`` (combined control), ``damping``
            (damped J#), ``max_condition`` (stop with SingularityError above this condition number
            of J W⁻¹ Jᵀ; default :data:`RUN_MAX_CONDITION`, which stops the fixed arm at its
            workspace boundary as the paper's does rather than let it follow the circle until
            the torques diverge), ``record_hz`` (time-series rate;
            default every step for runs of up to 10,000 steps, else 200 Hz), ``q0`` (initial
            configuration), ``raise_on_divergence``.

    Returns:
        A :class:`SimResult`.

    Raises:
        ScenarioError: an unknown scenario, controller or option, or a bad option value.
        DivergenceError: the run diverged and ``raise_on_divergence`` is true.
    """
    sc0 = scenario if isinstance(scenario, Scenario) else get_scenario(scenario)
    check_controller(controller)
    run = {k: options.pop(k) for k in RUN_OPTIONS if k in options}
    spec = load_robot(robot)
    spatial = is_spatial(spec)
    check_robot(sc0, spec)  # a scenario that makes no sense on this robot: refused, naming what does
    if spatial:  # where the paper's numbers are beyond a real arm (Scenario.spatial), under the caller's options
        sc0, options = spatial_scenario(sc0, options)
    sc = apply_options(sc0, **options)
    check_run(sc, spec, run)  # run options and memory, before the model is loaded or compiled
    generated = _use_generated(controller, sc, run, spec.m)  # backend='generated' where it cannot be: refused now
    if run.get("q0") is not None:
        q0 = np.asarray(run["q0"], dtype=float)
    elif spatial:
        q0 = spatial_initial_configuration(spec, sc.reach)  # type: ignore[arg-type]
    else:
        q0 = initial_configuration(spec, sc.reach)
    mass_scale = run.get("mass_scale", 1.0)
    if not (isinstance(mass_scale, (int, float)) and math.isfinite(mass_scale) and mass_scale > 0):
        raise ScenarioError(f"mass_scale must be a finite number > 0 (1 = the true model), got {mass_scale!r}")
    model = controller_model(spec, mass_scale=float(mass_scale))
    tool0 = model.x(q0)  # kinematics do not depend on the masses
    platform = "torque" if controller == "torque" else "velocity"
    arm = "velocity" if controller == "velocity" and sc.velocity_loops == "servo" else "torque"
    if sc.arm_servo is None:
        sc = replace(sc, arm_servo=arm_servo_for(model, q0, 1.0 / (sc.rate_hz * sc.substeps)))
    plant, centre = build_plant(sc, spec, platform, q0, tool0, arm)
    ctrl = make_controller(controller, model, **_controller_options(sc, controller, run))
    ctrl.reset(plant.q.copy(), plant.dq.copy())

    steps = int(round(sc.duration_s * sc.rate_hz))
    dt = plant.dt
    t_all: Array = np.arange(steps + 1, dtype=float) * dt
    R, dR, ddR = reference_trajectory(sc, tool0, t_all)
    rec = Recorder(steps, record_every(sc, run.get("record_hz")), spec.n, spec.m, spec.nv)
    rep = Repulsion(sc, plant, np.random.default_rng(sc.seed))

    max_condition = _max_condition(run)
    # Set-up (the law's library, the native driver) is done before the clock starts: wall_s is the loop's.
    drv = None
    if generated:
        drv = GeneratedDriver(model.spec, controller, sc.weight, ctrl.law.gains, dt, sc.k,
                              sc.coriolis_velocity, bool(run.get("resync")), max_condition)
        drv.reset(plant.dq)
        REF = np.ascontiguousarray(np.hstack([R, dR, ddR]))
    loop = _loop(run, plant, drv)
    if loop == "native":
        from .native import native_library

        native_library()
    t_wall = time.perf_counter()
    with plant.capturing_warnings():
        if drv is not None:
            out = (native_loop if loop == "native" else generated_loop)(plant, drv, REF, steps, rec, rep)
        else:
            out = generic_loop(plant, ctrl, R, dR, ddR, steps, rec, rep)
    wall_s = time.perf_counter() - t_wall
    if out.diverged and run.get("raise_on_divergence"):
        raise out.error  # type: ignore[misc]

    final_e = out.last_e
    if not out.diverged:
        # The state after the last step closes the series.
        x_end = plant.tool
        e_end = task_error(R[out.k_done], x_end)
        final_e = float(np.hypot(*e_end)) if len(e_end) == 2 else math.hypot(*e_end[:3])
        out.max_e = max(out.max_e, final_e)
        rec.record(out.k_done * dt, plant.q, plant.dq, x_end, R[out.k_done], e_end, plant.force_magnitude,
                   rec.data["cmd"][max(rec.i - 1, 0)], plant.data.qfrc_actuator, rep.dphi)
    series = rec.series()
    sim_s = out.k_done * dt
    v = _metrics.lyapunov_series(model, ctrl.law.weight, series["q"], series["dq"], series["dphi"])
    q_end, q_start = series["q"][-1], series["q"][0]
    finite_end = not out.diverged
    nv = spec.nv
    # The platform's centre (x, y) and heading: q's first three entries on a planar robot, the
    # platform body's pose on a spatial one (sim.spatial_robot).
    pose = kinematics(spec).platform_series(series["q"]) if spatial else series["q"][:, :3]  # type: ignore[arg-type]
    met = _metrics.Metrics(
        duration_s=sim_s,
        aiae_m=out.sum_e / out.k_done if out.k_done else math.nan,
        max_error_m=out.max_e,
        final_error_m=final_e,
        max_force_n=out.max_force,
        max_wall_force_n=out.max_wall,
        max_contact_force_n=out.max_contact,
        contact_time_s=out.contact_steps * dt,
        platform_travel_m=_metrics.path_length(pose[:, :2]) if finite_end else math.nan,
        platform_displacement_m=float(np.hypot(*(pose[-1, :2] - pose[0, :2]))) if finite_end else math.nan,
        platform_max_displacement_m=_metrics.max_displacement(pose[:, :2]),
        platform_yaw_change_rad=float(pose[-1, 2] - pose[0, 2]) if finite_end else math.nan,
        arm_displacement_rad=float(np.linalg.norm(q_end[nv:] - q_start[nv:])) if finite_end else math.nan,
        arm_max_displacement_rad=_metrics.max_displacement(series["q"][:, nv:]),
        lyapunov_max=float(np.nanmax(v)) if np.isfinite(v).any() else math.nan,
        lyapunov_final=float(v[-1]) if v.size else math.nan,
        min_sonar_range_m=rep.min_range,
        servo_limited_steps=plant.servo_limited_steps,
        lost_track_at_s=_metrics.lost_track_at(series["t"], series["e"]),
    )
    return SimResult(
        scenario=sc.name, controller=controller, robot=robot if isinstance(robot, str) else spec.name,
        scenario_record=sc, options=dict(options, **run), metrics=met,
        t=series["t"], q=series["q"], dq=series["dq"], x=series["x"], r=series["r"], e=series["e"],
        force=series["force"], platform_command=series["cmd"], actuation=series["actuation"], dphi=series["dphi"], v=v,
        diverged=out.diverged, stop_reason=out.stop_reason, warnings=plant.warnings(),
        wall_s=wall_s, realtime_factor=sim_s / wall_s if wall_s > 0 else math.inf,
        backend="generated" if generated or getattr(ctrl, "backend", "numpy") == "generated" else "numpy", loop=loop, circle_centre=centre,
        plausibility=sc.plausibility() + (limit_remarks(spec, series["t"], series["q"], series["actuation"])  # type: ignore[arg-type]
                                          if spatial else []),
        walls=plant.walls, obstacles=plant.obstacles, forces=plant.forces,
        warning_messages=list(plant.messages), max_condition=max_condition, platform_pose=pose,
    )
