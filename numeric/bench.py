"""Speed figures of the model issue, each measured beside its baseline in one run.

Not tests: timings on a shared machine are noisy, so only ratios measured side by side mean
anything. ``combined-control bench`` prints them.
"""

from __future__ import annotations

import math
import tempfile
import time
import timeit
from pathlib import Path
from typing import Any, Callable

import numpy as np

from symbolic.robot import RobotSpec, load_robot, robot_from_dict

from .derive_all import derive_all

__all__ = ["median_us", "bench_derive", "bench_derive_scaling", "bench_model_eval"]


def median_us(fn: Callable[[], Any], *, calls: int = 2000, repeats: int = 15) -> float:
    """Median over ``repeats`` batches of the mean time of one call, in microseconds."""
    for _ in range(min(calls, 200)):  # warm caches and branch predictors
        fn()
    batches = timeit.repeat(fn, number=calls, repeat=repeats)
    return float(np.median(batches)) / calls * 1e6


def _derive_seconds(spec: RobotSpec) -> float:
    with tempfile.TemporaryDirectory() as tmp:
        start = time.perf_counter()
        derive_all(spec, Path(tmp), so_file=Path(tmp) / "model.so")
        return time.perf_counter() - start


def bench_derive(robot: str | RobotSpec = "paper") -> float:
    """Seconds to derive, generate and compile a robot from nothing (CasADi→C→gcc and SymPy→NumPy)."""
    return _derive_seconds(load_robot(robot))


def _with_links(spec: RobotSpec, links: int) -> RobotSpec:
    d = spec.to_dict()
    d.pop("assumptions", None)
    d["arm"] = [dict(d["arm"][i % len(d["arm"])]) for i in range(links)]
    d["name"] = f"{spec.name}-{links}links"
    return robot_from_dict(d, source=f"{spec.source} ({links} links)")


def _with_tool_at(spec: Any, joints: int) -> Any:
    """A spatial robot cut after its ``joints``-th path joint: the tool at that joint's body."""
    d = spec.to_dict()
    d.pop("assumptions", None)
    step = spec.reduced.steps[joints - 1]
    body = spec.reduced.description.joints[step.joint.name][0]
    d.update(tool=body, tool_offset=[0.0, 0.0, 0.0], name=f"{spec.name}-{joints}joints")
    return robot_from_dict(d, source=f"{spec.source} (tool after {joints} joints)")


def bench_derive_scaling(robot: str | RobotSpec = "paper", links: tuple[int, ...] = (1, 2, 4, 8)) -> dict[str, Any]:
    """``derive_s`` for arms of 1, 2, 4 and 8 links and the growth exponent between 4 and 8.

    For a spatial robot: the robot cut after 4, 6, 8 and all of its path joints (the tool moved
    to that joint's body), and the exponent between the last two.
    """
    spec = load_robot(robot)
    if spec.kind == "spatial":
        counts = sorted({k for k in (4, 6, 8, spec.n) if spec.nv < k <= spec.n})
        seconds = {str(k): _derive_seconds(_with_tool_at(spec, k)) for k in counts}
        if len(counts) < 2:
            return {"seconds": seconds, "target": "exponent <= ~3"}
        a, b = counts[-2], counts[-1]
        exponent = math.log(seconds[str(b)] / seconds[str(a)]) / math.log(b / a)
        return {"seconds": seconds, f"exponent_{a}_to_{b}": exponent, "target": "exponent <= ~3"}
    seconds = {str(k): _derive_seconds(_with_links(spec, k)) for k in links}
    a, b = links[-2], links[-1]
    exponent = math.log(seconds[str(b)] / seconds[str(a)]) / math.log(b / a)
    return {"seconds": seconds, "exponent_4_to_8": exponent, "target": "exponent <= ~3"}


def bench_model_eval(robot: str | RobotSpec = "paper") -> dict[str, Any]:
    """µs for one evaluation of H, C q̇, g, x, J, J̇ q̇ with NumPy arrays out, beside Pinocchio.

    The baseline is what a Pinocchio user writes: crba, nonLinearEffects, gravity, forward
    kinematics, the tool frame's placement, Jacobian and classical acceleration, from Python,
    with the arrays copied out (no input checks; ours do check theirs). For a spatial robot,
    Pinocchio reads the same URDF/MJCF itself (:class:`numeric.spatial_oracles.PinocchioSpatialOracle`).
    """
    import pinocchio as pin

    from .model import load_model
    from .oracles import pinocchio_model

    spec = load_robot(robot)
    c_model = load_model(spec, backend="c")
    np_model = load_model(spec, backend="numpy")
    rng = np.random.default_rng(0)
    q, dq = rng.uniform(-1, 1, spec.n), rng.uniform(-1, 1, spec.n)
    if spec.kind == "spatial":
        # Pinocchio's own reading of the same URDF/MJCF, locked joints and base included; its
        # configuration (cos, sin for an unbounded revolute) is made once, outside the timing.
        from .spatial_oracles import PinocchioSpatialOracle

        oracle = PinocchioSpatialOracle(spec)  # type: ignore[arg-type]
        pmodel, pdata, tool = oracle.model, oracle.data, oracle.tool
        pq = oracle.configuration(q)
        pdq = np.zeros(pmodel.nv)
        pdq[oracle._iv_arr] = dq
    else:
        pmodel = pinocchio_model(spec)
        pdata = pmodel.createData()
        tool = pmodel.getFrameId("tool")
        pq, pdq = q, dq
    m = spec.m
    zero = np.zeros(pmodel.nv)
    frame = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED

    def pinocchio_terms() -> tuple[np.ndarray, ...]:
        H = pin.crba(pmodel, pdata, pq).copy()
        nle = pin.nonLinearEffects(pmodel, pdata, pq, pdq).copy()
        g = pin.computeGeneralizedGravity(pmodel, pdata, pq).copy()
        pin.forwardKinematics(pmodel, pdata, pq, pdq, zero)
        pin.updateFramePlacement(pmodel, pdata, tool)
        x = pdata.oMf[tool].translation[:m].copy()
        J = pin.computeFrameJacobian(pmodel, pdata, pq, tool, frame)[:m].copy()
        a = pin.getFrameClassicalAcceleration(pmodel, pdata, tool, frame).linear[:m].copy()
        return H, nle - g, g, x, J, a

    # Interleave the three so that machine load falls on all of them alike.
    results: dict[str, list[float]] = {"generated_c": [], "numpy_module": [], "pinocchio": []}
    for _ in range(5):
        results["generated_c"].append(median_us(lambda: c_model.terms(q, dq)))
        results["numpy_module"].append(median_us(lambda: np_model.terms(q, dq), calls=200, repeats=5))
        results["pinocchio"].append(median_us(pinocchio_terms))
    out: dict[str, Any] = {k: float(np.median(v)) for k, v in results.items()}
    out["ratio_generated_c_to_pinocchio"] = out["generated_c"] / out["pinocchio"]
    out["target"] = "generated_c <= 0.5 x pinocchio"
    return out
