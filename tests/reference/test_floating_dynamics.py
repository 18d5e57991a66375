"""The articulated-body algorithm and the tangent-space derivatives of floating trees and trees
with ball joints (multi-DOF joints), on the tape.

Small trees built directly as ChainModels: a free joint on the world as joint 0 (Pinocchio's
JointModelFreeFlyer: q = (x, y, z, qx, qy, qz, qw), v = (linear, angular) velocity of the base
in the base frame) carrying revolute, prismatic and spherical joints (JointModelSpherical:
q a unit quaternion, v the angular velocity in the child frame), branched at the base; and a
fixed-base tree whose joints are all spherical but one. Each is derived once and evaluated
through generator/derivation/numeric_tape.py on random states (random unit quaternions),
against Pinocchio built from the same ChainModel (pinocchio_engine.build_chain_model):

* forward dynamics by the articulated-body algorithm (a D block and nv_i pivots per joint)
  and by LDL^T against pin.aba;
* dtau/dq (along v-space increments, q (+) dv) and dtau/dqd against
  pin.computeRNEADerivatives, exact zeros wherever neither body supports the other;
* the forward-dynamics derivatives (-H^-1 dtau/dq, -H^-1 dtau/dqd, H^-1) against
  pin.computeABADerivatives;
* both derivatives against central differences of our own inverse and forward dynamics on
  the manifold: q moved by pin.integrate(q, +-h e_k).
"""
from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest
from conftest import central
from scipy.spatial.transform import Rotation
from test_floating_recursions import configuration
from test_tree_derivatives import rel

from generator.derivation.arrays import array_symbols
from generator.derivation.numeric_tape import numpy_function
from generator.derivation.recipes import PIVOT_TOLERANCE
from generator.derivation.spatial.dynamics import SpatialDynamics
from generator.derivation.tape import Tape
from generator.derivation.tree import ancestors, dof_parents
from generator.model.chain import ChainJoint, ChainModel, RigidBody, Transform
from generator.verification.engines.pinocchio_engine import build_chain_model

RTOL = 1e-11
FD_STEP = 1e-6
FD_RTOL = 1e-6
STATES = 4
KINDS = {"F": "free", "S": "spherical", "R": "revolute", "P": "prismatic"}
# (parents, joint kinds, seed): a floating serial chain (its velocity coordinates serial: the
# dense LDL^T); a floating base with a ball-jointed leg and a revolute arm; a floating base
# carrying three branches (two at the base) with ball joints inside them; a fixed-base tree of
# ball joints (two on the base) and one prismatic joint
TREES = {
    "floating_chain": ((-1, 0, 1), "FSR", 2),
    "floating_leg_and_arm": ((-1, 0, 1, 0, 3), "FSRRP", 3),
    "floating_three_branches": ((-1, 0, 1, 0, 3, 3, 0), "FRSSRSR", 7),
    "ball_tree": ((-1, 0, 1, -1, 3), "SSPSS", 5),
}


def ball_tree(parents, kinds, seed: int) -> ChainModel:
    rng = np.random.default_rng(seed)
    joints = []
    for i, kind in enumerate(kinds):
        axis = rng.standard_normal(3) if kind in "RP" else np.array([0.0, 0.0, 1.0])
        rotation = Rotation.random(random_state=seed * 100 + i).as_matrix()
        offset = rng.uniform(-0.4, 0.4, 3)
        if kind == "F":                         # the free joint starts at the world's origin
            rotation, offset = np.eye(3), np.zeros(3)
        principal = rng.uniform(0.02, 0.05, 3)
        turn = Rotation.random(random_state=seed * 100 + 50 + i).as_matrix()
        I = turn @ np.diag(principal) @ turn.T
        body = RigidBody(mass=float(rng.uniform(0.5, 3.0)), com=tuple(rng.uniform(-0.2, 0.2, 3)),
                         inertia=(I[0, 0], I[0, 1], I[0, 2], I[1, 1], I[1, 2], I[2, 2]))
        rotor = kind != "F"                     # armature on each of a joint's degrees of freedom
        joints.append(ChainJoint(name=f"j{i}", type=KINDS[kind], body=body, axis=tuple(axis / np.linalg.norm(axis)),
                                 origin=Transform(tuple(rotation.reshape(-1)), tuple(offset)),
                                 rotor_inertia=float(rng.uniform(0, 1e-3)) if rotor else 0.0,
                                 gear_ratio=float(rng.uniform(1, 10)) if rotor else 1.0))
    g = rng.standard_normal(3)
    return ChainModel(name=f"balls{len(parents)}", joints=tuple(joints), parents=tuple(parents),
                      tip=Transform(tuple(np.eye(3).reshape(-1)), (0.1, -0.2, 0.3)),
                      gravity=tuple(9.81 * g / np.linalg.norm(g)))


