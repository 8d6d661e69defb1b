"""The chain sweeps of symbolic.operators against the matrices of symbolic.lagrangian.

The generated law computes H, x, J, J̇, C v and Ḣ p by sweeps along the chain instead of
reading the model's matrices; the two are the same mathematics, so on every robot and state
they must agree to rounding, for any v (Eq. 10 applies C to q̇_c, not only to q̇).
"""

from __future__ import annotations

import casadi as ca
import numpy as np
import pytest
from hypothesis import given, settings

from symbolic import derive, load_robot
from symbolic.backend import backend
from symbolic.operators import chain_operators

from strategies import robot_specs

REL = 1e-12


def _rows(rows: list[list[object]]) -> ca.SX:
    return ca.vertcat(*[ca.horzcat(*row) for row in rows])


def _pairs(spec: object) -> ca.Function:
    """(q, q̇, v) ↦ each sweep's result beside the model's matrix product, alternately."""
    sm = derive(spec, "casadi")
    n = sm.q.shape[0]
    q, dq = [sm.q[i] for i in range(n)], [sm.dq[i] for i in range(n)]
    op = chain_operators(spec, q, dq, backend("casadi"))  # type: ignore[arg-type]
    v = ca.SX.sym("v", n)
    vs = [v[i] for i in range(n)]
    x, J, Jdot = op.tool()
    outs = [
        _rows(op.inertia()), sm.H,
        ca.vertcat(*x), sm.x,
        _rows(J), sm.J,
        _rows(Jdot), sm.Jdot,
        ca.vertcat(*op.coriolis(vs)), sm.C @ v,
        ca.vertcat(*op.inertia_rate(vs)), sm.Hdot @ v,
    ]
    return ca.Function("pairs", [sm.q, sm.dq, v], outs)


def _check(spec: object, seed: int, count: int = 20) -> None:
    f = _pairs(spec)
    n = f.size1_in(0)
    rng = np.random.default_rng(seed)
    names = ["H", "x", "J", "Jdot", "C v", "Hdot p"]
    for _ in range(count):
        q = rng.uniform(-np.pi, np.pi, n)
        q[:2] = rng.uniform(-5, 5, 2)
        out = [np.array(o) for o in f(q, rng.uniform(-2, 2, n), rng.uniform(-2, 2, n))]
        for name, sweep, model in zip(names, out[0::2], out[1::2]):
            scale = max(1.0, float(np.max(np.abs(model))))
            assert np.max(np.abs(sweep - model)) <= REL * scale, (name, q)


def test_the_paper_robots_sweeps_equal_its_model_matrices() -> None:
    _check(load_robot("paper"), seed=0, count=200)


@settings(max_examples=12, deadline=None)
@given(robot_specs())
def test_the_sweeps_equal_the_model_matrices_on_random_robots(spec: object) -> None:
    _check(spec, seed=1)


def test_a_spatial_robot_is_refused_with_the_reason() -> None:
    spec = load_robot("panda-on-base")
    with pytest.raises(ValueError, match="planar chain"):
        chain_operators(spec, [0.0] * spec.n, [0.0] * spec.n, backend("casadi"))
