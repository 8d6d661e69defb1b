"""The MJCF reader against MuJoCo itself: poses, sites and inertias of compiled models.

The oracle is MuJoCo's forward kinematics (``mj_kinematics`` and ``mj_comPos`` on a model that
MuJoCo loads from the same file by itself), compared with :meth:`Description.world_poses`, a
plain NumPy product of the description's frames and joint motions. Inertias are compared in
the world frame (``xipos``, ``ximat``) and, for inertias MuJoCo infers from geoms, against
``cinert`` and a box's closed form.
"""

from __future__ import annotations

import math
import os
from pathlib import Path

import mujoco
import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from symbolic.description import Description, Frame, read_description
from symbolic.description.tree import rotation_from_quat
from symbolic.errors import DescriptionError

UR5 = Path(__file__).resolve().parents[1] / "symbolic/robots/descriptions/ur5-mjcf/ur5_on_base.xml"

# Both sides compose the same double-precision frames, MuJoCo with quaternions and we with
# matrices: each body adds a few ulps, so a chain of ≤ 12 bodies within a few metres agrees to
# ~1e-14; 1e-12 leaves room and still catches a wrong ref, anchor, or order of joints.
EXACT = 1e-12


# --------------------------------------------------------------------------- helpers


def write(folder: Path, name: str, xml: str) -> Path:
    path = folder / name
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(xml)
    return path


def random_qpos(model: mujoco.MjModel, rng: np.random.Generator) -> np.ndarray:
    """qpos0 with every hinge and slide drawn within its range (±π or ±1 m when unlimited)."""
    qpos = model.qpos0.copy()
    for j in range(model.njnt):
        if model.jnt_type[j] in (mujoco.mjtJoint.mjJNT_HINGE, mujoco.mjtJoint.mjJNT_SLIDE):
            lo, hi = model.jnt_range[j] if model.jnt_limited[j] else (-math.pi, math.pi)
            qpos[model.jnt_qposadr[j]] = rng.uniform(lo, hi)
    return qpos


def joint_values(desc: Description, model: mujoco.MjModel, qpos: np.ndarray) -> dict[str, float]:
    """The description's joint values for MuJoCo's qpos (joints matched in MuJoCo's order)."""
    names = [j.name for b in desc.bodies for j in b.joints]
    assert len(names) == model.njnt
    return {name: float(qpos[model.jnt_qposadr[j]]) for j, name in enumerate(names)}


def pose(pos: np.ndarray, mat: np.ndarray) -> np.ndarray:
    T = np.eye(4)
    T[:3, :3] = np.asarray(mat).reshape(3, 3)
    T[:3, 3] = pos
    return T


def assert_matches_mujoco(path: Path, samples: int = 20, seed: int = 0) -> Description:
    """Bodies, sites and inertias of ``read_description(path)`` equal MuJoCo's at random qpos."""
    desc = read_description(path)
    model = mujoco.MjModel.from_xml_path(str(path))
    data = mujoco.MjData(model)
    assert [b.name for b in desc.bodies] == [
        model.body(i).name or f"body{i}" for i in range(1, model.nbody)
    ]
    rng = np.random.default_rng(seed)
    for sample in range(samples):
        qpos = model.qpos0.copy() if sample == 0 else random_qpos(model, rng)
        data.qpos[:] = qpos
        mujoco.mj_kinematics(model, data)
        mujoco.mj_comPos(model, data)
        poses = desc.world_poses(joint_values(desc, model, qpos))
        for i, body in enumerate(desc.bodies, start=1):
            T, expected = poses[body.name], pose(data.xpos[i], data.xmat[i])
            err = np.abs(T - expected).max()
            assert err < EXACT, f"{path.name}: body {body.name} off by {err:.2e} at qpos={qpos.tolist()}"
            R = T[:3, :3]
            com = T[:3, :3] @ body.com + T[:3, 3]
            assert np.abs(com - data.xipos[i]).max() < EXACT, f"{body.name} com at qpos={qpos.tolist()}"
            ximat = data.ximat[i].reshape(3, 3)
            mine = R @ np.array(body.inertia) @ R.T
            theirs = ximat @ np.diag(model.body_inertia[i]) @ ximat.T
            assert np.abs(mine - theirs).max() < EXACT * max(1.0, np.abs(theirs).max())
            assert body.mass == model.body_mass[i]
            for name, frame in body.frames.items():
                s = model.site(name).id
                site = T @ frame.matrix()
                err = np.abs(site - pose(data.site_xpos[s], data.site_xmat[s])).max()
                assert err < EXACT, f"site {name} off by {err:.2e} at qpos={qpos.tolist()}"
    assert sum(len(b.frames) for b in desc.bodies) == int(np.sum(model.site_bodyid > 0))
    return desc


