"""Independent numeric reference dynamics for planar serial arms (tests only).

Written from scratch in absolute-angle, world-frame terms: no D-H matrices, no pseudo-
inertias, no traces, and no project code other than reading a RobotModel's fields
(``links[i].length/.mass/.com/.inertia`` and ``gravity``). Conventions match the project:

* theta_k = q_1 + ... + q_k is link k's absolute angle from the base x axis;
* joint k sits at p_(k-1) (p_0 = 0), p_k = p_(k-1) + a_k e_k, e_k = (cos theta_k, sin theta_k);
* link k's centre of mass is r_k = p_(k-1) + com_k e_k, its inertia about it is I_k (z);
* gravity g = (gx, gy, gz) in the base frame; only (gx, gy) acts in the plane of motion;
* tau = H(q) qdd + C(q, qd) qd + G(q).

Everything is O(n^2) numpy; all functions take plain sequences or arrays for q, qd, qdd.
"""
from __future__ import annotations

import numpy as np

__all__ = ["mass_matrix", "coriolis", "coriolis_matrix", "mass_matrix_dot", "gravity",
           "inverse_dynamics", "forward_dynamics", "kinetic_energy", "potential_energy"]


def _params(model):
    a = np.array([l.length for l in model.links], dtype=float)
    m = np.array([l.mass for l in model.links], dtype=float)
    c = np.array([l.com for l in model.links], dtype=float)
    I = np.array([l.inertia for l in model.links], dtype=float)
    g = np.array(model.gravity[:2], dtype=float)        # gz is normal to the plane
    return a, m, c, I, g


def _cross_z(v):
    """z x v for planar vectors v (..., 2): (-v_y, v_x)."""
    v = np.asarray(v, dtype=float)
    return np.stack([-v[..., 1], v[..., 0]], axis=-1)


def _kinematics(model, q):
    """Absolute angles, joint positions p[0..n] (p[k] = distal end of link k), CoMs r[k-1]."""
    a, m, c, I, g = _params(model)
    q = np.asarray(q, dtype=float)
    theta = np.cumsum(q)
    e = np.stack([np.cos(theta), np.sin(theta)], axis=-1)          # (n, 2)
    p = np.vstack([np.zeros(2), np.cumsum(a[:, None] * e, axis=0)])  # (n+1, 2)
    r = p[:-1] + c[:, None] * e                                       # (n, 2)
    return theta, e, p, r


def _velocities(model, q, qd):
    """Absolute angular rates, joint-point velocities v_p[0..n], CoM velocities v_r."""
    a, m, c, I, g = _params(model)
    theta, e, p, r = _kinematics(model, q)
    w = np.cumsum(np.asarray(qd, dtype=float))                        # theta_dot_k
    de = w[:, None] * _cross_z(e)                                     # d e_k / dt
    vp = np.vstack([np.zeros(2), np.cumsum(a[:, None] * de, axis=0)])
    vr = vp[:-1] + c[:, None] * de
    return w, vp, vr


def _lever_columns(points, joints):
    """J[k] (2 x n): column j (j <= k, 0-based) is z x (points_k - joints_j), 0 beyond k."""
    n = len(points)
    J = np.zeros((n, 2, n))
    for k in range(n):
        for j in range(k + 1):
            J[k, :, j] = _cross_z(points[k] - joints[j])
    return J


def _com_jacobians(model, q):
    """Jac[k] = d r_k / dq: column j is z x (r_k - p_j)."""
    _, _, p, r = _kinematics(model, q)
    return _lever_columns(r, p)


def _com_jacobian_rates(model, q, qd):
    """dJac[k]/dt: column j is z x (v_r_k - v_p_j), the exact time derivative."""
    _, vp, vr = _velocities(model, q, qd)
    return _lever_columns(vr, vp)


def _angular_jacobians(n):
    """jw[k] = d theta_k / dq: ones up to and including joint k. Constant in q."""
    return np.tril(np.ones((n, n)))


def mass_matrix(model, q):
    """H = sum_k m_k J_k^T J_k + I_k jw_k^T jw_k."""
    a, m, c, I, g = _params(model)
    Jac = _com_jacobians(model, q)
    jw = _angular_jacobians(len(a))
    return (np.einsum("k,kai,kaj->ij", m, Jac, Jac)
            + np.einsum("k,ki,kj->ij", I, jw, jw))


def mass_matrix_dot(model, q, qd):
    """dH/dt = sum_k m_k (Jdot_k^T J_k + J_k^T Jdot_k); the rotational part is constant."""
    a, m, c, I, g = _params(model)
    Jac = _com_jacobians(model, q)
    dJac = _com_jacobian_rates(model, q, qd)
    X = np.einsum("k,kai,kaj->ij", m, Jac, dJac)
    return X + X.T


