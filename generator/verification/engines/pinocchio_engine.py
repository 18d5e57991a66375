"""Pinocchio reference engine for a ChainModel (the planar arm's too: generator.model.planar_loader).

**Chain.** ``PinocchioArm(chain)`` assembles the ChainModel programmatically: one joint per
ChainJoint at its ``origin`` on its parent's joint (``chain.parents``: a tree as well), ``JointModelRX/RY/RZ`` (``PX/PY/PZ``) when the axis is +x, +y or
+z exactly, ``JointModelRevoluteUnaligned`` (``PrismaticUnaligned``) otherwise, the body's
inertia about its CoM, and the frame "tip" at ``chain.tip``. Continuous joints are plain
revolute joints here (q is the angle). ``PinocchioArm.from_urdf(path, chain)`` instead lets
Pinocchio parse the URDF itself (``buildModelFromUrdf``) and locks every joint that is not one
of the chain's moving joints at its neutral configuration or a given value
(``buildReducedModel``), so the URDF loader's reading of the file, its tree and its joint
order included, is checked by an independent parser; only the selection (base, tip, joint
names, locked values), gravity, rotor inertia and friction come from the ChainModel. A floating
chain (ChainModel.floating) is parsed with a ``pin.JointModelFreeFlyer()`` root, whose joint
"root_joint" is the loader's; its q, v and ``integrate`` are Pinocchio's own (the chain's
conventions), and ``simulate`` moves q on the manifold.
Pinocchio's continuous joints (``JointModelRUBZ``...) have nq = 2: q (the angle) is
converted to (cos q, sin q). When the base link is not the URDF's root, gravity is rotated
into Pinocchio's world frame and kinematic results are brought back into the base frame.

Gravity is ``model.gravity = Motion(linear=gravity, angular=0)`` in the base frame.
Armature is the model's reflected rotor inertia N^2 I_m per joint (Pinocchio adds it to the
diagonal of H in crba, aba and rnea; kinetic_energy adds it too). Joint friction
is not modelled by the engine: callers add the model's friction torques to its results
(friction_torque in generator.verification.engines).
"""
from __future__ import annotations

import numpy as np
import pinocchio as pin

from generator.verification.engines import (_step_count, _vector, coulomb_law, friction_derivative, friction_torque,
                                           per_dof)
from generator.model.chain import SNAP_TOLERANCE, ChainModel
from generator.model.joint_types import joint_type
from generator.model.planar_loader import as_chain
from generator.model.standard_parameters import standard_parameters
from generator.model.urdf import snapped_urdf_text

def _bracket(x, y) -> np.ndarray:
    """The Lie bracket [x, y] of so(3) (3-vectors: x cross y) or se(3) ((v, omega):
    (omega_x cross v_y - omega_y cross v_x, omega_x cross omega_y))."""
    if len(x) == 3:
        return np.cross(x, y)
    return np.concatenate([np.cross(x[3:], y[:3]) - np.cross(y[3:], x[:3]), np.cross(x[3:], y[3:])])


def dexp_inverse(slices, theta, v) -> np.ndarray:
    """dexp^-1_theta(v) to fourth order, v + [theta, v]/2 + [theta, [theta, v]]/12, on each
    free or spherical joint's slice of v (`slices`), v itself elsewhere: RKMK4's slope."""
    if not slices:
        return v
    out = np.array(v, dtype=float)
    for s in slices:
        b = _bracket(theta[s], v[s])
        out[s] = v[s] + b / 2 + _bracket(theta[s], b) / 12
    return out


# Pinocchio's 10 dynamic parameters per body (Inertia.toDynamicParameters): m, m c and the
# inertia about the body frame's origin in the order xx, xy, yy, xz, yz, zz.
PINOCCHIO_PARAMETER = {"M": 0, "MX": 1, "MY": 2, "MZ": 3, "XX": 4, "XY": 5, "YY": 6, "XZ": 7,
                       "YZ": 8, "ZZ": 9}

# RK4 tableau, arranged exactly as MuJoCo's mj_RungeKutta uses it (engine_forward.c).
_RK4_A = ((0.5,), (0.0, 0.5), (0.0, 0.0, 1.0))
_RK4_B = (1.0 / 6.0, 1.0 / 3.0, 1.0 / 3.0, 1.0 / 6.0)
_RK4_C = (0.5, 0.5, 1.0)


