"""Forward dynamics of a kinematic tree by the articulated-body algorithm (Featherstone), O(n).

Link frames and parameters as in newton_euler.py; body i hangs on lambda(i) = parents[i]
(-1 the fixed base, lambda(i) < i), a serial chain being lambda(i) = i - 1. Three passes:

1. base to leaves: each body's velocity from its parent's, its velocity-product
   acceleration c_i, its rigid inertia and bias force;
2. leaves to base: its articulated inertia IA_i and bias force pA_i (its own plus what its
   children passed on), U_i = IA_i S_i, D_i = S_i^T U_i plus the rotors' armature on its
   diagonal, u_i = tau_i - S_i^T pA_i; its parent receives Ia = IA_i - U_i D_i^-1 U_i^T and
   pa = pA_i + Ia c_i + U_i D_i^-1 u_i (summed over the parent's children, in any order);
3. base to leaves: qdd_i = D_i^-1 (u_i - U_i^T a), a the parent's acceleration in frame i
   plus c_i (the base's is -g: gravity as an acceleration).

Joint i has nv_i columns in S_i (1 for a revolute or prismatic joint, 3 for a spherical one,
6 for a free one), qd_i, qdd_i, tau_i its nv_i entries of the v-space vectors, so U_i is
6 x nv_i and D_i an nv_i x nv_i block: it is factorised on the tape as L D L^T (unrolled,
no square root, ldlt.py's dense form), whose nv_i pivots are checked as the others, and
D_i^-1 x is the two substitutions with it. For nv_i = 1 that is one division and the
operations below are the single-column algorithm's, unchanged. The velocity-product
acceleration c_i = v_i x S_i qd_i holds for every joint here, as S_i is constant in frame i.

A spatial motion is (w, v) (v at the frame's origin), a force (n, f) (n about the origin), an
articulated inertia the 6 x 6 symmetric [[K, L], [L^T, M]] (K, M symmetric 3 x 3), acting as
n = K w + L v, f = L^T w + M v; a rigid body's is K = I, L = [h x], M = m 1. The joint model
(joints.py) gives S^T and S; with the frames' joint axis on z the motion subspace of a 1-DOF
joint is a unit column (w_z for a revolute joint, v_z for a prismatic one), so U = IA S is one
column of IA and D = S^T U one entry; U U^T / D removes that row and column exactly when the
joint has no rotor (sympy cancels U_z U_k / U_z), so the parent inherits only the rest. Moving
an inertia to the parent (x_p = R x_c + t, T = [t x], blocks first turned by R):

  K' = K - L T + T L^T - T M T,   L' = L + T M,   M' = M.
"""
from __future__ import annotations

import sympy as sp

from ..ldlt import ldlt_factor, solve_factored
from .frames import SpatialChain, cross, symmetric_entry

_PAIRS = ((0, 0), (0, 1), (0, 2), (1, 1), (1, 2), (2, 2))


def _full(S):
    return [[symmetric_entry(S, r, c) for c in range(3)] for r in range(3)]


def _skew(t):
    return ((0, -t[2], t[1]), (t[2], 0, -t[0]), (-t[1], t[0], 0))


def _mat(A, B):
    return [[sp.Add(*(A[r][k] * B[k][c] for k in range(3) if A[r][k] != 0 and B[k][c] != 0))
             for c in range(3)] for r in range(3)]


def _rigid(m, h, I):
    return _full(I), [list(row) for row in _skew(h)], [[m if r == c else 0 for c in range(3)] for r in range(3)]


class _Articulated:
    """IA and pA of one body while the tip-to-base pass folds its children in."""

    def __init__(self, K, L, M, n, f):
        self.K, self.L, self.M, self.n, self.f = K, L, M, list(n), list(f)

    def times(self, w, v):
        """IA (w, v) = (K w + L v, L^T w + M v)."""
        Lt = [[self.L[c][r] for c in range(3)] for r in range(3)]
        return (tuple(sp.Add(*(self.K[r][k] * w[k] + self.L[r][k] * v[k] for k in range(3))) for r in range(3)),
                tuple(sp.Add(*(Lt[r][k] * w[k] + self.M[r][k] * v[k] for k in range(3))) for r in range(3)))


def _turned_symmetric(chain: SpatialChain, i, A):
    """R A R^T for a symmetric 3 x 3 A of frame i, R = E_i J_i."""
    S = tuple(A[r][c] for r, c in _PAIRS)
    return _full(chain.define(chain.symmetric_to_parent(i, S)))


def _turned(chain: SpatialChain, i, A):
    """R A R^T for the 3 x 3 A of frame i, R = E_i J_i: joint turn first, then E."""
    E = chain.E[i]
    EA = _mat(E, chain.joints[i].matrix_to_parent(A))
    Et = [[E[c][r] for c in range(3)] for r in range(3)]
    return [[chain.tape.define(x) for x in row] for row in _mat(EA, Et)]


class _Block:
    """The L D L^T factors of a joint's nv_i x nv_i D (ldlt.py's dense form), and D^-1 x."""

    def __init__(self, tape, D):
        self.factors = ldlt_factor(tape, D)
        self._tape = tape

    def solve(self, b):
        """D^-1 b, named: for nv_i = 1 one product with 1/D (b itself not named first)."""
        if len(b) == 1:
            return (self._tape.define(b[0] * self.factors.Dinv[0]),)
        return tuple(solve_factored(self._tape, self.factors, b))


