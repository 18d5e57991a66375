"""The generated C API: one registry of its functions, C facts only.

Each entry says what a function is called, what it reads and writes (state inputs, outputs
and their shapes, scalars, arrays advanced in place, a torque callback), what it returns and
with which status codes, in which parameter builds it exists and takes the params struct, up to
how many joints, its header summary, and whether its body is derived on the tape
(c_functions.py, by the recipe of generator/derivation/recipes.py of the same name) or written
by the templates (templates/source.c.j2: the RK4 steps and <prefix>_default_params). The code
builder, the compiled ctypes wrapper (compiled.py), the self-test (selftest.py), compare and
the firmware contract iterate this one list (bench names its functions here); how the engines
compute each function is generator/verification/engines/references.py's. Imports neither sympy nor jinja2 (loading a
built library reads it).

What a model has is read from its topology, here and nowhere else: `functions_for(model, ...)`,
`available`, `outputs_for` and `shapes` take anything with the joint count `n`, the parent
array `parents` and the sizes `nq` (of q) and `nv` (of qd, qdd, tau, the degrees of freedom)
(a ChainModel, c_functions.Sizes, a loaded library's model). A model with quaternion joints (a
floating base's free joint, ball joints: nq > nv) has `integrate` (q (+) v dt on the
configuration manifold, Pinocchio's integrate); every function normalises the quaternions of
the q it is given, and the status-returning ones refuse a quaternion farther than
QUATERNION_TOLERANCE from unit length (STATUS_NOT_UNIT_QUATERNION). A serial chain
ends in one tip, whose pose (forward_kinematics' tip_pose) and Jacobian (tip_jacobian) the API
gives. A branched tree has a leaf per branch and no one tip: its forward_kinematics gives the
body frame origins alone and it has no tip_jacobian (the frames of any body, leaves included,
are the whole-body frames' functions, issue 21). The models with those (has_frames) also have
the centre of mass and the centroidal momentum matrix and its drift. A model with contact
frames (ChainModel.contacts, --contacts) has contact_dynamics and contact_impulse, whose input
`active` (the contact mask) has one real per contact. Consumers never ask which
kind of model they have: they ask the registry what it offers.
"""
from __future__ import annotations

from dataclasses import dataclass
from enum import Enum
from typing import Callable

# the status codes are part of the C API; defined where loading a library can import them
from .c_abi import STATUS_NOT_FINITE, STATUS_NOT_POSITIVE_DEFINITE, STATUS_NOT_UNIT_QUATERNION, STATUS_OK
from ..derivation.layout import Pose

STATE_INPUTS = ("q", "qd", "qdd", "tau")
INPUTS = STATE_INPUTS + ("v", "active")   # v: a velocity-space increment (integrate's), of nv;
# active: the contact mask (contact_dynamics'), a real per contact, nonzero where it holds
# |norm - 1| of a quaternion that the status-returning functions accept (integrate normalises
# it), beyond which they return STATUS_NOT_UNIT_QUATERNION.
QUATERNION_TOLERANCE = 1e-6


def input_length(name: str, sizes) -> int:
    """The length of an input: q has nq entries, the contact mask one per contact, the others nv."""
    return sizes.nq if name == "q" else len(sizes.contacts) if name == "active" else sizes.nv


def contact_rows(model) -> int:
    """The rows of the contact constraints (3 a point contact, 6 a welded one), of lambda."""
    return sum(c.dimension for c in model.contacts)


def has_quaternions(model) -> bool:
    """Whether `model`'s q holds quaternions (a free or a spherical joint: nq > nv)."""
    return model.nq != model.nv

# The regressors read the geometry, gravity and Coulomb smoothing the build reads (a runtime
# build's struct, else the model's) and are unrolled, n x p entries: up to this many joints.
REGRESSOR_MAX_DOF = 20


class Returns(Enum):
    """The C return type (the value is its name in the C and in a library's description)."""
    VOID = "void"
    STATUS = "int"         # one of the entry's status codes
    REAL = "real"          # a scalar result


class Build(Enum):
    """The parameter modes (--params)."""
    BAKED = "baked"
    RUNTIME = "runtime"
    BASE = "base"


