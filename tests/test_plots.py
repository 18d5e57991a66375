"""The paper's figures: PNG files produced and non-trivial (size, image dimensions), not pixels."""
from __future__ import annotations

import os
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


def _one_error_line(r, fragment):
    lines = r.stderr.strip().splitlines()
    assert r.returncode == 2 and len(lines) == 1 and lines[0].startswith("robot-codegen: error: "), r.stderr
    assert fragment in lines[0], r.stderr


def test_plots_reuses_the_csv_of_the_same_generation_and_case(tmp_path, capsys):
    """make run, then make plots: the CSV is plotted, not simulated anew and overwritten."""
    from generator.cli import main
    build = tmp_path / "build"
    assert main(["simulate", "--links", "2", "--duration", "0.2", "--out", str(tmp_path / "gen"),
                 "--build", str(build)]) == 0
    csv = build / "planar2_paper_case.csv"
    written = csv.stat().st_mtime_ns
    capsys.readouterr()
    assert main(["plots", "--links", "2", "--duration", "0.2", "--build", str(build)]) == 0
    assert "is from this generation and case: plotting it" in capsys.readouterr().out
    assert csv.stat().st_mtime_ns == written and not (build / "plots_planar2").exists()
    # another case (or generation) is simulated anew
    assert main(["plots", "--links", "2", "--duration", "0.3", "--build", str(build)]) == 0
    assert "plotting it" not in capsys.readouterr().out and csv.stat().st_mtime_ns != written


def test_plots_refuses_a_csv_with_nan_and_a_png_dir_that_is_a_file(tmp_path):
    lines = (DATA / "paper_case_pinocchio.csv").read_text().splitlines()
    fields = lines[-3].split(",")
    fields[2] = "nan"
    lines[-3] = ",".join(fields)
    bad = tmp_path / "nan.csv"
    bad.write_text("\n".join(lines) + "\n")
    r = _cli("plots", "--links", "7", "--csv", str(bad), "--build", str(tmp_path / "b"))
    _one_error_line(r, "is not finite")
    (tmp_path / "file").write_text("x")
    r = _cli("plots", "--links", "7", "--csv", str(DATA / "paper_case_pinocchio.csv"),
             "--png-dir", str(tmp_path / "file"), "--build", str(tmp_path / "b"))
    _one_error_line(r, "--png-dir")
    assert not list(tmp_path.glob("**/*.png"))


def test_a_full_disk_leaves_no_png_behind(tmp_path):
    """Writes beyond RLIMIT_FSIZE fail with EFBIG as on a full disk (SIGXFSZ ignored)."""
    import resource
    import signal

    def small_files():
        signal.signal(signal.SIGXFSZ, signal.SIG_IGN)
        resource.setrlimit(resource.RLIMIT_FSIZE, (20_000, 20_000))

    args = ["plots", "--links", "7", "--csv", str(DATA / "paper_case_pinocchio.csv"), "--build", str(tmp_path)]
    assert _cli(*args, "--png-dir", str(tmp_path / "warm")).returncode == 0     # caches warmed
    r = subprocess.run([sys.executable, "-m", "generator", *args, "--png-dir", str(tmp_path / "png")],
                       capture_output=True, text=True, preexec_fn=small_files,
                       env={**os.environ, "PYTHONDONTWRITEBYTECODE": "1"})
    assert r.returncode == 2 and "Traceback" not in r.stderr and len(r.stderr.strip().splitlines()) == 1, r.stderr
    assert "nothing was written" in r.stderr
    assert not (tmp_path / "png").exists() or not list((tmp_path / "png").iterdir())
