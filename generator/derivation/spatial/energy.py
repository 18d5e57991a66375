"""Gravity torques, potential and kinetic energy of a spatial chain, O(n).

Gravity as in Newton-Euler at rest: the base acceleration -g seen in frame i is
a_i = J^T E^T a_lambda(i) (a = -g at the base), and the first moment of body i's subtree
about o_i sums over its children c (lambda(c) = i): hs_i = h_i + sum_c (R_c hs_c + Ms_c p_c);
then G_i = S_i^T (hs_i x a_i, Ms_i a_i) (the moment's z for a revolute joint, the force's z
for a prismatic one; nv_i entries for a joint of several). V = -g . sum m_k c_k = sum over the bodies r on the base
(lambda(r) = -1) of -Ms_r g . p_r + a_r . hs_r. The velocities go base to leaves as the
accelerations of newton_euler.py.
"""
from __future__ import annotations

from .frames import SpatialChain, add, cross, dot, scale, symmetric_times


def gravity_frames(chain: SpatialChain):
    """a_i = -g in frame i."""
    base, out = tuple(-g for g in chain.params.gravity), []
    for i in range(chain.n):
        out.append(chain.to_child(i, out[chain.parents[i]] if chain.parents[i] >= 0 else base))
    return out


def subtree_moments(chain: SpatialChain, params=None):
    """[(Ms_i, hs_i)]: mass and first moment about o_i (frame i) of body i's subtree."""
    d, p, n = chain.tape.define, params or chain.params, chain.n
    out = [None] * n
    for i in reversed(range(n)):
        M, h = p.mass[i], p.first_moment[i]
        for c in chain.children(i):
            Mn, hn = out[c]
            h = chain.define(add(h, chain.to_parent(c, hn), scale(Mn, chain.offset(c))))
            M = d(M + Mn)
        out[i] = (M, h)
    return out


def gravity(chain: SpatialChain):
    d = chain.tape.define
    a, moments = gravity_frames(chain), subtree_moments(chain)
    G = []
    for i, joint in enumerate(chain.joints):
        M, h = moments[i]
        G += [d(x) for x in joint.project((cross(h, a[i]), scale(M, a[i])))]
    return G


def potential_energy(chain: SpatialChain):
    moments, g = subtree_moments(chain, chain.physical_params), chain.params.gravity
    roots = [(r, chain.offset(r)) for r in chain.children(-1)]
    a = gravity_frames(chain)
    return chain.tape.define(sum((-moments[r][0] * dot(g, p) + dot(a[r], moments[r][1]) for r, p in roots), 0))


def link_velocities(chain: SpatialChain, qd):
    """Per link (w, v): angular velocity and origin velocity in its own frame."""
    base = ((0, 0, 0), (0, 0, 0))
    out = []
    for i, joint in enumerate(chain.joints):
        w_p, v_p = out[chain.parents[i]] if chain.parents[i] >= 0 else base
        v = chain.to_child(i, chain.define(add(v_p, cross(w_p, chain.offset(i)))))
        w, v = joint.moved((chain.to_child(i, w_p), v), chain.rates(i, qd))
        out.append((w, v))
    return out


def kinetic_energy(chain: SpatialChain, qd):
    """sum 1/2 (m |v|^2 + 2 v . (w x h) + w . I w) + 1/2 sum armature qd^2."""
    d, p = chain.tape.define, chain.params
    terms = []
    for i, (w, v) in enumerate(link_velocities(chain, qd)):
        m, h, I = p.mass[i], p.first_moment[i], p.inertia[i]
        terms.append(d(m * dot(v, v) + 2 * dot(v, cross(w, h)) + dot(w, symmetric_times(I, w))
                       + p.armature[i] * sum(x ** 2 for x in chain.rates(i, qd))))
    return d(sum(terms, 0) / 2)
