"""URDF kinematic trees (generator/model/urdf.py without a tip): the joint order of Pinocchio's
own URDF parser, locking against pin.buildReducedModel, mimic joints, and every refusal in
one line naming the file."""
from __future__ import annotations

import re
import subprocess
import sys

import numpy as np
import pinocchio as pin
import pytest

from generator.model.chain import ChainModel, serial_parents, validate_chain
from generator.model.loaders import load_any_model
from generator.model.planar import ModelError
from generator.model.robots import erd_path
from generator.model.urdf import load_urdf
from generator.verification.engines.pinocchio_engine import PinocchioArm, build_chain_model

from test_urdf import INERTIAL, refused, urdf, write

RTOL = 1e-12


def erd(path: str):
    return erd_path(path)


def tree_urdf(extra_joints: str = "", extra_links: str = "") -> str:
    """The two-joint arm of test_urdf with a second branch on l1 (j3 -> l3) and a fixed leaf x on l2."""
    links = (f'<link name="l3">{INERTIAL.format(m="0.5", i="0.1")}</link><link name="x"/>{extra_links}')
    joints = ('<joint name="j3" type="prismatic"><parent link="l1"/><child link="l3"/>'
              '<origin xyz="0.1 0 0.2" rpy="0 0.3 0"/><axis xyz="1 0 0"/>'
              '<limit lower="-1" upper="1" effort="1" velocity="1"/></joint>'
              '<joint name="jx" type="fixed"><parent link="l2"/><child link="x"/><origin xyz="0 0 0.3"/></joint>'
              f'{extra_joints}')
    return urdf(links, joints)


def pin_names(path, **kwargs) -> list[str]:
    return list(pin.buildModelFromUrdf(str(path), **kwargs).names)[1:]


def pin_parents(model) -> list[int]:
    """Pinocchio's parent array as body indices (-1 the universe)."""
    return [p - 1 for p in list(model.parents)[1:]]


def pin_q(model, angles) -> np.ndarray:
    """A configuration of `model` from one coordinate per joint (continuous joints: cos, sin)."""
    q = np.zeros(model.nq)
    for jid in range(1, model.njoints):
        idx, value = model.idx_qs[jid], angles[model.idx_vs[jid]]
        if model.nqs[jid] == 2:
            q[idx:idx + 2] = (np.cos(value), np.sin(value))
        else:
            q[idx] = value
    return q


def assert_same_dynamics(ours: pin.Model, theirs: pin.Model, states: int = 3, seed: int = 0):
    """H and ID of both models agree to RTOL at random states."""
    assert ours.nv == theirs.nv
    ours_data, theirs_data = ours.createData(), theirs.createData()
    rng = np.random.default_rng(seed)
    for _ in range(states):
        angles, v, a = (rng.uniform(-1, 1, ours.nv) for _ in range(3))
        q_ours, q_theirs = pin_q(ours, angles), pin_q(theirs, angles)
        h_ours = pin.crba(ours, ours_data, q_ours)
        h_theirs = pin.crba(theirs, theirs_data, q_theirs)
        h_ours, h_theirs = (np.triu(h) + np.triu(h, 1).T for h in (h_ours, h_theirs))
        np.testing.assert_allclose(h_ours, h_theirs, rtol=0, atol=RTOL * np.abs(h_theirs).max())
        tau_ours = pin.rnea(ours, ours_data, q_ours, v, a)
        tau_theirs = pin.rnea(theirs, theirs_data, q_theirs, v, a)
        np.testing.assert_allclose(tau_ours, tau_theirs, rtol=0, atol=RTOL * np.abs(tau_theirs).max())


# -- the tree and its order ------------------------------------------------------------------

def test_a_tree_is_every_moving_joint_depth_first(tmp_path):
    path = write(tmp_path, tree_urdf())
    tree = load_urdf(path)
    assert [j.name for j in tree.joints] == pin_names(path) == ["j1", "j2", "j3"]
    assert tree.parents == (-1, 0, 0) and tree.bodies == ("l1", "l2", "l3")
    assert tree.joints[2].type == "prismatic" and tree.joints[2].body.mass == 0.5
    # the tip: the last link of the last body (l3), not the fixed leaf x merged into l2
    assert tree.tip_link == "l3" and tree.notes == ("merged into l2: jx",)
    assert_same_dynamics(build_chain_model(tree), pin.buildModelFromUrdf(str(path)))


