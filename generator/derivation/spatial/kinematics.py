"""Forward kinematics (joint frame origins, the tip frame) and the tip Jacobian, base frame.

Every body's pose from its parent's, base to leaves (l = lambda(i), the base R = 1, o = 0):
R_i = R_l E_i J_i(q_i), o_i = o_l + R_l p_i (+ the prismatic slide), R_i the derivation's
frame (the file's body frame turned by SpatialChain.turn[i]). The tip is on the last body:
(R_(n-1) E_tip, o_(n-1) + R_(n-1) p_tip). Jacobian column i at the tip, base axes
(Pinocchio's LOCAL_WORLD_ALIGNED): S_i in base axes, (R_i S_v + R_i S_w x (p_tip - o_i),
R_i S_w): with z_i = R_i e_z, (z_i x (p_tip - o_i), z_i) for a revolute joint, (z_i, 0) for a
prismatic one; 0 for a joint that does not support the last body (another branch). A joint of
nv_i degrees of freedom gives nv_i columns, one per column of its S.
"""
from __future__ import annotations

import sympy as sp

from ..tree import ancestors
from .frames import SpatialChain, transposed_matvec


def frames(chain: SpatialChain):
    """[(R_i rows, o_i)] for every body frame, then the tip's."""
    d = chain.tape.define
    base = (((1, 0, 0), (0, 1, 0), (0, 0, 1)), (0, 0, 0))
    out = []
    for i, joint in enumerate(chain.joints):
        R, o = out[chain.parents[i]] if chain.parents[i] >= 0 else base
        t = chain.offset(i)
        o = tuple(d(o[r] + sum((R[r][k] * t[k] for k in range(3)), 0)) for r in range(3))
        E = chain.E[i]
        RE = [transposed_matvec(E, R[r]) for r in range(3)]      # rows of R E
        # rows of R E J: each row v^T J = (J^T v)^T
        R = tuple(tuple(d(x) for x in joint.to_child(row)) for row in RE)
        out.append((R, o))
    R, o = out[-1]
    E, t = chain.tip_E, chain.tip_p
    tip_o = tuple(d(o[r] + sum((R[r][k] * t[k] for k in range(3)), 0)) for r in range(3))
    tip_R = tuple(tuple(d(x) for x in transposed_matvec(E, R[r])) for r in range(3))
    return out, (tip_R, tip_o)


def forward_kinematics(chain: SpatialChain):
    bodies, (tip_R, tip_o) = frames(chain)
    return {"joints": [c for _, o in bodies for c in o],
            "tip_pose": [v for r in range(3) for v in (*tip_R[r], tip_o[r])]}


def tip_jacobian(chain: SpatialChain):
    """6 x nv, row-major, linear rows first."""
    d, n = chain.tape.define, chain.n
    bodies, (_, tip) = frames(chain)
    support = {n - 1, *ancestors(chain.parents, n - 1)}
    columns = []
    for i, ((R, o), joint) in enumerate(zip(bodies, chain.joints)):
        if i not in support:
            columns += [(sp.S.Zero,) * 6] * joint.nv
            continue
        lever = lambda: tuple(d(tip[k] - o[k]) for k in range(3))      # (named once: the tape's)
        columns += [tuple(d(x) for x in linear) + angular for linear, angular in joint.jacobian_column(R, lever)]
    return [column[row] for row in range(6) for column in columns]
