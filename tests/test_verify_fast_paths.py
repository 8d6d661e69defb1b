"""What makes ``combined-control verify`` fast must compute what the slow way computed.

The proofs' polynomial products with packed monomials against SymPy's own, their chain rule in
the ring of sines and cosines against SymPy's ``diff``, exact numbers kept exact, the K_n bounds of all weights in one call against one call a weight, and the proofs in a
second process: still run, still able to fail.
"""

from __future__ import annotations

import json
import os
import random
import sys
import types

import numpy as np
import pytest
import sympy as sp
from sympy.polys.matrices import DomainMatrix

from proofs import generic
from proofs.core import _zero_polynomials, check_zero, max_abs
from proofs.skew_symmetry import kinetic_energy_gradient, rate_residual
from proofs.trig_polynomials import NotPolynomial, TrigPolynomials
from sim.commands import verify as verify_command
from sim.cli import main

QUICK = ["--samples", "300", "--lyapunov-states", "50"]


def _random_matrix(ring, rows, cols, rng, top=3, terms=6, density=0.8):
    gens = ring.ring.gens

    def poly():
        p = ring.ring.zero
        for _ in range(rng.randint(0, terms)):
            mono = ring.ring.one
            for g in gens:
                mono *= g ** rng.randint(0, top)
            p += rng.randint(-50, 50) * mono
        return p

    return DomainMatrix([[poly() if rng.random() < density else ring.ring.zero for _ in range(cols)]
                         for _ in range(rows)], (rows, cols), ring)


@pytest.mark.parametrize("seed", range(6))
def test_packed_products_are_sympys_products(seed):
    rng = random.Random(seed)
    ring = sp.ZZ[sp.symbols(f"x0:{rng.randint(1, 18)}")]
    a, b = _random_matrix(ring, 3, 4, rng), _random_matrix(ring, 4, 2, rng)
    c = _random_matrix(ring, 1, 1, rng).to_Matrix()[0, 0]
    assert generic.matmul(a, b) == a * b
    sparse = generic.matmul(a.to_sparse(), b.to_sparse())
    assert sparse == a.to_sparse() * b.to_sparse() and sparse.rep.fmt == "sparse"
    scalar = ring.from_sympy(c) if c != 0 else ring.one
    assert generic.scale(a, scalar) == a * scalar
    assert generic.scale(a, ring.zero).to_Matrix() == sp.zeros(3, 4)


def test_packed_products_fall_back_to_sympy_where_an_exponent_would_not_fit_a_byte():
    x, y = sp.symbols("x y")
    ring = sp.ZZ[x, y]
    a = DomainMatrix([[ring.from_sympy(x**200 + y)]], (1, 1), ring)
    b = DomainMatrix([[ring.from_sympy(x**100 - 3)]], (1, 1), ring)
    assert generic.matmul(a, b).to_Matrix()[0, 0] == sp.expand((x**200 + y) * (x**100 - 3))
    assert generic.scale(a, ring.from_sympy(x**56)).to_Matrix()[0, 0] == sp.expand((x**200 + y) * x**56)


def test_exact_numbers_are_not_rounded_by_nsimplify():
    tiny = sp.Rational(1, 10**40)
    assert generic.exact_number(tiny) == tiny  # nsimplify gives 0
    assert generic.exact_number(sp.Rational(1, 3) + tiny) == sp.Rational(1, 3) + tiny  # nsimplify gives 1/3
    assert max_abs(sp.Matrix([[tiny, -tiny / 2]])) == tiny
    assert generic.exact_number(0.5) == sp.Rational(1, 2)


def _random_trig_polynomial(rng, q, dq, terms=6):
    atoms = [f(sum(rng.randint(-2, 2) * x for x in q)) for f in (sp.sin, sp.cos) for _ in range(3)]
    return sum(sp.Rational(rng.randint(-9, 9), rng.randint(1, 5)) * sp.Mul(*rng.sample(atoms + q, rng.randint(1, 3)))
               * (dq[rng.randrange(len(dq))] if rng.random() < 0.3 else 1) for _ in range(terms))


@pytest.mark.parametrize("seed", range(8))
def test_the_chain_rule_in_the_ring_of_sines_and_cosines_is_sympys_diff(seed):
    rng = random.Random(seed)
    q, dq = list(sp.symbols("a b c", real=True)), list(sp.symbols("da db dc", real=True))
    e = _random_trig_polynomial(rng, q, dq)
    R = TrigPolynomials([e], [*q, *dq])
    p = R.poly(e)
    assert sp.expand(R.expr(p) - e) == 0
    for x in q:
        assert sp.expand(R.expr(R.partial(p, x)) - sp.diff(e, x)) == 0
    f = e.subs({d: 0 for d in dq})
    rate = sum(sp.diff(f, x) * d for x, d in zip(q, dq))
    assert sp.expand(R.expr(R.time_derivative(R.poly(f), q, dq)) - rate) == 0


def test_what_is_not_a_polynomial_in_sines_and_cosines_is_refused_not_guessed():
    x, y = sp.symbols("x y", real=True)
    for e in (1 / (1 + sp.cos(x)), sp.exp(x), sp.Float(0.5) * x, sp.sqrt(2) * sp.sin(x)):
        with pytest.raises(NotPolynomial):
            TrigPolynomials([e]).poly(e)
    with pytest.raises(NotPolynomial):  # would need q̈
        R = TrigPolynomials([x * y], [x, y])
        R.time_derivative(R.poly(x * y), [x], [y])


