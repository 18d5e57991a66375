"""Denavit-Hartenberg tables (standard or modified) as ChainModels.

A DH model file is TOML; angles in radians, lengths in m, SI throughout::

    name = "scara"                      # C prefix
    convention = "dh"                   # "dh" (standard) or "modified_dh" (Craig): required
    gravity = [0.0, 0.0, -9.81]         # base frame (DH frame 0), default (0, 0, -9.81)
    exact_geometry = false              # true: no snapping of alpha, theta, rpy (below)

    [[joint]]                           # one per row, base to tip
    name = "shoulder"                   # default joint<i>
    type = "revolute"                   # "revolute" (default) or "prismatic"
    a = 0.4                             # m      (modified DH: a_{i-1})
    alpha = 0.0                         # rad    (modified DH: alpha_{i-1})
    d = 0.2                             # m      (prismatic: the offset added to q)
    theta = 0.0                         # rad    (revolute: the offset added to q)
    mass = 5.0                          # kg                                   (required)
    com = [-0.2, 0.0, 0.0]              # m, in link i's DH frame            (default 0)
    inertia = [0.02, 0, 0, 0.1, 0, 0.1] # ixx ixy ixz iyy iyz izz about the CoM, link i's frame
    lower = -2.5                        # optional limits (rad or m), velocity_limit, effort_limit
    rotor_inertia = 1e-4                # optional, as in the planar TOML: gear_ratio,
                                        # viscous_friction, coulomb_friction, coulomb_smoothing
    [tip]                               # optional: tip frame in the last link's DH frame
    xyz = [0.0, 0.0, 0.1]
    rpy = [0.0, 0.0, 0.0]               # R = Rz(yaw) Ry(pitch) Rx(roll), as in URDF

**Standard DH**: ^{i-1}T_i = Rz(theta_i) Tz(d_i) Tx(a_i) Rx(alpha_i); joint i moves about
z_{i-1}, and link i's frame (where its com and inertia are given) is at the far end of the
row. **Modified DH**: ^{i-1}T_i = Rx(alpha_{i-1}) Tx(a_{i-1}) Rz(theta_i) Tz(d_i); link i's
frame is at joint i, z along its axis. Revolute joints add q_i to theta_i, prismatic ones to
d_i, so q = 0 is the table's own configuration.

**ChainModel frames.** Each row splits at the joint variable into P_i (before it), the joint
motion about or along z, and L_i (after it): standard revolute P = Rz(theta), L = Tz(d) Tx(a)
Rx(alpha); standard prismatic P = Rz(theta) Tz(d), L = Tx(a) Rx(alpha); modified DH
P = Rx(alpha) Tx(a) Rz(theta) Tz(d), L = identity. Body i's frame is joint i's frame moved by
q_i, so joint i's origin is L_{i-1} P_i in body i-1's frame (L_0 = identity: the base frame is
DH frame 0), every axis is +z, link i's com and inertia are re-expressed from its DH frame
through L_i, and the tip transform is L_n followed by [tip].

**Snapping.** alpha, theta and the tip's rpy follow the URDF loader's rule (docs/spatial.md):
an angle that is k pi/2 rounded to its decimals (at least 3) is k pi/2, recorded in
ChainModel.snapped. TOML hands over the number, not its text, so its digits are those of the
number's shortest form (1.57080 reads as 1.5708).
"""
from __future__ import annotations

from pathlib import Path

from .chain import (ChainJoint, ChainModel, DEFAULT_SPATIAL_GRAVITY, RigidBody, Transform,
                    default_body_names, rotation_rpy, serial_parents, snapped_angle, validate_chain)
from .joint_types import JOINT_TYPES, REVOLUTE

# a DH row moves about or along its z axis: the joints of one degree of freedom
DH_TYPES = {name: kind for name, kind in JOINT_TYPES.items() if kind.axial}
from .planar import MAX_FILE_BYTES, MAX_LINKS, ModelError, _number, _unknown_key, check_c_identifier, parse_toml
from .source_file import read_text

CONVENTIONS = ("dh", "modified_dh")
_TOP_KEYS = {"name", "convention", "gravity", "exact_geometry", "joint", "tip"}
_JOINT_KEYS = {"name", "type", "a", "alpha", "d", "theta", "mass", "com", "inertia", "lower", "upper",
               "velocity_limit", "effort_limit", "rotor_inertia", "gear_ratio", "viscous_friction",
               "coulomb_friction", "coulomb_smoothing"}
_TIP_KEYS = {"xyz", "rpy"}


def rot_z(angle: float) -> Transform:
    return Transform(rotation_rpy(0.0, 0.0, angle))


def rot_x(angle: float) -> Transform:
    return Transform(rotation_rpy(angle, 0.0, 0.0))


def shift(x: float = 0.0, y: float = 0.0, z: float = 0.0) -> Transform:
    return Transform(translation=(x, y, z))


def _compose(*transforms: Transform) -> Transform:
    out = Transform()
    for t in transforms:
        out = out.compose(t)
    return out


def split_row(convention: str, kind: str, a: float, alpha: float, d: float, theta: float):
    """(P, L): the row's transform before and after the joint motion (module doc)."""
    if convention == "modified_dh":
        return _compose(rot_x(alpha), shift(x=a), rot_z(theta), shift(z=d)), Transform()
    factors = (rot_z(theta), shift(z=d), shift(x=a), rot_x(alpha))
    before = JOINT_TYPES[kind].dh_before
    return _compose(*factors[:before]), _compose(*factors[before:])


def _vector(raw, size: int, what: str) -> tuple[float, ...]:
    if not isinstance(raw, list) or len(raw) != size:
        raise ModelError(f"{what} must be a list of {size} numbers, got {raw!r}")
    return tuple(_number(v, f"every {what} entry") for v in raw)


