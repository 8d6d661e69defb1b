"""The generated velocity (Eq. 23) and fixed-arm (Eq. 24 on the arm) laws against the NumPy controllers.

The generated laws solve with LDLᵀ factors and never form N; the NumPy controllers use Cholesky,
LU and explicit N, Ṅ (numeric.projectors): the same equations in another order of float
operations, so they must agree to rounding, at random states, along whole closed-loop runs
(trajectories to 1e-9 relative) and in what they refuse (the NumPy law's own named errors).
"""

from __future__ import annotations

import numpy as np
import pytest

import sim.runner as runner
from numeric import load_model
from numeric.control_laws import Gains, Reference
from numeric.controller_codegen import GENERATED_WEIGHTS
from numeric.controllers import FixedArmController, VelocityController, controller_model
from numeric.law_codegen import GeneratedFixedArmLaw, GeneratedVelocityLaw, fixed_arm_weight, law_layout, law_library, law_source
from numeric.weights import MatrixWeight
from symbolic import load_robot
from symbolic.codegen import read_banner_hash
from symbolic.errors import ScenarioError, SingularityError, StateError, WeightError

# Two evaluations of the same law in another order of float operations agree to this, relative
# to the size of the quantity (DESIGN.md); closed-loop trajectories are held to it too.
REL = 1e-9
MODEL = load_model("paper")
N, NV, M = MODEL.n, MODEL.nv, MODEL.m
NT = N - NV
GAINS = Gains(kp=[[800.0, 50.0], [50.0, 600.0]], kd=[[100.0, 10.0], [10.0, 90.0]], kn=np.linspace(0.5, 3.0, N))


def rel_diff(a: np.ndarray, b: np.ndarray) -> float:
    return float(np.abs(a - b).max() / max(np.abs(b).max(), 1e-300))


def random_cases(n: int, count: int, seed: int):
    rng = np.random.default_rng(seed)
    for _ in range(count):
        q = np.concatenate([rng.uniform(-3, 3, 2), rng.uniform(-np.pi, np.pi, 1), rng.uniform(0.3, 1.4, n - 3) * rng.choice([-1, 1], n - 3)])
        dq = rng.normal(size=n)
        ref = Reference(rng.normal(size=2), rng.normal(size=2), rng.normal(size=2), rng.normal(size=n), rng.normal(size=n))
        yield q, dq, ref


def _k(weight: str) -> float | None:
    return 7.0 if weight == "scaled" else None


@pytest.mark.parametrize("weight", GENERATED_WEIGHTS)
def test_generated_velocity_law_matches_eq23_in_numpy(weight: str) -> None:
    gen = VelocityController(MODEL, weight, GAINS, k=_k(weight), backend="generated")
    ref_ctrl = VelocityController(MODEL, weight, GAINS, k=_k(weight), backend="numpy")
    assert gen.backend == "generated" and ref_ctrl.backend == "numpy"
    for q, _, ref in random_cases(N, 30, seed=21):
        assert rel_diff(gen.command(q, ref), ref_ctrl.command(q, ref)) <= REL, q.tolist()
        # φ̇ = None means zero, as in the NumPy law.
        bare = ref._replace(dphi=None, ddphi=None)
        assert rel_diff(gen.command(q, bare), ref_ctrl.command(q, bare)) <= REL


@pytest.mark.parametrize("weight", GENERATED_WEIGHTS)
def test_generated_fixed_arm_law_matches_eq24_on_the_arm_in_numpy(weight: str) -> None:
    gen = FixedArmController(MODEL, weight, GAINS, k=_k(weight), backend="generated")
    ref_ctrl = FixedArmController(MODEL, weight, GAINS, k=_k(weight), backend="numpy")
    for q, dq, ref in random_cases(N, 30, seed=22):
        a, b = gen.command(q, dq, ref), ref_ctrl.command(q, dq, ref)
        for name in ("tau", "ddq_c", "e", "x"):
            assert rel_diff(getattr(a, name), getattr(b, name)) <= REL, (name, q.tolist(), dq.tolist())
        assert not a.tau[:NV].any() and not a.platform_velocity.any()  # the platform is held
        # The law reads only the arm's rows of q̇, φ̇ and φ̈.
        moved = gen.command(q, np.concatenate([dq[:NV] + 5.0, dq[NV:]]), ref)
        assert np.array_equal(moved.tau, a.tau)


