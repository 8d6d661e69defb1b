"""The "pose" task (m = 6): x = [p; φ], the geometric Jacobian, the tool rotation R, orientation errors.

Oracles: SciPy's ``Rotation`` for the rotation vector (the CasADi graph, its printed C and
Python, :mod:`numeric.orientation`), Pinocchio and MuJoCo (each reading the URDF itself) for
the model of a Panda on a base and of a small arm with a prismatic joint, central differences
for J̇ q̇ and for the rates of φ and of the orientation error, the explicit Lagrangian for the
recursions. The generated C and NumPy backends agree bitwise.
"""

from __future__ import annotations

import ctypes
import math
import subprocess
from pathlib import Path
from typing import Any

import numpy as np
import pytest

ca = pytest.importorskip("casadi")
pytest.importorskip("pinocchio")
pytest.importorskip("mujoco")
Rotation = pytest.importorskip("scipy.spatial.transform").Rotation

from numeric.orientation import (  # noqa: E402
    orientation_error,
    quaternion_from_rotation,
    rotation_from_vector,
    rotation_vector,
)
from numeric.spatial_oracles import MujocoSpatialOracle, PinocchioSpatialOracle  # noqa: E402
from symbolic.backend import backend  # noqa: E402
from symbolic.errors import StateError  # noqa: E402
from symbolic.model import derive  # noqa: E402
from symbolic.robot import load_robot  # noqa: E402
from symbolic.spatial.lagrangian import spatial_lagrangian  # noqa: E402
from symbolic.spatial.recursive import rotation_vector as graph_rotation_vector  # noqa: E402
from spatial_helpers import PANDA, batch as _batch, panda_on_base, random_states as _states

#: Pairwise agreement of two implementations: ‖a − b‖ ≤ RTOL · max(1, ‖a‖).
RTOL = 1e-9
#: One implementation of log(R) against SciPy's: a few ulps of |φ| ≤ π, amplified near π by
#: the conditioning of the logarithm (the matrix itself is only known to ~1e-16).
LOG_ATOL = 1e-14
#: Central differences (step FD_STEP): truncation O(h²) and rounding O(ε/h), both ≲ 1e-9.
FD_STEP, FD_RTOL = 1e-6, 1e-6
#: States whose |φ| is within this of π have φ compared as rotations only (log jumps at π).
NEAR_PI = 1e-3
#: Entries of size ≤ 1 after a dozen roundings (Rodrigues' formula, a quaternion).
ULPS = 16 * float(np.finfo(float).eps)
#: Rotation matrices computed along different paths (products of ~10 rotations, Rodrigues').
COMPOSED_ATOL = 1e-14

PANDA_POSE = panda_on_base("panda-pose", task="pose")

