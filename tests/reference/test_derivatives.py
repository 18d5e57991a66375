"""The derivatives of the dynamics and the linearised RK4 step, against independent references.

* Pinocchio's analytic computeRNEADerivatives and computeABADerivatives (its own algorithms,
  friction's derivative added on both sides alike) on 500 random states per model: planar arms
  (uniform, random with geared rotors and smoothed or exact Coulomb friction), Panda and UR5 as
  Pinocchio parses their URDFs, a random chain with prismatic joints; 1e-10 relative.
* Central finite differences of the generated inverse_dynamics, forward_dynamics and rk4_step
  themselves, to the finite-difference error.
* The 1- and 2-link planar arms against formulas derived by hand.
* Status codes, runtime parameters, the float build, and the operation counts' growth.
"""
from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from conftest import central, random_model, rk4_step, with_joint_models
from generator.emission.api import STATUS_NOT_FINITE, STATUS_NOT_POSITIVE_DEFINITE, STATUS_OK
from generator.runtime.compiled import StatusError
from generator.verification.engines import PinocchioArm
from generator.model.loaders import load_any_model
from generator.model.planar import uniform_model
from generator.model.random_chain import random_chain
from generator.model.robots import erd_path

STATES = 500
RTOL = 1e-10
WORST: dict[str, float] = {}

ROBOTS = {
    "panda": ("panda_description/urdf/panda.urdf", "panda_hand"),
    "ur5": ("ur_description/urdf/ur5_robot.urdf", "tool0"),
}


@pytest.fixture(scope="module", autouse=True)
def _report_worst():
    yield
    for key, value in sorted(WORST.items()):
        print(f"\n  worst {key}: {value:.1e}", end="")


def note(key: str, value: float) -> None:
    WORST[key] = max(WORST.get(key, 0.0), value)


def rel(a, b) -> float:
    """max |a - b| over the largest entry of b (a derivative matrix against its own size)."""
    a, b = np.asarray(a, float), np.asarray(b, float)
    return float(np.max(np.abs(a - b)) / max(np.max(np.abs(b)), 1e-300))


def states(n: int, count: int, seed: int):
    rng = np.random.default_rng(seed)
    for _ in range(count):
        yield (rng.uniform(-math.pi, math.pi, n), rng.uniform(-3, 3, n), rng.uniform(-10, 10, n),
               rng.uniform(-20, 20, n))


def planar_models():
    return {
        "uniform1": uniform_model(1), "uniform2": uniform_model(2), "uniform7": uniform_model(7),
        "random5_smooth": with_joint_models(random_model(5, 11), 12, smoothing=True),
        "random4_coulomb": with_joint_models(random_model(4, 13), 14, smoothing=False),
        # beyond 10 links the planar derivatives are loops over per-link vectors (an odd n: the
        # articulated solves' last column on its own)
        "random11": random_model(11, 41),
        "random15_smooth": with_joint_models(random_model(15, 31), 32, smoothing=True),
    }


def robot(name: str):
    path, tip = ROBOTS[name]
    return load_any_model(erd_path(path), name=name, tip=tip)


def chain_model(tmp_path, n: int, seed: int):
    rc = random_chain(n, seed)
    (tmp_path / "chain.urdf").write_text(rc.urdf)
    (tmp_path / "chain.toml").write_text(rc.overlay_toml("chain.urdf", name=f"chain{n}_{seed}"))
    return load_any_model(tmp_path / "chain.toml")


def assert_matches_pinocchio(arm, engine, label: str, seed: int = 0):
    n = arm.n
    for q, qd, qdd, tau in states(n, STATES, seed):
        ours = arm.inverse_dynamics_derivatives(q, qd, qdd)
        theirs = engine.inverse_dynamics_derivatives(q, qd, qdd)
        for name, a, b in zip(("dtau_dq", "dtau_dqd"), ours, theirs):
            err = rel(a, b)
            note(f"{label} {name}", err)
            assert err <= RTOL, f"{label} {name}: {err:.2e} at q={q!r}"
        ours = arm.forward_dynamics_derivatives(q, qd, tau)
        theirs = engine.forward_dynamics_derivatives(q, qd, tau)
        for name, a, b in zip(("qdd", "dqdd_dq", "dqdd_dqd", "dqdd_dtau"), ours, theirs):
            err = rel(a, b)
            note(f"{label} {name}", err)
            assert err <= RTOL, f"{label} {name}: {err:.2e} at q={q!r}"


