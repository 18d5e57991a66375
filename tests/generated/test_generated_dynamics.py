"""The generated C, called through ctypes, against the independent numpy reference."""
from __future__ import annotations

import math

import numpy as np
import pytest

import numpy_reference as ref
from conftest import random_model, random_states, rel_err
from generator.emission.c_functions import UNROLLED_MATRIX_MAX_LINKS
from generator.runtime.compiled import ForwardDynamicsError
from generator.verification.engines import PinocchioArm
from generator.model.planar import Link, RobotModel, uniform_model, validate

TOL = 1e-12
MODELS = [uniform_model(n) for n in range(1, 9)] + [random_model(n, seed=n) for n in range(1, 9)]


@pytest.mark.parametrize("model", MODELS, ids=lambda m: m.name)
def test_every_function_matches_numpy_reference(compiled, model):
    arm = compiled(model)
    worst = {}
    for q, qd, qdd in random_states(model.n, 60, seed=model.n):
        tau = ref.inverse_dynamics(model, q, qd, qdd)
        pairs = {
            "H": (arm.mass_matrix(q), ref.mass_matrix(model, q)),
            "C": (arm.coriolis_matrix(q, qd), ref.coriolis_matrix(model, q, qd)),
            "c": (arm.coriolis(q, qd), ref.coriolis(model, q, qd)),
            "G": (arm.gravity(q), ref.gravity(model, q)),
            "tau": (arm.inverse_dynamics(q, qd, qdd), tau),
            "qdd": (arm.forward_dynamics(q, qd, tau), qdd),
        }
        for key, (got, want) in pairs.items():
            worst[key] = max(worst.get(key, 0.0), rel_err(got, want))
    # Forward dynamics loses accuracy with the conditioning of H; scale its bound by cond(H).
    cond = max(np.linalg.cond(ref.mass_matrix(model, q)) for q, _, _ in random_states(model.n, 60, model.n))
    assert worst.pop("qdd") <= TOL * max(1.0, cond), cond
    assert max(worst.values()) <= TOL, worst


@pytest.mark.parametrize("model", [uniform_model(7), random_model(5, seed=11)], ids=lambda m: m.name)
def test_mass_matrix_is_symmetric_positive_definite(compiled, model):
    arm = compiled(model)
    for q, _, _ in random_states(model.n, 100, seed=3):
        H = arm.mass_matrix(q)
        assert np.array_equal(H, H.T)
        assert np.linalg.eigvalsh(H).min() > 0


@pytest.mark.parametrize("model", [uniform_model(7), random_model(6, seed=5)], ids=lambda m: m.name)
def test_hdot_minus_2c_is_skew_symmetric(compiled, model):
    """dH/dt from a fourth-order central difference of the generated H along qd."""
    arm = compiled(model)
    eps = 1e-4
    H = lambda k: arm.mass_matrix(q + k * eps * qd)
    for q, qd, _ in random_states(model.n, 30, seed=9):
        Hdot = (H(-2) - 8 * H(-1) + 8 * H(1) - H(2)) / (12 * eps)
        S = Hdot - 2 * arm.coriolis_matrix(q, qd)
        assert np.abs(S + S.T).max() <= 1e-9 * max(1.0, np.abs(Hdot).max())
        # and the exact reference dH/dt agrees with C + C^T
        C = arm.coriolis_matrix(q, qd)
        assert rel_err(C + C.T, ref.mass_matrix_dot(model, q, qd)) <= TOL


def test_coriolis_vector_is_coriolis_matrix_times_qd(compiled):
    model = random_model(7, seed=21)
    arm = compiled(model)
    for q, qd, _ in random_states(7, 50, seed=4):
        assert rel_err(arm.coriolis(q, qd), arm.coriolis_matrix(q, qd) @ qd) <= TOL


