"""What `make bench` times: the robots as cases (bench/README.md, "Adding a robot").

A Case gives a model's generated C (built by generator.emission.render.generate), the Pinocchio model
the same robot is built as, optionally a MuJoCo model, and the functions to time. The planar
arms of --ns and the spatial robots of --robots are the cases today: serial chains (Panda and
UR5 to their tips, the planar arm as URDF) and kinematic trees (Solo12, TALOS full, the Panda
with its fingers; Solo12 and TALOS on a free-flyer root with --floating-base), each written
joint by joint for Pinocchio (write_chain_model, a parent per joint).

A tree also times `nonlinear_effects`, C(q, qd) qd + G(q), against Pinocchio's
nonLinearEffects: the generated C API gives it as two calls, `coriolis` then `gravity`
(bench/generated_bench.c), or as one, `inverse_dynamics` at qdd = 0
(`nonlinear_effects_one_call`, the joints' friction included), timed against the same
nonLinearEffects (REFERENCE_FUNCTION).
"""
from __future__ import annotations

import tempfile
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Callable

from generator.emission.api import BY_NAME, Build
from generator.model.joint_types import joint_type
from generator.verification.engines.mujoco_engine import mjcf_chain
from generator.verification.engines.pinocchio_engine import joint_model
from generator.model.loaders import load_any_model
from generator.model.planar import uniform_model
from generator.emission.options import GenerationOptions
from generator.verification.paper_case import PAPER
from generator.model.planar_loader import as_chain
from generator.emission.render import generate
from generator.model.robots import erd_path

BENCH_NS = (2, 3, 5, 7, 10, 15, 20, 30)
GEN_NS = (7, 10, 20, 30, 50, 100)
PAPER_N = PAPER.n
FUNCTIONS = ("mass_matrix", "coriolis", "gravity", "inverse_dynamics", "forward_dynamics", "rk4_step",
             "dynamics")
# the registry's RK4 step among them (its entry with a torque callback), which MuJoCo's mj_step times too
STEPS = tuple(f for f in FUNCTIONS if BY_NAME[f].torque_callback)
PIN_ENGINES = ("pinocchio", "pinocchio_so")
# what the generated side of `nonlinear_effects` calls (bench/generated_bench.c)
NONLINEAR_EFFECTS = ("coriolis", "gravity")
# a generated row timed against another name's reference (its own name otherwise)
REFERENCE_FUNCTION = {"nonlinear_effects_one_call": "nonlinear_effects"}
# The serial spatial robots' targets (issue 9), and the trees' (issue 20, Solo12 and TALOS):
# generated / the faster Pinocchio build (the worse ratio).
SPATIAL_TARGETS = {"mass_matrix": 0.2, "coriolis": 0.2, "gravity": 0.2, "inverse_dynamics": 0.15,
                   "forward_dynamics": 0.12}
TREE_TARGETS = {"inverse_dynamics": 0.20, "forward_dynamics": 0.20, "mass_matrix": 0.25, "nonlinear_effects": 0.20}
TREE_DERIVATIVE_TARGETS = {"inverse_dynamics_derivatives": 0.25, "forward_dynamics_derivatives": 0.30}
# issue 20's limits on generating a tree with every function, end to end: (wall s, max RSS MiB)
TREE_GENERATION_LIMITS = {name: limits for base, limits in (("solo12", (15.0, None)), ("talos", (120.0, 4096.0)))
                          for name in (base, f"{base}_floating")}
# and on gcc -O2 compiling TALOS's whole generated set (the derivatives' program), s
TREE_COMPILE_LIMITS = {name: 60.0 for name in ("talos", "talos_floating")}


@dataclass
class Case:
    """One robot: what is generated, what Pinocchio (and MuJoCo) build, what is timed.

    A spatial chain from a URDF is another Case: ``generate`` renders its C, ``pinocchio``
    writes what pinocchio_bench reads (today the planar text format; a URDF path and a
    --urdf option in pinocchio_bench.cpp for a chain) and returns its arguments, ``mujoco``
    writes an MJCF or is None."""
    name: str                                   # C prefix of the generated code
    n: int                                      # degrees of freedom
    label: str                                  # row label
    generate: Callable[[str], object]           # forward-dynamics variant -> GeneratedFiles
    pinocchio: Callable[[Path], list[str]]      # model dir -> pinocchio_bench arguments
    mujoco: Callable[[Path], list[str]] | None = None
    functions: tuple[str, ...] = FUNCTIONS
    paper: bool = False                         # also the paper case (1000 RK4 steps)
    fd_variants: tuple[str, ...] = ()           # other forward-dynamics shapes to time
    floor: bool = False                         # time the mass matrix's floor estimate
    floor_angles: int = 0                       # its sin/cos pairs
    ops: dict = field(default_factory=dict)     # variant -> {function: {"ops", "trig"}}
    fd_shape: str = ""
    pin_args: list[str] = field(default_factory=list)   # pinocchio_bench's arguments (build.py writes them)
    mj_args: list[str] | None = None                    # mujoco_bench's, if it has a MuJoCo model
    planar: bool = True                         # a row of the planar tables (keyed by n)
    targets: dict = field(default_factory=dict)  # function -> largest generated / worse pin
    quats: str = ""                             # offsets of q's unit quaternions (--quats; "" none)
    generation: list[str] | None = None         # robot-codegen generate's model arguments, to time it
    model: object = None                        # a tree's ChainModel (its derivatives' rows use it too)

    @property
    def key(self):
        """What its results are filed under: n for the planar arms, the name for other robots."""
        return self.n if self.planar else self.name

    def state_args(self) -> list[str]:
        """The programs' option giving where q's unit quaternions are (none without them)."""
        return ["--quats", self.quats] if self.quats else []


