"""The toolkit's spatial model against Pinocchio and MuJoCo, each reading the same description file.

For the vendored URDFs (Panda and Kinova on a [base], UR5 on a [base] with a velocity split that
is not just the base), the shipped MJCF (UR5 with its own base joints, tool a site) and random
URDF and MJCF chains, the three agree pairwise on H, C q̇, g, x, J and J̇ q̇ to
:data:`RTOL` · max(1, ‖reference‖). The toolkit side also has Ḣ − 2C skew-symmetric, Ḣ equal to
a central difference of H, and J̇ q̇ equal to a central difference of J along q̇.
"""

from __future__ import annotations

import importlib.util
import json
import math
import tempfile
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

ca = pytest.importorskip("casadi")
pytest.importorskip("pinocchio")
pytest.importorskip("mujoco")

from numeric.spatial_oracles import MujocoSpatialOracle, PinocchioSpatialOracle  # noqa: E402
from symbolic.model import derive  # noqa: E402
from symbolic.robot import load_robot  # noqa: E402
from symbolic.spatial.mujoco_model import TOOL_SITE, mujoco_model, qpos_index  # noqa: E402
from spatial_helpers import ERD, UR5_MJCF, batch as _batch, random_states as _states

#: Pairwise agreement: ‖a − b‖ ≤ RTOL · max(1, ‖a‖), a the first of the pair.
RTOL = 1e-9
#: Central differences (step FD_STEP) against the exact derivative: truncation and rounding.
FD_STEP, FD_RTOL = 1e-6, 1e-6
NAMES = ("H", "Cdq", "g", "x", "J", "Jdotdq")

HAVE_MJCF = importlib.util.find_spec("symbolic.description.mjcf") is not None

ROBOTS: dict[str, str] = {
    "panda-on-base": f"""
description = "{ERD / 'panda_description' / 'urdf' / 'panda.urdf'}"
tool = "panda_hand"
tool_offset = [0.0, 0.0, 0.1034]
task = "position"
velocity = ["base_x", "base_y", "base_yaw"]
[base]
mass = 60.0
inertia = 1.35
mount = [0.1, 0.0, 0.335]
rpy = [0.0, 0.0, 0.3]
""",
    "kinova-on-base": f"""
description = "{ERD / 'kinova_description' / 'robots' / 'kinova.urdf'}"
tool = "j2s6s200_end_effector"
tool_offset = [0.0, 0.0, 0.03]
task = "position"
velocity = ["base_yaw", "base_x", "base_y"]
[base]
mass = 40.0
inertia = [[2.0, 0.1, 0.0], [0.1, 2.5, 0.2], [0.0, 0.2, 1.5]]
com = [0.02, -0.01, 0.15]
mount = [0.0, 0.05, 0.3]
rpy = [0.05, -0.1, 0.4]
""",
    "ur5-on-base-planar": f"""
description = "{ERD / 'ur_description' / 'urdf' / 'ur5_robot.urdf'}"
tool = "tool0"
tool_offset = [0.0, 0.0, 0.05]
task = "planar"
velocity = ["base_x", "base_y", "base_yaw", "shoulder_pan_joint"]
gravity = [0.3, -0.2, -9.81]
[base]
mass = 50.0
inertia = 2.0
mount = [0.1, 0.0, 0.4]
""",
    "ur5-mjcf": f"""
description = "{UR5_MJCF}"
tool = "tool"
task = "position"
velocity = ["base_x", "base_y", "base_yaw"]
""",
}


def _load(text: str, folder: Path, name: str) -> Any:
    path = folder / f"{name}.toml"
    path.write_text(f'name = "{name}"\n' + text)
    return load_robot(str(path))


@pytest.fixture(scope="module")
def robots(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Any]:
    folder = tmp_path_factory.mktemp("robots")
    return {name: _load(text, folder, name) for name, text in ROBOTS.items() if name != "ur5-mjcf" or UR5_MJCF.exists()}


