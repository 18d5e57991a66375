"""Recursive derivation of a planar serial arm's dynamics on a Tape (the default path).

Everything is written in the base frame with absolute link angles phi_i = q_1 + ... + q_i,
whose cos/sin come from the 2n single-angle trig calls by angle addition. Notation,
0-based, link i runs from joint i (at o_i) to joint i+1 (o_{i+1} = o_i + r_i):

  e_i = (cos phi_i, sin phi_i), r_i = a_i e_i, CoM p_i = o_i + com_i e_i
  M_i = sum_{k>=i} m_k,  h_i = sum_{k>=i} m_k (p_k - o_i)   (first moment of links i..n-1 about o_i)
  Iz_i = sum_{k>=i} I_k + m_k |p_k - o_i|^2                  (their inertia about o_i)

Then (composite-rigid-body identities, each one step of a recursion):
  h_i   = K_i e_i + h_{i+1},  K_i = m_i com_i + M_{i+1} a_i
  H_ii  = Iz_i = I_i + m_i com_i^2 + M_{i+1} a_i^2 + Iz_{i+1} + 2 r_i . h_{i+1}
  H_ij  = H_{i+1,j} + r_i . h_j                       (i < j)
  G_i   = gx h_i,y - gy h_i,x                         (dV/dq_i, V = -sum m_k g . p_k)

Coriolis: for planar links the angular Jacobian is constant, so the Christoffel-symbol
matrix is C = sum_k m_k J_k^T Jdot_k over the CoM Jacobians, i.e.
  C_ij = sum_{k>=max(i,j)} m_k (p_k - o_i) . (v_k - v_{o_j}),
which obeys, with A_i = Hdot_ii / 2 and hdot_i = sum_{k>=i} m_k (v_k - v_{o_i}):
  C_ii = A_i = A_{i+1} + w_i (r_i x h_{i+1}) + r_i . hdot_{i+1}
  C_ij = C_{i+1,j} + r_i . hdot_j                     (i < j)
  C_ij = C_{i,j+1} + w_j (r_j x h_i)                  (i > j)
so C costs O(n^2) and Hdot - 2C = C^T - C is skew-symmetric by construction.
C(q, qd) qd and the inverse dynamics come from an O(n) Newton-Euler recursion.
"""
from __future__ import annotations

from dataclasses import dataclass

import sympy as sp

from .expression_graph import Tape
from .model import RobotModel


@dataclass(frozen=True)
class Parameters:
    """Per-link parameters as sympy values: exact numbers, or symbols for runtime use."""
    length: tuple
    mass: tuple
    com: tuple
    inertia: tuple
    gravity: tuple   # (gx, gy): the in-plane part; gz is along the joint axes and does no work
    armature: tuple = ()          # reflected rotor inertia N^2 I_m per joint
    viscous: tuple = ()           # b per joint
    coulomb: tuple = ()           # fc per joint
    smoothing: tuple = ()         # eps per joint; 0 means the exact sign(qd)

    def __post_init__(self):
        for name in ("armature", "viscous", "coulomb", "smoothing"):
            if not getattr(self, name):
                object.__setattr__(self, name, (0,) * len(self.length))

    @property
    def n(self) -> int:
        return len(self.length)


def exact(value: float) -> sp.Rational:
    """The double `value` as an exact rational: derived constants are then folded exactly."""
    return sp.Rational(value)


def numeric_parameters(model: RobotModel) -> Parameters:
    return Parameters(
        length=tuple(exact(l.length) for l in model.links),
        mass=tuple(exact(l.mass) for l in model.links),
        com=tuple(exact(l.com) for l in model.links),
        inertia=tuple(exact(l.inertia) for l in model.links),
        gravity=(exact(model.gravity[0]), exact(model.gravity[1])),
        armature=tuple(exact(l.armature) for l in model.links),
        viscous=tuple(exact(l.viscous_friction) for l in model.links),
        coulomb=tuple(exact(l.coulomb_friction) for l in model.links),
        smoothing=tuple(exact(l.coulomb_smoothing) for l in model.links),
    )


