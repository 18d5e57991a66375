"""Generated C of floating bases and ball joints against Pinocchio and MuJoCo built from the
same file by their own parsers (tests/floating_reference.py: a URDF on Pinocchio's free-flyer
root and with a free joint added to MuJoCo's compile; an MJCF by Pinocchio's MJCF parser and
MuJoCo itself, the conventions mapped: MuJoCo's w-first quaternions, its free joint's linear
velocity in the world frame and the omega x v of its qacc).

Models: Solo12 and HyQ (URDF, --floating-base; their joints' <dynamics> removed, as Pinocchio
has no friction; HyQ's placeholder base_link inertia, which no rigid body has, made the
isotropic one of its trace), random URDF trees of 8 and 40 (slow) bodies on a free joint
(random_tree: revolute, continuous, prismatic, spacers and fixed leaves inside), random MJCF
trees with ball joints (random_mjcf_tree: hinges with and without range, slides, balls,
anchors off the body origin, armature, welded bodies inside), on a free joint and on a fixed
base; TALOS full (50 DOF) in test_talos, slow. Forward dynamics by articulated bodies or by
LDL^T (METHOD), each on floating bases and ball joints.

* H, C qd, G, ID, FD, dynamics, T, V against Pinocchio and H, ID, FD against MuJoCo, to 1e-12
  relative (FD within max(1e-12, 10 eps cond H); C qd relative to |H| |qd|^2, the size of the
  terms it sums), on random states (unit quaternions uniform on SO(3));
* integrate against pin.integrate; a quaternion within 1e-6 of unit is normalised by integrate
  and taken as it is by the dynamics, one beyond refused with the status;
* dID and dFD against pin.computeRNEADerivatives / computeABADerivatives (d/dq along v-space
  increments) and against central differences on the manifold (q (+) dv by pin.integrate);
* rk4_step_linearized (the tangent space: A is 2nv x 2nv) against central differences of the
  generated rk4_step, the q rows measured by pin.difference;
* compare (the project's own engines) agrees.
The libraries are built at -O0 (the same IEEE operations as -O2, test_compare.SWEEP_FLAGS).
"""
from __future__ import annotations

import dataclasses
import re
from dataclasses import dataclass

import numpy as np
import pytest

from conftest import rel_err
from floating_reference import (Layout, MujocoMap, PinocchioReference, difference, manifold_central, mujoco_model,
                                pinocchio_model, rk4_manifold_step, states, stripped_urdf)
from generator.model.loaders import load_any_model
from generator.model.random_chain import random_mjcf_tree, random_tree
from generator.model.robots import erd_path
from generator.runtime.compiled import StatusError
from generator.verification.compare import DEFAULT_FD_COND_FACTOR, EPS, compare

FLAGS = ("-O0",)
STATES = 10
RTOL = 1e-12
FD_STEP, FD_RTOL = 1e-6, 1e-6
# example-robot-data's URDF and the overlay's settings: TALOS's grippers' mimic joints as joints
# of their own (Pinocchio's default), its written right angles kept as written (Pinocchio reads them so)
ROBOTS = {"solo12": ("solo_description/robots/solo12.urdf", ""),
          "hyq": ("hyq_description/robots/hyq_no_sensors.urdf", ""),
          "talos": ("talos_data/robots/talos_full_v2.urdf", 'mimic = "independent"\nexact_geometry = true\n')}
CASES = ["solo12", "hyq", "urdf_tree8_4", "mjcf_tree5_3", "mjcf_tree7_10", "mjcf_fixed12_5",
         pytest.param("mjcf_tree20_6", marks=pytest.mark.slow), pytest.param("urdf_tree40_7", marks=pytest.mark.slow)]
# Forward dynamics by articulated bodies where the model offers it, else (a prismatic joint below
# a joint that turns, the free one included: SpatialDynamics.forward_dynamics_methods) and on
# HyQ by LDL^T: both methods on floating bases and on ball joints
METHOD = {"hyq": "ldlt", "urdf_tree8_4": "ldlt", "mjcf_tree5_3": "ldlt", "mjcf_tree20_6": "ldlt", "urdf_tree40_7": "ldlt",
          "talos": "auto"}


def without_joint_dynamics(text: str) -> str:
    """The URDF without <dynamics> (damping, friction): Pinocchio's rnea and aba have none."""
    return re.sub(r"<dynamics\b[^>]*/>", "", text)


