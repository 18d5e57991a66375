"""A spatial chain on the tape: z-aligned joint frames, constant placements, parameters.

Frames. The file's joint frame i has its axis a_i anywhere; the derivation uses instead
frame i turned by a constant rotation A_i with A_i z = a_i (a signed permutation when a_i
is a coordinate axis, so exact), so every joint moves about or along its own z:

  x_lambda(i) = E_i J_i(q_i) x_i + p_i,   E_i = R_origin,i A_i (in frame lambda(i)'s aligned axes),

lambda(i) = parents[i] the body joint i hangs on (-1 the base; i - 1 on a serial chain),
J_i = Rz(q_i) for a revolute joint; a prismatic one adds q_i z to the offset. A body's
centre of mass and inertia, given in the file's frame, are turned by A_i^T, and so are the
placements of the joints hanging on it, which makes every frame's origin the file's joint
origin. A joint of several degrees of freedom (spherical, free) has no axis: A_i = 1, its
frame is the file's (its velocity is expressed there), J_i its quaternion's turn R(q_i) and,
for a free joint, the offset gains E_i (q_0, q_1, q_2).

Coordinates: joint i owns q[idx_q[i]:idx_q[i] + nq_i] (its model's q) and the entries
idx_v[i] .. idx_v[i] + nv_i - 1 of qd, qdd and tau (SpatialChain.rates), as Pinocchio's.

Parameters follow Khalil and Kleinfinger's link-frame Newton-Euler: per body the mass m,
the first moment h = m c and the inertia I about the frame origin, so no CoM transform
appears in the recursions, and the dynamics are linear in them (the regressor's set).
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import sympy as sp

from ...model.chain import ChainModel
from ..tape import Tape
from ...model.joint_types import JOINT_TYPES
from ..arrays import parameter_field
from ..parameters import exact
from ..tree import children, dof_parents, subtree
from .joints import JOINT_MODELS, RevoluteZ
# the chain's vector algebra, for the algorithms that take it from here
from .vectors import add, cross, dot, scale, symmetric_times  # noqa: F401

# A rotation entry this close to 0 or +-1 is taken as exact: double rounding of
# cos(pi/2) leaves 6e-17; a value like cos(1.57079632679) = 4.9e-12 is kept as it is.
EXACT_ENTRY_TOLERANCE = 1e-15


def _exact_entry(x: float):
    for value in (0, 1, -1):
        if abs(x - value) <= EXACT_ENTRY_TOLERANCE:
            return sp.Integer(value)
    return exact(x)


def axis_alignment(axis) -> np.ndarray:
    """A rotation A with A z = axis: a signed permutation for a coordinate axis, otherwise
    the shortest rotation taking z to the axis."""
    a = np.asarray(axis, dtype=float)
    k = int(np.argmax(np.abs(a)))
    if np.count_nonzero(np.abs(a) > EXACT_ENTRY_TOLERANCE) == 1:
        sign = 1.0 if a[k] > 0 else -1.0
        # z -> sign e_k, completed cyclically: (x, y, z) -> (e_{k+1}, e_{k+2}, e_k)
        A = np.zeros((3, 3))
        A[(k + 1) % 3, 0] = 1.0
        A[(k + 2) % 3, 1] = sign
        A[k, 2] = sign
        return A
    z = np.array([0.0, 0.0, 1.0])
    v, c = np.cross(z, a), float(np.dot(z, a))
    if c < -1 + 1e-12:          # opposite: half a turn about x
        return np.diag([1.0, -1.0, -1.0])
    vx = np.array([[0, -v[2], v[1]], [v[2], 0, -v[0]], [-v[1], v[0], 0]])
    return np.eye(3) + vx + vx @ vx / (1 + c)


@dataclass(frozen=True)
class SpatialParameters:
    """Per body, in its aligned frame: mass, first moment m c and the inertia about the frame
    origin (xx, xy, xz, yy, yz, zz); per joint the armature and friction; base-frame gravity."""
    mass: tuple
    first_moment: tuple
    inertia: tuple
    gravity: tuple
    armature: tuple
    viscous: tuple
    coulomb: tuple
    smoothing: tuple

    @property
    def n(self) -> int:
        return len(self.mass)


def _shifted_inertia(m, c, Ic):
    """Inertia about the frame origin from the one about the CoM c (parallel axes)."""
    (xx, xy, xz, yy, yz, zz), (x, y, z) = Ic, c
    return (xx + m * (y * y + z * z), xy - m * x * y, xz - m * x * z,
            yy + m * (x * x + z * z), yz - m * y * z, zz + m * (x * x + y * y))


def _turned(A, vector, tensor):
    """A vector and a symmetric tensor (xx, xy, xz, yy, yz, zz) of the file's frame in the
    aligned frame: v -> A^T v, S -> A^T S A (A a constant, as rows)."""
    At = tuple(zip(*A))
    return matvec(At, vector), congruence(At, tensor)


def _turned_body(A, m, com, inertia):
    """(first moment, inertia about the origin) in the aligned frame: c -> A^T c, I -> A^T I A."""
    c, Ic = _turned(A, com, inertia)
    return tuple(m * ci for ci in c), _shifted_inertia(m, c, Ic)


def _rz(angle: float) -> np.ndarray:
    c, s = math.cos(angle), math.sin(angle)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def _is_signed_permutation(M: np.ndarray) -> bool:
    return all(min(abs(x), abs(abs(x) - 1)) <= EXACT_ENTRY_TOLERANCE for x in M.reshape(-1))


def _zxz(M: np.ndarray) -> tuple[float, float]:
    """(a, c) with M = Rz(a) Rx(b) Rz(c), the smaller of the two such pairs (c = 0 where b is
    0 or pi); (0, 0) for a signed permutation, which costs nothing as it is."""
    if _is_signed_permutation(M):
        return 0.0, 0.0
    sb = math.hypot(M[0, 2], M[1, 2])
    if sb <= EXACT_ENTRY_TOLERANCE:
        return math.atan2(M[1, 0], M[0, 0]), 0.0
    a, c = math.atan2(M[0, 2], -M[1, 2]), math.atan2(M[2, 0], M[2, 1])
    flip = lambda x: x - math.copysign(math.pi, x)      # Rz(a + pi) Rx(-b) Rz(c + pi) is M too
    return min((a, c), (flip(a), flip(c)), key=lambda ac: abs(ac[0]) + abs(ac[1]))


def reduced_frames(model: ChainModel):
    """The derivation's frames: (E_i, p_i, F_i, offset_i) per joint and the tip's (E, p).

    Frame i is the file's joint frame turned by F_i = A_i Rz(beta_i): A_i puts the axis on z,
    beta_i (a free turn about the axis) and the revolute joint's angle offset are chosen, base
    to leaves, so that each placement E_i = Rz(a) Rx(b) Rz(c) loses its Rz factors: Rz(c) goes
    into joint i's angle (q_i + offset_i), Rz(a) into the parent frame's beta. Then E_i is
    Rx(b) alone (modified-DH form: a signed permutation for right angles, free at run time);
    a prismatic joint, which has no angle to take Rz(c), keeps Rz(a) there instead. A frame
    turns one way only: in a tree its first child (the lowest index) sets the parent's beta,
    and its other children keep Rz(-beta) Rz(a) in their E. The tip is in the last body's frame."""
    joints, parents = model.joints, model.parents
    axial = [JOINT_TYPES[j.type].axial for j in joints]
    A = [axis_alignment(j.axis) if axial[i] else np.eye(3) for i, j in enumerate(joints)]
    E = [None] * len(joints)
    p = [None] * len(joints)
    for i, j in enumerate(joints):        # placements between aligned frames
        previous = A[parents[i]] if parents[i] >= 0 else np.eye(3)
        E[i] = previous.T @ np.array(j.origin.matrix(), dtype=float) @ A[i]
        p[i] = previous.T @ np.array(j.origin.translation, dtype=float)
    beta = [0.0] * len(joints)
    gamma = [0.0] * len(joints)           # the turn taken out of E_i on its child side
    angle = [JOINT_TYPES[j.type].angle for j in joints]   # frame i's beta is absorbed by its joint angle
    for i in range(len(joints)):
        # (a joint without an axis keeps its placement whole: its frame cannot turn)
        a, c = _zxz(E[i]) if axial[i] else (0.0, 0.0)
        parent = parents[i]
        if parent >= 0 and angle[parent] and parents.index(parent) == i:     # its first child
            beta[parent] = a
        gamma[i] = -c
        if not angle[i]:          # no angle to take Rz(c): the frame turns instead
            beta[i] = -c
    frames = []
    for i in range(len(joints)):
        before = beta[parents[i]] if parents[i] >= 0 else 0.0
        Ei = _rz(-before) @ E[i] @ _rz(gamma[i])
        pi = _rz(-before) @ p[i]
        offset = beta[i] - gamma[i] if angle[i] else 0.0
        frames.append((Ei, pi, A[i] @ _rz(beta[i]), offset))
    last = A[-1] @ _rz(beta[-1])
    tip = model.tip
    return frames, (last.T @ np.array(tip.matrix(), dtype=float), last.T @ np.array(tip.translation, dtype=float))


