"""generator.model.random_chain.random_tree: the random trees the tree tests are built from.

Its URDF read by two independent parsers, Pinocchio's (buildModelFromUrdf) and MuJoCo's
(MjModel.from_xml_path, which fuses the fixed joints itself), gives the same H and inverse
dynamics to 1e-12 (joints matched by name, limits off); the topology is what the module
promises (branches at the base, a moving body with two or three children, fixed joints
inside, every joint kind), read off Pinocchio's parse, not off the generator's own state.
"""
from __future__ import annotations

import re
from collections import Counter

import mujoco
import numpy as np
import pinocchio as pin
import pytest

from conftest import rel_err
from generator.model.random_chain import random_chain, random_tree

SIZES = [(2, 1), (3, 2), (5, 3), (8, 4), (12, 5), (20, 6), (40, 7)]


def parsed(tmp_path, n: int, seed: int):
    tree = random_tree(n, seed)
    path = tmp_path / f"tree{n}_{seed}.urdf"
    path.write_text(tree.urdf)
    return tree, path, pin.buildModelFromUrdf(str(path))


def pinocchio_q(model: pin.Model, q) -> np.ndarray:
    """Pinocchio's configuration for angles q (a continuous joint is (cos, sin))."""
    out = np.empty(model.nq)
    for i in range(1, model.njoints):
        joint, x = model.joints[i], q[i - 1]
        out[joint.idx_q:joint.idx_q + joint.nq] = [np.cos(x), np.sin(x)] if joint.nq == 2 else [x]
    return out


@pytest.mark.parametrize("n,seed", SIZES, ids=[f"n{n}" for n, _ in SIZES])
def test_pinocchio_and_mujoco_read_the_same_tree(tmp_path, n, seed):
    tree, path, model = parsed(tmp_path, n, seed)
    assert model.nv == n
    model.gravity = pin.Motion(np.array(tree.gravity), np.zeros(3))
    data = model.createData()
    mj = mujoco.MjModel.from_xml_path(str(path))
    mj.opt.gravity[:] = tree.gravity
    mj.opt.disableflags |= mujoco.mjtDisableBit.mjDSBL_CONSTRAINT     # the URDF's limits
    md = mujoco.MjData(mj)
    names = [model.names[i] for i in range(1, model.njoints)]
    dof = np.array([mj.joint(name).dofadr[0] for name in names])
    qpos = np.array([mj.joint(name).qposadr[0] for name in names])
    rng = np.random.default_rng(seed)
    for _ in range(5):
        q, qd, qdd = rng.uniform(-np.pi, np.pi, n), rng.uniform(-3, 3, n), rng.uniform(-10, 10, n)
        H = pin.crba(model, data, pinocchio_q(model, q))
        H = np.triu(H) + np.triu(H, 1).T
        tau = pin.rnea(model, data, pinocchio_q(model, q), qd, qdd)
        md.qpos[qpos], md.qvel[dof] = q, qd
        mujoco.mj_forward(mj, md)
        M = np.zeros((n, n))
        mujoco.mj_fullM(mj, md, M)
        md.qacc[dof] = qdd
        mujoco.mj_inverse(mj, md)
        assert rel_err(M[np.ix_(dof, dof)], H) <= 1e-12
        assert rel_err(md.qfrc_inverse[dof], tau) <= 1e-12


@pytest.mark.parametrize("n,seed", SIZES, ids=[f"n{n}" for n, _ in SIZES])
def test_tree_topology(tmp_path, n, seed):
    tree, _, model = parsed(tmp_path, n, seed)
    children = Counter(model.parents[i] for i in range(1, model.njoints))
    assert children[0] >= 2                                       # branches at the base
    assert max(children.values()) <= 3
    if n >= 4:
        assert max(children[i] for i in range(1, model.njoints)) >= 2   # a moving body branches
    # depth-first: every joint's subtree follows it contiguously (Pinocchio's own order)
    for i in range(1, model.njoints):
        sub = [j for j in range(1, model.njoints) if i in model.supports[j]]
        assert sub == list(range(i, i + len(sub)))
    assert tree.tip is None and tree.base == "base_link" and 'tip = ' not in tree.overlay_toml("t.urdf")
    assert set(tree.settings) <= {model.names[i] for i in range(1, model.njoints)}


def test_trees_mix_every_joint_kind_and_fixed_joints():
    """Over the sizes tested: revolute, continuous and prismatic joints, spacers (fixed links
    with moving children) and fixed leaves, massive and massless spacers, oblique axes."""
    kinds = Counter()
    for n, seed in SIZES:
        urdf = random_tree(n, seed).urdf
        kinds.update(re.findall(r'<joint name="(\w+?)\d+" type="(\w+)"', urdf))
        kinds["massless spacer"] += len(re.findall(r'<link name="spacer\d+"></link>', urdf))
    for kind in ("revolute", "continuous", "prismatic"):
        assert kinds[("joint", kind)] > 10
    assert kinds[("spacer_joint", "fixed")] > 5 and kinds[("leaf_joint", "fixed")] > 5
    assert kinds["massless spacer"] > 0


def test_deterministic_and_chains_unchanged():
    assert random_tree(12, 5) == random_tree(12, 5) and random_tree(12, 5) != random_tree(12, 6)
    with pytest.raises(ValueError, match="2 to 60"):
        random_tree(1, 0)
    # the chains keep their tip line (the trees drop it)
    assert 'tip = "tool"' in random_chain(3, 1).overlay_toml("c.urdf")
