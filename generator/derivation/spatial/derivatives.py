"""Analytic first derivatives of the inverse dynamics of a kinematic tree, O(n d).

The derivative recursions of Carpentier and Mansard (RSS 2018, "Analytical derivatives of
rigid body dynamics algorithms"), in link frames and with their composite Coriolis matrix
B^C replaced by two quantities that cost O(1) per link to carry towards the base:

  2 B_i^C x = Ydot_i x + x x* m_i,        (2 B_i^C)^T y = Ydot_i y - y x* m_i,

Ydot_i the rate of the composite inertia Y_i of the subtree rooted at body i (a zero-mass
spatial inertia: (Jdot, P), P the composite linear momentum) and m_i = (L, P) its composite
momentum; each is body i's own term plus its children's, carried into frame i. Body i hangs
on lambda(i) = parents[i] (-1 the fixed base, lambda(i) < i); j supports i when j is on the
path from the base to i (i itself included). With S_j joint j's motion subspace, Psid_j = v_in,j x S_j
and Psidd_j = a_in,j x S_j + v_in,j x Psid_j (v_in, a_in: the parent's spatial velocity and
acceleration, gravity as the base acceleration -g), u_i = Y_i S_i, b_i = Ydot_i S_i - S_i x* m_i
and F_i the composite force of the Newton-Euler backward pass:

  dtau_i/dq_j  = u_i . Psidd_j + b_i . Psid_j        (j supports i, j = i included)
               = S_i . (S_j x* F_j + Y_j Psidd_j + Ydot_j Psid_j + Psid_j x* m_j)   (i supports j)
  dtau_i/dqd_j = b_i . S_j + 2 u_i . Psid_j           (j supports i)
               = S_i . (Ydot_j S_j + S_j x* m_j + 2 Y_j Psid_j)                     (i supports j)

and exact zeros for bodies on different branches (neither supports the other: a joint does
not move the other's subtree and its torque does not carry the other's forces). The per-link
terms are O(n); each entry is a few dot products after the forces u, b (and the two column
forces of the other triangle) have been carried one frame towards the base along the support
path of j, as the composite-rigid-body algorithm carries Y_j S_j for H: O(n d) in all, d the
tree's depth (O(n^2) for a serial chain). Spatial vectors are pairs of 3-tuples, (angular,
linear) for motions and (moment, force) for forces.

Multi-DOF joints (spherical, free): S_j has nv_j columns, constant in the child frame, and
the formulas hold column by column (rows i, r: S_i,r; columns j, c: S_j,c, Psid_j,c =
v_in,j x S_j,c, ...), the matrices being nv x nv. The derivative with respect to q is along
v-space increments, q (+) dv (Pinocchio's integrate, as its computeRNEADerivatives): joint j
moves its child frame by exp(S_j dv_j) in that frame (a revolute joint's q + dq is the same),
so the derivative of its placement is S_j itself and the entries of q (a quaternion's four)
never appear; the increment also turns joint j's other columns (S_j,c x S_j,m), a rigid
motion of everything beyond that cancels in every S . f, as for the joints beyond j. With
respect to qd one term is new: the joint's own velocity v_J = S_j qd_j carries its other
columns (the rate of S_j,m is v_j x S_j,m, v_j = v_in,j + v_J), which adds v_J x S_j,c to the
2 Psid_j,c of both dqd formulas (u_i . (2 Psid_j,c + v_J x S_j,c), Y_j (2 Psid_j,c + v_J x
S_j,c)); for one column v_J x S_j = qd_j S_j x S_j is an exact 0.
"""
from __future__ import annotations

import sympy as sp

from ..forward_mode import ForwardMode
from .frames import SpatialChain, add, cross, dot, scale, symmetric_times
from .mass_matrix import composite_bodies
from .vectors import ZERO, cross_motion, inertia_times, spatial_dot