def _exact_matrix(M):
    """A constant 3 x 3 as a tuple of rows of exact numbers."""
    M = np.asarray(M)
    return tuple(tuple(_exact_entry(x) for x in row) for row in M)


def lin(coefficients, values):
    """sum c_k v_k for constant c_k, skipping zeros and folding +-1 (no sympy object is made
    for a product that vanishes: most constant entries are 0 or +-1)."""
    terms = []
    for c, v in zip(coefficients, values):
        if c == 0 or v == 0:
            continue
        terms.append(v if c == 1 else -v if c == -1 else c * v)
    return sp.Add(*terms) if terms else sp.S.Zero


def matvec(M, v):
    return tuple(lin(row, v) for row in M)


def transposed_matvec(M, v):
    return tuple(lin((M[0][c], M[1][c], M[2][c]), v) for c in range(3))


_PAIRS = ((0, 0), (0, 1), (0, 2), (1, 1), (1, 2), (2, 2))


def symmetric_entry(S, k, l):
    """Entry (k, l) of the symmetric (xx, xy, xz, yy, yz, zz)."""
    return S[_PAIRS.index((min(k, l), max(k, l)))]


def congruence(M, S):
    """M S M^T for a constant M and a symmetric S = (xx, xy, xz, yy, yz, zz)."""
    full = [[symmetric_entry(S, k, l) for l in range(3)] for k in range(3)]
    MS = [[lin(M[r], [full[k][l] for k in range(3)]) for l in range(3)] for r in range(3)]
    return tuple(lin(M[c], MS[r]) for r, c in _PAIRS)


