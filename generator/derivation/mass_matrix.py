"""The mass matrix H(q) from the composite-rigid-body recurrence, O(n^2).

  H_ii = Iz_i + N_i^2 I_m,i          (the rotor turns with q_i alone)
  H_ij = H_{i+1,j} + r_i . h_j       (i < j; H_{j,j} replaced by Iz_j in the first step)
"""
from __future__ import annotations

from .arm import PlanarArm, dot


def mass_matrix_diagonal(arm: PlanarArm):
    """H_ii = Iz_i + the joint's reflected rotor inertia (the rotor turns with q_i alone)."""
    return [arm.tape.define(Iz + a) for Iz, a in zip(arm.composite_inertias(), arm.p.armature)]


def mass_matrix(arm: PlanarArm):
    """n x n nested list of symbols (symmetric): H_ij = H_{i+1,j} + r_i . h_j, i < j."""
    d, n, h, Iz = arm.tape.define, arm.n, arm.h(), arm.composite_inertias()
    H = [[None] * n for _ in range(n)]
    for j, Hjj in enumerate(mass_matrix_diagonal(arm)):
        H[j][j], below = Hjj, Iz[j]
        for i in reversed(range(j)):
            step = arm.r_dot_h_next(i) if i + 1 == j else dot(arm.r[i], h[j])
            H[i][j] = H[j][i] = below = d(below + step)
    return H
