"""Energies, and gravity as the gradient of the potential: V = -sum m_k g . p_k = -g . h_0,
  G_i = dV/dq_i = gx h_i,y - gy h_i,x."""
from __future__ import annotations

import sympy as sp

from .arm import PlanarArm, cross, dot


def gravity(arm: PlanarArm):
    d, (gx, gy) = arm.tape.define, arm.g
    h = arm.h()
    return [d(gx * h[i][1] - gy * h[i][0]) for i in range(arm.n)]


def kinetic_energy(arm: PlanarArm, qd):
    """sum 1/2 (m |v_o|^2 + 2 w (MX e x v_o - MY e . v_o) + J w^2) + 1/2 N^2 I_m qd^2 (v_o
    the joint's velocity, J the inertia about it: linear in the parameters; the middle term is
    2 m w v_o . (z x c)), by an O(n) velocity pass."""
    d, p = arm.tape.define, arm.p
    w = arm.angular_velocities(qd)
    vo, terms = (0, 0), []
    for i in range(arm.n):
        terms.append(p.mass[i] * dot(vo, vo) + 2 * arm.mc[i] * w[i] * cross(arm.e[i], vo)
                     - 2 * arm.my[i] * w[i] * dot(arm.e[i], vo)
                     + arm.J[i] * w[i] ** 2 + p.armature[i] * qd[i] ** 2)
        vo = (d(vo[0] - w[i] * arm.r[i][1]), d(vo[1] + w[i] * arm.r[i][0]))
    return d(sp.Add(*[d(t) for t in terms]) / 2)


def potential_energy(arm: PlanarArm):
    """V = -g . sum m_k p_k = -g . h_0 (zero with every CoM at the base height)."""
    (gx, gy), h0 = arm.g, arm.h()[0]
    return arm.tape.define(-(gx * h0[0] + gy * h0[1]))
