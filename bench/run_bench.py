#!/usr/bin/env python3
"""Benchmark driver for issue 6: generated C vs Pinocchio (C++) vs MuJoCo (C), and generation cost.

Run with the project venv (``make bench`` does): ``.venv/bin/python bench/run_bench.py``.

What it does, in order:

1. Builds the reference programs once (cached by a hash of sources and flags):
   ``pinocchio_bench`` twice (header-only with the same flags as the generated C, and linked
   to the wheel's precompiled ``libpinocchio_default.so``) and ``mujoco_bench`` (against the
   wheel's ``libmujoco``). The C++ builds take about a minute and run in the background
   while step 2 runs.
2. For every n in ``--ns``: writes the uniform n-link arm (the paper's 1 m, 2 kg rods) as
   generated C three times (``forward_dynamics`` = auto / ldlt / aba), as a Pinocchio model
   text file and as MJCF, and compiles ``generated_bench.c`` against each generated source
   (a separate translation unit, no LTO).
3. Runs every timing program pinned to one core, engines interleaved per n, and collects
   JSON lines: per-call medians (ns) and output values on a common random state (an
   agreement check, so that the engines are seen to compute the same thing).
4. Times ``planar-codegen generate --links N`` as a subprocess for ``--gen-ns`` (wall time
   end to end, max RSS of that child from ``os.wait4``), and parses op / trig counts from
   the generated headers.
5. Prints markdown tables and writes ``results.md`` and ``results.json`` under ``--out``.

Nothing here asserts on timings: this is a measurement, not a test.
"""
from __future__ import annotations

import argparse
import hashlib
import json
import os
import platform
import re
import shlex
import shutil
import statistics
import subprocess
import sys
import sysconfig
import tempfile
import time
from concurrent.futures import ThreadPoolExecutor
from dataclasses import replace
from pathlib import Path

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent
sys.path.insert(0, str(ROOT))

from generator.engines.mujoco_engine import mjcf  # noqa: E402
from generator.model import uniform_model  # noqa: E402
from generator.options import GenerationOptions  # noqa: E402
from generator.paper_case import PAPER  # noqa: E402
from generator.render import generate  # noqa: E402

BENCH_NS = (2, 3, 5, 7, 10, 15, 20, 30)
GEN_NS = (7, 10, 20, 30, 50, 100)
PAPER_N = PAPER.n
# bench_common.h takes the paper's case from these (one definition: generator/paper_case.py)
PAPER_DEFINES = [f"-DPAPER_AMPLITUDE={PAPER.amplitude!r}", f"-DPAPER_FREQUENCY={PAPER.frequency!r}",
                 f"-DPAPER_STEP={PAPER.step!r}", f"-DPAPER_STEPS={PAPER.steps}"]
FUNCTIONS = ("mass_matrix", "coriolis", "gravity", "inverse_dynamics", "forward_dynamics", "rk4_step")
PIN_NAME = {
    "mass_matrix": "CRBA",
    "coriolis": "RNEA(q, qd, 0), g = 0",
    "gravity": "computeGeneralizedGravity",
    "inverse_dynamics": "RNEA",
    "forward_dynamics": "ABA",
    "rk4_step": "ABA x4 in the same RK4",
}
GEN_NAME = {
    "mass_matrix": "H(q)",
    "coriolis": "C(q,qd)·qd",
    "gravity": "G(q)",
    "inverse_dynamics": "inverse dynamics",
    "forward_dynamics": "forward dynamics",
    "rk4_step": "one RK4 step",
}
# Pinocchio's wheel is built with these (from its CMake target): without them the Boost MPL /
# Fusion variants in its joint model do not compile.
PIN_DEFINES = ("-DBOOST_MPL_LIMIT_LIST_SIZE=30", "-DBOOST_MPL_LIMIT_VECTOR_SIZE=30",
               "-DBOOST_MPL_CFG_NO_PREPROCESSED_HEADERS", "-DBOOST_FUSION_INVOKE_MAX_ARITY=12")
# Agreement between engines on the common state (relative to max(1, |value|)).
AGREE_TOL = 1e-8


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


