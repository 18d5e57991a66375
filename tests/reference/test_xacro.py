"""xacro files (generator/model/xacro_file.py): expanded by the xacro package, then read as the
URDF they stand for; refusals in one line naming the file."""
from __future__ import annotations

import dataclasses

import pytest
import xacro

from generator.model.loaders import load_any_model
from generator.model.planar import ModelError
from generator.model.urdf import load_urdf

ARM = """<?xml version="1.0"?>
<robot name="arm" xmlns:xacro="http://www.ros.org/wiki/xacro">
  <xacro:property name="length" value="0.5"/>
  <xacro:include filename="inertial.xacro"/>
  <xacro:macro name="segment" params="n parent mass axis:='0 1 0'">
    <link name="l${n}"><xacro:box_inertial mass="${mass}" z="${length / 2}"/></link>
    <joint name="j${n}" type="revolute"><parent link="${parent}"/><child link="l${n}"/>
      <origin xyz="0 0 ${length}"/><axis xyz="${axis}"/>
      <limit lower="${-pi / 2}" upper="${pi / 2}" effort="10" velocity="2"/></joint>
  </xacro:macro>
  <link name="base"/>
  <xacro:segment n="1" parent="base" mass="1.0" axis="0 0 1"/>
  <xacro:segment n="2" parent="l1" mass="${2 * 0.75}"/>
  <xacro:segment n="3" parent="l1" mass="0.25"/>
</robot>
"""
INERTIAL = """<?xml version="1.0"?>
<robot xmlns:xacro="http://www.ros.org/wiki/xacro">
  <xacro:macro name="box_inertial" params="mass z">
    <inertial><origin xyz="0 0 ${z}"/><mass value="${mass}"/>
      <inertia ixx="${mass / 10}" ixy="0" ixz="0" iyy="${mass / 10}" iyz="0" izz="${mass / 20}"/></inertial>
  </xacro:macro>
</robot>
"""


def write_arm(tmp_path, arm: str = ARM):
    (tmp_path / "inertial.xacro").write_text(INERTIAL)
    path = tmp_path / "arm.urdf.xacro"
    path.write_text(arm)
    return path


def test_a_xacro_file_is_the_urdf_it_expands_to(tmp_path):
    """A macro, a property, an include and arithmetic; the model equals the one of the URDF that
    xacro's own command writes, but for the file it came from."""
    path = write_arm(tmp_path)
    expanded = tmp_path / "arm.urdf"
    expanded.write_text(xacro.process_file(str(path)).toxml())
    model, reference = load_any_model(path), load_urdf(expanded)
    assert model.name == "arm" and model.source_text.startswith("arm.urdf.xacro (sha256 ")
    assert [j.name for j in model.joints] == ["j1", "j2", "j3"] and model.parents == (-1, 0, 0)
    assert model.joints[1].body.mass == 1.5 and model.joints[0].upper == pytest.approx(1.5707963267948966)
    assert dataclasses.replace(model, source=reference.source) == reference


def test_the_same_xacro_file_anywhere_gives_the_same_digest(tmp_path):
    """xacro's banner names the file's path; it is dropped before the digest."""
    here, there = tmp_path / "a", tmp_path / "b"
    here.mkdir(), there.mkdir()
    assert load_any_model(write_arm(here)).source_sha256 == load_any_model(write_arm(there)).source_sha256


def test_an_overlay_may_name_a_xacro_file(tmp_path):
    write_arm(tmp_path)
    overlay = tmp_path / "arm.toml"
    overlay.write_text('urdf = "arm.urdf.xacro"\nlock = ["j3"]\n[joint.j2]\nviscous_friction = 0.5\n')
    model = load_any_model(overlay)
    assert [j.name for j in model.joints] == ["j1", "j2"] and model.joints[1].viscous_friction == 0.5


@pytest.mark.parametrize("arm,fragment", [
    (ARM.replace('mass="0.25"', ''), "xacro cannot expand the file: "),
    (ARM.replace("${length / 2}", "${length / undefined}"), "xacro cannot expand the file: "),
    (ARM.replace("</robot>", ""), "xacro cannot expand the file: "),
])
def test_a_broken_xacro_file_is_one_line(tmp_path, arm, fragment):
    path = write_arm(tmp_path, arm)
    with pytest.raises(ModelError) as info:
        load_any_model(path)
    message = str(info.value)
    assert fragment in message and str(path) in message and "\n" not in message, message


def test_the_size_cap_holds_for_the_expansion(tmp_path):
    path = write_arm(tmp_path)
    assert path.stat().st_size < 1000 < len(xacro.process_file(str(path)).toxml())
    with pytest.raises(ModelError, match="the URDF the xacro file expands to is larger than the 1000-byte limit"):
        load_any_model(path, max_bytes=1000)