# Tilted axes, a prismatic joint (a zero column of J_ω) and a tool frame rotated off its link.
SMALL_URDF = """<?xml version="1.0"?>
<robot name="small">
  <link name="root"><inertial><mass value="2.0"/><inertia ixx="0.02" ixy="0" ixz="0" iyy="0.03" iyz="0" izz="0.04"/></inertial></link>
  <link name="a"><inertial><origin xyz="0.1 0.02 0.05" rpy="0.3 -0.2 0.1"/><mass value="1.2"/>
    <inertia ixx="0.011" ixy="0.001" ixz="-0.002" iyy="0.013" iyz="0.0005" izz="0.009"/></inertial></link>
  <link name="b"><inertial><origin xyz="0.0 0.1 0.0"/><mass value="0.7"/>
    <inertia ixx="0.004" ixy="0" ixz="0" iyy="0.003" iyz="0" izz="0.005"/></inertial></link>
  <link name="c"><inertial><origin xyz="0.05 0 0.02"/><mass value="0.4"/>
    <inertia ixx="0.001" ixy="0" ixz="0" iyy="0.002" iyz="0" izz="0.0015"/></inertial></link>
  <link name="d"><inertial><origin xyz="0.02 0 0.01"/><mass value="0.3"/>
    <inertia ixx="0.0008" ixy="0" ixz="0" iyy="0.0009" iyz="0" izz="0.0007"/></inertial></link>
  <link name="tip"/>
  <joint name="j1" type="revolute"><parent link="root"/><child link="a"/>
    <origin xyz="0 0 0.1" rpy="0 0 0.2"/><axis xyz="0 0 1"/><limit lower="-3" upper="3" effort="50" velocity="2"/></joint>
  <joint name="j2" type="revolute"><parent link="a"/><child link="b"/>
    <origin xyz="0.2 0 0.05" rpy="0.4 0.1 0"/><axis xyz="0.2 1 0.1"/><limit lower="-2" upper="2" effort="30" velocity="2"/></joint>
  <joint name="j3" type="prismatic"><parent link="b"/><child link="c"/>
    <origin xyz="0 0.25 0" rpy="0 0.5 0"/><axis xyz="1 0 0"/><limit lower="-0.2" upper="0.2" effort="100" velocity="0.5"/></joint>
  <joint name="j4" type="continuous"><parent link="c"/><child link="d"/>
    <origin xyz="0.1 0 0" rpy="0.2 0 -0.3"/><axis xyz="0 0.6 0.8"/></joint>
  <joint name="fixed_tip" type="fixed"><parent link="d"/><child link="tip"/><origin xyz="0.1 0.02 0" rpy="1.1 -0.4 2.0"/></joint>
</robot>
"""


def _small_robot(folder: Path, task: str = "pose", base: bool = True) -> Any:
    (folder / "small.urdf").write_text(SMALL_URDF)
    text = f'name = "small-{task}"\ndescription = "small.urdf"\ntool = "tip"\ntool_offset = [0.01, 0.0, 0.03]\n'
    text += f'task = "{task}"\n'
    if base:
        text += 'velocity = ["base_x", "base_y", "base_yaw"]\n[base]\nmass = 20.0\ninertia = 0.8\nmount = [0.1, 0.05, 0.3]\n'
    else:
        text += 'velocity = ["j1"]\n'
    path = folder / f"small-{task}.toml"
    path.write_text(text)
    return load_robot(str(path))


@pytest.fixture(scope="module")
def robots(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Any]:
    folder = tmp_path_factory.mktemp("pose")
    (folder / "panda-pose.toml").write_text(PANDA_POSE)
    return {"panda-pose": load_robot(str(folder / "panda-pose.toml")), "small-pose": _small_robot(folder)}


def _agree(a: np.ndarray, b: np.ndarray) -> float:
    """‖a − b‖ / (RTOL · max(1, ‖a‖)): at most 1 when they agree."""
    return float(np.linalg.norm(a - b) / (RTOL * max(1.0, float(np.linalg.norm(a)))))


def _skew(v: np.ndarray) -> np.ndarray:
    return np.array([[0.0, -v[2], v[1]], [v[2], 0.0, -v[0]], [-v[1], v[0], 0.0]])


def _inverse_jacobian(phi: np.ndarray, side: str) -> np.ndarray:
    """J_l(φ)⁻¹ or J_r(φ)⁻¹ of SO(3) (Barfoot, *State Estimation for Robotics*, 7.1.3)."""
    theta = float(np.linalg.norm(phi))
    K = _skew(phi)
    c = 1 / theta**2 - (1 + math.cos(theta)) / (2 * theta * math.sin(theta))
    return np.eye(3) + (-0.5 if side == "left" else 0.5) * K + c * (K @ K)


def _toolkit(spec: Any) -> Any:
    sm = derive(spec, "casadi")
    outs = [sm.H, sm.Cdq, sm.g, sm.x, sm.J, sm.Jdotdq, sm.R, sm.Jdot @ sm.dq]
    return ca.Function("pose", [sm.q, sm.dq], outs)


