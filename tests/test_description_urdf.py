"""The URDF reader against Pinocchio (its own URDF parser, urdfdom) on real and random files.

Oracles: every link's world pose at random configurations, the inertia Pinocchio keeps per joint
(it lumps the links under fixed joints into the moving joint above them; the test lumps ours the
same way), and the joint limits. Then each refusal: the message must name what is wrong.
"""

from __future__ import annotations

import hashlib
import math
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest
from hypothesis import given, settings, strategies as st

import symbolic.robots
from symbolic.description import Description, read_description
from symbolic.description.urdf import read_urdf
from symbolic.errors import DescriptionError

VENDORED = Path(symbolic.robots.__file__).parent / "descriptions" / "example-robot-data" / "robots"
URDFS = {
    "panda": VENDORED / "panda_description" / "urdf" / "panda.urdf",
    "kinova": VENDORED / "kinova_description" / "robots" / "kinova.urdf",
    "ur5": VENDORED / "ur_description" / "urdf" / "ur5_robot.urdf",
}
#: Both sides compose the same handful of double-precision rotations from the same decimal
#: strings over at most a dozen bodies within a few metres: agreement is to a few ulp, and
#: 1e-12 (some 10⁴ ulp at 1 m) would still catch any wrong convention by orders of magnitude.
POSE_TOL = 1e-12
INERTIA_TOL = 1e-12


def pinocchio_q(model: pin.Model, q: dict[str, float]) -> np.ndarray:
    """Pinocchio's configuration vector for joint values by name.

    A continuous joint is Pinocchio's "unbounded" revolute (RUBX, RUBZ, ...): two entries,
    (cos θ, sin θ), where every other joint has one.
    """
    vec = pin.neutral(model)
    for jid in range(1, model.njoints):
        joint, value = model.joints[jid], q[model.names[jid]]
        if joint.nq == 2:
            vec[joint.idx_q : joint.idx_q + 2] = (math.cos(value), math.sin(value))
        else:
            assert joint.nq == 1, joint.shortname()
            vec[joint.idx_q] = value
    return vec


def assert_poses_match(desc: Description, model: pin.Model, q: dict[str, float]) -> None:
    """Every link's world pose from the description equals Pinocchio's BODY frame of that link."""
    data = model.createData()
    pin.framesForwardKinematics(model, data, pinocchio_q(model, q))
    theirs = {f.name: data.oMf[i].homogeneous for i, f in enumerate(model.frames) if f.type == pin.BODY}
    ours = desc.world_poses(q)
    assert set(ours) == set(theirs)
    for name, T in ours.items():
        err = np.max(np.abs(T - theirs[name]))
        assert err <= POSE_TOL, f"link {name!r} off by {err:.3g} at q={q}"


def lumped_inertias(desc: Description) -> dict[str, tuple[float, np.ndarray, np.ndarray]]:
    """Mass, COM and inertia about the COM per Pinocchio joint, lumping as Pinocchio does.

    A link under a fixed joint belongs to the nearest moving joint above it ("universe" for the
    root's group), placed by the fixed joints' origins; the group's inertia is summed about the
    joint's origin with the parallel-axis theorem, then moved to the group's COM.
    """
    anchor: dict[str, tuple[str, np.ndarray]] = {}
    sums: dict[str, list] = {}
    for b in desc.bodies:
        if b.parent is None:
            anchor[b.name] = ("universe", np.eye(4))
        elif b.joints:
            anchor[b.name] = (b.joints[0].name, np.eye(4))
        else:
            group, T = anchor[b.parent]
            anchor[b.name] = (group, T @ b.origin.matrix())
        group, T = anchor[b.name]
        R, c = T[:3, :3], T[:3, :3] @ np.array(b.com) + T[:3, 3]
        about_origin = R @ np.array(b.inertia) @ R.T + b.mass * (c @ c * np.eye(3) - np.outer(c, c))
        s = sums.setdefault(group, [0.0, np.zeros(3), np.zeros((3, 3))])
        s[0] += b.mass
        s[1] += b.mass * c
        s[2] += about_origin
    out = {}
    for group, (m, mc, I_o) in sums.items():
        com = mc / m if m > 0 else np.zeros(3)
        out[group] = (m, com, I_o - m * (com @ com * np.eye(3) - np.outer(com, com)))
    return out


