"""The control loops: one period at a time, controller → plant, with the running metrics.

Two loops share one contract (:func:`generic_loop`, :func:`generated_loop`, both returning a
:class:`LoopOutcome`):

* the generic loop calls a :mod:`numeric.controllers` controller's ``step`` and applies its
  :class:`~numeric.controllers.Command` (every controller, every weight, the NumPy backend);
* the generated loop drives the whole combined (or torque) law generated as C
  (:mod:`numeric.controller_codegen`) directly through its documented buffer layout, because at
  1 kHz the loop's Python glue, not the law or MuJoCo, decides the speed: the generic path
  costs ~10 µs of Python per step around a ~1 µs C call. Its commands equal the controllers'
  bit for bit (``tests/test_scenarios.py`` checks it).

Per step both loops add ‖e‖ to the AIAE sum, keep the largest error and force, and check the
plant (:meth:`sim.plant.Plant.step` raises :class:`DivergenceError` within the period).
"""

from __future__ import annotations

import ctypes
import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import NDArray

from numeric.control_laws import Gains, Reference
from numeric.obstacle_avoidance import null_space_velocity, repulsive_velocity, sonar_obstacle_vectors
from numeric.projectors import MAX_CONDITION
from symbolic.errors import DivergenceError, SingularityError, StateError

from .plant import Plant
from .scenarios import Scenario

__all__ = ["GeneratedDriver", "LoopOutcome", "Recorder", "Repulsion", "generated_loop", "generic_loop"]

Array = NDArray[np.float64]


@dataclass
class LoopOutcome:
    """Running figures of a loop (see :class:`sim.metrics.Metrics` for their meaning)."""

    k_done: int = 0
    sum_e: float = 0.0
    max_e: float = 0.0
    last_e: float = 0.0
    max_force: float = 0.0
    max_wall: float = 0.0
    max_contact: float = 0.0
    contact_steps: int = 0
    diverged: bool = False
    stop_reason: str | None = None
    error: Exception | None = field(default=None, repr=False)


class Recorder:
    """Time series sampled every ``every`` control steps into preallocated arrays."""

    KEYS = ("t", "q", "dq", "x", "r", "e", "force", "cmd", "actuation", "dphi")

    def __init__(self, steps: int, every: int, n: int, m: int = 2, nv: int = 3) -> None:
        self.every, self.i = every, 0
        size = steps // every + 2
        shapes = {"t": (), "q": (n,), "dq": (n,), "x": (m,), "r": (m,), "e": (m,), "force": (), "cmd": (nv,), "actuation": (n,),
                  "dphi": (n,)}
        self.data = {key: np.full((size,) + shapes[key], np.nan) for key in self.KEYS}

    def record(self, t: float, q: Array, dq: Array, x: Array, r: Array, e: Array, force: float, cmd: Array,
               actuation: Array, dphi: Array) -> None:
        d, i = self.data, self.i
        d["t"][i] = t
        d["q"][i] = q
        d["dq"][i] = dq
        d["x"][i] = x
        d["r"][i] = r
        d["e"][i] = e
        d["force"][i] = force
        d["cmd"][i] = cmd
        d["actuation"][i] = actuation
        d["dphi"][i] = dphi
        self.i = i + 1

    def series(self) -> dict[str, Array]:
        return {key: val[: self.i] for key, val in self.data.items()}


class Repulsion:
    """Sonar sweeps → the platform's repulsive null-space velocity φ̇ (Section 5.2.1), held between sweeps."""

    def __init__(self, scenario: Scenario, plant: Plant, rng: np.random.Generator) -> None:
        sonar = scenario.sonar
        self.active = sonar is not None and scenario.repulsion_gain > 0
        self.every = max(1, int(round(scenario.rate_hz / sonar.rate_hz))) if sonar is not None else 0
        self.plant, self.rng, self.scenario = plant, rng, scenario
        self.angles = sonar.beam_angles() if sonar is not None else None
        self.dphi = np.zeros(plant.n)
        self.min_range = math.inf

    def update(self) -> Array:
        """A new sweep from the current pose; returns φ̇ (n,)."""
        sc, plant = self.scenario, self.plant
        ranges = plant.sonar_ranges(self.rng)
        self.min_range = min(self.min_range, float(ranges.min()))
        seen = np.where(ranges < sc.sonar.max_range, ranges, np.inf)  # type: ignore[union-attr]
        d0 = sonar_obstacle_vectors(seen, self.angles, float(plant.q[2]))
        self.dphi = null_space_velocity(plant.n, repulsive_velocity(d0, sc.repulsion_range, sc.repulsion_gain))
        return self.dphi


