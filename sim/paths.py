"""Output paths checked before a command's work starts: :func:`output_dir`, :func:`output_file`.

A command that writes (``derive --out``, ``reproduce --out``, ``simulate --plot``) checks its
path first, so that a path it cannot write is a named error with exit code 2 at once rather than
a ``NotADirectoryError`` after minutes of work. "Writable" is tried, not inferred from mode bits:
a temporary file is created and removed in the folder that would hold the output (mode bits say
nothing for root, ACLs or a read-only file system). Nothing else is created.
"""

from __future__ import annotations

import os
import tempfile
from pathlib import Path
from typing import Collection

from symbolic.errors import OutputPathError

__all__ = ["OutputPathError", "output_dir", "output_file"]


def _shown(path: Path) -> str:
    text = str(path)
    return text if len(text) <= 200 else text[:200] + "…"


def _is_dir(path: Path, flag: str, original: Path) -> bool | None:
    """True (a folder), False (something else), None (nothing there), or an OutputPathError."""
    try:
        if path.is_dir():
            return True
        return False if os.path.lexists(path) else None
    except (OSError, ValueError) as exc:  # a name too long, a NUL byte, a loop of links
        raise OutputPathError(f"{flag} {_shown(original)}: not a usable path ({exc})") from None


def _try_writing_in(folder: Path, flag: str, original: Path) -> None:
    try:
        with tempfile.TemporaryFile(dir=folder):
            pass
    except OSError as exc:
        raise OutputPathError(f"{flag} {_shown(original)}: cannot write in {_shown(folder)} ({exc.strerror or exc})") from None


def output_dir(path: "str | os.PathLike[str]", flag: str) -> Path:
    """``path`` as a folder a command can create (if missing) and write into.

    Args:
        path: the output folder.
        flag: how to name it in a message (``--out``).

    Returns:
        The path.

    Raises:
        OutputPathError: the path is a file, a part of it is a file, or the folder that exists
            (the path or its nearest existing ancestor) cannot be written in.
    """
    p = Path(path)
    if str(path) == "":
        raise OutputPathError(f"{flag}: an empty path; give a folder")
    state = _is_dir(p, flag, p)
    if state is False:
        raise OutputPathError(f"{flag} {_shown(p)} exists and is not a folder; give a folder (it is created if missing)")
    folder = p
    while state is None:
        if folder.parent == folder:
            break
        folder = folder.parent
        state = _is_dir(folder, flag, p)
    if state is False:
        raise OutputPathError(f"{flag} {_shown(p)}: {_shown(folder)} is a file, not a folder")
    _try_writing_in(folder, flag, p)
    return p


def output_file(path: "str | os.PathLike[str]", flag: str, suffixes: Collection[str] | None = None) -> Path:
    """``path`` as a file a command can write (created, or overwritten if it is a file).

    Args:
        path: the output file; its folder must exist.
        flag: how to name it in a message (``--plot``).
        suffixes: the file types the command can write (lower case, with the dot; ``""`` for none).

    Returns:
        The path.

    Raises:
        OutputPathError: the path is a folder, its folder is missing or cannot be written in,
            the file exists and cannot be written, or its suffix is not one of ``suffixes``.
    """
    p = Path(path)
    if str(path) == "":
        raise OutputPathError(f"{flag}: an empty path; give a file")
    state = _is_dir(p, flag, p)
    if state is True:
        raise OutputPathError(f"{flag} {_shown(p)} is a folder; give a file's path")
    if suffixes is not None and p.suffix.lower() not in suffixes:
        kinds = ", ".join(sorted(s for s in suffixes if s))
        raise OutputPathError(f"{flag} {_shown(p)}: cannot write a {p.suffix or 'suffix-less'} file; suffixes: {kinds}")
    parent = p.parent
    parent_state = _is_dir(parent, flag, p)
    if parent_state is not True:
        what = "does not exist" if parent_state is None else "is not a folder"
        raise OutputPathError(f"{flag} {_shown(p)}: its folder {_shown(parent)} {what}")
    if state is False:
        if not p.is_file():  # a FIFO would block the open below; a device is no plot
            raise OutputPathError(f"{flag} {_shown(p)} exists and is not a regular file")
        try:
            with open(p, "ab"):  # appends nothing: the file is unchanged
                pass
        except OSError as exc:
            raise OutputPathError(f"{flag} {_shown(p)}: cannot be written ({exc.strerror or exc})") from None
    else:
        _try_writing_in(parent, flag, p)
    return p
