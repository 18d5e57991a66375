"""DH and modified-DH tables (models/*.toml) against the same robots written as URDF.

The URDF is written here, independently of generator.model.dh: each DH row becomes URDF joints
whose origins are the row's elementary transforms (standard DH: a revolute joint
rpy = (0, 0, theta) then a fixed joint xyz = (a, 0, d) rpy = (alpha, 0, 0) into link i's
DH frame, where the inertial is given as in the table; modified DH: a fixed joint
xyz = (a, 0, 0) rpy = (alpha, 0, 0) then the moving joint xyz = (0, 0, d) rpy = (0, 0, theta)).
URDF's own composition and the loader's fixed-joint merging then do what generator.model.dh does
by its frame algebra. Both ChainModels, and Pinocchio's parse of the URDF, must agree to
1e-12; the tip pose must equal the DH matrices multiplied out with numpy.
"""
from __future__ import annotations

import tomllib

import numpy as np
import pytest

from conftest import MODELS, rel_err
from generator.model.dh import load_dh
from generator.verification.engines import PinocchioArm
from generator.model.loaders import load_any_model
from generator.model.planar import ModelError
from generator.model.urdf import load_urdf

DH_FILES = ["ur5_dh.toml", "puma560_mdh.toml", "scara_dh.toml"]
SETTINGS = ("rotor_inertia", "gear_ratio", "viscous_friction", "coulomb_friction", "coulomb_smoothing")


def _origin(xyz=(0.0, 0.0, 0.0), rpy=(0.0, 0.0, 0.0)) -> str:
    return f'<origin xyz="{" ".join(map(repr, map(float, xyz)))}" rpy="{" ".join(map(repr, map(float, rpy)))}"/>'


def _inertial(row) -> str:
    i = row.get("inertia", [0.0] * 6)
    return (f'<inertial>{_origin(row.get("com", (0, 0, 0)))}<mass value="{row["mass"]!r}"/>'
            f'<inertia ixx="{i[0]}" ixy="{i[1]}" ixz="{i[2]}" iyy="{i[3]}" iyz="{i[4]}" izz="{i[5]}"/></inertial>')


def dh_to_urdf(table: dict) -> str:
    modified = table["convention"] == "modified_dh"
    parts = ['<link name="frame0"/>']
    for i, row in enumerate(table["joint"], start=1):
        a, alpha, d, theta = (float(row.get(k, 0.0)) for k in ("a", "alpha", "d", "theta"))
        kind = row.get("type", "revolute")
        name = row.get("name", f"joint{i}")
        axis = '<axis xyz="0 0 1"/><limit lower="-10" upper="10" effort="1" velocity="1"/>'
        # the link a joint moves must have an <inertial>: the intermediate ones are massless
        massless = {"mass": 0.0, "inertia": [0.0] * 6}
        parts.append(f'<link name="mid{i}">{_inertial(massless)}</link><link name="frame{i}">{_inertial(row)}</link>')
        if modified:
            parts.append(f'<joint name="pre{i}" type="fixed"><parent link="frame{i - 1}"/><child link="mid{i}"/>'
                         f'{_origin((a, 0, 0), (alpha, 0, 0))}</joint>')
            parts.append(f'<joint name="{name}" type="{kind}"><parent link="mid{i}"/><child link="frame{i}"/>'
                         f'{_origin((0, 0, d), (0, 0, theta))}{axis}</joint>')
        else:
            before, after = (((0, 0, 0), (a, 0, d)) if kind == "revolute" else ((0, 0, d), (a, 0, 0)))
            parts.append(f'<joint name="{name}" type="{kind}"><parent link="frame{i - 1}"/><child link="mid{i}"/>'
                         f'{_origin(before, (0, 0, theta))}{axis}</joint>')
            parts.append(f'<joint name="post{i}" type="fixed"><parent link="mid{i}"/><child link="frame{i}"/>'
                         f'{_origin(after, (alpha, 0, 0))}</joint>')
    tip = table.get("tip", {})
    n = len(table["joint"])
    parts.append(f'<link name="tool"/><joint name="tool_joint" type="fixed"><parent link="frame{n}"/>'
                 f'<child link="tool"/>{_origin(tip.get("xyz", (0, 0, 0)), tip.get("rpy", (0, 0, 0)))}</joint>')
    return '<robot name="from_dh">' + "".join(parts) + "</robot>"


