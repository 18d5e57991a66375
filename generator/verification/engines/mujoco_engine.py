"""MuJoCo reference engine for a ChainModel (the planar arm's too: generator.model.planar_loader).

Each model is written as an MJCF string and compiled by MuJoCo. No geoms, so nothing can
collide, and nothing else enters the equations of motion:

* ``<flag contact="disable" constraint="disable" spring="disable" damper="disable"/>``,
  no joint limits, damping, stiffness or frictionloss, no actuators, no fluid
  (density = viscosity = wind = 0), no gravcomp.
* ``actuation`` stays enabled: MuJoCo only calls ``mjcb_control`` when it is.

A site "tip" marks the tip frame (it has no mass and changes no dynamics).

**Chain** (``mjcf_chain``): written from the ChainModel, not from the URDF through MuJoCo's
own URDF compiler: the chain's base/tip selection, the welded side branches, the overlay's
rotor inertia and the DH files have no URDF to compile, and the URDF's own reading is
already checked independently by Pinocchio's parser (PinocchioArm.from_urdf). Body i sits at
joint i's origin (``pos``, and ``quat`` from the rotation by ``mju_mat2Quat``) in its parent
body (``chain.parents[i]``: body i-1 in a serial chain, nested bodies for a tree),
with a ``hinge`` (revolute) or ``slide`` (prismatic) joint at its origin along the axis, a
``ball`` (spherical) joint at its origin, or a ``free`` joint (the floating base's joint 0; its
qpos and qvel conventions are mapped by ``Convention``),
``armature`` = the reflected rotor inertia, and ``<inertial pos=com mass fullinertia>``.
MuJoCo diagonalises the inertia and refuses principal moments below 1e-15 or a violated
triangle inequality (A + B >= C, checked after its own rounding). A body whose smallest
principal moment is below ``INERTIA_FLOOR`` (1e-13 kg m^2), or whose triangle margin
A + B - C is below ``TRIANGLE_MARGIN`` (1e-13) times C (thin rods, point masses, the
planar arm as a chain), gets delta = 1e-13 kg m^2 + 1e-13 C added to its two smaller
principal moments (delta (1 - c c^T) added to its inertia, c the axis of C), to all three
when C itself is below the floor: every entry of H then differs from the ChainModel's by at
most delta per such body, the moment about the largest principal axis (the planar arm's
joint axis) stays exact, and no other body is changed.

Numbers are written with ``repr`` (shortest round-trip form), so the compiled model holds
exactly the model's doubles (quaternions are MuJoCo's own conversion of the rotations).
"""
from __future__ import annotations

import numpy as np
import mujoco

from generator.verification.engines import _step_count, _vector, friction_torque
from generator.model.chain import ChainModel
from generator.model.joint_types import joint_type
from generator.model.planar_loader import as_chain

INERTIA_FLOOR = 1e-13          # chain bodies: smallest principal moment MuJoCo is given, kg m^2
TRIANGLE_MARGIN = 1e-13        # chain bodies: least (A + B - C) / C left to MuJoCo's rounding


def _num(x: float) -> str:
    return repr(float(x))


def _nums(xs) -> str:
    return " ".join(_num(x) for x in xs)


def _header(name: str, gravity, timestep: float) -> list[str]:
    return [
        f'<mujoco model="{name}">',
        '  <compiler angle="radian" inertiafromgeom="false" autolimits="true" balanceinertia="false"/>',
        f'  <option timestep="{_num(timestep)}" integrator="RK4" '
        f'gravity="{_nums(gravity)}" density="0" viscosity="0" wind="0 0 0">',
        '    <flag contact="disable" constraint="disable" spring="disable" damper="disable"/>',
        '  </option>',
        '  <worldbody>',
    ]


FOOTER = ["  </worldbody>", "</mujoco>", ""]


def mujoco_inertia(body) -> np.ndarray:
    """The 3x3 inertia MuJoCo is given for a chain body (see the module doc for the floor)."""
    inertia = np.array(body.inertia_matrix(), dtype=np.float64)
    (a, b, c), axes = np.linalg.eigh(inertia)
    if a < INERTIA_FLOOR or a + b - c < TRIANGLE_MARGIN * c:
        lift = np.eye(3) if c < INERTIA_FLOOR else np.eye(3) - np.outer(axes[:, 2], axes[:, 2])
        inertia += (INERTIA_FLOOR + TRIANGLE_MARGIN * c) * lift
    return inertia


