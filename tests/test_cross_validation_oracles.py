"""Independent implementations of the model agree: the project's against Pinocchio and MuJoCo.

Implementations compared, all pairs of them, on H, C q̇, g, x, J, J̇ q̇:

* ``casadi``: the project's symbolic model, ``symbolic.derive(spec, "casadi")``;
* ``c`` / ``numpy``: the generated code, ``numeric.load_model(spec, backend=...)``;
* ``pinocchio``: spatial-algebra recursions on a model built joint by joint (numeric.oracles);
* ``mujoco``: MuJoCo on the MJCF that sim.mjcf writes from the robot file.

Plus the matrices that only some of them give: Pinocchio's C against the Christoffel C,
Ḣ against Pinocchio's C + Cᵀ, the J̇ matrix against Pinocchio's and MuJoCo's. And the MJCF
itself: it compiles and steps without a single MuJoCo warning.
"""

from __future__ import annotations

import itertools
import math
import subprocess
import sys
from dataclasses import dataclass
from typing import Callable, Iterator

import mujoco
import numpy as np
import pytest
from hypothesis import HealthCheck, given, note, settings
from hypothesis import strategies as st

import symbolic
from numeric import NumericModel, load_model
from numeric.oracles import ModelTerms, MujocoOracle, PinocchioOracle
from sim import mjcf
from symbolic import RobotSpec, ScenarioError, StateError

from strategies import robot_specs

Terms = Callable[[np.ndarray, np.ndarray], ModelTerms]


# --- tolerance ------------------------------------------------------------------------------


@dataclass(frozen=True)
class Tolerance:
    """``max|a − b| ≤ rtol · max(floor, max|a|, max|b|)`` over the whole quantity.

    Why this form:

    * The scale is the quantity's largest entry, not each entry's own size: an off-diagonal
      entry of H that cancels to ~0 still carries the round-off of the large terms it was
      summed from, so an entry-wise relative test would fail on noise.
    * ``rtol = 1e-9`` is ~4.5e6 ε. The largest discrepancies measured are ~2e-15 (H, g, x, J),
      ~7e-14 (J̇ q̇) and ~3e-12 (C, C q̇) relative: C q̇ sums centripetal terms m l φ̇², with φ̇
      up to the sum of the joint speeds, that largely cancel, and its round-off is relative to
      those terms, not to the result. (It does not grow with the platform's distance from the
      world origin: 1.5e-13 at 0 m and 5e-13 at 500 m for the paper robot.) The margin is >300×.
      A missing term is far larger: the paper robot's smallest link inertia is 1.7e-6 of ‖H‖
      (1700× the tolerance); the extremes of the random robots (1e-5 kg m² links on a 500 kg
      platform) still sit 8× above it.
    * ``floor = 1`` (in the quantity's SI unit: kg, kg m², N, N m, m, m/s²) makes a quantity
      that vanishes by symmetry (g on a level floor, C q̇ and J̇ q̇ at rest) compare absolutely
      at 1e-9 instead of relatively to its own round-off, which would be a test of noise.
      Physical terms are larger: the smallest centripetal term of a random robot even at
      0.01 rad/s, 0.01 kg × 0.02 m × (0.01 rad/s)² = 2e-8 N, is 20× above it.
    """

    rtol: float = 1e-9
    floor: float = 1.0

    def discrepancy(self, a: np.ndarray, b: np.ndarray) -> float:
        """The relative discrepancy ``max|a − b| / max(floor, max|a|, max|b|)``."""
        a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
        if a.shape != b.shape:
            return math.inf
        scale = max(self.floor, float(np.max(np.abs(a), initial=0.0)), float(np.max(np.abs(b), initial=0.0)))
        return float(np.max(np.abs(a - b), initial=0.0)) / scale

    def holds(self, a: np.ndarray, b: np.ndarray) -> bool:
        return self.discrepancy(a, b) <= self.rtol


