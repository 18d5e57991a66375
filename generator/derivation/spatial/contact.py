"""Contact-constrained forward dynamics and impacts for contact frames fixed at generation and
an activity mask given at run time.

Kinematics of the contact frames (world axes, Pinocchio's LOCAL_WORLD_ALIGNED). Base to leaves,
with a joint's columns of S (child frame) turned to world axes, (v_J, w_J) = R_i S qd_i its
velocity at the child origin o_i, and qdd = 0:

  w_i = w_l + w_J,            o'_i = o'_l + w_l x (o_i - o_l) + v_J,
  a_i = a_l + w_l x w_J,      o''_i = o''_l + a_l x (o_i - o_l) + w_l x (o'_i - o'_l) + w_i x v_J

(S is constant in the child frame, so d/dt of R_i S is w_i x R_i S). A contact at r = R_b c from
the origin of its body b has the velocity o'_b + w_b x r and the drift of its classical
acceleration (J-dot v) gamma = (o''_b + a_b x r + w_b x (w_b x r), a_b); its Jacobian's column
of each supporting joint is (v_J + w_J x (p - o_i), w_J) per unit rate, the tip Jacobian's.

Constrained dynamics. With the active contacts' rows Jc (3 or 6 a contact, m in all),
H qdd + h = tau + Jc^T lambda and Jc qdd = -(gamma + Kd Jc qd) (Baumgarte's velocity term, Kd
the model's contact damping, 1/s; 0: none): qdd = qdd_free + Y lambda with qdd_free =
H^-1 (tau - h) and the columns Y = H^-1 Jc^T, both solved with the one (tree) LDL^T of H; then

  Lambda lambda = -(Jc qdd_free + gamma + Kd Jc qd),   Lambda = Jc Y = Jc H^-1 Jc^T.

Every contact's columns of Y are computed; the run-time mask (active[c] != 0) takes contact c
out by replacing its rows and columns of Lambda with the identity's and its right-hand side
with 0, so its lambda is 0 and the m x m solve is the active rows' own: a dense LDL^T whose
pivots are checked as H's, each against its own diagonal entry of Lambda (an active set whose
rows are dependent, two coincident feet, leaves a pivot at rounding level: NOT_POSITIVE_DEFINITE).
An impact (Pinocchio's impulseDynamics, no restitution) is the same solve at the velocity level:
v+ = v- + Y P, Lambda P = -Jc v-.
"""
from __future__ import annotations

import sympy as sp

from ..ldlt import ldlt_factor, solve_factored
from ..parameters import exact
from .kinematics import frames
from .vectors import ZERO, add, cross, total


def _matvec(R, x):
    return tuple(total(*(R[r][k] * x[k] for k in range(3) if R[r][k] != 0 and x[k] != 0)) for r in range(3))


def _named(tape, v):
    return tuple(tape.define(x) for x in v)


def contact_kinematics(chain, contacts, qd):
    """(Jc rows [[nv entries], ...], gamma [entries], Jc qd [entries]), per contact its 3 linear
    rows, then for a 6d contact its 3 angular ones (module doc)."""
    tape, d = chain.tape, chain.tape.define
    bodies, _ = frames(chain)
    w, v, a, acc, joint_w, joint_v = [], [], [], [], [], []
    columns = []              # per joint, its S columns in world axes: [(linear, angular)]
    for i, ((R, o), joint) in enumerate(zip(bodies, chain.joints)):
        cols = joint.jacobian_column(R, lambda: ZERO)
        columns.append(cols)
        rates = chain.rates(i, qd)
        wJ = _named(tape, add(*([tuple(x * r for x in c[1]) for c, r in zip(cols, rates)] or [ZERO])))
        vJ = _named(tape, add(*([tuple(x * r for x in c[0]) for c, r in zip(cols, rates)] or [ZERO])))
        p = chain.parents[i]
        if p < 0:
            wi, vi, ai = wJ, vJ, ZERO
            acci = _named(tape, cross(wi, vJ))
        else:
            lever = _named(tape, tuple(o[k] - bodies[p][1][k] for k in range(3)))
            wi = _named(tape, add(w[p], wJ))
            vi = _named(tape, add(v[p], cross(w[p], lever), vJ))
            ai = _named(tape, add(a[p], cross(w[p], wJ)))
            acci = _named(tape, add(acc[p], cross(a[p], lever), cross(w[p], tuple(vi[k] - v[p][k] for k in range(3))),
                                    cross(wi, vJ)))
        w.append(wi), v.append(vi), a.append(ai), acc.append(acci)
        joint_w.append(wJ), joint_v.append(vJ)
    rows, gamma, velocity = [], [], []
    for contact in contacts:
        b = contact.body
        R, o = bodies[b]
        # the placement in the derivation's frame of body b (the file's turned: turn^T c)
        r = _named(tape, _matvec(R, _matvec(tuple(zip(*chain.turn_exact(b))), [exact(x) for x in contact.placement.translation])))
        point = tuple(d(o[k] + r[k]) for k in range(3))
        support = set()
        k = b
        while k >= 0:
            support.add(k)
            k = chain.parents[k]
        linear, angular = [], []
        for i, ((Ri, oi), joint) in enumerate(zip(bodies, chain.joints)):
            if i not in support:
                linear += [ZERO] * joint.nv
                angular += [ZERO] * joint.nv
                continue
            lever = _named(tape, tuple(point[k] - oi[k] for k in range(3)))
            for lin, ang in columns[i]:
                linear.append(_named(tape, add(lin, cross(ang, lever))))
                angular.append(ang)
        drift = _named(tape, add(acc[b], cross(a[b], r), cross(w[b], cross(w[b], r))))
        speed = _named(tape, add(v[b], cross(w[b], r)))
        rows += [[col[k] for col in linear] for k in range(3)]
        gamma += list(drift)
        velocity += list(speed)
        if contact.dimension == 6:
            rows += [[col[k] for col in angular] for k in range(3)]
            gamma += list(a[b])
            velocity += list(w[b])
    return rows, gamma, velocity


