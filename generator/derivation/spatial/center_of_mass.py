"""The centre of mass of the whole tree and its Jacobian, base frame (Pinocchio's centerOfMass,
jacobianCenterOfMass).

With kinematics.frames()' (R_i, o_i) and the physical parameters (mass m_i, first moment h_i =
m_i c_i in body i's derivation frame: not the regrouped ones, which drop what reaches a fixed
base), the moment of body i about the base origin is m_i o_i + R_i h_i, and

  com = sum_i (m_i o_i + R_i h_i) / M,   M = sum_i m_i.

Jacobian: the velocity of body i's centre c_i due to column k of joint j (j supporting i) is
s_v + s_w x (c_i - o_j), (s_v, s_w) the joint model's jacobian_column at o_j (lever 0); summed
over the subtree of j (mass M_j, moment S_j = sum m_i c_i) it is M_j s_v + s_w x (S_j - M_j o_j),
so each column costs O(1) once the subtree sums are accumulated leaves to base:
Jcom = [M_j s_v + s_w x (S_j - M_j o_j)] / M, column by column, 3 x nv.
"""
from __future__ import annotations

from .frames import SpatialChain
from .kinematics import frames
from .vectors import ZERO, add, cross, scale


def center_of_mass(chain: SpatialChain):
    """{"com": 3, "Jcom": 3 x nv row-major}."""
    d = chain.tape.define
    named = lambda v: tuple(d(x) for x in v)
    params, bodies = chain.physical_params, frames(chain)[0]
    mass = [None] * chain.n
    moment = [None] * chain.n                # sum of m c over body i's subtree, base frame
    for i in reversed(range(chain.n)):
        R, o = bodies[i]
        h = params.first_moment[i]
        own = add(scale(params.mass[i], o), tuple(sum((R[r][k] * h[k] for k in range(3)), 0) for r in range(3)))
        mass[i] = d(sum((mass[c] for c in chain.children(i)), params.mass[i]))
        moment[i] = named(add(own, *(moment[c] for c in chain.children(i))))
    roots = chain.children(-1)
    inverse_mass = d(1 / sum((mass[r] for r in roots), 0))
    com = named(scale(inverse_mass, add(*(moment[r] for r in roots))))
    columns = []
    for j, ((R, o), joint) in enumerate(zip(bodies, chain.joints)):
        offset = named(add(moment[j], scale(-mass[j], o)))
        for linear, angular in joint.jacobian_column(R, lambda: ZERO):
            columns.append(named(scale(inverse_mass, add(scale(mass[j], linear), cross(angular, offset)))))
    return {"com": list(com), "Jcom": [column[row] for row in range(3) for column in columns]}