def assert_inertias_match(desc: Description, model: pin.Model) -> None:
    """The lumped masses, COMs and inertias about the COM equal Pinocchio's ``model.inertias``."""
    ours = lumped_inertias(desc)
    assert set(ours) <= set(model.names)
    for jid, name in enumerate(model.names):
        Y = model.inertias[jid]
        m, com, I_c = ours.get(name, (0.0, np.zeros(3), np.zeros((3, 3))))
        assert abs(m - Y.mass) <= INERTIA_TOL * max(1.0, m), name
        if m > 0:
            assert np.allclose(com, Y.lever, rtol=0, atol=INERTIA_TOL), (name, com, Y.lever)
        assert np.allclose(I_c, Y.inertia, rtol=0, atol=INERTIA_TOL), (name, I_c, Y.inertia)


def random_q(desc: Description, rng: np.random.Generator) -> dict[str, float]:
    """Joint values within each joint's limits, ±π (revolute) or ±1 m (prismatic) without."""
    q = {}
    for name, (_, j) in desc.joints.items():
        lo, hi = j.limits or ((-math.pi, math.pi) if j.type == "revolute" else (-1.0, 1.0))
        q[name] = float(rng.uniform(lo, hi))
    return q


# --- the vendored robots ---------------------------------------------------------------------


@pytest.mark.parametrize("robot", sorted(URDFS))
def test_vendored_urdf_link_poses_match_pinocchio_at_random_configurations(robot: str) -> None:
    path = URDFS[robot]
    desc = read_description(path)
    assert (desc.kind, desc.path, desc.gravity) == ("urdf", str(path), None)
    assert desc.sha256 == hashlib.sha256(path.read_bytes()).hexdigest()
    model = pin.buildModelFromUrdf(str(path))
    assert sorted(desc.joints) == sorted(model.names[1:])
    rng = np.random.default_rng(20240610 + sorted(URDFS).index(robot))
    for _ in range(50):
        assert_poses_match(desc, model, random_q(desc, rng))


@pytest.mark.parametrize("robot", sorted(URDFS))
def test_vendored_urdf_inertias_lumped_over_fixed_joints_match_pinocchio(robot: str) -> None:
    desc = read_description(URDFS[robot])
    model = pin.buildModelFromUrdf(str(URDFS[robot]))
    assert_inertias_match(desc, model)
    # Not vacuous: these files lump links with mass onto a moving joint and onto the root.
    fixed_with_mass = [b for b in desc.bodies if b.parent is not None and not b.joints and b.mass > 0]
    assert fixed_with_mass, "expected a link with mass under a fixed joint"
    assert model.inertias[0].mass > 0
    assert sum(Y.mass for Y in model.inertias) == pytest.approx(sum(b.mass for b in desc.bodies), rel=1e-14)


@pytest.mark.parametrize("robot", sorted(URDFS))
def test_vendored_urdf_joint_limits_match_pinocchio(robot: str) -> None:
    desc = read_description(URDFS[robot])
    model = pin.buildModelFromUrdf(str(URDFS[robot]))
    for jid in range(1, model.njoints):
        name, joint = model.names[jid], model.joints[jid]
        _, ours = desc.joints[name]
        kind = "prismatic" if joint.shortname().startswith("JointModelP") else "revolute"
        assert ours.type == kind, name
        if joint.nq == 2:  # continuous: Pinocchio's limits are on (cos, sin); ours are none
            assert ours.limits is None, name
        else:
            assert ours.limits == (model.lowerPositionLimit[joint.idx_q], model.upperPositionLimit[joint.idx_q])
        assert (ours.effort_limit or 0.0) == model.effortLimit[joint.idx_v], name
        assert (ours.velocity_limit or 0.0) == model.velocityLimit[joint.idx_v], name
        assert ours.damping == model.damping[joint.idx_v], name


def test_kinova_reads_continuous_joints_as_unlimited_revolute_and_ignores_fixed_zero_axis() -> None:
    desc = read_description(URDFS["kinova"])
    _, j1 = desc.joints["j2s6s200_joint_1"]
    assert (j1.type, j1.limits, j1.effort_limit) == ("revolute", None, 40.0)
    # jaco_mounting_block_to_j2s6s200_link_base is fixed with <axis xyz="0 0 0">: not an error.
    assert desc.body("j2s6s200_link_base").joints == ()


# --- random trees ----------------------------------------------------------------------------


def _num(x: float) -> str:
    return repr(float(x))


def _vec(v: object) -> str:
    return " ".join(_num(x) for x in v)  # type: ignore[attr-defined]


