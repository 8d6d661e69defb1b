"""The shared machinery of the proofs: steps, results, the exact zero test, the registry.

A proof is a claim of the paper (or one beyond it) with its assumptions and a list of steps,
each a computation the computer checked. The verdict is *computed* from the steps, never typed:

* a failed ``core`` step (the claim itself, as corrected) makes the verdict ``"refuted"``;
* a failed ``scope`` step (the paper's claim at the generality it is written in) makes it
  ``"does not hold as written"``;
* a failed ``notation`` step (the paper's formula as printed: a shape error, a sign, a wrong
  block) makes it ``"holds with correction"``;
* otherwise ``"holds"``.

Each proof also states the verdict it is expected to reach; a proof is ``ok`` when the two agree,
so a regression in the model, the weights or the algebra shows up as a proof that is not ok.
"""

from __future__ import annotations

import importlib
import time
from dataclasses import asdict, dataclass, field
from typing import Any, Callable

import sympy as sp

from .generic import RatMatrix, exact_number
from .trig_polynomials import NotPolynomial, TrigPolynomials

__all__ = [
    "KINDS",
    "PROOF_MODULES",
    "VERDICTS",
    "Context",
    "Proof",
    "ProofResult",
    "Recorder",
    "Step",
    "all_proofs",
    "check_zero",
    "decide",
    "max_abs",
    "run_all",
]

VERDICTS = ("holds", "holds with correction", "does not hold as written", "refuted")
KINDS = ("core", "scope", "notation")

PROOF_MODULES = (
    "eq05_06_identities",
    "eq11_closed_loop",
    "eq12_14_task_error",
    "eq15_16_null_space_error",
    "eq17_lyapunov",
    "eq18_19_end_effector_force",
    "eq20_21_selection_weight",
    "eq20_inertia_weight",
    "separation",
    "scaled_weight",
    "khatib_consistency",
    "skew_symmetry",
    "consistent_weights",
    "consistent_separation",
)


# ---------------------------------------------------------------------------------------------
# Deciding zero exactly


def _entry_is_zero(e: Any) -> bool:
    e = sp.sympify(e)
    if e.has(sp.Float):
        raise ValueError(f"floating point in an exact check: {e}")
    if e.is_number:
        return bool(sp.nsimplify(e) == 0) if not e.is_Rational else e == 0
    e = sp.expand(e)
    if e == 0:
        return True
    if e.has(sp.sin, sp.cos):
        e = _weierstrass(e)
    num, _ = sp.fraction(sp.together(e))
    return sp.expand(num) == 0


def _weierstrass(e: sp.Expr) -> sp.Expr:
    """Rewrite sin/cos of integer combinations of angles as rational functions of t = tan(q/2)."""
    from .exact import cis

    angles: set[sp.Symbol] = set()
    for atom in e.atoms(sp.sin, sp.cos):
        angles |= atom.args[0].free_symbols
    values = {}
    for a in angles:
        t = sp.Symbol(f"_t_{a}", real=True)
        values[a] = ((1 - t**2) / (1 + t**2), 2 * t / (1 + t**2))
    repl = {}
    for atom in e.atoms(sp.sin, sp.cos):
        c, s = cis(atom.args[0], values)
        repl[atom] = c if isinstance(atom, sp.cos) else s
    out = e.xreplace(repl)
    if out.free_symbols & angles:
        raise ValueError("an angle appears outside sin/cos; the Weierstrass test does not apply")
    return out


def _zero_polynomials(M: sp.MatrixBase) -> bool:
    """True when every entry is the zero polynomial in its sines, cosines and symbols.

    False means undecided (a Float, a number, an entry that is no such polynomial, or a nonzero
    polynomial, which may still vanish by sin² + cos² = 1): the entries then take the full test.
    """
    entries = [sp.sympify(e) for e in M]
    if all(e.is_number for e in entries) or any(e.has(sp.Float) for e in entries):
        return False
    try:
        R = TrigPolynomials(entries)
        return all(not R.poly(e) for e in entries)
    except NotPolynomial:
        return False


def check_zero(expr: Any) -> bool:
    """Decide exactly whether a matrix or scalar is zero.

    Generic symbolic matrices (:class:`~proofs.algebra.RatMatrix`) are zero when every numerator
    polynomial is. SymPy matrices of exact numbers (a robot at a rational state) are compared
    entry by entry. A symbolic SymPy matrix whose entries are zero as polynomials in their sines,
    cosines and symbols (:mod:`proofs.trig_polynomials`) is zero. Other SymPy expressions are
    expanded; what is left is brought over one denominator, and trigonometric terms are first rewritten as rational functions of the
    half-angle tangents, so the answer is exact, never a tolerance.
    """
    if isinstance(expr, RatMatrix):
        return expr.is_zero()
    if isinstance(expr, sp.MatrixBase):
        # A symbolic matrix first as polynomials (a fraction of expand's time on a robot's closed
        # forms); only a zero answer is taken from there.
        return _zero_polynomials(expr) or all(_entry_is_zero(e) for e in expr)
    return _entry_is_zero(expr)


def max_abs(M: Any) -> Any:
    """The largest absolute entry of an exact numeric matrix (a Rational)."""
    entries = list(M) if isinstance(M, sp.MatrixBase) else [M]
    return max((abs(exact_number(e)) for e in entries), default=sp.Integer(0))


