"""The generated C API of models with quaternions in q (a floating base's free joint, ball joints):
q of nq, qd/qdd/tau of nv, <name>_integrate against pin.integrate, rk4_step on the manifold
against the same RK4 on Pinocchio's ABA and pin.integrate, rk4_step_linearized against central
differences on the manifold (pin.difference), and STATUS_NOT_UNIT_QUATERNION for a quaternion
beyond 1e-6 of unit length."""
from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

from floating_models import BALL_TREE, SOLO, random_configuration, states
from generator.emission.c_abi import STATUS_NOT_UNIT_QUATERNION, STATUS_OK
from generator.model.loaders import load_any_model
from generator.runtime.compiled import StatusError
from generator.verification.engines.pinocchio_engine import PinocchioArm


RTOL = 1e-12


def close(ours, theirs, rtol=RTOL):
    np.testing.assert_allclose(ours, theirs, rtol=0, atol=rtol * max(1.0, np.abs(theirs).max()))


@pytest.fixture(scope="module")
def ball_tree(tmp_path_factory):
    path = tmp_path_factory.mktemp("mjcf") / "balltree.xml"
    path.write_text(BALL_TREE)
    return load_any_model(path)


@pytest.fixture(scope="module")
def built(compiled, ball_tree):
    return compiled(ball_tree, extra_flags=("-O0",)), PinocchioArm(ball_tree)


def test_sizes_and_the_joint_layout(built, ball_tree):
    arm, _ = built
    assert (arm.nq, arm.n) == (ball_tree.nq, ball_tree.nv) == (13, 11)
    assert "integrate" not in arm.functions       # a template function: a method of its own
    header = next(s for s in arm.sources if s.name.endswith(".h")).read_text()
    for line in ("#define BALLTREE_NDOF 11", "#define BALLTREE_NQ 13", "#define BALLTREE_NJOINTS 4",
                 f"#define BALLTREE_ERR_NOT_UNIT_QUATERNION {STATUS_NOT_UNIT_QUATERNION}",
                 "int balltree_integrate(const balltree_real q[13], const balltree_real v[11], balltree_real dt, "
                 "balltree_real q_next[13]);"):
        assert line in header
    with pytest.raises(ValueError, match="must be a vector of 13"):
        arm.mass_matrix(np.zeros(11))


def test_the_dynamics_are_pinocchios(built, ball_tree):
    arm, ref = built
    for q, v, a in states(ball_tree, 20, seed=5):
        close(arm.mass_matrix(q), ref.mass_matrix(q))
        close(arm.inverse_dynamics(q, v, a), ref.inverse_dynamics(q, v, a))
        close(arm.gravity(q), ref.gravity(q))
        close(arm.forward_dynamics(q, v, a), ref.forward_dynamics(q, v, a), 1e-10)


@pytest.mark.parametrize("dt", [0.0, 1e-5, 1e-2, 0.7, 4.0])
def test_integrate_is_pins(built, ball_tree, dt):
    """The SE(3) exponential of the free joint (small and large turns, both sides of the series'
    switch at |omega dt| = 1e-2), SO(3)'s of the ball joint, addition for the hinge and slide."""
    arm, ref = built
    for q, v, _ in states(ball_tree, 20, seed=6):
        close(arm.integrate(q, v, dt)[0], pin.integrate(ref.model, q, v * dt), 1e-14)


def test_quaternions_beyond_the_tolerance_are_refused(built, ball_tree):
    arm, _ = built
    q, v, tau = next(states(ball_tree, 1, seed=7))
    for a in (3, 7):                              # the free joint's quaternion, the ball joint's
        off = q.copy()
        off[a:a + 4] *= 1 + 2e-6
        assert arm.forward_dynamics_status(off, v, tau)[-1] == STATUS_NOT_UNIT_QUATERNION
        assert arm.inverse_dynamics_derivatives_status(off, v, tau)[-1] == STATUS_NOT_UNIT_QUATERNION
        assert arm.integrate_status(off, v, 0.1)[-1] == STATUS_NOT_UNIT_QUATERNION
        with pytest.raises(StatusError, match="NOT_UNIT_QUATERNION"):
            arm.simulate(1e-3, 1e-3, None, off, v)
        near = q.copy()
        near[a:a + 4] *= 1 + 5e-7                 # within 1e-6: normalised, by every function
        *q_next, status = arm.integrate_status(near, v, 0.1)
        assert status == STATUS_OK
        close(q_next[0], arm.integrate(q, v, 0.1)[0], 1e-14)
        assert abs(np.linalg.norm(q_next[0][a:a + 4]) - 1) < 1e-15
        close(arm.forward_dynamics(near, v, tau), arm.forward_dynamics(q, v, tau), 1e-13)
        close(arm.mass_matrix(near), arm.mass_matrix(q), 1e-15)