# the 15-link arm (its loops) is left to `make test`, with the spatial robots below
@pytest.mark.parametrize("name", [pytest.param(name, marks=pytest.mark.slow) if name == "random15_smooth" else name
                                  for name in planar_models()])
def test_planar_against_pinocchio(compiled, name):
    model = planar_models()[name]
    assert_matches_pinocchio(compiled(model), PinocchioArm(model), name)


@pytest.mark.slow
@pytest.mark.parametrize("name", list(ROBOTS))
def test_robots_against_pinocchio(compiled, name):
    model = robot(name)
    assert_matches_pinocchio(compiled(model), PinocchioArm.from_urdf(model.source, model), name)


@pytest.mark.slow
def test_random_chain_against_pinocchio(compiled, tmp_path):
    model = chain_model(tmp_path, 6, 0)      # r p r p p r, rotors, some smoothed friction
    assert any(j.type == "prismatic" for j in model.joints)
    assert_matches_pinocchio(compiled(model), PinocchioArm(model), model.name)


# -- finite differences of the generated functions themselves --------------------------------

FD_STEP = 1e-5
FD_RTOL = 1e-7      # h^2 f''' / 6 and eps |f| / h, with room for the third derivatives


@pytest.mark.parametrize("name", ["uniform7", "random5_smooth"])
def test_against_finite_differences(compiled, name):
    arm = compiled(planar_models()[name])
    n = arm.n
    for q, qd, qdd, tau in states(n, 20, 5):
        dq, dqd = arm.inverse_dynamics_derivatives(q, qd, qdd)
        assert rel(dq, central(lambda x: arm.inverse_dynamics(x, qd, qdd), q, FD_STEP)) <= FD_RTOL
        assert rel(dqd, central(lambda x: arm.inverse_dynamics(q, x, qdd), qd, FD_STEP)) <= FD_RTOL
        qdd_, fq, fqd, ftau = arm.forward_dynamics_derivatives(q, qd, tau)
        assert rel(qdd_, arm.forward_dynamics(q, qd, tau)) <= 1e-13
        for got, fd in ((fq, central(lambda x: arm.forward_dynamics(x, qd, tau), q, FD_STEP)),
                        (fqd, central(lambda x: arm.forward_dynamics(q, x, tau), qd, FD_STEP)),
                        (ftau, central(lambda x: arm.forward_dynamics(q, qd, x), tau, FD_STEP))):
            err = rel(got, fd)
            note(f"{name} FD vs central differences", err)
            assert err <= FD_RTOL


@pytest.mark.parametrize("name", ["uniform2", "random5_smooth"])
def test_rk4_linearisation_against_rk4_step(compiled, name):
    arm = compiled(planar_models()[name])
    n, h = arm.n, 0.01
    for q, qd, _, tau in states(n, 10, 7):
        q_next, qd_next, A, B = arm.rk4_step_linearized(0.0, h, q, qd, tau)
        x = np.concatenate([q, qd])
        assert rel(np.concatenate([q_next, qd_next]), rk4_step(arm, h, q, qd, tau)) <= 1e-14
        A_fd = central(lambda z: rk4_step(arm, h, z[:n], z[n:], tau), x, FD_STEP)
        B_fd = central(lambda u: rk4_step(arm, h, q, qd, u), tau, FD_STEP)
        for what, got, fd in (("A", A, A_fd), ("B", B, B_fd)):
            err = rel(got, fd)
            note(f"{name} rk4 {what} vs central differences", err)
            assert err <= FD_RTOL, f"{what}: {err:.2e}"


@pytest.mark.slow
def test_rk4_linearisation_of_a_chain(compiled):
    arm = compiled(robot("ur5"))
    n, h = arm.n, 0.005
    for q, qd, _, tau in states(n, 3, 8):
        _, _, A, B = arm.rk4_step_linearized(0.0, h, q, qd, tau)
        x = np.concatenate([q, qd])
        assert rel(A, central(lambda z: rk4_step(arm, h, z[:n], z[n:], tau), x, FD_STEP)) <= FD_RTOL
        assert rel(B, central(lambda u: rk4_step(arm, h, q, qd, u), tau, FD_STEP)) <= FD_RTOL


