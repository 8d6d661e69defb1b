"""``report.md`` and ``claims.json``: the claims table, the thresholds, every run, the figures.

The report is written from computed results only (claims from :mod:`sim.claims`, sweeps from
:mod:`sim.sensitivity`, the linear analysis from :mod:`sim.analysis`). ``claims.json`` holds
the same numbers without wall-clock times, so two runs of the same reproduce give the same
file; the times are in the report.
"""

from __future__ import annotations

import json
import math
import platform
import re
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from .claims import THRESHOLDS, VERDICTS, ClaimResult
from .markdown import Numbering, cell, figure_list, table
from .plotting import Figure
from .report_sweeps import analysis_section, sensitivity_section
from .runset import QUICK_DURATION_S, RunFailure, Runs
from .scenario_figures import plot_scenario, scenario_figures

if TYPE_CHECKING:
    from .runner import SimResult

__all__ = ["FIGURES", "ReportInputs", "claims_json", "plot_scenario", "write_report"]

#: The figures' folder inside the output folder.
FIGURES = "figures"
#: A stop reason longer than this is cut in table cells; the whole of it is in the stops section.
STOP_CELL_CHARS = 120
#: A printed array (a state vector) in a table cell: a bracket of 20 or more characters of numbers.
_ARRAY = re.compile(r"\[[-+0-9.eEnaif\s,]{20,}\]")


@dataclass
class ReportInputs:
    """Everything a report is written from.

    ``figures`` are the sweeps' and the analysis's (their sections pick them by file name);
    ``scenario_figures`` the scenarios', ``None`` to have :func:`write_report` draw them.
    ``robot`` is the robot the runs used; ``left_out`` the scenarios it cannot run, with why.
    """

    runs: Runs
    walls: dict[str, float]
    claims: list[ClaimResult]
    sensitivity: dict[str, Any] | None
    analysis: dict[str, Any] | None
    quick: bool
    scenarios: tuple[str, ...]
    workers: int
    total_wall_s: float
    figures: list[Figure] = field(default_factory=list)
    scenario_figures: dict[str, list[Figure]] | None = None
    robot: str = "paper"
    left_out: dict[str, str] = field(default_factory=dict)


