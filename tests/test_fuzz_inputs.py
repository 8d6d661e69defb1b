"""Bad input gets a named error, before any long work: fuzzing robot files and the numeric API.

Two halves, each a corpus of the cases issue 7 found (explicit, with the error they must give)
and a hypothesis search around them that lets only the toolkit's own errors
(:class:`symbolic.errors.CombinedControlError`) escape:

* robot files: TOML text with drawn numbers, raw bytes, deep nesting, oversized files;
* the numeric API: states, references, gains, weights and projector options drawn with random
  dtypes (float, int, bool, complex, object, string), shapes and values (NaN, ±inf, 1e300), fed
  to the model, the four controllers (NumPy and generated law), the projectors and the weights.

Besides "no foreign exception", one rule is checked everywhere: an input that is not real
(complex — even with a zero imaginary part —, boolean, string, object) is never accepted, so
nothing is silently converted. Example counts are modest so the file runs in the default suite
in well under half a minute.
"""

from __future__ import annotations

import functools
import math
import warnings
from typing import Any, Callable

import casadi as ca
import hypothesis.strategies as st
import numpy as np
import pytest
from hypothesis import HealthCheck, example, given, settings

from numeric import load_model
from numeric.control_laws import Gains, Reference
from numeric.controller_codegen import GeneratedCombinedLaw
from numeric.controllers import (
    CombinedController,
    FixedArmController,
    TorqueController,
    VelocityController,
    controller_model,
    make_controller,
)
from numeric.projectors import MAX_DAMPING, generalized_inverse, null_space_projector, project, projection
from numeric.weights import MatrixWeight, ScaledWeight, weight_by_name
from symbolic import RobotFileError, load_robot, robot_from_dict
from symbolic.errors import CombinedControlError, GainError, ScenarioError, SingularityError, StateError, WeightError
from symbolic.model import derive
from symbolic.robot import MAX_FILE_BYTES

PAPER = load_robot("paper")
PAPER_TEXT = PAPER.to_toml()
N, NV, M = PAPER.n, PAPER.nv, PAPER.m
Q = np.array([0.1, -0.2, 0.3, 0.4, 0.9, 0.7, 0.5])
DQ = np.array([0.05, -0.02, 0.04, 0.2, -0.3, 0.1, 0.25])
REF = Reference(np.array([0.6, 0.3]), np.array([0.1, 0.0]), np.zeros(2))
FUZZ = settings(max_examples=100, deadline=None, suppress_health_check=[HealthCheck.too_slow])


def allowed_or_named(call: Callable[[], Any]) -> BaseException | None:
    """Run ``call``; return the toolkit error it raised (None if it returned). Anything else fails.

    A complex value reaching a float buffer is an error too (NumPy's ComplexWarning means an
    imaginary part was dropped).
    """
    with warnings.catch_warnings():
        warnings.simplefilter("error", np.exceptions.ComplexWarning)
        warnings.simplefilter("ignore", RuntimeWarning)  # overflow in a huge but finite state
        try:
            call()
        except CombinedControlError as exc:
            return exc
    return None


def not_real(value: Any) -> bool:
    """Whether ``value`` holds anything but real numbers (what must never be accepted)."""
    if isinstance(value, (str, bytes, bool, complex, np.bool_)):
        return True
    if isinstance(value, (int, float, np.integer, np.floating)):  # even an int beyond int64
        return False
    if isinstance(value, Reference):
        return any(part is not None and not_real(part) for part in value)
    try:
        kind = np.asarray(value).dtype.kind
    except (TypeError, ValueError):
        return True
    return kind not in "fiu"


# --- robot files --------------------------------------------------------------------------