def _robot(robots: dict[str, Any], name: str) -> Any:
    if name not in robots:
        pytest.skip(f"{UR5_MJCF} is not in the tree yet")
    if robots[name].reduced.description.kind == "mjcf" and not HAVE_MJCF:
        pytest.skip("the MJCF reader (symbolic.description.mjcf) is not in the tree yet")
    return robots[name]


def _toolkit(spec: Any) -> Any:
    sm = derive(spec, "casadi")
    outs = [sm.H, sm.C @ sm.dq, sm.g, sm.x, sm.J, sm.Jdot @ sm.dq, sm.Hdot, sm.C]
    return ca.Function("terms", [sm.q, sm.dq], outs)


def _agree(a: np.ndarray, b: np.ndarray) -> float:
    """‖a − b‖ / (RTOL · max(1, ‖a‖)): at most 1 when they agree."""
    return float(np.linalg.norm(a - b) / (RTOL * max(1.0, float(np.linalg.norm(a)))))


def _compare(spec: Any, N: int, seed: int) -> None:
    """Toolkit, Pinocchio and MuJoCo agree pairwise on every term at N random states."""
    Q, DQ = _states(spec, N, seed)
    tk = _batch(_toolkit(spec), Q, DQ)
    pin_oracle, mj_oracle = PinocchioSpatialOracle(spec), MujocoSpatialOracle(spec)
    worst: dict[tuple[str, str], tuple[float, int]] = {}
    for s in range(N):
        sides = {"toolkit": [t[s] for t in tk[:6]], "pinocchio": pin_oracle.terms(Q[s], DQ[s]),
                 "mujoco": mj_oracle.terms(Q[s], DQ[s])}
        for a, b in (("toolkit", "pinocchio"), ("toolkit", "mujoco"), ("pinocchio", "mujoco")):
            for k, name in enumerate(NAMES):
                assert np.shape(sides[a][k]) == np.shape(sides[b][k]), (name, a, b)
                r = _agree(np.asarray(sides[a][k]), np.asarray(sides[b][k]))
                if r > worst.get((name, f"{a}-{b}"), (0.0, 0))[0]:
                    worst[(name, f"{a}-{b}")] = (r, s)
    bad = {k: v for k, v in worst.items() if v[0] > 1}
    if bad:  # the description is in a temporary folder: show it
        text = Path(spec.description_path).read_text()
        pytest.fail(f"{spec.name}: disagreement / tolerance (> 1), at state: {bad}\n{spec.description_path}:\n{text}")


@pytest.mark.parametrize("name", list(ROBOTS))
def test_toolkit_pinocchio_mujoco_agree_at_1000_states(robots: dict[str, Any], name: str) -> None:
    _compare(_robot(robots, name), 1000, seed=1)


@pytest.mark.parametrize("name", list(ROBOTS))
def test_toolkit_hdot_skew_and_finite_differences(robots: dict[str, Any], name: str) -> None:
    """Ḣ − 2C skew-symmetric; Ḣ and J̇ q̇ equal central differences of H and J along q̇."""
    spec = _robot(robots, name)
    f = _toolkit(spec)
    Q, DQ = _states(spec, 200, seed=2)
    _, _, _, _, _, Jdq, Hdot, C = _batch(f, Q, DQ)
    plus, minus = _batch(f, Q + FD_STEP * DQ, DQ), _batch(f, Q - FD_STEP * DQ, DQ)
    for s in range(len(Q)):
        N = Hdot[s] - 2 * C[s]
        scale = max(1.0, float(np.linalg.norm(Hdot[s])) + 2 * float(np.linalg.norm(C[s])))
        assert np.linalg.norm(N + N.T) <= RTOL * scale, f"Ḣ − 2C is not skew-symmetric at state {s}"
        dH = (plus[0][s] - minus[0][s]) / (2 * FD_STEP)
        assert np.linalg.norm(dH - Hdot[s]) <= FD_RTOL * max(1.0, float(np.linalg.norm(Hdot[s]))), s
        dJ = (plus[4][s] - minus[4][s]) / (2 * FD_STEP) @ DQ[s]
        assert np.linalg.norm(dJ - Jdq[s]) <= FD_RTOL * max(1.0, float(np.linalg.norm(Jdq[s]))), s