class SpatialChain:
    """The chain's constant placements (exact), joint models and parameters on a tape.

    parents[i] (a tuple, the model's) is the body joint i hangs on, -1 the base; children(i)
    the bodies hanging on body i (on the base for -1), in increasing order.
    parameters: "baked" (the model's numbers, regrouped), "runtime" (the C struct), the
    standard parameters in linear form as a sequence of expressions (in the order and frames
    of generator/model/standard_parameters.py: symbols for the regressor, base parameters for
    --params base), or a SpatialParameters in the aligned frames, taken as it is."""

    def __init__(self, tape: Tape, model: ChainModel, q, parameters="baked"):
        self.tape, self.model, self.n, self.q = tape, model, model.n, tuple(q)
        self._set_parents(model.parents)
        frames, (tip_E, tip_p) = reduced_frames(model)
        self.E = [_exact_matrix(E) for E, _, _, _ in frames]
        self.permutes = [all(x in (0, 1, -1) for row in E for x in row) for E in self.E]
        self.p = [tuple(_exact_entry(x) for x in t) for _, t, _, _ in frames]
        self.turn = [F for _, _, F, _ in frames]          # file body frame -> derivation frame
        self.tip_E = _exact_matrix(tip_E)
        self.tip_p = tuple(_exact_entry(x) for x in tip_p)
        self.idx_v, self.nv = model.idx_v, model.nv
        self.joints = [JOINT_MODELS[j.type](tape, self.q[at:at + JOINT_TYPES[j.type].nq], exact(offset))
                       for j, at, (_, _, _, offset) in zip(model.joints, model.idx_q, frames)]
        if parameters == "baked":
            self.physical_params = numeric_parameters(self)
            self.params = regrouped(self, self.physical_params)
        elif parameters == "runtime":
            self.physical_params = self.params = runtime_parameters(self)
        elif isinstance(parameters, SpatialParameters):
            self.physical_params = self.params = parameters
        else:
            self.physical_params = self.params = linear_parameters(self, parameters)

    @classmethod
    def planar(cls, tape: Tape, params, q) -> "SpatialChain":
        """A planar arm (derivation/parameters.Parameters: numbers or run-time fields) as a
        chain, for the algorithms written once for chains: frame i at joint i with x along link
        i, so E_i = 1 and p_i = (a_(i-1), 0, 0), the first moment (MX, MY, 0); only the inertia
        about z moves in the plane.
        It has no tip frame or file frames (not for kinematics)."""
        chain = cls.__new__(cls)
        d, n = tape.define, params.n
        chain.tape, chain.model, chain.n, chain.q = tape, None, n, tuple(q)
        chain.idx_v, chain.nv = tuple(range(n)), n
        chain._set_parents(tuple(range(-1, n - 1)))
        chain.E = [((1, 0, 0), (0, 1, 0), (0, 0, 1))] * n
        chain.permutes = [True] * n
        chain.p = [((params.length[i - 1] if i else 0), 0, 0) for i in range(n)]
        chain.joints = [RevoluteZ(tape, (qi,)) for qi in chain.q]
        chain.params = chain.physical_params = SpatialParameters(
            mass=tuple(params.mass),
            first_moment=tuple((d(h), d(hy), 0) for h, hy in zip(params.moment, params.moment_y)),
            inertia=tuple((0, 0, 0, 0, 0, d(I)) for I in params.inertia_about_joint),
            gravity=(*params.gravity, 0), armature=params.armature, viscous=params.viscous,
            coulomb=params.coulomb, smoothing=params.smoothing)
        return chain

    def _set_parents(self, parents):
        self.parents = tuple(parents)
        self._children = {i: children(self.parents, i) for i in range(-1, len(self.parents))}

    def children(self, i):
        """The bodies hanging on body i (on the base for i = -1), in increasing order."""
        return self._children[i]

    def rates(self, i, x):
        """Joint i's entries (a tuple of nv_i) of x, a velocity-sized vector (qd, qdd, tau)."""
        return tuple(x[self.idx_v[i]:self.idx_v[i] + self.joints[i].nv])

    def dof_parents(self):
        """The parent array of the velocity coordinates (tree.dof_parents): H's sparsity."""
        return dof_parents(self.parents, self.idx_v, self.nv)

    def dof_joints(self):
        """The joint of each velocity coordinate (nv entries)."""
        return tuple(i for i, joint in enumerate(self.joints) for _ in range(joint.nv))

    def diagonal_bounds(self):
        """max over q of each H_ii, nv of them (physical parameters, exact rationals; the joint
        models' diagonal_bound over the joint's subtree, one per column), or None when one is
        unbounded (a revolute joint carrying a prismatic one: its lever is unbounded)."""
        joints, parents, bounds = self.model.joints, self.parents, []
        for i, model in enumerate(self.joints):
            below = subtree(parents, i)
            reach = {i: sp.S.Zero}         # the 1-norms of the offsets on the path from joint i
            for k in below[1:]:
                reach[k] = reach[parents[k]] + sum(abs(exact(x)) for x in joints[k].origin.translation)
            bounds.append(model.diagonal_bound([joints[k] for k in below], [reach[k] for k in below]))
        return None if any(b is None for b in bounds) else [b for joint in bounds for b in joint]

    def turn_exact(self, i):
        return _exact_matrix(self.turn[i])

    # -- vectors between frames (tuples of tape symbols) --

    def define(self, v):
        return tuple(self.tape.define(x) for x in v)

    def to_child(self, i, v):
        """A free vector given in frame parents[i] (the base frame for -1), in frame i."""
        w = transposed_matvec(self.E[i], v)
        if not self.permutes[i]:
            w = self.define(w)
        return self.define(self.joints[i].to_child(w))

    def to_parent(self, i, v):
        """A free vector given in frame i, in frame parents[i] (the joint's turn is named first, so
        that a general E multiplies names, not sums sympy would distribute it over)."""
        w = self.joints[i].to_parent(v)
        if not self.permutes[i]:
            w = self.define(w)
        return self.define(matvec(self.E[i], w))

    def offset(self, i):
        """Frame i's origin in frame parents[i] (q-dependent for a sliding joint)."""
        slide = tuple(self.joints[i].slide())
        if slide == (0, 0, 0):
            return self.p[i]
        return self.define(self.p[i][r] + lin(self.E[i][r], slide) for r in range(3))

    def symmetric_to_parent(self, i, S):
        """E J S J^T E^T for a symmetric tensor S = (xx, xy, xz, yy, yz, zz) of frame i, as
        expressions (the caller names the sums it builds from them)."""
        return congruence(self.E[i], self.joints[i].symmetric_to_parent(S))


