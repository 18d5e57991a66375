"""MuJoCo reference engine for the planar arm.

The arm is written as an MJCF string (``mjcf(robot)``) and compiled by MuJoCo: a chain of
bodies, body i at the end of link i-1 (``pos="length_{i-1} 0 0"``, body 1 at the origin),
each with one hinge about z at its origin and an ``<inertial pos="com 0 0" mass=...
diaginertia="ixx iyy izz"/>``. No geoms, so nothing can collide, and nothing else enters the
equations of motion:

* ``<flag contact="disable" constraint="disable" spring="disable" damper="disable"/>``,
  no joint limits, damping, stiffness or frictionloss, no actuators, no fluid
  (density = viscosity = wind = 0), no gravcomp.
* ``actuation`` stays enabled: MuJoCo only calls ``mjcb_control`` when it is.

Inertia: MuJoCo refuses a body whose principal inertias are not all >= mjMINVAL (1e-15),
and checks the triangle inequality. The two axes that never enter planar joint-space
dynamics get ``ixx = iyy = izz/2 + 1e-9``; ``izz`` is the link's inertia exactly, except that
a link inertia below ``MIN_INERTIA`` (1e-12 kg m^2, e.g. a point mass with inertia 0) is
raised to it. That is the only place this model can differ from the RobotModel, by at most
1e-12 kg m^2 per link in H.

Numbers are written with ``repr`` (shortest round-trip form), so the compiled model holds
exactly the RobotModel's doubles.
"""
from __future__ import annotations

import numpy as np
import mujoco

from generator.engines import _step_count, _vector, friction_torque
from generator.model import RobotModel

UNUSED_AXIS_INERTIA = 1e-9     # added to ixx, iyy; they never enter planar dynamics
MIN_INERTIA = 1e-12            # floor for izz; MuJoCo rejects principal inertias < 1e-15


def _num(x: float) -> str:
    return repr(float(x))


def mjcf(robot: RobotModel, *, gravity=None, timestep: float = 1e-3) -> str:
    """The MJCF text of the arm. ``gravity`` overrides the model's (used for G-free copies)."""
    g = robot.gravity if gravity is None else gravity
    lines = [
        f'<mujoco model="{robot.name}">',
        '  <compiler angle="radian" inertiafromgeom="false" autolimits="true"/>',
        f'  <option timestep="{_num(timestep)}" integrator="RK4" '
        f'gravity="{" ".join(_num(c) for c in g)}" density="0" viscosity="0" wind="0 0 0">',
        '    <flag contact="disable" constraint="disable" spring="disable" damper="disable"/>',
        '  </option>',
        '  <worldbody>',
    ]
    pos = 0.0
    indent = "    "
    for i, link in enumerate(robot.links, start=1):
        izz = max(float(link.inertia), MIN_INERTIA)
        side = izz / 2 + UNUSED_AXIS_INERTIA
        lines += [
            f'{indent}<body name="link{i}" pos="{_num(pos)} 0 0">',
            f'{indent}  <joint name="joint{i}" type="hinge" axis="0 0 1" pos="0 0 0" '
            f'limited="false" damping="0" stiffness="0" armature="{_num(link.armature)}" '
            f'frictionloss="0"/>',
            f'{indent}  <inertial pos="{_num(link.com)} 0 0" mass="{_num(link.mass)}" '
            f'diaginertia="{_num(side)} {_num(side)} {_num(izz)}"/>',
        ]
        pos = float(link.length)
        indent += "  "
    for _ in robot.links:
        indent = indent[:-2]
        lines.append(f"{indent}</body>")
    lines += ["  </worldbody>", "</mujoco>", ""]
    return "\n".join(lines)