TOL = Tolerance()
QUANTITIES = ModelTerms._fields  # H, Cdq, g, x, J, Jdotdq


def _state_text(spec: RobotSpec, q: np.ndarray, dq: np.ndarray) -> str:
    return (
        f"robot {spec.name!r} ({spec.source}, {spec.nt} links)\n"
        f"  q  = {np.array2string(q, precision=17, separator=', ', max_line_width=200)}\n"
        f"  dq = {np.array2string(dq, precision=17, separator=', ', max_line_width=200)}"
    )


def assert_close(name: str, a: np.ndarray, b: np.ndarray, spec: RobotSpec, q: np.ndarray, dq: np.ndarray) -> None:
    """TOL-check one quantity; on failure print the state and both values."""
    rel = TOL.discrepancy(a, b)
    if not rel <= TOL.rtol:
        raise AssertionError(
            f"{name}: relative discrepancy {rel:.3e} > {TOL.rtol:g}\n{_state_text(spec, q, dq)}\n"
            f"  first  = {np.array2string(np.asarray(a), precision=17)}\n"
            f"  second = {np.array2string(np.asarray(b), precision=17)}"
        )


def assert_all_agree(spec: RobotSpec, impls: dict[str, Terms], q: np.ndarray, dq: np.ndarray) -> None:
    """Every pair of implementations agrees on every quantity at (q, dq)."""
    results = {name: f(q, dq) for name, f in impls.items()}
    for (na, ta), (nb, tb) in itertools.combinations(results.items(), 2):
        for quantity in QUANTITIES:
            assert_close(f"{quantity} ({na} vs {nb})", getattr(ta, quantity), getattr(tb, quantity), spec, q, dq)


# --- implementations -------------------------------------------------------------------------


class CasadiTerms:
    """The project's CasADi model evaluated numerically (H, C, g, x, J, J̇, Ḣ)."""

    def __init__(self, spec: RobotSpec) -> None:
        model = symbolic.derive(spec, "casadi")
        self.f = {name: model.casadi_function(name) for name in ("H", "C", "g", "x", "J", "Jdot", "Hdot")}

    def __call__(self, q: np.ndarray, dq: np.ndarray) -> ModelTerms:
        f = self.f
        return ModelTerms(
            H=np.array(f["H"](q)),
            Cdq=np.array(f["C"](q, dq)) @ dq,
            g=np.array(f["g"](q)).ravel(),
            x=np.array(f["x"](q)).ravel(),
            J=np.array(f["J"](q)),
            Jdotdq=np.array(f["Jdot"](q, dq)) @ dq,
        )

    def C(self, q: np.ndarray, dq: np.ndarray) -> np.ndarray:
        return np.array(self.f["C"](q, dq))

    def Hdot(self, q: np.ndarray, dq: np.ndarray) -> np.ndarray:
        return np.array(self.f["Hdot"](q, dq))

    def Jdot(self, q: np.ndarray, dq: np.ndarray) -> np.ndarray:
        return np.array(self.f["Jdot"](q, dq))


def generated_terms(model: NumericModel) -> Terms:
    """The generated model's single functions, assembled into ModelTerms."""

    def terms(q: np.ndarray, dq: np.ndarray) -> ModelTerms:
        m = model
        return ModelTerms(H=m.H(q), Cdq=m.C(q, dq) @ dq, g=m.g(q), x=m.x(q), J=m.J(q), Jdotdq=m.Jdot(q, dq) @ dq)

    return terms


def oracle_impls(spec: RobotSpec) -> dict[str, Terms]:
    return {
        "casadi": CasadiTerms(spec),
        "pinocchio": PinocchioOracle(spec).terms,
        "mujoco": MujocoOracle(spec).terms,
    }


# --- states ----------------------------------------------------------------------------------