# -- hand-derived formulas --------------------------------------------------------------------

def test_one_link_by_hand(compiled):
    """tau = J qdd + m c (gx sin q - gy cos q) + b qd + fc tanh(qd / eps), J about the joint."""
    model = with_joint_models(uniform_model(1), 3, smoothing=True)
    link, (gx, gy, _) = model.links[0], model.gravity
    J = link.inertia + link.mass * link.com ** 2 + link.armature
    mc, b, fc, eps = link.mass * link.com, link.viscous_friction, link.coulomb_friction, link.coulomb_smoothing
    arm = compiled(model)
    for q, qd, qdd, tau in states(1, 20, 9):
        dG = mc * (gx * math.cos(q[0]) + gy * math.sin(q[0]))
        dF = b + fc / eps / math.cosh(qd[0] / eps) ** 2
        dq, dqd = arm.inverse_dynamics_derivatives(q, qd, qdd)
        assert dq[0, 0] == pytest.approx(dG, rel=1e-13, abs=1e-13)
        assert dqd[0, 0] == pytest.approx(dF, rel=1e-13)
        _, fq, fqd, ftau = arm.forward_dynamics_derivatives(q, qd, tau)
        assert (fq[0, 0], fqd[0, 0], ftau[0, 0]) == pytest.approx((-dG / J, -dF / J, 1 / J), rel=1e-13, abs=1e-13)


def test_two_links_by_hand(compiled):
    """The textbook two-link arm, gravity g along -y, differentiated by hand."""
    model = uniform_model(2)
    (l1, l2), g = model.links, -model.gravity[1]
    a1, c1, c2, m1, m2 = l1.length, l1.com, l2.com, l1.mass, l2.mass
    J1, J2 = l1.inertia + m1 * c1 ** 2, l2.inertia + m2 * c2 ** 2
    arm = compiled(model)
    for q, qd, qdd, tau in states(2, 20, 10):
        s2, c2q, s1, s12 = math.sin(q[1]), math.cos(q[1]), math.sin(q[0]), math.sin(q[0] + q[1])
        h, k = m2 * a1 * c2 * s2, m2 * a1 * c2 * c2q           # h = -dH12/dq2, k = dh/dq2
        g1, g2 = (m1 * c1 + m2 * a1) * g, m2 * c2 * g
        dtau_dq = np.array([
            [-g1 * s1 - g2 * s12, -2 * h * qdd[0] - h * qdd[1] - k * (2 * qd[0] * qd[1] + qd[1] ** 2) - g2 * s12],
            [-g2 * s12, -h * qdd[0] + k * qd[0] ** 2 - g2 * s12]])
        dtau_dqd = np.array([[-2 * h * qd[1], -2 * h * (qd[0] + qd[1])], [2 * h * qd[0], 0.0]])
        dq, dqd = arm.inverse_dynamics_derivatives(q, qd, qdd)
        assert rel(dq, dtau_dq) <= 1e-13 and rel(dqd, dtau_dqd) <= 1e-13
        H = np.array([[J1 + J2 + m2 * a1 ** 2 + 2 * k, J2 + k], [J2 + k, J2]])
        bias = np.array([-h * (2 * qd[0] * qd[1] + qd[1] ** 2) + g1 * math.cos(q[0]) + g2 * math.cos(q[0] + q[1]),
                         h * qd[0] ** 2 + g2 * math.cos(q[0] + q[1])])
        qdd_hand = np.linalg.solve(H, tau - bias)
        # dtau/dq at that qdd, from the formula above
        dq_at = np.array([
            [-g1 * s1 - g2 * s12, -2 * h * qdd_hand[0] - h * qdd_hand[1] - k * (2 * qd[0] * qd[1] + qd[1] ** 2) - g2 * s12],
            [-g2 * s12, -h * qdd_hand[0] + k * qd[0] ** 2 - g2 * s12]])
        Hinv = np.linalg.inv(H)
        got = arm.forward_dynamics_derivatives(q, qd, tau)
        for a, b in zip(got, (qdd_hand, -Hinv @ dq_at, -Hinv @ dtau_dqd, Hinv)):
            assert rel(a, b) <= 1e-12


