"""Forward dynamics by the articulated-body algorithm (Featherstone), planar and unrolled.

O(n) operations, against O(n^3) for factorising H, so it wins beyond a handful of links.
Planar spatial vectors (omega, vx, vy) are kept in link frames: frame i sits at joint i
with x along link i, so joint i's motion subspace is S = (1, 0, 0), each link's spatial
inertia is constant (folded into the code), and the transform from frame i-1 needs only
cos q_i and sin q_i:

  X_i = [[1, 0, 0], [a s, c, s], [a c, -s, c]],   a = length of link i-1 (0 for i = 0)

Because I^a S = 0 after a joint's own inertia is removed, the articulated inertia handed
to the parent is a 2x2 block K, and X^T I^a X needs only K rotated by q_i (double angles).
"""
from __future__ import annotations

import sympy as sp

from .arm import PlanarArm


def _rotate_to_parent(d, K, c, s):
    """R K R^T for R = rotation by q (c, s), K = (Kxx, Kxy, Kyy) symmetric."""
    Kxx, Kxy, Kyy = K
    c2, s2 = d(c * c - s * s), d(2 * s * c)
    half_sum, half_diff = d((Kxx + Kyy) / 2), d((Kxx - Kyy) / 2)
    u = d(half_diff * c2 - Kxy * s2)
    return d(half_sum + u), d(half_diff * s2 + Kxy * c2), d(half_sum - u)


def articulated_body_forward_dynamics(arm: PlanarArm, qd, tau):
    """Return (qdd, pivots): qdd = H^-1 (tau - C qd - G); pivots D_i must be > 0."""
    qdd, pivots, _ = articulated_body_factors(arm, qd, tau)
    return qdd, pivots


