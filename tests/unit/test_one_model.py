"""The one model: every loader gives a ChainModel (parents, body names, the `plane` face), the
planar arm is converted once at the loading boundary, and the planar closed forms are a
variant of the one dynamics, offered by the planar view's predicate."""
from __future__ import annotations

import dataclasses
from pathlib import Path

import pytest

from generator.model.chain import ChainModel, validate_chain
from generator.derivation.dynamics import derivations, input_symbols
from generator.derivation.planar_view import is_planar_arm, planar_arm, planar_view
from generator.derivation.tape import Tape
from generator.model.loaders import load_any_model
from generator.model.planar import ModelError, uniform_model
from generator.model.planar_loader import as_chain, chain_from_planar

MODELS = Path(__file__).resolve().parents[2] / "models"

PLANAR_URDF = """<robot name="flat">
  <link name="base"/>
  <link name="upper"><inertial><origin xyz="0.5 0 0"/><mass value="2"/>
    <inertia ixx="0.1" ixy="0" ixz="0" iyy="0.1" iyz="0" izz="0.2"/></inertial></link>
  <link name="fore"><inertial><origin xyz="0.5 0 0"/><mass value="1"/>
    <inertia ixx="0.1" ixy="0" ixz="0" iyy="0.1" iyz="0" izz="0.1"/></inertial></link>
  <joint name="shoulder" type="continuous"><parent link="base"/><child link="upper"/><axis xyz="0 0 1"/></joint>
  <joint name="elbow" type="continuous"><parent link="upper"/><child link="fore"/>
    <origin xyz="1 0 0"/><axis xyz="0 0 1"/></joint>
</robot>"""


def _state(n):
    return [input_symbols(s, n) for s in ("q", "qd", "qdd")]


def test_every_file_kind_loads_as_a_chain_with_its_tree():
    planar = load_any_model(MODELS / "arm3.toml")
    dh = load_any_model(MODELS / "scara_dh.toml")
    for model in (planar, dh):
        assert isinstance(model, ChainModel)
        assert model.parents == tuple(range(-1, model.n - 1))
        assert model.bodies == tuple(f"link{i}" for i in range(1, model.n + 1))
    assert planar.plane and not dh.plane
    assert planar.kind == "planar" and dh.kind == "spatial"


def test_urdf_bodies_are_the_child_links_and_a_planar_looking_urdf_keeps_its_3d_face(tmp_path):
    path = tmp_path / "flat.urdf"
    path.write_text(PLANAR_URDF)
    chain = load_any_model(path)
    assert chain.bodies == ("upper", "fore") and chain.parents == (-1, 0)
    # the planar closed forms are offered (its geometry is the planar arm's), the API stays 3-D
    assert is_planar_arm(chain) and not chain.plane and chain.kind == "spatial"
    primary, *alternatives = derivations(chain, Tape(), "baked", *_state(2), unrolled_max_dof=20)
    assert primary.kind == "spatial" and [a.kind for a in alternatives] == ["planar"]


def test_the_planar_arm_is_converted_once_and_reads_back():
    arm = uniform_model(3)
    chain = as_chain(arm)
    assert chain == chain_from_planar(arm) and as_chain(chain) is chain and chain.plane
    assert planar_view(chain) == arm and planar_arm(chain) == arm
    primary, *alternatives = derivations(chain, Tape(), "baked", *_state(3), unrolled_max_dof=20)
    assert primary.kind == "planar" and [a.kind for a in alternatives] == ["spatial"]
    assert derivations(chain, Tape(), "runtime", *_state(3), unrolled_max_dof=20)[1:] == []
    with pytest.raises(TypeError, match="ChainModel or a RobotModel"):
        as_chain("arm3.toml")


def test_the_tree_is_validated_and_the_digest_covers_it():
    chain = as_chain(uniform_model(3))
    renamed = dataclasses.replace(chain, bodies=("a", "b", "c"))
    assert validate_chain(renamed) is renamed and renamed.digest() != chain.digest()
    assert dataclasses.replace(chain, plane=False).digest() != chain.digest()
    tree = dataclasses.replace(chain, parents=(-1, 0, 0))          # a depth-first tree: taken
    assert validate_chain(tree) is tree and tree.digest() != chain.digest()
    with pytest.raises(ModelError, match="order the bodies depth first") as error:
        validate_chain(dataclasses.replace(chain, parents=(-1, -1, 0)))
    assert len(str(error.value).splitlines()) == 1
    for parents in ((-1, 1, 1), (0, 0, 1), (-1, 0)):
        with pytest.raises(ModelError):
            validate_chain(dataclasses.replace(chain, parents=parents))


def test_a_chain_marked_planar_must_be_the_planar_arm():
    chain = load_any_model(MODELS / "scara_dh.toml")
    assert planar_view(chain) is None
    with pytest.raises(ModelError, match="marked as the planar arm"):
        planar_arm(dataclasses.replace(chain, plane=True))
