"""generator.verification.compare: the generated C against Pinocchio and MuJoCo for n = 1 .. 20, uniform and
random non-uniform arms, 200 states each, the paper-case trajectory three ways, the CLI
(table, JSON, exit status) and the error metric itself.

The worst errors over every model are printed at the end (pytest -s).
"""
from __future__ import annotations

import json
import math
import subprocess
import sys
from dataclasses import replace

import numpy as np
import pytest

from conftest import random_model
from generator.emission.api import Build
from generator.verification.compare import (COMPARED, DEFAULT_FD_COND_FACTOR, EPS, ERROR_DEFINITION, QUANTITIES, Report,
                               build, build_harness, compare, errors, fd_tolerance, gravity_scale,
                               Row, natural_scales, random_states, read_trajectory_csv)
from generator.model.planar import Link, RobotModel, model_from_dict, uniform_model
from generator.model.planar_loader import as_chain
from generator.emission.options import GenerationOptions

SIZES = (1, 2, 3, 5, 7, 10, 15, 20)
STATES = 200
# The sweep's builds (library and harness) are -O0: gcc -O2 takes 16 s of CPU for a 20-link
# arm's library and 1-2 s at -O0, and without -ffast-math every optimisation level performs
# the same IEEE operations, so the numbers compared are the same.
SWEEP_FLAGS = ("-O0",)
MODELS = [uniform_model(n) for n in SIZES] + [random_model(n, seed=300 + n) for n in SIZES]

# (model name) -> {quantity: (worst rel err, engine)}, printed at the end
WORST: dict[str, dict[str, tuple[float, str]]] = {}


@pytest.fixture(scope="module", autouse=True)
def _report_worst():
    yield
    if not WORST:
        return
    print("\nworst relative error, generated C vs engines (trajectory: abs, rad):")
    for name, per in WORST.items():
        print(f"  {name:>12}: " + ", ".join(f"{k} {v:.1e} ({e})" for k, (v, e) in per.items()))


def _record(report: Report):
    per = WORST.setdefault(report.model, {})
    for r in report.rows:
        value = r.max_abs if r.max_rel is None else r.max_rel
        if value >= per.get(r.quantity, (-1.0, ""))[0]:
            per[r.quantity] = (value, r.engine)


@pytest.fixture(scope="session")
def harness(tmp_path_factory):
    """harness(model, precision, extra_flags) -> path of the compiled <name>_sim, built once per session."""
    cache = {}

    def get(model, precision="double", extra_flags=()):
        key = (model, precision, tuple(extra_flags))
        if key not in cache:
            cache[key] = build_harness(model, tmp_path_factory.mktemp(f"sim_{model.name}"),
                                       GenerationOptions(precision=precision), extra_flags)
        return cache[key]

    return get


@pytest.mark.slow
@pytest.mark.parametrize("model", MODELS, ids=lambda m: m.name)
def test_generated_c_matches_both_engines(compiled, model):
    """Built at -O0 (SWEEP_FLAGS: the same IEEE operations as -O2)."""
    report = compare(model, states=STATES, seed=model.n, arm=compiled(model, extra_flags=SWEEP_FLAGS),
                     trajectory=False)
    _record(report)
    assert report.engines == ["pinocchio", "mujoco"]
    # every quantity the model offers (a serial arm: no frames, centroidal or contacts) against
    # both engines but the derivatives, which MuJoCo has only by finite differences: those
    # against Pinocchio's analytic ones
    offered = {r.symbol for f, r in COMPARED if f.available(as_chain(model), Build.BAKED)} | {"Cmat_qd"}
    assert {(r.quantity, r.engine) for r in report.rows} == {
        (k, e) for k, _ in QUANTITIES for e in ("pinocchio", "mujoco")
        if k in offered and (e == "pinocchio" or k not in ("dID", "dFD"))}
    assert report.ok, "\n" + report.table()
    # forward dynamics (and its derivatives) are the only rows whose tolerance may exceed rtol,
    # and only by cond(H)
    for r in report.rows:
        if r.quantity not in ("FD", "dFD"):
            assert r.tol_min == r.tol_max == 1e-12
        else:
            assert r.tol_max <= max(1e-12, DEFAULT_FD_COND_FACTOR * EPS["double"] * report.max_cond_H) * (1 + 1e-12)


