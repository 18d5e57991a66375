"""Forward kinematics (joint positions, tip) and the tip Jacobian."""
from __future__ import annotations

from .arm import PlanarArm


def joint_positions(arm: PlanarArm):
    """o_0 = 0, o_1, ..., o_n (o_n is the tip)."""
    d, o = arm.tape.define, [(0, 0)]
    for rx, ry in arm.r:
        o.append((d(o[-1][0] + rx), d(o[-1][1] + ry)))
    return o


def tip_jacobian(arm: PlanarArm):
    """3 x n rows (x, y, phi): column i is (z x (tip - o_i), 1)."""
    d, n = arm.tape.define, arm.n
    tail, cols = (0, 0), [None] * n          # tail = tip - o_i, summed from the tip
    for i in reversed(range(n)):
        tail = (d(tail[0] + arm.r[i][0]), d(tail[1] + arm.r[i][1]))
        cols[i] = (d(-tail[1]), tail[0], 1)
    return [[cols[i][row] for i in range(n)] for row in range(3)]
