"""MJCF files (MuJoCo's XML) as ChainModels, read through MuJoCo's own compiler.

    load_mjcf(path, name=None, gravity=None) -> ChainModel

**Reading.** The file is checked by generator.model.source_file (regular file, size cap), then
compiled by `mujoco.MjModel.from_xml_path`, so defaults, classes, includes, `<compiler>`
settings (angle units, euler sequences, inertia from geoms) resolve exactly as MuJoCo resolves
them; the ChainModel is read from the compiled arrays, not from the XML. MuJoCo is the `mjcf`
extra: without it, loading an MJCF file is one error naming the extra to install.

**The tree.** MuJoCo's bodies are depth first in the file's order, and so are its joints (body
by body, a body's joints in their order): that is the ChainModel's order, and a hinge's q or a
slide's q is MuJoCo's qpos entry. Hinge joints are revolute (turning by q about `jnt_axis`
through `jnt_pos`, both in the body frame), slide joints prismatic (along `jnt_axis`). A body
with no joint is welded to its parent (merged into its body; bodies welded to the world are
dropped). A ball joint is a spherical joint (q the quaternion of the body frame in the joint
frame, MuJoCo's qpos w first read as (x, y, z, w); qvel, the angular velocity in the body frame,
is v). A free joint, only as the file's first joint, is the floating base: joint 0 carries its
body on the world, its frame the world's (q = the body's pose, MuJoCo's body_pos and body_quat
being only qpos0); MuJoCo's qpos (x, y, z, qw, qx, qy, qz) and qvel (the linear velocity in the
WORLD frame, the angular one in the body frame) map to q = (x, y, z, qx, qy, qz, qw) and v =
(R^T v_world, omega) (docs/spatial.md). Several joints in one body compose in
order, as MuJoCo composes them (each axis in the body frame as the previous joints left it):
every joint but the last moves an empty body ("BODY_JOINT"), a frame between two joints whose
children carry the mass (chain.validate_chain accepts an empty body only as such).

**Frames.** Joint i's frame is MuJoCo's body frame (at q = 0, after the body's earlier joints)
moved to the joint's anchor `jnt_pos`; body i's frame is the joint frame moved by q, so
MuJoCo's body frame sits at -jnt_pos in it: the inertia (`body_ipos`, `body_iquat`,
`body_inertia`: the principal frame and moments), the children's `body_pos`/`body_quat` and the
tip are placed accordingly. Gravity is `opt.gravity` (world frame = base frame). Named frames
(ChainModel.frames): every MuJoCo body at its frame (the world and the bodies welded to it on
the base), then every site; by default the childless bodies are generated (chain.leaf_frames). The tip frame
is the last body's (in depth-first order) MuJoCo frame. Rotation entries within 1e-12 of 0 or
+-1 are snapped, as the URDF reader snaps them.

**Joint data mapped where they mean the same:** `dof_armature` is the reflected rotor inertia
(ChainJoint.rotor_inertia, gear_ratio 1: both add to H's diagonal), `dof_damping` the viscous
friction (tau = -damping qd), `dof_frictionloss` the Coulomb friction (MuJoCo's dry friction of
that magnitude, solved as a constraint; the generated code applies it as sign(qd) or tanh);
`jnt_range` of a limited joint the position limits (an unlimited hinge is continuous), a
limited `jnt_actfrcrange` the effort limit (its largest magnitude). Joint stiffness (springs),
tendons, actuators' own dynamics and equality constraints have no counterpart in the model:
the notes (the header's banner) name those that the file has, and they are left out.
"""
from __future__ import annotations

import dataclasses
import hashlib
from pathlib import Path

import numpy as np

from ..extras import install_advice
from .joint_types import JOINT_TYPES
from .chain import (ChainJoint, ChainModel, Frame, RigidBody, Transform, check_body, combine_bodies, leaf_frames,
                    transform_from, validate_chain)
from .planar import MAX_FILE_BYTES, MAX_LINKS, ModelError
from .source_file import read_bytes
from .urdf import default_name

MOVING = {"hinge": "revolute", "slide": "prismatic", "ball": "spherical", "free": "free"}
MOVING_NAME = {kind: mujoco for mujoco, kind in MOVING.items()}


def _fail(path, message: str) -> ModelError:
    return ModelError(f"{path}: {message}")


