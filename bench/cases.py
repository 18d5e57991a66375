"""What `make bench` times: the robots as cases (bench/README.md, "Adding a robot").

A Case gives a model's generated C (built by generator.emission.render.generate), the Pinocchio model
the same robot is built as, optionally a MuJoCo model, and the functions to time. The planar
arms of --ns and the spatial robots of --robots are the cases today.
"""
from __future__ import annotations

import tempfile
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Callable

from generator.emission.api import BY_NAME, Build, has_tip
from generator.verification.engines.mujoco_engine import mjcf_chain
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

    @property
    def key(self):
        """What its results are filed under: n for the planar arms, the name for other robots."""
        return self.n if self.planar else self.name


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
    """The chain format of bench/pinocchio_model.h (read_chain), for both Pinocchio programs:
    serial (each joint on the previous one), so a branched tree is refused rather than timed as
    another robot."""
    if not has_tip(chain):
        raise SystemExit(f"bench: {chain.name} is a branched tree; bench/pinocchio_model.h reads serial "
                         "chains only (give the chain format a parent per joint first)")
    lines = [f"{chain.n} " + " ".join(repr(float(g)) for g in chain.gravity), "chain"]
    for j in chain.joints:
        numbers = [*j.axis, *j.origin.rotation, *j.origin.translation, j.body.mass, *j.body.com,
                   *j.body.inertia, j.armature]
        lines.append(("r " if j.type == "revolute" else "p ") + " ".join(repr(float(x)) for x in numbers))
    path.write_text("\n".join(lines) + "\n")


# Spatial robots (issue 9): example-robot-data's URDFs, the paper's arm written as URDF.
SPATIAL = {"panda": ("panda_description/urdf/panda.urdf", "panda_hand"),
           "ur5": ("ur_description/urdf/ur5_robot.urdf", "tool0")}


def chain_case(name: str, chain, label: str) -> Case:
    gen = variant_generator(chain, name)

    def pin(model_dir):
        path = model_dir / f"{name}.txt"
        write_chain_model(chain, path)
        return [str(path)]

    fd = () if name.startswith("planar_urdf") else ("ldlt", "aba")
    # what the registry offers this chain (bench/README.md: the timed functions)
    functions = tuple(f for f in FUNCTIONS if f not in STEPS and BY_NAME[f].available(chain, Build.BAKED))
    return Case(name, chain.n, label, gen, pin, None, functions=functions, fd_variants=fd, planar=False)


def spatial_cases(names) -> list[Case]:
    cases = []
    for name in names:
        if name in SPATIAL:
            path, tip = SPATIAL[name]
            cases.append(chain_case(name, load_any_model(erd_path(path), name=name, tip=tip),
                                    f"{name} (example-robot-data URDF)"))
        elif name.startswith("planar_urdf"):
            n = int(name[len("planar_urdf"):])
            cases.append(chain_case(name, planar_chain(n, name), f"the planar arm as URDF, n = {n}"))
        else:
            raise SystemExit(f"bench: unknown robot {name!r}; known: {', '.join(SPATIAL)}, planar_urdf<N>")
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


