"""The joint types a chain may have, as plain data: everything about a type that is not algebra.

Pinocchio keeps a joint type's behaviour in one joint-*.hpp; here it is split along the
layers so that imports flow one way. This table (numbers and strings, no sympy, no engine)
is what the loaders, the parameter tables, the identification and the reference engines
read; the derivation's joint models (derivation/spatial/joints.py: motion subspace,
transform, regrouping, diagonal bound) are keyed by the same names. A ChainJoint's `type`
is a key of JOINT_TYPES.

A new joint type is one JointType here and one joint model there; nothing else asks which
type a joint has.
"""
from __future__ import annotations

from dataclasses import dataclass


AXES = "XYZ"


@dataclass(frozen=True)
class JointType:
    name: str                        # ChainJoint.type, the DH table's `type`
    urdf: tuple[str, ...]            # URDF <joint type="..."> strings loaded as this type
    turn: float                      # the motion per unit q: a turn about the axis (rad) and a
    slide: float                     # slide along it (m); the derivation's S = (turn z, slide z)
    dh_before: int                   # standard DH: factors of Rz(theta) Tz(d) Tx(a) Rx(alpha)
                                     # before the joint's motion (the variable is the last of them)
    position_unit: str               # q
    velocity_unit: str               # qd
    effort_unit: str                 # tau
    armature_unit: str               # the reflected rotor inertia (standard parameter IA)
    viscous_unit: str                # FV
    mujoco: str                      # MJCF <joint type="...">
    pinocchio_aligned: str           # pin.JointModel<this>X, Y or Z for a coordinate axis
    pinocchio_unaligned: str         # pin.JointModel<this> for any other axis
    rides_on_parent: tuple[tuple[str, ...], ...]
    """Per axis (x, y, z of the file's joint frame): the standard-parameter kinds of the body
    the joint cannot move relative to its parent, which regroup onto the parent (Khalil and
    Gautier; the derivation's regrouping is the joint model's `regroup`)."""
    nq: int = 1                      # entries of q (Pinocchio's nq: a quaternion is 4)
    nv: int = 1                      # entries of qd, qdd, tau (Pinocchio's nv)
    neutral: tuple[int, ...] = (0,)  # q of the zero placement (Pinocchio's neutral), exact

    @property
    def axial(self) -> bool:
        """The joint moves about or along one axis (one degree of freedom): its frame may be
        turned about that axis (frames.py), its `axis` means something, DH rows may have it."""
        return self.nv == 1

    @property
    def angle(self) -> bool:
        """q is an angle about the axis: a constant turn about it can join q (frames.py)."""
        return self.axial and self.turn != 0 and self.slide == 0

    @property
    def bounded_travel(self) -> bool:
        """q moves no point farther from the axis than q = 0 does (no slide)."""
        return self.slide == 0

    def travel(self, q: float) -> float:
        """How far q moves the child origin along the axis, m (0 whatever q for a joint that
        does not slide: q may then be None)."""
        return abs(self.slide * q) if self.slide else 0.0

    @property
    def coulomb_unit(self) -> str:
        return self.effort_unit


REVOLUTE = JointType(
    name="revolute", urdf=("revolute", "continuous"), turn=1.0, slide=0.0, dh_before=1,
    position_unit="rad", velocity_unit="rad/s", effort_unit="N m", armature_unit="kg m^2",
    viscous_unit="N m s/rad", mujoco="hinge", pinocchio_aligned="R",
    pinocchio_unaligned="RevoluteUnaligned",
    # the mass, the first moment along the axis and the inertia about an axis normal to it
    rides_on_parent=tuple(("M", "M" + AXES[k], 2 * AXES[(k + 2) % 3]) for k in range(3)))

PRISMATIC = JointType(
    name="prismatic", urdf=("prismatic",), turn=0.0, slide=1.0, dh_before=2,
    position_unit="m", velocity_unit="m/s", effort_unit="N", armature_unit="kg",
    viscous_unit="N s/m", mujoco="slide", pinocchio_aligned="P",
    pinocchio_unaligned="PrismaticUnaligned",
    # the body does not turn relative to its parent: its whole inertia
    rides_on_parent=(("XX", "XY", "XZ", "YY", "YZ", "ZZ"),) * 3)

# Pinocchio's JointModelSpherical: q = (qx, qy, qz, qw) a unit quaternion (w last), x_parent =
# R(q) x_child; v = the angular velocity in the child frame. Only the mass at the centre of
# the ball rides on the parent (the rest turns with it).
SPHERICAL = JointType(
    name="spherical", urdf=(), turn=1.0, slide=0.0, dh_before=0,
    position_unit="1 (quaternion)", velocity_unit="rad/s", effort_unit="N m", armature_unit="kg m^2",
    viscous_unit="N m s/rad", mujoco="ball", pinocchio_aligned="Spherical",
    pinocchio_unaligned="Spherical", rides_on_parent=(("M",),) * 3, nq=4, nv=3,
    neutral=(0, 0, 0, 1))

# Pinocchio's JointModelFreeFlyer: q = (x, y, z, qx, qy, qz, qw), x_parent = R(q) x_child + (x,
# y, z); v = (linear, angular) velocity of the child frame's origin in the child frame. The
# root of a floating model (ChainModel.floating): nothing rides on the world.
FREE = JointType(
    name="free", urdf=(), turn=1.0, slide=1.0, dh_before=0,
    position_unit="m, 1 (quaternion)", velocity_unit="m/s, rad/s", effort_unit="N, N m",
    armature_unit="kg, kg m^2", viscous_unit="N s/m, N m s/rad", mujoco="free",
    pinocchio_aligned="FreeFlyer", pinocchio_unaligned="FreeFlyer", rides_on_parent=((),) * 3,
    nq=7, nv=6, neutral=(0,) * 6 + (1,))

JOINT_TYPES = {t.name: t for t in (REVOLUTE, PRISMATIC, SPHERICAL, FREE)}
URDF_MOVING_TYPES = {urdf: t for t in JOINT_TYPES.values() for urdf in t.urdf}


def joint_type(joint) -> JointType:
    """The JointType of a ChainJoint."""
    return JOINT_TYPES[joint.type]


def joint_types_of(model) -> list[JointType]:
    """Per joint of a ChainModel."""
    return [joint_type(j) for j in model.joints]


def neutral_configuration(model) -> tuple[int, ...]:
    """q (nq entries) with every joint at its zero placement: 0, and identity quaternions."""
    return tuple(x for kind in joint_types_of(model) for x in kind.neutral)