ROBOT_FILE_CORPUS = [
    # (what, text, words the RobotFileError must contain)
    ("nested arrays", 'name = "x"\nmass = ' + "[" * 20000 + "]" * 20000, "nested too deeply"),
    ("nested inline tables", 'name = "x"\nmass = ' + "{a = " * 5000 + "1" + "}" * 5000, "nested too deeply"),
    ("length 1e300", PAPER_TEXT.replace("length = 0.25", "length = 1e300", 1), "'length' must be a finite number in"),
    ("mass 1e300", PAPER_TEXT.replace("mass = 0.9", "mass = 1e300", 1), "'mass' must be a finite number in"),
    ("inertia 1e300", PAPER_TEXT.replace("inertia = 7.2", "inertia = 1e300", 1), "'inertia' must be a finite number in"),
    ("com 1e300", PAPER_TEXT.replace("com = 0.125", "com = 1e300", 1), "'com' must be a finite number in"),
    ("gravity 1e300", PAPER_TEXT.replace("-9.81", "-1e300", 1), "'gravity' must be a list of 3 finite numbers"),
    ("mass 1e-300", PAPER_TEXT.replace("mass = 0.05", "mass = 1e-300", 1), "'mass' must be a finite number in"),
    ("int beyond float", PAPER_TEXT.replace("mass = 0.9", "mass = " + "9" * 400, 1), "'mass' must be a finite number in"),
    ("name with a newline", PAPER_TEXT.replace('name = "paper"', 'name = "a\\n*/ system(\\"id\\"); /*"'), "'name'"),
    (
        "stale assumptions",
        PAPER_TEXT.replace('"arm.1.mass"', '"arm.9.mass"').replace('"arm.2.com"', '"arm.7.com"'),
        "keys 'arm.9.mass', 'arm.7.com' name no field",
    ),
]


@pytest.mark.parametrize("what, text, words", ROBOT_FILE_CORPUS, ids=[c[0] for c in ROBOT_FILE_CORPUS])
def test_the_issues_robot_files_are_named_robot_file_errors(tmp_path, what, text, words):
    path = tmp_path / "robot.toml"
    path.write_text(text)
    with pytest.raises(RobotFileError) as info:
        load_robot(path)
    assert words in str(info.value), str(info.value)


def test_a_50_mb_robot_file_is_refused_in_well_under_a_second(tmp_path):
    import time

    path = tmp_path / "big.toml"
    with path.open("wb") as f:
        f.write(b'name = "')
        f.write(b"a" * (50 << 20))
        f.write(b'"\n')
    start = time.perf_counter()
    with pytest.raises(RobotFileError, match=f"larger than {MAX_FILE_BYTES} bytes"):
        load_robot(path)
    assert time.perf_counter() - start < 1.0  # it was 54-80 s of parsing


def _casadi_terms(spec: Any) -> Callable[[np.ndarray, np.ndarray], tuple[np.ndarray, ...]]:
    sm = derive(spec, "casadi")
    f = ca.Function("terms", [sm.q, sm.dq], [sm.H, sm.C, sm.g])
    return lambda q, dq: tuple(np.array(v) for v in f(q, dq))


@pytest.mark.parametrize("corner", ["largest", "smallest"])
def test_a_robot_at_a_corner_of_every_range_has_finite_well_scaled_h_c_and_g(corner):
    # The ranges' promise: whatever a valid file says, H, C and g stay far from float overflow.
    if corner == "largest":
        link = {"length": 100.0, "mass": 1e6, "com": 100.0, "inertia": 1e8, "armature": 1e3}
        d = {"name": corner, "gravity": [0.0, 600.0, -800.0], "arm": [link] * 3,
             "platform": {"mass": 1e6, "inertia": 1e8, "mount": [100.0, 100.0]}}
    else:
        link = {"length": 1e-3, "mass": 1e-3, "com": 0.0, "inertia": 1e-9}
        d = {"name": corner, "gravity": [0.0, 0.0, 0.0], "arm": [link] * 2,
             "platform": {"mass": 1e-3, "inertia": 1e-9, "mount": [0.0, 0.0]}}
    spec = robot_from_dict(d)
    terms = _casadi_terms(spec)
    rng = np.random.default_rng(7)
    for _ in range(20):
        q, dq = rng.uniform(-math.pi, math.pi, spec.n), rng.uniform(-1.0, 1.0, spec.n)
        H, C, g = terms(q, dq)
        for name, value in (("H", H), ("C", C), ("g", g)):
            assert np.isfinite(value).all() and np.abs(value).max() < 1e14, (name, q, value)
        assert np.linalg.eigvalsh(H).min() > 0, (q, H)


