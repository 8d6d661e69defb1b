"""The spatial model of second-form robot files: two derivations that must agree, the generated
code of both backends, the reduction of a description and the errors of its robot file.

The recursions (:mod:`symbolic.spatial.recursive`, what the code is generated from) and the
explicit Lagrangian (:mod:`symbolic.spatial.lagrangian`, the closed forms people read) share only
the chain; agreement between them, and with the SymPy closed forms on a small robot, is evidence
that each is right. Pinocchio and MuJoCo are compared in ``test_spatial_oracles.py``.
"""

from __future__ import annotations

import subprocess
from pathlib import Path

import casadi as ca
import numpy as np
import pytest

from symbolic import DescriptionError, RobotFileError, load_robot
from symbolic.backend import backend
from symbolic.model import derive
from symbolic.spatial.lagrangian import spatial_lagrangian

from spatial_helpers import PANDA, panda_on_base

PANDA_ON_BASE = panda_on_base()

# A small arm of our own: revolute about tilted axes, a prismatic joint with an anchor, a
# fixed joint and an off-path finger that must be locked and lumped.
SMALL_URDF = """<?xml version="1.0"?>
<robot name="small">
  <link name="root"><inertial><mass value="2.0"/><inertia ixx="0.02" ixy="0" ixz="0" iyy="0.03" iyz="0" izz="0.04"/></inertial></link>
  <link name="a"><inertial><origin xyz="0.1 0.02 0.05" rpy="0.3 -0.2 0.1"/><mass value="1.2"/>
    <inertia ixx="0.011" ixy="0.001" ixz="-0.002" iyy="0.013" iyz="0.0005" izz="0.009"/></inertial></link>
  <link name="b"><inertial><origin xyz="0.0 0.1 0.0"/><mass value="0.7"/>
    <inertia ixx="0.004" ixy="0" ixz="0" iyy="0.003" iyz="0" izz="0.005"/></inertial></link>
  <link name="c"><inertial><origin xyz="0.05 0 0.02"/><mass value="0.4"/>
    <inertia ixx="0.001" ixy="0" ixz="0" iyy="0.002" iyz="0" izz="0.0015"/></inertial></link>
  <link name="tip"/>
  <link name="finger"><inertial><origin xyz="0 0.01 0"/><mass value="0.1"/>
    <inertia ixx="0.0001" ixy="0" ixz="0" iyy="0.0001" iyz="0" izz="0.0001"/></inertial></link>
  <joint name="j1" type="revolute"><parent link="root"/><child link="a"/>
    <origin xyz="0 0 0.1" rpy="0 0 0.2"/><axis xyz="0 0 1"/><limit lower="-3" upper="3" effort="50" velocity="2"/></joint>
  <joint name="j2" type="revolute"><parent link="a"/><child link="b"/>
    <origin xyz="0.2 0 0.05" rpy="0.4 0.1 0"/><axis xyz="0.2 1 0.1"/><limit lower="-2" upper="2" effort="30" velocity="2"/></joint>
  <joint name="j3" type="prismatic"><parent link="b"/><child link="c"/>
    <origin xyz="0 0.25 0" rpy="0 0.5 0"/><axis xyz="1 0 0"/><limit lower="-0.2" upper="0.2" effort="100" velocity="0.5"/></joint>
  <joint name="fixed_tip" type="fixed"><parent link="c"/><child link="tip"/><origin xyz="0.1 0 0"/></joint>
  <joint name="finger_joint" type="prismatic"><parent link="c"/><child link="finger"/>
    <origin xyz="0.05 0 0"/><axis xyz="0 1 0"/><limit lower="0" upper="0.04" effort="10" velocity="0.1"/></joint>
</robot>
"""


def _robot_file(tmp_path: Path, text: str, name: str = "robot.toml") -> Path:
    path = tmp_path / name
    path.write_text(text)
    return path


def _small_robot(tmp_path: Path, extra: str = "", base: bool = True, velocity: str = '["base_x", "base_y", "base_yaw"]') -> Path:
    (tmp_path / "small.urdf").write_text(SMALL_URDF)
    text = f'name = "small"\ndescription = "small.urdf"\ntool = "tip"\nvelocity = {velocity}\n{extra}\n'
    if base:
        text += "[base]\nmass = 20.0\ninertia = 0.8\nmount = [0.1, 0.05, 0.3]\n"
    return _robot_file(tmp_path, text)


