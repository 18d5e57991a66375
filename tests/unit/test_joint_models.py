"""The joint models (generator/derivation/spatial/joints.py) and the joint-type table
(generator/model/joint_types.py), each against its definition, numerically:

- the transform against the rotation Rz(turn (q + offset)) and the slide slide q z of the
  table's turn and slide (a 1-DOF joint), or the quaternion's rotation (scipy's, of a random
  unit quaternion) and, for a free joint, the slide q[0:3]: to_parent, to_child(to_parent(v))
  == v, symmetric_to_parent against R S R^T, matrix_to_parent against R A R^T, slide();
- the motion subspace against the 6-D definition (S = (turn z, slide z) for a 1-DOF joint,
  [1; 0] for a ball, the identity in v's order (linear, angular) for a free joint): project(f)
  = S^T f, motion, moved, subspace_force = Y S with the 6 x 6 spatial inertia, the Jacobian
  columns; q_tangent against the derivative of Pinocchio's integrate;
- the regrouping: kept + moved is the body, and what rides on the parent is unchanged by the
  joint's motion;
- the table's engine mappings: Pinocchio's joint model and MuJoCo's joint type move a body
  as the table says, and the URDF, DH and model names map back to the type.
"""
from __future__ import annotations

import math

import mujoco
import numpy as np
import pinocchio as pin
import pytest
import sympy as sp
from scipy.spatial.transform import Rotation

from generator.model.chain import ChainJoint, ChainModel, RigidBody, Transform
from generator.derivation.spatial.joints import JOINT_MODELS
from generator.derivation.spatial.frames import SpatialChain
from generator.verification.engines.mujoco_engine import mjcf_chain
from generator.verification.engines.pinocchio_engine import build_chain_model
from generator.derivation.tape import Tape
from generator.model.joint_types import JOINT_TYPES, URDF_MOVING_TYPES, joint_type

RNG = np.random.default_rng(22)
Q, OFFSET = 0.7, 0.3
MODELS = sorted(JOINT_MODELS)
AXIAL = sorted(name for name in JOINT_MODELS if JOINT_TYPES[name].axial)
QUATERNION = np.array([0.3, -0.5, 0.1, 0.8]) / np.linalg.norm([0.3, -0.5, 0.1, 0.8])


def configuration(name):
    """The joint's q in these tests: Q, or a unit quaternion after a slide (0.2, -0.4, 0.9)."""
    nq = JOINT_TYPES[name].nq
    return np.array([Q]) if nq == 1 else np.concatenate([[0.2, -0.4, 0.9][:nq - 4], QUATERNION])


def skew(v):
    return np.array([[0, -v[2], v[1]], [v[2], 0, -v[0]], [-v[1], v[0], 0]])


def rodrigues(axis, angle):
    k = skew(axis)
    return np.eye(3) + math.sin(angle) * k + (1 - math.cos(angle)) * k @ k


def expected_motion(name, q, offset=0.0):
    """(R, t) of the z-aligned joint (or the free or ball joint): x_parent = R x_child + t."""
    kind = JOINT_TYPES[name]
    if not kind.axial:
        return Rotation.from_quat(q[-4:]).as_matrix(), np.array([*q[:-4], 0.0, 0.0, 0.0][:3])
    q = float(np.asarray(q).reshape(-1)[0])
    angle = kind.turn * (q + offset) if kind.angle else kind.turn * q
    return rodrigues((0, 0, 1), angle), kind.slide * q * np.array([0.0, 0.0, 1.0])


def subspace(name):
    """6 x nv, rows (angular, linear), one column per entry of v."""
    kind = JOINT_TYPES[name]
    if name == "spherical":
        return np.vstack([np.eye(3), np.zeros((3, 3))])
    if name == "free":
        return np.block([[np.zeros((3, 3)), np.eye(3)], [np.eye(3), np.zeros((3, 3))]])
    return np.array([[0, 0, kind.turn, 0, 0, kind.slide]], dtype=float).T