def _rotations(seed: int) -> list[np.ndarray]:
    """Random rotations, then angles π − 10⁻ᵏ and 10⁻ᵏ about random axes, π exactly, the identity."""
    rng = np.random.default_rng(seed)
    axes = rng.normal(size=(600, 3))
    axes /= np.linalg.norm(axes, axis=1, keepdims=True)
    out = list(Rotation.random(400, random_state=rng).as_matrix())
    out += [Rotation.from_rotvec(a * (math.pi - 10.0 ** -rng.uniform(1, 12))).as_matrix() for a in axes[:200]]
    out += [Rotation.from_rotvec(a * 10.0 ** -rng.uniform(1, 16)).as_matrix() for a in axes[200:400]]
    out += [Rotation.from_rotvec(a * math.pi).as_matrix() for a in axes[400:]]
    out += [np.diag(d) for d in ([1.0, -1.0, -1.0], [-1.0, 1.0, -1.0], [-1.0, -1.0, 1.0], [1.0, 1.0, 1.0])]
    return out


def _assert_log(phi: np.ndarray, R: np.ndarray, what: str) -> None:
    """φ is SciPy's rotation vector of R, or at exactly π (|φ| = π) its negative, a rotation vector of R too."""
    ref = Rotation.from_matrix(R).as_rotvec()
    err = float(np.abs(phi - ref).max())
    if err > LOG_ATOL and abs(np.linalg.norm(ref) - math.pi) < 1e-9:
        err = float(np.abs(phi + ref).max())
    assert err <= LOG_ATOL, f"{what}: φ = {phi.tolist()}, SciPy {ref.tolist()} (|Δ| {err:.3g}) at R = {R.tolist()}"
    assert np.linalg.norm(phi) <= math.pi + ULPS, (what, phi)


def _graph_log() -> tuple[Any, Any]:
    """The CasADi graph φ = log(R) of the generated model, as a function of R row-major (named q)."""
    from symbolic.codegen import FunctionSpec

    r = ca.SX.sym("r", 9)
    phi = ca.vertcat(*graph_rotation_vector(backend("casadi"), [[r[3 * i + j] for j in range(3)] for i in range(3)]))
    return ca.Function("rotvec", [r], [phi], ["q"], ["phi"], {"cse": True}), FunctionSpec("phi", ("q",), (("phi", 3, 1),))


# --- the rotation vector -----------------------------------------------------------------------

def test_rotation_vector_graph_matches_scipy_at_random_near_pi_and_near_zero_rotations() -> None:
    f, _ = _graph_log()
    for k, R in enumerate(_rotations(seed=1)):
        _assert_log(np.array(f(R.ravel())).ravel(), R, f"graph, rotation {k}")