def cinert_of(desc: Description, model: mujoco.MjModel, data: mujoco.MjData, i: int) -> np.ndarray:
    """MuJoCo's ``cinert`` row (inertia about the subtree root's com, world axes) from the description."""
    body = desc.bodies[i - 1]
    T = desc.world_poses(joint_values(desc, model, data.qpos))[body.name]
    R = T[:3, :3]
    d = R @ body.com + T[:3, 3] - data.subtree_com[model.body_rootid[i]]
    I = R @ np.array(body.inertia) @ R.T + body.mass * (d @ d * np.eye(3) - np.outer(d, d))
    m = body.mass
    return np.array([I[0, 0], I[1, 1], I[2, 2], I[0, 1], I[0, 2], I[1, 2], *(m * d), m])


# --------------------------------------------------------------------------- the shipped robot


def test_shipped_ur5_on_base_matches_mujoco_at_fifty_random_configurations() -> None:
    desc = assert_matches_mujoco(UR5, samples=50, seed=5)
    base = desc.body("base")
    assert [(j.name, j.type) for j in base.joints] == [
        ("base_x", "prismatic"), ("base_y", "prismatic"), ("base_yaw", "revolute")
    ]
    assert base.mass == 60.0 and desc.gravity == (0.0, 0.0, -9.81) and desc.closed == ()
    assert desc.body("base_link").parent == "base" and desc.body("base_link").origin.pos == (0, 0, 0.4)
    assert "tool" in desc.body("tool0").frames
    arm = [desc.joints[n][1] for n in ("shoulder_pan_joint", "wrist_3_joint")]
    assert all(j.damping == 0.5 and j.armature == 0.01 for j in arm)
    assert [j.effort_limit for j in arm] == [150.0, 28.0]  # actuatorfrcrange, from the URDF's effort
    assert desc.joints["base_x"][1].effort_limit == 400.0  # motor: ctrlrange 1 × gear 400


def test_shipped_ur5_on_base_has_its_licence_and_notice_beside_it() -> None:
    folder = UR5.parent
    assert "BSD" in (folder / "README.md").read_text() and "BSD" in (folder / "LICENSE").read_text()
    assert (folder / "NOTICE.md").exists() and "make_ur5_on_base.py" in UR5.read_text()[:2000]


# --------------------------------------------------------------------------- hand-written MJCF


DEFAULTS = """<mujoco>
  <compiler angle="radian"/>
  <default>
    <joint damping="0.1"/>
    <default class="arm">
      <joint axis="0 1 0" range="-1 1" damping="0.3" armature="0.02"/>
      <geom type="capsule" size="0.04" fromto="0 0 0 0 0 0.3"/>
      <default class="wrist"><joint axis="1 0 0"/></default>
    </default>
  </default>
  <worldbody>
    <body name="a" pos="0 0 0.1" childclass="arm">
      <joint name="ja"/>
      <geom/>
      <body name="b" pos="0 0 0.3">
        <joint name="jb" class="wrist"/>
        <geom/>
        <body name="c" pos="0 0.1 0.3" childclass="wrist"><joint name="jc" pos="0 0 0.05"/><geom/></body>
      </body>
    </body>
    <body name="d" pos="1 0 0"><joint name="jd"/><geom type="sphere" size="0.1"/></body>
  </worldbody>
</mujoco>"""

