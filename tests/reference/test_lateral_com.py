"""The planar arm's lateral centre of mass (a link's com_y, TOML com = [x, y], standard
parameter MY): the model format, the base set, the generated C against Pinocchio, runtime and
base builds, and identification.

The base count is checked against Pinocchio alone (held out: nothing of ours builds its
columns): computeJointTorqueRegressor of the arm plus the joint columns (qdd_i for the
armature, qd_i and sign(qd_i) for friction), stacked over random states, has numeric rank
6n - 1, which is our base regressor's column count, and our base columns span the same space.
"""
from __future__ import annotations

import dataclasses

import numpy as np
import pinocchio as pin
import pytest

from conftest import random_model, rel_err, with_joint_models
from generator.derivation.base_parameters import base_parameters, regressor_function
from generator.derivation.planar_view import planar_view
from generator.model.planar_loader import as_chain, chain_from_planar
from generator.verification.engines import MujocoArm, PinocchioArm
from generator.errors import ModelError
from generator.tools.identification import Log, identify
from generator.model.planar import Link, model_from_dict, uniform_model
from generator.emission.render import generate
from generator.model.standard_parameters import standard_parameters, standard_values

TOL = 1e-12


def lateral(model, seed: int):
    """`model` with every CoM moved off its link's line, to either side, by a tenth to a third
    of the link."""
    rng = np.random.default_rng(seed)
    links = tuple(dataclasses.replace(l, com_y=float(rng.choice((-1, 1)) * rng.uniform(0.1, 1 / 3) * l.length))
                  for l in model.links)
    return dataclasses.replace(model, name=f"{model.name}_lat", links=links)


def arm_with_offsets(n: int, seed: int, smoothing: bool = False):
    return lateral(with_joint_models(random_model(n, seed=seed), seed=seed, smoothing=smoothing), seed)


def states(n, count, seed):
    rng = np.random.default_rng(seed)
    return [rng.uniform(-r, r, (count, n)) for r in (np.pi, 3.0, 10.0)]


# -- the model format --

def test_com_is_a_number_or_a_pair():
    base = {"name": "arm", "link": [{"length": 1.0, "mass": 2.0, "com": [0.4, -0.05]},
                                    {"length": 0.5, "mass": 1.0, "com": 0.2}, {"length": 0.5, "mass": 1.0}]}
    model = model_from_dict(base)
    assert [(l.com, l.com_y) for l in model.links] == [(0.4, -0.05), (0.2, 0.0), (0.25, 0.0)]
    assert model_from_dict(model.to_dict()) == model
    # an arm without offsets keeps its digest: no com_y is written for it
    plain = uniform_model(3)
    assert all("com_y" not in l and not isinstance(l["com"], list) for l in plain.to_dict()["link"])
    assert Link(length=1.0, mass=2.0, com=0.5, inertia=0.1).com_y == 0.0


@pytest.mark.parametrize("com, message", [
    ([0.4], "link 1 com must be a number .* or a list \\[x, y\\] of 2"),
    ([0.4, 0.1, 0.0], "link 1 com must be a number"),
    ([0.4, "a"], "link 1 com y must be a number"),
    ([0.4, 1e-20], "link 1 com y = 1e-20 is below"),
    ([float("inf"), 0.0], "link 1 com x must be a finite number"),
    ([0.4, 2e9], "link 1 com y = 2000000000.0 is beyond"),
])
def test_bad_com_pairs_are_refused_naming_the_link(com, message):
    with pytest.raises(ModelError, match=message):
        model_from_dict({"name": "arm", "link": [{"length": 1.0, "mass": 2.0, "com": com}]})


def test_com_y_is_written_as_a_pair_in_the_file():
    with pytest.raises(ModelError, match="unknown key 'com_y' in link 1; did you mean 'com'"):
        model_from_dict({"name": "arm", "link": [{"length": 1.0, "mass": 2.0, "com_y": 0.1}]})


def test_a_lateral_offset_alone_makes_the_last_joint_move_something():
    model = model_from_dict({"name": "arm", "link": [{"length": 1.0, "mass": 2.0, "com": [0.0, 0.1],
                                                      "inertia": 0.0}]})
    theta = dict(zip((s.name for s in standard_parameters(as_chain(model))), standard_values(as_chain(model))))
    assert theta["ZZ1"] == pytest.approx(2.0 * 0.1 ** 2, rel=1e-15)
    with pytest.raises(ModelError, match="com = 0 and inertia = 0"):
        model_from_dict({"name": "arm", "link": [{"length": 1.0, "mass": 2.0, "com": [0.0, 0.0], "inertia": 0.0}]})


def test_the_chain_of_the_arm_carries_the_offset_and_converts_back():
    model = arm_with_offsets(3, seed=1)
    chain = chain_from_planar(model)
    assert [j.body.com[1] for j in chain.joints] == [l.com_y for l in model.links]
    back = planar_view(chain)
    assert back is not None and back.links == model.links