class OnTape:
    """A model's forward dynamics (both methods, ABA's pivots), H, tau and dtau/dq, dtau/dqd,
    derived once and evaluated as numpy programs."""

    def __init__(self, model: ChainModel):
        nv = self.nv = model.nv
        tape = Tape()
        q = array_symbols("q", model.nq)
        qd, qdd, tau = (array_symbols(name, nv) for name in ("qd", "qdd", "tau"))
        dynamics = SpatialDynamics(tape, model, q, qd, qdd)
        (aba, self.pivots, _), (ldlt, _, _) = dynamics.forward_dynamics(tau, ("aba", "ldlt"), PIVOT_TOLERANCE["double"])
        dq, dqd = dynamics.inverse_dynamics_derivatives()
        self.zeros = {(k, l) for k in range(nv) for l in range(nv) if dq[k][l] == 0 and dqd[k][l] == 0}
        flat = lambda M: [x for row in M for x in row]
        self._fd = numpy_function(tape, ("q", "qd", "tau"), list(aba) + list(ldlt) + list(self.pivots))
        self._id = numpy_function(tape, ("q", "qd", "qdd"), dynamics.inverse_dynamics() + flat(dq) + flat(dqd)
                                  + flat(dynamics.mass_matrix()))

    @staticmethod
    def _column(x):
        return np.asarray(x, float).reshape(-1, 1)

    def forward_dynamics(self, q, qd, tau):
        """(qdd by the articulated-body algorithm, qdd by LDL^T, the ABA pivots)."""
        out = self._fd(*map(self._column, (q, qd, tau)))[:, 0]
        nv = self.nv
        return out[:nv], out[nv:2 * nv], out[2 * nv:]

    def inverse_dynamics(self, q, qd, qdd):
        """(tau, dtau/dq, dtau/dqd, H)."""
        n = self.nv
        out = self._id(*map(self._column, (q, qd, qdd)))[:, 0]
        return out[:n], out[n:n + n * n].reshape(n, n), out[n + n * n:n + 2 * n * n].reshape(n, n), \
            out[n + 2 * n * n:].reshape(n, n)

    def forward_dynamics_derivatives(self, q, qd, tau):
        """(qdd, -H^-1 dtau/dq, -H^-1 dtau/dqd, H^-1) at qdd = the articulated-body algorithm's."""
        qdd, _, _ = self.forward_dynamics(q, qd, tau)
        _, dq, dqd, H = self.inverse_dynamics(q, qd, qdd)
        Hinv = np.linalg.inv(H)
        return qdd, -Hinv @ dq, -Hinv @ dqd, Hinv




def states(model, seed):
    rng = np.random.default_rng(seed)
    for _ in range(STATES):
        yield (configuration(model, rng), rng.uniform(-3, 3, model.nv), rng.uniform(-10, 10, model.nv),
               rng.uniform(-20, 20, model.nv))