@pytest.mark.parametrize("model", [uniform_model(7), uniform_model(2), random_model(20, seed=320)],
                         ids=lambda m: m.name)
def test_paper_case_trajectory_three_ways(compiled, harness, model):
    """The generated harness, Pinocchio ABA + RK4 and MuJoCo's RK4 agree to 1e-10 rad (the
    sweep's -O0 builds, shared with it)."""
    report = compare(model, states=20, seed=1, arm=compiled(model, extra_flags=SWEEP_FLAGS),
                     harness=harness(model, extra_flags=SWEEP_FLAGS))
    _record(report)
    assert report.ok, "\n" + report.table()
    for engine in ("pinocchio", "mujoco"):
        q, qd = report.row("traj_q", engine), report.row("traj_qd", engine)
        assert q.max_abs <= 1e-10 and qd.max_abs <= 1e-9
        assert q.unit == "rad" and qd.unit == "rad/s"
    assert report.engine_agreement["traj q pinocchio-mujoco (rad)"] <= 1e-10


def test_float_build_within_float_tolerances(compiled, harness):
    model = uniform_model(7)
    report = compare(model, states=100, options=GenerationOptions(precision="float"),
                     arm=compiled(model, "float"), harness=harness(model, "float"))
    # the paper's arm: its sensitivity puts the trajectory tolerance just above the floor
    assert report.rtol == 1e-5 and 1e-4 <= report.traj_tol < 1e-3 and 1e-3 <= report.traj_qd_tol < 1e-2
    assert report.ok, "\n" + report.table()
    # and float really is float: errors far above double's
    assert report.row("H", "pinocchio").max_rel > 1e-9


def test_a_wrong_model_is_caught(compiled):
    """C for one arm against engines of an arm with one mass changed by 1 part in 1e9."""
    model = uniform_model(5)
    links = list(model.links)
    links[3] = replace(links[3], mass=links[3].mass * (1 + 1e-9))
    other = replace(model, links=tuple(links))
    report = compare(other, states=50, arm=compiled(model), trajectory=False)
    assert not report.ok
    failed = {r.quantity for r in report.failures()}
    assert {"H", "G", "ID"} <= failed


def test_too_strict_a_tolerance_fails(compiled):
    model = uniform_model(3)
    report = compare(model, states=20, arm=compiled(model), trajectory=False, rtol=1e-30)
    assert not report.ok and "OVER TOLERANCE" in report.table()


def test_table_columns_hold_the_longest_quantity_and_engine():
    """Every row's fields start under their headings, the derivatives' long names included."""
    report = Report(model="arm", n=2, digest="", precision="double", states=1, seed=0, rtol=1e-12,
                    traj_tol=1e-10, traj_qd_tol=1e-9, fd_cond_factor=10.0, engines=["pinocchio", "mujoco"])
    report.rows += [Row("H", "mass_matrix", "mujoco", 1e-16, 1e-16, 1e-12, 1e-12, 1e-4),
                    Row("dFD", "forward_dynamics_derivatives", "pinocchio", 2e-13, 1e-13, 1e-12, 3e-12, 0.1),
                    Row("traj_qd", "released brakes qd", "a_longer_engine", 1e-11, None, 1e-9, 1e-9, 0.01, "rad/s")]
    lines = report.table().splitlines()
    at = next(k for k, line in enumerate(lines) if line.startswith("quantity"))
    header, rows = lines[at], lines[at + 2:at + 2 + len(report.rows)]
    engine_at, abs_end = header.index("engine"), header.index("max abs err") + len("max abs err")
    for row, line in zip(report.rows, rows):
        assert line[:engine_at].rstrip() == row.label and line[engine_at - 1] == " "
        assert line[engine_at:].split()[0] == row.engine
        assert line[:abs_end].split()[-1] == f"{row.max_abs:.2e}"
        assert len(line) <= len(header) + 1       # "yes" against the heading "ok"


