"""The standard inertial parameters theta of a model: their order, meaning and the model's
values (numpy only: the reference engines and the identification read it without the
derivation).

The standard set, per link i (1-based in names), in this order:

  spatial chain: M, MX, MY, MZ, XX, XY, XZ, YY, YZ, ZZ, IA, FV, FC   (13 per link)
  planar arm:    M, MX, MY, ZZ, IA, FV, FC                             (7 per link)

M the mass; MX, MY, MZ the first moment m c; XX .. ZZ the inertia about the origin of the
body's frame (the joint frame: the file's link frame for a chain; joint i with x along link
i for the planar arm, whose links turn about z only with the CoM in the plane, so MZ and
the other inertias never act); IA the armature (reflected rotor inertia), FV the viscous
and FC the Coulomb friction coefficient of joint i, the latter multiplying sign(qd) or
tanh(qd / eps) with the model's eps. Every quantity of the dynamics is linear in these
(Khalil and Kleinfinger's link-frame form).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .joint_types import joint_types_of

SPATIAL_KINDS = ("M", "MX", "MY", "MZ", "XX", "XY", "XZ", "YY", "YZ", "ZZ", "IA", "FV", "FC")
PLANAR_KINDS = ("M", "MX", "MY", "ZZ", "IA", "FV", "FC")

_MEANING = {
    "M": ("mass", "kg"), "MX": ("first moment m c_x", "kg m"), "MY": ("first moment m c_y", "kg m"),
    "MZ": ("first moment m c_z", "kg m"), "XX": ("inertia xx about the joint frame", "kg m^2"),
    "XY": ("inertia xy about the joint frame", "kg m^2"), "XZ": ("inertia xz about the joint frame", "kg m^2"),
    "YY": ("inertia yy about the joint frame", "kg m^2"), "YZ": ("inertia yz about the joint frame", "kg m^2"),
    "ZZ": ("inertia zz about the joint frame", "kg m^2"), "IA": ("armature (reflected rotor inertia)", None),
    "FV": ("viscous friction", None), "FC": ("Coulomb friction", None),
}
# where a face words a kind its own way (the planar arm turns about z only)
_FACE_MEANING = {("planar", "ZZ"): "inertia about the joint axis"}
# the joint parameters' units are the joint type's (N m s/rad for a revolute joint, N s/m prismatic)
_JOINT_UNITS = {"IA": "armature_unit", "FV": "viscous_unit", "FC": "coulomb_unit"}


@dataclass(frozen=True)
class StandardParameter:
    name: str          # e.g. "ZZ3"
    kind: str          # one of SPATIAL_KINDS / PLANAR_KINDS
    link: int          # 0-based link (and joint) index
    meaning: str
    unit: str


def kinds(model) -> tuple[str, ...]:
    return model.face.parameter_kinds


def standard_parameters(model) -> list[StandardParameter]:
    """The standard set of `model`, in theta's order."""
    out = []
    for i, joint in enumerate(joint_types_of(model)):
        for kind in kinds(model):
            meaning, unit = _MEANING[kind]
            meaning = _FACE_MEANING.get((model.face.name, kind), meaning)
            if kind in _JOINT_UNITS:
                unit = getattr(joint, _JOINT_UNITS[kind])
            out.append(StandardParameter(f"{kind}{i + 1}", kind, i, meaning, unit))
    return out


def standard_values(model) -> np.ndarray:
    """theta of `model` (its own numbers in the standard set), float64. The planar arm's are
    its chain's at the planar kinds (a planar CoM lies in the x-y plane: MX, MY and ZZ are the planar formulas)."""
    picked = [SPATIAL_KINDS.index(kind) for kind in kinds(model)]
    values = []
    for j in model.joints:
        b = j.body
        m, c = b.mass, b.com
        cc = c[0] ** 2 + c[1] ** 2 + c[2] ** 2
        xx, xy, xz, yy, yz, zz = b.inertia
        values += [m, m * c[0], m * c[1], m * c[2],
                   xx + m * (cc - c[0] * c[0]), xy - m * c[0] * c[1], xz - m * c[0] * c[2],
                   yy + m * (cc - c[1] * c[1]), yz - m * c[1] * c[2], zz + m * (cc - c[2] * c[2]),
                   j.armature, j.viscous_friction, j.coulomb_friction]
    return np.array(values, dtype=float).reshape(model.n, -1)[:, picked].reshape(-1)
