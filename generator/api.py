"""The generated C API: one registry of the tape-derived functions.

Each entry says what a function is called, what it reads and writes (names, shapes), what
it computes (a method of the dynamics: derivation/planar.py or derivation/spatial) and
how big its outputs naturally are (for the self-test's tolerances). The code builder
(c_functions.py), the compiled ctypes wrapper (compiled.py) and the self-test
(selftest.py) all iterate this registry, so a new function is added here and in the
dynamics that compute it, nowhere else. `<prefix>_rk4_step` and `<prefix>_default_params`
are written by the templates (templates/source.c.j2), not derived.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Callable

import sympy as sp

from .derivation.ir import ColumnLoop, Derived, Phase
from .derivation.ldlt import ldlt_factor, solve_factored
from .base_parameters import base_parameters
from .standard_parameters import standard_parameters
# the status codes are part of the C API; defined where loading a library can import them
from .c_abi import STATUS_NOT_FINITE, STATUS_NOT_POSITIVE_DEFINITE, STATUS_OK  # noqa: F401

# A pivot below this fraction of its bound (max_q H_ii) is reported as "not positive
# definite": H is then singular to working precision and qdd would be noise.
PIVOT_TOLERANCE = {"double": sp.Rational(1, 2**40), "float": sp.Rational(1, 2**20)}

STATE_INPUTS = ("q", "qd", "qdd", "tau")


@dataclass(frozen=True)
class Context:
    """The symbols and choices a derivation needs besides the dynamics."""
    tau: tuple
    precision: str
    forward_dynamics: str
    unrolled_max_dof: int
    params: str = "baked"


@dataclass(frozen=True)
class ApiFunction:
    name: str
    returns: str                               # "void", "int" (a status) or "real" (a scalar)
    inputs: tuple[str, ...]                    # state inputs read, in argument order
    outputs: tuple                             # ((name, dynamics -> shape), ...); "return": the scalar result
    summary: Callable                          # (dynamics, Context) -> one sentence for the header
    derive: Callable                           # (dynamics, Context) -> [Derived, ...] (variants)
    scale: str | dict                          # the magnitude kind of the outputs (self-test, compare),
                                               # or {output: kind}
    symbol: str = ""                           # short name in tables (compare)
    kinds: tuple[str, ...] = ("planar", "spatial")   # dynamics that provide it
    reference: Callable | None = None          # (engine, kind, *inputs) -> {output: value}; None:
                                               # the engine's method of the same name gives the one output
    parts: tuple = ()                          # an entry point computing these functions at once: their
                                               # chosen variants on one tape, shared work printed once
    form_free: bool = True                     # outputs mean the same from either derivation (planar or
                                               # spatial), so both may offer variants (not the kinematics'
                                               # layouts, not V's reference height, not the regressors'
                                               # parameter layouts)
    reads_parameters: tuple = ("runtime", "base")   # the builds in which it takes `const <prefix>_params *p`
    max_dof: int | None = None                 # generated only up to this many joints
    builds: tuple = ("baked", "runtime", "base")     # the parameter modes that have it
    parameters: str | None = None              # "standard" / "base": the output is a regressor,
                                               # compared through its product with that vector
    relative_in_base: bool = False             # with --params base, the value relative to q = 0

    def available(self, dynamics, params: str = "baked") -> bool:
        return (dynamics.kind in self.kinds and params in self.builds
                and (self.max_dof is None or dynamics.n <= self.max_dof))

    def scale_of(self, output: str) -> str:
        return self.scale[output] if isinstance(self.scale, dict) else self.scale

    def shapes(self, dynamics) -> tuple:
        """((output name, shape), ...) for this chain."""
        return tuple((name, shape(dynamics)) for name, shape in self.outputs)

    def reference_outputs(self, engine, kind: str, *inputs, params: str = "baked") -> dict:
        """What a reference engine (generator/engines) says this function returns, in a build
        with these parameters (a base build's potential energy is relative to q = 0)."""
        out = self._reference(engine, kind, *inputs)
        if params == "base" and self.relative_in_base:
            at_zero = self._reference(engine, kind, *(0 * x for x in inputs))
            out = {name: v - at_zero[name] for name, v in out.items()}
        return out

    def _reference(self, engine, kind, *inputs):
        if self.reference is not None:
            return self.reference(engine, kind, *inputs)
        (name, _), = self.outputs
        return {name: getattr(engine, self.name)(*inputs)}


def _flat(matrix):
    return [v for row in matrix for v in row]


def _square(name):
    return ((name, lambda d: (d.n, d.n)),)


def _vector(name):
    return ((name, lambda d: (d.n,)),)


SCALAR = (("return", lambda d: ()),)


def _matrix(method: str, output: str, kernel: str):
    """An O(n^2) output: unrolled, or beyond the dynamics' unrolled limit, its loop form: per-link
    vectors finished by a kernels.j2 loop, or a column loop."""
    def derive(d, ctx):
        if d.n <= d.unrolled_limit.get(method, ctx.unrolled_max_dof):
            return [Derived({output: _flat(getattr(d, method)())})]
        loop = getattr(d, f"{method}_loop")()
        if isinstance(loop, ColumnLoop):
            return [Derived({}, columns=loop)]
        return [Derived({}, phases=(Phase(tuple(loop), kernel),))]
    return derive


def _checked_guards(pivots, thresholds):
    """(pivot, threshold) guards for the C; a pivot and bound that are both numbers are
    decided here (the pivot must clear its bound), the rest at run time."""
    guards = []
    for pivot, threshold in zip(pivots, map(sp.sympify, thresholds)):
        if not (pivot.is_Number and threshold.is_Number):
            guards.append((pivot, threshold))
        elif not pivot > threshold:
            raise ValueError("the model's mass matrix is singular for every q: give the last "
                             "body a positive inertia or a centre of mass off its joint axis")
    return tuple(guards)


def _forward_dynamics(d, ctx):
    if ctx.forward_dynamics != "auto":
        methods = [m for m in d.forward_dynamics_methods if m == ctx.forward_dynamics]
    elif d.n <= d.auto_ldlt_max_dof or "aba" not in d.forward_dynamics_methods:
        methods = list(d.forward_dynamics_methods)
    else:
        methods = ["aba"]
    if not methods:
        return []
    variants = []
    for method, (qdd, pivots, thresholds) in zip(
            methods, d.forward_dynamics(ctx.tau, methods, PIVOT_TOLERANCE[ctx.precision])):
        variants.append(Derived({"qdd": list(qdd)}, note=FORWARD_DYNAMICS_NOTES[method],
                                speed=FORWARD_DYNAMICS_SPEED[method],
                                guards=_checked_guards(pivots, thresholds)))
    return variants


# Time per operation of each forward-dynamics shape, relative (bench/run_bench.py, planar arm,
# both flag sets): the unrolled LDL^T's short dependency chains run ~20 % faster per operation
# than the articulated-body recursion's long ones (n = 7: 512 ops in 131 ns against 509 in 153).
FORWARD_DYNAMICS_SPEED = {"ldlt": 0.8, "aba": 1.0}


def _derivatives_looped(d, ctx) -> bool:
    """Whether the O(n^2) derivative matrices come from per-link vectors and a loop
    (templates/kernels.j2 derivative_pairs) rather than unrolled code."""
    return d.n > d.unrolled_limit.get("derivatives", ctx.unrolled_max_dof)


def _inverse_dynamics_derivatives(d, ctx):
    if _derivatives_looped(d, ctx):
        return [Derived({}, phases=(Phase(tuple(d.derivatives_loop()), "derivative_pairs", ("dtau_dq", "dtau_dqd")),))]
    dq, dqd = d.inverse_dynamics_derivatives()
    return [Derived({"dtau_dq": _flat(dq), "dtau_dqd": _flat(dqd)})]


def _forward_dynamics_derivatives(d, ctx):
    """Phases: qdd by an unrolled LDL^T solve of H (pivots checked as forward_dynamics') into
    its output array; dtau/dq and dtau/dqd at those accelerations (the inverse dynamics
    derivatives' own expressions, which read qdd[i]) left in dqdd_dq and dqdd_dqd; a loop
    making dqdd/dq = -H^-1 dtau/dq, dqdd/dqd = -H^-1 dtau/dqd and H^-1 = dqdd/dtau from the
    same factors (O(n^3) with a small constant: loops, as that much straight-line code takes
    gcc minutes). Beyond the unrolled size the same with the articulated-body factorisation
    instead, O(n) per column."""
    n, tolerance = d.n, PIVOT_TOLERANCE[ctx.precision]
    if _derivatives_looped(d, ctx):
        # O(n^2) in all: qdd by the articulated-body algorithm, whose factors then solve for
        # each column of dtau/dq, dtau/dqd and the identity at O(n)
        qdd, pivots, thresholds, factors = d.forward_dynamics_factors(ctx.tau, tolerance)
        return [Derived({}, guards=_checked_guards(pivots, thresholds), phases=(
            Phase((("qdd", qdd),) + tuple(factors)),
            Phase(tuple(d.derivatives_loop()), "derivative_pairs", ("dqdd_dq", "dqdd_dqd")),
            Phase((), "articulated_solves")))]
    rhs, thresholds = d.forward_dynamics_rhs(ctx.tau, tolerance)
    factors = ldlt_factor(d.tape, d.mass_matrix())
    qdd = solve_factored(d.tape, factors, rhs)
    # the tail loop reads L below the diagonal of dqdd_dtau (where it leaves H^-1) and 1/D
    L = [factors.L[i][j] if j < i else None for i in range(n) for j in range(n)]
    dq, dqd = d.inverse_dynamics_derivatives()
    return [Derived({}, guards=_checked_guards(factors.D, thresholds), phases=(
        Phase((("qdd", qdd), ("dqdd_dtau", L), ("Dinv", factors.Dinv))),
        Phase((("dqdd_dq", _flat(dq)), ("dqdd_dqd", _flat(dqd))), "forward_dynamics_tail")))]


FRICTION_DERIVATIVE = ("friction included: b + fc/eps (1 - tanh^2(qd/eps)) where smoothed; exact "
                       "sign(qd) Coulomb friction contributes 0, its derivative away from qd = 0, "
                       "also taken at qd = 0")


FORWARD_DYNAMICS_NOTES = {
    "ldlt": "by an unrolled LDL^T solve of H",
    "aba": "by the unrolled articulated-body algorithm, O(n)",
}


KINEMATICS_OUTPUTS = (("joints", lambda d: (d.n, 2 if d.kind == "planar" else 3)),
                      ("tip_pose", lambda d: (3,) if d.kind == "planar" else (3, 4)))
JACOBIAN_OUTPUTS = (("J", lambda d: (3 if d.kind == "planar" else 6, d.n)),)


def _kinematics_summary(d, ctx):
    if d.kind == "planar":
        return ("Joint positions joints[2i], joints[2i+1] = (x, y) of joint i+1 (joint 1 is at the "
                "base origin), m; tip_pose = (x, y, angle of the last link), m and rad.")
    return ("Joint frame origins joints[3i..3i+2] = (x, y, z) of joint i+1 in the base frame, m; "
            "tip_pose = the tip frame as a 3 x 4 row-major [R | p] (R its rotation, p its origin, base frame).")


def _jacobian_summary(d, ctx):
    if d.kind == "planar":
        return "Tip Jacobian, 3 x n row-major, rows d(x, y, angle)/dq: tip velocity = J qd."
    return ("Tip Jacobian, 6 x n row-major, linear rows first, at the tip frame's origin in base-frame "
            "axes (Pinocchio's LOCAL_WORLD_ALIGNED): (v, omega) = J qd.")


def _kinematics_reference(engine, kind, q):
    T, joints = engine.forward_kinematics(q), engine.joint_origins(q)
    if kind == "planar":
        return {"joints": joints[:, :2], "tip_pose": [T[0, 3], T[1, 3], float(sum(q))]}
    return {"joints": joints, "tip_pose": T[:3, :]}


def _jacobian_reference(engine, kind, q):
    J = engine.tip_jacobian(q)
    return {"J": J[[0, 1, 5]] if kind == "planar" else J}


def _friction_reference(engine, kind, qd):
    from .engines import friction_torque       # the engines add friction to their results alike
    return {"F": friction_torque(engine.robot, qd)}


def _dynamics_reference(engine, kind, q, qd):
    return {"H": engine.mass_matrix(q), "c": engine.coriolis(q, qd), "G": engine.gravity(q)}


def _const(text):
    return lambda d, ctx: text


# The regressors read the geometry, gravity and Coulomb smoothing the build reads (a runtime
# build's struct, else the model's) and are unrolled, n x p entries: up to this many joints.
REGRESSOR_MAX_DOF = 20


def _regressor_summary(d, ctx):
    order = ", ".join(dict.fromkeys(s.kind for s in standard_parameters(d.model)))
    return (f"Regressor Y(q, qd, qdd), n x {len(standard_parameters(d.model))} row-major: tau = Y theta "
            f"for the standard parameters theta, per link {order} (table above), at the build's "
            "geometry, gravity and Coulomb smoothing.")


def _base_regressor_summary(d, ctx):
    return (f"Base regressor Yb(q, qd, qdd), n x {base_parameters(d.model).b} row-major: tau = Yb theta_b "
            "for the base parameters theta_b = K theta (table above): the columns of Y that are "
            "independent at the generated geometry, gravity and Coulomb smoothing (baked and base "
            "builds only: a runtime build's geometry may change, and with it K).")


def _base_regressor_reference(engine, kind, q, qd, qdd):
    return {"Yb": engine.regressor(q, qd, qdd)[:, list(base_parameters(engine.robot).independent)]}


def _potential_energy_summary(d, ctx):
    if ctx.params == "base":
        return ("Gravitational potential energy relative to q = 0, J (the base parameters do not "
                "determine its constant).")
    return "Gravitational potential energy, J, zero with every centre of mass at the base."


def _potential_energy(d, ctx):
    V = d.potential_energy()
    if ctx.params == "base":
        V = d.tape.define(V - d.potential_energy_at_zero())
    return [Derived({"return": [V]})]


def _derivatives_reference(name):
    """The engine's analytic derivatives, by the same outputs; None where it has none."""
    def reference(engine, kind, *inputs):
        method = getattr(engine, name, None)
        if method is None:
            return None
        return dict(zip((o for o, _ in BY_NAME[name].outputs), method(*inputs)))
    return reference


FUNCTIONS: tuple[ApiFunction, ...] = (
    ApiFunction("mass_matrix", "void", ("q",), _square("H"),
                _const("Joint-space mass matrix H(q), symmetric positive definite, kg m^2 "
                       "(reflected rotor inertias included)."),
                _matrix("mass_matrix", "H", "mass_matrix"), "inertia", symbol="H"),
    ApiFunction("coriolis_matrix", "void", ("q", "qd"), _square("C"),
                _const("Christoffel-symbol Coriolis/centrifugal matrix C(q, qd): dH/dt - 2C is "
                       "skew-symmetric."),
                _matrix("coriolis_matrix", "C", "coriolis_matrix"), "coriolis_matrix", symbol="C"),
    ApiFunction("coriolis", "void", ("q", "qd"), _vector("c"),
                _const("Coriolis/centrifugal torques c = C(q, qd) qd, N m."),
                lambda d, ctx: [Derived({"c": d.coriolis()})], "velocity", symbol="Cqd"),
    ApiFunction("gravity", "void", ("q",), _vector("G"),
                _const("Gravity torques G(q) = dV/dq, N m."),
                lambda d, ctx: [Derived({"G": d.gravity()})], "gravity", symbol="G"),
    ApiFunction("friction", "void", ("qd",), _vector("F"),
                _const("Joint friction torques F(qd) = b qd + fc sign(qd) (tanh(qd/eps) where smoothed), N m."),
                lambda d, ctx: [Derived({"F": d.friction()})], "friction", symbol="F",
                reference=_friction_reference),
    ApiFunction("inverse_dynamics", "void", ("q", "qd", "qdd"), _vector("tau"),
                _const("Joint torques tau = H(q) qdd + C(q, qd) qd + G(q) + F(qd), N m."),
                lambda d, ctx: [Derived({"tau": d.inverse_dynamics()})], "torque", symbol="ID"),
    ApiFunction("kinetic_energy", "real", ("q", "qd"), SCALAR,
                _const("Kinetic energy of links and rotors, J."),
                lambda d, ctx: [Derived({"return": [d.kinetic_energy()]})], "energy", symbol="T"),
    ApiFunction("potential_energy", "real", ("q",), SCALAR, _potential_energy_summary,
                _potential_energy, "gravity", symbol="V", relative_in_base=True, form_free=False),
    ApiFunction("forward_kinematics", "void", ("q",), KINEMATICS_OUTPUTS, _kinematics_summary,
                lambda d, ctx: [Derived(d.forward_kinematics())], "length", reference=_kinematics_reference,
                symbol="FK", form_free=False),
    ApiFunction("tip_jacobian", "void", ("q",), JACOBIAN_OUTPUTS,
                _jacobian_summary, lambda d, ctx: [Derived({"J": d.tip_jacobian()})], "length",
                reference=_jacobian_reference, symbol="J", form_free=False),
    ApiFunction("forward_dynamics", "int", ("q", "qd", "tau"), _vector("qdd"),
                _const("Joint accelerations qdd = H(q)^-1 (tau - C(q, qd) qd - G(q) - F(qd)), rad/s^2"),
                _forward_dynamics, "forward", symbol="FD"),
    ApiFunction("dynamics", "void", ("q", "qd"), _square("H") + _vector("c") + _vector("G"),
                _const("H(q), c = C(q, qd) qd and G(q) in one call, for a control step that needs all "
                       "three: the arithmetic of mass_matrix, coriolis and gravity with one set of sin/cos "
                       "and their shared intermediates computed once (the same results)."),
                None, {"H": "inertia", "c": "velocity", "G": "gravity"}, symbol="HcG",
                parts=("mass_matrix", "coriolis", "gravity"), reference=_dynamics_reference),
    ApiFunction("inverse_dynamics_derivatives", "int", ("q", "qd", "qdd"),
                _square("dtau_dq") + _square("dtau_dqd"),
                _const("Derivatives of the inverse dynamics at (q, qd, qdd), n x n row-major: "
                       "dtau_dq[i*n+j] = dtau_i/dq_j, dtau_dqd[i*n+j] = dtau_i/dqd_j (dtau/dqdd is H); "
                       f"{FRICTION_DERIVATIVE}"),
                _inverse_dynamics_derivatives, "derivative", symbol="dID",
                reference=_derivatives_reference("inverse_dynamics_derivatives")),
    ApiFunction("forward_dynamics_derivatives", "int", ("q", "qd", "tau"),
                _vector("qdd") + _square("dqdd_dq") + _square("dqdd_dqd") + _square("dqdd_dtau"),
                _const("Forward dynamics qdd and its derivatives, n x n row-major: dqdd_dq = "
                       "-H^-1 dtau/dq, dqdd_dqd = -H^-1 dtau/dqd, dqdd_dtau = H^-1, all from one "
                       f"LDL^T factorisation of H; {FRICTION_DERIVATIVE}"),
                _forward_dynamics_derivatives, "forward_derivative", symbol="dFD",
                reference=_derivatives_reference("forward_dynamics_derivatives")),
    ApiFunction("regressor", "void", ("q", "qd", "qdd"),
                (("Y", lambda d: (d.n, len(standard_parameters(d.model)))),), _regressor_summary,
                lambda d, ctx: [Derived({"Y": _flat(d.regressor())})], "torque", symbol="Y",
                reference=lambda engine, kind, q, qd, qdd: {"Y": engine.regressor(q, qd, qdd)},
                form_free=False, reads_parameters=("runtime",), max_dof=REGRESSOR_MAX_DOF,
                parameters="standard"),
    ApiFunction("base_regressor", "void", ("q", "qd", "qdd"),
                (("Yb", lambda d: (d.n, base_parameters(d.model).b)),), _base_regressor_summary,
                lambda d, ctx: [Derived({"Yb": _flat(d.regressor(base_parameters(d.model).independent))})],
                "torque", symbol="Yb", reference=_base_regressor_reference, form_free=False,
                reads_parameters=(), max_dof=REGRESSOR_MAX_DOF, builds=("baked", "base"),
                parameters="base"),
)

BY_NAME = {f.name: f for f in FUNCTIONS}


def functions_for(dynamics, params: str = "baked") -> list[ApiFunction]:
    return [f for f in FUNCTIONS if f.available(dynamics, params)]
