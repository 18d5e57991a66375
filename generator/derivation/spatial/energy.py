"""Gravity torques, potential and kinetic energy of a spatial chain, O(n).

Gravity as in Newton-Euler at rest: the base acceleration -g seen in frame i is
a_i = J^T E^T a_(i-1), and the subtree's first moment about o_i is
hs_i = h_i + R hs_(i+1) + Ms_(i+1) p_(i+1); then G_i = S_i . (hs_i x a_i, Ms_i a_i) (the
moment's z for a revolute joint, the force's z for a prismatic one).
V = -g . sum m_k c_k = -Ms_0 g . p_0 + a_0 . hs_0.
"""
from __future__ import annotations

from .frames import SpatialChain, add, cross, dot, scale, symmetric_times


def gravity_frames(chain: SpatialChain):
    """a_i = -g in frame i."""
    a, out = tuple(-g for g in chain.params.gravity), []
    for i in range(chain.n):
        a = chain.to_child(i, a)
        out.append(a)
    return out


def subtree_moments(chain: SpatialChain, params=None):
    """[(Ms_i, hs_i)]: mass and first moment about o_i (frame i) of bodies i..n-1."""
    d, p, n = chain.tape.define, params or chain.params, chain.n
    out = [None] * n
    for i in reversed(range(n)):
        M, h = p.mass[i], p.first_moment[i]
        if i + 1 < n:
            Mn, hn = out[i + 1]
            h = chain.define(add(h, chain.to_parent(i + 1, hn), scale(Mn, chain.offset(i + 1))))
            M = d(M + Mn)
        out[i] = (M, h)
    return out


def gravity(chain: SpatialChain):
    d = chain.tape.define
    a, moments = gravity_frames(chain), subtree_moments(chain)
    G = []
    for i, joint in enumerate(chain.joints):
        M, h = moments[i]
        G.append(d(joint.project((cross(h, a[i]), scale(M, a[i])))))
    return G


def potential_energy(chain: SpatialChain):
    M, h = subtree_moments(chain, chain.physical_params)[0]
    g, p0 = chain.params.gravity, chain.offset(0)
    return chain.tape.define(-M * dot(g, p0) + dot(gravity_frames(chain)[0], h))


def link_velocities(chain: SpatialChain, qd):
    """Per link (w, v): angular velocity and origin velocity in its own frame."""
    w_p = v_p = (0, 0, 0)
    out = []
    for i, joint in enumerate(chain.joints):
        v = chain.to_child(i, chain.define(add(v_p, cross(w_p, chain.offset(i)))))
        w, v = joint.moved((chain.to_child(i, w_p), v), qd[i])
        out.append((w, v))
        w_p, v_p = w, v
    return out


def kinetic_energy(chain: SpatialChain, qd):
    """sum 1/2 (m |v|^2 + 2 v . (w x h) + w . I w) + 1/2 sum armature qd^2."""
    d, p = chain.tape.define, chain.params
    terms = []
    for i, (w, v) in enumerate(link_velocities(chain, qd)):
        m, h, I = p.mass[i], p.first_moment[i], p.inertia[i]
        terms.append(d(m * dot(v, v) + 2 * dot(v, cross(w, h)) + dot(w, symmetric_times(I, w))
                       + p.armature[i] * qd[i] ** 2))
    return d(sum(terms, 0) / 2)
