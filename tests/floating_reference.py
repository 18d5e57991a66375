"""Reference engines for floating bases and ball joints, built from the robot's file by the
engines' own parsers (tests only): Pinocchio (a free-flyer root for a URDF; its MJCF parser for
MJCF), MuJoCo (an MJCF compiled as is; a URDF compiled by MuJoCo with a free joint added to
its root body through mjSpec), and the maps between their conventions and the generator's.

The generator's conventions are Pinocchio's (docs/spatial.md): a free joint's q is
[x, y, z, qx, qy, qz, qw] and its v is [linear, angular] velocity of the body in the BODY
frame; a ball joint's q is [qx, qy, qz, qw] and its v the angular velocity in the child frame;
its tau pairs with v by power. Two differences from Pinocchio's parse remain: a continuous
joint (a URDF continuous joint, an MJCF hinge without range) is one angle here and (cos, sin)
in Pinocchio. MuJoCo differs more: quaternions are w first, and a free joint's linear velocity
qvel[0:3] is the body origin's velocity in the WORLD frame, R v_body (R the body's
orientation), so that with T = diag(R, I, ..., I) (the free joint's linear rows) v_mj = T v,
M = T^T M_mj T, tau = T^T tau_mj, and its qacc[0:3] = d/dt (R v_lin) = R (a_lin + omega x v_lin).
"""
from __future__ import annotations

import re
import mujoco
import numpy as np
import pinocchio as pin

from generator.verification.engines.pinocchio_engine import dexp_inverse as engine_dexp_inverse


def stripped_urdf(text: str) -> str:
    """A URDF MuJoCo compiles without meshes, keeping every link (as tests/reference/test_mjcf.py)."""
    text = re.sub(r"<visual\b.*?</visual>|<collision\b.*?</collision>", "", text, flags=re.S)
    return text.replace("</robot>", '<mujoco><compiler fusestatic="false" balanceinertia="false" '
                                    'discardvisual="true"/></mujoco></robot>')


def pinocchio_model(path, gravity, floating: bool = True) -> pin.Model:
    """Pinocchio's own parse of the file: a URDF on a free-flyer root (`floating`), an MJCF
    as its parser reads it (a free joint where the file has one); `gravity` in the world."""
    path = str(path)
    if path.endswith(".urdf"):
        model = (pin.buildModelFromUrdf(path, pin.JointModelFreeFlyer()) if floating
                 else pin.buildModelFromUrdf(path))
    else:
        model = pin.buildModelFromMJCF(path)
        if model.njoints > 1 and model.joints[1].shortname() == "JointModelFreeFlyer":
            # MuJoCo's free joint has no placement (qpos is the body's pose in the world);
            # Pinocchio 4.1's parser leaves a translation there (its rotation is the identity),
            # which moves the whole robot: V alone sees it
            placement = model.jointPlacements[1]
            assert np.abs(placement.rotation - np.eye(3)).max() <= 1e-12
            model.jointPlacements[1] = pin.SE3.Identity()
    model.gravity = pin.Motion(np.asarray(gravity, dtype=float), np.zeros(3))
    return model


def mujoco_model(path, gravity, root: str | None = None) -> mujoco.MjModel:
    """MuJoCo's compile of the file, constraints (joint limits) off; a URDF with a free joint
    on its link `root` (MuJoCo's URDF import has none)."""
    spec = mujoco.MjSpec.from_file(str(path))
    if root is not None:
        spec.body(root).add_freejoint(name="root_joint")     # (Pinocchio's name)
    m = spec.compile()
    m.opt.gravity[:] = gravity
    m.opt.disableflags |= mujoco.mjtDisableBit.mjDSBL_CONSTRAINT
    return m


