"""The package installs like any other: a wheel built from the checkout, installed into a
fresh environment, generates and compiles from there (templates and firmware sources are
package data, not files beside a checkout)."""
from __future__ import annotations

import shutil
import subprocess
import sys
import sysconfig
import zipfile
from pathlib import Path

import pytest

from generator import __version__
from generator.build import STRICT_FLAGS, compiler
from generator.model import uniform_model
from generator.render import generate

ROOT = Path(__file__).resolve().parents[1]
# What the wheel is built from (copied, so the build leaves nothing in the checkout).
SOURCES = ("pyproject.toml", "README.md", "generator", "templates", "firmware")


@pytest.mark.slow
def test_wheel_installs_generates_and_compiles_outside_the_checkout(tmp_path):
    src = tmp_path / "src"
    src.mkdir()
    for name in SOURCES:
        path = ROOT / name
        if path.is_dir():
            shutil.copytree(path, src / name, symlinks=True, ignore=shutil.ignore_patterns("__pycache__"))
        else:
            shutil.copy(path, src / name)
    dist = tmp_path / "dist"
    pip = [sys.executable, "-m", "pip", "--disable-pip-version-check", "--no-input"]
    subprocess.run([*pip, "wheel", "--quiet", "--no-deps", "--no-build-isolation", "--no-index",
                    "-w", str(dist), str(src)], check=True, capture_output=True)
    wheel = next(dist.glob("robot_dynamics_codegen-*.whl"))
    assert wheel.name.startswith(f"robot_dynamics_codegen-{__version__}-")
    names = set(zipfile.ZipFile(wheel).namelist())
    assert {"generator/templates/header.h.j2", "generator/templates/source.c.j2",
            "generator/firmware_sources/main.c", "generator/firmware_sources/mps2_an386.ld"} <= names

    # a fresh environment: no pip of its own, the test environment's site-packages for the
    # dependencies (sympy, jinja2, numpy) only through a path entry, so the editable install
    # of the checkout is not seen
    venv = tmp_path / "venv"
    subprocess.run([sys.executable, "-m", "venv", "--without-pip", str(venv)], check=True)
    python = venv / "bin" / "python"
    site = Path(subprocess.run([str(python), "-c", "import sysconfig; print(sysconfig.get_path('purelib'))"],
                               check=True, capture_output=True, text=True).stdout.strip())
    subprocess.run([*pip, "--python", str(python), "install", "--quiet", "--no-deps", "--no-index",
                    str(wheel)], check=True, capture_output=True)
    (site / "dependencies.pth").write_text(sysconfig.get_path("purelib") + "\n")

    work = tmp_path / "work"
    work.mkdir()
    out = work / "out"
    for script in ("robot-codegen", "planar-codegen"):
        r = subprocess.run([str(venv / "bin" / script), "generate", "--links", "2", "--out", str(out)],
                           cwd=work, capture_output=True, text=True, env={"PATH": "/usr/bin:/bin"})
        assert r.returncode == 0, r.stderr
    where = subprocess.run([str(python), "-c", "import generator; print(generator.__file__)"], cwd=work,
                           capture_output=True, text=True, check=True).stdout
    assert where.startswith(str(site)), where
    # the installed templates are the checkout's: the same files, byte for byte
    for name, text in generate(uniform_model(2)).files.items():
        assert (out / name).read_text() == text, name
    subprocess.run([*compiler(), *STRICT_FLAGS, "-O1", str(out / "planar2.c"), str(out / "planar2_sim.c"),
                    "-lm", "-o", str(work / "sim")], check=True)
    run = subprocess.run([str(work / "sim"), "--duration", "0.01", "--csv", str(work / "c.csv")],
                         capture_output=True, text=True, check=True)
    assert "q(0.01 s) =" in run.stdout


def _locked() -> dict[str, str]:
    from packaging.utils import canonicalize_name
    pins = {}
    for line in (ROOT / "constraints.txt").read_text().splitlines():
        if line and not line.startswith("#"):
            name, _, version = line.partition("==")
            assert version, f"constraints.txt: {line!r} is not name==version"
            pins[canonicalize_name(name)] = version
    return pins


def test_every_dependency_is_locked_within_its_range():
    """constraints.txt pins every requirement of pyproject.toml (extras included) to a version
    inside the range pyproject.toml gives users."""
    import tomllib
    from packaging.requirements import Requirement
    from packaging.utils import canonicalize_name
    project = tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]
    requirements = [*project["dependencies"], *(r for rs in project["optional-dependencies"].values() for r in rs)]
    pins = _locked()
    for text in requirements:
        req = Requirement(text)
        name = canonicalize_name(req.name)
        assert name in pins, f"{req.name} is not in constraints.txt (make lock)"
        assert req.specifier.contains(pins[name], prereleases=True), \
            f"constraints.txt pins {req.name}=={pins[name]}, outside pyproject.toml's {req.specifier}"


def test_the_test_environment_is_the_locked_one():
    """The suite runs on the locked versions (make installs them with -c constraints.txt): a result
    must not depend on which scipy was newest the day the environment was made."""
    from importlib.metadata import version
    from packaging.utils import canonicalize_name
    for name in ("numpy", "scipy", "sympy", "jinja2", "pin", "mujoco", "example-robot-data", "pytest"):
        installed = version(name)
        assert installed == _locked()[canonicalize_name(name)], \
            f"{name} {installed} is installed, constraints.txt locks {_locked()[canonicalize_name(name)]}: make reinstalls"