@pytest.mark.parametrize("name", list(ROBOTS))
def test_tool_rotation_and_pose_match_the_description(robots: dict[str, Any], name: str) -> None:
    """Both oracles put the tool frame where the toolkit's tree (read in plain NumPy) puts it."""
    spec = _robot(robots, name)
    pin_oracle, mj_oracle = PinocchioSpatialOracle(spec), MujocoSpatialOracle(spec)
    desc = spec.reduced.description
    Q, DQ = _states(spec, 20, seed=3)
    for q, dq in zip(Q, DQ):
        values = dict(zip(spec.joint_names, q))
        poses = desc.world_poses(values)
        body = next((b for b in desc.bodies if b.name == spec.tool), None)
        if body is None:
            body = next(b for b in desc.bodies if spec.tool in b.frames)
            T = poses[body.name] @ body.frames[spec.tool].matrix()
        else:
            T = poses[body.name]
        point = T[:3, :3] @ np.asarray(spec.tool_offset) + T[:3, 3]
        for oracle in (pin_oracle, mj_oracle):
            assert np.linalg.norm(oracle.tool_rotation(q) - T[:3, :3]) <= RTOL
            assert np.linalg.norm(oracle.terms(q, dq).x - point[: spec.m]) <= RTOL * max(1.0, float(np.linalg.norm(point)))


def test_mujoco_model_is_the_reduced_robot(robots: dict[str, Any]) -> None:
    """Locked joints deleted, the base added, path joints in toolkit order, armature kept."""
    import mujoco

    panda = robots["panda-on-base"]
    assert set(panda.reduced.locked) == {"panda_finger_joint1", "panda_finger_joint2"}
    for name, spec in robots.items():
        if name == "ur5-mjcf" and not HAVE_MJCF:
            continue
        model = mujoco_model(spec)
        joints = {model.joint(j).name for j in range(model.njnt)}
        assert joints == set(spec.joint_names) and not joints & set(spec.reduced.locked), name
        qadr, dadr = qpos_index(model, spec)
        assert sorted(qadr) == list(range(spec.n)) and sorted(dadr) == list(range(spec.n))
        assert mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_SITE, TOOL_SITE) >= 0
        armature = {s.joint.name: s.joint.armature for s in spec.reduced.steps}
        assert np.allclose(model.dof_armature[dadr], [armature[n] for n in spec.joint_names], rtol=0, atol=0)
        assert model.neq == 0 and np.allclose(model.opt.gravity, spec.gravity)
    # The Kinova's fingers are fixed joints in this URDF: nothing to lock, their mass is lumped.
    kinova = robots["kinova-on-base"]
    assert kinova.reduced.locked == ()
    assert any("finger" in b for b in kinova.reduced.steps[-1].bodies)
    if "ur5-mjcf" in robots and HAVE_MJCF:  # mj_fullM includes armature, as the model's H does
        assert np.all(mujoco_model(robots["ur5-mjcf"]).dof_armature[3:] == 0.01)


COMPOSITE_MJCF = """<mujoco model="composite">
  <compiler angle="radian"/>
  <worldbody>
    <body name="a" pos="0.1 0.2 0.3" quat="0.9 0.1 0.2 0.3">
      <inertial pos="0.05 0.01 -0.02" quat="0.8 0.3 0.1 0.2" mass="1.3" diaginertia="0.02 0.03 0.04"/>
      <joint name="j1" axis="0.3 0.5 0.8" pos="0.1 -0.2 0.05" ref="0.7" range="-2 2"/>
      <joint name="j2" type="slide" axis="1 0.2 0" pos="0.3 0.1 0" ref="0.2" range="-1 1"/>
      <body name="b" pos="0.4 0 0.1">
        <inertial pos="0.1 0 0" mass="0.7" diaginertia="0.01 0.02 0.025"/>
        <joint name="j3" axis="0 1 0" pos="0 0.1 0.2" ref="-0.4"/>
        <site name="tip" pos="0.2 0.1 0.05" quat="0.7 0.1 0.7 0.1"/>
      </body>
      <body name="finger" pos="0 0.1 0">
        <inertial pos="0.02 0 0" mass="0.2" diaginertia="0.001 0.002 0.0025"/>
        <joint name="f1" ref="0.5"/>
        <joint name="f2" type="slide" axis="0 0 1" ref="0.1"/>
      </body>
    </body>
  </worldbody>
</mujoco>
"""