def _residual_text(M: Any, zero: bool) -> str:
    if isinstance(M, RatMatrix):
        return "generic: " + ("every numerator is the zero polynomial" if zero else "a numerator is a nonzero polynomial")
    if isinstance(M, sp.MatrixBase) and all(e.is_number for e in M):
        r = max_abs(M)
        return f"max |entry| = {r}" + ("" if r == 0 else f" ≈ {float(r):.3e}")
    return "symbolic: " + ("every entry is identically zero" if zero else "an entry is not identically zero")


# ---------------------------------------------------------------------------------------------
# Steps, results, recorder


@dataclass
class Step:
    """One computer-checked step: what it shows, the SymPy check performed, and whether it passed.

    ``passed`` says whether the mathematical statement of the step is true (for a step that
    looks for a counterexample, whether the counterexample was found). ``kind`` is ``core``,
    ``scope`` or ``notation`` (see the module docstring); ``correction`` says, for a failed
    scope or notation step, what the paper should say instead.
    """

    description: str
    check: str
    passed: bool
    kind: str = "core"
    detail: str = ""
    correction: str = ""
    skipped: bool = False

    def to_dict(self) -> dict[str, Any]:
        return asdict(self)


@dataclass
class ProofResult:
    """The outcome of one proof."""

    name: str
    statement: str
    assumptions: list[str]
    steps: list[Step]
    verdict: str
    expected_verdict: str
    notes: list[str]
    robot: str
    seconds: float

    @property
    def ok(self) -> bool:
        return self.verdict == self.expected_verdict

    def to_dict(self) -> dict[str, Any]:
        d = asdict(self)
        d["ok"] = self.ok
        return d


def decide(steps: list[Step]) -> str:
    """The verdict the steps support (see the module docstring)."""
    live = [s for s in steps if not s.skipped]
    if not any(s.kind == "core" for s in live):
        return "refuted"  # nothing was established
    failed = {s.kind for s in live if not s.passed}
    if "core" in failed:
        return "refuted"
    if "scope" in failed:
        return "does not hold as written"
    if "notation" in failed:
        return "holds with correction"
    return "holds"


class Recorder:
    """Collects the steps and notes of one proof run."""

    def __init__(self) -> None:
        self.steps: list[Step] = []
        self.notes: list[str] = []

    def _add(self, step: Step) -> bool:
        if step.kind not in KINDS:
            raise ValueError(f"unknown step kind {step.kind!r}; use one of {KINDS}")
        self.steps.append(step)
        return step.passed

    def zero(self, description: str, residual: Any, check: str, kind: str = "core", correction: str = "") -> bool:
        """A step that passes when ``residual`` is exactly zero."""
        ok = check_zero(residual)
        return self._add(Step(description, check, ok, kind, _residual_text(residual, ok), "" if ok else correction))

    def nonzero(self, description: str, residual: Any, check: str, kind: str = "core") -> bool:
        """A step that passes when ``residual`` is exactly nonzero (a counterexample was found)."""
        ok = not check_zero(residual)
        return self._add(Step(description, check, ok, kind, _residual_text(residual, not ok)))

    def claim(self, description: str, passed: bool, check: str, kind: str = "core", detail: str = "",
              correction: str = "") -> bool:
        """A step whose outcome was decided by the caller (a sign, a rank, a shape)."""
        return self._add(Step(description, check, bool(passed), kind, detail, "" if passed else correction))

    def shapes(self, description: str, build: Callable[[], Any], check: str, correction: str) -> bool:
        """A notation step: does the paper's formula, as printed, even have consistent shapes?"""
        try:
            build()
        except (sp.ShapeError, ValueError, TypeError) as exc:
            return self._add(Step(description, check, False, "notation", f"{type(exc).__name__}: {exc}", correction))
        return self._add(Step(description, check, True, "notation", "shapes agree"))

    def skip(self, description: str, reason: str) -> None:
        self.steps.append(Step(description, "not run", True, "core", reason, skipped=True))

    def note(self, text: str) -> None:
        self.notes.append(text)


@dataclass(frozen=True)
class Context:
    """What a proof body may use: the robot the concrete steps are run on."""

    robot: Any = "paper"

    @property
    def robot_name(self) -> str:
        return self.robot if isinstance(self.robot, str) else getattr(self.robot, "name", str(self.robot))


@dataclass(frozen=True)
class Proof:
    """A claim with its assumptions, the body that checks it, and the verdict it should reach."""

    name: str
    statement: str
    assumptions: tuple[str, ...]
    expected_verdict: str
    body: Callable[[Recorder, Context], None] = field(repr=False)

    def __post_init__(self) -> None:
        if self.expected_verdict not in VERDICTS:
            raise ValueError(f"{self.name}: expected verdict {self.expected_verdict!r} is not one of {VERDICTS}")

    def prove(self, robot: Any = "paper") -> ProofResult:
        rec = Recorder()
        ctx = Context(robot)
        start = time.perf_counter()
        self.body(rec, ctx)
        return ProofResult(
            name=self.name,
            statement=self.statement,
            assumptions=list(self.assumptions),
            steps=rec.steps,
            verdict=decide(rec.steps),
            expected_verdict=self.expected_verdict,
            notes=rec.notes,
            robot=ctx.robot_name,
            seconds=time.perf_counter() - start,
        )


def all_proofs() -> list[Proof]:
    """Every registered proof, in the order of the paper."""
    return [importlib.import_module(f"proofs.{m}").PROOF for m in PROOF_MODULES]


def run_all(robot: Any = "paper") -> list[ProofResult]:
    """Run every proof; the concrete-robot steps use ``robot`` (a name, a path or a RobotSpec)."""
    return [p.prove(robot) for p in all_proofs()]
