"""MJCF files (generator/model/mjcf.py) read through MuJoCo's compiler: the same model as the
URDF reader's for the same robot, the same H and ID as MuJoCo's own for hand-written trees
(several joints in one body, anchors off the body origin, classes and includes), and one-line
refusals."""
from __future__ import annotations

import re
import sys

import mujoco
import numpy as np
import pinocchio as pin
import pytest

from generator.model.loaders import load_any_model
from generator.model.mjcf import load_mjcf
from generator.model.planar import ModelError
from generator.model.robots import erd_path
from generator.model.urdf import load_urdf
from generator.verification.engines.pinocchio_engine import build_chain_model

RTOL = 1e-12

DEFAULTS = """<mujoco><default>
  <joint damping="0.3" armature="0.01"/>
  <default class="wrist"><joint axis="1 0 0" frictionloss="0.2"/></default>
</default></mujoco>"""

HAND = """<?xml version="1.0"?>
<!-- a tree with two joints in one body, anchors off the origin, welded bodies, a class and an include -->
<mujoco model="hand">
  <compiler angle="radian"/>
  <include file="defaults.xml"/>
  <worldbody>
    <body name="root" pos="0 0 0.1">
      <geom type="box" size="0.1 0.1 0.1" mass="2"/>
      <body name="upper" pos="0 0 0.2" euler="0.3 0 0.2">
        <joint name="shoulder_y" axis="0 1 0" pos="0 0 -0.05"/>
        <joint name="shoulder_x" class="wrist" pos="0.01 0 0"/>
        <inertial pos="0.01 0.02 0.15" quat="0.9 0.1 0.2 0.3" mass="1.5" diaginertia="0.02 0.03 0.04"/>
        <body name="slider" pos="0 0 0.3" quat="0.8 0 0.6 0">
          <joint name="slide" type="slide" axis="0 0.6 0.8" range="-0.1 0.1" pos="0.02 0 0"/>
          <inertial pos="0 0 0.05" mass="0.5" diaginertia="0.001 0.001 0.0015"/>
          <body name="plate" pos="0.05 0 0.1"><geom type="sphere" size="0.03" mass="0.2"/></body>
        </body>
        <body name="other" pos="0 0.1 0.1">
          <joint name="other" class="wrist" range="-1 1"/>
          <inertial pos="0 0.03 0" mass="0.3" diaginertia="0.001 0.002 0.0025"/>
        </body>
      </body>
    </body>
  </worldbody>
  <actuator><motor joint="other"/></actuator>
</mujoco>"""


def write(tmp_path, name: str, text: str):
    path = tmp_path / name
    path.write_text(text)
    return path


def hand(tmp_path, body: str = HAND):
    write(tmp_path, "defaults.xml", DEFAULTS)
    return write(tmp_path, "hand.xml", body)


def refused(call, fragment: str, path):
    with pytest.raises(ModelError) as info:
        call()
    message = str(info.value)
    assert fragment in message and str(path) in message and "\n" not in message, message


def states(n: int, count: int = 3, seed: int = 0):
    rng = np.random.default_rng(seed)
    return [tuple(rng.uniform(-1, 1, n) for _ in range(3)) for _ in range(count)]


def pin_h_id(chain, q, v, a):
    model = build_chain_model(chain)
    data = model.createData()
    h = pin.crba(model, data, q)
    return np.triu(h) + np.triu(h, 1).T, pin.rnea(model, data, q, v, a).copy()


def mujoco_h(m, d) -> np.ndarray:
    """MuJoCo's H at d's state (mj_forward runs the composite rigid bodies)."""
    mujoco.mj_forward(m, d)
    full = np.zeros((m.nv, m.nv))
    mujoco.mj_fullM(m, d, full)
    return full


def close(ours, theirs, rtol=RTOL):
    np.testing.assert_allclose(ours, theirs, rtol=0, atol=rtol * np.abs(theirs).max())


def test_a_hand_written_tree_is_mujocos(tmp_path):
    path = hand(tmp_path)
    chain = load_any_model(path)
    assert [j.name for j in chain.joints] == ["shoulder_y", "shoulder_x", "slide", "other"]
    assert chain.parents == (-1, 0, 1, 1)
    assert chain.bodies == ("upper_shoulder_y", "upper", "slider", "other")
    assert chain.joints[0].body.is_empty() and chain.joints[2].type == "prismatic"
    assert chain.joints[2].body.mass == pytest.approx(0.7)          # the plate welded in
    assert (chain.joints[3].lower, chain.joints[3].upper, chain.joints[0].continuous) == (-1.0, 1.0, True)
    wrist = chain.joints[1]
    assert (wrist.rotor_inertia, wrist.gear_ratio, wrist.viscous_friction, wrist.coulomb_friction) == (0.01, 1.0, 0.3, 0.2)
    assert chain.tip_link == "other" and chain.gravity == (0.0, 0.0, -9.81)
    assert ("several joints in one body, composed through empty frames: upper (shoulder_y, shoulder_x)"
            in chain.notes)
    assert "actuators left out (the model has no counterpart): 1" in chain.notes
    m = mujoco.MjModel.from_xml_path(str(path))
    d = mujoco.MjData(m)
    for q, v, a in states(m.nv):
        d.qpos[:], d.qvel[:] = q, v
        full = mujoco_h(m, d)
        d.qacc[:] = a                  # (mj_forward wrote its own)
        tau = np.zeros(m.nv)
        mujoco.mj_rne(m, d, 1, tau)
        h, tau_ours = pin_h_id(chain, q, v, a)
        close(h, full)                 # both with the armature on the diagonal
        # Pinocchio's rnea adds the armature's torque, MuJoCo's mj_rne leaves it to mj_inverse
        close(tau_ours, tau + np.array([j.armature for j in chain.joints]) * a)


