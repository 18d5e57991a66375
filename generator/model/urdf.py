"""URDF files (and xacro files, expanded by the xacro package) as ChainModels.

    load_urdf(path, base=None, tip=None, name=None, gravity=None, overlay=None,
              exact_geometry=False, lock=None, mimic="refuse") -> ChainModel

**Parsing.** The file is read by generator.model.source_file (regular file, size cap, UTF-8), then
parsed by defusedxml (the standard library's parser made safe) with DTDs forbidden: a URDF
needs no `<!DOCTYPE>`, and refusing it refuses every entity expansion ("billion laughs") and
external reference before anything is expanded. The subset of URDF the dynamics uses
(links' <inertial>, joints' type, parent, child, <origin>, <axis>, <limit>, <mimic>,
<dynamics>) is checked on that tree (names, joint types, every number finite and within +-1e9) and read
from it; visuals, collisions, materials and meshes are never read, so `package://` names
stay strings and no file but the URDF is opened. (yourdfpy reads the same subset the same
way, but imports trimesh, 0.75 s of the 2 s a 7-joint generation may take.)

**The tree** (no `tip`). Every revolute, continuous and prismatic joint below `base` (default:
the root link) is a degree of freedom, but those in `lock` ({name: value}, rad or m): the
order is Pinocchio's URDF parser's, depth first with each link's child joints by name
(urdfdom keeps them in a std::map, so the file's order does not count), and ChainModel.parents
is Pinocchio's `model.parents`. Fixed joints weld their child links to the body they hang on;
a locked joint is welded the same way at its value (its motion, joint_motion, composed into
the placement), as pin.buildReducedModel does. A floating joint inside the file, a planar
joint anywhere, and a <mimic> joint not locked, are refused, the latter unless `mimic` is "independent": then it is a
joint of its own (Pinocchio's buildModelFromUrdf(..., mimic=False) reads it so). The tip frame
is the last link of the last body (in that order). **Floating base** (`floating_base`,
--floating-base, an overlay's floating_base = true): joint 0 is a free joint "root_joint" on
the world carrying the base link and every link fixed to it, the tree hanging on it, as
Pinocchio's buildModelFromUrdf(path, JointModelFreeFlyer()) reads the file (q = (x, y, z, qx,
qy, qz, qw), v = (v, omega) of the base in the base frame; gravity is then in the world frame). A tree below `base` that is a single path
(one leaf) and locks nothing is loaded as the chain below, exactly as before trees were read;
a tree whose leaves all hang off fixed joints of one chain (UR10: ee_link, tool0, base) is that
chain whichever way it is loaded.

**The chain** (`tip` given: a serial sub-chain; no lock then). `base` and `tip` select a path
of joints. Its revolute, continuous and prismatic joints are the chain's
moving joints, in order; its fixed joints compose into the next moving joint's origin (or
into the tip transform after the last one). Floating and planar joints on the path are
refused, and so are mimic joints unless `mimic` is "independent". Everything else is welded at q = 0:

* links fixed to a moving link (fixed joints on the path, and whole side branches, whatever
  their joints' types, including everything below the tip) are merged into its body: masses
  add, inertias move to the common centre of mass (rotation, then the parallel-axis theorem);
* links welded to the base, above it or beside it never move and are dropped.

ChainModel.notes records each weld, one line each, e.g.
"locked at 0 and merged into panda_hand: panda_finger_joint1, panda_finger_joint2"; a tree's
notes name what was merged into each body ("merged into l1: j2 locked at 0.4 rad, jx"), what
is fixed to the world, and the mimic joints read as independent.

**Frames.** The base frame is the base link's frame; gravity is given in it (default
(0, 0, -9.81)). ChainJoint.origin is the joint frame in the previous body's frame at q = 0
(URDF's `<origin xyz rpy>`, R = Rz(yaw) Ry(pitch) Rx(roll)); the axis is normalised. Body
i's frame is its moving link's frame; its inertia is about its centre of mass in that frame
(`<inertial><origin>` places the CoM and rotates the tensor: I = R I_urdf R^T). The tip transform is the tip link's frame in the last body's frame.
A continuous joint is revolute with continuous=True and q its angle (not cos/sin). Every link
placed on a body (a moving link at the identity, the links merged into it at their placements
in its frame; the base link and the links welded to it on the base, body -1) is a named frame
(ChainModel.frames, in the file's link order); a tree or floating base selects by default the
leaf links (no child joint) of its leaf bodies (or a leaf body's own link), a serial chain
none (chain.leaf_frames).

**Snapping** (docs/spatial.md). Every rpy angle (joint origins and inertial origins) that is a
multiple k pi/2 rounded to the decimals it is written with, at least chain.MIN_SNAP_DECIMALS
(3) of them, is that multiple: "1.5708", "1.571", "3.14159265359" become pi/2, pi/2, pi;
"1.57" or "2" stay as written. Each snapped angle is recorded in ChainModel.snapped (the
banner lists them with the largest change); rotation entries within 1e-12 of 0/+-1 (what
cos(pi/2) leaves, or an exporter's 1e-16 angles) are then set to them. exact_geometry=True
(--exact-geometry, an overlay's exact_geometry = true) keeps the written angles.
snapped_urdf_text(path) is the file with the snapped angles written out, for Pinocchio's
parser (generator.verification.engines) to read the geometry the generated code has.

**Friction.** A joint's `<dynamics damping friction>` is its viscous friction (N m s/rad)
and Coulomb friction (N m, sign(qd)), as Drake, MuJoCo and Gazebo read damping; an overlay's
viscous_friction / coulomb_friction override them.

**Overlay** (`overlay=`): the motor and friction data URDF cannot carry, as parsed from an
overlay file (generator.model.overlay): {"defaults": {key: value}, "joint": {name: {key: value}}}
with keys rotor_inertia, gear_ratio, viscous_friction, coulomb_friction, coulomb_smoothing.
"""
from __future__ import annotations

