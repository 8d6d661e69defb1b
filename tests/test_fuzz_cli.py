"""Fuzz the command line: any flags with any values end in exit code 2 with a message, or run.

``sim.cli.main`` is called in-process with drawn command lines (NaN, ±inf, −1, 1e308, 2⁷⁰,
strings of thousands of characters, paths below files or in folders nobody can write). The only
outcomes allowed are a usage or toolkit error (exit code 2 and a message on stderr) and a normal
completion; no Python exception may escape. The expensive work of every command is replaced by a
stub, reached only by input that passed every check: the simulation stub asserts independently
that the run it was asked for is bounded (steps, delay, finite values), so a check that let an
unbounded run through fails here, and nothing drawn can start a long simulation.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import pytest
from hypothesis import HealthCheck, event, example, given, settings
from hypothesis import strategies as st

import numeric
import numeric.checks
import numeric.derive_all
import sim.commands.bench
import sim.reproduce
import sim.runner
import sim.sweep
from sim.cli import main
from sim.commands.verify import MAX_SAMPLES, MAX_SPEED
from sim.run_limits import MAX_PHYSICS_STEPS, MAX_RUN_BYTES, run_bytes
from sim.runner import RUN_OPTIONS
from sim.scenarios import CONTROLLERS, SCENARIOS, apply_options, get_scenario
from symbolic.robot import load_robot

TMP = "@TMP@"  # replaced by the test's own folder (which holds a file named "file")
HUGE = str(2**70)
NASTY = ["nan", "-nan", "inf", "-inf", "-1", "0", "-0", "1e308", "-1e308", "1e-308", "5e-324", HUGE, "-" + HUGE,
         "9" * 5000, "x" * 10_000, "", " ", "1_000", "0x10", "1e9", "3"]
PATHS = ["/nonexistent/folder/p.png", "/etc/passwd/x", "/proc/x", "/", f"{TMP}", f"{TMP}/file", f"{TMP}/file/x",
         f"{TMP}/new/p.png", f"{TMP}/p.txt", "x" * 5000, ""]
ROBOTS = ["paper", "no-such-robot", "/etc/passwd", "/", f"{TMP}/file", "x" * 5000]

SIMULATE_NUMBERS = ["--duration", "--radius", "--period", "--laps", "--ramp", "--kp", "--kd", "--kn", "--velocity-kp",
                    "--k", "--rate", "--substeps", "--seed", "--reach", "--servo-bandwidth", "--servo-integral-ratio",
                    "--servo-delay", "--servo-command-rate", "--arm-servo-bandwidth", "--force", "--wall-stiffness",
                    "--sonar-noise", "--mass-scale", "--damping", "--max-condition", "--record-hz"]
SIMULATE_WORDS = {
    "--weight": ["inertia", "identity", "scaled", "selection", "heavy"],
    "--force-point": ["platform", "tool", "seg1", "seg4", "seg99", "seg" + "9" * 5000, "seg-1"],
    "--coriolis-velocity": ["measured", "commanded", "both"],
    "--velocity-loops": ["servo", "controller", "elsewhere"],
    "--backend": ["auto", "generated", "numpy", "fortran"],
}


class Reached(Exception):
    """A command's work was reached: its input passed every check."""


def _simulation(scenario: Any, controller: str, robot: Any = "paper", **options: Any) -> Any:
    """Stands for run_scenario: checks, without the checks under test, that the run is bounded."""
    for key, value in options.items():
        assert not isinstance(value, float) or math.isfinite(value), (key, value)
    sc = apply_options(get_scenario(scenario), **{k: v for k, v in options.items() if k not in RUN_OPTIONS})
    steps = sc.duration_s * sc.rate_hz
    assert 1 <= round(steps) and steps * sc.substeps <= MAX_PHYSICS_STEPS, (sc.duration_s, sc.rate_hz, sc.substeps)
    assert sc.servo.delay_steps <= steps and run_bytes(sc) <= MAX_RUN_BYTES
    record_hz = options.get("record_hz")
    assert record_hz is None or 0 < record_hz <= sc.rate_hz
    raise Reached


