"""Pinocchio and MuJoCo, each built straight from a RobotModel, agree with each other and
with closed-form one- and two-link dynamics.

Agreement is norm-wise: ||a - b|| <= 1e-10 * max(1, ||b||).
"""
from __future__ import annotations

import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest


from conftest import rel_err  # noqa: E402
from generator.verification.engines import ENGINES, MujocoArm, PinocchioArm  # noqa: E402
from generator.model.planar import Link, RobotModel, uniform_model, validate  # noqa: E402
from generator.verification.paper_case import PAPER  # noqa: E402

RTOL = 1e-10
SIZES = (1, 2, 3, 5, 7, 10)
STATES = 50
RANDOM_MODELS_PER_SIZE = 3


def close(a, b, rtol=RTOL) -> bool:
    return rel_err(a, b) <= rtol


def random_model(n: int, rng: np.random.Generator, name: str = "rand") -> RobotModel:
    links = []
    for _ in range(n):
        length = rng.uniform(0.2, 2.0)
        links.append(Link(length=float(length), mass=float(rng.uniform(0.1, 5.0)),
                          com=float(rng.uniform(0.0, length)),
                          inertia=float(rng.uniform(0.0, 0.5))))
    angle = rng.uniform(-math.pi, math.pi)
    g = rng.uniform(0.0, 20.0)
    gravity = (float(g * math.cos(angle)), float(g * math.sin(angle)), 0.0)
    return validate(RobotModel(name=f"{name}{n}", links=tuple(links), gravity=gravity))


def random_state(n: int, rng: np.random.Generator):
    q = rng.uniform(-math.pi, math.pi, n)
    qd = rng.uniform(-3.0, 3.0, n)
    qdd = rng.uniform(-5.0, 5.0, n)
    tau = rng.uniform(-50.0, 50.0, n)
    return q, qd, qdd, tau


def _models():
    rng = np.random.default_rng(20240611)
    cases = []
    for n in SIZES:
        cases.append(pytest.param(uniform_model(n), id=f"uniform{n}"))
        for k in range(RANDOM_MODELS_PER_SIZE):
            cases.append(pytest.param(random_model(n, rng), id=f"random{n}-{k}"))
    # point masses at the link tips (inertia 0: MuJoCo's izz is floored at 1e-12)
    cases.append(pytest.param(
        RobotModel(name="point5", links=tuple(Link(0.8, 1.5, 0.8, 0.0) for _ in range(5)),
                   gravity=(2.0, -9.81, 0.0)), id="pointmass5"))
    return cases


_ARMS: dict = {}


def arms(model: RobotModel):
    key = model.digest()
    if key not in _ARMS:
        _ARMS[key] = (PinocchioArm(model), MujocoArm(model))
    return _ARMS[key]


# Largest disagreement seen per quantity, printed at the end with -s (informative only).
WORST: dict[str, float] = {}


def _record(what: str, a, b) -> None:
    WORST[what] = max(WORST.get(what, 0.0), rel_err(a, b))


@pytest.fixture(scope="module", autouse=True)
def _report_worst():
    yield
    if WORST:
        print("\nmax relative disagreement Pinocchio vs MuJoCo:",
              ", ".join(f"{k} {v:.1e}" for k, v in sorted(WORST.items())))


# -- engine vs engine ------------------------------------------------------------------------

@pytest.mark.parametrize("model", _models())
def test_pinocchio_and_mujoco_agree(model):
    pin_arm, mj_arm = arms(model)
    n = model.n
    rng = np.random.default_rng(n * 1000 + int(model.digest()[:6], 16) % 1000)
    for _ in range(STATES):
        q, qd, qdd, tau = random_state(n, rng)
        pairs = {
            "H": (pin_arm.mass_matrix(q), mj_arm.mass_matrix(q)),
            "coriolis": (pin_arm.coriolis(q, qd), mj_arm.coriolis(q, qd)),
            "gravity": (pin_arm.gravity(q), mj_arm.gravity(q)),
            "ID": (pin_arm.inverse_dynamics(q, qd, qdd), mj_arm.inverse_dynamics(q, qd, qdd)),
            "FD": (pin_arm.forward_dynamics(q, qd, tau), mj_arm.forward_dynamics(q, qd, tau)),
        }
        for what, (a, b) in pairs.items():
            _record(what, a, b)
            assert a.dtype == np.float64 and b.dtype == np.float64
            assert a.shape == b.shape == ((n, n) if what == "H" else (n,)), what
            assert close(a, b), (f"{what} differs for {model.name}: rel err {rel_err(a, b):.2e}\n"
                                 f"q={q!r}\nqd={qd!r}")


