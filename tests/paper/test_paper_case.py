"""The paper's 7-link case through the real harness binary, against Pinocchio's ABA + RK4."""
from __future__ import annotations

import subprocess
import sys

import numpy as np
import pytest

from generator.verification.engines import PinocchioArm
from generator.model.planar import uniform_model
from generator.model.planar_loader import as_chain
from generator.cli import _case_from_args, parser
from generator.verification.paper_case import PAPER, TrajectoryFileError, default_case, read_trajectory_csv
from conftest import DATA


def test_harness_reproduces_paper_case(tmp_path):
    out, build = tmp_path / "gen", tmp_path / "build"
    run = subprocess.run([sys.executable, "-m", "generator", "simulate", "--links", "7",
                          "--out", str(out), "--build", str(build)],
                         capture_output=True, text=True, check=True)
    assert "q(1 s) =" in run.stdout and str(build / "planar7_paper_case.csv") in run.stdout
    csv = np.loadtxt(build / "planar7_paper_case.csv", delimiter=",", skiprows=2)   # stamp, header
    # the harness's defaults are the paper case's (templates/sim.c.j2 gets them from PAPER)
    assert csv.shape == (PAPER.steps + 1, 15)
    np.testing.assert_allclose(csv[:, 0], np.arange(PAPER.steps + 1) * PAPER.step, rtol=0, atol=1e-15)

    # Independent path: Pinocchio's articulated-body algorithm under the same RK4 scheme.
    t, q, qd = PinocchioArm(uniform_model(7)).simulate(PAPER.duration, PAPER.step, PAPER.torque(),
                                                        np.zeros(7), np.zeros(7))
    assert np.abs(csv[:, 1:8] - q).max() < 1e-10
    assert np.abs(csv[:, 8:15] - qd).max() < 1e-9
    printed = [float(x) for x in run.stdout.split("=")[1].split("rad")[0].split()]
    assert np.abs(np.array(printed) - q[-1]).max() < 1e-10

    # The paper's qualitative result: the torques cannot hold the arm up; it sags (q1 < 0).
    assert q[-1][0] < -1.0


def test_harness_rejects_bad_options(tmp_path):
    subprocess.run([sys.executable, "-m", "generator", "simulate", "--links", "2",
                    "--out", str(tmp_path), "--build", str(tmp_path), "--duration", "0.01"],
                   capture_output=True, check=True)
    exe = tmp_path / "planar2_sim"
    for args in (["--step", "abc"], ["--step", "0"], ["--bogus", "1"], ["--duration"]):
        r = subprocess.run([str(exe), *args], capture_output=True, text=True)
        assert r.returncode == 2 and "planar2_sim:" in r.stderr


def test_command_line_defaults_are_the_paper_case():
    args = parser().parse_args(["simulate"])
    # options not given are None (simulate --trajectory refuses those given); the case fills them in
    assert _case_from_args(args, as_chain(uniform_model(7))) == PAPER
    assert args.amplitude is None and default_case(as_chain(uniform_model(7))) is PAPER   # planar: the paper's torque


def test_default_step_is_one_friction_leaves_stable():
    """Heavy viscous friction on a light arm: RK4 at 1 ms diverges (h lambda > 2.78 for the
    fastest decay rate lambda of H^-1 D), the default case's step does not."""
    import dataclasses
    from generator.verification.paper_case import stable_step
    base = as_chain(uniform_model(3))
    model = dataclasses.replace(base, joints=tuple(dataclasses.replace(j, viscous_friction=400.0) for j in base.joints))
    engine = PinocchioArm(model)
    fastest = max(np.linalg.eigvals(np.linalg.solve(engine.mass_matrix(np.zeros(3)), 400.0 * np.eye(3))).real)
    step = stable_step(model)
    assert PAPER.step * fastest > 2.8 and step * fastest <= 2 < 2 * step * fastest and step < PAPER.step
    assert default_case(model) == dataclasses.replace(PAPER, step=step) and stable_step(base) == PAPER.step
    zero = np.zeros(3)
    with np.errstate(all="ignore"):
        _, diverging, _ = engine.simulate(0.1, PAPER.step, PAPER.torque(3), zero, zero)
    _, q, _ = engine.simulate(0.1, step, PAPER.torque(3), zero, zero)
    assert not np.all(np.abs(diverging) < 1e3) and np.all(np.abs(q) < 1)


def test_one_trajectory_reader_for_harness_and_stored_runs(tmp_path):
    t, q, qd = read_trajectory_csv(DATA / "paper_case_pinocchio.csv", PAPER.n)   # the engines' run
    assert q.shape == qd.shape == (len(t), PAPER.n) and t[-1] == pytest.approx(PAPER.duration)
    header = "t,q1,qd1\n"
    for text, problem in ((None, "does not exist"), ("t,q1,q2,qd1,qd2\n0,0,0,0,0\n1,1,1,1,1\n", "do not match"),
                          (header + "0,0,0\n1,x,1\n", "numbers"), (header + "0,0,0\n", "two rows"),
                          (header + "0,0,0\n1,1_0,1\n", "numbers"), (header + "0,0,0\n1,\u0661,1\n", "numbers")):
        path = tmp_path / "case.csv"
        path.unlink(missing_ok=True)
        if text is not None:
            path.write_text(text)
        with pytest.raises(TrajectoryFileError, match=problem):
            read_trajectory_csv(path, 1)