def _functions(model, names):  # noqa: ANN001, ANN202 - test helper
    return ca.Function("f", [model.q, model.dq], [getattr(model, n) for n in names])


def _explicit_casadi(spec):  # noqa: ANN001, ANN202 - test helper
    b = backend("casadi")
    q = b.symbols(spec.joint_names)
    dq = b.symbols([f"d{j}" for j in spec.joint_names])
    lg = spatial_lagrangian(spec, q, dq, b)
    qv, dqv = b.vector(q), b.vector(dq)
    outs = [b.matrix(lg.H), b.matrix(lg.C), b.vector(lg.g), b.vector(lg.x), b.matrix(lg.J), b.matrix(lg.Jdot), b.matrix(lg.Hdot)]
    return ca.Function("explicit", [qv, dqv], outs)


NAMES = ["H", "C", "g", "x", "J", "Jdot", "Hdot"]


def _assert_close(a: np.ndarray, b: np.ndarray, what: str, state: tuple) -> None:
    tol = 1e-10 * max(1.0, float(np.abs(b).max()))
    err = float(np.abs(a - b).max())
    assert err <= tol, f"{what}: |difference| {err:.3g} > {tol:.3g} at q, dq = {state}"


def test_recursions_equal_the_explicit_lagrangian_on_panda_on_a_base(tmp_path: Path) -> None:
    spec = load_robot(_robot_file(tmp_path, PANDA_ON_BASE))
    assert (spec.n, spec.nv, spec.nt, spec.m) == (10, 3, 7, 3)
    assert spec.reduced.locked == ("panda_finger_joint1", "panda_finger_joint2")
    fast = _functions(derive(spec, "casadi"), NAMES + ["Cdq", "Jdotdq"])
    slow = _explicit_casadi(spec)
    rng = np.random.default_rng(8)
    for _ in range(40):
        q, dq = rng.uniform(-2.5, 2.5, 10), rng.uniform(-2, 2, 10)
        a = [np.array(v) for v in fast(q, dq)]
        e = [np.array(v) for v in slow(q, dq)]
        for name, x, y in zip(NAMES, a, e):
            _assert_close(x, y, name, (q, dq))
        _assert_close(a[7].ravel(), (e[1] @ dq).ravel(), "C q̇ by RNEA vs Christoffel C times q̇", (q, dq))
        _assert_close(a[8].ravel(), (e[5] @ dq).ravel(), "J̇ q̇ by the acceleration recursion vs J̇ q̇", (q, dq))
        skew = a[6] - 2 * a[1]
        _assert_close(skew, -skew.T, "Ḣ − 2C skew-symmetric", (q, dq))


def test_sympy_closed_forms_equal_the_casadi_recursions_on_a_small_arm(tmp_path: Path) -> None:
    # The arm alone (no base): SymPy's closed forms of the 6-joint robot with a base take minutes.
    spec = load_robot(_small_robot(tmp_path, 'task = "position"', base=False, velocity='["j1"]'))
    assert spec.joint_names == ("j1", "j2", "j3")
    assert spec.reduced.locked == ("finger_joint",)
    sym = derive(spec, "sympy")
    import sympy as sp

    args = list(sym.q) + list(sym.dq)
    lam = {n: sp.lambdify(args, getattr(sym, n), "numpy", cse=True) for n in NAMES}
    fast = _functions(derive(spec, "casadi"), NAMES)
    rng = np.random.default_rng(3)
    for _ in range(10):
        q = np.concatenate([rng.uniform(-2, 2, 2), rng.uniform(-0.2, 0.2, 1)])
        dq = rng.uniform(-2, 2, 3)
        values = [np.array(v) for v in fast(q, dq)]
        for name, v in zip(NAMES, values):
            _assert_close(np.array(lam[name](*q, *dq), dtype=float).reshape(v.shape), v, name, (q, dq))


