"""Spatial chains from URDF: three independent models of each robot agree.

* Pinocchio built from the ChainModel that generator.model.urdf made of the file,
* Pinocchio's own URDF parser on the same file (buildReducedModel locking what the loader
  welded; continuous joints as (cos, sin)),
* MuJoCo compiled from the MJCF the engine writes from the ChainModel.

Robots: example-robot-data's Panda (tip panda_hand, fingers locked), UR5 (tip tool0),
Kinova (continuous joints) and xArm7 (rpy="1.5708 ...", snapped to pi/2, and <dynamics damping
friction>), 200 random states each; the Panda with its right angles rounded to 4 digits; random chains of 1-20 joints
(generator.model.random_chain) with an overlay's oblique gravity, rotors and friction.
Agreement: ||a - b|| <= 1e-12 max(1, ||b||); forward dynamics max(1e-12, 10 eps cond H).
Each engine is also checked against properties that do not need another engine.
"""
from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from conftest import rel_err, tree_model
from generator.verification.engines import MujocoArm, PinocchioArm
from generator.model.loaders import load_any_model
from generator.model.random_chain import random_chain
from generator.model.robots import erd_path
from generator.model.urdf import load_urdf

RTOL = 1e-12
EPS = np.finfo(float).eps

ROBOTS = {
    "panda": ("panda_description/urdf/panda.urdf", "panda_hand"),
    "ur5": ("ur_description/urdf/ur5_robot.urdf", "tool0"),
    "kinova": ("kinova_description/robots/kinova.urdf", "j2s6s200_end_effector"),
    "xarm7": ("xarm_description/urdf/xarm7.urdf", None),
}

QUANTITIES = {
    "H": lambda e, q, qd, qdd, tau: e.mass_matrix(q),
    "C qd": lambda e, q, qd, qdd, tau: e.coriolis(q, qd),
    "C": lambda e, q, qd, qdd, tau: e.coriolis_matrix(q, qd),
    "G": lambda e, q, qd, qdd, tau: e.gravity(q),
    "ID": lambda e, q, qd, qdd, tau: e.inverse_dynamics(q, qd, qdd),
    "FD": lambda e, q, qd, qdd, tau: e.forward_dynamics(q, qd, tau),
    "T": lambda e, q, qd, qdd, tau: e.kinetic_energy(q, qd),
    "V": lambda e, q, qd, qdd, tau: e.potential_energy(q),
    "tip pose": lambda e, q, qd, qdd, tau: e.forward_kinematics(q),
    "joint origins": lambda e, q, qd, qdd, tau: e.joint_origins(q),
    "J": lambda e, q, qd, qdd, tau: e.tip_jacobian(q),
}

WORST: dict[str, float] = {}


@pytest.fixture(scope="module", autouse=True)
def _report_worst():
    yield
    for key, value in sorted(WORST.items()):
        print(f"\n  worst relative disagreement {key}: {value:.1e}", end="")



def states(n: int, count: int, seed: int):
    rng = np.random.default_rng(seed)
    for _ in range(count):
        yield (rng.uniform(-np.pi, np.pi, n), rng.uniform(-3, 3, n), rng.uniform(-10, 10, n),
               rng.uniform(-20, 20, n))


# a branched tree has no one tip (generator/emission/api.py): its engines are not asked for one
TREE_QUANTITIES = {k: v for k, v in QUANTITIES.items() if k not in ("tip pose", "J")}


def assert_engines_agree(reference, others: dict, n: int, count: int, seed: int, label: str,
                         quantities=QUANTITIES):
    for q, qd, qdd, tau in states(n, count, seed):
        cond = np.linalg.cond(reference.mass_matrix(q))
        for what, f in quantities.items():
            expected = f(reference, q, qd, qdd, tau)
            tol = max(RTOL, 10 * EPS * cond) if what == "FD" else RTOL
            for name, engine in others.items():
                err = rel_err(f(engine, q, qd, qdd, tau), expected)
                key = f"{label} {name} {what}"
                WORST[key] = max(WORST.get(key, 0.0), err)
                assert err <= tol, f"{key}: {err:.2e} > {tol:.1e} at q={q!r}"


@pytest.fixture(scope="module", params=sorted(ROBOTS))
def robot(request):
    relative, tip = ROBOTS[request.param]
    path = erd_path(relative)
    chain = load_urdf(path, tip=tip)
    return request.param, path, chain


def test_example_robots_three_engines_agree(robot):
    name, path, chain = robot
    reference = PinocchioArm(chain)
    others = {"pin-urdf": PinocchioArm.from_urdf(path, chain), "mujoco": MujocoArm(chain)}
    assert_engines_agree(reference, others, chain.n, 200, 1, name)


