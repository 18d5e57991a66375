"""Contact-constrained forward dynamics and impacts for contact frames fixed at generation and
an activity mask given at run time.

The contacts' rows: per contact its frame's Jacobian (frame_kinematics.py, LOCAL_WORLD_ALIGNED,
rows (v, w)) and drift Jdot v (its classical acceleration at qdd = 0), the 3 linear rows of a
point contact, all 6 of a welded one.

Constrained dynamics. With the active contacts' rows Jc (3 or 6 a contact, m in all),
H qdd + h = tau + Jc^T lambda and Jc qdd = -(gamma + Kd Jc qd) (Baumgarte's velocity term, Kd
the model's contact damping, 1/s; 0: none): qdd = qdd_free + H^-1 Jc^T lambda with qdd_free =
H^-1 (tau - h), solved with the one (tree) LDL^T of H; then

  Lambda lambda = -(Jc qdd_free + gamma + Kd Jc qd),   Lambda = Jc H^-1 Jc^T = Z^T D^-1 Z.

Z = G Jc^T is the half solve of ldlt.py (H^-1 = G^T D^-1 G: G = L^-T on a tree, L^-1 dense),
one column per row of Jc. On a tree a contact's rows are nonzero on its frame's ancestors only,
and so is its column of Z (the leaves-to-base substitution reaches only those): Lambda's entry
for two contacts sums over their common ancestors (a quadruped's feet: the base's 6), not nv,
and H^-1 Jc^T lambda is G^T D^-1 (Z lambda), one finishing substitution, not m columns of
H^-1 Jc^T (Pinocchio's constraint Cholesky uses the same tree sparsity).

Every contact's columns of Z are computed; the run-time mask (active[c] != 0) takes contact c
out by replacing its rows and columns of Lambda with the identity's and its right-hand side
with 0, so its lambda is 0 and the m x m solve is the active rows' own: a dense LDL^T whose
pivots are checked as H's, each against its own diagonal entry of Lambda (an active set whose
rows are dependent, two coincident feet, leaves a pivot at rounding level: NOT_POSITIVE_DEFINITE).
An impact (Pinocchio's impulseDynamics, no restitution) is the same solve at the velocity level:
v+ = v- + H^-1 Jc^T P, Lambda P = -Jc v-.
"""
from __future__ import annotations

import sympy as sp

from ..ldlt import finish_solve, half_solve, ldlt_factor, solve_factored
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


def _masked_solve(tape, Lam, rhs, masks, tolerance):
    """(x, pivots, thresholds): Lambda' x = -masks * rhs with Lambda' = Lam on the active rows
    and columns, the identity's elsewhere (module doc); pivots checked against tolerance times
    their own diagonal entry of Lambda'."""
    d, m = tape.define, len(Lam)
    L = [[None] * m for _ in range(m)]
    for i in range(m):
        for j in range(i, m):
            if i == j:
                L[i][i] = d(masks[i] * Lam[i][i] + 1 - masks[i])
            else:
                L[i][j] = L[j][i] = d(masks[i] * masks[j] * Lam[i][j])
    factors = ldlt_factor(tape, L)
    b = [d(-masks[i] * rhs[i]) for i in range(m)]
    x = solve_factored(tape, factors, b)
    return x, factors.D, [d(tolerance * L[i][i]) for i in range(m)]


def _half_columns(tape, factors, Jc):
    """Z = G Jc^T (per row of Jc its half solve, module doc) and Lambda = Z^T D^-1 Z (m x m
    nested, symmetric), each entry over the rows where both columns are nonzero."""
    Z = [half_solve(tape, factors, row) for row in Jc]
    scaled = [[tape.define(z * dinv) if z != 0 else 0 for z, dinv in zip(col, factors.Dinv)] for col in Z]
    m = len(Z)
    Lam = [[None] * m for _ in range(m)]
    for i in range(m):
        for j in range(i, m):
            Lam[i][j] = Lam[j][i] = tape.define(dot_row(Z[i], scaled[j]))
    return Z, Lam


def _correction(tape, factors, Z, x):
    """H^-1 Jc^T x = G^T D^-1 (Z x)."""
    return finish_solve(tape, factors, [tape.define(total(*(col[k] * xi for col, xi in zip(Z, x) if col[k] != 0
                                                            and xi != 0)))
                                        for k in range(len(factors.D))])


def contact_dynamics(dynamics, contacts, tau, active, damping, tolerance):
    """(qdd, lambda, pivots, thresholds): the constrained accelerations and the contact forces
    (N, and N m for a 6d contact's moments; 0 for an inactive contact), the pivots of H first
    (thresholds of SpatialDynamics.pivot_thresholds), then Lambda's."""
    d, chain = dynamics.tape.define, dynamics.chain
    drive, thresholds = dynamics.forward_dynamics_rhs(tau, tolerance)
    factors = ldlt_factor(dynamics.tape, dynamics.mass_matrix(), chain.dof_parents())
    free = solve_factored(dynamics.tape, factors, drive)
    Jc, gamma, velocity = constraint_rows(chain, contacts, dynamics.qd)
    Z, Lam = _half_columns(dynamics.tape, factors, Jc)
    rhs = [d(dot_row(row, free) + g + damping * s) for row, g, s in zip(Jc, gamma, velocity)]
    lam, pivots, bounds = _masked_solve(dynamics.tape, Lam, rhs, _masks(dynamics.tape, contacts, active), tolerance)
    qdd = [d(f + c) for f, c in zip(free, _correction(dynamics.tape, factors, Z, lam))]
    return qdd, lam, list(factors.D) + list(pivots), list(thresholds) + list(bounds)


def contact_impulse(dynamics, contacts, active, tolerance):
    """(v_plus, impulse, pivots, thresholds) for the velocity before the impact in the
    dynamics' qd: v+ = v- + H^-1 Jc^T P, Lambda P = -Jc v- on the active contacts."""
    d, chain = dynamics.tape.define, dynamics.chain
    factors = ldlt_factor(dynamics.tape, dynamics.mass_matrix(), chain.dof_parents())
    Jc, _, velocity = constraint_rows(chain, contacts, dynamics.qd)
    Z, Lam = _half_columns(dynamics.tape, factors, Jc)
    impulse, pivots, bounds = _masked_solve(dynamics.tape, Lam, velocity, _masks(dynamics.tape, contacts, active),
                                            tolerance)
    v_plus = [d(v + c) for v, c in zip(dynamics.qd, _correction(dynamics.tape, factors, Z, impulse))]
    return v_plus, impulse, list(factors.D) + list(pivots), dynamics.pivot_thresholds(tolerance) + list(bounds)


def dot_row(row, x):
    return total(*(a * b for a, b in zip(row, x) if a != 0 and b != 0))