ANGLES = """<mujoco>
  <compiler angle="degree" eulerseq="zyx"/>
  <worldbody>
    <body name="e" pos="0.1 0.2 0.3" euler="30 -20 45"><joint name="j1" axis="0.3 0.4 0.5" range="-90 90"/>
      <geom size="0.1"/>
      <body name="aa" pos="0 0 0.2" axisangle="1 1 0 60"><joint name="j2" type="slide" axis="0 0 1"/>
        <geom size="0.1"/>
        <body name="xy" pos="0.1 0 0" xyaxes="0 1 0 -1 0 0.2"><joint name="j3"/><geom size="0.1"/>
          <body name="z" pos="0 0.1 0" zaxis="1 1 1"><joint name="j4" axis="0 1 0"/><geom size="0.1"/></body>
        </body>
      </body>
    </body>
  </worldbody>
</mujoco>"""

FRAMES = """<mujoco>
  <compiler angle="radian"/>
  <worldbody>
    <frame pos="0.5 0 0" euler="0 0 1.2">
      <body name="f1" pos="0 0.2 0"><joint name="j1"/><geom size="0.1"/>
        <frame pos="0 0 0.3" quat="0.9 0.1 0.3 0">
          <body name="f2" euler="0.3 0 0"><joint name="j2" axis="0 1 0"/><geom size="0.1"/>
            <frame pos="0.1 0 0"><site name="tip" pos="0 0 0.1" euler="0 0.5 0"/></frame>
          </body>
        </frame>
      </body>
    </frame>
  </worldbody>
</mujoco>"""

MULTIJOINT = """<mujoco>
  <compiler angle="radian"/>
  <worldbody>
    <body name="m" pos="0.2 0.1 0.5" quat="0.8 0.2 0.1 0.3">
      <joint name="h1" type="hinge" axis="0 0 1" pos="0.3 0 0"/>
      <joint name="h2" type="hinge" axis="1 0.5 0" pos="0 0.2 -0.1"/>
      <joint name="s1" type="slide" axis="0.2 1 0.1" pos="1 1 1"/>
      <geom type="box" size="0.1 0.2 0.05"/>
      <body name="n" pos="0 0 0.4"><joint name="h3" axis="0 1 0" pos="0 0 -0.2"/><geom size="0.05"/></body>
    </body>
  </worldbody>
</mujoco>"""

REFS = """<mujoco>
  <compiler angle="radian"/>
  <worldbody>
    <body name="r1" pos="0 0 0.5" euler="0.2 0.1 0"><joint name="hr" axis="0 1 0" ref="0.7" pos="0 0 -0.1"/>
      <geom size="0.1"/>
      <body name="r2" pos="0.4 0 0" quat="0.6 0 0.8 0"><joint name="sr" type="slide" axis="1 0 0" ref="-0.25"/>
        <geom size="0.1"/>
        <body name="r3" pos="0 0 0.2"><joint name="hr2" axis="1 0 0" ref="-2"/><geom size="0.1"/></body>
      </body>
    </body>
  </worldbody>
</mujoco>"""

INERTIALS = """<mujoco>
  <compiler angle="radian"/>
  <worldbody>
    <body name="diag"><joint name="j1"/>
      <inertial pos="0.1 0.2 0.3" quat="0.7 0.1 0.5 0.2" mass="2.5" diaginertia="0.4 0.3 0.2"/>
      <body name="full" pos="0 0 0.5"><joint name="j2" axis="0 1 0"/>
        <inertial pos="0 0.05 0" mass="1.5" fullinertia="0.5 0.4 0.3 0.01 -0.02 0.03"/>
        <body name="box" pos="0 0 0.5"><joint name="j3" axis="1 0 0"/>
          <geom type="box" size="0.1 0.2 0.3" pos="0.05 0 0" density="500"/>
          <body name="caps" pos="0 0 0.5"><joint name="j4" axis="0 0 1"/>
            <geom type="capsule" fromto="0 0 0 0.3 0.1 0.2" size="0.05"/>
            <geom type="box" size="0.05 0.05 0.05" pos="0 0 -0.1" euler="0.3 0.2 0.1"/>
            <site name="s" pos="0.3 0.1 0.2" quat="0 1 0 0"/>
          </body>
        </body>
      </body>
    </body>
  </worldbody>
</mujoco>"""


