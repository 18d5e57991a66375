"""The paper's figures: PNG files produced and non-trivial (size, image dimensions), not pixels."""
from __future__ import annotations

import os
import struct
import subprocess
import sys
from pathlib import Path

import matplotlib  # noqa: F401  (a test dependency: the figures are part of the suite)
import numpy as np

from generator.model.planar import uniform_model
from conftest import DATA, MODELS
from generator.model.planar_loader import as_chain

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
    from generator.tools.plots import plot_paper_figures
    paths = plot_paper_figures(DATA / "paper_case_pinocchio.csv", as_chain(uniform_model(7)), tmp_path)
    assert [p.name for p in paths] == [f"planar7_{f}.png" for f in EXPECTED]
    _check_figures(tmp_path, "planar7")
    # and through the command line with --csv and --png-dir
    r = _cli("plots", "--links", "7", "--csv", str(DATA / "paper_case_mujoco.csv"),
             "--png-dir", str(tmp_path / "png"), "--build", str(tmp_path / "unused"))
    assert r.returncode == 0, r.stderr
    _check_figures(tmp_path / "png", "planar7")
    assert not (tmp_path / "unused").exists()                   # no simulation was run


def test_pose_geometry_and_instants():
    from generator.tools.plots import joint_positions, pose_indices
    model = as_chain(uniform_model(3))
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


# -- spatial chains (URDF, DH): joint angles, velocities and the tip's path in 3-D --------------

CHAIN_EXPECTED = {"joint_angles": (800, 500), "joint_velocities": (800, 500), "tip_path": (700, 700)}


def _chain_models():
    from generator.model.loaders import load_any_model
    return {"scara_dh": load_any_model(MODELS / "scara_dh.toml"),         # DH, with a prismatic joint
            "panda": load_any_model(MODELS / "panda_overlay.toml")}        # URDF (example-robot-data)


def test_chain_positions_are_pinocchios_frames():
    """The points the 3-D figure draws: every body frame's origin and the tip, as Pinocchio places them."""
    from generator.verification.engines import get_engine
    from generator.tools.plots import chain_positions
    rng = np.random.default_rng(3)
    for model in _chain_models().values():
        engine = get_engine("pinocchio")(model)
        for q in rng.uniform(-2, 2, (5, model.n)):
            p = chain_positions(model, q)
            np.testing.assert_allclose(p[0], 0, atol=0)
            np.testing.assert_allclose(p[1:-1], engine.joint_origins(q), atol=1e-14)
            np.testing.assert_allclose(p[-1], engine.forward_kinematics(q)[:3, 3], atol=1e-14)


def _write_run(path: Path, n: int, samples: int = 201):
    t = np.linspace(0, 1, samples)
    q = np.sin(np.outer(t, np.arange(1, n + 1)) * 2)
    qd = 2 * np.arange(1, n + 1) * np.cos(np.outer(t, np.arange(1, n + 1)) * 2)
    header = ",".join(["t"] + [f"q{i}" for i in range(1, n + 1)] + [f"qd{i}" for i in range(1, n + 1)])
    path.write_text(header + "\n" + "\n".join(",".join(repr(float(v)) for v in (t[k], *q[k], *qd[k]))
                                                for k in range(samples)) + "\n")
    return t, q


def test_a_urdf_chain_plots_its_tip_path_in_3d(tmp_path):
    """The Panda (URDF): the three figures; the 3-D figure's path is Pinocchio's tip over the run,
    and its five arms are drawn at the instants their labels give."""
    from matplotlib.figure import Figure
    from generator.verification.engines import get_engine
    from generator.tools.plots import _tip_path, plot_paper_figures, pose_indices
    model = _chain_models()["panda"]
    t, q = _write_run(tmp_path / "run.csv", model.n)
    paths = plot_paper_figures(tmp_path / "run.csv", model, tmp_path / "png")
    assert [p.name for p in paths] == [f"panda_{f}.png" for f in CHAIN_EXPECTED]
    for figure, size in CHAIN_EXPECTED.items():
        path = tmp_path / "png" / f"panda_{figure}.png"
        assert path.stat().st_size > 15_000 and png_size(path) == size
    ax = _tip_path(Figure, model, t, q).axes[0]
    assert ax.name == "3d"
    engine = get_engine("pinocchio")(model)
    path = np.array(ax.lines[0].get_data_3d()).T
    np.testing.assert_allclose(path, [engine.forward_kinematics(qk)[:3, 3] for qk in q], atol=1e-14)
    for line, k in zip(ax.lines[1:6], pose_indices(len(t))):
        assert line.get_label() == f"t = {t[k]:.2f} s"
        np.testing.assert_allclose(np.array(line.get_data_3d()).T[-1], path[k], atol=1e-14)