def test_panda_with_right_angles_rounded_to_4_digits_is_the_panda(tmp_path):
    """A hand-written URDF's 1.5708 and 3.1416: the loader reads the Panda (same joints, same
    generated-code geometry), and Pinocchio's own parser, given the snapped file, agrees with it
    (reading the file's 1.5708 literally it would differ by 4e-6)."""
    original = erd_path(ROBOTS["panda"][0])
    text = original.read_text().replace("1.5707963267948966", "1.5708").replace("3.141592653589793", "3.1416")
    (tmp_path / "panda.urdf").write_text(text)
    rounded = load_urdf(tmp_path / "panda.urdf", tip="panda_hand")
    panda = load_urdf(original, tip="panda_hand")
    assert rounded.joints == panda.joints and rounded.tip == panda.tip
    assert len(rounded.snapped) == 6 and max(s.change for s in rounded.snapped) == pytest.approx(3.6732e-6, rel=1e-4)
    others = {"pin-urdf": PinocchioArm.from_urdf(tmp_path / "panda.urdf", rounded), "mujoco": MujocoArm(rounded)}
    assert_engines_agree(PinocchioArm(panda), others, 7, 50, 3, "panda rounded")


def test_damped_xarm7_default_step_is_stable():
    """The xArm7's URDF damping (2 N m s/rad on a light wrist) makes RK4 at 1 ms diverge; the
    default case's step (paper_case.stable_step) keeps the released-brakes run finite, and the
    engines' friction is the URDF's: tau - rigid-body tau = damping qd + friction sign(qd)."""
    from generator.verification.paper_case import default_case
    chain = load_urdf(erd_path(ROBOTS["xarm7"][0]))
    engine = PinocchioArm(chain)
    case = default_case(chain)
    assert case.step == 1e-4 and case.amplitude == 0
    zero, torque = np.zeros(7), case.torque(7)
    with np.errstate(all="ignore"):
        _, q_1ms, _ = engine.simulate(0.02, 1e-3, torque, zero, zero)
    assert not np.all(np.abs(q_1ms) < 10)
    _, q, qd = engine.simulate(0.2, case.step, torque, zero, zero)
    assert np.all(np.isfinite(q)) and np.abs(q).max() < 1 and np.abs(qd).max() < 10
    damping = np.array([10, 10, 5, 5, 5, 2, 2.0])
    rigid = PinocchioArm(replace(chain, joints=tuple(replace(j, viscous_friction=0.0, coulomb_friction=0.0)
                                                     for j in chain.joints)))
    for q, qd, qdd, _ in states(7, 5, 4):
        assert rel_err(engine.inverse_dynamics(q, qd, qdd) - rigid.inverse_dynamics(q, qd, qdd),
                       damping * qd + np.sign(qd)) <= 1e-12


def test_example_robots_chain_shape():
    """What the files say, read off by hand from them."""
    panda = load_urdf(erd_path(ROBOTS["panda"][0]), tip="panda_hand")
    assert [j.name for j in panda.joints] == [f"panda_joint{i}" for i in range(1, 8)]
    assert any("panda_finger_joint1" in note and "panda_finger_joint2" in note for note in panda.notes)
    # hand 0.73 kg and two 0.015 kg fingers welded to link 7 (0.735522 kg)
    assert panda.joints[-1].body.mass == pytest.approx(0.735522 + 0.73 + 0.03, rel=1e-15)
    ur5 = load_urdf(erd_path(ROBOTS["ur5"][0]), tip="tool0")
    assert ur5.n == 6 and ur5.base_link == "world" and ur5.tip_link == "tool0"
    kinova = load_urdf(erd_path(ROBOTS["kinova"][0]), tip="j2s6s200_end_effector")
    assert [j.continuous for j in kinova.joints] == [True, False, False, True, False, True]
    assert all(j.lower is None for j in kinova.joints if j.continuous)


def test_panda_tip_pose_at_zero_by_hand():
    """At q = 0 the Panda's hand is 0.088 m forward and 0.333 + 0.316 + 0.384 - 0.107 m up,
    turned -pi/4 about the downward z (the URDF's origins added up by hand)."""
    chain = load_urdf(erd_path(ROBOTS["panda"][0]), tip="panda_hand")
    for engine in (PinocchioArm(chain), MujocoArm(chain)):
        pose = engine.forward_kinematics(np.zeros(7))
        assert np.allclose(pose[:3, 3], [0.088, 0.0, 0.333 + 0.316 + 0.384 - 0.107], atol=1e-15)
        c = np.sqrt(0.5)
        assert np.allclose(pose[:3, :3], [[c, c, 0], [c, -c, 0], [0, 0, -1]], atol=1e-15)


RANDOM_CASES = [(1, 1), (1, 2), (2, 3), (3, 4), (4, 5), (5, 6), (6, 7), (7, 8), (9, 9), (12, 10),
                (15, 11), (20, 12), (20, 13)]


