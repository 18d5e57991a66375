"""Parameter sets for the derivation: the model's exact numbers, symbols, or C struct fields."""
from __future__ import annotations

from dataclasses import dataclass

import sympy as sp

from ..model.planar import RobotModel
from .arrays import parameter_field


@dataclass(frozen=True)
class Parameters:
    """Per-link parameters as sympy values: exact numbers, or symbols for runtime use.

    The derivation reads the inertial parameters only in the linear (first-moment) form:
    mass, the first moment m (com, com_y) in link i's frame (x along the link) and
    joint_inertia = inertia + m |(com, com_y)|^2 (about the joint), in which every dynamics
    quantity is linear (the regressor's form). They default to those products of com, com_y
    and inertia; a set given directly in linear form (the base parameters) has no com or
    inertia at all. A lateral offset left out is an exact 0, so every term it multiplies
    folds away at generation time."""
    length: tuple
    mass: tuple
    com: tuple
    inertia: tuple
    gravity: tuple   # (gx, gy): the in-plane part; gz is along the joint axes and does no work
    armature: tuple = ()          # reflected rotor inertia N^2 I_m per joint
    viscous: tuple = ()           # b per joint
    coulomb: tuple = ()           # fc per joint
    smoothing: tuple = ()         # eps per joint; 0 means the exact sign(qd)
    first_moment: tuple = ()      # given directly: m com per link, along the link
    joint_inertia: tuple = ()     # given directly: inertia about joint i, z axis
    com_y: tuple = ()             # the CoM's offset normal to the link (link frame's y)
    first_moment_y: tuple = ()    # given directly: m com_y per link

    def __post_init__(self):
        for name in ("armature", "viscous", "coulomb", "smoothing", "com_y"):
            if not getattr(self, name):
                object.__setattr__(self, name, (0,) * len(self.length))

    @property
    def moment(self) -> tuple:
        """m com per link."""
        return self.first_moment or tuple(m * c for m, c in zip(self.mass, self.com))

    @property
    def moment_y(self) -> tuple:
        """m com_y per link."""
        return self.first_moment_y or tuple(m * c for m, c in zip(self.mass, self.com_y))

    @property
    def inertia_about_joint(self) -> tuple:
        """inertia + m (com^2 + com_y^2) per link."""
        return self.joint_inertia or tuple(i + m * (c ** 2 + cy ** 2) for i, m, c, cy
                                           in zip(self.inertia, self.mass, self.com, self.com_y))

    @property
    def n(self) -> int:
        return len(self.length)


def exact(value: float) -> sp.Rational:
    """The double `value` as an exact rational: derived constants are then folded exactly."""
    return sp.Rational(value)


def numeric_parameters(model: RobotModel) -> Parameters:
    return Parameters(
        length=tuple(exact(l.length) for l in model.links),
        mass=tuple(exact(l.mass) for l in model.links),
        com=tuple(exact(l.com) for l in model.links),
        inertia=tuple(exact(l.inertia) for l in model.links),
        gravity=(exact(model.gravity[0]), exact(model.gravity[1])),
        armature=tuple(exact(l.armature) for l in model.links),
        viscous=tuple(exact(l.viscous_friction) for l in model.links),
        coulomb=tuple(exact(l.coulomb_friction) for l in model.links),
        smoothing=tuple(exact(l.coulomb_smoothing) for l in model.links),
        com_y=tuple(exact(l.com_y) for l in model.links),
    )


def symbolic_parameters(n: int) -> Parameters:
    pos = dict(positive=True)
    return Parameters(
        length=tuple(sp.Symbol(f"a{i + 1}", **pos) for i in range(n)),
        mass=tuple(sp.Symbol(f"m{i + 1}", **pos) for i in range(n)),
        com=tuple(sp.Symbol(f"c{i + 1}", real=True) for i in range(n)),
        inertia=tuple(sp.Symbol(f"I{i + 1}", nonnegative=True) for i in range(n)),
        gravity=(sp.Symbol("gx", real=True), sp.Symbol("gy", real=True)),
    )


def runtime_parameters(n: int) -> Parameters:
    """Parameters read at run time from the C struct behind `const <prefix>_params *p`."""
    per_joint = lambda name: tuple(parameter_field(name, i) for i in range(n))
    return Parameters(
        length=per_joint("length"), mass=per_joint("mass"), com=per_joint("com"),
        inertia=per_joint("inertia"), gravity=(parameter_field("gravity", 0), parameter_field("gravity", 1)),
        armature=per_joint("armature"), viscous=per_joint("viscous_friction"),
        coulomb=per_joint("coulomb_friction"), smoothing=per_joint("coulomb_smoothing"),
        com_y=per_joint("com_y"),
    )


def runtime_layout(model: RobotModel):
    """The <prefix>_params fields in struct order: (name, shape, flat values, comment); the
    names are runtime_parameters' symbols."""
    n = model.n
    per_link = [("length", "m, joint i to joint i+1"), ("mass", "kg"), ("com", "m from joint i along the link"),
                ("inertia", "kg m^2 about the com"), ("armature", "kg m^2, reflected rotor inertia N^2 I_m"),
                ("viscous_friction", "N m s/rad"), ("coulomb_friction", "N m"),
                ("coulomb_smoothing", "rad/s; > 0: tanh(qd/eps) for sign(qd)")]
    fields = [(name, (n,), [getattr(link, name) for link in model.links], comment) for name, comment in per_link]
    # com_y last: it came after the others, whose offsets in the struct stay where they were
    return fields + [("gravity", (3,), list(model.gravity), "m/s^2, base frame (gravity[2] does no work)"),
                     ("com_y", (n,), [link.com_y for link in model.links],
                      "m, the com's offset normal to the link (+y: 90 deg ahead of it)")]
