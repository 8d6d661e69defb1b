"""Markdown pieces of the report: table cells, tables, figures with numbered captions."""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

from .plotting import Figure

__all__ = ["Numbering", "cell", "figure_list", "table"]


def cell(x: Any) -> str:
    """A table cell: – for nothing and non-finite numbers, 4 significant digits, ``|`` escaped, one line."""
    if x is None:
        return "–"
    if isinstance(x, bool):
        return "yes" if x else "no"
    if isinstance(x, float):
        return "–" if not math.isfinite(x) else f"{x:.4g}"
    return str(x).replace("|", "\\|").replace("\n", " ")


def figure_list(figs: dict[str, Any]) -> str:
    """A claim's figures in one cell: ``name: value; …``."""
    return "; ".join(f"{k}: {cell(v)}" for k, v in figs.items())


def table(head: list[str], rows: list[list[Any]]) -> list[str]:
    """A Markdown table (its lines, then a blank one)."""
    out = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    out += ["| " + " | ".join(cell(c) for c in row) + " |" for row in rows]
    return out + [""]


class Numbering:
    """Figure numbers in the order the report shows them."""

    def __init__(self) -> None:
        self.count = 0

    def show(self, figs: list[Figure], root: Path, alt: str) -> list[str]:
        """Each figure, then its caption as a paragraph of its own."""
        out = []
        for f in figs:
            self.count += 1
            out += [f"![{alt}]({f.path.relative_to(root).as_posix()})", "", f"**Figure {self.count}.** {f.caption}", ""]
        return out