def _mujoco(path):
    try:
        import mujoco
    except ImportError:
        raise _fail(path, f"reading MJCF files needs MuJoCo, which is not installed; "
                          f"{install_advice('mjcf')}") from None
    return mujoco


def _placement(mujoco, quat, pos) -> Transform:
    """MuJoCo's (w-first quaternion, position) as a Transform, rotation entries snapped."""
    rotation = np.zeros(9)
    mujoco.mju_quat2Mat(rotation, np.asarray(quat, dtype=np.float64))
    return transform_from(rotation.reshape(3, 3), pos)


def _shift(offset) -> Transform:
    return Transform(translation=tuple(float(c) for c in offset))


class _Frame:
    """One of the model's bodies being assembled from MuJoCo's: its joint and what it carries."""

    def __init__(self, name: str, joint: int, kind: str, origin: Transform, parent: int):
        self.name, self.joint, self.kind, self.origin, self.parent = name, joint, kind, origin, parent
        self.body = RigidBody(0.0)


def load_mjcf(path, *, name: str | None = None, gravity=None, max_links: int = MAX_LINKS,
              max_bytes: int = MAX_FILE_BYTES) -> ChainModel:
    """The fixed-base tree of an MJCF file's hinge and slide joints, validated (module doc)."""
    path = Path(path)
    data = read_bytes(path, what="MJCF file", kind="MJCF", max_bytes=max_bytes)
    mujoco = _mujoco(path)
    try:
        m = mujoco.MjModel.from_xml_path(str(path))
    except ValueError as exc:        # MuJoCo's compiler errors, with their element and line
        raise _fail(path, f"MuJoCo cannot compile it: {' '.join(str(exc).split())}") from None
    body_name = lambda b: m.body(b).name or f"body{b}"
    joint_name = lambda j: m.joint(j).name or f"{body_name(m.jnt_bodyid[j])}_joint{j - m.body_jntadr[m.jnt_bodyid[j]]}"
    frames: list[_Frame] = []
    at = {0: (-1, Transform())}      # MuJoCo body -> (its frame in the model, its placement there)
    welded, composed, tip = [], [], None
    for b in range(1, m.nbody):
        index, placement = at[int(m.body_parentid[b])]
        placement = placement.compose(_placement(mujoco, m.body_quat[b], m.body_pos[b]))
        joints = range(int(m.body_jntadr[b]), int(m.body_jntadr[b]) + int(m.body_jntnum[b]))
        for j in joints:
            kind = mujoco.mjtJoint(int(m.jnt_type[j])).name.removeprefix("mjJNT_").lower()
            if kind == "free" and frames:
                raise _fail(path, f"joint '{joint_name(j)}' of body '{body_name(b)}' is a free joint after other "
                                  "joints: one floating base only, the file's first joint (a second free body "
                                  "is a second robot: give it a file of its own)")
            last = j == joints[-1]
            # a free joint's q is the body's pose in the world: its frame is the world's
            # (body_pos and body_quat are only qpos0), its anchor the body origin
            origin = Transform() if kind == "free" else placement.compose(_shift(m.jnt_pos[j]))
            frames.append(_Frame(body_name(b) if last else f"{body_name(b)}_{joint_name(j)}", j, MOVING[kind],
                                 origin, index))
            index, placement = len(frames) - 1, _shift(-m.jnt_pos[j]) if kind != "free" else Transform()
        if len(joints) > 1:
            composed.append(f"{body_name(b)} ({', '.join(joint_name(j) for j in joints)})")
        inertia = RigidBody(float(m.body_mass[b]), (0.0, 0.0, 0.0),
                            (float(m.body_inertia[b][0]), 0.0, 0.0, float(m.body_inertia[b][1]), 0.0,
                             float(m.body_inertia[b][2])))
        where = placement.compose(_placement(mujoco, m.body_iquat[b], m.body_ipos[b]))
        if index >= 0:
            check_body(inertia, f"{path}: body '{body_name(b)}'", moving=False)
            frames[index].body = combine_bodies(frames[index].body, inertia.expressed_in(where))
        if not len(joints):
            welded.append(body_name(b))
        at[b] = (index, placement)
        if index >= 0 and index == len(frames) - 1:
            tip = (body_name(b), placement)      # the last body of the last frame: the tip
    if not frames:
        raise _fail(path, "the model has no joint")
    if len(frames) > max_links:
        raise _fail(path, f"the tree has {len(frames)} moving joints, above the limit of {max_links}; "
                          "raise the limit explicitly (max_links=..., --max-links) if you really mean it")
    joints = tuple(_chain_joint(m, f, joint_name(f.joint), path) for f in frames)
    named = _named_frames(mujoco, m, at, body_name)
    model = ChainModel(
        name=name if name is not None else default_name(path), joints=joints,
        parents=tuple(f.parent for f in frames), bodies=tuple(f.name for f in frames),
        tip=tip[1], gravity=tuple(float(g) for g in (m.opt.gravity if gravity is None else gravity)),
        base_link="world", tip_link=tip[0], notes=_notes(m, joints, welded, composed, joint_name),
        source=str(path), source_sha256=hashlib.sha256(data).hexdigest(), frames=named)
    leaves = {body_name(b) for b in range(m.nbody) if b not in set(int(p) for p in m.body_parentid[1:])}
    model = dataclasses.replace(model, selected_frames=leaf_frames(model, leaves))
    try:
        return validate_chain(model)
    except ModelError as exc:
        raise _fail(path, str(exc)) from None


