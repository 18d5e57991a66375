"""Contact-constrained forward dynamics and impacts for contact frames fixed at generation and
an activity mask given at run time.

The contacts' rows: per contact its frame's Jacobian (frame_kinematics.py, LOCAL_WORLD_ALIGNED,
rows (v, w)) and drift Jdot v (its classical acceleration at qdd = 0), the 3 linear rows of a
point contact, all 6 of a welded one.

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
from .frame_kinematics import frame_accelerations_drift, frame_jacobians
from .vectors import total


def constraint_rows(chain, contacts, qd):
    """(Jc rows [[nv entries], ...], gamma = Jdot qd, Jc qd), per contact its frame's 3 linear
    rows, then for a 6d contact its 3 angular ones."""
    of = [c.frame for c in contacts]
    nv = chain.nv
    J = frame_jacobians(chain, of)
    drift = frame_accelerations_drift(chain, qd, of)
    rows, gamma = [], []
    for c, contact in enumerate(contacts):
        for r in range(contact.dimension):
            rows.append(J[(6 * c + r) * nv:(6 * c + r + 1) * nv])
            gamma.append(drift[6 * c + r])
    return rows, gamma, [chain.tape.define(dot_row(row, qd)) for row in rows]


def _masks(tape, contacts, active):
    """Per row, 1 where its contact is active (active[c] != 0), else 0."""
    out = []
    for contact, flag in zip(contacts, active):
        # sign(a)^2: 1 for any a != 0, 0 for a = 0 (arithmetic, so the vector shim takes it lane-wise)
        sign = tape.define(sp.sign(flag))
        out += [tape.define(sign * sign)] * contact.dimension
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
    Jc, gamma, velocity = constraint_rows(chain, contacts, dynamics.qd)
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
    Jc, _, velocity = constraint_rows(chain, contacts, dynamics.qd)
    Y = _columns(dynamics.tape, factors, Jc)
    impulse, pivots, bounds = _masked_solve(dynamics.tape, Jc, Y, velocity, _masks(dynamics.tape, contacts, active),
                                            tolerance)
    v_plus = [d(dynamics.qd[k] + dot_row(Y[k], impulse)) for k in range(len(Y))]
    return v_plus, impulse, list(factors.D) + list(pivots), dynamics.pivot_thresholds(tolerance) + list(bounds)


def dot_row(row, x):
    return total(*(a * b for a, b in zip(row, x) if a != 0 and b != 0))
