"""The dynamic regressor tau = Y(q, qd, qdd) theta, theta the standard parameters
(generator/model/standard_parameters.py: their order and meaning).

Y's columns are exactly the tangents of the inverse-dynamics program along each parameter
(derivation/forward_mode.py) on a copy of the dynamics whose parameters are symbols: one
mechanism for every chain, sharing the kinematics (sin/cos, link directions) with the other
functions. Y does not depend on theta (tau is linear in it), which is checked.
"""
from __future__ import annotations

import sympy as sp

from ..model.planar import RobotModel
from ..model.standard_parameters import PLANAR_KINDS, SPATIAL_KINDS, standard_parameters
from .arrays import array_symbols
from .forward_mode import ForwardMode
from .parameters import Parameters, numeric_parameters


def theta_symbols(count: int):
    return array_symbols("theta", count)


def planar_linear_parameters(model: RobotModel, theta, like: Parameters | None = None) -> Parameters:
    """The planar arm's parameters from a standard sequence (symbols or numbers); geometry,
    gravity and the Coulomb smoothing those of `like` (e.g. a runtime set), else the model's."""
    w, n = len(PLANAR_KINDS), model.n
    column = lambda kind: tuple(theta[i * w + PLANAR_KINDS.index(kind)] for i in range(n))
    like = like or numeric_parameters(model)
    return Parameters(
        length=like.length, mass=column("M"), com=(), inertia=(), gravity=like.gravity,
        armature=column("IA"), viscous=column("FV"), coulomb=column("FC"), smoothing=like.smoothing,
        first_moment=column("MX"), first_moment_y=column("MY"), joint_inertia=column("ZZ"))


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
    frames), the parameters planar motion does not feel (MZ, XX .. YZ) zero."""
    w = len(PLANAR_KINDS)
    out = []
    for i in range(len(theta) // w):
        block = dict(zip(PLANAR_KINDS, theta[i * w:(i + 1) * w]))
        out += [block.get(kind, 0) for kind in SPATIAL_KINDS]
    return out
