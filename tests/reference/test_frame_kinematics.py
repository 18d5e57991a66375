"""Named frames (placements, LOCAL_WORLD_ALIGNED Jacobians, the Jdot v drift of the classical
acceleration) and the centre of mass (with its Jacobian), against Pinocchio.

The derivation on the tape (the numpy program of spatial/frame_kinematics.py and
spatial/center_of_mass.py), on random states (unit quaternions), against Pinocchio's own parse
of the same URDF (PinocchioArm.from_urdf: its frames are the file's links, so the loader's
frames, their bodies and placements are checked too): framesForwardKinematics,
getFrameJacobian(LOCAL_WORLD_ALIGNED), getFrameClassicalAcceleration after
forwardKinematics(q, v, 0), centerOfMass and jacobianCenterOfMass, 1e-12 relative. Models:
solo12 floating and fixed, the Panda tree (fingers as joints of their own), a random floating
tree, and the Panda chain to panda_hand, whose frame panda_hand is its tip: frame_jacobians
is then tip_jacobian, entry for entry. One small branched tree is also compiled: the C gives
Pinocchio's values. (A floating one waits for lead to take rollout-fix: before it the
rollout shims of a model with quaternions do not compile.)
"""
from __future__ import annotations

import numpy as np
import pytest

from generator.derivation.arrays import array_symbols
from generator.derivation.numeric_tape import numpy_function
from generator.derivation.spatial.dynamics import SpatialDynamics
from generator.derivation.tape import Tape
from generator.model.chain import select_frames
from generator.model.loaders import load_any_model
from generator.model.random_chain import random_tree
from generator.verification.compare import random_states
from generator.verification.engines.pinocchio_engine import PinocchioArm

TOLERANCE = 1e-12
STATES = 4
PANDA = "erd:panda_description/urdf/panda.urdf"
SOLO = "erd:solo_description/robots/solo12.urdf"


def rel(got, expected) -> float:
    expected = np.asarray(expected)
    return float(np.max(np.abs(np.asarray(got) - expected)) / max(1.0, float(np.max(np.abs(expected)))))


def every_frame(model):
    return select_frames(model, [f.name for f in model.frames])


def tape_functions(model):
    """numpy programs of (placements, Jacobians, drifts) of (q, qd) and (com, Jcom) of q."""
    tape = Tape()
    q, qd, qdd = (array_symbols(s, n) for s, n in (("q", model.nq), ("qd", model.nv), ("qdd", model.nv)))
    d = SpatialDynamics(tape, model, q, qd, qdd)
    X, J, a = d.frame_placements(), d.frame_jacobians(), d.frame_accelerations_drift()
    c = d.center_of_mass()
    frames = numpy_function(tape, ("q", "qd"), X + J + a)
    com = numpy_function(tape, ("q",), c["com"] + c["Jcom"])
    k, nv = len(model.selected_frames), model.nv

    def kinematics(qv, vv):
        out = frames(qv.reshape(-1, 1), vv.reshape(-1, 1))[:, 0]
        return (out[:12 * k].reshape(k, 12), out[12 * k:12 * k + 6 * nv * k].reshape(k, 6, nv),
                out[12 * k + 6 * nv * k:].reshape(k, 6))

    def center(qv):
        out = com(qv.reshape(-1, 1))[:, 0]
        return out[:3], out[3:].reshape(3, nv)
    return kinematics, center


def check_against_pinocchio(model, path):
    engine = PinocchioArm.from_urdf(path, model)
    kinematics, center = tape_functions(model)
    Q, QD, _, _ = random_states(model, STATES, seed=len(model.frames))
    for q, qd in zip(Q, QD):
        X, J, a = kinematics(q, qd)
        assert rel(X, engine.frame_placements(q)) <= TOLERANCE
        assert rel(J, engine.frame_jacobians(q)) <= TOLERANCE
        assert rel(a, engine.frame_accelerations_drift(q, qd)) <= TOLERANCE
        com, Jcom = center(q)
        com_ref, Jcom_ref = engine.center_of_mass(q)
        assert rel(com, com_ref) <= TOLERANCE and rel(Jcom, Jcom_ref) <= TOLERANCE


@pytest.mark.parametrize("floating", [True, False], ids=["floating", "fixed"])
def test_solo12(floating):
    model = load_any_model(SOLO, floating_base=floating)
    assert model.selected_frames == ("FL_FOOT", "FR_FOOT", "HL_FOOT", "HR_FOOT")    # the leaf links
    check_against_pinocchio(every_frame(model), model.source)


def test_panda_tree():
    model = load_any_model(PANDA, mimic="independent")
    assert model.selected_frames == ("panda_leftfinger", "panda_rightfinger")
    check_against_pinocchio(every_frame(model), model.source)


def test_random_floating_tree(tmp_path):
    robot = random_tree(7, seed=3)
    path = tmp_path / "tree.urdf"
    path.write_text(robot.urdf)
    model = load_any_model(path, floating_base=True, gravity=robot.gravity)
    check_against_pinocchio(every_frame(model), path)