def se3(transform) -> pin.SE3:
    """A ChainModel Transform as a pin.SE3."""
    return pin.SE3(np.array(transform.rotation, dtype=np.float64).reshape(3, 3),
                   np.array(transform.translation, dtype=np.float64))


_UNIT_AXES = {(1.0, 0.0, 0.0): "X", (0.0, 1.0, 0.0): "Y", (0.0, 0.0, 1.0): "Z"}


def joint_model(joint):
    """Pinocchio's joint for a ChainJoint (the joint type's names): aligned when the axis is
    a unit axis, else unaligned; a joint without an axis (spherical, free) by its name alone."""
    kind, axis = joint_type(joint), _UNIT_AXES.get(tuple(joint.axis))
    if not kind.axial:
        return getattr(pin, f"JointModel{kind.pinocchio_aligned}")()
    if axis is not None:
        return getattr(pin, f"JointModel{kind.pinocchio_aligned}{axis}")()
    return getattr(pin, f"JointModel{kind.pinocchio_unaligned}")(np.array(joint.axis, dtype=np.float64))


def body_inertia(body) -> pin.Inertia:
    return pin.Inertia(float(body.mass), np.array(body.com, dtype=np.float64),
                       np.array(body.inertia_matrix(), dtype=np.float64))


def build_chain_model(chain: ChainModel) -> pin.Model:
    """A ``pin.Model`` of the ChainModel, joint by joint on its parent's joint (joint id
    parents[i] + 1, 0 the universe), with the frame "tip" on the last joint and the chain's
    named frames (ChainModel.frames) as operational frames."""
    model = pin.Model()
    model.name = chain.name
    for joint, parent in zip(chain.joints, chain.parents):
        jid = model.addJoint(parent + 1, joint_model(joint), se3(joint.origin), joint.name)
        model.appendBodyToJoint(jid, body_inertia(joint.body), pin.SE3.Identity())
    model.addFrame(pin.Frame("tip", jid, se3(chain.tip), pin.FrameType.OP_FRAME))
    for frame in chain.frames:          # the named frames, on their bodies' joints (0: the universe)
        model.addFrame(pin.Frame(frame.name, frame.body + 1, se3(frame.placement), pin.FrameType.OP_FRAME))
    _set_joint_data(model, chain, np.array(chain.gravity, dtype=np.float64))
    return model


def _set_joint_data(model: pin.Model, chain: ChainModel, gravity) -> None:
    model.gravity = pin.Motion(gravity, np.zeros(3))
    model.armature = per_dof(chain, [float(j.armature) for j in chain.joints])
    model.damping = np.zeros(model.nv)
    model.friction = np.zeros(model.nv)


def _snapped(placement: pin.SE3) -> pin.SE3:
    """The placement with rotation entries within SNAP_TOLERANCE of 0 or +-1 set to them."""
    r = placement.rotation.copy()
    near = np.round(r)
    r[np.abs(r - near) <= SNAP_TOLERANCE] = near[np.abs(r - near) <= SNAP_TOLERANCE]
    return pin.SE3(r, placement.translation.copy())


