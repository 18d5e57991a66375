"""The package installs like any other: a wheel built from the checkout, installed into a
fresh environment, generates and compiles from there (templates and firmware sources are
package data, not files beside a checkout)."""
from __future__ import annotations

import os
import re
import shutil
import subprocess
import sys
import sysconfig
import tomllib
import zipfile
from pathlib import Path

import pytest

from generator import __version__
from generator.runtime.build import STRICT_FLAGS, compiler
from generator.model.planar import uniform_model
from generator.emission.render import generate
from conftest import ROOT

# What the wheel is built from (copied, so the build leaves nothing in the checkout).
SOURCES = ("pyproject.toml", "README.md", "generator", "templates", "firmware")


PIP = [sys.executable, "-m", "pip", "--disable-pip-version-check", "--no-input"]


def _source_copy(tmp_path: Path) -> Path:
    src = tmp_path / "src"
    src.mkdir()
    for name in SOURCES:
        path = ROOT / name
        if path.is_dir():
            shutil.copytree(path, src / name, symlinks=True, ignore=shutil.ignore_patterns("__pycache__"))
        else:
            shutil.copy(path, src / name)
    return src


def _without_engines(argv: list[str]) -> str:
    """A python -c script: robot-codegen argv as if Pinocchio and MuJoCo were not installed."""
    return ("import sys; sys.modules['pinocchio'] = sys.modules['mujoco'] = None; "
            f"from generator.cli import main; raise SystemExit(main({argv!r}))")


def test_missing_extras_are_advised_for_a_checkout(tmp_path, monkeypatch):
    """In the checkout: the make target and the editable install of this checkout."""
    blocked = _without_engines(["compare", "--links", "2", "--build", str(tmp_path)])
    r = subprocess.run([sys.executable, "-c", blocked], cwd=ROOT, capture_output=True, text=True, timeout=120)
    assert r.returncode == 2 and r.stderr.count("\n") == 1, r.stderr
    assert f'pip install -e ".[reference]" in {ROOT}' in r.stderr and "make compare" in r.stderr, r.stderr
    extras = tomllib.loads((ROOT / "pyproject.toml").read_text(encoding="utf-8"))["project"]["optional-dependencies"]
    assert {"pin", "mujoco", "example-robot-data"} == {re.split("[<>=]", d)[0] for d in extras["reference"]}
    # and the same words for an installed copy, from robots' erd: error
    import importlib.metadata
    from generator import extras
    from generator.model import robots
    from generator.model.planar import ModelError

    def not_installed(name):
        raise importlib.metadata.PackageNotFoundError(name)
    monkeypatch.setattr(importlib.metadata, "distribution", not_installed)
    with pytest.raises(ModelError, match=re.escape("make robots")):
        robots.erd_robots_dir()
    monkeypatch.setattr(extras, "source_checkout", lambda: None)
    with pytest.raises(ModelError) as raised:
        robots.erd_robots_dir()
    assert str(raised.value).endswith('install with pip install "robot-dynamics-codegen[robots]"')


def _purelib(python: Path) -> Path:
    return Path(subprocess.run([str(python), "-c", "import sysconfig; print(sysconfig.get_path('purelib'))"],
                               check=True, capture_output=True, text=True).stdout.strip())


def _fresh_venv(venv: Path, dependencies: bool = True) -> Path:
    """A fresh environment without pip of its own (its python); with `dependencies`, a path
    entry to the test environment's site-packages gives it sympy, jinja2, numpy, setuptools."""
    subprocess.run([sys.executable, "-m", "venv", "--without-pip", str(venv)], check=True)
    python = venv / "bin" / "python"
    if dependencies:
        (_purelib(python) / "dependencies.pth").write_text(sysconfig.get_path("purelib") + "\n")
    return python


@pytest.mark.slow
def test_make_installs_editable_without_the_setuptools_banner(tmp_path):
    """Every editable install of the Makefile goes through PIP_EDITABLE, and its warning
    filter removes setuptools' "Editable installation." banner from pip's --quiet output."""
    makefile = (ROOT / "Makefile").read_text(encoding="utf-8")
    definition = re.search(r'^PIP_EDITABLE := PYTHONWARNINGS="([^"]+)" \$\(PIP_INSTALL\) -e$',
                           makefile, re.M)
    assert definition
    assert not re.search(r"pip install.* -e", makefile.replace(definition.group(0), "")), \
        "an editable install that bypasses PIP_EDITABLE"
    src = _source_copy(tmp_path)

    def install(extra_env) -> str:
        venv = tmp_path / f"venv{len(extra_env)}"
        python = _fresh_venv(venv)
        run = subprocess.run([*PIP, "--python", str(python), "install", "--quiet",
                              "--no-deps", "--no-build-isolation", "--no-index", "-e", str(src)],
                             capture_output=True, text=True, env={**os.environ, **extra_env}, timeout=300)
        assert run.returncode == 0, run.stderr
        return run.stdout + run.stderr

    # (the locked setuptools prints it; one that does not makes the filter dead code: remove it)
    assert "Editable installation" in install({})
    assert install({"PYTHONWARNINGS": definition.group(1)}).strip() == ""


@pytest.mark.slow
def test_wheel_installs_generates_and_compiles_outside_the_checkout(tmp_path):
    src = _source_copy(tmp_path)
    dist = tmp_path / "dist"
    pip = PIP
    subprocess.run([*pip, "wheel", "--quiet", "--no-deps", "--no-build-isolation", "--no-index",
                    "-w", str(dist), str(src)], check=True, capture_output=True)
    wheel = next(dist.glob("robot_dynamics_codegen-*.whl"))
    assert wheel.name.startswith(f"robot_dynamics_codegen-{__version__}-")
    names = set(zipfile.ZipFile(wheel).namelist())
    assert {"generator/templates/header.h.j2", "generator/templates/source.c.j2",
            "generator/templates/simd/simd.c.j2", "generator/templates/simd/simd_functions.j2",
            "generator/templates/parallel/parallel.c.j2",
            "generator/firmware_sources/main.c", "generator/firmware_sources/mps2_an386.ld"} <= names

    venv = tmp_path / "venv"
    # (the dependencies' path entry after the install: pip must not see the checkout's
    # editable install there)
    python = _fresh_venv(venv, dependencies=False)
    subprocess.run([*pip, "--python", str(python), "install", "--quiet", "--no-deps", "--no-index",
                    str(wheel)], check=True, capture_output=True)
    site = _purelib(python)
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
    # without the engines, compare's advice is for a pip user: the extra, no checkout, no make
    blocked = _without_engines(["compare", "--links", "2", "--build", str(work / "b")])
    r = subprocess.run([str(python), "-c", blocked], cwd=work, capture_output=True, text=True)
    assert r.returncode == 2 and r.stderr.count("\n") == 1, r.stderr
    assert 'pip install "robot-dynamics-codegen[reference]"' in r.stderr and "make" not in r.stderr, r.stderr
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
