"""Random serial chains and random kinematic trees as URDF text plus an overlay, for tests
that need many robots.

    chain = random_chain(n, seed)     # n = 1..60 moving joints
    chain.urdf                        # URDF text
    chain.overlay_toml("chain.urdf")  # overlay file text: base, tip, gravity, rotor, friction
    tree = random_tree(n, seed)       # n = 2..60 moving bodies; tree.tip is None (the whole tree)
    tree.overlay_toml("tree.urdf", floating_base=True)   # the tree on a free joint
    mjcf = random_mjcf_tree(n, seed, floating=True)      # MJCF text with ball joints (mjcf.mjcf)

Each chain mixes revolute, continuous and prismatic joints about random unit axes (some
+-x/y/z, some oblique, some written unnormalised), with random origins whose rpy are
often exact multiples of pi/2; fixed joints sit between moving ones; side branches (fixed
and moving, so they get locked) hang off random links; a fixed tool is the tip and a further
link hangs below it; every other seed mounts the base on a "world" link through a revolute
joint (locked at 0 by choosing base = "base_link"). Inertias are random rotations of random
principal moments that satisfy the triangle inequality, with random <inertial> rpy.
Gravity is oblique; rotor inertia, gear ratio and friction come from the overlay.

A tree has the same joints, axes, origins, inertias, gravity and overlay settings, and no tip:
every moving joint below base_link is one of its n bodies. Its topology: two branches start at
the base; from n >= 4 the first body has two children (so a moving body branches); every
further body hangs on a body with fewer than three children (or on the base), more often on
the body made just before it (so that large trees are deep, not bushes). Fixed joints sit
inside it: a spacer link (massive or not) between a body and a child joint, and massive fixed
leaves, both merged into the body they hang on. The URDF lists the links and joints in the
order they were made, which is not depth-first, and Pinocchio's parser visits a link's children
by joint name (joint10 before joint2, spacer joints after the others): a loader that follows
the file instead of Pinocchio's order gets these trees wrong.

An MJCF tree (random_mjcf_tree) has random_tree's topology and adds what URDF cannot say:
ball joints, a free joint on its root body (or the root welded to the world), hinges anchored
off the body origin; its doc says what else it mixes.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class RandomRobot:
    urdf: str
    base: str
    tip: str | None          # None: a tree, taken whole
    gravity: tuple[float, float, float]
    settings: dict           # joint name -> {overlay key: value}

    def overlay_toml(self, urdf_file: str, name: str = "random_chain", floating_base: bool = False) -> str:
        """The overlay; `floating_base` roots the tree at a free joint carrying the base link."""
        lines = [f'urdf = "{urdf_file}"', f'name = "{name}"', f'base = "{self.base}"',
                 *([f'tip = "{self.tip}"'] if self.tip is not None else []),
                 *(["floating_base = true"] if floating_base else []),
                 f"gravity = [{', '.join(repr(g) for g in self.gravity)}]",
                 "", "[defaults]", "gear_ratio = 1.0"]
        for joint, values in self.settings.items():
            lines += ["", f"[joint.{joint}]"] + [f"{k} = {v!r}" for k, v in values.items()]
        return "\n".join(lines) + "\n"


# per URDF joint type (a continuous joint has none)
_LIMITS = {"revolute": '<limit lower="-3.0" upper="3.0" effort="50" velocity="2"/>',
           "prismatic": '<limit lower="-0.5" upper="0.5" effort="100" velocity="1"/>'}


def _f(x: float) -> str:
    return repr(float(x))


class _Writer:
    def __init__(self, rng: np.random.Generator):
        self.rng = rng
        self.parts: list[str] = []

    def angle(self) -> float:
        """Half the time an exact multiple of pi/2 (the case snapping is for)."""
        if self.rng.random() < 0.5:
            return float(self.rng.integers(-2, 3)) * math.pi / 2
        return float(self.rng.uniform(-math.pi, math.pi))

    def origin(self, scale: float = 0.4) -> str:
        xyz = self.rng.uniform(-scale, scale, 3)
        rpy = [self.angle() for _ in range(3)]
        return f'<origin xyz="{" ".join(map(_f, xyz))}" rpy="{" ".join(map(_f, rpy))}"/>'

    def inertial(self) -> str:
        rng = self.rng
        a, b = rng.uniform(0.005, 0.3, 2)
        c = rng.uniform(abs(a - b), a + b)                     # triangle inequality holds
        q, r = np.linalg.qr(rng.normal(size=(3, 3)))
        rot = q * np.sign(np.diag(r))
        if np.linalg.det(rot) < 0:
            rot[:, 0] = -rot[:, 0]
        i = rot @ np.diag([a, b, c]) @ rot.T
        return (f'<inertial>{self.origin(0.2)}<mass value="{_f(rng.uniform(0.1, 5.0))}"/>'
                f'<inertia ixx="{_f(i[0, 0])}" ixy="{_f(i[0, 1])}" ixz="{_f(i[0, 2])}" '
                f'iyy="{_f(i[1, 1])}" iyz="{_f(i[1, 2])}" izz="{_f(i[2, 2])}"/></inertial>')

    def axis(self) -> str:
        rng = self.rng
        pick = rng.random()
        if pick < 0.4:
            v = np.zeros(3)
            v[rng.integers(3)] = rng.choice([-1.0, 1.0])
        else:
            v = rng.normal(size=3)
            v = v / np.linalg.norm(v) if pick < 0.7 else v * 2.5      # some unnormalised
        return f'<axis xyz="{" ".join(map(_f, v))}"/>'

    def link(self, name: str, massive: bool = True) -> None:
        self.parts.append(f'<link name="{name}">{self.inertial() if massive else ""}</link>')

    def joint(self, name: str, kind: str, parent: str, child: str) -> None:
        body = f'<parent link="{parent}"/><child link="{child}"/>{self.origin()}'
        if kind != "fixed":
            body += self.axis()
        body += _LIMITS.get(kind, "")
        self.parts.append(f'<joint name="{name}" type="{kind}">{body}</joint>')


def _moving_link(w: "_Writer", rng: np.random.Generator, k: int, parent: str, moving: list) -> str:
    """link{k} on a revolute, continuous or prismatic joint{k} hanging from `parent`, sometimes
    through a fixed spacer link in between; the joint's name is appended to `moving`. Returns
    link{k}."""
    if rng.random() < 0.3:                                      # a fixed link in between
        w.link(f"spacer{k}", massive=bool(rng.random() < 0.5))
        w.joint(f"spacer_joint{k}", "fixed", parent, f"spacer{k}")
        parent = f"spacer{k}"
    kind = rng.choice(["revolute", "continuous", "prismatic"], p=[0.5, 0.25, 0.25])
    w.link(f"link{k}")
    w.joint(f"joint{k}", str(kind), parent, f"link{k}")
    moving.append(f"joint{k}")
    return f"link{k}"


def random_chain(n: int, seed: int) -> RandomRobot:
    """A random n-joint chain (module doc), reproducible from the seed."""
    if not 1 <= n <= 60:
        raise ValueError(f"random chains have 1 to 60 moving joints, got {n}")
    rng = np.random.default_rng(seed)
    w = _Writer(rng)
    w.link("base_link")
    if seed % 2:
        w.link("world", massive=False)
        w.joint("mount", "revolute", "world", "base_link")
    previous, moving, side = "base_link", [], 0
    for k in range(1, n + 1):
        previous = _moving_link(w, rng, k, previous, moving)
        if rng.random() < 0.3:                                  # a side branch, locked
            side += 1
            w.link(f"side{side}", massive=True)
            w.joint(f"side_joint{side}", str(rng.choice(["fixed", "revolute", "prismatic"])),
                    previous, f"side{side}")
            if rng.random() < 0.5:
                w.link(f"side{side}_end")
                w.joint(f"side_joint{side}_end", "continuous", f"side{side}", f"side{side}_end")
    w.link("tool", massive=bool(rng.random() < 0.5))
    w.joint("tool_joint", "fixed", previous, "tool")
    w.link("tool_tcp", massive=False)
    w.joint("tcp_joint", "fixed", "tool", "tool_tcp")
    return _robot(w, moving, f"random{n}_{seed}", tip="tool")


def random_tree(n: int, seed: int) -> RandomRobot:
    """A random tree of n moving bodies (module doc), reproducible from the seed."""
    if not 2 <= n <= 60:
        raise ValueError(f"random trees have 2 to 60 moving bodies, got {n}")
    rng = np.random.default_rng(seed)
    w = _Writer(rng)
    w.link("base_link")
    children = {"base_link": 0}
    moving = []
    for k in range(1, n + 1):
        _moving_link(w, rng, k, _tree_parent(rng, k, n, children, "base_link"), moving)
        if rng.random() < 0.25:                                 # a fixed leaf, merged
            w.link(f"leaf{k}")
            w.joint(f"leaf_joint{k}", "fixed", f"link{k}", f"leaf{k}")
    return _robot(w, moving, f"random_tree{n}_{seed}", tip=None)


def _tree_parent(rng: np.random.Generator, k: int, n: int, children: dict, root: str) -> str:
    """The link body k of an n-body tree hangs on (the module doc's topology), counted in
    `children` (link -> its children so far), to which body k's "link{k}" is added."""
    if k <= 2:
        parent = root
    elif k <= 4 and n >= 4:
        parent = "link1"
    else:
        open_ = [p for p, c in children.items() if c < 3]
        weights = np.array([3.0 if p == f"link{k - 1}" else 1.0 for p in open_])
        parent = open_[rng.choice(len(open_), p=weights / weights.sum())]
    children[parent] += 1
    children[f"link{k}"] = 0
    return parent


def _robot(w: _Writer, moving: list[str], name: str, tip: str | None) -> RandomRobot:
    """The document `w` wrote, with an oblique gravity and random rotors and friction on
    some of the `moving` joints."""
    rng = w.rng
    direction = rng.normal(size=3)
    gravity = tuple(float(g) for g in 9.81 * direction / np.linalg.norm(direction))
    settings = {}
    for joint in moving:
        if rng.random() < 0.7:
            settings[joint] = {"rotor_inertia": float(rng.uniform(1e-5, 1e-3)),
                               "gear_ratio": float(rng.uniform(5, 100)),
                               "viscous_friction": float(rng.uniform(0, 2)),
                               "coulomb_friction": float(rng.uniform(0, 3)),
                               "coulomb_smoothing": float(rng.uniform(0.01, 0.1))}
    urdf = f'<?xml version="1.0"?>\n<robot name="{name}">\n' + "\n".join(w.parts) + "\n</robot>\n"
    return RandomRobot(urdf=urdf, base="base_link", tip=tip, gravity=gravity, settings=settings)


@dataclass(frozen=True)
class RandomMJCF:
    mjcf: str                        # MJCF text
    gravity: tuple[float, float, float]
    floating: bool                   # the root body has a free joint


# MJCF <joint> attributes per kind of moving joint (a continuous joint is a hinge without range)
_MJCF_JOINTS = {"revolute": 'type="hinge" range="-3.0 3.0"', "continuous": 'type="hinge"',
                "prismatic": 'type="slide" range="-0.5 0.5"', "spherical": 'type="ball"'}
# body orientations written exactly: the identity, half turns, the (x y z) cycle, a quarter turn
_EXACT_QUATS = ((1.0, 0.0, 0.0, 0.0), (0.0, 1.0, 0.0, 0.0), (0.0, 0.0, 0.0, -1.0),
                (0.5, 0.5, 0.5, 0.5), (0.5, -0.5, 0.5, -0.5), (math.sqrt(0.5), 0.0, math.sqrt(0.5), 0.0))


def random_mjcf_tree(n: int, seed: int, floating: bool = True) -> RandomMJCF:
    """A random MJCF tree of n moving bodies, reproducible from the seed, with ball joints.

    random_tree's topology (branches at the root, bodies with 2-3 children, deep more than
    bushy) below a root body "base" on a free joint (`floating`; its body pose is the free
    joint's qpos0, not a placement) or welded to the world at its origin (not `floating`: one
    root body at the identity, since Pinocchio's MJCF parser reads the first body of <worldbody>
    only and takes its frame for the world's). Joints: hinges with
    and without range (revolute, continuous), slides and balls, about random axes (some not
    normalised, which MuJoCo normalises), hinges and balls anchored off the body origin (`pos`)
    half the time, some with armature; body orientations random or exact (_EXACT_QUATS).
    Bodies without a joint sit inside the tree: spacers (massive or not) between a body and a
    child, and massive leaves. Inertias are principal moments with the triangle inequality in a
    random principal frame (`quat`). Gravity is oblique (`<option gravity>`). Unlike the URDF
    trees, the file lists the bodies nested, so MuJoCo's (and Pinocchio's MJCF parser's) order
    is the order they were made.
    """
    if not 2 <= n <= 60:
        raise ValueError(f"random MJCF trees have 2 to 60 moving bodies, got {n}")
    rng = np.random.default_rng(seed)
    w = _Writer(rng)
    vector = lambda v: " ".join(map(_f, v))

    def quat() -> str:
        if rng.random() < 0.5:
            return vector(_EXACT_QUATS[int(rng.integers(len(_EXACT_QUATS)))])
        q = rng.normal(size=4)
        return vector(q / np.linalg.norm(q))

    def inertial() -> str:
        a, b = rng.uniform(0.005, 0.3, 2)
        c = rng.uniform(abs(a - b), a + b)
        return (f'<inertial pos="{vector(rng.uniform(-0.2, 0.2, 3))}" quat="{quat()}" '
                f'mass="{_f(rng.uniform(0.1, 5.0))}" diaginertia="{vector((a, b, c))}"/>')

    def placement() -> str:
        return f'pos="{vector(rng.uniform(-0.4, 0.4, 3))}" quat="{quat()}"'

    root = "base"
    children, inside = {root: 0}, {root: []}           # body -> XML of what hangs on it
    for k in range(1, n + 1):
        parent = _tree_parent(rng, k, n, children, root)
        if rng.random() < 0.3:                                  # a body without joint in between
            spacer = f"spacer{k}"
            inside[spacer] = []
            inside[parent].append((spacer, f'<body name="{spacer}" {placement()}>'
                                   + (inertial() if rng.random() < 0.5 else "")))
            parent = spacer
        kind = str(rng.choice(list(_MJCF_JOINTS), p=[0.35, 0.15, 0.2, 0.3]))
        joint = f'<joint name="joint{k}" {_MJCF_JOINTS[kind]}'
        if kind != "spherical":
            joint += f' axis{w.axis().removeprefix("<axis xyz").removesuffix("/>")}'
        if kind != "prismatic" and rng.random() < 0.5:
            joint += f' pos="{vector(rng.uniform(-0.1, 0.1, 3))}"'
        if kind != "spherical" and rng.random() < 0.5:
            joint += f' armature="{_f(rng.uniform(1e-4, 1e-2))}"'
        inside[f"link{k}"] = []
        inside[parent].append((f"link{k}", f'<body name="link{k}" {placement()}>{joint}/>{inertial()}'))
        if rng.random() < 0.25:                                 # a body without joint at a leaf
            inside[f"link{k}"].append((None, f'<body name="leaf{k}" {placement()}>{inertial()}'))

    def nested(body: str, depth: int) -> str:
        pad = "  " * depth
        return "".join(f"{pad}{head}\n" + (nested(child, depth + 1) if child else "") + f"{pad}</body>\n"
                       for child, head in inside[body])

    direction = rng.normal(size=3)
    gravity = tuple(float(g) for g in 9.81 * direction / np.linalg.norm(direction))
    name = f"random_{'floating' if floating else 'fixed'}_tree{n}_{seed}"
    pose = placement() if floating else 'pos="0 0 0"'    # (Pinocchio's parser ignores a root's placement)
    tree = (f'    <body name="base" {pose}>\n' + ('      <freejoint name="root"/>\n' if floating else "")
            + f"      {inertial()}\n" + nested(root, 3) + "    </body>\n")
    mjcf = (f'<mujoco model="{name}">\n  <option gravity="{vector(gravity)}"/>\n  <worldbody>\n'
            f"{tree}  </worldbody>\n</mujoco>\n")
    return RandomMJCF(mjcf=mjcf, gravity=gravity, floating=floating)