def test_rotation_vector_graph_printed_to_c_and_python_agrees_bitwise(tmp_path: Path) -> None:
    """Every branch of Shepperd's method and the small-angle limit, through both printers."""
    from numeric.build import find_compiler
    from symbolic.casadi_python import MATH_NAMES, python_function
    from symbolic.codegen import banner_lines, c_source

    fn, spec = _graph_log()
    ops = {fn.instruction_id(k) for k in range(fn.n_instructions())}
    assert {ca.OP_IF_ELSE_ZERO, ca.OP_LT, ca.OP_LE, ca.OP_AND, ca.OP_FMAX, ca.OP_ATAN2} <= ops
    text = c_source([(fn, spec)], banner_lines("rotvec", "0" * 64, "CasADi"), (9, 3))
    cc = find_compiler()
    if cc is None:
        pytest.skip("no C compiler")
    (tmp_path / "rotvec.c").write_text(text)
    done = subprocess.run([cc, "-O3", "-shared", "-fPIC", "-std=c99", "-o", str(tmp_path / "rotvec.so"),
                           str(tmp_path / "rotvec.c"), "-lm"], capture_output=True, text=True)
    assert done.returncode == 0, done.stderr[-2000:]
    lib = ctypes.CDLL(str(tmp_path / "rotvec.so"))
    lib.cc_phi.argtypes = (ctypes.c_void_p, ctypes.c_void_p)
    namespace: dict[str, Any] = {}
    exec(f"from math import {', '.join(MATH_NAMES)}\nimport numpy as np\n" + "\n".join(python_function(fn, spec)), namespace)  # noqa: S102
    branches = set()
    for k, R in enumerate(_rotations(seed=2)):
        inbuf, out = np.ascontiguousarray(R.ravel()), np.zeros(3)
        assert lib.cc_phi(inbuf.ctypes.data, out.ctypes.data) == 0
        py = namespace["phi"](inbuf)
        assert np.array_equal(out, py), f"C {out.tolist()} != Python {py.tolist()} at rotation {k}: {R.tolist()}"
        _assert_log(py, R, f"printed Python, rotation {k}")
        t = np.trace(R)
        branches.add(int(np.argmax([1 + t, *(1 + 2 * np.diag(R) - t)])))
        branches.add(4 if np.linalg.norm(py) < 2e-12 else -1)
    assert branches == {0, 1, 2, 3, 4, -1}, branches


def test_orientation_module_matches_scipy() -> None:
    rng = np.random.default_rng(3)
    for k, R in enumerate(_rotations(seed=3)):
        phi = rotation_vector(R)
        _assert_log(phi, R, f"numeric.orientation, rotation {k}")
        assert np.abs(rotation_from_vector(phi) - R).max() <= ULPS, k
        assert np.abs(rotation_from_vector(phi) - Rotation.from_rotvec(phi).as_matrix()).max() <= ULPS, k
        quat = quaternion_from_rotation(R)
        assert quat[0] >= 0 and abs(np.linalg.norm(quat) - 1) <= ULPS
        x, y, z, w = Rotation.from_matrix(R).as_quat()
        assert min(np.abs(quat - [w, x, y, z]).max(), np.abs(quat + [w, x, y, z]).max()) <= ULPS
        R_d = Rotation.random(random_state=rng).as_matrix() if k % 2 else Rotation.from_rotvec(phi * 0.999).as_matrix() @ R
        e = orientation_error(R_d, R)
        _assert_log(e, R_d @ R.T, f"orientation_error, pair {k}")
        assert np.abs(rotation_from_vector(e) @ R - R_d).max() <= COMPOSED_ATOL, k
    tiny = np.array([1e-14, -2e-15, 3e-14])
    np.testing.assert_allclose(rotation_from_vector(tiny), Rotation.from_rotvec(tiny).as_matrix(), rtol=0, atol=1e-30)


def test_orientation_error_is_zero_at_the_goal_antisymmetric_and_pi_at_exactly_pi() -> None:
    rng = np.random.default_rng(4)
    for R in Rotation.random(50, random_state=rng).as_matrix():
        R_d = Rotation.random(random_state=rng).as_matrix()
        assert np.abs(orientation_error(R, R)).max() <= ULPS
        np.testing.assert_allclose(orientation_error(R_d, R), -orientation_error(R, R_d), rtol=0, atol=LOG_ATOL)
        axis = rng.normal(size=3)
        axis /= np.linalg.norm(axis)
        flipped = rotation_from_vector(math.pi * axis) @ R
        e = orientation_error(flipped, R)
        # Exactly π away (to rounding, so w_e ~ 1e-16 of either sign): ±π·axis, either of which
        # turns R onto R_d.
        assert abs(np.linalg.norm(e) - math.pi) <= LOG_ATOL
        assert min(np.linalg.norm(e - math.pi * axis), np.linalg.norm(e + math.pi * axis)) <= LOG_ATOL
        assert np.abs(rotation_from_vector(e) @ R - flipped).max() <= COMPOSED_ATOL


