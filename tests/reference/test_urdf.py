"""URDF loading, overlays and load_any_model: what is read, what is refused and how.

Every refusal is one ModelError of one line that names the file and says what is wrong.
"""
from __future__ import annotations

import math
import os
import resource
import time
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from generator.model.chain import ChainModel, MIN_SNAP_DECIMALS, written_right_angle
from generator.model.loaders import load_any_model
from generator.model.planar import ModelError, load_model
from generator.model.planar_loader import as_chain
from generator.model.urdf import load_urdf, snapped_urdf_text
from conftest import MODELS


INERTIAL = ('<inertial><origin xyz="0 0 0.1"/><mass value="{m}"/>'
            '<inertia ixx="{i}" ixy="0" ixz="0" iyy="0.1" iyz="0" izz="0.1"/></inertial>')


def urdf(links: str = "", joints: str = "", *, l2_mass="1.0", l2_ixx="0.1", j2_type="continuous",
         j2_extra="", axis="0 1 0") -> str:
    """A two-joint arm base -> l1 -> l2, with pieces to break."""
    return (f'<?xml version="1.0"?>\n<robot name="two">'
            f'<link name="base"/>'
            f'<link name="l1">{INERTIAL.format(m="1.0", i="0.1")}</link>'
            f'<link name="l2">{INERTIAL.format(m=l2_mass, i=l2_ixx)}</link>{links}'
            f'<joint name="j1" type="revolute"><parent link="base"/><child link="l1"/>'
            f'<origin xyz="0 0 0.5"/><axis xyz="0 0 1"/><limit lower="-1" upper="1" effort="1" velocity="1"/></joint>'
            f'<joint name="j2" type="{j2_type}"><parent link="l1"/><child link="l2"/>'
            f'<origin xyz="0 0 0.5" rpy="1.5707963267948966 0 0"/><axis xyz="{axis}"/>'
            f'<limit lower="-1" upper="1" effort="1" velocity="1"/>{j2_extra}</joint>{joints}</robot>')


def write(tmp_path, text, name="robot.urdf") -> Path:
    path = tmp_path / name
    path.write_text(text)
    return path


def refused(call, fragment: str, path) -> str:
    with pytest.raises(ModelError) as info:
        call()
    message = str(info.value)
    assert fragment in message, message
    assert "\n" not in message and str(path) in message, message
    return message


# -- what is read ----------------------------------------------------------------------------

def test_two_joint_arm_by_hand(tmp_path):
    chain = load_urdf(write(tmp_path, urdf()))
    assert isinstance(chain, ChainModel) and chain.name == "robot"      # robot.urdf
    assert (chain.base_link, chain.tip_link) == ("base", "l2") and chain.gravity == (0.0, 0.0, -9.81)
    j1, j2 = chain.joints
    assert (j1.type, j1.continuous, j1.lower, j1.upper) == ("revolute", False, -1.0, 1.0)
    assert (j2.type, j2.continuous, j2.lower, j2.upper) == ("revolute", True, None, None)
    # rpy = (pi/2, 0, 0): Rx(pi/2), with cos(pi/2) = 6e-17 snapped to 0
    assert j2.origin.rotation == (1.0, 0.0, 0.0, 0.0, 0.0, -1.0, 0.0, 1.0, 0.0)
    assert j2.origin.translation == (0.0, 0.0, 0.5) and j2.axis == (0.0, 1.0, 0.0)
    assert j2.body.mass == 1.0 and j2.body.com == (0.0, 0.0, 0.1)


