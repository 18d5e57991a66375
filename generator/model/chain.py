"""Spatial kinematic trees: what a URDF, MJCF or DH file describes, validated, nothing derived.

A tree of moving joints (a serial chain is the tree whose body i hangs on body i - 1), on a
fixed base or floating (`floating`: joint 0 a free joint on the world). Each joint carries
the rigid body it moves (its child link with every body fixed to it merged in), so a
ChainModel has exactly one body per joint; `parents[i]` is the body joint i hangs on
(Featherstone's lambda(i), -1 the base), in depth-first order (each body's subtree right
after it). Frames follow URDF: joint i's frame sits at `origin` in the frame of body
parents[i] (the base for -1) at q = 0; body i's frame is joint i's frame moved by q_i (turned
about `axis` by q_i rad, or slid along it by q_i m; a spherical joint turns it by its unit
quaternion, a free joint also moves its origin to its position). Joint i owns nq_i entries
of q from idx_q[i] and nv_i of qd, qdd and tau from idx_v[i] (joint_types: 1 and 1, 4 and 3
for a ball, 7 and 6 for a free joint; Pinocchio's layout). Every number is SI; the model is
immutable and hashable, and its digest stamps the generated files.

A ChainModel is the one model below the loading boundary: the loaders (generator.model.urdf,
generator.model.mjcf, generator.model.dh, generator.model.overlay) build one, and so does
generator.model.planar_loader from the planar arm's description (RobotModel, `--links N`),
marking it `plane`: given as the planar arm, its C API keeps the planar layouts.
"""
from __future__ import annotations

import dataclasses
import decimal
import difflib
import hashlib
import json
import math
from dataclasses import dataclass, field

from .faces import PLANAR, SPATIAL, Face
from .joint_types import JOINT_TYPES
from .planar import MAX_MAGNITUDE, ModelError, _number, check_c_identifier, gravity_vector

# Rotation entries this close to 0 or +-1 are snapped to them (rpy = +-pi/2 leaves 6e-17
# where 0 is meant; an exact 0 or 1 costs nothing in the generated code). Written angles
# are snapped before that, by their digits (written_right_angle).
SNAP_TOLERANCE = 1e-12

# A written angle is read as k pi/2 when it is k pi/2 rounded to the decimals it is written
# with, and it has at least this many: "1.571", "1.5708", "3.14159265359" are right angles,
# "1.57", "1.5" and "2" are not (docs/spatial.md, "Snapping").
MIN_SNAP_DECIMALS = 3
_HALF_PI = decimal.Decimal("1.570796326794896619231321691639751442098584699687552910487")
_EXACT = decimal.Context(prec=80)

IDENTITY_ROTATION = (1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0)
DEFAULT_SPATIAL_GRAVITY = (0.0, 0.0, -9.81)


def snap(x: float) -> float:
    """x with values within SNAP_TOLERANCE of 0, +1 or -1 replaced by them."""
    for exact in (0.0, 1.0, -1.0):
        if abs(x - exact) <= SNAP_TOLERANCE:
            return exact
    return float(x)


def written_right_angle(text: str) -> int | None:
    """k when the angle written as `text` (radians) is k pi/2 by the rule above (k != 0), else None."""
    try:
        written = decimal.Decimal(text.strip())
    except decimal.InvalidOperation:
        return None
    exponent = written.as_tuple().exponent
    # (more decimals than _HALF_PI has cannot be checked, and mean an exact value anyway)
    if not written.is_finite() or not MIN_SNAP_DECIMALS <= -exponent <= -_HALF_PI.as_tuple().exponent:
        return None
    k = int(_EXACT.divide(written, _HALF_PI).to_integral_value(decimal.ROUND_HALF_EVEN))
    multiple = _EXACT.multiply(k, _HALF_PI).quantize(decimal.Decimal(1).scaleb(exponent), context=_EXACT)
    return k if k != 0 and multiple == written else None


def right_angle(k: int) -> float:
    """The double nearest to k pi/2."""
    return float(_EXACT.multiply(k, _HALF_PI))


def right_angle_text(k: int) -> str:
    """k pi/2 for people: "pi/2", "-pi", "3 pi/2"."""
    sign, k = ("-" if k < 0 else ""), abs(k)
    return sign + ("pi/2" if k == 1 else f"{k // 2} pi".removeprefix("1 ") if k % 2 == 0 else f"{k} pi/2")


