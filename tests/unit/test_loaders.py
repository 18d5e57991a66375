"""load_any_model (generator/model/loaders.py): which loader a file goes to, by its kind, and the
refusals of the dispatcher itself, each one ModelError of one line naming the file."""
from __future__ import annotations

import pytest

from conftest import MODELS
from generator.model.chain import ChainModel
from generator.model.loaders import load_any_model
from generator.model.planar import ModelError

URDF = ('<?xml version="1.0"?>\n<robot name="one"><link name="base"/>'
        '<link name="l1"><inertial><origin xyz="0 0 0.1"/><mass value="1"/>'
        '<inertia ixx="0.1" ixy="0" ixz="0" iyy="0.1" iyz="0" izz="0.1"/></inertial></link>'
        '<joint name="j1" type="continuous"><parent link="base"/><child link="l1"/>'
        '<axis xyz="0 0 1"/></joint></robot>')
DH = MODELS / "scara_dh.toml"
PLANAR = MODELS / "arm3.toml"


def write(tmp_path, name, text):
    path = tmp_path / name
    path.write_text(text)
    return path


def refused(fragment, path, **options):
    with pytest.raises(ModelError) as info:
        load_any_model(path, **options)
    message = str(info.value)
    assert fragment in message and str(path) in message and "\n" not in message, message


@pytest.mark.parametrize("name", ["arm.urdf", "arm.URDF", "arm.xml", "arm.txt", "arm.toml"])
def test_xml_by_suffix_or_by_its_first_character(tmp_path, name):
    """A .urdf/.xml name is a URDF whatever it holds; any other file is one when it starts with '<'."""
    chain = load_any_model(write(tmp_path, name, URDF))
    assert isinstance(chain, ChainModel) and chain.n == 1 and chain.joints[0].name == "j1"


def test_each_toml_kind_goes_to_its_loader(tmp_path):
    write(tmp_path, "arm.urdf", URDF)
    overlay = load_any_model(write(tmp_path, "o.toml", 'urdf = "arm.urdf"\n[joint.j1]\nviscous_friction = 2\n'))
    assert isinstance(overlay, ChainModel) and overlay.joints[0].viscous_friction == 2.0
    dh = load_any_model(DH)
    assert isinstance(dh, ChainModel) and dh.name == "scara" and len(dh.source_sha256) == 64
    planar = load_any_model(PLANAR)
    assert isinstance(planar, ChainModel) and planar.plane and planar.parents == tuple(range(-1, planar.n - 1))


def test_a_name_override_applies_to_every_kind_and_is_checked(tmp_path):
    urdf = write(tmp_path, "arm.urdf", URDF)
    overlay = write(tmp_path, "o.toml", 'urdf = "arm.urdf"\n')
    for path in (urdf, overlay, DH, PLANAR):
        assert load_any_model(path, name="other").name == "other"
    with pytest.raises(ModelError, match="C identifier"):
        load_any_model(PLANAR, name="not valid")


def test_joint_rows_without_a_convention_ask_for_it(tmp_path):
    path = write(tmp_path, "rows.toml", "name = \"rows\"\n[[joint]]\na = 0.5\nmass = 1.0\n")
    refused("convention must be", path)


def test_refusals_of_the_dispatcher(tmp_path):
    refused("does not exist", tmp_path / "missing.toml")
    refused("only apply to URDF files and overlays", PLANAR, base="base")
    refused("only apply to URDF files and overlays", DH, tip="l1", gravity=(0, 0, -9.81))
    write(tmp_path, "arm.urdf", URDF)
    refused("is an overlay: set tip in it", write(tmp_path, "o.toml", 'urdf = "arm.urdf"\n'), tip="l1")
    refused("exact geometry applies to URDF, overlay and DH files", PLANAR, exact_geometry=True)
    assert isinstance(load_any_model(DH, exact_geometry=True), ChainModel)


MJCF = ('<?xml version="1.0"?>\n<!-- MuJoCo -->\n<mujoco model="one"><worldbody><body name="l1">'
        '<joint name="j1" axis="0 0 1"/><inertial pos="0 0 0.1" mass="1" diaginertia="0.1 0.1 0.1"/>'
        '</body></worldbody></mujoco>')


@pytest.mark.parametrize("name", ["arm.xml", "arm.txt"])
def test_mjcf_by_its_root_element(tmp_path, name):
    chain = load_any_model(write(tmp_path, name, MJCF))
    assert isinstance(chain, ChainModel) and chain.joints[0].name == "j1" and chain.base_link == "world"


def test_a_urdf_suffix_is_never_mjcf(tmp_path):
    refused("not <robot>: this is not a URDF file", write(tmp_path, "arm.urdf", MJCF))


def test_xacro_by_its_suffix(tmp_path):
    chain = load_any_model(write(tmp_path, "arm.urdf.xacro", URDF.replace(
        '<robot name="one">', '<robot name="one" xmlns:xacro="http://www.ros.org/wiki/xacro">'
        '<xacro:property name="m" value="1"/>').replace('<mass value="1"/>', '<mass value="${2 * m}"/>')))
    assert chain.name == "arm" and chain.joints[0].body.mass == 2.0


def test_refusals_for_mjcf_files(tmp_path):
    path = write(tmp_path, "arm.xml", MJCF)
    refused("base only apply to URDF files and overlays, and", path, base="l1")
    refused("exact_geometry only apply to URDF files and overlays", path, exact_geometry=True)
    assert load_any_model(path, gravity=(0.0, -9.81, 0.0)).gravity == (0.0, -9.81, 0.0)


def test_a_placeholder_link_merged_into_a_rigid_body_is_accepted(tmp_path):
    """HyQ's base_link (1e-6 kg, every inertia entry 1e-6: no rigid body has it) is fixed to
    its trunk: the merged body is what the dynamics carries and what must be rigid; the same
    placeholder moving alone is refused."""
    from generator.model.planar import ModelError
    from generator.model.urdf import load_urdf
    placeholder = '<inertial><mass value="1e-6"/><inertia ixx="1e-6" ixy="1e-6" ixz="1e-6" iyy="1e-6" iyz="1e-6" izz="1e-6"/></inertial>'
    solid = '<inertial><mass value="2"/><inertia ixx="0.1" ixy="0" ixz="0" iyy="0.1" iyz="0" izz="0.1"/></inertial>'
    def urdf(fixed_to_arm):
        tail = (f'<link name="pad">{placeholder}</link><joint name="weld" type="fixed"><parent link="arm"/>'
                '<child link="pad"/></joint>') if fixed_to_arm else ""
        arm = solid if fixed_to_arm else placeholder
        return (f'<robot name="r"><link name="base"/><link name="arm">{arm}</link>'
                '<joint name="j" type="revolute"><parent link="base"/><child link="arm"/><axis xyz="0 0 1"/>'
                f'<limit lower="-1" upper="1" effort="1" velocity="1"/></joint>{tail}</robot>')
    good, bad = tmp_path / "good.urdf", tmp_path / "bad.urdf"
    good.write_text(urdf(True))
    bad.write_text(urdf(False))
    assert load_urdf(good).n == 1
    with pytest.raises(ModelError, match="triangle inequality"):
        load_urdf(bad)
