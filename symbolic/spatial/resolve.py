"""Where a robot file's ``description`` points: a path, ``example-robot-data:NAME`` or ``package://``.

* A path is relative to the robot file's folder (to the working folder for a robot table that
  was not read from a file).
* ``example-robot-data:NAME`` names a URDF the PyPI package ``example-robot-data`` ships
  (:data:`EXAMPLE_ROBOT_DATA`). When that package is installed its own file is read; otherwise
  the copy vendored under ``symbolic/robots/descriptions/example-robot-data`` (the same bytes,
  with their licences) where there is one, so the shipped robots need no 130 MB download.
* ``package://PKG/PATH`` resolves ``example-robot-data`` as above, and any other package through
  the folders of ``ROS_PACKAGE_PATH`` (a folder ``PKG`` holding a ``package.xml``), as ROS does.

Nothing here downloads; a name that cannot be resolved is a :class:`DescriptionError` that
says what was looked for where.
"""

from __future__ import annotations

import os
from importlib import metadata
from pathlib import Path

from ..errors import DescriptionError

__all__ = ["EXAMPLE_ROBOT_DATA", "VENDORED", "resolve_description"]

#: example-robot-data names -> the URDF's path inside the package's share folder.
EXAMPLE_ROBOT_DATA = {
    "panda": "robots/panda_description/urdf/panda.urdf",
    "panda_collision": "robots/panda_description/urdf/panda_collision.urdf",
    "ur3": "robots/ur_description/urdf/ur3_robot.urdf",
    "ur5": "robots/ur_description/urdf/ur5_robot.urdf",
    "ur10": "robots/ur_description/urdf/ur10_robot.urdf",
    "kinova": "robots/kinova_description/robots/kinova.urdf",
    "xarm7": "robots/xarm_description/urdf/xarm7.urdf",
    "z1": "robots/z1_description/urdf/z1.urdf",
    "tiago": "robots/tiago_description/robots/tiago.urdf",
    "tiago_no_hand": "robots/tiago_description/robots/tiago_no_hand.urdf",
    "pr2": "robots/pr2_description/urdf/pr2.urdf",
    "baxter": "robots/baxter_description/urdf/baxter.urdf",
    "double_pendulum": "robots/double_pendulum_description/urdf/double_pendulum.urdf",
}
#: The vendored copy of example-robot-data's share folder (a few URDFs and their licences).
VENDORED = Path(__file__).resolve().parent.parent / "robots" / "descriptions" / "example-robot-data"


def _installed_share() -> Path | None:
    """The share folder of an installed example-robot-data, or None."""
    try:
        dist = metadata.distribution("example-robot-data")
    except metadata.PackageNotFoundError:
        return None
    share = Path(str(dist.locate_file("cmeel.prefix/share/example-robot-data")))
    return share if share.is_dir() else None


def _example_robot_data(rel: str, what: str, source: str) -> Path:
    share = _installed_share()
    for root in ([share] if share is not None else []) + [VENDORED]:
        path = root / rel
        if path.is_file():
            return path
    vendored = sorted(k for k, v in EXAMPLE_ROBOT_DATA.items() if (VENDORED / v).is_file())
    raise DescriptionError(
        f"{source}: {what} is not in the vendored copy of example-robot-data (which holds {vendored}) and the "
        "example-robot-data package is not installed; install it with 'pip install example-robot-data', or point "
        "'description' at a URDF or MJCF file"
    )


def resolve_description(text: str, source: str) -> Path:
    """The file a robot file's ``description`` names (see the module docstring)."""
    if text.startswith("example-robot-data:"):
        name = text.split(":", 1)[1]
        if name not in EXAMPLE_ROBOT_DATA:
            raise DescriptionError(
                f"{source}: description {text!r}: example-robot-data has no robot {name!r} known here; "
                f"known: {sorted(EXAMPLE_ROBOT_DATA)} (or write 'package://example-robot-data/robots/...')"
            )
        return _example_robot_data(EXAMPLE_ROBOT_DATA[name], repr(text), source)
    if text.startswith("package://"):
        pkg, _, rel = text[len("package://") :].partition("/")
        if not pkg or not rel or ".." in Path(rel).parts:
            raise DescriptionError(f"{source}: description {text!r} must be package://PACKAGE/PATH (no '..')")
        if pkg == "example-robot-data":
            return _example_robot_data(rel, repr(text), source)
        searched = [p for p in os.environ.get("ROS_PACKAGE_PATH", "").split(os.pathsep) if p]
        for root in searched:
            cand = Path(root) / pkg
            if (cand / "package.xml").is_file() and (cand / rel).is_file():
                return cand / rel
        raise DescriptionError(
            f"{source}: description {text!r}: package {pkg!r} cannot be resolved; looked in ROS_PACKAGE_PATH "
            f"({searched or 'not set'}) for a folder {pkg!r} with a package.xml and {rel!r}"
        )
    folder = Path(source).parent if source not in ("<dict>", "") and not source.startswith("<") else Path.cwd()
    path = Path(text)
    path = path if path.is_absolute() else folder / path
    try:
        ok = path.is_file()
    except (OSError, ValueError) as exc:
        raise DescriptionError(f"{source}: description {text!r} cannot be opened: {exc}") from None
    if not ok:
        raise DescriptionError(
            f"{source}: description {text!r} does not exist (looked for {path}); give a URDF (.urdf) or MJCF (.xml) "
            "path relative to the robot file, 'example-robot-data:NAME' or 'package://PKG/PATH'"
        )
    return path