@dataclass(frozen=True)
class Snap:
    """One written angle snapped to k pi/2 (the loaders record each, for the banner)."""
    where: str                       # e.g. "joint 'j1' <origin rpy> roll"
    written: str                     # the file's digits, e.g. "1.5708"
    multiple: int                    # k
    change: float                    # |k pi/2 - written|, rad

    def text(self) -> str:
        return f"{self.where}: {self.written} -> {right_angle_text(self.multiple)} (by {self.change:.1e} rad)"


def snapped_angle(text: str, where: str, snaps: list | None) -> float:
    """The angle written as `text`: k pi/2 (recorded in `snaps`) when the rule reads it as one,
    else its value; `snaps` None keeps every written number exactly (exact geometry)."""
    value = float(text)
    k = None if snaps is None else written_right_angle(text)
    if k is None:
        return value
    exact = right_angle(k)
    if exact != value:
        snaps.append(Snap(where, text.strip(), k, abs(exact - value)))
    return exact


@dataclass(frozen=True)
class Transform:
    """A rigid placement: x_parent = rotation @ x_child + translation (rotation row-major)."""
    rotation: tuple[float, ...] = IDENTITY_ROTATION
    translation: tuple[float, float, float] = (0.0, 0.0, 0.0)

    def matrix(self):
        r = self.rotation
        return [[r[0], r[1], r[2]], [r[3], r[4], r[5]], [r[6], r[7], r[8]]]

    def compose(self, other: "Transform") -> "Transform":
        """self followed by other: the placement of other's child in self's parent."""
        a, b = self.matrix(), other.matrix()
        rot = tuple(snap(sum(a[i][k] * b[k][j] for k in range(3))) for i in range(3) for j in range(3))
        t = tuple(sum(a[i][k] * other.translation[k] for k in range(3)) + self.translation[i]
                  for i in range(3))
        return Transform(rot, t)

    def inverse(self) -> "Transform":
        """The placement of the parent in the child: x_child = R^T (x_parent - t)."""
        r = self.matrix()
        rot = tuple(r[j][i] for i in range(3) for j in range(3))
        t = tuple(-sum(r[k][i] * self.translation[k] for k in range(3)) for i in range(3))
        return Transform(rot, t)

    def apply(self, point) -> tuple[float, float, float]:
        """x_parent of a point given in the child frame."""
        r = self.matrix()
        return tuple(sum(r[i][k] * point[k] for k in range(3)) + self.translation[i] for i in range(3))


def transform_from(rotation, translation=(0.0, 0.0, 0.0)) -> Transform:
    """A Transform from a 3x3 rotation (nested rows or array) and a translation, entries snapped."""
    return Transform(tuple(snap(float(rotation[i][j])) for i in range(3) for j in range(3)),
                     tuple(float(c) for c in translation))


def rotation_rpy(roll: float, pitch: float, yaw: float) -> tuple[float, ...]:
    """URDF's fixed-axis roll-pitch-yaw, R = Rz(yaw) Ry(pitch) Rx(roll), row-major, snapped."""
    cr, sr, cp, sp, cy, sy = (math.cos(roll), math.sin(roll), math.cos(pitch), math.sin(pitch),
                              math.cos(yaw), math.sin(yaw))
    return tuple(snap(v) for v in (cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr,
                                   sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr,
                                   -sp, cp * sr, cp * cr))


def joint_motion(kind, axis, q: float) -> Transform:
    """The body frame in the joint frame of a joint of JointType `kind` at q: a turn of
    kind.turn q rad about the unit `axis` (Rodrigues' formula) and a slide of kind.slide q m
    along it; exactly the identity at q = 0. (Locking a joint at q welds this placement.)"""
    angle, shift = kind.turn * q, kind.slide * q
    x, y, z = axis
    c, s = math.cos(angle), math.sin(angle)
    v = 1.0 - c
    rotation = (c + x * x * v, x * y * v - z * s, x * z * v + y * s,
                y * x * v + z * s, c + y * y * v, y * z * v - x * s,
                z * x * v - y * s, z * y * v + x * s, c + z * z * v)
    return Transform(tuple(snap(r) for r in rotation), (x * shift + 0.0, y * shift + 0.0, z * shift + 0.0))