def _check_keys(table, valid: set, where: str) -> None:
    if not isinstance(table, dict):
        raise ModelError(f"{where.removeprefix('in ')} must be a table")
    for key in table:
        if key not in valid:
            raise _unknown_key(key, valid, where)


def _angle(value: float, where: str, snaps: list | None) -> float:
    """A TOML angle, snapped by its shortest digits (module doc)."""
    return snapped_angle(repr(value), where, snaps)


def _joint(raw: dict, i: int, convention: str, previous_l: Transform, snaps: list | None):
    """(ChainJoint, L_i) of row i (1-based); snapped angles are appended to `snaps`."""
    where = f"in joint {i}"
    _check_keys(raw, _JOINT_KEYS, where)
    kind = raw.get("type", REVOLUTE.name)
    if kind not in DH_TYPES:
        names = " or ".join(f'"{name}"' for name in DH_TYPES)
        raise ModelError(f"joint {i} type must be {names}, got {kind!r}")
    if "mass" not in raw:
        raise ModelError(f"missing required key 'mass' {where}")
    number = {k: _number(raw.get(k, 0.0), f"joint {i} {k}") for k in ("a", "alpha", "d", "theta")}
    for k in ("alpha", "theta"):
        number[k] = _angle(number[k], f"joint {i} {k}", snaps)
    p, l = split_row(convention, kind, **number)
    body = RigidBody(_number(raw["mass"], f"joint {i} mass"),
                     _vector(raw.get("com", [0.0] * 3), 3, f"joint {i} com"),
                     _vector(raw.get("inertia", [0.0] * 6), 6, f"joint {i} inertia"))
    options = {k: _number(raw[k], f"joint {i} {k}") for k in _JOINT_KEYS & raw.keys()
               if k not in ("name", "type", "a", "alpha", "d", "theta", "mass", "com", "inertia")}
    joint = ChainJoint(name=raw.get("name", f"joint{i}"), type=kind, origin=previous_l.compose(p),
                       axis=(0.0, 0.0, 1.0), body=body.expressed_in(l), **options)
    if not isinstance(joint.name, str) or not joint.name:
        raise ModelError(f"joint {i} name must be a non-empty string, got {joint.name!r}")
    return joint, l


def _tip(raw, snaps: list | None) -> Transform:
    _check_keys(raw, _TIP_KEYS, "in [tip]")
    xyz = _vector(raw.get("xyz", [0.0] * 3), 3, "tip xyz")
    rpy = _vector(raw.get("rpy", [0.0] * 3), 3, "tip rpy")
    return Transform(rotation_rpy(*(_angle(a, f"tip rpy {axis}", snaps)
                                    for a, axis in zip(rpy, ("roll", "pitch", "yaw")))), xyz)


def chain_from_dh(data: dict, *, source: str = "", exact_geometry: bool = False,
                  max_links: int = MAX_LINKS) -> ChainModel:
    """A validated ChainModel from a parsed DH table (the module doc's format); `exact_geometry`
    True (or the table's exact_geometry = true) keeps every angle as written."""
    _check_keys(data, _TOP_KEYS, "at the top level")
    if not isinstance(data.get("exact_geometry", False), bool):
        raise ModelError(f"exact_geometry must be true or false, got {data['exact_geometry']!r}")
    snaps = None if exact_geometry or data.get("exact_geometry", False) else []
    if "name" not in data:
        raise ModelError("missing required key 'name' (the C prefix, e.g. name = \"scara\")")
    convention = data.get("convention")
    if convention not in CONVENTIONS:
        raise ModelError(f"convention must be \"dh\" (standard) or \"modified_dh\" (Craig), got {convention!r}: "
                         "say which one the table uses")
    rows = data.get("joint")
    if not isinstance(rows, list) or not rows:
        raise ModelError("missing [[joint]] tables: give one per DH row, base to tip")
    if len(rows) > max_links:
        raise ModelError(f"{len(rows)} joints is above the limit of {max_links}; "
                         "raise the limit explicitly (max_links=..., --max-links) if you really mean it")
    joints, l = [], Transform()
    for i, raw in enumerate(rows, start=1):
        joint, l = _joint(raw, i, convention, l, snaps)
        joints.append(joint)
    names = [j.name for j in joints]
    if len(set(names)) != len(names):
        raise ModelError(f"joint names must be distinct, got {names}")
    gravity = data.get("gravity", list(DEFAULT_SPATIAL_GRAVITY))
    model = ChainModel(name=check_c_identifier(data["name"]), joints=tuple(joints),
                       parents=serial_parents(len(joints)), bodies=default_body_names(len(joints)),
                       tip=l.compose(_tip(data.get("tip", {}), snaps)),
                       gravity=_vector(gravity, 3, "gravity"), base_link="dh_frame_0",
                       tip_link="tip", notes=(f"from a {convention} table",), snapped=tuple(snaps or ()),
                       source=source)
    return validate_chain(model)


def load_dh(path, *, exact_geometry: bool = False, max_links: int = MAX_LINKS,
            max_bytes: int = MAX_FILE_BYTES) -> ChainModel:
    """Read a DH model file; every failure is a ModelError naming the file."""
    path = Path(path)
    return dh_from_parsed(parse_toml(read_text(path, max_bytes=max_bytes), path), path,
                          exact_geometry=exact_geometry, max_links=max_links)


def dh_from_parsed(data: dict, path, *, exact_geometry: bool = False, max_links: int = MAX_LINKS) -> ChainModel:
    try:
        return chain_from_dh(data, source=str(path), exact_geometry=exact_geometry, max_links=max_links)
    except ModelError as exc:
        raise ModelError(f"{path}: {exc}") from None
