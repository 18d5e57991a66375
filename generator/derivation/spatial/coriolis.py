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

Quaternion joints. The derivatives along v are along the velocity fields X_j of the joints
(q_tangents: q (+) dv to first order), which do not commute where a joint's v is a body-frame
angular velocity: [X_r, X_c] = sum_m gamma^m_rc X_m within a joint (its model's structure),
0 across joints and for 1-DOF joints. The Christoffel symbols are then the Levi-Civita
connection's in that frame (Koszul's formula gains the brackets), and

  C = (Hdot + P - P^T) / 2 + (H B - B^T H + Gp) / 2,
  B_mc = sum_r gamma^m_rc qd_r,   Gp_rc = sum_m gamma^m_rc p_m   (block diagonal, per joint),

still with Hdot - 2C skew (H B - B^T H and Gp are skew) and C qd = c (the Euler-Poincare term
omega x (I omega) and its like come from Gp). The torsion of the connection is the bracket,
so dc/dqd = 2C - H B: column j of C is half the tangent of c along qd' = e_j plus half of
H (B e_j), the latter one Newton-Euler pass at rest with qdd = B e_j. For a chain of 1-DOF
joints B = Gp = 0 and neither term is derived. (Pinocchio's computeCoriolisMatrix is this C
on a floating base of 1-DOF joints; below a ball joint it takes another of the matrices
with these two properties, not this one.)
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


def brackets(chain: SpatialChain, x):
    """[(its velocity coordinates, gamma, B)] per joint whose fields do not commute (joints.py
    structure): B[m][c] = sum_r gamma[m][r][c] x_r, x a velocity-sized vector (module doc)."""
    out = []
    for i, joint in enumerate(chain.joints):
        gamma = joint.structure()
        if all(g == 0 for plane in gamma for row in plane for g in row):
            continue
        rows = range(chain.idx_v[i], chain.idx_v[i] + joint.nv)
        rates = chain.rates(i, x)
        B = [[sum((g * r for g, r in zip((gamma[m][r][c] for r in range(joint.nv)), rates) if g != 0), 0)
              for c in range(joint.nv)] for m in range(joint.nv)]
        out.append((rows, gamma, B))
    return out


def coriolis_matrix(chain: SpatialChain, H, qd):
    d, n = chain.tape.define, chain.nv
    forward = ForwardMode(chain.tape)
    flat = [H[i][j] for i in range(n) for j in range(n)]
    Hdot = forward.tangents(flat, q_tangents(chain, qd), key="dt")
    p = momentum(chain, qd)
    unit = lambda j: [1 if k == j else 0 for k in range(n)]
    P = [forward.tangents(p, q_tangents(chain, unit(j)), key=("dq", j)) for j in range(n)]    # P[j][i] = dp_i/dq_j
    # (H B - B^T H + Gp)_ij of the joints whose fields do not commute (module doc)
    extra = [[0] * n for _ in range(n)]
    for rows, gamma, B in brackets(chain, qd):
        for a, j in enumerate(rows):
            column = [d(B[m][a]) for m in range(len(rows))]          # B e_j
            for i in range(n):
                HB = sum((H[i][k] * x for k, x in zip(rows, column) if x != 0 and H[i][k] != 0), 0)
                extra[i][j] += HB                                  # (H B)_ij
                extra[j][i] -= HB                                  # (B^T H)_ji
            for c, k in enumerate(rows):                           # Gp_jk
                extra[j][k] += sum((gamma[m][a][c] * p[i] for m, i in enumerate(rows) if gamma[m][a][c] != 0), 0)
    return [[d((Hdot[i * n + j] + P[j][i] - P[i][j] + extra[i][j]) / 2) for j in range(n)] for i in range(n)]


def coriolis_columns(chain: SpatialChain, qd):
    n = chain.nv
    u = array_symbols("u", n)
    c = newton_euler(chain, qd, [0] * n, gravity=False)
    tangent = ForwardMode(chain.tape).tangents(c, {qd[k]: u[k] for k in range(n)}, key="u")
    twisted = brackets(chain, qd)
    if twisted:          # + H (B u): B u as the accelerations of a pass at rest (module doc)
        w = [0] * n
        for rows, _, B in twisted:
            for m, i in enumerate(rows):
                w[i] = sum((b * u[k] for b, k in zip(B[m], rows) if b != 0), 0)
        tangent = [t + h for t, h in zip(tangent, newton_euler(chain, [0] * n, w, gravity=False))]
    return ColumnLoop("C", u, tuple(chain.tape.define(t / 2) for t in tangent))
