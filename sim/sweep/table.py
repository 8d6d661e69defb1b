"""The sweep's table: one CSV row a run, appended and flushed as each run finishes.

Columns, in order: ``run_id``, ``scenario``, ``controller``, ``robot``; the sweep's options
(its dimensions, then its fixed options) with the values the run was given; then
:data:`RESULT_COLUMNS`, the same for every sweep: every figure of :class:`sim.metrics.Metrics`
(its ``duration_s``, the simulated time reached, as ``simulated_s``: a swept ``duration_s`` is
the time asked for), ``diverged``, ``completed``, ``stop_reason``, ``backend_used``,
``warnings`` (MuJoCo's, ``name=count;...``), ``wall_s`` (the control loop's wall time, as in
``simulate --json``), ``realtime_factor`` and ``run_wall_s`` (the whole run on its worker:
loading the robot and its generated law, building the plant, the loop, the metrics).

Floats are written exactly (``repr``: ``nan``, ``inf`` included), so a value read back is the
value computed; a missing value (``lost_track_at_s`` of a run that never lost track) is empty.

What makes the table safe to stop and restart (:class:`SweepTable`): a row is one line, written
whole and flushed before the next run is taken; a line cut by a kill (no newline at its end) is
dropped when the table is reopened and its run redone; a run id already in the table is never
written again; one sweep at a time may write a table (an exclusive ``flock``).
"""

from __future__ import annotations

import csv
import io
import math
import os
from dataclasses import asdict, dataclass, fields
from pathlib import Path
from types import TracebackType
from typing import TYPE_CHECKING, Any, Mapping, Sequence

from .space import Run, SweepError

if TYPE_CHECKING:  # pragma: no cover
    from sim.runner import SimResult

__all__ = ["IDENTITY_COLUMNS", "RESULT_COLUMNS", "SweepTable", "TableState", "columns_for", "read_rows",
           "read_table", "row_of"]

IDENTITY_COLUMNS = ("run_id", "scenario", "controller", "robot")


def _metric_columns() -> tuple[str, ...]:
    from sim.metrics import Metrics

    return tuple("simulated_s" if f.name == "duration_s" else f.name for f in fields(Metrics))


#: Result columns of every sweep (see the module docstring).
RESULT_COLUMNS = (*_metric_columns(), "diverged", "completed", "stop_reason", "backend_used", "warnings",
                  "wall_s", "realtime_factor", "run_wall_s")


def columns_for(options: Sequence[str]) -> tuple[str, ...]:
    """The table's columns for a sweep with these option columns.

    Raises:
        SweepError: an option named like a result column (none of today's options is).
    """
    clash = sorted(set(options) & set(RESULT_COLUMNS + IDENTITY_COLUMNS))
    if clash:
        raise SweepError(f"option {clash[0]!r} has the name of a result column; it cannot be a sweep column")
    return (*IDENTITY_COLUMNS, *options, *RESULT_COLUMNS)


def row_of(run: Run, result: "SimResult", run_wall_s: float) -> dict[str, Any]:
    """The table row of one finished run."""
    metrics = asdict(result.metrics)
    row: dict[str, Any] = {"run_id": run.run_id, "scenario": run.scenario, "controller": run.controller, "robot": run.robot}
    row.update(run.options)
    row["simulated_s"] = metrics.pop("duration_s")
    row.update(metrics)
    row.update({
        "diverged": result.diverged,
        "completed": result.stop_reason is None,
        "stop_reason": result.stop_reason,
        "backend_used": result.backend,
        "warnings": ";".join(f"{k}={v}" for k, v in sorted(result.warnings.items())),
        "wall_s": result.wall_s,
        "realtime_factor": result.realtime_factor,
        "run_wall_s": run_wall_s,
    })
    return row


def _cell(value: Any) -> str:
    """A value as CSV text: exact floats, empty for None, no line breaks (a row is one line)."""
    if value is None:
        return ""
    if hasattr(value, "item") and not isinstance(value, (str, bytes)):
        value = value.item()  # a NumPy scalar
    if isinstance(value, float):
        return repr(value) if math.isfinite(value) else str(value)
    return " ".join(str(value).splitlines())


def _line(values: Sequence[str]) -> bytes:
    buf = io.StringIO()
    csv.writer(buf, lineterminator="\n").writerow(values)
    return buf.getvalue().encode()


@dataclass(frozen=True)
class TableState:
    """What an existing table holds: the run ids of its whole rows and where they end (bytes)."""

    done: frozenset[str]
    rows: int
    valid_bytes: int
    exists: bool