class Body(Enum):
    """Where a function's C body comes from."""
    TAPE = "derived on the tape (c_functions.py, derivation/recipes.py)"
    TEMPLATE = "written by templates/source.c.j2"


ALL_BUILDS = frozenset(Build)
STRUCT_BUILDS = frozenset({Build.RUNTIME, Build.BASE})     # the builds with a <prefix>_params
CHECKED = (STATUS_OK, STATUS_NOT_FINITE)                   # inputs and outputs checked finite
SOLVED = CHECKED + (STATUS_NOT_POSITIVE_DEFINITE,)         # and pivots of H checked


def has_frames(model) -> bool:
    """Whether `model` has frames selected for the whole-body frame functions (ChainModel.
    selected_frames: a branched tree's or a floating base's leaves by default, a serial chain's
    only with --frames, so that its generated files stay what they were)."""
    return bool(getattr(model, "selected_frames", ()))     # (a planar RobotModel has none)


def has_tip(model) -> bool:
    """Whether `model` (n and parents) ends in one tip: a serial chain, every body hanging on
    the one before it (a ChainModel's parents are depth-first, so one leaf means one path)."""
    return tuple(model.parents) == tuple(range(-1, model.n - 1))


@dataclass(frozen=True, kw_only=True)
class Output:
    """An output array (or "return", the scalar result), its shape row-major from what the
    dynamics' chain has: sizes.n (bodies), sizes.nq, sizes.nv (the degrees of freedom: joint-space
    vectors and matrices), sizes.layout (derivation/layout.py), sizes.standard and
    sizes.base (the parameter sets; c_functions.Sizes)."""
    name: str
    shape: Callable[..., tuple[int, ...]]
    tip: bool = False                          # of the one tip: only where the model has one (has_tip)


@dataclass(frozen=True, kw_only=True)
class ApiFunction:
    name: str                                  # without the model prefix
    returns: Returns
    summary: str | Callable[..., str]          # the header's sentence, or (sizes, Build) -> it
    inputs: tuple[str, ...] = ()               # of INPUTS, read (q of nq, the others of nv), in argument order
    outputs: tuple[Output, ...] = ()
    scalars: tuple[str, ...] = ()              # real scalars ahead of the arrays (t, h)
    updates: tuple[str, ...] = ()              # state vectors advanced in place (q of nq, qd of nv), ahead of the inputs
    torque_callback: bool = False              # ends in (<prefix>_torque_fn torque, void *ctx)
    statuses: tuple[int, ...] = ()             # what a Returns.STATUS function returns
    builds: frozenset[Build] = ALL_BUILDS      # the parameter modes that have it
    reads_parameters: frozenset[Build] = STRUCT_BUILDS   # where it takes `const <prefix>_params *p` first
    writes_parameters: bool = False            # takes `<prefix>_params *p` to fill
    max_dof: int | None = None                 # generated only up to this many joints
    needs_tip: bool = False                    # only where the model has one tip (has_tip)
    needs_quaternions: bool = False            # only where q holds quaternions (has_quaternions)
    needs_frames: bool = False                 # only where the model has selected frames (has_frames): the
                                               # whole-body functions (frames, centre of mass)
    needs_contacts: bool = False               # only where the model has contact frames (--contacts)
    scalars_last: bool = False                 # the scalars after the inputs (integrate(q, v, dt, q_next))
    body: Body = Body.TAPE

    def available(self, model, build: Build) -> bool:
        """Whether a build of `model` (n, parents, nq, nv) has this function."""
        return (build in self.builds and (self.max_dof is None or model.n <= self.max_dof)
                and (has_tip(model) or not self.needs_tip)
                and (has_quaternions(model) or not self.needs_quaternions)
                and (has_frames(model) or not self.needs_frames)
                and (bool(getattr(model, "contacts", ())) or not self.needs_contacts))

    def statuses_for(self, model) -> tuple[int, ...]:
        """What this function returns for `model`: with quaternions in q, also
        STATUS_NOT_UNIT_QUATERNION for a status function that reads q."""
        quaternion = (STATUS_NOT_UNIT_QUATERNION,) if (self.statuses and has_quaternions(model)
                                                       and "q" in self.inputs + self.updates
                                                       and STATUS_NOT_UNIT_QUATERNION not in self.statuses) else ()
        return self.statuses + quaternion

    def takes_parameters(self, build: Build) -> bool:
        return self.writes_parameters or build in self.reads_parameters

    def outputs_for(self, model) -> tuple[Output, ...]:
        """The outputs this function has for `model` (n and parents), in argument order."""
        tip = has_tip(model)
        return tuple(o for o in self.outputs if tip or not o.tip)

    def shapes(self, sizes) -> tuple[tuple[str, tuple[int, ...]], ...]:
        """((output name, shape), ...) for this chain."""
        return tuple((o.name, o.shape(sizes)) for o in self.outputs_for(sizes))

    def summary_for(self, sizes, build: Build) -> str:
        return self.summary if isinstance(self.summary, str) else self.summary(sizes, build)


