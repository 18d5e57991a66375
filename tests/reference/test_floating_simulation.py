"""Simulation of a free-floating robot with the generated rk4_step on the manifold.

* One second of a free-falling Solo12 (no contacts, no torques, from a random pose and
  velocity) with the generated rk4_step (generated forward dynamics, each stage's q moved by
  the generated integrate) matches the same RK4 on Pinocchio's aba and pin.integrate
  (tests/floating_reference.rk4_manifold_step, MuJoCo's tableau) to 1e-9 at every step.
* At zero gravity the kinetic energy and the momentum about the centre of mass (linear and
  angular, world axes: pin.computeCentroidalMomentum) are constants of the motion; over one
  second their drift in the generated simulation shrinks with the step at the integrator's
  order, 4 for both, measured from two step sizes. The momentum's is fourth order because the
  stages are Runge-Kutta-Munthe-Kaas ones: q's slope on the base's slice is
  dexp^-1_theta(v) (v + [theta, v]/2 + [theta, [theta, v]]/12), not v, which would leave
  [omega, v] terms of order h^3 per step and a second-order momentum.
"""
from __future__ import annotations

import numpy as np

from floating_reference import PinocchioReference, difference, pinocchio_model, rk4_manifold_step
from generator.model.robots import erd_path
from generator.model.urdf import load_urdf

FLAGS = ("-O0",)
SOLO12 = "solo_description/robots/solo12.urdf"


def solo12(gravity):
    chain = load_urdf(erd_path(SOLO12), floating_base=True, name="solo12", gravity=gravity)
    return chain, PinocchioReference(pinocchio_model(erd_path(SOLO12), gravity))


def start(reference, seed: int):
    """A random pose 1 m up and a random velocity (rad/s, m/s in (-2, 2))."""
    rng = np.random.default_rng(seed)
    q = reference.layout.random_q(rng)
    q[2] = 1.0
    return q, rng.uniform(-2, 2, reference.layout.nv)


def simulate(arm, duration: float, h: float, q0, v0):
    zero = np.zeros(len(v0))
    _, qs, vs = arm.simulate(duration, h, lambda t, q, v: zero, q0, v0)
    return qs, vs


def test_free_fall_matches_pinocchio(compiled):
    chain, reference = solo12((0.0, 0.0, -9.81))
    arm = compiled(chain, extra_flags=FLAGS, forward_dynamics="aba")
    q, v = start(reference, 1)
    h, steps = 1e-3, 1000
    qs, vs = simulate(arm, steps * h, h, q, v)
    assert qs.shape == (steps + 1, 19) and vs.shape == (steps + 1, 18)
    zero = np.zeros(18)
    worst_q = worst_v = 0.0
    for k in range(1, steps + 1):
        q, v = rk4_manifold_step(reference, h, q, v, zero)
        worst_q = max(worst_q, np.abs(difference(reference.layout, q, qs[k])).max())
        worst_v = max(worst_v, np.abs(vs[k] - v).max() / max(1.0, np.abs(v).max()))
    assert worst_q <= 1e-9 and worst_v <= 1e-9
    assert np.abs(np.linalg.norm(qs[:, 3:7], axis=1) - 1).max() <= 1e-14      # on the manifold
    # it fell: its linear momentum grew by M g t (to the integrator's error on the momentum:
    # test_energy_and_momentum_at_zero_gravity)
    mass = sum(reference.model.inertias[i].mass for i in range(1, reference.model.njoints))
    gained = reference.centroidal_momentum(qs[-1], vs[-1])[:3] - reference.centroidal_momentum(qs[0], vs[0])[:3]
    assert np.abs(gained - mass * np.array([0.0, 0.0, -9.81])).max() <= 1e-5 * mass * 9.81


def drifts(arm, reference, h: float, q0, v0):
    """(relative drift of the kinetic energy, of the centroidal momentum) over one second."""
    qs, vs = simulate(arm, 1.0, h, q0, v0)
    e0, m0 = reference.kinetic_energy(q0, v0), reference.centroidal_momentum(q0, v0)
    e = max(abs(reference.kinetic_energy(q, v) - e0) for q, v in zip(qs[1:], vs[1:])) / e0
    m = max(np.abs(reference.centroidal_momentum(q, v) - m0).max() for q, v in zip(qs[1:], vs[1:]))
    return e, m / np.abs(m0).max()


def test_energy_and_momentum_at_zero_gravity(compiled):
    chain, reference = solo12((0.0, 0.0, 0.0))
    arm = compiled(chain, extra_flags=FLAGS, forward_dynamics="aba")
    q, v = start(reference, 2)
    coarse, fine = drifts(arm, reference, 4e-3, q, v), drifts(arm, reference, 2e-3, q, v)
    assert coarse[0] <= 1e-7 and coarse[1] <= 1e-8                  # conserved ...
    energy_order, momentum_order = np.log2(np.divide(coarse, fine))
    assert 3.5 <= energy_order <= 4.5                                  # ... to the integrator's order
    assert 3.5 <= momentum_order <= 4.5
