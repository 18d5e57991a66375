"""Shared fixtures: generated C compiled once per session and model, in a temp dir."""
from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from generator.options import GenerationOptions
from generator.library import compile_model
from generator.model import Link, RobotModel, validate
from generator.numerics import relative_error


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


def random_states(n: int, count: int, seed: int):
    rng = np.random.default_rng(seed)
    for _ in range(count):
        yield (rng.uniform(-np.pi, np.pi, n), rng.uniform(-3, 3, n), rng.uniform(-10, 10, n))


@pytest.fixture(scope="session")
def compiled(tmp_path_factory):
    """compiled(model, precision="double", params="baked") -> CompiledArm, built once per session."""
    cache = {}

    def build(model, precision: str = "double", params: str = "baked", extra_flags=()):
        key = (model, precision, params, tuple(extra_flags))
        if key not in cache:
            out = tmp_path_factory.mktemp(f"{model.name}_{precision}_{params}")
            cache[key] = compile_model(model, out, GenerationOptions(precision=precision, params=params),
                                       extra_flags=extra_flags)
        return cache[key]

    return build


# The tests' error measure: ||a - b|| / max(1, ||b||), the project's one helper.
rel_err = relative_error