def _clean(value: Any) -> Any:
    if isinstance(value, dict):
        return {str(k): _clean(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_clean(v) for v in value]
    if isinstance(value, np.generic):
        value = value.item()
    if isinstance(value, float) and not math.isfinite(value):
        return None
    return value


def _run_json(r: "SimResult | RunFailure") -> dict[str, Any]:
    if isinstance(r, RunFailure):
        return {"error": r.error}
    out = r.to_json()
    for k in ("wall_s", "realtime_factor"):  # wall-clock: in the report, not here (determinism)
        out.pop(k, None)
    return out


def claims_json(inp: ReportInputs) -> dict[str, Any]:
    """The ``claims.json`` object."""
    counts = {v: sum(c.verdict == v for c in inp.claims) for v in VERDICTS}
    paper_runs = {k: _run_json(r) for k, r in inp.runs.items() if not k.startswith(("sensitivity/", "analysis/"))}
    return _clean({
        "quick": inp.quick,
        "robot": inp.robot,
        **({"left_out": inp.left_out} if inp.left_out else {}),
        "scenarios": list(inp.scenarios),
        "summary": counts,
        "thresholds": [{"name": t.name, "value": t.value, "unit": t.unit, "why": t.why} for t in THRESHOLDS],
        "claims": [c.to_json() for c in inp.claims],
        "runs": paper_runs,
        "sensitivity": inp.sensitivity,
        "analysis": inp.analysis,
    })


# ----------------------------------------------------------------------------- stop reasons
def _short_reason(reason: str) -> str:
    """A stop reason for a table cell: no state vectors (clauses holding arrays go), at most STOP_CELL_CHARS."""
    kept = [c for c in re.split(r";\s+", reason) if "[" not in c]
    text = "; ".join(kept) if kept else reason.split("[", 1)[0].rstrip(" :=,")
    text = re.sub(r"\[[^\]]*\]?", "[…]", text)
    return text if len(text) <= STOP_CELL_CHARS else text[: STOP_CELL_CHARS - 1].rstrip() + "…"


def _stop_cell(r: "SimResult") -> str:
    if not r.stop_reason:
        return ""
    short = _short_reason(r.stop_reason)
    return short if short == r.stop_reason else f"{short} ([in full](#stops))"


def _stops_section(inp: ReportInputs) -> list[str]:
    """Every early stop's whole reason (the state the plant reported), out of the tables."""
    stopped = [(k, r) for k, r in inp.runs.items() if not isinstance(r, RunFailure) and r.stop_reason
               and _short_reason(r.stop_reason) != r.stop_reason]
    if not stopped:
        return []
    lines = ['<a id="stops"></a>', "", "<details><summary>Why runs stopped, in full (with the state the plant reported)"
             "</summary>", ""]
    for k, r in stopped:
        lines += [f"`{k}`:", "", "```", str(r.stop_reason), "```", ""]
    return lines + ["</details>", ""]


# ----------------------------------------------------------------------------- once, referenced
@dataclass
class _Shared:
    """What several scenarios share, shown once: the paper's open values with our choices, the caveats."""

    choices: dict[tuple[str, str], list[str]]
    caveats: dict[str, list[str]]
    stops: dict[str, str] = field(default_factory=dict)

    @staticmethod
    def gather(inp: ReportInputs) -> "_Shared":
        """Every distinct choice and caveat of the report's scenarios (with who uses it), every long stop reason."""
        from .scenarios import SCENARIOS

        choices: dict[tuple[str, str], list[str]] = {}
        caveats: dict[str, list[str]] = {}
        for name in inp.scenarios:
            # The choices as the runs had them (a spatial robot's add to the scenario's own).
            run = next((r for k, r in inp.runs.items() if k.split("/")[0] == name and not isinstance(r, RunFailure)), None)
            sc_choices = SCENARIOS[name].choices if inp.robot == "paper" or run is None else run.scenario_record.choices
            for item in sc_choices.items():
                choices.setdefault(item, []).append(name)
            for note in _plausibility(inp, name):
                caveats.setdefault(note, []).append(name)
        stops = {r.stop_reason: _stop_cell(r) for k, r in inp.runs.items()
                 if not isinstance(r, RunFailure) and r.stop_reason}
        return _Shared(choices, caveats, {full: cut for full, cut in stops.items() if full != cut})

    def choice_ids(self, name: str) -> list[str]:
        """The rows of the choices table that scenario ``name`` uses."""
        return [f"C{i}" for i, names in enumerate(self.choices.values(), 1) if name in names]

    def caveat_link(self, note: str) -> str:
        """A Markdown link to the caveat ``note``."""
        i = list(self.caveats).index(note) + 1
        return f"[caveat {i}](#caveat-{i})"

    def refer(self, text: str) -> str:
        """``text`` with every caveat's words replaced by a link to it, and every long stop reason cut."""
        for note in self.caveats:
            text = text.replace(note, self.caveat_link(note))
        for full, cut in self.stops.items():
            text = text.replace(full, cut)
        return _ARRAY.sub("[…]", text)  # any state vector quoted some other way

    def section(self) -> list[str]:
        """The section that holds them: the choices (collapsed) and the numbered caveats."""
        lines = ['<a id="choices"></a>', "", "## What the paper leaves open, and what we chose", "",
                 "Each scenario's section names the rows it uses.", ""]
        lines += ["<details><summary>The choices (C1–C" + str(len(self.choices)) + ")</summary>", ""]
        lines += table(["", "value", "choice", "scenarios"],
                       [[f"C{i}", k, v, ", ".join(names)] for i, ((k, v), names) in enumerate(self.choices.items(), 1)])
        lines += ["</details>", ""]
        if self.caveats:
            lines += ['<a id="caveats"></a>', "", "**Physically implausible as written; run as written anyway.**", ""]
            for i, (note, names) in enumerate(self.caveats.items(), 1):
                lines += [f'{i}. <a id="caveat-{i}"></a>{note} ({", ".join(names)})']
            lines += [""]
        return lines


def _plausibility(inp: ReportInputs, name: str) -> list[str]:
    from .scenarios import SCENARIOS

    some = next((r for k, r in inp.runs.items() if k.split("/")[0] == name and not isinstance(r, RunFailure)), None)
    notes = list(some.plausibility) if some is not None else SCENARIOS[name].plausibility()
    if inp.robot != "paper":  # a robot's own remarks differ from run to run (its limits met): each named by its run
        own = SCENARIOS[name].plausibility()
        notes = own + [f"`{k}`: {n}" for k, r in inp.runs.items() if k.split("/")[0] == name and not isinstance(r, RunFailure)
                       for n in r.plausibility if n not in own]
    return notes


def _claims_section(inp: ReportInputs, shared: _Shared) -> list[str]:
    counts = {v: sum(c.verdict == v for c in inp.claims) for v in VERDICTS}
    lines = ["## The claims", "", ", ".join(f"**{n}** {v}" for v, n in counts.items()) + f" (of {len(inp.claims)}).", ""]
    # The margin (the threshold at which a verdict would flip) is in claims.json once sim.claims gives it.
    margins = [c.to_json().get("margin") for c in inp.claims]
    with_margin = any(m is not None for m in margins)
    rows = []
    for c, m in zip(inp.claims, margins):
        # The reason ends with the margin too (for claims.json); the table has it in its own column.
        reason = c.reason.replace(f" Margin: {m}.", "") if with_margin and m else c.reason
        rows.append([f"`{c.id}`", c.section, f"“{c.paper}”", figure_list(c.figures), f"**{c.verdict}**"]
                    + ([m] if with_margin else []) + [shared.refer(reason)])
    lines += table(["claim", "§", "the paper says", "our figures", "verdict"] + (["margin"] if with_margin else []) + ["why"],
                    rows)
    lines += ["### Thresholds", "", "Every comparison word of the table is one of these numbers:", ""]
    lines += table(["name", "value", "why"], [[f"`{t.name}`", f"{t.value:g} {t.unit}".strip(), t.why] for t in THRESHOLDS])
    lines += ["`same(a, b)`: |a − b| ≤ resolution or max/min ≤ `ABOUT_SAME_RATIO`; `larger(a, b)`: a > b and not same; "
              "`much_larger(a, b)`: a − b > resolution and a ≥ `MUCH_LARGER_RATIO` · b. Task errors use "
              "`ERROR_RESOLUTION_M` as the resolution; forces and travel none.", ""]
    return lines


def _scenario_section(inp: ReportInputs, root: Path, figs: dict[str, list[Figure]], shared: _Shared,
                      numbering: Numbering) -> list[str]:
    from .scenarios import SCENARIOS

    lines = ["## The scenarios", ""]
    for name in inp.scenarios:
        sc = SCENARIOS[name]
        lines += [f"### `{name}` (Section {sc.section})", "", f"The paper: {sc.paper}.", ""]
        keys = [k for k in inp.runs if k.split("/")[0] == name]
        notes = _plausibility(inp, name)
        if notes:
            lines += ["**Physically implausible as written; run as written anyway:** see "
                      + ", ".join(shared.caveat_link(n) for n in notes) + ".", ""]
        ids = shared.choice_ids(name)
        if ids:
            lines += [f"What the paper leaves open here and we chose: [{', '.join(ids)}](#choices).", ""]
        rows: list[list[Any]] = []
        for k in keys:
            r = inp.runs[k]
            if isinstance(r, RunFailure):
                rows.append([k, "failed: " + r.error] + [None] * 7)
                continue
            m = r.metrics
            rows.append([k, f"{m.duration_s:.4g}", 1e3 * m.aiae_m, 1e3 * m.max_error_m, 1e3 * m.final_error_m, m.max_force_n,
                         m.platform_travel_m, m.arm_displacement_rad, _stop_cell(r)])
        lines += table(["run", "simulated [s]", "AIAE [mm]", "max error [mm]", "final error [mm]", "max force [N]",
                         "platform travel [m]", "arm displacement [rad]", "stopped"], rows)
        lines += numbering.show(figs.get(name, []), root, name)
    return lines


def _runs_section(inp: ReportInputs) -> list[str]:
    rows = []
    for k, r in inp.runs.items():
        if isinstance(r, RunFailure):
            rows.append([k, None, inp.walls.get(k), None, None, "failed: " + r.error])
        else:
            rows.append([k, r.metrics.duration_s, inp.walls.get(k), r.realtime_factor, r.backend, _stop_cell(r)])
    lines = ["## Every run", "", f"{len(inp.runs)} runs on {inp.workers} worker process(es); wall time of the whole "
             f"reproduce {inp.total_wall_s:.1f} s.", ""]
    failures = [r for r in inp.runs.values() if isinstance(r, RunFailure)]
    for f in failures:
        lines += [f"<details><summary>{f.key} failed</summary>", "", "```", f.traceback, "```", "</details>", ""]
    return lines + table(["run", "simulated [s]", "wall [s]", "realtime factor", "law", "stopped / diverged"], rows)


def _robot_source(robot: str) -> str:
    """Where the robot's file is, as the report names it (the paper's as it always has)."""
    if robot == "paper":
        return "symbolic/robots/paper.toml"
    from symbolic.robot import load_robot

    spec = load_robot(robot)
    path = getattr(spec, "description_path", None)  # a spatial robot's URDF/MJCF
    desc = f"; description {Path(path).name}" if path else ""
    return f"{Path(spec.source).name}{desc}"


def _robot_lines(inp: ReportInputs) -> list[str]:
    """What differs on a robot other than the paper's: the scenarios left out, the sweeps, the slowed circles."""
    if inp.robot == "paper":
        return []
    lines = [f"> **Robot `{inp.robot}`**, not the paper's: the claims are judged on this robot's runs. The sensitivity "
             "sweeps and the linear analysis are the paper robot's and are not run here. Where a scenario's numbers are "
             "beyond a real arm, the robot runs it with the values and reasons of its choices marked *(spatial robots)*."]
    for name, why in inp.left_out.items():
        lines += [">", f"> Left out: `{name}`: {why}."]
    return lines + [""]


def write_report(inp: ReportInputs, out: Path) -> tuple[Path, Path]:
    """Write ``out/report.md``, ``out/claims.json`` and the scenarios' figures; returns the two files.

    The scenarios' figures are drawn here unless ``inp.scenario_figures`` has them already
    (:func:`sim.reproduce.reproduce` draws them first, so that its clock includes them).
    """
    import mujoco

    out.mkdir(parents=True, exist_ok=True)
    scen_figs = inp.scenario_figures
    if scen_figs is None:
        scen_figs = scenario_figures(inp.runs, inp.scenarios, out / FIGURES)
    sens_figs = [f for f in inp.figures if f.path.name.startswith("sensitivity")]
    an_figs = [f for f in inp.figures if f.path.name.startswith("analysis")]
    head = ["# combined-control reproduce: the paper's claims against MuJoCo", ""]
    if inp.quick:
        head += [f"> **QUICK RUN** (`--quick`): every run is capped at {QUICK_DURATION_S:g} s of simulated time and the sweeps "
                 "are thinned. The verdicts below are of these shortened runs, **not** of the paper's scenarios; run "
                 "`combined-control reproduce` without `--quick` for those.", ""]
    head += _robot_lines(inp)
    head += [f"Robot `{inp.robot}` ({_robot_source(inp.robot)}); scenarios {', '.join(f'`{s}`' for s in inp.scenarios)}; "
             f"Python {platform.python_version()}, MuJoCo {mujoco.__version__}; {len(inp.runs)} runs in "
             f"{inp.total_wall_s:.1f} s on {inp.workers} worker(s). Each scenario runs every controller the paper compares "
             "in it; the extra runs some claims need (`segment-force/fixed`: the same force with the platform held; "
             "`wall/combined/selection`: Eq. 21's weight) are named in those claims. Verdicts are computed from the runs; "
             "`claims.json` holds the same numbers.", ""]
    shared = _Shared.gather(inp)
    numbering = Numbering()
    body = head + _claims_section(inp, shared) + shared.section() + _scenario_section(inp, out, scen_figs, shared, numbering)
    if inp.sensitivity is not None:
        body += sensitivity_section(inp.sensitivity, out, sens_figs, numbering)
    if inp.analysis is not None:
        body += analysis_section(inp.analysis, out, an_figs, numbering)
    body += _runs_section(inp) + _stops_section(inp)
    report = out / "report.md"
    report.write_text("\n".join(body) + "\n", encoding="utf-8")
    cj = out / "claims.json"
    cj.write_text(json.dumps(claims_json(inp), indent=1, ensure_ascii=False) + "\n", encoding="utf-8")
    return report, cj