import dataclasses
import difflib
import hashlib
import math
import re
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from xml.etree.ElementTree import tostring

from .contacts import contact_gain, parse_contacts, resolve_contacts
from .chain import (ChainJoint, ChainModel, DEFAULT_SPATIAL_GRAVITY, Frame, RigidBody, Transform, rotation_rpy,
                    check_body, combine_bodies, joint_motion, leaf_frames, serial_parents, snapped_angle,
                    validate_chain)
from .joint_types import FREE, URDF_MOVING_TYPES
from .planar import MAX_FILE_BYTES, MAX_LINKS, ModelError, _number, _unknown_key, parse_decimal
from .source_file import read_bytes
from .xacro_file import expand_xacro, is_xacro

MOVING_TYPES = tuple(URDF_MOVING_TYPES)            # the URDF type strings of the chain's joints
URDF_JOINT_TYPES = (*MOVING_TYPES, "fixed", "floating", "planar")
JOINT_SETTINGS = ("rotor_inertia", "gear_ratio", "viscous_friction", "coulomb_friction",
                  "coulomb_smoothing")
INERTIA_KEYS = ("ixx", "ixy", "ixz", "iyy", "iyz", "izz")

# Numeric attributes this loader reads: (element path below <robot>, attribute, count, required).
_NUMBERS = (
    ("joint/origin", "xyz", 3, False), ("joint/origin", "rpy", 3, False),
    ("joint/axis", "xyz", 3, False),
    ("joint/dynamics", "damping", 1, False), ("joint/dynamics", "friction", 1, False),
    *(("joint/limit", key, 1, False) for key in ("lower", "upper", "effort", "velocity")),
    ("link/inertial/origin", "xyz", 3, False), ("link/inertial/origin", "rpy", 3, False),
    ("link/inertial/mass", "value", 1, True),
    *(("link/inertial/inertia", key, 1, True) for key in INERTIA_KEYS),
)


def _fail(path, message: str) -> ModelError:
    return ModelError(f"{path}: {message}")


# -- reading and checking the XML -------------------------------------------------------------

def _safe_tree(data: bytes, path):
    """The XML tree, or a ModelError: no DTD (so no entities), well-formed, declared UTF-8."""
    import defusedxml.ElementTree as safe_et
    from defusedxml import DefusedXmlException
    from xml.etree.ElementTree import ParseError

    declared = re.match(rb"\s*<\?xml[^>]*encoding\s*=\s*[\"']([A-Za-z0-9._-]+)", data)
    if declared and declared.group(1).lower() not in (b"utf-8", b"utf8", b"us-ascii", b"ascii"):
        raise _fail(path, f"the XML declares encoding {declared.group(1).decode()!r}; "
                          "save the URDF as UTF-8")
    try:
        root = safe_et.fromstring(data, forbid_dtd=True)
    except DefusedXmlException:
        raise _fail(path, "the XML has a <!DOCTYPE> (DTD) or entity declarations, which URDF does not "
                          "use and which are refused for safety (entity expansion, external files)") from None
    except ParseError as exc:
        raise _fail(path, f"is not well-formed XML ({exc})") from None
    if root.tag != "robot":
        raise _fail(path, f"the root element is <{root.tag}>, not <robot>: this is not a URDF file")
    return root


def _number_list(text: str, count: int, where: str, path) -> list[float]:
    parts = text.split()
    try:
        values = [parse_decimal(p) for p in parts]
    except ValueError:
        raise _fail(path, f"{where} = {text!r} is not {'a number' if count == 1 else f'{count} numbers'}") from None
    if len(values) != count:
        raise _fail(path, f"{where} = {text!r} must have {count} number{'s' * (count > 1)}")
    for v in values:
        if not math.isfinite(v):
            raise _fail(path, f"{where} = {text!r} is not finite")
    try:                  # the model files' rule; an exporter's residue below 1e-12 reads as 0
        return [_number(v, where, residue_is_zero=True) for v in values]
    except ModelError as exc:
        raise _fail(path, str(exc)) from None


