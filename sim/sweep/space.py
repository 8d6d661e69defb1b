"""What a sweep runs: its dimensions, the runs they make, each run's id, and their checks.

A sweep varies options of :func:`sim.runner.run_scenario` (and the robot and controller) over
either a **grid** -- the Cartesian product of listed values -- or **samples**: ``N`` seeded
draws, uniform in ``[LO, HI]`` or, with a ``log:`` prefix, log-uniform (uniform in log LO ..
log HI, for scales such as ``mass_scale`` or a bandwidth, where 0.5 is as far from 1 as 2 is).
Integer options (``seed``, ``servo_delay_steps``, ``substeps``) are drawn as integers in
``[LO, HI]``, both ends included. Given both, each sample is run at every grid point (the same
draws at each point, so the points compare on common model errors).

Every run is checked before any is submitted (:func:`check_runs`): the options through
:func:`sim.scenarios.apply_options` and :func:`sim.run_limits.check_run` -- the very checks a
run starts with, without running it -- so a bad value is a :class:`ScenarioError` naming the
run, never a failure on a worker minutes later.

A run's id (:attr:`Run.run_id`) is a hash of everything that decides its result: scenario,
controller, the robot file's content hash and the options, typed (``kp=100`` and ``kp=100.0``
are one run). The table is keyed by it, so a restarted sweep knows which runs it already has.
"""

from __future__ import annotations

import hashlib
import itertools
import json
import math
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any, Iterable, Mapping, Sequence

import numpy as np

from symbolic.errors import ScenarioError, SweepError

if TYPE_CHECKING:  # pragma: no cover
    from symbolic.robot import RobotSpec

__all__ = [
    "IDENTITY",
    "Range",
    "Run",
    "SweepError",
    "check_runs",
    "option_kind",
    "parse_grid",
    "parse_value",
    "plan_runs",
    "sweepable_options",
]


#: Dimensions that are not scenario options but name what runs: they are columns of their own.
IDENTITY = ("controller", "robot")

#: Run options of :func:`sim.runner.run_scenario` a sweep may vary (``q0`` and
#: ``raise_on_divergence`` are not a sweep's business).
RUN_SWEEP_OPTIONS = ("mass_scale", "backend", "resync", "damping", "max_condition", "record_hz")

# Options whose values are not floats; every other sweepable option is a float.
_INTEGERS = frozenset({"substeps", "seed", "servo_delay_steps"})
_TEXTS = frozenset({"velocity_loops", "coriolis_velocity", "weight", "force_point", "backend", "controller", "robot"})
_FLAGS = frozenset({"servo_limits", "resync"})
#: Options that hold records (a reference, a servo, walls ...), set through their own scalar options.
STRUCTURED = frozenset({"reference", "arm_servo", "servo", "walls", "obstacles", "forces", "sonar", "offset"})

#: Largest number of runs one sweep may plan: far above a day's work on a cluster, far below a
#: list that would take the client's memory (a typo such as ``--samples 1e9``).
MAX_RUNS = 1_000_000


def sweepable_options() -> tuple[str, ...]:
    """Every name a sweep can vary: the robot, the controller, scalar scenario and run options."""
    from sim.scenarios import option_names

    return IDENTITY + tuple(n for n in option_names() if n not in STRUCTURED) + RUN_SWEEP_OPTIONS


def option_kind(name: str) -> type:
    """The Python type of an option's values: ``int``, ``str``, ``bool`` or ``float``."""
    if name in _INTEGERS:
        return int
    if name in _TEXTS:
        return str
    if name in _FLAGS:
        return bool
    return float


def _unknown(name: str) -> SweepError:
    return SweepError(f"{name!r} is not an option a sweep can vary; options: {', '.join(sweepable_options())}")


