"""Joint torques by the recursive Newton-Euler equations, O(n): inverse dynamics, and
C(q, qd) qd with qdd = 0 and no gravity."""
from __future__ import annotations

from .arm import PlanarArm, cross, dot


def newton_euler(arm: PlanarArm, qd, qdd, gravity=True):
    """Joint torques from the recursive Newton-Euler equations, O(n).

    With qdd = 0 and gravity=False this is C(q, qd) qd. Forward pass: joint-origin
    accelerations a_o (gravity enters as a base acceleration -g); backward pass: the
    force F_i on links i..n-1 and its moment P_i about o_i, which is tau_i.
    """
    d, n, p = arm.tape.define, arm.n, arm.p
    w = arm.angular_velocities(qd)
    gx, gy = arm.g if gravity else (0, 0)
    ao = (-gx, -gy)
    alpha, alphas = 0, []
    aos = []                      # joint-origin accelerations
    u = []                        # CoM acceleration relative to a_o, per unit com
    eao = []                      # e_i x a_o,i
    for i in range(n):
        ex, ey = arm.e[i]
        rx, ry = arm.r[i]
        alpha = d(alpha + qdd[i])
        alphas.append(alpha)
        w2 = d(w[i] * w[i])
        aos.append(ao)
        eao.append(d(cross(arm.e[i], ao)))
        # CoM acceleration a_o + com u + com_y z x u, u = alpha z x e - w^2 e: linear in the
        # first moment (m com, m com_y)
        u.append((d(-alpha * ey - w2 * ex), d(alpha * ex - w2 * ey)))
        ao = (d(ao[0] - alpha * ry - w2 * rx), d(ao[1] + alpha * rx - w2 * ry))
    tau = [None] * n
    F, P = (0, 0), 0
    for i in reversed(range(n)):
        # m c_i x a_c,i = MX_i (e_i x a_o,i) - MY_i (e_i . a_o,i) + alpha_i m |c_i|^2, the last
        # with the rotational inertia term in J_i; the lateral terms are written inline, so that
        # MY = 0 leaves no statement behind
        P = d(P + cross(arm.r[i], F) + arm.J[i] * alphas[i] + arm.mc[i] * eao[i]
              - arm.my[i] * dot(arm.e[i], aos[i]))
        m, mc, my = p.mass[i], arm.mc[i], arm.my[i]
        F = (d(F[0] + m * aos[i][0] + mc * u[i][0] - my * u[i][1]),
             d(F[1] + m * aos[i][1] + mc * u[i][1] + my * u[i][0]))
        tau[i] = d(P + p.armature[i] * qdd[i])
    return tau