def numeric_parameters(chain: SpatialChain) -> SpatialParameters:
    """The model's numbers as exact rationals, turned into the aligned frames."""
    masses, moments, inertias = [], [], []
    for i, j in enumerate(chain.model.joints):
        m = exact(j.body.mass)
        h, I = _turned_body(chain.turn_exact(i), m, [exact(c) for c in j.body.com],
                            [exact(v) for v in j.body.inertia])
        masses.append(m)
        moments.append(tuple(h))
        inertias.append(I)
    joints = chain.model.joints
    return SpatialParameters(
        mass=tuple(masses), first_moment=tuple(moments), inertia=tuple(inertias),
        gravity=tuple(exact(g) for g in chain.model.gravity),
        armature=tuple(exact(j.armature) for j in joints),
        viscous=tuple(exact(j.viscous_friction) for j in joints),
        coulomb=tuple(exact(j.coulomb_friction) for j in joints),
        smoothing=tuple(exact(j.coulomb_smoothing) for j in joints))


def linear_parameters(chain: SpatialChain, theta, like: SpatialParameters | None = None) -> SpatialParameters:
    """Parameters from the standard set in linear form, per joint (m, m c, the inertia about the
    body frame's origin (xx, xy, xz, yy, yz, zz), armature, viscous, coulomb) in the file's body
    frames, turned into the aligned frames (a linear map, exact); gravity and the Coulomb
    smoothing those of `like` (e.g. a runtime set), else the model's."""
    n, width = chain.n, len(theta) // chain.n
    masses, moments, inertias, joint = [], [], [], []
    for i in range(n):
        m, h, I, rest = theta[i * width], theta[i * width + 1:i * width + 4], \
            theta[i * width + 4:i * width + 10], theta[i * width + 10:(i + 1) * width]
        h, I = _turned(chain.turn_exact(i), h, I)
        masses.append(m)
        moments.append(chain.define(h))
        inertias.append(tuple(chain.tape.define(x) for x in I))
        joint.append(rest)
    model = chain.model
    return SpatialParameters(
        mass=tuple(masses), first_moment=tuple(moments), inertia=tuple(inertias),
        gravity=like.gravity if like else tuple(exact(g) for g in model.gravity),
        armature=tuple(j[0] for j in joint), viscous=tuple(j[1] for j in joint),
        coulomb=tuple(j[2] for j in joint),
        smoothing=like.smoothing if like else tuple(exact(j.coulomb_smoothing) for j in model.joints))


