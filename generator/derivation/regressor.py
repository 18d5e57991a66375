"""The standard inertial parameters and the dynamic regressor tau = Y(q, qd, qdd) theta.

The standard set, per link i (1-based in names), in this order:

  spatial chain: M, MX, MY, MZ, XX, XY, XZ, YY, YZ, ZZ, IA, FV, FC   (13 per link)
  planar arm:    M, MX, ZZ, IA, FV, FC                                 (6 per link)

M the mass; MX, MY, MZ the first moment m c; XX .. ZZ the inertia about the origin of the
body's frame (the joint frame: the file's link frame for a chain; joint i with x along link
i for the planar arm, whose links have their CoM on that line and turn about z only, so MY
and the other inertias never act); IA the armature (reflected rotor inertia), FV the viscous
and FC the Coulomb friction coefficient of joint i, the latter multiplying sign(qd) or
tanh(qd / eps) with the model's eps. Every quantity of the dynamics is linear in these
(Khalil and Kleinfinger's link-frame form).

Y's columns are exactly the tangents of the inverse-dynamics program along each parameter
(derivation/forward_mode.py) on a copy of the dynamics whose parameters are symbols: one
mechanism for every chain, sharing the kinematics (sin/cos, link directions) with the other
functions. Y does not depend on theta (tau is linear in it), which is checked.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import sympy as sp

from ..chain import ChainModel
from ..model import RobotModel
from .forward_mode import ForwardMode
from .parameters import Parameters, numeric_parameters

SPATIAL_KINDS = ("M", "MX", "MY", "MZ", "XX", "XY", "XZ", "YY", "YZ", "ZZ", "IA", "FV", "FC")
PLANAR_KINDS = ("M", "MX", "ZZ", "IA", "FV", "FC")

_MEANING = {
    "M": ("mass", "kg"), "MX": ("first moment m c_x", "kg m"), "MY": ("first moment m c_y", "kg m"),
    "MZ": ("first moment m c_z", "kg m"), "XX": ("inertia xx about the joint frame", "kg m^2"),
    "XY": ("inertia xy about the joint frame", "kg m^2"), "XZ": ("inertia xz about the joint frame", "kg m^2"),
    "YY": ("inertia yy about the joint frame", "kg m^2"), "YZ": ("inertia yz about the joint frame", "kg m^2"),
    "ZZ": ("inertia zz about the joint frame", "kg m^2"), "IA": ("armature (reflected rotor inertia)", "kg m^2"),
    "FV": ("viscous friction", "N m s/rad"), "FC": ("Coulomb friction", "N m"),
}
_PRISMATIC_UNITS = {"IA": "kg", "FV": "N s/m", "FC": "N"}


@dataclass(frozen=True)
class StandardParameter:
    name: str          # e.g. "ZZ3"
    kind: str          # one of SPATIAL_KINDS / PLANAR_KINDS
    link: int          # 0-based link (and joint) index
    meaning: str
    unit: str


def kinds(model) -> tuple[str, ...]:
    return PLANAR_KINDS if isinstance(model, RobotModel) else SPATIAL_KINDS


def standard_parameters(model) -> list[StandardParameter]:
    """The standard set of `model`, in theta's order."""
    out = []
    prismatic = [False] * model.n if isinstance(model, RobotModel) else \
        [j.type == "prismatic" for j in model.joints]
    for i in range(model.n):
        for kind in kinds(model):
            meaning, unit = _MEANING[kind]
            if kind == "ZZ" and isinstance(model, RobotModel):
                meaning = "inertia about the joint axis"
            if prismatic[i]:
                unit = _PRISMATIC_UNITS.get(kind, unit)
            out.append(StandardParameter(f"{kind}{i + 1}", kind, i, meaning, unit))
    return out