def test_fixed_joint_and_branch_are_merged_by_parallel_axis(tmp_path):
    """A 2 kg point-ish body 0.3 m along x on a fixed joint, and a locked prismatic branch."""
    extra_links = (f'<link name="lump"><inertial><origin xyz="0.3 0 0" rpy="0 0 1.5707963267948966"/><mass value="2"/>'
                   f'<inertia ixx="0.01" ixy="0" ixz="0" iyy="0.02" iyz="0" izz="0.02"/></inertial></link>'
                   f'<link name="finger">{INERTIAL.format(m="0.5", i="0.1")}</link>')
    extra_joints = ('<joint name="weld" type="fixed"><parent link="l2"/><child link="lump"/></joint>'
                    '<joint name="slide" type="prismatic"><parent link="l1"/><child link="finger"/>'
                    '<origin xyz="1 0 0"/><axis xyz="1 0 0"/><limit lower="0" upper="1" effort="1" velocity="1"/></joint>')
    chain = load_urdf(write(tmp_path, urdf(extra_links, extra_joints)), tip="l2")
    body1, body2 = chain.joints[0].body, chain.joints[1].body
    assert body1.mass == 1.5 and body1.com == pytest.approx((1 / 3, 0.0, (0.1 + 0.5 * 0.1) / 1.5), abs=1e-15)
    assert body2.mass == 3.0
    com = np.array([0.2, 0.0, 0.1 / 3])                  # (1 kg at (0, 0, 0.1) + 2 kg at (0.3, 0, 0)) / 3
    assert np.allclose(body2.com, com, atol=1e-15)
    # the lump's inertia turned by Rz(pi/2): ixx <-> iyy
    expected = np.diag([0.1, 0.1, 0.1]) + np.diag([0.02, 0.01, 0.02])
    for m, c in ((1.0, np.array([0, 0, 0.1])), (2.0, np.array([0.3, 0, 0]))):
        d = c - com
        expected += m * (d @ d * np.eye(3) - np.outer(d, d))
    assert np.allclose(body2.inertia_matrix(), expected, atol=1e-15)
    assert any("slide" in note and "merged into l1" in note for note in chain.notes)


def test_unnormalised_axis_and_options(tmp_path):
    chain = load_urdf(write(tmp_path, urdf(axis="0 3 4")), name="arm2", gravity=[0, -9.81, 0],
                      overlay={"defaults": {"gear_ratio": 10}, "joint": {"j2": {"rotor_inertia": 1e-4}}})
    assert chain.joints[1].axis == pytest.approx((0.0, 0.6, 0.8), abs=1e-16)
    assert chain.name == "arm2" and chain.gravity == (0.0, -9.81, 0.0)
    assert chain.joints[1].armature == pytest.approx(1e-2) and chain.joints[0].armature == 0.0


def test_byte_order_mark_is_accepted(tmp_path):
    path = tmp_path / "bom.urdf"
    path.write_bytes(b"\xef\xbb\xbf" + urdf().encode())
    assert load_urdf(path).n == 2
    toml = tmp_path / "bom.toml"
    toml.write_bytes(b"\xef\xbb\xbf" + (MODELS / "arm3.toml").read_bytes())
    assert load_model(toml) == load_model(MODELS / "arm3.toml")


# -- load_any_model ----------------------------------------------------------------------------

def test_dispatch_by_content_and_extension(tmp_path):
    planar = load_any_model(MODELS / "arm3.toml")
    # every file kind loads as the one model; the planar TOML as its arm's chain, given as the planar arm
    assert isinstance(planar, ChainModel) and planar.plane and planar == as_chain(load_model(MODELS / "arm3.toml"))
    assert planar.digest() == as_chain(load_model(MODELS / "arm3.toml")).digest()
    assert load_any_model(MODELS / "arm3.toml", name="other").name == "other"
    assert isinstance(load_any_model(write(tmp_path, urdf())), ChainModel)
    assert load_any_model(write(tmp_path, urdf(), "robot.txt")).n == 2        # '<' first: XML
    assert isinstance(load_any_model(MODELS / "scara_dh.toml"), ChainModel)


def test_panda_overlay_example():
    chain = load_any_model(MODELS / "panda_overlay.toml")
    assert chain.name == "panda" and chain.n == 7 and chain.tip_link == "panda_hand"
    assert [j.armature for j in chain.joints] == pytest.approx([0.1] * 4 + [0.025] * 3)
    assert chain.joints[6].coulomb_friction == 0.5 and chain.joints[0].viscous_friction == 0.2
    assert load_any_model(MODELS / "panda_overlay.toml", name="p").name == "p"


def test_overlay_relative_path_and_settings(tmp_path):
    (tmp_path / "sub").mkdir()
    write(tmp_path / "sub", urdf(), "arm.urdf")
    overlay = write(tmp_path, 'urdf = "sub/arm.urdf"\ngravity = [1.0, 0, -9]\n[joint.j1]\nviscous_friction = 2\n',
                    "o.toml")
    chain = load_any_model(overlay)
    assert chain.gravity == (1.0, 0.0, -9.0) and chain.joints[0].viscous_friction == 2.0


