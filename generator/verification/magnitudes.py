"""Natural magnitudes of each output kind at a state: what "relative" error is relative to.

An output that happens to be near zero (G of a link along gravity, C qd of a one-link arm) is
judged against the size of the terms it is a sum of, not against itself; so is a derivative block
(dtau/dqd when qd moves joints whose motion couples to nothing: terms of size |H| |qd| summing to
~0). compare.py divides errors by max(|reference|, scale); the self-test bounds them by a
tolerance times that.
The kinds are the engine references' (generator/verification/engines/references.py Reference.magnitude).
"""
from __future__ import annotations

import math

import numpy as np

from ..model.joint_types import joint_type


def _travel(kind, q) -> float:
    """How far a joint's own q (its entries, None: any) moves the child origin: a 1-DOF joint's
    travel, a free joint's position |(x, y, z)| (the entries before its quaternion)."""
    if kind.nq == kind.nv:
        return kind.travel(None if q is None else q[0])
    return 0.0 if q is None or kind.nq == 4 else math.hypot(*q[:kind.nq - 4])


def _reaches(model, q) -> list[float]:
    """Per body, a bound on its frame origin's distance from the base: the offsets along its
    path from the base (model.parents), prismatic travel |q| (a free joint's position) at the
    state (any q: None)."""
    reach = []
    for j, parent, at in zip(model.joints, model.parents, model.idx_q):
        kind = joint_type(j)
        reach.append((reach[parent] if parent >= 0 else 0.0) + math.hypot(*j.origin.translation)
                     + _travel(kind, None if q is None else q[at:at + kind.nq]))
    return reach


def gravity_scale(model, q=None) -> float:
    """A bound on |G_1(q)|: |g| (in-plane for the planar arm: the rest, along its joint axes,
    does no work) times sum_j m_j r_j, r_j a bound on body j's CoM distance from the base (the
    offsets on its path, prismatic travel |q| at the state)."""
    total = sum(j.body.mass * (r + math.hypot(*j.body.com)) for j, r in zip(model.joints, _reaches(model, q)))
    return float(math.hypot(*model.gravity[:model.face.gravity_axes]) * total)


def reach_scale(model, q) -> float:
    """A bound on the distance of every joint and the tip (on the last body) from the base, m
    (at least 1)."""
    reach = _reaches(model, q)
    return max(1.0, *reach, reach[-1] + math.hypot(*model.tip.translation))


def friction_scale(model, qd) -> float:
    return float(sum(j.viscous_friction * abs(v) + j.coulomb_friction
                     for j, at in zip(model.joints, model.idx_v) for v in qd[at:at + joint_type(j).nv]))


def natural_scales(model, H, qd, qdd, tau, q=None) -> dict[str, float]:
    """The per-state scale s of the relative error of each magnitude kind (module docstring)."""
    H = np.asarray(H, dtype=float)
    h_inf = float(np.abs(H).sum(axis=1).max())
    qd_inf = float(np.max(np.abs(qd)))
    q = np.zeros(model.nq) if q is None else q
    s_c = h_inf * qd_inf ** 2
    s_g = gravity_scale(model, q)
    s_f = friction_scale(model, qd)
    return {
        "inertia": 0.0,
        "coriolis_matrix": h_inf * qd_inf,     # C and dtau/dqd = C + (dC/dqd) qd (+ viscous friction)
        "velocity": s_c,
        "gravity": s_g,
        "friction": s_f,
        "torque": h_inf * float(np.max(np.abs(qdd))) + s_c + s_g + s_f,
        "forward": (float(np.max(np.abs(tau))) + s_c + s_g + s_f) / h_inf,
        "energy": s_c,
        "length": reach_scale(model, q),
        "acceleration": reach_scale(model, q) * qd_inf ** 2,      # a frame's Jdot qd: |w|^2 r
        # dtau/dqd is judged as C is: its terms, of size |H| |qd|, cancel to ~0 when qd moves
        # joints that couple to nothing (viscous friction counts through the block's own largest
        # entry); dqdd/dqd = -H^-1 dtau/dqd the same over |H| (compare's tolerance carries
        # cond(H); the self-test's scale is ||H^-1||_2 |H| |qd|)
        "forward_velocity_derivative": qd_inf,
        # dtau/dq (dG/dq, dH/dq qdd at the states' qdd, d(C qd)/dq) and through H^-1 dqdd/dq,
        # H^-1 and dFD's qdd: each against its own largest entry (the dFD ones with FD's cond(H)
        # tolerance). dtau/dq's terms vanish together (sin q_j = 0), not by cancelling; torque's
        # scale, the bound of its terms, would widen its check 3-200x on the planar arm and the Panda.
        "derivative": 0.0,
        "forward_derivative": 0.0,
        "speed": qd_inf,       # a velocity (contact_impulse's v_plus: 0 when the contacts stop every joint)
        "contact": 0.0,        # contact forces and impulses: each against its own largest entry
    }