def _named_frames(mujoco, m, at, body_name) -> tuple[Frame, ...]:
    """Every MuJoCo body (the world and the bodies welded to it on the base, -1) at its frame in
    the model body carrying it, then every site at its placement on its body (named
    <name>_site where a body has its name)."""
    frames = [Frame(body_name(b), *at[b]) for b in range(m.nbody)]
    taken = {f.name for f in frames}
    for k in range(m.nsite):
        b = int(m.site_bodyid[k])
        index, placement = at[b]
        name = m.site(k).name or f"site{k}"
        frames.append(Frame(f"{name}_site" if name in taken else name, index,
                            placement.compose(_placement(mujoco, m.site_quat[k], m.site_pos[k]))))
    return tuple(frames)


def _chain_joint(m, frame: _Frame, name: str, path) -> ChainJoint:
    j = frame.joint
    dof = int(m.jnt_dofadr[j])
    kind = frame.kind
    one = JOINT_TYPES[kind].nv == 1
    # (a ball joint's range is a cone, and its dofs' armature, damping and friction may differ:
    # the model's joints carry one position limit and one value of each; the loader refuses them)
    limited = bool(m.jnt_limited[j]) and one
    effort = float(np.max(np.abs(m.jnt_actfrcrange[j]))) if m.jnt_actfrclimited[j] else None
    for what, values in (("armature", m.dof_armature), ("damping", m.dof_damping), ("frictionloss", m.dof_frictionloss)):
        if not one and np.any(values[dof:dof + JOINT_TYPES[kind].nv]):
            raise _fail(path, f"joint '{name}' is a {MOVING_NAME[kind]} joint with {what}, which the model "
                              "gives 1-DOF joints only: remove it")
    return ChainJoint(
        name=name, type=kind, origin=frame.origin,
        axis=tuple(float(a) for a in m.jnt_axis[j]) if one else (0.0, 0.0, 1.0),
        body=frame.body, continuous=kind == "revolute" and not limited,
        lower=float(m.jnt_range[j][0]) if limited else None, upper=float(m.jnt_range[j][1]) if limited else None,
        effort_limit=effort, rotor_inertia=float(m.dof_armature[dof]) if one else 0.0,
        viscous_friction=float(m.dof_damping[dof]) if one else 0.0,
        coulomb_friction=float(m.dof_frictionloss[dof]) if one else 0.0)


def _notes(m, joints, welded, composed, joint_name) -> tuple[str, ...]:
    notes = []
    mapped = [j.name for j in joints if j.rotor_inertia or j.viscous_friction or j.coulomb_friction]
    if mapped:
        notes.append("armature, damping, frictionloss read as rotor inertia, viscous and Coulomb friction: "
                     + ", ".join(mapped))
    if composed:
        notes.append(f"several joints in one body, composed through empty frames: {', '.join(composed)}")
    if welded:
        notes.append(f"bodies without joints, merged into their parents (or fixed to the world): {', '.join(welded)}")
    springs = [joint_name(j) for j in range(m.njnt) if m.jnt_stiffness[j]]
    for what, present in (("joint stiffness (springs)", ", ".join(springs)), ("tendons", m.ntendon),
                          ("actuators", m.nu), ("equality constraints", m.neq)):
        if present:
            notes.append(f"{what} left out (the model has no counterpart): {present}")
    return tuple(notes)