def test_the_standard_values_and_the_header_show_the_offset():
    model = arm_with_offsets(2, seed=2)
    theta = dict(zip((s.name for s in standard_parameters(as_chain(model))), standard_values(as_chain(model))))
    link = model.links[1]
    assert theta["MY2"] == link.mass * link.com_y
    assert theta["ZZ2"] == pytest.approx(link.inertia + link.mass * (link.com ** 2 + link.com_y ** 2), rel=1e-15)
    header = generate(model).files[f"{model.name}.h"]
    assert f"and {link.com_y} m off the link's line" in header


# -- the base set, held out against Pinocchio --

def pinocchio_arm(model) -> pin.Model:
    """The planar arm built with Pinocchio's own API, held out from the project's engine adapter:
    n RZ joints, joint i+1 at (length_i, 0, 0) of link i, CoM (com, com_y, 0)."""
    pm, parent, placement = pin.Model(), 0, pin.SE3.Identity()
    for i, link in enumerate(model.links, start=1):
        joint = pm.addJoint(parent, pin.JointModelRZ(), placement, f"joint{i}")
        side = link.inertia / 2 + 1e-9             # x and y never act in the plane
        pm.appendBodyToJoint(joint, pin.Inertia(link.mass, np.array([link.com, link.com_y, 0.0]),
                                                np.diag([side, side, link.inertia])), pin.SE3.Identity())
        placement, parent = pin.SE3(np.eye(3), np.array([link.length, 0.0, 0.0])), joint
    pm.gravity = pin.Motion(np.array(model.gravity, dtype=float), np.zeros(3))
    return pm


def pinocchio_stacked(model, count: int, seed: int) -> np.ndarray:
    """Pinocchio's joint-torque regressor with the armature and friction columns, stacked."""
    pm = pinocchio_arm(model)
    pd = pm.createData()
    n, rows = model.n, []
    for q, qd, qdd in zip(*states(n, count, seed)):
        bodies = np.reshape(pin.computeJointTorqueRegressor(pm, pd, q, qd, qdd), (n, -1))
        rows.append(np.hstack([bodies, np.diag(qdd), np.diag(qd), np.diag(np.sign(qd))]))
    return np.vstack(rows)


def numeric_rank(W, tol=1e-9) -> int:
    norms = np.linalg.norm(W, axis=0)
    W = W[:, norms > 1e-12 * norms.max()] / norms[norms > 1e-12 * norms.max()]
    s = np.linalg.svd(W, compute_uv=False)
    return int(np.sum(s > tol * s[0]))


@pytest.mark.parametrize("n", range(1, 7))
def test_identifiable_count_is_pinocchios_rank_6n_minus_1(n):
    model = arm_with_offsets(n, seed=60 + n)
    basis = base_parameters(as_chain(model))
    count = 40 + 10 * n
    W_pin = pinocchio_stacked(model, count, seed=n)
    q, qd, qdd = states(n, count, seed=n)
    W_ours = regressor_function(as_chain(model), basis.independent)(q, qd, qdd).reshape(-1, basis.b)
    assert numeric_rank(W_pin) == 6 * n - 1 == basis.b
    assert numeric_rank(W_ours) == basis.b
    assert numeric_rank(np.hstack([W_pin, W_ours])) == 6 * n - 1      # one column space
    kinds = [basis.standard[k].kind for k in basis.independent]
    assert kinds.count("MY") == n


# -- the generated C against Pinocchio and MuJoCo --

@pytest.mark.parametrize("model", [arm_with_offsets(1, 3), arm_with_offsets(3, 4, smoothing=True),
                                   arm_with_offsets(7, 5), lateral(random_model(12, seed=6), 6)],
                         ids=lambda m: m.name)
def test_generated_dynamics_match_pinocchio(compiled, model):
    arm, ref, mj = compiled(model), PinocchioArm(model), MujocoArm(model)
    for q, qd, qdd in zip(*states(model.n, 30, seed=8)):
        H = ref.mass_matrix(q)
        assert rel_err(arm.mass_matrix(q), H) <= TOL
        assert rel_err(arm.coriolis_matrix(q, qd), ref.coriolis_matrix(q, qd)) <= TOL
        assert rel_err(arm.coriolis(q, qd), ref.coriolis(q, qd)) <= TOL
        assert rel_err(arm.gravity(q), ref.gravity(q)) <= TOL
        tau = ref.inverse_dynamics(q, qd, qdd)
        assert rel_err(arm.inverse_dynamics(q, qd, qdd), tau) <= TOL
        assert rel_err(arm.inverse_dynamics(q, qd, qdd), mj.inverse_dynamics(q, qd, qdd)) <= 1e-10
        assert rel_err(arm.forward_dynamics(q, qd, tau), qdd) <= TOL * np.linalg.cond(H)
        assert arm.kinetic_energy(q, qd) == pytest.approx(ref.kinetic_energy(q, qd), rel=1e-12)
        assert arm.potential_energy(q) == pytest.approx(ref.potential_energy(q), rel=1e-12, abs=1e-12)
        assert rel_err(arm.regressor(q, qd, qdd), ref.regressor(q, qd, qdd)) <= TOL
        for got, want in zip(arm.inverse_dynamics_derivatives(q, qd, qdd),
                             ref.inverse_dynamics_derivatives(q, qd, qdd)):
            assert rel_err(got, want) <= 1e-11