def _square(name):
    return (Output(name=name, shape=lambda s: (s.nv, s.nv)),)


def _vector(name):
    return (Output(name=name, shape=lambda s: (s.nv,)),)


SCALAR = (Output(name="return", shape=lambda s: ()),)

FRICTION_DERIVATIVE = ("friction included: b + fc/eps (1 - tanh^2(qd/eps)) where smoothed; exact "
                       "sign(qd) Coulomb friction contributes 0, its derivative away from qd = 0, "
                       "also taken at qd = 0")

KINEMATICS_SUMMARY = {
    Pose.PLANAR: ("Joint positions joints[2i], joints[2i+1] = (x, y) of joint i+1 (joint 1 is at the "
                  "base origin), m; tip_pose = (x, y, angle of the last link), m and rad."),
    Pose.FRAME: ("Joint frame origins joints[3i..3i+2] = (x, y, z) of joint i+1 in the base frame, m; "
                 "tip_pose = the tip frame as a 3 x 4 row-major [R | p] (R its rotation, p its origin, base frame)."),
}
# a branched tree's forward_kinematics (no tip_pose: it has no one tip)
TREE_KINEMATICS_SUMMARY = ("Joint frame origins joints[3i..3i+2] = (x, y, z) of joint i+1 (body i+1's "
                           "frame origin) in the base frame, m; a branched tree has no one tip, so no tip_pose.")
JACOBIAN_SUMMARY = {
    Pose.PLANAR: "Tip Jacobian, 3 x n row-major, rows d(x, y, angle)/dq: tip velocity = J qd.",
    Pose.FRAME: ("Tip Jacobian, 6 x n row-major, linear rows first, at the tip frame's origin in base-frame "
                 "axes (Pinocchio's LOCAL_WORLD_ALIGNED): (v, omega) = J qd."),
}


def _regressor_summary(s, build):
    order = ", ".join(dict.fromkeys(p.kind for p in s.standard))
    return (f"Regressor Y(q, qd, qdd), n x {len(s.standard)} row-major: tau = Y theta "
            f"for the standard parameters theta, per link {order} (table above), at the build's "
            "geometry, gravity and Coulomb smoothing.")


def _base_regressor_summary(s, build):
    return (f"Base regressor Yb(q, qd, qdd), n x {s.base.b} row-major: tau = Yb theta_b "
            "for the base parameters theta_b = K theta (table above): the columns of Y that are "
            "independent at the generated geometry, gravity and Coulomb smoothing (baked and base "
            "builds only: a runtime build's geometry may change, and with it K).")


def _potential_energy_summary(s, build):
    if build is Build.BASE:
        return ("Gravitational potential energy relative to q = 0, J (the base parameters do not "
                "determine its constant).")
    return "Gravitational potential energy, J, zero with every centre of mass at the base."