toml_numbers = st.one_of(
    st.floats(allow_nan=False),  # TOML has nan and inf too: drawn below as text
    st.sampled_from(["nan", "inf", "-inf", "1e300", "-1e300", "5e-324", "0", "-0.0", "9" * 40, "1e-300"]),
    st.integers(-(10**30), 10**30),
)
NUMBER_LINES = ["length = 0.25", "mass = 0.9", "com = 0.125", "inertia = 7.2", "mass = 150.0", "radius = 0.31",
                "inertia = 0.0015625", "max_speed = 1.5", "max_yaw_accel = 5.0"]


@st.composite
def robot_texts_with_drawn_numbers(draw: st.DrawFn) -> str:
    text = PAPER_TEXT
    for line in draw(st.lists(st.sampled_from(NUMBER_LINES), min_size=1, max_size=4)):
        key = line.split(" = ")[0]
        value = draw(toml_numbers)
        text = text.replace(line, f"{key} = {value if isinstance(value, str) else repr(value)}", 1)
    if draw(st.booleans()):
        text = text.replace("gravity = [0.0, 0.0, -9.81]", f"gravity = [0.0, {draw(toml_numbers)}, -9.81]")
    return text


def _in_documented_ranges(spec: Any) -> bool:
    p = spec.platform
    ok = 1e-3 <= p.mass <= 1e6 and 1e-9 <= p.inertia <= 1e8 and all(abs(x) <= 100 for x in p.mount)
    ok &= math.hypot(*spec.gravity) <= 1e3
    for k in spec.arm:
        ok &= 1e-3 <= k.length <= 100 and 1e-3 <= k.mass <= 1e6 and abs(k.com) <= 100 and 1e-9 <= k.inertia <= 1e8
    return bool(ok)


@FUZZ
@given(robot_texts_with_drawn_numbers())
@example(PAPER_TEXT.replace("length = 0.25", "length = 1e300", 1))
@example(PAPER_TEXT.replace("com = 0.125", "com = -1e300", 1))
def test_drawn_numbers_in_a_robot_file_load_in_range_or_raise_a_robot_file_error(tmp_path_factory, text):
    path = tmp_path_factory.mktemp("fuzz") / "robot.toml"
    path.write_text(text)
    try:
        spec = load_robot(path)
    except RobotFileError:
        return
    assert _in_documented_ranges(spec), spec


@FUZZ
@given(st.recursive(st.sampled_from(["1", '"s"', "true", "1e300"]),
                    lambda inner: st.one_of(inner.map(lambda t: f"[{t}]"), inner.map(lambda t: f"{{a = {t}}}")),
                    max_leaves=40).map(lambda t: f"[{t}]"),
       st.sampled_from(["mass", "name", "gravity", "bogus"]))
@example("[" * 3000 + "1" + "]" * 3000, "mass")
def test_nested_values_in_a_robot_file_raise_only_robot_file_errors(tmp_path_factory, value, key):
    path = tmp_path_factory.mktemp("fuzz") / "robot.toml"
    path.write_text(PAPER_TEXT.replace("mass = 150.0", f"{key} = {value}", 1))
    with pytest.raises(RobotFileError):
        load_robot(path)


# --- the numeric API ------------------------------------------------------------------------

@functools.cache
def model() -> Any:
    return load_model("paper")


@functools.cache
def controllers() -> dict[str, Any]:
    m = model()
    out: dict[str, Any] = {
        "torque/numpy": TorqueController(m, backend="numpy"),
        "combined/numpy": CombinedController(m, backend="numpy"),
        "velocity": VelocityController(m),
        "fixed": FixedArmController(m),
    }
    try:
        out["torque/generated"] = TorqueController(m, backend="generated")
        out["combined/generated"] = CombinedController(m, backend="generated")
    except CombinedControlError:  # no C compiler: the NumPy controllers still run
        pass
    return out