def _reproduce(out: Any, *, workers: int = 2, **kwargs: Any) -> Any:
    assert 1 <= workers <= 64 and (Path(out).is_dir() or not Path(out).exists()), (out, workers)
    raise Reached


def _run_checks(model: Any, weights: Any, samples: int, seed: int, speed: float) -> Any:
    assert 1 <= samples <= MAX_SAMPLES and seed >= 0 and 0 < speed <= MAX_SPEED
    raise Reached


class _Model:
    def __init__(self, robot: str) -> None:
        self.spec = load_robot(robot)  # the real reader: a bad --robot is its error


def _never(*args: Any, **kwargs: Any) -> Any:
    raise Reached


@pytest.fixture
def stubs(monkeypatch: pytest.MonkeyPatch, tmp_path: Path) -> Path:
    monkeypatch.setattr(sim.runner, "run_scenario", _simulation)
    monkeypatch.setattr(sim.reproduce, "reproduce", _reproduce)
    monkeypatch.setattr(numeric.derive_all, "derive_all", _never)
    monkeypatch.setattr(numeric, "load_model", _Model)
    monkeypatch.setattr(numeric.checks, "run_checks", _run_checks)
    monkeypatch.setattr(sim.commands.bench, "_section", lambda name: lambda spec: 0.0)
    monkeypatch.setattr(sim.sweep, "run_sweep", _never)  # after the command line is parsed into a request
    (tmp_path / "file").write_text("")
    return tmp_path


def _value(choices: list[str]) -> st.SearchStrategy[str]:
    return st.one_of(
        st.sampled_from(choices),
        st.floats(min_value=1e-3, max_value=1e3).map(lambda v: f"{v:.3g}"),  # values a run may take
        st.integers(min_value=0, max_value=50).map(str),
        st.floats(allow_nan=True, allow_infinity=True).map(repr),
        st.integers(min_value=-(2**80), max_value=2**80).map(str),
        st.text(max_size=12),
    )


def _flags(numbers: list[str], words: dict[str, list[str]]) -> st.SearchStrategy[list[str]]:
    worded = st.sampled_from(sorted(words)).flatmap(lambda flag: st.tuples(st.just(flag), _value(words[flag] + NASTY)))
    pair = st.one_of(st.tuples(st.sampled_from(numbers), _value(NASTY)), worded) if numbers else worded
    return st.lists(pair, max_size=5).map(lambda pairs: [item for p in pairs for item in p])


def _simulate() -> st.SearchStrategy[list[str]]:
    head = st.tuples(st.sampled_from([*SCENARIOS, "circle", "x" * 1000]), st.sampled_from([*CONTROLLERS, "pid"]))
    extra = st.lists(st.sampled_from([["--json"], ["--limits"], ["--robot", "paper"], ["--plot", "p.png"]]), max_size=2)
    return st.tuples(head, _flags(SIMULATE_NUMBERS, {**SIMULATE_WORDS, "--plot": PATHS, "--robot": ROBOTS}), extra).map(
        lambda t: ["simulate", "--scenario", t[0][0], "--controller", t[0][1], *t[1], *(x for e in t[2] for x in e)]
    )


def _verify() -> st.SearchStrategy[list[str]]:
    return _flags(["--speed", "--samples", "--lyapunov-states", "--seed"], {"--robot": ROBOTS}).map(
        lambda flags: ["verify", "--no-proofs", *flags])


def _reproduce_argv() -> st.SearchStrategy[list[str]]:
    return _flags(["--workers"], {"--out": PATHS, "--scenarios": ["wall", "wall,large-circle", ",", "nope", "x" * 1000]}).map(
        lambda flags: ["reproduce", "--quick", *flags])


def _derive() -> st.SearchStrategy[list[str]]:
    return _flags([], {"--out": PATHS, "--robot": ROBOTS}).map(lambda flags: ["derive", *flags])


def _bench() -> st.SearchStrategy[list[str]]:
    return _flags([], {"--robot": ROBOTS, "--only": ["derive_s", "model_eval_us", "nope"]}).map(lambda flags: ["bench", *flags])