def _quat(transform) -> np.ndarray:
    quat = np.empty(4)
    mujoco.mju_mat2Quat(quat, np.array(transform.rotation, dtype=np.float64))
    return quat


def mjcf_chain(chain: ChainModel, *, gravity=None, timestep: float = 1e-3) -> str:
    """The MJCF text of a ChainModel (module doc); ``gravity`` overrides the model's. Each
    body is nested in its parent's (``chain.parents``, the world for -1), children in index
    order: MuJoCo numbers bodies and dofs depth-first in the file's order, which is the
    chain's (MujocoArm checks it)."""
    lines = _header(chain.name, chain.gravity if gravity is None else gravity, timestep)
    children = {i: [] for i in range(-1, chain.n)}
    for i, parent in enumerate(chain.parents):
        children[parent].append(i)
    # depth-first with an explicit stack (a chain of a hundred bodies nests a hundred deep):
    # a body index opens that body, ~index closes it
    stack = [(i, 2) for i in reversed(children[-1])]
    while stack:
        i, depth = stack.pop()
        indent = "  " * depth
        if i < 0:
            lines.append(f"{indent}</body>")
            continue
        joint, i3 = chain.joints[i], mujoco_inertia(chain.joints[i].body)
        kind = joint_type(joint)
        # (a ball or free joint has no axis; a free joint no anchor: it moves the body origin)
        axis = f' axis="{_nums(joint.axis)}"' if kind.nv == 1 else ""
        anchor = ' pos="0 0 0"' if kind.mujoco != "free" else ""
        lines += [
            f'{indent}<body name="{joint.name}" pos="{_nums(joint.origin.translation)}" '
            f'quat="{_nums(_quat(joint.origin))}">',
            f'{indent}  <joint name="{joint.name}" type="{kind.mujoco}"{axis}{anchor} '
            f'limited="false" damping="0" stiffness="0" armature="{_num(joint.armature)}" frictionloss="0"/>',
            f'{indent}  <inertial pos="{_nums(joint.body.com)}" mass="{_num(joint.body.mass)}" '
            f'fullinertia="{_nums([i3[0, 0], i3[1, 1], i3[2, 2], i3[0, 1], i3[0, 2], i3[1, 2]])}"/>',
        ]
        if i == chain.n - 1:         # the tip frame, in the last body's frame
            lines.append(f'{indent}  <site name="tip" pos="{_nums(chain.tip.translation)}" '
                         f'quat="{_nums(_quat(chain.tip))}"/>')
        stack.append((~i, depth))
        stack += [(c, depth + 1) for c in reversed(children[i])]
    return "\n".join(lines + FOOTER)


class Convention:
    """The model's (Pinocchio's) q and v against MuJoCo's qpos and qvel.

    A quaternion is (x, y, z, w) in q, (w, x, y, z) in qpos. A free joint's linear velocity is
    the base's in the BASE frame in v, in the WORLD frame in qvel: qvel = P v with P =
    diag(R, 1, ...), R the base's rotation (angular velocities are the body frame's in both).
    So H = P^T M P, generalised forces map as tau = P^T qfrc (power: tau . v = qfrc . qvel),
    and qacc = P vdot + Pdot v, Pdot v = (R (omega x v_lin), 0, ...). Without quaternions every
    map is the identity and nothing is computed."""

    def __init__(self, chain: ChainModel):
        self.quaternions = [a + joint_type(j).nq - 4 for a, j in zip(chain.idx_q, chain.joints)
                            if joint_type(j).nq != joint_type(j).nv]
        self.identity = not self.quaternions
        self.free = chain.floating

    def qpos(self, q) -> np.ndarray:
        out = np.array(q, dtype=np.float64)
        for a in self.quaternions:
            out[a:a + 4] = q[a + 3], q[a], q[a + 1], q[a + 2]
        return out

    def q(self, qpos) -> np.ndarray:
        out = np.array(qpos, dtype=np.float64)
        for a in self.quaternions:
            out[a:a + 4] = qpos[a + 1], qpos[a + 2], qpos[a + 3], qpos[a]
        return out

    def rotation(self, q) -> np.ndarray:
        """R of the base (the identity without a free joint)."""
        if not self.free:
            return np.eye(3)
        rotation = np.zeros(9)
        mujoco.mju_quat2Mat(rotation, self.qpos(q)[3:7])
        return rotation.reshape(3, 3)

    def _lin(self, x, matrix) -> np.ndarray:
        out = np.array(x, dtype=np.float64)
        if self.free:
            out[:3] = matrix @ out[:3]
        return out

    def qvel(self, q, v) -> np.ndarray:
        return self._lin(v, self.rotation(q))

    def v(self, q, qvel) -> np.ndarray:
        return self._lin(qvel, self.rotation(q).T)

    def force(self, q, qfrc) -> np.ndarray:
        """tau = P^T qfrc."""
        return self._lin(qfrc, self.rotation(q).T)

    def qfrc(self, q, tau) -> np.ndarray:
        """qfrc = P tau (P^-T = P: its blocks are rotations)."""
        return self._lin(tau, self.rotation(q))

    def drift(self, q, v) -> np.ndarray:
        """Pdot v."""
        out = np.zeros(len(v))
        if self.free:
            out[:3] = self.rotation(q) @ np.cross(v[3:6], v[:3])
        return out

    def qacc(self, q, v, vdot) -> np.ndarray:
        return self.qvel(q, vdot) + self.drift(q, v)

    def vdot(self, q, v, qacc) -> np.ndarray:
        return self.v(q, np.asarray(qacc) - self.drift(q, v))

    def matrix(self, q, M) -> np.ndarray:
        """P^T M P (M a matrix on qvel)."""
        if not self.free:
            return M
        R = self.rotation(q)
        out = np.array(M, dtype=np.float64)
        out[:3, :] = R.T @ out[:3, :]
        out[:, :3] = out[:, :3] @ R
        return out


