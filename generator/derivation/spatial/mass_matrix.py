"""The mass matrix by the composite-rigid-body algorithm in link frames, O(n^2).

Composite body i (bodies i..n-1) has mass M_i, first moment hc_i and inertia Ic_i about
frame i's origin; moving a composite from frame i+1 into frame i (x_i = R x_(i+1) + t):

  hc' = R hc + M t,   Ic' = R Ic R^T + M (|t|^2 1 - t t^T) + 2 (t . R hc) 1 - t (R hc)^T - (R hc) t^T

Column i: the force F = Ic_i S_i (the joint model's subspace_force; revolute about z: moment
I z, force z x hc; prismatic: moment hc x z, force M z) gives H_ii = S_i . F, then travels to
each ancestor j as a force (f' = R f, n' = R n + t x f') with H_ji = S_j . F there.
"""
from __future__ import annotations

from .frames import SpatialChain, add, cross, dot, scale


def composite_bodies(chain: SpatialChain):
    """[(M_i, hc_i, Ic_i)] in frame i, tip to base."""
    d, p, n = chain.tape.define, chain.params, chain.n
    out = [None] * n
    M_next = None
    for i in reversed(range(n)):
        M, h, I = p.mass[i], p.first_moment[i], p.inertia[i]
        if M_next is not None:
            t = chain.offset(i + 1)
            hr = chain.to_parent(i + 1, hc_next)
            Ir = chain.symmetric_to_parent(i + 1, Ic_next)
            # written out per entry (not through a named t . hr) so that the terms that cancel
            # for a sparse t, as 2 t_x hr_x - 2 t_x hr_x on the diagonal, do so here
            th = dot(t, hr)
            tt = t[0] ** 2 + t[1] ** 2 + t[2] ** 2
            shift = []
            for r, c in ((0, 0), (0, 1), (0, 2), (1, 1), (1, 2), (2, 2)):
                diagonal = r == c
                shift.append(M_next * ((tt if diagonal else 0) - t[r] * t[c])
                             + (2 * th if diagonal else 0) - t[r] * hr[c] - hr[r] * t[c])
            I = tuple(d(I[k] + Ir[k] + shift[k]) for k in range(6))
            h = chain.define(add(h, hr, scale(M_next, t)))
            M = d(M + M_next)
        out[i] = (M, h, I)
        M_next, hc_next, Ic_next = M, h, I
    return out


def mass_matrix(chain: SpatialChain):
    """n x n nested list (symmetric), reflected rotor inertias on the diagonal."""
    d, n = chain.tape.define, chain.n
    composite = composite_bodies(chain)
    H = [[None] * n for _ in range(n)]
    for i in range(n):
        moment, force = chain.joints[i].subspace_force(*composite[i])
        H[i][i] = d(chain.joints[i].project((moment, force)) + chain.params.armature[i])
        for j in reversed(range(i)):
            force = chain.to_parent(j + 1, force)
            moment = chain.define(add(chain.to_parent(j + 1, moment), cross(chain.offset(j + 1), force)))
            H[i][j] = H[j][i] = chain.joints[j].project((moment, force))
    return H