def test_generated_c_and_numpy_of_a_spatial_robot_agree_and_match_the_graphs(tmp_path: Path) -> None:
    from numeric import load_model

    spec = load_robot(_small_robot(tmp_path, 'task = "planar"'))
    c, py = load_model(spec, backend="c"), load_model(spec, backend="numpy")
    graph = _functions(derive(spec, "casadi"), ["H", "Cdq", "g", "x", "J", "Jdotdq"])
    rng = np.random.default_rng(5)
    for _ in range(20):
        q, dq = rng.uniform(-0.2, 0.2, 6), rng.uniform(-2, 2, 6)
        for a, b, ref in zip(c.terms(q, dq), py.terms(q, dq), graph(q, dq)):
            assert np.array_equal(a, b)
            np.testing.assert_allclose(a, np.array(ref).reshape(a.shape), rtol=0, atol=1e-13)
        assert np.array_equal(c.C(q, dq), py.C(q, dq))
        assert c.x(q).shape == (2,) and c.J(q).shape == (2, 6)


def test_two_part_c_file_is_also_one_ordinary_translation_unit(tmp_path: Path) -> None:
    from numeric.build import find_compiler
    from symbolic.codegen import PART_MARKER, model_c_source

    spec = load_robot(_small_robot(tmp_path))
    text = model_c_source(derive(spec, "casadi"))
    assert PART_MARKER in text
    c_file = tmp_path / "model.c"
    c_file.write_text(text)
    cc = find_compiler()
    done = subprocess.run([cc, "-O1", "-shared", "-fPIC", "-std=c99", "-o", str(tmp_path / "one.so"), str(c_file), "-lm"],
                          capture_output=True, text=True)
    assert done.returncode == 0, done.stderr[-2000:]
    import ctypes

    one = ctypes.CDLL(str(tmp_path / "one.so"))
    from numeric import load_model

    split = load_model(spec, backend="c")
    q, dq = np.linspace(-0.15, 0.15, 6), np.linspace(1.0, -1.0, 6)
    inbuf = np.concatenate([q, dq])
    out = np.zeros(36)
    fn = one.cc_C
    fn.argtypes = (ctypes.c_void_p, ctypes.c_void_p)
    assert fn(inbuf.ctypes.data, out.ctypes.data) == 0
    np.testing.assert_array_equal(out.reshape(6, 6), split.C(q, dq))


def test_content_hash_covers_the_description_bytes_and_mass_scale(tmp_path: Path) -> None:
    first = load_robot(_small_robot(tmp_path))
    (tmp_path / "small.urdf").write_text(SMALL_URDF.replace('<mass value="0.7"/>', '<mass value="0.71"/>'))
    second = load_robot(tmp_path / "robot.toml")
    assert first.content_hash != second.content_hash
    scaled = first.with_scaled_masses(2.0)
    assert scaled.content_hash != first.content_hash
    H1 = _functions(derive(first, "casadi"), ["H"])
    H2 = _functions(derive(scaled, "casadi"), ["H"])
    q = np.linspace(-0.1, 0.1, 6)
    np.testing.assert_allclose(np.array(H2(q, q)), 2 * np.array(H1(q, q)), rtol=1e-12)


def test_velocity_split_other_than_the_base_orders_q_velocity_joints_first(tmp_path: Path) -> None:
    spec = load_robot(_small_robot(tmp_path, velocity='["j2", "base_x", "base_y", "base_yaw"]'))
    assert spec.joint_names == ("j2", "base_x", "base_y", "base_yaw", "j1", "j3")
    assert (spec.nv, spec.nt) == (4, 2)
    (tmp_path / "base_only").mkdir()
    ordered = load_robot(_small_robot(tmp_path / "base_only"))
    f_split = _functions(derive(spec, "casadi"), ["H", "g"])
    f_base = _functions(derive(ordered, "casadi"), ["H", "g"])
    perm = [ordered.joint_names.index(n) for n in spec.joint_names]
    q0 = np.array([0.1, 0.2, -0.3, 0.4, 0.5, 0.05])
    qs = q0[perm]
    Hs, gs = (np.array(v) for v in f_split(qs, qs))
    Hb, gb = (np.array(v) for v in f_base(q0, q0))
    np.testing.assert_allclose(Hs, Hb[np.ix_(perm, perm)], atol=1e-13)
    np.testing.assert_allclose(gs.ravel(), gb.ravel()[perm], atol=1e-13)


