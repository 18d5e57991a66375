"""Generated C of fixed-base kinematic trees against Pinocchio and MuJoCo.

Models: random trees of 2, 3, 5, 8, 12, 20 and 40 bodies (generator.model.random_chain.random_tree:
revolute, continuous and prismatic joints about general axes, spacers and fixed leaves merged
inside, branches at the base and bodies with 2-3 children; an overlay's oblique gravity, rotors
and friction), the Panda with its fingers as a 9-DOF tree (the mimic finger taken as an
independent joint), the UR10 without a tip (its fixed-joint leaves make it the chain it is),
solo12 and the right Allegro hand (whose file's inertias break the triangle inequality, which
the loader refuses: each is replaced by the isotropic one of the same trace), each on a fixed base.

* Every registry function with a reference (generator.verification.engines.references.REFERENCES,
  through compare: H, C, C qd, G, F, ID, FD, dynamics, energies, regressor and base regressor
  (up to api.REGRESSOR_MAX_DOF = 20 joints, so not on the 40-body tree), dID, dFD) against
  Pinocchio built from the same URDF by its own parser and MuJoCo from the MJCF the engine
  writes, to 1e-12 relative (FD and dFD within max(1e-12, 10 eps cond H)); dID and dFD against
  Pinocchio alone (MuJoCo has them only by finite differences). Forward dynamics is generated
  both ways, LDL^T of H and articulated bodies, where the model offers both (a prismatic joint
  under a revolute one leaves ABA's pivot check without a bound: refused in one line).
* rk4_step_linearized against central differences of the generated rk4_step.
* Branch sparsity: the loader's parents are Pinocchio's, and every entry (i, j) of H and of
  dID of two bodies on different branches (neither supports the other) is an exact 0 in the
  generated code (a literal assignment, counted) and in its results.
* A chain through the tree path: the same URDF chain with massless fixed leaves added
  generates the same C.
The libraries are built at -O0 (the same IEEE operations as -O2, test_compare.SWEEP_FLAGS).
"""
from __future__ import annotations

import dataclasses
import re

import numpy as np
import pinocchio as pin
import pytest

from conftest import central, rk4_step
from generator.emission.api import REGRESSOR_MAX_DOF
from generator.emission.options import GenerationOptions
from generator.emission.render import generate
from generator.model.loaders import load_any_model
from generator.model.random_chain import random_chain, random_tree
from generator.model.robots import erd_path
from generator.verification.compare import DEFAULT_FD_COND_FACTOR, EPS, compare
from generator.verification.engines.references import REFERENCES
from generator.verification.paper_case import stable_step

FLAGS = ("-O0",)       # with forward_dynamics="ldlt" unless a test asks for ABA: two builds per model
STATES = 50
METHODS = ("ldlt", "aba")
# what the brief of issue 20 asks every tree to offer, beyond the tip functions
REQUIRED = {"mass_matrix", "coriolis", "coriolis_matrix", "gravity", "inverse_dynamics", "forward_dynamics",
            "dynamics", "kinetic_energy", "potential_energy", "regressor", "base_regressor",
            "inverse_dynamics_derivatives", "forward_dynamics_derivatives", "rk4_step_linearized"}
DERIVATIVES = {"dID", "dFD"}
# compared with Pinocchio only: the derivatives, the named frames, centre of mass and centroidal
# momentum (MuJoCo's model of the chain has no named frames; tests/reference/test_frame_kinematics.py
# checks an MJCF's bodies and sites against MuJoCo's)
PINOCCHIO_ONLY = DERIVATIVES | {"FX", "FJ", "Fa", "CoM", "AG", "dAGv"}
REGRESSORS = {"regressor", "base_regressor"}      # up to REGRESSOR_MAX_DOF joints (api.py)


def required(model) -> set[str]:
    return REQUIRED - (REGRESSORS if model.n > REGRESSOR_MAX_DOF else set())