def manifold_central(f, pin_model, q, step):
    """Central differences of f along q (+) dv (pin.integrate), one column per entry of v."""
    cols = []
    for k in range(pin_model.nv):
        e = np.zeros(pin_model.nv)
        e[k] = step
        cols.append((np.asarray(f(pin.integrate(pin_model, q, e))) - np.asarray(f(pin.integrate(pin_model, q, -e))))
                    / (2 * step))
    return np.array(cols).T


def dof_supports(model, a, b) -> bool:
    """Whether entry a of v is on the path from the base to entry b (b itself included)."""
    parents = dof_parents(model.parents, model.idx_v, model.nv)
    return a == b or a in ancestors(parents, b)


@pytest.fixture(scope="module", params=list(TREES))
def tree(request):
    parents, kinds, seed = TREES[request.param]
    model = ball_tree(parents, kinds, seed)
    pin_model = build_chain_model(model)
    assert (pin_model.nq, pin_model.nv) == (model.nq, model.nv)
    return model, OnTape(model), pin_model


def test_forward_dynamics_against_pinocchio(tree):
    model, ours, pin_model = tree
    data = pin_model.createData()
    for q, qd, _, tau in states(model, 11):
        theirs = pin.aba(pin_model, data, q, qd, tau)
        aba, ldlt, pivots = ours.forward_dynamics(q, qd, tau)
        assert rel(aba, theirs) <= RTOL, f"{model.name} ABA"
        assert rel(ldlt, theirs) <= RTOL, f"{model.name} LDL^T"
        assert len(pivots) == model.nv and min(pivots) > 0


def test_inverse_dynamics_derivatives_against_pinocchio(tree):
    model, ours, pin_model = tree
    data = pin_model.createData()
    nv = model.nv
    unrelated = {(k, l) for k in range(nv) for l in range(nv)
                 if not dof_supports(model, k, l) and not dof_supports(model, l, k)}
    assert unrelated <= ours.zeros
    for q, qd, qdd, _ in states(model, 12):
        tau, dq, dqd, _ = ours.inverse_dynamics(q, qd, qdd)
        dq_pin, dqd_pin, _ = pin.computeRNEADerivatives(pin_model, data, q, qd, qdd)
        assert rel(tau, pin.rnea(pin_model, data, q, qd, qdd)) <= RTOL
        assert rel(dq, dq_pin) <= RTOL, f"{model.name} dtau/dq"
        assert rel(dqd, dqd_pin) <= RTOL, f"{model.name} dtau/dqd"


def test_forward_dynamics_derivatives_against_pinocchio(tree):
    model, ours, pin_model = tree
    data = pin_model.createData()
    for q, qd, _, tau in states(model, 13):
        qdd, dq, dqd, Hinv = ours.forward_dynamics_derivatives(q, qd, tau)
        pin.computeABADerivatives(pin_model, data, q, qd, tau)
        Minv = np.triu(data.Minv) + np.triu(data.Minv, 1).T
        for what, got, theirs in (("qdd", qdd, data.ddq), ("dqdd/dq", dq, data.ddq_dq),
                                  ("dqdd/dqd", dqd, data.ddq_dv), ("H^-1", Hinv, Minv)):
            assert rel(got, theirs) <= RTOL, f"{model.name} {what}"


def test_derivatives_against_central_differences_on_the_manifold(tree):
    model, ours, pin_model = tree
    for q, qd, qdd, tau in states(model, 14):
        _, dq, dqd, _ = ours.inverse_dynamics(q, qd, qdd)
        tau_of = lambda q_, qd_: ours.inverse_dynamics(q_, qd_, qdd)[0]
        assert rel(dq, manifold_central(lambda x: tau_of(x, qd), pin_model, q, FD_STEP)) <= FD_RTOL
        assert rel(dqd, central(lambda x: tau_of(q, x), qd, FD_STEP)) <= FD_RTOL
        _, fq, fqd, ftau = ours.forward_dynamics_derivatives(q, qd, tau)
        aba = lambda q_, qd_, tau_: ours.forward_dynamics(q_, qd_, tau_)[0]
        assert rel(fq, manifold_central(lambda x: aba(x, qd, tau), pin_model, q, FD_STEP)) <= FD_RTOL
        assert rel(fqd, central(lambda x: aba(q, x, tau), qd, FD_STEP)) <= FD_RTOL
        assert rel(ftau, central(lambda x: aba(q, qd, x), tau, FD_STEP)) <= FD_RTOL