def _rz(t):
    c, s = np.cos(t), np.sin(t)
    return np.array([[c, -s, 0, 0], [s, c, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1.0]])


def _rx(t):
    c, s = np.cos(t), np.sin(t)
    return np.array([[1, 0, 0, 0], [0, c, -s, 0], [0, s, c, 0], [0, 0, 0, 1.0]])


def _tr(x, y, z):
    m = np.eye(4)
    m[:3, 3] = (x, y, z)
    return m


def _rpy(r, p, y):
    cr, sr, cp, sp, cy, sy = np.cos(r), np.sin(r), np.cos(p), np.sin(p), np.cos(y), np.sin(y)
    rz = np.array([[cy, -sy, 0], [sy, cy, 0], [0, 0, 1]])
    ry = np.array([[cp, 0, sp], [0, 1, 0], [-sp, 0, cp]])
    rx = np.array([[1, 0, 0], [0, cr, -sr], [0, sr, cr]])
    m = np.eye(4)
    m[:3, :3] = rz @ ry @ rx
    return m


def dh_tip_pose(table: dict, q) -> np.ndarray:
    """The textbook product of the table's DH matrices at q, then [tip]."""
    pose = np.eye(4)
    for row, qi in zip(table["joint"], q):
        a, alpha, d, theta = (float(row.get(k, 0.0)) for k in ("a", "alpha", "d", "theta"))
        if row.get("type", "revolute") == "revolute":
            theta += qi
        else:
            d += qi
        if table["convention"] == "modified_dh":
            pose = pose @ _rx(alpha) @ _tr(a, 0, 0) @ _rz(theta) @ _tr(0, 0, d)
        else:
            pose = pose @ _rz(theta) @ _tr(0, 0, d) @ _tr(a, 0, 0) @ _rx(alpha)
    tip = table.get("tip", {})
    return pose @ _tr(*tip.get("xyz", (0, 0, 0))) @ _rpy(*tip.get("rpy", (0, 0, 0)))


@pytest.mark.parametrize("filename", DH_FILES)
def test_dh_table_equals_its_urdf(tmp_path, filename):
    table = tomllib.loads((MODELS / filename).read_text())
    dh_chain = load_dh(MODELS / filename)
    assert load_any_model(MODELS / filename) == dh_chain
    urdf = tmp_path / "robot.urdf"
    urdf.write_text(dh_to_urdf(table))
    names = [row.get("name", f"joint{i}") for i, row in enumerate(table["joint"], start=1)]
    overlay = {"joint": {name: {k: row[k] for k in SETTINGS if k in row}
                         for name, row in zip(names, table["joint"])}}
    urdf_chain = load_urdf(urdf, gravity=table.get("gravity"), overlay=overlay)
    engines = {"dh": PinocchioArm(dh_chain), "urdf": PinocchioArm(urdf_chain),
               "pin-urdf": PinocchioArm.from_urdf(urdf, urdf_chain)}
    rng = np.random.default_rng(3)
    worst = {}
    for _ in range(100):
        n = dh_chain.n
        q, qd, qdd, tau = (rng.uniform(-np.pi, np.pi, n), rng.uniform(-3, 3, n),
                           rng.uniform(-10, 10, n), rng.uniform(-20, 20, n))
        ref = engines["dh"]
        cond = np.linalg.cond(ref.mass_matrix(q))
        checks = {
            "H": lambda e: e.mass_matrix(q), "C": lambda e: e.coriolis_matrix(q, qd),
            "G": lambda e: e.gravity(q), "ID": lambda e: e.inverse_dynamics(q, qd, qdd),
            "FD": lambda e: e.forward_dynamics(q, qd, tau), "tip": lambda e: e.forward_kinematics(q),
            "J": lambda e: e.tip_jacobian(q),
        }
        for what, f in checks.items():
            tol = max(1e-12, 10 * np.finfo(float).eps * cond) if what == "FD" else 1e-12
            for name in ("urdf", "pin-urdf"):
                err = rel_err(f(engines[name]), f(ref))
                worst[what] = max(worst.get(what, 0), err)
                assert err <= tol, f"{filename} {name} {what}: {err:.1e}"
        err = rel_err(ref.forward_kinematics(q), dh_tip_pose(table, q))
        worst["tip vs numpy DH"] = max(worst.get("tip vs numpy DH", 0), err)
        assert err <= 1e-14
    print(f"\n  {filename} worst: " + ", ".join(f"{k} {v:.1e}" for k, v in worst.items()), end="")