def standard_values(model) -> np.ndarray:
    """theta of `model` (its own numbers in the standard set), float64."""
    values = []
    if isinstance(model, RobotModel):
        for link in model.links:
            values += [link.mass, link.mass * link.com, link.inertia + link.mass * link.com ** 2,
                       link.armature, link.viscous_friction, link.coulomb_friction]
        return np.array(values, dtype=float)
    for j in model.joints:
        b = j.body
        m, c = b.mass, b.com
        cc = c[0] ** 2 + c[1] ** 2 + c[2] ** 2
        xx, xy, xz, yy, yz, zz = b.inertia
        values += [m, m * c[0], m * c[1], m * c[2],
                   xx + m * (cc - c[0] * c[0]), xy - m * c[0] * c[1], xz - m * c[0] * c[2],
                   yy + m * (cc - c[1] * c[1]), yz - m * c[1] * c[2], zz + m * (cc - c[2] * c[2]),
                   j.armature, j.viscous_friction, j.coulomb_friction]
    return np.array(values, dtype=float)


def theta_symbols(count: int):
    return tuple(sp.Symbol(f"theta[{k}]", real=True) for k in range(count))


def planar_linear_parameters(model: RobotModel, theta, like: Parameters | None = None) -> Parameters:
    """The planar arm's parameters from a standard sequence (symbols or numbers); geometry,
    gravity and the Coulomb smoothing those of `like` (e.g. a runtime set), else the model's."""
    w, n = len(PLANAR_KINDS), model.n
    column = lambda kind: tuple(theta[i * w + PLANAR_KINDS.index(kind)] for i in range(n))
    like = like or numeric_parameters(model)
    return Parameters(
        length=like.length, mass=column("M"), com=(), inertia=(), gravity=like.gravity,
        armature=column("IA"), viscous=column("FV"), coulomb=column("FC"), smoothing=like.smoothing,
        first_moment=column("MX"), joint_inertia=column("ZZ"))


def regressor_columns(with_parameters, model, tape, q, qd, qdd) -> list[list]:
    """Y as columns (one per standard parameter) of tape expressions: the tangents of the
    inverse dynamics of `with_parameters(theta symbols)` along each theta."""
    theta = theta_symbols(len(standard_parameters(model)))
    tau = with_parameters(theta).inverse_dynamics()
    forward = ForwardMode(tape)
    columns = [forward.tangents(tau, {t: 1}, key=("theta", k)) for k, t in enumerate(theta)]
    program = tape.program_for([e for c in columns for e in c])
    named = set(theta)
    for e in [a.value for a in program] + [e for c in columns for e in c]:
        if sp.sympify(e).free_symbols & named:
            raise AssertionError(f"the regressor depends on the parameters: {e}")
    return columns


class LinearInParameters:
    """The regressors of a dynamics class (planar.py, spatial/dynamics.py), which provides
    model, tape, q, qd, qdd and twin(theta): the same dynamics (geometry, gravity, smoothing:
    numbers, or a runtime struct's) with the standard sequence theta as its inertial and joint
    parameters."""

    def regressor_columns(self) -> list[list]:
        if getattr(self, "_regressor_columns", None) is None:
            self._regressor_columns = regressor_columns(self.twin, self.model, self.tape,
                                                        self.q, self.qd, self.qdd)
        return self._regressor_columns

    def regressor(self, columns=None) -> list[list]:
        """Y (rows of tape expressions); only the given columns (e.g. the base ones) if given."""
        every = self.regressor_columns()
        chosen = range(len(every)) if columns is None else columns
        return [[every[k][i] for k in chosen] for i in range(self.n)]


def planar_to_spatial(theta) -> list:
    """A planar arm's standard sequence as its chain's (chain.chain_from_planar: the same body
    frames), the parameters planar motion does not feel (MY, MZ, XX .. YZ) zero."""
    w = len(PLANAR_KINDS)
    out = []
    for i in range(len(theta) // w):
        block = dict(zip(PLANAR_KINDS, theta[i * w:(i + 1) * w]))
        out += [block.get(kind, 0) for kind in SPATIAL_KINDS]
    return out
