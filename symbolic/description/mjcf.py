"""MJCF descriptions, read by MuJoCo's own compiler.

MJCF's defaults classes, ``childclass``, ``<frame>``, five ways of writing an orientation, degree
or radian, ``fromto`` and inertias inferred from geoms are all MuJoCo's to interpret, so the
file is compiled by MuJoCo and the compiled ``mjModel`` is read into a :class:`Description`.
Before MuJoCo sees anything, the file and every ``<include>`` (each within the description's
own folder, each at most :data:`MAX_DESCRIPTION_BYTES`) pass ``defusedxml`` with DTDs forbidden;
MuJoCo then parses exactly those bytes. Plugins (native code) are refused.

Meshes, height fields, textures and skins do not shape the kinematic tree: one whose file is
missing is dropped with the geoms that use it, unless a body's inertia would be computed from
it. Names MuJoCo leaves empty are made up: ``body<id>``, ``joint<id>``, ``site<id>``,
``equality<id>`` (MuJoCo's compiled ids).

MuJoCo's compiled ``body_pos``/``body_quat`` is the body's pose at ``qpos0``, where each hinge
and slide sits at its ``ref``, and its joints move the body by ``q - qpos0``: the convention of
:mod:`.tree` as it stands, with ``ref`` = ``qpos0``. Inertial frames and sites within 1e-6 of
their body's (or a site of the inertial) frame are snapped onto it, as MuJoCo's kinematics
does, so that the description is the model MuJoCo simulates.
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any
from xml.etree.ElementTree import Element, ParseError

import defusedxml
import defusedxml.ElementTree as SafeET
import mujoco
import numpy as np

from ..errors import DescriptionError
from .tree import BodyNode, Description, Frame, JointNode, Mat3, Quat, Vec3, rotation_from_quat

__all__ = ["read_mjcf"]

#: MuJoCo's joint types under the names of :class:`~.tree.JointNode`.
JOINT_TYPES = {
    mujoco.mjtJoint.mjJNT_HINGE: "revolute",
    mujoco.mjtJoint.mjJNT_SLIDE: "prismatic",
    mujoco.mjtJoint.mjJNT_FREE: "free",
    mujoco.mjtJoint.mjJNT_BALL: "ball",
}
#: Equality constraints that close a kinematic loop (flex and distance ones do not).
_EQ = mujoco.mjtEq
CLOSING_EQUALITIES = (_EQ.mjEQ_CONNECT, _EQ.mjEQ_WELD, _EQ.mjEQ_JOINT, _EQ.mjEQ_TENDON)
#: At most this many ``<include>`` elements in one description (all its files together).
MAX_INCLUDES = 256


def read_mjcf(path: Path, data: bytes, digest: str) -> Description:
    """Compile an MJCF with MuJoCo and read its kinematic tree.

    Args:
        path: the file (its folder bounds every ``<include>`` and holds the assets).
        data: the file's bytes, already read within the size limit.
        digest: SHA-256 of ``data``.

    Returns:
        The bodies of the compiled model (the world body left out), kind ``"mjcf"``.

    Raises:
        DescriptionError: malformed XML, a DTD or entity, a root other than ``<mujoco>``, an
            include outside the folder, a plugin, a missing mesh an inertia needs, or any
            error of MuJoCo's parser or compiler (its message quoted).
    """
    where = f"MJCF {str(path)!r}"
    root = _parse(data, where)
    if root.tag != "mujoco":
        hint = "; a URDF must be named .urdf" if root.tag == "robot" else ""
        raise DescriptionError(f"{where}: root element is <{root.tag}>, not <mujoco>{hint}")
    folder = path.resolve().parent
    includes: dict[str, bytes] = {}
    _check_files(root, path.resolve(), folder, where, includes, [path.resolve()], [len(data), 0])
    try:
        text = data.decode("utf-8-sig")
    except UnicodeDecodeError as exc:
        raise DescriptionError(f"{where}: not UTF-8 (byte {exc.start}); MuJoCo reads UTF-8 only") from None
    try:
        spec = mujoco.MjSpec.from_string(text, include=includes)
    except ValueError as exc:
        raise DescriptionError(f"{where}: MuJoCo cannot parse it: {exc}") from None
    spec.modelfiledir = str(folder) + os.sep  # assets resolve as if MuJoCo had opened the file
    _drop_missing_assets(spec, folder, where)
    try:
        model = spec.compile()
    except ValueError as exc:
        raise DescriptionError(f"{where}: MuJoCo cannot compile it: {exc}") from None
    return _description(model, str(path), digest)


def _parse(data: bytes, where: str) -> Element:
    """The XML tree, by defusedxml with DTDs forbidden."""
    try:
        return SafeET.fromstring(data, forbid_dtd=True)
    except ParseError as exc:
        line, column = exc.position
        raise DescriptionError(f"{where}: not well-formed XML at line {line}, column {column}: {exc}") from None
    except defusedxml.DefusedXmlException as exc:
        at = data.find(b"<!DOCTYPE")
        lines = data.count(b"\n", 0, at) + 1
        at_line = f" at line {lines}" if at >= 0 else ""
        raise DescriptionError(f"{where}: DTDs and entities are refused{at_line} (untrusted XML): {exc}") from None


def _check_files(
    tree: Element, file: Path, folder: Path, where: str, includes: dict[str, bytes],
    stack: list[Path], budget: list[int],
) -> None:
    """Refuse plugins and sub-models; check and read every include, recursively, into ``includes``.

    MuJoCo resolves an include first against the main file's folder, then against the including
    file's; the first that exists is the one read. ``budget`` holds the bytes and the includes
    read so far.
    """
    from . import MAX_DESCRIPTION_BYTES

    for element in tree.iter():
        if element.tag in ("extension", "plugin"):
            raise DescriptionError(f"{where}: <{element.tag}> in {file.name}: MuJoCo plugins are not supported")
    for asset in tree.iter("asset"):
        if asset.find("model") is not None:
            raise DescriptionError(f"{where}: <asset><model> in {file.name} is not supported; use <include>")
    for element in tree.iter("include"):
        name = element.get("file") or ""
        budget[1] += 1
        if budget[1] > MAX_INCLUDES:
            raise DescriptionError(f"{where}: more than {MAX_INCLUDES} <include> elements")
        if not name or os.path.isabs(name) or Path(name).is_absolute() or "\0" in name:
            raise DescriptionError(f"{where}: <include file={name!r}> in {file.name}: a relative path is required")
        candidates = [(folder / name), (file.parent / name)]
        found = next((c for c in candidates if c.exists()), None)
        if found is None:
            raise DescriptionError(f"{where}: <include file={name!r}> in {file.name}: no such file")
        target = found.resolve()
        if not target.is_relative_to(folder):
            raise DescriptionError(
                f"{where}: <include file={name!r}> in {file.name} resolves to {str(target)!r}, "
                f"outside the description's folder {str(folder)!r}"
            )
        if target in stack:
            raise DescriptionError(f"{where}: <include file={name!r}> in {file.name} includes itself")
        try:
            with target.open("rb") as f:
                data = f.read(MAX_DESCRIPTION_BYTES + 1)
        except OSError as exc:
            raise DescriptionError(f"{where}: <include file={name!r}> cannot be read: {exc.strerror or exc}") from None
        budget[0] += len(data)
        if budget[0] > MAX_DESCRIPTION_BYTES:
            raise DescriptionError(f"{where}: with its includes larger than {MAX_DESCRIPTION_BYTES >> 20} MiB")
        if includes.setdefault(name, data) != data:
            raise DescriptionError(f"{where}: <include file={name!r}> names two different files")
        sub = _parse(data, f"{where}, included {name!r}")
        if sub.tag != "mujoco":
            raise DescriptionError(f"{where}: included {name!r} has root <{sub.tag}>, not <mujoco>")
        _check_files(sub, target, folder, where, includes, [*stack, target], budget)


def _asset_path(folder: Path, subdir: str, file: str, strip: bool) -> Path:
    """Where MuJoCo looks for an asset file: ``file``, under ``subdir``, under the model's folder."""
    if strip:
        file = file.replace("\\", "/").rsplit("/", 1)[-1]
    base = Path(subdir)
    return Path(file) if Path(file).is_absolute() else (base if base.is_absolute() else folder / base) / file


