"""Spatial chains: the generated C of URDF and DH robots against Pinocchio (parsing the same
URDF itself) and MuJoCo, on 1000 random states per robot, plus the physics every chain must
obey (Hdot - 2C skew, energy conservation), runtime parameters, float builds, DH vs URDF,
and the paper's planar arm written as a URDF.

The worst errors over every model are printed at the end (pytest -s).
"""
from __future__ import annotations

import dataclasses
import subprocess
import sys
import tomllib

import numpy as np
import pytest

from generator.model.chain import ChainModel
from generator.verification.compare import compare
from generator.runtime.library import load_library
from generator.model.loaders import load_any_model
from generator.model.planar import uniform_model
from generator.emission.options import GenerationOptions
from generator.model.random_chain import random_chain
from generator.emission.render import generate
from generator.model.robots import erd_path
from generator.model.urdf import load_urdf
from conftest import MODELS
from test_dh import SETTINGS, dh_to_urdf

ROBOTS = {
    "panda": ("panda_description/urdf/panda.urdf", "panda_hand"),
    "ur5": ("ur_description/urdf/ur5_robot.urdf", "tool0"),
    "kinova": ("kinova_description/robots/kinova.urdf", "j2s6s200_end_effector"),
    "xarm7": ("xarm_description/urdf/xarm7.urdf", None),     # rpy="1.5708 ...", <dynamics damping friction>
    "so101": ("so_arm_description/urdf/so101.urdf", None),   # rpy="1.5708 0.0486795 3.14159": snapped and not
}
STATES = 1000
# The sweeps' builds (library and harness) are -O0: gcc -O2 spends ~15 s of CPU on a dense
# 20-joint chain's straight-line H and forward dynamics and 25 s on an 8-joint chain's library
# with its harness, and without -ffast-math every optimisation level performs the same IEEE
# operations, so the numbers compared are the same. The robots' libraries stay -O2 (shared
# with the tests below); only their harness, which the trajectory runs, is -O0.
SWEEP_FLAGS = ("-O0",)
# One random chain per size where the generated code differs (the chain's Coriolis matrix is
# unrolled up to 10 joints, a loop above; LDL^T forward dynamics, the regressor and the
# unrolled H up to 20, ABA and loops above: the 30-joint test), every size up to 8 (where the
# random joint-type mixes differ most) and the limits themselves: 10, 12 and 20. (n = 15,
# between 12 and 20 on every path, is no longer run: 42 s of CPU for no other code.)
SWEEP_SIZES = (1, 2, 3, 4, 5, 6, 7, 8, 10, 12, 20)
WORST: dict[str, dict[str, float]] = {}


@pytest.fixture(scope="module", autouse=True)
def _report_worst():
    yield
    if WORST:
        print("\nworst relative error, generated C vs Pinocchio and MuJoCo (trajectory: abs):")
        for name, per in WORST.items():
            print(f"  {name:>14}: " + ", ".join(f"{k} {v:.1e}" for k, v in per.items()))


def robot(name: str) -> ChainModel:
    path, tip = ROBOTS[name]
    return load_any_model(erd_path(path), name=name, tip=tip)


def chain_model(tmp_path, n: int, seed: int) -> ChainModel:
    rc = random_chain(n, seed)
    (tmp_path / "chain.urdf").write_text(rc.urdf)
    (tmp_path / "chain.toml").write_text(rc.overlay_toml("chain.urdf", name=f"chain{n}_{seed}"))
    return load_any_model(tmp_path / "chain.toml")


def checked(report, label=None):
    per = WORST.setdefault(label or report.model, {})
    for r in report.rows:
        value = r.max_abs if r.max_rel is None else r.max_rel
        per[r.quantity] = max(per.get(r.quantity, 0.0), value)
    assert report.ok, "\n" + report.table()
    return report


@pytest.mark.slow
@pytest.mark.parametrize("name", sorted(ROBOTS))
def test_robot_matches_both_engines(compiled, tmp_path, name):
    """Every API function on 1000 states and the released-brakes trajectory, 1e-12 relative
    (forward dynamics max(1e-12, 10 eps cond H)); Pinocchio parses the URDF itself."""
    model = robot(name)
    report = checked(compare(model, states=STATES, seed=1, arm=compiled(model), build_dir=tmp_path,
                             extra_flags=SWEEP_FLAGS))
    assert {r.engine for r in report.rows} == {"pinocchio", "mujoco"}


@pytest.mark.slow
@pytest.mark.parametrize("n", SWEEP_SIZES)
def test_random_chain_matches_both_engines(compiled, tmp_path, n):
    """1-20 joints mixing revolute, continuous and prismatic joints, random (also oblique)
    axes and offsets, fixed joints inside the chain, locked side branches, oblique gravity,
    rotors and friction (the sizes and the -O0 builds: SWEEP_SIZES, SWEEP_FLAGS)."""
    model = chain_model(tmp_path, n, seed=100 + n)
    arm = compiled(model, extra_flags=SWEEP_FLAGS)
    checked(compare(model, states=STATES, seed=n, arm=arm, build_dir=tmp_path, extra_flags=SWEEP_FLAGS),
            f"chain{n}")