def write_pin_model(robot, path: Path) -> None:
    lines = [f"{robot.n} " + " ".join(repr(float(g)) for g in robot.gravity)]
    lines += [f"{l.length!r} {l.mass!r} {l.com!r} {l.inertia!r}" for l in robot.links]
    path.write_text("\n".join(lines) + "\n")


def fd_shape(generated) -> str:
    fd = next(f for f in generated.functions if f.name == "forward_dynamics")
    return "ldlt" if "LDL" in fd.summary else "aba"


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


def time_generation(n: int, out_dir: Path, repeats: int) -> dict:
    """`planar-codegen generate --links n` as a child process: wall time and its max RSS."""
    exe = Path(sys.executable).with_name("planar-codegen")
    cmd = [str(exe), "generate", "--links", str(n), "--out", str(out_dir)]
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
    source = out_dir / f"planar{n}.c"
    return {"n": n, "wall_s": statistics.median(walls), "wall_min_s": min(walls), "wall_all_s": walls,
            "max_rss_mib": max(rss), "cli_reported_s": statistics.median(reported),
            "c_bytes": source.stat().st_size, "repeats": repeats}


HEADER_COST = re.compile(r"^\s*\*\s+(\w+)\s+(\d+) ops, (\d+) trig\s*$")


def header_costs(header: Path) -> dict:
    out = {}
    for line in header.read_text().splitlines():
        m = HEADER_COST.match(line)
        if m:
            out[m.group(1)] = {"ops": int(m.group(2)), "trig": int(m.group(3))}
    return out


# -- report ------------------------------------------------------------------------------------

def fmt_ns(x) -> str:
    if x is None:
        return "–"
    return f"{x:,.0f}" if x >= 100 else f"{x:.1f}"


def fmt_ratio(x) -> str:
    return "–" if x is None else f"{x:.3f}"


def table(headers, rows) -> str:
    out = ["| " + " | ".join(headers) + " |", "|" + "|".join("---:" for _ in headers) + "|"]
    out += ["| " + " | ".join(str(c) for c in row) + " |" for row in rows]
    return "\n".join(out)