class Numeric:
    """A joint model on a tape, its results evaluated at its configuration()."""

    def __init__(self, name):
        self.tape = Tape()
        self.q = tuple(sp.Symbol(f"q{k}", real=True) for k in range(JOINT_TYPES[name].nq))
        self.model = JOINT_MODELS[name](self.tape, self.q, sp.Float(OFFSET))
        self.at = dict(zip(self.q, configuration(name)))

    def value(self, x):
        return float(self.tape.expand(x).subs(self.at))

    def vector(self, v):
        return np.array([self.value(x) for x in v])


def symmetric(S):
    xx, xy, xz, yy, yz, zz = S
    return np.array([[xx, xy, xz], [xy, yy, yz], [xz, yz, zz]], dtype=float)


def packed(M):
    return np.array([M[0, 0], M[0, 1], M[0, 2], M[1, 1], M[1, 2], M[2, 2]])


def test_every_type_has_one_model():
    assert set(JOINT_MODELS) == set(JOINT_TYPES)
    for name, model in JOINT_MODELS.items():
        assert model.type is JOINT_TYPES[name]
        assert len(model.S) == JOINT_TYPES[name].nv
        assert np.array_equal(np.array([[*s[0], *s[1]] for s in model.S], dtype=float).T, subspace(name))


@pytest.mark.parametrize("name", MODELS)
def test_transform(name):
    j, (R, t) = Numeric(name), expected_motion(name, configuration(name), OFFSET)
    v = RNG.normal(size=3)
    assert np.allclose(j.vector(j.model.to_parent(tuple(v))), R @ v, atol=1e-14)
    assert np.allclose(j.vector(j.model.to_child(j.model.to_parent(tuple(v)))), v, atol=1e-14)
    assert np.allclose(j.vector(j.model.to_parent(j.model.to_child(tuple(v)))), v, atol=1e-14)
    assert np.allclose(j.vector(j.model.slide()), t, atol=1e-14)
    S = packed(symmetric(RNG.normal(size=6)))
    assert np.allclose(symmetric(j.vector(j.model.symmetric_to_parent(tuple(S)))), R @ symmetric(S) @ R.T,
                       atol=1e-13)
    A = RNG.normal(size=(3, 3))
    turned = j.model.matrix_to_parent([list(row) for row in A])
    assert np.allclose(np.array([j.vector(row) for row in turned]), R @ A @ R.T, atol=1e-13)


@pytest.mark.parametrize("name", MODELS)
def test_motion_subspace(name):
    j, S = Numeric(name), subspace(name)
    nv = S.shape[1]
    f = RNG.normal(size=6)
    assert np.allclose(j.vector(j.model.project((tuple(f[:3]), tuple(f[3:])))), S.T @ f, atol=1e-14)
    x = np.linspace(1.3, -0.8, nv)
    assert np.allclose(np.concatenate([j.vector(part) for part in j.model.motion(tuple(x))]), S @ x)
    m = RNG.normal(size=6)
    moved = j.model.moved((tuple(m[:3]), tuple(m[3:])), tuple(x))
    assert np.allclose(np.concatenate([j.vector(part) for part in moved]), m + S @ x)
    # Y S with the spatial inertia about the origin: n = I w + h x v, f = M v - h x w
    M, h, I = 2.5, RNG.normal(size=3), symmetric(RNG.normal(size=6))
    Y = np.block([[I, skew(h)], [skew(h).T, M * np.eye(3)]])
    forces = j.model.subspace_force(M, tuple(h), tuple(packed(I)))
    assert np.allclose(np.array([np.concatenate([j.vector(part) for part in force]) for force in forces]).T, Y @ S)
    # the Jacobian columns in base axes: (R S_v + R S_w x lever, R S_w)
    R, lever = rodrigues(RNG.normal(size=3) / 2, 0.8), RNG.normal(size=3)
    columns = j.model.jacobian_column([tuple(row) for row in R], lambda: tuple(lever))
    for (linear, angular), s in zip(columns, S.T):
        assert np.allclose(j.vector(angular), R @ s[:3])
        assert np.allclose(j.vector(linear), R @ s[3:] + np.cross(R @ s[:3], lever))