# -- the generated C ---------------------------------------------------------------------------

# the floating chain by the articulated-body algorithm and the dense tail; the trees by LDL^T
# (a prismatic joint under a turning one has no ABA pivot bound) and the tree tail
@pytest.mark.parametrize("name, method", [("floating_chain", "aba"), ("floating_leg_and_arm", "auto"),
                                          ("ball_tree", "auto")])
def test_generated_derivatives(compiled, name, method):
    """The C of floating trees and of a ball-jointed one: forward dynamics, dtau/dq and
    dtau/dqd, and the forward-dynamics derivatives from the L D L^T of H over the velocity
    coordinates (a tree's: forward_dynamics_tree_tail on tree.dof_parents) against Pinocchio."""
    model = ball_tree(*TREES[name])
    arm = compiled(model, **({} if method == "auto" else {"forward_dynamics": method}))
    pin_model = build_chain_model(model)
    data = pin_model.createData()
    for q, qd, qdd, tau in states(model, 15):
        assert rel(arm.forward_dynamics(q, qd, tau), pin.aba(pin_model, data, q, qd, tau)) <= RTOL
        dq, dqd = arm.inverse_dynamics_derivatives(q, qd, qdd)
        dq_pin, dqd_pin, _ = pin.computeRNEADerivatives(pin_model, data, q, qd, qdd)
        assert rel(dq, dq_pin) <= RTOL and rel(dqd, dqd_pin) <= RTOL
        got = arm.forward_dynamics_derivatives(q, qd, tau)
        pin.computeABADerivatives(pin_model, data, q, qd, tau)
        Minv = np.triu(data.Minv) + np.triu(data.Minv, 1).T
        for what, mine, theirs in zip(("qdd", "dqdd/dq", "dqdd/dqd", "H^-1"), got,
                                      (data.ddq, data.ddq_dq, data.ddq_dv, Minv)):
            assert rel(mine, theirs) <= RTOL, f"{model.name} {what}"


def test_generated_rk4_linearisation_in_the_tangent_space(compiled):
    """rk4_step_linearized of a floating tree against central differences of the generated
    rk4_step on the manifold: A along (q (+) dq, qd + dqd), B along tau, the step's change
    measured as (pin.difference of q_next, qd_next's difference)."""
    model = ball_tree(*TREES["floating_leg_and_arm"])
    arm = compiled(model)
    pin_model = build_chain_model(model)
    nv = model.nv
    # a short step (the exponential's Jacobians by their series) and a long one, unforced
    # (closed forms: |omega h| > 1/2)
    for (q, qd, _, tau), h, drive in zip(states(model, 16), (0.005, 0.3), (1, 0)):
        tau = drive * tau
        stepped = lambda q_, qd_, tau_: [x[1] for x in arm.simulate(h, h, lambda t, a, b: tau_, q_, qd_)[1:]]
        q_next, qd_next, A, B = arm.rk4_step_linearized(0.0, h, q, qd, tau)
        q1, qd1 = stepped(q, qd, tau)
        assert rel(np.concatenate([q_next, qd_next]), np.concatenate([q1, qd1])) <= 1e-14
        tangent = lambda x: np.concatenate([pin.difference(pin_model, q1, x[0]), x[1] - qd1])
        assert rel(A, central(lambda dx: tangent(stepped(pin.integrate(pin_model, q, dx[:nv]), qd + dx[nv:], tau)),
                              np.zeros(2 * nv), 1e-5)) <= 1e-7
        assert rel(B, central(lambda u: tangent(stepped(q, qd, u)), tau, 1e-5)) <= 1e-7