@dataclass(frozen=True)
class RigidBody:
    """Mass, centre of mass and rotational inertia about the centre of mass, in the body's frame.

    inertia = (ixx, ixy, ixz, iyy, iyz, izz), URDF's order, kg m^2."""
    mass: float
    com: tuple[float, float, float] = (0.0, 0.0, 0.0)
    inertia: tuple[float, float, float, float, float, float] = (0.0,) * 6

    def inertia_matrix(self):
        xx, xy, xz, yy, yz, zz = self.inertia
        return [[xx, xy, xz], [xy, yy, yz], [xz, yz, zz]]

    def is_empty(self) -> bool:
        """No mass and no inertia: merging it changes nothing (URDF's massless frames)."""
        return self.mass == 0 and not any(self.inertia)

    def expressed_in(self, placement: Transform) -> "RigidBody":
        """This body, given in a frame placed at `placement` in another frame, in that other
        frame: com' = R com + t, I' = R I R^T (still about the CoM)."""
        if placement.rotation == IDENTITY_ROTATION:
            inertia = self.inertia       # exact: no rounding for the common unrotated case
        else:
            r, i3 = placement.matrix(), self.inertia_matrix()
            ri = [[sum(r[a][k] * i3[k][b] for k in range(3)) for b in range(3)] for a in range(3)]
            full = [[sum(ri[a][k] * r[b][k] for k in range(3)) for b in range(3)] for a in range(3)]
            inertia = (full[0][0], full[0][1], full[0][2], full[1][1], full[1][2], full[2][2])
        return RigidBody(self.mass, placement.apply(self.com), inertia)


def combine_bodies(a: RigidBody, b: RigidBody) -> RigidBody:
    """Two bodies given in the same frame as one rigid body: masses add, the CoM is the mass
    average, each inertia moves to the common CoM by the parallel-axis theorem. An empty body
    (no mass, no inertia) leaves the other one exactly as it was."""
    if b.is_empty():
        return a
    if a.is_empty():
        return b
    mass = a.mass + b.mass
    if mass > 0:
        com = tuple((a.mass * ca + b.mass * cb) / mass for ca, cb in zip(a.com, b.com))
    else:                                # massless inertias: the CoM does not matter
        com = a.com
    total = [0.0] * 6
    for body in (a, b):
        d = [c - c0 for c, c0 in zip(body.com, com)]
        dd = d[0] ** 2 + d[1] ** 2 + d[2] ** 2
        shift = (dd - d[0] * d[0], -d[0] * d[1], -d[0] * d[2], dd - d[1] * d[1], -d[1] * d[2], dd - d[2] * d[2])
        total = [t + i + body.mass * s for t, i, s in zip(total, body.inertia, shift)]
    return RigidBody(mass, com, tuple(total))


@dataclass(frozen=True)
class ChainJoint:
    """One moving joint and the body it moves."""
    name: str
    type: str                                  # a key of joint_types.JOINT_TYPES
    origin: Transform                          # joint frame in the previous body's frame, q = 0
    axis: tuple[float, float, float]           # unit vector, joint frame
    body: RigidBody                            # child body (fixed descendants merged), body frame
    continuous: bool = False                   # URDF "continuous": a revolute joint without limits
    lower: float | None = None                 # position limits, rad or m (None: unbounded)
    upper: float | None = None
    velocity_limit: float | None = None        # rad/s or m/s
    effort_limit: float | None = None          # N m or N
    rotor_inertia: float = 0.0                 # kg m^2, motor side
    gear_ratio: float = 1.0                    # reflected inertia gear_ratio^2 rotor_inertia
    viscous_friction: float = 0.0              # N m s/rad (N s/m)
    coulomb_friction: float = 0.0              # N m (N)
    coulomb_smoothing: float = 0.0             # eps > 0: tanh(qd / eps) in place of sign(qd)

    @property
    def armature(self) -> float:
        return self.gear_ratio ** 2 * self.rotor_inertia


def _offsets(sizes) -> tuple[int, ...]:
    """The running sums before each size: (0, s0, s0 + s1, ...)."""
    out, at = [], 0
    for size in sizes:
        out.append(at)
        at += size
    return tuple(out)


def serial_parents(n: int) -> tuple[int, ...]:
    """The parent array of a serial chain: body i hangs on body i - 1, body 0 on the base (-1)."""
    return tuple(range(-1, n - 1))