# seeds chosen so that some trees have a prismatic joint under a revolute one (8, 40: no
# articulated-body forward dynamics, see offers_aba) and some not (12, 20: both methods)
TREES = [(2, 1), (3, 2), (5, 3), (8, 4), (12, 9), (20, 13), (40, 7)]
SLOW_TREES = {20, 40}
ROBOTS = {
    "panda9": {"urdf": "erd:panda_description/urdf/panda.urdf", "mimic": "independent"},
    "ur10": {"urdf": "erd:ur_description/urdf/ur10_robot.urdf"},
    "solo12": {"urdf": "erd:solo_description/robots/solo12.urdf"},
    "allegro": {"urdf": "allegro_right_hand.urdf"},       # written by load_case, see isotropic_inertias
}
ALLEGRO = "allegro_hand_description/urdf/allegro_right_hand.urdf"
DOF = {"panda9": 9, "ur10": 6, "solo12": 12, "allegro": 16}
CASES = ([pytest.param(f"tree{n}_{seed}", marks=pytest.mark.slow) if n in SLOW_TREES else f"tree{n}_{seed}"
          for n, seed in TREES] + list(ROBOTS))


def _toml(values: dict) -> str:
    def value(v):
        return f'"{v}"' if isinstance(v, str) else repr(v)
    return "".join(f"{k} = {value(v)}\n" for k, v in values.items())


def isotropic_inertias(text: str) -> str:
    """The URDF with every <inertia> replaced by the isotropic one of the same trace (a valid
    rigid body's whatever the original's principal moments)."""
    def isotropic(match):
        values = dict(re.findall(r'(i[xyz]{2})="([^"]*)"', match.group(0)))
        mean = repr(sum(float(values[k]) for k in ("ixx", "iyy", "izz")) / 3)
        return f'<inertia ixx="{mean}" ixy="0" ixz="0" iyy="{mean}" iyz="0" izz="{mean}"/>'
    return re.sub(r"<inertia\b[^>]*/>", isotropic, text)


def load_case(case: str, directory):
    """The ChainModel of a case, loaded from files written into `directory`."""
    directory.mkdir(parents=True, exist_ok=True)
    if case == "allegro":
        (directory / ROBOTS[case]["urdf"]).write_text(isotropic_inertias(erd_path(ALLEGRO).read_text()))
    if case in ROBOTS:
        (directory / f"{case}.toml").write_text(_toml({**ROBOTS[case], "name": case}))
        return load_any_model(directory / f"{case}.toml")
    n, seed = map(int, re.fullmatch(r"tree(\d+)_(\d+)", case).groups())
    spec = random_tree(n, seed)
    (directory / "tree.urdf").write_text(spec.urdf)
    (directory / "tree.toml").write_text(spec.overlay_toml("tree.urdf", name=case))
    return load_any_model(directory / "tree.toml")


@pytest.fixture(scope="module", params=CASES)
def tree(request, tmp_path_factory):
    case = request.param
    model = load_case(case, tmp_path_factory.mktemp(case))
    assert model.n == DOF.get(case, model.n)
    return model


def branch_pairs(parents) -> list[tuple[int, int]]:
    """(i, j), i != j, of bodies on different branches: neither supports the other."""
    n = len(parents)
    support = []
    for i in range(n):
        path, k = {i}, parents[i]
        while k >= 0:
            path.add(k)
            k = parents[k]
        support.append(path)
    return [(i, j) for i in range(n) for j in range(n) if i not in support[j] and j not in support[i]]


def states(n: int, count: int, seed: int):
    rng = np.random.default_rng(seed)
    for _ in range(count):
        yield (rng.uniform(-np.pi, np.pi, n), rng.uniform(-3, 3, n), rng.uniform(-10, 10, n),
               rng.uniform(-20, 20, n))


def test_the_tree_offers_every_function(compiled, tree):
    arm = compiled(tree, extra_flags=FLAGS, forward_dynamics="ldlt")
    assert [f for f in sorted(required(tree)) if not hasattr(arm, f)] == []
    assert not any(hasattr(arm, f) for f in REQUIRED - required(tree))