@pytest.mark.parametrize(
    "xml", [DEFAULTS, ANGLES, FRAMES, MULTIJOINT, REFS, INERTIALS],
    ids=["defaults-childclass", "angles", "frames", "multijoint", "refs", "inertials"],
)
def test_hand_written_mjcf_matches_mujoco_kinematics(tmp_path: Path, xml: str) -> None:
    assert_matches_mujoco(write(tmp_path, "robot.xml", xml), samples=30, seed=len(xml))


def test_defaults_classes_and_childclass_reach_the_joints(tmp_path: Path) -> None:
    desc = read_description(write(tmp_path, "robot.xml", DEFAULTS))
    j = {name: joint for name, (_, joint) in desc.joints.items()}
    assert j["ja"].axis == (0.0, 1.0, 0.0) and j["ja"].limits == (-1.0, 1.0)
    assert (j["ja"].damping, j["ja"].armature) == (0.3, 0.02)
    assert j["jb"].axis == (1.0, 0.0, 0.0) and j["jc"].axis == (1.0, 0.0, 0.0)
    assert j["jc"].pos == (0.0, 0.0, 0.05)
    assert j["jd"].axis == (0.0, 0.0, 1.0) and j["jd"].damping == 0.1 and j["jd"].limits is None


def test_degrees_and_zyx_euler_are_converted(tmp_path: Path) -> None:
    desc = read_description(write(tmp_path, "robot.xml", ANGLES))
    z, y, x = np.radians([30, -20, 45])  # eulerseq zyx, moving axes: R = Rz Ry Rx

    def rot(axis: int, a: float) -> np.ndarray:
        c, s = math.cos(a), math.sin(a)
        i, k = [(1, 2), (2, 0), (0, 1)][axis]
        R = np.eye(3)
        R[i, i] = R[k, k] = c
        R[i, k], R[k, i] = -s, s
        return R

    expected = rot(2, z) @ rot(1, y) @ rot(0, x)
    assert np.abs(rotation_from_quat(desc.body("e").origin.quat) - expected).max() < EXACT
    assert desc.joints["j1"][1].limits == pytest.approx((-math.pi / 2, math.pi / 2), abs=1e-15)


def test_compiled_body_pose_is_the_pose_at_ref_and_joints_move_by_q_minus_ref(tmp_path: Path) -> None:
    """MuJoCo's body_pos/body_quat is the body at qpos0 = ref: the pose the file writes.

    At qpos0 the bodies are where the XML puts them (xpos/xquat equal the written pos/quat
    composed down the chain), and moving a hinge to ref + δ turns its body by δ, not by ref + δ.
    """
    path = write(tmp_path, "robot.xml", REFS)
    desc = read_description(path)
    model = mujoco.MjModel.from_xml_path(str(path))
    data = mujoco.MjData(model)
    assert [desc.joints[n][1].ref for n in ("hr", "sr", "hr2")] == [0.7, -0.25, -2.0]
    mujoco.mj_kinematics(model, data)  # at qpos0
    r2 = model.body("r2").id
    assert np.allclose(data.xpos[r2] - data.xpos[model.body("r1").id],
                       data.xmat[model.body("r1").id].reshape(3, 3) @ [0.4, 0, 0], atol=EXACT)
    written = np.array([0.6, 0, 0.8, 0])
    assert desc.body("r2").origin.quat == pytest.approx(tuple(written), abs=1e-15)
    rel = data.xmat[model.body("r1").id].reshape(3, 3).T @ data.xmat[r2].reshape(3, 3)
    assert np.abs(rel - rotation_from_quat(written.tolist())).max() < EXACT
    # hr at ref + 0.3: r1 turns by 0.3 about y through its anchor, relative to the written pose.
    data.qpos[model.joint("hr").qposadr[0]] = 0.7 + 0.3
    mujoco.mj_kinematics(model, data)
    T = desc.world_poses({"hr": 1.0})["r1"]
    assert np.abs(T - pose(data.xpos[1], data.xmat[1])).max() < EXACT
    R0 = rotation_from_quat(desc.body("r1").origin.quat)
    assert np.abs(T[:3, :3] - R0 @ rotation_from_quat([math.cos(0.15), 0, math.sin(0.15), 0])).max() < EXACT


