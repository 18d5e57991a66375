"""The dynamics behind the API for a model: the planar fast path or a spatial chain.

parameters: "baked" (the model's numbers folded in), "runtime" (read from the C struct), or
a sequence of expressions in the standard order (generator/standard_parameters.py): symbols
for the regressor, the base parameters for --params base.
"""
from __future__ import annotations

import sympy as sp

from ..chain import ChainModel
from ..expression_graph import Tape
from ..model import RobotModel
from .parameters import numeric_parameters, runtime_parameters
from .planar import PlanarDynamics
from .regressor import planar_linear_parameters
from .spatial.dynamics import SpatialDynamics


def input_symbols(name: str, n: int):
    """The C array argument `name` of length n, element by element (q[0], q[1], ...)."""
    return tuple(sp.Symbol(f"{name}[{i}]", real=True) for i in range(n))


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