def _check_elements(root, path) -> None:
    """Every element and number the loader reads, checked with a clear message."""
    if not root.get("name"):
        raise _fail(path, "the <robot> element has no name attribute")
    for tag in ("link", "joint"):
        for k, element in enumerate(root.findall(tag), start=1):
            if not element.get("name"):
                raise _fail(path, f"<{tag}> number {k} has no name attribute")
    for joint in root.findall("joint"):
        where = f"joint '{joint.get('name')}'"
        kind = joint.get("type")
        if kind not in URDF_JOINT_TYPES:
            raise _fail(path, f"{where} has unknown type {kind!r}; URDF joint types are "
                              f"{', '.join(URDF_JOINT_TYPES)}")
        for end in ("parent", "child"):
            element = joint.find(end)
            if element is None or not element.get("link"):
                raise _fail(path, f"{where} has no <{end} link=\"...\"/>")
    for element_path, attribute, count, required in _NUMBERS:
        owner_tag, _, rest = element_path.partition("/")
        for owner in root.findall(owner_tag):
            for element in owner.findall(rest):
                where = f"{owner_tag} '{owner.get('name')}' <{rest.rsplit('/', 1)[-1]} {attribute}>"
                text = element.get(attribute)
                if text is not None:
                    _number_list(text, count, where, path)
                elif required:
                    raise _fail(path, f"{where} is missing")
    for link in root.findall("link"):
        for inertial in link.findall("inertial"):
            for needed in ("mass", "inertia"):
                if inertial.find(needed) is None:
                    raise _fail(path, f"link '{link.get('name')}' has an <inertial> without <{needed}>")


@dataclass(frozen=True)
class _Inertial:
    mass: float
    inertia: tuple                   # ixx, ixy, ixz, iyy, iyz, izz about the CoM
    origin: Transform                # the CoM frame in the link frame


@dataclass(frozen=True)
class _Link:
    name: str
    inertial: _Inertial | None


@dataclass(frozen=True)
class _Limit:
    lower: float | None
    upper: float | None
    velocity: float | None
    effort: float | None


@dataclass(frozen=True)
class _Joint:
    name: str
    type: str
    parent: str
    child: str
    origin: Transform
    axis: tuple
    limit: _Limit | None
    mimic: str | None                # the mimicked joint's name
    damping: float | None            # <dynamics damping>: viscous friction, N m s/rad (N s/m)
    friction: float | None           # <dynamics friction>: Coulomb friction, N m (N)


def _numbers(element, attribute: str, default):
    """An already checked attribute (see _check_elements) as floats, or the default."""
    text = None if element is None else element.get(attribute)
    return tuple(_number_list(text, len(text.split()), attribute, None)) if text is not None else default


def _rpy(element, where: str, snaps: list | None) -> tuple[float, float, float]:
    """An <origin>'s rpy angles, each written right angle snapped to k pi/2 and recorded in
    `snaps` (None: exact geometry, the written numbers as they are)."""
    text = None if element is None else element.get("rpy")
    if text is None:
        return (0.0, 0.0, 0.0)
    return tuple(snapped_angle(part, f"{where} <origin rpy> {axis}", snaps)
                 for part, axis in zip(text.split(), ("roll", "pitch", "yaw")))


def _origin_of(element, where: str, snaps: list | None) -> Transform:
    """URDF's <origin xyz rpy> (identity when absent), written right angles and rotation entries snapped."""
    return Transform(rotation_rpy(*_rpy(element, where, snaps)), _numbers(element, "xyz", (0.0, 0.0, 0.0)))


def _origins(root):
    """(<origin> element or None, where) of every joint and every link's <inertial>, in file order."""
    for link in root.findall("link"):
        inertial = link.find("inertial")
        if inertial is not None:
            yield inertial.find("origin"), f"link '{link.get('name')}' <inertial>"
    for joint in root.findall("joint"):
        yield joint.find("origin"), f"joint '{joint.get('name')}'"


def _parse(root, snaps: list | None) -> tuple[list[_Link], list[_Joint]]:
    """The links and joints of a checked tree: only what the dynamics uses (no visuals,
    collisions, materials or meshes are read, so none can fail or open a file)."""
    origins = {where: _origin_of(element, where, snaps) for element, where in _origins(root)}
    links = []
    for link in root.findall("link"):
        inertial = link.find("inertial")
        if inertial is not None:
            i = inertial.find("inertia")
            inertial = _Inertial(_numbers(inertial.find("mass"), "value", (0.0,))[0],
                                 tuple(_numbers(i, k, None)[0] for k in INERTIA_KEYS),
                                 origins[f"link '{link.get('name')}' <inertial>"])
        links.append(_Link(link.get("name"), inertial))
    joints = []
    for joint in root.findall("joint"):
        limit = joint.find("limit")
        if limit is not None:
            value = lambda key: _numbers(limit, key, (None,))[0]
            limit = _Limit(value("lower"), value("upper"), value("velocity"), value("effort"))
        mimic = joint.find("mimic")
        dynamics = joint.find("dynamics")
        joints.append(_Joint(joint.get("name"), joint.get("type"), joint.find("parent").get("link"),
                             joint.find("child").get("link"), origins[f"joint '{joint.get('name')}'"],
                             _numbers(joint.find("axis"), "xyz", (1.0, 0.0, 0.0)), limit,
                             None if mimic is None else mimic.get("joint", ""),
                             _numbers(dynamics, "damping", (None,))[0], _numbers(dynamics, "friction", (None,))[0]))
    return links, joints