def offers_aba(model) -> bool:
    """Whether the articulated-body forward dynamics is generated: its pivots are checked
    against a bound on H_ii over q, which a prismatic joint under a revolute one (an unbounded
    lever) does not have (SpatialDynamics.forward_dynamics_methods)."""
    def revolute_above(i):
        k = model.parents[i]
        while k >= 0:
            if model.joints[k].type != "prismatic":
                return True
            k = model.parents[k]
        return False
    return not any(j.type == "prismatic" and revolute_above(i) for i, j in enumerate(model.joints))


def _forward_dynamics_source(arm, name: str) -> str:
    source = next(p for p in arm.sources if p.name == f"{name}.c").read_text()
    return re.search(rf"^int {name}_forward_dynamics\(.*?^}}", source, re.S | re.M).group(0)


@pytest.mark.parametrize("method", METHODS)
def test_every_function_matches_pinocchio_and_mujoco(compiled, tree, method):
    if method == "aba" and not offers_aba(tree):
        with pytest.raises(ValueError, match="--forward-dynamics aba is not available for this model"):
            compiled(tree, extra_flags=FLAGS, forward_dynamics=method)
        return
    arm = compiled(tree, extra_flags=FLAGS, forward_dynamics=method)
    report = compare(tree, states=STATES, seed=tree.n, arm=arm, trajectory=False)
    assert report.ok, "\n" + report.table()
    assert report.engines == ["pinocchio", "mujoco"]
    rows = {(r.quantity, r.engine) for r in report.rows}
    # every function the build has a reference for (a tree's forward_kinematics: its joint origins)
    offered = {REFERENCES[f].symbol for f in arm.functions if f in REFERENCES}
    assert offered >= {REFERENCES[f].symbol for f in required(tree) if f in REFERENCES} | {"FK"}
    for symbol in offered:
        assert (symbol, "pinocchio") in rows
        assert ((symbol, "mujoco") in rows) == (symbol not in PINOCCHIO_ONLY)
    fd_bound = max(1e-12, DEFAULT_FD_COND_FACTOR * EPS["double"] * report.max_cond_H) * (1 + 1e-12)
    for r in report.rows:
        assert r.tol_max <= (fd_bound if r.quantity in ("FD", "dFD") else 1e-12)
    if method == "aba":        # really the other method: an option that did nothing would pass twice
        ldlt = compiled(tree, extra_flags=FLAGS, forward_dynamics="ldlt")
        assert _forward_dynamics_source(arm, tree.name) != _forward_dynamics_source(ldlt, tree.name)


def test_both_forward_dynamics_are_tested_on_trees(tmp_path):
    """The cases above include branched trees with either method (and so they stay, if the seeds change)."""
    with_aba = {case for case in ("tree12_9", "tree20_13", "solo12", "allegro")
                if offers_aba(load_case(case, tmp_path / case))}
    assert with_aba == {"tree12_9", "tree20_13", "solo12", "allegro"}
    assert not offers_aba(load_case("tree8_4", tmp_path / "tree8_4"))


def test_linearised_step_against_central_differences(compiled, tree):
    """A and B of rk4_step_linearized against central differences of rk4_step, at torques
    giving accelerations of 10 rad/s^2 (the Allegro hand's grams would turn 20 N m into 1e5),
    with the step the simulation takes (stable_step: the hand's URDF damping is fast)."""
    arm = compiled(tree, extra_flags=FLAGS, forward_dynamics="ldlt")
    n, h, step = tree.n, stable_step(tree), 1e-5
    for q, qd, qdd, _ in states(n, 2, 11):
        tau = arm.inverse_dynamics(q, qd, qdd)
        q_next, qd_next, A, B = arm.rk4_step_linearized(0.0, h, q, qd, tau)
        x, stepped = np.concatenate([q, qd]), rk4_step(arm, h, q, qd, tau)
        assert np.abs(np.concatenate([q_next, qd_next]) - stepped).max() <= 1e-13 * np.abs(stepped).max()
        for got, fd in ((A, central(lambda z: rk4_step(arm, h, z[:n], z[n:], tau), x, step)),
                        (B, central(lambda u: rk4_step(arm, h, q, qd, u), tau, step))):
            assert np.abs(got - fd).max() <= 1e-7 * np.abs(fd).max()