_coord = st.floats(-1.0, 1.0, allow_nan=False)
_angle = st.floats(-math.pi, math.pi, allow_nan=False)
_triples = st.tuples(_coord, _coord, _coord)
_rpys = st.tuples(_angle, _angle, _angle)
_axes = st.one_of(
    st.sampled_from([(1, 0, 0), (0, 1, 0), (0, 0, 1), (-1, 0, 0), (0, -1, 0), (0, 0, -1)]),
    _triples.filter(lambda v: math.hypot(*v) > 0.1),  # written unnormalised: both normalise
)


@st.composite
def inertial_xml(draw: st.DrawFn) -> str:
    """A physical ``<inertial>``: a full tensor Q diag(I) Qᵀ from second moments s ≥ 0 of mass.

    Principal moments s2 + s3, s1 + s3, s1 + s2 satisfy the triangle inequality by construction;
    a zero second moment puts them on its boundary (a thin rod or a flat plate).
    """
    s = np.array(draw(st.tuples(*[st.one_of(st.just(0.0), st.floats(1e-4, 1.0))] * 3)))
    moments = np.array([s[1] + s[2], s[0] + s[2], s[0] + s[1]])
    q = np.array(draw(st.tuples(*[st.floats(-1.0, 1.0)] * 4)))
    q = q / np.linalg.norm(q) if np.linalg.norm(q) > 0.1 else np.array([1.0, 0, 0, 0])
    w, x, y, z = q
    Q = np.array(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
            [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
            [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)],
        ]
    )
    I = Q @ np.diag(moments) @ Q.T
    names = ("ixx", "ixy", "ixz", "iyy", "iyz", "izz")
    entries = (I[0, 0], I[0, 1], I[0, 2], I[1, 1], I[1, 2], I[2, 2])
    tensor = " ".join(f'{k}="{_num(v)}"' for k, v in zip(names, entries))
    return (
        f'<inertial><origin xyz="{_vec(draw(_triples))}" rpy="{_vec(draw(_rpys))}"/>'
        f'<mass value="{_num(draw(st.floats(0.01, 10.0)))}"/><inertia {tensor}/></inertial>'
    )


@st.composite
def urdf_trees(draw: st.DrawFn) -> str:
    """A random tree of 1–8 joints, links and joints written in a shuffled order."""
    n = draw(st.integers(1, 8))
    parts = []
    for i in range(n + 1):
        inertial = draw(st.one_of(st.just(""), inertial_xml()))
        mesh = '<visual><geometry><mesh filename="package://nowhere/mesh.stl"/></geometry></visual>'
        parts.append(f'<link name="l{i}">{mesh}{inertial}</link>')
    for i in range(1, n + 1):
        kind = draw(st.sampled_from(["revolute", "continuous", "prismatic", "fixed"]))
        lower = draw(st.floats(-3.0, 0.0))
        upper = lower + draw(st.floats(0.1, 3.0))
        parts.append(
            f'<joint name="j{i}" type="{kind}"><parent link="l{draw(st.integers(0, i - 1))}"/>'
            f'<child link="l{i}"/><origin xyz="{_vec(draw(_triples))}" rpy="{_vec(draw(_rpys))}"/>'
            f'<axis xyz="{_vec(draw(_axes))}"/>'
            f'<limit lower="{_num(lower)}" upper="{_num(upper)}" effort="1.5" velocity="2.5"/></joint>'
        )
    return '<robot name="random">' + "".join(draw(st.permutations(parts))) + "</robot>"


@settings(max_examples=120, deadline=None)
@given(text=urdf_trees(), seed=st.integers(0, 2**32 - 1))
def test_random_urdf_trees_match_pinocchio_on_poses_and_inertias(text: str, seed: int) -> None:
    data = text.encode()
    desc = read_urdf(Path("random.urdf"), data, hashlib.sha256(data).hexdigest())
    model = pin.buildModelFromXML(text)
    assert [b.name for b in desc.bodies][0] == "l0"
    seen: set[str] = set()
    for b in desc.bodies:  # parents before children
        assert b.parent is None or b.parent in seen
        seen.add(b.name)
    rng = np.random.default_rng(seed)
    for _ in range(3):
        assert_poses_match(desc, model, random_q(desc, rng))
    assert_inertias_match(desc, model)


# --- refusals --------------------------------------------------------------------------------


def _read(text: str) -> Description:
    data = text.encode()
    return read_urdf(Path("bad.urdf"), data, hashlib.sha256(data).hexdigest())


def _robot(*parts: str) -> str:
    return '<robot name="r">' + "".join(parts) + "</robot>"


def _joint(name: str, parent: str, child: str, kind: str = "revolute", extra: str = "") -> str:
    return (
        f'<joint name="{name}" type="{kind}"><parent link="{parent}"/><child link="{child}"/>'
        f"{extra}</joint>"
    )