@pytest.mark.parametrize("n,seed", RANDOM_CASES, ids=[f"n{n}-s{s}" for n, s in RANDOM_CASES])
def test_random_chains_three_engines_agree(tmp_path, n, seed):
    spec = random_chain(n, seed)
    (tmp_path / "chain.urdf").write_text(spec.urdf)
    (tmp_path / "chain.toml").write_text(spec.overlay_toml("chain.urdf"))
    chain = load_any_model(tmp_path / "chain.toml")
    assert chain.n == n and chain.gravity == spec.gravity
    assert any(j.armature > 0 for j in chain.joints) == bool(spec.settings)
    reference = PinocchioArm(chain)
    others = {"pin-urdf": PinocchioArm.from_urdf(tmp_path / "chain.urdf", chain), "mujoco": MujocoArm(chain)}
    assert_engines_agree(reference, others, n, 20, seed, "random")


def _properties(engine, n: int, seed: int):
    """Checks of one engine against calculus, not against another engine."""
    h = 1e-6
    for q, qd, qdd, tau in states(n, 5, seed):
        H = engine.mass_matrix(q)
        assert np.array_equal(H, H.T) and np.all(np.linalg.eigvalsh(H) > 0)
        C = engine.coriolis_matrix(q, qd)
        assert rel_err(C @ qd, engine.coriolis(q, qd)) <= 1e-12
        # dH/dt - 2C is skew-symmetric; dH/dt by central differences along qd
        Hdot = (engine.mass_matrix(q + h * qd) - engine.mass_matrix(q - h * qd)) / (2 * h)
        N = Hdot - 2 * C
        assert np.abs(N + N.T).max() <= 1e-6 * max(1.0, np.abs(Hdot).max())
        assert engine.kinetic_energy(q, qd) == pytest.approx(qd @ H @ qd / 2, rel=1e-12)
        # G = dV/dq and the Jacobian's linear rows = d(tip position)/dq, by central differences
        eye = np.eye(n)
        dV = [(engine.potential_energy(q + h * e) - engine.potential_energy(q - h * e)) / (2 * h) for e in eye]
        assert rel_err(dV, engine.gravity(q)) <= 1e-7
        dp = np.array([(engine.forward_kinematics(q + h * e)[:3, 3] - engine.forward_kinematics(q - h * e)[:3, 3])
                       / (2 * h) for e in eye]).T
        assert rel_err(dp, engine.tip_jacobian(q)[:3]) <= 1e-7
        assert rel_err(engine.inverse_dynamics(q, qd, engine.forward_dynamics(q, qd, tau)), tau) <= 1e-10


@pytest.mark.parametrize("engine_class", [PinocchioArm, MujocoArm], ids=["pinocchio", "mujoco"])
def test_engine_properties_on_random_chains(tmp_path, engine_class):
    for n, seed in ((3, 21), (7, 22)):
        spec = random_chain(n, seed)
        (tmp_path / "c.urdf").write_text(spec.urdf)
        chain = load_urdf(tmp_path / "c.urdf", base=spec.base, tip=spec.tip, gravity=spec.gravity)
        _properties(engine_class(chain), n, seed)


def test_planar_arm_as_chain_matches_the_planar_formulas():
    """The planar arm's chain (planar_loader.chain_from_planar: the one model the engines see)
    gives in both engines the planar formulas' numbers (tests/numpy_reference.py, written from
    the arm's description)."""
    import numpy_reference as ref
    from generator.model.planar import Link, RobotModel, validate
    from generator.model.planar_loader import chain_from_planar
    model = validate(RobotModel(name="p3", links=(Link(1.0, 2.0, 0.4, 0.1), Link(0.7, 1.0, 0.3, 0.05),
                                                  Link(0.5, 0.5, 0.5, 0.0)), gravity=(3.0, -9.0, 0.0)))
    chain = chain_from_planar(model)
    for cls in (PinocchioArm, MujocoArm):
        engine = cls(chain)
        for q, qd, qdd, tau in states(3, 10, 5):
            assert rel_err(engine.mass_matrix(q), ref.mass_matrix(model, q)) <= 1e-11
            assert rel_err(engine.inverse_dynamics(q, qd, qdd), ref.inverse_dynamics(model, q, qd, qdd)) <= 1e-11
            tip = ref._kinematics(model, q)[2][-1]
            pose = engine.forward_kinematics(q)
            assert rel_err(pose[:2, 3], tip) <= 1e-14 and pose[2, 3] == 0


# -- kinematic trees, built directly as ChainModels -------------------------------------------