def test_children_go_in_pinocchio_order_by_joint_name_not_file_order(tmp_path):
    """urdfdom keeps a link's child joints in a std::map: Pinocchio's order is by joint name,
    whatever the file's order (here the reverse of it), through fixed joints too."""
    leaf = INERTIAL.format(m="0.2", i="0.1")
    links = "".join(f'<link name="{n}">{leaf}</link>' for n in ("a", "b", "c", "d")) + '<link name="f"/>'

    def revolute(name, parent, child):
        return (f'<joint name="{name}" type="revolute"><parent link="{parent}"/><child link="{child}"/>'
                '<axis xyz="0 0 1"/><limit lower="-1" upper="1" effort="1" velocity="1"/></joint>')
    joints = (revolute("zz", "base", "a") + '<joint name="yy" type="fixed"><parent link="base"/><child link="f"/></joint>'
              + revolute("mm", "f", "d") + revolute("aa", "base", "b") + revolute("bb", "a", "c"))
    text = f'<robot name="order"><link name="base"/>{links}{joints}</robot>'
    path = write(tmp_path, text)
    tree = load_urdf(path)
    assert [j.name for j in tree.joints] == pin_names(path) == ["aa", "mm", "zz", "bb"]
    assert list(tree.parents) == pin_parents(pin.buildModelFromUrdf(str(path))) == [-1, -1, -1, 2]


def _sane_inertias(text: str) -> str:
    """The file with every <inertia> a valid one: allegro's fingers break the triangle
    inequality, which the loader refuses; the joint order does not depend on them."""
    return re.sub(r"<inertia\b[^>]*/>", '<inertia ixx="1e-3" ixy="0" ixz="0" iyy="1e-3" iyz="0" izz="1e-3"/>', text)


def robot(path, options, dof, sanitise=False):
    return pytest.param(path, options, dof, sanitise, id=path.rsplit("/", 1)[-1])


ROBOTS = [
    robot("panda_description/urdf/panda.urdf", {"mimic": "independent"}, 9),
    robot("ur_description/urdf/ur10_robot.urdf", {}, 6),
    robot("solo_description/robots/solo12.urdf", {}, 12),
    robot("allegro_hand_description/urdf/allegro_right_hand.urdf", {}, 16, sanitise=True),
    robot("hyq_description/robots/hyq_no_sensors.urdf", {}, 12),   # its placeholder links merge into rigid bodies
    robot("baxter_description/urdf/baxter.urdf", {"mimic": "independent"}, 19),
    robot("talos_data/robots/talos_full_v2.urdf", {"mimic": "independent"}, 44),
]


@pytest.mark.parametrize("robot,options,dof,sanitise", ROBOTS)
def test_joint_order_and_dynamics_are_pinocchios(tmp_path, robot, options, dof, sanitise):
    path = erd(robot)
    if sanitise:
        path = write(tmp_path, _sane_inertias(path.read_text()), path.name)
    tree = load_urdf(path, exact_geometry=True, **options)
    theirs = pin.buildModelFromUrdf(str(path))
    assert tree.n == dof == theirs.nv
    assert [j.name for j in tree.joints] == list(theirs.names)[1:]
    assert list(tree.parents) == pin_parents(theirs)
    assert list(tree.bodies) == [theirs.frames[theirs.getFrameId(b)].name for b in tree.bodies]
    assert validate_chain(tree) is tree
    assert_same_dynamics(build_chain_model(tree), theirs, states=2)


def test_ur10_without_a_tip_is_the_chain_it_is():
    """Its leaves ee_link, tool0 and base hang off fixed joints: a serial chain, the tip the
    last link of the last body (tool0, by joint name after ee_link)."""
    chain = load_urdf(erd("ur_description/urdf/ur10_robot.urdf"))
    assert chain.n == 6 and chain.parents == serial_parents(6) and chain.tip_link == "tool0"
    with_tip = load_urdf(erd("ur_description/urdf/ur10_robot.urdf"), tip="tool0")
    assert chain.joints == with_tip.joints and chain.tip == with_tip.tip


def test_a_single_path_loads_as_before(tmp_path):
    """One leaf: the chain path and its notes, byte for byte the model --tip gives."""
    path = write(tmp_path, urdf())
    assert load_urdf(path) == load_urdf(path, tip="l2")


# -- locking ---------------------------------------------------------------------------------

