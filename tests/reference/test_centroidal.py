"""The generated centroidal momentum matrix A_G(q) and its drift A_G-dot(q, v) v against
Pinocchio building the same file with its own parser (tests/floating_reference.py), to 1e-12
relative on random states: A_G against ccrba, A_G v against its data.hg (the momentum about the
centre of mass), the drift against dccrba(q, v) v and computeCentroidalMomentumTimeVariation's
data.dhg at a = 0, and against central differences of A_G(q(t)) v along q(t) = q (+) v t (v
held: d/dt (A_G v) = A_G-dot v). Models: Solo12 and a random URDF tree on a free joint, a random
MJCF tree with ball joints on a fixed base (the functions come with the whole-body frames: a
tree's or a floating base's by default), TALOS full (slow, a few states; the build
test_floating's TALOS test shares within a session); a --params runtime build of the random
tree (the struct's parameters). A base-parameter build has none.
"""
from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

from conftest import rel_err
from floating_reference import PinocchioReference, states
from test_floating import FLAGS, build_case, write_case
from generator.emission.api import Build, functions_for

RTOL = 1e-12
STATES = 5
STEP, STEP_RTOL = 1e-5, 1e-8
CENTROIDAL = {"centroidal_momentum_matrix", "centroidal_momentum_drift"}


def fixed_tree(name, tmp_path_factory, compiled):
    """A fixed-base tree case (its leaves are its frames by default): (chain, Pinocchio
    reference, compiled arm)."""
    chain, pin_model, _ = write_case(name, tmp_path_factory.mktemp(name))
    assert not chain.floating and chain.selected_frames
    assert not CENTROIDAL & {f.name for f in functions_for(chain, Build.BASE)}
    return chain, PinocchioReference(pin_model), compiled(chain, extra_flags=FLAGS, forward_dynamics="ldlt")


@pytest.fixture(scope="module", params=["solo12", "urdf_tree8_4", "mjcf_fixed12_5"])
def built(request, tmp_path_factory, compiled):
    if request.param.startswith("mjcf_fixed"):
        return fixed_tree(request.param, tmp_path_factory, compiled)
    case = build_case(request.param, tmp_path_factory, compiled)
    return case.chain, case.reference, case.arm


def check(arm, ref, count, seed):
    model, data, layout = ref.model, ref.data, ref.layout
    for q, v, _, _ in states(layout, count, seed):
        A = arm.centroidal_momentum_matrix(q)
        assert A.shape == (6, layout.nv)
        theirs = pin.ccrba(model, data, layout.to_pinocchio(q), v).copy()
        assert rel_err(A, theirs) <= RTOL
        assert rel_err(A @ v, data.hg.vector) <= RTOL
        drift = arm.centroidal_momentum_drift(q, v)
        dA = pin.dccrba(model, data, layout.to_pinocchio(q), v)
        assert rel_err(drift, dA @ v) <= RTOL
        pin.computeCentroidalMomentumTimeVariation(model, data, layout.to_pinocchio(q), v, np.zeros(layout.nv))
        assert rel_err(drift, data.dhg.vector) <= RTOL
        along = lambda t: arm.centroidal_momentum_matrix(layout.integrate(q, v * t)) @ v
        central = (along(STEP) - along(-STEP)) / (2 * STEP)
        assert np.abs(drift - central).max() <= STEP_RTOL * max(1.0, np.abs(central).max())


def test_centroidal_momentum_matches_pinocchio(built):
    chain, ref, arm = built
    assert CENTROIDAL <= set(arm.functions)
    check(arm, ref, STATES, chain.nv)


@pytest.mark.slow
def test_talos(tmp_path_factory, compiled):
    case = build_case("talos", tmp_path_factory, compiled)
    check(case.arm, case.reference, 2, 63)


def test_a_runtime_build_reads_the_struct(tmp_path_factory, compiled):
    """--params runtime: the momentum of the struct's parameters (the model's by default)."""
    chain, pin_model, _ = write_case("urdf_tree8_4", tmp_path_factory.mktemp("runtime"))
    arm = compiled(chain, params="runtime", extra_flags=FLAGS, forward_dynamics="ldlt")
    check(arm, PinocchioReference(pin_model), 3, 5)