def test_explicit_inertias_are_the_files_in_the_body_frame(tmp_path: Path) -> None:
    desc = read_description(write(tmp_path, "robot.xml", INERTIALS))
    full = np.array([[0.5, 0.01, -0.02], [0.01, 0.4, 0.03], [-0.02, 0.03, 0.3]])
    assert np.abs(np.array(desc.body("full").inertia) - full).max() < EXACT
    R = rotation_from_quat([0.7, 0.1, 0.5, 0.2])
    assert np.abs(np.array(desc.body("diag").inertia) - R @ np.diag([0.4, 0.3, 0.2]) @ R.T).max() < EXACT
    assert desc.body("diag").com == pytest.approx((0.1, 0.2, 0.3)) and desc.body("diag").mass == 2.5


def test_inertia_from_geoms_matches_closed_form_and_mujoco_cinert(tmp_path: Path) -> None:
    path = write(tmp_path, "robot.xml", INERTIALS)
    desc = read_description(path)
    box = desc.body("box")
    m = 500 * 0.2 * 0.4 * 0.6
    a, b, c = 0.2, 0.4, 0.6  # full edge lengths
    assert box.mass == pytest.approx(m, rel=1e-14) and box.com == pytest.approx((0.05, 0, 0), abs=1e-15)
    closed = m / 12 * np.diag([b * b + c * c, a * a + c * c, a * a + b * b])
    assert np.abs(np.array(box.inertia) - closed).max() < EXACT
    model = mujoco.MjModel.from_xml_path(str(path))
    data = mujoco.MjData(model)
    data.qpos[:] = random_qpos(model, np.random.default_rng(3))
    mujoco.mj_kinematics(model, data)
    mujoco.mj_comPos(model, data)
    for i in range(1, model.nbody):
        assert np.abs(cinert_of(desc, model, data, i) - data.cinert[i]).max() < EXACT


def test_sites_unnamed_bodies_equalities_and_effort_limits(tmp_path: Path) -> None:
    xml = """<mujoco>
      <worldbody>
        <site name="world_site"/>
        <body pos="0 0 1"><joint name="j0" actuatorfrcrange="-5 7"/><geom size="0.1"/>
          <site pos="0.1 0 0"/>
          <body name="b2" pos="0 0 0.5"><joint name="j1"/><geom size="0.1"/></body>
        </body>
        <body name="b3" pos="1 0 0"><joint name="j2" type="slide"/><joint type="ball"/><geom size="0.1"/></body>
        <body name="free"><freejoint name="fj"/><geom size="0.1"/></body>
      </worldbody>
      <equality>
        <connect name="loop" body1="b2" body2="b3" anchor="0 0 0"/>
        <joint joint1="j1" joint2="j2"/>
        <weld name="off" body1="b2" body2="free" active="false"/>
      </equality>
      <actuator>
        <motor joint="j1" gear="-30" ctrlrange="-2 1"/>
        <position joint="j2" kp="10" ctrlrange="-1 1"/>
      </actuator>
    </mujoco>"""
    desc = read_description(write(tmp_path, "robot.xml", xml))
    assert [b.name for b in desc.bodies] == ["body1", "b2", "b3", "free"]
    assert desc.body("body1").frames.keys() == {"site1"} and desc.body("b2").parent == "body1"
    assert desc.closed == ("loop", "equality1")
    j = {name: joint for name, (_, joint) in desc.joints.items()}
    assert [j[n].type for n in ("j0", "j1", "j2", "joint3", "fj")] == [
        "revolute", "revolute", "prismatic", "ball", "free"
    ]
    assert j["j0"].effort_limit == 7.0  # the larger magnitude of actuatorfrcrange
    assert j["j1"].effort_limit == 60.0  # motor: |ctrlrange| 2 × |gear| 30
    assert j["j2"].effort_limit is None  # a position servo is no force limit