class MujocoArm:
    """A ChainModel's chain in MuJoCo (a RobotModel is taken as its chain, as_chain).

    Attributes: ``robot``, ``n``, ``xml`` (the MJCF), ``model`` / ``data`` (with gravity) and
    ``model_nograv`` / ``data_nograv`` (gravity zero, for the velocity-product term, so
    C qd is not obtained by cancelling G out of ``qfrc_bias = C qd + G``).

    The query methods run the pipeline stages themselves (``mj_fwdPosition``,
    ``mj_fwdVelocity``, ``mj_fwdActuation``, ``mj_fwdAcceleration``, ``mj_fwdConstraint``)
    rather than ``mj_forward``: that is ``mj_forward`` minus sensors and minus the global
    ``mjcb_control`` hook, so calling them from inside a ``simulate`` torque function is safe.
    """

    def __init__(self, model):
        self.robot = model = as_chain(model)
        self.n, self.nq, self.nv = model.n, model.nq, model.nv
        self.xml = mjcf_chain(model)
        self.model = mujoco.MjModel.from_xml_string(self.xml)
        self.data = mujoco.MjData(self.model)
        self.model_nograv = mujoco.MjModel.from_xml_string(mjcf_chain(model, gravity=(0.0, 0.0, 0.0)))
        self.data_nograv = mujoco.MjData(self.model_nograv)
        if self.model.nv != self.nv or self.model.nq != self.nq:
            raise RuntimeError(f"MuJoCo compiled {self.model.nq} positions and {self.model.nv} dofs for a "
                               f"model of nq = {self.nq}, nv = {self.nv}")
        self.convention = Convention(model)
        # joint i must be MuJoCo's joint i, on its parent's body (body 0 is the world: body i + 1 is joint i's)
        names = [mujoco.mj_id2name(self.model, mujoco.mjtObj.mjOBJ_JOINT, i) for i in range(self.n)]
        if names != [j.name for j in model.joints] or list(self.model.body_parentid[1:] - 1) != list(model.parents):
            raise ValueError(f"MuJoCo orders the bodies of {model.name} otherwise than its parents "
                             f"{list(model.parents)} (not depth-first?)")
        self.tip_site = mujoco.mj_name2id(self.model, mujoco.mjtObj.mjOBJ_SITE, "tip")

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

    # -- joint-space quantities (q of nq, v, tau of nv in the model's convention: Convention) --

    def _state(self, m, d, q, qd=None):
        """Set (q, qd) in MuJoCo's convention and run position and velocity stages."""
        c = self.convention
        q = _vector(q, self.nq, "q")
        qd = np.zeros(self.nv) if qd is None else _vector(qd, self.nv, "qd")
        self._set_state(m, d, c.qpos(q), c.qvel(q, qd))
        return q, qd

    def mass_matrix(self, q) -> np.ndarray:
        """H(q), dense via ``mj_fullM`` after ``mj_fwdPosition`` (which runs CRB)."""
        q = _vector(q, self.nq, "q")
        m, d = self.model, self.data
        d.qpos[:] = self.convention.qpos(q)
        mujoco.mj_fwdPosition(m, d)
        H = np.zeros((self.nv, self.nv))
        mujoco.mj_fullM(m, d, H)
        return self.convention.matrix(q, H)

    def _inverse(self, m, d, q, qd, qdd) -> np.ndarray:
        """The rigid-body torques of ``mj_inverse`` in the model's convention."""
        c = self.convention
        d.qpos[:] = c.qpos(q)
        d.qvel[:] = c.qvel(q, qd)
        d.qacc[:] = c.qacc(q, qd, qdd)
        mujoco.mj_inverse(m, d)
        return c.force(q, d.qfrc_inverse)

    def coriolis(self, q, qd) -> np.ndarray:
        """C(q, qd) qd = ``qfrc_bias`` of the zero-gravity model (with a free joint, its
        inverse dynamics at vdot = 0: MuJoCo's qacc is then Pdot v)."""
        if not self.convention.identity:
            q, qd = _vector(q, self.nq, "q"), _vector(qd, self.nv, "qd")
            return self._inverse(self.model_nograv, self.data_nograv, q, qd, np.zeros(self.nv))
        q, qd = _vector(q, self.n, "q"), _vector(qd, self.n, "qd")
        self._set_state(self.model_nograv, self.data_nograv, q, qd)
        return self.data_nograv.qfrc_bias.copy()

    def gravity(self, q) -> np.ndarray:
        """G(q) = ``qfrc_bias`` at zero velocity."""
        q, _ = self._state(self.model, self.data, q)
        return self.convention.force(q, self.data.qfrc_bias)

    def inverse_dynamics(self, q, qd, qdd) -> np.ndarray:
        """tau = ``qfrc_inverse`` from ``mj_inverse`` (= H qdd + qfrc_bias here)."""
        q, qd, qdd = (_vector(q, self.nq, "q"), _vector(qd, self.nv, "qd"),
                      _vector(qdd, self.nv, "qdd"))
        return self._inverse(self.model, self.data, q, qd, qdd) + friction_torque(self.robot, qd)

    def forward_dynamics(self, q, qd, tau) -> np.ndarray:
        """qdd with ``qfrc_applied = tau`` (no constraints, so qacc = qacc_smooth)."""
        m, d = self.model, self.data
        q, qd = self._state(m, d, q, qd)
        tau = _vector(tau, self.nv, "tau")
        d.qfrc_applied[:] = self.convention.qfrc(q, tau - friction_torque(self.robot, qd))
        mujoco.mj_fwdActuation(m, d)
        mujoco.mj_fwdAcceleration(m, d)
        mujoco.mj_fwdConstraint(m, d)
        return self.convention.vdot(q, qd, d.qacc) if not self.convention.identity else d.qacc.copy()

    @property
    def has_coriolis_matrix(self) -> bool:
        """Whether coriolis_matrix can give C: not with quaternions in q (see there)."""
        return self.convention.identity

    def coriolis_matrix(self, q, qd) -> np.ndarray:
        """The Christoffel C(q, qd), recovered from MuJoCo's velocity product alone.

        c(v) = C(q, v) v = sum_jk Gamma_ijk v_j v_k is a quadratic form whose coefficients,
        the Christoffel symbols, are symmetric in j, k; polarisation gives each one from
        ``qfrc_bias`` (zero gravity) at v = e_j and v = e_j + e_k:
        Gamma_.jk = (c(e_j + e_k) - c(e_j) - c(e_k)) / 2, then C_ij = sum_k Gamma_ijk qd_k.
        (A free joint's v is not the derivative of coordinates: its C is not Christoffel's,
        and MuJoCo gives none.)"""
        if not self.convention.identity:
            raise ValueError("MuJoCo's velocity product gives no Coriolis matrix of a model with "
                             "quaternion joints (their v is not the derivative of coordinates)")
        q, qd = _vector(q, self.n, "q"), _vector(qd, self.n, "qd")
        m, d, n = self.model_nograv, self.data_nograv, self.n
        self._set_state(m, d, q, np.zeros(n))

        def bias(v):
            d.qvel[:] = v
            mujoco.mj_fwdVelocity(m, d)
            return d.qfrc_bias.copy()

        eye = np.eye(n)
        single = [bias(eye[j]) for j in range(n)]
        gamma = np.empty((n, n, n))
        for j in range(n):
            gamma[:, j, j] = single[j]
            for k in range(j + 1, n):
                gamma[:, j, k] = gamma[:, k, j] = (bias(eye[j] + eye[k]) - single[j] - single[k]) / 2
        return gamma @ qd

    # -- energies and kinematics ---------------------------------------------------------

    def kinetic_energy(self, q, qd) -> float:
        """1/2 qd^T M qd with armature (``mj_energyVel``)."""
        self._state(self.model, self.data, q, qd)
        mujoco.mj_energyVel(self.model, self.data)
        return float(self.data.energy[1])

    def potential_energy(self, q) -> float:
        """-sum m g . p_com (``mj_energyPos``; springs are disabled)."""
        self._state(self.model, self.data, q)
        mujoco.mj_energyPos(self.model, self.data)
        return float(self.data.energy[0])

    def forward_kinematics(self, q) -> np.ndarray:
        """The tip frame's pose in the base (world) frame, 4x4 homogeneous."""
        self._state(self.model, self.data, q)
        pose = np.eye(4)
        pose[:3, :3] = self.data.site_xmat[self.tip_site].reshape(3, 3)
        pose[:3, 3] = self.data.site_xpos[self.tip_site]
        return pose

    def joint_origins(self, q) -> np.ndarray:
        """(n, 3): each body frame's origin (joint i's frame moved by q_i) in the base frame."""
        self._state(self.model, self.data, q)
        return self.data.xpos[1:].copy()

    def tip_jacobian(self, q) -> np.ndarray:
        """(6, nv): linear rows first, at the tip's origin, world axes (``mj_jacSite``; J P
        with a free joint)."""
        q, _ = self._state(self.model, self.data, q)
        jacp, jacr = np.zeros((3, self.nv)), np.zeros((3, self.nv))
        mujoco.mj_jacSite(self.model, self.data, jacp, jacr, self.tip_site)
        J = np.vstack([jacp, jacr])
        if self.convention.free:
            J[:, :3] = J[:, :3] @ self.convention.rotation(q)
        return J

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

        Returns ``(t, q, qd)``: t is ``d.time`` after each step, shape (steps+1,); q (steps+1,
        nq) and qd (steps+1, nv) in the model's convention (Convention); row 0 is the initial
        state. (MuJoCo moves a free joint's position and orientation separately, mj_integratePos,
        not along SE(3)'s exponential as Pinocchio's integrate: a floating base's trajectory
        agrees with the generated RK4 to the schemes' order, not to rounding.)
        """
        steps = _step_count(duration, step)
        n, c = self.nv, self.convention
        q0 = _vector(q0, self.nq, "q0")
        qd0 = _vector(qd0, n, "qd0")
        m = self.model
        m.opt.timestep = float(step)
        m.opt.integrator = mujoco.mjtIntegrator.mjINT_RK4
        d = mujoco.MjData(m)
        d.time = 0.0
        d.qpos[:] = c.qpos(q0)
        d.qvel[:] = c.qvel(q0, qd0)
        address = d._address
        errors: list[BaseException] = []

        def control(cb_m, cb_d):
            if cb_d._address != address:
                return
            if errors:
                cb_d.qfrc_applied[:] = 0.0
                return
            try:
                q = c.q(cb_d.qpos)
                v = c.v(q, cb_d.qvel)
                tau = torque_fn(float(cb_d.time), q, v)
                cb_d.qfrc_applied[:] = c.qfrc(q, _vector(tau, n, "torque_fn(t, q, qd)")
                                              - friction_torque(self.robot, v))
            except BaseException as exc:       # re-raised outside the C call
                errors.append(exc)
                cb_d.qfrc_applied[:] = 0.0

        ts = np.empty(steps + 1)
        qs = np.empty((steps + 1, self.nq))
        vs = np.empty((steps + 1, n))
        ts[0], qs[0], vs[0] = d.time, q0, qd0
        previous = mujoco.get_mjcb_control()
        mujoco.set_mjcb_control(control)
        try:
            for k in range(1, steps + 1):
                mujoco.mj_step(m, d)
                if errors:
                    raise errors[0]
                ts[k], qs[k] = d.time, c.q(d.qpos)
                vs[k] = c.v(qs[k], d.qvel)
        finally:
            mujoco.set_mjcb_control(previous)
        for w in d.warning:
            if w.number:
                raise RuntimeError(f"MuJoCo raised a warning during simulate: {w}")
        return ts, qs, vs
