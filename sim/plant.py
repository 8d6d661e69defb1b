"""The MuJoCo plant: a robot file with the paper's actuation and a scenario's world.

Actuation (Section 2.2, Eq. 9): the platform is velocity controlled through an inner servo the
outer controller cannot see into (:mod:`sim.servo`), or, for the all-torque controller of
Eq. 24, driven by force motors. The arm takes torques through ``motor`` actuators rather than
``qfrc_applied``: the commanded torque then shows up in ``actuator_force`` for logging, a robot
file's ``max_torque`` becomes the motor's ``ctrlrange`` (a real saturation of the motor, not an
edit of the command), and ``qfrc_applied`` / ``xfrc_applied`` stay free for the world's forces.
Under the velocity controller (Eq. 23, "each joint is controlled by a PID controller") the arm
joints can instead be velocity servoed like the platform (``arm="velocity"``): the loops then live
in the drives and run at the physics rate, as real velocity-controlled joints do.

The world (:mod:`sim.environment`): forces at named points (``"platform"``, ``"seg<k>"`` = the
end of arm segment k, ``"tool"``) through ``xfrc_applied``; walls that push the tool point out
with k · penetration (a spring on the tool point, so the force *is* k · penetration, exactly;
MuJoCo's soft contacts would add their own impedance); static cylinders the arm collides with
(MuJoCo contacts, forces from ``mj_contactForce``) or only the sonar sees (:mod:`sim.sonar`).

Timing: one :meth:`Plant.step` is one control period. It finishes the physics step the
command belongs to (``mj_step2``), runs any further substeps, and computes the next state's
kinematics (``mj_step1``), so :attr:`Plant.q`, :attr:`Plant.dq` and the site positions always
describe the state the next command is computed from. World forces are computed from that
state and held over the period. Divergence (any MuJoCo warning: NaN or huge q, q̇, q̈ or a bad
control; or time that did not advance) raises :class:`DivergenceError` from the step in which it
happened, with the state; MuJoCo's own automatic reset is disabled so that state is not lost.
Within :meth:`Plant.capturing_warnings` MuJoCo's warning text goes into :attr:`Plant.messages`
(for the run's result) instead of onto the terminal.
"""

from __future__ import annotations

import math
from contextlib import contextmanager
from dataclasses import dataclass
from typing import TYPE_CHECKING, Callable, Iterator, Sequence

import numpy as np
from numpy.typing import ArrayLike, NDArray

from symbolic.errors import DivergenceError, ScenarioError
from symbolic.robot import RobotSpec, load_robot

from . import mjcf
from .environment import ExternalForce, Obstacle, Wall
from .servo import CommandPath, PlatformServo, VelocityServo, servo_actuators
from .sonar import SonarRing

if TYPE_CHECKING:
    import mujoco

__all__ = ["ARM_MODES", "PLATFORM_MODES", "Plant"]

PLATFORM_MODES = ("velocity", "torque")
ARM_MODES = ("torque", "velocity")
#: Warning messages a plant keeps (a diverging step gives three or four; the rest would repeat them).
MAX_MESSAGES = 50
Array = NDArray[np.float64]


@dataclass
class _Applier:
    body: int
    site: int
    force: tuple[float, float]
    start: float
    stop: float