def _masks(tape, contacts, active):
    """Per row, 1 where its contact is active (active[c] != 0), else 0."""
    out = []
    for contact, flag in zip(contacts, active):
        m = tape.define(sp.Piecewise((sp.S.Zero, sp.Eq(flag, 0)), (sp.S.One, True)))
        out += [m] * contact.dimension
    return out


def _masked_solve(tape, Jc, Y, rhs, masks, tolerance):
    """(x, pivots, thresholds): Lambda' x = -masks * rhs with Lambda' = Jc Y on the active rows
    and columns, the identity's elsewhere (module doc); pivots checked against tolerance times
    their own diagonal entry of Lambda'."""
    d, m = tape.define, len(Jc)
    nv = len(Jc[0]) if m else 0
    L = [[None] * m for _ in range(m)]
    for i in range(m):
        for j in range(i, m):
            entry = d(sp.Add(*(Jc[i][k] * Y[k][j] for k in range(nv) if Jc[i][k] != 0 and Y[k][j] != 0)))
            if i == j:
                L[i][i] = d(masks[i] * entry + 1 - masks[i])
            else:
                L[i][j] = L[j][i] = d(masks[i] * masks[j] * entry)
    factors = ldlt_factor(tape, L)
    b = [d(-masks[i] * rhs[i]) for i in range(m)]
    x = solve_factored(tape, factors, b)
    return x, factors.D, [d(tolerance * L[i][i]) for i in range(m)]


def _columns(tape, factors, Jc):
    """Y = H^-1 Jc^T (nv x m, nested rows) from the factors of H."""
    cols = [solve_factored(tape, factors, row) for row in Jc]
    return [[col[k] for col in cols] for k in range(len(Jc[0]))]


def contact_dynamics(dynamics, contacts, tau, active, damping, tolerance):
    """(qdd, lambda, pivots, thresholds): the constrained accelerations and the contact forces
    (N, and N m for a 6d contact's moments; 0 for an inactive contact), the pivots of H first
    (thresholds of SpatialDynamics.pivot_thresholds), then Lambda's."""
    d, chain = dynamics.tape.define, dynamics.chain
    drive, thresholds = dynamics.forward_dynamics_rhs(tau, tolerance)
    factors = ldlt_factor(dynamics.tape, dynamics.mass_matrix(), chain.dof_parents())
    free = solve_factored(dynamics.tape, factors, drive)
    Jc, gamma, velocity = contact_kinematics(chain, contacts, dynamics.qd)
    Y = _columns(dynamics.tape, factors, Jc)
    rhs = [d(dot_row(row, free) + g + damping * s) for row, g, s in zip(Jc, gamma, velocity)]
    lam, pivots, bounds = _masked_solve(dynamics.tape, Jc, Y, rhs, _masks(dynamics.tape, contacts, active), tolerance)
    qdd = [d(free[k] + dot_row(Y[k], lam)) for k in range(len(free))]
    return qdd, lam, list(factors.D) + list(pivots), list(thresholds) + list(bounds)


def contact_impulse(dynamics, contacts, active, tolerance):
    """(v_plus, impulse, pivots, thresholds) for the velocity before the impact in the
    dynamics' qd: v+ = v- + Y P, Lambda P = -Jc v- on the active contacts."""
    d, chain = dynamics.tape.define, dynamics.chain
    factors = ldlt_factor(dynamics.tape, dynamics.mass_matrix(), chain.dof_parents())
    Jc, _, velocity = contact_kinematics(chain, contacts, dynamics.qd)
    Y = _columns(dynamics.tape, factors, Jc)
    impulse, pivots, bounds = _masked_solve(dynamics.tape, Jc, Y, velocity, _masks(dynamics.tape, contacts, active),
                                            tolerance)
    v_plus = [d(dynamics.qd[k] + dot_row(Y[k], impulse)) for k in range(len(Y))]
    return v_plus, impulse, list(factors.D) + list(pivots), dynamics.pivot_thresholds(tolerance) + list(bounds)


def dot_row(row, x):
    return total(*(a * b for a, b in zip(row, x) if a != 0 and b != 0))