LOCKS = [
    ("panda_description/urdf/panda.urdf", {"mimic": "independent"},
     {"panda_finger_joint1": 0.02, "panda_finger_joint2": 0.03, "panda_joint4": -1.2}),
    ("solo_description/robots/solo12.urdf", {}, {"FL_KFE": 0.7, "HR_HAA": -0.3, "FR_HFE": 0.0}),
    ("ur_description/urdf/ur10_robot.urdf", {}, {"elbow_joint": 1.1}),
]


@pytest.mark.parametrize("robot,options,locks", LOCKS, ids=[r[0].split("/")[-1] for r in LOCKS])
def test_locking_is_pinocchios_build_reduced_model(robot, options, locks):
    path = erd(robot)
    tree = load_urdf(path, exact_geometry=True, lock=locks, **options)
    full = pin.buildModelFromUrdf(str(path))
    q_ref = pin.neutral(full)
    for name, value in locks.items():
        jid = full.getJointId(name)
        q_ref[full.idx_qs[jid]] = value
    reduced = pin.buildReducedModel(full, [full.getJointId(n) for n in locks], q_ref)
    assert [j.name for j in tree.joints] == list(reduced.names)[1:]
    assert list(tree.parents) == pin_parents(reduced)
    assert_same_dynamics(build_chain_model(tree), reduced)
    locked_notes = [n for n in tree.notes if "locked at" in n]
    assert locked_notes and all(f"{name} locked at {value:g}" in " ".join(tree.notes) for name, value in locks.items())


def test_lock_without_a_value_is_zero_and_the_fingers_locked_give_the_chain_to_the_hand():
    panda = erd("panda_description/urdf/panda.urdf")
    locked = load_urdf(panda, lock={"panda_finger_joint1": 0, "panda_finger_joint2": 0})
    chain = load_urdf(panda, tip="panda_hand")
    assert [j.name for j in locked.joints] == [j.name for j in chain.joints]
    assert locked.parents == chain.parents
    for ours, theirs in zip(locked.joints, chain.joints):
        assert ours.origin == theirs.origin and ours.body == theirs.body


def test_a_locked_continuous_joint_turns_its_children(tmp_path):
    """j2 (continuous) locked at 0.4 rad welds l2, turned by 0.4 rad, and the leaf x below it
    into l1: H and ID of the remaining joints are those of Pinocchio's reduced model (whose q
    of a continuous joint is cos, sin)."""
    path = write(tmp_path, tree_urdf())
    tree = load_urdf(path, lock={"j2": 0.4})
    full = pin.buildModelFromUrdf(str(path))
    q_ref = pin_q(full, np.array([0.0, 0.4, 0.0]))
    reduced = pin.buildReducedModel(full, [full.getJointId("j2")], q_ref)
    assert [j.name for j in tree.joints] == ["j1", "j3"] and tree.parents == (-1, 0)
    assert_same_dynamics(build_chain_model(tree), reduced)
    assert tree.notes == ("merged into l1: j2 locked at 0.4 rad, jx",)


# -- refusals --------------------------------------------------------------------------------