@pytest.mark.skipif(not HAVE_MJCF, reason="the MJCF reader (symbolic.description.mjcf) is not in the tree yet")
def test_pinocchio_composite_first_ref(tmp_path: Path) -> None:
    """Pinocchio ignores the ref of a multi-joint body's first joint; the oracle shifts it back.

    If this starts failing at the first assertion, Pinocchio honours that ref now: remove the
    shift in :class:`~numeric.spatial_oracles.PinocchioSpatialOracle` (``where``).
    """
    import pinocchio as pin

    (tmp_path / "c.xml").write_text(COMPOSITE_MJCF)
    spec = _load(f'description = "{tmp_path / "c.xml"}"\ntool = "tip"\nvelocity = ["j2"]\n', tmp_path, "composite")
    assert set(spec.reduced.locked) == {"f1", "f2"}
    raw = pin.buildModelFromMJCF(str(tmp_path / "c.xml"))
    data = raw.createData()
    pin.framesForwardKinematics(raw, data, raw.referenceConfigurations["qpos0"])  # every joint at its ref
    expected = spec.reduced.description.world_poses()["b"]
    got = data.oMf[raw.getFrameId("b", pin.FrameType.BODY)]
    assert not np.allclose(got.translation, expected[:3, 3], atol=1e-6), "Pinocchio honours the ref now"
    _compare(spec, 50, seed=4)


# --- random chains ---------------------------------------------------------------------------

def _f(lo: float, hi: float) -> st.SearchStrategy[float]:
    return st.floats(lo, hi, allow_nan=False, allow_infinity=False)


def _txt(values: Any) -> str:
    return " ".join(repr(float(v)) for v in values)


@st.composite
def _unit(draw: st.DrawFn, dim: int = 3) -> np.ndarray:
    """A unit vector, a coordinate axis a third of the time (Pinocchio's RX/PY/... joints)."""
    if dim == 3 and draw(st.integers(0, 2)) == 0:
        return np.eye(3)[draw(st.integers(0, 2))] * draw(st.sampled_from([1.0, -1.0]))
    v = np.array(draw(st.lists(_f(-1, 1), min_size=dim, max_size=dim)))
    return v / np.linalg.norm(v) if np.linalg.norm(v) > 0.1 else np.eye(dim)[0]


@st.composite
def _principal(draw: st.DrawFn) -> tuple[float, float, float]:
    """Principal moments that satisfy the triangle inequality (MuJoCo checks it)."""
    a, b = draw(_f(0.005, 0.3)), draw(_f(0.005, 0.3))
    c = abs(a - b) + draw(_f(0.05, 0.95)) * (a + b - abs(a - b))
    return a, b, c


def _rpy(draw: st.DrawFn) -> list[float]:
    return [draw(_f(-math.pi, math.pi)) for _ in range(3)]


def _rot(rpy: list[float]) -> np.ndarray:
    from symbolic.description.tree import quat_from_rpy, rotation_from_quat

    return rotation_from_quat(quat_from_rpy(*rpy))


