"""How the reference engines (Pinocchio, MuJoCo: generator/verification/engines) compute each tape-derived
function of the C API (generator/emission/api.py), for the self-test (selftest.py) and compare: one
Reference per registry name, with the magnitude kind that scales its tolerance
(generator/verification/magnitudes.py), its short name in compare's table, and how a regressor is compared.
An engine reference gives the outputs the registry has for the engine's model
(api.ApiFunction.outputs_for): a branched tree's forward kinematics has no tip pose, and its
engines are not asked for one. The template-written functions have no entry: the RK4 step is
checked against the engines' own simulate (the self-test's step check, compare's trajectory), the linearised step against
finite differences of it (tests/test_derivatives.py), and default_params fills the struct
every check of a runtime build reads.
"""
from __future__ import annotations

from dataclasses import dataclass
from enum import Enum
from functools import partial
from typing import Callable

from ...emission.api import Build
from ...derivation.base_parameters import base_parameters
from ...model.chain import ChainModel
from ...derivation.layout import Layout, Pose
from ...derivation.planar import PlanarDynamics
from ...derivation.spatial.dynamics import SpatialDynamics
from ...model.faces import PLANAR, SPATIAL
from ...model.planar_loader import as_chain
from . import friction_torque


class Conditioning(Enum):
    """How solving with H(q) shows in a function's rounding error."""
    NONE = "not solved with H"
    IN_MAGNITUDE = "solved with H; the magnitude kind carries ||H^-1||"
    GROWS = "solved with H; the bound grows with cond(H)"
    CONSTRAINED = "solved with H and the contacts' Lambda = Jc H^-1 Jc^T; the bound grows with cond(H) cond(Lambda)"


class Regressed(Enum):
    """The parameter vector a regressor is compared through (its product with it is tau)."""
    STANDARD = "theta"
    BASE = "theta_b"


@dataclass(frozen=True, kw_only=True)
class Reference:
    symbol: str                                # short name in compare's table
    magnitude: str | dict[str, str]            # the magnitude kind of the outputs, or {output: kind}
    compute: Callable | None = None            # (engine, layout, *inputs) -> {output: value}, or the
                                               # outputs in the registry's order, or None where the
                                               # engine has no such function; None: the engine's
                                               # method of the function's name gives the outputs
    per_output: dict[str, Callable] | None = None   # or {output: (engine, layout, *inputs) -> value},
                                               # each output computed only where the model has it
    regressed: Regressed | None = None         # a regressor: compared through its product with this
    relative_in_base: bool = False             # with --params base, the value relative to q = 0
    conditioning: Conditioning = Conditioning.NONE

    def magnitude_of(self, output: str) -> str:
        return self.magnitude[output] if isinstance(self.magnitude, dict) else self.magnitude


LAYOUTS = {PLANAR: PlanarDynamics.layout, SPATIAL: SpatialDynamics.layout}


def layout_of(model) -> Layout:
    """The kinematics' layout of the dynamics generated for `model`."""
    return LAYOUTS[as_chain(model).face]


TIP_POSE = {Pose.PLANAR: lambda T, q: [T[0, 3], T[1, 3], float(sum(q))],
            Pose.FRAME: lambda T, q: T[:3, :]}


KINEMATICS = {"joints": lambda engine, layout, q: engine.joint_origins(q)[:, :layout.point],
              "tip_pose": lambda engine, layout, q: TIP_POSE[layout.pose](engine.forward_kinematics(q), q)}


def _jacobian(engine, layout, q):
    return {"J": engine.tip_jacobian(q)[list(layout.engine_rows)]}


def _friction(engine, layout, qd):
    return {"F": friction_torque(engine.robot, qd)}   # the engines add friction to their results alike


def _coriolis_matrix(engine, layout, q, qd):
    """None where the engine gives no Coriolis matrix (MuJoCo with quaternions in q)."""
    return {"C": engine.coriolis_matrix(q, qd)} if getattr(engine, "has_coriolis_matrix", True) else None


def _dynamics(engine, layout, q, qd):
    return {"H": engine.mass_matrix(q), "c": engine.coriolis(q, qd), "G": engine.gravity(q)}


def _regressor(engine, layout, q, qd, qdd):
    return {"Y": engine.regressor(q, qd, qdd)}


def _base_regressor(engine, layout, q, qd, qdd):
    return {"Yb": engine.regressor(q, qd, qdd)[:, list(base_parameters(engine.robot).independent)]}


def _if_engine_has(engine, layout, *inputs, method: str):
    """The engine's method's outputs (analytic derivatives, frame kinematics, centroidal
    momentum), in the registry's order; None where it has none (MuJoCo's model has no named
    frames nor centroidal momentum matrix)."""
    found = getattr(engine, method, None)
    if found is None:
        return None
    out = found(*inputs)
    return out if isinstance(out, tuple) else (out,)      # (one output: one array, not its rows)