def regrouped(chain: SpatialChain, params: SpatialParameters) -> SpatialParameters:
    """Parameters with the same joint-space dynamics (H, C, G, tau, T) and more zeros.

    What a joint cannot move relative to its parent can ride on the parent instead (the joint
    model's regroup): for a revolute joint, the part of the body symmetric about its axis (the
    mass at the origin, the first moment along z and the inertia yy (1 - z z^T)), since T and V
    of that part do not depend on q_i; for a prismatic joint, the whole inertia about the
    (sliding) origin, since the body does not turn relative to its parent. Moved leaves to
    base (each body onto parents[j], after all its children have moved onto it), each body
    loses up to five parameters (Khalil and Gautier's regrouping, in general frames); what
    reaches the fixed base is dropped. V changes by a constant that way, so potential_energy keeps the
    physical parameters."""
    n = chain.n
    mass, moment, inertia = list(params.mass), [list(h) for h in params.first_moment], \
        [list(I) for I in params.inertia]
    for j in reversed(range(n)):
        (mass[j], kept_h, kept_I), (moved_m, moved_h, moved_I) = \
            chain.joints[j].regroup(mass[j], moment[j], inertia[j])
        moment[j], inertia[j] = list(kept_h), list(kept_I)
        parent = chain.parents[j]
        if parent < 0:
            continue
        E, t = chain.E[j], chain.p[j]
        hr = matvec(E, moved_h)
        R = congruence(E, moved_I)
        tt = sum(x * x for x in t)
        th = sum(a * b for a, b in zip(t, hr))
        for k, (r, c) in enumerate(_PAIRS):
            diagonal = 1 if r == c else 0
            inertia[parent][k] += (R[k] + moved_m * (tt * diagonal - t[r] * t[c])
                                  + 2 * th * diagonal - t[r] * hr[c] - hr[r] * t[c])
        for k in range(3):
            moment[parent][k] += hr[k] + moved_m * t[k]
        mass[parent] += moved_m
    return SpatialParameters(
        mass=tuple(mass), first_moment=tuple(tuple(h) for h in moment),
        inertia=tuple(tuple(I) for I in inertia), gravity=params.gravity, armature=params.armature,
        viscous=params.viscous, coulomb=params.coulomb, smoothing=params.smoothing)