LINKS = '<link name="a"/><link name="b"/><link name="c"/>'
BILLION_LAUGHS = """<?xml version="1.0"?>
<!DOCTYPE lolz [
 <!ENTITY lol "lol">
 <!ENTITY lol2 "&lol;&lol;&lol;&lol;&lol;&lol;&lol;&lol;&lol;&lol;">
 <!ENTITY lol3 "&lol2;&lol2;&lol2;&lol2;&lol2;&lol2;&lol2;&lol2;&lol2;&lol2;">
 <!ENTITY lol4 "&lol3;&lol3;&lol3;&lol3;&lol3;&lol3;&lol3;&lol3;&lol3;&lol3;">
]>
<robot name="&lol4;"><link name="a"/></robot>"""


def _inertial(mass: str = "1", tensor: str = 'ixx="1" ixy="0" ixz="0" iyy="1" iyz="0" izz="1"') -> str:
    return f'<link name="a"><inertial><mass value="{mass}"/><inertia {tensor}/></inertial></link>'


@pytest.mark.parametrize(
    ("text", "expected"),
    [
        ('<robot name="r">\n<link name="a">\n</robot>', ["bad.urdf", "not well-formed", "line 3"]),
        (BILLION_LAUGHS, ["bad.urdf", "DTD"]),
        ("<mujoco/>", ["<mujoco>", "<robot>", ".xml"]),
        (_robot('<link name="a"/><link name="a"/>'), ["two links", "'a'"]),
        (_robot(LINKS, _joint("j1", "a", "nope")), ["joint 'j1'", "'nope'", "links are 'a', 'b', 'c'"]),
        (_robot(LINKS, _joint("j1", "missing", "b")), ["joint 'j1'", "<parent link='missing'>"]),
        (_robot(LINKS, _joint("j1", "a", "c"), _joint("j2", "b", "c")), ["closed chain", "'j1'", "'j2'", "'c'"]),
        (_robot(LINKS, _joint("j1", "a", "b")), ["2 root links", "'a'", "'c'"]),
        (_robot(LINKS, _joint("j1", "b", "c"), _joint("j2", "c", "b")), ["cycle", "'b'", "'c'"]),
        (_robot(LINKS, _joint("j1", "a", "b"), _joint("j2", "c", "c")), ["cycle", "'c' <- 'c'"]),
        (_robot(LINKS, _joint("j1", "a", "b"), _joint("j1", "b", "c")), ["two joints", "'j1'"]),
        (_robot(LINKS, _joint("j1", "a", "b", "ball")), ["joint 'j1'", "'ball'", "revolute, continuous, prismatic, fixed, floating, planar"]),
        (_robot(LINKS, _joint("j1", "a", "b", extra='<axis xyz="0 0 0"/>')), ["joint 'j1'", "<axis xyz> is zero"]),
        (_robot(LINKS, _joint("j1", "a", "b", extra='<limit lower="1" upper="-1"/>')), ["joint 'j1'", "lower 1.0 is above upper -1.0"]),
        (_robot(LINKS, _joint("j1", "a", "b", extra='<limit lower="0.5" upper="0.5"/>')), ["joint 'j1'", "cannot move"]),
        (_robot(LINKS, _joint("j1", "a", "b", extra='<limit effort="-1"/>')), ["joint 'j1'", "effort -1.0"]),
        (_robot(LINKS, _joint("j1", "a", "b", extra='<dynamics damping="-0.1"/>')), ["joint 'j1'", "damping -0.1"]),
        (_robot(_inertial(mass="-1")), ["link 'a'", "<mass value> is -1.0"]),
        (_robot(_inertial(mass="2e6")), ["link 'a'", "[0, 1e+06]"]),
        (_robot(_inertial(tensor='ixx="-1" ixy="0" ixz="0" iyy="1" iyz="0" izz="1"')), ["link 'a'", "positive semi-definite"]),
        (_robot(_inertial(tensor='ixx="1" ixy="0" ixz="0" iyy="1" iyz="0" izz="3"')), ["link 'a'", "triangle inequality"]),
        (_robot(_inertial(tensor='ixx="1" ixy="0" ixz="0" iyy="1" iyz="0"')), ["link 'a'", "no izz="]),
        (_robot('<link name="a"><inertial><inertia ixx="1"/></inertial></link>'), ["link 'a'", "has no <mass>"]),
        (_robot(LINKS, _joint("j1", "a", "b", extra='<origin xyz="0 zero 0"/>')), ["joint 'j1'", "<origin xyz='0 zero 0'>", "'zero' is not a decimal number"]),
        (_robot(LINKS, _joint("j1", "a", "b", extra='<origin rpy="0 0"/>')), ["joint 'j1'", "rpy='0 0'", "it has 2; 3 numbers expected"]),
        (_robot(LINKS, _joint("j1", "a", "b", extra='<origin xyz="0 1e999 0"/>')), ["joint 'j1'", "not finite"]),
        (_robot(LINKS, _joint("j1", "a", "b", extra='<origin xyz="0 nan 0"/>')), ["joint 'j1'", "'nan' is not a decimal number"]),
        (_robot('<link name="' + "n" * 300 + '"/>'), ["300 characters", "at most 256"]),
        (_robot("<link/>"), ["<link> has no name"]),
        (_robot(), ["no <link>"]),
    ],
)
def test_bad_urdf_is_refused_with_a_message_naming_the_fault(text: str, expected: list[str]) -> None:
    with pytest.raises(DescriptionError) as info:
        _read(text)
    for part in expected:
        assert part in str(info.value), (part, str(info.value))