def test_a_serial_chain_s_tip_frame_is_its_tip_jacobian():
    """The Panda to panda_hand: no frame functions unless asked (its files stay as they were);
    asked, its tip's frame gives tip_jacobian's entries and forward_kinematics' tip pose."""
    chain = load_any_model(PANDA, tip="panda_hand")
    assert chain.selected_frames == () and "frames" not in chain.to_dict()
    model = select_frames(chain, ["panda_hand"])
    check_against_pinocchio(model, model.source)
    tape = Tape()
    q = array_symbols("q", model.nq)
    d = SpatialDynamics(tape, model, q, array_symbols("qd", model.nv), array_symbols("qdd", model.nv))
    assert d.frame_jacobians() == d.tip_jacobian()
    assert d.frame_placements() == d.forward_kinematics()["tip_pose"]


def test_generated_c_gives_the_derivation(compiled, tmp_path):
    robot = random_tree(5, seed=5)
    path = tmp_path / "small.urdf"
    path.write_text(robot.urdf)
    model = load_any_model(path, gravity=robot.gravity, name="small")
    assert len(set(model.parents)) < model.n          # branched
    arm = compiled(model)
    assert arm.frame_names == model.selected_frames and len(arm.frame_names) >= 2
    engine = PinocchioArm.from_urdf(path, model)
    Q, QD, _, _ = random_states(model, STATES, seed=1)
    X, J, a = arm.frame_placements(Q), arm.frame_jacobians(Q), arm.frame_accelerations_drift(Q, QD)
    com, Jcom = arm.center_of_mass(Q)
    for s, (q, qd) in enumerate(zip(Q, QD)):
        assert rel(X[s], engine.frame_placements(q)) <= TOLERANCE
        assert rel(J[s], engine.frame_jacobians(q)) <= TOLERANCE
        assert rel(a[s], engine.frame_accelerations_drift(q, qd)) <= TOLERANCE
        com_ref, Jcom_ref = engine.center_of_mass(q)
        assert rel(com[s], com_ref) <= TOLERANCE and rel(Jcom[s], Jcom_ref) <= TOLERANCE


MJCF = """<mujoco model="frames">
  <worldbody>
    <body name="stand" pos="0.1 0 0.2" quat="0.9 0.1 0.3 0.2">
      <geom type="box" size="0.1 0.1 0.1" mass="1"/>
      <body name="arm" pos="0 0.3 0.1" euler="0.3 0.2 -0.4">
        <joint name="j1" type="hinge" axis="0.3 0.4 0.5" pos="0.05 0 0"/>
        <joint name="j2" type="slide" axis="0 0 1"/>
        <geom type="capsule" fromto="0 0 0 0.4 0 0" size="0.03" mass="2"/>
        <site name="elbow" pos="0.4 0 0" euler="0 0.5 0"/>
        <body name="hand" pos="0.4 0.1 0" euler="0.1 0 0.7">
          <joint name="j3" type="hinge" axis="1 0 0" pos="0 0.02 0"/>
          <geom type="sphere" size="0.05" mass="0.5"/>
          <body name="finger" pos="0.1 0 0.05" quat="0.5 0.5 0.5 0.5">
            <geom type="sphere" size="0.02" mass="0.1"/>
            <site name="fingertip" pos="0.03 0 0"/>
          </body>
        </body>
        <body name="wrist" pos="0.2 -0.1 0">
          <joint name="j4" type="hinge" axis="0 1 0"/>
          <geom type="sphere" size="0.04" mass="0.3"/>
        </body>
      </body>
    </body>
  </worldbody>
</mujoco>
"""


def test_mjcf_bodies_and_sites_are_mujoco_s_frames(tmp_path):
    """Every MuJoCo body (welded ones and the world included) and site, at MuJoCo's xpos/xmat
    (site_xpos/site_xmat) after mj_kinematics; the default selection is the childless bodies."""
    mujoco = pytest.importorskip("mujoco")
    path = tmp_path / "frames.xml"
    path.write_text(MJCF)
    model = load_any_model(path)
    assert model.selected_frames == ("finger", "wrist")
    assert [f.name for f in model.frames] == ["world", "stand", "arm", "hand", "finger", "wrist", "elbow", "fingertip"]
    model = every_frame(model)
    kinematics, _ = tape_functions(model)
    m = mujoco.MjModel.from_xml_path(str(path))
    d = mujoco.MjData(m)
    rng = np.random.default_rng(4)
    for _ in range(STATES):
        q = rng.uniform(-1.0, 1.0, m.nq)      # hinges and slides only: q is MuJoCo's qpos
        d.qpos[:] = q
        mujoco.mj_kinematics(m, d)
        X = kinematics(q, np.zeros(model.nv))[0].reshape(-1, 3, 4)
        expected = [(d.xmat[b].reshape(3, 3), d.xpos[b]) for b in range(m.nbody)] + \
                   [(d.site_xmat[s].reshape(3, 3), d.site_xpos[s]) for s in range(m.nsite)]
        for (R, p), got in zip(expected, X):
            assert rel(got, np.hstack([R, p[:, None]])) <= TOLERANCE