def test_rk4_moves_on_the_manifold_as_pinocchios(built, ball_tree):
    """One second of the generated rk4_step against Pinocchio's ABA and pin.integrate in the
    same RK4 (PinocchioArm.simulate), with a torque on every degree of freedom."""
    arm, ref = built
    q0, v0, _ = next(states(ball_tree, 1, seed=8))
    torque = lambda t, q, v: np.sin(3 * t + np.arange(ball_tree.nv))
    _, q_c, v_c = arm.simulate(1.0, 1e-3, torque, q0, v0)
    _, q_p, v_p = ref.simulate(1.0, 1e-3, torque, q0, v0)
    assert np.abs(q_c - q_p).max() < 1e-9 and np.abs(v_c - v_p).max() < 1e-9
    assert np.abs(np.linalg.norm(q_c[:, 3:7], axis=1) - 1).max() < 1e-14


def test_rk4_linearized_is_the_tangent_space_derivative(built, ball_tree):
    """A (2nv x 2nv) and B (2nv x nv) against central differences of the step, q moved by
    pin.integrate and the result measured by pin.difference from the unperturbed step."""
    arm, ref = built
    h, eps, nv = 2e-3, 1e-6, ball_tree.nv
    q, v, tau = next(states(ball_tree, 1, seed=9))
    q_next, v_next, A, B = arm.rk4_step_linearized(0.0, h, q, v, tau)
    assert A.shape == (2 * nv, 2 * nv) and B.shape == (2 * nv, nv) and q_next.shape == (ball_tree.nq,)
    _, qs, vs = arm.simulate(h, h, lambda t, q_, v_: tau, q, v)
    close(q_next, qs[1], 1e-14)
    close(v_next, vs[1], 1e-14)

    def step(q, v, tau):
        q1, v1, *_ = arm.rk4_step_linearized(0.0, h, q, v, tau)
        return np.concatenate([pin.difference(ref.model, q_next, q1), v1])

    numeric = np.zeros((2 * nv, 3 * nv))
    for k in range(nv):
        d = np.zeros(nv)
        d[k] = eps
        numeric[:, k] = (step(pin.integrate(ref.model, q, d), v, tau)
                         - step(pin.integrate(ref.model, q, -d), v, tau)) / (2 * eps)
        numeric[:, nv + k] = (step(q, v + d, tau) - step(q, v - d, tau)) / (2 * eps)
        numeric[:, 2 * nv + k] = (step(q, v, tau + d) - step(q, v, tau - d)) / (2 * eps)
    close(np.hstack([A, B]), numeric, 1e-8)


@pytest.mark.slow
def test_floating_solo12_is_pinocchios(compiled):
    """Solo12 (--floating-base) against Pinocchio's own parse with a JointModelFreeFlyer root:
    H, ID, FD and integrate."""
    model = load_any_model(SOLO, floating_base=True)
    arm, ref = compiled(model, extra_flags=("-O0",)), PinocchioArm.from_urdf(model.source, model)
    assert (arm.nq, arm.n) == (19, 18)
    rng = np.random.default_rng(10)
    for _ in range(10):
        q, v, a = random_configuration(model, rng), rng.uniform(-2, 2, 18), rng.uniform(-2, 2, 18)
        close(arm.mass_matrix(q), ref.mass_matrix(q))
        close(arm.inverse_dynamics(q, v, a), ref.inverse_dynamics(q, v, a))
        close(arm.forward_dynamics(q, v, a), ref.forward_dynamics(q, v, a), 1e-10)
        close(arm.integrate(q, v, 0.3)[0], pin.integrate(ref.model, q, 0.3 * v), 1e-14)


def test_rollouts_are_repeated_rk4_steps(built, ball_tree):
    """The threaded shim's rollouts of a model with quaternions: q of nq, each step the
    generated rk4_step (and rk4_step_linearized) on the manifold, whatever the thread count."""
    arm, _ = built
    q0, v0, _ = next(states(ball_tree, 1, seed=11))
    tau = np.sin(np.arange(5 * ball_tree.nv)).reshape(5, ball_tree.nv)
    q, v = arm.rollout(q0, v0, tau, 1e-3, threads=2)
    assert q.shape == (6, ball_tree.nq) and v.shape == (6, ball_tree.nv)
    q_step, v_step = q0, v0
    for s in range(5):
        _, qs, vs = arm.simulate(1e-3, 1e-3, lambda t, q_, v_: tau[s], q_step, v_step)
        q_step, v_step = qs[1], vs[1]
        np.testing.assert_array_equal(q[s + 1], q_step)
        np.testing.assert_array_equal(v[s + 1], v_step)
    q_lin, v_lin, A, B = arm.rollout(q0, v0, tau, 1e-3, linearize=True)
    assert A.shape == (5, 2 * ball_tree.nv, 2 * ball_tree.nv)
    close(q_lin, q, 1e-13)
    close(v_lin, v, 1e-13)