# -- contract ---------------------------------------------------------------------------------

def test_status_codes(compiled):
    arm = compiled(uniform_model(3))
    z, one = np.zeros(3), np.ones(3)
    nan = np.array([0.0, math.nan, 0.0])
    huge = np.array([0.0, 1e160, 0.0])        # finite, but its square overflows
    for f, args in ((arm.inverse_dynamics_derivatives_status, (z, one, one)),
                    (arm.forward_dynamics_derivatives_status, (z, one, one))):
        assert f(*args)[-1] == STATUS_OK
        for k in range(3):
            inputs = list(args)
            inputs[k] = nan
            assert f(*inputs)[-1] == STATUS_NOT_FINITE
        assert f(args[0], huge, args[2])[-1] == STATUS_NOT_FINITE
    q_next, qd_next, A, B, status = arm.rk4_step_linearized_status(0.0, 0.01, z, one, nan)
    assert status == STATUS_NOT_FINITE and not q_next.any() and not qd_next.any()
    with pytest.raises(StatusError):
        arm.rk4_step_linearized(0.0, 0.01, z, huge, one)


def test_singular_mass_matrix(compiled):
    """Runtime parameters that make H singular: NOT_POSITIVE_DEFINITE, like forward_dynamics."""
    model = uniform_model(2)
    arm = compiled(model, params="runtime")
    point = dataclasses.replace(model.links[1], com=0.0, inertia=0.0)
    arm.set_parameters(dataclasses.replace(model, links=(model.links[0], point)))
    q, qd, tau = np.zeros(2), np.ones(2), np.ones(2)
    assert arm.forward_dynamics_status(q, qd, tau)[-1] == STATUS_NOT_POSITIVE_DEFINITE
    assert arm.forward_dynamics_derivatives_status(q, qd, tau)[-1] == STATUS_NOT_POSITIVE_DEFINITE
    assert arm.rk4_step_linearized_status(0.0, 0.01, q, qd, tau)[-1] == STATUS_NOT_POSITIVE_DEFINITE
    arm.set_parameters(model)


def test_runtime_parameters(compiled):
    """One runtime-parameter build with another robot swapped in matches Pinocchio for it."""
    first = with_joint_models(random_model(4, 21), 22, smoothing=True)
    other = dataclasses.replace(with_joint_models(random_model(4, 23), 24, smoothing=True), name=first.name)
    arm = compiled(first, params="runtime")
    try:
        arm.set_parameters(other)
        engine = PinocchioArm(other)
        for q, qd, qdd, tau in states(4, 50, 25):
            for a, b in zip(arm.inverse_dynamics_derivatives(q, qd, qdd) + arm.forward_dynamics_derivatives(q, qd, tau),
                            engine.inverse_dynamics_derivatives(q, qd, qdd) + engine.forward_dynamics_derivatives(q, qd, tau)):
                assert rel(a, b) <= RTOL
    finally:
        arm.set_parameters(first)


def test_float_build(compiled):
    model = uniform_model(7)
    single, double = compiled(model, precision="float"), compiled(model)
    worst = 0.0
    for q, qd, qdd, tau in states(7, 50, 26):
        q, qd, qdd, tau = (x.astype(np.float32).astype(float) for x in (q, qd, qdd, tau))
        for a, b in zip(single.inverse_dynamics_derivatives(q, qd, qdd), double.inverse_dynamics_derivatives(q, qd, qdd)):
            worst = max(worst, rel(a, b))
        # through H^-1: float's rounding grows with cond(H), as compare's forward dynamics tolerance
        tol = max(1e-5, 10 * np.finfo(np.float32).eps * np.linalg.cond(double.mass_matrix(q)))
        for a, b in zip(single.forward_dynamics_derivatives(q, qd, tau), double.forward_dynamics_derivatives(q, qd, tau)):
            assert rel(a, b) <= tol
    note("float vs double, inverse dynamics derivatives", worst)
    assert worst <= 1e-5
