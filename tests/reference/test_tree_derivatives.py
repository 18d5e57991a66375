"""Forward dynamics and the analytic derivatives of branched kinematic trees, on the tape.

Small trees built directly as ChainModels (test_tree_recursions.random_tree: 2-12 bodies,
revolute and prismatic joints about coordinate and oblique axes, general joint placements,
two or three children on some bodies, branches at the base, rotors) are derived once and
evaluated through generator/derivation/numeric_tape.py on random states,
against Pinocchio built from the same ChainModel (pinocchio_engine.build_chain_model):

* forward dynamics by the articulated-body algorithm and by LDL^T against pin.aba;
* dtau/dq, dtau/dqd against pin.computeRNEADerivatives, with exact zeros wherever neither
  body supports the other;
* the forward-dynamics derivatives (-H^-1 dtau/dq, -H^-1 dtau/dqd, H^-1) against
  pin.computeABADerivatives;
* both derivatives against central differences of our own inverse and forward dynamics.

Two trees are also generated and compiled, to check the C tail that forms the forward-dynamics
derivatives from the tree L^T D L factors (templates/kernels.j2 forward_dynamics_tree_tail)
against pin.computeABADerivatives, and rk4_step_linearized built on it against central
differences of the generated rk4_step.
"""
from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest
from test_derivatives import central, rk4_step
from test_tree_recursions import TREES as RECURSION_TREES, random_tree

from generator.derivation.arrays import array_symbols
from generator.derivation.numeric_tape import numpy_function
from generator.derivation.recipes import PIVOT_TOLERANCE
from generator.derivation.spatial.dynamics import SpatialDynamics
from generator.derivation.tape import Tape
from generator.derivation.tree import ancestors
from generator.model.chain import ChainModel
from generator.verification.engines.pinocchio_engine import build_chain_model

RTOL = 1e-11
FD_STEP = 1e-6
FD_RTOL = 1e-6
STATES = 4
# (depth-first parents, seed): two bodies on the base (revolute on an oblique axis, prismatic
# on a coordinate one), three children on one body (RPRRP), and the recursions' trees (a
# fork, 8 bodies with a base branch, 12 bodies of depth 5)
TREES = {"base_pair": ((-1, -1), 10), "three_on_one": ((-1, 0, 1, 1, 1), 1), **RECURSION_TREES}


def supports(parents, j, i) -> bool:
    """Whether body j is on the path from the base to body i (i itself included)."""
    return j == i or j in ancestors(parents, i)


class TreeOnTape:
    """A tree's forward dynamics (both methods), H, tau and dtau/dq, dtau/dqd, derived once and
    evaluated as numpy programs."""

    def __init__(self, model: ChainModel):
        n = self.n = model.n
        tape = Tape()
        q, qd, qdd, tau = (array_symbols(name, n) for name in ("q", "qd", "qdd", "tau"))
        dynamics = SpatialDynamics(tape, model, q, qd, qdd)
        (aba, _, _), (ldlt, _, _) = dynamics.forward_dynamics(tau, ("aba", "ldlt"), PIVOT_TOLERANCE["double"])
        dq, dqd = dynamics.inverse_dynamics_derivatives()
        self.zeros = [(k, l) for k in range(n) for l in range(n) if dq[k][l] == 0 and dqd[k][l] == 0]
        flat = lambda M: [x for row in M for x in row]
        self._fd = numpy_function(tape, ("q", "qd", "tau"), list(aba) + list(ldlt))
        self._id = numpy_function(tape, ("q", "qd", "qdd"), dynamics.inverse_dynamics() + flat(dq) + flat(dqd)
                                  + flat(dynamics.mass_matrix()))

    @staticmethod
    def _column(x):
        return np.asarray(x, float).reshape(-1, 1)

    def forward_dynamics(self, q, qd, tau):
        """(qdd by the articulated-body algorithm, qdd by LDL^T)."""
        out = self._fd(*map(self._column, (q, qd, tau)))[:, 0]
        return out[:self.n], out[self.n:]

    def inverse_dynamics(self, q, qd, qdd):
        """(tau, dtau/dq, dtau/dqd, H)."""
        n = self.n
        out = self._id(*map(self._column, (q, qd, qdd)))[:, 0]
        return out[:n], out[n:n + n * n].reshape(n, n), out[n + n * n:n + 2 * n * n].reshape(n, n), \
            out[n + 2 * n * n:].reshape(n, n)

    def forward_dynamics_derivatives(self, q, qd, tau):
        """(qdd, -H^-1 dtau/dq, -H^-1 dtau/dqd, H^-1) at qdd = the articulated-body algorithm's."""
        qdd, _ = self.forward_dynamics(q, qd, tau)
        _, dq, dqd, H = self.inverse_dynamics(q, qd, qdd)
        Hinv = np.linalg.inv(H)
        return qdd, -Hinv @ dq, -Hinv @ dqd, Hinv