def motion_to_child(chain: SpatialChain, i, m):
    """A motion (w, v at its origin) of frame lambda(i), in frame i (v moved to o_i)."""
    w, v = m
    return chain.to_child(i, w), chain.to_child(i, chain.define(add(v, cross(w, chain.offset(i)))))


def force_to_parent(chain: SpatialChain, i, f):
    """A force (n about o_i, f) of frame i, in frame lambda(i) (n about its origin)."""
    n, force = f
    force = chain.to_parent(i, force)
    return chain.define(add(chain.to_parent(i, n), cross(chain.offset(i), force))), force


def cross_force(m, f):
    (w, v), (n, force) = m, f
    return add(cross(w, n), cross(v, force)), cross(w, force)


def inertia_rate_times(Yd, m):
    """Ydot m for a zero-mass spatial inertia Ydot = (Jdot, P): (Jdot w + P x v, w x P)."""
    Jd, P = Yd
    w, v = m
    return add(symmetric_times(Jd, w), cross(P, v)), cross(w, P)


def spatial_add(*vectors):
    return add(*(x[0] for x in vectors)), add(*(x[1] for x in vectors))


def spatial_scale(s, x):
    return scale(s, x[0]), scale(s, x[1])


def named(chain, x):
    return chain.define(x[0]), chain.define(x[1])


def _symmetric_outer(a, b):
    """a b^T + b a^T as (xx, xy, xz, yy, yz, zz)."""
    return tuple(a[r] * b[c] + b[r] * a[c] for r, c in ((0, 0), (0, 1), (0, 2), (1, 1), (1, 2), (2, 2)))


def _commutator(w, J):
    """[w x] J - J [w x] for a symmetric J, as (xx, xy, xz, yy, yz, zz)."""
    xx, xy, xz, yy, yz, zz = J
    Jm = ((xx, xy, xz), (xy, yy, yz), (xz, yz, zz))
    wx = ((0, -w[2], w[1]), (w[2], 0, -w[0]), (-w[1], w[0], 0))
    WJ = [[sp.Add(*(wx[r][k] * Jm[k][c] for k in range(3))) for c in range(3)] for r in range(3)]
    # J [w x] = -(([w x] J)^T), so the commutator is WJ + WJ^T
    return tuple(WJ[r][c] + WJ[c][r] for r, c in ((0, 0), (0, 1), (0, 2), (1, 1), (1, 2), (2, 2)))


