"""Named frames (ChainModel.generated_frames): placements, Jacobians and acceleration drifts, base axes.

A frame f sits on body b at the constant placement (X_R, X_p) in b's file frame; the
derivation frame of b is that file frame turned by F_b (frames.reduced_frames, SpatialChain.turn),
so in the derivation frame it is (F_b^T X_R, F_b^T X_p) and in the base frame, with
kinematics.frames()' (R_b, o_b):

  R_f = R_b F_b^T X_R,   p_f = o_b + R_b F_b^T X_p      (a frame on the base, b = -1: X itself).

Jacobian (LOCAL_WORLD_ALIGNED, as tip_jacobian): column k of joint i supporting b is the joint
model's jacobian_column at lever p_f - o_i, 0 for the joints of other branches; rows (v, w).

Drift: the classical acceleration of the frame's origin at qdd = 0, d/dt (J v) - J vdot =
Jdot v (Pinocchio's getFrameClassicalAcceleration, LOCAL_WORLD_ALIGNED, after
forwardKinematics(q, v, 0)). Base to leaves in base axes, with (s_v, s_w) joint i's columns at
o_i (lever 0) and w_r = s_w v_i, v_r = s_v v_i its relative motion (both fixed in the child
frame, so they turn with omega_i), r = o_i - o_l:

  omega_i = omega_l + w_r,  vo_i = vo_l + omega_l x r + v_r          (vo: the origin's velocity)
  alpha_i = alpha_l + omega_l x w_r
  a_i = a_l + alpha_l x r + omega_l x (omega_l x r + v_r) + omega_i x v_r,

and at the frame, r_f = p_f - o_b: a_f = a_b + alpha_b x r_f + omega_b x (omega_b x r_f),
alpha_f = alpha_b (the base at rest: all zero).
"""
from __future__ import annotations

import sympy as sp

from ..tree import ancestors
from .frames import SpatialChain, _exact_entry, matvec, transposed_matvec
from .kinematics import frames
from .vectors import ZERO, add, cross

_BASE = (((1, 0, 0), (0, 1, 0), (0, 0, 1)), (0, 0, 0))


def _on_body(chain: SpatialChain, frame):
    """(E, t): the frame's placement in its body's derivation frame, exact."""
    R = [list(row) for row in frame.placement.matrix()]
    t = list(frame.placement.translation)
    if frame.body >= 0:
        Ft = chain.turn[frame.body].T
        R, t = Ft @ R, Ft @ t
    return (tuple(tuple(_exact_entry(x) for x in row) for row in R), tuple(_exact_entry(x) for x in t))


def frame_poses(chain: SpatialChain, bodies=None, of=None):
    """[(R_f rows, p_f)] of the model's generated frames (or of the Frames `of`), base frame;
    `bodies`: frames()' poses."""
    d = chain.tape.define
    bodies = frames(chain)[0] if bodies is None else bodies
    out = []
    for frame in chain.model.generated_frames if of is None else of:
        R, o = bodies[frame.body] if frame.body >= 0 else _BASE
        E, t = _on_body(chain, frame)
        p = tuple(d(o[r] + sum((R[r][k] * t[k] for k in range(3)), 0)) for r in range(3))
        out.append((tuple(tuple(d(x) for x in transposed_matvec(E, R[r])) for r in range(3)), p))
    return out


def frame_placements(chain: SpatialChain):
    """k x 12: each frame's [R | p], row-major."""
    return [v for R, p in frame_poses(chain) for r in range(3) for v in (*R[r], p[r])]


def frame_jacobians(chain: SpatialChain, of=None):
    """k x 6 x nv, row-major per frame, linear rows first (the generated frames, or `of`)."""
    d = chain.tape.define
    bodies = frames(chain)[0]
    out = []
    of = chain.model.generated_frames if of is None else of
    for frame, (_, p) in zip(of, frame_poses(chain, bodies, of)):
        support = {frame.body, *ancestors(chain.parents, frame.body)} if frame.body >= 0 else set()
        columns = []
        for i, ((R, o), joint) in enumerate(zip(bodies, chain.joints)):
            if i not in support:
                columns += [(sp.S.Zero,) * 6] * joint.nv
                continue
            lever = lambda: tuple(d(p[k] - o[k]) for k in range(3))
            columns += [tuple(d(x) for x in linear) + tuple(angular)
                        for linear, angular in joint.jacobian_column(R, lever)]
        out += [column[row] for row in range(6) for column in columns]
    return out


def _body_accelerations(chain: SpatialChain, bodies, qd):
    """Per body (omega, alpha, a) at qdd = 0, base axes (module doc)."""
    d = lambda v: tuple(chain.tape.define(x) for x in v)
    rest = (ZERO, ZERO, ZERO)
    out = []
    for i, ((R, o), joint) in enumerate(zip(bodies, chain.joints)):
        parent = chain.parents[i]
        w_l, al_l, a_l = out[parent] if parent >= 0 else rest
        o_l = bodies[parent][1] if parent >= 0 else ZERO
        rates = chain.rates(i, qd)
        columns = joint.jacobian_column(R, lambda: ZERO)
        v_r = d(add(*(tuple(x * rate for x in linear) for (linear, _), rate in zip(columns, rates))))
        w_r = d(add(*(tuple(x * rate for x in angular) for (_, angular), rate in zip(columns, rates))))
        r = d(o[k] - o_l[k] for k in range(3))
        w = d(add(w_l, w_r))
        al = d(add(al_l, cross(w_l, w_r)))
        a = d(add(a_l, cross(al_l, r), cross(w_l, d(add(cross(w_l, r), v_r))), cross(w, v_r)))
        out.append((w, al, a))
    return out


def frame_accelerations_drift(chain: SpatialChain, qd, of=None):
    """k x 6: each frame origin's classical acceleration at qdd = 0 (Jdot v), linear first (the
    generated frames, or `of`)."""
    d = lambda v: tuple(chain.tape.define(x) for x in v)
    bodies = frames(chain)[0]
    moving = _body_accelerations(chain, bodies, qd)
    out = []
    of = chain.model.generated_frames if of is None else of
    for frame, (_, p) in zip(of, frame_poses(chain, bodies, of)):
        if frame.body < 0:
            out += [sp.S.Zero] * 6
            continue
        w, al, a = moving[frame.body]
        r = d(p[k] - bodies[frame.body][1][k] for k in range(3))
        out += [*d(add(a, cross(al, r), cross(w, d(cross(w, r))))), *al]
    return out
