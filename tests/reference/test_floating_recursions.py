"""The spatial recursions on floating trees and trees with ball joints, on the tape, against
Pinocchio building the same model (verification/engines/pinocchio_engine.build_chain_model:
joint 0 a JointModelFreeFlyer on the world, ball joints JointModelSpherical).

Small trees built directly as ChainModels: a free root carrying revolute, prismatic and
spherical joints on branches, a fixed-base tree with ball joints, general origins and
inertias, rotors on the 1-DOF and ball joints. Each derivation runs as the numpy program of
its tape on random states (random unit quaternions, Pinocchio's w-last order) and is compared,
1e-12 relative, with H (crba; zero where neither body supports the other), tau (rnea), C qd
(rnea without gravity), G, T, V, qdd (aba) from the LDL^T of H over the velocity coordinates,
the regressor (computeJointTorqueRegressor), every body's frame (oMi) and the tip Jacobian
(LOCAL_WORLD_ALIGNED); the base parameters against rnea, the diagonal bounds (one per
velocity coordinate) against crba. The Coriolis matrix: C qd = c, Hdot - 2C skew (Hdot by central
differences of Pinocchio's H along pin.integrate), the column loop's C the unrolled one, and
Pinocchio's computeCoriolisMatrix where the model has no ball joint (below a ball joint
Pinocchio takes another matrix with those two properties; spatial/coriolis.py).
"""
from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest
import sympy as sp
from scipy.spatial.transform import Rotation
from test_tree_recursions import close

from generator.derivation.arrays import array_symbols
from generator.derivation.base_parameters import base_parameters, regressor_function
from generator.derivation.numeric_tape import numpy_function
from generator.derivation.spatial.dynamics import SpatialDynamics
from generator.derivation.spatial.kinematics import frames
from generator.derivation.tape import Tape
from generator.derivation.tree import ancestors, is_serial
from generator.model.chain import ChainJoint, ChainModel, RigidBody, Transform
from generator.model.joint_types import JOINT_TYPES
from generator.model.standard_parameters import standard_parameters, standard_values
from generator.verification.engines.pinocchio_engine import PINOCCHIO_PARAMETER, build_chain_model

# (parents, joint types, seed): depth first, as validate_chain wants
TREES = {
    "floating_tree": ((-1, 0, 1, 1, 0, 4), ("free", "revolute", "spherical", "revolute", "prismatic", "spherical"), 5),
    "floating_chain": ((-1, 0, 1), ("free", "revolute", "revolute"), 7),
    "balls_on_a_fixed_base": ((-1, 0, 1, 0), ("spherical", "revolute", "spherical", "prismatic"), 11),
}
STATES = 10


def random_body(rng, seed):
    principal = rng.uniform(0.02, 0.05, 3)          # the triangle inequality holds
    turn = Rotation.random(random_state=seed).as_matrix()
    I = turn @ np.diag(principal) @ turn.T
    return RigidBody(mass=float(rng.uniform(0.5, 3.0)), com=tuple(rng.uniform(-0.2, 0.2, 3)),
                     inertia=(I[0, 0], I[0, 1], I[0, 2], I[1, 1], I[1, 2], I[2, 2]))


def random_tree(parents, kinds, seed) -> ChainModel:
    rng = np.random.default_rng(seed)
    joints = []
    for i, kind in enumerate(kinds):
        axis = rng.standard_normal(3) if rng.uniform() < 0.5 else np.eye(3)[rng.integers(3)] * rng.choice([-1, 1])
        if not JOINT_TYPES[kind].axial:
            axis = np.array([0.0, 0.0, 1.0])
        rotation = Rotation.random(random_state=seed * 100 + i).as_matrix() if rng.uniform() < 0.6 else np.eye(3)
        joints.append(ChainJoint(
            name=f"j{i}", type=kind, body=random_body(rng, seed * 100 + 50 + i), axis=tuple(axis / np.linalg.norm(axis)),
            origin=Transform(tuple(rotation.reshape(-1)), tuple(rng.uniform(-0.4, 0.4, 3))),
            rotor_inertia=0.0 if kind == "free" else float(rng.uniform(0, 1e-3)), gear_ratio=float(rng.uniform(1, 10))))
    g = rng.standard_normal(3)
    return ChainModel(name=f"tree{len(parents)}", joints=tuple(joints), parents=tuple(parents),
                      tip=Transform(tuple(Rotation.random(random_state=seed).as_matrix().reshape(-1)), (0.1, -0.2, 0.3)),
                      gravity=tuple(9.81 * g / np.linalg.norm(g)))


def configuration(model, rng):
    """Random q: 1-DOF joints in (-pi, pi), a free joint's position in a 1 m box, unit quaternions."""
    q = []
    for j in model.joints:
        kind = JOINT_TYPES[j.type]
        if kind.axial:
            q.append(rng.uniform(-np.pi, np.pi))
        else:
            q += list(rng.uniform(-1, 1, kind.nq - 4)) + list(Rotation.random(random_state=rng.integers(2**31)).as_quat())
    return np.array(q)


