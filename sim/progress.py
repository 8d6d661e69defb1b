"""Progress of long commands on stderr: counts, the last finished task and an ETA, as tasks finish.

One helper for every command that runs many tasks (``reproduce`` today; ``sweep``, ``verify``
and ``derive`` can use the same): the caller says how many tasks there are and calls
:meth:`Progress.done` whenever one finishes, in whatever order they finish. The bar is drawn
by tqdm on stderr, so stdout stays the command's result (a table, JSON).

Whether to draw is decided once, by :func:`wanted`: on when asked (``--progress``), off with
``--json`` unless asked, otherwise only when the stream is a terminal -- a log file or a pipe
gets no carriage-return noise.

The ETA can weigh tasks by a guessed cost (``work``): ``reproduce`` starts its longest runs
first, so counting runs alone would make the first minutes' estimate far too long.
"""

from __future__ import annotations

import shutil
import sys
from types import TracebackType
from typing import Any, TextIO

from tqdm import tqdm

__all__ = ["Progress", "wanted"]

#: tqdm's layout: the share of the work done, the bar, "12/80 runs, last: wall/torque", elapsed < ETA.
BAR_FORMAT = "{desc}: {percentage:3.0f}%|{bar:20}| {counts} [{elapsed}<{remaining}]"


class _CountingBar(tqdm):
    """A tqdm bar with one more field for :data:`BAR_FORMAT`, ``{counts}`` (tqdm's ``{postfix}`` adds a comma)."""

    counts = ""

    @property
    def format_dict(self) -> dict[str, Any]:
        return {**super().format_dict, "counts": self.counts}


def wanted(stream: TextIO | None = None, *, asked: bool | None = None, json: bool = False) -> bool:
    """Whether a command should draw progress on ``stream`` (default stderr).

    Args:
        stream: where progress would go.
        asked: ``True`` (``--progress``) forces it on, ``False`` off; ``None`` decides as below.
        json: the command prints JSON: no progress unless asked.

    Returns:
        ``asked`` if given; otherwise whether ``stream`` is a terminal and ``json`` is false.
    """
    if asked is not None:
        return asked
    s = sys.stderr if stream is None else stream
    isatty = getattr(s, "isatty", None)
    return not json and callable(isatty) and bool(isatty())


class Progress:
    """Counts and ETA of ``total`` tasks, updated as each one finishes.

    Use as a context manager; when ``enabled`` is false nothing is written and :meth:`done`
    only counts.

    Args:
        total: the number of tasks.
        desc: what is running ("reproduce").
        unit: what a task is called in the count ("runs").
        enabled: draw at all (see :func:`wanted`; default: :func:`wanted` on ``stream``).
        stream: where to draw (default stderr).
        work: the tasks' summed cost, when :meth:`done` is given each task's cost; the bar and
            the ETA then follow the cost done, the count still counts tasks.
    """

    def __init__(self, total: int, desc: str, *, unit: str = "tasks", enabled: bool | None = None,
                 stream: TextIO | None = None, work: float | None = None) -> None:
        self.total = total
        self.count = 0
        self.unit = unit
        self._stream = sys.stderr if stream is None else stream
        self._enabled = wanted(self._stream) if enabled is None else enabled
        self._bar: _CountingBar | None = None
        if self._enabled and total > 0:
            # mininterval 0: a task takes seconds, so every completion is worth drawing, and
            # tqdm's default 0.1 s throttle would drop the fast ones at the end. The size from
            # shutil: a terminal that reports 0 × 0 (script(1), some CI) gets 80 × 24, where tqdm's
            # own query would hide the bar as if it were below the bottom row.
            size = shutil.get_terminal_size()
            self._bar = _CountingBar(total=float(work) if work is not None else float(total), desc=desc,
                                     file=self._stream, bar_format=BAR_FORMAT, mininterval=0.0, miniters=1, leave=True,
                                     ncols=size.columns, nrows=size.lines)
            self._bar.counts = self._count_text()
            self._bar.refresh()

    def _count_text(self, label: str = "") -> str:
        text = f"{self.count}/{self.total} {self.unit}"
        return f"{text}, last: {label}" if label else text

    def done(self, label: str, work: float = 1.0) -> None:
        """One task finished (``label`` names it; ``work`` its cost, if the bar was given ``work``)."""
        self.count += 1
        if self._bar is not None:
            self._bar.counts = self._count_text(label)
            self._bar.update(work)

    def close(self) -> None:
        """Leave the final line on the stream (idempotent)."""
        if self._bar is not None:
            self._bar.close()
            self._bar = None

    def __enter__(self) -> "Progress":
        return self

    def __exit__(self, kind: type[BaseException] | None, exc: BaseException | None, tb: TracebackType | None) -> None:
        self.close()