@pytest.mark.parametrize("text,fragment", [
    ('urdf = "arm.urdf"\ngravty = [0, 0, -9.81]\n', "did you mean 'gravity'"),
    ('urdf = "arm.urdf"\n[joint.j1]\nrotor_inertai = 1e-4\n', "did you mean 'rotor_inertia'"),
    ('urdf = "arm.urdf"\n[defaults]\ngear_ration = 2\n', "did you mean 'gear_ratio'"),
    ('urdf = "arm.urdf"\n[joint.j11]\nrotor_inertia = 1e-4\n', "did you mean 'j1'"),
    ('urdf = "arm.urdf"\ntip = "l1"\n[joint.j2]\nrotor_inertia = 1e-4\n', "not a moving joint between"),
    ('urdf = "arm.urdf"\n[joint.j1]\nrotor_inertia = -1\n', "rotor_inertia must be >= 0"),
    ('urdf = "arm.urdf"\ngravity = [0, 0]\n', "3 numbers"),
    ('urdf = "missing.urdf"\n', "does not exist"),
    ('urdf = "arm.urdf"\nname = "my arm"\n', "not a valid C identifier"),
    ('urdf = "arm.urdf"\njoint = 5\n', "joint must be a table"),
    ('urdf = "arm.urdf"\ndefaults = 5\n', "defaults must be a table"),
    ('urdf = "arm.urdf"\ndefaults = [1, 2]\n', "defaults must be a table"),
    ('urdf = "arm.urdf"\n[joint]\nj1 = 5\n', "joint.j1 must be a table"),
    ('urdf = "arm.urdf"\nx = ' + "9" * 5000 + "\n", "cannot be read as TOML"),
    ('urdf = "arm.urdf"\n[defaults]\ngear_ratio = 1e-310\n', "gear_ratio = 1e-310 is below 1e-12"),
    ('urdf = "arm.urdf"\ngravity = [0, 0, 1e-320]\n', "is below 1e-12"),
])
def test_bad_overlays(tmp_path, text, fragment):
    write(tmp_path, urdf(), "arm.urdf")
    overlay = write(tmp_path, text, "o.toml")
    refused(lambda: load_any_model(overlay), fragment, overlay)


# -- what is refused ---------------------------------------------------------------------------