def parse_value(name: str, text: str) -> Any:
    """One value of option ``name`` from its text: ``"100"`` → 100.0 for ``kp``, ``"3"`` → 3 for ``seed``.

    Raises:
        SweepError: the text is not a value of the option's type (range checks come later).
    """
    kind = option_kind(name)
    text = text.strip()
    if kind is str:
        if not text:
            raise SweepError(f"{name}: an empty value")
        return text
    if kind is bool:
        if text.lower() in ("true", "yes", "1", "on"):
            return True
        if text.lower() in ("false", "no", "0", "off"):
            return False
        raise SweepError(f"{name} takes true or false, got {text!r}")
    try:
        value = int(text) if kind is int else float(text)
    except ValueError:
        what = "an integer" if kind is int else "a number"
        raise SweepError(f"{name} takes {what}, got {text!r}") from None
    return value


#: Most values one ``LO:HI:N`` grid dimension may spell.
MAX_SPACED = 10_000


def parse_grid(name: str, text: str) -> list[Any]:
    """A grid dimension's values from ``V1,V2,...``, ``LO:HI:N`` or ``log:LO:HI:N``.

    ``LO:HI:N`` is N evenly spaced values from LO to HI, both included; ``log:LO:HI:N`` N
    geometrically spaced ones (LO, HI > 0). For an integer option they must come out whole.

    Raises:
        SweepError: a value that is not one of the option's type, or a bad spacing.
    """
    kind = option_kind(name)
    spaced = kind in (int, float) and (text.startswith("log:") or (text.count(":") == 2 and "," not in text))
    if not spaced:
        return [parse_value(name, v) for v in text.split(",")]
    log = text.startswith("log:")
    parts = (text[4:] if log else text).split(":")
    try:
        low, high, count = float(parts[0]), float(parts[1]), int(parts[2])
    except (ValueError, IndexError):
        raise SweepError(f"--grid {name}={text}: spaced values are LO:HI:N or log:LO:HI:N (N an integer)") from None
    if len(parts) != 3:
        raise SweepError(f"--grid {name}={text}: spaced values are LO:HI:N or log:LO:HI:N (N an integer)")
    if not (math.isfinite(low) and math.isfinite(high) and low <= high and 1 <= count <= MAX_SPACED):
        raise SweepError(f"--grid {name}={text}: need finite LO <= HI and N from 1 to {MAX_SPACED}")
    if log and not low > 0:
        raise SweepError(f"--grid {name}={text}: a log spacing needs LO > 0")
    values = np.geomspace(low, high, count) if log else np.linspace(low, high, count)
    if kind is float:
        return [float(v) for v in values]
    if not all(abs(v - round(v)) < 1e-9 for v in values):
        raise SweepError(f"--grid {name}={text}: {name} takes integers, and this spacing gives fractions")
    return [int(round(v)) for v in values]


@dataclass(frozen=True)
class Range:
    """Where samples of one option are drawn: ``[low, high]``, uniformly or log-uniformly."""

    low: float
    high: float
    log: bool = False

    @staticmethod
    def parse(name: str, text: str) -> "Range":
        """``"LO:HI"`` or ``"log:LO:HI"`` for option ``name``.

        Raises:
            SweepError: not two finite numbers with LO < HI (LO > 0 on a log scale), or an
                option that takes no numbers.
        """
        kind = option_kind(name)
        if kind not in (int, float):
            raise SweepError(f"{name} takes {'text' if kind is str else 'true/false'}, which has no range; give its values with --grid")
        log = text.startswith("log:")
        parts = (text[4:] if log else text).split(":")
        try:
            low, high = (float(p) for p in parts)
        except ValueError:
            raise SweepError(f"the range of {name} must be LO:HI or log:LO:HI (two numbers), got {text!r}") from None
        if not (math.isfinite(low) and math.isfinite(high) and low < high):
            raise SweepError(f"the range of {name} must have finite LO < HI, got {text!r}")
        if log and not low > 0:
            raise SweepError(f"the log-uniform range of {name} needs LO > 0, got {text!r}")
        if kind is int and (low != int(low) or high != int(high)):
            raise SweepError(f"{name} takes integers: its range must be two integers, got {text!r}")
        return Range(low, high, log)

    def draw(self, rng: np.random.Generator, count: int, integer: bool) -> list[Any]:
        """``count`` draws; integers in ``[low, high]`` both included (rounded on a log scale)."""
        if self.log:
            values = np.exp(rng.uniform(math.log(self.low), math.log(self.high), count))
        elif integer:
            return [int(v) for v in rng.integers(int(self.low), int(self.high), count, endpoint=True)]
        else:
            values = rng.uniform(self.low, self.high, count)
        return [int(round(v)) for v in values] if integer else [float(v) for v in values]