class Layout:
    """The generator's configuration layout of a Pinocchio model (joints 1.. in order):
    nq_i = 7 free, 4 ball, 1 otherwise (a continuous joint's angle), and the maps to and
    from Pinocchio's q."""

    def __init__(self, model: pin.Model):
        self.model = model
        self.kinds, self.idx_q, at = [], [], 0
        for i in range(1, model.njoints):
            short = model.joints[i].shortname()
            kind = ("free" if short == "JointModelFreeFlyer" else "ball" if short == "JointModelSpherical"
                    else "circle" if model.joints[i].nq == 2 else "scalar")
            self.kinds.append(kind)
            self.idx_q.append(at)
            at += {"free": 7, "ball": 4}.get(kind, 1)
        self.nq, self.nv = at, model.nv

    def to_pinocchio(self, q) -> np.ndarray:
        out = np.empty(self.model.nq)
        for i, (kind, at) in enumerate(zip(self.kinds, self.idx_q)):
            j = self.model.joints[i + 1]
            if kind == "circle":
                out[j.idx_q:j.idx_q + 2] = np.cos(q[at]), np.sin(q[at])
            else:
                out[j.idx_q:j.idx_q + j.nq] = q[at:at + j.nq]
        return out

    def from_pinocchio(self, q_pin) -> np.ndarray:
        out = np.empty(self.nq)
        for i, (kind, at) in enumerate(zip(self.kinds, self.idx_q)):
            j = self.model.joints[i + 1]
            x = q_pin[j.idx_q:j.idx_q + j.nq]
            out[at:at + (1 if kind == "circle" else j.nq)] = np.arctan2(x[1], x[0]) if kind == "circle" else x
        return out

    def random_q(self, rng) -> np.ndarray:
        """Positions in (-1, 1) m, unit quaternions uniform on SO(3), angles in (-pi, pi)."""
        q = np.empty(self.nq)
        for kind, at in zip(self.kinds, self.idx_q):
            if kind in ("free", "ball"):
                quat = rng.normal(size=4)
                start = at + (3 if kind == "free" else 0)
                q[at:start] = rng.uniform(-1, 1, start - at)
                q[start:start + 4] = quat / np.linalg.norm(quat)
            else:
                q[at] = rng.uniform(-np.pi, np.pi)
        return q

    def integrate(self, q, dv) -> np.ndarray:
        """q (+) dv by pin.integrate."""
        return self.from_pinocchio(pin.integrate(self.model, self.to_pinocchio(q), np.asarray(dv, float)))


def states(layout: Layout, count: int, seed: int):
    """(q, v, a, tau) at random: q by Layout.random_q, v in (-3, 3), a in (-10, 10), tau in (-20, 20)."""
    rng = np.random.default_rng(seed)
    for _ in range(count):
        nv = layout.nv
        yield layout.random_q(rng), rng.uniform(-3, 3, nv), rng.uniform(-10, 10, nv), rng.uniform(-20, 20, nv)


class MujocoMap:
    """The generator's (Pinocchio's) state and results in MuJoCo's convention and back, joint
    by joint by name (the module doc's T)."""

    def __init__(self, m: mujoco.MjModel, layout: Layout, names):
        self.m, self.layout = m, layout
        self.data = mujoco.MjData(m)
        self.joints = [m.joint(name) for name in names]
        self.dof = np.concatenate([np.arange(j.dofadr[0], j.dofadr[0] + {"free": 6, "ball": 3}.get(kind, 1))
                                   for j, kind in zip(self.joints, layout.kinds)])
        assert m.nv == layout.nv and sorted(self.dof) == list(range(m.nv))
        v_at = np.cumsum([0] + [{"free": 6, "ball": 3}.get(k, 1) for k in layout.kinds])
        self.free = [int(v_at[i]) for i, k in enumerate(layout.kinds) if k == "free"]

    def _t(self, q) -> np.ndarray:
        """T (nv x nv, ours -> MuJoCo's dof order and frames)."""
        nv = self.layout.nv
        t = np.zeros((nv, nv))
        t[self.dof, np.arange(nv)] = 1.0
        for at, qa in zip(self.free, [a for a, k in zip(self.layout.idx_q, self.layout.kinds) if k == "free"]):
            t[np.ix_(self.dof[at:at + 3], np.arange(at, at + 3))] = _rotation(q[qa + 3:qa + 7])
        return t

    def set(self, q, v, a=None):
        d = self.data
        for j, kind, at in zip(self.joints, self.layout.kinds, self.layout.idx_q):
            p = j.qposadr[0]
            if kind == "free":
                d.qpos[p:p + 3] = q[at:at + 3]
                d.qpos[p + 3:p + 7] = _w_first(q[at + 3:at + 7])
            elif kind == "ball":
                d.qpos[p:p + 4] = _w_first(q[at:at + 4])
            else:
                d.qpos[p] = q[at]
        t = self._t(q)
        d.qvel[:] = t @ v
        if a is not None:
            d.qacc[:] = t @ a + self._drift(q, v)
        return t

    def _drift(self, q, v) -> np.ndarray:
        """MuJoCo's qacc minus T a: R (omega x v_lin) on each free joint's linear dofs."""
        out = np.zeros(self.m.nv)
        free_q = [a for a, k in zip(self.layout.idx_q, self.layout.kinds) if k == "free"]
        for at, qa in zip(self.free, free_q):
            out[self.dof[at:at + 3]] = _rotation(q[qa + 3:qa + 7]) @ np.cross(v[at + 3:at + 6], v[at:at + 3])
        return out

    def mass_matrix(self, q) -> np.ndarray:
        t = self.set(q, np.zeros(self.layout.nv))
        mujoco.mj_forward(self.m, self.data)
        full = np.zeros((self.m.nv, self.m.nv))
        mujoco.mj_fullM(self.m, self.data, full)
        return t.T @ full @ t

    def inverse_dynamics(self, q, v, a) -> np.ndarray:
        t = self.set(q, v, a)
        mujoco.mj_inverse(self.m, self.data)
        return t.T @ self.data.qfrc_inverse

    def forward_dynamics(self, q, v, tau) -> np.ndarray:
        t = self.set(q, v)
        self.data.qfrc_applied[:] = t @ tau          # T orthogonal: T^-T = T
        mujoco.mj_forward(self.m, self.data)
        return t.T @ (self.data.qacc - self._drift(q, v))