def command(name: str, q: Any, dq: Any, ref: Any) -> Any:
    c = controllers()[name]
    if name.startswith("combined"):
        return c.command(q, dq, dq, ref)
    if name == "velocity":
        return c.command(q, ref)
    return c.command(q, dq, ref)


# The issue's cases: each must be refused, by name, by every controller.
BAD_STATES = {
    "complex q, zero imaginary part": Q.astype(complex),
    "object q": Q.astype(object),
    "string q": Q.astype(str),
    "boolean q": np.ones(N, dtype=bool),
    "q as a string": "0.1 0.2",
    "q of the wrong length": Q[:-1],
    "q as a row": Q[None, :],
}
BAD_REFERENCES = {
    "complex r, zero imaginary part": REF._replace(r=REF.r + 0j),
    "complex r": REF._replace(r=REF.r + 1j),
    "r = ['1', '2']": REF._replace(r=["1", "2"]),
    "r as a string array": REF._replace(r=np.array(["1", "2"])),
    "object r": REF._replace(r=REF.r.astype(object)),
    "boolean ṙ": REF._replace(dr=np.array([True, False])),
    "NaN r": REF._replace(r=np.array([np.nan, 0.3])),
    "inf r̈": REF._replace(ddr=np.array([0.0, np.inf])),
    "complex φ̇": REF._replace(dphi=np.zeros(N, dtype=complex)),
    "string φ̈": REF._replace(ddphi=np.array(["0"] * N)),
    "NaN φ̇": REF._replace(dphi=np.full(N, np.nan)),
    "a tuple, not a Reference": tuple(REF),
}


@pytest.mark.parametrize("controller", ["torque/numpy", "combined/numpy", "velocity", "fixed", "torque/generated", "combined/generated"])
@pytest.mark.parametrize("what", sorted(BAD_STATES) + sorted(BAD_REFERENCES))
def test_the_issues_bad_states_and_references_are_state_errors_for_every_controller(controller, what):
    if controller not in controllers():
        pytest.skip("no C compiler for the generated law")
    q, ref = BAD_STATES.get(what, Q), BAD_REFERENCES.get(what, REF)
    with warnings.catch_warnings():
        warnings.simplefilter("error", np.exceptions.ComplexWarning)
        with pytest.raises(StateError):
            command(controller, q, DQ, ref)


@pytest.mark.parametrize("limit", [0, -1, 1, 0.5, float("nan"), "1e4", None, True, 1j])
def test_a_max_condition_that_is_not_a_number_above_one_is_a_gain_error(limit):
    m = model()
    with pytest.raises(GainError, match="max_condition must be a number > 1"):
        project(m, "inertia", Q, DQ, max_condition=limit)
    for cls in (TorqueController, CombinedController, VelocityController, FixedArmController):
        with pytest.raises(GainError, match="max_condition"):
            cls(m, max_condition=limit)
    with pytest.raises(GainError, match="max_condition"):
        GeneratedCombinedLaw(PAPER, "inertia", Gains(), 1e-3, max_condition=limit)


def test_max_condition_inf_means_no_limit_and_a_finite_limit_is_applied():
    m = model()
    assert project(m, "inertia", Q, DQ, max_condition=math.inf).condition_number > 1
    with pytest.raises(SingularityError):
        project(m, "inertia", Q, DQ, max_condition=1.0000001)


@pytest.mark.parametrize("damping", [-1.0, float("nan"), float("inf"), 1e300, 10**400, "0.1", True, 0.1j])
def test_a_bad_damping_is_refused_when_the_controller_is_built(damping):
    with pytest.raises(GainError, match="damping"):
        TorqueController(model(), damping=damping)