def _track_force(out: LoopOutcome, plant: Plant) -> None:
    f = plant.force_magnitude
    if f > out.max_force:
        out.max_force = f
    if plant.wall_force_magnitude > out.max_wall:
        out.max_wall = plant.wall_force_magnitude
    c = plant.contact_force
    if c > 0:
        out.contact_steps += 1
        if c > out.max_contact:
            out.max_contact = c


def generic_loop(plant: Plant, ctrl: Any, R: Array, dR: Array, ddR: Array, steps: int, rec: Recorder, rep: Repulsion) -> LoopOutcome:
    """Run ``steps`` periods with a :mod:`numeric.controllers` controller (see the module docstring)."""
    out = LoopOutcome()
    q, dq, dt, nv = plant.q, plant.dq, plant.dt, plant.nv
    torque_mode = plant.platform_mode == "torque"
    arm_velocity = plant.arm_mode == "velocity"
    zero_v = np.zeros(nv)
    actuation = plant.data.qfrc_actuator
    track = bool(plant.walls or plant.obstacles)
    every = rec.every
    dphi = rep.dphi
    hypot = math.hypot
    step_ctrl, step_plant = ctrl.step, plant.step
    pose = R.shape[1] == 6  # a pose task's error metrics are of its position part (metres)
    k = 0
    try:
        for k in range(steps):
            if rep.active and k % rep.every == 0:
                dphi = rep.update()
            ref = Reference(R[k], dR[k], ddR[k], dphi, None)
            cmd = step_ctrl(q, dq, ref)
            e = cmd.e
            en = hypot(*e[:3]) if pose else hypot(*e)  # ‖e‖ over the task's entries (x, y on a planar task)
            out.sum_e += en
            if en > out.max_e:
                out.max_e = en
            out.last_e = en
            tau = cmd.tau
            pv = tau[:nv] if torque_mode else cmd.platform_velocity
            if k % every == 0:
                rec.record(k * dt, q, dq, cmd.x, R[k], e, plant.force_magnitude, zero_v if torque_mode else pv, actuation, dphi)
            step_plant(pv, cmd.dq_c[nv:] if arm_velocity else tau[nv:])
            out.k_done = k + 1
            if track:
                _track_force(out, plant)
    except DivergenceError as exc:
        out.diverged, out.error, out.stop_reason = True, exc, f"diverged: {exc}"
    except (SingularityError, StateError) as exc:
        out.error = exc
        out.stop_reason = f"controller stopped at t = {k * dt:.4f} s: {type(exc).__name__}: {exc}"
    return out


def _casadi_layout(lib: ctypes.CDLL, name: str) -> tuple[dict[str, tuple[int, int]], dict[str, tuple[int, int]]]:
    """Offsets and sizes of a generated function's inputs and outputs in its ``cc_`` buffers.

    Read from CasADi's own C API in the library (``<name>_n_in``, ``_name_in``, ``_sparsity_in``
    ...), so the layout always matches the compiled code, whatever the generator adds: the
    ``cc_`` shim lays each argument's numel = rows × cols values end to end, in order.
    """
    def table(kind: str) -> dict[str, tuple[int, int]]:
        count = getattr(lib, f"{name}_n_{kind}")
        count.restype = ctypes.c_longlong
        names = getattr(lib, f"{name}_name_{kind}")
        names.restype, names.argtypes = ctypes.c_char_p, (ctypes.c_longlong,)
        sparsity = getattr(lib, f"{name}_sparsity_{kind}")
        sparsity.restype, sparsity.argtypes = ctypes.POINTER(ctypes.c_longlong), (ctypes.c_longlong,)
        out, pos = {}, 0
        for i in range(count()):
            sp = sparsity(i)
            size = int(sp[0]) * int(sp[1])
            out[names(i).decode()] = (pos, size)
            pos += size
        out["__total__"] = (pos, 0)
        return out

    return table("in"), table("out")