# -- the kinematic tree ------------------------------------------------------------------------

@dataclass
class _Tree:
    links: dict                      # name -> _Link
    joints: dict                     # name -> _Joint
    parent_joint: dict               # child link name -> Joint
    children: dict = field(default_factory=dict)   # link name -> [Joint]
    roots: tuple = ()


def _tree(parsed, path) -> _Tree:
    robot_links, robot_joints = parsed
    links, joints = {}, {}
    for link in robot_links:
        if link.name in links:
            raise _fail(path, f"link '{link.name}' is defined twice")
        links[link.name] = link
    parent_joint, children = {}, {name: [] for name in links}
    for joint in robot_joints:
        if joint.name in joints:
            raise _fail(path, f"joint '{joint.name}' is defined twice")
        joints[joint.name] = joint
        for end in (joint.parent, joint.child):
            if end not in links:
                raise _fail(path, f"joint '{joint.name}' refers to link '{end}', which is not defined")
        if joint.child in parent_joint:
            raise _fail(path, f"link '{joint.child}' has two parents (joints '{parent_joint[joint.child].name}' "
                              f"and '{joint.name}'): a URDF must be a tree")
        parent_joint[joint.child] = joint
        children[joint.parent].append(joint)
    roots = tuple(name for name in links if name not in parent_joint)
    reached, stack = set(), list(roots)
    while stack:
        name = stack.pop()
        reached.add(name)
        stack += [j.child for j in children[name]]
    if len(reached) < len(links):
        loop = sorted(set(links) - reached)
        raise _fail(path, f"the joints form a loop through links {', '.join(loop)}: a URDF must be a tree")
    if len(roots) > 1:
        raise _fail(path, f"the links form {len(roots)} separate trees (roots {', '.join(roots)}); "
                          "connect them with joints or remove the extra links")
    if not roots:
        raise _fail(path, "the file defines no link")
    return _Tree(links, joints, parent_joint, children, roots)


def _subtree(tree: _Tree, link: str, *, by_name: bool = False):
    """The joints below `link`, depth first, each link's children in the file's order or
    (by_name) by joint name; a loop, not recursion: a branch 1000 joints deep must not
    exhaust Python's stack."""
    children = (lambda name: iter(sorted(tree.children[name], key=lambda j: j.name))) if by_name \
        else (lambda name: iter(tree.children[name]))
    stack = [children(link)]
    while stack:
        joint = next(stack[-1], None)
        if joint is None:
            stack.pop()
        else:
            yield joint
            stack.append(children(joint.child))


def _leaves(tree: _Tree, base: str) -> list[str]:
    return [name for name in [base, *(j.child for j in _subtree(tree, base))] if not tree.children[name]]


def _checked_link(tree: _Tree, role: str, name: str, path) -> None:
    if name not in tree.links:
        raise _fail(path, f"the {role} link '{name}' is not defined in the file{_close(name, tree.links)}")


def _select(tree: _Tree, base: str, tip: str, path) -> list:
    """The joints from base to tip."""
    chain, link = [], tip
    while link != base:
        joint = tree.parent_joint.get(link)
        if joint is None:
            raise _fail(path, f"the tip link '{tip}' is not below the base link '{base}'")
        chain.append(joint)
        link = joint.parent
    return chain[::-1]


def _close(name: str, names) -> str:
    close = difflib.get_close_matches(name, sorted(names), n=1)
    return f"; did you mean '{close[0]}'?" if close else ""


# -- bodies ------------------------------------------------------------------------------------

def _link_body(link) -> RigidBody:
    """The link's own inertial, in the link frame (massless when it has none)."""
    inertial = link.inertial
    if inertial is None:
        return RigidBody(0.0)
    return RigidBody(inertial.mass, (0.0, 0.0, 0.0), inertial.inertia).expressed_in(inertial.origin)


class _Body:
    """A body being assembled: links welded to it, placed in its frame. The base's (joint
    None) only records what is welded to the world: those links never move."""

    def __init__(self, joint, path):
        self.joint, self.path = joint, path
        self.body = RigidBody(0.0)
        self.welded: dict[str, list[str]] = {}          # link it hangs from -> welded joints
        self.links: list[tuple[str, Transform]] = []    # its links and their placements: its frames

    def add(self, link, placement: Transform) -> None:
        self.links.append((link.name, placement))
        if self.joint is None:
            return
        own = _link_body(link)
        # a link alone may be a placeholder, as HyQ's base_link (1e-6 kg, an inertia no rigid
        # body has) fixed to its trunk: the merged body is what must be rigid (_chain_joint)
        check_body(own, f"{self.path}: link '{link.name}'", moving=False, rigid=False)
        self.body = combine_bodies(self.body, own.expressed_in(placement))


def _weld_branches(tree: _Tree, body: _Body, link: str, placement: Transform, on_path: set) -> None:
    """Everything hanging off `link` but not on the chain, locked at q = 0, into `body`."""
    for joint in tree.children[link]:
        if joint.name not in on_path:
            _weld(tree, body, joint, placement, body.welded.setdefault(link, []))


