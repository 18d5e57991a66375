"""The Christoffel-symbol Coriolis matrix of a spatial chain, O(n^2).

Unrolled (coriolis_matrix), and as a column loop for long chains (coriolis_columns):
c(q, qd) = C qd is quadratic in qd with Christoffel symbols symmetric in their last two
indices, so dc/dqd = 2 C and column j of C is half the tangent of the Newton-Euler c along
qd' = e_j: an O(n) program per column, repeated n times at run time.

With p(q, qd) = H(q) qd the joint-space momentum (an O(n) recursion: p_i = S_i . m_i, m_i
the spatial momentum of body i's subtree, its own plus its children's moved into frame i)
and P = dp/dq at fixed qd, the Christoffel symbols sum to

  C = (Hdot + P - P^T) / 2,   Hdot = sum_k dH/dq_k qd_k,

so Hdot - 2C = P^T - P is skew-symmetric by construction. Hdot is one forward-mode
tangent of the mass-matrix program along q' = qd, P is n tangents of the momentum program
(derivation/forward_mode.py): O(n^2) operations in all. On a tree, C_ij of two bodies on
different branches is an exact 0 for free: neither H_ij nor p_i depends on q_j there.
"""
from __future__ import annotations

from ..arrays import array_symbols
from ..forward_mode import ForwardMode
from ..ir import ColumnLoop
from .energy import link_velocities
from .frames import SpatialChain, add, cross, scale, symmetric_times
from .newton_euler import newton_euler


def momentum(chain: SpatialChain, qd):
    """p = H(q) qd: each joint's share of the momentum of the bodies it moves (its subtree)."""
    d, p, n = chain.tape.define, chain.params, chain.n
    velocities = link_velocities(chain, qd)
    out, subtree = [None] * n, [None] * n
    for i in reversed(range(n)):
        w, v = velocities[i]
        m, h, I = p.mass[i], p.first_moment[i], p.inertia[i]
        L = add(symmetric_times(I, w), cross(h, v))        # angular momentum about o_i
        P = add(scale(m, v), cross(w, h))                   # linear momentum
        for c in chain.children(i):
            L_c, P_c = subtree[c]
            Pc = chain.to_parent(c, P_c)
            L = add(L, chain.to_parent(c, L_c), cross(chain.offset(c), Pc))
            P = add(P, Pc)
        L, P = chain.define(L), chain.define(P)
        out[i] = [d(x + p.armature[i] * v) for x, v in zip(chain.joints[i].project((L, P)), chain.rates(i, qd))]
        subtree[i] = (L, P)
    return [x for joint in out for x in joint]


def q_tangents(chain: SpatialChain, dv) -> dict:
    """{q symbol: its tangent} along the v-space increment dv (nv entries; the joint models'
    q_tangent: dv itself for 1-DOF joints)."""
    return {q: t for i, joint in enumerate(chain.joints)
            for q, t in zip(joint.q, joint.q_tangent(chain.rates(i, dv)))}


def coriolis_matrix(chain: SpatialChain, H, qd):
    d, n = chain.tape.define, chain.nv
    forward = ForwardMode(chain.tape)
    flat = [H[i][j] for i in range(n) for j in range(n)]
    Hdot = forward.tangents(flat, q_tangents(chain, qd), key="dt")
    p = momentum(chain, qd)
    unit = lambda j: [1 if k == j else 0 for k in range(n)]
    P = [forward.tangents(p, q_tangents(chain, unit(j)), key=("dq", j)) for j in range(n)]    # P[j][i] = dp_i/dq_j
    return [[d((Hdot[i * n + j] + P[j][i] - P[i][j]) / 2) for j in range(n)] for i in range(n)]


def coriolis_columns(chain: SpatialChain, qd):
    n = chain.nv
    u = array_symbols("u", n)
    c = newton_euler(chain, qd, [0] * n, gravity=False)
    tangent = ForwardMode(chain.tape).tangents(c, {qd[k]: u[k] for k in range(n)}, key="u")
    return ColumnLoop("C", u, tuple(chain.tape.define(t / 2) for t in tangent))