def _urdf_link(draw: st.DrawFn, name: str) -> str:
    R = _rot(_rpy(draw))
    I = R @ np.diag(draw(_principal())) @ R.T
    xyz = [draw(_f(-0.3, 0.3)) for _ in range(3)]
    return (f'<link name="{name}"><inertial><origin xyz="{_txt(xyz)}" rpy="{_txt(_rpy(draw))}"/>'
            f'<mass value="{draw(_f(0.1, 5.0))!r}"/><inertia ixx="{float(I[0, 0])!r}" ixy="{float(I[0, 1])!r}" ixz="{float(I[0, 2])!r}" '
            f'iyy="{float(I[1, 1])!r}" iyz="{float(I[1, 2])!r}" izz="{float(I[2, 2])!r}"/></inertial></link>')


def _urdf_joint(draw: st.DrawFn, name: str, kind: str, parent: str, child: str) -> str:
    xyz = [draw(_f(-0.5, 0.5)) for _ in range(3)]
    body = f'<origin xyz="{_txt(xyz)}" rpy="{_txt(_rpy(draw))}"/><parent link="{parent}"/><child link="{child}"/>'
    if kind != "fixed":
        body += f'<axis xyz="{_txt(draw(_unit()))}"/>'
        if kind == "revolute":
            body += f'<limit lower="{draw(_f(-3, -0.1))!r}" upper="{draw(_f(0.1, 3))!r}" effort="10" velocity="2"/>'
        elif kind == "prismatic":
            body += f'<limit lower="{draw(_f(-0.5, -0.05))!r}" upper="{draw(_f(0.05, 0.5))!r}" effort="10" velocity="1"/>'
        if draw(st.booleans()):
            body += f'<dynamics damping="{draw(_f(0, 2))!r}"/>'
    return f'<joint name="{name}" type="{kind}">{body}</joint>'


def _base_table(draw: st.DrawFn) -> str:
    R = _rot(_rpy(draw))
    I = R @ np.diag(draw(_principal())) @ R.T * 20
    rows = ", ".join("[" + ", ".join(repr(float(v)) for v in r) + "]" for r in (I + I.T) / 2)
    vec = lambda lo, hi: "[" + ", ".join(repr(draw(_f(lo, hi))) for _ in range(3)) + "]"  # noqa: E731
    return (f"[base]\nmass = {draw(_f(5, 80))!r}\ninertia = [{rows}]\ncom = {vec(-0.1, 0.1)}\n"
            f"mount = {vec(-0.3, 0.5)}\nrpy = {vec(-0.5, 0.5)}\n")


def _robot_file(draw: st.DrawFn, description: Path, tool: str, path_joints: list[str], base: bool) -> str:
    moving = (["base_x", "base_y", "base_yaw"] if base else []) + path_joints
    order = draw(st.permutations(moving))
    velocity = order[: draw(st.integers(1, len(moving) - 1))]
    offset = [draw(_f(-0.2, 0.2)) for _ in range(3)]
    gravity = [draw(_f(-2, 2)), draw(_f(-2, 2)), draw(_f(-15, 0))]
    return (f'description = "{description}"\ntool = "{tool}"\ntool_offset = [{", ".join(map(repr, offset))}]\n'
            f'task = "{draw(st.sampled_from(["planar", "position"]))}"\nvelocity = {json.dumps(list(velocity))}\n'
            + f"gravity = [{', '.join(map(repr, gravity))}]\n" + (_base_table(draw) if base else ""))