LINK_F = f'<link name="f">{INERTIAL.format(m="0.1", i="0.1")}</link>'
BAD_TREES = [
    ("floating anywhere", lambda: tree_urdf('<joint name="jf" type="floating"><parent link="l3"/><child link="f"/></joint>', LINK_F),
     {}, "joint 'jf' is a floating joint inside the tree, which is not generated (a floating base is the root "
         "link's: load the tree below it as a floating base, --base f --floating-base)"),
    ("floating anywhere, even with a floating base",
     lambda: tree_urdf('<joint name="jf" type="floating"><parent link="l3"/><child link="f"/></joint>', LINK_F),
     {"floating_base": True}, "joint 'jf' is a floating joint inside the tree"),
    ("a floating base and a tip", lambda: tree_urdf(),
     {"floating_base": True, "tip": "l3"}, "a floating base carries the whole tree below the base link"),
    ("planar anywhere", lambda: tree_urdf('<joint name="jp" type="planar"><parent link="l3"/><child link="f"/>'
                                          '<axis xyz="0 0 1"/></joint>', LINK_F),
     {}, "joint 'jp' is a planar joint, which is not supported"),
    ("mimic not locked", lambda: tree_urdf('<joint name="jm" type="revolute"><parent link="l3"/><child link="f"/>'
                                           '<axis xyz="1 0 0"/><limit lower="0" upper="1" effort="1" velocity="1"/>'
                                           '<mimic joint="j1"/></joint>', LINK_F),
     {}, "joint 'jm' mimics joint 'j1', which is not generated (a coupled joint); lock it (--lock jm[=VALUE]) "
         "or read it as a joint of its own (--mimic independent"),
    ("locked name missing", tree_urdf, {"lock": {"jj3": 0.0}},
     "the locked joint 'jj3' is not defined in the file; did you mean 'j3'?"),
    ("locked fixed joint", tree_urdf, {"lock": {"jx": 0.0}}, "the locked joint 'jx' is a fixed joint"),
    ("locked above the base", tree_urdf, {"base": "l1", "lock": {"j1": 0.0}},
     "the locked joint 'j1' is not below the base link 'l1'"),
    ("locked value", tree_urdf, {"lock": {"j1": float("nan")}}, "the value of the locked joint 'j1' must be a finite number"),
    ("every joint locked", tree_urdf, {"lock": {"j1": 0, "j2": 0, "j3": 0}},
     "every moving joint below the base link 'base' is locked (j1, j2, j3): nothing would move"),
    ("lock with a tip", tree_urdf, {"tip": "l2", "lock": {"j1": 0}}, "a lock applies to a tree loaded whole"),
    ("mimic policy", tree_urdf, {"mimic": "coupled"}, "mimic must be one of refuse, independent, got 'coupled'"),
    ("mimic on a chain", lambda: urdf(j2_extra='<mimic joint="j1"/>'), {},
     "joint 'j2' on the chain mimics joint 'j1', which is not generated (a coupled joint); read it as a joint of its own"),
]


@pytest.mark.parametrize("case,text,options,fragment", BAD_TREES, ids=[c[0] for c in BAD_TREES])
def test_bad_tree_is_refused(tmp_path, case, text, options, fragment):
    path = write(tmp_path, text())
    refused(lambda: load_urdf(path, **options), fragment, path)


def test_a_mimic_joint_locked_or_independent_loads(tmp_path):
    path = write(tmp_path, tree_urdf('<joint name="jm" type="revolute"><parent link="l3"/><child link="f"/>'
                                     '<axis xyz="1 0 0"/><limit lower="0" upper="1" effort="1" velocity="1"/>'
                                     '<mimic joint="j1"/></joint>', LINK_F))
    assert load_urdf(path, lock={"jm": 0.5}).n == 3
    independent = load_urdf(path, mimic="independent")
    assert [j.name for j in independent.joints] == pin_names(path) == ["j1", "j2", "j3", "jm"]
    assert "mimic joints read as joints of their own: jm (mimics j1)" in independent.notes
    assert load_urdf(write(tmp_path, urdf(j2_extra='<mimic joint="j1"/>'), "chain.urdf"), mimic="independent").n == 2


def test_validate_chain_takes_depth_first_trees_only():
    base = load_urdf(erd("solo_description/robots/solo12.urdf"))
    assert validate_chain(base) is base
    mixed = (-1, 0, 1, -1, 3, 1)                # body 5 hangs on 1, whose subtree ended at body 2
    joints = base.joints[:6]
    with pytest.raises(ModelError, match=r"body 5 \('.*'\) hangs on body 1, whose subtree body 4 has already "
                                         r"left: order the bodies depth first"):
        validate_chain(ChainModel("t", joints, parents=mixed, bodies=base.bodies[:6]))
    with pytest.raises(ModelError, match=r"body 2's parent must be a body before it \(-1 .. 1\), got 2"):
        validate_chain(ChainModel("t", joints[:3], parents=(-1, 0, 2), bodies=base.bodies[:3]))


# -- the command line --------------------------------------------------------------------------

@pytest.mark.parametrize("options,fragment", [
    (["--lock", "panda_fnger_joint1"], "the locked joint 'panda_fnger_joint1' is not defined in the file; "
                                       "did you mean 'panda_finger_joint1'?"),
    (["--lock", "panda_joint1=x"], "--lock panda_joint1 = 'x' is not a number"),
    (["--lock", "panda_joint1,panda_joint1=1"], "--lock names joint 'panda_joint1' twice"),
    ([], "joint 'panda_finger_joint2' mimics joint 'panda_finger_joint1'"),
    (["--mimic", "sometimes"], "argument --mimic: invalid choice: 'sometimes'"),
])
def test_cli_refusals_are_one_line_exit_2_and_write_nothing(tmp_path, options, fragment):
    out = tmp_path / "out"
    run = subprocess.run([sys.executable, "-m", "generator", "generate", "--model",
                          "erd:panda_description/urdf/panda.urdf", "--out", str(out), *options],
                         capture_output=True, text=True, timeout=120)
    assert run.returncode == 2 and fragment in run.stderr, run.stderr
    assert len(run.stderr.strip().splitlines()) == 1, run.stderr
    assert not out.exists()