@pytest.mark.parametrize("name", MODELS)
def test_q_tangent_is_the_derivative_of_integrate(name):
    """q_tangent(dv) = d/de pin.integrate(q, e dv) at e = 0, by central differences on the
    joint's own Pinocchio model."""
    model = build_chain_model(one_joint_chain(name, (0.0, 0.0, 1.0)))
    j, q = Numeric(name), configuration(name)
    dv, h = RNG.normal(size=JOINT_TYPES[name].nv), 1e-6
    expected = (pin.integrate(model, q, h * dv) - pin.integrate(model, q, -h * dv)) / (2 * h)
    assert np.allclose(j.vector(j.model.q_tangent(tuple(dv))), expected, atol=1e-9)


@pytest.mark.parametrize("name", MODELS)
def test_regrouping(name):
    """What rides on the parent is the same body whatever q: turned and slid by the joint's
    motion (parallel axes for the slide), its mass, first moment and inertia about the
    parent-side origin do not change."""
    model = JOINT_MODELS[name]
    m, h, I = 1.7, RNG.normal(size=3), packed(symmetric(RNG.normal(size=6)))
    kept, moved = model.regroup(m, tuple(h), tuple(I))
    assert math.isclose(float(kept[0]) + float(moved[0]), m)
    assert np.allclose(np.array(kept[1], float) + np.array(moved[1], float), h)
    assert np.allclose(np.array(kept[2], float) + np.array(moved[2], float), I)
    mm, hm, Im = float(moved[0]), np.array(moved[1], float), symmetric(moved[2])
    for q in ((-1.1, 0.4, 2.0) if JOINT_TYPES[name].axial else
              [np.concatenate([RNG.normal(size=JOINT_TYPES[name].nq - 4), Rotation.random(random_state=k).as_quat()])
               for k in range(3)]):
        R, t = expected_motion(name, q)
        hr = R @ hm
        I_parent = R @ Im @ R.T + mm * (t @ t * np.eye(3) - np.outer(t, t)) + 2 * (t @ hr) * np.eye(3) \
            - np.outer(t, hr) - np.outer(hr, t)
        assert np.allclose(hr + mm * t, hm)
        assert np.allclose(I_parent, Im)


def one_joint_chain(name, axis):
    body = RigidBody(1.0, (0.1, 0.2, 0.3), (0.01, 0.0, 0.0, 0.02, 0.0, 0.03))
    return ChainModel(name="one", joints=(ChainJoint(name="j", type=name, origin=Transform(), axis=axis,
                                                     body=body),))


AXES = [(1.0, 0.0, 0.0), (0.0, 0.0, 1.0), (0.0, 0.6, 0.8)]


@pytest.mark.parametrize("axis", AXES)
@pytest.mark.parametrize("name", AXIAL)
def test_pinocchio_mapping(name, axis):
    model = build_chain_model(one_joint_chain(name, axis))
    data = model.createData()
    q = np.array([Q])
    pin.forwardKinematics(model, data, q)
    kind = JOINT_TYPES[name]
    assert np.allclose(data.oMi[1].rotation, rodrigues(axis, kind.turn * Q))
    assert np.allclose(data.oMi[1].translation, kind.slide * Q * np.array(axis))
    J = np.reshape(pin.computeJointJacobian(model, data, q, 1), (6, -1))     # local: (linear, angular)
    assert np.allclose(J[:, 0], np.concatenate([kind.slide * np.array(axis), kind.turn * np.array(axis)]))