@pytest.mark.slow
def test_thirty_joint_chain_has_every_function_and_matches_both_engines(tmp_path):
    """Beyond the unrolled sizes of C (a column loop) and of the planar arm's derivatives (the
    chain keeps them unrolled): every registry function is generated, the derivatives stay
    below the naive 2n x (inverse dynamics) bound, and all of it agrees with both engines
    (50 states, -O0: the .c is 5.7 MB)."""
    model = chain_model(tmp_path, 30, seed=5)
    generated = generate(model)
    arm = load_library(generated, generated.write(tmp_path), tmp_path, extra_flags=SWEEP_FLAGS)
    ops = {f.name: f.operations for f in generated.functions}
    assert {"coriolis_matrix", "inverse_dynamics_derivatives", "forward_dynamics_derivatives"} <= set(ops)
    assert ops["inverse_dynamics_derivatives"] < 2 * model.n * ops["inverse_dynamics"]
    checked(compare(model, states=50, seed=30, arm=arm, build_dir=tmp_path, trajectory=False,
                    extra_flags=SWEEP_FLAGS), "chain30")


def test_dh_and_modified_dh_files_give_the_code_of_the_same_robot_as_urdf(compiled, tmp_path):
    """Each DH example file and the same robot written as URDF (by tests/reference/test_dh.py's
    independent conversion) generate C with the same dynamics and kinematics (built at -O0,
    SWEEP_FLAGS: the same IEEE operations)."""
    for dh_file in ("ur5_dh.toml", "puma560_mdh.toml", "scara_dh.toml"):
        table = tomllib.loads((MODELS / dh_file).read_text())
        (tmp_path / f"{dh_file}.urdf").write_text(dh_to_urdf(table))
        from_dh = load_any_model(MODELS / dh_file)
        names = [row.get("name", f"joint{i}") for i, row in enumerate(table["joint"], start=1)]
        overlay = {"joint": {name: {k: row[k] for k in SETTINGS if k in row}
                             for name, row in zip(names, table["joint"])}}
        from_urdf = load_urdf(tmp_path / f"{dh_file}.urdf", name=from_dh.name + "_urdf",
                              gravity=table.get("gravity"), overlay=overlay)
        a, b = compiled(from_dh, extra_flags=SWEEP_FLAGS), compiled(from_urdf, extra_flags=SWEEP_FLAGS)
        rng = np.random.default_rng(3)
        for _ in range(100):
            q, qd, qdd = (rng.uniform(-2, 2, from_dh.n) for _ in range(3))
            for f, args in (("mass_matrix", (q,)), ("coriolis", (q, qd)), ("gravity", (q,)),
                            ("inverse_dynamics", (q, qd, qdd)), ("kinetic_energy", (q, qd)),
                            ("potential_energy", (q,)), ("tip_jacobian", (q,))):
                x, y = np.asarray(getattr(a, f)(*args)), np.asarray(getattr(b, f)(*args))
                assert np.max(np.abs(x - y)) <= 1e-12 * max(1.0, np.max(np.abs(y))), (dh_file, f)
            assert np.allclose(a.forward_kinematics(q)[1], b.forward_kinematics(q)[1], rtol=0, atol=1e-13)


def _hdot_minus_2c(arm, q, qd, h=1e-6):
    Hdot = (arm.mass_matrix(q + h * qd) - arm.mass_matrix(q - h * qd)) / (2 * h)
    return Hdot - 2 * arm.coriolis_matrix(q, qd)


@pytest.mark.parametrize("name", ["panda", "kinova"])
def test_hdot_minus_2c_is_skew(compiled, name):
    arm = compiled(robot(name))
    rng = np.random.default_rng(5)
    for _ in range(50):
        q, qd = rng.uniform(-3, 3, arm.n), rng.uniform(-2, 2, arm.n)
        N = _hdot_minus_2c(arm, q, qd)
        scale = np.max(np.abs(arm.coriolis_matrix(q, qd)))
        assert np.max(np.abs(N + N.T)) <= 1e-7 * scale       # central differences: h^2 ~ 1e-12
        C = arm.coriolis_matrix(q, qd)
        assert np.allclose(C @ qd, arm.coriolis(q, qd), rtol=0, atol=1e-12 * max(1.0, scale))


def test_energy_is_conserved_without_torque_or_friction(compiled):
    """Released brakes, no friction: T + V is constant up to RK4's own error, which falls
    as h^4 (the wrist spins up to ~40 rad/s, so the drift is measurable)."""
    model = robot("panda")
    frictionless = dataclasses.replace(model, name="panda_nofriction", joints=tuple(
        dataclasses.replace(j, viscous_friction=0.0, coulomb_friction=0.0) for j in model.joints))
    arm = compiled(frictionless)
    q0 = np.array([0.3, -0.5, 0.2, -1.8, 0.1, 1.4, 0.5])
    drift = {}
    for h in (1e-3, 5e-4):
        t, q, qd = arm.simulate(1.0, h, lambda t, q, qd: np.zeros(7), q0, np.zeros(7))
        energy = np.array([arm.kinetic_energy(a, b) + arm.potential_energy(a) for a, b in zip(q, qd)])
        drift[h] = np.max(np.abs(energy - energy[0])) / np.max(np.abs(energy))
        assert np.max(np.abs(q - q0)) > 1.0                   # it really moved
    assert drift[1e-3] <= 1e-8
    assert 12 <= drift[1e-3] / drift[5e-4] <= 20              # fourth order


