"""One model per joint type (Pinocchio's JointModelRevolute / JointModelPrismatic, z-aligned):
everything the chain's algorithms ask of a joint, so that none of them asks which type it is.

Every joint frame is turned at generation time so that its axis is z (see frames.py): a
revolute joint is then Rz(q) with one sin/cos pair, a prismatic joint a slide of q along z
with no trig at all, whatever the axis in the file. A model has

- its transform: to_parent / to_child / symmetric_to_parent / matrix_to_parent (J x, J^T x,
  J S J^T, J A J^T) and slide (the joint's displacement of the child origin);
- its motion subspace S = (angular, linear), constant in the joint frame, and what the
  algorithms build from it (JointModel: the projection S^T f, S x, the velocity and
  acceleration steps, Y S), generic in S;
- its rules: regroup (what the joint cannot move rides on the parent) and diagonal_bound
  (max over q of its H_ii, from the joint's subtree).

The model-level half of a joint type (names, units, engine and loader mappings) is
generator/model/joint_types.py. Vectors are tuples of tape expressions; these methods only
combine them, naming where the comments say so.
"""
from __future__ import annotations

import sympy as sp

from ..tape import Tape
from ...model.joint_types import JOINT_TYPES, PRISMATIC, REVOLUTE, JointType
from ..parameters import exact
from .vectors import ZERO, Z, add, cross, cross_motion, inertia_times, mul, scale, spatial_dot, total


class JointModel:
    """The algebra every joint type shares, through its motion subspace S."""
    type: JointType
    S: tuple                          # (angular, linear), joint frame

    def __init__(self, tape: Tape, q, offset=0):
        """offset: a constant turn frames.py moved into q (taken by a joint whose q is an angle)."""
        self.q, self._tape = q, tape

    def _named(self, v):
        return tuple(self._tape.define(x) for x in v)

    def project(self, f):
        """S^T f for a force f = (moment about the origin, force): the joint's share of it."""
        return spatial_dot(self.S, f)

    def motion(self, x):
        """S x, the joint's motion at rate x."""
        return scale(x, self.S[0]), scale(x, self.S[1])

    def moved(self, m, rate):
        """The motion m (named components) plus S rate, named."""
        step = self.motion(rate)
        return self._named(add(m[0], step[0])), self._named(add(m[1], step[1]))

    def accelerated(self, w, wd, a, qd, qdd):
        """(w, wd, a) of the child frame's origin from its parent's, seen in the joint frame:
        w + S_w qd, wd + w x S_w qd + S_w qdd, a + 2 w x S_v qd + S_v qdd (the slide's Coriolis
        term; the parent's centripetal terms are in a already), each named."""
        (sw, sv), (aw, av) = self.motion(qd), self.motion(qdd)
        return (self._named(add(w, sw)), self._named(add(wd, cross(w, sw), aw)),
                self._named(add(a, scale(2, cross(w, sv)), av)))

    def bias(self, m, qd):
        """m x S qd: the velocity-product acceleration of a body moving with m (m includes S qd)."""
        return cross_motion(m, self.motion(qd))

    def subspace_force(self, M, h, I):
        """Y S for a rigid (or composite) body Y = (M, h, I) about the joint frame's origin."""
        return inertia_times((M, h, I), self.S)

    def jacobian_column(self, R, lever):
        """(linear, angular) of S in base axes, R the joint frame's rotation (rows) and
        lever() the tip minus the frame origin (asked for only when S turns)."""
        w, v = (tuple(total(*(mul(R[r][k], axis[k]) for k in range(3))) for r in range(3)) for axis in self.S)
        if any(x != 0 for x in w):
            v = add(v, cross(w, lever()))
        return v, w

    def matrix_to_parent(self, A):
        """J A J^T for a 3 x 3 A of the child frame (rows): columns turned and named first."""
        columns = [self.to_parent([A[r][c] for r in range(3)]) for c in range(3)]
        rows = [self._named([columns[c][r] for c in range(3)]) for r in range(3)]
        return [list(self.to_parent(row)) for row in rows]


