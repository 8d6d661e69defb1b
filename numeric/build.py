"""Where generated code lives, how it is written, and how it is compiled.

* Shipped robots: their generated code is committed in ``numeric/generated/<name>/``.
* Any other robot file: generated on first use into the cache,
  ``$COMBINED_CONTROL_CACHE`` or ``~/.cache/combined-control``, in a folder keyed by the robot
  file's content hash.
* Shared libraries are never committed: they are compiled into the cache, keyed by the hash
  of the C source itself, so an edited source can never meet a stale library.
"""

from __future__ import annotations

import hashlib
import os
import shutil
import subprocess
import tempfile
from dataclasses import dataclass
from pathlib import Path

from symbolic.codegen import model_c_source, model_numpy_source, read_banner_hash
from symbolic.errors import CompilerError, GeneratedCodeMismatchError
from symbolic.model import derive
from symbolic.robot import ROBOTS_DIR, RobotSpec

__all__ = [
    "C_FILE",
    "Compilation",
    "GENERATED_DIR",
    "PY_FILE",
    "CFLAGS",
    "cache_root",
    "compile_shared",
    "find_compiler",
    "generate",
    "generated_dir_for",
    "shared_library",
]

GENERATED_DIR = Path(__file__).resolve().parent / "generated"
C_FILE = "model.c"
PY_FILE = "model_numpy.py"
# -O3 without -ffast-math: the generated code must give the same doubles as the model it is
# cross-validated against, and fast-math would let the compiler reassociate sums.
CFLAGS = ("-O3", "-shared", "-fPIC", "-std=c99")


def cache_root() -> Path:
    """The cache folder (``$COMBINED_CONTROL_CACHE``, else ``~/.cache/combined-control``)."""
    env = os.environ.get("COMBINED_CONTROL_CACHE")
    return Path(env) if env else Path.home() / ".cache" / "combined-control"


def is_shipped(spec: RobotSpec) -> bool:
    """True when ``spec`` was read from a robot file that ships with the toolkit."""
    # Only the file itself counts: a robot derived from a shipped one (scaled masses, a
    # source such as "…/paper.toml (masses x1.2)") is a robot of its own, with its own code.
    try:
        path = Path(spec.source)
        return path.is_file() and path.resolve().parent == ROBOTS_DIR.resolve()
    except (OSError, ValueError):
        return False


def generated_dir_for(spec: RobotSpec) -> Path:
    """Where the generated code of ``spec`` is (or will be) found."""
    if is_shipped(spec):
        return GENERATED_DIR / Path(spec.source).stem
    return cache_root() / "models" / f"{spec.content_hash[:16]}"


def _atomic_write(path: Path, text: str) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.")
    with os.fdopen(fd, "w", encoding="utf-8") as f:
        f.write(text)
    os.replace(tmp, path)


@dataclass(frozen=True)
class Generated:
    """Paths of a robot's generated files."""

    c_file: Path
    py_file: Path


def generate(spec: RobotSpec, out: Path, *, c: bool = True, numpy: bool = True, cache: bool = True) -> Generated:
    """Derive ``spec`` and write its generated C and/or NumPy code into ``out``.

    ``cache=False`` derives from nothing instead of reusing an earlier derivation.
    """
    c_path, py_path = out / C_FILE, out / PY_FILE
    if c:
        _atomic_write(c_path, model_c_source(derive(spec, "casadi", cache=cache)))
    if numpy:
        _atomic_write(py_path, model_numpy_source(derive(spec, "sympy", cache=cache)))
    return Generated(c_path, py_path)


def check_banner(path: Path, spec: RobotSpec) -> None:
    """Raise :class:`GeneratedCodeMismatchError` unless ``path`` was generated from ``spec``."""
    text = path.read_text(encoding="utf-8")
    found = read_banner_hash(text)
    if found != spec.content_hash:
        what = "has no combined-control banner" if found is None else f"was generated from a robot with content hash {found[:16]}…"
        raise GeneratedCodeMismatchError(
            f"{path} {what}, but robot file {spec.source} has content hash {spec.content_hash[:16]}…; "
            f"regenerate it with `combined-control derive --robot {spec.source} --out {path.parent}`"
        )


def ensure_generated(spec: RobotSpec, which: str) -> Path:
    """The checked path of the generated ``which`` ("c" or "numpy") file, generating it if absent.

    Committed code of a shipped robot is never regenerated behind the user's back: a
    mismatch is an error.
    """
    folder = generated_dir_for(spec)
    path = folder / (C_FILE if which == "c" else PY_FILE)
    if not path.exists():
        if is_shipped(spec):
            raise GeneratedCodeMismatchError(
                f"{path} is missing for shipped robot {spec.name!r}; regenerate with "
                f"`combined-control derive --robot {spec.name} --out {folder}`"
            )
        generate(spec, folder, c=which == "c", numpy=which == "numpy")
    check_banner(path, spec)
    return path


def find_compiler() -> str | None:
    """The C compiler to use: ``$CC``, else cc, gcc or clang on the PATH; None if none."""
    for name in filter(None, (os.environ.get("CC"), "cc", "gcc", "clang")):
        path = shutil.which(name)
        if path:
            return path
    return None


@dataclass
class Compilation:
    """A running compiler process that writes ``target`` once :meth:`wait` succeeds."""

    process: subprocess.Popen[bytes]
    tmp: Path
    target: Path
    command: list[str]

    def wait(self) -> Path:
        """Wait for the compiler; move the library into place or raise :class:`CompilerError`."""
        _, err = self.process.communicate()
        if self.process.returncode != 0:
            self.tmp.unlink(missing_ok=True)
            raise CompilerError(
                f"`{' '.join(self.command)}` failed ({self.process.returncode}):\n{err.decode(errors='replace')[-2000:]}"
            )
        os.replace(self.tmp, self.target)
        return self.target


def compile_shared(c_file: Path, so_file: Path) -> Compilation:
    """Start compiling ``c_file`` into ``so_file`` (atomically) and return without waiting.

    Not waited for so that derivation can overlap the compiler (see
    :func:`numeric.derive_all.derive_all`); call :meth:`Compilation.wait` on the result.
    """
    cc = find_compiler()
    if cc is None:
        raise CompilerError(
            "no C compiler found ($CC, cc, gcc, clang); install gcc, or use load_model(..., backend='numpy')"
        )
    so_file.parent.mkdir(parents=True, exist_ok=True)
    tmp = so_file.with_name(f".{so_file.name}.{os.getpid()}.tmp")
    cmd = [cc, *CFLAGS, "-o", str(tmp), str(c_file), "-lm"]
    process = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE)
    return Compilation(process, tmp, so_file, cmd)


def library_path(c_file: Path) -> Path:
    """Where the compiled library of ``c_file`` lives in the cache (keyed by source and flags)."""
    digest = hashlib.sha256(c_file.read_bytes() + " ".join(CFLAGS).encode()).hexdigest()
    return cache_root() / "lib" / f"{digest[:32]}.so"


def shared_library(c_file: Path) -> Path:
    """The compiled library of ``c_file`` in the cache, compiling it once."""
    so_file = library_path(c_file)
    if not so_file.exists():
        compile_shared(c_file, so_file).wait()
    return so_file