def test_orientation_error_rate_is_minus_inverse_right_jacobian_times_omega() -> None:
    """ė_o = −J_r(e_o)⁻¹ ω for Ṙ = [ω]× R and R_d still (the docstring of numeric.orientation)."""
    rng = np.random.default_rng(5)
    h = FD_STEP
    for _ in range(100):
        R, R_d = Rotation.random(2, random_state=rng).as_matrix()
        omega = rng.uniform(-2, 2, 3)
        e = orientation_error(R_d, R)
        if np.linalg.norm(e) > math.pi - 0.1:
            continue
        rate = (orientation_error(R_d, rotation_from_vector(h * omega) @ R)
                - orientation_error(R_d, rotation_from_vector(-h * omega) @ R)) / (2 * h)
        expected = -_inverse_jacobian(e, "right") @ omega
        assert np.linalg.norm(rate - expected) <= FD_RTOL * max(1.0, float(np.linalg.norm(expected))), (R, R_d, omega)


@pytest.mark.parametrize(
    ("bad", "expected"),
    [
        (np.eye(2), "3x3"),
        (np.full((3, 3), np.nan), "non-finite"),
        (2 * np.eye(3), "not a rotation"),
        (np.diag([1.0, 1.0, -1.0]), "det R"),
    ],
)
def test_orientation_functions_refuse_what_is_not_a_rotation(bad: np.ndarray, expected: str) -> None:
    for call in (lambda: rotation_vector(bad), lambda: orientation_error(bad, np.eye(3)), lambda: orientation_error(np.eye(3), bad)):
        with pytest.raises(StateError, match=expected):
            call()
    with pytest.raises(StateError, match="3 finite numbers"):
        rotation_from_vector([0.0, np.inf, 0.0])


# --- the model -------------------------------------------------------------------------------

@pytest.mark.parametrize("name", ["panda-pose", "small-pose"])
def test_toolkit_pinocchio_mujoco_agree_on_the_pose_task_at_300_states(robots: dict[str, Any], name: str) -> None:
    """H, C q̇, g, p, R (also as exp of each side's φ), J, J̇ q̇ pairwise to RTOL; φ itself away from π."""
    spec = robots[name]
    assert spec.m == 6
    Q, DQ = _states(spec, 300, seed=6)
    H, Cdq, g, x, J, Jdq, R, _ = _batch(_toolkit(spec), Q, DQ)
    pin_oracle, mj_oracle = PinocchioSpatialOracle(spec), MujocoSpatialOracle(spec)
    worst: dict[str, tuple[float, int]] = {}

    def check(what: str, a: np.ndarray, b: np.ndarray, s: int) -> None:
        assert np.shape(a) == np.shape(b), (what, np.shape(a), np.shape(b))
        r = _agree(np.asarray(a), np.asarray(b))
        if r > worst.get(what, (0.0, 0))[0]:
            worst[what] = (r, s)

    for s in range(len(Q)):
        sides = {
            "toolkit": ((H[s], Cdq[s], g[s], x[s], J[s], Jdq[s]), R[s]),
            "pinocchio": (pin_oracle.terms(Q[s], DQ[s]), pin_oracle.tool_rotation(Q[s])),
            "mujoco": (mj_oracle.terms(Q[s], DQ[s]), mj_oracle.tool_rotation(Q[s])),
        }
        for side, (terms, rot) in sides.items():
            check(f"R = exp(φ), {side}", rot, rotation_from_vector(terms[3][3:]), s)
        for a, b in (("toolkit", "pinocchio"), ("toolkit", "mujoco"), ("pinocchio", "mujoco")):
            (ta, Ra), (tb, Rb) = sides[a], sides[b]
            for k, what in enumerate(("H", "Cdq", "g", "x", "J", "Jdotdq")):
                if what == "x":
                    check(f"p {a}-{b}", ta[3][:3], tb[3][:3], s)
                    if math.pi - np.linalg.norm(ta[3][3:]) > NEAR_PI:
                        check(f"φ {a}-{b}", ta[3][3:], tb[3][3:], s)
                else:
                    check(f"{what} {a}-{b}", ta[k], tb[k], s)
            check(f"R {a}-{b}", Ra, Rb, s)
    bad = {k: v for k, v in worst.items() if v[0] > 1}
    assert not bad, f"{name}: disagreement / tolerance (> 1) at state index: {bad}; states from seed 6"


