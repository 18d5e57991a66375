"""The mass matrix by the composite-rigid-body algorithm in link frames, O(n^2).

Composite body i (body i's subtree: i and its descendants) has mass M_i, first moment hc_i
and inertia Ic_i about frame i's origin: body i's own plus, over the children c of i
(lambda(c) = i), each child's composite moved from frame c into frame i (x_i = R x_c + t):

  hc' = R hc + M t,   Ic' = R Ic R^T + M (|t|^2 1 - t t^T) + 2 (t . R hc) 1 - t (R hc)^T - (R hc) t^T

Column i: the force F = Ic_i S_i (the joint model's subspace_force; revolute about z: moment
I z, force z x hc; prismatic: moment hc x z, force M z) gives H_ii = S_i . F, then travels to
each ancestor j, lambda(i), lambda(lambda(i)), ..., as a force (f' = R f, n' = R n + t x f')
with H_ji = S_j . F there. H_ij of two bodies neither of which supports the other (on
different branches) is an exact 0, never computed (branch-induced sparsity). A joint of nv_i
degrees of freedom has nv_i columns of S, so nv_i such forces (its block of columns of H,
rows and columns idx_v[i] ..., SpatialChain.rates).
"""
from __future__ import annotations

import sympy as sp

from .frames import SpatialChain, add, cross, dot, scale


def composite_bodies(chain: SpatialChain, params=None):
    """[(M_i, hc_i, Ic_i)] in frame i, leaves to base (of params, else the chain's)."""
    d, p, n = chain.tape.define, params or chain.params, chain.n
    out = [None] * n
    for i in reversed(range(n)):
        M, h, I = p.mass[i], p.first_moment[i], p.inertia[i]
        for child in chain.children(i):
            M_next, hc_next, Ic_next = out[child]
            t = chain.offset(child)
            hr = chain.to_parent(child, hc_next)
            Ir = chain.symmetric_to_parent(child, Ic_next)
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
    return out


def mass_matrix(chain: SpatialChain):
    """nv x nv nested list (symmetric), reflected rotor inertias on the diagonal; exact zeros
    where neither body supports the other."""
    d, nv, at = chain.tape.define, chain.nv, chain.idx_v
    composite = composite_bodies(chain)
    H = [[sp.S.Zero] * nv for _ in range(nv)]
    for i in range(chain.n):
        joint = chain.joints[i]
        for a, (moment, force) in enumerate(joint.subspace_force(*composite[i])):
            col = at[i] + a
            for b, x in enumerate(joint.project((moment, force))[a:], a):    # the block's upper half
                H[at[i] + b][col] = H[col][at[i] + b] = d(x + chain.params.armature[i]) if b == a else x
            k, j = i, chain.parents[i]          # the force is in frame k, j = lambda(k) is next
            while j >= 0:
                force = chain.to_parent(k, force)
                moment = chain.define(add(chain.to_parent(k, moment), cross(chain.offset(k), force)))
                for b, x in enumerate(chain.joints[j].project((moment, force))):
                    H[col][at[j] + b] = H[at[j] + b][col] = x
                k, j = j, chain.parents[j]
    return H