# -- overlays ----------------------------------------------------------------------------------

def test_an_overlay_locks_by_table_or_list_and_reads_mimics(tmp_path):
    write(tmp_path, tree_urdf('<joint name="jm" type="revolute"><parent link="l3"/><child link="f"/>'
                              '<axis xyz="1 0 0"/><limit lower="0" upper="1" effort="1" velocity="1"/>'
                              '<mimic joint="j1"/></joint>', LINK_F))
    overlay = write(tmp_path, 'urdf = "robot.urdf"\nlock = {j2 = 0.4, jm = 0}\n', "by_table.toml")
    assert load_any_model(overlay) == load_urdf(tmp_path / "robot.urdf", lock={"j2": 0.4, "jm": 0.0})
    listed = write(tmp_path, 'urdf = "robot.urdf"\nlock = ["j2"]\nmimic = "independent"\n', "by_list.toml")
    model = load_any_model(listed)
    assert [j.name for j in model.joints] == ["j1", "j3", "jm"] and "j2 locked at 0 rad" in " ".join(model.notes)


@pytest.mark.parametrize("text,fragment", [
    ('lock = "j2"\n', "lock must be a table of joint names and values ({j1 = 0.5}) or a list of joint names"),
    ('lock = [1]\n', "lock must be a table of joint names and values"),
    ('lock = {j2 = "half"}\n', "the value of the locked joint 'j2' must be a number, got 'half'"),
    ('mimic = true\n', "mimic must be a string, got True"),
    ('mimic = "coupled"\n', "mimic must be one of refuse, independent, got 'coupled'"),
    ('lok = ["j2"]\n', "unknown key 'lok' at the top level; did you mean 'lock'?"),
])
def test_bad_overlay_locks_are_refused(tmp_path, text, fragment):
    write(tmp_path, tree_urdf())
    overlay = write(tmp_path, f'urdf = "robot.urdf"\n{text}', "o.toml")
    with pytest.raises(ModelError) as info:
        load_any_model(overlay)
    message = str(info.value)
    assert fragment in message and str(overlay) in message and "\n" not in message, message


def test_cli_locks_and_the_banner_lists_them(tmp_path):
    """Both fingers locked: the Panda's 7 arm joints, the locks in the header's banner."""
    out = tmp_path / "out"
    run = subprocess.run([sys.executable, "-m", "generator", "generate", "--model",
                          "erd:panda_description/urdf/panda.urdf", "--out", str(out),
                          "--lock", "panda_finger_joint1=0.02, panda_finger_joint2"],
                         capture_output=True, text=True, timeout=300)
    assert run.returncode == 0, run.stderr
    assert "(7 joints," in run.stderr
    header = (out / "panda.h").read_text()
    assert ("merged into panda_link7: panda_joint8, panda_hand_joint, panda_finger_joint1 locked at 0.02 m, "
            "panda_finger_joint2 locked at 0 m, panda_hand_tcp_joint") in header


def test_pinocchios_own_reading_of_a_locked_tree_is_the_models():
    """PinocchioArm.from_urdf (compare's Pinocchio for a URDF) locks at chain.locked's values:
    its H is the one of the model assembled joint by joint, at random states."""
    path = erd("panda_description/urdf/panda.urdf")
    tree = load_urdf(path, lock={"panda_joint4": -1.2, "panda_finger_joint1": 0.02}, mimic="independent")
    assert tree.locked == (("panda_finger_joint1", 0.02), ("panda_joint4", -1.2))
    assert tree.digest() == load_urdf(path, lock={"panda_joint4": -1.2, "panda_finger_joint1": 0.02},
                                      mimic="independent").digest()
    from_file, assembled = PinocchioArm.from_urdf(path, tree), PinocchioArm(tree)
    for q, _, _ in (tuple(np.random.default_rng(s).uniform(-1, 1, (3, tree.n))) for s in range(3)):
        h = assembled.mass_matrix(q)
        np.testing.assert_allclose(from_file.mass_matrix(q), h, rtol=0, atol=RTOL * np.abs(h).max())