def rel(a, b) -> float:
    """max |a - b| over the largest entry of b, or over 1 where b is smaller: what vanishes
    analytically (dtau/dqd of a body alone on a fixed axis) is rounding in Pinocchio, and the
    trees' masses, lengths and inertias are of order 1."""
    a, b = np.asarray(a, float), np.asarray(b, float)
    return float(np.max(np.abs(a - b)) / max(np.max(np.abs(b)), 1.0))


def states(n, seed):
    rng = np.random.default_rng(seed)
    for _ in range(STATES):
        yield (rng.uniform(-math.pi, math.pi, n), rng.uniform(-3, 3, n), rng.uniform(-10, 10, n),
               rng.uniform(-20, 20, n))


@pytest.fixture(scope="module", params=list(TREES))
def tree(request):
    model = random_tree(*TREES[request.param])
    n = model.n
    pin_model = build_chain_model(model)
    assert [pin_model.parents[i + 1] - 1 for i in range(n)] == list(model.parents)
    return model, TreeOnTape(model), pin_model


def test_forward_dynamics_against_pinocchio(tree):
    model, ours, pin_model = tree
    data = pin_model.createData()
    for q, qd, _, tau in states(model.n, 11):
        theirs = pin.aba(pin_model, data, q, qd, tau)
        aba, ldlt = ours.forward_dynamics(q, qd, tau)
        assert rel(aba, theirs) <= RTOL, f"{model.name} ABA"
        assert rel(ldlt, theirs) <= RTOL, f"{model.name} LDL^T"


def test_inverse_dynamics_derivatives_against_pinocchio(tree):
    model, ours, pin_model = tree
    data = pin_model.createData()
    n = model.n
    unrelated = {(k, l) for k in range(n) for l in range(n)
                 if not supports(model.parents, k, l) and not supports(model.parents, l, k)}
    assert unrelated <= set(ours.zeros)      # exact zeros wherever the branches split
    for q, qd, qdd, _ in states(n, 12):
        tau, dq, dqd, _ = ours.inverse_dynamics(q, qd, qdd)
        dq_pin, dqd_pin, _ = pin.computeRNEADerivatives(pin_model, data, q, qd, qdd)
        assert rel(tau, pin.rnea(pin_model, data, q, qd, qdd)) <= RTOL
        assert rel(dq, dq_pin) <= RTOL, f"{model.name} dtau/dq"
        assert rel(dqd, dqd_pin) <= RTOL, f"{model.name} dtau/dqd"


def test_forward_dynamics_derivatives_against_pinocchio(tree):
    model, ours, pin_model = tree
    data = pin_model.createData()
    for q, qd, _, tau in states(model.n, 13):
        qdd, dq, dqd, Hinv = ours.forward_dynamics_derivatives(q, qd, tau)
        pin.computeABADerivatives(pin_model, data, q, qd, tau)
        Minv = np.triu(data.Minv) + np.triu(data.Minv, 1).T
        for what, got, theirs in (("qdd", qdd, data.ddq), ("dqdd/dq", dq, data.ddq_dq),
                                  ("dqdd/dqd", dqd, data.ddq_dv), ("H^-1", Hinv, Minv)):
            assert rel(got, theirs) <= RTOL, f"{model.name} {what}"


