"""The dynamics behind the API for a model: the planar fast path or a spatial chain.

parameters: "baked" (the model's numbers folded in), "runtime" (read from the C struct), or
a sequence of expressions in the standard order (generator/standard_parameters.py): symbols
for the regressor, the base parameters for --params base.
"""
from __future__ import annotations

from ..chain import ChainModel
from ..expression_graph import Tape
from ..model import RobotModel
from .arrays import array_symbols as input_symbols  # noqa: F401  (the API's inputs q, qd, ...)
from .parameters import numeric_parameters, runtime_parameters
from .planar import PlanarDynamics
from .regressor import planar_linear_parameters
from .spatial.dynamics import SpatialDynamics


def dynamics_for(model, tape: Tape, parameters, q, qd, qdd):
    if isinstance(model, RobotModel):
        if parameters == "baked":
            p = numeric_parameters(model)
        elif parameters == "runtime":
            p = runtime_parameters(model.n)
        else:
            p = planar_linear_parameters(model, parameters)
        return PlanarDynamics(tape, p, q, qd, qdd, model)
    if isinstance(model, ChainModel):
        return SpatialDynamics(tape, model, q, qd, qdd, parameters)
    raise TypeError(f"no dynamics for {type(model).__name__}")
