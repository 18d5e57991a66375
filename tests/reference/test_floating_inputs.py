"""Floating bases and ball joints at the inputs and in the reference engines: --floating-base
URDFs read as Pinocchio reads them with a JointModelFreeFlyer root, MJCF free and ball joints read
as MuJoCo compiles the file itself (its qpos / qvel conventions mapped: w-first quaternions,
the free joint's linear velocity in the world frame), and the two engines agreeing on a floating
tree; refusals of what is not a floating base."""
from __future__ import annotations

import mujoco
import numpy as np
import pinocchio as pin
import pytest

from floating_models import BALL_TREE, SOLO, states
from generator.cli import main
from generator.model.loaders import load_any_model
from generator.model.planar import ModelError
from generator.model.robots import erd_path
from generator.verification.engines.mujoco_engine import Convention, MujocoArm
from generator.verification.engines.pinocchio_engine import PinocchioArm

RTOL = 1e-12


def close(ours, theirs, rtol=RTOL):
    np.testing.assert_allclose(ours, theirs, rtol=0, atol=rtol * max(1.0, np.abs(theirs).max()))


@pytest.fixture(scope="module")
def solo():
    return load_any_model(SOLO, floating_base=True)


@pytest.fixture(scope="module")
def ball_tree(tmp_path_factory):
    path = tmp_path_factory.mktemp("mjcf") / "balltree.xml"
    path.write_text(BALL_TREE)
    return path


def test_a_floating_urdf_is_pinocchios_free_flyer_model(solo):
    """Pinocchio's own parse of solo12.urdf with a JointModelFreeFlyer root: the same joints,
    tree, sizes and dynamics as the loader's model assembled joint by joint."""
    assert solo.floating and (solo.n, solo.nq, solo.nv) == (13, 19, 18)
    assert solo.joints[0].name == "root_joint" and solo.bodies[0] == "base_link"
    assert solo.idx_q[:3] == (0, 7, 8) and solo.idx_v[:3] == (0, 6, 7)
    theirs = pin.buildModelFromUrdf(str(erd_path(SOLO.removeprefix("erd:"))), pin.JointModelFreeFlyer())
    assert list(theirs.names)[1:] == [j.name for j in solo.joints]
    assert [p - 1 for p in theirs.parents[1:]] == list(solo.parents)
    assert (theirs.nq, theirs.nv) == (solo.nq, solo.nv)
    ours, parsed = PinocchioArm(solo), PinocchioArm.from_urdf(solo.source, solo)
    for q, v, a in states(solo, 5, seed=1):
        close(ours.mass_matrix(q), parsed.mass_matrix(q))
        close(ours.inverse_dynamics(q, v, a), parsed.inverse_dynamics(q, v, a))
        close(ours.forward_dynamics(q, v, a), parsed.forward_dynamics(q, v, a), 1e-10)
        close(ours.integrate(q, v), pin.integrate(parsed.model, q, v))


def test_mjcf_free_and_ball_joints_are_mujocos_own(ball_tree):
    """The loader's model against MuJoCo compiling the file itself, through the conventions:
    qpos (x, y, z, qw, qx, qy, qz), the free joint's qvel linear part in the world frame."""
    chain = load_any_model(ball_tree)
    assert [j.type for j in chain.joints] == ["free", "spherical", "revolute", "prismatic"]
    assert chain.floating and chain.parents == (-1, 0, 1, 0) and (chain.nq, chain.nv) == (13, 11)
    m = mujoco.MjModel.from_xml_path(str(ball_tree))
    d = mujoco.MjData(m)
    convention, engine = Convention(chain), PinocchioArm(chain)
    for q, v, a in states(chain, 5, seed=2):
        d.qpos[:], d.qvel[:] = convention.qpos(q), convention.qvel(q, v)
        d.qacc[:] = convention.qacc(q, v, a)
        mujoco.mj_inverse(m, d)
        full = np.zeros((m.nv, m.nv))
        mujoco.mj_fullM(m, d, full)
        close(engine.mass_matrix(q), convention.matrix(q, full))
        close(engine.inverse_dynamics(q, v, a), convention.force(q, d.qfrc_inverse))
        np.testing.assert_array_equal(convention.q(convention.qpos(q)), q)


def test_the_engines_agree_on_a_floating_tree(solo, ball_tree):
    """MuJoCo (free and ball joints, conventions mapped) and Pinocchio (FreeFlyer, Spherical)."""
    for chain in (solo, load_any_model(ball_tree)):
        pin_arm, mj_arm = PinocchioArm(chain), MujocoArm(chain)
        for q, v, a in states(chain, 4, seed=3):
            for name, args in (("mass_matrix", (q,)), ("gravity", (q,)), ("coriolis", (q, v)),
                               ("inverse_dynamics", (q, v, a)), ("kinetic_energy", (q, v)),
                               ("potential_energy", (q,)), ("joint_origins", (q,)),
                               ("forward_kinematics", (q,)), ("tip_jacobian", (q,))):
                close(getattr(mj_arm, name)(*args), getattr(pin_arm, name)(*args))
            close(mj_arm.forward_dynamics(q, v, a), pin_arm.forward_dynamics(q, v, a), 1e-10)


def test_floating_rk4_of_the_engines_moves_on_the_manifold(ball_tree):
    """Pinocchio's RK4 integrates q with pin.integrate (quaternions stay unit); MuJoCo's own
    (position and orientation apart, mj_integratePos) agrees to the schemes' order, not rounding."""
    chain = load_any_model(ball_tree)
    q0, v0, _ = next(states(chain, 1, seed=4))
    _, q_pin, v_pin = PinocchioArm(chain).simulate(0.05, 1e-3, lambda t, q, v: np.zeros(chain.nv), q0, v0)
    _, q_mj, v_mj = MujocoArm(chain).simulate(0.05, 1e-3, lambda t, q, v: np.zeros(chain.nv), q0, v0)
    for a in (3, 7):
        np.testing.assert_allclose(np.linalg.norm(q_pin[:, a:a + 4], axis=1), 1.0, atol=1e-14)
    assert np.abs(q_pin - q_mj).max() < 1e-6 and np.abs(v_pin - v_mj).max() < 1e-6


@pytest.mark.parametrize("options,fragment", [
    ({"floating_base": True, "tip": "FL_FOOT"}, "a floating base carries the whole tree below the base link"),
])
def test_bad_floating_options_are_refused(options, fragment):
    with pytest.raises(ModelError, match=fragment):
        load_any_model(SOLO, **options)


def test_floating_base_needs_a_urdf(capsys):
    assert main(["generate", "--links", "3", "--floating-base", "--out", "unused"]) == 2
    assert "--floating-base apply to the joints of a URDF file" in capsys.readouterr().err


def test_an_overlay_sets_floating_base(tmp_path, solo):
    overlay = tmp_path / "solo.toml"
    overlay.write_text(f'urdf = "{SOLO}"\nfloating_base = true\n')
    assert load_any_model(overlay).joints == solo.joints
    overlay.write_text(f'urdf = "{SOLO}"\nfloating_base = "yes"\n')
    with pytest.raises(ModelError, match="floating_base must be true or false"):
        load_any_model(overlay)