@pytest.mark.parametrize("name", ["panda-pose", "small-pose"])
def test_pose_jdot_dq_and_phi_rate_equal_central_differences(robots: dict[str, Any], name: str) -> None:
    """J̇ q̇ = d/dt J along q̇ (the geometric J), J̇ by AD equals it, and φ̇ = J_l(φ)⁻¹ ω."""
    spec = robots[name]
    f = _toolkit(spec)
    Q, DQ = _states(spec, 200, seed=7)
    _, _, _, x, J, Jdq, _, Jdot_dq = _batch(f, Q, DQ)
    plus, minus = _batch(f, Q + FD_STEP * DQ, DQ), _batch(f, Q - FD_STEP * DQ, DQ)
    checked = 0
    for s in range(len(Q)):
        scale = max(1.0, float(np.linalg.norm(Jdq[s])))
        dJ = (plus[4][s] - minus[4][s]) / (2 * FD_STEP) @ DQ[s]
        assert np.linalg.norm(dJ - Jdq[s]) <= FD_RTOL * scale, (s, Q[s], DQ[s])
        assert np.linalg.norm(Jdot_dq[s] - Jdq[s]) <= RTOL * scale, (s, Q[s], DQ[s])
        phi = x[s][3:]
        if np.linalg.norm(phi) > math.pi - 0.1:  # φ jumps at π; J_l⁻¹ grows there
            continue
        rate = (plus[3][s][3:] - minus[3][s][3:]) / (2 * FD_STEP)
        expected = _inverse_jacobian(phi, "left") @ (J[s][3:] @ DQ[s])
        assert np.linalg.norm(rate - expected) <= FD_RTOL * max(1.0, float(np.linalg.norm(expected))), (s, Q[s], DQ[s])
        checked += 1
    assert checked > 100


def test_explicit_lagrangian_equals_the_recursions_on_a_pose_task(robots: dict[str, Any]) -> None:
    spec = robots["small-pose"]
    b = backend("casadi")
    q = b.symbols(spec.joint_names)
    dq = b.symbols([f"d{j}" for j in spec.joint_names])
    lg = spatial_lagrangian(spec, q, dq, b)
    qv, dqv = b.vector(q), b.vector(dq)
    slow = ca.Function("explicit", [qv, dqv], [b.matrix(lg.H), b.matrix(lg.C), b.vector(lg.g), b.vector(lg.x),
                                               b.matrix(lg.J), b.matrix(lg.Jdot), b.matrix(lg.Hdot)])
    sm = derive(spec, "casadi")
    fast = ca.Function("recursions", [sm.q, sm.dq], [sm.H, sm.C, sm.g, sm.x, sm.J, sm.Jdot, sm.Hdot])
    prismatic = spec.joint_names.index("j3")
    Q, DQ = _states(spec, 40, seed=8)
    for q0, dq0 in zip(Q, DQ):
        for name, a, e in zip(("H", "C", "g", "x", "J", "Jdot", "Hdot"), fast(q0, dq0), slow(q0, dq0)):
            a, e = np.array(a), np.array(e)
            assert np.abs(a - e).max() <= 1e-12 * max(1.0, float(np.abs(e).max())), (name, q0, dq0)
        J = np.array(fast(q0, dq0)[4])
        assert J.shape == (6, spec.n) and not J[3:, prismatic].any()  # a prismatic joint turns nothing


