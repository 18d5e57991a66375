"""The derivation's reduced frames (generator/derivation/spatial/frames.py) against the
file's frames composed numerically, on serial chains and on trees (each frame on its
parent's): for any joint angles, frame i (placements E_i, p_i, the joint's turn or slide
about z, the angle offset) is the file's body frame i turned by F_i, with the same origin,
and so is the tip (on the last body); E_i is Rx(b) alone where the docstring says (on a
tree, for a parent's first child)."""
from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from conftest import MODELS
from generator.model.chain import ChainJoint, ChainModel, RigidBody, Transform, validate_chain
from generator.derivation.spatial.frames import axis_alignment, reduced_frames
from generator.model.loaders import load_any_model

BODY = RigidBody(mass=1.0, com=(0.1, 0.0, 0.0), inertia=(0.1, 0.0, 0.0, 0.1, 0.0, 0.1))


def rz(angle):
    c, s = np.cos(angle), np.sin(angle)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def file_frames(model: ChainModel, q):
    """(rotation, origin) of every body frame and the tip in the base, composed from the
    file's placements (URDF semantics: turn about or slide along `axis` by q_i)."""
    out = []
    for j, qi, parent in zip(model.joints, q, model.parents):
        R, o = out[parent] if parent >= 0 else (np.eye(3), np.zeros(3))
        Ro, axis = np.array(j.origin.matrix()), np.array(j.axis)
        o = o + R @ np.array(j.origin.translation)
        if j.type == "revolute":
            R = R @ Ro @ Rotation.from_rotvec(qi * axis).as_matrix()
        else:
            o, R = o + R @ Ro @ axis * qi, R @ Ro
        out.append((R, o))
    tip = (R @ np.array(model.tip.matrix()), o + R @ np.array(model.tip.translation))
    return out, tip


def reduced(model: ChainModel, q):
    """The same, composed from reduced_frames: x_parent = E_i J_i(q_i) x_i + p_i."""
    frames, (tip_E, tip_p) = reduced_frames(model)
    out = []
    for j, qi, (E, p, F, offset), parent in zip(model.joints, q, frames, model.parents):
        V, r, _ = out[parent] if parent >= 0 else (np.eye(3), np.zeros(3), None)
        if j.type == "revolute":
            r, V = r + V @ p, V @ E @ rz(qi + offset)
        else:
            r, V = r + V @ (p + qi * E[:, 2]), V @ E
        out.append((V, r, F))
    V, r, _ = out[-1]
    return frames, out, (V @ tip_E, r + V @ tip_p)


def random_chain(seed: int, parents=None) -> ChainModel:
    """Random placements and axes (coordinate and oblique), revolute and prismatic joints; a
    tree (not validated: validate_chain takes serial chains only) where parents are given."""
    rng = np.random.default_rng(seed)
    joints = []
    for i in range(len(parents) if parents else 6):
        axis = np.eye(3)[rng.integers(3)] * rng.choice([-1, 1]) if i % 2 else rng.standard_normal(3)
        rotation = Rotation.random(random_state=seed * 10 + i).as_matrix() if i % 3 else np.eye(3)
        joints.append(ChainJoint(name=f"j{i}", type="prismatic" if i == 3 else "revolute",
                                 origin=Transform(tuple(rotation.reshape(-1)), tuple(rng.uniform(-0.5, 0.5, 3))),
                                 axis=tuple(axis / np.linalg.norm(axis)), body=BODY))
    tip = Transform(tuple(Rotation.random(random_state=seed).as_matrix().reshape(-1)), (0.1, 0.2, 0.3))
    if parents:
        return ChainModel(name=f"tree{seed}", joints=tuple(joints), tip=tip, parents=parents)
    return validate_chain(ChainModel(name=f"chain{seed}", joints=tuple(joints), tip=tip))


MODEL_FILES = sorted(p.name for p in MODELS.glob("*_dh.toml")) + ["puma560_mdh.toml"]


@pytest.mark.parametrize("model", [random_chain(1), random_chain(2),
                                   random_chain(3, (-1, 0, 0, 0, 2, -1, 5)), random_chain(4, (-1, 0, 1, 0, 0, 1, 5)),
                                   *(load_any_model(MODELS / name) for name in MODEL_FILES)],
                         ids=lambda m: m.name)
def test_reduced_frames_are_the_files_frames_turned(model):
    rng = np.random.default_rng(0)
    for _ in range(5):
        q = rng.uniform(-np.pi, np.pi, model.n)
        files, (tip_R, tip_o) = file_frames(model, q)
        frames, mine, (my_tip_R, my_tip_o) = reduced(model, q)
        for (R, o), (V, r, F) in zip(files, mine):
            np.testing.assert_allclose(V, R @ F, atol=1e-12)
            np.testing.assert_allclose(r, o, atol=1e-12)
        np.testing.assert_allclose(my_tip_R, tip_R, atol=1e-12)
        np.testing.assert_allclose(my_tip_o, tip_o, atol=1e-12)
    joints, parents = model.joints, model.parents
    for i, (E, _, F, _) in enumerate(frames):
        np.testing.assert_allclose(E @ E.T, np.eye(3), atol=1e-12)
        np.testing.assert_allclose(F @ np.array([0, 0, 1.0]), joints[i].axis, atol=1e-12)
        parent = parents[i]
        if (parent >= 0 and parents.index(parent) == i                  # the parent's first child
                and joints[i].type == joints[parent].type == "revolute"):   # Rz factors absorbed
            np.testing.assert_allclose(E[0], [1, 0, 0], atol=1e-12)
            np.testing.assert_allclose(E[:, 0], [1, 0, 0], atol=1e-12)


@pytest.mark.parametrize("axis", [(1, 0, 0), (0, -1, 0), (0, 0, 1), (0, 0, -1), (0.6, 0, 0.8),
                                  (0, 0, -1 + 1e-9), (1 / 3, -2 / 3, 2 / 3)])
def test_axis_alignment_turns_z_onto_the_axis(axis):
    A = axis_alignment(axis)
    np.testing.assert_allclose(A @ [0, 0, 1], np.array(axis) / np.linalg.norm(axis), atol=1e-8)
    np.testing.assert_allclose(A.T @ A, np.eye(3), atol=1e-12)
    assert np.linalg.det(A) == pytest.approx(1.0)
    if np.count_nonzero(axis) == 1:         # a coordinate axis: a signed permutation, exact
        assert set(np.abs(A).reshape(-1)) == {0.0, 1.0}
