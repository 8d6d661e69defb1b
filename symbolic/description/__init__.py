"""URDF and MJCF descriptions: one kinematic tree (:class:`Description`) from either file type.

* URDF: our own parser (:mod:`.urdf`) on ``defusedxml``. URDF is small and fixed (links,
  joints, origins, inertials), so a strict reader of our own gives errors that name the link
  and the joint, keeps the file's exact rpy angles, never touches meshes, and stays independent
  of MuJoCo and Pinocchio, both of which serve as oracles on the same file.
* MJCF: MuJoCo's own compiler (:mod:`.mjcf`). MJCF has defaults classes, ``childclass``,
  frames, five ways to write an orientation, ``fromto``, inertias inferred from geoms; the
  library that defines the format is the only reader that gets all of it right.

Every file is refused unread when larger than :data:`MAX_DESCRIPTION_BYTES`, and parsed with
DTDs and entities forbidden before anything else reads it.
"""

from __future__ import annotations

import hashlib
from pathlib import Path

from ..errors import DescriptionError
from .tree import MODELLED_JOINTS, BodyNode, Description, Frame, JointNode

__all__ = [
    "MAX_DESCRIPTION_BYTES",
    "MODELLED_JOINTS",
    "BodyNode",
    "Description",
    "Frame",
    "JointNode",
    "read_description",
]

#: The largest description read (the PR2's URDF, among the largest there are, is 133 kB).
MAX_DESCRIPTION_BYTES = 16 << 20


def read_description(path: "str | Path") -> Description:
    """Read a URDF (``.urdf``) or an MJCF (``.xml``) file into its kinematic tree.

    Raises:
        DescriptionError: the file is missing, too large, not well-formed XML, of neither kind,
            or breaks a rule of its format (the message names the element and the rule).
    """
    path = Path(path)
    try:
        with path.open("rb") as f:
            data = f.read(MAX_DESCRIPTION_BYTES + 1)
    except OSError as exc:
        raise DescriptionError(f"description {str(path)!r} cannot be read: {exc.strerror or exc}") from None
    if len(data) > MAX_DESCRIPTION_BYTES:
        raise DescriptionError(
            f"description {str(path)!r} is larger than {MAX_DESCRIPTION_BYTES >> 20} MiB; "
            "a URDF or MJCF is at most a few hundred kilobytes (refused unread)"
        )
    digest = hashlib.sha256(data).hexdigest()
    suffix = path.suffix.lower()
    if suffix == ".urdf":
        from .urdf import read_urdf

        return read_urdf(path, data, digest)
    if suffix == ".xml":
        from .mjcf import read_mjcf

        return read_mjcf(path, data, digest)
    raise DescriptionError(
        f"description {str(path)!r}: unknown file type {suffix or '(none)'!r}; "
        "a description is a URDF (.urdf) or an MJCF (.xml)"
    )
