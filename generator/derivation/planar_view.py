"""The planar arm a chain is, when it is one: the one rule deciding whether the planar closed
forms (generator/derivation/planar.py) are a derivation of a model.

A chain is the planar arm when every joint is revolute about +z, each joint sits on the
previous body's +x axis without rotation (an offset along z changes nothing about z) and
each CoM anywhere in its body's frame (its lateral offset is the planar MY). Gravity's in-plane part is all the planar derivation
reads: its z part, along the joint axes, does no work on them. A chain the planar loader
built (`plane`) always is one; a URDF may be one too, and keeps its 3-D API (`plane` False).
"""
from __future__ import annotations

from ..model.chain import IDENTITY_ROTATION, ChainModel
from ..model.planar import Link, ModelError, RobotModel, validate


def is_planar_arm(chain: ChainModel) -> bool:
    """The predicate of the module doc, on the joints' geometry."""
    for i, j in enumerate(chain.joints):
        x, y, _ = j.origin.translation
        if (j.type != "revolute" or tuple(j.axis) != (0.0, 0.0, 1.0)
                or j.origin.rotation != IDENTITY_ROTATION
                or (i > 0 and (y != 0.0 or x <= 0.0))):
            return False
    return True


def _arm(chain: ChainModel) -> RobotModel:
    """The planar arm's description of a chain that is_planar_arm. Only izz of a body matters
    for planar motion; the last link's length is the tip's x offset (1 m where that is not
    positive: it enters only the planar kinematics, which a spatial API does not take from here)."""
    joints = chain.joints
    lengths = [j.origin.translation[0] for j in joints[1:]]
    lengths.append(chain.tip.translation[0] if chain.tip.translation[0] > 0 else 1.0)
    links = tuple(Link(length=a, mass=j.body.mass, com=j.body.com[0], inertia=j.body.inertia[5],
                       rotor_inertia=j.rotor_inertia, gear_ratio=j.gear_ratio,
                       viscous_friction=j.viscous_friction, coulomb_friction=j.coulomb_friction,
                       coulomb_smoothing=j.coulomb_smoothing, com_y=j.body.com[1])
                  for a, j in zip(lengths, joints))
    return RobotModel(name=chain.name, links=links, gravity=tuple(chain.gravity), source=chain.source)


def planar_view(chain: ChainModel) -> RobotModel | None:
    """The chain as a valid planar arm (the planar closed forms' input), or None when it is not
    one (is_planar_arm, and generator.model.planar.validate: e.g. a last joint that moves nothing)."""
    if not is_planar_arm(chain):
        return None
    try:
        return validate(_arm(chain))
    except ModelError:
        return None


def planar_arm(chain: ChainModel) -> RobotModel:
    """The planar arm of a model given as one (`plane`): its planar layouts' numbers, as they are
    (a runtime build takes any numbers, a singular arm too)."""
    if not is_planar_arm(chain):
        raise ModelError(f"{chain.name} is marked as the planar arm, but its joints are not revolute "
                         "about parallel z axes in one plane")
    return _arm(chain)