class Derived:
    """The model's derivation on one tape, each output a numpy function of (q, qd, qdd, tau)."""

    def __init__(self, model: ChainModel):
        tape = Tape()
        self.nq, self.nv = model.nq, model.nv
        self.q = array_symbols("q", self.nq)
        self.qd, self.qdd, self.tau = (array_symbols(name, self.nv) for name in ("qd", "qdd", "tau"))
        self.d = SpatialDynamics(tape, model, self.q, self.qd, self.qdd)
        self.tape = tape
        (qdd, pivots, _), = self.d.forward_dynamics(self.tau, ["ldlt"], 1e-12)
        bodies, _ = frames(self.d.chain)
        self.H = self.d.mass_matrix()
        self.outputs = {
            "H": [x for row in self.H for x in row], "tau": self.d.inverse_dynamics(),
            "c": self.d.coriolis(), "G": self.d.gravity(), "T": [self.d.kinetic_energy()],
            "V": [self.d.potential_energy()], "qdd": qdd, "pivots": pivots,
            "frames": [x for R, o in bodies for x in (*(e for row in R for e in row), *o)],
            "J": self.d.tip_jacobian(), "Y": [x for row in self.d.regressor() for x in row],
            "C": [x for row in self.d.coriolis_matrix() for x in row],
            "C_column": self.d.coriolis_matrix_loop().column}      # column u of C, u = e_j
        self._programs = {}

    def __call__(self, name, q, qd=None, qdd=None, tau=None, u=None):
        zeros = np.zeros(self.nv)
        args = [np.asarray(q, dtype=float).reshape(self.nq, 1)] + \
            [np.asarray(a if a is not None else zeros, dtype=float).reshape(self.nv, 1) for a in (qd, qdd, tau, u)]
        if name not in self._programs:
            self._programs[name] = numpy_function(self.tape, ("q", "qd", "qdd", "tau", "u"),
                                                  [sp.sympify(e) for e in self.outputs[name]])
        return self._programs[name](*args)[:, 0]


class Reference:
    """Pinocchio on the same model (gravity, armature per velocity coordinate)."""

    def __init__(self, model: ChainModel):
        self.chain, self.model = model, build_chain_model(model)
        self.data = self.model.createData()
        self.free = self.model.copy()
        self.free.gravity = pin.Motion.Zero()
        self.free_data = self.free.createData()

    def H(self, q):
        return pin.crba(self.model, self.data, q)

    def regressor(self, q, qd, qdd):
        """Y in the standard layout: Pinocchio's 10 per body, the joint columns per coordinate."""
        bodies = pin.computeJointTorqueRegressor(self.model, self.data, q, qd, qdd)
        Y = np.zeros((self.model.nv, len(standard_parameters(self.chain))))
        joint = {"IA": qdd, "FV": qd, "FC": np.sign(qd)}
        for k, s in enumerate(standard_parameters(self.chain)):
            if s.kind in joint:
                at, nv = self.model.joints[s.link + 1].idx_v, self.model.joints[s.link + 1].nv
                Y[at:at + nv, k] = joint[s.kind][at:at + nv]
            else:
                Y[:, k] = bodies[:, 10 * s.link + PINOCCHIO_PARAMETER[s.kind]]
        return Y


@pytest.fixture(scope="module", params=sorted(TREES))
def tree(request):
    model = random_tree(*TREES[request.param])
    return model, Derived(model), Reference(model)


def states(model, seed=3):
    rng = np.random.default_rng(seed)
    for _ in range(STATES):
        yield (configuration(model, rng), rng.uniform(-2, 2, model.nv), rng.uniform(-3, 3, model.nv),
               rng.uniform(-5, 5, model.nv))


def test_sizes(tree):
    model, _, ref = tree
    assert (model.nq, model.nv) == (ref.model.nq, ref.model.nv)
    assert model.idx_q == tuple(ref.model.joints[i].idx_q for i in range(1, ref.model.njoints))
    assert model.idx_v == tuple(ref.model.joints[i].idx_v for i in range(1, ref.model.njoints))
    assert model.floating == (model.joints[0].type == "free")


def test_dynamics_match_pinocchio(tree):
    model, derived, ref = tree
    nv, m, d = model.nv, ref.model, ref.data
    dof = [i for i, j in enumerate(model.joints) for _ in range(JOINT_TYPES[j.type].nv)]
    for q, qd, qdd, tau in states(model):
        H = derived("H", q).reshape(nv, nv)
        close(H, ref.H(q), "H")
        for r in range(nv):        # exact zeros where neither joint supports the other
            for c in range(nv):
                i, j = dof[r], dof[c]
                if i != j and i not in ancestors(model.parents, j) and j not in ancestors(model.parents, i):
                    assert derived.H[r][c] == 0
        close(derived("tau", q, qd, qdd), pin.rnea(m, d, q, qd, qdd), "tau")
        close(derived("c", q, qd), pin.rnea(ref.free, ref.free_data, q, qd, 0 * qd), "C qd")
        close(derived("G", q), pin.computeGeneralizedGravity(m, d, q), "G")
        pin.forwardKinematics(m, d, q, qd)
        T = sum(m.inertias[i].vtiv(d.v[i]) for i in range(1, m.njoints)) / 2 + m.armature @ qd ** 2 / 2
        close(derived("T", q, qd), T, "T")
        close(derived("V", q), pin.computePotentialEnergy(m, d, q), "V")
        close(derived("qdd", q, qd, tau=tau), pin.aba(m, d, q, qd, tau), "qdd")
        close(derived("Y", q, qd, qdd).reshape(nv, -1), ref.regressor(q, qd, qdd), "Y")