class Recursions:
    """The O(n) per-link quantities of the derivative formulas (module doc), frame by frame:
    per joint, psid, psidd, u, b, wq and wqd have one entry per column of S (per entry of v)."""

    def __init__(self, chain: SpatialChain, qd, qdd):
        d, p, n, parents = chain.tape.define, chain.params, chain.n, chain.parents
        self.chain, self.n = chain, n
        self.S = [j.S for j in chain.joints]
        qd, qdd = ([chain.rates(i, x) for i in range(n)] for x in (qd, qdd))
        base = (ZERO, tuple(-g for g in p.gravity))
        self.psid, self.psidd, self.carried, self.v, self.a = [], [], [], [], []
        for i in range(n):
            root = parents[i] < 0
            v_in = (ZERO, ZERO) if root else motion_to_child(chain, i, self.v[parents[i]])
            a_in = motion_to_child(chain, i, base if root else self.a[parents[i]])
            psid, psidd = [], []
            for S in self.S[i]:
                psid.append(named(chain, cross_motion(v_in, S)))
                psidd.append(named(chain, spatial_add(cross_motion(a_in, S), cross_motion(v_in, psid[-1]))))
            joint = chain.joints[i]
            v_joint = joint.motion(qd[i])
            # S_J qd_J x S_c: the joint's rates carrying its own columns (exactly 0 for one column)
            self.carried.append(tuple(named(chain, cross_motion(v_joint, S)) for S in self.S[i]))
            v = named(chain, spatial_add(v_in, v_joint))
            a = named(chain, spatial_add(a_in, joint.motion(qdd[i]),
                                         *(spatial_scale(x, m) for x, m in zip(qd[i], psid))))
            self.psid.append(tuple(psid))
            self.psidd.append(tuple(psidd))
            self.v.append(v)
            self.a.append(a)
        # bodies and composites, tips to base: each subtree's own body, then its children's
        self.Y = composite_bodies(chain)
        self.F, self.m, self.Jd = [None] * n, [None] * n, [None] * n
        for i in reversed(range(n)):
            Y = (p.mass[i], p.first_moment[i], p.inertia[i])
            mom = named(chain, inertia_times(Y, self.v[i]))
            f = spatial_add(inertia_times(Y, self.a[i]), cross_force(self.v[i], mom))
            w, nu = self.v[i]
            h = p.first_moment[i]
            hn = 2 * dot(h, nu)
            Jd = tuple(c - o + (hn if k in (0, 3, 5) else 0) for k, (c, o) in
                       enumerate(zip(_commutator(w, p.inertia[i]), _symmetric_outer(h, nu))))
            for c in chain.children(i):
                f = spatial_add(f, force_to_parent(chain, c, self.F[c]))
                mom = spatial_add(mom, force_to_parent(chain, c, self.m[c]))
                P_child = chain.to_parent(c, self.m[c][1])
                t = chain.offset(c)
                tP = 2 * dot(t, P_child)
                shift = [(tP if k in (0, 3, 5) else 0) - o for k, o in enumerate(_symmetric_outer(t, P_child))]
                rotated = chain.symmetric_to_parent(c, self.Jd[c])
                Jd = tuple(Jd[k] + rotated[k] + shift[k] for k in range(6))
            self.F[i] = named(chain, f)
            self.m[i] = named(chain, mom)
            self.Jd[i] = tuple(d(x) for x in Jd)
        self.u, self.b, self.wq, self.wqd = [], [], [], []
        for i in range(n):
            Yd = (self.Jd[i], self.m[i][1])
            columns = [[], [], [], []]
            for S, psid, psidd, carried in zip(self.S[i], self.psid[i], self.psidd[i], self.carried[i]):
                u = inertia_times(self.Y[i], S)
                YdS = inertia_rate_times(Yd, S)
                Sm = cross_force(S, self.m[i])
                b = named(chain, (add(YdS[0], scale(-1, Sm[0])), add(YdS[1], scale(-1, Sm[1]))))
                wq = spatial_add(cross_force(S, self.F[i]), inertia_times(self.Y[i], psidd),
                                 inertia_rate_times(Yd, psid), cross_force(psid, self.m[i]))
                wqd = spatial_add(YdS, Sm, spatial_scale(2, inertia_times(self.Y[i], psid)),
                                  inertia_times(self.Y[i], carried))
                for out, x in zip(columns, (named(chain, u), b, named(chain, wq), named(chain, wqd))):
                    out.append(x)
            for out, x in zip((self.u, self.b, self.wq, self.wqd), columns):
                out.append(tuple(x))


def friction_derivatives(tape, qd, friction):
    """dF_i/dqd_i (friction is per joint, its Jacobian diagonal), by forward mode."""
    forward = ForwardMode(tape)
    return [forward.tangents([f], {v: 1}, key=("friction", i))[0] for i, (f, v) in enumerate(zip(friction, qd))]


