#!/usr/bin/env python3
"""Benchmark driver: generated C vs Pinocchio (C++) vs MuJoCo (C), the floor, and generation cost.

Run with the project venv (``make bench`` does): ``.venv/bin/python bench/run_bench.py``.

What it does, in order:

1. Describes the robots as **cases** (``Case``): each gives a model, the generated C (built
   from it by ``generator.render.generate``), the Pinocchio model the same robot is built
   as, optionally a MuJoCo model, and the functions to time. The planar arms of ``--ns``
   are the cases today; another robot (a spatial chain from a URDF, with Pinocchio built
   from the same URDF) is one more ``Case`` with its own writers, not a new driver.
2. Builds the reference programs once per flag set (cached by a hash of sources and
   flags): ``pinocchio_bench`` twice (header-only with the same flags as the generated C,
   and linked to the wheel's precompiled ``libpinocchio_default.so``) and ``mujoco_bench``.
   The C++ builds take a minute or two and run in the background while the generated C of
   every case and flag set is written and compiled (a separate translation unit, no LTO).
3. Times everything in ``--rounds`` interleaved rounds: every round runs every flag set,
   every case and every engine once, pinned to one core, so a slow phase of the machine
   lands on all of them. Each program reports, per function, the median over ``--reps``
   repetitions of ~``--target-us`` of back-to-back calls; the tables give the median of
   those per-round medians and their spread (half the range over the rounds).
4. Times ``robot-codegen generate --links N`` as a subprocess for ``--gen-ns`` (wall time
   end to end, max RSS of that child from ``os.wait4``), takes op / trig counts from
   ``generate(...).functions`` (``CFunction.operations``, never from the header text), and
   times the paper's reference formulation (symbolic 7-link H_53 and n = 4, numeric n = 15).
5. Prints markdown tables and writes ``results.md`` and ``results.json`` under ``--out``; the
   JSON's ``report`` holds the same tables as data, which ``make bench-docs`` makes
   docs/benchmarks.json and renders into README.md and docs/benchmarks.md.

Nothing here asserts on timings: this is a measurement, not a test. The targets table says
which targets the run met, judged on the medians over the rounds against the faster of the
two Pinocchio builds (the worse ratio), at every flag set.
"""
from __future__ import annotations

import argparse
import hashlib
import importlib.util
import json
import os
import platform
import re
import shlex
import statistics
import subprocess
import sys
import sysconfig
import tempfile
import time
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Callable

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent
sys.path.insert(0, str(ROOT))

from generator.docs_tables import report_blocks  # noqa: E402
from generator.engines.mujoco_engine import mjcf_chain  # noqa: E402
from generator.model import uniform_model  # noqa: E402
from generator.options import GenerationOptions  # noqa: E402
from generator.paper_case import PAPER  # noqa: E402
from generator.planar_loader import as_chain  # noqa: E402
from generator.render import environment, generate  # noqa: E402

BENCH_NS = (2, 3, 5, 7, 10, 15, 20, 30)
GEN_NS = (7, 10, 20, 30, 50, 100)
FLAG_SETS = ("-O2", "-O3 -march=native")
PAPER_N = PAPER.n
# bench_common.h takes the paper's case from these (one definition: generator/paper_case.py)
PAPER_DEFINES = [f"-DPAPER_AMPLITUDE={PAPER.amplitude!r}", f"-DPAPER_FREQUENCY={PAPER.frequency!r}",
                 f"-DPAPER_STEP={PAPER.step!r}", f"-DPAPER_STEPS={PAPER.steps}"]
FUNCTIONS = ("mass_matrix", "coriolis", "gravity", "inverse_dynamics", "forward_dynamics", "rk4_step",
             "dynamics")
PIN_NAME = {
    "mass_matrix": "CRBA",
    "coriolis": "RNEA(q, qd, 0), g = 0",
    "gravity": "computeGeneralizedGravity",
    "inverse_dynamics": "RNEA",
    "forward_dynamics": "ABA",
    "rk4_step": "ABA x4 in the same RK4",
    "dynamics": "CRBA + RNEA(q, qd, 0) + gravity, three calls",
    "paper_case": "ABA + the same RK4, 1000 steps",
}
GEN_NAME = {
    "mass_matrix": "H(q)",
    "coriolis": "C(q,qd)·qd",
    "gravity": "G(q)",
    "inverse_dynamics": "inverse dynamics",
    "forward_dynamics": "forward dynamics",
    "rk4_step": "one RK4 step",
    "dynamics": "H, C·qd and G in one call",
    "paper_case": "paper case (1000 RK4 steps)",
}
# Pinocchio's wheel is built with these (from its CMake target): without them the Boost MPL /
# Fusion variants in its joint model do not compile.
PIN_DEFINES = ("-DBOOST_MPL_LIMIT_LIST_SIZE=30", "-DBOOST_MPL_LIMIT_VECTOR_SIZE=30",
               "-DBOOST_MPL_CFG_NO_PREPROCESSED_HEADERS", "-DBOOST_FUSION_INVOKE_MAX_ARITY=12")
# Agreement between engines on the common state (relative to max(1, |value|)).
AGREE_TOL = 1e-8
PIN_ENGINES = ("pinocchio", "pinocchio_so")


def log(msg: str) -> None:
    print(f"[bench] {msg}", file=sys.stderr, flush=True)


# -- cases -------------------------------------------------------------------------------------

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
    planar: bool = True                         # a row of the planar tables (keyed by n)

    @property
    def key(self):
        """What its results are filed under: n for the planar arms, the name for other robots."""
        return self.n if self.planar else self.name


def write_pin_model(robot, path: Path) -> None:
    lines = [f"{robot.n} " + " ".join(repr(float(g)) for g in robot.gravity)]
    lines += [f"{l.length!r} {l.mass!r} {l.com!r} {l.inertia!r}" for l in robot.links]
    path.write_text("\n".join(lines) + "\n")