@dataclass(frozen=True)
class Run:
    """One run of a sweep: ``run_scenario(scenario, controller, robot, **options)``.

    Attributes:
        scenario, controller, robot: as :func:`sim.runner.run_scenario` takes them (the robot
            as the user named it: a shipped robot's name or a file's path).
        options: the scenario and run options, as (name, value) pairs in the sweep's column order.
        robot_hash: the robot file's content hash (part of the id: an edited file is new runs).
    """

    scenario: str
    controller: str
    robot: str
    options: tuple[tuple[str, Any], ...]
    robot_hash: str = ""

    @property
    def run_id(self) -> str:
        """16 hex digits of SHA-256 over the run's scenario, controller, robot and typed options."""
        key = {"scenario": self.scenario, "controller": self.controller, "robot": self.robot,
               "robot_hash": self.robot_hash, "options": sorted(self.options)}
        return hashlib.sha256(json.dumps(key, sort_keys=True).encode()).hexdigest()[:16]

    @property
    def label(self) -> str:
        """``kp=100, kd=20`` (or the controller) for progress and messages."""
        return ", ".join(f"{k}={v:.4g}" if isinstance(v, float) else f"{k}={v}" for k, v in self.options) \
            or f"{self.scenario}/{self.controller}"


def _typed(name: str, value: Any) -> Any:
    """A value as the sweep keeps it: text parsed, integers of float options as floats (one run id)."""
    if isinstance(value, str) and option_kind(name) is not str:
        return parse_value(name, value)
    if option_kind(name) is float and isinstance(value, int) and not isinstance(value, bool):
        return float(value)
    if hasattr(value, "item"):  # a NumPy scalar from a notebook's linspace
        return value.item()
    return value


def _combinations(grid: Mapping[str, Sequence[Any]], ranges: Mapping[str, Range], samples: int | None,
                  seed: int) -> list[dict[str, Any]]:
    points = [dict(zip(grid, values)) for values in itertools.product(*grid.values())]
    if samples is None:
        return points
    rng = np.random.default_rng(seed)
    drawn = {name: r.draw(rng, samples, option_kind(name) is int) for name, r in ranges.items()}
    draws = [{name: drawn[name][i] for name in ranges} for i in range(samples)]
    return [{**point, **draw} for point in points for draw in draws]


def _checked_names(grid: Mapping[str, Sequence[Any]], ranges: Mapping[str, Range],
                   fixed: Mapping[str, Any]) -> None:
    known = set(sweepable_options())
    seen: dict[str, str] = {}
    for where, names in (("--grid", grid), ("--range", ranges), ("--set", fixed)):
        for name in names:
            if name not in known:
                raise _unknown(name)
            if name in seen:
                raise SweepError(f"{name} is given twice (by {seen[name]} and {where}); give each option once")
            seen[name] = where
    for name, values in grid.items():
        if len(values) == 0:
            raise SweepError(f"--grid {name}: no values; give NAME=V1,V2,...")


