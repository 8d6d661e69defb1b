"""The MuJoCo plant of a spatial robot: its own description, the paper's actuation, a scenario's world.

:class:`SpatialPlant` is :class:`sim.plant.Plant` for a robot file of the second form
(:class:`~symbolic.spatial.spec.SpatialSpec`): the same step, timing, divergence and warning
handling, the same command layout, built from MuJoCo's own reading of the description
(:func:`symbolic.spatial.mujoco_model.mujoco_spec`: locked joints removed, the [base] added,
gravity set, tool site ``cc_tool``) edited through ``MjSpec``:

* **Actuation.** The description's own actuators are removed (the UR5 MJCF's base motors): the
  actuation is the paper's. Every velocity joint gets the velocity servo of :mod:`sim.servo`
  (a PI loop as a ``velocity`` and an ``intvelocity`` actuator, gains ∝ what the joint carries,
  H_ii of MuJoCo's H at q0), whatever the joint: the base's slides and yaw as on the planar
  platform, and a velocity joint of the arm (a UR5 shoulder listed under ``velocity``) the same
  loop with its own H_ii, as the planar arm's joints get under velocity control. Torque joints get
  ``motor`` actuators; the description's effort limits stay the joints' ``actuatorfrcrange``, so a
  motor saturates where the real one does. Under torque control (Eq. 24) the velocity joints get
  motors too; under velocity control (Eq. 23) the torque joints get the arm servo.
* **Gravity** is on (the description's, or the robot file's). The servos' integrators start
  preloaded with the gravity torque of their joint at q0 (``act = q0 + g_i(q0) / k_i``): the run
  starts at rest in equilibrium, as a drive that held the robot before t = 0 would have it, and
  not with a sag while the integral winds up. The torque-controlled laws carry ĝ themselves.
* **Collision proxies.** A URDF read without meshes has no geometry: a sphere (radius
  :data:`TOOL_RADIUS`) marks the tool point and a cylinder of the ``[base]`` ``radius`` the
  base's footprint, from the floor to the arm's mount; a description's own geoms stay. They
  collide (contype bit :data:`sim.mjcf.ARM_COLLISION_BIT`) only with obstacles that collide with
  the arm, never with each other; otherwise contacts are off, as on the planar plant.
* **The world.** Walls are vertical planes that push the tool point out with k · depth (a spring
  on the tool point, as on the planar plant, so the force is exactly k · depth), drawn as slabs
  through the tool's height. A force acts at a point of :func:`sim.spatial_robot.force_points`
  (``platform``, ``tool``, ``seg<k>``, a body of the description) through ``xfrc_applied``, with
  the full moment (p − c) × F about the body's centre of mass.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING, Any, Sequence

import numpy as np
from numpy.typing import ArrayLike, NDArray

from symbolic.errors import ScenarioError

from .environment import ExternalForce, Obstacle, Wall
from .mjcf import ARM_COLLISION_BIT
from .plant import ARM_MODES, PLATFORM_MODES, Plant, _Applier
from .servo import CommandPath, PlatformServo, VelocityServo
from .sonar import SonarRing
from .spatial_robot import ForcePoint, force_points, kinematics

if TYPE_CHECKING:
    import mujoco

    from symbolic.spatial.spec import SpatialSpec

__all__ = ["SpatialPlant", "TOOL_RADIUS"]

Array = NDArray[np.float64]

#: m, the tool proxy's radius (a fingertip-sized sphere).
TOOL_RADIUS = 0.03
#: m, half the height of a wall's slab above and below the tool's start height (drawing only).
_WALL_HALF_HEIGHT = 0.5


def _coupling(H: Array) -> float:
    """λ_max(H⁻¹ diag H): the stiffest mode of per-joint gains ∝ diag H on coupled joints (1 when uncoupled)."""
    return float(np.max(np.linalg.eigvals(np.linalg.solve(H, np.diag(np.diag(H)))).real))


class SpatialPlant(Plant):
    """A spatial robot in MuJoCo with the paper's actuation and a scenario's world (see the module docstring).

    Args: as :class:`sim.plant.Plant`; ``robot`` is a :class:`SpatialSpec`.

    Raises:
        ScenarioError: a bad rate or mode, a servo too fast for the physics step, an unknown force
            point, obstacles or a sonar (not modelled for spatial robots yet), platform limits on
            velocity joints that are not the base's x, y and yaw, or a robot whose velocity joints
            do not come first in MuJoCo's joint order.
    """

    def __init__(
        self,
        robot: "SpatialSpec",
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

        from symbolic.spatial.mujoco_model import TOOL_SITE, compile_model, mujoco_spec, qpos_index
        from symbolic.spatial.spec import BASE_JOINTS

        spec = robot
        self.spec = robot  # type: ignore[assignment]  # a Plant whose robot is a SpatialSpec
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
        if obstacles or sonar is not None:
            raise ScenarioError(f"obstacles and the sonar ring are modelled for planar robots only, not for {spec.name!r}")
        self.control_rate_hz, self.substeps = float(control_rate_hz), substeps
        self.platform_mode, self.arm_mode, self.servo, self.arm_servo = platform, arm, servo, arm_servo
        self.dt = 1.0 / control_rate_hz
        self.physics_dt = self.dt / substeps
        self.walls, self.obstacles, self.forces, self.sonar = tuple(walls), (), tuple(forces), None
        self.n, self.nv, self.nt, self.m = spec.n, spec.nv, spec.nt, spec.m
        q_init = np.zeros(spec.n) if q0 is None else np.asarray(q0, dtype=float)
        self._kin = kinematics(spec)
        points = force_points(spec)
        for f in self.forces:
            if f.point not in points:
                raise ScenarioError(f"unknown force point {f.point!r} on robot {spec.name!r}; valid points: platform, tool, "
                                    f"seg1 ... seg{spec.nt}, or a body: {', '.join(list(points)[2 + spec.nt:][:30])}")

        ms = mujoco_spec(spec)
        for actuator in list(ms.actuators):  # the description's own: the actuation is the paper's
            ms.delete(actuator)
        ms.option.timestep = self.physics_dt
        # implicitfast: the velocity servos' stiff proportional gains integrate implicitly (see sim.mjcf).
        ms.option.integrator = mujoco.mjtIntegrator.mjINT_IMPLICITFAST
        tool_site = ms.site(TOOL_SITE)
        tool_site.parent.add_geom(name="cc_tool_proxy", type=mujoco.mjtGeom.mjGEOM_SPHERE, size=[TOOL_RADIUS, 0, 0],
                                  pos=list(tool_site.pos), rgba=[0.1, 0.8, 0.1, 1.0])
        if spec.base is not None:
            from symbolic.spatial.reduce import BASE_BODY

            half = max(spec.base.mount[2], 0.1) / 2
            ms.body(BASE_BODY).add_geom(name="cc_base_proxy", type=mujoco.mjtGeom.mjGEOM_CYLINDER,
                                        size=[spec.base.radius, half, 0], pos=[0.0, 0.0, half], rgba=[0.3, 0.4, 0.6, 1.0])
        for geom in ms.geoms:  # nothing of the robot collides unless an obstacle asks (none yet: see Raises)
            geom.contype, geom.conaffinity = 0, 0
            geom.density = 0.0  # proxies carry no mass: every body's inertia is the description's
        ms.worldbody.add_geom(name="floor", type=mujoco.mjtGeom.mjGEOM_PLANE, size=[10, 10, 0.1], contype=0, conaffinity=0,
                              rgba=[0.8, 0.8, 0.8, 1.0])
        probe = compile_model(ms, spec)
        qadr, dadr = qpos_index(probe, spec)
        if not (np.array_equal(qadr, np.arange(spec.n)) and np.array_equal(dadr, np.arange(spec.n))
                and probe.nq == probe.nv == spec.n):
            raise ScenarioError(
                f"robot {spec.name!r}: the plant needs MuJoCo's joints in the toolkit's q order (velocity joints first, "
                f"then the torque joints root to tool); MuJoCo orders them {list(qadr)}"
            )
        pdata = mujoco.MjData(probe)
        pdata.qpos[:] = q_init
        mujoco.mj_forward(probe, pdata)
        H = np.zeros((spec.n, spec.n))
        mujoco.mj_fullM(probe, pdata, H)
        self.servo_mass = tuple(float(v) for v in np.diag(H))

        # World geometry: walls as slabs through the tool's start height (drawing only).
        z_tool = float(pdata.site_xpos[mujoco.mj_name2id(probe, mujoco.mjtObj.mjOBJ_SITE, TOOL_SITE)][2])
        for k, w in enumerate(self.walls):
            nx, ny = w.normal
            a = math.atan2(ny, nx)
            ms.worldbody.add_geom(name=f"wall{k}", type=mujoco.mjtGeom.mjGEOM_BOX, size=[0.05, 2.0, _WALL_HALF_HEIGHT],
                                  pos=[w.point[0] - 0.05 * nx, w.point[1] - 0.05 * ny, z_tool],
                                  quat=[math.cos(a / 2), 0.0, 0.0, math.sin(a / 2)], rgba=[0.6, 0.6, 0.6, 0.5],
                                  contype=0, conaffinity=0)
        # Force points as sites, so the world's forces use the planar plant's machinery.
        force_sites: dict[str, str] = {}
        for f in self.forces:
            if f.point not in force_sites:
                force_sites[f.point] = self._force_site(ms, points[f.point], f"cc_force_{len(force_sites)}")
        self._actuate(ms, H, BASE_JOINTS)
        self.model = model = compile_model(ms, spec)
        model.opt.disableflags |= int(mujoco.mjtDisableBit.mjDSBL_AUTORESET)
        model.opt.disableflags |= int(mujoco.mjtDisableBit.mjDSBL_CONTACT)  # no geom collides (see above)
        model.opt.enableflags &= ~int(mujoco.mjtEnableBit.mjENBL_ENERGY)
        if not model.jnt_limited.any():
            model.opt.disableflags |= int(mujoco.mjtDisableBit.mjDSBL_CONSTRAINT)
        if platform == "velocity" and servo.limits:
            for name, limit in zip(BASE_JOINTS, (servo.max_force, servo.max_force, servo.max_yaw_torque)):
                if limit is not None:
                    j = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, name)
                    model.jnt_actfrclimited[j] = 1
                    model.jnt_actfrcrange[j] = (-limit, limit)
        self.data = data = mujoco.MjData(model)
        self._mj = mujoco
        self._step1, self._step2, self._mj_step = mujoco.mj_step1, mujoco.mj_step2, mujoco.mj_step
        self.q: Array = data.qpos
        self.dq: Array = data.qvel
        self._ctrl = data.ctrl
        self._xfrc, self._site_xpos, self._xipos = data.xfrc_applied, data.site_xpos, data.xipos
        self._tool_site = self._site_id(TOOL_SITE)
        self._tool_body = int(model.site_bodyid[self._tool_site])
        self._appliers = [
            _Applier(int(model.site_bodyid[sid]), sid, (float(f.force[0]), float(f.force[1])), f.start_s, f.stop_s)
            for f in self.forces for sid in (self._site_id(force_sites[f.point]),)
        ]
        self._force_bodies = sorted({a.body for a in self._appliers} | ({self._tool_body} if self.walls else set()))
        self._obstacle_geoms = frozenset()
        self._warnings = memoryview(data.warning.number)
        self.messages: list[str] = []
        self._path = CommandPath(servo, spec, control_rate_hz) if platform == "velocity" else None
        self._integral = self._integral_actuators()
        self.reset(q_init)

    # ------------------------------------------------------------------ set-up
    def _actuate(self, ms: "mujoco.MjSpec", H: Array, base_joints: tuple[str, ...]) -> None:
        """The paper's actuators, in the planar plant's order: servo proportional, servo integral, motors."""
        import mujoco

        spec, nv = self.spec, self.nv
        names = spec.joint_names
        joint = mujoco.mjtTrn.mjTRN_JOINT

        def add(name: str, target: str) -> Any:
            return ms.add_actuator(name=name, target=target, trntype=joint)

        if self.platform_mode == "torque":
            for j in names[:nv]:
                add(f"force_{j}", j).set_to_motor()
        else:
            if self.servo.limits and tuple(names[:nv]) != base_joints:
                raise ScenarioError(f"the platform servo's limits are speeds and accelerations of the base's x, y and yaw; "
                                    f"robot {spec.name!r} servoes {list(names[:nv])}")
            self.servo.check_step(self.physics_dt, _coupling(H[:nv, :nv]), what="velocity joint servo")
            servoed = [(j, self.servo, float(H[i, i])) for i, j in enumerate(names[:nv])]
            if self.arm_mode == "velocity":
                self.arm_servo.check_step(self.physics_dt, _coupling(H[nv:, nv:]), what="arm joint servo")
                servoed += [(j, self.arm_servo, float(H[nv + i, nv + i])) for i, j in enumerate(names[nv:])]
            for j, s, mass in servoed:
                kv, _ = s.gains(mass)
                add(f"servo_p_{j}", j).set_to_velocity(kv=kv)
            for j, s, mass in servoed:
                _, ki = s.gains(mass)
                a = add(f"servo_i_{j}", j)
                a.set_to_intvelocity(kp=ki)
                # actrange only bounds the integrator state (anti-windup far beyond any scenario).
                a.actlimited, a.actrange = 1, [-1e6, 1e6]
        if self.arm_mode == "torque":
            for j in names[nv:]:
                add(f"torque_{j}", j).set_to_motor()

    def _force_site(self, ms: "mujoco.MjSpec", point: ForcePoint, name: str) -> str:
        from symbolic.spatial.mujoco_model import TOOL_SITE

        if point.kind == "tool":
            return TOOL_SITE
        pos = list(ms.joint(point.joint).pos) if point.kind == "anchor" else [0.0, 0.0, 0.0]
        ms.body(point.body).add_site(name=name, pos=pos)
        return name

    def _integral_actuators(self) -> list[tuple[int, int, float]]:
        """(activation address, dof, k_i) of each integral servo actuator."""
        model = self.model
        out = []
        for a in range(model.nu):
            if model.actuator_dyntype[a] == self._mj.mjtDyn.mjDYN_INTEGRATOR:
                j = int(model.actuator_trnid[a, 0])
                # intvelocity: force = k_i (act − q): gainprm[0] = k_i, biasprm[1] = −k_i.
                out.append((int(model.actuator_actadr[a]), int(model.jnt_dofadr[j]), float(model.actuator_gainprm[a, 0])))
        return out

    def _site_id(self, name: str) -> int:
        sid = self._mj.mj_name2id(self.model, self._mj.mjtObj.mjOBJ_SITE, name)
        if sid < 0:
            raise ScenarioError(f"no site {name!r} in the plant of {self.spec.name!r}")
        return int(sid)

    # ------------------------------------------------------------------ state
    def reset(self, q0: ArrayLike, dq0: ArrayLike | None = None) -> None:
        """Put the robot in ``q0`` at rest (or at ``dq0``), time 0, servo integrators holding it against gravity."""
        from numeric.state import as_state

        mj, model, data = self._mj, self.model, self.data
        mj.mj_resetData(model, data)
        data.qpos[:] = as_state(q0, self.n, "q", finite=True)
        data.qvel[:] = 0.0 if dq0 is None else as_state(dq0, self.n, "dq", finite=True)
        # The gravity torque the servos must hold, from a scratch copy: data itself stays as the
        # planar plant leaves it (no actuator force yet: nothing acted before t = 0).
        scratch = mj.MjData(model)
        scratch.qpos[:] = data.qpos
        mj.mj_forward(model, scratch)
        bias = scratch.qfrc_bias  # C(q, 0) 0 + g(q) at rest
        for adr, dof, ki in self._integral:
            data.act[adr] = data.qpos[dof] + (bias[dof] / ki if ki > 0 else 0.0)
        if self._path is not None:
            self._path.reset()
        self.wall_force = np.zeros(2)
        self.wall_force_magnitude = 0.0
        self.contact_force = 0.0
        self.messages = []
        self._step1(model, data)
        self.t = 0.0

    @property
    def tool(self) -> Array:
        """The task's x of the current state (a copy): (x, y) for a 'planar' task, (x, y, z) for 'position',
        [p; φ] for 'pose' (φ the rotation vector of the tool site's orientation, as the model's x)."""
        if self.m == 6:
            from numeric.orientation import rotation_vector

            R = self.data.site_xmat[self._tool_site].reshape(3, 3)
            return np.concatenate([self._site_xpos[self._tool_site], rotation_vector(R)])
        return self._site_xpos[self._tool_site, : self.m].copy()

    def site(self, name: str) -> Array:
        """Position (x, y, z) of a named site in the current state."""
        return self._site_xpos[self._site_id(name)].copy()

    def sonar_ranges(self, rng: np.random.Generator | None = None) -> Array:
        raise ScenarioError(f"the plant of {self.spec.name!r} has no sonar ring (planar robots only)")

    # ------------------------------------------------------------------ the world
    def _push(self, body: int, point: Array, force: tuple[float, float]) -> None:
        # xfrc_applied acts at the body's centre of mass: a horizontal force F at p adds (p − c) × F.
        row, c = self._xfrc[body], self._xipos[body]
        fx, fy = force
        dx, dy, dz = point[0] - c[0], point[1] - c[1], point[2] - c[2]
        row[0] += fx
        row[1] += fy
        row[3] -= dz * fy
        row[4] += dz * fx
        row[5] += dx * fy - dy * fx