@pytest.mark.parametrize(
    "controller, option, value, error",
    [
        ("combined", "period", 10**400, GainError),
        ("combined", "period", True, GainError),
        ("velocity", "period", float("nan"), GainError),
        ("velocity", "bandwidth_hz", None, GainError),
        ("velocity", "bandwidth_hz", "20", GainError),
        ("velocity", "bandwidth_hz", 1j, GainError),
        ("velocity", "bandwidth_hz", -1.0, GainError),
        ("velocity", "bandwidth_hz", 10**400, GainError),
        ("combined", "resync", "x", ScenarioError),
        ("combined", "resync", 1j, ScenarioError),
        ("combined", "resync", [1.0], ScenarioError),
        ("combined", "resync", -1, ScenarioError),
        ("combined", "coriolis_velocity", ["measured"], ScenarioError),
        ("torque", "backend", None, ScenarioError),
        ("torque", "weight", 3, WeightError),
        ("torque", "gains", {"kp": 1.0}, GainError),
        ("torque", "period", 1e-3, ScenarioError),  # an option torque control does not take
    ],
)
def test_controller_options_out_of_range_are_named_errors_when_the_controller_is_built(controller, option, value, error):
    with pytest.raises(error):
        make_controller(controller, model(), **{option: value})


@pytest.mark.parametrize("name", [["torque"], None, 3, "Torque"])
def test_an_unknown_controller_name_is_a_scenario_error(name):
    with pytest.raises(ScenarioError, match="unknown controller"):
        make_controller(name, model())


@pytest.mark.parametrize("scale", [True, "1.2", None, 1j, float("nan"), 0.0, np.array([1.0, 2.0]), 10**400])
def test_a_mass_scale_that_is_not_a_positive_number_is_a_robot_file_error(scale):
    with pytest.raises(RobotFileError, match="mass scale factor"):
        controller_model("paper", mass_scale=scale)


@pytest.mark.parametrize(
    "gain",
    [1 + 0j, np.array([1.0, 2.0]) + 0j, np.array(1e3 + 1j), "3", ["1", "2"], True, [True, False],
     np.bool_(True), object(), [[1.0, 2.0], [3.0]], np.zeros((0, 0)), 10**400, [float("nan")]],
    # Stable ids (an object's repr holds its address, which differs between xdist workers).
    ids=lambda v: "object" if type(v) is object else repr(v)[:60],
)
def test_gains_that_are_not_real_finite_numbers_are_gain_errors(gain):
    with warnings.catch_warnings():
        warnings.simplefilter("error", np.exceptions.ComplexWarning)
        with pytest.raises(GainError):
            Gains(kp=gain)


@pytest.mark.parametrize(
    "W", [np.eye(N) + 0j, np.eye(2, dtype=bool), [["1", "0"], ["0", "1"]], np.eye(N).astype(object)], ids=repr
)
def test_matrix_weights_that_are_not_real_are_weight_errors(W):
    with warnings.catch_warnings():
        warnings.simplefilter("error", np.exceptions.ComplexWarning)
        with pytest.raises(WeightError):
            MatrixWeight(W)
        with pytest.raises(WeightError):
            MatrixWeight(W_inv=W)


@pytest.mark.parametrize("weight", ["identity", "inertia", "selection", "scaled"])
@pytest.mark.parametrize(
    "H", [np.eye(N) + 0j, np.eye(N).astype(str), np.eye(N).tolist(), np.eye(N, dtype=bool), np.full((N, N), np.nan)],
    ids=["complex", "string", "list", "bool", "nan"],
)
def test_weights_and_projection_refuse_an_inertia_matrix_that_is_not_real(weight, H):
    w = weight_by_name(weight)
    J = model().J(Q)
    with warnings.catch_warnings():
        warnings.simplefilter("error", np.exceptions.ComplexWarning)
        ignored = weight == "identity" and isinstance(H, np.ndarray) and H.dtype == float  # W = I: H unused
        if ignored:
            return
        with pytest.raises(WeightError):
            w.solve(H, np.eye(N))
        with pytest.raises(WeightError):
            projection(w, H, J)