BAD_URDFS = [
    ("malformed XML", lambda: "<robot name='x'><link name='a'></robot>", {}, "not well-formed XML"),
    ("not a robot", lambda: "<mujoco/>", {}, "not <robot>"),
    ("missing link", lambda: urdf(joints='<joint name="j3" type="fixed"><parent link="l2"/><child link="ghost"/></joint>'),
     {}, "link 'ghost', which is not defined"),
    ("duplicate link", lambda: urdf(links='<link name="l1"/>'), {}, "link 'l1' is defined twice"),
    ("duplicate joint", lambda: urdf(links='<link name="x"/>', joints='<joint name="j1" type="fixed"><parent link="l2"/><child link="x"/></joint>'),
     {}, "joint 'j1' is defined twice"),
    ("base missing", urdf, {"base": "bse"}, "base link 'bse' is not defined"),
    ("tip missing", urdf, {"tip": "l3"}, "tip link 'l3' is not defined"),
    ("tip not below base", urdf, {"base": "l2", "tip": "l1"}, "is not below the base link"),
    ("two parents", lambda: urdf(joints='<joint name="j3" type="fixed"><parent link="base"/><child link="l2"/></joint>'),
     {}, "link 'l2' has two parents"),
    ("loop", lambda: urdf(links='<link name="a"/><link name="b"/>', joints=(
        '<joint name="ab" type="fixed"><parent link="a"/><child link="b"/></joint>'
        '<joint name="ba" type="fixed"><parent link="b"/><child link="a"/></joint>')), {}, "loop through links a, b"),
    ("several roots", lambda: urdf(links='<link name="stray"/>'), {}, "separate trees (roots base, stray)"),
    ("no inertial", lambda: urdf().replace(f'<link name="l2">{INERTIAL.format(m="1.0", i="0.1")}</link>', '<link name="l2"/>'),
     {}, "link 'l2', moved by joint 'j2', has no <inertial>"),
    ("zero mass", lambda: urdf(l2_mass="0").replace('ixx="0.1" ixy="0" ixz="0" iyy="0.1" iyz="0" izz="0.1"/></inertial></link><joint',
                                                     'ixx="0" ixy="0" ixz="0" iyy="0" iyz="0" izz="0"/></inertial></link><joint'),
     {}, "mass 0.0 kg after merging"),
    ("negative mass", lambda: urdf(l2_mass="-1"), {}, "mass must be > 0"),
    ("negative damping", lambda: urdf(j2_extra='<dynamics damping="-0.5"/>'), {},
     "joint 'j2' <dynamics damping> = -0.5 is negative"),
    ("damping not a number", lambda: urdf(j2_extra='<dynamics friction="some"/>'), {}, "<dynamics friction> = 'some' is not a number"),
    ("inertia not PSD", lambda: urdf(l2_ixx="-0.1"), {}, "not positive semi-definite"),
    ("triangle inequality", lambda: urdf(l2_ixx="0.3"), {}, "triangle inequality"),
    ("no moving joint", urdf, {"base": "l2", "tip": "l2"}, "no moving joint between the base link 'l2'"),
    ("too many joints", urdf, {"max_links": 1}, "2 moving joints, above the limit of 1"),
    ("NaN", lambda: urdf(l2_mass="nan"), {}, "is not finite"),
    ("inf", lambda: urdf(l2_ixx="inf"), {}, "is not finite"),
    ("huge", lambda: urdf(l2_mass="1e30"), {}, "beyond +-1e+09"),
    ("subnormal mass", lambda: urdf(l2_mass="1e-310"), {}, "has mass 0.0 kg after merging"),   # read as 0
    ("lower above upper", lambda: urdf().replace('lower="-1" upper="1"', 'lower="1" upper="-1"', 1), {},
     "joint 'j1' has limits lower = 1.0 > upper = -1.0"),
    ("negative effort", lambda: urdf().replace('effort="1"', 'effort="-1"', 1), {}, "effort limit must be >= 0"),
    ("negative velocity", lambda: urdf().replace('velocity="1"', 'velocity="-2"', 1), {}, "velocity limit must be >= 0"),
    ("underscore", lambda: urdf(l2_mass="1_0"), {}, "is not a number"),
    ("Arabic-Indic digit", lambda: urdf(l2_mass="\u0661"), {}, "is not a number"),
    ("not a number", lambda: urdf(axis="0 one 0"), {}, "is not 3 numbers"),
    ("wrong count", lambda: urdf(axis="0 1"), {}, "must have 3 numbers"),
    ("unknown type", lambda: urdf(j2_type="hinge"), {}, "joint 'j2' has unknown type 'hinge'"),
    ("floating", lambda: urdf(j2_type="floating"), {}, "joint 'j2' is a floating joint inside the tree, which is "
     "not generated (a floating base is the root link's: load the tree below it as a floating base, --base l2 "
     "--floating-base)"),
    ("planar", lambda: urdf(j2_type="planar"), {}, "joint 'j2' is a planar joint, which is not supported"),
    ("mimic", lambda: urdf(j2_extra='<mimic joint="j1"/>'), {}, "joint 'j2' on the chain mimics joint 'j1'"),
    ("zero axis", lambda: urdf(axis="0 0 0"), {}, "joint 'j2' has a zero <axis>"),
    ("no mass element", lambda: urdf().replace('<mass value="1.0"/>', "", 1), {}, "link 'l1' has an <inertial> without <mass>"),
    ("no ixx", lambda: urdf().replace('ixx="0.1" ', "", 1), {}, "<inertia ixx> is missing"),
    ("no parent", lambda: urdf().replace('<parent link="l1"/>', ""), {}, "joint 'j2' has no <parent"),
    ("latin-1 declared", lambda: urdf().replace('<?xml version="1.0"?>', '<?xml version="1.0" encoding="ISO-8859-1"?>'),
     {}, "declares encoding 'ISO-8859-1'"),
]