@pytest.mark.slow
def test_loop_forms_beyond_the_unrolled_size_match_pinocchio(compiled):
    """Beyond 20 links H, C and the derivatives come from templates/kernels.j2's loops."""
    model = lateral(random_model(25, seed=25), 25)
    arm, ref = compiled(model), PinocchioArm(model)
    for q, qd, qdd in zip(*states(model.n, 10, seed=1)):
        assert rel_err(arm.mass_matrix(q), ref.mass_matrix(q)) <= TOL
        assert rel_err(arm.coriolis_matrix(q, qd), ref.coriolis_matrix(q, qd)) <= TOL
        tau = ref.inverse_dynamics(q, qd, qdd)
        assert rel_err(arm.inverse_dynamics(q, qd, qdd), tau) <= TOL
        assert rel_err(arm.forward_dynamics(q, qd, tau), qdd) <= TOL * np.linalg.cond(ref.mass_matrix(q))
        for got, want in zip(arm.inverse_dynamics_derivatives(q, qd, qdd),
                             ref.inverse_dynamics_derivatives(q, qd, qdd)):
            assert rel_err(got, want) <= 1e-10


def test_runtime_build_reads_the_offset_from_the_struct(compiled):
    """A runtime build of an arm without offsets, given the parameters of one with them."""
    model = arm_with_offsets(4, seed=9)
    plain = dataclasses.replace(model, links=tuple(dataclasses.replace(l, com_y=0.0) for l in model.links))
    arm, ref = compiled(plain, params="runtime"), PinocchioArm(model)
    assert [f[0] for f in arm._params._fields_][-1] == "com_y"     # appended: the others keep their offsets
    assert list(arm._params.com_y) == [0.0] * 4
    arm.set_parameters(model)
    assert list(arm._params.com_y) == [l.com_y for l in model.links]
    for q, qd, qdd in zip(*states(model.n, 20, seed=2)):
        tau = ref.inverse_dynamics(q, qd, qdd)
        assert rel_err(arm.inverse_dynamics(q, qd, qdd), tau) <= TOL
        assert rel_err(arm.mass_matrix(q), ref.mass_matrix(q)) <= TOL
        assert rel_err(arm.forward_dynamics(q, qd, tau), qdd) <= TOL * np.linalg.cond(ref.mass_matrix(q))
    assert list(compiled(model, params="runtime")._params.com_y) == [l.com_y for l in model.links]


def test_base_build_has_the_standard_dynamics(compiled):
    model = arm_with_offsets(3, seed=10)
    base, ref = compiled(model, params="base"), PinocchioArm(model)
    for q, qd, qdd in zip(*states(model.n, 20, seed=3)):
        assert rel_err(base.inverse_dynamics(q, qd, qdd), ref.inverse_dynamics(q, qd, qdd)) <= TOL
        assert rel_err(base.mass_matrix(q), ref.mass_matrix(q)) <= TOL
        assert rel_err(base.gravity(q), ref.gravity(q)) <= TOL


# -- identification --

def test_identify_recovers_the_lateral_first_moments_from_a_simulated_log(compiled):
    """The arm driven by a multi-sine torque through the generated RK4; tau logged without
    noise: identify gives K theta_true, MY_i included, to the filter's accuracy."""
    model = arm_with_offsets(3, seed=11, smoothing=True)
    arm = compiled(model)
    rng = np.random.default_rng(4)
    amp, freq, phase = rng.uniform(2, 6, (3, model.n)), rng.uniform(0.2, 1.5, (3, model.n)), rng.uniform(0, 6, (3, model.n))

    def torque(t, q, qd):
        drive = np.sum(amp * np.sin(2 * np.pi * freq * t + phase), axis=0)
        return drive - 8.0 * q - 2.0 * qd + arm.gravity(q)     # stay near the start, excite every joint

    t, q, qd = arm.simulate(20.0, 1e-3, torque, np.zeros(model.n), np.zeros(model.n))
    tau = np.array([torque(*sample) for sample in zip(t, q, qd)])
    result = identify(as_chain(model), Log(t, q, qd, tau))
    basis = base_parameters(as_chain(model))
    truth = basis.values(standard_values(as_chain(model)))
    lateral_moments = [j for j, name in enumerate(basis.names) if name.startswith("MY")]
    assert len(lateral_moments) == model.n
    assert all(abs(truth[j]) > 0.01 for j in lateral_moments)
    error = np.abs(result.values - truth)
    assert np.all(error[lateral_moments] <= 1e-3 * np.abs(truth[lateral_moments]) + 1e-4), \
        dict(zip(basis.names, result.values - truth))