def test_plots_of_a_dh_model_from_the_command_line(tmp_path):
    """make plots MODEL=models/scara_dh.toml: simulated by the harness, three PNGs, no traceback."""
    r = _cli("plots", "--model", str(MODELS / "scara_dh.toml"), "--build", str(tmp_path))
    assert r.returncode == 0 and "Traceback" not in r.stderr, r.stderr
    assert (tmp_path / "scara_simulation.csv").exists()
    for figure, size in CHAIN_EXPECTED.items():
        path = tmp_path / f"scara_{figure}.png"
        assert path.stat().st_size > 15_000 and png_size(path) == size
    assert not (tmp_path / "scara_poses.png").exists()


def test_plots_csv_goes_through_the_safe_reader(tmp_path):
    """A FIFO, /dev/zero and a file above --max-csv-mb are refused in one line, unread."""
    fifo = tmp_path / "fifo.csv"
    os.mkfifo(fifo)
    big = tmp_path / "big.csv"
    with open(big, "wb") as fh:
        fh.truncate(3 * 10**6)                       # sparse: 3 MB of zeros, read instantly if read
    for csv, fragment, extra in ((fifo, "is not a regular file", ()), ("/dev/zero", "is not a regular file", ()),
                                 (big, "larger than the 2000000-byte limit", ("--max-csv-mb", "2"))):
        r = subprocess.run([sys.executable, "-m", "generator", "plots", "--links", "2", "--csv", str(csv),
                            "--build", str(tmp_path / "b"), *extra], capture_output=True, text=True, timeout=120)
        _one_error_line(r, fragment)
    assert not list(tmp_path.glob("**/*.png"))


def test_a_failed_harness_leaves_no_csv_and_plots_checks_the_rows(tmp_path, capsys):
    """The harness writes <csv>.partial and renames it when complete; a CSV that lacks rows (an
    older harness's, cut short) is refused with --csv and simulated anew by default."""
    from generator.cli import main
    build, gen = tmp_path / "build", tmp_path / "gen"
    assert main(["simulate", "--links", "2", "--duration", "0.2", "--out", str(gen), "--build", str(build)]) == 0
    csv = build / "planar2_paper_case.csv"
    complete = csv.read_text()
    harness = build / "planar2_sim"
    for args, status in ((["--amplitude", "1e12", "--step", "0.1", "--duration", "100"], 1),
                         (["--duration", "1e300", "--step", "1e-300"], 2)):      # lround would overflow
        run = subprocess.run([str(harness), "--csv", str(csv), *args], capture_output=True, text=True, timeout=60)
        assert run.returncode == status, run.stderr
        assert csv.read_text() == complete and sorted(p.name for p in build.glob("*.csv*")) == [csv.name]
    lines = complete.splitlines()
    csv.write_text("\n".join(lines[:-5]) + "\n")           # 0.2 s announced, 0.195 s there
    r = _cli("plots", "--links", "2", "--csv", str(csv), "--build", str(tmp_path / "b2"))
    _one_error_line(r, "rows of the 201 its first line announces")
    capsys.readouterr()
    assert main(["plots", "--links", "2", "--duration", "0.2", "--build", str(build)]) == 0
    assert "plotting it" not in capsys.readouterr().out and csv.read_text() == complete