def rel_diff(a, b) -> float:
    return max(abs(x - y) / max(1.0, abs(x), abs(y)) for x, y in zip(a, b))


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", default=str(ROOT / "build" / "bench"), help="output directory")
    ap.add_argument("--ns", default=",".join(map(str, BENCH_NS)), help="link counts to time")
    ap.add_argument("--gen-ns", default=",".join(map(str, GEN_NS)),
                    help="link counts for generation time/memory ('' to skip)")
    ap.add_argument("--reps", type=int, default=201, help="timed repetitions per function")
    ap.add_argument("--target-us", type=float, default=300.0, help="length of one repetition, µs")
    ap.add_argument("--cflags", default=os.environ.get("BENCH_CFLAGS", "-O2"),
                    help="optimisation flags for BOTH the generated C and Pinocchio (default -O2)")
    ap.add_argument("--cpu", default="auto", help="core to pin timing runs to ('auto', a number, or 'none')")
    args = ap.parse_args(argv)

    out = Path(args.out).resolve()
    ns = [int(x) for x in args.ns.split(",") if x.strip()]
    gen_ns = [int(x) for x in args.gen_ns.split(",") if x.strip()]
    if PAPER_N not in ns:
        ns.append(PAPER_N)
        ns.sort()
    opt = shlex.split(args.cflags) + ["-DNDEBUG"]
    # binaries per flag set, so switching BENCH_CFLAGS back and forth does not rebuild Pinocchio
    flag_slug = re.sub(r"[^A-Za-z0-9]+", "_", " ".join(opt)).strip("_")
    opt += PAPER_DEFINES
    gen_dir, bin_dir, model_dir = out / "gen", out / "bin" / flag_slug, out / "models"
    for d in (gen_dir, bin_dir, model_dir):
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

    # 1. reference programs (background)
    prefix = cmeel_prefix()
    eigen = eigen_include(prefix)
    mj_inc, mj_lib = mujoco_paths()
    common = [HERE / "bench_common.h"]
    pin_src = HERE / "pinocchio_bench.cpp"
    pin_base = [*cxx, "-std=c++17", *opt, f"-I{HERE}", f"-I{prefix / 'include'}", f"-I{eigen}",
                *PIN_DEFINES, str(pin_src)]
    pin_ho = CachedBuild(bin_dir / "pinocchio_bench", pin_base + ["-o", str(bin_dir / "pinocchio_bench")],
                         [pin_src, *common])
    # The .so variant runs the wheel's compiled code; its own translation unit must keep the
    # wheel's ABI, so no -m flags (-march=native changes Eigen's alignment: a crash).
    so_opt = [f for f in opt if not f.startswith("-m")]
    pin_so = CachedBuild(bin_dir / "pinocchio_bench_so",
                         [*cxx, "-std=c++17", *so_opt, f"-I{HERE}", f"-I{prefix / 'include'}", f"-I{eigen}",
                          *PIN_DEFINES, str(pin_src)] + ["-DBENCH_PIN_SO", "-DPINOCCHIO_ENABLE_TEMPLATE_INSTANTIATION",
                                     "-o", str(bin_dir / "pinocchio_bench_so"),
                                     f"-L{prefix / 'lib'}", "-lpinocchio_default",
                                     f"-Wl,-rpath,{prefix / 'lib'}"],
                         [pin_src, *common])
    mj_src = HERE / "mujoco_bench.c"
    mj_build = CachedBuild(bin_dir / "mujoco_bench",
                           [*cc, "-std=c99", *opt, "-Wall", "-Wextra", f"-I{HERE}", f"-I{mj_inc}",
                            str(mj_src), "-o", str(bin_dir / "mujoco_bench"), str(mj_lib),
                            f"-Wl,-rpath,{mj_lib.parent}", "-lm"],
                           [mj_src, *common])
    for b in (pin_ho, pin_so, mj_build):
        if not b.fresh():
            log(f"building {b.output.name} (Pinocchio header-only takes about a minute)")
        b.start()

    # 2. generated C for every n, three forward-dynamics shapes
    ops = {}
    shapes = {}
    gen_builds = []
    gen_src = HERE / "generated_bench.c"
    for n in ns:
        robot = uniform_model(n)
        write_pin_model(robot, model_dir / f"planar{n}.txt")
        (model_dir / f"planar{n}.xml").write_text(mjcf(robot, timestep=1e-3))
        ops[n] = {}
        for variant in ("auto", "ldlt", "aba"):
            name = f"planar{n}" if variant == "auto" else f"planar{n}_{variant}"
            t0 = time.perf_counter()
            g = generate(replace(robot, name=name), GenerationOptions(forward_dynamics=variant))
            vdir = gen_dir / name
            g.write(vdir)
            ops[n][variant] = {f.name: {"ops": f.operations, "trig": f.trig_calls} for f in g.functions}
            if variant == "auto":
                shapes[n] = fd_shape(g)
            log(f"generated {name} ({time.perf_counter() - t0:.2f} s)")
            exe = bin_dir / f"gen_{name}"
            cmd = [*cc, "-std=c99", *opt, "-Wall", "-Wextra", f"-I{HERE}", f"-I{vdir}",
                   f"-DBENCH_PREFIX={name}", f'-DBENCH_HEADER="{name}.h"',
                   f"-DBENCH_NDOF={name.upper()}_NDOF", str(gen_src), str(vdir / f"{name}.c"),
                   "-o", str(exe), "-lm"]
            gen_builds.append((n, variant, exe, cmd))
    log("compiling the generated-C benchmarks")
    with ThreadPoolExecutor(max_workers=2) as pool:
        list(pool.map(lambda b: run_checked(b[3], f"compiling {b[2].name}"), gen_builds))
    exes = {(n, v): exe for n, v, exe, _ in gen_builds}
    pin_ho_exe, pin_so_exe, mj_exe = pin_ho.wait(), pin_so.wait(), mj_build.wait()

    # 3. timings, pinned, engines interleaved per n
    timing = ["--reps", str(args.reps), "--target-us", str(args.target_us)]
    records = []
    for n in ns:
        log(f"timing n = {n}" + (f" on cpu {cpu}" if cpu is not None else ""))
        paper = ["--paper"] if n == PAPER_N else []
        models = model_dir / f"planar{n}.txt"
        records += run_json([str(exes[(n, "auto")]), *timing, *paper], cpu)
        for v in ("ldlt", "aba"):
            for r in run_json([str(exes[(n, v)]), *timing, "--only-fd"], cpu):
                r["engine"] = f"generated_{v}"
                records.append(r)
        records += run_json([str(pin_ho_exe), str(models), *timing, *paper], cpu)
        records += run_json([str(pin_so_exe), str(models), *timing, *paper], cpu)
        records += run_json([str(mj_exe), str(model_dir / f"planar{n}.xml"), *timing, *paper], cpu)
    bench_s = time.perf_counter() - started

    # 4. generation time / memory (nothing else running now)
    generation = []
    with tempfile.TemporaryDirectory(prefix="gen-timing-", dir=out) as tmp:
        for n in gen_ns:
            log(f"timing planar-codegen generate --links {n}")
            d = Path(tmp) / f"n{n}"
            rec = time_generation(n, d, repeats=5 if n <= 30 else 1)
            rec["costs"] = header_costs(d / f"planar{n}.h")
            generation.append(rec)

    # 5. report
    T = {(r["engine"], r["n"], r["fn"]): r for r in records if r["type"] == "time"}
    V = {(r["engine"], r["n"], r["what"]): r["v"] for r in records if r["type"] == "value"}

    def med(engine, n, fn):
        r = T.get((engine, n, fn))
        return None if r is None else r["median_ns"]

    def ratio(a, b):
        return None if a is None or b is None or b == 0 else a / b

    md = []
    env = {
        "cpu": cpu_model(), "pinned_cpu": cpu, "cc": tool_version(cc[:1]), "cxx": tool_version(cxx[:1]),
        "flags": " ".join(opt), "python": platform.python_version(),
        "pinocchio": _version("pin"), "mujoco": _version("mujoco"), "eigen": str(eigen),
        "reps": args.reps, "target_us": args.target_us,
        "loadavg_start": load_start, "loadavg_end": os.getloadavg(),
    }
    md.append("# Benchmark: generated C vs Pinocchio vs MuJoCo\n")
    md.append(f"CPU: {env['cpu']}; timing runs pinned to cpu {cpu}. Compilers: {env['cc']} / {env['cxx']}. "
              f"Flags for the generated C **and** Pinocchio (header-only build): `{env['flags']}`. "
              f"Pinocchio {env['pinocchio']}, MuJoCo {env['mujoco']}. Load average (1 min) at start / end: "
              f"{env['loadavg_start'][0]:.2f} / {env['loadavg_end'][0]:.2f} on {os.cpu_count()} cores "
              "(other work on the machine shows up as noise). Each number is the median over "
              f"{args.reps} repetitions of ~{args.target_us:.0f} µs of back-to-back calls on 256 "
              "pre-generated random states (ns per call). `pin` = Pinocchio compiled header-only in "
              "the benchmark with the same flags; `pin.so` = Pinocchio's precompiled instantiations "
              "in the wheel's libpinocchio_default.so (its own compile flags; no -m flags in its harness, to keep the wheel's Eigen ABI). Ratios are generated / Pinocchio from medians "
              "of this run.\n")

    for fn in FUNCTIONS:
        rows = []
        for n in ns:
            g, p, s = med("generated", n, fn), med("pinocchio", n, fn), med("pinocchio_so", n, fn)
            row = [n, fmt_ns(g), fmt_ns(p), fmt_ns(s), fmt_ratio(ratio(g, p)), fmt_ratio(ratio(g, s))]
            if fn == "rk4_step":
                m = med("mujoco", n, fn)
                row[4:4] = [fmt_ns(m)]
                row.append(fmt_ratio(ratio(g, m)))
            rows.append(row)
        headers = ["n", f"generated {GEN_NAME[fn]}", f"pin {PIN_NAME[fn]}", "pin.so", "gen/pin", "gen/pin.so"]
        if fn == "rk4_step":
            headers[4:4] = ["MuJoCo mj_step (RK4)"]
            headers.append("gen/MuJoCo")
        md.append(f"## {GEN_NAME[fn]} (`{fn}`) vs Pinocchio {PIN_NAME[fn]}, ns/call\n")
        md.append(table(headers, rows) + "\n")

    # forward-dynamics shapes
    rows = []
    for n in ns:
        l, a = med("generated_ldlt", n, "forward_dynamics"), med("generated_aba", n, "forward_dynamics")
        lo, ao = ops[n]["ldlt"]["forward_dynamics"]["ops"], ops[n]["aba"]["forward_dynamics"]["ops"]
        faster = "–" if l is None or a is None else ("ldlt" if l < a else "aba")
        rows.append([n, fmt_ns(l), fmt_ns(a), fmt_ratio(ratio(l, a)), lo, ao, shapes[n], faster,
                     fmt_ns(med("pinocchio", n, "forward_dynamics"))])
    md.append("## Forward dynamics: both generated shapes, ns/call\n")
    md.append(table(["n", "ldlt", "aba", "ldlt/aba", "ldlt ops", "aba ops", "auto picks", "faster (measured)",
                     "pin ABA"], rows) + "\n")

    # paper case
    rows = []
    ref = V.get(("generated", PAPER_N, "paper_final"))
    g_paper = med("generated", PAPER_N, "paper_case")
    for engine, label in (("generated", "generated C, planar7_rk4_step"),
                          ("pinocchio", "Pinocchio ABA + same RK4 (C++, header-only, same flags)"),
                          ("pinocchio_so", "Pinocchio ABA + same RK4 (C++, wheel .so)"),
                          ("mujoco", "MuJoCo mj_step, RK4, mjcb_control (C)")):
        t = med(engine, PAPER_N, "paper_case")
        fin = V.get((engine, PAPER_N, "paper_final"))
        diff = rel_diff(ref, fin) if ref and fin else None
        rows.append([label, "–" if t is None else f"{t / 1e3:,.1f}", "–" if t is None else fmt_ns(t / 1000),
                     fmt_ratio(ratio(g_paper, t)), "–" if diff is None else f"{diff:.1e}"])
    md.append(f"## Paper case: n = {PAPER_N}, {PAPER.describe()}\n")
    md.append(table(["engine", "µs per 1000-step run", "ns per step", "generated / this",
                     "final state vs generated (max rel diff)"], rows) + "\n")

    # op counts
    cost_rows = []
    gen_costs = {rec["n"]: rec["costs"] for rec in generation}
    all_ns = sorted(set(ns) | set(gen_costs))
    names = ("mass_matrix", "coriolis_matrix", "coriolis", "gravity", "inverse_dynamics", "forward_dynamics")
    for n in all_ns:
        c = {k: v for k, v in ops[n]["auto"].items()} if n in ops else gen_costs[n]
        row = [n] + [f"{c[k]['ops']} / {c[k]['trig']}" if k in c else "–" for k in names]
        if n in ops:
            row += [ops[n]["ldlt"]["forward_dynamics"]["ops"], ops[n]["aba"]["forward_dynamics"]["ops"]]
        else:
            row += ["–", "–"]
        cost_rows.append(row)
    md.append("## Operation counts (ops / sin+cos calls) per generated function\n")
    md.append(table(["n", *names[:-1], "forward_dynamics (auto)", "fd ldlt ops", "fd aba ops"], cost_rows) + "\n")

    # generation
    rows = []
    for rec in generation:
        rows.append([rec["n"], f"{rec['wall_s']:.2f}", f"{rec['wall_min_s']:.2f}", f"{rec['cli_reported_s']:.2f}", f"{rec['max_rss_mib']:.0f}",
                     f"{rec['c_bytes'] / 1024:.0f}", rec["repeats"]])
    md.append("## Generation: `planar-codegen generate --links N` as a subprocess\n")
    md.append(table(["n", "wall s (end to end, median)", "min", "CLI's own report s", "max RSS MiB", "N.c KiB", "runs"],
                    rows) + "\n")

    # agreement
    worst = {}
    for (engine, n, what), v in V.items():
        if engine == "generated" or what == "paper_final":
            continue
        g = V.get(("generated", n, what))
        if g is not None:
            worst[(engine, what)] = max(worst.get((engine, what), 0.0), rel_diff(g, v))
    rows = [[e, w, f"{d:.1e}", "ok" if d <= AGREE_TOL else "**MISMATCH**"] for (e, w), d in sorted(worst.items())]
    md.append("## Agreement on a common random state (max over n of max relative difference vs generated)\n")
    md.append(table(["engine", "quantity", "max rel diff", f"≤ {AGREE_TOL:g}"], rows) + "\n")

    # targets: judged against the faster of the two Pinocchio builds (the stricter test)
    gen_by_n = {rec["n"]: rec for rec in generation}
    tgt = []

    def best_pin(n, fn):
        vals = [v for v in (med("pinocchio", n, fn), med("pinocchio_so", n, fn)) if v is not None]
        return min(vals) if vals else None

    def add(label, value, limit, text=None):
        met = None if value is None else value <= limit
        tgt.append([label, "–" if value is None else (text or f"{value:.3f}"), f"≤ {limit:g}",
                    "–" if met is None else ("met" if met else "**not met**")])

    def add_ratio(label, fn, limit):
        g = med("generated", PAPER_N, fn)
        r1, r2 = ratio(g, med("pinocchio", PAPER_N, fn)), ratio(g, med("pinocchio_so", PAPER_N, fn))
        worst = None if r1 is None or r2 is None else max(r1, r2)
        add(label, worst, limit, None if worst is None else f"{r1:.3f} (pin) / {r2:.3f} (pin.so)")

    add_ratio(f"forward dynamics n={PAPER_N} / Pinocchio ABA", "forward_dynamics", 0.1)
    add_ratio(f"inverse dynamics n={PAPER_N} / RNEA", "inverse_dynamics", 0.15)
    add_ratio(f"mass matrix n={PAPER_N} / CRBA", "mass_matrix", 0.15)
    add("paper case / MuJoCo RK4", ratio(g_paper, med("mujoco", PAPER_N, "paper_case")), 0.15)
    behind = [(fn, n, ratio(med("generated", n, fn), best_pin(n, fn))) for fn in FUNCTIONS for n in ns if n <= 30]
    behind_bad = [(fn, n, r) for fn, n, r in behind if r is not None and r >= 1]
    worst_ratio = max((r for _, _, r in behind if r is not None), default=None)
    worst_at = max(((r, fn, n) for fn, n, r in behind if r is not None), default=None)
    add("ahead of Pinocchio, every function, every n ≤ 30 (worst gen / faster pin)", worst_ratio, 1.0,
        None if worst_at is None else
        f"{worst_ratio:.3f} ({worst_at[1]} n={worst_at[2]})"
        + (f"; behind at: {', '.join(f'{f} n={n}' for f, n, _ in behind_bad)}" if behind_bad else ""))
    for n, limit in ((7, 1.0), (30, 3.0), (100, 30.0)):
        rec = gen_by_n.get(n)
        add(f"generation LINKS={n}, wall s end to end", None if rec is None else rec["wall_s"], limit)
    md.append("## Targets\n")
    md.append("Ratios at n = 7 are judged by the worse of gen/pin and gen/pin.so.\n")
    md.append(table(["target", "measured", "limit", "status"], tgt) + "\n")
    md.append(f"Benchmark timings took {bench_s:.0f} s; total run {time.perf_counter() - started:.0f} s.\n")

    text = "\n".join(md)
    (out / "results.md").write_text(text)
    (out / "results.json").write_text(json.dumps({
        "environment": env, "ns": ns, "records": records, "ops": ops, "fd_auto_shape": shapes,
        "generation": generation, "targets": tgt,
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
