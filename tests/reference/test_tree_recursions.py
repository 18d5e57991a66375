"""The spatial recursions on branched kinematic trees (fixed base), on the tape, against
Pinocchio building the same tree (verification/engines/pinocchio_engine.build_chain_model,
joint i on joint parents[i] + 1).

Trees of 3-12 bodies, built directly as ChainModels (validate_chain still refuses trees):
revolute and prismatic joints about coordinate and oblique axes, general origins, bodies
with two and three children, a branch hanging at the base, rotors. Each derivation is run
as the numpy program of its tape (derivation/numeric_tape.py) on random states and
compared, 1e-12 relative, with H (crba; its zero pattern is the branch sparsity), tau (rnea),
C qd (rnea without gravity), G, T, V, qdd (aba) from the tree LDL^T, the regressor
(computeJointTorqueRegressor), every body's frame (oMi) and the tip Jacobian; the Christoffel
C (computeCoriolisMatrix) with Hdot - 2C skew and C qd = c.
"""
from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest
import sympy as sp
from scipy.spatial.transform import Rotation

from generator.derivation.arrays import array_symbols
from generator.derivation.numeric_tape import numpy_function
from generator.derivation.spatial.dynamics import SpatialDynamics
from generator.derivation.spatial.kinematics import frames
from generator.derivation.tape import Tape
from generator.derivation.tree import ancestors
from generator.model.chain import ChainJoint, ChainModel, RigidBody, Transform
from generator.verification.engines.pinocchio_engine import PinocchioArm

# (parents, seed): depth-first (Pinocchio's URDF order; its crba needs every subtree
# contiguous), parents[i] < i, -1 the base; the seeds mix the joint types (RPR, PRRRPRRP,
# RRRRRPRRRRRR) and coordinate with oblique axes
TREES = {
    "fork": ((-1, 0, 0), 10),
    "three_children_and_a_base_branch": ((-1, 0, 1, 2, 1, 1, -1, 6), 32),
    "twelve": ((-1, 0, 1, 2, 1, 4, 0, 6, 7, 7, -1, 10), 6),
}
STATES = 20
TOLERANCE = 1e-12


def random_tree(parents, seed: int) -> ChainModel:
    rng = np.random.default_rng(seed)
    joints = []
    for i, _ in enumerate(parents):
        kind = "prismatic" if rng.uniform() < 0.25 else "revolute"
        axis = rng.standard_normal(3) if rng.uniform() < 0.5 else np.eye(3)[rng.integers(3)] * rng.choice([-1, 1])
        rotation = Rotation.random(random_state=seed * 100 + i).as_matrix() if rng.uniform() < 0.6 else np.eye(3)
        principal = rng.uniform(0.02, 0.05, 3)          # the triangle inequality holds
        turn = Rotation.random(random_state=seed * 100 + 50 + i).as_matrix()
        I = turn @ np.diag(principal) @ turn.T
        body = RigidBody(mass=float(rng.uniform(0.5, 3.0)), com=tuple(rng.uniform(-0.2, 0.2, 3)),
                         inertia=(I[0, 0], I[0, 1], I[0, 2], I[1, 1], I[1, 2], I[2, 2]))
        joints.append(ChainJoint(name=f"j{i}", type=kind, body=body, axis=tuple(axis / np.linalg.norm(axis)),
                                 origin=Transform(tuple(rotation.reshape(-1)), tuple(rng.uniform(-0.4, 0.4, 3))),
                                 rotor_inertia=float(rng.uniform(0, 1e-3)), gear_ratio=float(rng.uniform(1, 10))))
    g = rng.standard_normal(3)
    return ChainModel(name=f"tree{len(parents)}", joints=tuple(joints), parents=tuple(parents),
                      tip=Transform(tuple(Rotation.random(random_state=seed).as_matrix().reshape(-1)), (0.1, -0.2, 0.3)),
                      gravity=tuple(9.81 * g / np.linalg.norm(g)))


class Derived:
    """The model's derivation on one tape, each output a numpy function of (q, qd, qdd, tau, u)."""

    def __init__(self, model: ChainModel):
        n, tape = model.n, Tape()
        self.q, self.qd, self.qdd, self.tau = (array_symbols(name, n) for name in ("q", "qd", "qdd", "tau"))
        self.d = SpatialDynamics(tape, model, self.q, self.qd, self.qdd)
        self.tape, self.n = tape, n
        (qdd, pivots, _), = self.d.forward_dynamics(self.tau, ["ldlt"], 1e-12)
        bodies, _ = frames(self.d.chain)
        self.H = self.d.mass_matrix()
        self.outputs = {
            "H": [x for row in self.H for x in row], "tau": self.d.inverse_dynamics(),
            "c": self.d.coriolis(), "G": self.d.gravity(), "T": [self.d.kinetic_energy()],
            "V": [self.d.potential_energy()], "qdd": qdd, "pivots": pivots,
            "C": [x for row in self.d.coriolis_matrix() for x in row],
            "frames": [x for R, o in bodies for x in (*(e for row in R for e in row), *o)],
            "J": self.d.tip_jacobian(), "Y": [x for row in self.d.regressor() for x in row],
            "C_column": self.d.coriolis_matrix_loop().column}      # column u of C, u = e_j
        self._programs = {}

    def __call__(self, name, q, qd=None, qdd=None, tau=None, u=None):
        zeros = np.zeros(self.n)
        args = [np.asarray(a if a is not None else zeros, dtype=float).reshape(self.n, 1) for a in (q, qd, qdd, tau, u)]
        if name not in self._programs:
            self._programs[name] = numpy_function(self.tape, ("q", "qd", "qdd", "tau", "u"),
                                                  [sp.sympify(e) for e in self.outputs[name]])
        return self._programs[name](*args)[:, 0]


