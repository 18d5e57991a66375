"""Pinocchio reference engine for the planar arm.

The ``pin.Model`` is assembled programmatically (no URDF): joint i is a ``JointModelRZ``
placed at the end of link i-1 (translation ``(length_{i-1}, 0, 0)``, no rotation; joint 1 at
the origin), and link i's inertia is ``pin.Inertia(mass, lever=(com, 0, 0), I3)`` with
``I3 = diag(ixx, iyy, inertia)`` about the centre of mass. Only the zz entry enters
joint-space quantities of a planar arm about z; ixx = iyy = inertia/2 + 1e-9 are chosen to
match what the MuJoCo engine has to give (MuJoCo rejects zero principal inertias), so the
two models are the same rigid bodies in 3-D as well.

Gravity is ``model.gravity = Motion(linear=gravity, angular=0)`` in the base frame.
Armature is the model's reflected rotor inertia N^2 I_m per joint (Pinocchio adds it to the
diagonal of H in crba, aba and rnea). Joint friction is not modelled by the engine: callers
add the model's friction torques to its results (friction_torque in generator.engines).
"""
from __future__ import annotations

import numpy as np
import pinocchio as pin

from generator.engines import _step_count, _vector, friction_torque
from generator.model import RobotModel

# Extra principal inertia on the two axes that never enter planar dynamics (see mujoco_engine).
UNUSED_AXIS_INERTIA = 1e-9

# RK4 tableau, arranged exactly as MuJoCo's mj_RungeKutta uses it (engine_forward.c).
_RK4_A = ((0.5,), (0.0, 0.5), (0.0, 0.0, 1.0))
_RK4_B = (1.0 / 6.0, 1.0 / 3.0, 1.0 / 3.0, 1.0 / 6.0)
_RK4_C = (0.5, 0.5, 1.0)


def link_inertia(link) -> pin.Inertia:
    """Spatial inertia of one link in its joint frame (x along the link)."""
    side = link.inertia / 2 + UNUSED_AXIS_INERTIA
    inertia = np.diag([side, side, float(link.inertia)])
    return pin.Inertia(float(link.mass), np.array([float(link.com), 0.0, 0.0]), inertia)


def build_model(robot: RobotModel) -> pin.Model:
    """A ``pin.Model`` of the planar arm: n RZ joints in a chain, fixed base."""
    model = pin.Model()
    model.name = robot.name
    parent = 0                                   # the universe (fixed base)
    placement = pin.SE3.Identity()               # joint 1 at the origin
    for i, link in enumerate(robot.links, start=1):
        joint = model.addJoint(parent, pin.JointModelRZ(), placement, f"joint{i}")
        model.appendBodyToJoint(joint, link_inertia(link), pin.SE3.Identity())
        placement = pin.SE3(np.eye(3), np.array([float(link.length), 0.0, 0.0]))
        parent = joint
    model.gravity = pin.Motion(np.array(robot.gravity, dtype=np.float64), np.zeros(3))
    model.armature = np.array([float(link.armature) for link in robot.links])
    model.damping = np.zeros(model.nv)
    model.friction = np.zeros(model.nv)
    return model