@pytest.mark.parametrize("case,text,options,fragment", BAD_URDFS, ids=[c[0] for c in BAD_URDFS])
def test_bad_urdf_is_refused(tmp_path, case, text, options, fragment):
    path = write(tmp_path, text())
    refused(lambda: load_urdf(path, **options), fragment, path)


@settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(st.binary(max_size=300) | st.text(max_size=300).map(str.encode)
       | st.integers(0, 2000).flatmap(lambda k: st.just(urdf().encode()[:k])))
def test_arbitrary_bytes_load_or_raise_model_error(tmp_path, blob):
    path = tmp_path / "fuzz.urdf"
    path.write_bytes(blob)
    try:
        load_urdf(path)
    except ModelError as exc:
        assert "\n" not in str(exc)


def test_off_chain_oddities_are_welded_not_refused(tmp_path):
    """A floating, a planar and a mimic joint off the chain, and a fixed joint with axis 0 0 0
    (Kinova's style), are locked at 0 and merged like any branch."""
    links = "".join(f'<link name="{n}">{INERTIAL.format(m="0.1", i="0.1")}</link>' for n in ("f", "p", "m", "z"))
    joints = ('<joint name="jf" type="floating"><parent link="l1"/><child link="f"/></joint>'
              '<joint name="jp" type="planar"><parent link="l1"/><child link="p"/><axis xyz="0 0 1"/></joint>'
              '<joint name="jm" type="revolute"><parent link="l2"/><child link="m"/><axis xyz="1 0 0"/>'
              '<limit lower="0" upper="1" effort="1" velocity="1"/><mimic joint="j2"/></joint>'
              '<joint name="jz" type="fixed"><parent link="l2"/><child link="z"/><axis xyz="0 0 0"/></joint>')
    chain = load_urdf(write(tmp_path, urdf(links, joints)), tip="l2")
    assert chain.n == 2 and chain.joints[0].body.mass == pytest.approx(1.2) and chain.joints[1].body.mass == pytest.approx(1.2)


def test_billion_laughs_fails_fast(tmp_path):
    entities = '<!ENTITY lol0 "lol">' + "".join(
        f'<!ENTITY lol{k} "{"&lol%d;" % (k - 1) * 10}">' for k in range(1, 10))
    path = write(tmp_path, f'<?xml version="1.0"?><!DOCTYPE robot [{entities}]><robot name="&lol9;"/>')
    before = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
    start = time.perf_counter()
    refused(lambda: load_urdf(path), "<!DOCTYPE>", path)
    assert time.perf_counter() - start < 1.0
    assert resource.getrusage(resource.RUSAGE_SELF).ru_maxrss - before < 50_000      # kB: nothing expanded


def test_external_entity_is_refused(tmp_path):
    path = write(tmp_path, '<?xml version="1.0"?><!DOCTYPE robot [<!ENTITY x SYSTEM "file:///etc/passwd">]>'
                           '<robot name="&x;"/>')
    refused(lambda: load_urdf(path), "refused for safety", path)


def test_fifo_and_devices_are_refused(tmp_path):
    fifo = tmp_path / "pipe.urdf"
    os.mkfifo(fifo)
    start = time.perf_counter()
    refused(lambda: load_any_model(fifo), "is not a regular file", fifo)
    refused(lambda: load_model(fifo), "is not a regular file", fifo)
    assert time.perf_counter() - start < 1.0                  # no waiting for a writer
    refused(lambda: load_urdf("/dev/zero"), "is not a regular file", "/dev/zero")
    refused(lambda: load_any_model("/dev/zero"), "is not a regular file", "/dev/zero")


def test_large_file_needs_the_size_flag(tmp_path):
    padding = "<!--" + "x" * (2 << 20) + "-->"
    path = write(tmp_path, urdf().replace("<robot", padding + "<robot"))
    message = refused(lambda: load_urdf(path), "larger than the 1048576-byte limit", path)
    assert "--max-file-bytes" in message
    refused(lambda: load_any_model(path), "larger than", path)
    assert load_urdf(path, max_bytes=3 << 20).n == 2
    toml = tmp_path / "big.toml"
    toml.write_text((MODELS / "arm3.toml").read_text() + "#" * (2 << 20) + "\n")
    refused(lambda: load_model(toml), "--max-file-bytes", toml)