def _drop_missing_assets(spec: mujoco.MjSpec, folder: Path, where: str) -> None:
    """Delete meshes, hfields, textures and skins whose file is missing, and the geoms using them.

    Raises:
        DescriptionError: a body's inertia would be computed from a dropped mesh or hfield
            (no explicit ``<inertial>`` and ``inertiafromgeom`` auto, or ``inertiafromgeom``
            true), from a geom in ``inertiagrouprange``.
    """
    strip = bool(spec.strippath)
    fromgeom = spec.compiler.inertiafromgeom
    low, high = spec.compiler.inertiagrouprange
    needs: dict[str, list[str]] = {}  # body -> the missing assets its inertia is computed from
    for kind, assets, attribute in (("mesh", spec.meshes, "meshname"), ("hfield", spec.hfields, "hfieldname")):
        for asset in list(assets):
            if not asset.file:
                continue
            file = _asset_path(folder, asset.compiler.meshdir, asset.file, strip)
            if file.exists():
                continue
            users = [g for g in spec.geoms if getattr(g, attribute) == asset.name]
            for geom in users:
                body = geom.parent
                needed = fromgeom == mujoco.mjtInertiaFromGeom.mjINERTIAFROMGEOM_TRUE or (
                    fromgeom == mujoco.mjtInertiaFromGeom.mjINERTIAFROMGEOM_AUTO and not body.explicitinertial
                )
                if needed and low <= geom.group <= high and body is not spec.worldbody:
                    needs.setdefault(body.name or "(unnamed)", []).append(f"{kind} {asset.name!r} ({str(file)!r})")
            for geom in users:
                spec.delete(geom)
            spec.delete(asset)
    if needs:
        listed = "; ".join(f"body {b!r} from {', '.join(sorted(set(a)))}" for b, a in needs.items())
        raise DescriptionError(
            f"{where}: {len(needs)} bod{'y' if len(needs) == 1 else 'ies'}' inertia is computed from files that are "
            f"missing: {listed}; add an <inertial> to {'it' if len(needs) == 1 else 'each'} or supply the files"
        )
    for texture in list(spec.textures):
        files = [f for f in (texture.file, *texture.cubefiles) if f]
        if files and not all(_asset_path(folder, texture.compiler.texturedir, f, strip).exists() for f in files):
            for material in spec.materials:
                material.textures = ["" if t == texture.name else t for t in material.textures]
            spec.delete(texture)
    for skin in list(spec.skins):
        if skin.file and not _asset_path(folder, skin.compiler.meshdir, skin.file, strip).exists():
            spec.delete(skin)