REFERENCES: dict[str, Reference] = {
    "mass_matrix": Reference(symbol="H", magnitude="inertia"),
    "coriolis_matrix": Reference(symbol="C", magnitude="coriolis_matrix", compute=_coriolis_matrix),
    "coriolis": Reference(symbol="Cqd", magnitude="velocity"),
    "gravity": Reference(symbol="G", magnitude="gravity"),
    "friction": Reference(symbol="F", magnitude="friction", compute=_friction),
    "inverse_dynamics": Reference(symbol="ID", magnitude="torque"),
    "kinetic_energy": Reference(symbol="T", magnitude="energy"),
    "potential_energy": Reference(symbol="V", magnitude="gravity", relative_in_base=True),
    "forward_kinematics": Reference(symbol="FK", magnitude="length", per_output=KINEMATICS),
    "tip_jacobian": Reference(symbol="J", magnitude="length", compute=_jacobian),
    "frame_placements": Reference(symbol="FX", magnitude="length",
                                  compute=partial(_if_engine_has, method="frame_placements")),
    "frame_jacobians": Reference(symbol="FJ", magnitude="length",
                                 compute=partial(_if_engine_has, method="frame_jacobians")),
    "frame_accelerations_drift": Reference(symbol="Fa", magnitude="acceleration",
                                           compute=partial(_if_engine_has, method="frame_accelerations_drift")),
    "center_of_mass": Reference(symbol="CoM", magnitude="length",
                                compute=partial(_if_engine_has, method="center_of_mass")),
    "forward_dynamics": Reference(symbol="FD", magnitude="forward", conditioning=Conditioning.IN_MAGNITUDE),
    "dynamics": Reference(symbol="HcG", magnitude={"H": "inertia", "c": "velocity", "G": "gravity"},
                          compute=_dynamics),
    "inverse_dynamics_derivatives": Reference(
        symbol="dID", magnitude={"dtau_dq": "derivative", "dtau_dqd": "coriolis_matrix"},
        compute=partial(_if_engine_has, method="inverse_dynamics_derivatives")),
    "forward_dynamics_derivatives": Reference(
        symbol="dFD", magnitude={"qdd": "forward_derivative", "dqdd_dq": "forward_derivative",
                                 "dqdd_dqd": "forward_velocity_derivative", "dqdd_dtau": "forward_derivative"},
        conditioning=Conditioning.GROWS,
        compute=partial(_if_engine_has, method="forward_dynamics_derivatives")),
    "contact_dynamics": Reference(symbol="CD", magnitude={"qdd": "forward", "lambda": "contact"},
                                  conditioning=Conditioning.CONSTRAINED,
                                  compute=partial(_if_engine_has, method="contact_dynamics")),
    "contact_impulse": Reference(symbol="CI", magnitude={"v_plus": "speed", "impulse": "contact"},
                                 conditioning=Conditioning.CONSTRAINED,
                                 compute=partial(_if_engine_has, method="contact_impulse")),
    "regressor": Reference(symbol="Y", magnitude="torque", compute=_regressor, regressed=Regressed.STANDARD),
    "base_regressor": Reference(symbol="Yb", magnitude="torque", compute=_base_regressor,
                                regressed=Regressed.BASE),
    # Pinocchio's ccrba and computeCentroidalMomentumTimeVariation (pinocchio_engine.py)
    "centroidal_momentum_matrix": Reference(symbol="AG", magnitude="inertia", compute=partial(
        _if_engine_has, method="centroidal_momentum_matrix")),
    "centroidal_momentum_drift": Reference(symbol="dAGv", magnitude="velocity", compute=partial(
        _if_engine_has, method="centroidal_momentum_drift")),
}


def reference_outputs(function, engine, layout: Layout, *inputs, build: Build = Build.BAKED) -> dict | None:
    """What a reference engine says the registry's `function` returns at these inputs, in a
    build with these parameters (a base build's potential energy is relative to q = 0); None
    where the engine has no such function."""
    reference = REFERENCES[function.name]
    outputs = [o.name for o in function.outputs_for(engine.robot)]

    def compute(*values):
        if reference.per_output is not None:
            return {name: reference.per_output[name](engine, layout, *values) for name in outputs}
        if reference.compute is None:
            (output,) = outputs
            return {output: getattr(engine, function.name)(*values)}
        out = reference.compute(engine, layout, *values)
        return out if out is None or isinstance(out, dict) else dict(zip(outputs, out))

    out = compute(*inputs)
    if out is not None and build is Build.BASE and reference.relative_in_base:
        at_zero = compute(*(0 * x for x in inputs))
        out = {name: v - at_zero[name] for name, v in out.items()}
    return out
