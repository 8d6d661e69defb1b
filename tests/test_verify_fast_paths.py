"""What makes ``combined-control verify`` fast must compute what the slow way computed.

The proofs' polynomial products with packed monomials against SymPy's own, exact numbers kept
exact, the K_n bounds of all weights in one call against one call a weight, and the proofs in a
second process: still run, still able to fail.
"""

from __future__ import annotations

import json
import os
import random

import numpy as np
import pytest
import sympy as sp
from sympy.polys.matrices import DomainMatrix

from proofs import generic
from proofs.core import max_abs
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


def test_proofs_beside_the_checks_give_the_verdicts_of_proofs_run_after_them(capsys, monkeypatch):
    if not verify_command._second_core():
        pytest.skip("no second core (or fork) here: verify runs the proofs after the checks")
    code, beside = _json(capsys, *QUICK)
    monkeypatch.setattr(verify_command, "_second_core", lambda: False)
    code_serial, serial = _json(capsys, *QUICK)
    assert code == code_serial == 0
    assert beside == serial and len(beside["proofs"]) == 14


def test_a_proofs_process_that_dies_fails_verify(capsys, monkeypatch):
    import proofs

    if not verify_command._second_core():
        pytest.skip("no second core (or fork) here: the proofs run in this process")
    # Only the forked child runs this (it would end the test run in this process).
    monkeypatch.setattr(proofs, "run_all", lambda robot="paper": os._exit(3), raising=False)
    code, doc = _json(capsys, *QUICK)
    assert code == 1 and doc["passed"] is False
    assert "exit code 3" in doc["proofs"][0]["verdict"]
    assert np.all([c["passed"] for c in doc["checks"]])  # the checks are unaffected