def _weld(tree: _Tree, body: _Body, joint, placement: Transform, names: list) -> None:
    """joint's child and its whole subtree, at q = 0, into `body` (`placement`: the joint's
    parent link in the body frame); the welded joints' names are appended to `names`. Depth
    first by a stack (as _subtree), in the order of the file."""
    stack = [(joint, placement)]
    while stack:
        joint, placement = stack.pop()
        names.append(joint.name)
        child_placement = placement.compose(joint.origin)
        body.add(tree.links[joint.child], child_placement)
        stack += [(deeper, child_placement) for deeper in reversed(tree.children[joint.child])]


MIMIC_POLICIES = ("refuse", "independent")
MIMIC_HINT = "read it as a joint of its own (--mimic independent, mimic = \"independent\" in an overlay)"


def _check_moving_link(joint, tree: _Tree, path) -> None:
    if tree.links[joint.child].inertial is None:
        raise _fail(path, f"link '{joint.child}', moved by joint '{joint.name}', has no <inertial>; give it "
                          "one (with mass 0 if its mass is all in links fixed to it)")


def _refuse_floating_or_planar(joint, path) -> None:
    if joint.type == "floating":
        raise _fail(path, f"joint '{joint.name}' is a floating joint inside the tree, which is not generated "
                          f"(a floating base is the root link's: load the tree below it as a floating base, "
                          f"--base {joint.child} --floating-base)")
    if joint.type == "planar":
        raise _fail(path, f"joint '{joint.name}' is a planar joint, which is not supported (trees of "
                          f"{', '.join(MOVING_TYPES[:-1])} and {MOVING_TYPES[-1]} joints); load the tree "
                          f"below it (--base {joint.child}) or make it fixed")


def _check_path_joint(joint, tree: _Tree, path, mimic: str) -> None:
    _refuse_floating_or_planar(joint, path)
    if joint.mimic is not None and mimic != "independent":
        raise _fail(path, f"joint '{joint.name}' on the chain mimics joint '{joint.mimic}', which is not "
                          f"generated (a coupled joint); {MIMIC_HINT}")
    if joint.type in MOVING_TYPES:
        _check_moving_link(joint, tree, path)


def _check_tree_joint(joint, tree: _Tree, path, locked: Mapping, mimic: str) -> None:
    """A joint of a tree loaded whole: no floating or planar joint anywhere, a mimic joint
    locked or read as independent, a moving link with an <inertial>."""
    _refuse_floating_or_planar(joint, path)
    if joint.name in locked or joint.type not in MOVING_TYPES:
        return
    if joint.mimic is not None and mimic != "independent":
        raise _fail(path, f"joint '{joint.name}' mimics joint '{joint.mimic}', which is not generated "
                          f"(a coupled joint); lock it (--lock {joint.name}[=VALUE]) or {MIMIC_HINT}")
    _check_moving_link(joint, tree, path)


def _checked_locks(tree: _Tree, root: str, below: list, locked: Mapping, path) -> dict[str, float]:
    """The locked joints' values, each checked: a moving joint of the file below the root."""
    moving = [j.name for j in tree.joints.values() if j.type in MOVING_TYPES]
    below = {j.name for j in below}
    values = {}
    for name, value in locked.items():
        joint = tree.joints.get(name)
        if joint is None:
            raise _fail(path, f"the locked joint '{name}' is not defined in the file{_close(name, moving)}")
        if joint.type not in MOVING_TYPES:
            raise _fail(path, f"the locked joint '{name}' is a {joint.type} joint; only "
                              f"{', '.join(MOVING_TYPES[:-1])} and {MOVING_TYPES[-1]} joints are locked")
        if name not in below:
            raise _fail(path, f"the locked joint '{name}' is not below the base link '{root}'")
        try:
            values[name] = _number(value, f"the value of the locked joint '{name}'")
        except ModelError as exc:
            raise _fail(path, str(exc)) from None
    return values


def _unit_axis(joint, path) -> tuple[float, float, float]:
    axis = [float(a) for a in joint.axis]
    norm = math.sqrt(sum(a * a for a in axis))
    if norm == 0:
        raise _fail(path, f"joint '{joint.name}' has a zero <axis>; give the direction it moves along")
    if norm == 1:
        return tuple(axis)
    return tuple(a / norm for a in axis)


def _chain_joint(body: _Body, origin: Transform, joint, path) -> ChainJoint:
    limit = joint.limit
    bounded = joint.type != "continuous" and limit is not None
    lower = limit.lower if bounded else None
    upper = limit.upper if bounded else None
    where = f"the body moved by joint '{joint.name}' ({', '.join([joint.child, *body.welded])})"
    if not body.body.mass > 0:
        raise _fail(path, f"{where} has mass {body.body.mass!r} kg after merging; moving bodies need a mass > 0")
    check_body(body.body, f"{path}: {where}")
    for attribute in ("damping", "friction"):
        value = getattr(joint, attribute)
        if value is not None and value < 0:
            raise _fail(path, f"joint '{joint.name}' <dynamics {attribute}> = {value!r} is negative; "
                              "friction coefficients are >= 0")
    kind = FREE if joint.type == "floating" else URDF_MOVING_TYPES[joint.type]
    return ChainJoint(
        name=joint.name, type=kind.name,
        origin=origin, axis=_unit_axis(joint, path), body=body.body,
        continuous=joint.type == "continuous", lower=lower, upper=upper,
        velocity_limit=limit.velocity if limit is not None else None,
        effort_limit=limit.effort if limit is not None else None,
        viscous_friction=joint.damping or 0.0, coulomb_friction=joint.friction or 0.0)