def default_body_names(n: int) -> tuple[str, ...]:
    """link1 .. linkn: the bodies' names where the file names none (planar arms, DH tables)."""
    return tuple(f"link{i}" for i in range(1, n + 1))


@dataclass(frozen=True)
class Frame:
    """A named frame fixed to a body: a file's link merged into it (the moving link itself at
    the identity), an MJCF body or site; body -1 is the base (links fixed to the world)."""
    name: str
    body: int
    placement: Transform = Transform()         # in the body's file frame (the base frame for -1)


@dataclass(frozen=True)
class Contact:
    """A contact fixed at generation (--contacts) on one of the model's frames: a point contact
    (dimension 3: the frame origin's linear acceleration is constrained) or a welded one (6:
    its angular acceleration too)."""
    frame: Frame
    dimension: int = 3

    @property
    def name(self) -> str:
        return self.frame.name


@dataclass(frozen=True)
class ChainModel:
    name: str
    joints: tuple[ChainJoint, ...]
    # parents[i]: the body joint i hangs on (Featherstone's lambda(i)), -1 the base; () is the
    # serial chain's, filled in by __post_init__ (as are the body names)
    parents: tuple[int, ...] = ()
    bodies: tuple[str, ...] = ()               # body i's name: the URDF child link, else link{i+1}
    plane: bool = False                        # given as the planar arm: its C API's planar layouts
    tip: Transform = Transform()               # tip frame in the last body's frame
    gravity: tuple[float, float, float] = DEFAULT_SPATIAL_GRAVITY   # base frame, m/s^2
    base_link: str = "base"
    tip_link: str = "tip"
    notes: tuple[str, ...] = ()                # what the loader did (locked joints, merges), for the banner
    snapped: tuple[Snap, ...] = ()             # written angles read as multiples of pi/2, for the banner
    # every named frame of the file (its link order), and the names of those the whole-body
    # frame functions are generated for (select_frames; none: no such functions)
    frames: tuple[Frame, ...] = ()
    selected_frames: tuple[str, ...] = ()
    # the joints of the file welded at a value ((name, q), --lock), for the reference engines'
    # own reading of the file; the notes say it in the digest
    locked: tuple[tuple[str, float], ...] = field(default=(), compare=False)
    source: str = field(default="", compare=False)          # the file's path: messages, the reference engines
    source_sha256: str = field(default="", compare=False)   # its contents' digest, for the banner
    contacts: tuple[Contact, ...] = ()         # the contact frames of contact_dynamics (--contacts)
    contact_damping: float = 0.0               # Baumgarte's velocity gain Kd of the contacts, 1/s

    def __post_init__(self):
        # (frozen: the defaults are set through object.__setattr__, once, at construction)
        if not self.parents:
            object.__setattr__(self, "parents", serial_parents(len(self.joints)))
        if not self.bodies:
            object.__setattr__(self, "bodies", default_body_names(len(self.joints)))

    @property
    def n(self) -> int:
        """The number of joints (and bodies); q has nq entries, qd, qdd and tau nv."""
        return len(self.joints)

    @property
    def nq(self) -> int:
        return sum(JOINT_TYPES[j.type].nq for j in self.joints)

    @property
    def nv(self) -> int:
        return sum(JOINT_TYPES[j.type].nv for j in self.joints)

    @property
    def idx_q(self) -> tuple[int, ...]:
        """Joint i's first entry of q (Pinocchio's idx_q): q[idx_q[i]:idx_q[i] + nq_i] are its."""
        return _offsets([JOINT_TYPES[j.type].nq for j in self.joints])

    @property
    def idx_v(self) -> tuple[int, ...]:
        """Joint i's first entry of qd, qdd and tau (Pinocchio's idx_v)."""
        return _offsets([JOINT_TYPES[j.type].nv for j in self.joints])

    @property
    def floating(self) -> bool:
        """A floating base: joint 0 is a free joint on the world, carrying the root body."""
        return bool(self.joints) and self.joints[0].type == "free"

    @property
    def face(self) -> Face:
        """How the model presents itself (generator/model/faces.py): the planar arm's face for
        a model given as the planar arm, the spatial one otherwise."""
        return PLANAR if self.plane else SPATIAL

    @property
    def kind(self) -> str:
        return self.face.name

    @property
    def source_text(self) -> str:
        """The file for the banner: its name and digest, not its path, so the same file gives the
        same header wherever it lies (erd: paths lie inside the virtualenv)."""
        if not self.source:
            return ""
        name = self.source.replace("\\", "/").rsplit("/", 1)[-1]
        return f"{name} (sha256 {self.source_sha256})" if self.source_sha256 else name

    @property
    def generated_frames(self) -> tuple[Frame, ...]:
        """The selected frames, in their selection's order."""
        by_name = {f.name: f for f in self.frames}
        return tuple(by_name[name] for name in self.selected_frames)

    def to_dict(self) -> dict:
        """The model itself: where it was read from is not part of it (nor of the digest); nor
        are its frames when none is generated (the code does not depend on them: a model
        without frame functions keeps the digest it had before frames were read)."""
        data = dataclasses.asdict(self) | {"source": None}
        del data["source_sha256"], data["locked"]
        if not self.selected_frames:
            del data["frames"], data["selected_frames"]
        if not self.contacts:           # (a model without contacts keeps the digest it had)
            del data["contacts"], data["contact_damping"]
        return data

    def digest(self) -> str:
        text = json.dumps(self.to_dict(), sort_keys=True, separators=(",", ":"))
        return hashlib.sha256(text.encode()).hexdigest()