# -- the error metric ------------------------------------------------------------------------

def test_errors_near_zero_and_scale():
    assert errors([1.0, 2.0], [1.0, 2.0]) == (0.0, 0.0)
    a, r = errors([1.0 + 1e-12, 2.0], [1.0, 2.0])
    assert a == pytest.approx(1e-12, rel=1e-3) and r == pytest.approx(0.5e-12, rel=1e-3)
    # a near-zero reference is judged against the scale, not against itself
    assert errors([1e-17], [0.0], scale=10.0)[1] == pytest.approx(1e-18)
    assert errors([1e-17], [0.0])[1] == math.inf
    assert errors([0.0], [0.0]) == (0.0, 0.0)
    assert errors([np.nan], [1.0]) == (math.inf, math.inf)
    with pytest.raises(ValueError):
        errors([1.0, 2.0], [1.0])


def test_natural_scales():
    model = as_chain(RobotModel(name="two", links=(Link(1.0, 2.0, 0.5, 0.1), Link(0.5, 1.0, -0.2, 0.0)),
                                gravity=(3.0, -4.0, 7.0)))
    # |g_xy| = 5; m1 |c1| + m2 (a1 + |c2|) = 1 + 1.2
    assert gravity_scale(model) == pytest.approx(5 * 2.2)
    H = np.array([[2.0, 1.0], [1.0, 3.0]])
    s = natural_scales(model, H, qd=[1.0, -2.0], qdd=[0.5, 0.0], tau=[1.0, -6.0])
    assert s["inertia"] == 0.0
    assert s["velocity"] == pytest.approx(4.0 * 4.0)
    assert s["coriolis_matrix"] == pytest.approx(4.0 * 2.0)
    assert s["torque"] == pytest.approx(4.0 * 0.5 + 16.0 + 11.0)
    assert s["forward"] == pytest.approx((6.0 + 16.0 + 11.0) / 4.0)
    assert s["length"] == pytest.approx(1.5)
    # dqdd/dqd: dtau/dqd's |H| |qd| (coriolis_matrix) over |H|
    assert s["forward_velocity_derivative"] == pytest.approx(2.0)


def test_natural_scales_of_a_chain_count_prismatic_travel():
    from generator.model.chain import ChainJoint, ChainModel, RigidBody, Transform
    body = RigidBody(2.0, (0.0, 0.3, 0.4), (0.1, 0, 0, 0.1, 0, 0.1))
    joints = (ChainJoint("a", "revolute", Transform(translation=(0.0, 0.0, 1.0)), (0, 0, 1), body),
              ChainJoint("b", "prismatic", Transform(translation=(3.0, 4.0, 0.0)), (1, 0, 0), body))
    chain = ChainModel("c", joints, gravity=(0.0, 0.0, -2.0))
    # reach to CoM 1: 1 + 0.5; to CoM 2: 1 + 5 + |q_2| = 2 + 0.5
    assert gravity_scale(chain, [0.0, 2.0]) == pytest.approx(2.0 * (2.0 * 1.5 + 2.0 * 8.5))


def test_fd_tolerance_scales_with_conditioning_only_when_needed():
    assert fd_tolerance(1e-12, 1.0) == 1e-12
    assert fd_tolerance(1e-12, 1e6) == pytest.approx(10 * EPS["double"] * 1e6)
    assert fd_tolerance(1e-5, 1e3, "float") == pytest.approx(max(1e-5, 10 * EPS["float"] * 1e3))


def test_random_states_are_reproducible():
    a, b = random_states(4, 10, 7), random_states(4, 10, 7)
    for x, y in zip(a, b):
        assert np.array_equal(x, y) and x.shape == (10, 4)
    assert not np.array_equal(random_states(4, 10, 8)[0], a[0])