def planar_case(n: int) -> Case:
    """The paper's uniform arm (1 m, 2 kg rods) with n links."""
    robot = uniform_model(n)
    name = f"planar{n}"

    def gen(variant):
        vname = name if variant == "auto" else f"{name}_{variant}"
        return generate(replace(robot, name=vname), GenerationOptions(forward_dynamics=variant))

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
    """The chain format of bench/pinocchio_model.h (read_chain), for both Pinocchio programs."""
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
    def gen(variant):
        vname = name if variant == "auto" else f"{name}_{variant}"
        return generate(replace(chain, name=vname), GenerationOptions(forward_dynamics=variant))

    def pin(model_dir):
        path = model_dir / f"{name}.txt"
        write_chain_model(chain, path)
        return [str(path)]

    fd = () if name.startswith("planar_urdf") else ("ldlt", "aba")
    return Case(name, chain.n, label, gen, pin, None,
                functions=tuple(f for f in FUNCTIONS if f != "rk4_step"), fd_variants=fd, planar=False)


def spatial_cases(names) -> list[Case]:
    from generator.loaders import load_any_model
    from generator.robots import erd_path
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
    import tempfile
    from generator.loaders import load_any_model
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


# -- toolchain and library discovery ----------------------------------------------------------

def cmeel_prefix() -> Path:
    prefix = Path(sysconfig.get_paths()["purelib"]) / "cmeel.prefix"
    if (prefix / "include" / "pinocchio").is_dir():
        return prefix
    import pinocchio  # noqa: F401  (the cmeel wheel puts it under <prefix>/lib/pythonX/site-packages)
    for parent in Path(pinocchio.__file__).resolve().parents:
        if parent.name == "cmeel.prefix":
            return parent
    raise SystemExit("bench: cannot find the pin wheel's cmeel.prefix (pip install pin)")


def eigen_include(prefix: Path) -> Path:
    for cand in (prefix / "include" / "eigen3", Path("/usr/include/eigen3")):
        if (cand / "Eigen" / "Core").is_file():
            return cand
    raise SystemExit("bench: Eigen headers not found: pip install 'cmeel-eigen>=3.4.1' into the venv "
                     "(the `bench` extra), or apt-get install libeigen3-dev")


def mujoco_paths() -> tuple[Path, Path]:
    import mujoco
    root = Path(mujoco.__file__).resolve().parent
    libs = sorted(root.glob("libmujoco.so*"))
    if not libs or not (root / "include" / "mujoco" / "mujoco.h").is_file():
        raise SystemExit(f"bench: libmujoco or its headers are missing from {root}")
    return root / "include", libs[-1]


def tool_version(cmd: list[str]) -> str:
    try:
        return subprocess.run(cmd + ["--version"], capture_output=True, text=True).stdout.splitlines()[0]
    except (OSError, IndexError):
        return "?"


def cpu_model() -> str:
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or "?"


# -- building ----------------------------------------------------------------------------------

def file_digest(paths, extra: str) -> str:
    h = hashlib.sha256(extra.encode())
    for p in paths:
        h.update(Path(p).read_bytes())
    return h.hexdigest()


def run_checked(cmd: list[str], what: str) -> None:
    res = subprocess.run(cmd, capture_output=True, text=True)
    if res.returncode != 0:
        raise SystemExit(f"bench: {what} failed:\n{shlex.join(cmd)}\n{res.stderr[-4000:]}")


class CachedBuild:
    """An executable rebuilt only when its sources or command change (stamp beside it)."""

    def __init__(self, output: Path, cmd: list[str], inputs: list[Path]):
        self.output, self.cmd = output, cmd
        self.stamp = output.with_suffix(".stamp")
        self.key = file_digest(inputs, shlex.join(cmd))
        self.proc = None

    def fresh(self) -> bool:
        return self.output.is_file() and self.stamp.is_file() and self.stamp.read_text() == self.key

    def start(self) -> None:
        if not self.fresh():
            self.output.parent.mkdir(parents=True, exist_ok=True)
            self.stamp.unlink(missing_ok=True)
            self.proc = subprocess.Popen(self.cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)

    def wait(self) -> Path:
        if self.proc is not None:
            _, err = self.proc.communicate()
            if self.proc.returncode != 0:
                raise SystemExit(f"bench: build failed:\n{shlex.join(self.cmd)}\n{err[-4000:]}")
            self.stamp.write_text(self.key)
            self.proc = None
        return self.output


def fd_shape(generated) -> str:
    fd = next(f for f in generated.functions if f.name == "forward_dynamics")
    return "ldlt" if "LDL" in fd.summary else "aba"


def flag_slug(opt: list[str]) -> str:
    return re.sub(r"[^A-Za-z0-9]+", "_", " ".join(opt)).strip("_")


def render_floor(generated, case: Case, path: Path) -> int:
    """bench/floor.c.j2 for the case's mass matrix; returns its number of sin/cos pairs."""
    import jinja2
    f = next(f for f in generated.functions if f.name == "mass_matrix")
    env = environment(GenerationOptions())
    env.loader = jinja2.ChoiceLoader([jinja2.FileSystemLoader(HERE), env.loader])
    prefix = f"floor{case.n}"
    text = env.get_template("floor.c.j2").render(
        f=f, n=case.n, prefix=prefix, PREFIX=prefix.upper(), precision="double", trig="inline",
        source=f"{case.name}.c")
    path.write_text(text)
    return sum(1 for s in f.statements if s.kind == "sincos")


# -- running -----------------------------------------------------------------------------------

def pin_to_cpu(cpu):
    if cpu is None:
        return None
    return lambda: os.sched_setaffinity(0, {cpu})


def run_json(cmd: list[str], cpu) -> list[dict]:
    res = subprocess.run(cmd, capture_output=True, text=True, preexec_fn=pin_to_cpu(cpu))
    if res.returncode != 0:
        raise SystemExit(f"bench: {shlex.join(cmd)} failed ({res.returncode}):\n{res.stderr[-4000:]}")
    if res.stderr.strip():
        log(res.stderr.strip())
    return [json.loads(line) for line in res.stdout.splitlines() if line.startswith("{")]


# Runs CMD as a child of this small helper and reports the child's wall time and peak RSS.
# The helper matters: a child forked straight from the driver (vfork + exec) inherits the
# driver's RSS high-water mark into its ru_maxrss; one forked from a ~10 MiB helper does not
# (the helper's own size is the floor of what can be measured).
_TIMER = """
import json, os, sys, time
t0 = time.perf_counter()
pid = os.fork()
if pid == 0:
    os.execv(sys.argv[2], sys.argv[2:])
_, status, usage = os.wait4(pid, 0)
wall = time.perf_counter() - t0
with open(sys.argv[1], "w") as f:
    json.dump({"wall_s": wall, "maxrss_kib": usage.ru_maxrss,
               "exit": os.waitstatus_to_exitcode(status)}, f)
"""