class GeneratedDriver:
    """The generated combined (or torque) law with its buffers, for :func:`generated_loop`.

    Inputs (``numeric.controller_codegen.combined_law_functions``): q, q̇, q̇_c (n each), r, ṙ,
    r̈ (m), φ̇, φ̈ (n), K_p, K_d (m × m), K_n (n × n), params = [k, T, measured_C, resync];
    outputs include τ, the next q̇_c (n each), e, x (m) and κ(J W⁻¹ Jᵀ), which every step checks
    against ``max_condition`` as the NumPy controllers do. The offsets are read from the
    library (:func:`_casadi_layout`). Combined control (Eq. 10) sends the updated
    q̇_vc = next q̇_c[:nv] to the servo and τ[nv:] to the arm and keeps next q̇_c as its
    integrator; torque control (Eq. 24) passes the measured q̇ as q̇_c with measured_C = 1 and
    applies all of τ.
    """

    def __init__(self, spec: Any, controller: str, weight: str, gains: Gains, period: float, k: float,
                 coriolis_velocity: str = "commanded", resync: bool = False, max_condition: float = MAX_CONDITION) -> None:
        from numeric.build import gil_function
        from numeric.controller_codegen import combined_law_library

        if controller not in ("combined", "torque"):
            raise StateError(f"the generated law drives the combined or torque controller, not {controller!r}")
        n, m = spec.n, spec.m
        self.controller, self.n, self.m = controller, n, m
        self.max_condition = float(max_condition)
        lib = combined_law_library(spec, weight)
        self._lib = lib  # keep the library loaded while the function pointer lives
        # The GIL stays held across the call (a CDLL function releases and retakes it each step);
        # the law is pure arithmetic on the two buffers.
        self.fn = gil_function(lib, "cc_step", ctypes.c_int, ctypes.c_void_p, ctypes.c_void_p)
        ins, outs = _casadi_layout(lib, "combined_step")
        expected = {"q": n, "dq": n, "dqc": n, "r": m, "dr": m, "ddr": m, "dphi": n, "ddphi": n,
                    "Kp": m * m, "Kd": m * m, "Kn": n * n, "params": 4}
        got = {key: ins[key][1] for key in expected if key in ins}
        if got != expected or [key for key in ins if key != "__total__"][3:6] != ["r", "dr", "ddr"]:
            raise StateError(f"the generated law's inputs changed: {ins}; sim.loops.GeneratedDriver expects {expected}")
        for key, size in (("tau", n), ("dqc_next", n), ("e", m), ("x", m), ("kappa", 1)):
            if outs.get(key, (0, -1))[1] != size:
                raise StateError(f"the generated law's output {key!r} is {outs.get(key)}; expected {size} values")
        self.inbuf = np.zeros(ins["__total__"][0])
        self.outbuf = np.zeros(outs["__total__"][0])

        def view(buf: Array, table: dict[str, tuple[int, int]], key: str) -> Array:
            a, size = table[key]
            return buf[a : a + size]

        Kp, Kd, Kn = gains.matrices(m, n)
        view(self.inbuf, ins, "Kp")[:] = Kp.ravel()
        view(self.inbuf, ins, "Kd")[:] = Kd.ravel()
        view(self.inbuf, ins, "Kn")[:] = Kn.ravel()
        from numeric.controllers import CORIOLIS_VELOCITIES

        if coriolis_velocity not in CORIOLIS_VELOCITIES:
            raise StateError(f"coriolis_velocity {coriolis_velocity!r} is not one of {CORIOLIS_VELOCITIES}")
        which = CORIOLIS_VELOCITIES.index("measured" if controller == "torque" else coriolis_velocity)
        view(self.inbuf, ins, "params")[:] = [k, period, float(which), float(resync and controller == "combined")]
        self.q_in, self.dq_in, self.dqc_in, self.dphi_in = (view(self.inbuf, ins, key) for key in ("q", "dq", "dqc", "dphi"))
        self.ref_in = self.inbuf[ins["r"][0] : ins["ddr"][0] + m]  # r, ṙ, r̈ side by side
        self.tau, self.dqc_next, self.e, self.x = (view(self.outbuf, outs, key) for key in ("tau", "dqc_next", "e", "x"))
        self.kappa_at = outs["kappa"][0]
        self.ptrs = (self.inbuf.ctypes.data, self.outbuf.ctypes.data)

    def reset(self, dq: Array) -> None:
        """Start the combined law's integrator at the measured q̇ (as CombinedController.reset)."""
        self.dqc_in[:] = dq

    def singular(self, kappa: float) -> SingularityError:
        """numeric.projectors' policy: κ(J W⁻¹ Jᵀ) above ``max_condition`` (or not positive) is singular."""
        return SingularityError(
            f"J W⁻¹ Jᵀ has condition number {kappa if kappa > 0 else math.inf:.3g}, above the limit {self.max_condition:.3g}: "
            f"J is (nearly) singular at q = {self.q_in.tolist()}",
            condition_number=float(kappa) if kappa > 0 else math.inf,
        )

    def fail(self, rc: int) -> Exception:
        if rc < 0:
            return RuntimeError(f"the generated {self.controller} law failed ({rc})")
        return StateError(f"input {rc - 1} of the generated law is not finite: q = {self.q_in}, dq = {self.dq_in}")