@pytest.fixture(scope="module", params=sorted(TREES))
def tree(request):
    model = random_tree(*TREES[request.param])
    return model, Derived(model), PinocchioArm(model)


def close(ours, theirs, what):
    scale = max(1.0, float(np.max(np.abs(theirs))))
    assert np.max(np.abs(ours - theirs)) <= TOLERANCE * scale, (what, np.max(np.abs(ours - theirs)) / scale)


def states(n, seed=3):
    rng = np.random.default_rng(seed)
    for _ in range(STATES):
        yield (rng.uniform(-np.pi, np.pi, n), rng.uniform(-2, 2, n), rng.uniform(-3, 3, n), rng.uniform(-5, 5, n))


def supports(parents, i, j):
    return i == j or i in ancestors(parents, j) or j in ancestors(parents, i)


def test_mass_matrix_has_the_branch_sparsity(tree):
    """H_ij is an exact 0 on the tape (no operation) where neither body supports the other,
    a non-zero expression elsewhere, and Pinocchio's crba has the same pattern."""
    model, derived, pin_arm = tree
    n = model.n
    H = pin_arm.mass_matrix(np.random.default_rng(0).uniform(-3, 3, n))
    for i in range(n):
        for j in range(n):
            related = supports(model.parents, i, j)
            assert (derived.H[i][j] != 0) == related, (i, j)
            assert (H[i, j] != 0) == related, (i, j)
    assert not all(supports(model.parents, i, j) for i in range(n) for j in range(n))   # it branches


def test_dynamics_match_pinocchio(tree):
    model, derived, arm = tree
    n = model.n
    for q, qd, qdd, tau in states(n):
        close(derived("H", q).reshape(n, n), arm.mass_matrix(q), "H")
        close(derived("tau", q, qd, qdd), arm.inverse_dynamics(q, qd, qdd), "tau")
        close(derived("c", q, qd), arm.coriolis(q, qd), "C qd")
        close(derived("G", q), arm.gravity(q), "G")
        close(derived("T", q, qd), arm.kinetic_energy(q, qd), "T")
        close(derived("V", q), arm.potential_energy(q), "V")
        close(derived("qdd", q, qd, tau=tau), arm.forward_dynamics(q, qd, tau), "qdd")
        close(derived("Y", q, qd, qdd).reshape(n, -1), arm.regressor(q, qd, qdd), "Y")


def test_tree_pivots_are_the_factorisation_of_h(tree):
    """The pivots (pivots[i] joint i's) are those of H = L^T D L eliminated last to first:
    D_i = H_ii - H_iB H_BB^-1 H_Bi, B the descendants of i (the only later rows coupled to i)."""
    model, derived, arm = tree
    n = model.n
    for q, *_ in list(states(n))[:5]:
        H, D = arm.mass_matrix(q), derived("pivots", q)
        for i in range(n):
            B = [k for k in range(i + 1, n) if i in ancestors(model.parents, k)]
            expected = H[i, i] - (H[i, B] @ np.linalg.solve(H[np.ix_(B, B)], H[B, i]) if B else 0.0)
            assert D[i] == pytest.approx(expected, rel=1e-12, abs=1e-14), i


def test_frames_and_tip_jacobian_match_pinocchio(tree):
    """Every body's frame is Pinocchio's oMi turned by the derivation's constant turn F_i
    (frames.SpatialChain.turn); the tip Jacobian (tip on the last body) is Pinocchio's, with
    zero columns off the last body's support."""
    model, derived, arm = tree
    n, turn = model.n, derived.d.chain.turn
    for q, *_ in states(n):
        pin.forwardKinematics(arm.model, arm.data, q)
        mine = derived("frames", q).reshape(n, 12)
        for i in range(n):
            oMi = arm.data.oMi[i + 1]
            close(mine[i, :9].reshape(3, 3), oMi.rotation @ turn[i], f"R_{i}")
            close(mine[i, 9:], oMi.translation, f"o_{i}")
        close(derived("J", q).reshape(6, n), arm.tip_jacobian(q), "J")


def test_christoffel_coriolis_matrix(tree):
    """C qd = c, Hdot - 2C skew (Hdot by central differences of the tape's H), C equals
    Pinocchio's computeCoriolisMatrix, and so does the column loop's C (beyond 10 joints)."""
    model, derived, arm = tree
    n, h = model.n, 1e-6
    for q, qd, _, _ in list(states(n))[:5]:
        C = derived("C", q, qd).reshape(n, n)
        close(C @ qd, derived("c", q, qd), "C qd")
        close(C, arm.coriolis_matrix(q, qd), "C")
        columns = np.array([derived("C_column", q, qd, u=e) for e in np.eye(n)]).T
        close(columns, C, "C by columns")
        Hdot = (derived("H", q + h * qd) - derived("H", q - h * qd)).reshape(n, n) / (2 * h)
        N = Hdot - 2 * C
        assert np.max(np.abs(N + N.T)) <= 1e-7 * max(1.0, np.max(np.abs(C)))
