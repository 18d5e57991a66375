"""The planar arm's loading boundary: its description (generator.model.planar's RobotModel, the
planar TOML, `--links N`) converted once into the one model, a ChainModel marked `plane`.

Every public entry (cli, python_api.compile, library.compile_model, render, the engines)
normalises with `as_chain`; below it no module sees a RobotModel. The planar closed forms
read the arm back from the chain (generator/derivation/planar_view.py).
"""
from __future__ import annotations

from pathlib import Path

from .chain import ChainJoint, ChainModel, RigidBody, Transform, default_body_names, serial_parents
from .planar import MAX_FILE_BYTES, MAX_LINKS, RobotModel, load_model


def chain_from_planar(model: RobotModel) -> ChainModel:
    """The planar arm as a spatial chain: z axes, joint i+1 at (a_i, 0, 0) in link i's frame.

    The inertia about x and y never enters planar dynamics; ixx = iyy = izz / 2 makes the
    body physically valid (triangle inequality met with equality)."""
    joints, previous_length = [], 0.0
    for i, link in enumerate(model.links, start=1):
        half = link.inertia / 2
        joints.append(ChainJoint(
            name=f"joint{i}", type="revolute", origin=Transform(translation=(previous_length, 0.0, 0.0)),
            axis=(0.0, 0.0, 1.0), continuous=True,
            body=RigidBody(link.mass, (link.com, link.com_y, 0.0), (half, 0.0, 0.0, half, 0.0, link.inertia)),
            rotor_inertia=link.rotor_inertia, gear_ratio=link.gear_ratio,
            viscous_friction=link.viscous_friction, coulomb_friction=link.coulomb_friction,
            coulomb_smoothing=link.coulomb_smoothing))
        previous_length = link.length
    return ChainModel(name=model.name, joints=tuple(joints), parents=serial_parents(model.n),
                      bodies=default_body_names(model.n), plane=True,
                      tip=Transform(translation=(previous_length, 0.0, 0.0)),
                      gravity=tuple(model.gravity), base_link="base", tip_link="tip",
                      source=model.source)


def as_chain(model) -> ChainModel:
    """The one model for whatever a public entry is handed: a ChainModel as it is, the planar
    arm's description (RobotModel) as its chain."""
    if isinstance(model, RobotModel):
        return chain_from_planar(model)
    if isinstance(model, ChainModel):
        return model
    raise TypeError(f"a model is a ChainModel or a RobotModel, got {type(model).__name__}")


def load_planar(path: str | Path, *, max_links: int = MAX_LINKS, max_bytes: int = MAX_FILE_BYTES) -> ChainModel:
    """A planar TOML model file ([[link]] tables) as its chain."""
    return chain_from_planar(load_model(path, max_links=max_links, max_bytes=max_bytes))