def test_non_utf8_is_refused(tmp_path):
    path = tmp_path / "latin.urdf"
    path.write_bytes(urdf().replace('name="two"', 'name="tw\xf6"').encode("latin-1"))
    refused(lambda: load_urdf(path), "is not UTF-8", path)
    refused(lambda: load_any_model(path.rename(tmp_path / "latin.toml")), "is not UTF-8", tmp_path)


def test_default_name_is_the_files_stem_as_an_identifier(tmp_path):
    """Not the <robot> name: xArm7's is UF_ROBOT, Z1's z1_description."""
    text = urdf().replace('name="two"', 'name="UF_ROBOT"')
    assert load_urdf(write(tmp_path, text, "My-Robot 2.urdf")).name == "my_robot_2"
    assert load_urdf(write(tmp_path, text, "2dof.urdf")).name == "r2dof"
    assert load_urdf(write(tmp_path, text, "xarm7.urdf"), name="arm").name == "arm"


def test_a_dh_table_is_named_by_its_file_and_digest():
    import hashlib
    from generator.emission.render import generate
    path = MODELS / "puma560_mdh.toml"
    model = load_any_model(path)
    assert model.source_sha256 == hashlib.sha256(path.read_bytes()).hexdigest()
    header = generate(model).files[f"{model.name}.h"]
    assert f"read from puma560_mdh.toml (sha256 {model.source_sha256})" in header and str(MODELS) not in header


def test_same_urdf_in_two_directories_gives_identical_files(tmp_path, monkeypatch):
    """The banner names the file and its digest, not its path, so checkouts in different places agree."""
    import hashlib
    from generator.cli import main
    text = urdf()
    outs = []
    for where in ("a", "b/deeper"):
        (tmp_path / where).mkdir(parents=True)
        path = write(tmp_path / where, text, "two.urdf")
        monkeypatch.chdir(tmp_path / where)
        outs.append(tmp_path / where / "out")
        assert main(["generate", "--model", str(path.resolve()), "--out", str(outs[-1])]) == 0
    first, second = ({p.name: p.read_bytes() for p in out.iterdir()} for out in outs)
    assert first == second and "two.h" in first
    header = first["two.h"].decode()
    assert f"read from two.urdf (sha256 {hashlib.sha256(text.encode()).hexdigest()})" in header
    assert "base link base (fixed to the world), tip link l2" in header and str(tmp_path) not in header


def test_tip_transform_composes_fixed_joints(tmp_path):
    """Two fixed joints after l2: Rz(pi/2) then 0.2 m along the turned x."""
    links = '<link name="a"/><link name="b"/>'
    joints = ('<joint name="fa" type="fixed"><parent link="l2"/><child link="a"/><origin rpy="0 0 1.5707963267948966"/></joint>'
              '<joint name="fb" type="fixed"><parent link="a"/><child link="b"/><origin xyz="0.2 0 0"/></joint>')
    chain = load_urdf(write(tmp_path, urdf(links, joints)))
    assert chain.tip_link == "b"
    assert chain.tip.rotation == (0.0, -1.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 1.0)
    assert chain.tip.translation == pytest.approx((0.0, 0.2, 0.0), abs=1e-16)
    assert math.isclose(chain.joints[1].body.mass, 1.0)


def test_visuals_and_collisions_are_not_read(tmp_path):
    """Geometry does not enter the dynamics: a broken <box> or a missing mesh is no error."""
    text = urdf(links='<link name="v"><visual><geometry><box size="a b c"/></geometry></visual>'
                      '<collision><geometry><mesh filename="package://nowhere/x.stl"/></geometry></collision></link>',
                joints='<joint name="jv" type="fixed"><parent link="l2"/><child link="v"/></joint>')
    chain = load_urdf(write(tmp_path, text), tip="v")
    assert [j.name for j in chain.joints] == ["j1", "j2"]


# -- friction from <dynamics> ------------------------------------------------------------------