def _assignments(source: str, function: str, output: str) -> dict[int, str]:
    """index -> right-hand side of every `output[index] = ...;` in the C function `function`."""
    body = re.search(rf"^\w+ {function}\(.*?^}}", source, re.S | re.M).group(0)
    return {int(k): v for k, v in re.findall(rf"^\s+{output}\[(\d+)\] = (.+);$", body, re.M)}


def test_branch_sparsity_is_exact_zeros(compiled, tree):
    parents = pin.buildModelFromUrdf(tree.source).parents      # mimic joints as independent ones
    assert tuple(p - 1 for p in parents[1:]) == tuple(tree.parents)
    pairs = branch_pairs(tree.parents)
    if tree.name == "ur10":                     # the chain it is: nothing to be sparse
        assert not pairs
        return
    assert pairs
    arm, n = compiled(tree, extra_flags=FLAGS, forward_dynamics="ldlt"), tree.n
    source = next(p for p in arm.sources if p.name == f"{tree.name}.c").read_text()
    flat = [i * n + j for i, j in pairs]
    for function, outputs in (("mass_matrix", ("H",)), ("inverse_dynamics_derivatives", ("dtau_dq", "dtau_dqd"))):
        for output in outputs:
            written = _assignments(source, f"{tree.name}_{function}", output)
            assert sorted(written) == list(range(n * n)), f"{function} writes {output} entry by entry"
            zeros = [k for k in flat if written[k] == "0"]
            assert len(zeros) == len(pairs), f"{function}: {len(zeros)} of {len(pairs)} branch zeros in {output}"
    for q, qd, qdd, _ in states(n, 3, 12):
        index = tuple(np.array(pairs).T)
        assert not arm.mass_matrix(q)[index].any()
        for m in arm.inverse_dynamics_derivatives(q, qd, qdd):
            assert not m[index].any()


def _chain_urdf(n: int, seed: int, leaves: bool) -> str:
    """A serial URDF chain (random_chain's joints without its side branches, the base mount
    and the link below the tool), and with `leaves` massless links fixed to every link."""
    text = random_chain(n, seed).urdf
    lines = [line for line in text.splitlines()
             if not re.search(r'name="(side\d+|side_joint\d+|side\d+_end|side_joint\d+_end|world|mount|'
                              r'tool_tcp|tcp_joint)"', line)]
    if leaves:
        links = re.findall(r'<link name="(link\d+)"', text)
        extra = [f'<link name="mark_{link}"/><joint name="mark_joint_{link}" type="fixed">'
                 f'<parent link="{link}"/><child link="mark_{link}"/>'
                 f'<origin xyz="0.1 0.0 0.0" rpy="0.0 0.0 0.0"/></joint>' for link in links[:-1]]
        lines[-1:-1] = extra
    return "\n".join(lines) + "\n"


def test_a_chain_with_fixed_leaves_generates_the_chain(tmp_path):
    """The tree loader takes a URDF whose moving joints form a chain as that chain: with
    massless fixed leaves hanging off its links it is the same model (but for the loader's
    notes of what it merged, and the leaves' frames) and generates the same C."""
    models = []
    for leaves in (False, True):
        path = tmp_path / f"with{int(leaves)}" / "chain.urdf"
        path.parent.mkdir()
        path.write_text(_chain_urdf(4, 3, leaves))
        models.append(load_any_model(path))
    plain, leafy = models
    assert plain.n == 4 and leafy.notes != plain.notes
    # (the notes say what was merged; the header names the file by its digest)
    leafy = dataclasses.replace(leafy, notes=plain.notes, source_sha256=plain.source_sha256, frames=plain.frames)
    assert leafy == plain
    assert generate(leafy, GenerationOptions()).files == generate(plain, GenerationOptions()).files