def _joint_notes(bodies: list[_Body]) -> list[str]:
    """What the moving joints' own elements made of them: friction, mimics read as independent."""
    notes = []
    with_dynamics = [b.joint.name for b in bodies if b.joint.damping or b.joint.friction]
    if with_dynamics:
        notes.append("<dynamics damping friction> read as viscous and Coulomb friction (an overlay's "
                     f"values override them): {', '.join(with_dynamics)}")
    mimics = [f"{b.joint.name} (mimics {b.joint.mimic})" for b in bodies if b.joint.mimic is not None]
    if mimics:
        notes.append(f"mimic joints read as joints of their own: {', '.join(mimics)}")
    return notes


def _notes(bodies: list[_Body], base_welds: list[str], base: str, composed: list[str]) -> tuple[str, ...]:
    notes = _joint_notes(bodies)
    if composed:
        notes.append(f"fixed joints on the chain, composed: {', '.join(composed)}")
    for body in bodies:
        for link, names in body.welded.items():
            notes.append(f"locked at 0 and merged into {link}: {', '.join(names)}")
    if base_welds:
        notes.append(f"fixed to the world with {base}, ignored: {', '.join(base_welds)}")
    return tuple(notes)


def _build_chain(tree: _Tree, base: str, chain: list, path, mimic: str):
    """(ChainJoints, tip Transform, notes) of the selected path."""
    on_path = {j.name for j in chain}
    for joint in chain:
        _check_path_joint(joint, tree, path, mimic)
    bodies, origins, composed = [], [], []
    placement = Transform()                 # current link in the current body's (or base) frame
    current = None                          # the body being assembled (None: the base)
    base_body = _Body(None, path)           # collects what is welded to the world, to note it
    for link_before, joint in zip([base] + [j.child for j in chain], chain):
        target = current or base_body
        _weld_branches(tree, target, link_before, placement, on_path)
        placement = placement.compose(joint.origin)
        if joint.type in MOVING_TYPES:
            origins.append(placement)
            current = _Body(joint, path)
            bodies.append(current)
            placement = Transform()
        else:
            composed.append(joint.name)
        (current or base_body).add(tree.links[joint.child], placement)     # (the base's: a frame only)
    if current is None:
        raise _fail(path, f"there is no moving joint between the base link '{base}' and the tip link "
                          f"'{chain[-1].child if chain else base}'")
    _weld_branches(tree, current, chain[-1].child, placement, on_path)     # all below the tip
    base_welds = [name for names in base_body.welded.values() for name in names]
    above = [j.name for j in tree.joints.values() if not _below(tree, j.parent, base)]
    joints = [_chain_joint(b, o, b.joint, path) for b, o in zip(bodies, origins)]
    return joints, placement, _notes(bodies, base_welds + above, base, composed), _frames(tree, base, base_body, bodies)


def _frames(tree: _Tree, base: str, world: _Body, bodies: list[_Body]) -> tuple[Frame, ...]:
    """Every link placed on a body (on the base, -1, the base link and the links welded to it),
    in the file's link order."""
    placed = {base: (-1, Transform())} | {name: (-1, p) for name, p in world.links}
    for k, body in enumerate(bodies):
        placed.update({name: (k, p) for name, p in body.links})
    return tuple(Frame(name, *placed[name]) for name in tree.links if name in placed)


def _leaf_links(tree: _Tree) -> set[str]:
    return {name for name, joints in tree.children.items() if not joints}


def _below(tree: _Tree, link: str, base: str) -> bool:
    while link != base:
        joint = tree.parent_joint.get(link)
        if joint is None:
            return False
        link = joint.parent
    return True


# The free joint a floating base adds on top of the root link (Pinocchio's name for it).
ROOT_JOINT = "root_joint"


def _root_joint(root: str) -> _Joint:
    """The free joint of a floating base: the world to the root link, its frame the world's at q = 0."""
    return _Joint(ROOT_JOINT, "floating", "world", root, Transform(), (0.0, 0.0, 1.0), None, None, None, None)