def _names(model: Any, objtype: Any, count: int, prefix: str) -> list[str]:
    """Every object's name, ``<prefix><id>`` for an unnamed one (made unique)."""
    names = [mujoco.mj_id2name(model, objtype, i) or "" for i in range(count)]
    taken = set(names)
    for i, name in enumerate(names):
        if not name:
            made = f"{prefix}{i}"
            while made in taken:
                made += "_"
            names[i] = made
            taken.add(made)
    return names


def _vec3(values: Any) -> Vec3:
    x, y, z = (float(v) for v in values)
    return (x, y, z)


def _quat(values: Any) -> Quat:
    w, x, y, z = (float(v) for v in values)
    return (w, x, y, z)


def _effort_limit(model: Any, joint: int) -> float | None:
    """The joint's force limit: ``actuatorfrcrange`` if limited, else a motor's ctrlrange × |gear|."""
    if model.jnt_actfrclimited[joint]:
        return float(np.max(np.abs(model.jnt_actfrcrange[joint])))
    for a in range(model.nu):
        motor = (
            model.actuator_trntype[a] == mujoco.mjtTrn.mjTRN_JOINT
            and model.actuator_trnid[a, 0] == joint
            and model.actuator_dyntype[a] == mujoco.mjtDyn.mjDYN_NONE
            and model.actuator_gaintype[a] == mujoco.mjtGain.mjGAIN_FIXED
            and model.actuator_biastype[a] == mujoco.mjtBias.mjBIAS_NONE
        )
        if motor and model.actuator_ctrllimited[a]:
            force = float(np.max(np.abs(model.actuator_ctrlrange[a])))
            force *= abs(float(model.actuator_gear[a, 0])) * abs(float(model.actuator_gainprm[a, 0]))
            if model.actuator_forcelimited[a]:
                force = min(force, float(np.max(np.abs(model.actuator_forcerange[a]))))
            return force
    return None


def _joint(model: Any, j: int, name: str) -> JointNode:
    kind = JOINT_TYPES.get(mujoco.mjtJoint(int(model.jnt_type[j])), f"mjtJoint {int(model.jnt_type[j])}")
    dof = int(model.jnt_dofadr[j])
    moves = kind in ("revolute", "prismatic")
    return JointNode(
        name=name,
        type=kind,
        axis=_vec3(model.jnt_axis[j]),
        pos=_vec3(model.jnt_pos[j]),
        ref=float(model.qpos0[model.jnt_qposadr[j]]) if moves else 0.0,
        limits=(float(model.jnt_range[j, 0]), float(model.jnt_range[j, 1])) if model.jnt_limited[j] else None,
        effort_limit=_effort_limit(model, j),
        damping=float(model.dof_damping[dof]),
        armature=float(model.dof_armature[dof]),
    )


