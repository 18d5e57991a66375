"""--params runtime: one build, any robot of the same link count, same answers as baked."""
from __future__ import annotations

import ctypes

import numpy as np
import pytest

from conftest import random_model, random_states, rel_err, with_joint_models
from generator.verification.engines import MujocoArm, PinocchioArm
from generator.model.planar import uniform_model

N = 5


@pytest.fixture(scope="module")
def runtime_arm(compiled):
    return compiled(uniform_model(N), params="runtime")


def test_default_parameters_reproduce_the_baked_build(compiled, runtime_arm):
    model = uniform_model(N)
    runtime_arm.set_parameters(model)
    baked = compiled(model)
    for q, qd, qdd in random_states(N, 30, seed=1):
        tau = baked.inverse_dynamics(q, qd, qdd)
        assert rel_err(runtime_arm.mass_matrix(q), baked.mass_matrix(q)) <= 1e-14
        assert rel_err(runtime_arm.coriolis_matrix(q, qd), baked.coriolis_matrix(q, qd)) <= 1e-14
        assert rel_err(runtime_arm.inverse_dynamics(q, qd, qdd), tau) <= 1e-14
        assert rel_err(runtime_arm.forward_dynamics(q, qd, tau), baked.forward_dynamics(q, qd, tau)) <= 1e-12


def test_c_default_params_are_the_model_values(runtime_arm):
    params = type(runtime_arm._params)()
    runtime_arm.lib.planar5_default_params(ctypes.byref(params))
    model = uniform_model(N)
    assert list(params.length) == [l.length for l in model.links]
    assert list(params.mass) == [l.mass for l in model.links]
    assert list(params.inertia) == [l.inertia for l in model.links]
    assert list(params.gravity) == list(model.gravity)


@pytest.mark.parametrize("other", [random_model(N, seed=42, name="calibrated"),
                                   with_joint_models(random_model(N, seed=43), seed=1, smoothing=False),
                                   with_joint_models(random_model(N, seed=44), seed=2, smoothing=True)],
                         ids=["rigid", "friction", "smoothed"])
def test_a_calibrated_robot_needs_no_regeneration(runtime_arm, other):
    """Swap in a different robot at run time and match both engines built for it."""
    runtime_arm.set_parameters(other)
    engines = [PinocchioArm(other), MujocoArm(other)]
    for q, qd, qdd in random_states(N, 40, seed=3):
        for ref in engines:
            tau = ref.inverse_dynamics(q, qd, qdd)
            assert rel_err(runtime_arm.mass_matrix(q), ref.mass_matrix(q)) <= 1e-12
            assert rel_err(runtime_arm.gravity(q), ref.gravity(q)) <= 1e-12
            assert rel_err(runtime_arm.coriolis(q, qd), ref.coriolis(q, qd)) <= 1e-12
            assert rel_err(runtime_arm.inverse_dynamics(q, qd, qdd), tau) <= 1e-12
            cond = np.linalg.cond(ref.mass_matrix(q))
            assert rel_err(runtime_arm.forward_dynamics(q, qd, tau), qdd) <= 1e-12 * cond


def test_runtime_rk4_step_uses_the_parameters(runtime_arm):
    other = random_model(N, seed=7, name="other")
    runtime_arm.set_parameters(other)
    torque = lambda t, q, qd: np.full(N, np.sin(2 * np.pi * t))
    _, q, _ = runtime_arm.simulate(0.2, 1e-3, torque, np.zeros(N), np.zeros(N))
    _, q_ref, _ = PinocchioArm(other).simulate(0.2, 1e-3, torque, np.zeros(N), np.zeros(N))
    assert np.abs(q - q_ref).max() < 1e-10


def test_baked_build_refuses_parameters(compiled):
    with pytest.raises(ValueError):
        compiled(uniform_model(2)).set_parameters(uniform_model(2))
    with pytest.raises(ValueError):
        compiled(uniform_model(2), params="runtime").set_parameters(uniform_model(3))