def is_serial_chain(model: ChainModel) -> bool:
    """A fixed-base serial chain (every body on the one before it): the model with one tip,
    whose tip_jacobian is its frame function; it gets frame functions only when asked."""
    return tuple(model.parents) == serial_parents(model.n) and not model.floating


def leaf_frames(model: ChainModel, leaf_names) -> tuple[str, ...]:
    """The default frame selection: per leaf body (no body hangs on it), in body order, the
    frames on it named in leaf_names (the file's leaf links: solo12's FL_FOOT on its lower
    leg), or the body's own frame if none is; () for a serial chain (its tip is tip_jacobian's)."""
    if is_serial_chain(model):
        return ()
    carriers, names = set(model.parents), []
    for i, body in enumerate(model.bodies):
        if i in carriers:
            continue
        leaves = [f.name for f in model.frames if f.body == i and f.name in leaf_names]
        names += leaves or [body]
    return tuple(names)


def select_frames(model: ChainModel, names) -> ChainModel:
    """The model with the frames `names` (a sequence of frame names, in the order given)
    selected for generation; ModelError naming an unknown or repeated one."""
    known = [f.name for f in model.frames]
    seen = set()
    for name in names:
        if name not in known:
            close = difflib.get_close_matches(name, known, n=1)
            hint = f"; did you mean '{close[0]}'?" if close else f" (it has {len(known)} frames)"
            raise ModelError(f"the model has no frame '{name}'{hint}")
        if name in seen:
            raise ModelError(f"frame '{name}' is selected twice")
        seen.add(name)
    if not names:
        raise ModelError("select at least one frame (--frames NAME,...)")
    return dataclasses.replace(model, selected_frames=tuple(names))


def _finite(value, what: str) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise ModelError(f"{what} must be a number, got {value!r}")
    value = float(value)
    if not math.isfinite(value):
        raise ModelError(f"{what} must be a finite number, got {value!r}")
    if abs(value) > MAX_MAGNITUDE:
        raise ModelError(f"{what} = {value!r} is beyond +-{MAX_MAGNITUDE:g}; give it in SI units (m, kg, s)")
    return value


def check_body(body: RigidBody, where: str, *, moving: bool = True, rigid: bool = True) -> RigidBody:
    """Physical validity: positive mass (moving bodies), finite numbers and, when `rigid`, an
    inertia positive semi-definite about the CoM with the triangle inequality on its principal
    moments (rigid=False for a part merged into a body, which is checked whole)."""
    mass = _finite(body.mass, f"{where} mass")
    if mass < 0 or (moving and mass == 0):
        raise ModelError(f"{where} mass must be > 0 kg, got {body.mass!r}")
    for k, c in enumerate(body.com):
        _finite(c, f"{where} centre of mass [{k}]")
    for k, v in enumerate(body.inertia):
        _finite(v, f"{where} inertia [{k}]")
    if not rigid:
        return body
    import numpy as np
    eig = np.linalg.eigvalsh(np.array(body.inertia_matrix(), dtype=float))
    scale = max(1e-300, float(np.max(np.abs(eig))))
    if eig[0] < -1e-12 * scale:
        raise ModelError(f"{where} inertia is not positive semi-definite (principal moments "
                         f"{', '.join(f'{e:.6g}' for e in eig)} kg m^2)")
    a, b, c = sorted(float(e) for e in eig)
    if a + b < c - 1e-9 * scale:
        raise ModelError(f"{where} inertia violates the triangle inequality (principal moments "
                         f"{a:.6g} + {b:.6g} < {c:.6g} kg m^2): no rigid body has it")
    return body