def reduced_urdf_model(path, chain: ChainModel, *, snap: bool = True):
    """(model, base placement in Pinocchio's world) from the URDF itself: every joint but the
    chain's moving joints locked at its value in chain.locked (--lock), else at its neutral
    configuration (0; (1, 0) for continuous). A tree keeps all its branches; Pinocchio reads a
    mimic joint as an independent joint (mimic=False), as the chain does, or locks it like any
    other joint the chain does not move. The joints must come out in the chain's order
    (Pinocchio's depth-first order of the file) and hang on the chain's parents.

    `snap` gives Pinocchio the geometry the loader made of the file: the URDF with its written
    right angles snapped (urdf.snapped_urdf_text) when the chain was loaded with them snapped
    (chain.snapped), and the rotation entries of the joint and frame placements rounded as the
    loaders do (chain.SNAP_TOLERANCE), so that "1.5708" for pi/2, read literally by Pinocchio,
    does not count as a disagreement of the parse."""
    # a floating base: Pinocchio's free flyer as the root joint ("root_joint", the loader's name too)
    root = (pin.JointModelFreeFlyer(),) if chain.floating else ()
    if snap and chain.snapped:
        full = pin.buildModelFromXML(snapped_urdf_text(path), *root)
    else:
        full = pin.buildModelFromUrdf(str(path), *root)
    if snap:
        for i in range(1, full.njoints):
            full.jointPlacements[i] = _snapped(full.jointPlacements[i])
        for i in range(len(full.frames)):
            frame = full.frames[i]
            frame.placement = _snapped(frame.placement)
            full.frames[i] = frame
    keep = {j.name for j in chain.joints}
    missing = keep - set(full.names)
    if missing:
        raise ValueError(f"Pinocchio's model of {path} has no joint {', '.join(sorted(missing))}")
    lock = [jid for jid in range(1, full.njoints) if full.names[jid] not in keep]
    q_ref = pin.neutral(full)
    for name, value in chain.locked:
        jid = full.getJointId(name)
        q_ref[full.idx_qs[jid]:full.idx_qs[jid] + full.nqs[jid]] = \
            (np.cos(value), np.sin(value)) if full.nqs[jid] == 2 else value
    model = pin.buildReducedModel(full, lock, q_ref) if lock else full
    if [model.names[i] for i in range(1, model.njoints)] != [j.name for j in chain.joints]:
        raise ValueError(f"Pinocchio orders the joints of {path} differently from the chain")
    if [model.parents[i] - 1 for i in range(1, model.njoints)] != list(chain.parents):
        raise ValueError(f"Pinocchio's tree of {path} is not the chain's (parents "
                         f"{[model.parents[i] - 1 for i in range(1, model.njoints)]}, the chain's {list(chain.parents)})")
    data = model.createData()
    pin.framesForwardKinematics(model, data, pin.neutral(model))
    base = data.oMf[model.getFrameId(chain.base_link)].copy()
    _set_joint_data(model, chain, base.rotation @ np.array(chain.gravity, dtype=np.float64))
    return model, base