def test_includes_in_subfolders_are_read(tmp_path: Path) -> None:
    write(tmp_path, "parts/arm.xml", '<mujoco><body name="arm"><joint/><geom size=".1"/>'
          '<include file="parts/hand.xml"/></body></mujoco>')
    write(tmp_path, "parts/hand.xml", '<mujoco><body name="hand" pos="0 0 1"><joint/><geom size=".1"/></body></mujoco>')
    path = write(tmp_path, "robot.xml", '<mujoco><worldbody><include file="parts/arm.xml"/></worldbody></mujoco>')
    assert [b.name for b in assert_matches_mujoco(path, samples=3).bodies] == ["arm", "hand"]


def test_offsets_below_mujocos_frame_tolerance_are_snapped_as_its_kinematics_does(tmp_path: Path) -> None:
    """MuJoCo's compiler treats an inertial frame or a site within 1e-6 of the body frame as
    that frame (``body_sameframe``/``site_sameframe``), and ``mj_kinematics`` ignores the offset;
    the description follows, so it is the model MuJoCo simulates."""
    xml = """<mujoco><worldbody><body name="b" pos="0 0 1"><joint/>
      <inertial pos="0 0 5e-7" quat="1 0 0 1e-7" mass="1" diaginertia="0.3 0.2 0.1"/>
      <site name="near" pos="0 0 6e-8"/><site name="rot" pos="0.1 0 0" quat="1 3e-7 0 0"/>
      <site name="far" pos="0 0 2e-6"/></body>
      <body name="c"><joint axis="0 1 0"/><inertial pos="0.1 0.2 0.3" quat="0.8 0.6 0 0" mass="1" diaginertia="1 1 1"/>
        <site name="at_com" pos="0.1 0.2 0.3000001" quat="0.8 0.6 0 1e-7"/>
        <site name="com_axes" pos="0.5 0 0" quat="0.8 0.6 0 0"/></body></worldbody></mujoco>"""
    desc = assert_matches_mujoco(write(tmp_path, "robot.xml", xml), samples=5)
    b = desc.body("b")
    assert b.com == (0.0, 0.0, 0.0) and b.inertia == ((0.3, 0, 0), (0, 0.2, 0), (0, 0, 0.1))
    assert b.frames["near"] == Frame() and b.frames["rot"] == Frame((0.1, 0.0, 0.0))
    assert b.frames["far"].pos == (0.0, 0.0, 2e-6)
    c = desc.body("c")  # sites on the inertial frame (mjSAMEFRAME_INERTIA, _INERTIAROT)
    assert c.frames["at_com"] == Frame(c.com, (0.8, 0.6, 0.0, 0.0))
    assert c.frames["com_axes"] == Frame((0.5, 0.0, 0.0), (0.8, 0.6, 0.0, 0.0))


def test_existing_mesh_is_left_to_mujoco(tmp_path: Path) -> None:
    write(tmp_path, "meshes/tet.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\nv 0 0 1\nf 1 3 2\nf 1 2 4\nf 1 4 3\nf 2 3 4\n")
    xml = """<mujoco><compiler meshdir="meshes"/><asset><mesh file="tet.obj"/></asset>
      <worldbody><body name="b"><joint/><geom type="mesh" mesh="tet"/></body></worldbody></mujoco>"""
    desc = assert_matches_mujoco(write(tmp_path, "robot.xml", xml), samples=3)
    assert desc.body("b").mass == pytest.approx(1000 / 6)


# --------------------------------------------------------------------------- random chains


