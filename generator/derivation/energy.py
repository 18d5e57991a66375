"""Energies, and gravity as the gradient of the potential: V = -sum m_k g . p_k = -g . h_0,
  G_i = dV/dq_i = gx h_i,y - gy h_i,x."""
from __future__ import annotations

import sympy as sp

from .arm import PlanarArm, dot


def gravity(arm: PlanarArm):
    d, (gx, gy) = arm.tape.define, arm.g
    h = arm.h()
    return [d(gx * h[i][1] - gy * h[i][0]) for i in range(arm.n)]


def kinetic_energy(arm: PlanarArm, qd):
    """sum 1/2 m |v_com|^2 + 1/2 I w^2 + 1/2 N^2 I_m qd^2, by an O(n) velocity pass."""
    d, p = arm.tape.define, arm.p
    w = arm.angular_velocities(qd)
    vo, terms = (0, 0), []
    for i in range(arm.n):
        ex, ey = arm.e[i]
        wc = d(w[i] * p.com[i])
        vc = (d(vo[0] - wc * ey), d(vo[1] + wc * ex))
        terms.append(p.mass[i] * dot(vc, vc) + p.inertia[i] * w[i] ** 2
                     + p.armature[i] * qd[i] ** 2)
        vo = (d(vo[0] - w[i] * arm.r[i][1]), d(vo[1] + w[i] * arm.r[i][0]))
    return d(sp.Add(*[d(t) for t in terms]) / 2)


def potential_energy(arm: PlanarArm):
    """V = -g . sum m_k p_k = -g . h_0 (zero with every CoM at the base height)."""
    (gx, gy), h0 = arm.g, arm.h()[0]
    return arm.tape.define(-(gx * h0[0] + gy * h0[1]))