def test_runtime_parameters_swap_in_another_robot_of_the_same_geometry(compiled):
    """One build, the inertial parameters of a different robot: both engines matched."""
    base = robot("ur5")
    rng = np.random.default_rng(11)
    joints = []
    for j in base.joints:
        body = dataclasses.replace(j.body, mass=j.body.mass * float(rng.uniform(0.5, 2.0)),
                                   com=tuple(c + float(rng.uniform(-0.05, 0.05)) for c in j.body.com))
        joints.append(dataclasses.replace(j, body=body, rotor_inertia=float(rng.uniform(0, 1e-4)),
                                          gear_ratio=80.0, viscous_friction=float(rng.uniform(0, 1))))
    # no longer the URDF's robot: without a source, compare builds Pinocchio from the chain
    other = dataclasses.replace(base, name="ur5", joints=tuple(joints), gravity=(0.0, 3.0, -9.0),
                                source="")
    arm = compiled(base, params="runtime")
    arm.set_parameters(other)
    checked(compare(other, states=200, seed=2, arm=arm, trajectory=False), "ur5 runtime params")


def test_float_build_within_float_tolerances(compiled):
    model = robot("panda")
    report = compare(model, states=200, options=GenerationOptions(precision="float"), arm=compiled(model, "float"),
                     trajectory=False)
    assert report.ok, "\n" + report.table()
    assert report.row("H", "pinocchio").max_rel > 1e-9       # it really is single precision


def _planar_urdf(n: int) -> str:
    """The paper's arm as URDF: z axes, joint i+1 1 m along link i's x, 2 kg rods."""
    links = ['<link name="base"/>']
    joints = []
    for i in range(1, n + 1):
        links.append(f'<link name="l{i}"><inertial><origin xyz="0.5 0 0"/><mass value="2"/>'
                     f'<inertia ixx="{1 / 12}" ixy="0" ixz="0" iyy="{1 / 12}" iyz="0" izz="{1 / 6}"/>'
                     f'</inertial></link>')
        parent = "base" if i == 1 else f"l{i - 1}"
        x = 0.0 if i == 1 else 1.0
        joints.append(f'<joint name="j{i}" type="continuous"><parent link="{parent}"/><child link="l{i}"/>'
                      f'<origin xyz="{x} 0 0"/><axis xyz="0 0 1"/></joint>')
    links.append('<link name="tip"/>')
    joints.append(f'<joint name="tool" type="fixed"><parent link="l{n}"/><child link="tip"/>'
                  '<origin xyz="1 0 0"/></joint>')
    return '<robot name="planar_urdf">' + "".join(links + joints) + "</robot>"


def test_the_paper_arm_as_urdf_has_the_dynamics_of_links_n(compiled, tmp_path):
    (tmp_path / "planar7.urdf").write_text(_planar_urdf(7))
    chain = load_any_model(tmp_path / "planar7.urdf", gravity=(0.0, -9.81, 0.0))
    planar = uniform_model(7)
    a, b = compiled(chain), compiled(planar)
    rng = np.random.default_rng(7)
    for _ in range(200):
        q, qd, qdd, tau = (rng.uniform(-3, 3, 7) for _ in range(4))
        for f, args in (("mass_matrix", (q,)), ("coriolis_matrix", (q, qd)), ("gravity", (q,)),
                        ("inverse_dynamics", (q, qd, qdd)), ("forward_dynamics", (q, qd, tau))):
            x, y = getattr(a, f)(*args), getattr(b, f)(*args)
            assert np.max(np.abs(x - y)) <= 1e-12 * max(1.0, np.max(np.abs(y))), f


def test_generate_command_on_a_urdf(tmp_path):
    """The command line takes the URDF with --tip and writes the firmware set."""
    out = tmp_path / "out"
    run = subprocess.run([sys.executable, "-m", "generator", "generate", "--model",
                          str(erd_path(ROBOTS["ur5"][0])), "--name", "ur5", "--tip", "tool0",
                          "--out", str(out)], capture_output=True, text=True)
    assert run.returncode == 0, run.stderr
    header = (out / "ur5.h").read_text()
    assert "#define UR5_NDOF 6" in header and "ur5_tip_jacobian" in header
    bad = subprocess.run([sys.executable, "-m", "generator", "generate", "--model",
                          str(erd_path(ROBOTS["ur5"][0])), "--tip", "no_such_link",
                          "--out", str(tmp_path / "bad")], capture_output=True, text=True)
    assert bad.returncode == 2 and len(bad.stderr.strip().splitlines()) == 1
    assert "no_such_link" in bad.stderr and not (tmp_path / "bad").exists()