def test_dynamics_damping_and_friction_are_the_joint_friction(tmp_path):
    """URDF's <dynamics damping friction>: viscous (N m s/rad) and Coulomb (N m) friction, as
    Drake, MuJoCo and Gazebo read damping; an overlay's values override them."""
    path = write(tmp_path, urdf(j2_extra='<dynamics damping="0.5" friction="0.2"/>'), "arm.urdf")
    chain = load_urdf(path)
    assert [(j.viscous_friction, j.coulomb_friction) for j in chain.joints] == [(0.0, 0.0), (0.5, 0.2)]
    assert any(note.startswith("<dynamics damping friction> read as viscous and Coulomb") and note.endswith(": j2")
               for note in chain.notes), chain.notes
    overlay = write(tmp_path, 'urdf = "arm.urdf"\n[joint.j2]\nviscous_friction = 2\n', "o.toml")
    assert [(j.viscous_friction, j.coulomb_friction) for j in load_any_model(overlay).joints] == [(0.0, 0.0), (2.0, 0.2)]


# -- snapping written right angles ---------------------------------------------------------------

@pytest.mark.parametrize("text,k", [
    ("1.5708", 1), ("1.571", 1), ("-1.5708", -1), ("3.1416", 2), ("3.14159", 2), ("3.14159265359", 2),
    ("1.57079632679", 1), ("-1.570796327", -1), ("1.57079632679490", 1), ("1.5707963267948966", 1),
    ("4.71239", 3), ("-3.14159", -2), ("6.2832", 4), ("15708e-4", 1),
    # too few decimals to say, not a right angle at its digits, not an angle of k pi/2 at all
    ("1.57", None), ("1.5", None), ("2", None), ("3.14", None), ("1.5710", None), ("1.5707", None),
    ("0.7854", None), ("0.000", None), ("1e-17", None), ("nan", None), ("1e-999999", None),
    ("1." + "0" * 90 + "1", None), ("1.5707963267948966192313216916397514420985846996875529104874722961", None),
])
def test_written_right_angle_reads_intent_from_the_digits(text, k):
    assert MIN_SNAP_DECIMALS == 3
    assert written_right_angle(text) == k


def _turned_arm(tmp_path, roll: str) -> Path:
    return write(tmp_path, urdf().replace('rpy="1.5707963267948966 0 0"', f'rpy="{roll} 0 0"'), f"arm_{roll}.urdf")


def test_rounded_right_angles_give_the_exact_model(tmp_path):
    """"1.5708" (3.7e-6 from pi/2) and "1.57079632679" (4.9e-12) are both pi/2: the same model as
    the file that writes pi/2 to the last digit, each snap recorded with its change; 1.57 is not
    snapped, and exact_geometry keeps the file's 1.5708."""
    exact = load_urdf(_turned_arm(tmp_path, "1.5707963267948966"))
    assert exact.snapped == ()
    for roll, change in (("1.5708", 3.67320510341607e-06), ("1.57079632679", 4.8965e-12)):
        chain = load_urdf(_turned_arm(tmp_path, roll))
        assert chain.joints == exact.joints and chain.tip == exact.tip
        (snap,) = chain.snapped
        assert (snap.where, snap.written, snap.multiple) == ("joint 'j2' <origin rpy> roll", roll, 1)
        assert snap.change == pytest.approx(change, rel=1e-4)
        assert snap.text() == f"joint 'j2' <origin rpy> roll: {roll} -> pi/2 (by {change:.1e} rad)"
        kept = load_urdf(_turned_arm(tmp_path, roll), exact_geometry=True)
        assert kept.snapped == () and kept.joints[1].origin.rotation[4] == math.cos(float(roll)) != 0
    assert load_urdf(_turned_arm(tmp_path, "1.57")).snapped == ()


def test_inertial_origins_snap_too_and_the_overlay_keeps_exact_geometry(tmp_path):
    text = urdf().replace('<origin xyz="0 0 0.1"/>', '<origin xyz="0 0 0.1" rpy="0 0 -3.1416"/>', 1)
    chain = load_urdf(write(tmp_path, text, "arm.urdf"))
    assert [(s.where, s.multiple) for s in chain.snapped] == [("link 'l1' <inertial> <origin rpy> yaw", -2)]
    overlay = write(tmp_path, 'urdf = "arm.urdf"\nexact_geometry = true\n', "o.toml")
    assert load_any_model(overlay).snapped == ()
    assert load_any_model(write(tmp_path, 'urdf = "arm.urdf"\n', "plain.toml")).snapped == chain.snapped
    assert load_any_model(tmp_path / "plain.toml", exact_geometry=True).snapped == ()
    bad = write(tmp_path, 'urdf = "arm.urdf"\nexact_geometry = "yes"\n', "bad.toml")
    refused(lambda: load_any_model(bad), "exact_geometry must be true or false", bad)


