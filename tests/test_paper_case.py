"""The paper's 7-link case through the real harness binary, against Pinocchio's ABA + RK4."""
from __future__ import annotations

import math
import subprocess
import sys

import numpy as np

from generator.engines import PinocchioArm
from generator.model import uniform_model


def paper_torque(t, q, qd):
    return np.full(7, 20.0 * math.sin(2.0 * math.pi * t))


def test_harness_reproduces_paper_case(tmp_path):
    out, build = tmp_path / "gen", tmp_path / "build"
    run = subprocess.run([sys.executable, "-m", "generator", "simulate", "--links", "7",
                          "--out", str(out), "--build", str(build)],
                         capture_output=True, text=True, check=True)
    assert "q(1 s) =" in run.stdout and str(build / "planar7_paper_case.csv") in run.stdout
    csv = np.loadtxt(build / "planar7_paper_case.csv", delimiter=",", skiprows=2)   # stamp, header
    assert csv.shape == (1001, 15)
    np.testing.assert_allclose(csv[:, 0], np.arange(1001) * 1e-3, rtol=0, atol=1e-15)

    # Independent path: Pinocchio's articulated-body algorithm under the same RK4 scheme.
    t, q, qd = PinocchioArm(uniform_model(7)).simulate(1.0, 1e-3, paper_torque, np.zeros(7), np.zeros(7))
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
