"""One model per joint type (Pinocchio's JointModelRevolute / JointModelPrismatic, z-aligned,
JointModelSpherical, JointModelFreeFlyer): everything the chain's algorithms ask of a joint,
so that none of them asks which type it is.

Every 1-DOF joint frame is turned at generation time so that its axis is z (see frames.py): a
revolute joint is then Rz(q) with one sin/cos pair, a prismatic joint a slide of q along z
with no trig at all, whatever the axis in the file. A spherical joint turns its child by the
rotation R(quat) of its unit quaternion q = (x, y, z, w); a free joint also slides it by
q[0:3]: x_parent = R(quat) x_child + (q0, q1, q2) (both in the joint frame, not turned). A
model has

- its transform: to_parent / to_child / symmetric_to_parent / matrix_to_parent (J x, J^T x,
  J S J^T, J A J^T) and slide (the joint's displacement of the child origin);
- its motion subspace S, nv columns (angular, linear), constant in the child frame (revolute
  (z, 0), prismatic (0, z), spherical (e_k, 0), free (0, e_k) then (e_k, 0): its v is (linear,
  angular) velocity of the child origin in the child frame, Pinocchio's), and what the
  algorithms build from it (JointModel: the projection S^T f, S x, the velocity and
  acceleration steps, Y S), generic in S: one entry per column where a 1-DOF joint has one;
- its increment: q_tangent, the tangent of q along a v-space increment (Pinocchio's
  integrate to first order), and structure, the brackets of its velocity fields (non-zero
  for a quaternion's angular velocities: q and v are then not alike);
- its rules: regroup (what the joint cannot move rides on the parent) and diagonal_bound
  (max over q of its H_ii, one per column, from the joint's subtree).

The model-level half of a joint type (names, units, sizes, engine and loader mappings) is
generator/model/joint_types.py. Vectors are tuples of tape expressions; these methods only
combine them, naming where the comments say so.
"""
from __future__ import annotations

import sympy as sp

from ..tape import Tape
from ...model.joint_types import FREE, JOINT_TYPES, PRISMATIC, REVOLUTE, SPHERICAL, JointType
from ..parameters import exact
from .vectors import ZERO, Z, add, cross, cross_motion, inertia_times, mul, scale, spatial_dot, total


class JointModel:
    """The algebra every joint type shares, through its motion subspace S."""
    type: JointType
    S: tuple                          # columns (angular, linear), child frame, in v's order

    def __init__(self, tape: Tape, q, offset=0):
        """q: the joint's entries of q (a tuple); offset: a constant turn frames.py moved into
        q (taken by a joint whose q is an angle)."""
        self.q, self._tape = tuple(q), tape

    @property
    def nv(self) -> int:
        return len(self.S)

    def _named(self, v):
        return tuple(self._tape.define(x) for x in v)

    def project(self, f):
        """S^T f for a force f = (moment about the origin, force): the joint's share of it, one
        scalar per column."""
        return tuple(spatial_dot(s, f) for s in self.S)

    def motion(self, rates):
        """S rates, the joint's motion at its rates (a tuple, one per column)."""
        steps = [(scale(x, s[0]), scale(x, s[1])) for x, s in zip(rates, self.S)]
        return add(*(w for w, _ in steps)), add(*(v for _, v in steps))

    def moved(self, m, rates):
        """The motion m (named components) plus S rates, named."""
        step = self.motion(rates)
        return self._named(add(m[0], step[0])), self._named(add(m[1], step[1]))

    def accelerated(self, w, wd, a, qd, qdd):
        """(w, wd, a) of the child frame's origin from its parent's, seen in the child frame (w,
        wd the parent's, a the classical acceleration of the parent's point at the origin), at
        the joint's rates qd and qdd: w + S_w qd, wd + w x S_w qd + S_w qdd, and
        a + (2 w + S_w qd) x S_v qd + S_v qdd (the origin's velocity relative to the parent,
        S_v qd in the child frame, turns with the child: the slide's Coriolis term and, for a
        free joint, omega x v_lin; the parent's centripetal terms are in a already), each named."""
        (sw, sv), (aw, av) = self.motion(qd), self.motion(qdd)
        return (self._named(add(w, sw)), self._named(add(wd, cross(w, sw), aw)),
                self._named(add(a, scale(2, cross(w, sv)), cross(sw, sv), av)))

    def bias(self, m, qd):
        """m x S qd: the velocity-product acceleration of a body moving with m (m includes S qd)."""
        return cross_motion(m, self.motion(qd))

    def subspace_force(self, M, h, I):
        """Y S for a rigid (or composite) body Y = (M, h, I) about the joint frame's origin, one
        force per column."""
        return tuple(inertia_times((M, h, I), s) for s in self.S)

    def jacobian_column(self, R, lever):
        """(linear, angular) of each column of S in base axes, R the child frame's rotation
        (rows) and lever() the tip minus the frame origin (asked for only when S turns)."""
        columns = []
        for s in self.S:
            w, v = (tuple(total(*(mul(R[r][k], axis[k]) for k in range(3))) for r in range(3)) for axis in s)
            if any(x != 0 for x in w):
                v = add(v, cross(w, lever()))
            columns.append((v, w))
        return tuple(columns)

    def structure(self):
        """gamma[m][r][c] = S_m . (S_r x S_c), exact numbers: the Lie brackets of the joint's
        velocity fields, [X_r, X_c] = sum_m gamma[m][r][c] X_m (S's columns are orthonormal,
        and a joint's motions form a group: the bracket stays in S). All zero for one column;
        the non-holonomic terms of the Coriolis matrix (coriolis.py) come from them."""
        return [[[spatial_dot(m, cross_motion(r, c)) for c in self.S] for r in self.S] for m in self.S]

    def q_tangent(self, dv):
        """The tangent of the joint's q along the v-space increment dv (q (+) dv to first order):
        dv itself where q and v are alike (1-DOF joints)."""
        return tuple(dv)

    def matrix_to_parent(self, A):
        """J A J^T for a 3 x 3 A of the child frame (rows): columns turned and named first."""
        columns = [self.to_parent([A[r][c] for r in range(3)]) for c in range(3)]
        rows = [self._named([columns[c][r] for c in range(3)]) for r in range(3)]
        return [list(self.to_parent(row)) for row in rows]