# -- the command line ------------------------------------------------------------------------

def _cli(*args):
    return subprocess.run([sys.executable, "-m", "generator", *args], capture_output=True, text=True)


def test_cli_prints_table_writes_json_and_passes(tmp_path):
    out = tmp_path / "result.json"
    r = _cli("compare", "--links", "3", "--states", "60", "--build", str(tmp_path), "--json", str(out))
    assert r.returncode == 0, r.stdout + r.stderr
    assert "max abs err" in r.stdout and "max rel err" in r.stdout
    assert "every error within tolerance" in r.stdout and f"JSON: {out}" in r.stdout
    # the error definition is in the header
    assert " ".join(r.stdout.split()).count(" ".join(ERROR_DEFINITION.split())) == 1
    data = json.loads(out.read_text())
    assert data["ok"] is True and data["n"] == 3 and data["states"] == 60
    rows = {(row["quantity"], row["engine"]) for row in data["rows"]}
    arm = as_chain(uniform_model(3))       # what the planar arm has (no frames, no contacts)
    offered = {r.symbol for f, r in COMPARED if f.available(arm, Build.BAKED)} | {"Cmat_qd"}
    for key, _ in QUANTITIES:
        if key in offered:
            assert (key, "pinocchio") in rows and ((key, "mujoco") in rows) == (key not in ("dID", "dFD"))
        else:
            assert (key, "pinocchio") not in rows
    assert ("traj_q", "mujoco") in rows and ("traj_qd", "pinocchio") in rows
    assert all(row["ok"] for row in data["rows"])
    assert data["versions"]["pinocchio"] and data["versions"]["mujoco"]
    # the harness ran: its CSV is in the build directory
    t, q, qd = read_trajectory_csv(tmp_path / "compare_planar3" / "planar3_compare_case.csv", 3)
    assert t.shape == (1001,) and q.shape == qd.shape == (1001, 3)


def test_cli_exits_non_zero_over_tolerance(tmp_path):
    r = _cli("compare", "--links", "2", "--states", "10", "--no-trajectory", "--rtol", "1e-30",
             "--build", str(tmp_path))
    assert r.returncode == 1
    assert "OVER TOLERANCE" in r.stdout
    data = json.loads((tmp_path / "planar2_compare.json").read_text())
    assert data["ok"] is False


def test_float_trajectory_tolerance_follows_the_arms_sensitivity(tmp_path):
    """A light arm that the paper's 20 N m spins fast drifts 2e-3 rad in float, legitimately:
    its tolerance grows with its measured sensitivity, while a wrong model still fails."""
    links = [{"length": a, "mass": m} for a, m in ((0.6, 2.0), (0.5, 1.5), (0.4, 1.0))]
    light = tmp_path / "light3.toml"
    light.write_text('name = "light3"\n' + "".join(
        f"[[link]]\nlength = {l['length']}\nmass = {l['mass']}\n" for l in links))
    r = _cli("compare", "--model", str(light), "--precision", "float", "--states", "20",
             "--engines", "pinocchio", "--build", str(tmp_path / "b"))
    assert r.returncode == 0, r.stdout + r.stderr
    data = json.loads((tmp_path / "b" / "light3_compare.json").read_text())
    assert data["traj_tol"] > 1e-3                        # far above the paper arm's floor
    # the float C of this arm against the engine of one 1 % heavier: the trajectory fails
    model = model_from_dict({"name": "light3", "link": links})
    built = build(model, tmp_path / "w", GenerationOptions(precision="float"))
    wrong = replace(model, links=(replace(model.links[0], mass=2.02),) + model.links[1:])
    report = compare(wrong, states=2, options=GenerationOptions(precision="float"), engines=["pinocchio"],
                     arm=built.arm, harness=built.harness, build_dir=tmp_path / "w")
    assert {r.quantity for r in report.failures()} >= {"traj_q", "traj_qd"}, report.table()


