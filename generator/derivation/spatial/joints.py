"""One model per joint kind (Pinocchio's JointModelRevolute / JointModelPrismatic, z-aligned).

Every joint frame is turned at generation time so that its axis is z (see frames.py): a
revolute joint is then Rz(q) with one sin/cos pair, a prismatic joint a slide of q along z
with no trig at all, whatever the axis in the file. Vectors are tuples of tape expressions;
these methods only combine them (the caller names the results on the tape).
"""
from __future__ import annotations

import sympy as sp

from ...expression_graph import Tape


class RevoluteZ:
    """q turns the child frame about z: x_parent = Rz(q) x_child."""
    kind = "revolute"

    def __init__(self, tape: Tape, q):
        self.q = q
        self.c, self.s = tape.define(sp.cos(q)), tape.define(sp.sin(q))
        self._double = None
        self._tape = tape

    def to_parent(self, v):
        c, s = self.c, self.s
        return (c * v[0] - s * v[1], s * v[0] + c * v[1], v[2])

    def to_child(self, v):
        c, s = self.c, self.s
        return (c * v[0] + s * v[1], c * v[1] - s * v[0], v[2])

    def double_angle(self):
        """(cos 2q, sin 2q), for turning symmetric tensors with 4 products instead of 8."""
        if self._double is None:
            d, c, s = self._tape.define, self.c, self.s
            self._double = (d(c * c - s * s), d(2 * s * c))
        return self._double

    def symmetric_to_parent(self, S):
        """Rz S Rz^T for S = (xx, xy, xz, yy, yz, zz)."""
        xx, xy, xz, yy, yz, zz = S
        c, s = self.c, self.s
        c2, s2 = self.double_angle()
        d = self._tape.define
        half_sum, half_diff = d((xx + yy) / 2), d((xx - yy) / 2)
        u = d(half_diff * c2 - xy * s2)
        return (half_sum + u, half_diff * s2 + xy * c2, c * xz - s * yz,
                half_sum - u, s * xz + c * yz, zz)

    def slide(self):
        """The joint's own displacement of the child origin, in the joint frame."""
        return (0, 0, 0)


class PrismaticZ:
    """q slides the child frame along z: x_parent = x_child + (0, 0, q)."""
    kind = "prismatic"

    def __init__(self, tape: Tape, q):
        self.q = q

    def to_parent(self, v):
        return tuple(v)

    def to_child(self, v):
        return tuple(v)

    def symmetric_to_parent(self, S):
        return tuple(S)

    def slide(self):
        return (0, 0, self.q)


JOINT_MODELS = {"revolute": RevoluteZ, "prismatic": PrismaticZ}