@st.composite
def urdf_robots(draw: st.DrawFn, folder: Path) -> Any:
    """A random chain of 1–8 joints with off-path branches, as a URDF and a robot file."""
    base = draw(st.booleans())
    kinds = draw(st.lists(st.sampled_from(["revolute", "continuous", "prismatic", "fixed"]), min_size=1, max_size=8))
    need = 1 if base else 2
    for i in range(len(kinds)):
        if sum(k != "fixed" for k in kinds) < need and kinds[i] == "fixed":
            kinds[i] = "revolute"
    while sum(k != "fixed" for k in kinds) < need:
        kinds.append("revolute")
    parts = [_urdf_link(draw, "l0")]
    for i, kind in enumerate(kinds, start=1):
        parts += [_urdf_link(draw, f"l{i}"), _urdf_joint(draw, f"j{i}", kind, f"l{i - 1}", f"l{i}")]
    for b in range(draw(st.integers(0, 2))):  # off-path branches: a joint to lock, maybe a fixed child
        at = draw(st.integers(0, len(kinds)))
        kind = draw(st.sampled_from(["revolute", "continuous", "prismatic"]))
        parts += [_urdf_link(draw, f"b{b}"), _urdf_joint(draw, f"lock{b}", kind, f"l{at}", f"b{b}")]
        if draw(st.booleans()):
            parts += [_urdf_link(draw, f"b{b}x"), _urdf_joint(draw, f"lock{b}x", "fixed", f"b{b}", f"b{b}x")]
    (folder / "chain.urdf").write_text('<robot name="chain">' + "".join(parts) + "</robot>")
    path_joints = [f"j{i}" for i, k in enumerate(kinds, start=1) if k != "fixed"]
    return _load(_robot_file(draw, folder / "chain.urdf", f"l{len(kinds)}", path_joints, base), folder, "chain")


def _mjcf_body(draw: st.DrawFn, name: str, joints: int) -> tuple[str, list[str]]:
    """An MJCF body's opening: pose, inertial (diaginertia + quat), ``joints`` hinge/slide joints.

    Offsets below 1e-5 are made 0: MuJoCo snaps frames within 1e-6 of the body's, the toolkit
    reads an MJCF as MuJoCo runs it, and Pinocchio does not snap.
    """
    def pos(r: float) -> str:
        return _txt(_clean(np.array([draw(_f(-r, r)) for _ in range(3)])))

    def quat() -> str:
        q = _clean(draw(_unit(4)))
        return _txt(q / np.linalg.norm(q) if np.linalg.norm(q) > 0 else [1.0, 0.0, 0.0, 0.0])

    text = (f'<body name="{name}" pos="{pos(0.4)}" quat="{quat()}"><inertial pos="{pos(0.2)}" quat="{quat()}" '
            f'mass="{draw(_f(0.1, 5))!r}" diaginertia="{_txt(draw(_principal()))}"/>')
    names = []
    for k in range(joints):
        kind = draw(st.sampled_from(["hinge", "slide"]))
        ref = draw(st.sampled_from([0.0, draw(_f(-1, 1))]))
        rng = f' range="{draw(_f(-2.5, -0.1))!r} {draw(_f(0.1, 2.5))!r}"' if draw(st.booleans()) else ""
        text += f'<joint name="{name}_j{k}" type="{kind}" axis="{_txt(draw(_unit()))}" pos="{pos(0.3)}" ref="{ref!r}"{rng}/>'
        names.append(f"{name}_j{k}")
    return text, names


def _clean(v: np.ndarray) -> np.ndarray:
    return np.where(np.abs(v) < 1e-5, 0.0, v)


@st.composite
def mjcf_robots(draw: st.DrawFn, folder: Path) -> Any:
    """A random MJCF chain of 1–4 bodies with 1–3 joints each, maybe on a fixed body, a locked branch, a tool site."""
    counts = draw(st.lists(st.integers(1, 3), min_size=1, max_size=4))
    if sum(counts) < 2:
        counts[0] = 2
    bodies = [_mjcf_body(draw, f"b{i}", c) for i, c in enumerate(counts)]
    branch_at = draw(st.integers(0, len(counts) - 1))
    branch, _ = _mjcf_body(draw, "branch", draw(st.integers(1, 3)))
    tip_quat = _clean(draw(_unit(4)))
    tip_quat = tip_quat / np.linalg.norm(tip_quat) if np.linalg.norm(tip_quat) > 0 else np.array([1.0, 0, 0, 0])
    tip_pos = _clean(np.array([draw(_f(-0.2, 0.2)) for _ in range(3)]))
    tip = f'<site name="tip" pos="{_txt(tip_pos)}" quat="{_txt(tip_quat)}"/>'
    inner = tip
    for i in range(len(bodies) - 1, -1, -1):
        inner = bodies[i][0] + (branch + "</body>" if i == branch_at else "") + inner + "</body>"
    if draw(st.booleans()):  # a joint-less root body whose pose Pinocchio's reader drops
        inner = _mjcf_body(draw, "mount", 0)[0] + inner + "</body>"
    (folder / "chain.xml").write_text(
        f'<mujoco model="chain"><compiler angle="radian"/><worldbody>{inner}</worldbody></mujoco>'
    )
    joints = [n for _, names in bodies for n in names]
    return _load(_robot_file(draw, folder / "chain.xml", "tip", joints, False), folder, "chain")