class PinocchioArm:
    """A ChainModel's chain in Pinocchio (a RobotModel is taken as its chain, as_chain).

    Attributes: ``robot`` (the model), ``n`` (joints), ``nq`` and ``nv`` (the lengths of q and of
    qd, qdd, tau: ChainModel.nq, nv), ``model`` / ``data`` (with gravity) and
    ``model_nograv`` / ``data_nograv`` (same bodies, zero gravity, used for the velocity
    product term so that it is not obtained by cancelling G out of C qd + G).
    """

    def __init__(self, model, *, _pin_model=None, _base=None, _tip="tip"):
        self.robot = model = as_chain(model)
        self.n, self.nq, self.nv = model.n, model.nq, model.nv
        self.model = build_chain_model(model) if _pin_model is None else _pin_model
        self.base = pin.SE3.Identity() if _base is None else _base      # base frame in pin's world
        self.data = self.model.createData()
        self.model_nograv = self.model.copy()
        self.model_nograv.gravity = pin.Motion.Zero()
        self.data_nograv = self.model_nograv.createData()
        # (a branched tree's URDF may name no tip: the registry asks no tip function of it)
        self.tip_frame = self.model.getFrameId(_tip) if self.model.existFrame(_tip) else None
        # Joints with nq = 2 (Pinocchio's continuous joints) take (cos q, sin q); every other
        # entry of q is Pinocchio's (a quaternion joint's included: the same convention)
        joints = [self.model.joints[i] for i in range(1, self.model.njoints)]
        two = [j.nq == 2 for j in joints]
        ours = [range(a, a + joint_type(j).nq) for a, j in zip(model.idx_q, model.joints)]
        self._unit_circle = (np.array([r[0] for r, t in zip(ours, two) if t], dtype=int),
                             np.array([j.idx_q for j, t in zip(joints, two) if t], dtype=int)) if any(two) else None
        self._plain = (np.array([k for r, t in zip(ours, two) if not t for k in r], dtype=int),
                       np.array([k for j, t in zip(joints, two) if not t for k in range(j.idx_q, j.idx_q + j.nq)],
                                dtype=int))
        self._quaternions = [(a + joint_type(j).nq - 4, a + joint_type(j).nq)
                             for a, j in zip(model.idx_q, model.joints) if joint_type(j).nq != joint_type(j).nv]
        # the v slices of the free (se(3)) and spherical (so(3)) joints, where simulate's RKMK4
        # corrects q's slope
        self._lie_slices = [slice(b, b + joint_type(j).nv)
                            for b, j in zip(model.idx_v, model.joints) if joint_type(j).nq != joint_type(j).nv]

    @classmethod
    def from_urdf(cls, path, chain: ChainModel, *, snap: bool = True) -> "PinocchioArm":
        """Pinocchio's own parse of the URDF `chain` was loaded from (see the module doc and
        reduced_urdf_model for `snap`)."""
        model, base = reduced_urdf_model(path, chain, snap=snap)
        return cls(chain, _pin_model=model, _base=base, _tip=chain.tip_link)

    def _q(self, q) -> np.ndarray:
        """Pinocchio's configuration for joint angles/displacements q (nq,)."""
        q = _vector(q, self.nq, "q")
        if self._unit_circle is None:
            return q
        out = np.empty(self.model.nq)
        out[self._plain[1]] = q[self._plain[0]]
        joints, at = self._unit_circle
        out[at], out[at + 1] = np.cos(q[joints]), np.sin(q[joints])
        return out

    def _slope(self, theta, v) -> np.ndarray:
        """q's RKMK4 slope at q (+) theta moving with velocity v: v + [theta, v]/2 +
        [theta, [theta, v]]/12 (dexp^-1_theta(v) to fourth order; + as q (+) u = q exp(u) moves
        q in its own frame) on each free or spherical joint's slice, v elsewhere (v itself
        without such joints)."""
        return dexp_inverse(self._lie_slices, theta, v)

    def integrate(self, q, v) -> np.ndarray:
        """q (+) v: ``pin.integrate`` for the quaternion joints (the SE(3) exponential of a free
        joint, SO(3)'s of a spherical one), q + v for the 1-DOF joints (whose q is not
        wrapped, as Pinocchio's (cos, sin) of a continuous joint would be)."""
        q, v = _vector(q, self.nq, "q"), _vector(v, self.nv, "v")
        out = np.empty(self.nq)
        moved = pin.integrate(self.model, self._q(q), v)
        out[self._plain[0]] = moved[self._plain[1]]
        if self._unit_circle is not None:
            joints, at = self._unit_circle
            out[joints] = q[joints] + v[[self.model.joints[j].idx_v for j in range(1, self.model.njoints)
                                         if self.model.joints[j].nq == 2]]
        return out

    # -- joint-space quantities ----------------------------------------------------------

    def mass_matrix(self, q) -> np.ndarray:
        """H(q), (n, n), symmetric (CRBA fills only the upper triangle)."""
        upper = np.triu(pin.crba(self.model, self.data, self._q(q)))
        return upper + np.triu(upper, 1).T

    def coriolis(self, q, qd) -> np.ndarray:
        """C(q, qd) qd: RNEA with zero acceleration on the zero-gravity model."""
        qd = _vector(qd, self.nv, "qd")
        return pin.rnea(self.model_nograv, self.data_nograv, self._q(q), qd, np.zeros(self.nv)).copy()

    def coriolis_matrix(self, q, qd) -> np.ndarray:
        """The Christoffel C(q, qd) (dH/dt - 2C skew-symmetric): ``computeCoriolisMatrix``."""
        qd = _vector(qd, self.nv, "qd")
        return pin.computeCoriolisMatrix(self.model, self.data, self._q(q), qd).reshape(self.nv, self.nv).copy()

    def gravity(self, q) -> np.ndarray:
        """G(q)."""
        return pin.computeGeneralizedGravity(self.model, self.data, self._q(q)).copy()

    def inverse_dynamics(self, q, qd, qdd) -> np.ndarray:
        """tau = H qdd + C qd + G (RNEA)."""
        qd, qdd = _vector(qd, self.nv, "qd"), _vector(qdd, self.nv, "qdd")
        return pin.rnea(self.model, self.data, self._q(q), qd, qdd) + friction_torque(self.robot, qd)

    def regressor(self, q, qd, qdd) -> np.ndarray:
        """Y, tau = Y theta in the standard layout (generator.model.standard_parameters): Pinocchio's
        computeJointTorqueRegressor (10 per body, body frame = joint frame, as ours) rearranged,
        with the joint columns (armature qdd_i, viscous qd_i, Coulomb sign or tanh) added."""
        qd, qdd = _vector(qd, self.nv, "qd"), _vector(qdd, self.nv, "qdd")
        # (one joint's regressor comes back from Pinocchio as a flat vector)
        bodies = pin.computeJointTorqueRegressor(self.model, self.data, self._q(q), qd, qdd).reshape(self.nv, -1)
        joint = {"IA": qdd, "FV": qd, "FC": coulomb_law(self.robot, qd)}
        standard = standard_parameters(self.robot)
        Y = np.zeros((self.nv, len(standard)))
        for k, s in enumerate(standard):
            if s.kind in joint:      # a joint's armature and friction act on each of its dofs
                rows = slice(self.robot.idx_v[s.link], self.robot.idx_v[s.link] + joint_type(self.robot.joints[s.link]).nv)
                Y[rows, k] = joint[s.kind][rows]
            else:
                Y[:, k] = bodies[:, 10 * s.link + PINOCCHIO_PARAMETER[s.kind]]
        return Y

    def forward_dynamics(self, q, qd, tau) -> np.ndarray:
        """qdd = H^-1 (tau - C qd - G) (ABA)."""
        qd, tau = _vector(qd, self.nv, "qd"), _vector(tau, self.nv, "tau")
        return pin.aba(self.model, self.data, self._q(q), qd, tau - friction_torque(self.robot, qd)).copy()

    # -- derivatives (Carpentier and Mansard's analytic algorithms) ------------------------

    def inverse_dynamics_derivatives(self, q, qd, qdd):
        """(dtau/dq, dtau/dqd), (n, n) each: computeRNEADerivatives, plus the friction's
        derivative on the diagonal of dtau/dqd (the armature term does not depend on q, qd)."""
        qd, qdd = _vector(qd, self.nv, "qd"), _vector(qdd, self.nv, "qdd")
        pin.computeRNEADerivatives(self.model, self.data, self._q(q), qd, qdd)
        return (self.data.dtau_dq.copy(),
                self.data.dtau_dv + np.diag(friction_derivative(self.robot, qd)))

    def forward_dynamics_derivatives(self, q, qd, tau):
        """(qdd, dqdd/dq, dqdd/dqd, H^-1): computeABADerivatives at the torque left after
        friction, whose qd-dependence adds -H^-1 dF/dqd to dqdd/dqd."""
        qd, tau = _vector(qd, self.nv, "qd"), _vector(tau, self.nv, "tau")
        pin.computeABADerivatives(self.model, self.data, self._q(q), qd, tau - friction_torque(self.robot, qd))
        Minv = np.triu(self.data.Minv) + np.triu(self.data.Minv, 1).T
        return (self.data.ddq.copy(), self.data.ddq_dq.copy(),
                self.data.ddq_dv - Minv * friction_derivative(self.robot, qd), Minv)

    # -- energies and kinematics ---------------------------------------------------------

    def kinetic_energy(self, q, qd) -> float:
        """1/2 qd^T H qd: the bodies' 1/2 v^T I v at their spatial velocities (forward
        kinematics), plus the rotors' 1/2 armature qd^2. (Pinocchio 4.1's computeKineticEnergy
        leaves the armature out for JointModelRevoluteUnaligned only, so it is not used.)"""
        qd = _vector(qd, self.nv, "qd")
        pin.forwardKinematics(self.model, self.data, self._q(q), qd)
        bodies = sum(self.model.inertias[i].vtiv(self.data.v[i]) for i in range(1, self.model.njoints))
        return float(bodies / 2 + self.model.armature @ qd ** 2 / 2)

    def potential_energy(self, q) -> float:
        """V = -sum m g . p_com, zero with every CoM at the base frame's origin."""
        world = float(pin.computePotentialEnergy(self.model, self.data, self._q(q)))
        # Pinocchio measures heights from its world origin; the base frame may sit elsewhere.
        total_mass = sum(inertia.mass for inertia in self.model.inertias[1:])
        return world + total_mass * float(self.model.gravity.linear @ self.base.translation)

    def _tip(self) -> int:
        if self.tip_frame is None:
            raise ValueError(f"Pinocchio's model of {self.robot.name} has no tip frame {self.robot.tip_link!r}")
        return self.tip_frame

    def forward_kinematics(self, q) -> np.ndarray:
        """The tip frame's pose in the base frame, a 4x4 homogeneous matrix."""
        pin.framesForwardKinematics(self.model, self.data, self._q(q))
        return (self.base.actInv(self.data.oMf[self._tip()])).homogeneous.copy()

    def joint_origins(self, q) -> np.ndarray:
        """(n, 3): the origin of each body's frame (joint i's frame moved by q_i) in the base frame."""
        pin.forwardKinematics(self.model, self.data, self._q(q))
        return np.array([self.base.actInv(self.data.oMi[i]).translation for i in range(1, self.model.njoints)])

    def tip_jacobian(self, q) -> np.ndarray:
        """(6, n): linear rows first, at the tip frame's origin, axes of the base frame."""
        pin.computeJointJacobians(self.model, self.data, self._q(q))
        pin.updateFramePlacements(self.model, self.data)
        # (a 6 x 1 Jacobian comes back from Pinocchio as a flat vector)
        J = pin.getFrameJacobian(self.model, self.data, self._tip(), pin.LOCAL_WORLD_ALIGNED).reshape(6, self.nv)
        rt = self.base.rotation.T
        return np.vstack([rt @ J[:3], rt @ J[3:]])

    def _base_axes(self, rows) -> np.ndarray:
        """A centroidal quantity (linear rows, angular rows) of Pinocchio's world in base-frame
        axes (about the centre of mass: no lever changes)."""
        rt = self.base.rotation.T
        return np.concatenate([rt @ rows[:3], rt @ rows[3:]])

    def centroidal_momentum_matrix(self, q) -> np.ndarray:
        """A_G (6, nv), linear rows first, about the centre of mass: ``ccrba``."""
        return self._base_axes(pin.ccrba(self.model, self.data, self._q(q), np.zeros(self.nv)).copy())

    def centroidal_momentum_drift(self, q, qd) -> np.ndarray:
        """dA_G/dt qd (6,): ``computeCentroidalMomentumTimeVariation`` at qdd = 0 (data.dhg)."""
        qd = _vector(qd, self.nv, "qd")
        pin.computeCentroidalMomentumTimeVariation(self.model, self.data, self._q(q), qd, np.zeros(self.nv))
        return self._base_axes(self.data.dhg.vector.copy())

    def _frame_ids(self) -> list[int]:
        """The ids of the model's generated frames (ChainModel.selected_frames): a URDF's own
        parse names them as bodies (its links), build_chain_model as operational frames."""
        ids = []
        for name in self.robot.selected_frames:
            kinds = [k for k in (pin.FrameType.BODY, pin.FrameType.OP_FRAME) if self.model.existFrame(name, k)]
            if not kinds:
                raise ValueError(f"Pinocchio's model of {self.robot.name} has no frame {name!r}")
            ids.append(self.model.getFrameId(name, kinds[0]))
        return ids

    def frame_placements(self, q) -> np.ndarray:
        """(k, 12): each generated frame's [R | p] in the base frame, row-major."""
        pin.framesForwardKinematics(self.model, self.data, self._q(q))
        return np.array([self.base.actInv(self.data.oMf[f]).homogeneous[:3].reshape(-1) for f in self._frame_ids()])

    def frame_jacobians(self, q) -> np.ndarray:
        """(k, 6, nv): each generated frame's LOCAL_WORLD_ALIGNED Jacobian, base-frame axes, linear rows first."""
        pin.computeJointJacobians(self.model, self.data, self._q(q))
        pin.updateFramePlacements(self.model, self.data)
        rt = self.base.rotation.T
        out = []
        for f in self._frame_ids():
            J = pin.getFrameJacobian(self.model, self.data, f, pin.LOCAL_WORLD_ALIGNED).reshape(6, self.nv)
            out.append(np.vstack([rt @ J[:3], rt @ J[3:]]))
        return np.array(out)

    def frame_accelerations_drift(self, q, qd) -> np.ndarray:
        """(k, 6): each generated frame origin's classical acceleration at qdd = 0 (Jdot qd),
        LOCAL_WORLD_ALIGNED in base-frame axes, linear first."""
        qd = _vector(qd, self.nv, "qd")
        pin.forwardKinematics(self.model, self.data, self._q(q), qd, np.zeros(self.nv))
        pin.updateFramePlacements(self.model, self.data)
        rt = self.base.rotation.T
        return np.array([np.concatenate([rt @ a.linear, rt @ a.angular]) for a in
                         (pin.getFrameClassicalAcceleration(self.model, self.data, f, pin.LOCAL_WORLD_ALIGNED)
                          for f in self._frame_ids())])

    # -- contacts (ChainModel.contacts, a mask of them active) ---------------------------

    def _contact_frames(self, active):
        """(contact, its frame of Pinocchio's model) of each active contact (active[c] != 0), and
        per contact its rows' slice of lambda (active or not)."""
        frames, rows, at = [], [], 0
        for contact, on in zip(self.robot.contacts, np.asarray(active, dtype=float)):
            if on != 0:
                kinds = [k for k in (pin.FrameType.BODY, pin.FrameType.OP_FRAME)
                         if self.model.existFrame(contact.name, k)]
                frames.append((contact, self.model.getFrameId(contact.name, kinds[0])))
                rows.append(slice(at, at + contact.dimension))
            at += contact.dimension
        return frames, rows, at

    def _contact_models(self, active):
        """Pinocchio's RigidConstraintModels (LOCAL_WORLD_ALIGNED, CONTACT_3D or CONTACT_6D) of
        the active contacts (active[c] != 0), Baumgarte's Kd the model's contact damping, with
        their rows' slices of lambda."""
        frames, rows, size = self._contact_frames(active)
        models = []
        for contact, fid in frames:
            frame = self.model.frames[fid]
            kind = pin.ContactType.CONTACT_3D if contact.dimension == 3 else pin.ContactType.CONTACT_6D
            cm = pin.RigidConstraintModel(kind, self.model, frame.parentJoint, frame.placement,
                                          pin.ReferenceFrame.LOCAL_WORLD_ALIGNED)
            gains = cm.m_baumgarte_parameters
            gains.Kd = self.robot.contact_damping
            cm.setBaumgarteCorrectorParameters(gains)
            models.append(cm)
        return models, rows, size

    def _contact_vectors(self, models):
        """Pinocchio's vectors of the constraint models and their data, initialised."""
        vector, datas = pin.StdVec_RigidConstraintModel(), pin.StdVec_RigidConstraintData()
        for cm in models:
            vector.append(cm)
            datas.append(cm.createData())
        pin.initConstraintDynamics(self.model, self.data, vector, datas)
        return vector, datas

    def _in_base_axes(self, rows, values, size):
        """lambda (or impulse) of all contacts, 0 for the inactive, turned to base-frame axes."""
        rt = self.base.rotation.T
        out = np.zeros(size)
        at = 0
        for r in rows:
            block = values[at:at + r.stop - r.start]
            out[r] = np.concatenate([rt @ block[k:k + 3] for k in range(0, len(block), 3)])
            at += len(block)
        return out

    def contact_conditioning(self, q, active) -> float:
        """cond_2(Lambda) of the active contacts' Lambda = Jc H^-1 Jc^T (1 with none): what the
        contact solve adds to solving with H. Jc: each active frame's LOCAL_WORLD_ALIGNED
        Jacobian, its linear rows (a point contact) or all six (welded); not
        getConstraintJacobian, which reads the contact placement (oMc1) that constraintDynamics
        fills in: on fresh constraint data that is the identity, not the foot's placement."""
        frames, _, _ = self._contact_frames(active)
        if not frames:
            return 1.0
        q = self._q(q)
        H = pin.crba(self.model, self.data, q)
        H = np.triu(H) + np.triu(H, 1).T
        pin.computeJointJacobians(self.model, self.data, q)
        pin.updateFramePlacements(self.model, self.data)
        J = np.vstack([pin.getFrameJacobian(self.model, self.data, fid, pin.LOCAL_WORLD_ALIGNED)[:contact.dimension]
                       for contact, fid in frames])
        return float(np.linalg.cond(J @ np.linalg.solve(H, J.T)))

    def contact_dynamics(self, q, qd, tau, active):
        """(qdd, lambda): constraintDynamics under the active contacts (aba with none), at the
        torque left after friction; lambda per contact in base-frame axes, 0 if inactive."""
        qd, tau = _vector(qd, self.nv, "qd"), _vector(tau, self.nv, "tau")
        models, rows, size = self._contact_models(active)
        drive = tau - friction_torque(self.robot, qd)
        if not models:
            return pin.aba(self.model, self.data, self._q(q), qd, drive).copy(), np.zeros(size)
        models, datas = self._contact_vectors(models)
        settings = pin.ProximalSettings(1e-14, 1e-14, 0.0, 1)
        qdd = pin.constraintDynamics(self.model, self.data, self._q(q), qd, drive, models, datas, settings).copy()
        return qdd, self._in_base_axes(rows, self.data.lambda_c.copy(), size)

    def contact_impulse(self, q, qd, active):
        """(v_plus, impulse): impulseDynamics (no restitution) under the active contacts."""
        qd = _vector(qd, self.nv, "qd")
        models, rows, size = self._contact_models(active)
        if not models:
            return qd.copy(), np.zeros(size)
        models, datas = self._contact_vectors(models)
        settings = pin.ProximalSettings(1e-14, 1e-14, 0.0, 1)
        v_plus = pin.impulseDynamics(self.model, self.data, self._q(q), qd, models, datas, 0.0, settings).copy()
        return v_plus, self._in_base_axes(rows, self.data.impulse_c.copy(), size)

    def center_of_mass(self, q):
        """(com (3,), Jcom (3, nv)): the whole robot's centre of mass and its Jacobian, base frame."""
        qp = self._q(q)
        com = pin.centerOfMass(self.model, self.data, qp)
        Jcom = pin.jacobianCenterOfMass(self.model, self.data, qp)
        return self.base.actInv(com), self.base.rotation.T @ Jcom

    # -- simulation ----------------------------------------------------------------------

    def simulate(self, duration, step, torque_fn, q0, qd0):
        """Classical RK4 on (q, qd) with ABA, ``round(duration/step)`` steps from t = 0.

        ``torque_fn(t, q, qd) -> tau`` is evaluated at every stage, at the stage's time and
        state: (t, x), (t + h/2, x1), (t + h/2, x2), (t + h, x3). The arithmetic is arranged
        as in MuJoCo's ``mj_RungeKutta`` (stage times ``t + c*h``, increments ``x0 + h*sum``,
        time advanced by ``t += h``) so the two engines integrate the same recurrence. With a
        quaternion joint the configuration moves on the manifold by Runge-Kutta-Munthe-Kaas
        (RKMK4, the generated rk4_step's scheme): each stage's and the step's q is
        q (+) h * (the weighted slopes), ``integrate``, a stage's slope dexp^-1_theta of its
        velocity at its theta = h * (the weighted earlier slopes), to fourth order
        (``_slope``); otherwise q + h * the weighted velocities.

        Returns ``(t, q, qd)``: t has shape (steps+1,), q (steps+1, nq) and qd (steps+1, nv);
        row 0 is the initial state.
        """
        steps = _step_count(duration, step)
        h = float(step)
        nq, n = self.nq, self.nv
        q = _vector(q0, nq, "q0")
        v = _vector(qd0, n, "qd0")
        advance = (lambda q, dq: q + dq) if nq == n else self.integrate
        ts = np.empty(steps + 1)
        qs = np.empty((steps + 1, nq))
        vs = np.empty((steps + 1, n))
        ts[0], qs[0], vs[0] = 0.0, q, v

        def accel(t, qi, vi):
            tau = _vector(torque_fn(t, qi.copy(), vi.copy()), n, "torque_fn(t, q, qd)")
            return pin.aba(self.model, self.data, self._q(qi), vi,
                           tau - friction_torque(self.robot, vi)).copy()

        t = 0.0
        for k in range(1, steps + 1):
            xs_q, xs_k, fs = [q], [v], [accel(t, q, v)]
            for i in range(3):
                dq = np.zeros(n)
                dv = np.zeros(n)
                for j, a in enumerate(_RK4_A[i]):
                    if a:
                        dq += xs_k[j] * a
                        dv += fs[j] * a
                qi = advance(q, dq * h)
                vi = v + dv * h
                xs_q.append(qi)
                xs_k.append(self._slope(dq * h, vi))
                fs.append(accel(t + _RK4_C[i] * h, qi, vi))
            dq = np.zeros(n)
            dv = np.zeros(n)
            for j, b in enumerate(_RK4_B):
                dq += xs_k[j] * b
                dv += fs[j] * b
            v = v + dv * h
            q = advance(q, dq * h)
            t += h
            ts[k], qs[k], vs[k] = t, q, v
        return ts, qs, vs