@pytest.mark.parametrize("engine", sorted(ENGINES))
@pytest.mark.parametrize("n", (1, 4, 10))
def test_engine_self_consistency(engine, n):
    """H symmetric positive definite; ID = H qdd + C qd + G; FD inverts ID; C(q, 0) = 0."""
    rng = np.random.default_rng(7 + n)
    arm = ENGINES[engine](random_model(n, rng))
    for _ in range(10):
        q, qd, qdd, tau = random_state(n, rng)
        H = arm.mass_matrix(q)
        assert np.array_equal(H, H.T)
        assert np.all(np.linalg.eigvalsh(H) > 0)
        c, g = arm.coriolis(q, qd), arm.gravity(q)
        assert close(arm.inverse_dynamics(q, qd, qdd), H @ qdd + c + g)
        assert close(arm.coriolis(q, np.zeros(n)), np.zeros(n), rtol=1e-14)
        assert close(arm.inverse_dynamics(q, qd, arm.forward_dynamics(q, qd, tau)), tau)
        # quadratic in qd
        assert close(arm.coriolis(q, 2 * qd), 4 * c)


def test_out_of_plane_gravity_has_no_effect():
    """A gz component acts along the joint axes and produces no joint torque."""
    base = random_model(4, np.random.default_rng(3))
    tilted = RobotModel(name=base.name, links=base.links,
                        gravity=(base.gravity[0], base.gravity[1], 7.5))
    rng = np.random.default_rng(4)
    for cls in (PinocchioArm, MujocoArm):
        a, b = cls(base), cls(tilted)
        for _ in range(5):
            q = rng.uniform(-3, 3, 4)
            assert close(a.gravity(q), b.gravity(q), rtol=1e-14)


# -- engines vs closed forms -----------------------------------------------------------------

def _pendulum(link: Link, gravity, q, qd, qdd):
    gx, gy = gravity[0], gravity[1]
    m, c, inertia = link.mass, link.com, link.inertia
    H = inertia + m * c**2
    G = -m * c * (-gx * math.sin(q) + gy * math.cos(q))
    return H, G, H * qdd + G


@pytest.mark.parametrize("engine", sorted(ENGINES))
def test_one_link_pendulum_closed_form(engine):
    rng = np.random.default_rng(11)
    models = [uniform_model(1)]
    for k in range(8):
        models.append(random_model(1, rng, name=f"pend{k}_"))
    # a point mass (inertia 0: MuJoCo floors izz at 1e-12) and a com beyond the tip
    models.append(RobotModel(name="point1", links=(Link(1.3, 0.7, 1.3, 0.0),),
                             gravity=(1.0, -9.81, 0.0)))
    models.append(RobotModel(name="over1", links=(Link(0.5, 2.0, 0.9, 0.01),),
                             gravity=(-3.0, 4.0, 0.0)))
    for model in models:
        arm = ENGINES[engine](model)
        link = model.links[0]
        for _ in range(20):
            q, qd, qdd = rng.uniform(-math.pi, math.pi), rng.uniform(-5, 5), rng.uniform(-5, 5)
            H, G, tau = _pendulum(link, model.gravity, q, qd, qdd)
            assert close(arm.mass_matrix([q]), [[H]])
            assert close(arm.gravity([q]), [G])
            assert close(arm.coriolis([q], [qd]), [0.0])
            assert close(arm.inverse_dynamics([q], [qd], [qdd]), [tau])
            assert close(arm.forward_dynamics([q], [qd], [tau]), [qdd])


def _two_link(model: RobotModel, q, qd):
    (l1, m1, c1, i1), (_, m2, c2, i2) = [(l.length, l.mass, l.com, l.inertia)
                                         for l in model.links]
    gx, gy = model.gravity[0], model.gravity[1]
    cos2, sin2 = math.cos(q[1]), math.sin(q[1])
    H11 = i1 + i2 + m1 * c1**2 + m2 * (l1**2 + c2**2 + 2 * l1 * c2 * cos2)
    H12 = i2 + m2 * (c2**2 + l1 * c2 * cos2)
    H22 = i2 + m2 * c2**2
    H = np.array([[H11, H12], [H12, H22]])
    h = -m2 * l1 * c2 * sin2
    C = np.array([h * qd[1] ** 2 + 2 * h * qd[0] * qd[1], -h * qd[0] ** 2])

    # V = -sum m g.p, G = dV/dq
    def along(angle):          # g . d/dangle (cos, sin)
        return -gx * math.sin(angle) + gy * math.cos(angle)
    G2 = -m2 * c2 * along(q[0] + q[1])
    G1 = -(m1 * c1 + m2 * l1) * along(q[0]) + G2
    return H, C, np.array([G1, G2])