class Plant:
    """A robot in MuJoCo with the paper's actuation and a scenario's world.

    Args:
        robot: a :class:`RobotSpec`, a shipped robot's name or a robot file's path.
        control_rate_hz: the outer controller's rate; one :meth:`step` is one period.
        substeps: physics steps per control period (servos run at the physics rate).
        platform: ``"velocity"`` (servo; :meth:`step` takes q̇_vc) or ``"torque"`` (τ_v).
        arm: ``"torque"`` (motors; :meth:`step` takes τ_t) or ``"velocity"`` (servos; q̇_tc).
        servo: the platform's servo; arm_servo: the arm joints' (``arm="velocity"``).
        walls, obstacles, forces: the world.
        sonar: a sonar ring on the platform, or ``None``.
        q0: the initial configuration (default all zeros).

    Raises:
        ScenarioError: a bad rate or mode, an unknown force point, or a servo too fast for the
            physics step.
    """

    def __init__(
        self,
        robot: "RobotSpec | str",
        *,
        control_rate_hz: float = 1000.0,
        substeps: int = 1,
        platform: str = "velocity",
        arm: str = "torque",
        servo: VelocityServo = PlatformServo(),
        arm_servo: VelocityServo = VelocityServo(bandwidth_hz=50.0),
        walls: Sequence[Wall] = (),
        obstacles: Sequence[Obstacle] = (),
        forces: Sequence[ExternalForce] = (),
        sonar: SonarRing | None = None,
        q0: ArrayLike | None = None,
    ) -> None:
        import mujoco

        self.spec = spec = load_robot(robot)
        if not (isinstance(control_rate_hz, (int, float)) and math.isfinite(control_rate_hz) and control_rate_hz > 0):
            raise ScenarioError(f"control rate must be a finite number of Hz > 0, got {control_rate_hz!r}")
        if isinstance(substeps, bool) or not (isinstance(substeps, int) and substeps >= 1):
            raise ScenarioError(f"substeps must be an integer >= 1, got {substeps!r}")
        if platform not in PLATFORM_MODES:
            raise ScenarioError(f"unknown platform mode {platform!r}; known: {PLATFORM_MODES}")
        if arm not in ARM_MODES:
            raise ScenarioError(f"unknown arm mode {arm!r}; known: {ARM_MODES}")
        if arm == "velocity" and platform != "velocity":
            raise ScenarioError("a velocity-servoed arm needs a velocity-servoed platform (the velocity controller)")
        self.control_rate_hz, self.substeps = float(control_rate_hz), substeps
        self.platform_mode, self.arm_mode, self.servo, self.arm_servo = platform, arm, servo, arm_servo
        self.dt = 1.0 / control_rate_hz
        self.physics_dt = self.dt / substeps
        self.walls, self.obstacles, self.forces, self.sonar = tuple(walls), tuple(obstacles), tuple(forces), sonar
        self.n, self.nv, self.nt = spec.n, spec.nv, spec.nt
        q_init = np.zeros(spec.n) if q0 is None else np.asarray(q0, dtype=float)

        # Servo gains scale with what each joint carries, read from MuJoCo's H at q0: the whole
        # robot's mass for x and y, the yaw inertia (arm included), H_ii for an arm joint.
        probe = mjcf.build_model(spec, timestep=self.physics_dt)
        pdata = mujoco.MjData(probe)
        mjcf.set_state(probe, pdata, q_init, np.zeros(spec.n))
        H = np.zeros((probe.nv, probe.nv))
        mujoco.mj_fullM(probe, pdata, H)
        self.servo_mass = tuple(float(v) for v in np.diag(H))
        actuators = self._actuators(H)

        extras = mjcf.MjcfExtras(
            worldbody=tuple(o.mjcf() for o in self.obstacles) + tuple(w.mjcf(f"wall{k}") for k, w in enumerate(self.walls)),
            actuator=actuators,
        )
        collide = any(o.collides_with_arm for o in self.obstacles)
        self.model = model = mjcf.build_model(spec, timestep=self.physics_dt, extras=extras, arm_collisions=collide)
        if model.nq != spec.n or model.nv != spec.n:
            raise ScenarioError(f"the plant must have only the robot's {spec.n} joints; the world added {model.nv - spec.n}")
        # Divergence is ours to report: MuJoCo's automatic reset would replace the state that
        # went bad by the initial one before we could look at it.
        model.opt.disableflags |= int(mujoco.mjtDisableBit.mjDSBL_AUTORESET)
        # Nothing can touch when no obstacle collides with the arm (every robot geom has
        # contype 0 otherwise), and without joint ranges nothing else constrains: skipping the
        # collision and constraint stages is a fifth of a step's cost and changes no result.
        # Energy is not read by the plant.
        if not collide:
            model.opt.disableflags |= int(mujoco.mjtDisableBit.mjDSBL_CONTACT)
            if all(link.limits is None for link in spec.arm):
                model.opt.disableflags |= int(mujoco.mjtDisableBit.mjDSBL_CONSTRAINT)
        model.opt.enableflags &= ~int(mujoco.mjtEnableBit.mjENBL_ENERGY)
        if platform == "velocity" and servo.limits:
            for j, limit in enumerate((servo.max_force, servo.max_force, servo.max_yaw_torque)):
                if limit is not None:
                    model.jnt_actfrclimited[j] = 1
                    model.jnt_actfrcrange[j] = (-limit, limit)
        self.data = data = mujoco.MjData(model)
        self._mj = mujoco
        self._step1, self._step2, self._mj_step = mujoco.mj_step1, mujoco.mj_step2, mujoco.mj_step
        self.q: Array = data.qpos  # views: always the current state
        self.dq: Array = data.qvel
        self._ctrl = data.ctrl
        self._xfrc, self._site_xpos, self._xipos = data.xfrc_applied, data.site_xpos, data.xipos
        self._tool_site = self._site_id("tool")
        self._tool_body = int(model.site_bodyid[self._tool_site])
        self._appliers = [self._applier(f) for f in self.forces]
        self._force_bodies = sorted({a.body for a in self._appliers} | ({self._tool_body} if self.walls else set()))
        self._obstacle_geoms = frozenset(
            mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_GEOM, o.name) for o in self.obstacles if o.collides_with_arm
        )
        self._warnings = memoryview(data.warning.number)
        self.messages: list[str] = []
        self._path = CommandPath(servo, spec, control_rate_hz) if platform == "velocity" else None
        self.reset(q_init)

    # ------------------------------------------------------------------ set-up
    def _actuators(self, H: Array) -> tuple[str, ...]:
        spec, nv = self.spec, self.nv
        if self.platform_mode == "torque":
            out = [f'<motor name="force_{j}" joint="{j}"/>' for j in ("x", "y", "yaw")]
        else:
            self.servo.check_step(self.physics_dt, what="platform servo")
            prop, integ = servo_actuators(("x", "y", "yaw"), (H[0, 0], H[1, 1], H[2, 2]), self.servo)
            if self.arm_mode == "velocity":
                Ht = H[nv:, nv:]
                coupling = float(np.max(np.linalg.eigvals(np.linalg.solve(Ht, np.diag(np.diag(Ht)))).real))
                self.arm_servo.check_step(self.physics_dt, coupling, what="arm joint servo")
                p2, i2 = servo_actuators([f"q{i}" for i in range(1, self.nt + 1)], [float(v) for v in np.diag(Ht)], self.arm_servo)
                prop, integ = prop + p2, integ + i2
            out = prop + integ
        if self.arm_mode == "torque":
            for i, link in enumerate(spec.arm, start=1):
                rng = f' ctrlrange="{-link.max_torque!r} {link.max_torque!r}"' if link.max_torque is not None else ""
                out.append(f'<motor name="torque_q{i}" joint="q{i}"{rng}/>')
        return tuple(out)

    def _site_id(self, name: str) -> int:
        sid = self._mj.mj_name2id(self.model, self._mj.mjtObj.mjOBJ_SITE, name)
        if sid < 0:
            raise ScenarioError(f"no site {name!r} in the model; sites are {mjcf.site_names(self.spec)}")
        return int(sid)

    def _applier(self, f: ExternalForce) -> _Applier:
        if f.point in ("platform", "tool"):
            site = "platform_center" if f.point == "platform" else "tool"
        elif f.point.startswith("seg") and f.point[3:].isdigit() and 1 <= int(f.point[3:]) <= self.nt:
            site = f"{f.point}_end"
        else:
            valid = ["platform", "tool"] + [f"seg{k}" for k in range(1, self.nt + 1)]
            raise ScenarioError(f"unknown force point {f.point!r}; valid points on this robot: {valid}")
        sid = self._site_id(site)
        return _Applier(int(self.model.site_bodyid[sid]), sid, (float(f.force[0]), float(f.force[1])), f.start_s, f.stop_s)

    # ------------------------------------------------------------------ state
    def reset(self, q0: ArrayLike, dq0: ArrayLike | None = None) -> None:
        """Put the robot in ``q0`` at rest (or at ``dq0``), time 0, servo integrators at q0."""
        self._mj.mj_resetData(self.model, self.data)
        mjcf.set_state(self.model, self.data, q0, np.zeros(self.n) if dq0 is None else dq0, forward=False)
        na = self.model.na  # the integral actuators pull their joints towards their activation
        self.data.act[:] = self.data.qpos[:na]
        if self._path is not None:
            self._path.reset()
        self.wall_force = np.zeros(2)
        self.wall_force_magnitude = 0.0
        self.contact_force = 0.0
        self.messages = []
        self._step1(self.model, self.data)
        self.t = 0.0

    @property
    def servo_limited_steps(self) -> int:
        """Platform command samples changed by the servo's speed/acceleration limits."""
        return 0 if self._path is None else self._path.limited

    @property
    def force_magnitude(self) -> float:
        """The world's force on the robot now: wall force + arm contact forces (N)."""
        return self.wall_force_magnitude + self.contact_force

    @property
    def tool(self) -> Array:
        """The tool point (x, y) of the current state (a copy)."""
        return self._site_xpos[self._tool_site, :2].copy()

    def site(self, name: str) -> Array:
        """Position (x, y) of a named site in the current state."""
        return self._site_xpos[self._site_id(name), :2].copy()

    def warnings(self) -> dict[str, int]:
        """MuJoCo warnings since the last reset, by name (empty in a healthy run)."""
        return mjcf.warning_counts(self.data)

    def _keep_message(self, message: str) -> None:
        if len(self.messages) < MAX_MESSAGES:
            self.messages.append(str(message))

    @contextmanager
    def capturing_warnings(self) -> Iterator[list[str]]:
        """MuJoCo's warning text goes into :attr:`messages` (yielded) rather than onto the terminal.

        MuJoCo's warning handler is process-wide (``mju_user_warning``), so it is installed only
        for the ``with`` block and the previous one restored after it; the counts stay in
        :meth:`warnings` either way.
        """
        mj = self._mj
        previous = mj.get_mju_user_warning()
        mj.set_mju_user_warning(self._keep_message)
        try:
            yield self.messages
        finally:
            mj.set_mju_user_warning(previous)

    def sonar_ranges(self, rng: np.random.Generator | None = None) -> Array:
        """One sonar sweep from the current platform pose (see :meth:`SonarRing.measure`)."""
        if self.sonar is None:
            raise ScenarioError("this plant has no sonar ring; build it with sonar=SonarRing(...)")
        return self.sonar.measure(self.q[:3], self.obstacles, self.walls, rng)

    # ------------------------------------------------------------------ the step
    def step(self, platform_command: Array, arm_command: Array) -> None:
        """Apply one period's command and advance the physics by one control period.

        Args:
            platform_command: q̇_vc (velocity platform, 3 entries) or τ_v (torque platform).
            arm_command: τ_t (torque arm, N m) or q̇_tc (velocity arm, rad/s), one per joint.

        Raises:
            DivergenceError: MuJoCo warned or time did not advance; the message holds the state.
        """
        ctrl, nv = self._ctrl, self.nv
        if self._path is None:
            ctrl[0:nv] = platform_command
            ctrl[nv:] = arm_command
        else:
            cmd = platform_command if self._path.plain else self._path(platform_command)
            if self.arm_mode == "velocity":
                n = self.n
                ctrl[0:nv] = cmd
                ctrl[nv:n] = arm_command
                ctrl[n : n + nv] = cmd
                ctrl[n + nv :] = arm_command
            else:
                ctrl[0:nv] = cmd
                ctrl[nv : 2 * nv] = cmd
                ctrl[2 * nv :] = arm_command
        if self._force_bodies:
            self._apply_world()
        model, data = self.model, self.data
        self._step2(model, data)
        if self._obstacle_geoms:
            self._measure_contacts()
        for _ in range(self.substeps - 1):
            self._mj_step(model, data)
        self._step1(model, data)
        t = data.time
        if t <= self.t or any(self._warnings):
            self._diverged(t)
        self.t = t

    def stepper(self) -> Callable[[Array, Array], None]:
        """:meth:`step` as a closure over its locals, for a loop that calls it every period.

        In the common case (a plain servo path, torque-driven arm, no world forces, one physics
        step a period) a step is three copies, two MuJoCo calls and the checks; at 1 kHz the
        attribute look-ups of the general method are a measurable share of that. Otherwise
        this returns :meth:`step` itself. Both behave identically.
        """
        plain = self._path is None or self._path.plain
        if not plain or self.arm_mode != "torque" or self._force_bodies or self._obstacle_geoms or self.substeps > 1:
            return self.step
        ctrl, model, data, warn = self._ctrl, self.model, self.data, self._warnings
        step1, step2 = self._step1, self._step2
        plant = self
        velocity = self._path is not None
        nv, nv2 = self.nv, 2 * self.nv

        def step(platform_command: Array, arm_command: Array) -> None:
            ctrl[0:nv] = platform_command
            if velocity:
                ctrl[nv:nv2] = platform_command
                ctrl[nv2:] = arm_command
            else:
                ctrl[nv:] = arm_command
            step2(model, data)
            step1(model, data)
            t = data.time
            if t <= plant.t or any(warn):
                plant._diverged(t)
            plant.t = t

        return step

    def _apply_world(self) -> None:
        xfrc, xpos, t = self._xfrc, self._site_xpos, self.t
        for b in self._force_bodies:
            xfrc[b] = 0.0
        for a in self._appliers:
            if a.start <= t < a.stop:
                self._push(a.body, xpos[a.site], a.force)
        if self.walls:
            p = xpos[self._tool_site]
            fx = fy = 0.0
            for w in self.walls:
                depth = w.penetration(p)
                if depth > 0.0:
                    mag = w.stiffness * depth
                    if w.damping:
                        v = self._tool_velocity()
                        mag = max(0.0, mag - w.damping * (v[0] * w.normal[0] + v[1] * w.normal[1]))
                    fx += mag * w.normal[0]
                    fy += mag * w.normal[1]
            self.wall_force = np.array([fx, fy])
            self.wall_force_magnitude = math.hypot(fx, fy)
            if fx or fy:
                self._push(self._tool_body, p, (fx, fy))

    def _push(self, body: int, point: Array, force: tuple[float, float]) -> None:
        # xfrc_applied acts at the body's centre of mass: a force F at p adds the moment
        # (p − c) × F. Every site and centre of mass lies in the plane z = 0, so only M_z remains.
        row, c = self._xfrc[body], self._xipos[body]
        fx, fy = force
        row[0] += fx
        row[1] += fy
        row[5] += (point[0] - c[0]) * fy - (point[1] - c[1]) * fx

    def _tool_velocity(self) -> Array:
        jac = np.zeros((3, self.model.nv))
        self._mj.mj_jacSite(self.model, self.data, jac, None, self._tool_site)
        return jac[:2] @ self.data.qvel  # type: ignore[no-any-return]

    def _measure_contacts(self) -> None:
        data, total = self.data, 0.0
        if data.ncon:
            out = np.zeros(6)
            for i in range(data.ncon):
                c = data.contact[i]
                if c.geom1 in self._obstacle_geoms or c.geom2 in self._obstacle_geoms:
                    self._mj.mj_contactForce(self.model, data, i, out)
                    total += math.sqrt(out[0] ** 2 + out[1] ** 2 + out[2] ** 2)
        self.contact_force = total

    def _diverged(self, t: float) -> None:
        warns = self.warnings()
        reason = (f"MuJoCo warned {warns}" if warns else
                  f"time did not advance: it was {self.t:.6f} s before the step and is {t:.6f} s after it")
        raise DivergenceError(
            f"simulation diverged in the step from t = {self.t:.6f} s ({reason}); state after it: "
            f"q = {np.array2string(self.data.qpos, precision=6)}, dq = {np.array2string(self.data.qvel, precision=6)}"
        )