@pytest.mark.parametrize("name", sorted(set(MODELS) - set(AXIAL)))
def test_pinocchio_mapping_without_axis(name):
    """A free or ball joint's Pinocchio model: q's sizes, the placement of the table's
    (quaternion w last, the slide first) and the local Jacobian S (v's order: linear, angular)."""
    model = build_chain_model(one_joint_chain(name, (0.0, 0.0, 1.0)))
    kind, data, q = JOINT_TYPES[name], model.createData(), configuration(name)
    assert (model.nq, model.nv) == (kind.nq, kind.nv)
    assert np.array_equal(pin.neutral(model), kind.neutral)
    pin.forwardKinematics(model, data, q)
    R, t = expected_motion(name, q)
    assert np.allclose(data.oMi[1].rotation, R) and np.allclose(data.oMi[1].translation, t)
    J = np.reshape(pin.computeJointJacobian(model, data, q, 1), (6, -1))
    S = subspace(name)
    assert np.allclose(J, np.vstack([S[3:], S[:3]]))


@pytest.mark.parametrize("axis", AXES)
@pytest.mark.parametrize("name", AXIAL)
def test_mujoco_mapping(name, axis):
    model = mujoco.MjModel.from_xml_string(mjcf_chain(one_joint_chain(name, axis)))
    kind = JOINT_TYPES[name]
    assert model.jnt_type[0] == getattr(mujoco.mjtJoint, f"mjJNT_{kind.mujoco.upper()}")
    data = mujoco.MjData(model)
    data.qpos[0] = Q
    mujoco.mj_kinematics(model, data)
    body = model.body("j").id
    assert np.allclose(data.xmat[body].reshape(3, 3), rodrigues(axis, kind.turn * Q))
    assert np.allclose(data.xpos[body], kind.slide * Q * np.array(axis))


def test_loader_names():
    for urdf, kind in URDF_MOVING_TYPES.items():
        assert urdf in kind.urdf and kind is JOINT_TYPES[kind.name]
    assert {u for kind in JOINT_TYPES.values() for u in kind.urdf} == set(URDF_MOVING_TYPES)
    for name in JOINT_TYPES:
        assert joint_type(one_joint_chain(name, (0.0, 0.0, 1.0)).joints[0]) is JOINT_TYPES[name]


@pytest.mark.parametrize("parents", [(-1, 0, 1), (-1, 0, 0, 2, -1)], ids=["serial", "tree"])
def test_diagonal_bound(parents):
    """max_q H_ii: Pinocchio's H_ii stays below each joint's bound (the chain's, over the joint's
    subtree) over random q (a prismatic joint's is its H_ii, the mass it moves plus its
    armature), and a revolute joint above a prismatic one has none (its lever is unbounded)."""
    def joint(name, axis, xyz, mass):
        return ChainJoint(name=f"j{mass}", type=name, origin=Transform(translation=xyz), axis=axis,
                          body=RigidBody(mass, (0.1, -0.2, 0.05), (0.01, 0.001, 0.0, 0.02, 0.0, 0.03)),
                          rotor_inertia=1e-3, gear_ratio=3.0)
    joints = (joint("prismatic", (0.0, 0.6, 0.8), (0.0, 0.0, 0.1), 1.0),
              joint("revolute", (1.0, 0.0, 0.0), (0.2, 0.0, 0.3), 2.0),
              joint("revolute", (0.0, 0.0, 1.0), (0.0, 0.4, 0.0), 3.0),
              joint("revolute", (0.0, 0.6, -0.8), (0.3, -0.1, 0.2), 4.0),
              joint("revolute", (0.0, 1.0, 0.0), (0.1, 0.2, 0.0), 5.0))[:len(parents)]
    chain = ChainModel(name="bounds", joints=joints, parents=parents)
    bounds = [float(b) for b in SpatialChain(Tape(), chain, [0] * len(joints)).diagonal_bounds()]
    model = build_chain_model(chain)
    data = model.createData()
    for q in RNG.uniform(-3, 3, size=(50, len(joints))):
        H = pin.crba(model, data, q)                 # the model carries the armature
        assert np.all(np.diag(H) <= np.array(bounds) * (1 + 1e-12))
        assert math.isclose(H[0, 0], bounds[0])
    flipped = (joints[1], joints[0])
    assert JOINT_MODELS["revolute"].diagonal_bound(flipped, (0, 0.1)) is None
    assert JOINT_MODELS["prismatic"].diagonal_bound(flipped[1:], (0,)) is not None