def write_pin_model(robot, path: Path) -> None:
    lines = [f"{robot.n} " + " ".join(repr(float(g)) for g in robot.gravity)]
    lines += [f"{l.length!r} {l.mass!r} {l.com!r} {l.inertia!r}" for l in robot.links]
    path.write_text("\n".join(lines) + "\n")


def variant_generator(model, name: str):
    """variant -> the generated files of `model` with that forward-dynamics choice, each variant
    under its own prefix (`name` for auto, `name_<variant>` otherwise)."""
    def gen(variant):
        vname = name if variant == "auto" else f"{name}_{variant}"
        return generate(replace(model, name=vname), GenerationOptions(forward_dynamics=variant))
    return gen


def planar_case(n: int) -> Case:
    """The paper's uniform arm (1 m, 2 kg rods) with n links."""
    robot = uniform_model(n)
    name = f"planar{n}"

    gen = variant_generator(robot, name)

    def pin(model_dir):
        path = model_dir / f"{name}.txt"
        write_pin_model(robot, path)
        return [str(path)]

    def mj(model_dir):
        path = model_dir / f"{name}.xml"
        path.write_text(mjcf_chain(as_chain(robot), timestep=1e-3))
        return [str(path)]

    return Case(name, n, f"planar, n = {n}", gen, pin, mj, paper=n == PAPER_N,
                fd_variants=("ldlt", "aba"), floor=n <= 20)


def write_chain_model(chain, path: Path) -> None:
    """The tree format of bench/pinocchio_model.h (read_tree), for both Pinocchio programs: per
    joint Pinocchio's joint model (the reference engine's choice, joint_model: RX..PZ, unaligned,
    spherical, free flyer), the index of its parent joint (-1 the base, or the world), its
    placement, body, armature and friction (which the generated inverse and forward dynamics
    include, and the Pinocchio programs add around rnea and aba). A serial chain is the tree
    whose parents are i - 1."""
    lines = [f"{chain.n} " + " ".join(repr(float(g)) for g in chain.gravity), "tree"]
    for j, parent in zip(chain.joints, chain.parents):
        numbers = [*j.axis, *j.origin.rotation, *j.origin.translation, j.body.mass, *j.body.com,
                   *j.body.inertia, j.armature, j.viscous_friction, j.coulomb_friction, j.coulomb_smoothing]
        lines.append(f"{joint_model(j).shortname()} {parent} " + " ".join(repr(float(x)) for x in numbers))
    path.write_text("\n".join(lines) + "\n")


def quaternion_offsets(chain) -> str:
    """Where q's unit quaternions start, comma-separated: a joint with more entries of q than
    of v (Pinocchio's spherical joint and free flyer) ends its q in one."""
    return ",".join(str(at + joint_type(j).nq - 4) for j, at in zip(chain.joints, chain.idx_q)
                    if joint_type(j).nq > joint_type(j).nv)


# Spatial robots (issue 9): example-robot-data's URDFs, the paper's arm written as URDF; xArm7
# and SO-101 write their joints' angles to 4-6 digits (1.5708, 3.14159: snapped to k pi/2, and
# SO-101's wrist also turns by 0.0486795 rad, which stays), issue 19's third kind of arm.
SPATIAL = {"panda": ("panda_description/urdf/panda.urdf", "panda_hand"),
           "ur5": ("ur_description/urdf/ur5_robot.urdf", "tool0"),
           "xarm7": ("xarm_description/urdf/xarm7.urdf", None),
           "so101": ("so_arm_description/urdf/so101.urdf", None)}