@st.composite
def chains(draw: st.DrawFn) -> str:
    """A random MJCF chain: 1–8 bodies, 0–3 hinges/slides each, random frames and inertias.

    Inertial and site offsets are sometimes below MuJoCo's 1e-6 frame tolerance, where its
    compiler snaps them onto the body frame.
    """
    f = st.floats(-1, 1, allow_nan=False)
    vec = st.tuples(f, f, f)
    tiny = st.floats(-2e-6, 2e-6, allow_nan=False)
    offset = st.one_of(vec, st.tuples(tiny, tiny, tiny), st.just((0.0, 0.0, 0.0)))
    direction = vec.filter(lambda v: float(np.linalg.norm(v)) > 0.1)

    def text(v: tuple[float, ...]) -> str:
        return " ".join(repr(float(x)) for x in v)

    def quat() -> tuple[float, ...]:
        return draw(st.one_of(direction.map(lambda v: (*v, 1.0)), st.tuples(tiny, tiny, tiny).map(lambda v: (1.0, *v))))

    xml, closing = [], []
    for i in range(draw(st.integers(1, 8))):
        orient = draw(st.sampled_from(["", "quat", "euler"]))
        attrs = f'name="b{i}" pos="{text(draw(vec))}"'
        if orient == "quat":
            attrs += f' quat="{text(quat())}"'
        elif orient == "euler":
            attrs += f' euler="{text(tuple(3 * x for x in draw(vec)))}"'
        body = [f"<body {attrs}>"]
        for k in range(draw(st.integers(0, 3))):
            kind = draw(st.sampled_from(["hinge", "slide"]))
            body.append(f'<joint name="j{i}_{k}" type="{kind}" axis="{text(draw(direction))}" '
                        f'pos="{text(draw(vec))}" ref="{draw(f)!r}"/>')
        inertia = draw(st.tuples(*[st.floats(0.5, 1)] * 3))
        body.append(f'<inertial pos="{text(draw(offset))}" quat="{text(quat())}" '
                    f'mass="{draw(st.floats(0.1, 10))!r}" diaginertia="{text(inertia)}"/>')
        body.append(f'<site name="s{i}" pos="{text(draw(offset))}" quat="{text(quat())}"/>')
        xml.append("".join(body))
        closing.append("</body>")
    return ('<mujoco><compiler angle="radian"/><worldbody>' + "".join(xml) + "".join(closing)
            + "</worldbody></mujoco>")


# Random bodies may carry parallel slides, whose mass matrix MuJoCo warns is singular.
@pytest.mark.filterwarnings("ignore:Inertia matrix is too close to singular")
@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow,
                                                                 HealthCheck.function_scoped_fixture])
@given(xml=chains())
def test_random_chains_match_mujoco(tmp_path: Path, xml: str) -> None:
    path = write(tmp_path, "chain.xml", xml)
    try:
        assert_matches_mujoco(path, samples=5)
    except AssertionError as exc:
        raise AssertionError(f"{exc}\nMJCF: {xml}") from None


# --------------------------------------------------------------------------- bad input


def refused(path: Path, *fragments: str) -> str:
    with pytest.raises(DescriptionError) as info:
        read_description(path)
    message = str(info.value)
    for fragment in fragments:
        assert fragment in message, f"{fragment!r} not in {message!r}"
    return message


def test_malformed_xml_names_the_file_and_line(tmp_path: Path) -> None:
    path = write(tmp_path, "bad.xml", "<mujoco>\n<worldbody>\n<body>\n</worldbody>\n</mujoco>\n")
    refused(path, "bad.xml", "line 4")


def test_dtd_and_billion_laughs_are_refused(tmp_path: Path) -> None:
    laughs = ('<?xml version="1.0"?>\n<!DOCTYPE mujoco [\n<!ENTITY a "lol">\n'
              + "".join(f'<!ENTITY {chr(98 + i)} "{("&" + chr(97 + i) + ";") * 10}">\n' for i in range(9))
              + "]>\n<mujoco model=\"&j;\"/>\n")
    refused(write(tmp_path, "laughs.xml", laughs), "laughs.xml", "DTD", "line 2")
    refused(write(tmp_path, "dtd.xml", '<!DOCTYPE mujoco SYSTEM "x.dtd"><mujoco/>'), "dtd.xml", "DTD")