def articulated_body_factors(arm: PlanarArm, qd, tau):
    """(qdd, pivots, factors): factors are the per-link vectors with which the same passes
    solve H x = b for any b at O(n) (templates/kernels.j2 articulated_solves): U = I^A S
    (U0, U1, U2), 1/D, and the transform from the parent (cos q, sin q, the parent's length)."""
    d, n, p = arm.tape.define, arm.n, arm.p
    cs = [(d(sp.cos(arm.q[i])), d(sp.sin(arm.q[i]))) for i in range(n)]
    parent_len = [0] + list(p.length[:-1])

    # Pass 1: link velocities (omega, vx, vy) in link frames, velocity-product accelerations,
    # and each link's own inertia and gyroscopic bias force.
    v, cbias, IA, pA = [], [], [], []
    w_prev, vx_prev, vy_prev = 0, 0, 0
    for i in range(n):
        c, s = cs[i]
        ty = d(vy_prev + parent_len[i] * w_prev)          # v at joint i, parent frame
        vx, vy = d(c * vx_prev + s * ty), d(c * ty - s * vx_prev)
        w = d(w_prev + qd[i])
        v.append((w, vx, vy))
        cbias.append((d(qd[i] * vy), d(-qd[i] * vx)))     # v x S qd (linear part only)
        # spatial inertia about joint i [[J, -MY, MX], [-MY, m, 0], [MX, 0, m]], and the bias
        # v x* (I v) = (w (MX vx + MY vy), -w (MX w + m vy), w (m vx - MY w))
        m, mc, my = p.mass[i], arm.mc[i], arm.my[i]
        IA.append([arm.J[i], -my, mc, m, 0, m])           # (00, 01, 02, 11, 12, 22)
        pA.append([d(mc * w * vx + my * w * vy), d(-w * (mc * w + m * vy)), d(w * (m * vx - my * w))])
        w_prev, vx_prev, vy_prev = w, vx, vy

    # Pass 2: articulated inertias and bias forces, tip to base.
    U, Dinv, u, pivots = [None] * n, [None] * n, [None] * n, []
    for i in reversed(range(n)):
        I00, I01, I02, I11, I12, I22 = IA[i]
        D = d(I00 + p.armature[i])          # the rotor adds to the joint's pivot only
        pivots.append(D)
        U[i] = (I00, I01, I02)
        Dinv[i] = d(1 / D)
        u[i] = d(tau[i] - pA[i][0])
        if i == 0:
            break
        # I^a = I^A - U U^T / D. Without a rotor (D = I00) its first row and column vanish
        # and only the 2x2 block K is left; a rotor leaves a00 and a0 = (a01, a02) behind.
        U1s, U2s = d(I01 * Dinv[i]), d(I02 * Dinv[i])
        K = (d(I11 - I01 * U1s), d(I12 - I01 * U2s), d(I22 - I02 * U2s))
        rigid = p.armature[i] == 0
        if rigid:
            a00, a01, a02 = 0, 0, 0
        else:
            U0s = d(I00 * Dinv[i])
            a00, a01, a02 = d(I00 - I00 * U0s), d(I01 - I00 * U1s), d(I02 - I00 * U2s)
        # p^a = p^A + I^a c + U u / D, with c = (0, cx, cy)
        cx, cy = cbias[i]
        uD = d(u[i] * Dinv[i])
        pa0 = tau[i] if rigid else d(pA[i][0] + a01 * cx + a02 * cy + I00 * uD)
        pa1 = d(pA[i][1] + K[0] * cx + K[1] * cy + I01 * uD)
        pa2 = d(pA[i][2] + K[1] * cx + K[2] * cy + I02 * uD)
        c, s = cs[i]
        a = parent_len[i]
        # X^T I^a X in the parent frame: with b = E^T a0 and K' = E^T K E,
        # [[a00 + 2 a b_y + a^2 K'_yy, b_x + a K'_xy, b_y + a K'_yy], [., K'_xx, K'_xy], [., ., K'_yy]]
        Kp = _rotate_to_parent(d, K, c, s)
        bx, by = (0, 0) if rigid else (d(c * a01 - s * a02), d(s * a01 + c * a02))
        parent = IA[i - 1]
        parent[0] = d(parent[0] + a00 + 2 * a * by + a * a * Kp[2])
        parent[1] = d(parent[1] + bx + a * Kp[1])
        parent[2] = d(parent[2] + by + a * Kp[2])
        parent[3] = d(parent[3] + Kp[0])
        parent[4] = d(parent[4] + Kp[1])
        parent[5] = d(parent[5] + Kp[2])
        # X^T p^a: linear part rotated back, moment picks up the lever a along parent x
        fx, fy = d(c * pa1 - s * pa2), d(s * pa1 + c * pa2)
        pA[i - 1] = [d(pA[i - 1][0] + pa0 + a * fy), d(pA[i - 1][1] + fx), d(pA[i - 1][2] + fy)]
    pivots.reverse()

    # Pass 3: accelerations, base to tip; gravity enters as the base acceleration -g.
    gx, gy = p.gravity
    ax_prev, ay_prev, alpha_prev = -gx, -gy, 0
    qdd = []
    for i in range(n):
        c, s = cs[i]
        ty = d(ay_prev + parent_len[i] * alpha_prev)
        ax = d(c * ax_prev + s * ty + cbias[i][0])
        ay = d(c * ty - s * ax_prev + cbias[i][1])
        _, U1, U2 = U[i]
        qdd_i = d((u[i] - U1 * ax - U2 * ay - U[i][0] * alpha_prev) * Dinv[i])
        qdd.append(qdd_i)
        alpha_prev = d(alpha_prev + qdd_i)
        ax_prev, ay_prev = ax, ay
    factors = [("aba_U0", [x[0] for x in U]), ("aba_U1", [x[1] for x in U]), ("aba_U2", [x[2] for x in U]),
               ("aba_Dinv", Dinv), ("aba_c", [c for c, _ in cs]), ("aba_s", [s for _, s in cs]),
               ("aba_a", [d(a) for a in parent_len])]
    return qdd, pivots, factors