def test_derivatives_against_central_differences(tree):
    model, ours, _ = tree
    for q, qd, qdd, tau in states(model.n, 14):
        _, dq, dqd, _ = ours.inverse_dynamics(q, qd, qdd)
        assert rel(dq, central(lambda x: ours.inverse_dynamics(x, qd, qdd)[0], q, FD_STEP)) <= FD_RTOL
        assert rel(dqd, central(lambda x: ours.inverse_dynamics(q, x, qdd)[0], qd, FD_STEP)) <= FD_RTOL
        _, fq, fqd, ftau = ours.forward_dynamics_derivatives(q, qd, tau)
        aba = lambda q_, qd_, tau_: ours.forward_dynamics(q_, qd_, tau_)[0]
        assert rel(fq, central(lambda x: aba(x, qd, tau), q, FD_STEP)) <= FD_RTOL
        assert rel(fqd, central(lambda x: aba(q, x, tau), qd, FD_STEP)) <= FD_RTOL
        assert rel(ftau, central(lambda x: aba(q, qd, x), tau, FD_STEP)) <= FD_RTOL


# -- the generated C ---------------------------------------------------------------------------

# each block of trees runs its tail on its own columns (tree.blocks), here in loops (beyond
# the 12 coordinates loops.j2 writes out): 16 bodies on three base branches (a leg, a leg, a
# torso with two arms), depth-first as Pinocchio's derivatives need
WIDE = {"three_branches": ((-1, 0, 1, 2, -1, 4, 5, -1, 7, 8, 9, 10, 8, 12, 13, 14), 3)}


@pytest.mark.parametrize("name", ["fork", "three_children_and_a_base_branch",
                                  pytest.param("three_branches", marks=pytest.mark.slow)])
def test_generated_forward_dynamics_derivatives(compiled, name):
    """The C of dFD (its dtau by a call of inverse_dynamics_derivatives, then the tree tail)."""
    model = random_tree(*{**TREES, **WIDE}[name])
    arm = compiled(model)
    source = next(p for p in map(Path, arm.sources) if p.name == f"{model.name}.c").read_text()
    assert f"static const int parent[{model.name.upper()}_NDOF] = {{ {', '.join(map(str, model.parents))} }};" in source
    pin_model = build_chain_model(model)
    data = pin_model.createData()
    for q, qd, _, tau in states(model.n, 15):
        qdd, fq, fqd, ftau = arm.forward_dynamics_derivatives(q, qd, tau)
        pin.computeABADerivatives(pin_model, data, q, qd, tau)
        Minv = np.triu(data.Minv) + np.triu(data.Minv, 1).T
        for what, got, theirs in (("qdd", qdd, data.ddq), ("dqdd/dq", fq, data.ddq_dq),
                                  ("dqdd/dqd", fqd, data.ddq_dv), ("H^-1", ftau, Minv)):
            assert rel(got, theirs) <= RTOL, f"{model.name} {what}"


def test_generated_rk4_linearisation(compiled):
    model = random_tree(*TREES["three_children_and_a_base_branch"])
    arm = compiled(model)
    n, h = model.n, 0.005
    for q, qd, _, tau in list(states(n, 16))[:2]:
        q_next, qd_next, A, B = arm.rk4_step_linearized(0.0, h, q, qd, tau)
        x = np.concatenate([q, qd])
        assert rel(np.concatenate([q_next, qd_next]), rk4_step(arm, h, q, qd, tau)) <= 1e-14
        assert rel(A, central(lambda z: rk4_step(arm, h, z[:n], z[n:], tau), x, 1e-5)) <= 1e-7
        assert rel(B, central(lambda u: rk4_step(arm, h, q, qd, u), tau, 1e-5)) <= 1e-7
