"""The paper's figures: PNG files produced and non-trivial (size, image dimensions), not pixels."""
from __future__ import annotations

import struct
import subprocess
import sys
from pathlib import Path

import matplotlib  # noqa: F401  (a test dependency: the figures are part of the suite)
import numpy as np

from generator.model import uniform_model

DATA = Path(__file__).resolve().parent / "data"
EXPECTED = {"joint_angles": (800, 500), "joint_velocities": (800, 500), "poses": (700, 700)}


def png_size(path: Path) -> tuple[int, int]:
    head = path.read_bytes()[:24]
    assert head[:8] == b"\x89PNG\r\n\x1a\n" and head[12:16] == b"IHDR", f"{path} is not a PNG"
    return struct.unpack(">II", head[16:24])


def _cli(*args):
    return subprocess.run([sys.executable, "-m", "generator", *args], capture_output=True, text=True)


def _check_figures(out: Path, name: str):
    for figure, size in EXPECTED.items():
        path = out / f"{name}_{figure}.png"
        assert path.exists(), path
        assert path.stat().st_size > 15_000, f"{path} is suspiciously small"
        assert png_size(path) == size


def test_plots_from_the_harness(tmp_path):
    r = _cli("plots", "--links", "3", "--build", str(tmp_path))
    assert r.returncode == 0, r.stderr
    assert (tmp_path / "planar3_paper_case.csv").exists()       # the harness ran
    _check_figures(tmp_path, "planar3")
    assert "figures from" in r.stdout


def test_plots_from_the_stored_paper_case_csv(tmp_path):
    """The stored engine reference (with '#' comment lines) plots as the paper's Figures 2-4."""
    from generator.plots import plot_paper_figures
    paths = plot_paper_figures(DATA / "paper_case_pinocchio.csv", uniform_model(7), tmp_path)
    assert [p.name for p in paths] == [f"planar7_{f}.png" for f in EXPECTED]
    _check_figures(tmp_path, "planar7")
    # and through the command line with --csv and --png-dir
    r = _cli("plots", "--links", "7", "--csv", str(DATA / "paper_case_mujoco.csv"),
             "--png-dir", str(tmp_path / "png"), "--build", str(tmp_path / "unused"))
    assert r.returncode == 0, r.stderr
    _check_figures(tmp_path / "png", "planar7")
    assert not (tmp_path / "unused").exists()                   # no simulation was run


def test_pose_geometry_and_instants():
    from generator.plots import joint_positions, pose_indices
    model = uniform_model(3)
    p = joint_positions(model, [np.pi / 2, -np.pi / 2, 0.0])
    np.testing.assert_allclose(p, [[0, 0], [0, 1], [1, 1], [2, 1]], atol=1e-15)
    assert pose_indices(1001) == [0, 250, 500, 750, 1000]


def test_plots_refuses_a_csv_of_another_arm(tmp_path):
    r = _cli("plots", "--links", "3", "--csv", str(DATA / "paper_case_pinocchio.csv"),
             "--build", str(tmp_path))
    assert r.returncode == 2 and "do not match a 3-link arm" in r.stderr
    r = _cli("plots", "--links", "3", "--csv", str(tmp_path / "missing.csv"), "--build", str(tmp_path))
    assert r.returncode == 2 and "does not exist" in r.stderr
    assert not list(tmp_path.glob("*.png"))