def test_long_bad_values_are_truncated_in_the_message() -> None:
    value = "x" * 100_000
    with pytest.raises(DescriptionError, match="joint 'j1'") as info:
        _read(_robot(LINKS, _joint("j1", "a", "b", extra=f'<origin xyz="{value}"/>')))
    assert len(str(info.value)) < 400


def test_more_than_ten_thousand_links_are_refused() -> None:
    with pytest.raises(DescriptionError, match="10001 <link> elements; at most 10000"):
        _read(_robot(*(f'<link name="l{i}"/>' for i in range(10_001))))


def test_unresolvable_package_mesh_is_never_opened() -> None:
    mesh = '<mesh filename="package://no_such_package/meshes/missing.dae"/>'
    link = (
        f'<link name="a"><visual><geometry>{mesh}</geometry></visual>'
        f"<collision><geometry>{mesh}</geometry></collision>"
        '<inertial><mass value="2"/><inertia ixx="1" ixy="0" ixz="0" iyy="1" iyz="0" izz="1"/></inertial></link>'
    )
    desc = _read(_robot(link, "<gazebo><plugin/></gazebo><material name='m'/>"))
    assert desc.body("a").mass == 2.0


def test_inertial_rpy_rotates_the_inertia_into_the_link_frame() -> None:
    # A rod along x in the inertial frame (Ixx = 0), yawed 90°: along y in the link frame.
    link = (
        '<link name="a"><inertial><origin xyz="0.1 0.2 0.3" rpy="0 0 1.5707963267948966"/>'
        '<mass value="1"/><inertia ixx="0" ixy="0" ixz="0" iyy="2" iyz="0" izz="2"/></inertial></link>'
    )
    body = _read(_robot(link)).body("a")
    assert body.com == (0.1, 0.2, 0.3)
    assert np.allclose(body.inertia, np.diag([2.0, 0.0, 2.0]), atol=1e-15)


def test_limits_none_when_lower_equals_upper_equals_zero_and_for_continuous() -> None:
    text = _robot(
        LINKS,
        _joint("j1", "a", "b", extra='<limit lower="0" upper="0" effort="0" velocity="3"/>'),
        _joint("j2", "b", "c", "continuous", '<limit lower="-1" upper="1" effort="4"/>'),
    )
    joints = _read(text).joints
    assert (joints["j1"][1].limits, joints["j1"][1].effort_limit, joints["j1"][1].velocity_limit) == (None, None, 3.0)
    assert (joints["j2"][1].type, joints["j2"][1].limits, joints["j2"][1].effort_limit) == ("revolute", None, 4.0)


def test_floating_and_planar_joints_keep_their_urdf_names() -> None:
    text = _robot(LINKS, _joint("j1", "a", "b", "floating"), _joint("j2", "b", "c", "planar"))
    joints = _read(text).joints
    assert (joints["j1"][1].type, joints["j2"][1].type) == ("floating", "planar")


def test_description_over_16_mib_is_refused_unread(tmp_path: Path) -> None:
    path = tmp_path / "huge.urdf"
    with path.open("wb") as f:  # sparse: no 16 MiB written to disk
        f.truncate((16 << 20) + 1)
    with pytest.raises(DescriptionError, match="larger than 16 MiB.*refused unread"):
        read_description(path)


def test_description_with_unknown_suffix_is_refused(tmp_path: Path) -> None:
    path = tmp_path / "robot.sdf"
    path.write_text(_robot('<link name="a"/>'))
    with pytest.raises(DescriptionError, match="unknown file type '.sdf'"):
        read_description(path)
