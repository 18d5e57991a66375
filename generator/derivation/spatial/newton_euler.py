"""Joint torques by the recursive Newton-Euler equations in link frames, O(n).

Khalil and Kleinfinger's form: with first moments h = m c and inertias I about each frame's
origin, no centre-of-mass transform appears. On a kinematic tree (frames.py: l = lambda(i)
the parent of body i, the base's w = wd = 0 and a = -g, gravity entering as the base
acceleration), the forward pass goes base to leaves, each frame from its parent's:

  w_i  = J^T E^T w_l + S_w qd_i,   wd_i = J^T E^T wd_l + (J^T E^T w_l) x S_w qd_i + S_w qdd_i
  a_i  = J^T E^T (a_l + U_l p_i) + 2 (J^T E^T w_l) x S_v qd_i + S_v qdd_i
  U_i  = [wd_i x] + [w_i x]^2
  F_i  = m_i a_i + U_i h_i,   N_i = I_i wd_i + w_i x (I_i w_i) + h_i x a_i

and the backward pass leaves to base, summing over the children c of i (lambda(c) = i):
f_i = F_i + sum_c E_c J_c f_c, n_i = N_i + sum_c (E_c J_c n_c + p_c x (E_c J_c f_c)),
tau_i = S_i^T (n_i, f_i) (z . n_i revolute, z . f_i prismatic), plus the rotor's armature
qdd_i; S_i = (S_w, S_v) is joint i's motion subspace (its joint model, joints.py), qd_i, qdd_i
and tau_i its nv_i entries (one for a 1-DOF joint; SpatialChain.rates). A serial chain is
lambda(i) = i - 1, its one child i + 1. A floating base is joint 0 free on the world: its
a = R^T (-g) + a_lin + omega x v_lin, gravity entering through the free joint's turn.
"""
from __future__ import annotations

from .frames import SpatialChain, add, cross, scale, symmetric_times


def _U(d, w, wd):
    """[wd x] + [w x]^2 as a row-major 3 x 3 (zero for a body at rest)."""
    wx, wy, wz = w
    xy, xz, yz = d(wx * wy), d(wx * wz), d(wy * wz)
    xx, yy, zz = d(wx * wx), d(wy * wy), d(wz * wz)
    return ((d(-(yy + zz)), d(xy - wd[2]), d(xz + wd[1])),
            (d(xy + wd[2]), d(-(xx + zz)), d(yz - wd[0])),
            (d(xz - wd[1]), d(yz + wd[0]), d(-(xx + yy))))


def _times(U, v):
    return tuple(sum((U[r][k] * v[k] for k in range(3)), 0) for r in range(3))


def link_accelerations(chain: SpatialChain, qd, qdd, gravity=True):
    """Per link (w, wd, a, U): angular velocity and acceleration, origin acceleration."""
    d, p = chain.tape.define, chain.params
    zero = (0, 0, 0)
    base = (zero, zero, tuple(-g for g in p.gravity) if gravity else zero, None)
    out = []
    for i, joint in enumerate(chain.joints):
        w_p, wd_p, a_p, U_p = out[chain.parents[i]] if chain.parents[i] >= 0 else base
        t = chain.offset(i)
        a_at = a_p if U_p is None else add(a_p, _times(U_p, t))
        a = chain.to_child(i, chain.define(a_at))
        w, wd, a = joint.accelerated(chain.to_child(i, w_p), chain.to_child(i, wd_p), a,
                                     chain.rates(i, qd), chain.rates(i, qdd))
        U = _U(d, w, wd)
        out.append((w, wd, a, U))
    return out


def composite_forces(chain: SpatialChain, qd, qdd, gravity=True, params=None):
    """Per link (n_i, f_i): the wrench body i's subtree needs, about o_i in frame i (backward
    pass; of params, else the chain's)."""
    p, n = params or chain.params, chain.n
    motion = link_accelerations(chain, qd, qdd, gravity)
    out = [None] * n
    for i in reversed(range(n)):
        w, wd, a, U = motion[i]
        m, h, I = p.mass[i], p.first_moment[i], p.inertia[i]
        f = add(scale(m, a), _times(U, h))
        nn = add(symmetric_times(I, wd), cross(w, chain.define(symmetric_times(I, w))), cross(h, a))
        for c in chain.children(i):
            n_c, f_c = out[c]
            fc = chain.to_parent(c, f_c)
            f = add(f, fc)
            nn = add(nn, chain.to_parent(c, n_c), cross(chain.offset(c), fc))
        f, nn = chain.define(f), chain.define(nn)
        out[i] = (nn, f)
    return out


def newton_euler(chain: SpatialChain, qd, qdd, gravity=True):
    """tau = H qdd + C qd (+ G with gravity), rotor armature included, O(n): nv entries."""
    d, p = chain.tape.define, chain.params
    tau = []
    for i, (nn, f) in enumerate(composite_forces(chain, qd, qdd, gravity)):
        tau += [d(t + p.armature[i] * a) for t, a in zip(chain.joints[i].project((nn, f)), chain.rates(i, qdd))]
    return tau