def rigid_inertias(text: str) -> str:
    """The URDF with every <inertia> that no rigid body has (principal moments breaking the
    triangle inequality, or not positive) replaced by the isotropic one of its trace."""
    def fix(match):
        values = {k: float(v) for k, v in re.findall(r'(i[xyz]{2})="([^"]*)"', match.group(0))}
        matrix = np.array([[values["ixx"], values["ixy"], values["ixz"]], [values["ixy"], values["iyy"], values["iyz"]],
                           [values["ixz"], values["iyz"], values["izz"]]])
        a, b, c = np.linalg.eigvalsh(matrix)
        if a > 0 and a + b >= c:
            return match.group(0)
        mean = repr(float(np.trace(matrix)) / 3)
        return f'<inertia ixx="{mean}" ixy="0" ixz="0" iyy="{mean}" iyz="0" izz="{mean}"/>'
    return re.sub(r"<inertia\b[^>]*/>", fix, text)


@dataclass
class Case:
    name: str
    chain: object
    reference: PinocchioReference
    mujoco: MujocoMap
    arm: object

    @property
    def layout(self) -> Layout:
        return self.reference.layout


def write_case(case: str, directory):
    """(ChainModel, Pinocchio model, MuJoCo model) of a case, from files written into `directory`."""
    if case in ROBOTS:
        file, settings = ROBOTS[case]
        urdf, gravity, root = directory / f"{case}.urdf", (0.0, 0.0, -9.81), "base_link"
        urdf.write_text(stripped_urdf(without_joint_dynamics(rigid_inertias(erd_path(file).read_text()))))
        (directory / f"{case}.toml").write_text(f'urdf = "{urdf.name}"\nname = "{case}"\nfloating_base = true\n'
                                                + settings)
        chain = load_any_model(directory / f"{case}.toml")
        return chain, pinocchio_model(urdf, gravity), mujoco_model(urdf, gravity, root=root)
    kind, n, seed = re.fullmatch(r"(urdf_tree|mjcf_tree|mjcf_fixed)(\d+)_(\d+)", case).groups()
    n, seed = int(n), int(seed)
    if kind == "urdf_tree":
        spec = dataclasses.replace(random_tree(n, seed), settings={})      # no rotors, no friction
        urdf = directory / "tree.urdf"
        urdf.write_text(stripped_urdf(spec.urdf))
        (directory / "tree.toml").write_text(spec.overlay_toml("tree.urdf", name=case, floating_base=True))
        chain = load_any_model(directory / "tree.toml")
        return chain, pinocchio_model(urdf, spec.gravity), mujoco_model(urdf, spec.gravity, root="base_link")
    spec = random_mjcf_tree(n, seed, floating=kind == "mjcf_tree")
    path = directory / f"{case}.xml"
    path.write_text(spec.mjcf)
    chain = load_any_model(path, name=case)
    return chain, pinocchio_model(path, spec.gravity), mujoco_model(path, spec.gravity)


def build_case(name: str, tmp_path_factory, compiled) -> Case:
    chain, pin_model, mj_model = write_case(name, tmp_path_factory.mktemp(name))
    reference = PinocchioReference(pin_model)
    names = [pin_model.names[i] for i in range(1, pin_model.njoints)]
    assert [j.name for j in chain.joints] == names
    assert (chain.nq, chain.nv) == (reference.layout.nq, reference.layout.nv)
    assert chain.floating == (reference.layout.kinds[0] == "free")
    return Case(name, chain, reference, MujocoMap(mj_model, reference.layout, names),
                compiled(chain, extra_flags=FLAGS, forward_dynamics=METHOD.get(name, "aba")))


@pytest.fixture(scope="module", params=CASES)
def case(request, tmp_path_factory, compiled):
    return build_case(request.param, tmp_path_factory, compiled)


def fd_bound(case, q) -> float:
    return max(RTOL, DEFAULT_FD_COND_FACTOR * EPS["double"] * np.linalg.cond(case.reference.mass_matrix(q)))


def test_every_function_matches_pinocchio_and_mujoco(case):
    arm, ref, mj = case.arm, case.reference, case.mujoco
    for q, v, a, tau in states(case.layout, STATES, case.chain.nv):
        H = ref.mass_matrix(q)
        G = ref.gravity(q)
        assert rel_err(arm.mass_matrix(q), H) <= RTOL
        assert rel_err(arm.mass_matrix(q), mj.mass_matrix(q)) <= RTOL
        assert rel_err(arm.gravity(q), G) <= RTOL
        # C qd against the size of the terms it sums, |H|_inf |qd|_inf^2 (magnitudes.py's
        # "velocity" scale): HyQ's cancel to a tenth of it
        c, scale = ref.coriolis(q, v), np.abs(H).sum(axis=1).max() * np.abs(v).max() ** 2
        for got in (arm.coriolis(q, v), arm.dynamics(q, v)[1]):
            assert np.abs(got - c).max() <= RTOL * max(1.0, np.abs(c).max(), scale)
        assert rel_err(arm.dynamics(q, v)[0], H) <= RTOL and rel_err(arm.dynamics(q, v)[2], G) <= RTOL
        tau_id = arm.inverse_dynamics(q, v, a)
        assert rel_err(tau_id, ref.inverse_dynamics(q, v, a)) <= RTOL
        assert rel_err(tau_id, mj.inverse_dynamics(q, v, a)) <= RTOL
        bound = fd_bound(case, q)
        qdd = arm.forward_dynamics(q, v, tau)
        assert rel_err(qdd, ref.forward_dynamics(q, v, tau)) <= bound
        assert rel_err(qdd, mj.forward_dynamics(q, v, tau)) <= bound
        assert abs(arm.kinetic_energy(q, v) - ref.kinetic_energy(q, v)) <= RTOL * max(1, ref.kinetic_energy(q, v))
        assert abs(arm.potential_energy(q) - ref.potential_energy(q)) <= RTOL * max(1, abs(ref.potential_energy(q)))