def _strip(urdf_text: str) -> str:
    """A URDF MuJoCo compiles without the network or meshes: no visuals, no collisions, and no
    fusing of fixed bodies (so MuJoCo keeps every link, as the URDF has it)."""
    text = re.sub(r"<visual\b.*?</visual>|<collision\b.*?</collision>", "", urdf_text, flags=re.S)
    return text.replace("</robot>", '<mujoco><compiler fusestatic="false" balanceinertia="false"/></mujoco></robot>')


@pytest.mark.parametrize("robot,options", [("ur_description/urdf/ur5_robot.urdf", {}),
                                           ("panda_description/urdf/panda.urdf", {"mimic": "independent"})])
def test_mujocos_compile_of_a_urdf_is_the_urdf_readers_model(tmp_path, robot, options):
    """MuJoCo compiles the URDF itself; the MJCF reader's model of that compile and the URDF
    reader's model of the file give the same H and ID to 1e-12. Saved as MJCF (mj_saveLastXML,
    which writes 6 significant digits) and read back by load_any_model, it is that model to
    the digits written, and MuJoCo's own H and ID of the saved file to 1e-12."""
    urdf = write(tmp_path, "robot.urdf", _strip(erd_path(robot).read_text()))
    from_urdf = load_urdf(urdf, exact_geometry=True, **options)
    compiled = load_mjcf(urdf)
    assert [j.name for j in compiled.joints] == [j.name for j in from_urdf.joints]
    assert compiled.parents == from_urdf.parents and compiled.tip_link == from_urdf.tip_link
    m = mujoco.MjModel.from_xml_path(str(urdf))
    saved = tmp_path / "robot.xml"
    mujoco.mj_saveLastXML(str(saved), m)
    mjcf = load_any_model(saved)
    m_saved = mujoco.MjModel.from_xml_path(str(saved))
    d = mujoco.MjData(m_saved)
    for q, v, a in states(from_urdf.n, count=2):
        h_urdf, tau_urdf = pin_h_id(from_urdf, q, v, a)
        h, tau = pin_h_id(compiled, q, v, a)
        close(h, h_urdf)
        close(tau, tau_urdf)
        h_saved, tau_saved = pin_h_id(mjcf, q, v, a)
        close(h_saved, h_urdf, rtol=1e-5)
        close(tau_saved, tau_urdf, rtol=1e-5)
        d.qpos[:] = q
        close(h_saved, mujoco_h(m_saved, d))


BALL = HAND.replace('<joint name="other" class="wrist" range="-1 1"/>', '<joint name="other" type="ball"/>')
# a second free body after the tree's joints: a second robot
FREE = HAND.replace('</worldbody>', '<body name="box"><freejoint name="float"/><geom size="0.1" mass="1"/></body></worldbody>')


@pytest.mark.parametrize("text,options,fragment", [
    (BALL, {}, "joint 'other' is a ball joint with armature, which the model gives 1-DOF joints only: remove it"),
    (FREE, {}, "joint 'float' of body 'box' is a free joint after other joints: one floating base only"),
    (HAND.replace('range="-1 1"', 'range="-1 one"'), {}, "MuJoCo cannot compile it: "),
    (HAND, {"tip": "other"}, "tip only apply to URDF files and overlays, and"),
    (HAND, {"max_links": 3}, "the tree has 4 moving joints, above the limit of 3"),
    ('<mujoco><worldbody><body name="still"><geom size="0.1"/></body></worldbody></mujoco>', {},
     "the model has no joint"),
])
def test_bad_mjcf_is_refused(tmp_path, text, options, fragment):
    path = hand(tmp_path, text)
    refused(lambda: load_any_model(path, **options), fragment, path)


def test_without_mujoco_the_error_names_the_extra(tmp_path, monkeypatch):
    path = hand(tmp_path)
    monkeypatch.setitem(sys.modules, "mujoco", None)        # import mujoco raises ImportError
    refused(lambda: load_any_model(path), "reading MJCF files needs MuJoCo, which is not installed; install with pip install", path)
    with pytest.raises(ModelError, match=r"\[mjcf\]"):
        load_any_model(path)


def test_an_xml_file_is_mjcf_by_its_root_element(tmp_path):
    path = hand(tmp_path)
    as_text = write(tmp_path, "hand.model", path.read_text())     # not .xml: '<' sends it to the XML readers
    assert load_any_model(as_text).joints == load_any_model(path).joints
    refused(lambda: load_urdf(path), "the root element is <mujoco>, not <robot>", path)
