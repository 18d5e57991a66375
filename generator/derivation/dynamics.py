"""The dynamics behind the API for a model: one chain, derived by the spatial algorithms or,
for the planar arm, by its closed forms too (generator/derivation/planar.py).

Whether the planar closed forms are a derivation of a model is decided once, by the planar
view (derivation/planar_view.py); which derivation is primary follows the model's face
(`plane`: given as the planar arm, its API keeps the planar layouts).

parameters: "baked" (the model's numbers folded in), "runtime" (read from the C struct), or
a sequence of expressions in the standard order (generator/model/standard_parameters.py): symbols
for the regressor, the base parameters for --params base.
"""
from __future__ import annotations

from ..model.chain import ChainModel
from ..model.faces import PLANAR, SPATIAL
from .tape import Tape
from .arrays import array_symbols as input_symbols  # noqa: F401  (the API's inputs q, qd, ...)
from .parameters import numeric_parameters, runtime_parameters
from .planar import PlanarDynamics
from .planar_view import planar_arm, planar_view
from .regressor import planar_linear_parameters, planar_to_spatial
from .spatial.dynamics import SpatialDynamics

# What the spatial derivation offers a planar arm: its regrouped link-frame Newton-Euler, and
# the derivatives with those parameters. (Its CRBA + LDL^T forward dynamics loses to the
# planar articulated-body algorithm too; the planar closed forms of H and C always win, and
# not offering them saves deriving them.)
DERIVATIVES = frozenset({"inverse_dynamics_derivatives", "forward_dynamics_derivatives"})
SPATIAL_OFFERS_FOR_PLANAR = frozenset({"coriolis", "gravity", "friction", "inverse_dynamics",
                                       "kinetic_energy"}) | DERIVATIVES


def _planar(model: ChainModel, arm, tape: Tape, parameters, q, qd, qdd) -> PlanarDynamics:
    """The planar closed forms of `model`, whose planar arm is `arm` (planar_view)."""
    if parameters == "baked":
        p = numeric_parameters(arm)
    elif parameters == "runtime":
        p = runtime_parameters(model.n)
    else:
        p = planar_linear_parameters(arm, parameters)
    return PlanarDynamics(tape, p, q, qd, qdd, model)


def _planar_face(model: ChainModel, tape: Tape, parameters, q, qd, qdd):
    return _planar(model, planar_arm(model), tape, parameters, q, qd, qdd)


def _spatial_face(model: ChainModel, tape: Tape, parameters, q, qd, qdd):
    return SpatialDynamics(tape, model, q, qd, qdd, parameters)


# The primary derivation by the model's face: its C API's layouts and parameter struct.
PRIMARY = {PLANAR: _planar_face, SPATIAL: _spatial_face}


def dynamics_for(model: ChainModel, tape: Tape, parameters, q, qd, qdd):
    """The primary derivation of `model`: the planar closed forms for a model given as the
    planar arm, the spatial algorithms otherwise."""
    return PRIMARY[model.face](model, tape, parameters, q, qd, qdd)


def _spatial_alternative(model: ChainModel, primary, tape: Tape, parameters, q, qd, qdd, unrolled_max_dof: int):
    spatial = SpatialDynamics(tape, model, q, qd, qdd,
                              "baked" if parameters == "baked" else planar_to_spatial(parameters))
    # nor the derivatives where the planar arm has them as loops (compile time)
    spatial.offers = SPATIAL_OFFERS_FOR_PLANAR
    if model.n > primary.unrolled_limit.get("derivatives", unrolled_max_dof):
        spatial.offers -= DERIVATIVES
    return [spatial]


def _planar_alternative(model: ChainModel, primary, tape: Tape, parameters, q, qd, qdd, unrolled_max_dof: int):
    arm = planar_view(model) if parameters == "baked" else None
    return [_planar(model, arm, tape, "baked", q, qd, qdd)] if arm else []


# The other derivation of the same robot, by the model's face.
ALTERNATIVES = {PLANAR: _spatial_alternative, SPATIAL: _planar_alternative}


def derivations(model: ChainModel, tape: Tape, parameters, q, qd, qdd, *, unrolled_max_dof: int) -> list:
    """The primary derivation of `model` (dynamics_for), then its alternatives: the other
    derivation of the same robot, whose variants of the functions both can give
    (Recipe.form_free) compete on operation count. The planar arm's link-frame
    Newton-Euler is cheaper from the spatial side (its regrouped parameters), and a URDF that
    is the planar arm gets the planar H and C. Not with the runtime struct (the two
    derivations' structs differ), and only while the matrices are unrolled (up to
    unrolled_max_dof joints); with base parameters the planar arm's standard sequence is the
    spatial one's with MZ .. YZ zero."""
    primary = dynamics_for(model, tape, parameters, q, qd, qdd)
    if parameters == "runtime" or model.n > unrolled_max_dof:
        return [primary]
    return [primary, *ALTERNATIVES[model.face](model, primary, tape, parameters, q, qd, qdd, unrolled_max_dof)]