def _w_first(quat) -> np.ndarray:
    return np.array([quat[3], quat[0], quat[1], quat[2]])


def _rotation(quat_xyzw) -> np.ndarray:
    return pin.Quaternion(np.asarray(quat_xyzw, dtype=float)).normalized().toRotationMatrix()


class PinocchioReference:
    """Pinocchio's functions in the generator's layout (H symmetric, derivatives along v)."""

    def __init__(self, model: pin.Model):
        self.model, self.data = model, model.createData()
        self.layout = Layout(model)
        # the same bodies without gravity: C qd on its own, not cancelled out of C qd + G
        self.model_nograv = model.copy()
        self.model_nograv.gravity = pin.Motion.Zero()
        self.data_nograv = self.model_nograv.createData()

    def _q(self, q):
        return self.layout.to_pinocchio(np.asarray(q, float))

    def mass_matrix(self, q):
        h = pin.crba(self.model, self.data, self._q(q))
        return np.triu(h) + np.triu(h, 1).T

    def inverse_dynamics(self, q, v, a):
        return pin.rnea(self.model, self.data, self._q(q), np.asarray(v, float), np.asarray(a, float)).copy()

    def coriolis(self, q, v):
        """C(q, v) v."""
        return pin.nonLinearEffects(self.model_nograv, self.data_nograv, self._q(q), np.asarray(v, float)).copy()

    def gravity(self, q):
        return pin.computeGeneralizedGravity(self.model, self.data, self._q(q)).copy()

    def forward_dynamics(self, q, v, tau):
        return pin.aba(self.model, self.data, self._q(q), np.asarray(v, float), np.asarray(tau, float)).copy()

    def kinetic_energy(self, q, v):
        """The bodies' kinetic energy (from their spatial velocities, forwardKinematics) and the
        rotors' (armature). Not computeKineticEnergy: Pinocchio 4.1's adds a different rotor
        term where a joint has nq != nv (it sums the armature over the wrong entries)."""
        v = np.asarray(v, float)
        pin.forwardKinematics(self.model, self.data, self._q(q), v)
        bodies = sum(0.5 * self.data.v[i].vector @ self.model.inertias[i].matrix() @ self.data.v[i].vector
                     for i in range(1, self.model.njoints))
        return float(bodies + 0.5 * v @ (self.model.armature * v))

    def potential_energy(self, q):
        return float(pin.computePotentialEnergy(self.model, self.data, self._q(q)))

    def inverse_dynamics_derivatives(self, q, v, a):
        dq, dv, _ = pin.computeRNEADerivatives(self.model, self.data, self._q(q), np.asarray(v, float),
                                               np.asarray(a, float))
        return dq.copy(), dv.copy()

    def forward_dynamics_derivatives(self, q, v, tau):
        """(qdd, dqdd/dq, dqdd/dv, H^-1)."""
        pin.computeABADerivatives(self.model, self.data, self._q(q), np.asarray(v, float), np.asarray(tau, float))
        minv = np.triu(self.data.Minv) + np.triu(self.data.Minv, 1).T
        return self.data.ddq.copy(), self.data.ddq_dq.copy(), self.data.ddq_dv.copy(), minv

    def centroidal_momentum(self, q, v) -> np.ndarray:
        """The momentum about the centre of mass in world axes, linear then angular."""
        return pin.computeCentroidalMomentum(self.model, self.data, self._q(q), np.asarray(v, float)).vector.copy()

    def integrate(self, q, dv):
        return self.layout.integrate(q, dv)