def read_table(path: Path, columns: Sequence[str]) -> TableState:
    """Read a table this sweep would append to (no change to it).

    A table that does not exist, is empty or holds only part of a header line is new. A last
    line without its newline was cut while being written: it does not count.

    Raises:
        SweepError: the table's columns are not ``columns`` (a table of another sweep), or a
            row is malformed (not written by a sweep).
    """
    try:
        data = path.read_bytes()
    except FileNotFoundError:
        return TableState(frozenset(), 0, 0, False)
    except OSError as exc:
        raise SweepError(f"--out {path}: cannot be read ({exc.strerror or exc})") from None
    header = _line(list(columns))
    end = data.find(b"\n") + 1
    if end == 0:  # no whole header line: empty, or cut while its header was written
        if header.startswith(data):
            return TableState(frozenset(), 0, 0, True)
        end = len(data)
    if data[:end] != header:
        found = next(csv.reader([data[:end].decode(errors="replace")]), [])
        missing = [c for c in columns if c not in found]
        extra = [c for c in found if c not in columns]
        detail = "; ".join(s for s in (f"missing {', '.join(missing)}" if missing else "",
                                       f"not in this sweep: {', '.join(extra)}" if extra else "") if s) or "in another order"
        raise SweepError(f"--out {path} is the table of another sweep: its columns differ from this sweep's ({detail}); "
                         "give another --out, or move that table away to start afresh")
    done: set[str] = set()
    rows = 0
    whole = data.rfind(b"\n") + 1
    for number, fields_ in enumerate(csv.reader(io.StringIO(data[end:whole].decode())), start=2):
        if len(fields_) != len(columns):
            raise SweepError(f"--out {path}: line {number} has {len(fields_)} fields, not {len(columns)}: "
                             "not a table a sweep wrote; move it away or give another --out")
        done.add(fields_[0])
        rows += 1
    return TableState(frozenset(done), rows, whole, True)


def read_rows(path: Path) -> list[dict[str, str]]:
    """The whole rows of a table, as text (a last line cut by a kill is left out)."""
    data = path.read_bytes()
    return list(csv.DictReader(io.StringIO(data[: data.rfind(b"\n") + 1].decode())))


class SweepTable:
    """A table open for appending rows, locked against a second sweep writing it at once.

    Opening drops a cut last line; :meth:`append` writes a row unless its run id is there
    already and flushes it to the operating system at once, so a killed sweep loses no
    finished run.

    Args:
        path: the CSV file (created with its header if missing).
        columns: its columns (:func:`columns_for`).

    Raises:
        SweepError: another sweep holds the table, or its columns differ (:func:`read_table`).
    """

    def __init__(self, path: Path, columns: Sequence[str]) -> None:
        self.path = path
        self.columns = tuple(columns)
        self._file = open(path, "ab+")
        try:
            self._lock()
            state = read_table(path, self.columns)  # again, under the lock: another sweep may have written
            self._file.truncate(state.valid_bytes)
            self._file.seek(0, os.SEEK_END)
            if state.valid_bytes == 0:
                self._file.write(_line(self.columns))
                self._file.flush()
        except BaseException:
            self._file.close()
            raise
        self.done: set[str] = set(state.done)
        self.rows_before = state.rows
        self.written = 0

    def _lock(self) -> None:
        try:
            import fcntl
        except ImportError:  # pragma: no cover - not POSIX: no lock, one sweep per table is the user's care
            return
        try:
            fcntl.flock(self._file.fileno(), fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            raise SweepError(f"--out {self.path} is being written by another sweep; wait for it or give another --out") from None

    def append(self, row: Mapping[str, Any]) -> bool:
        """Write ``row`` (a mapping over :attr:`columns`) unless its run id is in the table; True if written."""
        run_id = str(row["run_id"])
        if run_id in self.done:
            return False
        self._file.write(_line([_cell(row.get(c)) for c in self.columns]))
        self._file.flush()
        self.done.add(run_id)
        self.written += 1
        return True

    def close(self) -> None:
        """Flush to disk and release the lock (idempotent)."""
        if not self._file.closed:
            self._file.flush()
            os.fsync(self._file.fileno())
            self._file.close()

    def __enter__(self) -> "SweepTable":
        return self

    def __exit__(self, kind: type[BaseException] | None, exc: BaseException | None, tb: TracebackType | None) -> None:
        self.close()