def articulated_body(chain: SpatialChain, qd, tau):
    """Return (qdd, pivots): qdd = H^-1 (tau - C qd - G) and the nv pivots of the D_i blocks,
    in v order, which must be > 0."""
    d, p, n, joints = chain.tape.define, chain.params, chain.n, chain.joints
    qd, tau = ([chain.rates(i, x) for i in range(n)] for x in (qd, tau))

    parents = chain.parents
    # Pass 1: velocities, velocity-product accelerations, rigid inertias and bias forces.
    v_all, c_all, bodies = [], [], []
    for i in range(n):
        w_p, v_p = v_all[parents[i]] if parents[i] >= 0 else ((0, 0, 0), (0, 0, 0))
        t = chain.offset(i)
        v_at = tuple(v_p[k] - cross(t, w_p)[k] for k in range(3)) if parents[i] >= 0 else v_p
        w = chain.to_child(i, w_p)
        w, v = joints[i].moved((w, chain.to_child(i, chain.define(v_at))), qd[i])
        c = joints[i].bias((w, v), qd[i])
        c = (chain.define(c[0]), chain.define(c[1]))
        m, h, I = p.mass[i], p.first_moment[i], p.inertia[i]
        K, L, M = _rigid(m, h, I)
        body = _Articulated(K, L, M, (0, 0, 0), (0, 0, 0))
        Lm, Pm = (chain.define(x) for x in body.times(w, v))   # momentum
        body.n = [d(x) for x in (cross(w, Lm)[k] + cross(v, Pm)[k] for k in range(3))]
        body.f = [d(x) for x in cross(w, Pm)]
        v_all.append((w, v))
        c_all.append(c)
        bodies.append(body)

    # Pass 2: articulated inertias and bias forces, tips to base, each into its parent's.
    U, blocks, u, pivots = [None] * n, [None] * n, [None] * n, [None] * n
    for i in reversed(range(n)):
        B = bodies[i]
        cols = [list(B.K[r]) + list(B.L[r]) for r in range(3)] + \
               [[B.L[c][r] for c in range(3)] + list(B.M[r]) for r in range(3)]
        Ui = [chain.define(joints[i].project((row[:3], row[3:]))) for row in cols]   # IA S (IA symmetric)
        nv = len(qd[i])
        D = [joints[i].project(tuple(tuple(Ui[r][b] for r in range(k, k + 3)) for k in (0, 3)))
             for b in range(nv)]                                        # S^T U, column b
        block = _Block(chain.tape, [[D[b][a] + (p.armature[i] if a == b else 0) for b in range(nv)]
                                    for a in range(nv)])
        pivots[i], U[i], blocks[i] = block.factors.D, Ui, block
        u[i] = tuple(d(x - y) for x, y in zip(tau[i], joints[i].project((B.n, B.f))))
        if parents[i] < 0:
            continue
        Ud = [block.solve(row) for row in Ui]                           # U D^-1, row by row
        Ia = [[d(cols[r][s] - sp.Add(*(Ui[r][a] * Ud[s][a] for a in range(nv)))) for s in range(6)]
              for r in range(6)]
        K = [row[:3] for row in Ia[:3]]
        L = [row[3:] for row in Ia[:3]]
        M = [row[3:] for row in Ia[3:]]
        cw, cv = c_all[i]
        uD = block.solve(u[i])
        pa = [d(sp.Add(*(Ia[r][s] * (cw + cv)[s] for s in range(6))) + (B.n + B.f)[r]
                + sp.Add(*(Ui[r][a] * uD[a] for a in range(nv)))) for r in range(6)]
        # to the parent: turn the blocks and the force, then shift by t
        t = chain.offset(i)
        T = _skew(t)
        Kr, Lr, Mr = _turned_symmetric(chain, i, K), _turned(chain, i, L), _turned_symmetric(chain, i, M)
        f_p = chain.to_parent(i, pa[3:])
        n_p = [a + b for a, b in zip(chain.to_parent(i, pa[:3]), cross(t, f_p))]
        TM = _mat(T, Mr)
        LT, TLt = _mat(Lr, T), _mat(T, [[Lr[c][r] for c in range(3)] for r in range(3)])
        TMT = _mat(TM, T)
        parent = bodies[parents[i]]
        parent.K = [[d(parent.K[r][c] + Kr[r][c] - LT[r][c] + TLt[r][c] - TMT[r][c]) for c in range(3)] for r in range(3)]
        parent.L = [[d(parent.L[r][c] + Lr[r][c] + TM[r][c]) for c in range(3)] for r in range(3)]
        parent.M = [[d(parent.M[r][c] + Mr[r][c]) for c in range(3)] for r in range(3)]
        parent.n = [d(parent.n[k] + n_p[k]) for k in range(3)]
        parent.f = [d(parent.f[k] + f_p[k]) for k in range(3)]

    # Pass 3: accelerations, base to tips; gravity enters as the base acceleration -g.
    qdd, accelerations = [], []
    for i in range(n):
        aw_p, av_p = accelerations[parents[i]] if parents[i] >= 0 else ((0, 0, 0), tuple(-g for g in p.gravity))
        t = chain.offset(i)
        av_at = tuple(av_p[k] - cross(t, aw_p)[k] for k in range(3)) if parents[i] >= 0 else av_p
        aw = tuple(x + y for x, y in zip(chain.to_child(i, aw_p), c_all[i][0]))
        av = tuple(x + y for x, y in zip(chain.to_child(i, chain.define(av_at)), c_all[i][1]))
        a = chain.define(aw + av)
        qdd_i = blocks[i].solve([u[i][b] - sp.Add(*(U[i][r][b] * a[r] for r in range(6)))
                                 for b in range(len(u[i]))])
        qdd.extend(qdd_i)
        accelerations.append(joints[i].moved((a[:3], a[3:]), qdd_i))
    return qdd, [x for block in pivots for x in block]