def time_generation(n, out_dir: Path, repeats: int, model_args=None, name=None) -> dict:
    """`robot-codegen generate --links n` (or with `model_args`, e.g. a URDF and its tip) as a
    child process: wall time and its max RSS."""
    exe = Path(sys.executable).with_name("robot-codegen")
    cmd = [str(exe), "generate", *(model_args or ["--links", str(n)]), "--out", str(out_dir)]
    walls, rss, reported = [], [], []
    for _ in range(repeats):
        with tempfile.NamedTemporaryFile("r", suffix=".json") as res:
            proc = subprocess.run([sys.executable, "-I", "-S", "-c", _TIMER, res.name, *cmd],
                                  stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
            info = json.loads(Path(res.name).read_text() or "{}")
        if proc.returncode != 0 or info.get("exit") != 0:
            raise SystemExit(f"bench: {shlex.join(cmd)} failed:\n{proc.stderr}")
        walls.append(info["wall_s"])
        rss.append(info["maxrss_kib"] / 1024.0)          # KiB -> MiB on Linux
        m = re.search(r"([\d.]+) s\)\s*$", proc.stderr.strip())
        reported.append(float(m.group(1)) if m else float("nan"))
    source = out_dir / f"{name or f'planar{n}'}.c"
    return {"n": n, "wall_s": statistics.median(walls), "wall_min_s": min(walls), "wall_all_s": walls,
            "max_rss_mib": max(rss), "cli_reported_s": statistics.median(reported),
            "c_bytes": source.stat().st_size, "repeats": repeats}


def operation_counts(generated) -> dict:
    """{function: {"ops", "trig"}} from the generator's own CFunction records."""
    return {f.name: {"ops": f.operations, "trig": f.trig_calls, "kinds": f.operation_kinds}
            for f in generated.functions}


def time_reference_formulation() -> list[dict]:
    """The paper's trace formulation (the reference path the tests check against): the
    7-link H_53 and the n = 4 terms symbolically, n = 15 numerically (numpy), wall time in
    this process. These were timing assertions in tests/test_paper_formulation.py; the
    benchmark reports them instead."""
    import numpy as np
    import sympy as sp
    from generator.derivation.paper_formulation import (
        joint_symbols, paper_mass_matrix, paper_terms, paper_terms_for_model, symbolic_link_parameters)
    out = []
    a, m = sp.symbols("a1:8", positive=True), sp.symbols("m1:8", positive=True)
    t0 = time.perf_counter()
    paper_mass_matrix(7, a, m, [x / 2 for x in a], [mi * x**2 / 12 for mi, x in zip(m, a)],
                      joint_symbols(7), "sympy", entries=[(4, 2), (2, 4)])
    out.append({"what": "symbolic H_53 and H_35 of the paper's 7-link arm (sympy)",
                "s": time.perf_counter() - t0, "was_asserted_below_s": 30.0})
    t0 = time.perf_counter()
    L, M, C, I, g = symbolic_link_parameters(4)
    paper_terms(4, L, M, C, I, g, joint_symbols(4), "sympy")
    out.append({"what": "symbolic H, D3, G, n = 4 (sympy)", "s": time.perf_counter() - t0,
                "was_asserted_below_s": 10.0})
    model = uniform_model(15)
    q = np.random.default_rng(15).uniform(-np.pi, np.pi, 15)
    runs = []
    for _ in range(3):
        t0 = time.perf_counter()
        paper_terms_for_model(model, q, "numpy")
        runs.append(time.perf_counter() - t0)
    out.append({"what": "numeric H, D3, G, n = 15 (numpy, median of 3)", "s": statistics.median(runs),
                "was_asserted_below_s": 2.0})
    return out


# -- statistics and report -----------------------------------------------------------------

def fmt_ns(x) -> str:
    if x is None:
        return "–"
    return f"{x:,.0f}" if x >= 100 else f"{x:.1f}"


def fmt_spread(s) -> str:
    """median ± half the range over the rounds"""
    if s is None:
        return "–"
    half = (s["max"] - s["min"]) / 2
    return f"{fmt_ns(s['median'])} ±{fmt_ns(half)}"


def fmt_ratio(x) -> str:
    return "–" if x is None else f"{x:.3f}"


def table(headers, rows) -> str:
    out = ["| " + " | ".join(headers) + " |", "|" + "|".join("---:" for _ in headers) + "|"]
    out += ["| " + " | ".join(str(c) for c in row) + " |" for row in rows]
    return "\n".join(out)


def rel_diff(a, b) -> float:
    return max(abs(x - y) / max(1.0, abs(x), abs(y)) for x, y in zip(a, b))


def summary(values):
    if not values:
        return None
    return {"median": statistics.median(values), "min": min(values), "max": max(values),
            "rounds": len(values)}


class Results:
    """Per-round medians: times[(flags, engine, n, fn)] = [ns per call, one a round]."""

    def __init__(self, records):
        self.times: dict = {}
        self.values: dict = {}
        for r in records:
            key = (r["flags"], r["engine"], r["n"])
            if r["type"] == "time":
                self.times.setdefault(key + (r["fn"],), {})[r["round"]] = r["median_ns"]
            elif r["type"] == "value":
                self.values.setdefault(key + (r["what"],), r["v"])

    def stat(self, flags, engine, n, fn):
        rounds = self.times.get((flags, engine, n, fn))
        return summary(list(rounds.values())) if rounds else None

    def med(self, flags, engine, n, fn):
        s = self.stat(flags, engine, n, fn)
        return None if s is None else s["median"]

    def ratio(self, flags, n, fn, against, engine="generated"):
        """generated / `against` per round (same round, so the same phase of the machine);
        `against` may be a tuple of engines: the faster of them in each round (the worse ratio)."""
        gen = self.times.get((flags, engine, n, fn))
        if not gen:
            return None
        others = [self.times.get((flags, e, n, fn)) for e in (against if isinstance(against, tuple)
                                                               else (against,))]
        if not all(others):
            return None
        per_round = [gen[r] / min(o[r] for o in others) for r in gen if all(r in o for o in others)]
        return summary(per_round)


def fmt_ratio_stat(s) -> str:
    """median ratio over the rounds, and its worst round"""
    if s is None:
        return "–"
    return f"{s['median']:.3f} (≤ {s['max']:.3f})"


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", default=str(ROOT / "build" / "bench"), help="output directory")
    ap.add_argument("--ns", default=",".join(map(str, BENCH_NS)), help="link counts to time")
    ap.add_argument("--robots", default="panda,ur5,planar_urdf7",
                    help="spatial robots to time: panda, ur5 (example-robot-data URDFs), planar_urdf<N> "
                         "(the planar arm written as URDF); '' for none")
    ap.add_argument("--gen-ns", default=",".join(map(str, GEN_NS)),
                    help="link counts for generation time/memory ('' to skip)")
    ap.add_argument("--rounds", type=int, default=11,
                    help="interleaved rounds (every flag set, case and engine once a round)")
    ap.add_argument("--reps", type=int, default=31, help="timed repetitions per function and round")
    ap.add_argument("--target-us", type=float, default=300.0, help="length of one repetition, µs")
    ap.add_argument("--cflags", action="append", default=None,
                    help="optimisation flags for BOTH the generated C and Pinocchio; repeat the "
                         f"option for several flag sets (default: {' and '.join(map(repr, FLAG_SETS))})")
    ap.add_argument("--cpu", default="auto", help="core to pin timing runs to ('auto', a number, or 'none')")
    ap.add_argument("--clock", choices=("cpu", "wall"), default="cpu",
                    help="time by the timing thread's CPU time (default: what the scheduler gives other "
                         "processes on a shared machine is not counted) or by the wall clock")
    ap.add_argument("--no-formulation", action="store_true",
                    help="skip timing the paper's reference formulation (symbolic H_53 and n = 4, numeric n = 15)")
    ap.add_argument("--no-derivatives", action="store_true",
                    help="skip the derivatives' rows (bench/derivatives.py)")
    args = ap.parse_args(argv)

    out = Path(args.out).resolve()
    ns = sorted({int(x) for x in args.ns.split(",") if x.strip()} | {PAPER_N})
    gen_ns = [int(x) for x in args.gen_ns.split(",") if x.strip()]
    flag_sets = [f.strip() for f in (args.cflags or FLAG_SETS) if f.strip()] or ["-O2"]
    cases = [planar_case(n) for n in ns] + spatial_cases([r.strip() for r in args.robots.split(",") if r.strip()])
    gen_dir, model_dir = out / "gen", out / "models"
    for d in (gen_dir, model_dir):
        d.mkdir(parents=True, exist_ok=True)
    cc = shlex.split(os.environ.get("CC", "gcc"))
    cxx = shlex.split(os.environ.get("CXX", "g++"))
    if args.cpu == "none":
        cpu = None
    elif args.cpu == "auto":
        cpu = max(os.sched_getaffinity(0))
    else:
        cpu = int(args.cpu)
    started = time.perf_counter()
    load_start = os.getloadavg()

    # 1. reference programs, per flag set (background)
    prefix = cmeel_prefix()
    eigen = eigen_include(prefix)
    mj_inc, mj_lib = mujoco_paths()
    common = [HERE / "bench_common.h"]
    pin_src, mj_src = HERE / "pinocchio_bench.cpp", HERE / "mujoco_bench.c"
    refs = {}
    for flags in flag_sets:
        opt = shlex.split(flags) + ["-DNDEBUG"]
        bin_dir = out / "bin" / flag_slug(opt)
        opt += PAPER_DEFINES
        pin_base = [*cxx, "-std=c++17", f"-I{HERE}", f"-I{prefix / 'include'}", f"-I{eigen}",
                    *PIN_DEFINES, str(pin_src)]
        # The .so variant runs the wheel's compiled code; its own translation unit must keep the
        # wheel's ABI, so no -m flags (-march=native changes Eigen's alignment: a crash).
        so_opt = [f for f in opt if not f.startswith("-m")]
        refs[flags] = {
            "pinocchio": CachedBuild(bin_dir / "pinocchio_bench",
                                     pin_base + opt + ["-o", str(bin_dir / "pinocchio_bench")],
                                     [pin_src, HERE / "pinocchio_model.h", *common]),
            "pinocchio_so": CachedBuild(
                bin_dir / "pinocchio_bench_so",
                pin_base + so_opt + ["-DBENCH_PIN_SO", "-DPINOCCHIO_ENABLE_TEMPLATE_INSTANTIATION",
                                     "-o", str(bin_dir / "pinocchio_bench_so"), f"-L{prefix / 'lib'}",
                                     "-lpinocchio_default", f"-Wl,-rpath,{prefix / 'lib'}"],
                [pin_src, HERE / "pinocchio_model.h", *common]),
            "mujoco": CachedBuild(bin_dir / "mujoco_bench",
                                  [*cc, "-std=c99", *opt, "-Wall", "-Wextra", f"-I{HERE}", f"-I{mj_inc}",
                                   str(mj_src), "-o", str(bin_dir / "mujoco_bench"), str(mj_lib),
                                   f"-Wl,-rpath,{mj_lib.parent}", "-lm"],
                                  [mj_src, *common]),
        }
    for flags, builds in refs.items():
        for b in builds.values():
            if not b.fresh():
                log(f"building {b.output.name} for {flags} (Pinocchio header-only takes a minute or two)")
            b.start()

    # 2. generated C for every case (and its forward-dynamics variants), compiled per flag set
    builds = []            # (flags, case, engine, exe, cmd)
    gen_src, floor_src = HERE / "generated_bench.c", HERE / "floor_bench.c"
    pin_args, mj_args = {}, {}
    for case in cases:
        pin_args[case.name] = case.pinocchio(model_dir)
        mj_args[case.name] = case.mujoco(model_dir) if case.mujoco else None
        for variant in ("auto", *case.fd_variants):
            t0 = time.perf_counter()
            g = case.generate(variant)
            name = g.model.name
            vdir = gen_dir / name
            g.write(vdir)
            case.ops[variant] = operation_counts(g)
            if variant == "auto":
                case.fd_shape = fd_shape(g)
                if case.floor:
                    case.floor_angles = render_floor(g, case, vdir / f"floor{case.n}.c")
            log(f"generated {name} ({time.perf_counter() - t0:.2f} s)")
            engine = "generated" if variant == "auto" else f"generated_{variant}"
            for flags in flag_sets:
                opt = shlex.split(flags) + ["-DNDEBUG"]
                bin_dir = out / "bin" / flag_slug(opt)
                exe = bin_dir / f"gen_{name}"
                opt += PAPER_DEFINES
                cmd = [*cc, "-std=c99", *opt, "-Wall", "-Wextra", f"-I{HERE}", f"-I{vdir}",
                       f"-DBENCH_PREFIX={name}", f'-DBENCH_HEADER="{name}.h"',
                       f"-DBENCH_NDOF={name.upper()}_NDOF", str(gen_src), str(vdir / f"{name}.c"),
                       "-o", str(exe), "-lm"]
                builds.append((flags, case, engine, exe, cmd))
                if variant == "auto" and case.floor:
                    fexe = bin_dir / f"floor_{name}"
                    fcmd = [*cc, "-std=c99", *opt, "-Wall", "-Wextra", f"-I{HERE}",
                            f"-DFLOOR_PREFIX=floor{case.n}", f"-DFLOOR_NDOF={case.n}",
                            f"-DFLOOR_ANGLES={case.floor_angles}", str(floor_src), str(vdir / f"floor{case.n}.c"),
                            "-o", str(fexe), "-lm"]
                    builds.append((flags, case, "floor", fexe, fcmd))
    log(f"compiling the generated-C benchmarks ({len(builds)} programs)")
    for flags in flag_sets:
        (out / "bin" / flag_slug(shlex.split(flags) + ["-DNDEBUG"])).mkdir(parents=True, exist_ok=True)
    with ThreadPoolExecutor(max_workers=2) as pool:
        list(pool.map(lambda b: run_checked(b[4], f"compiling {b[3].name}"), builds))
    ref_exes = {flags: {e: b.wait() for e, b in bs.items()} for flags, bs in refs.items()}

    # 3. timings: interleaved rounds, pinned
    timing = ["--reps", str(args.reps), "--target-us", str(args.target_us), "--clock", args.clock]
    records = []
    t_timing = time.perf_counter()
    for rnd in range(args.rounds):
        log(f"round {rnd + 1}/{args.rounds}" + (f" on cpu {cpu}" if cpu is not None else ""))
        for flags in flag_sets:
            for case in cases:
                values = [] if rnd == 0 else ["--no-values"]
                paper = ["--paper"] if case.paper else []
                fns = ["--fns", ",".join(case.functions)]
                runs = []
                for f, c, engine, exe, _ in builds:
                    if f != flags or c is not case:
                        continue
                    if engine == "generated":
                        runs.append((engine, [str(exe), *timing, *fns, *paper, *values]))
                    elif engine == "floor":
                        runs.append((engine, [str(exe), *timing, "--no-values"]))
                    else:
                        runs.append((engine, [str(exe), *timing, "--fns", "forward_dynamics", "--no-values"]))
                for engine in PIN_ENGINES:
                    runs.append((engine, [str(ref_exes[flags][engine]), *pin_args[case.name], *timing, *fns,
                                          *paper, *values]))
                if mj_args[case.name] and "rk4_step" in case.functions:
                    runs.append(("mujoco", [str(ref_exes[flags]["mujoco"]), *mj_args[case.name], *timing,
                                            "--fns", "rk4_step", *paper, *values]))
                for engine, cmd in runs:
                    for r in run_json(cmd, cpu):
                        r.update(engine=engine if engine.startswith(("generated_", "floor")) else r["engine"],
                                 flags=flags, round=rnd, case=case.name, n=case.key)
                        records.append(r)
    # 3b. the derivatives (bench/derivatives.py: its own two programs), per flag set
    derivative_md, derivative_data = [], {}
    if not args.no_derivatives:
        # a sibling script, not a package: robot-codegen bench runs this file by path
        spec = importlib.util.spec_from_file_location("derivatives", HERE / "derivatives.py")
        derivatives = importlib.util.module_from_spec(spec)
        spec.loader.exec_module(derivatives)
        for flags in flag_sets:
            opt = shlex.split(flags) + ["-DNDEBUG"]
            bin_dir = out / "bin" / flag_slug(opt)
            text, derivative_data[flags] = derivatives.run(
                ns, SPATIAL, out, opt + PAPER_DEFINES, cc, cxx,
                [f"-I{HERE}", f"-I{prefix / 'include'}", f"-I{eigen}", *PIN_DEFINES], bin_dir, cpu, timing,
                CachedBuild=CachedBuild, run_checked=run_checked, run_json=run_json, log=log,
                write_chain_model=write_chain_model)
            derivative_md.append(text.replace("ns/call\n", f"ns/call, `{flags}`\n", 1))
    bench_s = time.perf_counter() - t_timing

    # 4. generation time / memory (nothing else running now), op counts, reference formulation
    generation = []
    with tempfile.TemporaryDirectory(prefix="gen-timing-", dir=out) as tmp:
        for n in gen_ns:
            log(f"timing robot-codegen generate --links {n}")
            generation.append(time_generation(n, Path(tmp) / f"n{n}", repeats=5 if n <= 30 else 1))
        spatial_generation = []
        if any(not c.planar for c in cases):
            from generator.random_chain import random_chain
            from generator.robots import erd_path
            for name, (path, tip) in SPATIAL.items():
                log(f"timing robot-codegen generate --model {name}'s URDF --tip {tip}")
                spatial_generation.append(dict(time_generation(
                    7, Path(tmp) / name, 5, ["--model", str(erd_path(path)), "--name", name, "--tip", tip],
                    name), robot=f"{name} (URDF)"))
            chain = random_chain(30, 5)
            (Path(tmp) / "chain30.urdf").write_text(chain.urdf)
            (Path(tmp) / "chain30.toml").write_text(chain.overlay_toml("chain30.urdf", name="chain30"))
            log("timing robot-codegen generate --model a random 30-joint chain")
            spatial_generation.append(dict(time_generation(
                30, Path(tmp) / "chain30", 1, ["--model", str(Path(tmp) / "chain30.toml")], "chain30"),
                robot="random 30-joint chain (URDF + overlay)"))
    extra_ops = {}
    for n in sorted(set(gen_ns) - set(ns)):
        log(f"operation counts for n = {n} (generate in process)")
        extra_ops[n] = operation_counts(generate(uniform_model(n)))
    formulation = [] if args.no_formulation else time_reference_formulation()

    # 5. report
    planar_cases = [c for c in cases if c.planar]
    R = Results(records)
    md = []
    env = {
        "cpu": cpu_model(), "pinned_cpu": cpu, "cc": tool_version(cc[:1]), "cxx": tool_version(cxx[:1]),
        "flag_sets": flag_sets, "python": platform.python_version(),
        "pinocchio": _version("pin"), "mujoco": _version("mujoco"), "eigen": str(eigen),
        "rounds": args.rounds, "reps": args.reps, "target_us": args.target_us, "clock": args.clock,
        "loadavg_start": load_start, "loadavg_end": os.getloadavg(), "cores": os.cpu_count(),
        "date": time.strftime("%Y-%m-%d", time.gmtime()),
    }
    md.append("# Benchmark: generated C vs Pinocchio vs MuJoCo\n")
    md.append(
        f"CPU: {env['cpu']}; timing runs pinned to cpu {cpu}. Compilers: {env['cc']} / {env['cxx']}. "
        f"Flag sets, each for the generated C **and** Pinocchio's header-only build (plus -DNDEBUG): "
        f"{', '.join(f'`{f}`' for f in flag_sets)}. Pinocchio {env['pinocchio']}, MuJoCo {env['mujoco']}. "
        f"Load average (1 min) at start / end: {load_start[0]:.2f} / {env['loadavg_end'][0]:.2f} on "
        f"{os.cpu_count()} cores. {args.rounds} interleaved rounds (every flag set, robot and engine once "
        f"a round); in each, a function's time is the median over {args.reps} repetitions of "
        f"~{args.target_us:.0f} µs of back-to-back calls on 256 pre-generated random states (q in "
        "[-π, π]), ns per call, "
        + ("by the timing thread's CPU time (time the scheduler gives to other processes is not "
           "counted)" if args.clock == "cpu" else "by the wall clock")
        + ". Tables give the **median over the rounds ± half their range**. "
        "`pin` = Pinocchio compiled header-only in the benchmark with the same flags; `pin.so` = "
        "Pinocchio's precompiled instantiations in the wheel's libpinocchio_default.so (its own "
        "compile flags; no -m flags in its harness, to keep the wheel's Eigen ABI). **gen / worse** "
        "is generated ÷ the faster of pin and pin.so, taken round by round: the median over the "
        "rounds and, after ≤, the worst round.\n")

    # headline: n = 7, every function and the paper case, every flag set
    def scaled(s, k):
        return None if s is None else {key: (v / k if key != "rounds" else v) for key, v in s.items()}

    rows = []
    for fn in (*FUNCTIONS, "paper_case"):
        k = 1e3 if fn == "paper_case" else 1.0          # the paper case in µs per run
        for flags in flag_sets:
            st = lambda engine: fmt_spread(scaled(R.stat(flags, engine, PAPER_N, fn), k))
            mj = fn in ("rk4_step", "paper_case")
            rows.append([GEN_NAME[fn], f"`{flags}`", st("generated"), st("pinocchio"), st("pinocchio_so"),
                         fmt_ratio_stat(R.ratio(flags, PAPER_N, fn, PIN_ENGINES)),
                         st("mujoco") if mj else "",
                         fmt_ratio_stat(R.ratio(flags, PAPER_N, fn, "mujoco")) if mj else ""])
    md.append(f"## n = {PAPER_N}, ns per call (paper case: µs per 1000-step run)\n")
    md.append(table(["function", "flags", "generated", "pin", "pin.so", "gen / worse pin", "MuJoCo",
                     "gen / MuJoCo"], rows) + "\n")

    for fn in FUNCTIONS:
        rows = []
        for case in planar_cases:
            if fn not in case.functions:
                continue
            for flags in flag_sets:
                row = [case.n, f"`{flags}`", fmt_spread(R.stat(flags, "generated", case.n, fn)),
                       fmt_spread(R.stat(flags, "pinocchio", case.n, fn)),
                       fmt_spread(R.stat(flags, "pinocchio_so", case.n, fn)),
                       fmt_ratio_stat(R.ratio(flags, case.n, fn, PIN_ENGINES))]
                if fn == "rk4_step":
                    row += [fmt_spread(R.stat(flags, "mujoco", case.n, fn)),
                            fmt_ratio_stat(R.ratio(flags, case.n, fn, "mujoco"))]
                rows.append(row)
        headers = ["n", "flags", f"generated {GEN_NAME[fn]}", f"pin {PIN_NAME[fn]}", "pin.so", "gen / worse pin"]
        if fn == "rk4_step":
            headers += ["MuJoCo mj_step (RK4)", "gen / MuJoCo"]
        md.append(f"## {GEN_NAME[fn]} (`{fn}`) vs Pinocchio {PIN_NAME[fn]}, ns/call\n")
        md.append(table(headers, rows) + "\n")

    # forward-dynamics shapes
    rows = []
    for case in planar_cases:
        if not case.fd_variants:
            continue
        for flags in flag_sets:
            l = R.med(flags, "generated_ldlt", case.n, "forward_dynamics")
            a = R.med(flags, "generated_aba", case.n, "forward_dynamics")
            faster = "–" if l is None or a is None else ("ldlt" if l < a else "aba")
            rows.append([case.n, f"`{flags}`", fmt_spread(R.stat(flags, "generated_ldlt", case.n, "forward_dynamics")),
                         fmt_spread(R.stat(flags, "generated_aba", case.n, "forward_dynamics")),
                         fmt_ratio(None if l is None or a is None else l / a),
                         case.ops["ldlt"]["forward_dynamics"]["ops"], case.ops["aba"]["forward_dynamics"]["ops"],
                         case.fd_shape, faster])
    md.append("## Forward dynamics: both generated shapes, ns/call\n")
    md.append(table(["n", "flags", "ldlt", "aba", "ldlt/aba", "ldlt ops", "aba ops", "auto picks",
                     "faster (measured)"], rows) + "\n")

    # the shared entry point against the three calls it replaces
    rows = []
    for case in planar_cases:
        if "dynamics" not in case.functions:
            continue
        for flags in flag_sets:
            parts = [R.med(flags, "generated", case.n, fn) for fn in ("mass_matrix", "coriolis", "gravity")]
            one = R.med(flags, "generated", case.n, "dynamics")
            if one is None or None in parts:
                continue
            rows.append([case.n, f"`{flags}`", fmt_ns(sum(parts)),
                         fmt_spread(R.stat(flags, "generated", case.n, "dynamics")), fmt_ratio(one / sum(parts)),
                         fmt_ratio_stat(R.ratio(flags, case.n, "dynamics", PIN_ENGINES))])
    md.append("## One call for H, C·qd and G (`dynamics`) against the three separate calls, ns\n")
    md.append(table(["n", "flags", "mass_matrix + coriolis + gravity (sum of medians)", "dynamics",
                     "dynamics / sum", "dynamics / worse pin (three calls)"], rows) + "\n")

    # paper case
    rows = []
    for flags in flag_sets:
        ref = R.values.get((flag_sets[0], "generated", PAPER_N, "paper_final"))
        for engine, label in (("generated", "generated C, planar7_rk4_step"),
                              ("pinocchio", "Pinocchio ABA + same RK4 (C++, header-only, same flags)"),
                              ("pinocchio_so", "Pinocchio ABA + same RK4 (C++, wheel .so)"),
                              ("mujoco", "MuJoCo mj_step, RK4, mjcb_control (C)")):
            s = R.stat(flags, engine, PAPER_N, "paper_case")
            fin = R.values.get((flags, engine, PAPER_N, "paper_final"))
            diff = rel_diff(ref, fin) if ref and fin else None
            ratio = None if engine == "generated" else R.ratio(flags, PAPER_N, "paper_case", engine)
            rows.append([f"`{flags}`", label,
                         "–" if s is None else f"{s['median'] / 1e3:,.1f} ±{(s['max'] - s['min']) / 2e3:,.1f}",
                         "1.000" if engine == "generated" else fmt_ratio_stat(ratio),
                         "–" if diff is None else f"{diff:.1e}"])
    md.append(f"## Paper case: n = {PAPER_N}, 1000 RK4 steps, h = 1 ms, tau_i = 20 sin(2 pi t), from rest\n")
    md.append(table(["flags", "engine", "µs per 1000-step run", "generated / this",
                     "final state vs generated (max rel diff)"], rows) + "\n")

    # floor of the mass matrix
    rows = []
    floors = {}
    for case in planar_cases:
        if not case.floor:
            continue
        for flags in flag_sets:
            trig = R.med(flags, "floor", case.n, "mass_matrix_trig")
            arith = R.med(flags, "floor", case.n, "mass_matrix_arith")
            h = R.med(flags, "generated", case.n, "mass_matrix")
            if None in (trig, arith, h):
                continue
            floors[(flags, case.n)] = (trig + arith, h / (trig + arith))
            ops = case.ops["auto"]["mass_matrix"]["ops"]
            rows.append([case.n, f"`{flags}`", ops, fmt_spread(R.stat(flags, "floor", case.n, "mass_matrix_arith")),
                         f"{ops / arith:.1f}", case.floor_angles,
                         fmt_spread(R.stat(flags, "floor", case.n, "mass_matrix_trig")),
                         fmt_ns(trig + arith), fmt_spread(R.stat(flags, "generated", case.n, "mass_matrix")),
                         fmt_ratio(h / (trig + arith))])
    md.append("## Mass matrix against its floor estimate, ns/call\n")
    md.append("The floor is what the mass matrix's two halves cost when each is timed alone, in the "
              "same back-to-back loop: its arithmetic (the same generated statements, with the "
              "sin/cos read from a pool in memory: the sustained rate of this straight-line kernel, "
              "ops / ns beside it) plus its sin/cos pairs (the same inline kernel and prologue on "
              "the same angles). Their sum ignores that the arithmetic waits for the trig, so it is "
              "a floor for this code; H / floor says how close the whole function comes to it.\n")
    md.append(table(["n", "flags", "H ops", "arithmetic alone", "ops/ns", "sin/cos pairs", "their trig alone",
                     "floor (sum)", "H(q)", "H / floor"], rows) + "\n")

    # op counts
    cost_rows = []
    names = ("mass_matrix", "coriolis_matrix", "coriolis", "gravity", "inverse_dynamics", "forward_dynamics")
    by_n = {case.n: case for case in planar_cases}
    for n in sorted(set(by_n) | set(extra_ops)):
        c = by_n[n].ops["auto"] if n in by_n else extra_ops[n]
        row = [n] + [f"{c[k]['ops']} / {c[k]['trig']}" if k in c else "–" for k in names]
        if n in by_n and by_n[n].fd_variants:
            row += [by_n[n].ops["ldlt"]["forward_dynamics"]["ops"], by_n[n].ops["aba"]["forward_dynamics"]["ops"]]
        else:
            row += ["–", "–"]
        cost_rows.append(row)
    md.append("## Operation counts (ops / sin+cos values) per generated function, from generate(...).functions\n")
    md.append(table(["n", *names[:-1], "forward_dynamics (auto)", "fd ldlt ops", "fd aba ops"], cost_rows) + "\n")

    # generation
    rows = []
    for rec in generation:
        rows.append([rec["n"], f"{rec['wall_s']:.2f}", f"{rec['wall_min_s']:.2f}", f"{rec['cli_reported_s']:.2f}",
                     f"{rec['max_rss_mib']:.0f}", f"{rec['c_bytes'] / 1024:.0f}", rec["repeats"]])
    if rows:
        md.append("## Generation: `robot-codegen generate --links N` as a subprocess\n")
        md.append(table(["n", "wall s (end to end, median)", "min", "CLI's own report s", "max RSS MiB",
                         "N.c KiB", "runs"], rows) + "\n")
    if formulation:
        md.append("## The paper's reference formulation (generator/derivation/paper_formulation.py), wall s\n")
        md.append(table(["what", "s", "once a test assertion: below"],
                        [[r["what"], f"{r['s']:.2f}", f"{r['was_asserted_below_s']:g}"] for r in formulation]) + "\n")

    # agreement
    worst = {}
    for (flags, engine, n, what), v in R.values.items():
        if engine.startswith("generated") or what == "paper_final":
            continue
        g = R.values.get((flags, "generated", n, what))
        if g is not None:
            worst[(engine, what)] = max(worst.get((engine, what), 0.0), rel_diff(g, v))
    rows = [[e, w, f"{d:.1e}", "ok" if d <= AGREE_TOL else "**MISMATCH**"] for (e, w), d in sorted(worst.items())]
    md.append("## Agreement on a common random state (max over n and flag sets of max relative difference vs generated)\n")
    md.append(table(["engine", "quantity", "max rel diff", f"≤ {AGREE_TOL:g}"], rows) + "\n")

    # spatial chains (issue 9)
    spatial = [c for c in cases if not c.planar]
    SPATIAL_TARGETS = {"mass_matrix": 0.2, "coriolis": 0.2, "gravity": 0.2, "inverse_dynamics": 0.15,
                       "forward_dynamics": 0.12}
    for case in spatial:
        rows = []
        for fn in case.functions:
            kinds = case.ops["auto"][fn].get("kinds", {})
            for flags in flag_sets:
                ratio = R.ratio(flags, case.key, fn, PIN_ENGINES)
                rows.append([fn, f"`{flags}`", fmt_spread(R.stat(flags, "generated", case.key, fn)),
                             fmt_spread(R.stat(flags, "pinocchio", case.key, fn)),
                             fmt_spread(R.stat(flags, "pinocchio_so", case.key, fn)), fmt_ratio_stat(ratio),
                             f"≤ {SPATIAL_TARGETS[fn]:g}" if fn in SPATIAL_TARGETS else "",
                             f"{kinds.get('mul', 0)} mul + {kinds.get('add', 0)} add" + (
                                 f" + {kinds['div']} div" if kinds.get("div") else "")])
        md.append(f"## {case.label}: {case.n} joints, ns per call\n")
        md.append(table(["function", "flags", "generated", "pin", "pin.so", "gen / worse pin (worst round)",
                         "target", "operations (+ sin/cos)"], rows) + "\n")
    if spatial_generation:
        rows = [[rec["robot"], f"{rec['wall_s']:.2f}", f"{rec['wall_min_s']:.2f}", f"{rec['max_rss_mib']:.0f}",
                 rec["repeats"]] for rec in spatial_generation]
        md.append("## Generation from a URDF: `robot-codegen generate --model ...` as a subprocess, end to end\n")
        md.append(table(["robot", "wall s (median)", "min", "max RSS MiB", "runs"], rows) + "\n")

    # targets
    tgt = []

    def add(label, flags, stat, limit, text=None):
        value = None if stat is None else stat["median"]
        if value is None:
            status = "–"
        elif stat["max"] <= limit:
            status = "met (every round)"
        elif value <= limit:
            status = f"met (median; worst round {stat['max']:.3f})"
        else:
            status = "**not met**"
        tgt.append([label, f"`{flags}`" if flags else "", "–" if value is None else (text or fmt_ratio_stat(stat)),
                    f"≤ {limit:g}", status])

    for flags in flag_sets:
        add(f"mass matrix n={PAPER_N} / CRBA (worse pin)", flags, R.ratio(flags, PAPER_N, "mass_matrix", PIN_ENGINES), 0.10)
        add(f"forward dynamics n={PAPER_N} / ABA (worse pin)", flags,
            R.ratio(flags, PAPER_N, "forward_dynamics", PIN_ENGINES), 0.08)
        add(f"inverse dynamics n={PAPER_N} / RNEA (worse pin)", flags,
            R.ratio(flags, PAPER_N, "inverse_dynamics", PIN_ENGINES), 0.10)
        add("paper case / MuJoCo's RK4", flags, R.ratio(flags, PAPER_N, "paper_case", "mujoco"), 0.10)
        worst_ahead = None
        for case in planar_cases:
            if case.n > 30:
                continue
            for fn in case.functions:
                s = R.ratio(flags, case.n, fn, PIN_ENGINES)
                if s is not None and (worst_ahead is None or s["median"] > worst_ahead[0]["median"]):
                    worst_ahead = (s, fn, case.n)
        if worst_ahead:
            s, fn, n = worst_ahead
            add("ahead of Pinocchio, every function, every n ≤ 30 (largest gen / worse pin)", flags, s, 1.0,
                f"{fmt_ratio_stat(s)} ({fn}, n={n})")
        if (flags, PAPER_N) in floors:
            floor, rel = floors[(flags, PAPER_N)]
            add(f"mass matrix n={PAPER_N} within 2x of its floor ({fmt_ns(floor)} ns)", flags,
                {"median": rel, "max": rel}, 2.0, f"{rel:.2f}")
    for flags in flag_sets:
        for case in spatial:
            for fn, limit in SPATIAL_TARGETS.items():
                add(f"{case.name} {fn} / Pinocchio (worse pin)", flags, R.ratio(flags, case.key, fn, PIN_ENGINES),
                    limit)
    for rec in spatial_generation:
        add(f"generation from URDF, {rec['robot']}, wall s", "", {"median": rec["wall_s"], "max": rec["wall_s"]},
            2.0 if rec["n"] <= 7 else 10.0, f"{rec['wall_s']:.2f}")
    gen_by_n = {rec["n"]: rec for rec in generation}
    for n, limit in ((7, 1.0), (30, 3.0), (100, 30.0)):
        rec = gen_by_n.get(n)
        add(f"generation LINKS={n}, wall s end to end", "",
            None if rec is None else {"median": rec["wall_s"], "max": rec["wall_s"]}, limit,
            None if rec is None else f"{rec['wall_s']:.2f}")
    md += derivative_md
    md.append("## Targets\n")
    md.append("Ratios are judged on the median over the rounds of generated / the faster Pinocchio build "
              "(the worse ratio), at every flag set; \"every round\" means the worst round met it too.\n")
    md.append(table(["target", "flags", "measured", "limit", "status"], tgt) + "\n")
    md.append(f"Benchmark timings took {bench_s:.0f} s; total run {time.perf_counter() - started:.0f} s.\n")

    text = "\n".join(md)
    (out / "results.md").write_text(text)
    (out / "results.json").write_text(json.dumps({
        "environment": env, "ns": ns, "records": records,
        # the tables above as data: what `make bench-docs` renders README.md and docs/ from
        "report": report_blocks(text),
        "ops": {c.n: c.ops for c in cases} | {n: {"auto": o} for n, o in extra_ops.items()},
        "fd_auto_shape": {c.n: c.fd_shape for c in cases}, "generation": generation,
        "reference_formulation": formulation, "targets": tgt, "derivatives": derivative_data,
    }, indent=1))
    print(text)
    log(f"wrote {out / 'results.md'} and {out / 'results.json'}")
    return 0


def _version(dist: str) -> str:
    try:
        from importlib.metadata import version
        return version(dist)
    except Exception:  # noqa: BLE001
        return "?"


if __name__ == "__main__":
    sys.exit(main())
