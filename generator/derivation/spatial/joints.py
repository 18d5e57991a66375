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
    """q turns the child frame about z: x_parent = Rz(q + offset) x_child (the offset is a
    constant turn the frame choice moved into the joint, see frames.py)."""
    kind = "revolute"

    def __init__(self, tape: Tape, q, offset=0):
        self.q = q
        angle = q + offset
        self.c, self.s = tape.define(sp.cos(angle)), tape.define(sp.sin(angle))
        self._tape = tape

    def to_parent(self, v):
        c, s = self.c, self.s
        return (c * v[0] - s * v[1], s * v[0] + c * v[1], v[2])

    def to_child(self, v):
        c, s = self.c, self.s
        return (c * v[0] + s * v[1], c * v[1] - s * v[0], v[2])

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
        return (0, 0, 0)


class PrismaticZ:
    """q slides the child frame along z: x_parent = x_child + (0, 0, q)."""
    kind = "prismatic"

    def __init__(self, tape: Tape, q, offset=0):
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
