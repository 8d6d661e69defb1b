"""What the simulation needs to know about a spatial robot (a :class:`~symbolic.spatial.spec.SpatialSpec`).

Read from MuJoCo's own reading of the robot's description (:func:`symbolic.spatial.mujoco_model.mujoco_spec`,
compiled once per robot and kept), never from a per-robot table:

* :class:`SpatialKinematics`: the drawn points of a configuration (the platform's centre, every
  torque joint's anchor, the tool point), the platform's pose, the arm's reach;
* :func:`initial_configuration`: the start of every scenario, the planar rule carried to 3D
  (platform at the origin heading +x, the tool straight ahead of the arm's root at ``reach`` of
  the arm's longest tool distance, at the root's height; see its docstring);
* :func:`force_points`: the points a scenario's force may act at (``platform``, ``tool``,
  ``seg<k>``, or any body of the description).

The **platform** of a spatial robot is the body its first velocity joint moves (the [base]'s
``holonomic_base``, the UR5 MJCF's ``base``); the **arm's root** is the anchor of its first torque
joint; **segment k** ends at the anchor of torque joint k + 1 (the last segment at the tool), as
the planar robot's segment k ends at joint k + 1's axis.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray

from symbolic.errors import ScenarioError

if TYPE_CHECKING:
    import mujoco

    from symbolic.spatial.spec import SpatialSpec

__all__ = ["ForcePoint", "SpatialKinematics", "force_points", "initial_configuration", "is_spatial", "kinematics",
           "limit_remarks"]

Array = NDArray[np.float64]

#: Joint-limit margin of the initial configuration: this fraction of each limited joint's range
#: stays free at either end, so that no limit constraint is active at the start.
LIMIT_MARGIN = 0.05
#: Seeds of the arm's longest-reach search (the seed posture, then this many seeded random ones).
REACH_SEEDS = 8
#: The initial tool point is solved to this distance from its target (m); well below any figure reported.
IK_TOLERANCE_M = 1e-10


def is_spatial(spec: Any) -> bool:
    """True for a robot file of the second form (a URDF/MJCF description)."""
    return getattr(spec, "kind", None) == "spatial"


@dataclass(frozen=True)
class ForcePoint:
    """Where a scenario's force acts on a spatial robot: a body and a point on it.

    Attributes:
        body: the MuJoCo body the force is applied to.
        kind: ``"body"`` (the body's origin), ``"anchor"`` (a joint's anchor, ``joint``) or ``"tool"``.
        joint: the joint whose anchor is the point (kind ``"anchor"``).
        start_joint: the joint the segment starts at (``seg<k>``; its direction defines "normal").
    """

    body: str
    kind: str
    joint: str | None = None
    start_joint: str | None = None


class SpatialKinematics:
    """MuJoCo's kinematics of a spatial robot's plant, for drawing, metrics and claims (no dynamics).

    One ``MjData`` serves every call, so one object must not be used from several threads at
    once (as a :class:`numeric.model.NumericModel`); :func:`kinematics` keeps one per process.

    Args:
        spec: the robot.
    """

    def __init__(self, spec: "SpatialSpec") -> None:
        import mujoco

        from symbolic.spatial.mujoco_model import TOOL_SITE, compile_model, mujoco_spec, qpos_index

        self.spec = spec
        self.model = model = compile_model(mujoco_spec(spec), spec)
        self.data = mujoco.MjData(model)
        self._mj = mujoco
        self.qadr, self.dadr = qpos_index(model, spec)
        self.n, self.nv = spec.n, spec.nv
        obj = mujoco.mjtObj
        self.tool_site = mujoco.mj_name2id(model, obj.mjOBJ_SITE, TOOL_SITE)
        self.joint_ids = [mujoco.mj_name2id(model, obj.mjOBJ_JOINT, name) for name in spec.joint_names]
        self.platform_body = int(model.jnt_bodyid[self.joint_ids[0]])
        self.platform_name = mujoco.mj_id2name(model, obj.mjOBJ_BODY, self.platform_body)
        self.arm_joints = self.joint_ids[spec.nv:]
        lo, hi = np.full(spec.n, -np.inf), np.full(spec.n, np.inf)
        for i, j in enumerate(self.joint_ids):
            if model.jnt_limited[j]:
                lo[i], hi[i] = model.jnt_range[j]
        self.lower, self.upper = lo, hi
        self._reach: float | None = None
        # The footprint drawn and the base's proxy: the [base]'s radius, else the widest cylinder
        # the description puts on the platform body (the UR5 MJCF's footprint), else the [base] default.
        cylinders = [float(model.geom_size[g, 0]) for g in range(model.ngeom)
                     if model.geom_bodyid[g] == self.platform_body and model.geom_type[g] == mujoco.mjtGeom.mjGEOM_CYLINDER]
        self.platform_radius = spec.base.radius if spec.base is not None else max(cylinders, default=0.3)

    # ------------------------------------------------------------------ kinematics
    def _at(self, q: Array) -> None:
        self.data.qpos[self.qadr] = q
        self._mj.mj_kinematics(self.model, self.data)

    def points(self, q: Array, hold_platform: Array | None = None) -> Array:
        """World (x, y, z) of the platform's centre, every torque joint's anchor and the tool point ((nt + 2, 3)).

        With ``hold_platform`` the velocity joints are set to it first (the arm's own motion only).
        """
        qq = np.array(q, dtype=float)
        if hold_platform is not None:
            qq[: self.nv] = hold_platform
        self._at(qq)
        d = self.data
        rows = [d.xpos[self.platform_body]] + [d.xanchor[j] for j in self.arm_joints] + [d.site_xpos[self.tool_site]]
        return np.array(rows, dtype=float)

    def platform_pose(self, q: Array) -> tuple[float, float, float]:
        """The platform body's world (x, y) and heading (rad, in (−π, π])."""
        self._at(np.asarray(q, dtype=float))
        p, R = self.data.xpos[self.platform_body], self.data.xmat[self.platform_body]
        return float(p[0]), float(p[1]), math.atan2(float(R[3]), float(R[0]))

    def platform_series(self, q: Array) -> Array:
        """(K, 3): the platform's x, y and unwrapped heading at every row of q (NaN rows stay NaN)."""
        out = np.full((len(q), 3), np.nan)
        for i, qi in enumerate(np.asarray(q, dtype=float)):
            if np.isfinite(qi).all():
                out[i] = self.platform_pose(qi)
        ok = np.isfinite(out[:, 2])
        out[ok, 2] = np.unwrap(out[ok, 2])
        return out

    def body_position(self, name: str, q: Array) -> Array:
        """World position of a body's origin at q."""
        b = self._mj.mj_name2id(self.model, self._mj.mjtObj.mjOBJ_BODY, name)
        if b < 0:
            raise ScenarioError(f"robot {self.spec.name!r} has no body {name!r}")
        self._at(np.asarray(q, dtype=float))
        return np.array(self.data.xpos[b], dtype=float)

    def tool(self, q: Array) -> Array:
        """The tool point (x, y, z)."""
        self._at(np.asarray(q, dtype=float))
        return np.array(self.data.site_xpos[self.tool_site], dtype=float)

    def _tool_jacobian(self, q: Array) -> tuple[Array, Array]:
        self._at(q)
        self._mj.mj_comPos(self.model, self.data)
        jac = np.zeros((3, self.model.nv))
        self._mj.mj_jacSite(self.model, self.data, jac, None, self.tool_site)
        return np.array(self.data.site_xpos[self.tool_site]), jac[:, self.dadr]

    def root(self, q: Array) -> Array:
        """The arm's root: the anchor of its first torque joint (world)."""
        self._at(np.asarray(q, dtype=float))
        return np.array(self.data.xanchor[self.arm_joints[0]], dtype=float)

    # ------------------------------------------------------------------ the arm's reach
    def seed(self) -> Array:
        """The seed posture: each joint at the middle of its limits, 0 if it has none (the base's) or a whole
        turn or more of range."""
        q = np.zeros(self.n)
        for i in range(self.n):
            lo, hi = self.lower[i], self.upper[i]
            if math.isfinite(lo) and hi - lo < 2 * math.pi - 1e-9:
                q[i] = 0.5 * (lo + hi)
        return q

    def _clip(self, q: Array, margin: float = 0.0) -> Array:
        width = np.where(np.isfinite(self.lower), self.upper - self.lower, 0.0)
        return np.clip(q, self.lower + margin * width, self.upper - margin * width)

    @property
    def reach(self) -> float:
        """The arm's longest tool distance from its root within its joint limits (m), the platform held.

        Found by gradient ascent on ‖x_tool − root‖² from the seed posture and :data:`REACH_SEEDS`
        seeded random postures within the limits; the largest is kept. The arm's counterpart of the
        planar arm's length: a tool at this distance is at the boundary of the arm's workspace.
        """
        if self._reach is None:
            rng = np.random.default_rng(0)
            p0 = self.root(self.seed())
            best = 0.0
            for k in range(REACH_SEEDS + 1):
                q = self.seed()
                if k:
                    lo = np.where(np.isfinite(self.lower), self.lower, -math.pi)
                    hi = np.where(np.isfinite(self.upper), self.upper, math.pi)
                    q[self.nv:] = rng.uniform(lo, hi)[self.nv:]
                for _ in range(400):
                    x, J = self._tool_jacobian(q)
                    grad = (x - p0) @ J
                    grad[: self.nv] = 0.0
                    q = self._clip(q + 0.5 * grad)
                best = max(best, float(np.linalg.norm(self._tool_jacobian(q)[0] - p0)))
            self._reach = best
        return self._reach

    def reach_fraction(self, q: Array) -> float:
        """The tool's distance from the arm's root at q as a fraction of :attr:`reach`."""
        return float(np.linalg.norm(self.tool(q) - self.root(q)) / self.reach)


_CACHE: dict[tuple[str, str, float], SpatialKinematics] = {}


def kinematics(spec: "SpatialSpec") -> SpatialKinematics:
    """The :class:`SpatialKinematics` of a robot, compiled once per process."""
    key = (spec.content_hash, spec.source, spec.mass_scale)
    if key not in _CACHE:
        _CACHE[key] = SpatialKinematics(spec)
    return _CACHE[key]


def initial_configuration(spec: "SpatialSpec", reach: float = 0.5) -> Array:
    """The starting q of a spatial robot: the planar rule of :func:`sim.initial.initial_configuration` in 3D.

    The platform at the origin heading +x (the base's joints 0; a velocity joint beyond the base at
    the middle of its limits); the tool straight ahead of the arm's root (+x), at the root's
    height, at the distance

    .. math:: d = \\rho\\, L

    from it: ``reach`` ρ of the arm's longest tool distance L (:attr:`SpatialKinematics.reach`).
    The arm is solved to that point from the seed posture (each joint at the middle of its
    limits) by damped least squares, its null-space motion pulled back to the seed, each joint
    kept :data:`LIMIT_MARGIN` of its range inside its limits: of the many postures that put the
    tool there, the one nearest the middle of the joints' ranges.

    Raises:
        ScenarioError: ``reach`` outside (0, 1), or no posture within the limits reaches the point.
    """
    if not 0 < reach < 1:
        raise ScenarioError(f"reach must be a fraction in (0, 1), got {reach!r}")
    kin = kinematics(spec)
    nv = spec.nv
    seed = kin.seed()
    target = kin.root(seed) + np.array([reach * kin.reach, 0.0, 0.0])
    q = seed.copy()
    err = math.inf
    for it in range(2000):
        x, J = kin._tool_jacobian(q)
        e = target - x
        err = float(np.linalg.norm(e))
        if err < IK_TOLERANCE_M:
            break
        Jt = J[:, nv:]
        lam = 1e-2 if err > 1e-4 else 1e-6  # damped far away, plain near the solution
        Jpinv = Jt.T @ np.linalg.inv(Jt @ Jt.T + lam**2 * np.eye(3))
        N = np.eye(spec.nt) - Jpinv @ Jt
        pull = 0.1 if it < 1000 else 0.0
        q[nv:] += Jpinv @ e + N @ (pull * (seed[nv:] - q[nv:]))
        q = kin._clip(q, LIMIT_MARGIN)
    if not err < 1e-6:
        raise ScenarioError(
            f"no posture of robot {spec.name!r} within its joint limits puts the tool {reach:g} of its reach "
            f"({reach * kin.reach:.3g} m) ahead of the arm's root (left {err:.3g} m off); choose another reach or pass q0"
        )
    return q


def limit_remarks(spec: "SpatialSpec", t: Array, q: Array, actuation: Array) -> list[str]:
    """What a run asked beyond the robot's description: joints at their limits, motors at their effort limits.

    A real arm's joints have ranges and its motors peak torques (MuJoCo keeps both from the
    description: soft joint-limit constraints, each joint's ``actuatorfrcrange``); the controllers
    know neither, so a run that meets them is no longer the paper's law on an ideal arm, and one
    that diverges after meeting them diverged there. Each remark names the joints, how many
    recorded samples and when it first happened.
    """
    kin = kinematics(spec)
    model, names = kin.model, spec.joint_names
    out = []
    finite: NDArray[np.bool_] = np.asarray(np.isfinite(q).all(axis=1))
    with np.errstate(invalid="ignore"):
        at_limit = finite[:, None] & ((q <= kin.lower) | (q >= kin.upper))
    if at_limit.any():
        hit = [names[j] for j in np.flatnonzero(at_limit.any(axis=0))]
        first = float(t[np.flatnonzero(at_limit.any(axis=1))[0]])
        depth = float(np.nanmax(np.where(at_limit, np.maximum(kin.lower - q, q - kin.upper), np.nan)))
        out.append(f"beyond this robot: joint(s) {', '.join(hit)} reached their limits (first at t = {first:.4g} s, up to "
                   f"{depth:.3g} rad past them, held by MuJoCo's soft limit constraint) in {int(at_limit.any(axis=1).sum())} "
                   f"of {len(t)} recorded samples; the controllers do not know the limits")
    peak = np.array([model.jnt_actfrcrange[j][1] if model.jnt_actfrclimited[j] else np.inf for j in kin.joint_ids])
    with np.errstate(invalid="ignore"):
        saturated = finite[:, None] & (np.abs(actuation) >= (1 - 1e-9) * peak)
    if saturated.any():
        hit = [names[j] for j in np.flatnonzero(saturated.any(axis=0))]
        first = float(t[np.flatnonzero(saturated.any(axis=1))[0]])
        out.append(f"beyond this robot: the motors of {', '.join(hit)} saturated at the description's effort limits (first "
                   f"at t = {first:.4g} s) in {int(saturated.any(axis=1).sum())} of {len(t)} recorded samples")
    return out


def force_points(spec: "SpatialSpec") -> dict[str, ForcePoint]:
    """The force points of a spatial robot: ``platform``, ``tool``, ``seg1`` … ``seg<nt>`` and every body by name."""
    import mujoco

    kin = kinematics(spec)
    model = kin.model
    names = [spec.joint_names[i] for i in range(spec.nv, spec.n)]
    out = {"platform": ForcePoint(kin.platform_name, "body"),
           "tool": ForcePoint(mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_BODY, int(model.site_bodyid[kin.tool_site])), "tool",
                              None, names[-1])}
    for k in range(1, spec.nt + 1):
        start = names[k - 1]
        if k < spec.nt:
            j = kin.arm_joints[k]
            body = mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_BODY, int(model.jnt_bodyid[j]))
            out[f"seg{k}"] = ForcePoint(body, "anchor", names[k], start)
        else:
            out[f"seg{k}"] = ForcePoint(out["tool"].body, "tool", None, start)
    for b in range(1, model.nbody):
        name = mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_BODY, b)
        if name and name not in out:
            out[name] = ForcePoint(name, "body")
    return out