# Trees (issue 20): (URDF, the loader's options, legged). The legged robots float with
# --floating-base and carry issue 20's targets (TREE_TARGETS); the Panda with its two fingers
# (9 DOF, the second finger read as a joint of its own) is an arm. TALOS reads its grippers'
# mimic joints as joints of their own too (44 joints; 50 DOF floating).
TREES = {"solo12": ("solo_description/robots/solo12.urdf", {}, True),
         "talos": ("talos_data/robots/talos_full_v2.urdf", {"mimic": "independent"}, True),
         "panda9": ("panda_description/urdf/panda.urdf", {"mimic": "independent"}, False)}


def chain_case(name: str, chain, label: str) -> Case:
    gen = variant_generator(chain, name)

    def pin(model_dir):
        path = model_dir / f"{name}.txt"
        write_chain_model(chain, path)
        return [str(path)]

    fd = () if name.startswith("planar_urdf") else ("ldlt", "aba")
    # what the registry offers this chain (bench/README.md: the timed functions)
    functions = tuple(f for f in FUNCTIONS if f not in STEPS and BY_NAME[f].available(chain, Build.BAKED))
    return Case(name, chain.n, label, gen, pin, None, functions=functions, fd_variants=fd, planar=False,
                targets=SPATIAL_TARGETS)


def tree_case(name: str, floating: bool) -> Case:
    """A tree of TREES, on a free-flyer root when `floating` (the name then ends in _floating)."""
    path, options, legged = TREES[name]
    if floating:
        name, options = f"{name}_floating", {**options, "floating_base": True}
    chain = load_any_model(erd_path(path), name=name, **options)

    def pin(model_dir):
        file = model_dir / f"{name}.txt"
        write_chain_model(chain, file)
        return [str(file)]

    functions = tuple(f for f in FUNCTIONS if f not in STEPS and BY_NAME[f].available(chain, Build.BAKED))
    functions += ("nonlinear_effects", "nonlinear_effects_one_call")
    cli = ["--model", f"erd:{path}", "--name", name]
    cli += [f"--{k.replace('_', '-')}" + ("" if v is True else f"={v}") for k, v in options.items()]
    # the trees with issue 20's targets also time both forward-dynamics shapes, which auto picks
    # between (the Panda's fingers are prismatic under revolute joints: no ABA, spatial/dynamics.py)
    fd = ("ldlt", "aba") if legged else ()
    return Case(name, chain.n, f"{name} (example-robot-data URDF, a tree{', floating base' if floating else ''})",
                variant_generator(chain, name), pin, None, functions=functions, fd_variants=fd, planar=False,
                targets=TREE_TARGETS if legged else {}, quats=quaternion_offsets(chain), generation=cli, model=chain)


def spatial_cases(names, floating_base: bool = False) -> list[Case]:
    """The --robots cases; with `floating_base` the legged trees also on a free-flyer root."""
    cases = []
    for name in names:
        if name in SPATIAL:
            path, tip = SPATIAL[name]
            cases.append(chain_case(name, load_any_model(erd_path(path), name=name, tip=tip),
                                    f"{name} (example-robot-data URDF)"))
        elif name in TREES:
            cases.append(tree_case(name, False))
            if floating_base and TREES[name][2]:
                cases.append(tree_case(name, True))
        elif name.startswith("planar_urdf"):
            n = int(name[len("planar_urdf"):])
            cases.append(chain_case(name, planar_chain(n, name), f"the planar arm as URDF, n = {n}"))
        else:
            raise SystemExit(f"bench: unknown robot {name!r}; known: {', '.join([*SPATIAL, *TREES])}, planar_urdf<N>")
    return cases


def planar_chain(n: int, name: str):
    """The paper's arm written as a URDF, parsed by the URDF loader."""
    links, joints = ['<link name="base"/>'], []
    for i in range(1, n + 1):
        links.append(f'<link name="l{i}"><inertial><origin xyz="0.5 0 0"/><mass value="2"/>'
                     f'<inertia ixx="{1 / 12!r}" ixy="0" ixz="0" iyy="{1 / 12!r}" iyz="0" izz="{1 / 6!r}"/>'
                     '</inertial></link>')
        joints.append(f'<joint name="j{i}" type="continuous"><parent link="{"base" if i == 1 else f"l{i - 1}"}"/>'
                      f'<child link="l{i}"/><origin xyz="{0.0 if i == 1 else 1.0} 0 0"/><axis xyz="0 0 1"/></joint>')
    text = f'<robot name="{name}">' + "".join(links + joints) + "</robot>"
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / f"{name}.urdf"
        path.write_text(text)
        return load_any_model(path, name=name, gravity=uniform_model(n).gravity)


def fd_shape(generated) -> str:
    fd = next(f for f in generated.functions if f.name == "forward_dynamics")
    return "ldlt" if "LDL" in fd.summary else "aba"


def operation_counts(generated) -> dict:
    """{function: {"ops", "trig"}} from the generator's own CFunction records."""
    return {f.name: {"ops": f.operations, "trig": f.trig_calls, "kinds": f.operation_kinds}
            for f in generated.functions}