class PinocchioArm:
    """The planar arm in Pinocchio.

    Attributes: ``robot`` (the RobotModel), ``n``, ``model`` / ``data`` (with gravity) and
    ``model_nograv`` / ``data_nograv`` (same bodies, zero gravity, used for the velocity
    product term so that it is not obtained by cancelling G out of C qd + G).
    """

    def __init__(self, model: RobotModel):
        self.robot = model
        self.n = model.n
        self.model = build_model(model)
        self.data = self.model.createData()
        self.model_nograv = self.model.copy()
        self.model_nograv.gravity = pin.Motion.Zero()
        self.data_nograv = self.model_nograv.createData()

    # -- joint-space quantities ----------------------------------------------------------

    def mass_matrix(self, q) -> np.ndarray:
        """H(q), (n, n), symmetric (CRBA fills only the upper triangle)."""
        q = _vector(q, self.n, "q")
        upper = np.triu(pin.crba(self.model, self.data, q))
        return upper + np.triu(upper, 1).T

    def coriolis(self, q, qd) -> np.ndarray:
        """C(q, qd) qd: RNEA with zero acceleration on the zero-gravity model."""
        q, qd = _vector(q, self.n, "q"), _vector(qd, self.n, "qd")
        return pin.rnea(self.model_nograv, self.data_nograv, q, qd, np.zeros(self.n)).copy()

    def gravity(self, q) -> np.ndarray:
        """G(q)."""
        q = _vector(q, self.n, "q")
        return pin.computeGeneralizedGravity(self.model, self.data, q).copy()

    def inverse_dynamics(self, q, qd, qdd) -> np.ndarray:
        """tau = H qdd + C qd + G (RNEA)."""
        q, qd, qdd = (_vector(q, self.n, "q"), _vector(qd, self.n, "qd"),
                      _vector(qdd, self.n, "qdd"))
        return pin.rnea(self.model, self.data, q, qd, qdd) + friction_torque(self.robot, qd)

    def forward_dynamics(self, q, qd, tau) -> np.ndarray:
        """qdd = H^-1 (tau - C qd - G) (ABA)."""
        q, qd, tau = (_vector(q, self.n, "q"), _vector(qd, self.n, "qd"),
                      _vector(tau, self.n, "tau"))
        return pin.aba(self.model, self.data, q, qd, tau - friction_torque(self.robot, qd)).copy()

    # -- simulation ----------------------------------------------------------------------

    def simulate(self, duration, step, torque_fn, q0, qd0):
        """Classical RK4 on (q, qd) with ABA, ``round(duration/step)`` steps from t = 0.

        ``torque_fn(t, q, qd) -> tau`` is evaluated at every stage, at the stage's time and
        state: (t, x), (t + h/2, x1), (t + h/2, x2), (t + h, x3). The arithmetic is arranged
        as in MuJoCo's ``mj_RungeKutta`` (stage times ``t + c*h``, increments ``x0 + h*sum``,
        time advanced by ``t += h``) so the two engines integrate the same recurrence.

        Returns ``(t, q, qd)``: t has shape (steps+1,), q and qd (steps+1, n); row 0 is the
        initial state.
        """
        steps = _step_count(duration, step)
        h = float(step)
        n = self.n
        q = _vector(q0, n, "q0")
        v = _vector(qd0, n, "qd0")
        ts = np.empty(steps + 1)
        qs = np.empty((steps + 1, n))
        vs = np.empty((steps + 1, n))
        ts[0], qs[0], vs[0] = 0.0, q, v

        def accel(t, qi, vi):
            tau = _vector(torque_fn(t, qi.copy(), vi.copy()), n, "torque_fn(t, q, qd)")
            return pin.aba(self.model, self.data, qi, vi, tau - friction_torque(self.robot, vi)).copy()

        t = 0.0
        for k in range(1, steps + 1):
            xs_q, xs_v, fs = [q], [v], [accel(t, q, v)]
            for i in range(3):
                dq = np.zeros(n)
                dv = np.zeros(n)
                for j, a in enumerate(_RK4_A[i]):
                    if a:
                        dq += xs_v[j] * a
                        dv += fs[j] * a
                qi = q + dq * h
                vi = v + dv * h
                xs_q.append(qi)
                xs_v.append(vi)
                fs.append(accel(t + _RK4_C[i] * h, qi, vi))
            dq = np.zeros(n)
            dv = np.zeros(n)
            for j, b in enumerate(_RK4_B):
                dq += xs_v[j] * b
                dv += fs[j] * b
            v = v + dv * h
            q = q + dq * h
            t += h
            ts[k], qs[k], vs[k] = t, q, v
        return ts, qs, vs