def point_position(kin: SpatialKinematics, point: ForcePoint, data: "mujoco.MjData") -> Array:
    """The world position of a force point in ``data``'s current kinematics (a plant's, or ``kin``'s own)."""
    import mujoco

    model = kin.model
    if point.kind == "tool":
        return np.asarray(data.site_xpos[kin.tool_site])
    if point.kind == "anchor":
        return np.asarray(data.xanchor[mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, point.joint)])
    return np.asarray(data.xpos[mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, point.body)])


def normal_direction(spec: "SpatialSpec", q0: Array, point: str) -> Array:
    """"normal" for a force on a spatial robot: horizontal, to the left of the segment the point ends.

    For ``seg<k>`` and ``tool`` the segment runs from the anchor of the joint it starts at to the
    point; for ``platform`` or a body, the platform's heading. The direction is that segment's
    horizontal projection turned +90° about z (as the planar "normal" is the segment's left); a
    segment that is (nearly) vertical, within 1 cm horizontally, takes the platform's heading instead.
    """
    kin = kinematics(spec)
    pts = force_points(spec)
    fp = pts[point]
    x, y, yaw = kin.platform_pose(q0)
    heading = np.array([math.cos(yaw), math.sin(yaw)])
    if fp.start_joint is not None:
        kin._at(np.asarray(q0, dtype=float))
        import mujoco

        a = kin.data.xanchor[mujoco.mj_name2id(kin.model, mujoco.mjtObj.mjOBJ_JOINT, fp.start_joint)]
        b = point_position(kin, fp, kin.data)
        d = np.asarray(b[:2] - a[:2], dtype=float)
        if np.hypot(*d) > 0.01:
            heading = d / np.hypot(*d)
    return np.array([-heading[1], heading[0]])