def random_states(spec: RobotSpec, count: int, seed: int) -> Iterator[tuple[np.ndarray, np.ndarray]]:
    """Seeded states: platform anywhere within 5 m, any heading, arm angles beyond ±π, speeds ±3."""
    rng = np.random.default_rng(seed)
    for _ in range(count):
        q = np.concatenate([rng.uniform(-5, 5, 2), rng.uniform(-math.pi, math.pi, 1), rng.uniform(-4, 4, spec.nt)])
        yield q, rng.uniform(-3, 3, spec.n)


def singular_states(spec: RobotSpec, seed: int, every_combination: bool = False) -> Iterator[tuple[np.ndarray, np.ndarray]]:
    """Stretched (all qi ≈ 0), folded (qi ≈ ±π) and mixed arms, exactly and 1e-9 / 1e-6 off.

    With ``every_combination`` every arm of {0, π, −π}^k is visited (the paper robot's 81),
    otherwise stretched, folded, alternating and three random mixes.
    """
    rng = np.random.default_rng(seed)
    k = spec.nt
    if every_combination:
        arms = [np.array(c) for c in itertools.product((0.0, math.pi, -math.pi), repeat=k)]
    else:
        arms = [np.zeros(k), np.full(k, math.pi), np.array([math.pi * (-1) ** i for i in range(k)])]
        arms += [rng.choice([0.0, math.pi, -math.pi], size=k) for _ in range(3)]
    for arm in arms:
        for offset in (0.0, 1e-9, 1e-6):
            q = np.concatenate([rng.uniform(-5, 5, 2), rng.uniform(-math.pi, math.pi, 1), arm + offset * rng.standard_normal(k)])
            yield q, rng.uniform(-3, 3, spec.n)


# --- the paper robot ----------------------------------------------------------------------------


@pytest.fixture(scope="module")
def paper() -> RobotSpec:
    return symbolic.load_robot("paper")


@pytest.fixture(scope="module")
def paper_impls(paper: RobotSpec) -> dict[str, Terms]:
    impls = oracle_impls(paper)
    for backend in ("c", "numpy"):
        impls[f"generated-{backend}"] = generated_terms(load_model(paper, backend=backend))
    return impls


def test_all_implementations_agree_at_1000_random_states_of_the_paper_robot(
    paper: RobotSpec, paper_impls: dict[str, Terms]
) -> None:
    for q, dq in random_states(paper, 1000, seed=20240601):
        assert_all_agree(paper, paper_impls, q, dq)


def test_all_implementations_agree_with_the_arm_stretched_folded_and_in_between(
    paper: RobotSpec, paper_impls: dict[str, Terms]
) -> None:
    for q, dq in singular_states(paper, seed=7, every_combination=True):
        assert_all_agree(paper, paper_impls, q, dq)


def test_generated_terms_call_equals_its_single_functions(paper: RobotSpec) -> None:
    # NumericModel.terms is one generated function; the single ones are others. Both must
    # give the same model (the controller uses the former, the checks often the latter).
    for backend in ("c", "numpy"):
        model = load_model(paper, backend=backend)
        single = generated_terms(model)
        for q, dq in itertools.chain(random_states(paper, 50, seed=3), singular_states(paper, seed=4)):
            for name, a, b in zip(QUANTITIES, model.terms(q, dq), single(q, dq)):
                assert_close(f"{name} (terms vs single, {backend})", a, b, paper, q, dq)


def test_pinocchio_coriolis_matrix_is_the_christoffel_matrix_of_the_paper_robot(
    paper: RobotSpec
) -> None:
    # Pinocchio's computeCoriolisMatrix is not documented to be the Christoffel factorisation
    # (any C with Ḣ − 2C skew would do for its purpose), but it agrees with ours entry by
    # entry, prismatic platform joints included, so the whole matrix is compared, not C q̇.
    pin, ours = PinocchioOracle(paper), CasadiTerms(paper)
    generated = [load_model(paper, backend=b) for b in ("c", "numpy")]
    for q, dq in itertools.chain(random_states(paper, 200, seed=11), singular_states(paper, seed=12)):
        C_pin = pin.C(q, dq)
        assert_close("C (pinocchio vs casadi)", C_pin, ours.C(q, dq), paper, q, dq)
        for model in generated:
            assert_close(f"C (pinocchio vs generated-{model.backend})", C_pin, model.C(q, dq), paper, q, dq)