def test_compare_takes_the_generation_options_and_the_case(tmp_path):
    r = _cli("compare", "--links", "2", "--states", "20", "--params", "runtime", "--trig", "libm",
             "--forward-dynamics", "ldlt", "--amplitude", "5", "--duration", "0.2",
             "--out", str(tmp_path / "src"), "--build", str(tmp_path / "b"))
    assert r.returncode == 0, r.stdout + r.stderr
    header = (tmp_path / "src" / "planar2.h").read_text()
    assert "params runtime, trig libm, forward dynamics ldlt" in header
    t, _, _ = read_trajectory_csv(tmp_path / "b" / "compare_planar2" / "planar2_compare_case.csv", 2)
    assert t[-1] == pytest.approx(0.2)


@pytest.mark.parametrize("args, message", [
    (["--seed", "-1"], "--seed must be >= 0"),
    (["--states", "1000000000"], "--states must be between 1 and"),
    (["--states", "1e9"], "'1e9' is not a whole number"),
    (["--states", "0"], "--states"),
    (["--rtol", "-1"], "--rtol"),
    (["--engines", "drake"], "unknown engine"),
    (["--engines", ","], "at least one"),
    (["--links", "0"], "at least 1"),
])
def test_cli_refuses_bad_options(tmp_path, args, message):
    r = _cli("compare", "--links", "2", *args, "--build", str(tmp_path))
    assert r.returncode == 2 and message in r.stderr and len(r.stderr.splitlines()) == 1, r.stderr
    assert not list(tmp_path.iterdir())             # nothing built, nothing written


def test_cli_refuses_bad_output_paths_before_any_work(tmp_path):
    a_file = tmp_path / "file"
    a_file.write_text("x")
    for args, message in ((["--json", str(a_file / "r.json")], "is a file, not a directory"),
                          (["--build", str(a_file)], "is a file, not a directory"),
                          (["--json", str(tmp_path)], "is a directory")):
        r = _cli("compare", "--links", "2", "--build", str(tmp_path / "b"), *args)
        assert r.returncode == 2 and message in r.stderr and len(r.stderr.splitlines()) == 1, r.stderr
    assert sorted(p.name for p in tmp_path.iterdir()) == ["file"]


def test_compare_runs_on_a_tree(tmp_path):
    """The Panda with its fingers as a 9-joint tree (the mimic finger read as independent, as
    Pinocchio's parser reads it): every function the registry offers a tree, forward_kinematics'
    joint origins among them and no tip_jacobian, within tolerance of Pinocchio's own parse of
    the URDF and of MuJoCo, and the released-brakes trajectory; at -O0 (SWEEP_FLAGS)."""
    from generator.model.robots import erd_path
    from generator.model.urdf import load_urdf
    model = load_urdf(erd_path("panda_description/urdf/panda.urdf"), mimic="independent")
    assert model.n == 9 and model.parents[-2:] == (6, 6)
    report = compare(model, states=10, build_dir=tmp_path, extra_flags=SWEEP_FLAGS)
    assert report.ok, report.table()
    compared = {r.label for r in report.rows}
    assert "forward_kinematics" in compared and "tip_jacobian" not in compared
    assert {"forward_dynamics_derivatives", "released brakes q"} <= compared


def test_compare_locks_the_file_as_the_loader_did(tmp_path):
    """Fingers locked at 3 cm (--lock): Pinocchio's parse of the URDF locks them at the same
    values (model.locked), so the generated C agrees with it (at 0 its H would be off by 3e-5)."""
    from generator.model.robots import erd_path
    from generator.model.urdf import load_urdf
    lock = {"panda_finger_joint1": 0.03, "panda_finger_joint2": 0.03}
    model = load_urdf(erd_path("panda_description/urdf/panda.urdf"), lock=lock)
    assert dict(model.locked) == lock
    report = compare(model, states=5, trajectory=False, build_dir=tmp_path, extra_flags=SWEEP_FLAGS)
    assert report.ok, report.table()