def _inertial_frame(model: Any, b: int) -> tuple[Vec3, Quat]:
    """Body ``b``'s centre of mass and principal axes, as MuJoCo's kinematics places them.

    The compiler marks an inertial frame within 1e-6 (``kFrameEps``) of the body frame as the
    same frame (``body_sameframe``), and ``mj_kinematics`` then copies the body's pose, so the
    dynamics MuJoCo simulates use the snapped frame, not ``body_ipos``/``body_iquat``.
    """
    same = mujoco.mjtSameFrame(int(model.body_sameframe[b]))
    com = (0.0, 0.0, 0.0) if same == mujoco.mjtSameFrame.mjSAMEFRAME_BODY else _vec3(model.body_ipos[b])
    rotated = same == mujoco.mjtSameFrame.mjSAMEFRAME_NONE
    return com, _quat(model.body_iquat[b]) if rotated else (1.0, 0.0, 0.0, 0.0)


def _site_frame(model: Any, s: int, com: Vec3, iquat: Quat) -> Frame:
    """Site ``s`` in its body's frame, snapped as ``mj_kinematics`` does (``site_sameframe``)."""
    same, pos = mujoco.mjtSameFrame(int(model.site_sameframe[s])), _vec3(model.site_pos[s])
    snapped = {
        mujoco.mjtSameFrame.mjSAMEFRAME_BODY: Frame(),
        mujoco.mjtSameFrame.mjSAMEFRAME_BODYROT: Frame(pos),
        mujoco.mjtSameFrame.mjSAMEFRAME_INERTIA: Frame(com, iquat),
        mujoco.mjtSameFrame.mjSAMEFRAME_INERTIAROT: Frame(pos, iquat),
    }
    return snapped.get(same, Frame(pos, _quat(model.site_quat[s])))


def _description(model: Any, path: str, digest: str) -> Description:
    """The compiled model's bodies (world left out), joints, inertias and sites."""
    bodies = _names(model, mujoco.mjtObj.mjOBJ_BODY, model.nbody, "body")
    joints = _names(model, mujoco.mjtObj.mjOBJ_JOINT, model.njnt, "joint")
    sites = _names(model, mujoco.mjtObj.mjOBJ_SITE, model.nsite, "site")
    nodes = []
    for b in range(1, model.nbody):
        first, count = int(model.body_jntadr[b]), int(model.body_jntnum[b])
        com, iquat = _inertial_frame(model, b)
        R = rotation_from_quat(iquat)
        rows = R @ np.diag(model.body_inertia[b]) @ R.T
        inertia: Mat3 = (_vec3(rows[0]), _vec3(rows[1]), _vec3(rows[2]))
        frames = {sites[s]: _site_frame(model, s, com, iquat) for s in range(model.nsite) if model.site_bodyid[s] == b}
        parent = int(model.body_parentid[b])
        nodes.append(
            BodyNode(
                name=bodies[b],
                parent=bodies[parent] if parent else None,
                origin=Frame(_vec3(model.body_pos[b]), _quat(model.body_quat[b])),
                joints=tuple(_joint(model, j, joints[j]) for j in range(first, first + count)),
                mass=float(model.body_mass[b]),
                com=com,
                inertia=inertia,
                frames=frames,
            )
        )
    equalities = _names(model, mujoco.mjtObj.mjOBJ_EQUALITY, model.neq, "equality")
    active = [e for e in range(model.neq)
              if model.eq_active0[e] and mujoco.mjtEq(int(model.eq_type[e])) in CLOSING_EQUALITIES]
    closed = tuple(equalities[e] for e in active)
    constraints = tuple((equalities[e], *_tied(model, e, bodies, joints)) for e in active)
    return Description("mjcf", path, digest, tuple(nodes), gravity=_vec3(model.opt.gravity), closed=closed,
                       constraints=constraints)


def _tied(model: Any, e: int, bodies: list[str], joints: list[str]) -> tuple[tuple[str, ...], tuple[str, ...]]:
    """The bodies a connect/weld equality ties (world as "world") and the joints a joint equality couples.

    A tendon equality returns nothing known (its joints are not followed here), which the
    robot-file check treats as touching the path.
    """
    kind = mujoco.mjtEq(int(model.eq_type[e]))
    ids: tuple[int, ...] = (int(model.eq_obj1id[e]), int(model.eq_obj2id[e]))
    if kind == _EQ.mjEQ_JOINT:
        return (), tuple(joints[j] for j in ids if j >= 0)
    if kind in (_EQ.mjEQ_CONNECT, _EQ.mjEQ_WELD):
        if int(model.eq_objtype[e]) == int(mujoco.mjtObj.mjOBJ_SITE):
            ids = tuple(int(model.site_bodyid[i]) for i in ids)
        return tuple("world" if b == 0 else bodies[b] for b in ids), ()
    return (), ()