# RK4 tableau, as MuJoCo's mj_RungeKutta arranges it (and generator/verification/engines/pinocchio_engine.py)
RK4_A = ((0.5,), (0.0, 0.5), (0.0, 0.0, 1.0))
RK4_B = (1.0 / 6.0, 1.0 / 3.0, 1.0 / 3.0, 1.0 / 6.0)


def dexp_inverse(layout: Layout, theta, v) -> np.ndarray:
    """The engine's RKMK4 slope (pinocchio_engine.dexp_inverse) on the free and spherical
    joints' slices of this Pinocchio model."""
    slices = []
    for i, kind in enumerate(layout.kinds):
        if kind in ("free", "ball"):
            at = layout.model.joints[i + 1].idx_v
            slices.append(slice(at, at + (6 if kind == "free" else 3)))
    return engine_dexp_inverse(slices, theta, v)


def rk4_manifold_step(reference: PinocchioReference, h, q, v, tau):
    """One step of Runge-Kutta-Munthe-Kaas RK4 (RKMK4, MuJoCo's tableau): stage k at
    q (+) theta_k, theta_k = h sum_l A_kl k_l (pin.integrate), k_l = dexp^-1_(theta_l)(v_l)
    (dexp_inverse), v_k = v + h sum_l A_kl a_l, a = pin.aba; the step is q (+) h sum B_k k_k,
    v + h sum B_k a_k. The generated rk4_step's scheme (templates/source.c.j2)."""
    layout = reference.layout
    ks, accs = [np.array(v, float)], [reference.forward_dynamics(q, v, tau)]
    for row in RK4_A:
        theta = h * sum(c * kk for c, kk in zip(row, ks))
        vk = v + h * sum(c * ak for c, ak in zip(row, accs))
        ks.append(dexp_inverse(layout, theta, vk))
        accs.append(reference.forward_dynamics(reference.integrate(q, theta), vk, tau))
    return (reference.integrate(q, h * sum(b * kk for b, kk in zip(RK4_B, ks))),
            v + h * sum(b * ak for b, ak in zip(RK4_B, accs)))


def manifold_central(f, integrate, q, nv: int, step: float) -> np.ndarray:
    """Central differences of f along v-space increments: column k is
    (f(q (+) step e_k) - f(q (+) -step e_k)) / (2 step)."""
    cols = []
    for k in range(nv):
        e = np.zeros(nv)
        e[k] = step
        cols.append((np.asarray(f(integrate(q, e))) - np.asarray(f(integrate(q, -e)))) / (2 * step))
    return np.array(cols).T


def difference(layout: Layout, q0, q1) -> np.ndarray:
    """The v with q1 = q0 (+) v: pin.difference, but a continuous joint's angle difference taken
    from the angles (modulo 2 pi), not from their (cos, sin), where Pinocchio loses it below 1e-12."""
    q0, q1 = np.asarray(q0, float), np.asarray(q1, float)
    out = pin.difference(layout.model, layout.to_pinocchio(q0), layout.to_pinocchio(q1))
    for i, (kind, at) in enumerate(zip(layout.kinds, layout.idx_q)):
        if kind == "circle":
            out[layout.model.joints[i + 1].idx_v] = (q1[at] - q0[at] + np.pi) % (2 * np.pi) - np.pi
    return out