class RevoluteZ(JointModel):
    """q turns the child frame about z: x_parent = Rz(q + offset) x_child (the offset is a
    constant turn the frame choice moved into the joint, see frames.py)."""
    type = REVOLUTE
    S = (Z, ZERO)

    def __init__(self, tape: Tape, q, offset=0):
        super().__init__(tape, q)
        angle = q + offset
        self.c, self.s = tape.define(sp.cos(angle)), tape.define(sp.sin(angle))

    def to_parent(self, v):
        c, s = self.c, self.s
        return (total(mul(c, v[0]), -mul(s, v[1])), total(mul(s, v[0]), mul(c, v[1])), v[2])

    def to_child(self, v):
        c, s = self.c, self.s
        return (total(mul(c, v[0]), mul(s, v[1])), total(mul(c, v[1]), -mul(s, v[0])), v[2])

    def symmetric_to_parent(self, S):
        """Rz S Rz^T for S = (xx, xy, xz, yy, yz, zz), written as corrections to S so that it
        needs neither cos 2q nor sin 2q: 13 operations for the xy block instead of 18."""
        xx, xy, xz, yy, yz, zz = S
        c, s, d = self.c, self.s, self._tape.define
        diff, xy2 = d(xx - yy), d(2 * xy)
        w = d(-s * (diff * s + xy2 * c))            # xx' - xx = yy - yy'
        return (xx + w, xy + s * (diff * c - xy2 * s), c * xz - s * yz,
                yy - w, s * xz + c * yz, zz)

    def slide(self):
        """The joint's own displacement of the child origin, in the joint frame."""
        return ZERO

    @staticmethod
    def regroup(m, h, I):
        """((kept m, h, I), (moved m, h, I)) of a body in the joint frame: the part symmetric
        about the axis (the mass at the origin, the first moment along z, the inertia
        yy (1 - z z^T)) has T and V independent of q, so it rides on the parent."""
        (hx, hy, hz), (xx, xy, xz, yy, yz, zz) = h, I
        return (0, (hx, hy, 0), (xx - yy, xy, xz, 0, yz, zz)), (m, (0, 0, hz), (yy, 0, 0, yy, 0, 0))

    @staticmethod
    def diagonal_bound(below, reach):
        """max over q of H_ii for the joint below[0] (exact), below the ChainJoints of its
        subtree (the bodies it moves) and reach[k] the sum of the 1-norms of the joint offsets
        on the path from joint i to below[k] (0 for below[0]), or None when a joint beneath it
        has unbounded travel (its lever is unbounded): at most the sum over the bodies k it
        moves of trace(I_c,k) + m_k r_k^2, r_k <= reach[k] + the 1-norm of the CoM."""
        if not all(JOINT_TYPES[j.type].bounded_travel for j in below[1:]):
            return None
        bound = exact(below[0].armature)
        for j, lever in zip(below, reach):
            r = lever + sum(abs(exact(x)) for x in j.body.com)
            xx, _, _, yy, _, zz = j.body.inertia
            bound += exact(xx) + exact(yy) + exact(zz) + exact(j.body.mass) * r * r
        return bound


class PrismaticZ(JointModel):
    """q slides the child frame along z: x_parent = x_child + (0, 0, q)."""
    type = PRISMATIC
    S = (ZERO, Z)

    def to_parent(self, v):
        return tuple(v)

    def to_child(self, v):
        return tuple(v)

    def symmetric_to_parent(self, S):
        return tuple(S)

    def slide(self):
        return (0, 0, self.q)

    @staticmethod
    def regroup(m, h, I):
        """The body does not turn relative to its parent: its inertia about the (sliding)
        origin rides on the parent whole."""
        return (m, tuple(h), (0,) * 6), (0, ZERO, tuple(I))

    @staticmethod
    def diagonal_bound(below, reach):
        """H_ii is the mass the joint moves (the bodies below, its subtree; plus its armature),
        whatever q."""
        return sum(exact(j.body.mass) for j in below) + exact(below[0].armature)


JOINT_MODELS = {model.type.name: model for model in (RevoluteZ, PrismaticZ)}