def _sweep() -> st.SearchStrategy[list[str]]:
    dims = st.tuples(st.sampled_from(["kp", "duration", "servo-bandwidth", "seed", "controller", "nope", ""]),
                     st.sampled_from(["=", "", "=="]),
                     st.lists(_value(NASTY + ["1:2:3", "log:1:10:4", "0:1:" + HUGE, "torque,combined"]), min_size=1, max_size=3))
    item = dims.map(lambda d: d[0] + d[1] + ",".join(d[2]))
    flag = st.sampled_from(["--grid", "--range", "--set"])
    pairs = st.lists(st.tuples(flag, item), max_size=3).map(lambda ps: [x for p in ps for x in p])
    return st.tuples(pairs, _flags(["--samples", "--seed", "--workers"], {"--out": PATHS})).map(
        lambda t: ["sweep", "--scenario", "wall", *t[0], *t[1]])


# simulate has most flags and the only long work that a value can make longer: drawn most often.
COMMAND_LINES = st.one_of(_simulate(), _simulate(), _simulate(), _verify(), _reproduce_argv(), _derive(), _bench(), _sweep())

# The issue's cases, each of which once escaped as a raw exception, a hang or a silent acceptance.
CORPUS = [
    ["simulate", "--scenario", "small-circle", "--controller", "combined", "--duration", "1e9"],
    ["simulate", "--scenario", "small-circle", "--controller", "combined", "--rate", "1e9"],
    ["simulate", "--scenario", "small-circle", "--controller", "combined", "--substeps", HUGE],
    ["simulate", "--scenario", "small-circle", "--controller", "combined", "--servo-delay", HUGE],
    ["simulate", "--scenario", "small-circle", "--controller", "combined", "--ramp", "nan"],
    ["simulate", "--scenario", "small-circle", "--controller", "combined", "--ramp", "inf"],
    ["simulate", "--scenario", "small-circle", "--controller", "combined", "--record-hz", "-1"],
    ["simulate", "--scenario", "small-circle", "--controller", "combined", "--record-hz", "nan"],
    ["simulate", "--scenario", "small-circle", "--controller", "combined", "--plot", "/nonexistent/p.png"],
    ["verify", "--seed", "-1"],
    ["verify", "--speed", "1e308"],
    ["reproduce", "--out", "/etc/passwd/x"],
    ["reproduce", "--out", f"{TMP}/file"],
    ["derive", "--out", f"{TMP}/file"],
]


def _outcome(argv: list[str], tmp: Path, capsys: pytest.CaptureFixture[str]) -> str:
    argv = [a.replace(TMP, str(tmp)) for a in argv]
    code: int | str | None
    try:
        code = main(argv)
    except SystemExit as exc:  # argparse's usage errors
        code = exc.code
    except Reached:
        capsys.readouterr()
        return "reached"
    err = capsys.readouterr().err
    assert code in (0, 2), (argv, code, err)
    if code == 2:
        assert "error" in err, (argv, err)
    return "refused" if code else "completed"


@pytest.mark.parametrize("argv", CORPUS, ids=[" ".join(a[:1] + a[-2:])[:60] for a in CORPUS])
def test_each_case_of_the_issue_is_refused_before_the_work(
    stubs: Path, capsys: pytest.CaptureFixture[str], argv: list[str]
) -> None:
    assert _outcome(argv, stubs, capsys) == "refused"


@settings(max_examples=300, deadline=5000, suppress_health_check=[HealthCheck.function_scoped_fixture, HealthCheck.too_slow])
@given(argv=COMMAND_LINES)
@example(argv=["simulate", "--scenario", "wall", "--controller", "combined", "--duration", "0.5"])
@example(argv=["bench", "--only", "derive_s"])
def test_any_command_line_is_a_named_error_or_a_bounded_run(
    stubs: Path, capsys: pytest.CaptureFixture[str], argv: list[str]
) -> None:
    event(f"{argv[0]}: {_outcome(argv, stubs, capsys)}")