def test_sympy_has_no_pose_model_and_says_to_use_casadi(robots: dict[str, Any], tmp_path: Path) -> None:
    spec = _small_robot(tmp_path, "pose", base=False)
    with pytest.raises(NotImplementedError, match=r"task 'pose' has no SymPy model.*backend='casadi'.*task = 'position'"):
        derive(spec, "sympy")
    # The same robot's position task has SymPy closed forms, R among them, equal to CasADi's.
    position = _small_robot(tmp_path, "position", base=False)
    sym, graph = derive(position, "sympy"), derive(position, "casadi")
    import sympy as sp

    R_sym = sp.lambdify(list(sym.q), sym.R, "numpy")
    R_graph = ca.Function("R", [graph.q], [graph.R])
    for q0 in _states(position, 5, seed=9)[0]:
        np.testing.assert_allclose(np.array(R_sym(*q0), dtype=float), np.array(R_graph(q0)), rtol=0, atol=COMPOSED_ATOL)
        np.testing.assert_allclose(np.array(R_graph(q0)), PinocchioSpatialOracle(position).tool_rotation(q0), rtol=0, atol=COMPOSED_ATOL)


def test_generated_c_and_numpy_of_the_pose_robot_agree_bitwise(robots: dict[str, Any]) -> None:
    from numeric import load_model

    spec = robots["panda-pose"]
    c, py = load_model(spec, backend="c"), load_model(spec, backend="numpy")
    assert (c.m, py.m) == (6, 6)
    graph = _toolkit(spec)
    Q, DQ = _states(spec, 100, seed=10)
    for q, dq in zip(Q, DQ):
        ref = [np.array(v) for v in graph(q, dq)]
        terms_c, terms_py = c.terms(q, dq), py.terms(q, dq)
        for name, a, b, r in zip(("H", "Cdq", "g", "x", "J", "Jdotdq"), terms_c, terms_py, ref):
            assert np.array_equal(a, b), (name, q, dq)
            np.testing.assert_allclose(a, r.reshape(a.shape), rtol=0, atol=1e-12 * max(1.0, float(np.abs(r).max())))
        for name in ("H", "g", "x", "J", "R"):
            assert np.array_equal(getattr(c, name)(q), getattr(py, name)(q)), (name, q)
        for name in ("C", "Jdot", "Hdot"):
            assert np.array_equal(getattr(c, name)(q, dq), getattr(py, name)(q, dq)), (name, q, dq)
        np.testing.assert_allclose(c.R(q), ref[6], rtol=0, atol=COMPOSED_ATOL)
        np.testing.assert_allclose(c.Jdot(q, dq) @ dq, terms_c[5], rtol=0, atol=1e-12 * max(1.0, float(np.abs(terms_c[5]).max())))
        assert np.abs(rotation_vector(c.R(q)) - c.x(q)[3:]).max() <= LOG_ATOL or math.pi - np.linalg.norm(c.x(q)[3:]) < NEAR_PI


def test_only_second_form_robots_generate_R_and_the_planar_robot_says_so() -> None:
    from numeric import load_model
    from symbolic.codegen import MODEL_FUNCTIONS, model_layout

    assert [f.name for f in MODEL_FUNCTIONS(7, 2)] == ["H", "C", "g", "x", "J", "Jdot", "Hdot", "terms"]
    assert [f.name for f in MODEL_FUNCTIONS(10, 6, rotation=True)][-1] == "R"
    assert model_layout(10, 6, rotation=True)[-2:] == [10, 9]
    paper = load_model("paper", backend="numpy")
    with pytest.raises(NotImplementedError, match=r"'paper' is a planar robot file of the first form.*URDF/MJCF"):
        paper.R(np.zeros(paper.n))
    panda = load_model("panda-on-base", backend="numpy")
    q = np.linspace(-1.0, 1.0, panda.n)
    np.testing.assert_allclose(panda.R(q), PinocchioSpatialOracle(panda.spec).tool_rotation(q), rtol=0, atol=COMPOSED_ATOL)
