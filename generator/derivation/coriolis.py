"""The Christoffel-symbol Coriolis matrix C(q, qd), O(n^2).

For planar links the angular Jacobian is constant, so C = sum_k m_k J_k^T Jdot_k over the
CoM Jacobians, i.e. C_ij = sum_{k>=max(i,j)} m_k (p_k - o_i) . (v_k - v_{o_j}), which obeys,
with A_i = Hdot_ii / 2 and hdot_i = sum_{k>=i} m_k (v_k - v_{o_i}):
  C_ii = A_i = A_{i+1} + w_i (r_i x h_{i+1}) + r_i . hdot_{i+1}
  C_ij = C_{i+1,j} + r_i . hdot_j                     (i < j)
  C_ij = C_{i,j+1} + w_j (r_j x h_i)                  (i > j)
so Hdot - 2C = C^T - C is skew-symmetric by construction.
"""
from __future__ import annotations

from .arm import PlanarArm, cross, dot


def coriolis_vectors(arm: PlanarArm, qd):
    """(w, hdot, A): link angular velocities, hdot_i = d/dt h_i and the diagonal
    A_i = C_ii = Hdot_ii / 2, from which every C_ij follows in O(1)."""
    d, n = arm.tape.define, arm.n
    h, Ke = arm.h(), arm.Ke
    w = arm.angular_velocities(qd)
    hdot = [None] * (n + 1)
    hdot[n] = (0, 0)
    for i in reversed(range(n)):
        hdot[i] = (d(hdot[i + 1][0] - w[i] * Ke[i][1]), d(hdot[i + 1][1] + w[i] * Ke[i][0]))
    A, A_next = [None] * n, 0
    for i in reversed(range(n)):
        A[i] = A_next = d(A_next + w[i] * cross(arm.r[i], h[i + 1]) + dot(arm.r[i], hdot[i + 1]))
    return w, hdot, A


def coriolis_matrix(arm: PlanarArm, qd):
    """Christoffel-symbol C(q, qd), n x n nested list, O(n^2) operations."""
    d, n, h = arm.tape.define, arm.n, arm.h()
    w, hdot, A = coriolis_vectors(arm, qd)
    C = [[None] * n for _ in range(n)]
    for i in range(n):
        C[i][i] = A[i]
    for j in range(n):
        for i in reversed(range(j)):
            C[i][j] = d(C[i + 1][j] + dot(arm.r[i], hdot[j]))
    for i in range(n):
        for j in reversed(range(i)):
            C[i][j] = d(C[i][j + 1] + w[j] * cross(arm.r[j], h[i]))
    return C
