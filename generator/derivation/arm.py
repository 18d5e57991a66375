"""The planar arm's kinematic and composite-body intermediates on a Tape.

The derivation's shared core; each algorithm (mass_matrix, coriolis, newton_euler, energy,
friction, kinematics, articulated_body, ldlt) is a module of functions of a PlanarArm.
Notation, 0-based: link i runs from joint i (at o_i) to joint i+1 (o_{i+1} = o_i + r_i),
with phi_i = q_1 + ... + q_i its angle (measured from the base, or from link 1: `frame`):

  e_i = (cos phi_i, sin phi_i), n_i = z x e_i = (-sin phi_i, cos phi_i), r_i = a_i e_i,
  CoM p_i = o_i + com_i e_i + com_y,i n_i  (com_y: the lateral offset, mostly 0)
  M_i = sum_{k>=i} m_k,  h_i = sum_{k>=i} m_k (p_k - o_i)   (first moment of links i..n-1 about o_i)
  Iz_i = sum_{k>=i} I_k + m_k |p_k - o_i|^2                  (their inertia about o_i)

each one step of a recursion from the tip:
  h_i  = K_i e_i + MY_i n_i + h_{i+1},  K_i = m_i com_i + M_{i+1} a_i,  MY_i = m_i com_y,i
  Iz_i = I_i + m_i (com_i^2 + com_y,i^2) + M_{i+1} a_i^2 + Iz_{i+1} + 2 r_i . h_{i+1}
The cos/sin of the phi_i come from the single-angle trig calls by angle addition.
"""
from __future__ import annotations

import sympy as sp

from .tape import Tape
from .parameters import Parameters


def cross(u, v):
    return u[0] * v[1] - u[1] * v[0]


def dot(u, v):
    return u[0] * v[0] + u[1] * v[1]


class PlanarArm:
    """Names the kinematic and composite-body intermediates of one arm on a tape.

    q, qd, qdd are sequences of sympy symbols (the C inputs); every derived quantity is
    requested lazily, so a function that needs only G never pays for C.

    frame="base" writes vectors in the base frame. frame="link1" writes them in link 1's
    frame instead (angles measured from link 1, gravity turned by -q_1): quantities that do
    not depend on the base rotation (H, C, C qd, kinetic energy) then never touch q_1's
    trig, one sin/cos pair and the first angle addition fewer.
    """

    def __init__(self, tape: Tape, params: Parameters, q, frame: str = "base"):
        if frame not in ("base", "link1"):
            raise ValueError(f"frame must be 'base' or 'link1', got {frame!r}")
        self.tape, self.p, self.q = tape, params, tuple(q)
        n = self.n = params.n
        d = tape.define
        p = params
        # Composite masses and the h-recursion gains are parameter-only constants.
        self.M = [0] * (n + 1)
        for i in reversed(range(n)):
            self.M[i] = d(p.mass[i] + self.M[i + 1])
        self.mc = [d(x) for x in p.moment]
        self.my = [d(x) for x in p.moment_y]      # exact 0s unless a CoM is off its link's line
        self.K = [d(self.mc[i] + self.M[i + 1] * p.length[i]) for i in range(n)]
        # inertia of link i alone about its joint, and with the links beyond as point mass
        self.J = [d(x) for x in p.inertia_about_joint]
        self.Jc = [d(self.J[i] + self.M[i + 1] * p.length[i] ** 2) for i in range(n)]
        # Link directions by angle addition from the 2n single-angle trig calls.
        self.e = []
        self.frame = frame
        for i in range(n):
            if i == 0 and frame == "link1":
                self.e.append((1, 0))
                continue
            c, s = d(sp.cos(self.q[i])), d(sp.sin(self.q[i]))
            if i == 0:
                self.e.append((c, s))
            else:
                cp, sp_ = self.e[-1]
                self.e.append((d(cp * c - sp_ * s), d(sp_ * c + cp * s)))
        self.r = [(d(p.length[i] * ex), d(p.length[i] * ey)) for i, (ex, ey) in enumerate(self.e)]
        self._h = None
        self._Iz = None

    @property
    def g(self):
        """In-plane gravity (gx, gy) in this arm's frame."""
        gx, gy = self.p.gravity
        if self.frame == "base":
            return gx, gy
        d, q = self.tape.define, self.q[0]
        c, s = d(sp.cos(q)), d(sp.sin(q))
        return d(c * gx + s * gy), d(c * gy - s * gx)

    def h(self):
        """h_i = K_i e_i + MY_i n_i + h_{i+1}; also its own term K_i e_i + MY_i n_i as Ke
        (needed by hdot)."""
        if self._h is None:
            d, n = self.tape.define, self.n
            self.Ke = [(d(self.K[i] * ex - self.my[i] * ey), d(self.K[i] * ey + self.my[i] * ex))
                       for i, (ex, ey) in enumerate(self.e)]
            h = [None] * (n + 1)
            h[n] = (0, 0)
            for i in reversed(range(n)):
                h[i] = (d(self.Ke[i][0] + h[i + 1][0]), d(self.Ke[i][1] + h[i + 1][1]))
            self._h = h
        return self._h

    def composite_inertias(self):
        """Iz_i, the inertia of links i..n-1 about joint i (rotors excluded), O(n)."""
        if self._Iz is None:
            d, n = self.tape.define, self.n
            Iz, Iz_next = [None] * n, 0
            for i in reversed(range(n)):
                Iz[i] = Iz_next = d(self.Jc[i] + Iz_next + 2 * self.r_dot_h_next(i))
            self._Iz = Iz
        return self._Iz

    def r_dot_h_next(self, i):
        """r_i . h_{i+1}: both H_{i,i+1} - Iz_{i+1} and half Iz's parallel-axis term."""
        return self.tape.define(dot(self.r[i], self.h()[i + 1])) if i + 1 < self.n else 0

    def diagonal_bounds(self):
        """max over q of each H_ii: links i.. stretched straight out (parameters only).

        Both LDL^T and articulated-body pivots D_i satisfy 0 < D_i <= H_ii, so D_i small
        against this bound means H is singular to working precision. With R_i the reach
        of joint i, H_ii = armature_i + sum_{k>=i} J_k + m_k |o_k - o_i|^2 + 2 mc_k e_k . (o_k - o_i)
        is at most |armature_i| + sum_{k>=i} |J_k| + |m_k| (R_k - R_i)^2 + 2 |mc_k| (R_k - R_i)
        (|mc_k| = |MX_k| + |MY_k|, a bound on the first moment's length)
        whatever the signs (base parameters need not be physical ones), expanded into suffix
        sums so that it costs O(n) in all."""
        d, p, n = self.tape.define, self.p, self.n
        reach = [0] * n
        for i in range(1, n):
            reach[i] = d(reach[i - 1] + p.length[i - 1])
        bounds = [None] * n
        s0 = s1 = s2 = 0
        for i in reversed(range(n)):
            m, mc, R = abs(p.mass[i]), abs(self.mc[i]) + abs(self.my[i]), reach[i]
            mR = d(m * R)
            s0 = d(s0 + m)
            s1 = d(s1 + mR + mc)
            s2 = d(s2 + abs(self.J[i]) + R * (mR + 2 * mc))
            bounds[i] = d(abs(p.armature[i]) + s2 - 2 * R * s1 + R ** 2 * s0)
        return bounds

    def angular_velocities(self, qd):
        d, w, acc = self.tape.define, [], 0
        for i in range(self.n):
            acc = d(acc + qd[i])
            w.append(acc)
        return w
