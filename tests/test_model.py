"""The generated model against the symbolic model it came from, finite differences and physics.

Pinocchio and MuJoCo as independent oracles are in test_cross_validation_oracles.py; here the
four implementations of the project itself (SymPy, CasADi, generated C, generated NumPy) must
agree, and the model must be what mechanics says it is.
"""

from __future__ import annotations

import casadi as ca
import numpy as np
import pytest
import sympy as sp

from numeric import load_model
from symbolic import StateError, derive, load_robot, robot_from_dict

# Relative agreement of two evaluations of the same closed form, scaled by the norm of the
# quantity (DESIGN.md: 1e-9); the evaluations differ only by the order of float operations.
REL = 1e-9
PAPER = load_robot("paper")


def close(a: np.ndarray, b: np.ndarray, rel: float = REL) -> bool:
    scale = max(1.0, float(np.linalg.norm(a)), float(np.linalg.norm(b)))
    return float(np.max(np.abs(np.asarray(a) - np.asarray(b)))) <= rel * scale


def random_states(n: int, count: int, seed: int) -> tuple[np.ndarray, np.ndarray]:
    rng = np.random.default_rng(seed)
    q = rng.uniform(-np.pi, np.pi, (count, n))
    q[:, :2] = rng.uniform(-5, 5, (count, 2))
    dq = rng.uniform(-2, 2, (count, n))
    return q, dq


def near_singular_states(n: int) -> np.ndarray:
    """Stretched (all arm angles ≈ 0) and folded (≈ ±π) arms, and the exact singular ones."""
    rows = []
    for base in (0.0, np.pi, -np.pi):
        for eps in (0.0, 1e-9, 1e-6, 1e-3):
            q = np.zeros(n)
            q[2] = 0.3
            q[3:] = base + eps
            q[3] = eps  # the first joint free; the rest stretched or folded
            rows.append(q)
    return np.array(rows)


def random_robot(rng: np.random.Generator, links: int) -> dict:
    return {
        "name": f"random{links}",
        "gravity": [float(v) for v in rng.uniform(-3, 3, 2)] + [-9.81],
        "platform": {
            "mass": float(rng.uniform(1, 200)),
            "inertia": float(rng.uniform(0.1, 10)),
            "mount": [float(v) for v in rng.uniform(-0.5, 0.5, 2)],
        },
        "arm": [
            {
                "length": float(rng.uniform(0.05, 1.0)),
                "mass": float(rng.uniform(0.01, 5)),
                "com": float(rng.uniform(-0.2, 1.0)),
                "inertia": float(rng.uniform(1e-4, 0.5)),
                "armature": float(rng.choice([0.0, rng.uniform(0, 0.1)])),
            }
            for _ in range(links)
        ],
    }


@pytest.fixture(scope="module")
def paper_c():
    return load_model("paper", backend="c")


@pytest.fixture(scope="module")
def paper_numpy():
    return load_model("paper", backend="numpy")


def casadi_functions(spec):
    sm = derive(spec, "casadi")
    f = ca.Function("all", [sm.q, sm.dq], [sm.H, sm.C, sm.g, sm.x, sm.J, sm.Jdot, sm.Hdot, sm.V, sm.T])
    def call(q, dq):
        return [np.array(v).squeeze() if v.shape[1] == 1 else np.array(v) for v in f(q, dq)]
    return call


NAMES = ("H", "C", "g", "x", "J", "Jdot", "Hdot")


def numeric_all(model, q, dq):
    return [model.H(q), model.C(q, dq), model.g(q), model.x(q), model.J(q), model.Jdot(q, dq), model.Hdot(q, dq)]


def test_paper_model_has_the_contract_dimensions(paper_c):
    assert (paper_c.n, paper_c.nv, paper_c.nt, paper_c.m) == (7, 3, 4, 2)
    q, dq = random_states(7, 1, 0)
    shapes = [a.shape for a in numeric_all(paper_c, q[0], dq[0])]
    assert shapes == [(7, 7), (7, 7), (7,), (2,), (2, 7), (2, 7), (7, 7)]


def test_generated_c_numpy_and_casadi_agree_at_1000_states_and_near_singular_ones(paper_c, paper_numpy):
    ref = casadi_functions(PAPER)
    q, dq = random_states(7, 1000, seed=1)
    sing = near_singular_states(7)
    q = np.vstack([q, sing])
    dq = np.vstack([dq, np.random.default_rng(2).uniform(-2, 2, sing.shape)])
    for qi, dqi in zip(q, dq):
        expected = ref(qi, dqi)[:7]
        for model in (paper_c, paper_numpy):
            for name, a, b in zip(NAMES, numeric_all(model, qi, dqi), expected):
                assert close(a, b), f"{model.backend} {name} differs at q={qi.tolist()}, dq={dqi.tolist()}"


