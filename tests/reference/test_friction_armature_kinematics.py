"""Joint friction, rotor inertia (armature), energies, forward kinematics and the tip
Jacobian of the generated C, against Pinocchio, MuJoCo and closed forms."""
from __future__ import annotations

import math

import numpy as np
import pinocchio as pin
import pytest

from conftest import MODELS as MODEL_FILES, random_model, random_states, rel_err, with_joint_models
from generator.verification.engines import MujocoArm, PinocchioArm
from generator.model.loaders import load_any_model
from generator.model.planar import Link, RobotModel, validate


MODELS = [with_joint_models(random_model(n, seed=n), seed=n, smoothing=s)
          for n in (1, 2, 4, 7) for s in (False, True)]


@pytest.mark.parametrize("model", MODELS, ids=lambda m: m.name)
@pytest.mark.parametrize("engine", [PinocchioArm, MujocoArm], ids=["pinocchio", "mujoco"])
def test_armature_and_friction_match_engines(compiled, model, engine):
    arm, ref = compiled(model), engine(model)
    for q, qd, qdd in random_states(model.n, 50, seed=7):
        assert rel_err(arm.mass_matrix(q), ref.mass_matrix(q)) <= 1e-12
        tau = ref.inverse_dynamics(q, qd, qdd)
        assert rel_err(arm.inverse_dynamics(q, qd, qdd), tau) <= 1e-12
        cond = np.linalg.cond(ref.mass_matrix(q))
        assert rel_err(arm.forward_dynamics(q, qd, tau), qdd) <= 1e-12 * cond
        assert rel_err(arm.coriolis(q, qd), ref.coriolis(q, qd)) <= 1e-12


def test_one_link_closed_form(compiled):
    """A geared pendulum: tau = (I + m c^2 + N^2 I_m) qdd + b qd + fc sign(qd) + m c g cos q."""
    m, c, inertia, rotor, gear, b, fc = 1.5, 0.4, 0.02, 2e-4, 40.0, 0.3, 0.8
    model = validate(RobotModel("geared1", (Link(1.0, m, c, inertia, rotor, gear, b, fc),)))
    arm = compiled(model)
    J = inertia + m * c * c + gear**2 * rotor
    for q, qd, qdd in [(0.3, 1.2, -2.0), (-1.0, -0.5, 4.0), (2.0, 0.0, 1.0)]:
        tau = J * qdd + b * qd + fc * np.sign(qd) + m * c * 9.81 * math.cos(q)
        assert abs(arm.inverse_dynamics([q], [qd], [qdd])[0] - tau) <= 1e-13 * max(1, abs(tau))
        assert abs(arm.forward_dynamics([q], [qd], [tau])[0] - qdd) <= 1e-13 * max(1, abs(qdd))
        assert arm.mass_matrix([q])[0, 0] == pytest.approx(J, rel=1e-15)
        assert arm.friction([qd])[0] == pytest.approx(b * qd + fc * np.sign(qd), rel=1e-15)
        assert arm.kinetic_energy([q], [qd]) == pytest.approx(0.5 * J * qd * qd, rel=1e-14)
        assert arm.potential_energy([q]) == pytest.approx(m * 9.81 * c * math.sin(q), rel=1e-14)


def test_smoothed_coulomb_friction_is_tanh(compiled):
    link = Link(1.0, 1.0, 0.5, 0.1, coulomb_friction=2.0, coulomb_smoothing=0.05)
    arm = compiled(validate(RobotModel("smooth1", (link,))))
    for qd in (-1.0, -0.01, 0.0, 0.003, 0.2):
        assert arm.friction([qd])[0] == pytest.approx(2.0 * math.tanh(qd / 0.05), abs=1e-15)


def _pinocchio_with_tip(model):
    engine = PinocchioArm(model)        # its frame "tip" at the end of the last link
    return engine.model, engine.model.createData(), engine.tip_frame


@pytest.mark.parametrize("model", [random_model(1, 3), random_model(3, 4), random_model(8, 5)],
                         ids=lambda m: m.name)
def test_kinematics_and_energies_match_pinocchio(compiled, model):
    arm = compiled(model)
    pm, pd, tip = _pinocchio_with_tip(model)
    for q, qd, _ in random_states(model.n, 40, seed=2):
        J = np.reshape(pin.computeFrameJacobian(pm, pd, q, tip, pin.LOCAL_WORLD_ALIGNED), (6, -1))[[0, 1, 5]]
        assert rel_err(arm.tip_jacobian(q), J) <= 1e-13
        joints, tip_pose = arm.forward_kinematics(q)
        pin.framesForwardKinematics(pm, pd, q)
        want = np.array([pd.oMi[i].translation[:2] for i in range(1, model.n + 1)])
        assert rel_err(joints, want) <= 1e-13
        assert rel_err(tip_pose[:2], pd.oMf[tip].translation[:2]) <= 1e-13
        assert tip_pose[2] == pytest.approx(q.sum(), abs=1e-13)
        H = pin.crba(pm, pd, q)
        H = np.triu(H) + np.triu(H, 1).T
        assert arm.kinetic_energy(q, qd) == pytest.approx(0.5 * qd @ H @ qd, rel=1e-12)
        assert arm.potential_energy(q) == pytest.approx(pin.computePotentialEnergy(pm, pd, q),
                                                        rel=1e-12, abs=1e-12)


def test_example_model_files_match_pinocchio(compiled):
    files = sorted(MODEL_FILES.glob("*.toml"))
    assert files
    for path in files:
        model = load_any_model(path)      # planar, DH and URDF-overlay examples alike
        arm, ref = compiled(model), PinocchioArm(model)
        for q, qd, qdd in random_states(model.n, 20, seed=1):
            assert rel_err(arm.inverse_dynamics(q, qd, qdd), ref.inverse_dynamics(q, qd, qdd)) <= 1e-12