def test_a_complex_jacobian_or_rhs_is_refused_not_cut_to_its_real_part():
    m = model()
    H, J = m.H(Q), m.J(Q)
    with warnings.catch_warnings():
        warnings.simplefilter("error", np.exceptions.ComplexWarning)
        for bad in (J + 0j, J.astype(object), J.astype(str), J.tolist()):
            with pytest.raises(StateError):
                projection(weight_by_name("inertia"), H, bad)  # type: ignore[arg-type]
            with pytest.raises(StateError):
                null_space_projector(bad, J.T)  # type: ignore[arg-type]
        with pytest.raises(StateError):
            projection(weight_by_name("inertia"), H, J, Jdot=J + 0j, Hdot=H)
        with pytest.raises(WeightError):
            generalized_inverse(J, np.eye(N) + 0j)
        with pytest.raises(WeightError):
            generalized_inverse(J, np.eye(N).tolist())  # type: ignore[arg-type]
        with pytest.raises(WeightError):
            weight_by_name("inertia").solve(H, J.T + 0j)
        with pytest.raises(WeightError):
            ScaledWeight(10**400)


# Drawn arrays: every dtype a caller might hand over, shapes near the right one, values from
# ordinary to hostile.
DTYPES = [np.float64, np.float32, np.int64, np.bool_, np.complex128, object, "U4", np.longdouble]
VALUES = st.one_of(
    st.floats(-3, 3),
    st.sampled_from([0.0, np.nan, np.inf, -np.inf, 1e300, -1e308, 5e-324]),
)


@st.composite
def arrays(draw: st.DrawFn, size: int) -> Any:
    kind = draw(st.sampled_from(["array", "array", "array", "list", "scalar", "string", "none"]))
    if kind == "string":
        return draw(st.sampled_from(["", "1", "0.1 0.2", "nan"]))
    if kind == "none":
        return None
    if kind == "scalar":
        return draw(st.one_of(VALUES, st.complex_numbers(max_magnitude=3), st.booleans()))
    shape = draw(st.sampled_from([(size,), (size,), (size,), (size - 1,), (size + 1,), (1, size), (), (size, size), (0,)]))
    values = np.array(draw(st.lists(VALUES, min_size=int(np.prod(shape)), max_size=int(np.prod(shape)))), dtype=float)
    dtype = draw(st.sampled_from(DTYPES))
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        arr = values.reshape(shape).astype(dtype)
    if dtype is np.complex128 and draw(st.booleans()):
        arr = arr + 1j
    return arr.tolist() if kind == "list" else arr


@FUZZ
@given(st.sampled_from(["torque/numpy", "combined/numpy", "velocity", "fixed", "torque/generated", "combined/generated"]),
       st.sampled_from(["q", "dq", "r", "dr", "ddr", "dphi", "ddphi"]), st.data())
def test_drawn_states_and_references_reach_every_controller_as_values_or_named_errors(controller, part, data):
    # The issue's own cases are the parametrized corpus above; this searches around them.
    if controller not in controllers():
        return
    value = data.draw(arrays(N if part in ("q", "dq", "dphi", "ddphi") else M))
    q, dq, ref = Q, DQ, REF
    if part == "q":
        q = value
    elif part == "dq":
        dq = value
    else:
        ref = REF._replace(**{part: value})
    error = allowed_or_named(lambda: command(controller, q, dq, ref))
    unused = controller == "velocity" and part == "dq"  # Eq. 23's command reads no velocity
    if not_real(value) and not unused and not (value is None and part in ("dphi", "ddphi")):
        assert isinstance(error, StateError), (controller, part, value, error)


@FUZZ
@given(st.sampled_from(["H", "C", "g", "x", "J", "Jdot", "Hdot", "terms"]), st.data())
def test_drawn_states_into_the_model_give_values_or_state_errors(function, data):
    m = model()
    q, dq = data.draw(arrays(N)), data.draw(arrays(N))
    f = getattr(m, function)
    two = function in ("C", "Jdot", "Hdot", "terms")
    error = allowed_or_named(lambda: f(q, dq) if two else f(q))
    if not_real(q) or (two and not_real(dq)):
        assert isinstance(error, StateError), (function, q, dq, error)


OPTION_VALUES = st.one_of(
    st.none(), st.booleans(), st.integers(-5, 10**20), st.floats(), st.complex_numbers(max_magnitude=10),
    st.sampled_from(["1e4", "", [1e4], np.float32(1e4), np.int64(3), np.array(1e4), 10**400]),
)