def test_the_scaled_and_selection_weights_give_the_fixed_arm_the_inertia_weights_law() -> None:
    assert {fixed_arm_weight(w) for w in ("inertia", "scaled", "selection")} == {"arm-inertia"}
    assert fixed_arm_weight("identity") == "identity"
    with pytest.raises(WeightError, match="no generated fixed-arm law"):
        fixed_arm_weight("matrix")


def test_a_heavier_controller_model_gets_its_own_generated_law() -> None:
    heavy = controller_model("paper", mass_scale=1.2)
    gen = FixedArmController(heavy, "inertia", GAINS, backend="generated")
    ref_ctrl = FixedArmController(heavy, "inertia", GAINS, backend="numpy")
    true = FixedArmController(MODEL, "inertia", GAINS, backend="generated")
    q, dq, ref = next(random_cases(N, 1, seed=23))
    assert rel_diff(gen.command(q, dq, ref).tau, ref_ctrl.command(q, dq, ref).tau) <= REL
    assert rel_diff(gen.command(q, dq, ref).tau, true.command(q, dq, ref).tau) > 1e-3


def _runs(monkeypatch: pytest.MonkeyPatch, scenario: str, controller: str, **options: object):
    """The same run with the NumPy law and with the generated one (the runner's backend option)."""
    base = runner._controller_options

    def with_backend(sc, name, run):  # type: ignore[no-untyped-def]
        opts = base(sc, name, run)
        opts["backend"] = backend
        return opts

    monkeypatch.setattr(runner, "_controller_options", with_backend)
    out = []
    for backend in ("numpy", "generated"):
        out.append(runner.run_scenario(scenario, controller, **options))
    return out


@pytest.mark.parametrize(("scenario", "controller", "duration"), [
    ("small-circle", "fixed", 2.0),          # Section 5's fixed arm, scaled weight (W_t = H_t)
    ("segment-force", "fixed", 2.0),         # the force on segment 2 (starts at 1 s), inertia weight
    ("platform-force", "velocity", 2.0),     # Eq. 23 with the arm's velocity servos, inertia weight
    ("slow-circle", "velocity", 1.0),        # the identity weight
])
def test_whole_runs_with_the_generated_law_follow_the_numpy_laws_trajectory(monkeypatch, scenario, controller, duration):
    numpy_run, generated_run = _runs(monkeypatch, scenario, controller, duration_s=duration)
    assert numpy_run.stop_reason == generated_run.stop_reason and numpy_run.t.shape == generated_run.t.shape
    for name in ("q", "dq", "x", "e", "force", "platform_command", "actuation", "v"):
        a, b = getattr(generated_run, name), getattr(numpy_run, name)
        if np.abs(b).max() > 0:
            assert rel_diff(a, b) <= REL, name
        else:
            assert not np.abs(a).max(), name
    assert generated_run.metrics.aiae_m == pytest.approx(numpy_run.metrics.aiae_m, rel=REL)


def test_a_singular_task_stops_with_the_numpy_laws_own_error() -> None:
    # The fixed arm stretched straight: J_t loses rank, κ = ∞. The whole robot keeps rank through
    # its platform: the velocity law meets a limit just above κ's least value, 1, instead.
    q = np.zeros(N)
    q[NV] = 0.3
    dq = np.zeros(N)
    ref = Reference(MODEL.x(q), np.zeros(M), np.zeros(M))
    for cls, limit in ((FixedArmController, 1e4), (VelocityController, 1.0 + 1e-9)):
        errors = []
        for backend in ("numpy", "generated"):
            ctrl = cls(MODEL, "inertia", GAINS, backend=backend, max_condition=limit)
            with pytest.raises(SingularityError) as info:
                ctrl.command(q, dq, ref) if cls is FixedArmController else ctrl.command(q, ref)  # type: ignore[call-arg]
            errors.append(str(info.value))
        assert errors[0] == errors[1] and "condition number" in errors[0]