def test_scara_quill_slides_down():
    """q3 moves the tool straight down (alpha_2 = pi), by exactly q3."""
    chain = load_dh(MODELS / "scara_dh.toml")
    arm = PinocchioArm(chain)
    q = np.array([0.3, -0.7, 0.0, 1.1])
    low = arm.forward_kinematics(q + [0, 0, 0.15, 0])[:3, 3]
    assert np.allclose(low - arm.forward_kinematics(q)[:3, 3], [0, 0, -0.15], atol=1e-15)


def test_rounded_dh_angles_snap_as_in_urdf(tmp_path):
    """The UR5 table with pi/2 written 1.5708 and a tip roll of 3.1416: the same chain as the
    exact table (URDF's rule, docs/spatial.md), each snap recorded; exact_geometry keeps them."""
    text = (MODELS / "ur5_dh.toml").read_text().replace("1.5707963267948966", "1.5708")
    assert "1.5708" in text and text.rstrip().endswith("xyz = [0.0, 0.0, 0.05]")     # the [tip] table
    (tmp_path / "rounded.toml").write_text(text + "rpy = [3.1416, 0.0, 0.0]\n")
    (tmp_path / "exact.toml").write_text(text.replace("1.5708", "1.5707963267948966")
                                         + "rpy = [3.141592653589793, 0.0, 0.0]\n")
    rounded, exact = load_dh(tmp_path / "rounded.toml"), load_dh(tmp_path / "exact.toml")
    assert rounded.joints == exact.joints and rounded.tip == exact.tip and exact.snapped == ()
    assert [(s.where, s.written, s.multiple) for s in rounded.snapped] == [
        ("joint 1 alpha", "1.5708", 1), ("joint 4 alpha", "1.5708", 1), ("joint 5 alpha", "-1.5708", -1),
        ("tip rpy roll", "3.1416", 2)]
    kept = load_any_model(tmp_path / "rounded.toml", exact_geometry=True)
    assert kept.snapped == () and kept.joints[1].origin != exact.joints[1].origin
    (tmp_path / "kept.toml").write_text("exact_geometry = true\n" + text)     # before any table
    assert load_dh(tmp_path / "kept.toml").snapped == ()


DH_GOOD = 'name = "r"\nconvention = "dh"\n[[joint]]\na = 1.0\nmass = 1.0\ninertia = [0.1, 0, 0, 0.1, 0, 0.1]\n'


@pytest.mark.parametrize("text,fragment", [
    (DH_GOOD.replace('convention = "dh"\n', ""), "say which one"),
    (DH_GOOD.replace('"dh"', '"craig"'), "modified_dh"),
    (DH_GOOD + "alfa = 0.1\n", "did you mean 'alpha'"),
    (DH_GOOD.replace("[[joint]]", "convension = 1\n[[joint]]"), "did you mean 'convention'"),
    (DH_GOOD + 'type = "prismatik"\n', "prismatic"),
    (DH_GOOD.replace("mass = 1.0\n", ""), "'mass'"),
    (DH_GOOD.replace("mass = 1.0", "mass = 0.0"), "mass"),
    (DH_GOOD.replace("a = 1.0", "a = nan"), "finite"),
    (DH_GOOD + "com = [0, 1]\n", "3 numbers"),
    (DH_GOOD + "[tip]\nxyz = [0, 0, 1]\nrpi = [0, 0, 0]\n", "did you mean 'rpy'"),
    (DH_GOOD.replace("0.1, 0, 0, 0.1, 0, 0.1", "0.1, 0, 0, 0.1, 0, 0.5"), "triangle"),
])
def test_bad_dh_files(tmp_path, text, fragment):
    path = tmp_path / "bad.toml"
    path.write_text(text)
    with pytest.raises(ModelError) as info:
        load_any_model(path)
    message = str(info.value)
    assert fragment in message and "\n" not in message and str(path) in message