@FUZZ
@given(st.sampled_from(["identity", "inertia", "selection", "scaled"]), OPTION_VALUES, OPTION_VALUES)
@example("inertia", None, 0)
@example("inertia", None, -1)
@example("inertia", None, float("nan"))
def test_drawn_projector_options_give_a_projection_or_a_named_error(weight, damping, max_condition):
    m = model()
    error = allowed_or_named(lambda: project(m, weight, Q, DQ, damping=damping, max_condition=max_condition))
    if not (valid_limit(max_condition) and valid_damping(damping)):
        assert isinstance(error, GainError), (damping, max_condition, error)


def _real_number(x: Any) -> bool:
    return isinstance(x, (int, float, np.integer, np.floating)) and not isinstance(x, bool)


def valid_limit(x: Any) -> bool:
    """What the projectors' policy documents: a real number > 1, inf meaning no limit."""
    return _real_number(x) and x > 1  # NaN is not


def valid_damping(x: Any) -> bool:
    """None, or a real number in [0, MAX_DAMPING]."""
    if x is None:
        return True
    if not _real_number(x):
        return False
    try:
        lam = float(x)
    except OverflowError:  # an int beyond float range
        return False
    return 0 <= lam <= MAX_DAMPING  # NaN is neither


@FUZZ
@given(st.sampled_from(["identity", "inertia", "selection", "scaled"]), st.data())
def test_drawn_matrices_into_the_weights_and_projectors_give_values_or_named_errors(weight, data):
    m = model()
    w = weight_by_name(weight)
    H, J = m.H(Q), m.J(Q)
    which = data.draw(st.sampled_from(["H", "J", "Jdot", "Hdot", "W_inv", "X"]))
    size = data.draw(st.sampled_from([N, N, M, N + 1]))
    value = data.draw(arrays(size))
    if isinstance(value, np.ndarray) and value.ndim == 1 and data.draw(st.booleans()):
        value = np.resize(value, (M, size) if which in ("J", "Jdot") else (size, size)).astype(value.dtype)
    calls = {
        "H": lambda: projection(w, value, J),
        "J": lambda: projection(w, H, value),
        "Jdot": lambda: projection(w, H, J, value, m.Hdot(Q, DQ)),
        "Hdot": lambda: projection(w, H, J, m.Jdot(Q, DQ), value),
        "W_inv": lambda: generalized_inverse(J, value),
        "X": lambda: w.solve(H, value),
    }
    error = allowed_or_named(calls[which])
    unused = (which == "Hdot" and w.constant) or (value is None and which in ("Jdot", "Hdot"))  # Ḣ ignored; no Ṅ
    if not_real(value) and not unused:
        assert error is not None, (which, value)


@FUZZ
@given(OPTION_VALUES | st.lists(VALUES, max_size=3) | st.lists(st.lists(VALUES, max_size=3), max_size=3),
       st.sampled_from(["kp", "kd", "kn"]))
@example(1 + 0j, "kp")
@example(["1", "2"], "kd")
def test_drawn_gains_build_gains_or_raise_gain_errors(value, which):
    error = allowed_or_named(lambda: Gains(**{which: value}))
    if not_real(value) or value is None:
        assert isinstance(error, GainError), (value, error)


@FUZZ
@given(st.sampled_from(["torque", "combined", "velocity", "fixed"]),
       st.dictionaries(st.sampled_from(["weight", "gains", "k", "damping", "max_condition", "period", "bandwidth_hz",
                                        "coriolis_velocity", "resync", "backend", "loops", "bogus"]),
                       OPTION_VALUES | st.sampled_from(["scaled", "identity", "selection", "numpy", "measured"]),
                       max_size=3))
def test_drawn_controller_options_build_a_controller_or_raise_a_named_error(name, options):
    def build_and_step() -> None:
        c = make_controller(name, model(), **options)
        c.reset(Q, DQ)
        c.step(Q, DQ, REF)

    allowed_or_named(build_and_step)