def test_hdot_and_jdot_matrices_agree_with_pinocchio_and_mujoco(paper: RobotSpec) -> None:
    pin, mj, ours = PinocchioOracle(paper), MujocoOracle(paper), CasadiTerms(paper)
    generated = [load_model(paper, backend=b) for b in ("c", "numpy")]
    for q, dq in itertools.chain(random_states(paper, 200, seed=13), singular_states(paper, seed=14)):
        Hdot_pin, Jdot_pin = pin.Hdot(q, dq), pin.Jdot(q, dq)
        assert_close("Hdot (pinocchio C + Cᵀ vs casadi)", Hdot_pin, ours.Hdot(q, dq), paper, q, dq)
        assert_close("Jdot (pinocchio vs casadi)", Jdot_pin, ours.Jdot(q, dq), paper, q, dq)
        assert_close("Jdot (mujoco vs pinocchio)", mj.Jdot(q, dq), Jdot_pin, paper, q, dq)
        for model in generated:
            assert_close(f"Hdot (pinocchio vs generated-{model.backend})", Hdot_pin, model.Hdot(q, dq), paper, q, dq)
            assert_close(f"Jdot (pinocchio vs generated-{model.backend})", Jdot_pin, model.Jdot(q, dq), paper, q, dq)


# --- random robot files ------------------------------------------------------------------------


def _check_random_robot(spec: RobotSpec, seed: int, impls: dict[str, Terms], states: int) -> None:
    note(spec.to_toml())
    for q, dq in itertools.chain(random_states(spec, states, seed), singular_states(spec, seed + 1)):
        assert_all_agree(spec, impls, q, dq)