def plan_runs(scenario: str, controller: str | None, robot: str | None = None, *, grid: Mapping[str, Sequence[Any]] | None = None,
              ranges: Mapping[str, Range] | None = None, samples: int | None = None, seed: int = 0,
              fixed: Mapping[str, Any] | None = None) -> tuple[list[Run], tuple[str, ...]]:
    """The sweep's runs (duplicates removed, in grid order) and its option columns.

    Args:
        scenario: the scenario every run runs.
        controller: the controller, unless ``controller`` is a grid dimension.
        robot: the robot, unless ``robot`` is a grid dimension (default: ``paper``).
        grid: option → the values it takes (Cartesian product over the options).
        ranges: option → where its samples are drawn (needs ``samples``).
        samples: the number of draws (each run at every grid point).
        seed: seed of the draws.
        fixed: options every run gets (not dimensions: the same in every row).

    Returns:
        The runs and the option column names (dimensions, then fixed options; no identity).

    Raises:
        SweepError: an unknown or repeated option, samples without ranges or ranges without
            samples, a controller given twice or not at all, too many runs.
    """
    ranges = dict(ranges or {})
    _checked_names(grid or {}, ranges, fixed or {})
    grid = {k: [_typed(k, v) for v in values] for k, values in (grid or {}).items()}
    fixed = {k: _typed(k, v) for k, v in (fixed or {}).items()}
    if (samples is None) != (not ranges):
        raise SweepError("--samples N and --range NAME=LO:HI go together: give both or neither")
    if samples is not None and not 1 <= samples <= MAX_RUNS:
        raise SweepError(f"--samples must be an integer from 1 to {MAX_RUNS}, got {samples}")
    if not grid and not ranges:
        raise SweepError("nothing to sweep: give --grid NAME=V1,V2,... or --samples N --range NAME=LO:HI")
    for name in IDENTITY:
        given = {"controller": controller, "robot": robot}[name]
        if name in fixed:
            raise SweepError(f"give the {name} with --{name}, not --set")
        if name in grid and given is not None:
            raise SweepError(f"the {name} is both given (--{name} {given}) and swept (--grid {name}=...); give one")
    if controller is None and "controller" not in grid:
        raise SweepError("no controller: give --controller C or sweep it (--grid controller=torque,combined)")
    count = math.prod(len(v) for v in grid.values()) * (samples or 1)
    if count > MAX_RUNS:
        raise SweepError(f"the sweep has {count} runs; one sweep may have at most {MAX_RUNS}: split it")
    columns = tuple(n for n in (*grid, *ranges, *fixed) if n not in IDENTITY)
    runs: dict[str, Run] = {}
    for point in _combinations(grid, ranges, samples, seed):
        values = {**fixed, **point}
        options = tuple((name, values[name]) for name in columns)
        run = Run(scenario, str(values.get("controller", controller)), str(values.get("robot", robot or "paper")), options)
        runs.setdefault(run.run_id, run)
    return list(runs.values()), columns


def _robots(runs: Iterable[Run]) -> dict[str, "RobotSpec"]:
    from symbolic.robot import load_robot

    return {name: load_robot(name) for name in dict.fromkeys(r.robot for r in runs)}


def check_runs(runs: Sequence[Run]) -> list[Run]:
    """Every run checked as :func:`sim.runner.run_scenario` would before starting; runs with their robots' hashes.

    Each distinct scenario-option combination is checked once (a 100 × 100 grid over gains and
    mass scale is 10⁴ cheap record replacements, no model, no compiler).

    Raises:
        ScenarioError: the first bad run, named by its options, with the check's message.
        RobotFileError: a robot that cannot be loaded.
    """
    from sim.run_limits import check_run
    from sim.runner import RUN_OPTIONS
    from sim.scenarios import apply_options, check_controller, get_scenario

    robots = _robots(runs)
    scenarios = {name: get_scenario(name) for name in dict.fromkeys(r.scenario for r in runs)}
    for controller in dict.fromkeys(r.controller for r in runs):
        check_controller(controller)
    seen: set[tuple[Any, ...]] = set()
    checked = []
    for run in runs:
        spec = robots[run.robot]
        key = (run.scenario, run.robot, run.options)
        if key not in seen:
            seen.add(key)
            scenario_options = {k: v for k, v in run.options if k not in RUN_OPTIONS}
            run_options = {k: v for k, v in run.options if k in RUN_OPTIONS}
            try:
                sc = apply_options(scenarios[run.scenario], **scenario_options)
                check_run(sc, spec, run_options)
            except ScenarioError as exc:
                raise ScenarioError(f"run {run.label} ({run.controller} on {run.robot}): {exc}") from None
        checked.append(Run(run.scenario, run.controller, run.robot, run.options, spec.content_hash))
    return checked