def generated_loop(plant: Plant, drv: GeneratedDriver, REF: Array, steps: int, rec: Recorder, rep: Repulsion) -> LoopOutcome:
    """Run ``steps`` periods with the generated law (see :class:`GeneratedDriver`).

    ``REF`` is (steps + 1, 6): r, ṙ, r̈ of each step side by side. The running figures live
    in locals while the loop runs (attribute updates cost as much as the arithmetic).
    """
    out = LoopOutcome()
    q, dq, dt, nv = plant.q, plant.dq, plant.dt, plant.nv
    fn, (ip, op) = drv.fn, drv.ptrs
    # Copies into the law's input go through memoryviews: about half the cost of NumPy's slice
    # assignment for a few doubles (each copy checks shape and that both sides are doubles).
    REF = np.ascontiguousarray(REF, dtype=np.float64)
    slots: list[Any] = [v.data for v in (drv.q_in, drv.dq_in, drv.dqc_in, drv.ref_in)]  # Any: not a Buffer to NumPy's stubs
    q_in, dq_in, dqc_in, ref_in = slots
    tau, dqc_next, e_out, x_out = drv.tau, drv.dqc_next, drv.e, drv.x
    torque_mode = drv.controller == "torque"
    pv = tau[:nv] if torque_mode else dqc_next[:nv]
    tau_t = tau[nv:]
    m = drv.m
    outbuf, kappa_at, max_kappa = drv.outbuf, drv.kappa_at, drv.max_condition
    zero_v = np.zeros(nv)
    actuation = plant.data.qfrc_actuator
    track = bool(plant.walls or plant.obstacles)
    every, sonar, sonar_every = rec.every, rep.active, rep.every
    hypot = math.hypot
    e_list = e_out.tolist  # two Python floats: a quarter of the cost of unpacking NumPy scalars
    step_plant = plant.stepper()
    sum_e = max_e = en = 0.0
    k = 0
    try:
        for k in range(steps):
            if sonar and k % sonar_every == 0:
                drv.dphi_in[:] = rep.update()
            q_in[:] = q
            dq_in[:] = dq
            ref_in[:] = REF[k]
            rc = fn(ip, op)
            if rc:
                raise drv.fail(rc)
            kappa = outbuf[kappa_at]
            if not 0.0 < kappa <= max_kappa:  # also NaN
                raise drv.singular(kappa)
            if not torque_mode:
                dqc_in[:] = dqc_next
            en = hypot(*e_list())
            sum_e += en
            if en > max_e:
                max_e = en
            if k % every == 0:
                rec.record(k * dt, q, dq, x_out, REF[k, :m], e_out, plant.force_magnitude, zero_v if torque_mode else pv,
                           actuation, drv.dphi_in)
            step_plant(pv, tau_t)
            if track:
                _track_force(out, plant)
        k = steps
    except DivergenceError as exc:
        out.diverged, out.error, out.stop_reason = True, exc, f"diverged: {exc}"
        k += 1  # the step that diverged was taken
    except (SingularityError, StateError) as exc:
        out.error = exc
        out.stop_reason = f"controller stopped at t = {k * dt:.4f} s: {type(exc).__name__}: {exc}"
    out.k_done, out.sum_e, out.max_e, out.last_e = k, sum_e, max_e, en
    return out