def test_pivots_are_the_factorisation_of_h(tree):
    """nv pivots, the LDL^T's of H over the velocity coordinates (a joint's nv_i rows a serial
    run): D_r = H_rr - H_rB H_BB^-1 H_Br, B the coordinates below r on a tree (eliminated last
    to first), those before r on a serial chain (first to last)."""
    model, derived, ref = tree
    parents = derived.d.chain.dof_parents()
    for q, *_ in list(states(model))[:3]:
        H, D = ref.H(q), derived("pivots", q)
        assert len(D) == model.nv
        for r in range(model.nv):
            B = list(range(r)) if is_serial(parents) else \
                [k for k in range(r + 1, model.nv) if r in ancestors(parents, k)]
            expected = H[r, r] - (H[r, B] @ np.linalg.solve(H[np.ix_(B, B)], H[B, r]) if B else 0.0)
            assert D[r] == pytest.approx(expected, rel=1e-11, abs=1e-14), r


def test_frames_and_tip_jacobian_match_pinocchio(tree):
    """Every body's frame is Pinocchio's oMi turned by the derivation's constant turn (the
    identity for a free or ball joint: its velocity is in the file's body frame); the tip
    Jacobian is Pinocchio's, 6 x nv."""
    model, derived, ref = tree
    m, d, turn = ref.model, ref.data, derived.d.chain.turn
    for q, *_ in states(model):
        pin.forwardKinematics(m, d, q)
        mine = derived("frames", q).reshape(model.n, 12)
        for i in range(model.n):
            close(mine[i, :9].reshape(3, 3), d.oMi[i + 1].rotation @ turn[i], f"R_{i}")
            close(mine[i, 9:], d.oMi[i + 1].translation, f"o_{i}")
        pin.computeJointJacobians(m, d, q)
        pin.updateFramePlacements(m, d)
        J = pin.getFrameJacobian(m, d, m.getFrameId("tip"), pin.LOCAL_WORLD_ALIGNED)
        close(derived("J", q).reshape(6, model.nv), J, "J")


def test_coriolis_matrix(tree):
    model, derived, ref = tree
    nv, h = model.nv, 1e-6
    balls = any(j.type == "spherical" for j in model.joints)
    for q, qd, _, _ in list(states(model))[:4]:
        C = derived("C", q, qd).reshape(nv, nv)
        close(C @ qd, derived("c", q, qd), "C qd")
        close(np.array([derived("C_column", q, qd, u=e) for e in np.eye(nv)]).T, C, "C by columns")
        Hdot = (ref.H(pin.integrate(ref.model, q, h * qd)) - ref.H(pin.integrate(ref.model, q, -h * qd))) / (2 * h)
        N = Hdot - 2 * C
        assert np.max(np.abs(N + N.T)) <= 1e-7 * max(1.0, np.max(np.abs(C)))
        if not balls:
            close(C, pin.computeCoriolisMatrix(ref.model, ref.data, q, qd), "C")


def test_base_parameters(tree):
    """tau = Y_b(q, qd, qdd) K theta is Pinocchio's rnea (the base regressor's columns, the
    base parameters found on random states with unit quaternions), and every standard column
    of Y is a combination of the base ones (K's rows span the torques)."""
    model, _, ref = tree
    bp = base_parameters(model)
    Y, Yb = regressor_function(model), regressor_function(model, bp.independent)
    theta = standard_values(model)
    for q, qd, qdd, _ in list(states(model, seed=8))[:3]:
        close(Yb(q, qd, qdd)[0] @ bp.values(theta), pin.rnea(ref.model, ref.data, q, qd, qdd), "Y_b theta_b")
        close(Yb(q, qd, qdd)[0] @ bp.K, Y(q, qd, qdd)[0], "Y = Y_b K")


def test_diagonal_bounds(tree):
    """One bound per velocity coordinate, each above Pinocchio's H_rr over random q (a free
    joint's linear ones are the whole mass, attained), or none below a slide on a turn."""
    model, derived, ref = tree
    bounds = derived.d.chain.diagonal_bounds()
    if bounds is None:
        assert any(j.type == "prismatic" for j in model.joints[1:])
        return
    bounds = np.array([float(b) for b in bounds])
    assert len(bounds) == model.nv
    for q, *_ in states(model, seed=9):
        assert np.all(np.diag(ref.H(q)) <= bounds * (1 + 1e-12))
    if model.floating:
        total = sum(j.body.mass for j in model.joints)
        assert np.allclose(bounds[:3], total) and np.allclose(np.diag(ref.H(q))[:3], total)