def test_snapped_urdf_text_writes_the_loaded_angles(tmp_path):
    """What a reference parser is given: the loader's doubles, nothing else changed."""
    path = _turned_arm(tmp_path, "-1.5708")
    text = snapped_urdf_text(path)
    assert 'rpy="-1.5707963267948966 0.0 0.0"' in text and "1.5708" not in text
    again = write(tmp_path, text, "again.urdf")
    assert load_urdf(again).joints == load_urdf(path).joints and load_urdf(again).snapped == ()


def test_generate_lists_snaps_in_the_banner_and_on_stderr(tmp_path, capsys):
    from generator.cli import main
    path = write(tmp_path, urdf(j2_extra='<dynamics damping="0.5"/>').replace(
        'rpy="1.5707963267948966 0 0"', 'rpy="1.5708 0 0"'), "arm.urdf")
    assert main(["generate", "--model", str(path), "--out", str(tmp_path / "out")]) == 0
    err = capsys.readouterr().err
    assert ("robot-codegen: note: 1 written angle(s) snapped to multiples of pi/2, largest change 3.7e-06 rad"
            in err and "  joint 'j2' <origin rpy> roll: 1.5708 -> pi/2 (by 3.7e-06 rad)" in err), err
    header = (tmp_path / "out" / "arm.h").read_text()
    assert " * 1 written angle(s) snapped to multiples of pi/2" in header
    assert " *   joint 'j2' <origin rpy> roll: 1.5708 -> pi/2 (by 3.7e-06 rad)" in header
    assert " * <dynamics damping friction> read as viscous and Coulomb friction" in header
    assert main(["generate", "--model", str(path), "--exact-geometry", "--out", str(tmp_path / "exact")]) == 0
    assert "snapped" not in capsys.readouterr().err and "snapped" not in (tmp_path / "exact" / "arm.h").read_text()


def test_a_fixed_branch_1000_joints_deep_loads(tmp_path):
    """The tree walks are loops: a 300 KB file must not exhaust Python's recursion limit
    (the Python API and, through it, the command line)."""
    import subprocess
    import sys
    deep = 1500
    branch = "".join(f'<link name="f{k}">{INERTIAL.format(m="0.01", i="0.001")}</link>'
                     f'<joint name="w{k}" type="fixed"><parent link="{"l2" if k == 0 else f"f{k - 1}"}"/>'
                     f'<child link="f{k}"/><origin xyz="0 0.001 0"/></joint>' for k in range(deep))
    path = write(tmp_path, urdf(links=branch))
    plain = load_urdf(write(tmp_path, urdf(), "plain.urdf"))
    for tip in (f"f{deep - 1}", "l2"):        # the branch on the chain's path, then welded below the tip
        chain = load_urdf(path, tip=tip)
        assert chain.n == 2 and chain.joints[1].body.mass == pytest.approx(plain.joints[1].body.mass + 0.01 * deep)
    run = subprocess.run([sys.executable, "-m", "generator", "excite", "--model", str(path), "--tip", "l2",
                          "--iterations", "1", "--out", str(tmp_path / "t.csv")], capture_output=True, text=True,
                         timeout=600)
    assert run.returncode == 0 and "Traceback" not in run.stderr, run.stderr


def test_exporter_residues_below_1e_12_read_as_zero(tmp_path):
    """5.55e-17 for 0 (12 of example-robot-data's URDFs have such values): the same robot as
    with 0 written, in double and in float alike; a subnormal never reaches the C."""
    plain = load_urdf(write(tmp_path, urdf(), "plain.urdf"))
    noisy = urdf(axis="5.551115123125783e-17 1 -7.46e-34").replace('ixy="0"', 'ixy="-9.32e-13"')
    noisy = noisy.replace('<origin xyz="0 0 0.5"/>', '<origin xyz="1e-310 0 0.5"/>', 1)
    chain = load_urdf(write(tmp_path, noisy, "noisy.urdf"))
    assert chain.joints == plain.joints and chain.tip == plain.tip