def symbolic_parameters(n: int) -> Parameters:
    pos = dict(positive=True)
    return Parameters(
        length=tuple(sp.Symbol(f"a{i + 1}", **pos) for i in range(n)),
        mass=tuple(sp.Symbol(f"m{i + 1}", **pos) for i in range(n)),
        com=tuple(sp.Symbol(f"c{i + 1}", real=True) for i in range(n)),
        inertia=tuple(sp.Symbol(f"I{i + 1}", nonnegative=True) for i in range(n)),
        gravity=(sp.Symbol("gx", real=True), sp.Symbol("gy", real=True)),
    )


def runtime_parameters(n: int) -> Parameters:
    """Parameters read at run time from the C struct behind `const <prefix>_params *p`."""
    field = lambda name, i: sp.Symbol(f"p->{name}[{i}]", real=True)
    per_joint = lambda name: tuple(field(name, i) for i in range(n))
    return Parameters(
        length=per_joint("length"), mass=per_joint("mass"), com=per_joint("com"),
        inertia=per_joint("inertia"), gravity=(field("gravity", 0), field("gravity", 1)),
        armature=per_joint("armature"), viscous=per_joint("viscous_friction"),
        coulomb=per_joint("coulomb_friction"), smoothing=per_joint("coulomb_smoothing"),
    )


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
        self.K = [d(p.mass[i] * p.com[i] + self.M[i + 1] * p.length[i]) for i in range(n)]
        self.mc = [d(p.mass[i] * p.com[i]) for i in range(n)]
        # inertia of link i alone about its joint, and with the links beyond as point mass
        self.J = [d(p.inertia[i] + p.mass[i] * p.com[i] ** 2) for i in range(n)]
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
        self._H = None

    @property
    def g(self):
        """In-plane gravity (gx, gy) in this arm's frame."""
        gx, gy = self.p.gravity
        if self.frame == "base":
            return gx, gy
        d, q = self.tape.define, self.q[0]
        c, s = d(sp.cos(q)), d(sp.sin(q))
        return d(c * gx + s * gy), d(c * gy - s * gx)

    # --- composite rigid bodies -------------------------------------------------------
    def h(self):
        """h_i = K_i e_i + h_{i+1}; also K_i e_i (needed by hdot)."""
        if self._h is None:
            d, n = self.tape.define, self.n
            self._Ke = [(d(self.K[i] * self.e[i][0]), d(self.K[i] * self.e[i][1])) for i in range(n)]
            h = [None] * (n + 1)
            h[n] = (0, 0)
            for i in reversed(range(n)):
                h[i] = (d(self._Ke[i][0] + h[i + 1][0]), d(self._Ke[i][1] + h[i + 1][1]))
            self._h = h
        return self._h

    def composite_inertias(self):
        """Iz_i, the inertia of links i..n-1 about joint i (rotors excluded), O(n)."""
        if self._Iz is None:
            d, n, h = self.tape.define, self.n, self.h()
            Iz, Iz_next = [None] * n, 0
            for i in reversed(range(n)):
                Iz[i] = Iz_next = d(self.Jc[i] + Iz_next + 2 * self.r_dot_h_next(i))
            self._Iz = Iz
        return self._Iz

    def r_dot_h_next(self, i):
        """r_i . h_{i+1}: both H_{i,i+1} - Iz_{i+1} and half Iz's parallel-axis term."""
        return self.tape.define(dot(self.r[i], self.h()[i + 1])) if i + 1 < self.n else 0

    def mass_matrix_diagonal(self):
        """H_ii = Iz_i + the joint's reflected rotor inertia (the rotor turns with q_i alone)."""
        return [self.tape.define(Iz + a) for Iz, a in zip(self.composite_inertias(), self.p.armature)]

    def mass_matrix(self):
        """n x n nested list of symbols (symmetric): H_ij = H_{i+1,j} + r_i . h_j, i < j."""
        if self._H is None:
            d, n, h, Iz = self.tape.define, self.n, self.h(), self.composite_inertias()
            H = [[None] * n for _ in range(n)]
            for j, Hjj in enumerate(self.mass_matrix_diagonal()):
                H[j][j], below = Hjj, Iz[j]
                for i in reversed(range(j)):
                    step = self.r_dot_h_next(i) if i + 1 == j else dot(self.r[i], h[j])
                    H[i][j] = H[j][i] = below = d(below + step)
            self._H = H
        return self._H

    def diagonal_bounds(self):
        """max over q of each H_ii: links i.. stretched straight out (parameters only).

        Both LDL^T and articulated-body pivots D_i satisfy 0 < D_i <= H_ii, so D_i small
        against this bound means H is singular to working precision. With R_i the reach
        of joint i and A_k = R_k + |com_k|, the bound is armature_i + sum_{k>=i} I_k +
        m_k (A_k - R_i)^2, expanded into suffix sums so that it costs O(n) in all."""
        d, p, n = self.tape.define, self.p, self.n
        reach = [0] * n
        for i in range(1, n):
            reach[i] = d(reach[i - 1] + p.length[i - 1])
        bounds = [None] * n
        s0 = s1 = s2 = 0
        for i in reversed(range(n)):
            A = d(reach[i] + abs(p.com[i]))
            s0 = d(s0 + p.mass[i])
            s1 = d(s1 + p.mass[i] * A)
            s2 = d(s2 + p.inertia[i] + p.mass[i] * A * A)
            bounds[i] = d(p.armature[i] + s2 - 2 * reach[i] * s1 + reach[i] ** 2 * s0)
        return bounds

    def gravity(self):
        d, (gx, gy) = self.tape.define, self.g
        h = self.h()
        return [d(gx * h[i][1] - gy * h[i][0]) for i in range(self.n)]

    # --- velocity terms ---------------------------------------------------------------
    def angular_velocities(self, qd):
        d, w, acc = self.tape.define, [], 0
        for i in range(self.n):
            acc = d(acc + qd[i])
            w.append(acc)
        return w

    def coriolis_vectors(self, qd):
        """(w, hdot, A): link angular velocities, hdot_i = d/dt h_i and the diagonal
        A_i = C_ii = Hdot_ii / 2, from which every C_ij follows in O(1)."""
        d, n = self.tape.define, self.n
        h, Ke = self.h(), self._Ke
        w = self.angular_velocities(qd)
        hdot = [None] * (n + 1)
        hdot[n] = (0, 0)
        for i in reversed(range(n)):
            hdot[i] = (d(hdot[i + 1][0] - w[i] * Ke[i][1]), d(hdot[i + 1][1] + w[i] * Ke[i][0]))
        A, A_next = [None] * n, 0
        for i in reversed(range(n)):
            A[i] = A_next = d(A_next + w[i] * cross(self.r[i], h[i + 1]) + dot(self.r[i], hdot[i + 1]))
        return w, hdot, A

    def coriolis_matrix(self, qd):
        """Christoffel-symbol C(q, qd), n x n nested list, O(n^2) operations."""
        d, n, h = self.tape.define, self.n, self.h()
        w, hdot, A = self.coriolis_vectors(qd)
        C = [[None] * n for _ in range(n)]
        for i in range(n):
            C[i][i] = A[i]
        for j in range(n):
            for i in reversed(range(j)):
                C[i][j] = d(C[i + 1][j] + dot(self.r[i], hdot[j]))
        for i in range(n):
            for j in reversed(range(i)):
                C[i][j] = d(C[i][j + 1] + w[j] * cross(self.r[j], h[i]))
        return C

    def newton_euler(self, qd, qdd, gravity=True):
        """Joint torques from the recursive Newton-Euler equations, O(n).

        With qdd = 0 and gravity=False this is C(q, qd) qd. Forward pass: joint-origin
        accelerations a_o (gravity enters as a base acceleration -g); backward pass: the
        force F_i on links i..n-1 and its moment P_i about o_i, which is tau_i.
        """
        d, n, p = self.tape.define, self.n, self.p
        w = self.angular_velocities(qd)
        gx, gy = self.g if gravity else (0, 0)
        ao = (-gx, -gy)
        alpha, alphas = 0, []
        acc = []                      # CoM accelerations
        eao = []                      # e_i x a_o,i
        for i in range(n):
            ex, ey = self.e[i]
            rx, ry = self.r[i]
            alpha = d(alpha + qdd[i])
            alphas.append(alpha)
            w2 = d(w[i] * w[i])
            eao.append(d(cross(self.e[i], ao)))
            # CoM: a_o + alpha com z x e - w^2 com e
            ac, wc = d(alpha * p.com[i]), d(w2 * p.com[i])
            acc.append((d(ao[0] - ac * ey - wc * ex), d(ao[1] + ac * ex - wc * ey)))
            ao = (d(ao[0] - alpha * ry - w2 * rx), d(ao[1] + alpha * rx - w2 * ry))
        tau = [None] * n
        F, P = (0, 0), 0
        for i in reversed(range(n)):
            # d_i x a_i = com_i (e_i x a_o,i) + alpha_i com_i^2, with the rotational inertia term
            P = d(P + cross(self.r[i], F) + self.J[i] * alphas[i] + self.mc[i] * eao[i])
            F = (d(F[0] + p.mass[i] * acc[i][0]), d(F[1] + p.mass[i] * acc[i][1]))
            tau[i] = d(P + p.armature[i] * qdd[i])
        return tau

    def friction(self, qd):
        """Joint friction torques b qd + fc sign(qd), or fc tanh(qd / eps) where eps > 0."""
        d, p, out = self.tape.define, self.p, []
        for i in range(self.n):
            eps = sp.sympify(p.smoothing[i])
            if eps.is_Number:
                coulomb = sp.sign(qd[i]) if eps == 0 else sp.tanh(qd[i] / eps)
            else:     # chosen at run time: the smoothing is a parameter
                coulomb = sp.Piecewise((sp.tanh(qd[i] / eps), eps > 0), (sp.sign(qd[i]), True))
            out.append(d(p.viscous[i] * qd[i] + p.coulomb[i] * coulomb))
        return out

    # --- energies and kinematics ------------------------------------------------------
    def joint_positions(self):
        """o_0 = 0, o_1, ..., o_n (o_n is the tip)."""
        d, o = self.tape.define, [(0, 0)]
        for rx, ry in self.r:
            o.append((d(o[-1][0] + rx), d(o[-1][1] + ry)))
        return o

    def kinetic_energy(self, qd):
        """sum 1/2 m |v_com|^2 + 1/2 I w^2 + 1/2 N^2 I_m qd^2, by an O(n) velocity pass."""
        d, p = self.tape.define, self.p
        w = self.angular_velocities(qd)
        vo, terms = (0, 0), []
        for i in range(self.n):
            ex, ey = self.e[i]
            wc = d(w[i] * p.com[i])
            vc = (d(vo[0] - wc * ey), d(vo[1] + wc * ex))
            terms.append(p.mass[i] * dot(vc, vc) + p.inertia[i] * w[i] ** 2
                         + p.armature[i] * qd[i] ** 2)
            vo = (d(vo[0] - w[i] * self.r[i][1]), d(vo[1] + w[i] * self.r[i][0]))
        return d(sp.Add(*[d(t) for t in terms]) / 2)

    def potential_energy(self):
        """V = -g . sum m_k p_k = -g . h_0 (zero with every CoM at the base height)."""
        (gx, gy), h0 = self.g, self.h()[0]
        return self.tape.define(-(gx * h0[0] + gy * h0[1]))

    def tip_jacobian(self):
        """3 x n rows (x, y, phi): column i is (z x (tip - o_i), 1)."""
        d, n = self.tape.define, self.n
        tail, cols = (0, 0), [None] * n          # tail = tip - o_i, summed from the tip
        for i in reversed(range(n)):
            tail = (d(tail[0] + self.r[i][0]), d(tail[1] + self.r[i][1]))
            cols[i] = (d(-tail[1]), tail[0], 1)
        return [[cols[i][row] for i in range(n)] for row in range(3)]