# (parents, seed): a trunk with two branches, a hand-like fan of three fingers of two bodies,
# two trees on the base (a forest), a serial chain for contrast
TREES = [((-1, 0, 1, 0), 1), ((-1, 0, 1, 0, 3, 0, 5), 2), ((-1, 0, -1, 2, 2), 3), ((-1, 0, 1), 4)]
def supports(parents, i: int) -> set[int]:
    """i and the bodies it hangs on, to the base."""
    out = set()
    while i >= 0:
        out.add(i)
        i = parents[i]
    return out


@pytest.mark.parametrize("parents,seed", TREES, ids=lambda x: str(x))
def test_trees_mujoco_nested_bodies_agree_with_pinocchio(parents, seed):
    """The MJCF of a tree nests each body in its parent's: MuJoCo's mj_fullM, inverse dynamics
    (mj_inverse) and forward dynamics agree with Pinocchio's crba, rnea and aba on the same
    ChainModel, MuJoCo's body tree is the chain's, and H has the branch-induced zeros (bodies on
    different branches share no entry) in both."""
    chain = tree_model(parents, seed)
    pinocchio, mujoco_ = PinocchioArm(chain), MujocoArm(chain)
    n = chain.n
    assert [pinocchio.model.parents[i] - 1 for i in range(1, n + 1)] == list(parents)
    assert list(mujoco_.model.body_parentid[1:] - 1) == list(parents)
    unrelated = [(i, j) for i in range(n) for j in range(n)
                 if i not in supports(parents, j) and j not in supports(parents, i)]
    assert bool(unrelated) == (parents != tuple(range(-1, n - 1)))
    for q, qd, qdd, tau in states(n, 20, seed):
        H = pinocchio.mass_matrix(q)
        assert rel_err(mujoco_.mass_matrix(q), H) <= RTOL
        for i, j in unrelated:
            assert H[i, j] == 0 and mujoco_.mass_matrix(q)[i, j] == 0, (i, j)
        assert rel_err(mujoco_.inverse_dynamics(q, qd, qdd), pinocchio.inverse_dynamics(q, qd, qdd)) <= RTOL
        assert rel_err(mujoco_.coriolis(q, qd), pinocchio.coriolis(q, qd)) <= RTOL
        assert rel_err(mujoco_.gravity(q), pinocchio.gravity(q)) <= RTOL
        fd_tol = max(RTOL, 10 * EPS * np.linalg.cond(H))
        assert rel_err(mujoco_.forward_dynamics(q, qd, tau), pinocchio.forward_dynamics(q, qd, tau)) <= fd_tol
        assert rel_err(mujoco_.joint_origins(q), pinocchio.joint_origins(q)) <= RTOL


def test_a_tree_out_of_depth_first_order_is_refused_by_mujoco():
    """MuJoCo numbers bodies depth-first: a tree whose indices are not (body 2 on body 0 after
    body 1, a root) would put dof 2 before dof 1; the engine refuses it rather than permute."""
    with pytest.raises(ValueError, match="not depth-first"):
        MujocoArm(replace(tree_model((-1, 0, 0), 5), parents=(-1, -1, 0)))


def test_the_panda_with_fingers_as_a_tree_three_engines_agree():
    """No tip: the Panda's 9 joints, the two fingers on the hand (the mimic one read as
    independent, as Pinocchio's parser does): Pinocchio's own parse of the file keeps the tree
    (reduced_urdf_model checks it hangs each joint on the chain's parent) and agrees with
    Pinocchio and MuJoCo built from the ChainModel."""
    path = erd_path(ROBOTS["panda"][0])
    tree = load_urdf(path, mimic="independent")
    assert tree.n == 9 and tree.parents == (-1, 0, 1, 2, 3, 4, 5, 6, 6)
    others = {"pin-urdf": PinocchioArm.from_urdf(path, tree), "mujoco": MujocoArm(tree)}
    assert_engines_agree(PinocchioArm(tree), others, 9, 30, 7, "panda tree", TREE_QUANTITIES)


def test_pinocchio_locks_the_file_as_the_loader_did():
    """--lock panda_finger_joint1=0.03,panda_finger_joint2=0.01: Pinocchio's parse locks them at
    model.locked and agrees; locked at 0 instead, the fingers' mass sits elsewhere and H differs."""
    path = erd_path(ROBOTS["panda"][0])
    lock = {"panda_finger_joint1": 0.03, "panda_finger_joint2": 0.01}
    chain = load_urdf(path, lock=lock)
    assert dict(chain.locked) == lock and chain.n == 7
    reference = PinocchioArm(chain)
    parsed = PinocchioArm.from_urdf(path, chain)
    assert_engines_agree(reference, {"pin-urdf": parsed, "mujoco": MujocoArm(chain)}, 7, 20, 8, "panda locked")
    q = np.full(7, 0.3)
    at_zero = PinocchioArm.from_urdf(path, replace(chain, locked=()))
    assert rel_err(at_zero.mass_matrix(q), reference.mass_matrix(q)) > 1e-6
