"""Which forward dynamics `auto` derives for a tree (derivation/recipes.py, _ldlt_within_auto):
the LDL^T of H as long as its factorisation (tree.factor_fill) costs no more than a serial
chain's of SpatialDynamics.auto_ldlt_max_dof joints, so a tree of short branches beyond that
many joints keeps it (TALOS fixed, 44 joints), next to the articulated-body algorithm, and
each variant's accelerations are Pinocchio's aba; a serial chain past the limit gets the
articulated-body algorithm alone, as before."""
from __future__ import annotations

import dataclasses
import math

import numpy as np
import pinocchio as pin
import pytest
from test_tree_recursions import random_tree

from generator.derivation.arrays import array_symbols
from generator.derivation.numeric_tape import numpy_function
from generator.derivation.recipes import Context, FORWARD_DYNAMICS_NOTES, _forward_dynamics
from generator.derivation.spatial.dynamics import SpatialDynamics
from generator.derivation.tape import Tape
from generator.derivation.tree import factor_fill
from generator.verification.engines.pinocchio_engine import build_chain_model

RTOL = 1e-11
LIMIT = SpatialDynamics.auto_ldlt_max_dof
# eleven two-joint branches on the base: 22 joints, a factorisation of 11 multiply-adds
STAR = tuple(p for leg in range(11) for p in (-1, 2 * leg))


def revolute(model):
    """The tree with every joint revolute (so the articulated-body algorithm is offered)."""
    return dataclasses.replace(model, joints=tuple(dataclasses.replace(j, type="revolute") for j in model.joints))


def auto_variants(model):
    """(the tape, q, qd, tau, the variants auto derives: [(note, qdd)])."""
    n, tape = model.n, Tape()
    q, qd, qdd, tau = (array_symbols(name, n) for name in ("q", "qd", "qdd", "tau"))
    d = SpatialDynamics(tape, model, q, qd, qdd)
    ctx = Context(tau=tau, precision="double", forward_dynamics="auto", unrolled_max_dof=LIMIT, sizes=None)
    return tape, q, qd, tau, [(v.note, v.values["qdd"]) for v in _forward_dynamics(d, ctx)]


def test_a_tree_of_short_branches_beyond_the_limit_derives_both_and_both_are_pinocchios():
    model = revolute(random_tree(STAR, 3))
    assert model.n > LIMIT and factor_fill(STAR) <= factor_fill(tuple(range(-1, LIMIT - 1)))
    tape, q, qd, tau, variants = auto_variants(model)
    assert [note for note, _ in variants] == [FORWARD_DYNAMICS_NOTES["ldlt"], FORWARD_DYNAMICS_NOTES["aba"]]
    run = numpy_function(tape, ("q", "qd", "tau"), [x for _, qdd in variants for x in qdd])
    pinocchio = build_chain_model(model)
    data = pinocchio.createData()
    rng = np.random.default_rng(0)
    for _ in range(2):
        angles, v, t = rng.uniform(-math.pi, math.pi, model.n), rng.uniform(-3, 3, model.n), rng.uniform(-20, 20, model.n)
        ours = run(*(x.reshape(-1, 1) for x in (angles, v, t)))[:, 0].reshape(2, model.n)
        theirs = pin.aba(pinocchio, data, angles, v, t)
        for qdd in ours:
            np.testing.assert_allclose(qdd, theirs, rtol=RTOL, atol=RTOL * np.max(np.abs(theirs)))


@pytest.mark.parametrize("n, notes", [(LIMIT, ("ldlt", "aba")), (LIMIT + 1, ("aba",))])
def test_a_serial_chain_keeps_the_joint_count_limit(n, notes):
    model = revolute(random_tree(tuple(range(-1, n - 1)), 4))
    *_, variants = auto_variants(model)
    assert [note for note, _ in variants] == [FORWARD_DYNAMICS_NOTES[m] for m in notes]