def _unnormalised(layout: Layout, q, factor: float):
    """q with every quaternion scaled by `factor`."""
    out = np.array(q, float)
    for kind, at in zip(layout.kinds, layout.idx_q):
        if kind in ("free", "ball"):
            start = at + (3 if kind == "free" else 0)
            out[start:start + 4] *= factor
    return out


def integrate_error(layout: Layout, got, expected) -> float:
    """max |got - expected| over q's entries, a continuous joint's angle modulo 2 pi (Pinocchio
    keeps it as (cos, sin)), relative to max(1, |q|)."""
    error = np.asarray(got, float) - expected
    circles = [at for kind, at in zip(layout.kinds, layout.idx_q) if kind == "circle"]
    error[circles] = (error[circles] + np.pi) % (2 * np.pi) - np.pi
    return float(np.abs(error).max() / max(1.0, np.abs(expected).max()))


def test_integrate_against_pinocchio(case):
    arm, layout = case.arm, case.layout
    for q, v, _, _ in states(layout, STATES, 21):
        for dt in (1e-3, 0.5):
            (q_next,) = arm.integrate(q, v, dt)
            assert integrate_error(layout, q_next, layout.integrate(q, v * dt)) <= 1e-14
    if layout.nq == layout.nv:
        return
    q, v, _, _ = next(states(layout, 1, 22))
    # a quaternion within 1e-6 of unit: integrate normalises it first; the dynamics take it as
    # it is (accepted, not normalised: its rotation is off by the quaternion's |norm - 1|)
    near = _unnormalised(layout, q, 1 + 5e-7)
    assert integrate_error(layout, arm.integrate(near, v, 1e-3)[0], layout.integrate(q, v * 1e-3)) <= 1e-14
    assert rel_err(arm.forward_dynamics(near, v, v), case.reference.forward_dynamics(q, v, v)) <= 1e-5
    # one beyond it is refused with the status, not used
    far = _unnormalised(layout, q, 1 + 2e-6)
    for call in (lambda: arm.integrate(far, v, 1e-3), lambda: arm.forward_dynamics(far, v, v)):
        with pytest.raises(StatusError) as info:
            call()
        assert "QUATERNION" in str(info.value).upper()