FUNCTIONS: tuple[ApiFunction, ...] = (
    ApiFunction(name="mass_matrix", returns=Returns.VOID, inputs=("q",), outputs=_square("H"),
                summary="Joint-space mass matrix H(q), symmetric positive definite, kg m^2 "
                        "(reflected rotor inertias included)."),
    ApiFunction(name="coriolis_matrix", returns=Returns.VOID, inputs=("q", "qd"), outputs=_square("C"),
                summary="Christoffel-symbol Coriolis/centrifugal matrix C(q, qd): dH/dt - 2C is "
                        "skew-symmetric."),
    ApiFunction(name="coriolis", returns=Returns.VOID, inputs=("q", "qd"), outputs=_vector("c"),
                summary="Coriolis/centrifugal torques c = C(q, qd) qd, N m."),
    ApiFunction(name="gravity", returns=Returns.VOID, inputs=("q",), outputs=_vector("G"),
                summary="Gravity torques G(q) = dV/dq, N m."),
    ApiFunction(name="friction", returns=Returns.VOID, inputs=("qd",), outputs=_vector("F"),
                summary="Joint friction torques F(qd) = b qd + fc sign(qd) (tanh(qd/eps) where smoothed), N m."),
    ApiFunction(name="inverse_dynamics", returns=Returns.VOID, inputs=("q", "qd", "qdd"),
                outputs=_vector("tau"),
                summary="Joint torques tau = H(q) qdd + C(q, qd) qd + G(q) + F(qd), N m."),
    ApiFunction(name="kinetic_energy", returns=Returns.REAL, inputs=("q", "qd"), outputs=SCALAR,
                summary="Kinetic energy of links and rotors, J."),
    ApiFunction(name="potential_energy", returns=Returns.REAL, inputs=("q",), outputs=SCALAR,
                summary=_potential_energy_summary),
    ApiFunction(name="forward_kinematics", returns=Returns.VOID, inputs=("q",),
                outputs=(Output(name="joints", shape=lambda s: (s.n, s.layout.point)),
                         Output(name="tip_pose", shape=lambda s: s.layout.pose_shape, tip=True)),
                summary=lambda s, build: KINEMATICS_SUMMARY[s.layout.pose] if has_tip(s) else TREE_KINEMATICS_SUMMARY),
    ApiFunction(name="tip_jacobian", returns=Returns.VOID, inputs=("q",), needs_tip=True,
                outputs=(Output(name="J", shape=lambda s: (s.layout.jacobian_rows, s.nv)),),
                summary=lambda s, build: JACOBIAN_SUMMARY[s.layout.pose]),
    ApiFunction(name="frame_placements", returns=Returns.STATUS, inputs=("q",), needs_frames=True,
                outputs=(Output(name="X", shape=lambda s: (len(s.selected_frames), 12)),), statuses=CHECKED,
                reads_parameters=frozenset(),
                summary="Placements of the frames <NAME>_FRAME_NAMES in the base frame, k x 12 row-major: frame "
                        "f's [R | p] (3 x 4 row-major, R its rotation, p its origin, m) at X[12 f]."),
    ApiFunction(name="frame_jacobians", returns=Returns.STATUS, inputs=("q",), needs_frames=True,
                outputs=(Output(name="J", shape=lambda s: (len(s.selected_frames), 6, s.nv)),), statuses=CHECKED,
                reads_parameters=frozenset(),
                summary="Jacobians of the frames <NAME>_FRAME_NAMES, k x 6 x nv row-major, linear rows first, at "
                        "each frame's origin in base-frame axes (Pinocchio's LOCAL_WORLD_ALIGNED): "
                        "(v, omega) of frame f = J[6 nv f ..] qd."),
    ApiFunction(name="frame_accelerations_drift", returns=Returns.STATUS, inputs=("q", "qd"), needs_frames=True,
                outputs=(Output(name="a", shape=lambda s: (len(s.selected_frames), 6)),), statuses=CHECKED,
                reads_parameters=frozenset(),
                summary="Drifts Jdot qd of the frames <NAME>_FRAME_NAMES, k x 6, linear first: each frame "
                        "origin's classical acceleration at qdd = 0, base-frame axes (Pinocchio's "
                        "getFrameClassicalAcceleration, LOCAL_WORLD_ALIGNED), m/s^2 and rad/s^2."),
    ApiFunction(name="center_of_mass", returns=Returns.STATUS, inputs=("q",), needs_frames=True,
                outputs=(Output(name="com", shape=lambda s: (3,)), Output(name="Jcom", shape=lambda s: (3, s.nv))),
                statuses=CHECKED, builds=frozenset({Build.BAKED, Build.RUNTIME}),
                reads_parameters=frozenset({Build.RUNTIME}),
                summary="Centre of mass of the whole robot com (m, base frame) and its Jacobian Jcom, 3 x nv "
                        "row-major: com velocity = Jcom qd (Pinocchio's centerOfMass, jacobianCenterOfMass; "
                        "not with base parameters, which do not determine it)."),
    ApiFunction(name="centroidal_momentum_matrix", returns=Returns.STATUS, inputs=("q",), statuses=CHECKED,
                outputs=(Output(name="A", shape=lambda s: (6, s.nv)),), needs_frames=True,
                builds=frozenset({Build.BAKED, Build.RUNTIME}), reads_parameters=frozenset({Build.RUNTIME}),
                summary="Centroidal momentum matrix A_G(q), 6 x nv row-major (Pinocchio's ccrba): h_G = A_G qd is "
                        "the momentum about the centre of mass in base-frame axes, linear (kg m/s) then "
                        "angular (kg m^2/s) rows (not with base parameters, which do not determine it)."),
    ApiFunction(name="centroidal_momentum_drift", returns=Returns.STATUS, inputs=("q", "qd"), statuses=CHECKED,
                outputs=(Output(name="dh", shape=lambda s: (6,)),), needs_frames=True,
                builds=frozenset({Build.BAKED, Build.RUNTIME}), reads_parameters=frozenset({Build.RUNTIME}),
                summary="Centroidal momentum drift dA_G/dt qd (6: linear, angular; N and N m), the rate of "
                        "h_G at qdd = 0: dh_G/dt = A_G qdd + dh (Pinocchio's dccrba(q, qd) qd)."),
    ApiFunction(name="forward_dynamics", returns=Returns.STATUS, inputs=("q", "qd", "tau"),
                outputs=_vector("qdd"), statuses=SOLVED,
                summary="Joint accelerations qdd = H(q)^-1 (tau - C(q, qd) qd - G(q) - F(qd)), rad/s^2"),
    ApiFunction(name="dynamics", returns=Returns.VOID, inputs=("q", "qd"),
                outputs=_square("H") + _vector("c") + _vector("G"),
                summary="H(q), c = C(q, qd) qd and G(q) in one call, for a control step that needs all "
                        "three: the arithmetic of mass_matrix, coriolis and gravity with one set of sin/cos "
                        "and their shared intermediates computed once (the same results)."),
    ApiFunction(name="inverse_dynamics_derivatives", returns=Returns.STATUS, inputs=("q", "qd", "qdd"),
                outputs=_square("dtau_dq") + _square("dtau_dqd"), statuses=CHECKED,
                summary="Derivatives of the inverse dynamics at (q, qd, qdd), n x n row-major: "
                        "dtau_dq[i*n+j] = dtau_i/dq_j, dtau_dqd[i*n+j] = dtau_i/dqd_j (dtau/dqdd is H); "
                        f"{FRICTION_DERIVATIVE}"),
    ApiFunction(name="forward_dynamics_derivatives", returns=Returns.STATUS, inputs=("q", "qd", "tau"),
                outputs=_vector("qdd") + _square("dqdd_dq") + _square("dqdd_dqd") + _square("dqdd_dtau"),
                statuses=SOLVED,
                summary="Forward dynamics qdd and its derivatives, n x n row-major: dqdd_dq = "
                        "-H^-1 dtau/dq, dqdd_dqd = -H^-1 dtau/dqd, dqdd_dtau = H^-1, all from one "
                        f"LDL^T factorisation of H; {FRICTION_DERIVATIVE}"),
    ApiFunction(name="regressor", returns=Returns.VOID, inputs=("q", "qd", "qdd"),
                outputs=(Output(name="Y", shape=lambda s: (s.nv, len(s.standard))),),
                summary=_regressor_summary, reads_parameters=frozenset({Build.RUNTIME}),
                max_dof=REGRESSOR_MAX_DOF),
    ApiFunction(name="base_regressor", returns=Returns.VOID, inputs=("q", "qd", "qdd"),
                outputs=(Output(name="Yb", shape=lambda s: (s.nv, s.base.b)),),
                summary=_base_regressor_summary, reads_parameters=frozenset(),
                max_dof=REGRESSOR_MAX_DOF, builds=frozenset({Build.BAKED, Build.BASE})),
    ApiFunction(name="contact_dynamics", returns=Returns.STATUS, inputs=("q", "qd", "tau", "active"),
                outputs=_vector("qdd") + (Output(name="lambda", shape=lambda s: (contact_rows(s),)),),
                statuses=SOLVED, needs_contacts=True,
                summary="Forward dynamics under the contacts (the header's contact list) where active[c] != 0: "
                        "H qdd + h = tau + Jc^T lambda with Jc qdd + Jc-dot qd = -Kd Jc qd (Kd the "
                        "generated contact damping, 1/s); lambda the contact forces, world axes (N, N m), "
                        "0 for an inactive contact. A dependent active set (two coincident feet) returns "
                        "NOT_POSITIVE_DEFINITE"),
    ApiFunction(name="contact_impulse", returns=Returns.STATUS, inputs=("q", "qd", "active"),
                outputs=_vector("v_plus") + (Output(name="impulse", shape=lambda s: (contact_rows(s),)),),
                statuses=SOLVED, needs_contacts=True,
                summary="The velocity v_plus after an inelastic impact of the active contacts at the velocity "
                        "qd before it: H (v_plus - qd) = Jc^T impulse, Jc v_plus = 0 (impulse: N s, world axes, "
                        "0 for an inactive contact)"),
    # the templates' functions (their full header comments are templates/header.h.j2's)
    ApiFunction(name="default_params", returns=Returns.VOID, body=Body.TEMPLATE, builds=STRUCT_BUILDS,
                writes_parameters=True, reads_parameters=frozenset(),
                summary="Fill *p with the parameters the code was generated with."),
    ApiFunction(name="rk4_step", returns=Returns.STATUS, body=Body.TEMPLATE, scalars=("t", "h"),
                updates=("q", "qd"), torque_callback=True, statuses=SOLVED,
                summary="One classical fourth-order Runge-Kutta step of length h from time t, in place, "
                        "the torque evaluated at each stage time."),
    ApiFunction(name="rk4_step_linearized", returns=Returns.STATUS, body=Body.TEMPLATE, scalars=("t", "h"),
                inputs=("q", "qd", "tau"), statuses=SOLVED,
                outputs=(Output(name="q_next", shape=lambda s: (s.nq,)),) + _vector("qd_next")
                + (Output(name="A", shape=lambda s: (2 * s.nv, 2 * s.nv)),
                   Output(name="B", shape=lambda s: (2 * s.nv, s.nv))),
                summary="One RK4 step with tau held over it and its linearisation: (q_next, qd_next, A, B) "
                        "with A = dx_next/dx, B = dx_next/dtau, x = (q, qd)."),
    ApiFunction(name="integrate", returns=Returns.STATUS, body=Body.TEMPLATE, inputs=("q", "v"), scalars=("dt",),
                scalars_last=True, outputs=(Output(name="q_next", shape=lambda s: (s.nq,)),),
                statuses=(STATUS_OK, STATUS_NOT_FINITE, STATUS_NOT_UNIT_QUATERNION), needs_quaternions=True,
                reads_parameters=frozenset(),
                summary="q_next = q (+) v dt on the configuration manifold (Pinocchio's integrate): the SE(3) "
                        "exponential for a free joint, SO(3)'s for a spherical one, q + v dt for a 1-DOF joint."),
)

BY_NAME = {f.name: f for f in FUNCTIONS}


def functions_for(model, build: Build, body: Body | None = None) -> list[ApiFunction]:
    """The entries a build of `model` (n and parents) has (of one body source, or all), in
    registry order."""
    return [f for f in FUNCTIONS if f.available(model, build) and body in (None, f.body)]