def runtime_layout(model: ChainModel):
    """The <prefix>_params fields in struct order: (name, shape, flat values, comment)."""
    joints, n = model.joints, model.n
    per_joint = lambda key: [getattr(j, key) for j in joints]
    return [
        ("mass", (n,), [j.body.mass for j in joints], "kg"),
        ("com", (n, 3), [c for j in joints for c in j.body.com], "m, centre of mass in the body's frame (the file's link frame)"),
        ("inertia", (n, 6), [v for j in joints for v in j.body.inertia],
         "kg m^2 about the centre of mass, body frame axes: ixx, ixy, ixz, iyy, iyz, izz"),
        ("armature", (n,), per_joint("armature"), "kg m^2 (kg), reflected rotor inertia N^2 I_m"),
        ("viscous_friction", (n,), per_joint("viscous_friction"), "N m s/rad (N s/m)"),
        ("coulomb_friction", (n,), per_joint("coulomb_friction"), "N m (N)"),
        ("coulomb_smoothing", (n,), per_joint("coulomb_smoothing"), "rad/s (m/s); > 0: tanh(qd/eps) for sign(qd)"),
        ("gravity", (3,), list(model.gravity), "m/s^2, base frame"),
    ]


def runtime_parameters(chain: SpatialChain) -> SpatialParameters:
    """Parameters read at run time from `const <prefix>_params *p`: per body the mass, the
    CoM and the inertia about it in the file's body frame (as in the URDF), turned and
    shifted here on the tape (parameter-only work, a few dozen operations per body)."""
    d, n = chain.tape.define, chain.n
    masses, moments, inertias = [], [], []
    for i in range(n):
        m = parameter_field("mass", i)
        h, I = _turned_body(chain.turn_exact(i), m, [parameter_field("com", i, k) for k in range(3)],
                            [parameter_field("inertia", i, k) for k in range(6)])
        masses.append(m)
        moments.append(tuple(d(x) for x in h))
        inertias.append(tuple(d(x) for x in I))
    per_joint = lambda name: tuple(parameter_field(name, i) for i in range(n))
    return SpatialParameters(
        mass=tuple(masses), first_moment=tuple(moments), inertia=tuple(inertias),
        gravity=tuple(parameter_field("gravity", k) for k in range(3)), armature=per_joint("armature"),
        viscous=per_joint("viscous_friction"), coulomb=per_joint("coulomb_friction"),
        smoothing=per_joint("coulomb_smoothing"))