def inverse_dynamics_derivatives(chain: SpatialChain, qd, qdd, friction):
    """(dtau/dq, dtau/dqd) as nv x nv nested lists of tape expressions (q along v-space
    increments, module doc), exact zeros where neither body supports the other; `friction` is
    the joint friction torques (their qd-derivative is added on the diagonal)."""
    d, n, parents = chain.tape.define, chain.n, chain.parents
    r = Recursions(chain, qd, qdd)
    nv, start = len(qd), chain.idx_v
    dq = [[sp.S.Zero] * nv for _ in range(nv)]
    dqd = [[sp.S.Zero] * nv for _ in range(nv)]
    dF = friction_derivatives(chain.tape, qd, friction)
    for k in range(n):
        # rows of joint k (u, b) and its columns (wq, wqd): one force per entry of v
        u, b, wq, wqd = r.u[k], r.b[k], r.wq[k], r.wqd[k]
        l, below = k, None              # l runs down k's support, below: the body before it
        while l >= 0:
            if below is not None:
                u, b, wq, wqd = (tuple(force_to_parent(chain, below, x) for x in forces)
                                 for forces in (u, b, wq, wqd))
            joint, psid, psidd, carried = chain.joints[l], r.psid[l], r.psidd[l], r.carried[l]
            for row, (u_r, b_r) in enumerate(zip(u, b), start[k]):
                projected = joint.project(b_r)
                for column, (m, mm, c, p) in enumerate(zip(psid, psidd, carried, projected), start[l]):
                    dq[row][column] = d(spatial_dot(mm, u_r) + spatial_dot(m, b_r))
                    dqd[row][column] = d(p + 2 * spatial_dot(m, u_r) + spatial_dot(c, u_r)
                                         + (dF[row] if row == column else 0))
            if l < k:
                for column, (q_c, qd_c) in enumerate(zip(wq, wqd), start[k]):
                    for row, (x, y) in enumerate(zip(joint.project(q_c), joint.project(qd_c)), start[l]):
                        dq[row][column] = d(x)
                        dqd[row][column] = d(y)
            below, l = l, parents[l]
    return dq, dqd


class ChainDerivatives:
    """inverse_dynamics_derivatives for a dynamics class (planar.py, spatial/dynamics.py) with
    chain, qd, qdd and _friction: derived once, as both derivative functions read them."""
    _id_derivatives = None

    def inverse_dynamics_derivatives(self):
        """(dtau/dq, dtau/dqd), n x n nested."""
        if self._id_derivatives is None:
            self._id_derivatives = inverse_dynamics_derivatives(self.chain, self.qd, self.qdd, self._friction)
        return self._id_derivatives


def planar_pair_vectors(chain: SpatialChain, qd, qdd, friction):
    """The per-link vectors templates/kernels.j2's derivative_pairs loop forms dtau/dq and
    dtau/dqd from, for a chain whose motion is planar (joints about parallel z axes, offsets
    and centres of mass in the plane, as SpatialChain.planar): every force then has only its
    moment about z and its force in x, y, every Psi only its linear x, y, and carrying a
    force down one frame is a turn by q_l and a lever along x."""
    d, n = chain.tape.define, chain.n
    r = Recursions(chain, qd, qdd)
    single = lambda per_joint: [x for (x,) in per_joint]      # revolute joints: one column each
    out = []
    for name, forces in (("u", single(r.u)), ("b", single(r.b)), ("wq", single(r.wq)), ("wqd", single(r.wqd))):
        for part, (side, k) in zip("nxy", ((0, 2), (1, 0), (1, 1))):
            if (name, part) != ("u", "n"):       # u's moment is H's entry, not needed here
                out.append((f"{name}_{part}", [f[side][k] for f in forces]))
        _assert_zero([x for f in forces for x in (*f[0][:2], f[1][2])], name)
    for name, motions in (("psid", single(r.psid)), ("psidd", single(r.psidd))):
        out += [(f"{name}_x", [m[1][0] for m in motions]), (f"{name}_y", [m[1][1] for m in motions])]
        _assert_zero([x for m in motions for x in (*m[0], m[1][2])], name)
    out.append(("dF", friction_derivatives(chain.tape, qd, friction)))
    out += [("turn_c", [j.c for j in chain.joints]), ("turn_s", [j.s for j in chain.joints]),
            ("lever", [d(chain.p[i][0]) for i in range(n)])]
    _assert_zero([x for i in range(n) for x in chain.p[i][1:]], "offsets")
    return out


def _assert_zero(values, what):
    if any(v != 0 for v in values):
        raise ValueError(f"{what} leaves the plane: the planar derivative loop does not apply")