def _bodies_bound(below, reach):
    """A bound on the inertia about any axis through joint below[0]'s origin of the bodies it
    moves (below, its subtree; reach[k] the sum of the 1-norms of the joint offsets on the path
    from it to below[k], 0 for below[0]), its armature added: the sum over the bodies k of
    trace(I_c,k) + m_k r_k^2, r_k <= reach[k] + the 1-norm of the CoM; None when a joint
    beneath it has unbounded travel (its lever is unbounded)."""
    if not all(JOINT_TYPES[j.type].bounded_travel for j in below[1:]):
        return None
    bound = exact(below[0].armature)
    for j, lever in zip(below, reach):
        r = lever + sum(abs(exact(x)) for x in j.body.com)
        xx, _, _, yy, _, zz = j.body.inertia
        bound += exact(xx) + exact(yy) + exact(zz) + exact(j.body.mass) * r * r
    return bound


def _mass_bound(below):
    """The mass the joint below[0] moves (its subtree), its armature added: H_ii of a slide,
    whatever q."""
    return sum(exact(j.body.mass) for j in below) + exact(below[0].armature)


class RevoluteZ(JointModel):
    """q turns the child frame about z: x_parent = Rz(q + offset) x_child (the offset is a
    constant turn the frame choice moved into the joint, see frames.py)."""
    type = REVOLUTE
    S = ((Z, ZERO),)

    def __init__(self, tape: Tape, q, offset=0):
        super().__init__(tape, q)
        angle = self.q[0] + offset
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
        """(max over q of H_ii,) for the joint below[0] (exact): at most _bodies_bound, or None."""
        bound = _bodies_bound(below, reach)
        return None if bound is None else (bound,)


class PrismaticZ(JointModel):
    """q slides the child frame along z: x_parent = x_child + (0, 0, q)."""
    type = PRISMATIC
    S = ((ZERO, Z),)

    def to_parent(self, v):
        return tuple(v)

    def to_child(self, v):
        return tuple(v)

    def symmetric_to_parent(self, S):
        return tuple(S)

    def slide(self):
        return (0, 0, self.q[0])

    @staticmethod
    def regroup(m, h, I):
        """The body does not turn relative to its parent: its inertia about the (sliding)
        origin rides on the parent whole."""
        return (m, tuple(h), (0,) * 6), (0, ZERO, tuple(I))

    @staticmethod
    def diagonal_bound(below, reach):
        """(H_ii,): the mass the joint moves (the bodies below, its subtree; plus its armature),
        whatever q."""
        return (_mass_bound(below),)


E1, E2, E3 = (1, 0, 0), (0, 1, 0), (0, 0, 1)