@pytest.mark.parametrize("engine", sorted(ENGINES))
def test_two_link_closed_form(engine):
    rng = np.random.default_rng(22)
    models = [uniform_model(2)] + [random_model(2, rng, name=f"two{k}_") for k in range(8)]
    for model in models:
        arm = ENGINES[engine](model)
        for _ in range(20):
            q, qd, qdd, _tau = random_state(2, rng)
            H, C, G = _two_link(model, q, qd)
            assert close(arm.mass_matrix(q), H)
            assert close(arm.coriolis(q, qd), C)
            assert close(arm.gravity(q), G)
            tau = H @ qdd + C + G
            assert close(arm.inverse_dynamics(q, qd, qdd), tau)
            assert close(arm.forward_dynamics(q, qd, tau), qdd)


# -- simulation ------------------------------------------------------------------------------

def test_paper_case_simulations_agree():
    """n = 7 uniform, tau_i = 20 sin(2 pi t), from rest, RK4 with h = 1e-3 for 1 s."""
    model = uniform_model(PAPER.n)
    pin_arm, mj_arm = arms(model)
    z = np.zeros(PAPER.n)
    tp, qp, vp = pin_arm.simulate(PAPER.duration, PAPER.step, PAPER.torque(), z, z)
    tm, qm, vm = mj_arm.simulate(PAPER.duration, PAPER.step, PAPER.torque(), z, z)
    assert tp.shape == tm.shape == (1001,)
    assert qp.shape == qm.shape == vp.shape == vm.shape == (1001, 7)
    assert np.array_equal(qp[0], z) and np.array_equal(qm[0], z)
    assert tp[-1] == pytest.approx(1.0, abs=1e-12) and tm[-1] == pytest.approx(1.0, abs=1e-12)
    assert np.max(np.abs(tp - tm)) <= 1e-15
    assert np.max(np.abs(qp[-1] - qm[-1])) <= 1e-9
    assert np.max(np.abs(qp - qm)) <= 1e-9
    assert np.max(np.abs(vp[-1] - vm[-1])) <= 1e-8
    WORST["sim q(1s) abs"] = float(np.max(np.abs(qp[-1] - qm[-1])))
    assert np.max(np.abs(qp[-1])) > 0.1        # the arm actually moved


def test_simulation_torque_seen_at_stage_times():
    """Both engines call torque_fn at t, t+h/2, t+h/2, t+h with the stage state."""
    model = uniform_model(2)
    for arm in arms(model):
        seen = []

        def torque(t, q, qd):
            seen.append(t)
            return np.zeros(2)

        t, q, qd = arm.simulate(0.03, 0.01, torque, [0.1, 0.2], [0.0, 0.0])
        assert len(t) == 4
        expected = [s + c * 0.01 for s in (0.0, 0.01, 0.02) for c in (0.0, 0.5, 0.5, 1.0)]
        assert np.allclose(seen, expected, atol=1e-15, rtol=0)


def test_simulation_step_count_and_errors():
    import mujoco
    model = uniform_model(3)
    for arm in arms(model):
        t, q, qd = arm.simulate(0.0105, 1e-3, lambda t, q, qd: np.zeros(3), np.zeros(3),
                                np.zeros(3))
        assert t.shape == (11,) and q.shape == qd.shape == (11, 3)
        with pytest.raises(ZeroDivisionError):
            arm.simulate(0.01, 1e-3, lambda t, q, qd: 1 / 0, np.zeros(3), np.zeros(3))
        with pytest.raises(ValueError):
            arm.simulate(0.01, 1e-3, lambda t, q, qd: np.zeros(2), np.zeros(3), np.zeros(3))
        with pytest.raises(ValueError):
            arm.simulate(0.01, 0.0, lambda t, q, qd: np.zeros(3), np.zeros(3), np.zeros(3))
    assert mujoco.get_mjcb_control() is None      # the global callback was restored


def test_importing_engines_loads_neither_library():
    code = ("import sys, generator.verification.engines as e; "
            "assert 'pinocchio' not in sys.modules and 'mujoco' not in sys.modules; "
            "assert sorted(e.ENGINES) == ['mujoco', 'pinocchio']")
    subprocess.run([sys.executable, "-c", code], check=True)