_SETTINGS = settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large])


@_SETTINGS
@given(data=st.data())
def test_random_urdf_chains_agree(data: st.DataObject) -> None:
    with tempfile.TemporaryDirectory() as folder:
        spec = data.draw(urdf_robots(Path(folder)))
        _compare(spec, 20, seed=5)


@pytest.mark.skipif(not HAVE_MJCF, reason="the MJCF reader (symbolic.description.mjcf) is not in the tree yet")
@pytest.mark.filterwarnings("ignore:Inertia matrix is too close to singular")  # two slides along one axis
@_SETTINGS
@given(data=st.data())
def test_random_mjcf_chains_agree(data: st.DataObject) -> None:
    with tempfile.TemporaryDirectory() as folder:
        spec = data.draw(mjcf_robots(Path(folder)))
        _compare(spec, 20, seed=6)


@pytest.mark.slow
@pytest.mark.filterwarnings("ignore:Inertia matrix is too close to singular")
@settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large])
@given(data=st.data(), mjcf=st.booleans())
def test_random_chains_agree_many(data: st.DataObject, mjcf: bool) -> None:
    if mjcf and not HAVE_MJCF:
        pytest.skip("no MJCF reader")
    with tempfile.TemporaryDirectory() as folder:
        spec = data.draw((mjcf_robots if mjcf else urdf_robots)(Path(folder)))
        _compare(spec, 50, seed=7)


ARM_MJCF = """<mujoco model="arm">
  <compiler angle="degree"/>
  <option timestep="0.001"/>
  <default><default class="link"><joint damping="0.3" armature="0.02"/></default></default>
  <worldbody>
    <light pos="0 0 3"/>
    <geom name="floor" type="plane" size="2 2 0.1"/>
    <body name="root" pos="0 0 0.1" childclass="link">
      <inertial pos="0 0 0.05" mass="2" diaginertia="0.01 0.01 0.01"/>
      <body name="upper" pos="0 0 0.1" euler="0 30 0">
        <inertial pos="0.1 0 0" quat="0.9 0 0.3 0.1" mass="1.5" diaginertia="0.004 0.02 0.021"/>
        <joint name="shoulder" axis="0 0 1" range="-170 170"/>
        <geom type="capsule" fromto="0 0 0 0.2 0 0" size="0.03" mass="0"/>
        <body name="lower" pos="0.2 0 0">
          <inertial pos="0.1 0.01 0" mass="1" diaginertia="0.002 0.01 0.011"/>
          <joint name="elbow" axis="0 1 0" pos="0.01 0 0" ref="20"/>
          <body name="hand" pos="0.2 0 0">
            <inertial pos="0.02 0 0" mass="0.4" diaginertia="0.0005 0.0006 0.0007"/>
            <joint name="wrist" axis="1 0 0" ref="-10"/>
            <site name="grip" pos="0.05 0 0" euler="0 90 0"/>
            <body name="finger_a" pos="0.06 0.02 0">
              <inertial pos="0.01 0 0" mass="0.05" diaginertia="1e-5 1e-5 1e-5"/>
              <joint name="fa" type="slide" axis="0 1 0" ref="0.01" range="0 0.04"/>
            </body>
            <body name="finger_b" pos="0.06 -0.02 0">
              <inertial pos="0.01 0 0" mass="0.05" diaginertia="1e-5 1e-5 1e-5"/>
              <joint name="fb" type="slide" axis="0 -1 0" ref="0.01" range="0 0.04"/>
            </body>
          </body>
        </body>
      </body>
    </body>
  </worldbody>
  <tendon><fixed name="grip_t"><joint joint="fa" coef="1"/><joint joint="fb" coef="1"/></fixed></tendon>
  <equality><joint joint1="fa" joint2="fb" active="false"/></equality>  <!-- active ones are refused -->
  <actuator>
    <motor name="m_shoulder" joint="shoulder" ctrlrange="-5 5"/>
    <motor name="m_elbow" joint="elbow" ctrlrange="-5 5"/>
    <position name="m_grip" tendon="grip_t" kp="10"/>
  </actuator>
  <sensor><jointpos joint="wrist"/><jointpos joint="fa"/><tendonpos tendon="grip_t"/></sensor>
  <keyframe><key name="home" qpos="0 20 -10 0.01 0.01"/></keyframe>
</mujoco>
"""


