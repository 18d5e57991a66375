"""Floating models for the tests of floating bases and ball joints (tests/reference/test_floating_inputs.py,
tests/generated/test_floating_api.py): an MJCF tree with a free and a ball joint, Solo12's URDF,
and random states with unit quaternions."""
from __future__ import annotations

import numpy as np

from generator.model.joint_types import joint_type

SOLO = "erd:solo_description/robots/solo12.urdf"

# a free torso, a ball shoulder anchored off its body origin and a hinge below it, a second
# branch on the torso; the torso's pose at qpos0 (pos, quat) must not enter the model
BALL_TREE = """<mujoco model="balltree">
  <compiler angle="radian"/>
  <option gravity="0.3 -0.2 -9.81"/>
  <worldbody>
    <body name="torso" pos="0.1 0.2 1" quat="0.9 0.1 0.3 0.2">
      <freejoint name="root"/>
      <inertial pos="0.01 0.02 -0.03" quat="0.8 0.2 0.1 0.4" mass="2" diaginertia="0.1 0.2 0.25"/>
      <body name="arm" pos="0.2 0 0" euler="0.3 0.1 0">
        <joint name="shoulder" type="ball" pos="0 0 0.05"/>
        <inertial pos="0 0.01 -0.1" mass="0.5" diaginertia="0.01 0.012 0.005"/>
        <body name="fore" pos="0 0 -0.3">
          <joint name="elbow" type="hinge" axis="0 0.6 0.8"/>
          <inertial pos="0 0 -0.1" mass="0.3" diaginertia="0.004 0.004 0.001"/>
        </body>
      </body>
      <body name="leg" pos="-0.2 0 -0.1">
        <joint name="hip" type="slide" axis="0 0 1"/>
        <inertial pos="0 0 -0.1" mass="0.4" diaginertia="0.003 0.003 0.001"/>
      </body>
    </body>
  </worldbody>
</mujoco>"""


def random_configuration(model, rng) -> np.ndarray:
    """q with each quaternion a random unit one (the 1-DOF joints and positions in [-1, 1])."""
    q = rng.uniform(-1.0, 1.0, model.nq)
    for a, joint in zip(model.idx_q, model.joints):
        kind = joint_type(joint)
        if kind.nq != kind.nv:
            quaternion = q[a + kind.nq - 4:a + kind.nq]
            quaternion /= np.linalg.norm(quaternion)
    return q


def states(model, count: int, seed: int):
    rng = np.random.default_rng(seed)
    for _ in range(count):
        yield random_configuration(model, rng), *(rng.uniform(-2.0, 2.0, model.nv) for _ in range(2))