def test_root_must_be_mujoco_and_a_urdf_must_be_named_urdf(tmp_path: Path) -> None:
    refused(write(tmp_path, "r.xml", '<robot name="r"><link name="a"/></robot>'), "r.xml", "<robot>", ".urdf")
    refused(write(tmp_path, "s.xml", "<sdf/>"), "<sdf>", "<mujoco>")


def test_includes_must_stay_inside_the_description_folder(tmp_path: Path) -> None:
    outside = write(tmp_path, "outside.xml", '<mujoco><body name="x"/></mujoco>')
    inner = tmp_path / "robot"
    for name, file in [("dots.xml", "../outside.xml"), ("abs.xml", str(outside)), ("link.xml", "link.xml.inc")]:
        path = write(inner, name, f'<mujoco><worldbody><include file="{file}"/></worldbody></mujoco>')
        if name == "link.xml":
            os.symlink(outside, inner / "link.xml.inc")
        refused(path, name, file if name != "abs.xml" else "relative path")
    refused(write(inner, "gone.xml", '<mujoco><include file="nowhere.xml"/></mujoco>'), "nowhere.xml", "no such file")
    write(inner, "loop.xml", '<mujoco><include file="loop.xml"/></mujoco>')
    refused(inner / "loop.xml", "includes itself")
    write(inner, "evil.xml", '<!DOCTYPE mujoco [<!ENTITY a "b">]><mujoco/>')
    refused(write(inner, "main.xml", '<mujoco><include file="evil.xml"/></mujoco>'), "evil.xml", "DTD")


def test_plugins_are_refused(tmp_path: Path) -> None:
    xml = ('<mujoco><extension><plugin plugin="mujoco.elasticity.cable"/></extension>'
           "<worldbody/></mujoco>")
    refused(write(tmp_path, "p.xml", xml), "p.xml", "<extension>", "plugins are not supported")
    write(tmp_path, "part.xml", '<mujoco><worldbody><body><plugin plugin="x"/></body></worldbody></mujoco>')
    refused(write(tmp_path, "q.xml", '<mujoco><include file="part.xml"/></mujoco>'), "<plugin>", "part.xml")


def test_missing_mesh_that_an_inertia_needs_is_an_error(tmp_path: Path) -> None:
    xml = """<mujoco><asset><mesh name="link" file="meshes/link.stl"/></asset>
      <worldbody><body name="arm"><joint/><geom type="mesh" mesh="link"/></body></worldbody></mujoco>"""
    message = refused(write(tmp_path, "m.xml", xml), "m.xml", "'arm'", "mesh 'link'", "link.stl", "<inertial>")
    assert "missing" in message


def test_missing_mesh_on_a_body_with_an_explicit_inertial_is_dropped(tmp_path: Path) -> None:
    xml = """<mujoco><asset><mesh name="link" file="meshes/link.stl"/></asset>
      <worldbody><body name="arm"><joint/><inertial pos="0 0 0.1" mass="2" diaginertia="0.1 0.1 0.1"/>
        <geom type="mesh" mesh="link"/><geom type="sphere" size="0.1" mass="0"/></body></worldbody></mujoco>"""
    desc = read_description(write(tmp_path, "m.xml", xml))
    assert desc.body("arm").mass == 2.0 and desc.body("arm").com == (0.0, 0.0, 0.1)


def test_mujoco_parse_and_compile_errors_keep_mujocos_message(tmp_path: Path) -> None:
    refused(write(tmp_path, "a.xml", '<mujoco><worldbody><body bogus="1"/></worldbody></mujoco>'),
            "a.xml", "unrecognized attribute", "bogus")
    massless = '<mujoco><worldbody><body><joint/></body></worldbody></mujoco>'
    refused(write(tmp_path, "b.xml", massless), "b.xml", "compile", "mass and inertia")