def test_terms_is_the_same_as_the_separate_functions(paper_c, paper_numpy):
    q, dq = random_states(7, 20, seed=3)
    for model in (paper_c, paper_numpy):
        for qi, dqi in zip(q, dq):
            H, Cdq, g, x, J, Jdq = model.terms(qi, dqi)
            assert close(H, model.H(qi)) and close(Cdq, model.C(qi, dqi) @ dqi) and close(g, model.g(qi))
            assert close(x, model.x(qi)) and close(J, model.J(qi)) and close(Jdq, model.Jdot(qi, dqi) @ dqi)


def test_sympy_closed_forms_evaluate_to_the_generated_numbers(paper_c):
    sm = derive("paper", "sympy")
    f = sp.lambdify([list(sm.q), list(sm.dq)], [sm.H, sm.C, sm.g, sm.x, sm.J, sm.Jdot, sm.Hdot], "numpy")
    q, dq = random_states(7, 50, seed=4)
    for qi, dqi in zip(q, dq):
        for name, a, b in zip(NAMES, numeric_all(paper_c, qi, dqi), f(qi, dqi)):
            assert close(a, np.array(b, dtype=float).reshape(a.shape)), name


def test_sympy_parameters_are_exact_rationals():
    sm = derive("paper", "sympy")
    floats = sm.H.atoms(sp.Float) | sm.g.atoms(sp.Float) | sm.C.atoms(sp.Float)
    assert not floats, f"float round-off terms in the closed forms: {sorted(map(str, floats))[:5]}"


# --- mechanics --------------------------------------------------------------------------------

FD_STEP = 1e-6
# Central differences: truncation ~ h² · |f'''| and round-off ~ ε |f| / h; with h = 1e-6 and
# unit-size quantities both stay below 1e-8.
FD_TOL = 1e-7


def central_difference(f, q, direction):
    return (f(q + FD_STEP * direction) - f(q - FD_STEP * direction)) / (2 * FD_STEP)


@pytest.mark.parametrize("seed", range(3))
def test_finite_differences_confirm_J_Jdot_Hdot_and_g(paper_c, seed):
    ref = casadi_functions(PAPER)
    q, dq = random_states(7, 30, seed=10 + seed)
    for qi, dqi in zip(q, dq):
        J = paper_c.J(qi)
        for k in range(7):
            e = np.eye(7)[k]
            assert close(central_difference(paper_c.x, qi, e), J[:, k], FD_TOL)
            # g = ∂V/∂q with V from the same chain.
            dV = central_difference(lambda s: np.array([ref(s, dqi)[7]]), qi, e)[0]
            assert abs(dV - paper_c.g(qi)[k]) <= FD_TOL * max(1.0, abs(dV))
        assert close(central_difference(paper_c.J, qi, dqi), paper_c.Jdot(qi, dqi), FD_TOL)
        assert close(central_difference(paper_c.H, qi, dqi), paper_c.Hdot(qi, dqi), FD_TOL)


def test_gravity_does_work_only_through_its_in_plane_part():
    d = PAPER.to_dict()
    d["gravity"] = [0.0, 0.0, -9.81]
    flat = load_model(robot_from_dict(d), backend="numpy")
    d["gravity"] = [0.3, -0.2, -9.81]
    tilted = load_model(robot_from_dict(d), backend="numpy")
    q = random_states(7, 1, 5)[0][0]
    assert np.all(flat.g(q) == 0.0)
    total_mass = PAPER.platform.mass + sum(k.mass for k in PAPER.arm)
    # The platform x, y rows carry the whole weight's in-plane part: g_xy = -m_total * gravity_xy.
    assert close(tilted.g(q)[:2], -total_mass * np.array([0.3, -0.2]))


def test_H_is_the_hessian_of_the_kinetic_energy():
    sm = derive("paper", "casadi")
    hess = ca.Function("h", [sm.q, sm.dq], [ca.hessian(sm.T, sm.dq)[0], sm.H])
    q, dq = random_states(7, 20, 6)
    for qi, dqi in zip(q, dq):
        a, b = (np.array(v) for v in hess(qi, dqi))
        assert close(a, b, 1e-12)


