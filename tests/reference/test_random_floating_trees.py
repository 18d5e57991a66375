"""generator.model.random_chain.random_mjcf_tree (random MJCF trees with ball joints, floating
and fixed) and the convention maps of tests/floating_reference.py, before any generated code.

Each file read by two independent parsers, Pinocchio's (buildModelFromMJCF; a URDF on a
free-flyer root) and MuJoCo's, gives the same H, inverse and forward dynamics to 1e-12 once
the conventions are mapped (w-first quaternions, a free joint's linear velocity in the world
frame and its qacc's omega x v term): the maps the generated code is checked through are
right, and the trees are what the module promises (read off Pinocchio's parse).
"""
from __future__ import annotations

import re
from collections import Counter

import numpy as np
import pytest

from conftest import rel_err
from floating_reference import Layout, MujocoMap, PinocchioReference, mujoco_model, pinocchio_model, states, stripped_urdf
from generator.model.random_chain import random_mjcf_tree, random_tree
from generator.model.robots import erd_path

SIZES = [(2, 1, True), (3, 2, False), (5, 3, True), (8, 4, True), (12, 5, False), (20, 6, True), (40, 7, True)]
IDS = [f"{'floating' if f else 'fixed'}{n}" for n, _, f in SIZES]


def written(tmp_path, n: int, seed: int, floating: bool):
    tree = random_mjcf_tree(n, seed, floating)
    path = tmp_path / f"tree{n}_{seed}.xml"
    path.write_text(tree.mjcf)
    return tree, path


def agree(pin_model, m, count: int, seed: int):
    reference = PinocchioReference(pin_model)
    names = [pin_model.names[i] for i in range(1, pin_model.njoints)]
    mj = MujocoMap(m, reference.layout, names)
    for q, v, a, tau in states(reference.layout, count, seed):
        assert rel_err(mj.mass_matrix(q), reference.mass_matrix(q)) <= 1e-12
        assert rel_err(mj.inverse_dynamics(q, v, a), reference.inverse_dynamics(q, v, a)) <= 1e-12
        fd = reference.forward_dynamics(q, v, tau)
        cond = np.linalg.cond(reference.mass_matrix(q))
        assert rel_err(mj.forward_dynamics(q, v, tau), fd) <= max(1e-12, 10 * np.finfo(float).eps * cond)


@pytest.mark.parametrize("n,seed,floating", SIZES, ids=IDS)
def test_pinocchio_and_mujoco_read_the_same_mjcf_tree(tmp_path, n, seed, floating):
    tree, path = written(tmp_path, n, seed, floating)
    pin_model = pinocchio_model(path, tree.gravity)
    assert pin_model.njoints - 1 == n + floating
    agree(pin_model, mujoco_model(path, tree.gravity), 4, seed)


def test_pinocchio_and_mujoco_read_the_same_floating_urdf(tmp_path):
    """Solo12 on a free-flyer root (Pinocchio) and with a free joint on its base link (MuJoCo)."""
    path = tmp_path / "solo12.urdf"
    path.write_text(stripped_urdf(erd_path("solo_description/robots/solo12.urdf").read_text()))
    gravity = (0.0, 0.0, -9.81)
    pin_model = pinocchio_model(path, gravity)
    assert (pin_model.nq, pin_model.nv) == (19, 18)
    agree(pin_model, mujoco_model(path, gravity, root="base_link"), 4, 3)


@pytest.mark.parametrize("n,seed,floating", SIZES, ids=IDS)
def test_mjcf_tree_topology(tmp_path, n, seed, floating):
    tree, path = written(tmp_path, n, seed, floating)
    model = pinocchio_model(path, tree.gravity)
    layout = Layout(model)
    assert (layout.kinds[0] == "free") == floating and layout.kinds[1:].count("free") == 0
    top = 1 if floating else 0                 # the joint the branches start from
    children = Counter(model.parents[i] for i in range(1, model.njoints))
    assert children[top] >= 2
    assert max(children.values()) <= 3
    if n >= 4:
        assert max(children[i] for i in range(top + 1, model.njoints)) >= 2
    names = [model.names[i] for i in range(1, model.njoints)]
    assert names == ["root"] * floating + sorted(names[floating:], key=lambda s: names.index(s))


def test_mjcf_trees_mix_every_joint_kind_and_welded_bodies(tmp_path):
    """Over the sizes tested: hinges with and without range, slides and balls (read as
    Pinocchio's spherical joints), anchors off the body origin, armature, spacers (massive and
    not) and leaves without joints."""
    kinds, text = Counter(), ""
    for n, seed, floating in SIZES:
        tree, path = written(tmp_path, n, seed, floating)
        text += tree.mjcf
        kinds.update(Layout(pinocchio_model(path, tree.gravity)).kinds)
    for kind in ('type="hinge" range', 'type="hinge" axis', 'type="slide"', 'type="ball"', "armature=",
                 '<body name="leaf', "<freejoint"):
        assert text.count(kind) >= 2, kind
    assert len(re.findall(r'type="(?:hinge|ball)"[^>]* pos=', text)) > 5
    assert len(re.findall(r'<body name="spacer\d+"[^>]*><inertial', text)) > 0
    assert len(re.findall(r'<body name="spacer\d+"[^>]*>\n', text)) > 0
    assert kinds["ball"] > 10 and kinds["free"] == sum(f for *_, f in SIZES)
    assert kinds["circle"] + kinds["scalar"] > 30


def test_deterministic_and_the_floating_overlay():
    assert random_mjcf_tree(12, 5) == random_mjcf_tree(12, 5) != random_mjcf_tree(12, 6)
    tree = random_tree(5, 3)
    plain, floating = tree.overlay_toml("t.urdf"), tree.overlay_toml("t.urdf", floating_base=True)
    assert "floating_base" not in plain and floating.replace("floating_base = true\n", "") == plain
    assert random_mjcf_tree(5, 3, floating=False).mjcf.count("<freejoint") == 0
    with pytest.raises(ValueError, match="2 to 60"):
        random_mjcf_tree(1, 0)