def test_the_polynomial_zero_test_answers_only_zero_and_leaves_the_rest_to_the_full_test():
    x, y = sp.symbols("x y", real=True)
    # Zero as a polynomial in sin, cos (expanded, the terms cancel): decided by the ring.
    s, c = sp.sin(x + y), sp.cos(x)
    assert _zero_polynomials(sp.Matrix([[(s + c) ** 2 - s**2 - 2 * s * c - c**2, y * (s - c) - y * s + c * y]]))
    # Zero only by sin² + cos² = 1: undecided there, proved by check_zero's Weierstrass step.
    pythagoras = sp.Matrix([[sp.sin(x) ** 2 + sp.cos(x) ** 2 - 1]])
    assert not _zero_polynomials(pythagoras) and check_zero(pythagoras)
    # A near miss is nonzero both ways; a Float is still refused.
    near = sp.Matrix([[sp.sin(x) ** 2 + sp.cos(x) ** 2 - 1 + sp.Rational(1, 10**30) * sp.sin(y)]])
    assert not check_zero(near)
    with pytest.raises(ValueError):
        check_zero(sp.Matrix([[sp.Float(1e-30) * sp.sin(x)]]))


def test_the_skew_proofs_rate_and_gradient_agree_with_sympys_diff():
    from symbolic import derive

    model = derive("paper")
    residual, how = rate_residual(model)
    assert residual == sp.zeros(model.n) and "chain rule" in how
    grad = kinetic_energy_gradient(model)
    assert all(sp.expand(g - sp.diff(model.T, qk)) == 0 for g, qk in zip(grad, model.q))
    # A wrong Ḣ is caught: the residual is then a nonzero polynomial.
    wrong = model.Hdot.copy()
    wrong[4, 4] += model.dq[2] * sp.cos(model.q[3]) / 1000
    broken = types.SimpleNamespace(q=model.q, dq=model.dq, n=model.n, H=model.H, Hdot=wrong)
    bad, _ = rate_residual(broken)
    assert not check_zero(bad)


def test_the_symbolic_skew_check_proves_the_robot_and_rejects_a_wrong_coriolis_matrix(monkeypatch):
    import symbolic.model
    from numeric.check_symbolic import _skew_concrete
    from symbolic import derive, load_robot

    spec = load_robot("paper")
    assert _skew_concrete(spec) == (True, 28)
    model = derive(spec)
    wrong = model.C.copy()
    wrong[3, 5] += model.dq[4] * sp.sin(model.q[4]) / 1000  # breaks (Ḣ − 2C) + (Ḣ − 2C)ᵀ = 0
    monkeypatch.setattr(symbolic.model, "derive", lambda *a, **k: types.SimpleNamespace(Hdot=model.Hdot, C=wrong))
    assert _skew_concrete(spec) == (False, 28)


def test_kn_bounds_of_all_weights_at_once_are_those_of_each_alone():
    from numeric import load_model
    from numeric.checks import default_weights
    from numeric.stability import kn_bounds

    model = load_model("paper")
    weights = list(default_weights().values())
    together = kn_bounds(model, weights, 40, dq_max=0.7, seed=3)
    for w in weights:
        assert together[w.name] == kn_bounds(model, [w], 40, dq_max=0.7, seed=3)[w.name]


def _json(capsys, *args):
    code = main(["verify", "--json", *args])
    return code, json.loads(capsys.readouterr().out)


def _fork_here(monkeypatch) -> None:
    """Let verify fork its proofs even from a pytest-xdist worker (whose execnet threads make it
    refuse to): the child runs only the proofs, which take no lock those threads could hold.
    Without this the forked path would be skipped wherever the suite runs with -n."""
    import multiprocessing
    import threading

    if not (sys.platform.startswith("linux") and len(os.sched_getaffinity(0)) >= 2
            and "fork" in multiprocessing.get_all_start_methods()):
        pytest.skip("no second core (or fork) here: verify runs the proofs in its own process")
    monkeypatch.setattr(threading, "active_count", lambda: 1)
    assert verify_command._second_core()


def test_proofs_beside_the_checks_give_the_verdicts_of_proofs_run_after_them(capsys, monkeypatch):
    _fork_here(monkeypatch)
    code, beside = _json(capsys, *QUICK)
    monkeypatch.setattr(verify_command, "_second_core", lambda: False)
    code_serial, serial = _json(capsys, *QUICK)
    assert code == code_serial == 0
    assert beside == serial and len(beside["proofs"]) == 14


def test_a_proofs_process_that_dies_fails_verify(capsys, monkeypatch):
    import proofs

    _fork_here(monkeypatch)
    # Only the forked child runs this (it would end the test run in this process).
    monkeypatch.setattr(proofs, "run_all", lambda robot="paper": os._exit(3), raising=False)
    code, doc = _json(capsys, *QUICK)
    assert code == 1 and doc["passed"] is False
    assert "exit code 3" in doc["proofs"][0]["verdict"]
    assert np.all([c["passed"] for c in doc["checks"]])  # the checks are unaffected