def _build_tree(tree: _Tree, root: str, locked: Mapping, mimic: str, path, floating: bool = False):
    """(ChainJoints, parents, tip link, tip Transform, notes, locked values) of every moving
    joint below `root`, in Pinocchio's order (depth first, each link's children by joint name:
    urdfdom keeps the joints in a std::map), the locked ones welded at their values like fixed ones.
    `floating`: joint 0 is a free joint carrying the root link (and every link fixed to it),
    as Pinocchio's buildModelFromUrdf(path, JointModelFreeFlyer()) reads the file."""
    below = list(_subtree(tree, root, by_name=True))
    values = _checked_locks(tree, root, below, locked, path)
    for joint in below:
        _check_tree_joint(joint, tree, path, values, mimic)
    moving = [j.name for j in below if j.type in MOVING_TYPES]
    if not moving and not floating:
        raise _fail(path, f"there is no moving joint below the base link '{root}'")
    if moving and set(moving) <= set(values) and not floating:
        raise _fail(path, f"every moving joint below the base link '{root}' is locked ({', '.join(moving)}): "
                          "nothing would move; unlock one")
    bodies, origins, parents = [], [], []
    world = _Body(None, path)
    welds: dict[int, list[str]] = {}        # body (-1 the world) -> its welded joints, for the notes
    at = {root: (-1, Transform())}          # link -> (its body, its frame in the body's frame)
    tip = (root, Transform())
    if floating:
        _check_moving_link(_root_joint(root), tree, path)
        bodies.append(_Body(_root_joint(root), path))
        origins.append(Transform())
        parents.append(-1)
        bodies[0].add(tree.links[root], Transform())
        at[root] = (0, Transform())
    for joint in below:
        body, placement = at[joint.parent]
        placement = placement.compose(joint.origin)
        if joint.type in MOVING_TYPES and joint.name not in values:
            origins.append(placement)
            parents.append(body)
            bodies.append(_Body(joint, path))
            body, placement = len(bodies) - 1, Transform()
        else:
            text = joint.name
            if joint.name in values:
                kind = URDF_MOVING_TYPES[joint.type]
                placement = placement.compose(joint_motion(kind, _unit_axis(joint, path), values[joint.name]))
                text += f" locked at {values[joint.name]:g} {kind.position_unit}"
            welds.setdefault(body, []).append(text)
            (bodies[body] if body >= 0 else world).welded.setdefault(joint.parent, []).append(joint.name)
        (bodies[body] if body >= 0 else world).add(tree.links[joint.child], placement)
        at[joint.child] = (body, placement)
        if body == len(bodies) - 1:
            tip = (joint.child, placement)  # the last link of the last body: its frame is the tip
    notes = _joint_notes(bodies)
    if floating:
        notes.insert(0, f"floating base: {ROOT_JOINT} (a free joint) carries {root} on the world")
    for k, names in sorted(welds.items()):
        if k >= 0:
            notes.append(f"merged into {bodies[k].joint.child}: {', '.join(names)}")
    above = [j.name for j in tree.joints.values() if not _below(tree, j.parent, root)]
    if welds.get(-1) or above:
        notes.append(f"fixed to the world with {root}, ignored: {', '.join(welds.get(-1, []) + above)}")
    joints = [_chain_joint(b, o, b.joint, path) for b, o in zip(bodies, origins)]
    return joints, tuple(parents), tip[0], tip[1], tuple(notes), values, _frames(tree, root, world, bodies)


# -- overlay -----------------------------------------------------------------------------------

def apply_overlay(joints: list[ChainJoint], overlay: Mapping | None, path, all_joints=()) -> list[ChainJoint]:
    """ChainJoints with the overlay's per-joint settings ([defaults] first, then [joint.NAME])."""
    if not overlay:
        return joints
    valid = set(JOINT_SETTINGS)
    for key in overlay:
        if key not in ("defaults", "joint"):
            raise _fail(path, str(_unknown_key(key, {"defaults", "joint"}, "in the overlay")))
    defaults = dict(overlay.get("defaults", {}))
    per_joint = dict(overlay.get("joint", {}))
    for table, where in [(defaults, "in [defaults]")] + [(v, f"in [joint.{k}]") for k, v in per_joint.items()]:
        if not isinstance(table, Mapping):
            raise _fail(path, f"{where.removeprefix('in ')} must be a table of settings")
        for key in table:
            if key not in valid:
                raise _fail(path, str(_unknown_key(key, valid, where)))
    names = [j.name for j in joints]
    for name in per_joint:
        if name not in names:
            hint = (f"it is not a moving joint between the base and the tip ({', '.join(names)})"
                    if name in all_joints else f"the chain's joints are {', '.join(names)}{_close(name, names)}")
            raise _fail(path, f"the overlay sets joint '{name}', but {hint}")
    return [dataclasses.replace(j, **{k: _as_float(v) for k, v in (defaults | dict(per_joint.get(j.name, {}))).items()})
            for j in joints]


def _as_float(value):
    """TOML integers as floats (1 and 1.0 must give the same model digest); the rest as given,
    for validate_chain to refuse with its message."""
    return float(value) if isinstance(value, (int, float)) and not isinstance(value, bool) else value


# -- entry point -------------------------------------------------------------------------------

def default_name(path) -> str:
    """The C prefix a URDF gets unless named: its file's stem as a lower-case C identifier
    ("UR5-robot.urdf" -> "ur5_robot", "arm.urdf.xacro" -> "arm"); the <robot> names in the
    wild are not prefixes anyone would pick (xArm7's "UF_ROBOT", Z1's "z1_description")."""
    stem = Path(path).stem
    if is_xacro(path) and stem.lower().endswith(".urdf"):      # robot.urdf.xacro -> robot
        stem = stem[:-len(".urdf")]
    name = re.sub(r"\W", "_", stem.strip().lower(), flags=re.ASCII) or "robot"
    return f"r{name}" if name[0].isdigit() or name[0] == "_" else name


