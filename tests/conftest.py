"""Shared fixtures and helpers of every tier (tests/unit, generated, reference, paper, system):
generated C compiled once per session and model, in a temp dir; the checkout's paths."""
from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np
import pytest

from generator.emission.options import GenerationOptions
from generator.model.chain import ChainJoint, ChainModel, RigidBody, Transform, validate_chain
from generator.runtime.library import compile_model
from generator.model.planar import Link, RobotModel, validate
from generator.verification.numerics import relative_error

# The checkout, its example models, the stored reference data and the tests' C drivers.
ROOT = Path(__file__).resolve().parents[1]
TESTS = ROOT / "tests"
MODELS = ROOT / "models"
DATA = TESTS / "data"
C_DRIVERS = TESTS / "c"
# The tiers are the folders of tests/ that hold test files; each test is marked with its
# tier's name, so that `-m` can choose by tier (make check: "unit or generated or paper or not slow").
TIERS = tuple(sorted(d.name for d in TESTS.iterdir() if d.is_dir() and any(d.glob("test_*.py"))))


def pytest_configure(config):
    for tier in TIERS:
        config.addinivalue_line("markers", f"{tier}: a test of tests/{tier}/ (marked by tests/conftest.py)")


@pytest.hookimpl(tryfirst=True)    # before -m deselects by these marks
def pytest_collection_modifyitems(items):
    for item in items:
        tier = item.path.relative_to(TESTS).parts[0] if item.path.is_relative_to(TESTS) else None
        if tier in TIERS:
            item.add_marker(tier)


def random_model(n: int, seed: int, name: str | None = None) -> RobotModel:
    """A non-uniform arm: lengths, masses, CoMs (anywhere on the link) and inertias drawn at random."""
    rng = np.random.default_rng(seed)
    links = []
    for _ in range(n):
        length = float(rng.uniform(0.2, 2.0))
        links.append(Link(length=length, mass=float(rng.uniform(0.1, 5.0)),
                          com=float(rng.uniform(0.0, length)), inertia=float(rng.uniform(0.01, 0.5))))
    angle = rng.uniform(0, 2 * np.pi)
    gravity = (float(9.81 * np.cos(angle)), float(9.81 * np.sin(angle)), float(rng.uniform(-1, 1)))
    return validate(RobotModel(name=name or f"rand{n}_{seed}", links=tuple(links), gravity=gravity))


def with_joint_models(model: RobotModel, seed: int, smoothing: bool) -> RobotModel:
    """`model` with a geared rotor and viscous + Coulomb friction on every joint."""
    rng = np.random.default_rng(seed)
    links = tuple(dataclasses.replace(
        link, rotor_inertia=float(rng.uniform(1e-5, 1e-3)), gear_ratio=float(rng.uniform(5, 100)),
        viscous_friction=float(rng.uniform(0, 2)), coulomb_friction=float(rng.uniform(0, 3)),
        coulomb_smoothing=float(rng.uniform(0.01, 0.1)) if smoothing else 0.0)
        for link in model.links)
    return validate(dataclasses.replace(model, name=f"{model.name}_jm{int(smoothing)}", links=links))


def friction_model() -> RobotModel:
    """A non-uniform arm with rotor inertia and (smoothed and sharp) Coulomb friction."""
    links = (Link(0.8, 3.0, 0.35, 0.2), Link(0.6, 1.5, 0.3, 0.05), Link(0.4, 0.7, 0.25, 0.01))
    links = tuple(dataclasses.replace(l, rotor_inertia=2e-4 * (i + 1), gear_ratio=50.0 - 10 * i,
                                      viscous_friction=0.3, coulomb_friction=0.5,
                                      coulomb_smoothing=0.05 if i else 0.0) for i, l in enumerate(links))
    return validate(RobotModel("fric3", links, gravity=(0.0, -9.81, 0.0)))


def random_states(n: int, count: int, seed: int):
    rng = np.random.default_rng(seed)
    for _ in range(count):
        yield (rng.uniform(-np.pi, np.pi, n), rng.uniform(-3, 3, n), rng.uniform(-10, 10, n))


@pytest.fixture(scope="session")
def compiled(tmp_path_factory):
    """compiled(model, precision="double", params="baked", extra_flags=(), **options) -> CompiledArm,
    built once per session; options are further GenerationOptions fields (forward_dynamics="aba")."""
    cache = {}

    def build(model, precision: str = "double", params: str = "baked", extra_flags=(), **options):
        key = (model, precision, params, tuple(extra_flags), tuple(sorted(options.items())))
        if key not in cache:
            out = tmp_path_factory.mktemp(f"{model.name}_{precision}_{params}")
            cache[key] = compile_model(model, out, GenerationOptions(precision=precision, params=params, **options),
                                       extra_flags=extra_flags)
        return cache[key]

    return build


def central(f, x, step):
    """Central differences of f at x, one column per coordinate."""
    x = np.asarray(x, float)
    cols = []
    for k in range(len(x)):
        e = np.zeros_like(x)
        e[k] = step
        cols.append((np.asarray(f(x + e)) - np.asarray(f(x - e))) / (2 * step))
    return np.array(cols).T


def rk4_step(arm, h, q, qd, tau):
    """The generated rk4_step with tau held constant over the step: (q, qd) after it, stacked."""
    _, qs, qds = arm.simulate(h, h, lambda t, q_, qd_: tau, q, qd)
    return np.concatenate([qs[1], qds[1]])


# The tests' error measure: ||a - b|| / max(1, ||b||), the project's one helper.
rel_err = relative_error


# joint axes of tree_model: aligned and oblique
TREE_AXES = ((1.0, 0.0, 0.0), (0.0, 1.0, 0.0), (0.0, 0.0, 1.0), (0.6, 0.0, 0.8), (0.0, -0.28, 0.96))


def tree_model(parents, seed: int):
    """A validated tree of random revolute and prismatic joints (aligned and oblique axes,
    rotated origins, rotated inertias with the triangle inequality, rotors) on `parents`
    (depth first), built directly as a ChainModel."""
    from scipy.spatial.transform import Rotation
    rng = np.random.default_rng(seed)
    joints = []
    for i in range(len(parents)):
        a, b = rng.uniform(0.01, 0.2, 2)
        rot = Rotation.random(random_state=rng.integers(1 << 30)).as_matrix()
        inertia = rot @ np.diag([a, b, rng.uniform(abs(a - b), a + b)]) @ rot.T
        origin = Transform(tuple(map(float, Rotation.random(random_state=rng.integers(1 << 30)).as_matrix().reshape(-1))),
                           tuple(map(float, rng.uniform(-0.4, 0.4, 3))))
        joints.append(ChainJoint(
            name=f"j{i}", type="prismatic" if i % 3 == 2 else "revolute", origin=origin,
            axis=TREE_AXES[int(rng.integers(len(TREE_AXES)))],
            body=RigidBody(float(rng.uniform(0.2, 3)), tuple(map(float, rng.uniform(-0.2, 0.2, 3))),
                           tuple(float(inertia[k]) for k in ((0, 0), (0, 1), (0, 2), (1, 1), (1, 2), (2, 2)))),
            rotor_inertia=float(rng.uniform(0, 0.01))))
    return validate_chain(ChainModel(name=f"tree{seed}", joints=tuple(joints), parents=tuple(parents),
                                     bodies=tuple(f"body{i}" for i in range(len(parents))),
                                     gravity=(0.3, -0.2, -9.81)))