class MujocoArm:
    """The planar arm in MuJoCo.

    Attributes: ``robot``, ``n``, ``xml`` (the MJCF), ``model`` / ``data`` (with gravity) and
    ``model_nograv`` / ``data_nograv`` (gravity zero, for the velocity-product term, so
    C qd is not obtained by cancelling G out of ``qfrc_bias = C qd + G``).

    The query methods run the pipeline stages themselves (``mj_fwdPosition``,
    ``mj_fwdVelocity``, ``mj_fwdActuation``, ``mj_fwdAcceleration``, ``mj_fwdConstraint``)
    rather than ``mj_forward``: that is ``mj_forward`` minus sensors and minus the global
    ``mjcb_control`` hook, so calling them from inside a ``simulate`` torque function is safe.
    """

    def __init__(self, model: RobotModel):
        self.robot = model
        self.n = model.n
        self.xml = mjcf(model)
        self.model = mujoco.MjModel.from_xml_string(self.xml)
        self.data = mujoco.MjData(self.model)
        self.model_nograv = mujoco.MjModel.from_xml_string(mjcf(model, gravity=(0.0, 0.0, 0.0)))
        self.data_nograv = mujoco.MjData(self.model_nograv)
        if self.model.nv != self.n or self.model.nq != self.n:
            raise RuntimeError(f"MuJoCo compiled {self.model.nv} dofs for a {self.n}-link arm")

    # -- helpers -------------------------------------------------------------------------

    @staticmethod
    def _set_state(m, d, q, qd):
        d.qpos[:] = q
        d.qvel[:] = qd
        d.qacc[:] = 0.0
        d.qfrc_applied[:] = 0.0
        d.xfrc_applied[:] = 0.0
        mujoco.mj_fwdPosition(m, d)
        mujoco.mj_fwdVelocity(m, d)

    # -- joint-space quantities ----------------------------------------------------------

    def mass_matrix(self, q) -> np.ndarray:
        """H(q), dense via ``mj_fullM`` after ``mj_fwdPosition`` (which runs CRB)."""
        q = _vector(q, self.n, "q")
        m, d = self.model, self.data
        d.qpos[:] = q
        mujoco.mj_fwdPosition(m, d)
        H = np.zeros((self.n, self.n))
        mujoco.mj_fullM(m, d, H)
        return H

    def coriolis(self, q, qd) -> np.ndarray:
        """C(q, qd) qd = ``qfrc_bias`` of the zero-gravity model."""
        q, qd = _vector(q, self.n, "q"), _vector(qd, self.n, "qd")
        self._set_state(self.model_nograv, self.data_nograv, q, qd)
        return self.data_nograv.qfrc_bias.copy()

    def gravity(self, q) -> np.ndarray:
        """G(q) = ``qfrc_bias`` at zero velocity."""
        q = _vector(q, self.n, "q")
        self._set_state(self.model, self.data, q, np.zeros(self.n))
        return self.data.qfrc_bias.copy()

    def inverse_dynamics(self, q, qd, qdd) -> np.ndarray:
        """tau = ``qfrc_inverse`` from ``mj_inverse`` (= H qdd + qfrc_bias here)."""
        q, qd, qdd = (_vector(q, self.n, "q"), _vector(qd, self.n, "qd"),
                      _vector(qdd, self.n, "qdd"))
        m, d = self.model, self.data
        d.qpos[:] = q
        d.qvel[:] = qd
        d.qacc[:] = qdd
        mujoco.mj_inverse(m, d)
        return d.qfrc_inverse + friction_torque(self.robot, qd)

    def forward_dynamics(self, q, qd, tau) -> np.ndarray:
        """qdd with ``qfrc_applied = tau`` (no constraints, so qacc = qacc_smooth)."""
        q, qd, tau = (_vector(q, self.n, "q"), _vector(qd, self.n, "qd"),
                      _vector(tau, self.n, "tau"))
        m, d = self.model, self.data
        self._set_state(m, d, q, qd)
        d.qfrc_applied[:] = tau - friction_torque(self.robot, qd)
        mujoco.mj_fwdActuation(m, d)
        mujoco.mj_fwdAcceleration(m, d)
        mujoco.mj_fwdConstraint(m, d)
        return d.qacc.copy()

    # -- simulation ----------------------------------------------------------------------

    def simulate(self, duration, step, torque_fn, q0, qd0):
        """MuJoCo's own RK4 (``mjINT_RK4``, ``mj_step``), ``round(duration/step)`` steps.

        ``opt.timestep`` is set to ``step`` and a fresh ``MjData`` starts at ``time = 0``.
        The torque is applied as ``qfrc_applied`` from an ``mjcb_control`` callback, which
        ``mj_step`` reaches at every RK4 stage: once through its initial ``mj_forward``
        (time t, state x0) and three times through ``mj_forwardSkip`` inside
        ``mj_RungeKutta``, which sets ``d.time = t + c*h`` (c = 1/2, 1/2, 1) and
        ``d.qpos / d.qvel`` to the stage state before each call. The callback reads
        ``d.time``, ``d.qpos``, ``d.qvel`` and so calls ``torque_fn`` with the stage's own time
        and state: the scheme is the classical RK4 with time-dependent torque, exactly.
        (``mj_step1``/``mj_step2`` would not do: ``mj_step2`` falls back to Euler for RK4.)

        ``mjcb_control`` is process-global: the previous callback is restored afterwards,
        the callback ignores every MjData but this run's, and an exception raised by
        ``torque_fn`` is re-raised here after the step it occurred in.

        Returns ``(t, q, qd)``: t is ``d.time`` after each step, shape (steps+1,); q and qd
        (steps+1, n); row 0 is the initial state.
        """
        steps = _step_count(duration, step)
        n = self.n
        q0 = _vector(q0, n, "q0")
        qd0 = _vector(qd0, n, "qd0")
        m = self.model
        m.opt.timestep = float(step)
        m.opt.integrator = mujoco.mjtIntegrator.mjINT_RK4
        d = mujoco.MjData(m)
        d.time = 0.0
        d.qpos[:] = q0
        d.qvel[:] = qd0
        address = d._address
        errors: list[BaseException] = []

        def control(cb_m, cb_d):
            if cb_d._address != address:
                return
            if errors:
                cb_d.qfrc_applied[:] = 0.0
                return
            try:
                tau = torque_fn(float(cb_d.time), cb_d.qpos.copy(), cb_d.qvel.copy())
                cb_d.qfrc_applied[:] = (_vector(tau, n, "torque_fn(t, q, qd)")
                                        - friction_torque(self.robot, cb_d.qvel))
            except BaseException as exc:       # re-raised outside the C call
                errors.append(exc)
                cb_d.qfrc_applied[:] = 0.0

        ts = np.empty(steps + 1)
        qs = np.empty((steps + 1, n))
        vs = np.empty((steps + 1, n))
        ts[0], qs[0], vs[0] = d.time, q0, qd0
        previous = mujoco.get_mjcb_control()
        mujoco.set_mjcb_control(control)
        try:
            for k in range(1, steps + 1):
                mujoco.mj_step(m, d)
                if errors:
                    raise errors[0]
                ts[k], qs[k], vs[k] = d.time, d.qpos, d.qvel
        finally:
            mujoco.set_mjcb_control(previous)
        for w in d.warning:
            if w.number:
                raise RuntimeError(f"MuJoCo raised a warning during simulate: {w}")
        return ts, qs, vs