@pytest.mark.parametrize("bad", ["nan q", "complex r", "int dr", "short ddr", "inf ddphi", "list q", "tuple ref"])
def test_bad_inputs_get_the_numpy_laws_named_errors(bad: str) -> None:
    q, dq, ref = next(random_cases(N, 1, seed=24))
    if bad == "nan q":
        q = q.copy()
        q[4] = np.nan
    elif bad == "complex r":
        ref = ref._replace(r=ref.r.astype(complex))
    elif bad == "int dr":
        ref = ref._replace(dr=np.array([1, 2]))
    elif bad == "short ddr":
        ref = ref._replace(ddr=np.zeros(1))
    elif bad == "inf ddphi":
        ref = ref._replace(ddphi=np.full(N, np.inf))
    elif bad == "list q":
        q = q.tolist()
    else:
        ref = tuple(ref)  # type: ignore[assignment]
    for cls in (FixedArmController, VelocityController):
        outcomes = []
        for backend in ("numpy", "generated"):
            ctrl = cls(MODEL, "inertia", GAINS, backend=backend)
            try:
                cmd = ctrl.command(q, dq, ref) if cls is FixedArmController else ctrl.command(q, ref)
                outcomes.append(("value", np.asarray(cmd.tau if cls is FixedArmController else cmd)))
            except StateError as exc:
                outcomes.append(("error", str(exc)))
        (kind_a, a), (kind_b, b) = outcomes
        assert kind_a == kind_b, (cls.__name__, bad, outcomes)
        if kind_a == "error":
            assert a == b
        else:  # an int dr is a value for both (NumPy's check converts integer arrays)
            assert rel_diff(b, a) <= REL


def test_backend_generated_is_refused_where_no_generated_law_exists_and_auto_falls_back() -> None:
    matrix = MatrixWeight(W=np.diag(np.linspace(1.0, 2.0, N)))
    for cls in (FixedArmController, VelocityController):
        with pytest.raises(ScenarioError, match="no damped inverse"):
            cls(MODEL, "inertia", GAINS, damping=0.01, backend="generated")
        with pytest.raises(ScenarioError, match="weight has no generated law"):
            cls(MODEL, matrix, GAINS, backend="generated")
        assert cls(MODEL, matrix, GAINS, backend="auto").backend == "numpy"
        assert cls(MODEL, "inertia", GAINS, backend="auto").backend == "generated"
        assert cls(MODEL, "inertia", GAINS).backend == "numpy"  # the default: the NumPy law
        with pytest.raises(ScenarioError, match="backend is 'c'"):
            cls(MODEL, "inertia", GAINS, backend="c")


def test_generated_sources_carry_the_robot_hash_are_cached_and_laid_out_per_law() -> None:
    spec = load_robot("paper")
    velocity = law_source(spec, "velocity", "scaled")
    fixed = law_source(spec, "fixed", "arm-inertia")
    assert velocity[1] != fixed[1] and law_source(spec, "velocity", "scaled") == velocity  # cached: the same entry
    for text, _ in (velocity, fixed):
        assert read_banner_hash(text) == spec.content_hash and "Do not edit" in text
    lib = law_library(spec, "fixed", "arm-inertia")
    lib.cc_layout.restype = __import__("ctypes").POINTER(__import__("ctypes").c_longlong)
    expected = law_layout(spec, "fixed")
    assert [int(lib.cc_layout()[i]) for i in range(len(expected))] == expected
    with pytest.raises(WeightError):
        law_source(spec, "fixed", "scaled")  # the fixed arm's weights are W_t = I or H_t
    with pytest.raises(ValueError, match="unknown law"):
        law_source(spec, "torque", "scaled")


def test_the_laws_report_non_finite_inputs_by_name_and_kappa_above_the_limit() -> None:
    q, dq, ref = next(random_cases(N, 1, seed=25))
    law = GeneratedFixedArmLaw(MODEL.spec, "inertia", GAINS)
    bad = dq.copy()
    bad[NV + 1] = np.nan
    with pytest.raises(StateError, match=r"dq\[4\] is nan"):
        law.evaluate(q, bad, ref)
    vel = GeneratedVelocityLaw(MODEL.spec, "identity", GAINS, max_condition=1.0 + 1e-9)
    with pytest.raises(SingularityError, match="above the limit"):
        vel.evaluate(q, ref)


def test_a_spatial_tool_point_task_keeps_the_numpy_law_the_generated_ones_are_planar() -> None:
    from types import SimpleNamespace

    from numeric.controller_base import _use_generated
    from numeric.weights import weight_by_name

    spatial = SimpleNamespace(m=3)  # a robot file's tool point in space (the combined law has m = 2 and 3)
    inertia = weight_by_name("inertia")
    assert _use_generated(spatial, inertia, "auto", None)  # type: ignore[arg-type]
    assert not _use_generated(spatial, inertia, "auto", None, task_sizes=(2,))  # type: ignore[arg-type]
    with pytest.raises(ScenarioError, match=r"m = 2\); this robot's task has m = 3"):
        _use_generated(spatial, inertia, "generated", None, task_sizes=(2,))  # type: ignore[arg-type]