@pytest.mark.skipif(not HAVE_MJCF, reason="the MJCF reader (symbolic.description.mjcf) is not in the tree yet")
def test_mjcf_arm_on_a_base(tmp_path: Path) -> None:
    """An MJCF arm (degrees, defaults classes, refs, a site tool, world geoms) on a [base]: the
    fingers' joints, tendon, equality, actuator and sensor go; the arm's actuators and sensor stay."""
    import mujoco

    (tmp_path / "arm.xml").write_text(ARM_MJCF)
    spec = _load(
        f'description = "{tmp_path / "arm.xml"}"\ntool = "grip"\ntool_offset = [0.0, 0.0, 0.03]\n'
        'velocity = ["base_x", "base_y", "base_yaw", "elbow"]\n'
        "[base]\nmass = 30.0\ninertia = [[1.0, 0.0, 0.1], [0.0, 1.2, 0.0], [0.1, 0.0, 0.8]]\n"
        "com = [0.0, 0.0, 0.1]\nmount = [0.1, 0.0, 0.3]\nrpy = [0.0, 0.0, 0.5]\n",
        tmp_path, "arm-on-base",
    )
    assert set(spec.reduced.locked) == {"fa", "fb"}
    model = mujoco_model(spec)
    names = lambda kind, count: {mujoco.mj_id2name(model, kind, i) for i in range(count)}  # noqa: E731
    assert names(mujoco.mjtObj.mjOBJ_ACTUATOR, model.nu) == {"m_shoulder", "m_elbow"}
    assert model.ntendon == 0 and model.neq == 0 and model.nkey == 0 and model.nsensor == 1
    assert model.geom_bodyid[mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_GEOM, "floor")] == 0  # stays on the world
    assert model.opt.timestep == 0.001
    _compare(spec, 200, seed=8)


def test_pinocchio_refuses_what_it_cannot_read(tmp_path: Path) -> None:
    if not HAVE_MJCF:
        pytest.skip("the MJCF reader (symbolic.description.mjcf) is not in the tree yet")
    (tmp_path / "two.xml").write_text(
        '<mujoco model="two"><worldbody>'
        '<body name="table"><inertial pos="0 0 0" mass="1" diaginertia="1 1 1"/><joint name="t" type="slide"/></body>'
        '<body name="arm"><inertial pos="0 0 0" mass="1" diaginertia="1 1 1"/><joint name="a1"/>'
        '<body name="f" pos="0 0 1"><inertial pos="0 0 0" mass="1" diaginertia="1 1 1"/><joint name="a2" axis="1 0 0"/>'
        "</body></body></worldbody></mujoco>"
    )
    spec = _load(f'description = "{tmp_path / "two.xml"}"\ntool = "f"\nvelocity = ["a1"]\n', tmp_path, "two")
    with pytest.raises(RuntimeError, match="first <body> under <worldbody>"):
        PinocchioSpatialOracle(spec)
    _ = MujocoSpatialOracle(spec).terms(np.zeros(2), np.ones(2))  # MuJoCo reads it