def _path_to(parents, i: int) -> set[int]:
    """Body i and every body it hangs on (its support, Featherstone's kappa)."""
    path = set()
    while i != -1:
        path.add(i)
        i = parents[i]
    return path


def validate_chain(model: ChainModel) -> ChainModel:
    """Raises ModelError naming the offending value; returns the model unchanged.

    The bodies form a tree in depth-first order: parents[i] is -1 (the base) or a body before
    i on the path from the base to body i - 1, so that every body's subtree follows it
    contiguously (the order Pinocchio's URDF parser gives, and the one the tree recursions of
    the derivation assume)."""
    check_c_identifier(model.name)
    if model.n < 1:
        raise ModelError("the chain has no moving joint between its base and its tip")
    gravity_vector(model.gravity)
    if len(model.parents) != model.n or len(model.bodies) != model.n:
        raise ModelError(f"the chain has {model.n} joints, {len(model.parents)} parents and "
                         f"{len(model.bodies)} body names: give one of each per joint")
    for i, parent in enumerate(model.parents):
        if isinstance(parent, bool) or not isinstance(parent, int) or not -1 <= parent < i:
            raise ModelError(f"body {i}'s parent must be a body before it (-1 .. {i - 1}), got {parent!r}")
        if parent not in (-1, i - 1) and parent not in _path_to(model.parents, i - 1):
            raise ModelError(f"body {i} ('{model.bodies[i]}') hangs on body {parent}, whose subtree body "
                             f"{i - 1} has already left: order the bodies depth first (each body's subtree "
                             "right after it)")
    names = [f.name for f in model.frames]
    for f in model.frames:
        if not -1 <= f.body < model.n or names.count(f.name) > 1:
            raise ModelError(f"frame '{f.name}' must be named once and lie on a body (-1 .. {model.n - 1}), "
                             f"got body {f.body}")
    missing = set(model.selected_frames) - set(names)
    if missing:
        raise ModelError(f"the selected frames {', '.join(sorted(missing))} are not frames of the model")
    carriers = set(model.parents)
    for i, j in enumerate(model.joints):
        where = f"joint '{j.name}'"
        if j.type not in JOINT_TYPES:
            raise ModelError(f"{where} has type {j.type!r}; supported moving joints: {', '.join(JOINT_TYPES)}")
        norm = math.sqrt(sum(_finite(a, f"{where} axis") ** 2 for a in j.axis))
        if abs(norm - 1) > 1e-12:
            raise ModelError(f"{where} axis must be a unit vector, got {list(j.axis)!r}")
        for v in (*j.origin.rotation, *j.origin.translation):
            _finite(v, f"{where} origin")
        # an empty body that others hang on is a frame between two joints (MJCF's several joints
        # in one body): its children carry the mass its joint moves
        check_body(j.body, f"body of {where}", moving=not (j.body.is_empty() and i in carriers))
        # the settings a file gives as they are (overlay, DH): the model files' rule; the
        # derived values above (composed origins, merged bodies) may hold rounding residues
        for key in ("rotor_inertia", "viscous_friction", "coulomb_friction", "coulomb_smoothing"):
            if _number(getattr(j, key), f"{where} {key}") < 0:
                raise ModelError(f"{where} {key} must be >= 0, got {getattr(j, key)!r}")
        if _number(j.gear_ratio, f"{where} gear_ratio") == 0:
            raise ModelError(f"{where} gear_ratio must be non-zero, got {j.gear_ratio!r}")
        if j.lower is not None and j.upper is not None and j.lower > j.upper:
            raise ModelError(f"{where} has limits lower = {j.lower!r} > upper = {j.upper!r}")
        for key in ("velocity_limit", "effort_limit"):
            if getattr(j, key) is not None and getattr(j, key) < 0:
                raise ModelError(f"{where} {key.replace('_limit', '')} limit must be >= 0, got {getattr(j, key)!r}")
    return model
