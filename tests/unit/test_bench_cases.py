"""The benchmark's model files (bench/cases.py write_chain_model): a tree, a floating base
included, written for bench/pinocchio_model.h is the model Pinocchio's reference engine builds
from the same ChainModel, so the C++ benchmarks time the robot the C was generated from.

The file is read back here as pinocchio_model.h's read_tree reads it (per joint: Pinocchio's
joint model, parent index, axis, placement, mass, CoM, inertia, armature, friction) and
compared, on random states, with generator.verification.engines.pinocchio_engine.build_chain_model
and the model's own friction.
"""
from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest

from generator.model.loaders import load_any_model
from generator.model.robots import erd_path
from generator.verification.engines import per_dof
from generator.verification.engines.pinocchio_engine import build_chain_model

sys.path.insert(0, str(Path(__file__).resolve().parents[2] / "bench"))
from cases import TREES, quaternion_offsets, write_chain_model  # noqa: E402


def read_tree(path: Path) -> tuple[pin.Model, np.ndarray]:
    """bench/pinocchio_model.h's read_tree, in Python: the model and, per entry of v, the
    friction's (viscous, Coulomb, smoothing)."""
    lines = path.read_text().splitlines()
    n, *gravity = lines[0].split()
    assert lines[1] == "tree"
    model, armature, friction = pin.Model(), [], []
    for i, line in enumerate(lines[2:2 + int(n)]):
        kind, parent, *numbers = line.split()
        v = [float(x) for x in numbers]
        assert len(v) == 29 and -1 <= int(parent) < i
        axis = np.array(v[0:3])
        joint = getattr(pin, kind)(axis) if kind.endswith("Unaligned") else getattr(pin, kind)()
        jid = model.addJoint(int(parent) + 1, joint, pin.SE3(np.array(v[3:12]).reshape(3, 3), np.array(v[12:15])),
                             f"joint{i + 1}")
        xx, xy, xz, yy, yz, zz = v[19:25]
        inertia = np.array([[xx, xy, xz], [xy, yy, yz], [xz, yz, zz]])
        model.appendBodyToJoint(jid, pin.Inertia(v[15], np.array(v[16:19]), inertia), pin.SE3.Identity())
        armature += [v[25]] * model.joints[jid].nv
        friction += [v[26:29]] * model.joints[jid].nv
    model.armature = np.array(armature)
    model.gravity = pin.Motion(np.array([float(g) for g in gravity]), np.zeros(3))
    return model, np.array(friction)


@pytest.mark.parametrize("name, floating", [("panda9", False), ("solo12", True)])
def test_a_tree_written_for_pinocchio_is_the_reference_engines_model(tmp_path, name, floating):
    path, options, _ = TREES[name]
    chain = load_any_model(erd_path(path), name=name, floating_base=floating, **options)
    assert len(set(chain.parents)) < chain.n          # a branched tree: some joint has two children
    assert any(j.viscous_friction for j in chain.joints) == (name == "panda9")   # the fingers' damping
    write_chain_model(chain, tmp_path / "model.txt")
    (written, friction), reference = read_tree(tmp_path / "model.txt"), build_chain_model(chain)
    np.testing.assert_array_equal(friction, np.stack([per_dof(chain, [getattr(j, k) for j in chain.joints]) for k in (
        "viscous_friction", "coulomb_friction", "coulomb_smoothing")], axis=1))
    assert (written.nq, written.nv) == (reference.nq, reference.nv) == (chain.nq, chain.nv)
    assert list(written.parents) == list(reference.parents)
    d1, d2 = written.createData(), reference.createData()
    rng = np.random.default_rng(20)
    offsets = [int(x) for x in quaternion_offsets(chain).split(",") if x]
    assert offsets == ([3] if floating else [])
    for _ in range(3):
        q = pin.randomConfiguration(reference, -np.ones(reference.nq), np.ones(reference.nq))
        v, a = rng.uniform(-2, 2, reference.nv), rng.uniform(-5, 5, reference.nv)
        np.testing.assert_allclose(pin.crba(written, d1, q), pin.crba(reference, d2, q), rtol=0, atol=1e-12)
        np.testing.assert_allclose(pin.rnea(written, d1, q, v, a), pin.rnea(reference, d2, q, v, a),
                                   rtol=0, atol=1e-11)


def test_the_whole_body_frames_file_places_the_frames_and_contacts_as_pinocchio_on_the_urdf(tmp_path):
    """bench/wholebody.py's frames file (write_frames, read as wholebody_pinocchio_bench.cpp's
    read_frames reads it) on the tree file puts Solo12's generated frames and its contact feet
    where Pinocchio built from the URDF puts them (framesForwardKinematics, random states)."""
    from generator.verification.engines.pinocchio_engine import PinocchioArm
    from wholebody import ROBOTS, load, write_frames
    chain = load("solo12")
    write_chain_model(chain, tmp_path / "model.txt")
    write_frames(chain, tmp_path / "frames.txt")
    model, _ = read_tree(tmp_path / "model.txt")
    lines = (tmp_path / "frames.txt").read_text().splitlines()
    k, c = (int(x) for x in lines[0].split())
    assert (k, c) == (len(chain.generated_frames), 4) and [x.dimension for x in chain.contacts] == [3] * 4
    ids = []
    for i, line in enumerate(lines[1:1 + k + c]):
        joint, *numbers = line.split()
        v = [float(x) for x in (numbers if i < k else numbers[1:])]
        ids.append(model.addFrame(pin.Frame(f"f{i}", int(joint), pin.SE3(np.array(v[:9]).reshape(3, 3),
                                                                               np.array(v[9:])), pin.FrameType.OP_FRAME)))
    engine = PinocchioArm.from_urdf(erd_path(ROBOTS["solo12"][0]), chain)
    data = model.createData()
    names = [f.name for f in chain.generated_frames]
    assert names == [x.name for x in chain.contacts]          # the four feet, as frames and as contacts
    for _ in range(3):
        q = pin.randomConfiguration(model, -np.ones(model.nq), np.ones(model.nq))
        pin.framesForwardKinematics(model, data, q)
        X = np.array([np.hstack([data.oMf[f].rotation, data.oMf[f].translation[:, None]]).ravel() for f in ids])
        expected = engine.frame_placements(q).reshape(k, 12)
        np.testing.assert_allclose(X[:k], expected, rtol=0, atol=1e-12)
        np.testing.assert_allclose(X[k:], expected, rtol=0, atol=1e-12)