@pytest.mark.parametrize(
    ("edit", "expected"),
    [
        ({"tool": '"nowhere"'}, ["tool 'nowhere'", "bodies are", "'tip'"]),
        ({"velocity": '["base_x", "base_y", "no_such_joint"]'}, ["'no_such_joint' is not a joint", "joints are", "'j1'"]),
        ({"velocity": '["base_x", "finger_joint"]'}, ["'finger_joint' is not on the path", "path's joints are"]),
        ({"velocity": '["base_x", "base_y", "base_yaw", "j1", "j2", "j3"]'}, ["at least one torque-controlled joint"]),
        ({"velocity": '["base_x", "base_x"]'}, ["distinct joint names", "base_x"]),
        ({"task": '"orientation"'}, ["'planar'", "'position'", "'pose'"]),
        ({"colour": '"red"'}, ["unknown key", "'colour'"]),
        ({"description": '"missing.urdf"'}, ["does not exist", "missing.urdf"]),
        ({"description": '"example-robot-data:nao"'}, ["no robot 'nao'", "known"]),
        ({"description": '"package://no_such_pkg/robot.urdf"'}, ["package 'no_such_pkg' cannot be resolved"]),
    ],
)
def test_bad_second_form_robot_file_is_a_named_error(tmp_path: Path, edit: dict, expected: list[str]) -> None:
    lines = {"name": '"small"', "description": '"small.urdf"', "tool": '"tip"', "velocity": '["base_x", "base_y", "base_yaw"]'}
    lines.update(edit)
    (tmp_path / "small.urdf").write_text(SMALL_URDF)
    text = "\n".join(f"{k} = {v}" for k, v in lines.items()) + "\n[base]\nmass = 20.0\ninertia = 0.8\n"
    path = _robot_file(tmp_path, text)
    with pytest.raises(RobotFileError) as info:
        load_robot(path)
    for piece in expected:
        assert piece in str(info.value), str(info.value)


def test_base_on_a_description_with_base_joints_is_refused(tmp_path: Path) -> None:
    (tmp_path / "small.urdf").write_text(SMALL_URDF.replace('name="j1"', 'name="base_x"'))
    path = _robot_file(tmp_path, 'name = "s"\ndescription = "small.urdf"\ntool = "tip"\nvelocity = ["base_y"]\n[base]\nmass = 1.0\ninertia = 1.0\n')
    with pytest.raises(DescriptionError, match=r"already has the joints \['base_x'\].*needs no \[base\]"):
        load_robot(path)


def test_a_joint_that_moves_no_mass_is_refused_as_singular(tmp_path: Path) -> None:
    text = SMALL_URDF
    for mass in ('<mass value="0.4"/>', '<mass value="0.1"/>'):
        text = text.replace(mass, '<mass value="0"/>')
    text = text.replace('ixx="0.001" ixy="0" ixz="0" iyy="0.002" iyz="0" izz="0.0015"', 'ixx="0" ixy="0" ixz="0" iyy="0" iyz="0" izz="0"')
    text = text.replace('ixx="0.0001" ixy="0" ixz="0" iyy="0.0001" iyz="0" izz="0.0001"', 'ixx="0" ixy="0" ixz="0" iyy="0" iyz="0" izz="0"')
    (tmp_path / "small.urdf").write_text(text)
    path = _robot_file(tmp_path, 'name = "s"\ndescription = "small.urdf"\ntool = "tip"\nvelocity = ["base_x", "base_y", "base_yaw"]\n[base]\nmass = 1.0\ninertia = 1.0\n')
    with pytest.raises(DescriptionError, match=r"joint 'j3' moves no mass.*H is singular"):
        load_robot(path)


def test_floating_joint_on_the_path_is_refused_naming_the_types_that_are(tmp_path: Path) -> None:
    (tmp_path / "small.urdf").write_text(SMALL_URDF.replace('name="j1" type="revolute"', 'name="j1" type="floating"'))
    path = _robot_file(tmp_path, 'name = "s"\ndescription = "small.urdf"\ntool = "tip"\nvelocity = ["j2"]\n')
    with pytest.raises(DescriptionError, match=r"'j1'.*type 'floating'.*revolute.*prismatic.*refused"):
        load_robot(path)


def test_example_robot_data_name_resolves_to_the_vendored_copy_when_the_package_is_absent(tmp_path: Path) -> None:
    path = _robot_file(tmp_path, PANDA_ON_BASE.replace(f'"{PANDA}"', '"example-robot-data:panda"'))
    spec = load_robot(path)
    assert spec.description_sha256 == load_robot(_robot_file(tmp_path, PANDA_ON_BASE, "b.toml")).description_sha256