def _checked_root(path, max_bytes: int):
    """(the checked element tree, the file's bytes: a xacro file's expansion)."""
    if is_xacro(path):
        data = expand_xacro(path, max_bytes=max_bytes)
    else:
        data = read_bytes(path, what="URDF file", kind="URDF", max_bytes=max_bytes)
    try:
        data.decode("utf-8")
    except UnicodeDecodeError:
        raise ModelError(f"URDF file {str(path)!r} is not UTF-8 text") from None
    root = _safe_tree(data, path)
    _check_elements(root, path)
    return root, data


def snapped_urdf_text(path, max_bytes: int = MAX_FILE_BYTES) -> str:
    """The URDF with every written right angle of an <origin rpy> replaced by the double load_urdf
    snaps it to (shortest repr), for a reference parser to read the same geometry; the rest
    of the tree is unchanged (comments and formatting are not kept)."""
    path = Path(path)
    root, _ = _checked_root(path, max_bytes)
    for element, where in _origins(root):
        if element is not None and element.get("rpy") is not None:
            element.set("rpy", " ".join(repr(a) for a in _rpy(element, where, [])))
    return tostring(root, encoding="unicode")


def load_urdf(path, *, base: str | None = None, tip: str | None = None, name: str | None = None,
              gravity=None, overlay: Mapping | None = None, exact_geometry: bool = False,
              lock: Mapping[str, float] | None = None, mimic: str = "refuse", floating_base: bool = False,
              max_links: int = MAX_LINKS, max_bytes: int = MAX_FILE_BYTES, contacts=(),
              contact_damping: float = 0.0) -> ChainModel:
    """The serial chain from `base` to `tip` of a URDF file, or without a tip the tree below
    `base` (its moving joints but the `lock`ed ones, {name: value}), validated; see the module
    doc. `exact_geometry` keeps every written angle as it is (no snapping to multiples of pi/2);
    `mimic` "independent" reads mimic joints as joints of their own ("refuse": refused);
    `floating_base` makes joint 0 a free joint carrying the base link (a tree, no tip);
    `contacts` "NAME[:3d|6d],..." (or a list) names frames (links) as contact frames
    (model/contacts.py), held by contact_dynamics with Baumgarte's velocity gain
    `contact_damping` (1/s, >= 0)."""
    path = Path(path)
    root, data = _checked_root(path, max_bytes)
    snaps = None if exact_geometry else []
    tree = _tree(_parse(root, snaps), path)
    if mimic not in MIMIC_POLICIES:
        raise _fail(path, f"mimic must be one of {', '.join(MIMIC_POLICIES)}, got {mimic!r}")
    base = tree.roots[0] if base is None else base
    _checked_link(tree, "base", base, path)
    if tip is not None:
        _checked_link(tree, "tip", tip, path)
        if floating_base:
            raise _fail(path, f"a floating base carries the whole tree below the base link '{base}', and the tip "
                              f"link '{tip}' selects a chain: drop the tip")
        if lock:
            raise _fail(path, f"a lock applies to a tree loaded whole, and the tip link '{tip}' selects a chain "
                              "(whose joints off it are locked at 0 already): drop the tip or the lock")
    elif not lock and not floating_base and len(leaves := _leaves(tree, base)) == 1:
        tip = leaves[0]                 # a single path is the chain it is, as it always was
    whole = tip is None
    if not whole:
        joints, tip_transform, notes, frames = _build_chain(tree, base, _select(tree, base, tip, path), path, mimic)
        parents, locked = serial_parents(len(joints)), {}
    else:
        joints, parents, tip, tip_transform, notes, locked, frames = _build_tree(tree, base, lock or {}, mimic, path,
                                                                          floating=floating_base)
    if len(joints) > max_links:
        raise _fail(path, f"the {'tree' if whole else 'chain'} has {len(joints)} moving joints, above the "
                          f"limit of {max_links}; "
                          "raise the limit explicitly (max_links=..., --max-links) if you really mean it")
    joints = apply_overlay(joints, overlay, path, tree.joints)
    model = ChainModel(
        name=name if name is not None else default_name(path),
        joints=tuple(joints), parents=parents,
        bodies=tuple(base if j.type == FREE.name else tree.joints[j.name].child for j in joints),
        tip=tip_transform,
        gravity=DEFAULT_SPATIAL_GRAVITY if gravity is None else tuple(_as_float(g) for g in gravity),
        base_link=base, tip_link=tip, notes=notes, snapped=tuple(snaps or ()),
        locked=tuple(sorted(locked.items())), source=str(path),
        source_sha256=hashlib.sha256(data).hexdigest(), frames=frames)
    model = dataclasses.replace(model, selected_frames=leaf_frames(model, _leaf_links(tree)))
    try:
        if contacts:
            model = dataclasses.replace(model, contacts=resolve_contacts(parse_contacts(contacts), frames),
                                        contact_damping=contact_gain(contact_damping))
        elif contact_damping:
            raise ModelError("a contact damping applies to contacts: give them too")
        return validate_chain(model)
    except ModelError as exc:
        raise _fail(path, str(exc)) from None