def _energy_drift(arm, model, q0, step):
    """Largest |E(t) - E(0)| over 1 s with tau = 0, relative to the largest kinetic energy."""
    _, qs, qds = arm.simulate(1.0, step, lambda t, q, qd: np.zeros(model.n), q0, np.zeros(model.n))
    kinetic = np.array([ref.kinetic_energy(model, q, qd) for q, qd in zip(qs, qds)])
    energy = kinetic + np.array([ref.potential_energy(model, q) for q in qs])
    return np.abs(energy - energy[0]).max() / kinetic.max()


@pytest.mark.parametrize("model", [uniform_model(7), random_model(4, seed=2)], ids=lambda m: m.name)
def test_rk4_conserves_energy_without_torque(compiled, model):
    arm = compiled(model)
    # The paper's start (straight out, at rest), h = 1 ms.
    assert _energy_drift(arm, model, np.zeros(model.n), 1e-3) < 1e-8
    # A random pose whips the arm around (tens of rad/s): there the drift is RK4's own
    # truncation error, so it must fall as h^4 and pass 1e-8 once h is small enough.
    q0 = np.random.default_rng(0).uniform(-2, 2, model.n)
    drifts = [_energy_drift(arm, model, q0, h) for h in (1e-3, 5e-4, 2.5e-4)]
    assert 10 < drifts[0] / drifts[1] < 22 and 10 < drifts[1] / drifts[2] < 22, drifts
    assert drifts[2] < 1e-8, drifts


def test_forward_dynamics_rejects_non_finite_input(compiled):
    arm = compiled(uniform_model(3))
    ok = np.zeros(3)
    for bad in (math.nan, math.inf, -math.inf):
        for which in range(3):
            args = [ok.copy(), ok.copy(), ok.copy()]
            args[which][1] = bad
            _, status = arm.forward_dynamics_status(*args)
            assert status == 1


def test_forward_dynamics_reports_singular_mass_matrix(compiled):
    """Link 1 massless about its joint, link 2 a point mass at its tip: H is singular
    when the arm is straight (q2 = 0), regular elsewhere."""
    links = (Link(1.0, 1.0, 0.0, 0.0), Link(1.0, 1.0, 1.0, 0.0))
    model = validate(RobotModel("pointmass2", links))
    arm = compiled(model)
    _, status = arm.forward_dynamics_status(np.zeros(2), np.zeros(2), np.ones(2))
    assert status == 2
    qdd = arm.forward_dynamics(np.array([0.0, 0.5]), np.zeros(2), np.ones(2))
    assert rel_err(qdd, ref.forward_dynamics(model, np.array([0.0, 0.5]), np.zeros(2), np.ones(2))) < 1e-12
    with pytest.raises(ForwardDynamicsError):
        arm.simulate(0.01, 1e-3, lambda t, q, qd: np.ones(2), np.zeros(2), np.zeros(2))


@pytest.mark.slow
@pytest.mark.parametrize("model", [uniform_model(21), random_model(30, seed=30)], ids=lambda m: m.name)
def test_large_models_match_pinocchio(compiled, model):
    """Beyond UNROLLED_MATRIX_MAX_LINKS, H and C come from loops over per-link vectors.
    Built at -O0 (1.2 s of gcc for the 30 links instead of 9 s at -O2): without -ffast-math
    every level performs the same IEEE operations, so the numbers checked are the same."""
    assert model.n > UNROLLED_MATRIX_MAX_LINKS
    arm, pin_arm = compiled(model, extra_flags=("-O0",)), PinocchioArm(model)
    for q, qd, qdd in random_states(model.n, 20, seed=1):
        assert rel_err(arm.mass_matrix(q), pin_arm.mass_matrix(q)) <= TOL
        assert rel_err(arm.coriolis_matrix(q, qd), ref.coriolis_matrix(model, q, qd)) <= TOL
        assert rel_err(arm.coriolis_matrix(q, qd) @ qd, pin_arm.coriolis(q, qd)) <= TOL
        tau = pin_arm.inverse_dynamics(q, qd, qdd)
        assert rel_err(arm.inverse_dynamics(q, qd, qdd), tau) <= TOL
        cond = np.linalg.cond(pin_arm.mass_matrix(q))
        assert rel_err(arm.forward_dynamics(q, qd, tau), qdd) <= TOL * cond
