"""Building `make bench`'s programs, both sides with the same flags (bench/README.md, "How it is
made fair"): the reference programs once per flag set, cached by a hash of their sources and
command (pinocchio_bench header-only and linked to the wheel's libpinocchio_default.so,
mujoco_bench), started in the background; the generated C of every case, forward-dynamics
variant and flag set (a separate translation unit, no LTO) and the mass matrix's floor.
"""
from __future__ import annotations

import hashlib
import os
import platform
import re
import shlex
import subprocess
import sys
import sysconfig
import time
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass
from pathlib import Path

import jinja2

from cases import Case, fd_shape, operation_counts
from generator.emission.options import GenerationOptions
from generator.verification.paper_case import PAPER
from generator.emission.render import environment
from generator.emission.statements import SinCos

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent
FLAG_SETS = ("-O2", "-O3 -march=native")
# bench_common.h takes the paper's case from these (one definition: generator/verification/paper_case.py)
PAPER_DEFINES = [f"-DPAPER_AMPLITUDE={PAPER.amplitude!r}", f"-DPAPER_FREQUENCY={PAPER.frequency!r}",
                 f"-DPAPER_STEP={PAPER.step!r}", f"-DPAPER_STEPS={PAPER.steps}"]
# Pinocchio's wheel is built with these (from its CMake target): without them the Boost MPL /
# Fusion variants in its joint model do not compile.
PIN_DEFINES = ("-DBOOST_MPL_LIMIT_LIST_SIZE=30", "-DBOOST_MPL_LIMIT_VECTOR_SIZE=30",
               "-DBOOST_MPL_CFG_NO_PREPROCESSED_HEADERS", "-DBOOST_FUSION_INVOKE_MAX_ARITY=12")


def log(msg: str) -> None:
    print(f"[bench] {msg}", file=sys.stderr, flush=True)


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


def flag_slug(opt: list[str]) -> str:
    return re.sub(r"[^A-Za-z0-9]+", "_", " ".join(opt)).strip("_")


def render_floor(generated, case: Case, path: Path) -> int:
    """bench/floor.c.j2 for the case's mass matrix; returns its number of sin/cos pairs."""
    f = next(f for f in generated.functions if f.name == "mass_matrix")
    env = environment(GenerationOptions())
    env.loader = jinja2.ChoiceLoader([jinja2.FileSystemLoader(HERE), env.loader])
    prefix = f"floor{case.n}"
    text = env.get_template("floor.c.j2").render(
        f=f, n=case.n, prefix=prefix, PREFIX=prefix.upper(), precision="double", trig="inline",
        source=f"{case.name}.c")
    path.write_text(text)
    return sum(1 for s in f.statements if isinstance(s, SinCos))


def flag_options(flags: str) -> list[str]:
    """One flag set as compiler options, for both sides (Eigen/Pinocchio asserts off)."""
    return shlex.split(flags) + ["-DNDEBUG"]


def flags_bin_dir(out: Path, flags: str) -> Path:
    """Where the programs of one flag set go (and stay cached)."""
    return out / "bin" / flag_slug(flag_options(flags))


@dataclass
class Toolchain:
    """The compilers and what the reference programs build against."""
    cc: list[str]
    cxx: list[str]
    prefix: Path                # the pin wheel's cmeel.prefix
    eigen: Path
    mj_include: Path
    mj_lib: Path

    @classmethod
    def find(cls) -> "Toolchain":
        prefix = cmeel_prefix()
        return cls(shlex.split(os.environ.get("CC", "gcc")), shlex.split(os.environ.get("CXX", "g++")),
                   prefix, eigen_include(prefix), *mujoco_paths())

    def pin_includes(self) -> list[str]:
        return [f"-I{HERE}", f"-I{self.prefix / 'include'}", f"-I{self.eigen}", *PIN_DEFINES]


def start_reference_builds(tools: Toolchain, flag_sets, out: Path) -> dict:
    """{flags: {engine: CachedBuild}}, each started in the background unless fresh."""
    cc, cxx, prefix, eigen = tools.cc, tools.cxx, tools.prefix, tools.eigen
    mj_inc, mj_lib = tools.mj_include, tools.mj_lib
    common = [HERE / "bench_common.h"]
    pin_src, mj_src = HERE / "pinocchio_bench.cpp", HERE / "mujoco_bench.c"
    refs = {}
    for flags in flag_sets:
        opt = flag_options(flags) + PAPER_DEFINES
        bin_dir = flags_bin_dir(out, flags)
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
    return refs


@dataclass
class Build:
    """One generated-C program: a case's functions (engine "generated"), one of its other
    forward-dynamics shapes ("generated_ldlt", "generated_aba") or its floor ("floor")."""
    flags: str
    case: Case
    engine: str
    exe: Path
    cmd: list[str]


def nq_define(quats: str, name: str) -> list[str]:
    """q's length for a model with quaternions in q (at `quats`: the harnesses' BENCH_NQ, nv
    otherwise)."""
    return [f"-DBENCH_NQ={name.upper()}_NQ"] if quats else []


def generate_and_build(cases, flag_sets, out: Path, cc: list[str]) -> list[Build]:
    """Write every case's C (and its forward-dynamics variants, its floor) and its models for
    the reference programs, record its op counts, then compile the programs, two at a time."""
    gen_dir, model_dir = out / "gen", out / "models"
    for d in (gen_dir, model_dir):
        d.mkdir(parents=True, exist_ok=True)
    builds = []
    gen_src, floor_src = HERE / "generated_bench.c", HERE / "floor_bench.c"
    for case in cases:
        case.pin_args = case.pinocchio(model_dir)
        case.mj_args = case.mujoco(model_dir) if case.mujoco else None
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
                opt = flag_options(flags) + PAPER_DEFINES
                bin_dir = flags_bin_dir(out, flags)
                exe = bin_dir / f"gen_{name}"
                cmd = [*cc, "-std=c99", *opt, "-Wall", "-Wextra", f"-I{HERE}", f"-I{vdir}",
                       f"-DBENCH_PREFIX={name}", f'-DBENCH_HEADER="{name}.h"',
                       f"-DBENCH_NDOF={name.upper()}_NDOF", *nq_define(case.quats, name), str(gen_src),
                       str(vdir / f"{name}.c"), "-o", str(exe), "-lm"]
                builds.append(Build(flags, case, engine, exe, cmd))
                if variant == "auto" and case.floor:
                    fexe = bin_dir / f"floor_{name}"
                    fcmd = [*cc, "-std=c99", *opt, "-Wall", "-Wextra", f"-I{HERE}",
                            f"-DFLOOR_PREFIX=floor{case.n}", f"-DFLOOR_NDOF={case.n}",
                            f"-DFLOOR_ANGLES={case.floor_angles}", str(floor_src), str(vdir / f"floor{case.n}.c"),
                            "-o", str(fexe), "-lm"]
                    builds.append(Build(flags, case, "floor", fexe, fcmd))
    log(f"compiling the generated-C benchmarks ({len(builds)} programs)")
    for flags in flag_sets:
        flags_bin_dir(out, flags).mkdir(parents=True, exist_ok=True)
    with ThreadPoolExecutor(max_workers=2) as pool:
        list(pool.map(lambda b: run_checked(b.cmd, f"compiling {b.exe.name}"), builds))
    return builds