def test_Hdot_minus_2C_is_skew_and_H_positive_definite_everywhere_tried(paper_c):
    q, dq = random_states(7, 1000, 7)
    q = np.vstack([q, near_singular_states(7)])
    dq = np.vstack([dq, np.ones((len(q) - len(dq), 7))])
    for qi, dqi in zip(q, dq):
        S = paper_c.Hdot(qi, dqi) - 2 * paper_c.C(qi, dqi)
        assert np.max(np.abs(S + S.T)) <= 1e-12 * max(1.0, np.linalg.norm(S))
        H = paper_c.H(qi)
        assert np.array_equal(H, H.T)
        assert np.linalg.eigvalsh(H)[0] > 0, f"H not positive definite at q={qi.tolist()}"


@pytest.mark.parametrize("links", [1, 2, 5, 8])
def test_random_robot_files_load_through_c_and_numpy_and_match_casadi(tmp_path, links):
    rng = np.random.default_rng(100 + links)
    path = tmp_path / f"r{links}.toml"
    path.write_text(robot_from_dict(random_robot(rng, links)).to_toml())
    spec = load_robot(path)
    ref = casadi_functions(spec)
    c, npy = load_model(path, backend="c"), load_model(path, backend="numpy")
    q, dq = random_states(spec.n, 50, links)
    for qi, dqi in zip(q, dq):
        expected = ref(qi, dqi)[:7]
        for model in (c, npy):
            for name, a, b in zip(NAMES, numeric_all(model, qi, dqi), expected):
                assert close(a, np.asarray(b).reshape(a.shape)), f"{links} links: {model.backend} {name}"
        S = c.Hdot(qi, dqi) - 2 * c.C(qi, dqi)
        assert np.max(np.abs(S + S.T)) <= 1e-12 * max(1.0, np.linalg.norm(S))
        assert np.linalg.eigvalsh(c.H(qi))[0] > 0


# --- inputs -----------------------------------------------------------------------------------


@pytest.mark.parametrize("backend", ["c", "numpy"])
@pytest.mark.parametrize(
    "bad, words",
    [
        (np.zeros(6), ["q", "shape (7,)", "(6,)"]),
        (np.zeros((7, 1)), ["q", "(7, 1)"]),
        (np.zeros(()), ["q", "shape ()"]),
        ([0.0] * 8, ["q", "(8,)"]),
        (np.array(["a"] * 7), ["q", "dtype"]),
        (np.zeros(7, dtype=complex), ["q", "dtype complex"]),
        (np.array([0, 0, np.nan, 0, 0, 0, 0.0]), ["q[2]", "nan", "finite"]),
        (np.array([0, 0, 0, 0, 0, 0, np.inf]), ["q[6]", "inf", "finite"]),
    ],
)
def test_bad_states_raise_state_errors_naming_the_argument(backend, bad, words):
    model = load_model("paper", backend=backend)
    for call in (lambda: model.H(bad), lambda: model.terms(bad, np.zeros(7)), lambda: model.C(bad, np.zeros(7))):
        with pytest.raises(StateError) as info:
            call()
        for w in words:
            assert w in str(info.value), str(info.value)
    with pytest.raises(StateError, match=r"dq\[1\]"):
        model.Jdot(np.zeros(7), np.array([0, np.nan, 0, 0, 0, 0, 0.0]))


def test_results_are_fresh_arrays_not_views_of_a_reused_buffer(paper_c):
    q1, q2 = random_states(7, 2, 8)[0]
    H1 = paper_c.H(q1)
    H1_copy = H1.copy()
    paper_c.H(q2)
    assert np.array_equal(H1, H1_copy)
    terms1 = paper_c.terms(q1, q2)
    saved = [t.copy() for t in terms1]
    paper_c.terms(q2, q1)
    assert all(np.array_equal(a, b) for a, b in zip(terms1, saved))


def test_lists_of_numbers_are_accepted_as_states(paper_c):
    q = [0.1] * 7
    assert close(paper_c.H(q), paper_c.H(np.full(7, 0.1)))


def test_closed_forms_of_the_arm_block_are_the_textbook_two_link_formulas():
    """For the last two links: H_kk = I + m c², H_jk = I + m (c² + l c cos q), exactly."""
    from symbolic import closed_form

    sm = derive("paper", "sympy")
    l3 = sp.Rational(1, 4)
    m4, c4, I4 = sp.Rational(1, 20), sp.Rational(1, 8), sp.Rational(1, 3840)
    q4 = sp.Symbol("q4", real=True)
    assert closed_form(sm.H[6, 6]) == I4 + m4 * c4**2
    assert sp.expand(closed_form(sm.H[5, 6]) - (I4 + m4 * (c4**2 + l3 * c4 * sp.cos(q4)))) == 0
    # The heading cancels from every arm entry: a mobile base does not change the arm's inertia.
    yaw = sp.Symbol("yaw", real=True)
    for i in range(3, 7):
        for j in range(3, 7):
            assert yaw not in closed_form(sm.H[i, j]).free_symbols