def coriolis_matrix(model, q, qd):
    """The Christoffel Coriolis matrix, exactly: C = sum_k m_k J_k^T Jdot_k.

    For a point mass with metric m J^T J the Christoffel symbols of the first kind are
    Gamma_{i,jl} = m (dr/dq_i) . (d^2 r / dq_j dq_l), so C_ij = sum_l Gamma_{i,jl} qd_l
    = m (dr/dq_i) . d/dt(dr/dq_j) = m (J^T Jdot)_ij. The rotational part of the kinetic
    energy, 1/2 I_k (jw_k qd)^2, has a constant Jacobian jw_k for planar bodies (absolute
    angle = sum of joint angles), so its metric is constant, its Christoffel symbols are
    zero and it adds nothing to C (there is no gyroscopic w x I w term in the plane).
    Then dH/dt - 2C = sum_k m_k (Jdot_k^T J_k - J_k^T Jdot_k) is skew-symmetric.
    """
    a, m, c, I, g = _params(model)
    Jac = _com_jacobians(model, q)
    dJac = _com_jacobian_rates(model, q, qd)
    return np.einsum("k,kai,kaj->ij", m, Jac, dJac)


def gravity(model, q):
    """G = dV/dq = -sum_k m_k J_k^T g  (V = -sum_k m_k g . r_k)."""
    a, m, c, I, g = _params(model)
    Jac = _com_jacobians(model, q)
    return -np.einsum("k,kai,a->i", m, Jac, g)


def kinetic_energy(model, q, qd):
    a, m, c, I, g = _params(model)
    w, vp, vr = _velocities(model, q, qd)
    return 0.5 * float(np.sum(m * np.sum(vr * vr, axis=1)) + np.sum(I * w * w))


def potential_energy(model, q):
    a, m, c, I, g = _params(model)
    theta, e, p, r = _kinematics(model, q)
    return -float(np.sum(m * (r @ g)))


def _rnea(model, q, qd, qdd, base_acc):
    """Planar recursive Newton-Euler in the world frame.

    Forward pass: absolute angular velocity/acceleration and the linear acceleration of
    every joint point and CoM, starting from the base acceleration ``base_acc`` (use -g to
    include gravity). Backward pass: force f_k exerted on link k by link k-1 and moment
    n_k about joint k; tau_k is the z moment.
    """
    a, m, c, I, g = _params(model)
    theta, e, p, r = _kinematics(model, q)
    n = len(a)
    w = np.cumsum(np.asarray(qd, dtype=float))
    al = np.cumsum(np.asarray(qdd, dtype=float))
    acc_p = np.zeros((n + 1, 2))          # acceleration of joint points p_0..p_n
    acc_r = np.zeros((n, 2))              # acceleration of the CoMs
    acc_p[0] = base_acc
    for k in range(n):
        dp = p[k + 1] - p[k]
        dr = r[k] - p[k]
        # a_B = a_A + alpha x (B - A) - w^2 (B - A)   (planar: w x (w x d) = -w^2 d)
        acc_p[k + 1] = acc_p[k] + al[k] * _cross_z(dp) - w[k] ** 2 * dp
        acc_r[k] = acc_p[k] + al[k] * _cross_z(dr) - w[k] ** 2 * dr
    tau = np.zeros(n)
    f_next = np.zeros(2)                  # force of link k on link k+1
    n_next = 0.0                          # moment of link k on link k+1, about p_(k+1)
    cross = lambda u, v: u[0] * v[1] - u[1] * v[0]
    for k in range(n - 1, -1, -1):
        F = m[k] * acc_r[k]
        f = F + f_next
        # moments about joint k (p[k]); no w x I w term for planar bodies
        nk = I[k] * al[k] + cross(r[k] - p[k], F) + n_next + cross(p[k + 1] - p[k], f_next)
        tau[k] = nk
        f_next, n_next = f, nk
    return tau


def coriolis(model, q, qd):
    """c = C(q, qd) qd by Newton-Euler with qdd = 0 and no gravity."""
    n = len(model.links)
    return _rnea(model, q, qd, np.zeros(n), np.zeros(2))


def inverse_dynamics(model, q, qd, qdd):
    """tau = H qdd + C qd + G by full RNEA (gravity as base acceleration -g)."""
    a, m, c, I, g = _params(model)
    return _rnea(model, q, qd, qdd, -g)


def forward_dynamics(model, q, qd, tau):
    """qdd = H^-1 (tau - C qd - G)."""
    H = mass_matrix(model, q)
    rhs = np.asarray(tau, dtype=float) - coriolis(model, q, qd) - gravity(model, q)
    return np.linalg.solve(H, rhs)