class QuaternionTurn(JointModel):
    """The turn of a unit quaternion (x, y, z, w) = q[-4:]: x_parent = R x_child, R Eigen's
    toRotationMatrix (as Pinocchio's), entries named once."""

    def __init__(self, tape: Tape, q, offset=0):
        super().__init__(tape, q)
        d = tape.define
        x, y, z, w = self.q[-4:]
        tx, ty, tz = d(2 * x), d(2 * y), d(2 * z)
        twx, twy, twz = d(tx * w), d(ty * w), d(tz * w)
        txx, txy, txz = d(tx * x), d(ty * x), d(tz * x)
        tyy, tyz, tzz = d(ty * y), d(tz * y), d(tz * z)
        self.R = ((d(1 - (tyy + tzz)), d(txy - twz), d(txz + twy)),
                  (d(txy + twz), d(1 - (txx + tzz)), d(tyz - twx)),
                  (d(txz - twy), d(tyz + twx), d(1 - (txx + tyy))))

    def to_parent(self, v):
        return tuple(total(*(mul(row[k], v[k]) for k in range(3))) for row in self.R)

    def to_child(self, v):
        R = self.R
        return tuple(total(*(mul(R[k][c], v[k]) for k in range(3))) for c in range(3))

    def symmetric_to_parent(self, S):
        """R S R^T, the rows of R S named first."""
        xx, xy, xz, yy, yz, zz = S
        full = ((xx, xy, xz), (xy, yy, yz), (xz, yz, zz))
        SRt = [self._named(self.to_parent(column)) for column in full]  # R S's columns: S R^T's rows
        return tuple(total(*(mul(self.R[r][k], SRt[k][c]) for k in range(3)))
                     for r, c in ((0, 0), (0, 1), (0, 2), (1, 1), (1, 2), (2, 2)))

    def q_tangent(self, dv):
        """The quaternion's tangent along an angular increment omega (child frame), the last
        three entries of dv: quat (x) (omega, 0) / 2, Pinocchio's integrate to first order;
        before it, the slide's (free joint: R v_lin, the SE(3) exponential to first order)."""
        x, y, z, w = self.q[-4:]
        ox, oy, oz = dv[-3:]
        turn = tuple(self._tape.define(t / 2) for t in (w * ox + y * oz - z * oy, w * oy + z * ox - x * oz,
                                                          w * oz + x * oy - y * ox, -(x * ox + y * oy + z * oz)))
        return tuple(self.to_parent(dv[:3])) + turn if len(self.q) > 4 else turn


class Spherical(QuaternionTurn):
    """A ball joint: q a unit quaternion, v the angular velocity in the child frame."""
    type = SPHERICAL
    S = ((E1, ZERO), (E2, ZERO), (E3, ZERO))

    def slide(self):
        return ZERO

    @staticmethod
    def regroup(m, h, I):
        """The mass, at the centre of the ball, has T and V independent of q: it rides on the
        parent (the parameters are linear: (m, h, I) = (m, 0, 0) + (0, h, I))."""
        return (0, tuple(h), tuple(I)), (m, ZERO, (0,) * 6)

    @staticmethod
    def diagonal_bound(below, reach):
        """Each angular H_ii: at most _bodies_bound (any axis), or None."""
        bound = _bodies_bound(below, reach)
        return None if bound is None else (bound,) * 3


class FreeFlyer(QuaternionTurn):
    """A free joint: q = (x, y, z, quaternion), v = (linear, angular) of the child origin in the
    child frame; its spatial acceleration is S qdd (no bias: S is constant in the child frame),
    the origin's classical one S_v qdd + omega x v_lin (JointModel.accelerated)."""
    type = FREE
    S = ((ZERO, E1), (ZERO, E2), (ZERO, E3), (E1, ZERO), (E2, ZERO), (E3, ZERO))

    def slide(self):
        return self.q[:3]

    @staticmethod
    def regroup(m, h, I):
        """Nothing of the root body rides on the world."""
        return (m, tuple(h), tuple(I)), (0, ZERO, (0,) * 6)

    @staticmethod
    def diagonal_bound(below, reach):
        """The linear H_ii are the whole tree's mass, the angular ones at most _bodies_bound."""
        turn = _bodies_bound(below, reach)
        return None if turn is None else (_mass_bound(below),) * 3 + (turn,) * 3


JOINT_MODELS = {model.type.name: model for model in (RevoluteZ, PrismaticZ, Spherical, FreeFlyer)}