def test_derivatives_against_pinocchio(case):
    arm, ref = case.arm, case.reference
    for q, v, a, tau in states(case.layout, STATES // 2, 31):
        for got, theirs in zip(arm.inverse_dynamics_derivatives(q, v, a), ref.inverse_dynamics_derivatives(q, v, a)):
            assert rel_err(got, theirs) <= RTOL
        bound = fd_bound(case, q)
        for got, theirs in zip(arm.forward_dynamics_derivatives(q, v, tau), ref.forward_dynamics_derivatives(q, v, tau)):
            assert rel_err(got, theirs) <= bound


def test_derivatives_against_central_differences_on_the_manifold(case):
    arm, layout, nv = case.arm, case.layout, case.layout.nv
    for q, v, a, tau in states(layout, 2, 41):
        dq, dv = arm.inverse_dynamics_derivatives(q, v, a)
        assert rel_err(dq, manifold_central(lambda x: arm.inverse_dynamics(x, v, a), layout.integrate, q, nv, FD_STEP)) <= FD_RTOL
        assert rel_err(dv, manifold_central(lambda x: arm.inverse_dynamics(q, x, a), np.add, v, nv, FD_STEP)) <= FD_RTOL
        _, fq, fv, ftau = arm.forward_dynamics_derivatives(q, v, tau)
        assert rel_err(fq, manifold_central(lambda x: arm.forward_dynamics(x, v, tau), layout.integrate, q, nv, FD_STEP)) <= FD_RTOL
        assert rel_err(fv, manifold_central(lambda x: arm.forward_dynamics(q, x, tau), np.add, v, nv, FD_STEP)) <= FD_RTOL
        assert rel_err(ftau, manifold_central(lambda x: arm.forward_dynamics(q, v, x), np.add, tau, nv, FD_STEP)) <= FD_RTOL


def rk4_step(arm, h, q, v, tau):
    """The generated rk4_step, tau held over the step: (q, v) after it."""
    _, qs, vs = arm.simulate(h, h, lambda t, q_, v_: tau, q, v)
    return qs[1], vs[1]


def test_linearised_step_in_the_tangent_space(case):
    """A and B of rk4_step_linearized against central differences of rk4_step: the state moved
    by (dq, dv) as (q (+) dq, v + dv), the step's q compared by pin.difference at q_next."""
    arm, layout, nv, h = case.arm, case.layout, case.layout.nv, 1e-3
    for q, v, _, tau in states(layout, 2, 51):
        tau = tau / 10
        q_next, v_next, A, B = arm.rk4_step_linearized(0.0, h, q, v, tau)
        stepped_q, stepped_v = rk4_step(arm, h, q, v, tau)
        assert np.abs(difference(layout, stepped_q, q_next)).max() <= 1e-14 * max(1, np.abs(q).max())
        assert rel_err(v_next, stepped_v) <= 1e-14
        assert A.shape == (2 * nv, 2 * nv) and B.shape == (2 * nv, nv)

        def tangent(qv):
            return np.concatenate([difference(layout, q_next, qv[0]), qv[1] - v_next])

        def moved(x):
            return tangent(rk4_step(arm, h, layout.integrate(q, x[:nv]), v + x[nv:], tau))

        fd_a = manifold_central(moved, np.add, np.zeros(2 * nv), 2 * nv, 1e-5)
        fd_b = manifold_central(lambda u: tangent(rk4_step(arm, h, q, v, u)), np.add, tau, nv, 1e-5)
        assert np.abs(A - fd_a).max() <= 1e-7 * np.abs(fd_a).max()
        assert np.abs(B - fd_b).max() <= 1e-7 * np.abs(fd_b).max()


def test_compare_agrees(case):
    """The project's own comparison (its Pinocchio and MuJoCo engines) on the same build."""
    report = compare(case.chain, states=STATES, seed=case.chain.nv, arm=case.arm, trajectory=False)
    assert report.ok, "\n" + report.table()


@pytest.mark.slow
def test_talos(tmp_path_factory, compiled):
    """TALOS full, 50 DOF (its generation with every function takes minutes: one build, a few
    functions): H, ID, FD against Pinocchio and MuJoCo, integrate, dID against Pinocchio, and
    one second of free fall with the generated rk4_step against RK4 on Pinocchio's aba and
    pin.integrate, to 1e-9."""
    case = build_case("talos", tmp_path_factory, compiled)
    arm, ref, mj, layout = case.arm, case.reference, case.mujoco, case.layout
    assert (layout.nq, layout.nv) == (51, 50)
    for q, v, a, tau in states(layout, 3, 61):
        assert rel_err(arm.mass_matrix(q), ref.mass_matrix(q)) <= RTOL
        assert rel_err(arm.mass_matrix(q), mj.mass_matrix(q)) <= RTOL
        assert rel_err(arm.inverse_dynamics(q, v, a), ref.inverse_dynamics(q, v, a)) <= RTOL
        assert rel_err(arm.inverse_dynamics(q, v, a), mj.inverse_dynamics(q, v, a)) <= RTOL
        qdd = arm.forward_dynamics(q, v, tau)
        assert rel_err(qdd, ref.forward_dynamics(q, v, tau)) <= fd_bound(case, q)
        assert rel_err(qdd, mj.forward_dynamics(q, v, tau)) <= fd_bound(case, q)
        assert integrate_error(layout, arm.integrate(q, v, 1e-2)[0], layout.integrate(q, v * 1e-2)) <= 1e-14
    q, v, a, _ = next(states(layout, 1, 62))
    for got, theirs in zip(arm.inverse_dynamics_derivatives(q, v, a), ref.inverse_dynamics_derivatives(q, v, a)):
        assert rel_err(got, theirs) <= RTOL
    q[:3], v = (0.0, 0.0, 1.0), v / 3             # (joint rates within a third of the states')
    h, steps, zero = 1e-3, 1000, np.zeros(layout.nv)
    _, qs, vs = arm.simulate(steps * h, h, lambda t, q_, v_: zero, q, v)
    for k in range(1, steps + 1):
        q, v = rk4_manifold_step(ref, h, q, v, zero)
        assert np.abs(difference(layout, q, qs[k])).max() <= 1e-9
        assert np.abs(vs[k] - v).max() <= 1e-9 * max(1.0, np.abs(v).max())