# Deriving an 8-link robot costs ~0.35 s, so the default run draws 15 robots, the slow run 300.
@settings(max_examples=15, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(spec=robot_specs(), seed=st.integers(0, 2**32 - 1))
def test_casadi_pinocchio_and_mujoco_agree_for_random_robot_files(spec: RobotSpec, seed: int) -> None:
    _check_random_robot(spec, seed, oracle_impls(spec), states=20)


@pytest.mark.slow
@settings(max_examples=300, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(spec=robot_specs(), seed=st.integers(0, 2**32 - 1))
def test_casadi_pinocchio_and_mujoco_agree_for_300_random_robot_files(spec: RobotSpec, seed: int) -> None:
    _check_random_robot(spec, seed, oracle_impls(spec), states=30)


@settings(max_examples=15, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(spec=robot_specs(), seed=st.integers(0, 2**32 - 1))
def test_pinocchio_coriolis_matrix_is_the_christoffel_matrix_of_random_robot_files(spec: RobotSpec, seed: int) -> None:
    note(spec.to_toml())
    pin, ours = PinocchioOracle(spec), CasadiTerms(spec)
    for q, dq in itertools.chain(random_states(spec, 10, seed), singular_states(spec, seed + 1)):
        assert_close("C (pinocchio vs casadi)", pin.C(q, dq), ours.C(q, dq), spec, q, dq)
        assert_close("Hdot (pinocchio C + Cᵀ vs casadi)", pin.Hdot(q, dq), ours.Hdot(q, dq), spec, q, dq)
        assert_close("Jdot (pinocchio vs casadi)", pin.Jdot(q, dq), ours.Jdot(q, dq), spec, q, dq)


def _generated_impls(spec: RobotSpec) -> dict[str, Terms]:
    impls = oracle_impls(spec)
    for backend in ("c", "numpy"):
        impls[f"generated-{backend}"] = generated_terms(load_model(spec, backend=backend))
    return impls


# Generating and compiling code costs ~0.3 s for one link and ~8 s for eight, so the default
# run draws a few small robots and the slow run the whole range.
@settings(max_examples=3, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(spec=robot_specs(max_links=3), seed=st.integers(0, 2**32 - 1))
def test_generated_code_agrees_with_the_oracles_for_small_random_robot_files(
    spec: RobotSpec, seed: int
) -> None:
    _check_random_robot(spec, seed, _generated_impls(spec), states=20)


@pytest.mark.slow
@settings(max_examples=20, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(spec=robot_specs(), seed=st.integers(0, 2**32 - 1))
def test_generated_code_agrees_with_the_oracles_for_random_robot_files_of_up_to_8_links(
    spec: RobotSpec, seed: int
) -> None:
    _check_random_robot(spec, seed, _generated_impls(spec), states=50)


# --- the MJCF ------------------------------------------------------------------------------------


def _step_without_warnings(spec: RobotSpec, seed: int, steps: int = 1000, **kw: bool) -> None:
    model = mjcf.build_model(spec, **kw)
    data = mujoco.MjData(model)
    q, dq = next(random_states(spec, 1, seed))
    # Start inside the joint limits: a start radians beyond a soft limit is no state of the
    # robot, and the limit's restoring force on a 1e-5 kg m² link rightly blows up.
    rng = np.random.default_rng(seed)
    for i, link in enumerate(spec.arm):
        if link.limits is not None:
            q[3 + i] = rng.uniform(*link.limits)
    mjcf.set_state(model, data, q, dq)
    for _ in range(steps):
        mujoco.mj_step(model, data)
    state = _state_text(spec, q, dq)
    assert mjcf.warning_counts(data) == {}, f"MuJoCo warned {mjcf.warning_counts(data)} from\n{state}"
    assert np.all(np.isfinite(data.qpos)) and np.all(np.isfinite(data.qvel)), state
    assert data.time == pytest.approx(steps * model.opt.timestep), state


@pytest.mark.parametrize("arm_collisions", [False, True])
@pytest.mark.parametrize("damping", [False, True])
def test_mjcf_of_the_paper_robot_steps_1000_steps_without_a_warning(
    paper: RobotSpec, damping: bool, arm_collisions: bool
) -> None:
    _step_without_warnings(paper, seed=1, damping=damping, arm_collisions=arm_collisions)


@settings(max_examples=30, deadline=None)
@given(spec=robot_specs(), seed=st.integers(0, 2**32 - 1), damping=st.booleans())
def test_mjcf_of_random_robot_files_steps_1000_steps_without_a_warning(spec: RobotSpec, seed: int, damping: bool) -> None:
    note(spec.to_toml())
    _step_without_warnings(spec, seed, damping=damping)


def test_a_link_com_a_tenth_of_a_micron_from_its_joint_is_not_rounded_away() -> None:
    # MuJoCo's compiler treats an inertial frame within ~1e-6 m of the body frame as the body
    # frame and ignores ipos; build_model undoes that (hypothesis found com = 1.19e-7 m).
    d = symbolic.load_robot("paper").to_dict()
    d["assumptions"] = {}
    d["arm"][1]["com"] = 1e-7
    spec = symbolic.robot_from_dict(d)
    impls = {"casadi": CasadiTerms(spec), "mujoco": MujocoOracle(spec).terms}
    for q, dq in random_states(spec, 20, seed=9):
        assert_all_agree(spec, impls, q, dq)
    raw = mujoco.MjModel.from_xml_string(mjcf.mjcf_xml(spec))
    assert raw.body_sameframe[3] == mujoco.mjtSameFrame.mjSAMEFRAME_BODY, "MuJoCo no longer rounds: drop the fix"


def test_mjcf_joints_are_the_project_q_in_order(paper: RobotSpec) -> None:
    model = mjcf.build_model(paper)
    names = tuple(mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_JOINT, j) for j in range(model.njnt))
    assert names == mjcf.joint_names(paper) == ("x", "y", "yaw", "q1", "q2", "q3", "q4")
    assert list(model.jnt_qposadr) == list(range(paper.n)) == list(model.jnt_dofadr)
    slide, hinge = mujoco.mjtJoint.mjJNT_SLIDE, mujoco.mjtJoint.mjJNT_HINGE
    assert list(model.jnt_type) == [slide, slide, hinge] + [hinge] * paper.nt
    expected_axes = [[1, 0, 0], [0, 1, 0]] + [[0, 0, 1]] * (1 + paper.nt)
    np.testing.assert_array_equal(model.jnt_axis, expected_axes)


def test_mjcf_sites_sit_at_the_segment_ends_and_the_tool(paper: RobotSpec) -> None:
    model = mjcf.build_model(paper)
    data = mujoco.MjData(model)
    q = np.array([0.7, -1.2, 0.4, 0.3, -1.1, 2.0, -0.6])
    mjcf.set_state(model, data, q, np.zeros(paper.n))
    # The chain in closed form: joint i+1 sits at joint i + length_i (cos φ_i, sin φ_i).
    c, s = math.cos(q[2]), math.sin(q[2])
    mx, my = paper.platform.mount
    point = np.array([q[0] + c * mx - s * my, q[1] + s * mx + c * my])
    phi = q[2]
    np.testing.assert_allclose(data.site("platform_center").xpos[:2], q[:2], rtol=0, atol=1e-15)
    for i, link in enumerate(paper.arm, start=1):
        phi += q[2 + i]
        point = point + link.length * np.array([math.cos(phi), math.sin(phi)])
        np.testing.assert_allclose(data.site(f"seg{i}_end").xpos, [*point, 0.0], rtol=0, atol=1e-14)
    np.testing.assert_allclose(data.site("tool").xpos, [*point, 0.0], rtol=0, atol=1e-14)
    assert mjcf.site_names(paper) == ("platform_center", "seg1_end", "seg2_end", "seg3_end", "seg4_end", "tool")


@settings(max_examples=10, deadline=None)
@given(spec=robot_specs())
def test_mjcf_carries_the_robot_file_masses_inertias_armature_damping_and_gravity(spec: RobotSpec) -> None:
    note(spec.to_toml())
    model = mjcf.build_model(spec)
    conservative = mjcf.build_model(spec, damping=False)
    # body 0 is the world; 1 the platform; 2.. the links, exactly the file's doubles.
    plat = spec.platform
    assert model.body_mass[1] == plat.mass and model.body_inertia[1][2] == plat.inertia
    np.testing.assert_array_equal(model.body_ipos[1], [0, 0, 0])
    for i, link in enumerate(spec.arm):
        b = 2 + i
        assert model.body_mass[b] == link.mass and model.body_inertia[b][2] == link.inertia
        np.testing.assert_array_equal(model.body_ipos[b], [link.com, 0, 0])
        assert model.dof_armature[3 + i] == link.armature
        assert model.dof_damping[3 + i] == link.damping
        assert conservative.dof_damping[3 + i] == 0.0
        assert bool(model.jnt_limited[3 + i]) == (link.limits is not None)
        if link.limits is not None:
            np.testing.assert_array_equal(model.jnt_range[3 + i], link.limits)
    np.testing.assert_array_equal(model.opt.gravity, spec.gravity)
    assert model.opt.integrator == mujoco.mjtIntegrator.mjINT_IMPLICITFAST


OBSTACLE = '<geom name="post" type="sphere" pos="0.5 0.03 0" size="0.03" contype="0" conaffinity="{bit}"/>'


def test_arm_collision_geoms_touch_an_obstacle_only_when_asked(paper: RobotSpec) -> None:
    # A post 1 cm into link 2 (the stretched arm lies along +x from the mount at 0.15 m:
    # link 2 spans 0.40-0.65 m). A sphere, not a thin wall: MuJoCo's box-capsule collider
    # reports no contact for a capsule that pierces a thin box with both ends outside it.
    obstacle = OBSTACLE.format(bit=mjcf.ARM_COLLISION_BIT)
    contacts = {}
    for arm_collisions in (False, True):
        model = mjcf.build_model(paper, extras=obstacle, arm_collisions=arm_collisions)
        data = mujoco.MjData(model)
        mjcf.set_state(model, data, np.zeros(paper.n), np.zeros(paper.n))
        contacts[arm_collisions] = {
            mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_GEOM, int(g))
            for c in data.contact[: data.ncon]
            for g in (c.geom1, c.geom2)
        }
    assert contacts[False] == set()
    assert contacts[True] == {"post", "link2"}


def test_extras_add_to_each_section_and_a_free_obstacle_keeps_its_own_qpos(paper: RobotSpec) -> None:
    extras = mjcf.MjcfExtras(
        worldbody=('<body name="box" pos="2 0 0.3"><freejoint name="box"/><geom type="box" size="0.1 0.1 0.1"/></body>',),
        actuator=('<motor name="tau1" joint="q1"/>',),
        sensor=('<framepos name="tool_pos" objtype="site" objname="tool"/>',),
    )
    model = mjcf.build_model(paper, extras=extras)
    data = mujoco.MjData(model)
    assert (model.nq, model.nv, model.nu, model.nsensor) == (paper.n + 7, paper.n + 6, 1, 1)
    box_before = data.qpos[paper.n :].copy()
    q, dq = next(random_states(paper, 1, seed=5))
    mjcf.set_state(model, data, q, dq)
    q_back, dq_back = mjcf.get_state(model, data)
    np.testing.assert_array_equal(q_back, q)
    np.testing.assert_array_equal(dq_back, dq)
    np.testing.assert_array_equal(data.qpos[paper.n :], box_before)
    np.testing.assert_allclose(data.sensordata, data.site("tool").xpos, rtol=0, atol=0)


def test_malformed_extras_and_bad_options_raise_scenario_errors_naming_them(paper: RobotSpec) -> None:
    with pytest.raises(ScenarioError, match=r"extras\.worldbody\[1\]"):
        mjcf.mjcf_xml(paper, extras=['<geom type="sphere" size="0.1"/>', "<geom"])
    with pytest.raises(ScenarioError, match=r"extras\.actuator\[0\]"):
        mjcf.mjcf_xml(paper, extras=mjcf.MjcfExtras(actuator=("<motor joint='q1'>",)))
    with pytest.raises(ScenarioError, match="timestep"):
        mjcf.mjcf_xml(paper, timestep=0.0)
    with pytest.raises(ScenarioError, match="sequence"):
        mjcf.mjcf_xml(paper, extras=[1, 2])  # type: ignore[list-item]


def test_states_of_the_wrong_length_raise_state_errors(paper: RobotSpec) -> None:
    model = mjcf.build_model(paper)
    data = mujoco.MjData(model)
    with pytest.raises(StateError, match="7"):
        mjcf.set_state(model, data, np.zeros(6))
    with pytest.raises(StateError, match="dq"):
        mjcf.set_state(model, data, np.zeros(7), np.zeros((7, 1)))
    with pytest.raises(StateError, match="finite"):
        mjcf.set_state(model, data, np.full(7, np.nan))
    for oracle in (PinocchioOracle(paper), MujocoOracle(paper)):
        with pytest.raises(StateError, match="q"):
            oracle.terms(np.zeros(8), np.zeros(7))
        with pytest.raises(StateError, match="dq"):
            oracle.terms(np.zeros(7), np.zeros(6))


def test_importing_numeric_loads_neither_mujoco_nor_pinocchio() -> None:
    code = "import sys, numeric, numeric.oracles; print(sorted({'mujoco', 'pinocchio'} & set(sys.modules)))"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout
    assert out.strip() == "[]"

